"""Allow ``python -m robustjump``."""

from robustjump.cli import main

raise SystemExit(main())
