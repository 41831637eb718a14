"""Figures of a route across a field of pegs: the candidate jumps, the routes, the traverse.

* :func:`figure_route_field` -- the pegs, every candidate jump coloured by its catch
  probability, the three routes;
* :func:`figure_route_jumps` -- the probability of missing each jump along each route, on
  a log axis with its interval;
* :func:`animate_traverse` / :func:`write_route_animation` -- ``route.gif`` (and MP4).

They draw results (:class:`~robustjump.routes.jump.JumpResult`,
:class:`~robustjump.routes.search.Route`) and the frames of
:func:`robustjump.routes.frames.traverse_frames`; nothing here simulates.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib import animation
from matplotlib.artist import Artist
from matplotlib.axes import Axes
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from robustjump.core import checks
from robustjump.plots.animation import frame_canvas, save_animation
from robustjump.plots.base import axes_or_new, new_figure
from robustjump.plots.clock import add_clock
from robustjump.plots.style import (
    axis_label,
    figure_legend,
    fixed_layout,
    legend_height,
    style_context,
    styled,
)
from robustjump.plots.validation import failure_axis, plot_failure
from robustjump.routes.config import Field
from robustjump.routes.frames import TraverseFrames
from robustjump.routes.jump import JumpResult
from robustjump.routes.search import Route

__all__ = ["ROUTE_STYLES", "animate_traverse", "figure_route_field", "figure_route_jumps",
           "plot_route_field", "write_route_animation", "write_traverse_gif"]

#: Colour and line style of each route, by position in the list drawn.
ROUTE_STYLES = (("tab:red", "-"), ("tab:blue", "--"), ("tab:gray", ":"))

_ROUTE_NAMES = {"most_robust": "most robust", "fewest_jumps": "fewest jumps",
                "arbitrary_plans": "arbitrary plans"}


def route_name(route: Route) -> str:
    """How the figures name a route."""
    return _ROUTE_NAMES.get(route.name, route.name.replace("_", " "))


def _route_label(route: Route) -> str:
    return (f"{route_name(route)}: {route.jumps} jumps, P = {route.probability:.3f} "
            f"[{route.ci_low:.3f}, {route.ci_high:.3f}]")


def _peg_marks(ax: Axes, field: Field) -> list[Any]:
    (pegs,) = ax.plot(field.pegs[:, 0], field.pegs[:, 1], "o", color="k", ms=3.5, ls="none",
                      label=f"pegs ({field.size})")
    marks = [pegs]
    for name, i, marker in (("start", field.start, "s"), ("goal", field.goal, "*")):
        (m,) = ax.plot(*field.pegs[i], marker, color="k", mfc="gold", ms=10 if marker == "*"
                       else 7, ls="none", zorder=5, label=f"{name} peg")
        ax.annotate(name, field.pegs[i], xytext=(5, 6), textcoords="offset points",
                    fontweight="bold")
        marks.append(m)
    return marks


def plot_route_field(field: Field, results: Sequence[JumpResult], routes: Sequence[Route],
                     ax: Axes | None = None) -> dict[str, Any]:
    """The pegs, every candidate jump coloured by its robust catch probability, the routes.

    Parameters
    ----------
    field : Field
    results : sequence of JumpResult
    routes : sequence of Route
        Drawn thick, in the colours of :data:`ROUTE_STYLES`.
    ax : Axes, optional

    Returns
    -------
    dict
        ``"jumps"`` (the LineCollection, ``None`` when no jump can be caught),
        ``"routes"`` and ``"pegs"`` (lists of Line2D), ``"handles"`` (the legend entries).
    """
    routes = checks.instances(routes, "routes", Route)
    results = checks.instances(results, "results", JumpResult)
    checks.instance(field, "field", Field)
    if ax is not None:
        checks.instance(ax, "ax", Axes)
    ax = axes_or_new(ax, figsize=(10.0, 5.0))
    table = {(r.offset[0], r.offset[1], r.end): r for r in results}
    segs, probs = [], []
    for i in range(field.size):
        for j in range(field.size):
            if i == j:
                continue
            dx, dy = field.offset(i, j)
            p = max((table[(dx, dy, e)].probability() for e in (1, 2)
                     if (dx, dy, e) in table), default=None)
            if p is not None and p > 0:
                segs.append([field.pegs[i], field.pegs[j]])
                probs.append(p)
    lc = None
    if segs:
        order = np.argsort(probs, kind="stable")
        lc = LineCollection([np.asarray(segs[k]) for k in order], cmap="viridis",
                            linewidths=0.5, alpha=0.45,
                            label="candidate jump (colour: its catch probability)")
        lc.set_array(np.asarray(probs)[order])
        lc.set_clim(0.0, 1.0)
        ax.add_collection(lc)
    lines = []
    for k, r in enumerate(routes):
        colour, style = ROUTE_STYLES[k % len(ROUTE_STYLES)]
        xy = field.pegs[list(r.pegs)]
        (line,) = ax.plot(xy[:, 0], xy[:, 1], ls=style, color=colour, lw=2.2,
                          label=_route_label(r))
        lines.append(line)
    pegs = _peg_marks(ax, field)
    ax.set_aspect("equal")
    lo, hi = field.pegs.min(axis=0) - 0.6, field.pegs.max(axis=0) + 0.6
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_xlabel(axis_label("x", "m"))
    ax.set_ylabel(axis_label("y", "m"))
    key = None
    if lc is not None:  # the legend key of the jumps: a line in the colour of a likely catch
        key = Line2D([], [], color=lc.cmap(0.85), lw=1.5, label=lc.get_label())
    handles = [h for h in (key, *lines, *pegs) if h is not None]
    return {"jumps": lc, "routes": lines, "pegs": pegs, "handles": handles}


@styled
def figure_route_field(field: Field, results: Sequence[JumpResult],
                       routes: Sequence[Route]) -> Figure:
    """The field, its candidate jumps by catch probability, and the routes compared.

    Parameters
    ----------
    field : Field
    results : sequence of JumpResult
    routes : sequence of Route

    Returns
    -------
    Figure
    """
    routes = checks.instances(routes, "routes", Route)
    results = checks.instances(results, "results", JumpResult)
    checks.instance(field, "field", Field)
    span = field.pegs.max(axis=0) - field.pegs.min(axis=0) + 1.2
    width = 10.0
    height = float(np.clip(width * span[1] / span[0], 2.5, 7.0))
    entries = 4 + len(routes)
    below = 0.5 + legend_height(entries, 2)
    fig = new_figure((width + 2.0, height + 0.8 + below))
    fixed_layout(fig, left=0.7, right=1.3, top=0.7, bottom=0.45 + below)
    ax = fig.subplots()
    drawn = plot_route_field(field, results, routes, ax=ax)
    if drawn["jumps"] is not None:
        bar = fig.colorbar(drawn["jumps"], ax=ax, fraction=0.04, pad=0.02)
        bar.set_label(axis_label("catch probability of the jump (robust plan)", None))
    ax.set_title(f"Routes across a field of {field.size} pegs: every candidate jump by its "
                 "catch probability, and the three routes compared")
    figure_legend(fig, drawn["handles"], ncols=2)
    return fig


@styled
def figure_route_jumps(routes: Sequence[Route], results: Sequence[JumpResult]) -> Figure:
    """The probability of missing each jump along each route, on a log axis.

    Each route's jumps use the plans it flies (robust or arbitrary); the bands are the
    jumps' confidence intervals, the dotted line the resolution of the sample count.

    Parameters
    ----------
    routes : sequence of Route
    results : sequence of JumpResult

    Returns
    -------
    Figure
    """
    routes = checks.instances(routes, "routes", Route)
    results = checks.instances(results, "results", JumpResult)
    by_key = {r.key: r for r in results}
    fig = new_figure((11.0, 4.8))
    fixed_layout(fig, left=0.95, right=4.3, top=0.55, bottom=0.6)
    ax = fig.subplots()
    rows = []
    for r in routes:
        outs = [getattr(by_key[k], "robust" if r.kind == "robust" else "arbitrary", None)
                if k in by_key else None for k in r.keys]
        rows.append((r, outs))
    samples = max((o.samples for _, outs in rows for o in outs if o is not None), default=1)
    res = failure_axis(ax, samples)
    handles: list[Any] = []
    most = 1
    for k, (r, outs) in enumerate(rows):
        colour, style = ROUTE_STYLES[k % len(ROUTE_STYLES)]
        x = np.arange(1, len(r.probabilities) + 1)
        most = max(most, int(x.size))
        lo = [o.ci_low if o is not None else p for o, p in zip(outs, r.probabilities,
                                                                strict=True)]
        hi = [o.ci_high if o is not None else p for o, p in zip(outs, r.probabilities,
                                                                 strict=True)]
        curve = {"success_rate": list(r.probabilities), "ci_low": lo, "ci_high": hi}
        drawn = plot_failure(ax, x.tolist(), curve, samples, colour=colour, ls=style,
                             label=_route_label(r))
        handles.append(drawn["line"])
    zero = Line2D([], [], ls="none", marker="v", ms=6, mfc="white", mec="k",
                  label=f"no failure in {samples} samples (on the floor)")
    band = Line2D([], [], color="0.6", lw=6, alpha=0.4, label="95 % confidence interval")
    handles += [res, zero, band]
    ax.set_xlim(0.5, most + 0.5)
    ax.set_xlabel(axis_label("jump along the route", None))
    ax.set_ylabel(axis_label("probability of missing the jump 1 − p", "%"))
    ax.set_title("Probability of missing each jump along each route (Monte Carlo)")
    ax.legend(handles, [h.get_label() for h in handles], loc="upper left",
              bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0)
    return fig


# --------------------------------------------------------------------------- animation
def animate_traverse(field: Field, frames: TraverseFrames, route: Route, *,
                     picks: Sequence[int] | None = None, size: tuple[float, float] = (12.0, 7.2),
                     dpi: float = 100.0) -> tuple[Figure, animation.FuncAnimation]:
    """The figure and the animation of a traverse (:func:`write_route_animation` saves it).

    Parameters
    ----------
    field : Field
    frames : TraverseFrames
    route : Route
    picks : sequence of int, optional
        The frames drawn (default: all).
    size : (float, float)
        Figure size, inches.
    dpi : float

    Returns
    -------
    (Figure, FuncAnimation)
    """
    checks.instance(field, "field", Field)
    checks.instance(frames, "frames", TraverseFrames)
    checks.instance(route, "route", Route)
    with style_context():
        return _animate(field, frames, route, picks, size, dpi)


def _animate(field: Field, frames: TraverseFrames, route: Route, picks: Sequence[int] | None,
             size: tuple[float, float], dpi: float) -> tuple[Figure, animation.FuncAnimation]:
    fig = new_figure(size, dpi=dpi)
    frame_canvas(fig)
    fixed_layout(fig, left=0.8, right=0.3, top=0.6, bottom=0.55 + legend_height(6, 3))
    ax = fig.subplots()
    (pegs,) = ax.plot(field.pegs[:, 0], field.pegs[:, 1], "o", color="0.45", ms=4, ls="none",
                      label="pegs")
    xy = field.pegs[list(route.pegs)]
    (path,) = ax.plot(xy[:, 0], xy[:, 1], "-", color="tab:red", lw=1.0, alpha=0.5,
                      label=f"route: {_route_label(route)}")
    handles: list[Any] = [pegs, path]
    for name, i, marker in (("start", field.start, "s"), ("goal", field.goal, "*")):
        (m,) = ax.plot(*field.pegs[i], marker, color="k", mfc="gold",
                       ms=11 if marker == "*" else 8, ls="none", zorder=5,
                       label=f"{name} peg")
        ax.annotate(name, field.pegs[i], xytext=(6, 7), textcoords="offset points",
                    fontweight="bold")
        handles.append(m)
    pts = np.concatenate([field.pegs, frames.p1, frames.p2])
    lo, hi = pts.min(axis=0) - 0.5, pts.max(axis=0) + 0.5
    ax.set_aspect("equal")
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_xlabel(axis_label("x", "m"))
    ax.set_ylabel(axis_label("y", "m"))
    (bar,) = ax.plot([], [], "-", color="0.2", lw=3, solid_capstyle="round", animated=True,
                     label="bar")
    (ends,) = ax.plot([], [], "o", color="tab:red", mec="k", ms=6, animated=True,
                      label="ends of the bar")
    handles += [bar, ends]
    ax.set_title(f"Traverse of the {route_name(route)} route: {route.jumps} jumps, swing "
                 "and free flight (damping after each catch not drawn)")
    figure_legend(fig, handles, ncols=3)
    clock = add_clock(ax, columns=24)
    moving: list[Artist] = [bar, ends, clock.image]

    def update(i: int) -> list[Artist]:
        a, b = frames.p1[i], frames.p2[i]
        bar.set_data([a[0], b[0]], [a[1], b[1]])
        ends.set_data([a[0], b[0]], [a[1], b[1]])
        clock.set_text(f"t = {frames.t[i]:6.2f} s\njump {frames.jump[i] + 1} of "
                       f"{route.jumps}: {frames.phase[i]}")
        return moving

    chosen = list(range(int(frames.t.size))) if picks is None else [int(i) for i in picks]
    anim = animation.FuncAnimation(fig, update, frames=chosen, blit=False, repeat=False)
    return fig, anim


def write_route_animation(path: str | Path, field: Field, frames: TraverseFrames,
                          route: Route, *, fps: int = 8, dpi: float = 100.0,
                          max_frames: int = 150, mp4: bool = True) -> list[Path]:
    """Write ``route.gif`` (Pillow writer) and, with ffmpeg, the MP4 beside it.

    Parameters
    ----------
    path : str or Path
        The GIF; the MP4 gets the suffix ``.mp4``.
    field : Field
    frames : TraverseFrames
    route : Route
    fps : int
        Frames per second.
    dpi : float
        Pixels per inch (the figure is 12 x 7.2 inches: 1200 x 720 pixels at 100).
    max_frames : int
        At most this many frames, evenly spaced over ``frames``.
    mp4 : bool
        Also write the MP4 when ffmpeg is installed.

    Returns
    -------
    list of Path
        The files written.
    """
    checks.path(path, "path")
    checks.instance(field, "field", Field)
    checks.instance(frames, "frames", TraverseFrames)
    checks.instance(route, "route", Route)
    size = int(frames.t.size)
    picks = [int(i) for i in np.unique(np.linspace(0, size - 1, min(size, max_frames))
                                       .round().astype(int))]
    return save_animation(lambda: _animate(field, frames, route, picks, (12.0, 7.2), dpi)[1],
                          Path(path), fps, dpi, mp4)


def write_traverse_gif(path: str | Path, field: Field, frames: TraverseFrames, route: Route,
                       *, fps: int = 8, max_frames: int = 150) -> int:
    """Write the GIF of a traverse (:func:`write_route_animation` without MP4).

    Returns
    -------
    int
        The number of frames.
    """
    checks.path(path, "path")
    checks.instance(field, "field", Field)
    checks.instance(frames, "frames", TraverseFrames)
    checks.instance(route, "route", Route)
    write_route_animation(path, field, frames, route, fps=fps, max_frames=max_frames,
                          mp4=False)
    size = int(frames.t.size)
    return int(np.unique(np.linspace(0, size - 1, min(size, max_frames)).round()).size)
