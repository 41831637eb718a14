r"""Monte-Carlo execution of a plan: noisy batches, transition states, success estimates.

Works for any :class:`~robustjump.core.maneuver.Maneuver`.  A plan
(:class:`~robustjump.core.plan.Plan`) is a piecewise-constant input from a start state;
past the end of its input list the last input is held: until the transition actually
happens the input does not change.  A transition at state :math:`x` succeeds where the
system's goal margin is :math:`m(x) \le 0`.

Models
------
Input noise
    White Gaussian noise of standard deviation :math:`\sigma_u` is added to every input
    coordinate of every control step (piecewise constant over the step).  It is a
    disturbance acting on the system, added after the (saturated) command.
Initial-state error
    The motion starts at ``start + e``, :math:`e \sim N(0, \mathrm{diag}(\sigma_i^2))`.
Measurement noise
    The closed-loop controller (:mod:`robustjump.core.tvlqr`) does not know the true state: at
    every control step it measures :math:`\hat x_k = x_k + v_k`, :math:`v_k` white Gaussian,
    and computes its input from :math:`\hat x_k`.  The transition instant is
    time-triggered, so the measured state at the transition enters only through the
    feedback that brought the system there; the open-loop plan ignores measurements.

Every motion is integrated by :func:`robustjump.core.integrate.step`, vectorised over the
samples (``substeps`` RK4 steps per control step; the partial step up to the transition
instant is integrated the same way with a shorter step, :func:`robustjump.core.integrate.advance`).
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robustjump.core import checks, integrate
from robustjump.core.maneuver import Maneuver, input_bounds
from robustjump.core.parallel import interruptible_map
from robustjump.core.plan import Plan
from robustjump.core.record import Record
from robustjump.core.stats import SuccessEstimate
from robustjump.core.tvlqr import TimeVaryingLQR
from robustjump.errors import DimensionError

__all__ = [
    "NoiseModel",
    "Feedback",
    "SampleBatch",
    "SuccessCheck",
    "nominal_states",
    "simulate_batch",
    "transition_states",
    "estimate_success",
    "SIM_BLOCK",
    "TIME_SLACK",
]

FloatArray = NDArray[np.float64]


@runtime_checkable
class Feedback(Protocol):
    """A state-feedback controller along a plan (the interface of the closed loops)."""

    @property
    def steps(self) -> int:
        """Control steps covered."""
        ...

    def command(self, k: int, x_measured: ArrayLike) -> FloatArray:
        """Saturated commands at step ``k`` for measured states of shape (..., n)."""
        ...


#: ``check(x) -> bool array``: does a transition at each state ``x`` (shape (k, n)) succeed?
SuccessCheck = Callable[[FloatArray], NDArray[np.bool_]]

#: Relative slack used when comparing a time with the span a batch covers.
TIME_SLACK = 1e-9
#: Samples simulated together by one thread; each block has its own random streams, so
#: results do not depend on the number of threads.
SIM_BLOCK = 4096
#: Threads of the batch simulation (numpy releases the GIL inside its loops).
WORKERS = max(1, min(2, os.cpu_count() or 1))


@dataclass(frozen=True)
class NoiseModel(Record):
    """Noise acting on one Monte-Carlo motion (see the module docstring).

    Attributes
    ----------
    torque_noise : float
        Standard deviation of the white input noise per control step and coordinate.
    initial_error : tuple of float
        Standard deviations of the start-state error, one per state coordinate (empty:
        none).
    measurement_noise : tuple of float
        Standard deviations of the controller's state measurement per step, one per state
        coordinate (empty: none).
    """

    torque_noise: float = 0.0
    initial_error: tuple[float, ...] = ()
    measurement_noise: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "torque_noise",
                           checks.non_negative(self.torque_noise, "torque_noise"))
        for key in ("initial_error", "measurement_noise"):
            object.__setattr__(self, key, checks.number_list(
                getattr(self, key), key, lower=0.0, min_length=0))

    @property
    def is_zero(self) -> bool:
        """True when no noise acts at all."""
        return (self.torque_noise == 0.0 and not any(self.initial_error)
                and not any(self.measurement_noise))

    def to_dict(self) -> dict[str, object]:
        """JSON-ready dict of the three fields."""
        return {"torque_noise": self.torque_noise, "initial_error": list(self.initial_error),
                "measurement_noise": list(self.measurement_noise)}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> NoiseModel:
        """Inverse of :meth:`to_dict`."""
        return cls(data["torque_noise"], tuple(data["initial_error"]),
                   tuple(data["measurement_noise"]))


def _state_stds(values: tuple[float, ...], n: int, name: str) -> FloatArray:
    if not values:
        return np.zeros(n)
    if len(values) != n:
        raise DimensionError(f"{name} must have {n} entries (one per state), got {len(values)}")
    return np.asarray(values, dtype=float)


@dataclass(frozen=True, eq=False)
class SampleBatch:
    """Many simulated motions of one plan, kept over a range of steps.

    Attributes
    ----------
    dt : float
    first_step : int
        Step index of ``states[0]``.
    states : ndarray, shape (M+1, k, n)
        States of the ``k`` motions at steps ``first_step .. first_step + M`` (time first).
    torque : ndarray, shape (M, k, m)
        Input actually applied over those steps (command plus noise).
    commands : ndarray, shape (M, k, m)
        Commanded input over those steps (within the input bounds in closed loop).
    max_abs_command : float
        Largest commanded input magnitude over the whole motion.
    saturated_fraction : float
        Fraction of (sample, step, input) commands clipped at the input bounds.
    """

    dt: float
    first_step: int
    states: FloatArray
    torque: FloatArray
    commands: FloatArray
    max_abs_command: float
    saturated_fraction: float

    @property
    def last_step(self) -> int:
        """Step index of ``states[-1]``."""
        return self.first_step + self.states.shape[0] - 1

    @classmethod
    def nominal(cls, system: Maneuver, plan: Plan, first_step: int, last_step: int,
                substeps: int = 1) -> tuple[SampleBatch, FloatArray, FloatArray]:
        """The noise-free motion as a batch of one, and its states and inputs from step 0.

        Returns
        -------
        batch : SampleBatch
            Steps ``first_step .. last_step`` of the one motion.
        states : ndarray, shape (last_step + 1, n)
        torque : ndarray, shape (last_step, m)
        """
        u = plan.torque_sequence(last_step)
        X = nominal_states(system, plan, last_step, substeps)
        batch = cls(dt=plan.dt, first_step=first_step, states=X[first_step:, None],
                    torque=u[first_step:, None], commands=u[first_step:, None],
                    max_abs_command=float(np.max(np.abs(u))), saturated_fraction=0.0)
        return batch, X, u


def nominal_states(system: Maneuver, plan: Plan, steps: int, substeps: int = 1) -> FloatArray:
    """States of the noise-free plan at the first ``steps + 1`` instants, (steps + 1, n).

    Integrated by :func:`robustjump.core.integrate.rollout` (the scheme of the noisy
    batches), the last input held past the plan's end.
    """
    checks.maneuver(system)
    out = integrate.rollout(system, plan.start, plan.torque_sequence(steps), plan.dt, substeps)
    assert isinstance(out, np.ndarray)
    return out


def seed_child(ss: np.random.SeedSequence, *key: int) -> np.random.SeedSequence:
    """A child sequence fixed by ``key`` (unlike ``ss.spawn()``, the same on every call)."""
    return np.random.SeedSequence(ss.entropy, spawn_key=(*ss.spawn_key, *key))


def simulate_batch(
    system: Maneuver,
    plan: Plan,
    samples: int,
    last_step: int,
    noise: NoiseModel,
    seed: np.random.SeedSequence | int,
    controller: TimeVaryingLQR | Feedback | None = None,
    first_step: int = 0,
    substeps: int = 1,
) -> SampleBatch:
    """Simulate ``samples`` noisy motions of a plan, open loop or with a controller.

    Parameters
    ----------
    system : Maneuver
    plan : Plan
    samples : int
        Number of motions.
    last_step : int
        Simulate steps ``0 .. last_step - 1`` (states up to step ``last_step``).
    noise : NoiseModel
    seed : numpy.random.SeedSequence or int
        Samples are simulated in blocks of :data:`SIM_BLOCK`; every block draws its initial
        errors, its input noise and its measurement noise from three streams fixed by the
        seed and the block, so that the open and closed loops simulated from the same seed
        meet the same disturbances.
    controller : TimeVaryingLQR or Feedback, optional
        Closed loop when given (its horizon must cover ``last_step`` steps); open loop
        (the plan's input) otherwise.  Any :class:`Feedback` (e.g. the receding-horizon
        controller of :mod:`robustjump.core.mpc`) is asked for its saturated commands at
        every step; the LQR has an inlined fast path.
    first_step : int
        First step whose state is kept.
    substeps : int
        RK4 steps per control step.

    Returns
    -------
    SampleBatch
    """
    checks.maneuver(system)
    if not 0 <= first_step <= last_step:
        raise DimensionError(f"need 0 <= first_step <= last_step, got {first_step}, {last_step}")
    if controller is not None and controller.steps < last_step:
        raise DimensionError(
            f"controller covers {controller.steps} steps, fewer than last_step = {last_step}"
        )
    n_state, m = system.state_dim, system.input_dim
    if plan.state_dim != n_state or plan.input_dim != m:
        raise DimensionError(
            f"plan has {plan.state_dim} states and {plan.input_dim} inputs, the system "
            f"{n_state} and {m}"
        )
    init_std = _state_stds(noise.initial_error, n_state, "initial_error")
    meas_std = _state_stds(noise.measurement_noise, n_state, "measurement_noise")
    n = checks.integer(samples, "samples", 1)
    ss = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
    M = last_step - first_step
    states = np.empty((M + 1, n, n_state))
    torque = np.empty((M, n, m))
    commands = np.empty((M, n, m))
    blocks = [(i, min(i + SIM_BLOCK, n)) for i in range(0, n, SIM_BLOCK)]
    u_nom = plan.torque_sequence(last_step)
    lo, hi = input_bounds(system)

    def run(b: int) -> tuple[float, int]:
        i0, i1 = blocks[b]
        rngs = [np.random.default_rng(seed_child(seed_child(ss, b), i)) for i in range(3)]
        return _simulate_block(system, plan, i1 - i0, last_step, noise.torque_noise,
                               init_std, meas_std, rngs, u_nom, (lo, hi), controller,
                               first_step, substeps,
                               (states[:, i0:i1], torque[:, i0:i1], commands[:, i0:i1]))

    workers = min(WORKERS, len(blocks))
    if workers <= 1:
        out = [run(b) for b in range(len(blocks))]
    else:  # numpy releases the GIL inside its loops: blocks run in parallel
        out = list(interruptible_map(run, range(len(blocks)), workers))
    max_cmd = max(c for c, _ in out) if out else 0.0
    n_sat = sum(k for _, k in out)
    sat = n_sat / (n * last_step * m) if last_step and controller is not None else 0.0
    return SampleBatch(dt=plan.dt, first_step=first_step, states=states, torque=torque,
                       commands=commands, max_abs_command=max_cmd, saturated_fraction=sat)


def _simulate_block(
    system: Maneuver, plan: Plan, n: int, last_step: int, sigma_u: float,
    init_std: FloatArray, meas_std: FloatArray, rngs: list[np.random.Generator],
    u_nom: FloatArray, bounds: tuple[FloatArray, FloatArray],
    controller: TimeVaryingLQR | Feedback | None, first_step: int, substeps: int,
    out: tuple[FloatArray, FloatArray, FloatArray],
) -> tuple[float, int]:
    """One block of :func:`simulate_batch`, written into the views ``out``."""
    rng_init, rng_u, rng_meas = rngs
    states, torque, commands = out
    n_state, m = system.state_dim, system.input_dim
    x = np.repeat(plan.start[None, :], n, axis=0)
    if np.any(init_std):
        x = x + rng_init.standard_normal((n, n_state)) * init_std
    measured = bool(np.any(meas_std))
    max_cmd, n_sat = 0.0, 0
    for k in range(last_step):
        if controller is None:
            u = np.broadcast_to(u_nom[k], (n, m))
        elif not isinstance(controller, TimeVaryingLQR):
            x_hat = x + meas_std * rng_meas.standard_normal((n, n_state)) if measured else x
            u = np.asarray(controller.command(k, x_hat), dtype=float)
            n_sat += int(np.count_nonzero((u <= bounds[0]) | (u >= bounds[1])))
        else:
            err = x - controller.nominal_states[k]
            if measured:
                err += meas_std * rng_meas.standard_normal((n, n_state))
            gain = controller.gains[k]  # (m, n)
            u_raw = np.broadcast_to(controller.nominal_u[k], (n, m))
            for i in range(n_state):  # u_nom - K err, accumulated coordinate by coordinate
                u_raw = u_raw - err[:, i : i + 1] * gain[:, i]
            u = np.minimum(np.maximum(u_raw, bounds[0]), bounds[1])  # clip, without its overhead
            n_sat += int(np.count_nonzero(u != u_raw))
        max_cmd = max(max_cmd, float(np.max(np.abs(u))))
        applied = u + sigma_u * rng_u.standard_normal((n, m)) if sigma_u else u
        if k >= first_step:
            j = k - first_step
            states[j] = x
            torque[j] = applied
            commands[j] = u
        nxt = integrate.step(system, x, applied, plan.dt, substeps)
        assert isinstance(nxt, np.ndarray)
        x = nxt
    states[-1] = x
    return max_cmd, n_sat


def transition_states(system: Maneuver, batch: SampleBatch, times: ArrayLike,
                      substeps: int = 1) -> FloatArray:
    """States at given transition instants, one per sample of the batch.

    Parameters
    ----------
    system : Maneuver
    batch : SampleBatch
        ``k`` motions (or one motion shared by every instant).
    times : array_like, shape (s,)
        Instants after the plan's start, s; ``s == k`` or ``k == 1``.  They must lie within
        the batch's kept steps.
    substeps : int

    Returns
    -------
    ndarray, shape (s, n)
    """
    checks.maneuver(system)
    t = np.asarray(times, float)
    k_batch = batch.states.shape[1]
    if t.ndim != 1 or (k_batch != 1 and t.shape[0] != k_batch):
        raise DimensionError(
            f"times must have shape ({k_batch},) or the batch one motion, got {t.shape}"
        )
    M = batch.torque.shape[0]
    lo, hi = batch.first_step * batch.dt, batch.last_step * batch.dt
    tol = TIME_SLACK * max(1.0, hi)
    if t.size and (t.min() < lo - tol or t.max() > hi + tol):
        raise DimensionError(
            f"times must lie in [{lo:.6g}, {hi:.6g}] s, got [{t.min():.6g}, {t.max():.6g}]"
        )
    if M < 1:
        raise DimensionError("batch must keep at least one step")
    rel = t / batch.dt - batch.first_step
    j = np.clip(np.floor(rel).astype(np.int64), 0, M - 1)
    h = np.clip((rel - j) * batch.dt, 0.0, None)
    rows = np.zeros(t.size, dtype=np.int64) if k_batch == 1 else np.arange(t.size)
    return integrate.advance(system, batch.states[j, rows], batch.torque[j, rows], h, substeps)


def estimate_success(system: Maneuver, states: ArrayLike, confidence: float = 0.95,
                     method: str = "wilson", check: SuccessCheck | None = None
                     ) -> SuccessEstimate:
    """Fraction of transition states that succeed, with its confidence interval.

    Parameters
    ----------
    system : Maneuver
    states : array_like, shape (k, n)
    confidence : float
    method : {"wilson", "clopper-pearson"}
    check : callable, optional
        ``check(x) -> bool array``; by default ``system.goal_margin(x) <= 0``.
    """
    checks.maneuver(system)
    x = checks.array(states, "states")
    if x.ndim != 2 or x.shape[1] != system.state_dim:
        raise DimensionError(f"states must have shape (k, {system.state_dim}), got {x.shape}")
    checks.callback(check, "check")
    ok = np.asarray(system.goal_margin(x) <= 0.0) if check is None else check(x)
    return SuccessEstimate.from_outcomes(ok, confidence, method)
