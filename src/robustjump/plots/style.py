"""The one style of every figure: rcParams, axis labels, plan colours, legends and saving.

Every figure function of :mod:`robustjump.plots` draws inside :func:`style_context` (the
decorator :func:`styled`), so a figure looks the same whatever style the caller has set,
and is saved by :func:`save_figure` in the formats asked for.  Axis labels are written
"symbol [unit]" (:func:`axis_label`, e.g. ``θ₀ [rad]``); every artist that carries meaning
has a label, and :func:`add_legend` puts all of them (the goal-preimage band included) in a
legend outside the axes.
"""

from __future__ import annotations

import functools
import os
from collections.abc import Callable, Iterable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any, TypeVar

import matplotlib
import matplotlib.style
from matplotlib.axes import Axes
from matplotlib.backend_bases import FigureCanvasBase
from matplotlib.backends.backend_agg import FigureCanvasAgg, RendererAgg
from matplotlib.contour import ContourSet
from matplotlib.figure import Figure, SubFigure
from matplotlib.font_manager import FontProperties
from matplotlib.legend import Legend
from matplotlib.mathtext import MathTextParser
from matplotlib.patches import Rectangle

from robustjump.core import checks
from robustjump.errors import ConfigError

__all__ = [
    "DPI",
    "FORMATS",
    "PLAN_COLOURS",
    "PLAN_NAMES",
    "PNG_COMPRESSION",
    "RC",
    "THETA",
    "THETA0",
    "THETADOT",
    "THETADOT0",
    "TIME",
    "TORQUE",
    "Canvas",
    "add_legend",
    "axis_label",
    "check_formats",
    "figure_legend",
    "fixed_layout",
    "legend_height",
    "settle_layout",
    "labelled_artists",
    "legend_texts",
    "plan_colour",
    "plan_name",
    "raster_canvas",
    "save_figure",
    "style_context",
    "styled",
]

#: The rcParams of every figure, on top of matplotlib's defaults (fonts ship with
#: matplotlib, so the figures are the same on every machine).
RC: dict[str, Any] = {
    "font.family": "DejaVu Sans",
    "font.size": 9.0,
    "axes.titlesize": 10.0,
    "axes.titley": 1.0,  # titles placed by settle_layout, not moved at each drawing
    "axes.labelsize": 9.0,
    "figure.titlesize": 11.0,
    "legend.fontsize": 7.5,
    "legend.framealpha": 0.9,
    "xtick.labelsize": 8.0,
    "ytick.labelsize": 8.0,
    "axes.grid": True,
    "grid.alpha": 0.25,
    "grid.linewidth": 0.6,
    "lines.linewidth": 1.4,
    "image.interpolation": "nearest",
    "figure.dpi": 100.0,
    "savefig.facecolor": "white",
    "svg.hashsalt": "robustjump",
    "svg.fonttype": "path",
    "pdf.fonttype": 42,
}

#: The formats :func:`save_figure` writes.
FORMATS: tuple[str, ...] = ("png", "pdf", "svg")
#: Default resolution of PNG figures, dots per inch.
DPI = 120.0

#: zlib level of PNG figures: 1 compresses a figure in about 60 % of the time of Pillow's
#: default 6, for files about 7 % larger (the pixels are the same).
PNG_COMPRESSION = 1

#: Metadata that would make two runs' files differ (dates, versions), cleared.
_METADATA: dict[str, dict[str, Any]] = {
    "png": {"Software": None},
    "pdf": {"Creator": None, "Producer": None, "CreationDate": None},
    "svg": {"Creator": None, "Date": None},
}

#: The colour of each plan, the same in every figure.
PLAN_COLOURS: dict[str, str] = {
    "arbitrary": "tab:gray",
    "most_robust": "tab:blue",
    "most_robust_full": "tab:cyan",
    "most_precise": "tab:purple",
    "non_convex": "tab:red",
    "global": "tab:green",
    "global_full": "tab:olive",
}

#: How the figures name each plan.
PLAN_NAMES: dict[str, str] = {
    "arbitrary": "arbitrary (planner)",
    "most_robust": "most robust (convex)",
    "most_robust_full": "most robust, full swing",
    "most_precise": "most precise",
    "non_convex": "non-convex",
    "global": "global",
    "global_full": "global, full swing",
}

_EXTRA = ("tab:brown", "tab:pink", "tab:orange", "k")


def _name(name: Any) -> None:
    if not isinstance(name, str):
        raise ConfigError(f"name must be a plan name (a str), got {type(name).__name__}")


def plan_colour(name: str, others: Sequence[str] = ()) -> str:
    """The colour of plan ``name``; a plan not in :data:`PLAN_COLOURS` gets a spare one.

    ``others`` are the unknown plans of the same figure, in order (so that each gets its
    own spare colour).
    """
    _name(name)
    if isinstance(others, (str, bytes)) or not all(isinstance(n, str) for n in others):
        raise ConfigError(f"others must be a list of plan names, got {type(others).__name__}")
    if name in PLAN_COLOURS:
        return PLAN_COLOURS[name]
    unknown = [n for n in others if n not in PLAN_COLOURS]
    i = unknown.index(name) if name in unknown else 0
    return _EXTRA[i % len(_EXTRA)]


def plan_name(name: str) -> str:
    """How the figures name plan ``name`` (its label when it is not a known plan)."""
    _name(name)
    return PLAN_NAMES.get(name, name.replace("_", " "))


def axis_label(symbol: str, unit: str | None = None) -> str:
    """An axis label in the one notation of the figures: ``"symbol [unit]"``."""
    return symbol if not unit else f"{symbol} [{unit}]"


THETA0 = axis_label(r"detach angle $\theta_0$", "rad")
THETADOT0 = axis_label(r"detach rate $\dot\theta_0$", "rad/s")
THETA = axis_label(r"$\theta$", "rad")
THETADOT = axis_label(r"$\dot\theta$", "rad/s")
TIME = axis_label("time $t$", "s")
TORQUE = axis_label(r"torque $\tau$", "N m")


@contextmanager
def style_context() -> Iterator[None]:
    """matplotlib's defaults with :data:`RC` on top, for the duration of the block."""
    with matplotlib.style.context(["default", RC]):
        yield


F = TypeVar("F", bound=Callable[..., Any])


def styled(func: F) -> F:
    """Run ``func`` inside :func:`style_context` (the decorator of every figure function)."""

    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        with style_context():
            return func(*args, **kwargs)

    return wrapper  # type: ignore[return-value]


# --------------------------------------------------------------------------- canvas
_PARSERS: dict[tuple[Any, ...], MathTextParser] = {}
_MATHTEXT_KEYS = tuple(sorted(k for k in matplotlib.rcParams if k.startswith("mathtext.")))


def _mathtext_parser() -> MathTextParser:
    """One mathtext parser for the current mathtext rcParams, shared by every figure of
    this process (a forked process makes its own: the parsed texts hold the fonts, which
    matplotlib opens again in a forked process, as two processes cannot read one file)."""
    key = (os.getpid(), *(repr(matplotlib.rcParams[k]) for k in _MATHTEXT_KEYS))
    if key not in _PARSERS:
        _PARSERS[key] = MathTextParser("path")  # as RendererAgg makes its own
    return _PARSERS[key]


class Canvas(FigureCanvasAgg):
    """An Agg canvas whose renderers share one mathtext parser across figures.

    Each Agg renderer has its own :class:`~matplotlib.mathtext.MathTextParser`, whose cache
    of parsed texts dies with it, so every figure parsed again the labels it shares with
    the others (``θ₀ [rad]``, the preimage's legend entry, ...), at about 10 ms a text.
    The parse of a text depends only on the text, its font, the resolution and the
    mathtext rcParams (when the renderer is made), which key the cache; the pixels are the
    same.
    """

    _shared: Any = None  # the renderer given the shared parser

    def __init__(self, figure: Figure | None = None) -> None:
        if figure is not None and not isinstance(figure, Figure):
            raise ConfigError(f"figure must be a matplotlib Figure or None, got "
                              f"{type(figure).__name__}")
        super().__init__(figure)

    def get_renderer(self) -> RendererAgg:
        """The renderer of the figure's size and resolution, with the shared parser."""
        renderer = super().get_renderer()
        if renderer is not self._shared:  # a new renderer (first use, size or dpi changed)
            renderer.mathtext_parser = _mathtext_parser()
            self._shared = renderer
        return renderer


def raster_canvas(fig: Figure) -> FigureCanvasAgg:
    """The Agg canvas of ``fig``: its own, or a new :class:`Canvas` when it has none."""
    checks.instance(fig, "fig", Figure)
    if not isinstance(fig.canvas, FigureCanvasAgg):
        Canvas(fig)
    canvas = fig.canvas
    assert isinstance(canvas, FigureCanvasAgg)
    return canvas


# --------------------------------------------------------------------------- legends
class _BandHandler:
    """Legend key of a filled contour set (the goal-preimage band): a filled rectangle."""

    def legend_artist(self, legend: Legend, orig_handle: Any, fontsize: float,
                      handlebox: Any) -> Rectangle:
        fc = orig_handle.get_facecolor()
        face = fc[0] if len(fc) else "0.7"
        edge = getattr(orig_handle, "legend_edgecolor", "0.35")
        patch = Rectangle((handlebox.xdescent, handlebox.ydescent), handlebox.width,
                          handlebox.height, facecolor=face, edgecolor=edge, lw=0.8,
                          transform=handlebox.get_transform())
        handlebox.add_artist(patch)
        return patch


#: Handlers beyond matplotlib's: filled contour sets are legend entries.
HANDLERS: dict[type, Any] = {ContourSet: _BandHandler()}


def labelled_artists(ax: Axes) -> list[Any]:
    """The artists of ``ax`` with a label meant for a legend (not starting with ``_``)."""
    checks.instance(ax, "ax", Axes)
    handles, _ = ax.get_legend_handles_labels(legend_handler_map=HANDLERS)
    return list(handles)


def add_legend(
    ax: Axes,
    *,
    where: str = "right",
    ncols: int = 1,
    title: str | None = None,
    handles: Iterable[Any] | None = None,
) -> Legend | None:
    """A legend of every labelled artist of ``ax``, placed clear of the data.

    Parameters
    ----------
    ax : Axes
    where : {"right", "below", "inside"}
        Outside the axes to the right, outside below them, or inside (``loc="best"``,
        for plots whose data leave a corner free).
    ncols : int
        Columns of the legend.
    title : str, optional
    handles : iterable of artists, optional
        The entries (default: every labelled artist of ``ax``, in drawing order).

    Returns
    -------
    Legend or None
        ``None`` when there is nothing to show.
    """
    checks.instance(ax, "ax", Axes)
    items = labelled_artists(ax) if handles is None else list(handles)
    if not items:
        return None
    labels = [h.get_label() for h in items]
    kw: dict[str, Any] = {"handler_map": HANDLERS, "ncols": ncols, "title": title}
    if where == "right":
        kw.update(loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0)
    elif where == "below":
        kw.update(loc="upper center", bbox_to_anchor=(0.5, -0.13), borderaxespad=0.0)
    elif where == "inside":
        kw.update(loc="best")
    else:
        raise ConfigError(f"where must be 'right', 'below' or 'inside', got {where!r}")
    legend: Legend = ax.legend(items, labels, **kw)
    legend.placement = where  # type: ignore[attr-defined]
    return legend


def legend_height(entries: int, ncols: int = 1) -> float:
    """Height in inches of a legend of ``entries`` one-line entries in ``ncols`` columns."""
    entries = checks.integer(entries, "entries", 0, 10**6)
    ncols = checks.integer(ncols, "ncols", 1, 10**3)
    rows = -(-max(entries, 0) // max(ncols, 1))
    return 0.12 + 0.18 * rows


def fixed_layout(
    fig: Figure,
    *,
    left: float = 0.75,
    right: float = 0.3,
    top: float = 0.55,
    bottom: float = 0.55,
    wspace: float | None = None,
    hspace: float | None = None,
) -> None:
    """Place the axes of ``fig`` with fixed margins, in inches (no layout pass when saving).

    Laying a figure out once, by its margins, costs nothing at drawing time, where a layout
    engine measures every text of the figure each time it is drawn.
    """
    checks.instance(fig, "fig", Figure)
    w, h = fig.get_size_inches()
    fig.subplots_adjust(left=left / w, right=1.0 - right / w, top=1.0 - top / h,
                        bottom=bottom / h, wspace=wspace, hspace=hspace)


def figure_legend(fig: Figure, handles: Sequence[Any], *, ncols: int = 1,
                  where: str = "below") -> Legend:
    """One legend of ``handles`` for the whole figure, at its bottom edge or right edge.

    With :func:`fixed_layout`, reserve :func:`legend_height` inches (plus the axis labels)
    below the axes for ``where="below"``.
    """
    checks.instance(fig, "fig", Figure)
    items = list(handles)
    kw: dict[str, Any] = {"handler_map": HANDLERS, "ncols": ncols, "borderaxespad": 0.0}
    if where == "below":
        kw.update(loc="lower center", bbox_to_anchor=(0.5, 0.06 / fig.get_size_inches()[1]))
    elif where == "right":
        kw.update(loc="upper right", bbox_to_anchor=(1.0 - 0.06 / fig.get_size_inches()[0],
                                                     0.98))
    else:
        raise ConfigError(f"where must be 'below' or 'right', got {where!r}")
    legend: Legend = fig.legend(items, [h.get_label() for h in items], **kw)
    return legend


_GAP = 0.08  # inches between a text and what it labels


def _extent(renderer: Any, artist: Any, dpi: float) -> tuple[float, float]:
    """Width and height of a text or legend, inches (zero when it is empty or hidden)."""
    if artist is None or not artist.get_visible():
        return 0.0, 0.0
    if hasattr(artist, "get_text") and not artist.get_text():
        return 0.0, 0.0
    bb = artist.get_window_extent(renderer)
    return bb.width / dpi, bb.height / dpi


def _ytick_width(renderer: Any, ax: Axes, dpi: float) -> float:
    """Width of the widest y tick label of ``ax``, inches, from the formatter's strings."""
    if not ax.yaxis.get_tick_params(which="major").get("labelleft", True):
        return 0.0
    lo, hi = sorted(ax.get_ylim())
    locs = [v for v in ax.yaxis.get_majorticklocs() if lo <= v <= hi]
    labels = ax.yaxis.get_major_formatter().format_ticks(locs) if locs else []
    prop = FontProperties(size=matplotlib.rcParams["ytick.labelsize"])
    widest = 0.0
    for text in labels:
        if text:
            w, _, _ = renderer.get_text_width_height_descent(text, prop,
                                                             ismath="$" in text)
            widest = max(widest, w / dpi)
    return widest


def settle_layout(fig: Figure) -> None:
    """Lay out ``fig`` once, from the sizes of its texts and legends (no layout engine).

    The margins are measured on the few texts that set them (titles, the y tick labels of
    the formatter, the legends) and fixed with :meth:`~matplotlib.figure.Figure.subplots_adjust`;
    legends placed by :func:`add_legend` outside the axes (``"right"``, ``"below"``) and
    figure legends at the bottom get the room they need.  Drawing or saving the figure
    then runs no layout pass, which a layout engine repeats at every drawing.
    """
    checks.instance(fig, "fig", Figure)
    renderer = raster_canvas(fig).get_renderer()
    dpi = fig.dpi
    width, height = fig.get_size_inches()
    axes = [a for a in fig.get_axes() if a.get_visible() and a.get_label() != "<colorbar>"]
    if not axes:
        return
    spec = axes[0].get_subplotspec()
    nrows, ncols = spec.get_gridspec().get_geometry() if spec is not None else (1, 1)
    tick_h = matplotlib.rcParams["xtick.labelsize"] * 1.25 / 72.0
    label_h = matplotlib.rcParams["axes.labelsize"] * 1.25 / 72.0
    below_axis = tick_h + label_h + 2 * _GAP  # x tick labels and the x label
    left_need = [_ytick_width(renderer, a, dpi) + (label_h if a.get_ylabel() else 0.0)
                 + 3 * _GAP for a in axes]
    title_h = max(_extent(renderer, a.title, dpi)[1] for a in axes)
    # the y offset texts ("1e-3", set by the formatter in _ytick_width): their titles go above
    lifted = [bool(a.title.get_text()) and bool(a.yaxis.get_major_formatter().get_offset())
              for a in axes]
    if any(lifted):
        title_h += tick_h
    sup = fig.get_suptitle()
    sup_h = _extent(renderer, getattr(fig, "_suptitle", None), dpi)[1] if sup else 0.0
    right = 0.2
    bottom_extra = 0.0
    for a in axes:
        leg = a.get_legend()
        where = getattr(leg, "placement", None)
        w, h = _extent(renderer, leg, dpi)
        if where == "right":
            right = max(right, w + 0.25)
        elif where == "below":
            bottom_extra = max(bottom_extra, h + _GAP)
    fig_legend_h = sum(_extent(renderer, leg, dpi)[1] + _GAP for leg in fig.legends)
    top = (sup_h + 2 * _GAP if sup_h else _GAP) + (title_h + _GAP if title_h else 0.0) + _GAP
    bottom = below_axis + bottom_extra + fig_legend_h + _GAP
    left = left_need[0]
    gap_x = max(left_need) + 0.15
    gap_y = below_axis + title_h + 2 * _GAP
    aw = max(0.5, (width - left - right - (ncols - 1) * gap_x) / ncols)
    ah = max(0.5, (height - top - bottom - (nrows - 1) * gap_y) / nrows)
    fig.subplots_adjust(left=left / width, right=1.0 - right / width, top=1.0 - top / height,
                        bottom=bottom / height, wspace=gap_x / aw, hspace=gap_y / ah)
    for a, lift in zip(axes, lifted, strict=True):
        box = a.get_position()
        if lift:
            a.title.set_y(1.0 + tick_h / (box.height * height))
        tw = _extent(renderer, a.title, dpi)[0]
        if tw > box.width * width and ncols == 1:  # a title wider than its axes: centred
            centre = min(max(0.5 * width, 0.5 * tw + _GAP), width - 0.5 * tw - _GAP)
            a.title.set_x((centre - box.x0 * width) / (box.width * width))
        leg = a.get_legend()
        where = getattr(leg, "placement", None)
        if leg is None or where not in ("right", "below"):
            continue
        if where == "right":
            leg.set_bbox_to_anchor((1.0 + 0.12 / (box.width * width), 1.0),
                                   transform=a.transAxes)
        else:
            leg.set_bbox_to_anchor((0.5, -(below_axis + _GAP) / (box.height * height)),
                                   transform=a.transAxes)
    y = _GAP / height
    for leg in fig.legends:
        leg.set_loc("lower center")
        leg.set_bbox_to_anchor((0.5, y), transform=fig.transFigure)
        y += (_extent(renderer, leg, dpi)[1] + _GAP) / height


def legend_texts(fig: Figure | SubFigure) -> set[str]:
    """The texts of every legend of ``fig`` (axes legends and figure legends)."""
    checks.instance(fig, "fig", (Figure, SubFigure))
    out: set[str] = set()
    legends = list(fig.legends)
    for ax in fig.get_axes():
        leg = ax.get_legend()
        if leg is not None:
            legends.append(leg)
    for leg in legends:
        out.update(t.get_text() for t in leg.get_texts())
    return out


# --------------------------------------------------------------------------- saving
def check_formats(formats: Iterable[str]) -> tuple[str, ...]:
    """The formats, each one of :data:`FORMATS`, without repeats, in the order given.

    Raises
    ------
    ConfigError
        If one is not a known format, or none is given.
    """
    if isinstance(formats, (str, bytes)) or not hasattr(formats, "__iter__"):
        raise ConfigError(f"formats must be a list of figure formats, got {formats!r:.60}")
    out: list[str] = []
    for f in formats:
        if not isinstance(f, str):
            raise ConfigError(f"figure format must be one of {', '.join(FORMATS)}, got "
                              f"{f!r:.60}")
        name = f.lower().lstrip(".")
        if name not in FORMATS:
            raise ConfigError(f"figure format must be one of {', '.join(FORMATS)}, got {f!r}")
        if name not in out:
            out.append(name)
    if not out:
        raise ConfigError("at least one figure format is needed")
    return tuple(out)


def save_figure(
    fig: Figure,
    path: str | Path,
    formats: Iterable[str] = ("png",),
    dpi: float = DPI,
) -> list[Path]:
    """Save ``fig`` as ``path`` with each suffix of ``formats``; returns the paths written.

    The suffix of ``path`` is replaced (``fig3_preimage.png`` with ``("png", "pdf")`` writes
    ``fig3_preimage.png`` and ``fig3_preimage.pdf``).  The files hold no date or version,
    so the same figure gives the same bytes; PNG files are compressed at
    :data:`PNG_COMPRESSION`.

    Parameters
    ----------
    fig : Figure
    path : str or Path
    formats : iterable of {"png", "pdf", "svg"}
    dpi : float
        Resolution of raster output (PNG), dots per inch.

    Raises
    ------
    ConfigError
        For an unknown format or a resolution that is not positive.
    """
    checks.instance(fig, "fig", Figure)
    checks.path(path, "path")
    res = checks.positive(dpi, "dpi")
    base = Path(path)
    written: list[Path] = []
    if type(fig.canvas) is FigureCanvasBase:  # no canvas yet: the one with the shared parser
        Canvas(fig)
    with style_context():
        for fmt in check_formats(formats):
            out = base.with_suffix(f".{fmt}")
            extra: dict[str, Any] = ({"pil_kwargs": {"compress_level": PNG_COMPRESSION}}
                                     if fmt == "png" else {})
            fig.savefig(out, format=fmt, dpi=res, metadata=_METADATA[fmt], **extra)
            written.append(out)
    return written

