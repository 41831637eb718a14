r"""The smoothest swing from a start state to a given state: minimum :math:`\int\tau^2`.

The torques are piecewise constant over steps of ``dt`` (the control of every plan of the
package); the states are the RK4 rollout of :func:`robustjump.core.integrate.rollout`.
Direct collocation: the horizon is cut into segments of ``hold`` control steps, each with
one held torque; the unknowns are those torques and the states at the segment joints, the
cost is :math:`\sum_k \|\tau_k\|^2 dt`, the constraints are the Hermite-Simpson defects of
the segments (with the exact Jacobians of the arm) and the bounds the torque limits; SLSQP
(scipy) solves it.  A minimum-norm Gauss-Newton correction of the last torques (on the
control step) then removes the arrival error, first on the RK4 rollout, then on the
adaptive re-simulation.  Several horizons are tried and the cheapest
arrival is kept.  The answer is re-simulated by the adaptive integrator
(:func:`robustjump.core.integrate.simulate`) and accepted only if it arrives within
``tol``.

A collocation that does not satisfy the arm's dynamics at all within its first
``patience`` SLSQP iterations (its largest scaled defect never below
:data:`FEASIBLE_DEFECT`) is abandoned there, and its horizon counts as not arriving.  Of
310 collocations (the embedded throw, 40 generated ones of
``benchmarks/bench_throw_sweep.py`` and three torque variants), every one that came
within the polish's reach of its goal had its defects below that bound by its 5th
iteration, except two (by the 7th and the 12th); those that never did (weak torques, a
heavy ball) stayed at defects of 0.1 to 1 through all 300 iterations, at up to 30 s each.
Abandoning them is a failed search, not a proof: ``patience = 0`` runs every collocation
to its end.

A collocation that satisfies the dynamics but ends too far from the goal for the polish
(its rollout's scaled arrival error above 1e-2) is not the end of the search: when no
horizon arrives, the torques of each such collocation within :data:`SHOOTING_START` of the
goal are corrected by shooting (:func:`shooting_correction`): damped minimum-norm
Gauss-Newton steps of *all* the torques on the RK4 rollout itself, those at a limit held
there while the step pushes them outwards.  The collocation's Hermite-Simpson segments of
``hold`` steps and its iterate, stopped by SLSQP's iteration limit, are only
approximately the rollout, and over a long, fast swing the arm's open-loop sensitivity
turns that approximation into an arrival error of 0.01 to 1, beyond the reach of the
polish, which moves only the last torques.  The correction then arrives to the rounding
error in a few iterations (measured: 12 of 12 collocations of a moving start, g = 12,
with errors 0.009 to 0.3), and the polish and the adaptive re-simulation verify it as any
other swing.  It runs only when no horizon arrived, so every swing found without it is
unchanged.

With ``pumping`` > 0 (``synthesis.swing_pumping``), a search in which still nothing
arrives tries swings that pump energy, up to ``pumping`` s long, each started from a guess
of :func:`robustjump.throwing.pumping.pumping_guesses` (rollouts of an energy-pumping law
forwards from the start and backwards from the goal, joined where they come closest), by a
collocation of at most 60 segments and 100 SLSQP iterations, then the shooting correction.

A horizon whose length cannot change the energy from the start's to the goal's under the
torque limits (:func:`robustjump.throwing.energy.energy_reach`, with the arrival tolerance
as slack) is not tried: no torques within the limits arrive there in that time, so the
collocation could only fail.  A goal out of energy reach of every horizon is refused at
once, with the energies in the message.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import minimize

from robustjump.core import checks, integrate, limits
from robustjump.core.maneuver import input_bounds
from robustjump.errors import DimensionError, UnreachableError
from robustjump.throwing.arm import ThrowingArm
from robustjump.throwing.energy import (
    ARRIVAL_ERROR,
    EnergyReach,
    energy_reach,
    energy_slack,
    mechanical_energy,
)
from robustjump.throwing.pumping import pumping_guesses

__all__ = ["Swing", "SwingNotFound", "smoothest_swing", "arrival_jacobian", "FEASIBLE_DEFECT",
           "SWING_PATIENCE", "SHOOTING_START", "PUMPING_HORIZON", "shooting_correction",
           "pumping_hint"]

FloatArray = NDArray[np.float64]

#: Largest scaled defect (rad and 0.1 s times rad/s) of a collocation iterate that counts
#: as satisfying the dynamics, for ``patience``.
FEASIBLE_DEFECT = 1e-2
#: SLSQP iterations a collocation is given to satisfy the dynamics (the default of
#: ``synthesis.swing_patience``).
SWING_PATIENCE = 15
#: Largest scaled arrival error (rad and 0.1 s times rad/s) of a collocation's rollout from
#: which :func:`shooting_correction` is tried when no horizon arrives.
SHOOTING_START = 1.0
#: A swing length to suggest for ``synthesis.swing_pumping`` when none is given, s.
PUMPING_HORIZON = 3.0
#: Segments at most of a collocation started from a pumping guess (its ``hold`` grows).
_PUMPING_SEGMENTS = 60
#: Pumping guesses tried at most per goal.
_PUMPING_TRIES = 3
#: SLSQP iterations at most of a collocation started from a pumping guess.
_PUMPING_ITERATIONS = 100
#: Scaled arrival error at which the shooting hands over to the polish.
_SHOT = 1e-3
#: Step fractions of the shooting correction's line search.
_HALVINGS = 0.5 ** np.arange(7)
#: Scale of the arrival error: rad for the angles, 0.1 s times rad/s for the rates.
_SCALE = np.array([1.0, 1.0, 10.0, 10.0])


@dataclass(frozen=True, eq=False)
class Swing:
    """A swing from ``start`` under ``torque`` (N, 2), arriving at ``states[-1]``.

    Attributes
    ----------
    start : ndarray, shape (4,)
    torque : ndarray, shape (N, 2)
    states : ndarray, shape (N + 1, 4)
        RK4 rollout.
    dt : float
    cost : float
        :math:`\\int \\tau^2 dt`, N^2 m^2 s.
    arrival_error : float
        Largest coordinate error of the adaptive re-simulation at the goal.
    """

    start: FloatArray
    torque: FloatArray
    states: FloatArray
    dt: float
    cost: float
    arrival_error: float

    @property
    def duration(self) -> float:
        """s."""
        return self.torque.shape[0] * self.dt


class SwingNotFound(UnreachableError):
    """The collocation found no swing: a failed search, not a proof that none exists.

    Attributes
    ----------
    tried : tuple of float
        Swing durations tried, s.
    stalled : int
        Collocations abandoned by ``patience`` (their dynamics never satisfied).
    patience : int
        The ``patience`` in force (0: none).
    closest : float
        Closest scaled arrival error of the horizons tried.
    """

    def __init__(self, message: str, *, tried: Sequence[float] = (), stalled: int = 0,
                 patience: int = 0, closest: float = float("inf")) -> None:
        super().__init__(message)
        self.tried = tuple(float(t) for t in tried)
        self.stalled = int(stalled)
        self.patience = int(patience)
        self.closest = float(closest)


def arrival_jacobian(A: FloatArray, B: FloatArray) -> FloatArray:
    """:math:`\\partial x_N/\\partial u` ``(n, N m)`` from per-step derivatives ``A`` (N, n, n),
    ``B`` (N, n, m)."""
    A = checks.array(A, "A", finite=False)
    B = checks.array(B, "B", finite=False)
    if B.ndim != 3 or A.shape != (B.shape[0], B.shape[1], B.shape[1]):
        raise DimensionError(f"A and B must have shapes (N, n, n) and (N, n, m), got "
                             f"{A.shape} and {B.shape}")
    N, n, m = B.shape
    out = np.empty((n, N * m))
    P = np.eye(n)
    for k in range(N - 1, -1, -1):
        out[:, k * m:(k + 1) * m] = P @ B[k]
        P = P @ A[k]
    return out


def _collocation(arm: ThrowingArm, start: FloatArray, goal: FloatArray, K: int,
                 hold: int, dt: float, substeps: int, patience: int = 0,
                 guess: tuple[FloatArray, FloatArray] | None = None, maxiter: int = 300
                 ) -> tuple[FloatArray, float, bool]:
    """Torques (K, 2), each held ``hold`` steps, of the cheapest arrival, its scaled arrival
    error, and whether it was abandoned by ``patience`` (module notes).  ``guess``: the
    initial torques (K, 2) and joint states (K - 1, 4) (default: none and the straight
    line); ``maxiter``: SLSQP's iterations at most."""
    lo, hi = input_bounds(arm)
    n, m = 4, 2
    h = hold * dt
    scale = _SCALE
    nu, ns = K * m, (K - 1) * n

    def split(z: FloatArray) -> tuple[FloatArray, FloatArray]:
        u = z[:nu].reshape(K, m)
        S = np.vstack([start, z[nu:].reshape(K - 1, n), goal])
        return u, S

    cache: dict[bytes, tuple[FloatArray, FloatArray]] = {}
    eye = np.eye(n)

    def defects(z: FloatArray) -> tuple[FloatArray, FloatArray]:
        # Hermite-Simpson collocation of each segment under its held torque
        key = z.tobytes()
        if key in cache:
            return cache[key]
        u, S = split(z)
        a, b = S[:-1], S[1:]
        fa, fb = arm.dynamics(a, u), arm.dynamics(b, u)
        Aa, Ba = arm.jacobians(a, u)
        Ab, Bb = arm.jacobians(b, u)
        xm = 0.5 * (a + b) + h / 8 * (fa - fb)
        fm = arm.dynamics(xm, u)
        Am, Bm = arm.jacobians(xm, u)
        d = (b - a - h / 6 * (fa + 4 * fm + fb)) / scale
        # derivatives of x_mid and of the defect
        dxm_da = 0.5 * eye + h / 8 * Aa
        dxm_db = 0.5 * eye - h / 8 * Ab
        dxm_du = h / 8 * (Ba - Bb)
        dd_da = -eye - h / 6 * (Aa + 4 * Am @ dxm_da)
        dd_db = eye - h / 6 * (Ab + 4 * Am @ dxm_db)
        dd_du = -h / 6 * (Ba + 4 * (Am @ dxm_du + Bm) + Bb)
        J = np.zeros((K * n, nu + ns))
        for k in range(K):
            r = slice(k * n, (k + 1) * n)
            J[r, k * m:(k + 1) * m] = dd_du[k] / scale[:, None]
            if k >= 1:
                J[r, nu + (k - 1) * n:nu + k * n] = dd_da[k] / scale[:, None]
            if k <= K - 2:
                J[r, nu + k * n:nu + (k + 1) * n] = dd_db[k] / scale[:, None]
        cache.clear()
        cache[key] = (d.ravel(), J)
        return cache[key]

    # initial guess: straight line in state space, zero torque
    if guess is None:
        s = np.linspace(0.0, 1.0, K + 1)[1:-1, None]
        z0 = np.concatenate([np.zeros(nu), (start + s * (goal - start)).ravel()])
    else:
        z0 = np.concatenate([np.clip(guess[0], lo, hi).ravel(), guess[1].ravel()])
    w = np.concatenate([np.full(nu, h / 1e3), np.zeros(ns)])
    bounds = list(zip(np.tile(lo, K), np.tile(hi, K), strict=True)) + [(None, None)] * ns
    # patience: the smallest largest defect of the iterates, watched over the first ones
    seen, smallest, stalled = 0, np.inf, False

    def watch(xk: FloatArray) -> None:
        nonlocal seen, smallest, stalled
        seen += 1
        if seen > patience or smallest <= FEASIBLE_DEFECT:
            return
        smallest = min(smallest, float(np.max(np.abs(defects(xk)[0]))))
        if seen == patience and smallest > FEASIBLE_DEFECT:
            stalled = True
            raise StopIteration

    res = minimize(
        lambda z: float(np.sum(w * z * z)), z0, jac=lambda z: 2 * w * z, method="SLSQP",
        bounds=bounds,
        constraints=[{"type": "eq", "fun": lambda z: defects(z)[0],
                      "jac": lambda z: defects(z)[1]}],
        options={"maxiter": maxiter, "ftol": 1e-14}, callback=watch if patience > 0 else None,
    )
    z = res.x.copy()
    z[:nu] = np.clip(z[:nu], np.tile(lo, K), np.tile(hi, K))
    u, _ = split(z)
    if stalled:  # nowhere near an arrival: not rolled out
        return u, np.inf, True
    X = integrate.rollout(arm, start, np.repeat(u, hold, axis=0), dt, substeps)
    assert isinstance(X, np.ndarray)
    return u, float(np.max(np.abs((X[-1] - goal) / scale))), stalled


def _polish(arm: ThrowingArm, start: FloatArray, goal: FloatArray, u: FloatArray, dt: float,
            substeps: int, iterations: int = 6) -> tuple[FloatArray, float]:
    """Minimum-norm Gauss-Newton corrections of the last torques until the rollout arrives."""
    lo, hi = input_bounds(arm)
    u = u.copy()
    err = np.inf
    tail = min(u.shape[0], 40)
    # only the tail changes: the states before it are rolled out once
    head = u.shape[0] - tail
    x_tail = (integrate.rollout(arm, start, u[:head], dt, substeps, sensitivities=True)[0][-1]
              if head else start)
    for _ in range(iterations):
        X, A, B = integrate.rollout(arm, x_tail, u[head:], dt, substeps, sensitivities=True)
        r = goal - X[-1]
        err = float(np.max(np.abs(r)))
        if err < 1e-10:
            break
        J = arrival_jacobian(A, B)
        du = J.T @ np.linalg.solve(J @ J.T, r)
        u[-tail:] = np.clip(u[-tail:] + du.reshape(tail, 2), lo, hi)
    X = integrate.rollout(arm, start, u, dt, substeps)
    assert isinstance(X, np.ndarray)
    return u, float(np.max(np.abs(goal - X[-1])))


def _polish_adaptive(arm: ThrowingArm, start: FloatArray, goal: FloatArray, u: FloatArray,
                     dt: float, substeps: int, tol: float, iterations: int = 3
                     ) -> tuple[FloatArray, float]:
    """Corrections of the last torques against the adaptive re-simulation's arrival error
    (the RK4 sensitivities as the Jacobian), until it is within ``tol``."""
    lo, hi = input_bounds(arm)
    tail = min(u.shape[0], 40)
    err = np.inf
    for k in range(iterations + 1):
        r = goal - integrate.simulate(arm, start, u, dt).states[-1]
        err = float(np.max(np.abs(r)))
        if err <= tol or k == iterations:
            break
        head = u.shape[0] - tail
        x_tail = (integrate.rollout(arm, start, u[:head], dt, substeps)[-1] if head
                  else start)
        _, A, B = integrate.rollout(arm, x_tail, u[head:], dt, substeps, sensitivities=True)
        J = arrival_jacobian(A, B)
        u = u.copy()
        u[-tail:] = np.clip(u[-tail:] + (J.T @ np.linalg.solve(J @ J.T, r)).reshape(tail, 2),
                            lo, hi)
    return u, err


def shooting_correction(arm: ThrowingArm, start: ArrayLike, goal: ArrayLike, u: ArrayLike,
                        dt: float, substeps: int = 4, iterations: int = 30,
                        target: float = 1e-12) -> tuple[FloatArray, float]:
    """Torques near ``u`` whose RK4 rollout from ``start`` arrives at ``goal`` (module notes).

    Each iteration linearises the arrival on the rollout (the sensitivities of one RK4
    step per control step), takes the minimum-norm change of the free torques that
    removes the scaled arrival error, with the torques at a limit held where the step
    pushes them outwards, and the longest of the step halved up to six times that
    decreases the error (the torques clipped to the limits; the halvings rolled out as one
    batch).  It stops at
    an error of ``target``, when no step decreases it (every torque held at a limit, or a
    local minimum of the error), or after ``iterations``.

    Parameters
    ----------
    arm : ThrowingArm
    start, goal : array_like, shape (4,)
    u : array_like, shape (N, 2)
        Initial torques, N m (clipped to the limits).
    dt : float
        Control step, s.
    substeps : int
        RK4 steps per control step.
    iterations : int
        Gauss-Newton iterations at most.
    target : float
        Scaled arrival error at which it stops.

    Returns
    -------
    torque : ndarray, shape (N, 2)
        Within the torque limits.
    error : float
        Largest scaled arrival error of its rollout (rad, 0.1 s times rad/s).
    """
    checks.instance(arm, "arm", ThrowingArm)
    x0 = checks.state(start, arm.state_dim, "start")
    xg = checks.state(goal, arm.state_dim, "goal")
    u0 = checks.array(u, "u")
    if u0.ndim != 2 or u0.shape[1] != arm.input_dim or u0.shape[0] < 1:
        raise DimensionError(f"u must have shape (N, {arm.input_dim}) with N >= 1, "
                             f"got {u0.shape}")
    dt = checks.step_length(dt)
    substeps = checks.integer(substeps, "substeps", 1, 10**4)
    iterations = checks.integer(iterations, "iterations", 0, 10**4)
    target = checks.positive(target, "target")
    lo, hi = input_bounds(arm)
    tq: FloatArray = np.clip(u0, lo, hi)

    X = integrate.rollout(arm, x0, tq, dt, substeps)
    assert isinstance(X, np.ndarray)
    r = (xg - X[-1]) / _SCALE
    err = float(np.max(np.abs(r)))
    for _ in range(iterations):
        if not err >= target:  # arrived (or the rollout overflowed)
            break
        # the Jacobian from one RK4 step per control step (a few times cheaper; the error
        # itself is always that of the rollout)
        _, A, B = integrate.rollout(arm, x0, tq, dt, 1, sensitivities=True)
        J = arrival_jacobian(A, B) / _SCALE[:, None]
        push = (J.T @ r).reshape(tq.shape)  # the direction that decreases the error
        free = ((tq > lo) | (push > 0)) & ((tq < hi) | (push < 0))
        Jf = J * free.reshape(1, -1)
        gram = Jf @ Jf.T
        if not 0.0 < np.trace(gram) < np.inf:  # every torque held at a limit
            break
        step = Jf.T @ np.linalg.solve(gram + 1e-12 * np.trace(gram) * np.eye(4), r)
        # the halved steps 1, 1/2, ..., 1/64 rolled out at once (one batch): the longest
        # that decreases the error is taken
        trial = np.clip(tq + _HALVINGS[:, None, None] * step.reshape(tq.shape), lo, hi)
        Xt = integrate.rollout(arm, np.broadcast_to(x0, (_HALVINGS.size, 4)), trial, dt,
                               substeps)
        assert isinstance(Xt, np.ndarray)
        rt = (xg - Xt[:, -1]) / _SCALE
        et = np.max(np.abs(rt), axis=1)
        better = np.flatnonzero(et < err)
        if not better.size:  # no step decreases the error
            break
        k = int(better[0])
        tq, err, r = trial[k], float(et[k]), rt[k]
    return tq, err


def _verified(arm: ThrowingArm, x0: FloatArray, xg: FloatArray, u: FloatArray, dt: float,
              substeps: int, tol: float) -> tuple[Swing | None, float]:
    """The swing of torques ``u`` (N, 2) polished onto ``xg`` and verified by the adaptive
    re-simulation, or None, and its last arrival error."""
    u, err = _polish(arm, x0, xg, u, dt, substeps)
    if err > tol:
        return None, err
    u, arr = _polish_adaptive(arm, x0, xg, u, dt, substeps, tol)
    if arr > tol:
        return None, arr
    X = integrate.rollout(arm, x0, u, dt, substeps)
    assert isinstance(X, np.ndarray)
    return Swing(start=x0, torque=u, states=X, dt=dt, cost=float(np.sum(u**2) * dt),
                 arrival_error=arr), arr


def _arrive(arm: ThrowingArm, x0: FloatArray, xg: FloatArray, u: FloatArray, err: float,
            dt: float, substeps: int, tol: float) -> tuple[Swing | None, float]:
    """The swing of a collocation's torques ``u`` (N, 2), of scaled arrival error ``err``:
    verified at once when within 1e-2, else (or when that fails) corrected by shooting
    first when within :data:`SHOOTING_START`; and the last arrival error."""
    if err <= 1e-2:
        found, last = _verified(arm, x0, xg, u, dt, substeps, tol)
        if found is not None:
            return found, last
    if err > SHOOTING_START:
        return None, err
    u, err = shooting_correction(arm, x0, xg, u, dt, substeps, target=_SHOT)
    if err > 1e-2:
        return None, err
    found, last = _verified(arm, x0, xg, u, dt, substeps, tol)
    if found is None:  # the polish of the last torques did not do: shooting to the end
        u, err = shooting_correction(arm, x0, xg, u, dt, substeps, target=1e-10)
        found, last = _verified(arm, x0, xg, u, dt, substeps, tol)
    return found, last


def _energy_message(arm: ThrowingArm, x0: FloatArray, xg: FloatArray, goal_energy: float,
                    excluded: Sequence[EnergyReach]) -> str:
    """Why no swing of the lengths tried reaches ``xg``: the energies, J."""
    far = max(excluded, key=lambda r: r.duration)
    side = (f"at least {goal_energy - far.start:.4g} J more than the start, but the torque "
            f"limits {list(arm.torque_limits)} N m add at most {far.high - far.start:.4g} J"
            if goal_energy > far.high else
            f"at least {far.start - goal_energy:.4g} J less than the start, but the torque "
            f"limits {list(arm.torque_limits)} N m remove at most "
            f"{far.start - far.low:.4g} J")
    return (f"unreachable: the state {xg.round(4).tolist()} needs {side} in a swing of "
            f"{far.duration:g} s from {x0.round(4).tolist()} (the longest tried)")


def smoothest_swing(
    arm: ThrowingArm,
    start: ArrayLike,
    goal: ArrayLike,
    dt: float,
    horizons: Sequence[float] = (0.5, 0.8),
    *,
    longer: Sequence[float] = (),
    substeps: int = 4,
    hold: int = 4,
    tol: float = 1e-6,
    patience: int = SWING_PATIENCE,
    pumping: float = 0.0,
) -> Swing:
    """The cheapest swing (least :math:`\\int\\tau^2`) from ``start`` to ``goal`` (module notes).

    Parameters
    ----------
    arm : ThrowingArm
    start, goal : array_like, shape (4,)
    dt : float
        Control step, s.
    horizons : sequence of float
        Durations tried, s (rounded to whole steps).
    longer : sequence of float
        Durations tried, in order, only when none of ``horizons`` arrives (a swing that
        needs more time to pump up its energy), s.
    substeps : int
        RK4 steps per control step.
    hold : int
        Control steps each optimised torque is held (the multiple-shooting segments).
    tol : float
        Largest arrival error accepted (rad, rad/s), after the adaptive re-simulation.
    patience : int
        SLSQP iterations a collocation is given to satisfy the dynamics before it is
        abandoned (module notes); 0 runs every collocation to its end.
    pumping : float
        Longest swing started from a pumping guess
        (:mod:`robustjump.throwing.pumping`) when nothing else arrives, s; 0: none.

    Raises
    ------
    UnreachableError
        If every horizon is out of energy reach of the start (a proof; the message gives
        the energies).
    SwingNotFound
        If no horizon arrives within ``tol`` under the torque limits (a failed search; the
        message gives the closest arrival and the collocations abandoned by ``patience``).
    """
    checks.instance(arm, "arm", ThrowingArm)
    x0 = checks.state(start, arm.state_dim, "start")
    xg = checks.state(goal, arm.state_dim, "goal")
    dt = checks.step_length(dt)
    horizons = list(checks.number_list(horizons, "horizons", lower=0.0, strict=True))
    longer = list(checks.number_list(longer, "longer", lower=0.0, strict=True, min_length=0))
    substeps = checks.integer(substeps, "substeps", 1, 10**4)
    hold = checks.integer(hold, "hold", 1, 10**4)
    tol = checks.positive(tol, "tol")
    patience = checks.integer(patience, "patience")
    pumping = checks.non_negative(pumping, "pumping")
    limits.require("pumping / dt (the pumping guesses' rollouts)", count=pumping / dt,
                   seconds=pumping / dt * 2e-4)
    best: Swing | None = None
    closest = np.inf
    stalled = 0
    tried = list(horizons)
    goal_energy = float(mechanical_energy(arm, xg))
    slack = energy_slack(arm, xg, max(ARRIVAL_ERROR, 100.0 * tol))
    excluded: list[EnergyReach] = []
    # collocations within SHOOTING_START of the goal: (error, order, torques (N, 2))
    near: list[tuple[float, int, FloatArray]] = []
    for i, T in enumerate([*horizons, *longer]):
        if i >= len(horizons):
            if best is not None:
                break
            tried.append(T)
        K = max(2, int(round(T / (hold * dt))))
        reach = energy_reach(arm, x0, K * hold * dt)
        if reach.excludes(goal_energy, slack):  # no torques within the limits arrive
            excluded.append(reach)
            continue
        uk, err, stall = _collocation(arm, x0, xg, K, hold, dt, substeps, patience)
        if stall:  # the dynamics were never satisfied: abandoned
            stalled += 1
            continue
        u = np.repeat(uk, hold, axis=0)
        if err <= SHOOTING_START:
            near.append((err, len(near), u))
        if err > 1e-2:
            closest = min(closest, err)
            continue
        found, err = _verified(arm, x0, xg, u, dt, substeps, tol)
        closest = min(closest, err)
        if found is not None and (best is None or found.cost < best.cost):
            best = found
    if best is None:  # no collocation arrived: their torques corrected by shooting
        for _, _, u in sorted(near, key=lambda c: c[:2]):
            u, err = shooting_correction(arm, x0, xg, u, dt, substeps, target=_SHOT)
            if err > 1e-2:
                closest = min(closest, err)
                continue
            found, err = _verified(arm, x0, xg, u, dt, substeps, tol)
            closest = min(closest, err)
            if found is not None and (best is None or found.cost < best.cost):
                best = found
    if best is None and pumping > 0:  # a swing that must pump energy: guesses that swing
        hp = max(hold, -(-int(pumping / dt + 1e-9) // _PUMPING_SEGMENTS))
        for guess in pumping_guesses(arm, x0, xg, dt, pumping, hold=hp, tries=_PUMPING_TRIES):
            K = guess.torque.shape[0] // hp
            reach = energy_reach(arm, x0, K * hp * dt)
            if K < 2 or reach.excludes(goal_energy, slack):
                continue
            tried.append(K * hp * dt)
            # a guess that swings starts with defects at its joint: not held to patience
            uk, err, stall = _collocation(
                arm, x0, xg, K, hp, dt, substeps, 0,
                guess=(guess.torque.reshape(K, hp, 2).mean(axis=1), guess.states[hp:-1:hp]),
                maxiter=_PUMPING_ITERATIONS)
            if stall:
                stalled += 1
                continue
            best, err = _arrive(arm, x0, xg, np.repeat(uk, hp, axis=0), err, dt, substeps,
                                tol)
            closest = min(closest, err)
            if best is not None:
                break
    if best is None and len(excluded) == len(tried):
        raise UnreachableError(_energy_message(arm, x0, xg, goal_energy, excluded))
    if best is None:
        shown = ", ".join(f"{T:g}" for T in tried)
        detail = search_detail(closest if stalled < len(tried) - len(excluded) else None,
                               stalled, patience, "")
        raise SwingNotFound(
            f"no swing found from {x0.round(4).tolist()} to {xg.round(4).tolist()} within "
            f"arm.torque_limits = [{torque_text(arm)}] N m, a failed search and not a "
            f"proof that none exists: the collocation of swings of {shown} s did not arrive "
            f"({'; '.join(t for t in (detail, pumping_hint(pumping)) if t)})",
            tried=tried, stalled=stalled, patience=patience, closest=closest)
    return best


def pumping_hint(pumping: float) -> str:
    """The end of a failed swing search's message when no pumping guess was tried
    (``pumping``: that of :func:`smoothest_swing`)."""
    pumping = checks.non_negative(pumping, "pumping")
    return ("" if pumping > 0 else f"synthesis.swing_pumping = {PUMPING_HORIZON:g} also "
            "tries swings that pump energy, up to that many s")


def torque_text(arm: ThrowingArm) -> str:
    """The torque limits as a message shows them (4 significant figures)."""
    return ", ".join(f"{v:.4g}" for v in arm.torque_limits)


def search_detail(closest: float | None, stalled: int, patience: int, what: str) -> str:
    """The end of a failed swing search's message: how close it came (unless ``closest`` is
    None) and how many of its collocations (``what``: a noun or "") the patience
    stopped."""
    near = f"closest scaled arrival error {closest:.3g}" if closest is not None else ""
    noun = f"{what} " if what else ""
    stop = (f"{stalled} {noun}stopped by synthesis.swing_patience = {patience} iterations "
            "without satisfying the dynamics: raise it, or 0 for no limit, to search "
            "longer" if stalled else "")
    return "; ".join(t for t in (near, stop) if t)
