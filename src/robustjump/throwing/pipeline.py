"""The throw, end to end, through the core: arbitrary, most-robust and non-convex throws.

:func:`run_throw` takes a :class:`~robustjump.throwing.scenario.ThrowScenario` and

1. resolves the nominal release state (``"auto"``:
   :func:`~robustjump.throwing.release.auto_release`) and plans the *arbitrary* throw, the
   smoothest swing from the start to it
   (:func:`~robustjump.throwing.swing.smoothest_swing`), the release commanded on arrival;
2. linearises the arm at the nominal release state
   (:func:`robustjump.core.subset.linearized_model`), certifies a convex subset of the
   release preimage around it in 4-D
   (a slab between two planes parallel to the tangent plane of :math:`x_{cross} = x_T`, cut
   by a box; :func:`robustjump.core.subset.user_subset`, shrunk until certified), and solves
   Problems 2-5 there with both torques (:mod:`robustjump.core.synthesis`); the
   *most-robust* throw is the swing to the Problem 4 window's first state followed by its
   torques;
3. starts the non-convex SCP on the nonlinear arm
   (:func:`robustjump.core.scp.non_convex_most_robust`) from the free-fall carry
   (:func:`~robustjump.throwing.release.freefall_carry`): the *non-convex* throw is the
   swing to the SCP window's first state
   followed by its torques;
4. re-simulates every throw from the start with the adaptive integrator and measures its
   continuous time in the release preimage from the release command
   (:func:`robustjump.core.windowcheck.window_time_in_goal`), and estimates the success
   rate against the delay, uniform in ``[0, D']`` (:func:`success_vs_delay`).

The free-fall carries of step 3 are searched first: without one the run has no answer,
and it is refused before any swing is planned.  Past the end of its torques a throw holds
the last torque (the convention of :mod:`robustjump.core.montecarlo`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from threadpoolctl import threadpool_limits

from robustjump.core import checks, integrate
from robustjump.core.maneuver import input_bounds
from robustjump.core.montecarlo import estimate_success
from robustjump.core.polytope import Polytope
from robustjump.core.scp import NonConvexResult, ScpSettings, non_convex_most_robust
from robustjump.core.stats import SuccessEstimate
from robustjump.core.subset import linearized_model, user_subset
from robustjump.core.synthesis import (
    feasible_trajectory,
    min_norm_trajectory,
    most_precise,
    most_robust,
)
from robustjump.core.windowcheck import window_time_in_goal
from robustjump.errors import (
    CertificationError,
    ConfigError,
    DimensionError,
    InfeasibleError,
    RegionError,
    UnreachableError,
)
from robustjump.throwing.arm import ThrowingArm
from robustjump.throwing.release import (
    LONGER_SWINGS,
    Carry,
    auto_release,
    carry_states,
    freefall_carries,
    release_candidates,
)
from robustjump.throwing.scenario import ThrowScenario
from robustjump.throwing.swing import SWING_PATIENCE, smoothest_swing

__all__ = ["Throw", "ThrowRun", "measure_throw", "non_convex_throw", "release_states",
           "success_vs_delay",
           "throw_states",
           "slab_subset", "window_candidates",
           "run_throw"]

FloatArray = NDArray[np.float64]
Progress = Callable[[str], None]


@dataclass(frozen=True, eq=False)
class Throw:
    """A whole throw from the start state.

    Attributes
    ----------
    name : str
    start : ndarray, shape (4,)
    torque : ndarray, shape (N, 2)
        N m, held over steps of ``dt``; the last is held past the end.
    dt : float
    window_start_index : int
        Step at which the release is commanded.
    window_steps : int
        Steps of the synthesised window (the delays it is designed to tolerate).
    time_in_preimage_nonlinear : float
        Continuous stay in the release preimage from the release command, re-simulated
        from the start with the adaptive integrator, s.
    """

    name: str
    start: FloatArray
    torque: FloatArray
    dt: float
    window_start_index: int
    window_steps: int
    time_in_preimage_nonlinear: float

    def summary(self) -> dict[str, Any]:
        """The ``summary.json`` entry of the throw."""
        return {
            "start": self.start.tolist(), "torque": self.torque.tolist(), "dt": self.dt,
            "window_start_index": self.window_start_index, "window_steps": self.window_steps,
            "time_in_preimage_nonlinear": self.time_in_preimage_nonlinear,
        }


def measure_throw(arm: ThrowingArm, start: ArrayLike, torque: ArrayLike, dt: float,
                  window_start_index: int, horizon: float) -> float:
    """Continuous time in the release preimage from the release command (DOP853), s."""
    checks.instance(arm, "arm", ThrowingArm)
    start = checks.state(start, arm.state_dim, "start")
    u = integrate.inputs_array(arm, torque, "torque")
    if not u.shape[0]:
        raise DimensionError("torque must hold at least one step")
    k = checks.integer(window_start_index, "window_start_index", 0, u.shape[0])
    dt = checks.step_length(dt)
    horizon = checks.positive(horizon, "horizon")
    sim = integrate.simulate(arm, start, u[:k], dt) if k else None
    x = sim.states[-1] if sim is not None else start
    rest = u[k:] if k < u.shape[0] else u[-1:]
    return float(window_time_in_goal(arm, x, rest, dt, horizon)["t_exit"])


def _grid(arm: ThrowingArm, throw: Throw, until: float) -> tuple[FloatArray, FloatArray]:
    """RK4 states on the control grid up to ``until`` s, and the torques (last one held)."""
    steps = int(np.ceil(until / throw.dt)) + 1
    u = throw.torque
    if steps > u.shape[0]:
        u = np.vstack([u, np.repeat(u[-1:], steps - u.shape[0], axis=0)])
    X = integrate.rollout(arm, throw.start, u[:steps], throw.dt, 4)
    assert isinstance(X, np.ndarray)
    return X, u[:steps]


def throw_states(arm: ThrowingArm, throw: Throw) -> FloatArray:
    """RK4 states of a throw on its control grid, ``(N + 1, 4)``."""
    checks.instance(arm, "arm", ThrowingArm)
    checks.instance(throw, "throw", Throw)
    X = integrate.rollout(arm, throw.start, throw.torque, throw.dt, 4)
    assert isinstance(X, np.ndarray)
    return X


def release_states(arm: ThrowingArm, throw: Throw, delays: ArrayLike,
                   grid: tuple[FloatArray, FloatArray] | None = None) -> FloatArray:
    """States at the release command plus each delay (RK4 on the control grid), (k, 4).

    ``grid`` (states and torques on the control grid, long enough) saves the rollout.
    """
    checks.instance(arm, "arm", ThrowingArm)
    checks.instance(throw, "throw", Throw)
    d = np.asarray(delays, float)
    t = throw.window_start_index * throw.dt + d
    X, u = _grid(arm, throw, float(t.max()) if d.size else 0.0) if grid is None else grid
    steps = u.shape[0]
    j = np.clip(np.floor(t / throw.dt + 1e-12).astype(int), 0, steps - 1)
    h = np.clip(t - j * throw.dt, 0.0, None)
    return integrate.advance(arm, X[j], u[j], h, 4)


def success_vs_delay(arm: ThrowingArm, throw: Throw, delay_max: Sequence[float],
                     samples: int, seed: int = 0) -> list[SuccessEstimate]:
    """Success rate (Wilson 95 % interval) with the delay uniform in ``[0, D']`` per ``D'``."""
    checks.instance(arm, "arm", ThrowingArm)
    checks.instance(throw, "throw", Throw)
    rng = np.random.default_rng(seed)
    grid = _grid(arm, throw, throw.window_start_index * throw.dt + max(delay_max, default=0.0))
    out = []
    for D in delay_max:
        d = rng.uniform(0.0, float(D), samples)
        out.append(estimate_success(arm, release_states(arm, throw, d, grid)))
    return out


@dataclass(frozen=True, eq=False)
class ThrowRun:
    """Everything :func:`run_throw` computed.

    Attributes
    ----------
    scenario : ThrowScenario
    arm : ThrowingArm
    nominal : ndarray, shape (4,)
    throws : dict of str to Throw
        ``"arbitrary"``, ``"most_robust"``, ``"non_convex"``.
    synthesis : dict
        Problems 2-5 on the linearisation: steps, objectives and solve times.
    subset : dict
        The certified convex subset: half-widths, slab, certificate.
    carry : Carry
    delays : list of float
        The ``D'`` of the success curves, s.
    success : dict of str to list of SuccessEstimate
    success_at_D : dict of str to SuccessEstimate
    timings : dict of str to float
    """

    scenario: ThrowScenario
    arm: ThrowingArm
    nominal: FloatArray
    throws: dict[str, Throw]
    synthesis: dict[str, Any]
    subset: dict[str, Any]
    carry: Carry
    delays: list[float]
    success: dict[str, list[SuccessEstimate]]
    success_at_D: dict[str, SuccessEstimate]
    timings: dict[str, float] = field(default_factory=dict)

    @property
    def best(self) -> Throw:
        """The most robust of ``most_robust`` and ``non_convex`` (longest time in the
        preimage)."""
        a, b = self.throws["most_robust"], self.throws["non_convex"]
        return a if a.time_in_preimage_nonlinear >= b.time_in_preimage_nonlinear else b

    def summary(self) -> dict[str, Any]:
        """The ``summary.json`` of a run."""
        arb = self.throws["arbitrary"].time_in_preimage_nonlinear
        best = self.best
        return {
            "system": "throw",
            "scenario": self.scenario.resolved_dict(),
            "nominal_release": self.nominal.tolist(),
            "trajectories": {k: t.summary() for k, t in self.throws.items()},
            "best": best.name,
            "ratio_best_to_arbitrary": (best.time_in_preimage_nonlinear / arb
                                        if arb > 0 else None),
            "synthesis": {k: {f: x for f, x in v.items() if f != "solve_time"}
                          for k, v in self.synthesis.items()},
            "subset": self.subset,
            "carry": {"duration": self.carry.duration, "launch": self.carry.launch.tolist(),
                      "elbow": self.carry.elbow,
                      "max_abs_torque": np.abs(self.carry.torques).max(axis=0).tolist()},
            "success_vs_delay": {
                "delay_max": self.delays,
                **{k: [e.to_dict() for e in v] for k, v in self.success.items()},
            },
            "success_at_delay_max": {k: e.to_dict() for k, e in self.success_at_D.items()},
        }

    def timing_summary(self) -> dict[str, Any]:
        """The ``timings.json`` of a run: the wall time of every stage and of every solve of
        Problems 2-5, s (apart from :meth:`summary`, so that it does not depend on the
        clock)."""
        return {**self.timings, "synthesis": {k: float(v["solve_time"])
                                              for k, v in self.synthesis.items()
                                              if "solve_time" in v}}


def slab_subset(arm: ThrowingArm, nominal: FloatArray, dt: float, max_steps: int,
                 half_steps: float = 3.0, across: float = 0.05, fraction: float = 0.5,
                 tries: int = 8) -> tuple[Polytope, dict[str, Any]]:
    """A certified convex subset of the release preimage about ``nominal``: a slab between
    two planes parallel to the tangent plane of :math:`x_{cross} = x_T`, long along the
    free-fall direction of motion (in which :math:`x_{cross}` does not change) and short
    across it; its length and width shrunk by 0.6 until
    :func:`robustjump.core.subset.user_subset` certifies it, then, if none was, its
    half-width across the basket too, from at most half a turn."""
    checks.instance(arm, "arm", ThrowingArm)
    nominal = checks.state(nominal, arm.state_dim, "nominal")
    dt = checks.step_length(dt)
    max_steps = checks.integer(max_steps, "max_steps", 1)
    grad = arm.goal_constraints(nominal[None])[1][0, 0]  # gradient of x_cross
    g_norm = float(np.linalg.norm(grad))
    n = grad / g_norm
    # the free-fall motion through the nominal state (tip on the ball's parabola)
    pos, vel = arm.tip(nominal)
    xs, _ = carry_states(arm, np.array([pos, vel]), np.array([-1e-4, 1e-4]),
                         float(np.sign(nominal[1]) or 1.0))
    d = (xs[1] - xs[0]) / 2e-4
    speed = float(np.linalg.norm(d))
    d = d - (d @ n) * n
    d /= np.linalg.norm(d)
    basis = np.linalg.qr(np.column_stack([n, d, np.eye(4)[:, :2]]))[0]
    t1, t2 = basis[:, 2], basis[:, 3]
    e = float(arm.flight(nominal[None]).x_cross[0] - arm.target[0])
    last: Exception | None = None
    # the slab's half-width across x_cross = x_T; no more than half a turn (a wide basket's
    # slab reaches where x_cross is far from linear: the second pass shrinks it too)
    w0 = min(fraction * arm.half_width / g_norm, math.pi)
    for k in range(2 * tries):
        s = 0.6 ** (k % tries)
        w = w0 * (1.0 if k < tries else s)
        L = half_steps * speed * dt * s
        r = across * s
        F = np.vstack([n, -n, d, -d, t1, -t1, t2, -t2])
        off = np.array([w - e / g_norm, w + e / g_norm, L, L, r, r, r, r])
        g = off + F @ nominal
        try:
            res = user_subset(arm, F, g, nominal, dt, max_steps,
                              certify_options={"initial_cells": 4, "target_fraction": 0.0,
                                               "max_evaluations": 400_000})
        except (CertificationError, RegionError) as err:  # RegionError: too thin for Qhull
            last = err
            continue
        return res.polytope, {"F": F.tolist(), "g": g.tolist(), "scale": s,
                              "along_half_length": L, "across_half_width": r,
                              "slab_half_width": w,
                              "certificate": res.certificate.to_dict(),
                              "window_steps": res.window_steps}
    raise CertificationError(f"no slab about the nominal release could be certified: {last}")


def _carry_init(arm: ThrowingArm, carry: Carry, dt: float, offset: int
                ) -> tuple[FloatArray, FloatArray]:
    """The carry from sample ``offset`` as a plan: first state and midpoint torques."""
    step = int(round(dt / float(carry.times[1] - carry.times[0])))
    idx = np.arange(offset + step // 2, carry.times.size - step // 2, step)
    lo, hi = input_bounds(arm)
    return carry.states[offset].copy(), np.clip(carry.torques[idx], lo, hi)


def _carry_box(carry: Carry, rates: ArrayLike) -> FloatArray:
    """The SCP's neighbourhood box about a carry, rates within their limits, (2, 4)."""
    lim = np.asarray(rates, float)
    lo = carry.states.min(axis=0) - np.array([0.3, 0.3, 3.0, 3.0])
    hi = carry.states.max(axis=0) + np.array([0.3, 0.3, 3.0, 3.0])
    lo[2:] = np.maximum(lo[2:], -lim)
    hi[2:] = np.minimum(hi[2:], lim)
    return np.vstack([lo, hi])


def _scaled_distance(a: FloatArray, b: FloatArray) -> FloatArray:
    """Largest coordinate difference, rates scaled by 0.1 s (rad)."""
    return np.max(np.abs(a - b) * np.array([1.0, 1.0, 0.1, 0.1]), axis=-1)


def window_candidates(carries: Sequence[Carry], path: FloatArray, D: float,
                      others: int = 6, offsets: Sequence[int] = (20, 40)
                      ) -> list[tuple[Carry, int]]:
    """Carries and start samples to try for the non-convex window, in order.

    First the longest carry from its first sample.  Then ``others`` of: the longest carry
    from ``offsets`` samples in, and the other carries at least ``D`` long and distinct
    (start states more than 0.3 apart, rates scaled by 0.1 s) from their first sample;
    those whose start lies nearest to ``path`` (the states of the arbitrary swing, known to
    be reachable) first.
    """
    carries = checks.instances(carries, "carries", Carry)
    checks.array(path, "path", finite=False)
    D = checks.non_negative(D, "D")
    others = checks.integer(others, "others", 0)
    if isinstance(offsets, (str, bytes)) or not hasattr(offsets, "__iter__"):
        raise ConfigError(f"offsets must be a list of integers, got {type(offsets).__name__}")
    offsets = [checks.integer(o, f"offsets[{i}]", 0) for i, o in enumerate(offsets)]
    if not carries:
        return []
    first = carries[0]
    pool = [(first, o) for o in offsets if o < first.times.size - 4]
    kept = [first.states[0]]
    for c in carries[1:]:
        if c.duration < D or c.times.size < 6:
            continue
        if np.min(_scaled_distance(np.asarray(kept), c.states[0])) < 0.3:
            continue
        kept.append(c.states[0])
        pool.append((c, 0))
    near = [float(_scaled_distance(path, c.states[o]).min()) for c, o in pool]
    order = sorted(range(len(pool)), key=lambda k: (near[k], k))
    return [(first, 0)] + [pool[k] for k in order[:others]]


def _no_carry(arm: ThrowingArm, rates: ArrayLike) -> UnreachableError:
    def show(values: ArrayLike) -> str:
        return "[" + ", ".join(f"{float(v):.4g}" for v in np.asarray(values, float)) + "]"

    return UnreachableError(
        "unreachable: the arm cannot follow any free-fall path through the basket at "
        f"{show(arm.target)} within its joint-rate limits {show(rates)} rad/s and 90 % of "
        f"its torque limits {show(arm.torque_limits)} N m, so no non-convex throw exists")


def non_convex_throw(arm: ThrowingArm, start: ArrayLike, path: FloatArray,
                     rates: ArrayLike, dt: float, D: float, *, max_steps: int,
                     horizon: float, extra_steps: int = 4, max_swings: int = 5,
                     carries: Sequence[Carry] | None = None,
                     patience: int = SWING_PATIENCE, pumping: float = 0.0
                     ) -> tuple[Carry, Throw]:
    """The non-convex throw: the SCP window from a carry that a swing from ``start``
    reaches.

    The candidates of :func:`window_candidates` are tried in order: the SCP
    (:func:`robustjump.core.scp.non_convex_most_robust`) is started from the carry, and
    when its window is at least ``D`` the smoothest swing to its first state is planned
    (at most ``max_swings`` swings).  The first throw whose window, re-simulated from the
    start, is at least ``D`` and half the longest carry (or of ``max_steps``) is taken;
    failing that, the longest.

    Parameters
    ----------
    arm : ThrowingArm
    start : array_like, shape (4,)
    path : ndarray, shape (k, 4)
        States known to be reachable from ``start`` (the arbitrary swing).
    rates : array_like, shape (2,)
        Joint-rate limits, rad/s.
    dt : float
        Control step, s.
    D : float
        Delay bound, s.
    max_steps : int
        Longest window, steps.
    horizon : float
        Horizon of the measured time in the preimage, s.
    extra_steps : int
        Steps the SCP may grow a carry's window by.
    max_swings : int
        Swings planned at most.
    carries : sequence of Carry, optional
        :func:`~robustjump.throwing.release.freefall_carries` of the arm at a sample of
        half ``dt`` (computed when not given).
    patience, pumping : int, float
        Those of :func:`~robustjump.throwing.swing.smoothest_swing`.

    Returns
    -------
    carry : Carry
        The carry the window started from.
    throw : Throw
        The whole throw from ``start``.

    Raises
    ------
    UnreachableError
        If no carry exists, or no swing reaches the first state of any SCP window.
    """
    checks.instance(arm, "arm", ThrowingArm)
    start = np.asarray(start, float)
    if carries is None:
        carries = freefall_carries(arm, rates, sample=0.5 * dt)
    if not carries:
        raise _no_carry(arm, rates)
    best: tuple[Carry, Throw] | None = None
    last: Exception | None = None
    swings = 0
    short: list[tuple[float, int, Carry, NonConvexResult]] = []

    def attempt(carry: Carry, res: NonConvexResult) -> float:
        nonlocal best, last, swings
        swings += 1
        try:
            swn = smoothest_swing(arm, start, res.x0, dt, longer=LONGER_SWINGS,
                                  patience=patience, pumping=pumping)
        except UnreachableError as err:
            last = err
            return -1.0
        un = np.vstack([swn.torque, res.u])
        nn = swn.torque.shape[0]
        tn = measure_throw(arm, start, un, dt, nn, horizon)
        if best is None or tn > best[1].time_in_preimage_nonlinear:
            best = (carry, Throw("non_convex", start, un, dt, nn, int(res.window_steps), tn))
        return tn

    enough = max(D, 0.5 * min(carries[0].duration, max_steps * dt))
    for carry, offset in window_candidates(carries, path, D):
        if swings >= max_swings:
            break
        x0, u0 = _carry_init(arm, carry, dt, offset)
        u0 = u0[:max_steps]  # no longer than the longest window
        try:
            res = non_convex_most_robust(
                arm, (x0, u0), _carry_box(carry, rates), dt, ScpSettings(max_iter=15),
                max_steps=min(max_steps, u0.shape[0] + extra_steps), max_window=horizon)
        except InfeasibleError as err:
            last = err
            continue
        if res.time_in_preimage < D:  # kept in case no window reaches D
            short.append((-res.time_in_preimage, len(short), carry, res))
            continue
        if attempt(carry, res) >= enough:
            break
    if best is None or best[1].time_in_preimage_nonlinear < D:
        for neg_t, _, carry, res in sorted(short, key=lambda r: r[:2]):
            done = best is not None and best[1].time_in_preimage_nonlinear >= -neg_t
            if swings >= max_swings or done:
                break
            if attempt(carry, res) >= 0.0:
                break
    if best is None:
        raise UnreachableError(
            f"no swing found from the start to a free-fall carry within arm.torque_limits = "
            f"{list(arm.torque_limits)} N m ({swings} tried; {last})")
    return best


def run_throw(scenario: ThrowScenario, *, samples: int = 2000, samples_at_D: int = 100_000,
              delays: Sequence[float] | None = None, seed: int = 0,
              scp_extra_steps: int = 4, progress: Progress | None = None) -> ThrowRun:
    """Run the throw end to end (module notes).

    Parameters
    ----------
    scenario : ThrowScenario
    samples : int
        Monte-Carlo samples per point of the success curves.
    samples_at_D : int
        Samples of the success rate at ``D = release.delay_max``.
    delays : sequence of float, optional
        The ``D'`` of the curves (default 0 to 0.1 s in steps of 0.01 s).
    seed : int
        Root seed of the delay draws.
    scp_extra_steps : int
        Steps the SCP may grow the carry's window by.
    progress : callable, optional
        Called with the name of each stage as it starts.

    Raises
    ------
    UnreachableError
        If no release state, carry or swing exists under the limits.
    """
    # SLSQP's small dense QPs and the collocation's Jacobians lose time, and the same
    # answer on every machine, to a multi-threaded BLAS: the whole run uses one BLAS thread
    checks.instance(scenario, "scenario", ThrowScenario)
    checks.callback(progress)
    with threadpool_limits(limits=1, user_api="blas"):
        return _run_throw(scenario, samples=samples, samples_at_D=samples_at_D, delays=delays,
                          seed=seed, scp_extra_steps=scp_extra_steps, progress=progress)


def _run_throw(scenario: ThrowScenario, *, samples: int = 2000, samples_at_D: int = 100_000,
               delays: Sequence[float] | None = None, seed: int = 0,
               scp_extra_steps: int = 4, progress: Progress | None = None) -> ThrowRun:
    """:func:`run_throw` in the caller's BLAS thread setting."""
    say = progress or (lambda _s: None)
    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    arm = ThrowingArm.from_scenario(scenario)
    dt = scenario.synthesis.dt
    start = np.asarray(scenario.start.state, float)
    rates = scenario.arm.joint_rate_limits
    horizon = scenario.synthesis.max_window
    max_steps = scenario.synthesis.max_steps
    D = scenario.release.delay_max
    patience = scenario.synthesis.swing_patience
    pumping = scenario.synthesis.swing_pumping

    say("arbitrary")
    if scenario.nominal.automatic and not release_candidates(arm, rates)[0].shape[0]:
        auto_release(arm, start, rates, dt)  # raises at once: no release lands in the basket
    # the non-convex throw needs a free-fall carry: without one the run has no answer, so
    # the carries are searched (about a second) before any swing (up to a minute)
    t_carries = time.perf_counter()
    carries = freefall_carries(arm, rates, sample=0.5 * dt)
    if not carries:
        raise _no_carry(arm, rates)
    t_carries = time.perf_counter() - t_carries
    if scenario.nominal.automatic:
        nominal, swing = auto_release(arm, start, rates, dt, patience=patience,
                                      pumping=pumping)
    else:
        nominal = np.asarray(scenario.nominal.release, float)
        swing = smoothest_swing(arm, start, nominal, dt, longer=LONGER_SWINGS,
                                patience=patience, pumping=pumping)
    n_sw = swing.torque.shape[0]
    t_arb = measure_throw(arm, start, swing.torque, dt, n_sw, horizon)
    throws = {"arbitrary": Throw("arbitrary", start, swing.torque, dt, n_sw,
                                 int(np.floor(t_arb / dt + 1e-9)), t_arb)}
    timings["arbitrary"] = time.perf_counter() - t0 - t_carries

    say("convex")
    t1 = time.perf_counter()
    poly, subset = slab_subset(arm, nominal, dt, max_steps)
    model = linearized_model(arm, nominal, dt)
    lo, hi = input_bounds(arm)
    synthesis: dict[str, Any] = {}
    try:
        p4 = most_robust(model, poly, lo, hi, max_steps)
    except InfeasibleError as err:  # no state of the subset survives one step
        synthesis["most_robust"] = {"steps": 0, "reason": err.reason, "message": str(err)}
        sw4 = swing
        u4 = swing.torque
        window4 = 0
    else:
        steps = max(int(p4.steps), 1)
        p2 = feasible_trajectory(model, poly, lo, hi, steps)
        p3 = min_norm_trajectory(model, poly, lo, hi, steps)
        p5 = most_precise(model, poly, lo, hi, steps, nominal)
        synthesis = {name: {"steps": int(r.steps), "objective": float(r.objective),
                            "solve_time": float(r.solve_time),
                            "max_residual": float(r.max_residual)}
                     for name, r in (("feasible", p2), ("min_norm", p3), ("most_robust", p4),
                                     ("most_precise", p5))}
        try:
            sw4 = smoothest_swing(arm, start, p4.x0, dt, longer=LONGER_SWINGS,
                                  patience=patience, pumping=pumping)
        except UnreachableError as err:  # the window's first state is out of reach
            synthesis["most_robust"].update(swing="unreachable", message=str(err))
            sw4, u4, window4 = swing, swing.torque, 0
        else:
            u4 = np.vstack([sw4.torque, np.asarray(p4.u).reshape(-1, 2)])
            window4 = int(p4.steps)
    n4 = sw4.torque.shape[0]
    t4 = measure_throw(arm, start, u4, dt, n4, horizon)
    throws["most_robust"] = Throw("most_robust", start, u4, dt, n4, window4, t4)
    timings["convex"] = time.perf_counter() - t1

    say("non_convex")
    t2 = time.perf_counter()
    carry, throws["non_convex"] = non_convex_throw(
        arm, start, swing.states, rates, dt, D, max_steps=max_steps, horizon=horizon,
        extra_steps=scp_extra_steps, carries=carries, patience=patience, pumping=pumping)
    timings["non_convex"] = time.perf_counter() - t2 + t_carries

    say("monte_carlo")
    t3 = time.perf_counter()
    grid = [round(0.01 * k, 10) for k in range(11)] if delays is None else list(delays)
    success = {k: success_vs_delay(arm, t, grid, samples, seed) for k, t in throws.items()}
    at_D = {k: success_vs_delay(arm, t, [D], samples_at_D, seed + 1)[0]
            for k, t in throws.items()}
    timings["monte_carlo"] = time.perf_counter() - t3
    timings["total"] = time.perf_counter() - t0
    return ThrowRun(scenario=scenario, arm=arm, nominal=nominal, throws=throws,
                    synthesis=synthesis, subset=subset, carry=carry, delays=grid,
                    success=success, success_at_D=at_D, timings=timings)
