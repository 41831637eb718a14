"""The certified convex subset drawn over the goal preimage near the nominal state.

This is the background of Figures 4, 5 and 8.  Every function takes ``ax=None`` (a new
figure is made when omitted) and returns a dict of the artists it drew.  The preimage
behind the subset is a grid computed beforehand (:func:`robustjump.views.subset_grid`,
:func:`robustjump.views.box_grid`).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.patches import Polygon as MplPolygon

from robustjump.climbing.preimage import PreimageGrid
from robustjump.core.polytope import Polytope
from robustjump.core.subset import ConvexSubsetResult
from robustjump.plots.base import axes_or_new, point
from robustjump.plots.preimage import plot_preimage
from robustjump.plots.style import THETA0, THETADOT0, add_legend

__all__ = ["draw_preimage", "plot_subset"]


def draw_preimage(grid: PreimageGrid, ax: Axes | None = None) -> dict[str, Any]:
    """Shade the goal preimage of ``grid`` (a zoomed background) and label the axes.

    Returns
    -------
    dict
        ``"preimage"``: what :func:`robustjump.plots.preimage.plot_preimage` returns.
    """
    ax = axes_or_new(ax)
    drawn = plot_preimage(grid, ax=ax)
    return {"preimage": drawn}


def _patch(V: np.ndarray, **kw: Any) -> MplPolygon:
    return MplPolygon(np.asarray(V, float), closed=True, **kw)


def plot_subset(
    subset: ConvexSubsetResult | Polytope,
    grid: PreimageGrid,
    ax: Axes | None = None,
    *,
    candidates: bool = True,
    window_states: Any = None,
    dt: float | None = None,
    legend: bool = True,
) -> dict[str, Any]:
    """Draw a convex subset over the goal preimage near the nominal state.

    Parameters
    ----------
    subset : ConvexSubsetResult or Polytope
        A result of :func:`robustjump.core.subset.convex_subset` /
        :func:`~robustjump.core.subset.user_subset` (its chosen polytope, the other certified
        candidates, the nominal state, the window and certified margin in the legend), or
        a bare 2-D polytope.
    grid : PreimageGrid
        The goal preimage over the view (its extent is the view), e.g.
        :func:`robustjump.views.subset_grid`.
    ax : matplotlib Axes, optional
    candidates : bool
        Also outline the result's other candidates (certified, or dominated: not
        certified because they could not beat the chosen one).
    window_states : array_like, shape (steps + 1, 2), optional
        A window to overlay, e.g. the ``states`` of the most-robust solution.
    dt : float, optional
        Its step, s, for the label (default the result's ``dt``).
    legend : bool
        Add a legend.

    Returns
    -------
    dict
        ``"preimage"`` (and ``"preimage_edge"``), ``"subset"``, ``"candidates"`` (list),
        ``"window"`` and ``"nominal"`` when drawn, ``"legend"``.
    """
    ax = axes_or_new(ax)
    out: dict[str, Any] = {}
    nominal = None
    if isinstance(subset, ConvexSubsetResult):
        poly = subset.polytope
        nominal = np.asarray(subset.nominal, float)
    else:
        poly = subset
    out.update(draw_preimage(grid, ax=ax))

    out["candidates"] = []
    if isinstance(subset, ConvexSubsetResult) and candidates:
        first = True
        for i, cand in enumerate(subset.candidates):
            if i == subset.chosen or cand.get("status") not in ("ok", "dominated"):
                continue
            if cand.get("F") is None:
                continue
            if cand.get("same_as") is not None:
                continue
            Vc = Polytope(np.asarray(cand["F"]), np.asarray(cand["g"])).vertices()
            patch = _patch(Vc, fill=False, ec="tab:blue", lw=0.6, alpha=0.5,
                           label="other IRIS candidates" if first else None)
            first = False
            ax.add_patch(patch)
            out["candidates"].append(patch)

    if isinstance(subset, ConvexSubsetResult):
        label = (f"chosen subset: window {subset.window_steps} steps = {subset.window_s:.2f} s, "
                 f"area {poly.area():.3f}")
    else:
        label = f"convex subset, area {poly.area():.3f}"
    patch = _patch(poly.vertices(), fill=True, fc="tab:orange", alpha=0.45, ec="tab:red",
                   lw=1.6, label=label)
    ax.add_patch(patch)
    out["subset"] = patch
    if window_states is not None:
        X = np.asarray(window_states, float)
        step = dt if dt is not None else getattr(subset, "dt", None)
        label = f"most-robust window, {X.shape[0] - 1} steps"
        if step is not None:
            label += f" = {(X.shape[0] - 1) * step:.2f} s"
        out["window"] = ax.plot(X[:, 0], X[:, 1], ".-", color="tab:green", ms=4, lw=1.0,
                                label=label)[0]
    if nominal is not None:
        out["nominal"] = ax.plot(*point(nominal), "k*", ms=10, label="nominal detach state")[0]
    ax.set_xlim(grid.theta0[0], grid.theta0[-1])
    ax.set_ylim(grid.thetadot0[0], grid.thetadot0[-1])
    ax.set_xlabel(THETA0)
    ax.set_ylabel(THETADOT0)
    if legend:
        out["legend"] = add_legend(ax, where="right")
    return out
