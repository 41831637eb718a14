"""Figures of the throw: preimage sections, arm strobe with ball arcs, torques, failure.

Each function draws what :func:`robustjump.throwing.views.throw_views` computed (the
sections' margins, the arm's poses, the ball's arcs, the frames of the animation); nothing
here simulates the arm or the ball.  The figures are laid out with fixed margins
(:func:`robustjump.plots.style.fixed_layout`) and their legends sit outside the axes.

* :func:`figure_throw_sections` -- two sections of the 4-D release preimage with the windows;
* :func:`figure_throw_strobe` -- the arm up to the release command and the ball's arcs;
* :func:`figure_throw_torques` -- both joint torques of every throw, limits and window;
* :func:`figure_throw_failure` -- the probability of missing the basket against the delay;
* :func:`animate_throw` / :func:`write_throw_animation` -- ``throw.gif`` (and MP4).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib import animation
from matplotlib.artist import Artist
from matplotlib.axes import Axes
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from robustjump.core import checks
from robustjump.plots.animation import frame_canvas, save_animation
from robustjump.plots.base import new_figure
from robustjump.plots.clock import add_clock
from robustjump.plots.preimage import EDGE, FILL
from robustjump.plots.style import (
    TIME,
    axis_label,
    figure_legend,
    fixed_layout,
    legend_height,
    plan_colour,
    plan_name,
    style_context,
    styled,
)
from robustjump.plots.validation import failure_axis, failure_floor, plot_failure
from robustjump.throwing.views import ArmScene, SectionView, StrobeView, ThrowCurves, ThrowFrames

__all__ = ["animate_throw", "figure_throw_failure", "figure_throw_sections",
           "figure_throw_strobe", "figure_throw_torques", "write_throw_animation"]

#: Colours of the ball's arcs, one per delay.
ARC_COLOURS = ("tab:green", "tab:blue", "tab:purple", "tab:red", "tab:brown", "tab:pink")
_SYMBOLS = {"q1": r"$q_1$", "q2": r"$q_2$", "q1dot": r"$\dot q_1$", "q2dot": r"$\dot q_2$"}
_WHAT = {"q1": "shoulder angle", "q2": "elbow angle", "q1dot": "shoulder rate",
         "q2dot": "elbow rate"}


def _state_label(name: str, unit: str) -> str:
    return axis_label(f"{_WHAT.get(name, name)} {_SYMBOLS.get(name, name)}", unit)


def _basket(ax: Axes, scene: ArmScene, *, label: bool = True) -> Line2D:
    x, y = (float(v) for v in scene.target)
    w = scene.half_width
    depth = max(0.1, 3.0 * w)
    (line,) = ax.plot([x - w, x - w, x + w, x + w], [y + depth, y, y, y + depth], "-",
                      color="k", lw=2.0, solid_joinstyle="miter",
                      label=f"basket (opening {2 * w:g} m at y = {y:g} m)" if label else "_")
    ax.annotate("basket", (x, y + depth), xytext=(0, 5), textcoords="offset points",
                ha="center", va="bottom")
    return line


def _shoulder(ax: Axes) -> Line2D:
    (mark,) = ax.plot([0.0], [0.0], "ks", ms=7, label="shoulder (fixed)")
    ax.annotate("shoulder", (0.0, 0.0), xytext=(-6, -12), textcoords="offset points",
                ha="right")
    return mark


# --------------------------------------------------------------------------- sections
@styled
def figure_throw_sections(sections: Sequence[SectionView]) -> Figure:
    """Sections of the release preimage through the nominal release, with every window.

    Parameters
    ----------
    sections : sequence of SectionView
        One panel each (:func:`robustjump.throwing.views.throw_views` makes two: the
        angles at the nominal rates, the rates at the nominal angles).

    Returns
    -------
    Figure
    """
    sections = checks.instances(sections, "sections", SectionView)
    n = max(1, len(sections))
    names = list(dict.fromkeys(k for s in sections for k in s.windows))
    entries = 2 + len(names)
    below = 0.5 + legend_height(entries, 3)
    fig = new_figure((5.6 * n, 4.6 + below))
    fixed_layout(fig, left=0.8, right=0.25, top=0.75, bottom=0.55 + below, wspace=0.3)
    axes = np.atleast_1d(fig.subplots(1, n)).ravel()
    handles: dict[str, Any] = {}
    for ax, s in zip(axes, sections, strict=False):
        inside = s.margin <= 0.0
        if np.any(inside):
            band = ax.contourf(s.a, s.b, s.margin, levels=[-np.inf, 0.0], colors=[FILL])
            band.set_label("release preimage (the ball lands in the basket)")
            band.legend_edgecolor = EDGE
            handles.setdefault(band.get_label(), band)
            if s.margin.min() < 0.0 < s.margin.max():
                ax.contour(s.a, s.b, s.margin, levels=[0.0], colors=[EDGE], linewidths=0.6)
        for name, w in s.windows.items():
            (line,) = ax.plot(w[:, 0], w[:, 1], ".-", ms=4, lw=1.2,
                              color=plan_colour(name, names),
                              label=f"window: {plan_name(name)} "
                              f"({s.stays.get(name, 0.0):.3f} s in the preimage)")
            handles.setdefault(line.get_label(), line)
        (mark,) = ax.plot(*s.nominal, "*", color="k", ms=10, ls="none",
                          label="nominal release state")
        handles.setdefault(mark.get_label(), mark)
        ax.set_xlim(s.a[0], s.a[-1])
        ax.set_ylim(s.b[0], s.b[-1])
        ax.set_xlabel(_state_label(s.names[0], s.units[0]))
        ax.set_ylabel(_state_label(s.names[1], s.units[1]))
        ax.set_title(f"section in ({_SYMBOLS.get(s.names[0], s.names[0])}, "
                     f"{_SYMBOLS.get(s.names[1], s.names[1])}), the other two at the nominal")
    figure_legend(fig, list(handles.values()), ncols=3)
    fig.suptitle("Release preimage of the throw: sections through the nominal release state, "
                 "with each throw's window projected")
    return fig


# --------------------------------------------------------------------------- strobe
@styled
def figure_throw_strobe(view: StrobeView) -> Figure:
    """The arm every few steps up to the release command, and the ball's arc per delay.

    Parameters
    ----------
    view : StrobeView

    Returns
    -------
    Figure
    """
    checks.instance(view, "view", StrobeView)
    scene = view.scene
    arms = view.arms.reshape(-1, 2)
    pts = np.concatenate([arms, *view.arcs, scene.target[None, :] + [[0.0, 0.3]]])
    lo = pts.min(axis=0) - 0.15
    hi = pts.max(axis=0) + 0.15
    # the arcs go on below the basket: shown down to the arm's lowest point
    lo[1] = max(lo[1], min(float(arms[:, 1].min()), float(scene.target[1]) - 0.3) - 0.15)
    width = 7.2
    height = min(7.0, max(2.6, width * (hi[1] - lo[1]) / (hi[0] - lo[0])))
    entries = 3 + len(view.delays)
    below = 0.5 + legend_height(entries, 2)
    fig = new_figure((width + 1.0, height + 0.8 + below))
    fixed_layout(fig, left=0.75, right=0.25, top=0.8, bottom=0.5 + below)
    ax = fig.subplots()
    ax.set_aspect("equal")
    k = view.arms.shape[0]
    shade = 0.85 - 0.65 * np.arange(k) / max(1, k - 1)
    strokes = LineCollection(list(view.arms), colors=[(s, s, s) for s in shade], linewidths=1.1,
                          label=f"arm, t = 0 to {view.times[-1]:.2f} s (release command; "
                          "darker later)")
    ax.add_collection(strokes)
    handles: list[Any] = [strokes, _shoulder(ax), _basket(ax, scene)]
    for d, arc, ok, c in zip(view.delays, view.arcs, view.caught, ARC_COLOURS, strict=False):
        (line,) = ax.plot(arc[:, 0], arc[:, 1], "-" if ok else "--", color=c, lw=1.3,
                          label=f"ball, release delay {1e3 * d:.0f} ms: "
                          f"{'in the basket' if ok else 'misses'}")
        handles.append(line)
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_xlabel(axis_label("x", "m"))
    ax.set_ylabel(axis_label("y", "m"))
    ax.set_title(f"{plan_name(view.name)} throw: the arm and the ball's flight for several "
                 f"release delays\n(stays {view.stay:.3f} s in the release preimage)")
    figure_legend(fig, handles, ncols=2)
    return fig


# --------------------------------------------------------------------------- torques
@styled
def figure_throw_torques(curves: ThrowCurves) -> Figure:
    """Both joint torques of every throw against time, the limits and the window shaded.

    Parameters
    ----------
    curves : ThrowCurves

    Returns
    -------
    Figure
    """
    checks.instance(curves, "curves", ThrowCurves)
    names = list(curves.torques)
    n = max(1, len(names))
    entries = 2 * n + 4
    below = 0.5 + legend_height(entries, 4)
    fig = new_figure((10.0, 0.9 + 2.1 * n + below))
    fixed_layout(fig, left=0.8, right=0.25, top=0.65, bottom=0.5 + below, hspace=0.55)
    axes = np.atleast_1d(fig.subplots(n, 1, sharex=True)).ravel()
    seen: dict[str, Any] = {}
    span = 1.15 * float(np.max(curves.limits))
    t_end = max((u.shape[0] * curves.dt[k] for k, u in curves.torques.items()), default=1.0)
    for ax, name in zip(axes, names, strict=False):
        u, dt = curves.torques[name], curves.dt[name]
        edges = np.arange(u.shape[0] + 1) * dt
        c = plan_colour(name, names)
        drawn = [
            ax.stairs(u[:, 0], edges, color=c, lw=1.3,
                      label=rf"shoulder $\tau_1$: {plan_name(name)}"),
            ax.stairs(u[:, 1], edges, color=c, lw=1.1, ls="--",
                      label=rf"elbow $\tau_2$: {plan_name(name)}"),
        ]
        for lim, ls, what in ((curves.limits[0], "-", r"$\tau_1$"),
                              (curves.limits[1], ":", r"$\tau_2$")):
            drawn.append(ax.axhline(lim, color="k", ls=ls, lw=0.8,
                                    label=f"limits of {what}"))
            ax.axhline(-lim, color="k", ls=ls, lw=0.8, label="_")
        t0 = curves.release[name] * dt
        steps = curves.window_steps[name]
        if steps > 0:
            drawn.append(ax.axvspan(t0, t0 + steps * dt, color="tab:orange", alpha=0.3, lw=0,
                                    label="window (the ball may leave at any instant)"))
        drawn.append(ax.axvline(t0, color="tab:orange", lw=1.4, label="release command"))
        for artist in drawn:
            seen.setdefault(artist.get_label(), artist)
        ax.set_ylim(-span, span)
        ax.set_xlim(0.0, t_end)
        ax.set_ylabel(axis_label(r"torque $\tau$", "N m"))
        what = f"window {steps} steps ({steps * dt:.3f} s)" if steps > 0 else "no window"
        ax.set_title(f"{plan_name(name)}: {u.shape[0]} steps of {dt:g} s, {what}")
        ax.set_xlabel(TIME)
    for ax in axes[:-1]:  # the time axis is shared: labelled once, at the bottom
        ax.xaxis.label.set_visible(False)
    figure_legend(fig, list(seen.values()), ncols=4)
    fig.suptitle("Joint torques of every throw against time (held over each control step)")
    return fig


# --------------------------------------------------------------------------- failure
@styled
def figure_throw_failure(curves: ThrowCurves) -> Figure:
    """Probability of missing the basket against the largest delay D', on a log axis.

    The delay is uniform in ``[0, D']``; the bands are the 95 % intervals, the dotted line
    the resolution of the sample count (one failure in n), and points without a failure lie
    on a floor below it.  The stars are the large run at the design delay D.

    Parameters
    ----------
    curves : ThrowCurves

    Returns
    -------
    Figure
    """
    checks.instance(curves, "curves", ThrowCurves)
    names = list(curves.success)
    n = curves.samples
    big = max((v[3] for v in curves.at_design.values()), default=n)
    fig = new_figure((10.0, 5.0))
    fixed_layout(fig, left=0.95, right=4.1, top=0.55, bottom=0.6)
    ax = fig.subplots()
    res = failure_axis(ax, n, lowest=big)
    handles: list[Any] = []
    for name in names:
        c = plan_colour(name, names)
        curve = {"success_rate": curves.success[name], "ci_low": curves.ci_low[name],
                 "ci_high": curves.ci_high[name]}
        drawn = plot_failure(ax, curves.delay_max.tolist(), curve, n, colour=c,
                             label=f"{plan_name(name)} ({n} samples per point)")
        handles.append(drawn["line"])
    star = None
    for i, (name, (rate, lo, hi, m)) in enumerate(curves.at_design.items()):
        floor = failure_floor(m)
        y = max(1.0 - rate, floor)
        err = [[y - max(1.0 - hi, floor)], [max(1.0 - lo, floor) - y]]
        cont = ax.errorbar([curves.delay_design], [y], yerr=err, fmt="*", ms=11,
                           color=plan_colour(name, names), mec="k", capsize=3,
                           label=f"at D, {m} samples (95 % interval)" if i == 0 else "_")
        star = star or cont
    dline = ax.axvline(curves.delay_design, color="k", ls="-.", lw=0.9,
                       label=f"design delay D = {curves.delay_design:g} s")
    zero = Line2D([], [], ls="none", marker="v", ms=6, mfc="white", mec="k",
                  label="no failure (on the floor)")
    band = Line2D([], [], color="0.6", lw=6, alpha=0.4, label="95 % confidence interval")
    handles += [h for h in (star, dline, res, zero, band) if h is not None]
    ax.set_xlabel(axis_label("largest delay D': the release delay uniform in [0, D']", "s"))
    ax.set_ylabel(axis_label("failure probability 1 − P(in the basket)", "%"))
    ax.set_title("Probability that the ball misses the basket against the gripper delay")
    ax.legend(handles, [h.get_label() for h in handles], loc="upper left",
              bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0)
    return fig


# --------------------------------------------------------------------------- animation
def _throw_limits(frames: ThrowFrames) -> tuple[np.ndarray, np.ndarray]:
    scene = frames.scene
    pts = np.concatenate([frames.arms.reshape(-1, 2), frames.ball,
                          scene.target[None, :] + [[0.0, 0.3]],
                          [[-scene.reach, -scene.reach], [scene.reach, scene.reach]]])
    lo, hi = pts.min(axis=0) - 0.2, pts.max(axis=0) + 0.2
    lo[1] = max(lo[1], min(-scene.reach, float(scene.target[1])) - 0.2)
    return lo, hi


def animate_throw(frames: ThrowFrames, *, size: tuple[float, float] = (10.0, 7.2),
                  dpi: float = 100.0) -> tuple[Figure, animation.FuncAnimation]:
    """The figure and the animation of a throw (:func:`write_throw_animation` saves it).

    Parameters
    ----------
    frames : ThrowFrames
    size : (float, float)
        Figure size, inches (``size * dpi`` pixels).
    dpi : float

    Returns
    -------
    (Figure, FuncAnimation)
    """
    checks.instance(frames, "frames", ThrowFrames)
    with style_context():
        return _animate(frames, size, dpi)


def _animate(frames: ThrowFrames, size: tuple[float, float],
             dpi: float) -> tuple[Figure, animation.FuncAnimation]:
    fig = new_figure(size, dpi=dpi)
    frame_canvas(fig)
    fixed_layout(fig, left=0.8, right=0.3, top=0.6, bottom=0.6 + legend_height(6, 3))
    ax = fig.subplots()
    lo, hi = _throw_limits(frames)
    ax.set_aspect("equal")
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_xlabel(axis_label("x", "m"))
    ax.set_ylabel(axis_label("y", "m"))
    handles: list[Any] = [_shoulder(ax), _basket(ax, frames.scene)]
    (links,) = ax.plot([], [], "-o", color="0.25", lw=4, ms=5, solid_capstyle="round",
                       animated=True, label="arm (shoulder, elbow, hand)")
    (trail,) = ax.plot([], [], "-", color="tab:red", lw=1.0, alpha=0.6, animated=True,
                       label="path of the ball")
    (ball,) = ax.plot([], [], "o", color="tab:red", mec="k", ms=9, animated=True,
                      label="ball")
    handles += [links, trail, ball]
    outcome = "lands in the basket" if frames.caught else "misses the basket"
    ax.set_title(f"{plan_name(frames.name)} throw: released at t = {frames.t_release:.3f} s "
                 f"(the window's middle), the ball {outcome}")
    figure_legend(fig, handles, ncols=3)
    clock = add_clock(ax, columns=24)
    moving: list[Artist] = [links, trail, ball, clock.image]
    first_flight = int(np.argmax(frames.released)) if np.any(frames.released) else len(
        frames.t)

    def update(k: int) -> list[Artist]:
        arm = frames.arms[k]
        links.set_data(arm[:, 0], arm[:, 1])
        j = first_flight if k >= first_flight else k
        trail.set_data(frames.ball[j : k + 1, 0], frames.ball[j : k + 1, 1])
        ball.set_data([frames.ball[k, 0]], [frames.ball[k, 1]])
        what = "ball in flight" if frames.released[k] else "swing, ball in the hand"
        clock.set_text(f"t = {frames.t[k]:6.3f} s\n{what}")
        return moving

    anim = animation.FuncAnimation(fig, update, frames=len(frames.t), blit=False,
                                   interval=1000.0 * frames.frame_dt, repeat=False)
    return fig, anim


def write_throw_animation(path: str | Path, frames: ThrowFrames, *, mp4: bool = True,
                          dpi: float = 100.0) -> list[Path]:
    """Write ``throw.gif`` (Pillow writer) and, with ffmpeg, the MP4 beside it.

    Parameters
    ----------
    path : str or Path
        The GIF; the MP4 gets the suffix ``.mp4``.
    frames : ThrowFrames
    mp4 : bool
        Also write the MP4 when ffmpeg is installed.
    dpi : float
        Pixels per inch (the figure is 10 x 7.2 inches: 1000 x 720 pixels at 100).

    Returns
    -------
    list of Path
        The files written.
    """
    checks.path(path, "path")
    checks.instance(frames, "frames", ThrowFrames)
    fps = max(1, int(round(1.0 / frames.frame_dt)))
    return save_animation(lambda: _animate(frames, (10.0, 7.2), dpi)[1], Path(path), fps, dpi,
                          mp4)
