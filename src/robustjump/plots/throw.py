"""Figures of the throw: preimage sections, arm strobe with ball arcs, torques, success."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure
from numpy.typing import NDArray

from robustjump.plots.base import new_figure

__all__ = ["preimage_sections", "strobe", "torques", "success_curves", "throw_animation"]

FloatArray = NDArray[np.float64]
COLOURS = {"arbitrary": "tab:gray", "most_robust": "tab:blue", "non_convex": "tab:red"}


def preimage_sections(run: Any, states: dict[str, FloatArray], resolution: int = 160
                      ) -> Figure:
    """Two 2-D sections of the 4-D release preimage through the nominal state, with the
    windows of the three throws (projected).

    ``run`` is a :class:`~robustjump.throwing.pipeline.ThrowRun`, ``states`` the control-grid
    states of each throw (:func:`robustjump.throwing.pipeline.throw_states`).
    """
    arm, x0 = run.arm, run.nominal
    fig = new_figure((12.0, 5.0))
    axes = fig.subplots(1, 2)
    pairs = (((0, 1), (1.2, 1.2)), ((2, 3), (10.0, 10.0)))
    for ax, ((i, j), (ri, rj)) in zip(axes, pairs, strict=True):
        a = np.linspace(x0[i] - ri, x0[i] + ri, resolution)
        b = np.linspace(x0[j] - rj, x0[j] + rj, resolution)
        A, B = np.meshgrid(a, b)
        X = np.broadcast_to(x0, A.shape + (4,)).copy()
        X[..., i], X[..., j] = A, B
        m = arm.goal_margin(X)
        ax.contourf(A, B, (m <= 0).astype(float), levels=[0.5, 1.5], colors=["#f4c28f"])
        ax.contour(A, B, m, levels=[0.0], colors="tab:orange", linewidths=0.6)
        for name, t in run.throws.items():
            k = t.window_start_index
            W = states[name][k:k + max(t.window_steps, 0) + 1]
            ax.plot(W[:, i], W[:, j], ".-", ms=3, color=COLOURS[name],
                    label=f"{name} ({t.time_in_preimage_nonlinear:.3f} s)")
        ax.plot(x0[i], x0[j], "k*", ms=9, label="nominal release")
        ax.set_xlabel(f"{arm.state_names[i]} [{arm.state_units[i]}]")
        ax.set_ylabel(f"{arm.state_names[j]} [{arm.state_units[j]}]")
        ax.set_xlim(a[0], a[-1])
        ax.set_ylim(b[0], b[-1])
    axes[0].set_title("release preimage, section at the nominal rates")
    axes[1].set_title("section at the nominal angles")
    axes[1].legend(fontsize=7, loc="upper right")
    return fig


def _draw_basket(ax: Any, arm: Any) -> None:
    xT, yT = arm.target
    w = arm.half_width
    ax.plot([xT - w, xT - w, xT + w, xT + w], [yT + 0.15, yT, yT, yT + 0.15], "k-", lw=2)


def strobe(run: Any, name: str, states: FloatArray, delays: Sequence[float],
           releases: FloatArray) -> Figure:
    """The arm at every few steps of a throw and the ball's arc for several delays.

    ``states`` are the throw's control-grid states, ``releases`` the states at the release
    command plus each delay (:func:`robustjump.throwing.pipeline.release_states`).
    """
    arm, t = run.arm, run.throws[name]
    X = states
    fig = new_figure((8.0, 5.0))
    ax = fig.subplots()
    l1 = arm.link_lengths[0]
    for k in range(0, X.shape[0], max(1, X.shape[0] // 25)):
        e = l1 * np.array([np.cos(X[k, 0]), np.sin(X[k, 0])])
        p, _ = arm.tip(X[k])
        shade = 0.25 + 0.6 * k / X.shape[0]
        ax.plot([0, e[0], p[0]], [0, e[1], p[1]], "-", color=(0, 0, 0, shade), lw=1)
    xs = releases
    cmap = ("tab:green", "tab:blue", "tab:purple", "tab:red", "tab:brown")
    for d, x, c in zip(delays, xs, cmap, strict=False):
        tt = np.linspace(0.0, float(arm.flight(x).t_cross) * 1.05 + 0.05, 200)
        path = arm.after_transition(x, tt)[:, 0]
        ok = bool(arm.goal_margin(x) <= 0)
        ax.plot(path[:, 0], path[:, 1], "-" if ok else "--", color=c,
                label=f"delay {1e3 * d:.0f} ms ({'in' if ok else 'miss'})")
    _draw_basket(ax, arm)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(f"{name} throw: window {t.time_in_preimage_nonlinear:.3f} s")
    ax.legend(fontsize=7)
    return fig


def torques(run: Any) -> Figure:
    """Joint torques of the three throws against time, with the limits and release command."""
    fig = new_figure((10.0, 6.0))
    axes = fig.subplots(2, 1, sharex=True)
    lim = run.arm.torque_limits
    for name, t in run.throws.items():
        tt = np.arange(t.torque.shape[0] + 1) * t.dt
        for j, ax in enumerate(axes):
            ax.step(tt, np.append(t.torque[:, j], t.torque[-1, j]), where="post",
                    color=COLOURS[name], lw=1, label=name)
            ax.axvline(t.window_start_index * t.dt, color=COLOURS[name], ls=":", lw=0.8)
    for j, ax in enumerate(axes):
        ax.axhline(lim[j], color="k", lw=0.6, ls="--")
        ax.axhline(-lim[j], color="k", lw=0.6, ls="--")
        ax.set_ylabel(f"tau{j + 1} [N m]")
    axes[0].legend(fontsize=7)
    axes[1].set_xlabel("time from the start [s] (dotted: release command)")
    return fig


def success_curves(run: Any) -> Figure:
    """Success rate against the largest delay D', with 95 % intervals."""
    fig = new_figure((7.0, 4.5))
    ax = fig.subplots()
    d = np.asarray(run.delays)
    for name, est in run.success.items():
        r = np.array([e.rate for e in est])
        lo = np.array([e.ci_low for e in est])
        hi = np.array([e.ci_high for e in est])
        ax.plot(d, r, "o-", color=COLOURS[name], ms=3, label=name)
        ax.fill_between(d, lo, hi, color=COLOURS[name], alpha=0.2)
    ax.axvline(run.scenario.release.delay_max, color="k", ls=":", lw=0.8, label="D")
    ax.set_xlabel("delay uniform in [0, D'], D' [s]")
    ax.set_ylabel("success rate")
    ax.set_ylim(-0.02, 1.02)
    ax.legend(fontsize=7)
    return fig


def throw_animation(run: Any, path: str | Path, name: str, states: FloatArray,
                    fps: int = 25) -> Path:
    """``throw.gif``: the throw ``name`` (control-grid ``states``) and the ball's flight
    after a release at the window's middle (Pillow writer)."""
    from matplotlib.animation import FuncAnimation, PillowWriter

    arm = run.arm
    t = run.throws[name]
    X = states
    k_rel = t.window_start_index + max(t.window_steps, 0) // 2
    x_rel = X[min(k_rel, X.shape[0] - 1)]
    f = arm.flight(x_rel)
    t_fly = float(f.t_cross) + 0.1
    stride = max(1, int(round(1.0 / (fps * t.dt))))
    frames_arm = list(range(0, min(k_rel, X.shape[0] - 1) + 1, stride))
    fly = np.arange(0.0, t_fly, 1.0 / fps)
    fig = new_figure((6.4, 4.0))
    ax = fig.subplots()
    ax.set_xlim(-1.2, arm.target[0] + 0.4)
    ax.set_ylim(-1.2, 1.6)
    ax.set_aspect("equal")
    _draw_basket(ax, arm)
    (links,) = ax.plot([], [], "k-", lw=3)
    (ball,) = ax.plot([], [], "o", color="tab:red", ms=6)
    l1 = arm.link_lengths[0]

    def arm_at(x: FloatArray) -> tuple[list[float], list[float]]:
        e = l1 * np.array([np.cos(x[0]), np.sin(x[0])])
        p, _ = arm.tip(x)
        return [0, e[0], p[0]], [0, e[1], p[1]]

    def draw(i: int) -> tuple[Any, ...]:
        if i < len(frames_arm):
            x = X[frames_arm[i]]
            links.set_data(*arm_at(x))
            p, _ = arm.tip(x)
            ball.set_data([p[0]], [p[1]])
        else:
            s = fly[i - len(frames_arm)]
            links.set_data(*arm_at(x_rel))
            b = arm.after_transition(x_rel, [s])[0, 0]
            ball.set_data([b[0]], [b[1]])
        return links, ball

    anim = FuncAnimation(fig, draw, frames=len(frames_arm) + fly.size, blit=False)
    out = Path(path)
    anim.save(str(out), writer=PillowWriter(fps=fps))
    return out
