"""``--format`` and ``--dpi``: the options of every command that draws figures."""

from __future__ import annotations

import argparse

from robustjump.core import checks
from robustjump.errors import ConfigError

#: The figure formats the commands write (those of :func:`robustjump.plots.style.save_figure`).
FORMATS: tuple[str, ...] = ("png", "pdf", "svg")
#: Default resolution of PNG figures, dots per inch (:data:`robustjump.plots.style.DPI`).
DEFAULT_DPI = 120.0
#: Largest resolution accepted (a figure is then about 16 000 pixels wide).
MAX_DPI = 1200.0


def add_figure_args(parser: argparse.ArgumentParser) -> None:
    """Add ``--format FMT [FMT ...]`` (repeatable, or comma-separated) and ``--dpi N``."""
    parser.add_argument(
        "--format", dest="formats", nargs="+", action="extend", metavar="FMT", default=None,
        help="figure formats, any of png, pdf, svg (several allowed; default: png)",
    )
    parser.add_argument(
        "--dpi", type=float, default=DEFAULT_DPI, metavar="N",
        help=f"resolution of PNG figures, dots per inch (default: {DEFAULT_DPI:g})",
    )


def figure_options(args: argparse.Namespace) -> tuple[tuple[str, ...], float]:
    """The formats (in the order given, without repeats) and the resolution asked for.

    Raises
    ------
    ConfigError
        For a format not in :data:`FORMATS`, or a resolution that is not in
        ``(0, MAX_DPI]``.
    """
    # the drawing package loads matplotlib: imported when a command runs, not for --help
    from robustjump.plots.style import check_formats

    given = getattr(args, "formats", None) or ["png"]
    names = [part for item in given for part in str(item).split(",") if part.strip()]
    formats = check_formats(part.strip() for part in names)
    dpi = checks.positive(getattr(args, "dpi", DEFAULT_DPI), "--dpi")
    if dpi > MAX_DPI:
        raise ConfigError(f"--dpi must be <= {MAX_DPI:g}, got {dpi:g}")
    return formats, dpi
