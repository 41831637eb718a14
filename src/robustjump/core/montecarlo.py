r"""Monte-Carlo validation of swing plans: how often does the jump really catch peg B?

A plan (:class:`Plan`) is a piecewise-constant torque sequence from a start state, with a
window of steps in which the detach should happen.  Past the end of its torque list the
last torque is held: until the detach actually happens the torque input does not change.

Models
------
Detach timing
    The detach is commanded at the middle of the plan's window,
    :math:`t_c = (\text{window\_start\_index} + \text{window\_steps}/2)\,dt`; the actual
    instant is :math:`t_c + \Delta`, :math:`\Delta \sim U(-J, J)`.
Digital controller at f Hz
    The controller acts only at its sample instants, whose phase relative to the plan is
    unknown (uniform over one period).  It issues the detach at the sample instant nearest
    :math:`t_c`, so :math:`\Delta \sim U(-\tfrac1{2f}, \tfrac1{2f})` (5 Hz: +-0.1 s, the
    paper's example).  Only the detach command is quantised; the torque keeps the plan's
    step ``dt``.
Torque noise
    White Gaussian noise of standard deviation :math:`\sigma_\tau` is added to the torque of
    every control step (piecewise constant over the step).  It is a disturbance acting on
    the robot, added after the (saturated) command.
Initial-state error
    The swing starts at ``start + e``, :math:`e \sim N(0, \mathrm{diag}(\sigma_\theta^2,
    \sigma_{\dot\theta}^2))`.
Measurement noise
    The closed-loop controller (:mod:`robustjump.core.tvlqr`) does not know the true state: at
    every control step it measures :math:`\hat x_k = x_k + v_k`, :math:`v_k` white Gaussian,
    and computes its torque from :math:`\hat x_k`.  The detach instant is time-triggered, so
    the measured state at detach enters only through the feedback that brought the robot
    there; the open-loop plan ignores measurements and is unaffected.
Flight check
    A detach state succeeds when the catching end comes within :math:`\varepsilon` of peg B
    at some time of the free flight, decided in closed form without integrating the flight
    (:func:`flight_check`, on :func:`robustjump.climbing.preimage.catch_distance`).

The swing of every sample is integrated with a vectorised classical Runge-Kutta scheme
(``substeps`` steps per control step; the partial step up to the detach instant is
integrated the same way with a shorter step).  Every probability carries a 95 % confidence
interval (Wilson score by default, or Clopper-Pearson), see :func:`binomial_ci`.

Random numbers come from ``numpy.random.SeedSequence(seed)``: every plan gets a child
sequence keyed by its name and every sweep point a child of that, so the same seed gives
the same numbers whatever other plans are present.  Within one noisy curve the noise
realisations of the swings are shared by all points and by the open and closed loops
(common random numbers: the curves differ only through what they vary).
"""

from __future__ import annotations

import json
import math
import os
import zlib
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.special import betaincinv, ndtri

from robustjump.climbing.robot import ClimbingRobot
from robustjump.climbing.scenario import Scenario
from robustjump.core.tvlqr import LQRWeights, TimeVaryingLQR, design_tvlqr
from robustjump.errors import ConfigError, DimensionError

__all__ = [
    "Plan",
    "PlanSet",
    "load_plans",
    "binomial_ci",
    "SuccessEstimate",
    "NoiseModel",
    "SwingBatch",
    "ValidationSettings",
    "PlanValidation",
    "ValidationReport",
    "flight_check",
    "integrate_swing",
    "nominal_states",
    "simulate_swings",
    "detach_states",
    "estimate_success",
    "validate_plan",
    "validate_plans",
    "count_points",
]

FloatArray = NDArray[np.float64]
FlightCheck = Callable[[ClimbingRobot, FloatArray, FloatArray], NDArray[np.bool_]]

#: Relative slack used when comparing a jitter with the time a plan covers before t_c.
_TIME_SLACK = 1e-9


# =========================================================================== statistics
def binomial_ci(
    successes: int, samples: int, confidence: float = 0.95, method: str = "wilson"
) -> tuple[float, float]:
    """Two-sided confidence interval of a binomial proportion.

    Parameters
    ----------
    successes, samples : int
        Observed successes ``k`` out of ``n`` trials, ``0 <= k <= n``, ``n >= 1``.
    confidence : float
        Confidence level in (0, 1).
    method : {"wilson", "clopper-pearson"}
        Wilson score interval without continuity correction (Newcombe 1998), or the exact
        Clopper-Pearson interval from the beta quantiles.

    Returns
    -------
    (low, high) : tuple of float

    Raises
    ------
    ConfigError
        If the counts, the confidence or the method are invalid.
    """
    k, n = int(successes), int(samples)
    if n < 1 or not 0 <= k <= n:
        raise ConfigError(f"need 0 <= successes <= samples and samples >= 1, got {k} of {n}")
    if not 0.0 < confidence < 1.0:
        raise ConfigError(f"confidence must be in (0, 1), got {confidence}")
    if method == "wilson":
        z = float(ndtri(0.5 + 0.5 * confidence))
        p = k / n
        denom = 2.0 * (n + z * z)
        center = (2.0 * n * p + z * z) / denom
        delta = z / denom * math.sqrt(4.0 * n * p * (1.0 - p) + z * z)
        lo = 0.0 if k == 0 else center - delta
        hi = 1.0 if k == n else center + delta
        return max(0.0, lo), min(1.0, hi)
    if method == "clopper-pearson":
        alpha = 0.5 * (1.0 - confidence)
        lo = 0.0 if k == 0 else float(betaincinv(k, n - k + 1, alpha))
        hi = 1.0 if k == n else float(betaincinv(k + 1, n - k, 1.0 - alpha))
        return lo, hi
    raise ConfigError(f'ci method must be "wilson" or "clopper-pearson", got {method!r}')


@dataclass(frozen=True)
class SuccessEstimate:
    """A Monte-Carlo success probability with its confidence interval."""

    successes: int
    samples: int
    ci_low: float
    ci_high: float

    @property
    def rate(self) -> float:
        """Observed success rate ``successes / samples``."""
        return self.successes / self.samples

    @classmethod
    def from_outcomes(
        cls, outcomes: ArrayLike, confidence: float = 0.95, method: str = "wilson"
    ) -> SuccessEstimate:
        """Estimate from a boolean array of per-sample outcomes."""
        ok = np.asarray(outcomes, dtype=bool)
        k, n = int(np.count_nonzero(ok)), int(ok.size)
        lo, hi = binomial_ci(k, n, confidence, method)
        return cls(successes=k, samples=n, ci_low=lo, ci_high=hi)

    def to_dict(self) -> dict[str, Any]:
        return {"successes": self.successes, "samples": self.samples, "success_rate": self.rate,
                "ci_low": self.ci_low, "ci_high": self.ci_high}


def _curve(estimates: Sequence[SuccessEstimate]) -> dict[str, list]:
    return {
        "success_rate": [e.rate for e in estimates],
        "ci_low": [e.ci_low for e in estimates],
        "ci_high": [e.ci_high for e in estimates],
        "successes": [e.successes for e in estimates],
    }


# =========================================================================== plans
@dataclass(frozen=True)
class Plan:
    """A planned swing: piecewise-constant torque from a start state, and a detach window.

    Attributes
    ----------
    name : str
    dt : float
        Torque step, s.
    start : tuple of float
        Start state ``(theta, thetadot)``, absolute, rad and rad/s.
    torque : tuple of float
        Torque of every step, N m, starting at ``start``; held past its end.
    window_start_index : int
        Step index at which the detach window begins.
    window_steps : int
        Length of the window in steps (0 for a single detach instant).
    """

    name: str
    dt: float
    start: tuple[float, float]
    torque: tuple[float, ...]
    window_start_index: int
    window_steps: int

    def __post_init__(self) -> None:
        n = self.name
        dt = float(self.dt)
        if not math.isfinite(dt) or dt <= 0:
            raise ConfigError(f"plan {n!r}: dt must be a finite number > 0, got {self.dt!r}")
        object.__setattr__(self, "dt", dt)
        start = np.asarray(self.start, dtype=float)
        if start.shape != (2,) or not np.all(np.isfinite(start)):
            raise ConfigError(f"plan {n!r}: start must be two finite numbers, got {self.start!r}")
        object.__setattr__(self, "start", (float(start[0]), float(start[1])))
        tau = np.asarray(self.torque, dtype=float)
        if tau.ndim != 1 or tau.size < 1 or not np.all(np.isfinite(tau)):
            raise ConfigError(f"plan {n!r}: torque must be a non-empty list of finite numbers")
        object.__setattr__(self, "torque", tuple(float(v) for v in tau))
        for key in ("window_start_index", "window_steps"):
            v = getattr(self, key)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 0:
                raise ConfigError(f"plan {n!r}: {key} must be an integer >= 0, got {v!r}")
            object.__setattr__(self, key, int(v))

    @property
    def detach_time(self) -> float:
        """Commanded detach instant: the middle of the window, s after ``start``."""
        return (self.window_start_index + 0.5 * self.window_steps) * self.dt

    @property
    def window_duration(self) -> float:
        """Length of the window, s."""
        return self.window_steps * self.dt

    def torque_sequence(self, steps: int) -> FloatArray:
        """The torque of the first ``steps`` steps, the last torque held past the list."""
        tau = np.asarray(self.torque, dtype=float)
        if steps <= tau.size:
            return tau[:steps].copy()
        return np.concatenate([tau, np.full(steps - tau.size, tau[-1])])

    @classmethod
    def from_summary_entry(cls, name: str, entry: Mapping[str, Any]) -> Plan:
        """A plan from one entry of ``summary.json``'s ``trajectories``."""
        if not isinstance(entry, Mapping):
            raise ConfigError(f"trajectories.{name} must be a table, got {type(entry).__name__}")
        missing = [k for k in ("dt", "start", "torque", "window_start_index", "window_steps")
                   if k not in entry]
        if missing:
            raise ConfigError(f"trajectories.{name} lacks {', '.join(missing)}")
        return cls(
            name=name,
            dt=entry["dt"],
            start=entry["start"],
            torque=entry["torque"],
            window_start_index=entry["window_start_index"],
            window_steps=entry["window_steps"],
        )

    def to_dict(self) -> dict[str, Any]:
        return {"name": self.name, "dt": self.dt, "start": list(self.start),
                "torque": list(self.torque), "window_start_index": self.window_start_index,
                "window_steps": self.window_steps}


@dataclass(frozen=True)
class PlanSet:
    """Plans read from a ``summary.json`` and the scenario they were made for."""

    scenario: Scenario
    plans: tuple[Plan, ...]
    source: str


def load_plans(summary_path: str | Path) -> PlanSet:
    """Read every entry of ``trajectories`` in a reproduce ``summary.json``.

    Parameters
    ----------
    summary_path : path
        The ``summary.json`` file, or the folder that holds it.

    Raises
    ------
    ConfigError
        If the file is missing, is not JSON, or an entry is malformed.
    """
    path = Path(summary_path)
    if path.is_dir():
        path = path / "summary.json"
    try:
        text = path.read_text("utf-8")
    except OSError as err:
        raise ConfigError(
            f"cannot read plans file {str(path)!r}: {err.strerror}; run `robustjump reproduce` "
            "first or pass --plans DIR"
        ) from err
    try:
        data = json.loads(text)
    except json.JSONDecodeError as err:
        raise ConfigError(f"plans file {str(path)!r} is not valid JSON: {err}") from err
    if not isinstance(data, dict) or not isinstance(data.get("trajectories"), dict):
        raise ConfigError(f"plans file {str(path)!r} has no 'trajectories' table")
    if not data["trajectories"]:
        raise ConfigError(f"plans file {str(path)!r} has an empty 'trajectories' table")
    scenario = Scenario.from_dict(data["scenario"]) if "scenario" in data else Scenario.paper()
    plans = tuple(
        Plan.from_summary_entry(name, entry) for name, entry in data["trajectories"].items()
    )
    return PlanSet(scenario=scenario, plans=plans, source=str(path))


# =========================================================================== settings
@dataclass(frozen=True)
class NoiseModel:
    """Noise acting on one Monte-Carlo swing (see the module docstring).

    Attributes
    ----------
    torque_noise : float
        Standard deviation of the white torque noise per control step, N m.
    initial_error : tuple of float
        Standard deviations of the start-state error (theta, thetadot), rad and rad/s.
    measurement_noise : tuple of float
        Standard deviations of the controller's state measurement per step.
    """

    torque_noise: float = 0.0
    initial_error: tuple[float, float] = (0.0, 0.0)
    measurement_noise: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self) -> None:
        s = float(self.torque_noise)
        if not math.isfinite(s) or s < 0:
            raise ConfigError(f"torque_noise must be finite and >= 0, got {self.torque_noise!r}")
        object.__setattr__(self, "torque_noise", s)
        for key in ("initial_error", "measurement_noise"):
            v = np.asarray(getattr(self, key), dtype=float)
            if v.shape != (2,) or not np.all(np.isfinite(v)) or np.any(v < 0):
                raise ConfigError(f"{key} must be two finite numbers >= 0, got "
                                  f"{getattr(self, key)!r}")
            object.__setattr__(self, key, (float(v[0]), float(v[1])))

    @property
    def is_zero(self) -> bool:
        """True when no noise acts at all."""
        return (self.torque_noise == 0.0 and not any(self.initial_error)
                and not any(self.measurement_noise))

    def to_dict(self) -> dict[str, Any]:
        return {"torque_noise": self.torque_noise, "initial_error": list(self.initial_error),
                "measurement_noise": list(self.measurement_noise)}


@dataclass(frozen=True)
class ValidationSettings:
    """What ``validate`` sweeps; built from the scenario's ``[validate]`` section.

    Attributes
    ----------
    samples : int
        Monte-Carlo samples per point.
    seed : int
        Root seed.
    jitter : tuple of float
        Half-widths J of the uniform detach-time error, s.  Half of each plan's window is
        added to the list for that plan, so the claim "robust for J up to half the window"
        is checked where it is tightest.
    controller_rates : tuple of float
        Sample rates f of the digital controller that commands the detach, Hz.
    noise : NoiseModel
        Noise of the noisy jitter curves (open against closed loop).
    torque_noise_levels : tuple of float
        Torque-noise standard deviations of the torque-noise sweep, N m.
    measurement_noise_scales : tuple of float
        Multipliers of ``noise.measurement_noise`` in the measurement-noise sweep.
    noise_jitter : float
        Detach jitter J of the two noise sweeps, s.
    lqr : LQRWeights
    substeps : int
        Runge-Kutta steps per control step.
    confidence : float
    ci_method : str
    """

    samples: int = 10000
    seed: int = 0
    jitter: tuple[float, ...] = (*(round(0.0025 * i, 10) for i in range(8)),
                                 *(round(0.01 * i, 10) for i in range(2, 21)))
    controller_rates: tuple[float, ...] = (5.0, 10.0, 20.0, 50.0)
    noise: NoiseModel = field(default_factory=lambda: NoiseModel(
        torque_noise=0.2, initial_error=(0.005, 0.02), measurement_noise=(0.002, 0.01)))
    torque_noise_levels: tuple[float, ...] = (0.0, 0.1, 0.2, 0.5, 1.0)
    measurement_noise_scales: tuple[float, ...] = (0.0, 1.0, 2.0, 5.0, 10.0)
    noise_jitter: float = 0.05
    lqr: LQRWeights = field(default_factory=LQRWeights)
    substeps: int = 1
    confidence: float = 0.95
    ci_method: str = "wilson"

    def __post_init__(self) -> None:
        if isinstance(self.samples, bool) or not isinstance(self.samples, (int, np.integer)) \
                or self.samples < 1:
            raise ConfigError(f"validate.samples must be an integer >= 1, got {self.samples!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, (int, np.integer)) \
                or self.seed < 0:
            raise ConfigError(f"validate.seed must be an integer >= 0, got {self.seed!r}")
        if isinstance(self.substeps, bool) or not isinstance(self.substeps, (int, np.integer)) \
                or self.substeps < 1:
            raise ConfigError(f"validate.substeps must be an integer >= 1, got {self.substeps!r}")
        object.__setattr__(self, "samples", int(self.samples))
        object.__setattr__(self, "seed", int(self.seed))
        object.__setattr__(self, "substeps", int(self.substeps))
        for key, positive in (("jitter", False), ("controller_rates", True),
                              ("torque_noise_levels", False), ("measurement_noise_scales", False)):
            vals = np.asarray(getattr(self, key), dtype=float)
            if vals.ndim != 1 or vals.size < 1 or not np.all(np.isfinite(vals)):
                raise ConfigError(f"validate.{key} must be a non-empty list of finite numbers")
            if np.any(vals <= 0) if positive else np.any(vals < 0):
                raise ConfigError(f"validate.{key} must be {'> 0' if positive else '>= 0'}, "
                                  f"got {vals.tolist()}")
            object.__setattr__(self, key, tuple(float(v) for v in vals))
        nj = float(self.noise_jitter)
        if not math.isfinite(nj) or nj < 0:
            raise ConfigError(f"validate.noise_jitter must be finite and >= 0, got {nj}")
        object.__setattr__(self, "noise_jitter", nj)
        if not 0.0 < float(self.confidence) < 1.0:
            raise ConfigError(f"validate.confidence must be in (0, 1), got {self.confidence}")
        if self.ci_method not in ("wilson", "clopper-pearson"):
            raise ConfigError(
                f'validate.ci_method must be "wilson" or "clopper-pearson", got {self.ci_method!r}'
            )

    @classmethod
    def from_scenario(cls, scenario: Scenario) -> ValidationSettings:
        """Settings of the scenario's ``[validate]`` section (defaults when it has none)."""
        v = getattr(scenario, "validate", None)
        if v is None:
            return cls()
        return cls(
            samples=v.samples,
            seed=v.seed,
            jitter=v.jitter,
            controller_rates=v.controller_rates,
            noise=NoiseModel(v.torque_noise, v.initial_error, v.measurement_noise),
            torque_noise_levels=v.torque_noise_levels,
            measurement_noise_scales=v.measurement_noise_scales,
            noise_jitter=v.noise_jitter,
            lqr=LQRWeights(q=v.lqr_q, r=v.lqr_r, qf=v.lqr_qf),
            substeps=v.substeps,
            confidence=v.confidence,
            ci_method=v.ci_method,
        )

    def with_overrides(self, samples: int | None = None, seed: int | None = None
                       ) -> ValidationSettings:
        """A copy with ``samples`` and/or ``seed`` replaced (``None`` keeps the value)."""
        import dataclasses

        return dataclasses.replace(
            self,
            samples=self.samples if samples is None else samples,
            seed=self.seed if seed is None else seed,
        )

    def to_dict(self) -> dict[str, Any]:
        return {
            "samples": self.samples, "seed": self.seed, "jitter": list(self.jitter),
            "controller_rates": list(self.controller_rates), "noise": self.noise.to_dict(),
            "torque_noise_levels": list(self.torque_noise_levels),
            "measurement_noise_scales": list(self.measurement_noise_scales),
            "noise_jitter": self.noise_jitter,
            "lqr": {"q": list(self.lqr.q), "r": self.lqr.r, "qf": list(self.lqr.qf)},
            "substeps": self.substeps, "confidence": self.confidence,
            "ci_method": self.ci_method,
        }


# =========================================================================== flight check
def flight_check(robot: ClimbingRobot, theta0: ArrayLike, thetadot0: ArrayLike,
                 end: int | None = None) -> NDArray[np.bool_]:
    """Does the free flight from each detach state catch peg B?  Closed form, vectorised.

    True where the exact catch distance over the whole flight
    (:func:`robustjump.climbing.preimage.catch_distance`: no ODE is integrated) is at most the catch
    radius.

    Parameters
    ----------
    robot : ClimbingRobot
    theta0, thetadot0 : array_like
        Detach states (broadcast together).
    end : {1, 2}, optional
        Catching end; ``robot.catch_end`` by default.

    Returns
    -------
    ndarray of bool, the broadcast shape
    """
    from robustjump.climbing.preimage import catch_distance

    d = catch_distance(robot, theta0, thetadot0, end).distance
    return np.asarray(d <= robot.catch_radius)


# =========================================================================== integration
def _rk4(th: FloatArray, om: FloatArray, acc: FloatArray, h: FloatArray | float,
         substeps: int, a: float) -> tuple[FloatArray, FloatArray]:
    """``substeps`` RK4 steps of length ``h`` of thetaddot = acc - a cos(theta)."""
    h2 = 0.5 * h
    h6 = h / 6.0
    for _ in range(substeps):
        k1 = acc - a * np.cos(th)
        o2 = om + h2 * k1
        k2 = acc - a * np.cos(th + h2 * om)
        o3 = om + h2 * k2
        k3 = acc - a * np.cos(th + h2 * o2)
        o4 = om + h * k3
        k4 = acc - a * np.cos(th + h * o3)
        th = th + h6 * (om + 2.0 * o2 + 2.0 * o3 + o4)
        om = om + h6 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return th, om


def integrate_swing(robot: ClimbingRobot, x: ArrayLike, torque: ArrayLike,
                    h: ArrayLike, substeps: int = 1) -> FloatArray:
    """Advance many swing states by a time ``h`` under constant torques (vectorised RK4).

    Parameters
    ----------
    robot : ClimbingRobot
    x : array_like, shape (k, 2)
        States.
    torque : array_like, broadcastable to (k,)
        Torque held over the interval, N m.
    h : array_like, broadcastable to (k,)
        Interval length of each state, s (>= 0).
    substeps : int
        RK4 steps per interval.

    Returns
    -------
    ndarray, shape (k, 2)
    """
    x = np.asarray(x, float)
    if x.ndim != 2 or x.shape[1] != 2:
        raise DimensionError(f"x must have shape (k, 2), got {x.shape}")
    acc = np.asarray(torque, float) / robot.inertia
    hs = np.asarray(h, float) / substeps
    th, om = _rk4(x[:, 0], x[:, 1], acc, hs, substeps, robot.gravity / robot.length)
    return np.stack(np.broadcast_arrays(th, om), axis=-1)


def nominal_states(robot: ClimbingRobot, plan: Plan, steps: int, substeps: int = 1
                   ) -> FloatArray:
    """States of the noise-free plan at the first ``steps + 1`` step boundaries, (steps+1, 2)."""
    tau = plan.torque_sequence(steps)
    X = np.empty((steps + 1, 2))
    th, om = np.array([plan.start[0]]), np.array([plan.start[1]])
    X[0] = plan.start
    a, hs = robot.gravity / robot.length, plan.dt / substeps
    for k in range(steps):
        th, om = _rk4(th, om, np.array([tau[k] / robot.inertia]), hs, substeps, a)
        X[k + 1, 0], X[k + 1, 1] = th[0], om[0]
    return X


@dataclass(frozen=True, eq=False)
class SwingBatch:
    """Many simulated swings, kept over a range of steps.

    Attributes
    ----------
    dt : float
    first_step : int
        Step index of ``states[0]``.
    states : ndarray, shape (M+1, k, 2)
        States of the ``k`` swings at steps ``first_step .. first_step + M`` (time first).
    torque : ndarray, shape (M, k)
        Torque actually applied over those steps (command plus noise), N m.
    commands : ndarray, shape (M, k)
        Commanded torque over those steps (within the torque limit in closed loop).
    max_abs_command : float
        Largest commanded torque magnitude over the whole swing, N m.
    saturated_fraction : float
        Fraction of (sample, step) commands clipped at the torque limit.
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


#: Samples simulated together by one thread; each block has its own random streams, so
#: results do not depend on the number of threads.
_SIM_BLOCK = 4096
#: Threads of the swing simulation (the machine this targets has 2 cores).
_WORKERS = max(1, min(2, os.cpu_count() or 1))


def _seed_child(ss: np.random.SeedSequence, *key: int) -> np.random.SeedSequence:
    """A child sequence fixed by ``key`` (unlike ``ss.spawn()``, the same on every call)."""
    return np.random.SeedSequence(ss.entropy, spawn_key=(*ss.spawn_key, *key))


def simulate_swings(
    robot: ClimbingRobot,
    plan: Plan,
    samples: int,
    last_step: int,
    noise: NoiseModel,
    seed: np.random.SeedSequence | int,
    controller: TimeVaryingLQR | None = None,
    first_step: int = 0,
    substeps: int = 1,
) -> SwingBatch:
    """Simulate ``samples`` noisy swings of a plan, open loop or with a controller.

    Parameters
    ----------
    robot : ClimbingRobot
    plan : Plan
    samples : int
        Number of swings.
    last_step : int
        Simulate steps ``0 .. last_step - 1`` (states up to step ``last_step``).
    noise : NoiseModel
    seed : numpy.random.SeedSequence or int
        Samples are simulated in blocks of 4096; every block draws its initial errors, its
        torque noise and its measurement noise from three streams fixed by the seed and the
        block, so that the open and closed loops simulated from the same seed meet the same
        disturbances.
    controller : TimeVaryingLQR, optional
        Closed loop when given (its horizon must cover ``last_step`` steps); open loop
        (the plan's torque) otherwise.
    first_step : int
        First step whose state is kept.
    substeps : int
        RK4 steps per control step.

    Returns
    -------
    SwingBatch
    """
    if not 0 <= first_step <= last_step:
        raise DimensionError(f"need 0 <= first_step <= last_step, got {first_step}, {last_step}")
    if controller is not None and controller.steps < last_step:
        raise DimensionError(
            f"controller covers {controller.steps} steps, fewer than last_step = {last_step}"
        )
    n = int(samples)
    ss = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
    M = last_step - first_step
    states = np.empty((M + 1, n, 2))
    torque = np.empty((M, n))
    commands = np.empty((M, n))
    blocks = [(i, min(i + _SIM_BLOCK, n)) for i in range(0, n, _SIM_BLOCK)]

    def run(b: int) -> tuple[float, int]:
        lo, hi = blocks[b]
        return _simulate_block(robot, plan, hi - lo, last_step, noise, _seed_child(ss, b),
                               controller, first_step, substeps, states[:, lo:hi],
                               torque[:, lo:hi], commands[:, lo:hi])

    workers = min(_WORKERS, len(blocks))
    if workers <= 1:
        out = [run(b) for b in range(len(blocks))]
    else:  # numpy releases the GIL inside its loops: blocks run in parallel
        with ThreadPoolExecutor(max_workers=workers) as pool:
            out = list(pool.map(run, range(len(blocks))))
    max_cmd = max(m for m, _ in out) if out else 0.0
    n_sat = sum(k for _, k in out)
    sat = n_sat / (n * last_step) if last_step and n and controller is not None else 0.0
    return SwingBatch(dt=plan.dt, first_step=first_step, states=states, torque=torque,
                      commands=commands, max_abs_command=max_cmd, saturated_fraction=sat)


def _simulate_block(robot: ClimbingRobot, plan: Plan, n: int, last_step: int,
                    noise: NoiseModel, ss: np.random.SeedSequence,
                    controller: TimeVaryingLQR | None, first_step: int, substeps: int,
                    states: FloatArray, torque: FloatArray, commands: FloatArray
                    ) -> tuple[float, int]:
    """One block of :func:`simulate_swings`, written into the given views."""
    rng_init, rng_tau, rng_meas = (np.random.default_rng(_seed_child(ss, i)) for i in range(3))
    tau_nom = plan.torque_sequence(last_step)
    th = np.full(n, plan.start[0])
    om = np.full(n, plan.start[1])
    if any(noise.initial_error):
        e = rng_init.standard_normal((n, 2)) * np.asarray(noise.initial_error)
        th, om = th + e[:, 0], om + e[:, 1]
    a, inv_i, hs = robot.gravity / robot.length, 1.0 / robot.inertia, plan.dt / substeps
    sig_m = np.asarray(noise.measurement_noise)
    limit = robot.torque_limit
    max_cmd, n_sat = 0.0, 0
    for k in range(last_step):
        if controller is None:
            u = np.full(n, tau_nom[k])
        else:
            dth = th - controller.nominal_states[k, 0]
            dom = om - controller.nominal_states[k, 1]
            if sig_m[0] or sig_m[1]:
                v = rng_meas.standard_normal((n, 2))
                dth += sig_m[0] * v[:, 0]
                dom += sig_m[1] * v[:, 1]
            g = controller.gains[k, 0]
            u_raw = controller.nominal_u[k, 0] - g[0] * dth - g[1] * dom
            u = np.clip(u_raw, -limit, limit)
            n_sat += int(np.count_nonzero(u != u_raw))
        max_cmd = max(max_cmd, float(np.max(np.abs(u))))
        tau = u + noise.torque_noise * rng_tau.standard_normal(n) if noise.torque_noise else u
        if k >= first_step:
            j = k - first_step
            states[j, :, 0], states[j, :, 1] = th, om
            torque[j] = tau
            commands[j] = u
        th, om = _rk4(th, om, tau * inv_i, hs, substeps, a)
    states[-1, :, 0], states[-1, :, 1] = th, om
    return max_cmd, n_sat


def detach_states(batch: SwingBatch, robot: ClimbingRobot, detach_times: ArrayLike,
                  substeps: int = 1) -> FloatArray:
    """States at given detach instants, one per sample of the batch.

    Parameters
    ----------
    batch : SwingBatch
        ``k`` swings (or one swing shared by every detach instant).
    robot : ClimbingRobot
    detach_times : array_like, shape (n,)
        Instants after the plan's start, s; ``n == k`` or ``k == 1``.  They must lie within
        the batch's kept steps.
    substeps : int

    Returns
    -------
    ndarray, shape (n, 2)
    """
    t = np.asarray(detach_times, float)
    k_batch = batch.states.shape[1]
    if t.ndim != 1 or (k_batch != 1 and t.shape[0] != k_batch):
        raise DimensionError(
            f"detach_times must have shape ({k_batch},) or the batch one swing, got {t.shape}"
        )
    M = batch.torque.shape[0]
    lo, hi = batch.first_step * batch.dt, batch.last_step * batch.dt
    tol = _TIME_SLACK * max(1.0, hi)
    if t.size and (t.min() < lo - tol or t.max() > hi + tol):
        raise DimensionError(
            f"detach_times must lie in [{lo:.6g}, {hi:.6g}] s, got [{t.min():.6g}, {t.max():.6g}]"
        )
    if M < 1:
        raise DimensionError("batch must keep at least one step")
    rel = t / batch.dt - batch.first_step
    j = np.clip(np.floor(rel).astype(np.int64), 0, M - 1)
    h = np.clip((rel - j) * batch.dt, 0.0, None)
    rows = np.zeros(t.size, dtype=np.int64) if k_batch == 1 else np.arange(t.size)
    x = batch.states[j, rows]
    return integrate_swing(robot, x, batch.torque[j, rows], h, substeps)


def estimate_success(robot: ClimbingRobot, states: ArrayLike, confidence: float = 0.95,
                     method: str = "wilson", check: FlightCheck | None = None
                     ) -> SuccessEstimate:
    """Fraction of detach states whose flight catches peg B, with its confidence interval."""
    x = np.asarray(states, float)
    check = flight_check if check is None else check
    ok = check(robot, x[:, 0], x[:, 1])
    return SuccessEstimate.from_outcomes(ok, confidence, method)


# =========================================================================== sweeps
@dataclass(frozen=True)
class PlanValidation:
    """Every sweep of one plan; ``to_dict`` is the plan's entry in ``validation.json``."""

    plan: Plan
    jitter_limit: float
    jitter: tuple[float, ...]
    noise_free: tuple[SuccessEstimate, ...]
    rates: tuple[float, ...]
    rate_estimates: tuple[SuccessEstimate, ...]
    noisy_open: tuple[SuccessEstimate, ...]
    noisy_closed: tuple[SuccessEstimate, ...]
    torque_levels: tuple[float, ...]
    torque_open: tuple[SuccessEstimate, ...]
    torque_closed: tuple[SuccessEstimate, ...]
    noise_jitter: float
    measurement_scales: tuple[float, ...]
    measurement_open: SuccessEstimate
    measurement_closed: tuple[SuccessEstimate, ...]
    tracking: dict[str, Any]
    controller: dict[str, Any]
    samples: int

    def jitter_below(self, level: float = 0.99) -> float | None:
        """Smallest swept J whose noise-free success rate is below ``level`` (None if none)."""
        for j, e in zip(self.jitter, self.noise_free, strict=True):
            if e.rate < level:
                return j
        return None

    def to_dict(self) -> dict[str, Any]:
        p = self.plan
        rates = [r for r in self.rates]
        out: dict[str, Any] = {
            "dt": p.dt,
            "start": list(p.start),
            "window_start_index": p.window_start_index,
            "window_steps": p.window_steps,
            "window_duration": p.window_duration,
            "half_window": 0.5 * p.window_duration,
            "detach_time": p.detach_time,
            "jitter_limit": self.jitter_limit,
            "samples": self.samples,
            "jitter": list(self.jitter),
            **_curve(self.noise_free),
            "jitter_below_99": self.jitter_below(0.99),
            "controller_rate": {"rate_hz": rates, "jitter": [0.5 / r for r in rates],
                                **_curve(self.rate_estimates)},
            "noisy_jitter": {"jitter": list(self.jitter), "open_loop": _curve(self.noisy_open),
                             "closed_loop": _curve(self.noisy_closed)},
            "torque_noise": {"jitter": self.noise_jitter, "sigma_tau": list(self.torque_levels),
                             "open_loop": _curve(self.torque_open),
                             "closed_loop": _curve(self.torque_closed)},
            "measurement_noise": {"jitter": self.noise_jitter,
                                  "scale": list(self.measurement_scales),
                                  "open_loop": self.measurement_open.to_dict(),
                                  "closed_loop": _curve(self.measurement_closed)},
            "tracking": self.tracking,
            "controller": self.controller,
        }
        return out


def _usable(values: Sequence[float], limit: float) -> tuple[float, ...]:
    """The values a plan can be evaluated at: detach instants may not precede its start."""
    return tuple(v for v in values if v <= limit * (1.0 + _TIME_SLACK) + _TIME_SLACK)


def _plan_points(plan: Plan, s: ValidationSettings) -> tuple[tuple[float, ...],
                                                                tuple[float, ...]]:
    limit = plan.detach_time
    half = 0.5 * plan.window_duration
    extra = [half] if half > 0 and not any(abs(j - half) < 1e-12 for j in s.jitter) else []
    jit = _usable(sorted([*s.jitter, *extra]), limit)
    rates = tuple(f for f in s.controller_rates if _usable([0.5 / f], limit))
    return jit, rates


def count_points(plans: Sequence[Plan], settings: ValidationSettings) -> int:
    """Number of Monte-Carlo points :func:`validate_plans` evaluates (for a progress bar)."""
    total = 0
    for p in plans:
        jit, rates = _plan_points(p, settings)
        total += (3 * len(jit) + len(rates) + 2 * len(settings.torque_noise_levels)
                  + 1 + len(settings.measurement_noise_scales))
    return total


def _plan_seed(seed: int, name: str) -> np.random.SeedSequence:
    return np.random.SeedSequence(seed, spawn_key=(zlib.crc32(name.encode("utf-8")),))


def validate_plan(
    robot: ClimbingRobot,
    plan: Plan,
    settings: ValidationSettings,
    check: FlightCheck | None = None,
    progress: Callable[[int], None] | None = None,
) -> PlanValidation:
    """Run every sweep of ``settings`` on one plan.

    Parameters
    ----------
    robot : ClimbingRobot
    plan : Plan
    settings : ValidationSettings
    check : callable, optional
        Flight check ``(robot, theta0, thetadot0) -> bool array``; :func:`flight_check` by
        default.
    progress : callable, optional
        Called with the number of points just finished.

    Returns
    -------
    PlanValidation
    """
    s = settings
    n = s.samples
    tick = progress if progress is not None else (lambda _k: None)
    t_c = plan.detach_time
    jit, rates = _plan_points(plan, s)
    nj = min(s.noise_jitter, t_c)
    j_max = max([*jit, *(0.5 / f for f in rates), nj])
    dt = plan.dt
    first = max(0, int(math.floor((t_c - j_max) / dt + 1e-9)) - 1)
    last = int(math.ceil((t_c + j_max) / dt - 1e-9)) + 1
    seeds = _plan_seed(s.seed, plan.name).spawn(5)

    def est(states: FloatArray) -> SuccessEstimate:
        return estimate_success(robot, states, s.confidence, s.ci_method, check)

    def draws(ss: np.random.SeedSequence, half: float) -> FloatArray:
        rng = np.random.default_rng(ss)
        return t_c + rng.uniform(-half, half, n) if half > 0 else np.full(n, t_c)

    # ---- noise-free: one nominal swing shared by every sample
    X = nominal_states(robot, plan, last, s.substeps)
    tau = plan.torque_sequence(last)
    nominal = SwingBatch(dt=dt, first_step=first, states=X[first:, None], torque=tau[first:, None],
                         commands=tau[first:, None], max_abs_command=float(np.max(np.abs(tau))),
                         saturated_fraction=0.0)
    noise_free = []
    for ss, J in zip(seeds[0].spawn(len(jit)), jit, strict=True):
        noise_free.append(est(detach_states(nominal, robot, draws(ss, J), s.substeps)))
        tick(1)
    rate_est = []
    for ss, f in zip(seeds[1].spawn(len(rates)), rates, strict=True):
        rate_est.append(est(detach_states(nominal, robot, draws(ss, 0.5 / f), s.substeps)))
        tick(1)

    # ---- closed loop along the plan (nominal extended by the held torque)
    ctrl = design_tvlqr(robot, X, tau, dt, s.lqr)

    def noisy_pair(ss: np.random.SeedSequence, noise: NoiseModel, halves: Sequence[float],
                   loops: Sequence[bool]) -> tuple[list[list[SuccessEstimate]], list[SwingBatch]]:
        swing_ss, *point_ss = ss.spawn(1 + len(halves))
        results: list[list[SuccessEstimate]] = []
        batches = []
        for closed in loops:
            # without any noise both loops follow the plan exactly: reuse the nominal swing
            batch = nominal if noise.is_zero else simulate_swings(
                robot, plan, n, last, noise, swing_ss, ctrl if closed else None, first,
                s.substeps)
            row = []
            for pss, J in zip(point_ss, halves, strict=True):
                row.append(est(detach_states(batch, robot, draws(pss, J), s.substeps)))
                tick(1)
            results.append(row)
            batches.append(batch)
        return results, batches

    (noisy_open, noisy_closed), (b_open, b_closed) = noisy_pair(
        seeds[2], s.noise, jit, (False, True))
    k_c = min(max(int(round(t_c / dt)) - first, 0), b_open.states.shape[0] - 1)
    x_ref = X[first + k_c]
    err_o = b_open.states[k_c] - x_ref
    err_c = b_closed.states[k_c] - x_ref
    tracking = {
        "step": first + k_c,
        "open_loop_rms": np.sqrt(np.mean(err_o**2, axis=0)).tolist(),
        "closed_loop_rms": np.sqrt(np.mean(err_c**2, axis=0)).tolist(),
        "closed_loop_max_abs_command": b_closed.max_abs_command,
        "closed_loop_saturated_fraction": b_closed.saturated_fraction,
        "torque_limit": robot.torque_limit,
    }
    del b_open, b_closed

    torque_open, torque_closed = [], []
    for ss, sig in zip(seeds[3].spawn(len(s.torque_noise_levels)), s.torque_noise_levels,
                       strict=True):
        (o, c), _ = noisy_pair(ss, NoiseModel(torque_noise=sig), [nj], (False, True))
        torque_open.append(o[0])
        torque_closed.append(c[0])

    meas_ss = seeds[4].spawn(1 + len(s.measurement_noise_scales))
    (mo,), _ = noisy_pair(meas_ss[0], NoiseModel(s.noise.torque_noise, s.noise.initial_error),
                          [nj], (False,))
    meas_closed = []
    for ss, scale in zip(meas_ss[1:], s.measurement_noise_scales, strict=True):
        noise = NoiseModel(s.noise.torque_noise, s.noise.initial_error,
                           tuple(scale * v for v in s.noise.measurement_noise))
        (c,), _ = noisy_pair(ss, noise, [nj], (True,))
        meas_closed.append(c[0])

    return PlanValidation(
        plan=plan,
        jitter_limit=t_c,
        jitter=jit,
        noise_free=tuple(noise_free),
        rates=rates,
        rate_estimates=tuple(rate_est),
        noisy_open=tuple(noisy_open),
        noisy_closed=tuple(noisy_closed),
        torque_levels=s.torque_noise_levels,
        torque_open=tuple(torque_open),
        torque_closed=tuple(torque_closed),
        noise_jitter=nj,
        measurement_scales=s.measurement_noise_scales,
        measurement_open=mo[0],
        measurement_closed=tuple(meas_closed),
        tracking=tracking,
        controller={"riccati_residual": ctrl.riccati_residual,
                    "min_eigenvalue": ctrl.min_eigenvalue,
                    "max_abs_gain": np.max(np.abs(ctrl.gains[:, 0]), axis=0).tolist(),
                    "steps": ctrl.steps},
        samples=n,
    )


@dataclass(frozen=True)
class ValidationReport:
    """Validation of every plan; ``to_dict`` is the content of ``validation.json``."""

    settings: ValidationSettings
    robot: ClimbingRobot
    plans: tuple[PlanValidation, ...]

    def plan(self, name: str) -> PlanValidation:
        """The validation of the plan called ``name``."""
        for p in self.plans:
            if p.plan.name == name:
                return p
        raise KeyError(name)

    def to_dict(self) -> dict[str, Any]:
        r = self.robot
        return {
            "settings": self.settings.to_dict(),
            "robot": {"length": r.length, "mass": r.mass, "gravity": r.gravity,
                      "torque_limit": r.torque_limit, "peg_offset": list(r.peg_offset),
                      "catch_radius": r.catch_radius, "catch_end": r.catch_end},
            "models": {
                "detach": "commanded at the middle of the plan's window; actual instant "
                          "uniform in +-J about it",
                "controller_rate": "detach issued at the controller sample nearest the "
                                   "commanded instant, unknown phase: uniform in +-1/(2f)",
                "torque_noise": "white Gaussian, std sigma_tau, constant over each control "
                                "step, added to the saturated command",
                "initial_error": "Gaussian error of the start state, std per coordinate",
                "measurement_noise": "white Gaussian error of the state the closed-loop "
                                     "controller measures at each step; time-triggered detach",
                "closed_loop": "time-varying LQR along the plan, ZOH of the linearisation at "
                               "each step's midpoint, torque command saturated at the limit",
                "confidence_interval": f"{self.settings.ci_method}, "
                                       f"{100 * self.settings.confidence:g}%",
            },
            "plans": {p.plan.name: p.to_dict() for p in self.plans},
        }


def validate_plans(
    scenario: Scenario,
    plans: Sequence[Plan],
    settings: ValidationSettings | None = None,
    check: FlightCheck | None = None,
    progress: Callable[[int], None] | None = None,
) -> ValidationReport:
    """Validate every plan on the scenario's robot (see :func:`validate_plan`)."""
    settings = ValidationSettings.from_scenario(scenario) if settings is None else settings
    if not plans:
        raise ConfigError("plans must hold at least one plan")
    robot = ClimbingRobot.from_scenario(scenario)
    out = tuple(validate_plan(robot, p, settings, check, progress) for p in plans)
    return ValidationReport(settings=settings, robot=robot, plans=out)
