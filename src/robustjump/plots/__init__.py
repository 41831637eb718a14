"""Figures of robustjump: the only subpackage that imports matplotlib.

Importing it selects matplotlib's non-interactive ``Agg`` backend (a no-op when a
backend is already in use).  One module per topic, e.g. :mod:`robustjump.plots.preimage`;
every plotting function takes ``ax=None`` and returns what it drew.
"""

import matplotlib

matplotlib.use("Agg")
