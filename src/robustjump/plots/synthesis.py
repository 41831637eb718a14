"""Figures 5-9: the synthesised trajectories drawn over the convex subset and preimage.

The ``plot_*`` functions take ``ax=None`` (a new figure is made when omitted) and return a
dict of the artists they drew; the ``figure_*`` functions are the figures as every command
writes them (preimage background, view, title and legend).  Polytopes are anything with
``vertices()`` returning a (k, 2) array of counter-clockwise vertices
(:class:`robustjump.core.polytope.Polytope`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import matplotlib
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Polygon as MplPolygon
from numpy.typing import ArrayLike

from robustjump.climbing.preimage import PreimageGrid
from robustjump.core import checks
from robustjump.errors import ConfigError, DimensionError
from robustjump.plots.base import axes_or_new, axes_pair, new_figure, planar_states, point, polygon
from robustjump.plots.region import draw_preimage
from robustjump.plots.style import (
    PLAN_COLOURS,
    THETA,
    THETA0,
    THETADOT,
    THETADOT0,
    add_legend,
    axis_label,
    settle_layout,
    styled,
)

__all__ = [
    "draw_polytope",
    "draw_states",
    "figure_full_trajectories",
    "figure_linear_vs_nonlinear",
    "figure_most_precise",
    "figure_most_robust",
    "figure_tradeoff",
    "plot_most_robust",
    "plot_linear_vs_nonlinear",
    "plot_full_trajectories",
    "plot_most_precise",
    "plot_tradeoff",
    "zoom_to",
]


def draw_polytope(poly: Any, ax: Axes | None = None, **kw: Any) -> MplPolygon:
    """Draw a 2-D polytope as a closed polygon."""
    if ax is not None:
        checks.instance(ax, "ax", Axes)
    ax = axes_or_new(ax)
    V = polygon(poly)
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
    if ax is not None:
        checks.instance(ax, "ax", Axes)
    ax = axes_or_new(ax)
    s = planar_states(states)
    (line,) = ax.plot(s[:, 0], s[:, 1], marker=marker, ms=3, label=label, **kw)
    return line


def zoom_to(ax: Axes, poly: Any, pad: float = 0.25) -> None:
    """Limit ``ax`` to the bounding box of a 2-D polytope, padded by a fraction of its size."""
    checks.instance(ax, "ax", Axes)
    V = polygon(poly)
    pad = checks.finite(pad, "pad")
    lo, hi = V.min(axis=0), V.max(axis=0)
    m = pad * (hi - lo)
    ax.set_xlim(lo[0] - m[0], hi[0] + m[0])
    ax.set_ylim(lo[1] - 2 * m[1], hi[1] + m[1])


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
    if ax is not None:
        checks.instance(ax, "ax", Axes)
    s = planar_states(states)
    if not s.shape[0]:
        raise DimensionError("states must hold at least one state")
    dt = checks.step_length(dt)
    if isinstance(entry_sets, (str, bytes)) or not hasattr(entry_sets, "__len__"):
        raise ConfigError(f"entry_sets must be a list of (k, polytope) pairs, got "
                          f"{type(entry_sets).__name__}")
    if not all(isinstance(e, tuple) and len(e) == 2 for e in entry_sets):
        raise ConfigError("entry_sets must be a list of (k, polytope) pairs")
    ax = axes_or_new(ax)
    out: dict[str, Any] = {}
    out["subset"] = draw_polytope(subset, ax, ec="k", label="convex subset")
    cmap = matplotlib.colormaps["Oranges"]
    for j, (k, K) in enumerate(entry_sets):
        if K is None or checks.protocol(K, f"entry_sets[{j}]", "a polytope",
                                        ("is_empty", "vertices")).is_empty():
            continue
        shade = cmap(0.25 + 0.6 * j / max(1, len(entry_sets) - 1))
        out[f"entry_{k}"] = draw_polytope(
            K, ax, fill=True, fc=shade, alpha=0.6, ec=shade, lw=0.8,
            label=f"entry set $K_{{{k}}}$: {k * dt:.2f} s in the subset possible",
        )
    steps = s.shape[0] - 1
    out["traj"] = draw_states(s, ax, color=PLAN_COLOURS["most_robust"],
                              label=f"most-robust window: {steps * dt:.2f} s")
    out["x0"] = ax.plot(*point(s[0]), "o", color="tab:green",
                        label="window start $x_0$ (detach commanded)")[0]
    out["xT"] = ax.plot(*point(s[-1]), "s", color="tab:red", label="window end")[0]
    if nominal is not None:
        out["nominal"] = ax.plot(*point(nominal), "k*", ms=10, label="nominal detach state")[0]
    ax.set_xlabel(THETA0)
    ax.set_ylabel(THETADOT0)
    return out


@styled
def figure_most_robust(
    zoom: PreimageGrid,
    subset: Any,
    states: ArrayLike,
    *,
    entry_sets: Sequence[tuple[int, Any]] = (),
    nominal: ArrayLike | None = None,
    dt: float,
) -> Figure:
    """Figure 5: the most-robust window in the convex subset, over the goal preimage.

    Parameters
    ----------
    zoom : PreimageGrid
        The goal preimage over the neighbourhood box (the background).
    subset, states, entry_sets, nominal, dt
        See :func:`plot_most_robust`.
    """
    checks.instance(zoom, "zoom", PreimageGrid)
    fig = new_figure((9.0, 5.0))
    ax = fig.subplots()
    draw_preimage(zoom, ax=ax)
    plot_most_robust(subset, states, entry_sets=entry_sets, nominal=nominal, dt=dt, ax=ax)
    zoom_to(ax, subset)
    steps = np.asarray(states).shape[0] - 1
    ax.set_title(f"Most-robust window: {steps * dt:.2f} s in the convex subset "
                 "(linear model, control instants)")
    add_legend(ax, where="right")
    settle_layout(fig)
    return fig


def plot_linear_vs_nonlinear(
    t_linear: ArrayLike, linear: ArrayLike, t_nonlinear: ArrayLike, nonlinear: ArrayLike, *,
    subset: Any = None, axes: Sequence[Axes] | None = None,
) -> dict[str, Any]:
    """Figure 6: the most-robust window on the linear and on the nonlinear model.

    Left: both trajectories in the phase plane (with the subset).  Right: their difference
    against time.
    """
    lin = planar_states(linear, "linear")
    non = planar_states(nonlinear, "nonlinear")
    tl = checks.array(t_linear, "t_linear", (lin.shape[0],))
    tn = checks.array(t_nonlinear, "t_nonlinear", (non.shape[0],))
    _, ax0, ax1 = axes_pair(new_figure((11, 4.5), layout="constrained").subplots(1, 2)
                           if axes is None else axes)
    out: dict[str, Any] = {}
    if subset is not None:
        out["subset"] = draw_polytope(subset, ax0, label="convex subset")
    out["linear"] = draw_states(lin, ax0, color="tab:blue", label="linear model")
    out["nonlinear"] = ax0.plot(non[:, 0], non[:, 1], "-", color="tab:red", lw=1,
                                label="nonlinear model")[0]
    ax0.set_xlabel(THETA)
    ax0.set_ylabel(THETADOT)
    ax0.set_title("phase plane")
    # deviation at the control instants
    th = np.interp(tl, tn, non[:, 0]) - lin[:, 0]
    om = np.interp(tl, tn, non[:, 1]) - lin[:, 1]
    out["dtheta"] = ax1.plot(tl, th, label=axis_label(r"$\theta_{nl} - \theta_{lin}$",
                                                      "rad"))[0]
    out["domega"] = ax1.plot(tl, om, label=axis_label(
        r"$\dot\theta_{nl} - \dot\theta_{lin}$", "rad/s"))[0]
    ax1.set_xlabel(axis_label("time from the window start $t$", "s"))
    ax1.set_ylabel("nonlinear minus linear [rad, rad/s]")
    ax1.set_title("difference at the control instants")
    return out


@styled
def figure_linear_vs_nonlinear(
    t_linear: ArrayLike, linear: ArrayLike, t_nonlinear: ArrayLike, nonlinear: ArrayLike, *,
    subset: Any = None,
) -> Figure:
    """Figure 6: :func:`plot_linear_vs_nonlinear` with its title and legends."""
    fig = new_figure((11.0, 4.8))
    axes = fig.subplots(1, 2)
    plot_linear_vs_nonlinear(t_linear, linear, t_nonlinear, nonlinear, subset=subset,
                             axes=axes)
    for ax in axes:
        add_legend(ax, where="below", ncols=3)
    fig.suptitle("The most-robust window's torque on the linearised and on the nonlinear "
                 "model")
    settle_layout(fig)
    return fig


def plot_full_trajectories(
    arbitrary: ArrayLike, full: ArrayLike, *, nominal: ArrayLike | None = None,
    x0: ArrayLike | None = None, window: ArrayLike | None = None, ax: Axes | None = None,
) -> dict[str, Any]:
    """Figure 7: arbitrary and most-robust full swings from the start state."""
    if ax is not None:
        checks.instance(ax, "ax", Axes)
    ax = axes_or_new(ax)
    out: dict[str, Any] = {}
    a = planar_states(arbitrary, "arbitrary")
    f = planar_states(full, "full")
    if not a.shape[0]:
        raise DimensionError("arbitrary must hold at least one state")
    out["arbitrary"] = ax.plot(a[:, 0], a[:, 1], "-", color=PLAN_COLOURS["arbitrary"], lw=1.5,
                               label="arbitrary (planner) swing")[0]
    out["full"] = ax.plot(f[:, 0], f[:, 1], "-", color="tab:blue", lw=1.2,
                          label="most-robust full swing")[0]
    if window is not None:
        w = planar_states(window, "window")
        out["window"] = ax.plot(w[:, 0], w[:, 1], "-", color="tab:orange", lw=3,
                                label="its robust window")[0]
    out["start"] = ax.plot(*point(a[0]), "ko", label="start state")[0]
    if nominal is not None:
        out["nominal"] = ax.plot(*point(nominal), "k*", ms=10, label="nominal detach state")[0]
    if x0 is not None:
        out["x0"] = ax.plot(*point(x0), "o", color="tab:green", label="window start $x_0$")[0]
    ax.set_xlabel(THETA)
    ax.set_ylabel(THETADOT)
    return out


@styled
def figure_full_trajectories(
    arbitrary: ArrayLike, full: ArrayLike, *, nominal: ArrayLike | None = None,
    x0: ArrayLike | None = None, window: ArrayLike | None = None,
) -> Figure:
    """Figure 7: :func:`plot_full_trajectories` with its title and legend."""
    fig = new_figure((9.0, 5.0))
    ax = fig.subplots()
    plot_full_trajectories(arbitrary, full, nominal=nominal, x0=x0, window=window, ax=ax)
    ax.set_title("Full swings from the start state: arbitrary and most robust")
    add_legend(ax, where="right")
    settle_layout(fig)
    return fig


def plot_most_precise(
    subset: Any, scaled: Any, states: ArrayLike, *, nominal: ArrayLike | None = None,
    gamma: float, dt: float, ax: Axes | None = None,
) -> dict[str, Any]:
    """Figure 8: most-precise trajectory and the smallest scaled region that holds it."""
    if ax is not None:
        checks.instance(ax, "ax", Axes)
    ax = axes_or_new(ax)
    out: dict[str, Any] = {}
    out["subset"] = draw_polytope(subset, ax, label="convex subset")
    out["scaled"] = draw_polytope(
        scaled, ax, fill=True, fc="tab:purple", alpha=0.3, ec="tab:purple",
        label=rf"subset scaled by $\gamma$ = {gamma:.3f} about the nominal",
    )
    s = planar_states(states)
    gamma, dt = checks.finite(gamma, "gamma"), checks.step_length(dt)
    out["traj"] = draw_states(s, ax, color=PLAN_COLOURS["most_robust"],
                              label=f"most-precise window, T = {(s.shape[0] - 1) * dt:.2f} s")
    if nominal is not None:
        out["nominal"] = ax.plot(*point(nominal), "k*", ms=10, label="nominal detach state")[0]
    ax.set_xlabel(THETA0)
    ax.set_ylabel(THETADOT0)
    return out


@styled
def figure_most_precise(
    zoom: PreimageGrid, subset: Any, scaled: Any, states: ArrayLike, *,
    nominal: ArrayLike | None = None, gamma: float, dt: float,
) -> Figure:
    """Figure 8: the most-precise window in the scaled subset, over the goal preimage."""
    checks.instance(zoom, "zoom", PreimageGrid)
    fig = new_figure((9.0, 5.0))
    ax = fig.subplots()
    draw_preimage(zoom, ax=ax)
    plot_most_precise(subset, scaled, states, nominal=nominal, gamma=gamma, dt=dt, ax=ax)
    zoom_to(ax, subset)
    steps = np.asarray(states).shape[0] - 1
    ax.set_title(f"Most-precise window: T = {steps * dt:.2f} s in the smallest scaled subset")
    add_legend(ax, where="right")
    settle_layout(fig)
    return fig


def plot_tradeoff(
    window: ArrayLike, min_input_norm: ArrayLike, min_gamma: ArrayLike, *,
    axes: Sequence[Axes] | None = None,
) -> dict[str, Any]:
    """Figure 9: minimum input norm and minimum gamma against the required window T."""
    w = checks.array(window, "window", (None,), finite=False)
    checks.array(min_input_norm, "min_input_norm", w.shape, finite=False)
    checks.array(min_gamma, "min_gamma", w.shape, finite=False)
    _, ax0, ax1 = axes_pair(new_figure((11, 4.2), layout="constrained").subplots(1, 2)
                           if axes is None else axes)
    out = {
        "norm": ax0.plot(w, min_input_norm, "o-", ms=3, label=r"minimum $\|u\|_2$")[0],
        "gamma": ax1.plot(w, min_gamma, "o-", ms=3, color="tab:purple",
                          label=r"minimum $\gamma$")[0],
    }
    ax0.set_xlabel(axis_label("required window T", "s"))
    ax0.set_ylabel(axis_label(r"minimum input norm $\|u\|_2$", "N m"))
    ax0.set_title("least torque that holds the window")
    ax1.set_xlabel(axis_label("required window T", "s"))
    ax1.set_ylabel(axis_label(r"minimum scale $\gamma$", None))
    ax1.set_title("smallest scaled subset that holds the window")
    out["gamma_one"] = ax1.axhline(1.0, color="k", lw=0.8, ls=":",
                                   label=r"$\gamma$ = 1 (the whole subset)")
    return out


@styled
def figure_tradeoff(window: ArrayLike, min_input_norm: ArrayLike,
                    min_gamma: ArrayLike) -> Figure:
    """Figure 9: :func:`plot_tradeoff` with its title and legends."""
    fig = new_figure((11.0, 4.5))
    axes = fig.subplots(1, 2)
    plot_tradeoff(window, min_input_norm, min_gamma, axes=axes)
    for ax in axes:
        add_legend(ax, where="below", ncols=2)
    fig.suptitle("Trade-off between the required window and the achievable objectives")
    settle_layout(fig)
    return fig
