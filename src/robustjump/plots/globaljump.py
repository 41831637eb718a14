"""Figure 12: the most robust jump anywhere, on the whole periodic band of the preimage.

Left, the whole band over one period of the detach angle: the global window (angles wrapped
into the band's period, the line broken where it crosses the seam), the grid bound's
deepest cells and, for comparison, the box-local most-robust window with its neighbourhood
box.  Right, a close view of the global window on the true preimage.  The function takes
``axes=None`` (a new figure is made when omitted) and returns a dict of the artists it drew.
The preimage grids are computed beforehand (:func:`robustjump.views.box_grid`);
:func:`figure_global` is Figure 12 as every command writes it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle

from robustjump.climbing.preimage import PreimageGrid
from robustjump.core import checks
from robustjump.plots.base import axes_pair, new_figure, planar_states
from robustjump.plots.region import draw_preimage
from robustjump.plots.style import (
    PLAN_COLOURS,
    THETA0,
    THETADOT0,
    add_legend,
    settle_layout,
    styled,
)

if TYPE_CHECKING:  # pragma: no cover - types only
    from robustjump.core.viability import ViabilityResult

__all__ = ["figure_global", "wrapped_path", "plot_global"]

_GLOBAL = PLAN_COLOURS["global"]
_LOCAL = PLAN_COLOURS["non_convex"]


def wrapped_path(states: Any, lower: float, period: float = 2.0 * math.pi) -> np.ndarray:
    """States with the angle wrapped into ``[lower, lower + period)``, NaN at each seam.

    A window that crosses the seam of the band is drawn as two pieces instead of a line
    across the whole figure.

    Parameters
    ----------
    states : array_like, shape (K, 2)
        ``(theta, thetadot)`` along a window, theta continuous (unwrapped).
    lower : float
        Lower end of the angle period drawn.
    period : float
        The angle's period.

    Returns
    -------
    ndarray, shape (K + j, 2)
        The wrapped states, with a row of NaN between two states on either side of a seam.
    """
    s = planar_states(states, flat=True).copy()
    lower, period = checks.finite(lower, "lower"), checks.positive(period, "period")
    s[:, 0] = lower + np.mod(s[:, 0] - lower, period)
    if s.shape[0] < 2:
        return s
    jumps = np.nonzero(np.abs(np.diff(s[:, 0])) > 0.5 * period)[0]
    return np.insert(s, jumps + 1, np.nan, axis=0)


def _draw(ax: Axes, states: Any, lower: float, color: str, label: str, **kw: Any) -> Any:
    path = wrapped_path(states, lower)
    style: dict[str, Any] = {"lw": 1.6, "marker": ".", "ms": 4}
    style.update(kw)
    (line,) = ax.plot(path[:, 0], path[:, 1], color=color, label=label, **style)
    ax.plot(path[0, 0], path[0, 1], "o", mfc="none", mec=color, ms=8, label="_start")
    return line


def plot_global(
    band: PreimageGrid,
    window_states: Any,
    *,
    time_in_preimage: float,
    dt: float,
    zoom: PreimageGrid | None = None,
    bound: ViabilityResult | None = None,
    local_states: Any = None,
    local_box: Any = None,
    nominal: Any = None,
    axes: Sequence[Axes] | None = None,
) -> dict[str, Any]:
    """Figure 12: the global window on the whole band (left) and close up (right).

    Parameters
    ----------
    band : PreimageGrid
        The goal preimage over one period of the angle and the band's rates.
    window_states : array_like, shape (N + 1, 2)
        The global window's states at the control instants (angle unwrapped).
    time_in_preimage : float
        The window's continuous time in the preimage on the nonlinear model, s (titles).
    dt : float
        Control step, s.
    zoom : PreimageGrid, optional
        The preimage over a box around the window (right panel; omitted when ``None``).
    bound : ViabilityResult, optional
        The global grid bound: its deepest cells are marked.
    local_states : array_like, shape (M + 1, 2), optional
        The box-local most-robust window, for comparison.
    local_box : array_like, shape (2, 2), optional
        The neighbourhood box of the box-local method, outlined.
    nominal : array_like, shape (2,), optional
        The nominal detach state.
    axes : sequence of two Axes, optional
        Where to draw; a new 1 x 2 figure when omitted.

    Returns
    -------
    dict
        ``"figure"``, ``"left"`` and ``"right"`` (dicts of the artists of each panel).
    """
    checks.instance(band, "band", PreimageGrid)
    if zoom is not None:
        checks.instance(zoom, "zoom", PreimageGrid)
    if axes is None:
        axes = new_figure((12.0, 6.2), layout="constrained").subplots(1, 2)
    fig, left_ax, right_ax = axes_pair(axes)
    states = np.asarray(window_states, float).reshape(-1, 2)
    n = states.shape[0] - 1
    lower = float(band.theta0[0])
    label = f"global window ({n} steps, {time_in_preimage:.3f} s in preimage)"

    left: dict[str, Any] = dict(draw_preimage(band, ax=left_ax))
    if bound is not None and len(bound.final_cells):
        c = wrapped_path(bound.final_cells, lower)
        c = c[np.isfinite(c[:, 0])]
        left["bound_cells"] = left_ax.plot(
            c[:, 0], c[:, 1], "s", color="k", ms=2.5,
            label=f"grid bound: {bound.bound_steps}-step starts",
        )[0]
    if local_box is not None:
        b = np.asarray(local_box, float)
        rect = Rectangle(tuple(b[0]), *(b[1] - b[0]), fill=False, ls="--", lw=0.8, ec="0.35",
                         label="neighbourhood box (box-local method)")
        left_ax.add_patch(rect)
        left["box"] = rect
    if local_states is not None:
        m = np.asarray(local_states).shape[0] - 1
        left["local"] = _draw(left_ax, local_states, lower, _LOCAL,
                              f"box-local most robust ({m} steps)")
    left["global"] = _draw(left_ax, states, lower, _GLOBAL, label)
    if nominal is not None:
        x = np.asarray(nominal, float)
        left["nominal"] = left_ax.plot(
            lower + (x[0] - lower) % (2 * math.pi), x[1], "k+", ms=9, mew=1.5,
            label="nominal detach state",
        )[0]
    left_ax.set_xlim(band.theta0[0], band.theta0[-1])
    left_ax.set_ylim(band.thetadot0[0], band.thetadot0[-1])
    left_ax.set_xlabel(THETA0)
    left_ax.set_ylabel(THETADOT0)
    left["legend"] = add_legend(left_ax, where="below", ncols=2)
    left_ax.set_title("most robust jump anywhere: the whole band", fontsize=10)

    right: dict[str, Any] = {}
    if zoom is None:
        right_ax.set_visible(False)
    else:
        right = dict(draw_preimage(zoom, ax=right_ax))
        right["global"] = right_ax.plot(states[:, 0], states[:, 1], color=_GLOBAL, lw=1.6,
                                        marker=".", ms=4, label=label)[0]
        right_ax.plot(states[0, 0], states[0, 1], "o", mfc="none", mec=_GLOBAL, ms=8,
                      label="_start")
        right_ax.set_xlim(zoom.theta0[0], zoom.theta0[-1])
        right_ax.set_ylim(zoom.thetadot0[0], zoom.thetadot0[-1])
        right_ax.set_xlabel(THETA0)
        right_ax.set_ylabel(THETADOT0)
        parts = [f"{n} steps ({n * dt:.2f} s) at the control instants"]
        if bound is not None and bound.bound_steps > 0:
            parts.append(f"{100.0 * n / bound.bound_steps:.0f}% of the grid bound")
        right_ax.set_title(", ".join(parts), fontsize=10)
        right["legend"] = add_legend(right_ax, where="below", ncols=1)
    return {"figure": fig, "left": left, "right": right}


@styled
def figure_global(band: PreimageGrid, window_states: Any, **kwargs: Any) -> Figure:
    """Figure 12: :func:`plot_global` on a figure of its own, with its title.

    Parameters
    ----------
    band, window_states, **kwargs
        See :func:`plot_global` (every argument but ``axes``).

    Returns
    -------
    Figure
    """
    checks.instance(band, "band", PreimageGrid)
    fig = new_figure((12.0, 6.2))
    plot_global(band, window_states, axes=fig.subplots(1, 2), **kwargs)
    fig.suptitle("The most robust jump anywhere in the periodic goal preimage")
    settle_layout(fig)
    return fig
