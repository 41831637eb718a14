"""Figure 11: the non-convex most-robust window on the true preimage, beside the convex one.

Every function takes ``ax=None`` / ``axes=None`` (a new figure is made when omitted) and
returns a dict of the artists it drew.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Polygon as MplPolygon  # noqa: E402
from matplotlib.patches import Rectangle  # noqa: E402

if TYPE_CHECKING:  # pragma: no cover
    from robustjump.climbing.robot import ClimbingRobot
    from robustjump.core.scp import NonConvexResult
    from robustjump.core.viability import ViabilityResult

__all__ = ["draw_window", "draw_non_convex", "plot_non_convex"]

_NONCONVEX = "tab:red"
_CONVEX = "tab:blue"


def _ax(ax):
    if ax is None:
        _, ax = plt.subplots(figsize=(6.4, 4.8))
    return ax


def _box_background(robot: ClimbingRobot, box: np.ndarray, ax, resolution: int) -> dict[str, Any]:
    """The preimage shaded over the box (exact catch margin), and the box outline."""
    from robustjump.plots.region import draw_preimage

    centre = 0.5 * (box[0] + box[1])
    half = 0.5 * (box[1] - box[0])
    out = dict(draw_preimage(robot, centre, half, ax=ax, resolution=resolution))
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
    states: Any, ax=None, *, color: str = _NONCONVEX, label: str | None = None, **kw: Any
) -> dict[str, Any]:
    """Draw a window's states (line, markers, first state circled)."""
    ax = _ax(ax)
    s = np.asarray(states, float).reshape(-1, 2)
    style = {"lw": 1.6, "marker": ".", "ms": 4}
    style.update(kw)
    (line,) = ax.plot(s[:, 0], s[:, 1], color=color, label=label, **style)
    start = ax.plot(s[0, 0], s[0, 1], "o", mfc="none", mec=color, ms=8)[0]
    return {"line": line, "start": start}


def draw_non_convex(
    robot: ClimbingRobot,
    result: NonConvexResult,
    ax=None,
    *,
    convex_states: Any = None,
    polytope: Any = None,
    viability: ViabilityResult | None = None,
    resolution: int = 301,
    legend: bool = True,
) -> dict[str, Any]:
    """One panel: the non-convex window on the true preimage, the convex one overlaid.

    Parameters
    ----------
    robot : ClimbingRobot
        Robot and jump whose preimage is shaded.
    result : NonConvexResult
        The non-convex window (its ``box`` sets the view).
    ax : matplotlib Axes, optional
    convex_states : array_like, shape (M + 1, 2), optional
        States of the convex most-robust window, drawn for comparison.
    polytope : Polytope, optional
        The convex subset (anything with ``vertices()``), outlined.
    viability : ViabilityResult, optional
        Grid bound: the cells where its longest windows start are marked.
    resolution : int
        Grid of the preimage shading.
    legend : bool
        Add a legend.

    Returns
    -------
    dict
        ``"preimage"``, ``"box"``, ``"non_convex"``, and ``"convex"``, ``"subset"``,
        ``"bound_cells"``, ``"legend"`` when drawn.
    """
    ax = _ax(ax)
    box = np.asarray(result.box, float)
    out = _box_background(robot, box, ax, resolution)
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
    ax.set_xlabel(r"$\theta_0$ [rad]")
    ax.set_ylabel(r"$\dot\theta_0$ [rad/s]")
    if legend:
        out["legend"] = ax.legend(loc="lower right", fontsize=7)
    return out


def plot_non_convex(
    robot: ClimbingRobot,
    result: NonConvexResult,
    *,
    convex_states: Any = None,
    polytope: Any = None,
    viability: ViabilityResult | None = None,
    axes: Sequence[Any] | None = None,
    resolution: int = 301,
) -> dict[str, Any]:
    """Figure 11: two panels, the convex window in its subset and the non-convex window.

    Left: the convex most-robust window with the convex subset on the true preimage.
    Right: the non-convex window on the true preimage, with the convex window faint and
    the grid bound's start cells.  The titles state the window lengths, the time in the
    preimage and the ratios to the convex window and to the bound.

    Parameters
    ----------
    robot, result, convex_states, polytope, viability, resolution
        See :func:`draw_non_convex`.
    axes : sequence of two Axes, optional
        Where to draw; a new 1 x 2 figure when omitted.

    Returns
    -------
    dict
        ``"figure"``, ``"left"`` and ``"right"`` (the dicts of the two panels).
    """
    if axes is None:
        fig, axes = plt.subplots(1, 2, figsize=(12.0, 4.8), sharex=True, sharey=True)
    else:
        axes = list(axes)
        if len(axes) != 2:
            raise ValueError(f"axes must hold 2 Axes, got {len(axes)}")
        fig = axes[0].figure
    left_ax, right_ax = axes
    box = np.asarray(result.box, float)
    left = _box_background(robot, box, left_ax, resolution)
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
    left_ax.set_xlabel(r"$\theta_0$ [rad]")
    left_ax.set_ylabel(r"$\dot\theta_0$ [rad/s]")
    left["legend"] = left_ax.legend(loc="lower right", fontsize=7)
    left_ax.set_title(title_left, fontsize=10)

    right = draw_non_convex(
        robot, result, right_ax, convex_states=convex_states, polytope=None,
        viability=viability, resolution=resolution,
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
