"""The certified convex subset drawn over the goal preimage near the nominal state.

This is the background of Figures 4, 5 and 8.  Every function takes ``ax=None`` (a new
figure is made when omitted) and returns a dict of the artists it drew.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Polygon as MplPolygon  # noqa: E402

if TYPE_CHECKING:  # pragma: no cover
    from robustjump.climbing.robot import ClimbingRobot
    from robustjump.core.polytope import Polytope
    from robustjump.core.region import ConvexSubsetResult

__all__ = ["draw_preimage", "plot_subset"]


def _ax(ax):
    if ax is None:
        _, ax = plt.subplots(figsize=(6.4, 4.8))
    return ax


def draw_preimage(
    robot: ClimbingRobot,
    center: Sequence[float],
    half_widths: Sequence[float],
    ax=None,
    resolution: int = 161,
) -> dict[str, Any]:
    """Shade the goal preimage in the box ``center +- half_widths``.

    See :func:`robustjump.plots.preimage.plot_preimage_zoom`.
    """
    from robustjump.plots.preimage import plot_preimage_zoom

    ax = _ax(ax)
    drawn = plot_preimage_zoom(robot, center, half_widths, ax=ax, resolution=resolution)
    ax.set_xlabel(r"$\theta_0$ [rad]")
    ax.set_ylabel(r"$\dot\theta_0$ [rad/s]")
    return {"preimage": drawn}


def _patch(V: np.ndarray, **kw: Any) -> MplPolygon:
    return MplPolygon(np.asarray(V, float), closed=True, **kw)


def plot_subset(
    subset: ConvexSubsetResult | Polytope,
    robot: ClimbingRobot,
    ax=None,
    *,
    center: Sequence[float] | None = None,
    half_widths: Sequence[float] | None = None,
    candidates: bool = True,
    window_states: Any = None,
    dt: float | None = None,
    resolution: int = 161,
    legend: bool = True,
) -> dict[str, Any]:
    """Draw a convex subset over the goal preimage near the nominal state.

    Parameters
    ----------
    subset : ConvexSubsetResult or Polytope
        A result of :func:`robustjump.core.region.convex_subset` /
        :func:`~robustjump.core.region.user_subset` (its chosen polytope, the other certified
        candidates, the nominal state, the window and certified margin in the legend), or
        a bare 2-D polytope.
    robot : ClimbingRobot
        Robot and jump whose preimage is shaded.
    ax : matplotlib Axes, optional
    center, half_widths : sequence of float, optional
        The window drawn; default the result's neighbourhood box, or 1.5 times the
        polytope's bounding box about its centre.
    candidates : bool
        Also outline the result's other candidates (certified, or dominated: not
        certified because they could not beat the chosen one).
    window_states : array_like, shape (steps + 1, 2), optional
        A window to overlay, e.g. the ``states`` of the most-robust solution.
    dt : float, optional
        Its step, s, for the label (default the result's ``dt``).
    resolution : int
        Grid of the preimage shading.
    legend : bool
        Add a legend.

    Returns
    -------
    dict
        ``"preimage"`` (and ``"preimage_edge"``), ``"subset"``, ``"candidates"`` (list),
        ``"window"`` and ``"nominal"`` when drawn, ``"legend"``.
    """
    from robustjump.core.region import ConvexSubsetResult

    ax = _ax(ax)
    out: dict[str, Any] = {}
    if isinstance(subset, ConvexSubsetResult):
        poly = subset.polytope
        lo, hi = np.asarray(subset.box[0]), np.asarray(subset.box[1])
        nominal = np.asarray(subset.nominal, float)
        default_center, default_half = nominal, 0.5 * (hi - lo)
    else:
        poly = subset
        nominal = None
        V = np.asarray(poly.vertices(), float)
        lo, hi = V.min(axis=0), V.max(axis=0)
        default_center, default_half = 0.5 * (lo + hi), 0.75 * (hi - lo)
    c = default_center if center is None else np.asarray(center, float)
    h = default_half if half_widths is None else np.asarray(half_widths, float)
    out.update(draw_preimage(robot, c, h, ax=ax, resolution=resolution))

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
            from robustjump.core.polytope import Polytope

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
        out["nominal"] = ax.plot(*nominal, "k*", ms=10, label="nominal detach state")[0]
    ax.set_xlim(c[0] - h[0], c[0] + h[0])
    ax.set_ylim(c[1] - h[1], c[1] + h[1])
    ax.set_xlabel(r"$\theta_0$ [rad]")
    ax.set_ylabel(r"$\dot\theta_0$ [rad/s]")
    if legend:
        out["legend"] = ax.legend(loc="upper left", fontsize=8)
    return out
