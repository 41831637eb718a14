"""Sub-commands of the ``robustjump`` CLI, one module each (see :mod:`robustjump.cli`)."""
