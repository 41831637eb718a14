"""What the throw's figures and animation show, computed from a run (no drawing here).

:func:`throw_views` turns a :class:`~robustjump.throwing.pipeline.ThrowRun` into plain
arrays: sections of the release preimage with the windows projected on them, the arm's
poses and the ball's arcs for several delays, the torques, the success curves and the
frames of ``throw.gif``.  The functions of :mod:`robustjump.plots.throw` draw them and
compute nothing.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from robustjump.core import checks
from robustjump.throwing.arm import ThrowingArm
from robustjump.throwing.pipeline import Throw, ThrowRun, release_states, throw_states

__all__ = ["ArmScene", "SectionView", "StrobeView", "ThrowCurves", "ThrowFrames",
           "ThrowViews", "arm_points", "throw_frames", "throw_views"]

FloatArray = NDArray[np.float64]

#: The delays of the ball arcs of the strobe figures, s.
STROBE_DELAYS: tuple[float, ...] = (0.0, 0.02, 0.04, 0.08)


@dataclass(frozen=True, eq=False)
class ArmScene:
    """The fixed parts of the arm's plane: the shoulder, the basket, the reach.

    Attributes
    ----------
    target : ndarray, shape (2,)
        Centre of the basket's opening, m.
    half_width : float
        Half-width of the opening, m.
    reach : float
        :math:`l_1 + l_2`, m.
    """

    target: FloatArray
    half_width: float
    reach: float


@dataclass(frozen=True, eq=False)
class SectionView:
    """A 2-D section of the 4-D release preimage through the nominal release state.

    Attributes
    ----------
    axes : (int, int)
        The state coordinates on the horizontal and vertical axes.
    names, units : (str, str)
        Their names and units.
    a, b : ndarray, shapes (na,) and (nb,)
        The grid of the section.
    margin : ndarray, shape (nb, na)
        Release margin (<= 0: the ball lands in the basket), m.
    nominal : ndarray, shape (2,)
        The nominal release state, projected.
    windows : dict of str to ndarray, shape (k, 2)
        The control-grid states of each throw's window, projected.
    stays : dict of str to float
        Each throw's time in the release preimage, s.
    """

    axes: tuple[int, int]
    names: tuple[str, str]
    units: tuple[str, str]
    a: FloatArray
    b: FloatArray
    margin: FloatArray
    nominal: FloatArray
    windows: dict[str, FloatArray]
    stays: dict[str, float]


@dataclass(frozen=True, eq=False)
class StrobeView:
    """One throw drawn as a strobe: the arm every few steps and the ball's arcs.

    Attributes
    ----------
    name : str
    arms : ndarray, shape (k, 3, 2)
        Shoulder, elbow and tip at every few control steps up to the release command, m.
    times : ndarray, shape (k,)
        Their times, s.
    delays : ndarray, shape (d,)
        Delays after the release command, s.
    arcs : list of ndarray, shape (T, 2)
        The ball's path after a release at each delay, m.
    caught : ndarray of bool, shape (d,)
        Whether each lands in the basket.
    stay : float
        Time in the release preimage, s.
    scene : ArmScene
    """

    name: str
    arms: FloatArray
    times: FloatArray
    delays: FloatArray
    arcs: list[FloatArray]
    caught: NDArray[np.bool_]
    stay: float
    scene: ArmScene


@dataclass(frozen=True, eq=False)
class ThrowCurves:
    """Torques and success rates of every throw.

    Attributes
    ----------
    torques : dict of str to ndarray, shape (N, 2)
        Joint torques held over each step, N m.
    dt : dict of str to float
    release : dict of str to int
        Step of the release command.
    window_steps : dict of str to int
    limits : ndarray, shape (2,)
        Torque limits of the two joints, N m.
    delay_max : ndarray, shape (m,)
        The D' of the success curves, s.
    success, ci_low, ci_high : dict of str to ndarray, shape (m,)
        Success rate and its 95 % interval, with the delay uniform in [0, D'].
    samples : int
        Samples per point of the curves.
    delay_design : float
        The delay the throws are designed for, D, s.
    at_design : dict of str to (float, float, float, int)
        Success rate, interval and samples at D (the large run).
    """

    torques: dict[str, FloatArray]
    dt: dict[str, float]
    release: dict[str, int]
    window_steps: dict[str, int]
    limits: FloatArray
    delay_max: FloatArray
    success: dict[str, FloatArray]
    ci_low: dict[str, FloatArray]
    ci_high: dict[str, FloatArray]
    samples: int
    delay_design: float
    at_design: dict[str, tuple[float, float, float, int]]


@dataclass(frozen=True, eq=False)
class ThrowFrames:
    """The frames of ``throw.gif``: the arm's swing, then the ball's flight.

    Attributes
    ----------
    t : ndarray, shape (k,)
        Time from the start, s.
    arms : ndarray, shape (k, 3, 2)
        Shoulder, elbow and tip, m.
    ball : ndarray, shape (k, 2)
        The ball, m.
    released : ndarray of bool, shape (k,)
        Whether the ball has left the hand.
    t_release : float
        When the ball leaves the hand (the window's middle), s.
    caught : bool
        Whether the ball lands in the basket.
    frame_dt : float
        Time between frames, s.
    name : str
        The throw.
    scene : ArmScene
    """

    t: FloatArray
    arms: FloatArray
    ball: FloatArray
    released: NDArray[np.bool_]
    t_release: float
    caught: bool
    frame_dt: float
    name: str
    scene: ArmScene


@dataclass(frozen=True, eq=False)
class ThrowViews:
    """Everything the throw's figures draw (:func:`throw_views`)."""

    sections: list[SectionView]
    strobes: dict[str, StrobeView]
    curves: ThrowCurves
    frames: ThrowFrames


def arm_points(arm: ThrowingArm, X: FloatArray) -> FloatArray:
    """Shoulder, elbow and tip of each state of ``X`` ``(k, 4)``, shape ``(k, 3, 2)``."""
    checks.instance(arm, "arm", ThrowingArm)
    X = np.atleast_2d(np.asarray(X, float))
    l1 = arm.link_lengths[0]
    elbow = l1 * np.column_stack([np.cos(X[:, 0]), np.sin(X[:, 0])])
    tip, _ = arm.tip(X)
    return np.stack([np.zeros_like(elbow), elbow, tip], axis=1)


def _scene(arm: ThrowingArm) -> ArmScene:
    return ArmScene(np.asarray(arm.target, float), float(arm.half_width), float(arm.reach))


def _arc(arm: ThrowingArm, x: FloatArray, points: int = 120) -> FloatArray:
    t_end = float(arm.flight(x).t_cross) * 1.05 + 0.05
    return arm.after_transition(x, np.linspace(0.0, t_end, points))[:, 0]


def _section(run: ThrowRun, states: dict[str, FloatArray], axes: tuple[int, int],
             radius: tuple[float, float], resolution: int) -> SectionView:
    arm, x0 = run.arm, run.nominal
    i, j = axes
    a = np.linspace(x0[i] - radius[0], x0[i] + radius[0], resolution)
    b = np.linspace(x0[j] - radius[1], x0[j] + radius[1], resolution)
    A, B = np.meshgrid(a, b)
    X = np.broadcast_to(x0, A.shape + (4,)).copy()
    X[..., i], X[..., j] = A, B
    windows = {}
    for name, t in run.throws.items():
        k = t.window_start_index
        windows[name] = states[name][k:k + max(t.window_steps, 0) + 1][:, [i, j]]
    return SectionView(axes, (arm.state_names[i], arm.state_names[j]),
                       (arm.state_units[i], arm.state_units[j]), a, b,
                       np.asarray(arm.goal_margin(X), float), x0[[i, j]].copy(), windows,
                       {n: t.time_in_preimage_nonlinear for n, t in run.throws.items()})


def _strobe(run: ThrowRun, name: str, states: FloatArray,
            delays: Sequence[float]) -> StrobeView:
    arm, t = run.arm, run.throws[name]
    upto = min(t.window_start_index, states.shape[0] - 1)
    ks = np.unique(np.append(np.arange(0, upto + 1, max(1, (upto + 1) // 24)), upto))
    rel = release_states(arm, t, delays)
    arcs = [_arc(arm, x) for x in rel]
    caught = np.asarray(arm.goal_margin(rel) <= 0.0, bool)
    return StrobeView(name, arm_points(arm, states[ks]), ks * t.dt,
                      np.asarray(delays, float), arcs, caught, t.time_in_preimage_nonlinear,
                      _scene(arm))


def _curves(run: ThrowRun) -> ThrowCurves:
    th = run.throws

    def arr(attr: str) -> dict[str, FloatArray]:
        return {n: np.array([getattr(e, attr) for e in est], float)
                for n, est in run.success.items()}

    samples = max((e.samples for est in run.success.values() for e in est), default=1)
    return ThrowCurves(
        torques={n: np.asarray(t.torque, float) for n, t in th.items()},
        dt={n: float(t.dt) for n, t in th.items()},
        release={n: int(t.window_start_index) for n, t in th.items()},
        window_steps={n: int(t.window_steps) for n, t in th.items()},
        limits=np.asarray(run.arm.torque_limits, float),
        delay_max=np.asarray(run.delays, float), success=arr("rate"), ci_low=arr("ci_low"),
        ci_high=arr("ci_high"), samples=int(samples),
        delay_design=float(run.scenario.release.delay_max),
        at_design={n: (e.rate, e.ci_low, e.ci_high, e.samples)
                   for n, e in run.success_at_D.items()})


def throw_frames(arm: ThrowingArm, throw: Throw, states: FloatArray | None = None,
                 fps: float = 25.0, after: float = 0.15) -> ThrowFrames:
    """The frames of the throw's animation, released at the middle of its window.

    Parameters
    ----------
    arm : ThrowingArm
    throw : Throw
    states : ndarray, optional
        The throw's control-grid states (:func:`~robustjump.throwing.pipeline.throw_states`).
    fps : float
        Frames per second.
    after : float
        Time drawn after the ball reaches the basket's height, s.
    """
    checks.instance(arm, "arm", ThrowingArm)
    checks.instance(throw, "throw", Throw)
    X = throw_states(arm, throw) if states is None else states
    dt = throw.dt
    delay = 0.5 * max(throw.window_steps, 0) * dt
    x_rel = release_states(arm, throw, [delay])[0]
    t_rel = throw.window_start_index * dt + delay
    frame_dt = 1.0 / fps
    t_swing = np.arange(0.0, t_rel, frame_dt)
    k = np.clip(np.round(t_swing / dt).astype(int), 0, X.shape[0] - 1)
    swing = arm_points(arm, X[k]) if k.size else np.empty((0, 3, 2))
    t_fly = np.arange(0.0, float(arm.flight(x_rel).t_cross) + after, frame_dt)
    # the arm goes on along its torques (the last one held at the end of the grid)
    kf = np.clip(np.round((t_rel + t_fly) / dt).astype(int), 0, X.shape[0] - 1)
    held = arm_points(arm, X[kf])
    ball = np.concatenate([swing[:, 2], arm.after_transition(x_rel, t_fly)[:, 0]])
    return ThrowFrames(
        t=np.concatenate([t_swing, t_rel + t_fly]), arms=np.concatenate([swing, held]),
        ball=ball, released=np.concatenate([np.zeros(t_swing.size, bool),
                                            np.ones(t_fly.size, bool)]),
        t_release=float(t_rel), caught=bool(arm.goal_margin(x_rel) <= 0.0),
        frame_dt=frame_dt, name=throw.name, scene=_scene(arm))


def throw_views(run: ThrowRun, *, resolution: int = 160,
                delays: Sequence[float] = STROBE_DELAYS, fps: float = 25.0) -> ThrowViews:
    """What every figure and the animation of a throw run show.

    Parameters
    ----------
    run : ThrowRun
    resolution : int
        Grid points per side of each preimage section.
    delays : sequence of float
        Delays of the ball arcs in the strobe figures, s.
    fps : float
        Frames per second of the animation.
    """
    checks.instance(run, "run", ThrowRun)
    states = {name: throw_states(run.arm, t) for name, t in run.throws.items()}
    sections = [_section(run, states, (0, 1), (1.2, 1.2), resolution),
                _section(run, states, (2, 3), (10.0, 10.0), resolution)]
    best = run.best.name
    strobes = {n: _strobe(run, n, states[n], delays) for n in dict.fromkeys((best,
                                                                              "arbitrary"))}
    frames = throw_frames(run.arm, run.best, states[best], fps=fps)
    return ThrowViews(sections, strobes, _curves(run), frames)
