"""Figures of a route across a field of pegs: the candidate jumps, the routes, the traverse."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.artist import Artist
from matplotlib.axes import Axes
from matplotlib.collections import LineCollection

from robustjump.plots.base import axes_or_new, new_figure
from robustjump.routes.config import Field
from robustjump.routes.frames import TraverseFrames
from robustjump.routes.jump import JumpResult
from robustjump.routes.search import Route

__all__ = ["plot_route_field", "write_traverse_gif"]

#: Colour and line style of each route, by position in the list drawn.
ROUTE_STYLES = (("tab:red", "-"), ("tab:blue", "--"), ("tab:orange", ":"))


def plot_route_field(field: Field, results: Sequence[JumpResult], routes: Sequence[Route],
                     ax: Axes | None = None) -> Axes:
    """The pegs, every candidate jump coloured by its robust catch probability, the routes.

    Parameters
    ----------
    field : Field
    results : sequence of JumpResult
    routes : sequence of Route
        Drawn thick, in the colours of :data:`ROUTE_STYLES`.
    ax : Axes, optional
    """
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
    if segs:
        order = np.argsort(probs)
        lc = LineCollection([np.asarray(segs[k]) for k in order], cmap="viridis",
                            linewidths=0.4, alpha=0.35)
        lc.set_array(np.asarray(probs)[order])
        lc.set_clim(0.0, 1.0)
        ax.add_collection(lc)
        ax.figure.colorbar(lc, ax=ax, label="catch probability of the jump (robust plan)")
    for k, r in enumerate(routes):
        colour, style = ROUTE_STYLES[k % len(ROUTE_STYLES)]
        xy = field.pegs[list(r.pegs)]
        ax.plot(xy[:, 0], xy[:, 1], style, color=colour, lw=2.2,
                label=f"{r.name}: {r.jumps} jumps, P = {r.probability:.3f} "
                f"[{r.ci_low:.3f}, {r.ci_high:.3f}]")
    ax.plot(field.pegs[:, 0], field.pegs[:, 1], "o", color="k", ms=3.5)
    for name, i in (("start", field.start), ("goal", field.goal)):
        ax.annotate(name, field.pegs[i], xytext=(4, 6), textcoords="offset points")
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.15), fontsize=8)
    ax.autoscale_view()
    return ax


def write_traverse_gif(path: str | Path, field: Field, frames: TraverseFrames, route: Route,
                       *, fps: int = 8, dpi: int = 60, max_frames: int = 150) -> int:
    """Animate the traverse (matplotlib.animation with the Pillow writer); returns the frames.

    Parameters
    ----------
    path : str or Path
    field : Field
    frames : TraverseFrames
    route : Route
    fps, dpi : int
    max_frames : int
        At most this many frames, evenly spaced over ``frames``.
    """
    from matplotlib.animation import FuncAnimation, PillowWriter

    fig = new_figure(figsize=(7.0, 3.5))
    ax = fig.subplots()
    ax.plot(field.pegs[:, 0], field.pegs[:, 1], "o", color="0.5", ms=3)
    xy = field.pegs[list(route.pegs)]
    ax.plot(xy[:, 0], xy[:, 1], "-", color="tab:red", lw=0.8, alpha=0.5)
    pts = np.concatenate([field.pegs, frames.p1, frames.p2])
    lo, hi = pts.min(axis=0) - 0.5, pts.max(axis=0) + 0.5
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    (bar,) = ax.plot([], [], "-", color="k", lw=2.5)
    (ends,) = ax.plot([], [], "o", color="tab:red", ms=5)
    title = ax.set_title("")

    def draw(i: int) -> tuple[Artist, ...]:
        a, b = frames.p1[i], frames.p2[i]
        bar.set_data([a[0], b[0]], [a[1], b[1]])
        ends.set_data([a[0], b[0]], [a[1], b[1]])
        title.set_text(f"{route.name}: jump {frames.jump[i] + 1} of {route.jumps}, "
                       f"{frames.phase[i]}, t = {frames.t[i]:.1f} s")
        return bar, ends, title

    size = int(frames.t.size)
    picks = np.unique(np.linspace(0, size - 1, min(size, max_frames)).round().astype(int))
    anim = FuncAnimation(fig, draw, frames=[int(i) for i in picks], blit=False)
    anim.save(str(path), writer=PillowWriter(fps=fps), dpi=dpi)
    return int(picks.size)
