"""Figure 11: the non-convex most-robust window on the true preimage, beside the convex one.

Every function takes ``ax=None`` / ``axes=None`` (a new figure is made when omitted) and
returns a dict of the artists it drew.  The preimage shaded behind the windows is a grid
over the result's box computed beforehand (:func:`robustjump.views.box_grid`);
:func:`figure_non_convex` is Figure 11 as every command writes it.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Polygon as MplPolygon
from matplotlib.patches import Rectangle

from robustjump.climbing.preimage import PreimageGrid
from robustjump.core import checks
from robustjump.errors import DimensionError
from robustjump.plots.base import axes_or_new, axes_pair, new_figure, planar_states
from robustjump.plots.region import draw_preimage
from robustjump.plots.style import (
    PLAN_COLOURS,
    THETA0,
    THETADOT0,
    add_legend,
    settle_layout,
    styled,
)

if TYPE_CHECKING:  # pragma: no cover - types only; drawing needs no solver
    from robustjump.core.scp import NonConvexResult
    from robustjump.core.viability import ViabilityResult

__all__ = ["box_background", "draw_window", "draw_non_convex", "figure_non_convex",
           "plot_non_convex"]

_NONCONVEX = PLAN_COLOURS["non_convex"]
_CONVEX = PLAN_COLOURS["most_robust"]


def box_background(grid: PreimageGrid, box: np.ndarray, ax: Axes) -> dict[str, Any]:
    """The preimage of ``grid`` shaded, the ``box`` (rows lower, upper) outlined."""
    out = dict(draw_preimage(grid, ax=ax))
    rect = Rectangle(
        tuple(box[0]), *(box[1] - box[0]), fill=False, ls="--", lw=0.8, ec="0.35",
        label="neighbourhood box",
    )
    ax.add_patch(rect)
    out["box"] = rect
    pad = 0.03 * (box[1] - box[0])
    ax.set_xlim(box[0, 0] - pad[0], box[1, 0] + pad[0])
    ax.set_ylim(box[0, 1] - pad[1], box[1, 1] + pad[1])
    return out


def draw_window(
    states: Any, ax: Axes | None = None, *, color: str = _NONCONVEX,
    label: str | None = None, **kw: Any,
) -> dict[str, Any]:
    """Draw a window's states (line, markers, first state circled)."""
    if ax is not None:
        checks.instance(ax, "ax", Axes)
    s = planar_states(states, flat=True)
    if not s.shape[0]:
        raise DimensionError("states must hold at least one state")
    ax = axes_or_new(ax)
    style: dict[str, Any] = {"lw": 1.6, "marker": ".", "ms": 4}
    style.update(kw)
    (line,) = ax.plot(s[:, 0], s[:, 1], color=color, label=label, **style)
    start = ax.plot(s[0, 0], s[0, 1], "o", mfc="none", mec=color, ms=8,
                    label="_window start")[0]
    return {"line": line, "start": start}


def draw_non_convex(
    grid: PreimageGrid,
    result: NonConvexResult,
    ax: Axes | None = None,
    *,
    convex_states: Any = None,
    polytope: Any = None,
    viability: ViabilityResult | None = None,
    legend: bool = True,
) -> dict[str, Any]:
    """One panel: the non-convex window on the true preimage, the convex one overlaid.

    Parameters
    ----------
    grid : PreimageGrid
        The goal preimage over ``result.box``.
    result : NonConvexResult
        The non-convex window (its ``box`` sets the view).
    ax : matplotlib Axes, optional
    convex_states : array_like, shape (M + 1, 2), optional
        States of the convex most-robust window, drawn for comparison.
    polytope : Polytope, optional
        The convex subset (anything with ``vertices()``), outlined.
    viability : ViabilityResult, optional
        Grid bound: the cells where its longest windows start are marked.
    legend : bool
        Add a legend.

    Returns
    -------
    dict
        ``"preimage"``, ``"box"``, ``"non_convex"``, and ``"convex"``, ``"subset"``,
        ``"bound_cells"``, ``"legend"`` when drawn.
    """
    checks.instance(grid, "grid", PreimageGrid)
    if ax is not None:
        checks.instance(ax, "ax", Axes)
    ax = axes_or_new(ax)
    box = np.asarray(result.box, float)
    out = box_background(grid, box, ax)
    if polytope is not None:
        patch = MplPolygon(
            np.asarray(polytope.vertices(), float), closed=True, fill=False, lw=1.0,
            ec=_CONVEX, ls=":", label="convex subset",
        )
        ax.add_patch(patch)
        out["subset"] = patch
    if convex_states is not None:
        n = np.asarray(convex_states).shape[0] - 1
        out["convex"] = draw_window(
            convex_states, ax, color=_CONVEX, alpha=0.7,
            label=f"convex most robust ({n} steps)",
        )
    if viability is not None and len(viability.final_cells):
        c = np.asarray(viability.final_cells, float)
        out["bound_cells"] = ax.plot(
            c[:, 0], c[:, 1], "s", color="k", ms=2.5,
            label=f"grid bound: {viability.bound_steps}-step starts",
        )[0]
    out["non_convex"] = draw_window(
        result.states, ax, color=_NONCONVEX,
        label=f"non-convex SCP ({result.window_steps} steps, "
        f"{result.time_in_preimage:.3f} s in preimage)",
    )
    ax.set_xlabel(THETA0)
    ax.set_ylabel(THETADOT0)
    if legend:
        out["legend"] = add_legend(ax, where="below", ncols=2)
    return out


def plot_non_convex(
    grid: PreimageGrid,
    result: NonConvexResult,
    *,
    convex_states: Any = None,
    polytope: Any = None,
    viability: ViabilityResult | None = None,
    axes: Sequence[Axes] | None = None,
) -> dict[str, Any]:
    """Figure 11: two panels, the convex window in its subset and the non-convex window.

    Left: the convex most-robust window with the convex subset on the true preimage.
    Right: the non-convex window on the true preimage, with the convex window faint and
    the grid bound's start cells.  The titles state the window lengths, the time in the
    preimage and the ratios to the convex window and to the bound.

    Parameters
    ----------
    grid, result, convex_states, polytope, viability
        See :func:`draw_non_convex`.
    axes : sequence of two Axes, optional
        Where to draw; a new 1 x 2 figure when omitted.

    Returns
    -------
    dict
        ``"figure"``, ``"left"`` and ``"right"`` (the dicts of the two panels).
    """
    checks.instance(grid, "grid", PreimageGrid)
    if axes is None:
        axes = new_figure((12.0, 6.0), layout="constrained").subplots(1, 2, sharex=True,
                                                                       sharey=True)
    fig, left_ax, right_ax = axes_pair(axes)
    box = np.asarray(result.box, float)
    left = box_background(grid, box, left_ax)
    if polytope is not None:
        patch = MplPolygon(
            np.asarray(polytope.vertices(), float), closed=True, fill=False, lw=1.2,
            ec=_CONVEX, label="convex subset",
        )
        left_ax.add_patch(patch)
        left["subset"] = patch
    title_left = "convex subset"
    if convex_states is not None:
        n = np.asarray(convex_states).shape[0] - 1
        left["convex"] = draw_window(
            convex_states, left_ax, color=_CONVEX, label=f"convex most robust ({n} steps)"
        )
        title_left = f"convex subset: {n} steps ({n * result.dt:.2f} s)"
    left_ax.set_xlabel(THETA0)
    left_ax.set_ylabel(THETADOT0)
    left["legend"] = add_legend(left_ax, where="below", ncols=2)
    left_ax.set_title(title_left, fontsize=10)

    right = draw_non_convex(
        grid, result, right_ax, convex_states=convex_states, polytope=None,
        viability=viability,
    )
    parts = [f"curved preimage: {result.window_steps} steps ({result.window_s:.2f} s)"]
    if convex_states is not None:
        n = np.asarray(convex_states).shape[0] - 1
        if n > 0:
            parts.append(f"{result.window_steps / n:.2f}x convex")
    if viability is not None and viability.bound_steps > 0:
        parts.append(f"{100.0 * result.window_steps / viability.bound_steps:.0f}% of bound")
    right_ax.set_title(", ".join(parts), fontsize=10)
    return {"figure": fig, "left": left, "right": right}


@styled
def figure_non_convex(
    grid: PreimageGrid,
    result: NonConvexResult,
    *,
    convex_states: Any = None,
    polytope: Any = None,
    viability: ViabilityResult | None = None,
) -> Figure:
    """Figure 11: :func:`plot_non_convex` on a figure of its own, with its title.

    Parameters
    ----------
    grid, result, convex_states, polytope, viability
        See :func:`draw_non_convex`.

    Returns
    -------
    Figure
    """
    checks.instance(grid, "grid", PreimageGrid)
    fig = new_figure((12.0, 6.0))
    axes = fig.subplots(1, 2, sharex=True, sharey=True)
    plot_non_convex(grid, result, convex_states=convex_states, polytope=polytope,
                    viability=viability, axes=axes)
    fig.suptitle("Non-convex most-robust window on the true goal preimage, beside the convex "
                 "one")
    settle_layout(fig)
    return fig
