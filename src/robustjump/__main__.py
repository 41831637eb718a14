"""Allow ``python -m robustjump``."""

from robustjump.cli import console

console()
