"""Figures 5-9: the synthesised trajectories drawn over the convex subset and preimage.

Every function takes ``ax=None`` (a new figure is made when omitted) and returns a dict of
the artists it drew.  Polytopes are anything with ``vertices()`` returning a (k, 2) array of
counter-clockwise vertices (:class:`robustjump.core.polytope.Polytope`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import matplotlib
import numpy as np
from matplotlib.axes import Axes
from matplotlib.lines import Line2D
from matplotlib.patches import Polygon as MplPolygon
from numpy.typing import ArrayLike

from robustjump.plots.base import axes_or_new, new_figure, point

__all__ = [
    "draw_polytope",
    "draw_states",
    "plot_most_robust",
    "plot_linear_vs_nonlinear",
    "plot_full_trajectories",
    "plot_most_precise",
    "plot_tradeoff",
]


def draw_polytope(poly: Any, ax: Axes | None = None, **kw: Any) -> MplPolygon:
    """Draw a 2-D polytope as a closed polygon."""
    ax = axes_or_new(ax)
    V = np.asarray(poly.vertices())
    style = {"fill": False, "lw": 1.5, "ec": "k"}
    style.update(kw)
    patch = MplPolygon(V, closed=True, **style)
    ax.add_patch(patch)
    return patch


def draw_states(
    states: ArrayLike, ax: Axes | None = None, *, marker: str = ".", label: str | None = None,
    **kw: Any,
) -> Line2D:
    """Draw a trajectory of (theta, thetadot) states as a line with markers."""
    ax = axes_or_new(ax)
    s = np.asarray(states, float)
    (line,) = ax.plot(s[:, 0], s[:, 1], marker=marker, ms=3, label=label, **kw)
    return line


def plot_most_robust(
    subset: Any,
    states: ArrayLike,
    *,
    entry_sets: Sequence[tuple[int, Any]] = (),
    nominal: ArrayLike | None = None,
    dt: float,
    ax: Axes | None = None,
) -> dict[str, Any]:
    """Figure 5: the most-robust window inside the convex subset.

    Parameters
    ----------
    subset : Polytope
        Convex subset of the goal preimage.
    states : array_like, shape (steps + 1, 2)
        The most-robust window on the linear model.
    entry_sets : sequence of (int, Polytope)
        ``(k, K_k)`` pairs: the states from which the state can be kept in the subset for
        ``k`` more steps (exact planar backward recursion), drawn as nested shaded sets.
    nominal : (2,) array_like, optional
        Nominal detach state.
    dt : float
        Step, s (for the legend).
    """
    ax = axes_or_new(ax)
    out: dict[str, Any] = {}
    out["subset"] = draw_polytope(subset, ax, ec="k", label="convex subset")
    cmap = matplotlib.colormaps["Oranges"]
    for j, (k, K) in enumerate(entry_sets):
        if K is None or K.is_empty():
            continue
        shade = cmap(0.25 + 0.6 * j / max(1, len(entry_sets) - 1))
        out[f"entry_{k}"] = draw_polytope(
            K, ax, fill=True, fc=shade, alpha=0.6, ec=shade, lw=0.8,
            label=f"entry set K_{k}: {k * dt:.2f} s possible (exact)",
        )
    s = np.asarray(states)
    steps = s.shape[0] - 1
    out["traj"] = draw_states(s, ax, color="tab:blue", label=f"most robust: {steps * dt:.2f} s")
    out["x0"] = ax.plot(*point(s[0]), "o", color="tab:green", label="x0 (window start)")[0]
    out["xT"] = ax.plot(*point(s[-1]), "s", color="tab:red", label="window end")[0]
    if nominal is not None:
        out["nominal"] = ax.plot(*point(nominal), "k*", ms=10, label="nominal")[0]
    ax.set_xlabel(r"$\theta_0$ [rad]")
    ax.set_ylabel(r"$\dot\theta_0$ [rad/s]")
    ax.legend(loc="lower right", fontsize=7)
    return out


def plot_linear_vs_nonlinear(
    t_linear: ArrayLike, linear: ArrayLike, t_nonlinear: ArrayLike, nonlinear: ArrayLike, *,
    subset: Any = None, axes: Sequence[Axes] | None = None,
) -> dict[str, Any]:
    """Figure 6: the most-robust window on the linear and on the nonlinear model.

    Left: both trajectories in the phase plane (with the subset).  Right: their difference
    against time.
    """
    if axes is None:
        axes = new_figure((11, 4.5)).subplots(1, 2)
    ax0, ax1 = axes
    out: dict[str, Any] = {}
    if subset is not None:
        out["subset"] = draw_polytope(subset, ax0, label="convex subset")
    lin = np.asarray(linear)
    non = np.asarray(nonlinear)
    out["linear"] = draw_states(lin, ax0, color="tab:blue", label="linear model")
    out["nonlinear"] = ax0.plot(non[:, 0], non[:, 1], "-", color="tab:red", lw=1,
                                label="nonlinear model")[0]
    ax0.set_xlabel(r"$\theta$ [rad]")
    ax0.set_ylabel(r"$\dot\theta$ [rad/s]")
    ax0.legend(fontsize=8)
    # deviation at the control instants
    tl = np.asarray(t_linear)
    tn = np.asarray(t_nonlinear)
    th = np.interp(tl, tn, non[:, 0]) - lin[:, 0]
    om = np.interp(tl, tn, non[:, 1]) - lin[:, 1]
    out["dtheta"] = ax1.plot(tl, th, label=r"$\theta_{nl} - \theta_{lin}$ [rad]")[0]
    out["domega"] = ax1.plot(tl, om, label=r"$\dot\theta_{nl} - \dot\theta_{lin}$ [rad/s]")[0]
    ax1.set_xlabel("t [s]")
    ax1.set_title("nonlinear minus linear")
    ax1.legend(fontsize=8)
    return out


def plot_full_trajectories(
    arbitrary: ArrayLike, full: ArrayLike, *, nominal: ArrayLike | None = None,
    x0: ArrayLike | None = None, window: ArrayLike | None = None, ax: Axes | None = None,
) -> dict[str, Any]:
    """Figure 7: arbitrary and most-robust full swings from the start state."""
    ax = axes_or_new(ax)
    out: dict[str, Any] = {}
    a = np.asarray(arbitrary)
    f = np.asarray(full)
    out["arbitrary"] = ax.plot(a[:, 0], a[:, 1], "-", color="tab:gray", lw=1.5,
                               label="arbitrary (planner)")[0]
    out["full"] = ax.plot(f[:, 0], f[:, 1], "-", color="tab:blue", lw=1.2,
                          label="most robust (full)")[0]
    if window is not None:
        w = np.asarray(window)
        out["window"] = ax.plot(w[:, 0], w[:, 1], "-", color="tab:orange", lw=3,
                                label="robust window")[0]
    out["start"] = ax.plot(*point(a[0]), "ko", label="start")[0]
    if nominal is not None:
        out["nominal"] = ax.plot(*point(nominal), "k*", ms=10, label="nominal")[0]
    if x0 is not None:
        out["x0"] = ax.plot(*point(x0), "o", color="tab:green", label="x0")[0]
    ax.set_xlabel(r"$\theta$ [rad]")
    ax.set_ylabel(r"$\dot\theta$ [rad/s]")
    ax.legend(fontsize=8)
    return out


def plot_most_precise(
    subset: Any, scaled: Any, states: ArrayLike, *, nominal: ArrayLike | None = None,
    gamma: float, dt: float, ax: Axes | None = None,
) -> dict[str, Any]:
    """Figure 8: most-precise trajectory and the smallest scaled region that holds it."""
    ax = axes_or_new(ax)
    out: dict[str, Any] = {}
    out["subset"] = draw_polytope(subset, ax, label="convex subset")
    out["scaled"] = draw_polytope(
        scaled, ax, fill=True, fc="tab:purple", alpha=0.3, ec="tab:purple",
        label=rf"scaled region, $\gamma$ = {gamma:.3f}",
    )
    s = np.asarray(states)
    out["traj"] = draw_states(s, ax, color="tab:blue",
                              label=f"most precise, T = {(s.shape[0] - 1) * dt:.2f} s")
    if nominal is not None:
        out["nominal"] = ax.plot(*point(nominal), "k*", ms=10, label="nominal")[0]
    ax.set_xlabel(r"$\theta_0$ [rad]")
    ax.set_ylabel(r"$\dot\theta_0$ [rad/s]")
    ax.legend(loc="lower right", fontsize=7)
    return out


def plot_tradeoff(
    window: ArrayLike, min_input_norm: ArrayLike, min_gamma: ArrayLike, *,
    axes: Sequence[Axes] | None = None,
) -> dict[str, Any]:
    """Figure 9: minimum input norm and minimum gamma against the required window T."""
    if axes is None:
        axes = new_figure((11, 4.2)).subplots(1, 2)
    ax0, ax1 = axes
    w = np.asarray(window)
    out = {
        "norm": ax0.plot(w, min_input_norm, "o-", ms=3)[0],
        "gamma": ax1.plot(w, min_gamma, "o-", ms=3, color="tab:purple")[0],
    }
    ax0.set_xlabel("required window T [s]")
    ax0.set_ylabel(r"minimum $\|u\|_2$ [N m]")
    ax1.set_xlabel("required window T [s]")
    ax1.set_ylabel(r"minimum $\gamma$")
    ax1.axhline(1.0, color="k", lw=0.8, ls=":")
    for a in axes:
        a.grid(alpha=0.3)
    return out
