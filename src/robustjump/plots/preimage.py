"""Figure 3: the goal preimage in the plane of detach states (also the figures' backgrounds).

A zoomed background is the same drawing of a grid over a smaller box
(:func:`robustjump.views.box_grid`).  :func:`figure_preimage` is Figure 3 as every command
writes it.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure
from numpy.typing import ArrayLike

from robustjump.climbing.preimage import PreimageGrid
from robustjump.errors import ConfigError, DimensionError
from robustjump.plots.base import axes_or_new, new_figure
from robustjump.plots.style import THETA0, THETADOT0, add_legend, settle_layout, styled

__all__ = ["figure_preimage", "plot_preimage"]

FILL = "0.72"
EDGE = "0.35"
CENTRE = "0.15"


def plot_preimage(
    grid: PreimageGrid,
    ax: Axes | None = None,
    nominal: ArrayLike | None = None,
    *,
    curves: Sequence[np.ndarray] | None = None,
    fill_color: str = FILL,
    edge_color: str = EDGE,
    curve_color: str = CENTRE,
    curve_width: float = 1.0,
    labels: bool = True,
) -> dict[str, Any]:
    """Shade the goal preimage of a :class:`~robustjump.climbing.preimage.PreimageGrid`.

    The region ``distance <= catch_radius`` is filled (``contourf`` of the exact distance
    field at the catch radius, labelled for the legend) and outlined.  Parts of the region
    thinner than the grid spacing (the fast-spinning bands) would come out dotted; the traced
    epsilon = 0 centre curves (:func:`robustjump.climbing.centre.centre_curve`), drawn as
    lines ``curve_width`` points wide, keep them continuous.

    Parameters
    ----------
    grid : PreimageGrid
    ax : matplotlib Axes, optional
    nominal : (float, float), optional
        Nominal detach state to mark.
    curves : list of (k, 2) arrays, optional
        Centre-curve polylines to draw.
    labels : bool
        Label the axes.

    Returns
    -------
    dict
        ``ax``, ``fill`` and ``edge`` (contour sets, ``None`` when the grid holds no
        preimage state), ``curves`` (LineCollection or ``None``), ``nominal`` (Line2D or
        ``None``), ``legend_handles`` (artists to pass to ``ax.legend(handles=...)``),
        ``grid`` (the grid drawn).
    """
    if not isinstance(grid, PreimageGrid):
        raise ConfigError(f"grid must be a PreimageGrid, got {type(grid).__name__}")
    ax = axes_or_new(ax, (7.0, 5.0), layout="constrained")
    eps = grid.catch_radius
    X, Y = grid.theta0, grid.thetadot0
    D = grid.distance.T  # contour wants (rows = thetadot0, cols = theta0)
    fill = edge = None
    if np.any(grid.inside):
        fill = ax.contourf(X, Y, D, levels=[-1.0, eps], colors=[fill_color])
        fill.set_label(rf"goal preimage (catch distance $\leq$ {eps:g} m)")
        fill.legend_edgecolor = edge_color  # type: ignore[attr-defined]
        if D.min() < eps < D.max():
            edge = ax.contour(X, Y, D, levels=[eps], colors=[edge_color], linewidths=0.6)
    lines = None
    if curves:
        segs = [np.asarray(c, float) for c in curves if len(c) >= 2]
        for c in segs:
            if c.ndim != 2 or c.shape[1] != 2:
                raise DimensionError(f"each curve must have shape (k, 2), got {c.shape}")
        if segs:
            lines = LineCollection(segs, colors=curve_color, linewidths=curve_width,
                                   capstyle="round", joinstyle="round",
                                   label=r"centre curve ($\varepsilon$ = 0)")
            ax.add_collection(lines)
    mark = None
    if nominal is not None:
        x = np.asarray(nominal, float).reshape(-1)
        if x.shape != (2,):
            raise DimensionError(f"nominal must have shape (2,), got {x.shape}")
        (mark,) = ax.plot(x[0], x[1], marker="o", ms=6, mfc="tab:red", mec="k", ls="none",
                          zorder=5, label=f"nominal ({x[0]:.3f}, {x[1]:.3f})")
    ax.set_xlim(X[0], X[-1])
    ax.set_ylim(Y[0], Y[-1])
    handles = [a for a in (fill, lines, mark) if a is not None]
    if labels:
        ax.set_xlabel(THETA0)
        ax.set_ylabel(THETADOT0)
    return {"ax": ax, "fill": fill, "edge": edge, "curves": lines, "nominal": mark,
            "legend_handles": handles, "grid": grid}


@styled
def figure_preimage(
    grid: PreimageGrid,
    *,
    nominal: ArrayLike | None = None,
    curves: Sequence[np.ndarray] | None = None,
    peg: ArrayLike | None = None,
    catch_end: int | None = None,
) -> Figure:
    """Figure 3: the goal preimage over the grid's window, its centre curve and the nominal.

    Parameters
    ----------
    grid : PreimageGrid
        The exact catch distance over the window.
    nominal : array_like, shape (2,), optional
        The nominal detach state, marked.
    curves : list of (k, 2) arrays, optional
        The epsilon = 0 centre curve (:func:`robustjump.climbing.centre.centre_curve`).
    peg : array_like, shape (2,), optional
        Peg B relative to peg A, m (in the title).
    catch_end : int, optional
        The catching end (in the title).

    Returns
    -------
    Figure
    """
    fig = new_figure((8.0, 5.0))
    ax = fig.subplots()
    drawn = plot_preimage(grid, ax=ax, nominal=nominal, curves=curves)
    where = []
    if peg is not None:
        p = np.asarray(peg, float).reshape(-1)
        where.append(f"peg B at ({p[0]:g}, {p[1]:g}) m")
    where.append(rf"$\varepsilon$ = {grid.catch_radius:g} m")
    if catch_end is not None:
        where.append(f"end {catch_end} catches")
    ax.set_title("Goal preimage: the detach states whose free flight catches peg B\n"
                 f"({', '.join(where)})")
    add_legend(ax, where="below", ncols=3, handles=drawn["legend_handles"])
    settle_layout(fig)
    return fig
