r"""Monte-Carlo validation of plans: how often does the transition really succeed?

For every plan, on any :class:`~robustjump.core.maneuver.Maneuver`, :func:`validate_plans`
estimates the success probability (goal margin :math:`\le 0` at the transition state)
under the sweeps of :class:`ValidationSettings`, open loop and with a time-varying LQR
along the plan (:mod:`robustjump.core.tvlqr`).  The noisy motions are simulated by
:mod:`robustjump.core.montecarlo`; every probability carries a confidence interval
(:mod:`robustjump.core.stats`).

Models
------
Transition timing
    The transition is commanded at the middle of the plan's window,
    :math:`t_c = (\text{window\_start\_index} + \text{window\_steps}/2)\,dt`; the actual
    instant is :math:`t_c + \Delta`, :math:`\Delta \sim U(-J, J)`.
Digital controller at f Hz
    The controller acts only at its sample instants, whose phase relative to the plan is
    unknown (uniform over one period).  It issues the transition at the sample instant
    nearest :math:`t_c`, so :math:`\Delta \sim U(-\tfrac1{2f}, \tfrac1{2f})` (5 Hz: +-0.1 s).
    Only the transition command is quantised; the input keeps the plan's step ``dt``.
Noise
    Input noise, initial-state error and measurement noise as in
    :mod:`robustjump.core.montecarlo`.

Random numbers come from ``numpy.random.SeedSequence(seed)``: every plan gets a child
sequence keyed by its label and every sweep point a child of that, so the same seed gives
the same numbers whatever other plans are present.  Within one noisy curve the noise
realisations are shared by all points and by the open and closed loops (common random
numbers: the curves differ only through what they vary).
"""

from __future__ import annotations

import dataclasses
import math
import zlib
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from robustjump.core import checks
from robustjump.core.maneuver import Maneuver, input_bounds
from robustjump.core.montecarlo import (
    TIME_SLACK,
    NoiseModel,
    SampleBatch,
    SuccessCheck,
    estimate_success,
    simulate_batch,
    transition_states,
)
from robustjump.core.plan import Plan
from robustjump.core.record import Record
from robustjump.core.stats import CI_METHODS, SuccessEstimate, curve
from robustjump.core.tvlqr import LQRWeights, design_tvlqr
from robustjump.errors import ConfigError, DimensionError

__all__ = [
    "ValidationSettings",
    "PlanValidation",
    "ValidationReport",
    "count_points",
    "validate_plan",
    "validate_plans",
]

FloatArray = np.ndarray
Progress = Callable[[int], None]

_DEFAULT_JITTER = (*(round(0.0025 * i, 10) for i in range(8)),
                   *(round(0.01 * i, 10) for i in range(2, 21)))
_STATE_VECTORS = ("initial_error", "measurement_noise", "lqr_q", "lqr_qf")


@dataclass(frozen=True)
class ValidationSettings(Record):
    """What ``validate`` sweeps: the ``[validate]`` section of a scenario, for any system.

    Every field is checked once, here; the messages name it ``validate.<field>``.  The four
    per-state vectors must have one entry per state coordinate (all the same length, and
    :attr:`state_dim` entries where a subclass fixes it).

    Attributes
    ----------
    samples, seed : int
        Monte-Carlo samples per point; root seed.
    jitter : tuple of float
        Half-widths J of the uniform transition-time error, s.  Half of each plan's window
        is added to the list for that plan, so the claim "robust for J up to half the
        window" is checked where it is tightest.
    controller_rates : tuple of float
        Sample rates f of a digital controller that commands the transition, Hz.
    torque_noise : float
        Std of the white input noise per control step of the noisy curves.
    torque_noise_levels : tuple of float
        Input-noise stds of the input-noise sweep.
    initial_error, measurement_noise : tuple of float
        Stds, one per state coordinate, of the start-state error and of the state the
        closed-loop controller measures at each step.
    measurement_noise_scales : tuple of float
        Multipliers of ``measurement_noise`` in the measurement-noise sweep.
    noise_jitter : float
        Transition jitter J of the two noise sweeps, s.
    lqr_q, lqr_r, lqr_qf : tuple of float, float, tuple of float
        Time-varying LQR weights: state (diagonal), input, terminal state (diagonal).
    substeps : int
        Runge-Kutta steps per control step.
    confidence : float
        Level of the confidence intervals.
    ci_method : str
        ``"wilson"`` or ``"clopper-pearson"``.
    """

    #: Number of entries of the per-state vectors (``None``: any, but the same for all).
    state_dim: ClassVar[int | None] = None

    samples: int = 10000
    seed: int = 0
    jitter: tuple[float, ...] = _DEFAULT_JITTER
    controller_rates: tuple[float, ...] = (5.0, 10.0, 20.0, 50.0)
    torque_noise: float = 0.2
    torque_noise_levels: tuple[float, ...] = (0.0, 0.1, 0.2, 0.5, 1.0)
    initial_error: tuple[float, ...] = (0.005, 0.02)
    measurement_noise: tuple[float, ...] = (0.002, 0.01)
    measurement_noise_scales: tuple[float, ...] = (0.0, 1.0, 2.0, 5.0, 10.0)
    noise_jitter: float = 0.05
    lqr_q: tuple[float, ...] = (2500.0, 100.0)
    lqr_r: float = 1.0
    lqr_qf: tuple[float, ...] = (2500.0, 100.0)
    substeps: int = 1
    confidence: float = 0.95
    ci_method: str = "wilson"

    def __post_init__(self) -> None:
        def put(key: str, value: Any) -> None:
            object.__setattr__(self, key, value)

        put("samples", checks.integer(self.samples, "validate.samples", 1))
        put("seed", checks.integer(self.seed, "validate.seed", 0))
        put("substeps", checks.integer(self.substeps, "validate.substeps", 1, 10_000))
        for key in ("jitter", "torque_noise_levels", "measurement_noise_scales"):
            put(key, checks.number_list(getattr(self, key), f"validate.{key}", lower=0.0))
        put("controller_rates", checks.number_list(
            self.controller_rates, "validate.controller_rates", lower=0.0, strict=True))
        size = self.state_dim if self.state_dim is not None else _length(self.initial_error)
        for key in _STATE_VECTORS:
            vals = checks.vector(getattr(self, key), f"validate.{key}", size)
            put(key, checks.number_list(vals, f"validate.{key}", lower=0.0))
        for key in ("torque_noise", "noise_jitter"):
            put(key, checks.non_negative(getattr(self, key), f"validate.{key}"))
        put("lqr_r", checks.positive(self.lqr_r, "validate.lqr_r"))
        put("confidence",
            checks.in_open_interval(self.confidence, "validate.confidence", 0.0, 1.0))
        if self.ci_method not in CI_METHODS:
            raise ConfigError(
                f'validate.ci_method must be "wilson" or "clopper-pearson", got {self.ci_method!r}'
            )

    @property
    def noise(self) -> NoiseModel:
        """The noise of the noisy curves."""
        return NoiseModel(self.torque_noise, self.initial_error, self.measurement_noise)

    @property
    def lqr(self) -> LQRWeights:
        """The weights of the time-varying LQR."""
        return LQRWeights(q=self.lqr_q, r=self.lqr_r, qf=self.lqr_qf)

    def check_system(self, system: Maneuver) -> None:
        """Raise :class:`~robustjump.errors.DimensionError` unless the per-state vectors fit.

        The vectors must have one entry per state coordinate of ``system``.
        """
        n = system.state_dim
        for key in _STATE_VECTORS:
            if len(getattr(self, key)) != n:
                raise DimensionError(
                    f"validate.{key} must have {n} entries (one per state of the system), "
                    f"got {len(getattr(self, key))}"
                )

    def with_overrides(self, samples: int | None = None, seed: int | None = None
                       ) -> ValidationSettings:
        """A copy with ``samples`` and/or ``seed`` replaced (``None`` keeps the value)."""
        return dataclasses.replace(
            self,
            samples=self.samples if samples is None else samples,
            seed=self.seed if seed is None else seed,
        )

    def to_dict(self) -> dict[str, Any]:
        """The settings as ``validation.json`` records them (noise and LQR grouped)."""
        return {
            "samples": self.samples, "seed": self.seed, "jitter": list(self.jitter),
            "controller_rates": list(self.controller_rates), "noise": self.noise.to_dict(),
            "torque_noise_levels": list(self.torque_noise_levels),
            "measurement_noise_scales": list(self.measurement_noise_scales),
            "noise_jitter": self.noise_jitter,
            "lqr": {"q": list(self.lqr_q), "r": self.lqr_r, "qf": list(self.lqr_qf)},
            "substeps": self.substeps, "confidence": self.confidence,
            "ci_method": self.ci_method,
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> ValidationSettings:
        """Inverse of :meth:`to_dict`."""
        noise, lqr = data["noise"], data["lqr"]
        return cls(
            samples=data["samples"], seed=data["seed"], jitter=tuple(data["jitter"]),
            controller_rates=tuple(data["controller_rates"]),
            torque_noise=noise["torque_noise"],
            torque_noise_levels=tuple(data["torque_noise_levels"]),
            initial_error=tuple(noise["initial_error"]),
            measurement_noise=tuple(noise["measurement_noise"]),
            measurement_noise_scales=tuple(data["measurement_noise_scales"]),
            noise_jitter=data["noise_jitter"], lqr_q=tuple(lqr["q"]), lqr_r=lqr["r"],
            lqr_qf=tuple(lqr["qf"]), substeps=data["substeps"],
            confidence=data["confidence"], ci_method=data["ci_method"],
        )


def _length(value: Any) -> int:
    try:
        return len(value)
    except TypeError as err:
        raise ConfigError(f"validate.initial_error must be a list of numbers, got {value!r}"
                          ) from err


# =========================================================================== results
@dataclass(frozen=True)
class PlanValidation(Record):
    """Every sweep of one plan; :meth:`summary_entry` is its entry in ``validation.json``."""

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
        """JSON-ready dict of every field (the plan whole, each estimate as its dict)."""
        def est(values: Sequence[SuccessEstimate]) -> list[dict[str, Any]]:
            return [e.to_dict() for e in values]

        return {
            "plan": self.plan.to_dict(), "jitter_limit": self.jitter_limit,
            "jitter": list(self.jitter), "noise_free": est(self.noise_free),
            "rates": list(self.rates), "rate_estimates": est(self.rate_estimates),
            "noisy_open": est(self.noisy_open), "noisy_closed": est(self.noisy_closed),
            "torque_levels": list(self.torque_levels), "torque_open": est(self.torque_open),
            "torque_closed": est(self.torque_closed), "noise_jitter": self.noise_jitter,
            "measurement_scales": list(self.measurement_scales),
            "measurement_open": self.measurement_open.to_dict(),
            "measurement_closed": est(self.measurement_closed),
            "tracking": self.tracking, "controller": self.controller, "samples": self.samples,
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> PlanValidation:
        """Inverse of :meth:`to_dict`."""
        def est(key: str) -> tuple[SuccessEstimate, ...]:
            return tuple(SuccessEstimate.from_dict(e) for e in data[key])

        def floats(key: str) -> tuple[float, ...]:
            return tuple(float(v) for v in data[key])

        return cls(
            plan=Plan.from_dict(data["plan"]), jitter_limit=float(data["jitter_limit"]),
            jitter=floats("jitter"), noise_free=est("noise_free"), rates=floats("rates"),
            rate_estimates=est("rate_estimates"), noisy_open=est("noisy_open"),
            noisy_closed=est("noisy_closed"), torque_levels=floats("torque_levels"),
            torque_open=est("torque_open"), torque_closed=est("torque_closed"),
            noise_jitter=float(data["noise_jitter"]),
            measurement_scales=floats("measurement_scales"),
            measurement_open=SuccessEstimate.from_dict(data["measurement_open"]),
            measurement_closed=est("measurement_closed"), tracking=dict(data["tracking"]),
            controller=dict(data["controller"]), samples=int(data["samples"]),
        )

    def summary_entry(self) -> dict[str, Any]:
        """JSON-ready dict (the layout of ``validation.json``'s ``plans`` entries)."""
        p = self.plan
        rates = list(self.rates)
        return {
            "dt": p.dt,
            "start": p.start.tolist(),
            "window_start_index": p.window_start_index,
            "window_steps": p.window_steps,
            "window_duration": p.window_duration,
            "half_window": 0.5 * p.window_duration,
            "detach_time": p.detach_time,
            "jitter_limit": self.jitter_limit,
            "samples": self.samples,
            "jitter": list(self.jitter),
            **curve(self.noise_free),
            "jitter_below_99": self.jitter_below(0.99),
            "controller_rate": {"rate_hz": rates, "jitter": [0.5 / r for r in rates],
                                **curve(self.rate_estimates)},
            "noisy_jitter": {"jitter": list(self.jitter), "open_loop": curve(self.noisy_open),
                             "closed_loop": curve(self.noisy_closed)},
            "torque_noise": {"jitter": self.noise_jitter, "sigma_tau": list(self.torque_levels),
                             "open_loop": curve(self.torque_open),
                             "closed_loop": curve(self.torque_closed)},
            "measurement_noise": {"jitter": self.noise_jitter,
                                  "scale": list(self.measurement_scales),
                                  "open_loop": self.measurement_open.to_dict(),
                                  "closed_loop": curve(self.measurement_closed)},
            "tracking": self.tracking,
            "controller": self.controller,
        }


_MODELS = {
    "detach": "commanded at the middle of the plan's window; actual instant uniform in +-J "
              "about it",
    "controller_rate": "detach issued at the controller sample nearest the commanded "
                       "instant, unknown phase: uniform in +-1/(2f)",
    "torque_noise": "white Gaussian, std sigma_tau, constant over each control step, added "
                    "to the saturated command",
    "initial_error": "Gaussian error of the start state, std per coordinate",
    "measurement_noise": "white Gaussian error of the state the closed-loop controller "
                         "measures at each step; time-triggered detach",
    "closed_loop": "time-varying LQR along the plan, ZOH of the linearisation at each "
                   "step's midpoint, command saturated at the input bounds",
}


@dataclass(frozen=True)
class ValidationReport(Record):
    """Validation of every plan; :meth:`summary` is the content of ``validation.json``."""

    settings: ValidationSettings
    plans: tuple[PlanValidation, ...]
    system: dict[str, Any] = dataclasses.field(default_factory=dict)

    def plan(self, label: str) -> PlanValidation:
        """The validation of the plan labelled ``label``."""
        for p in self.plans:
            if p.plan.label == label:
                return p
        raise KeyError(label)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict of every field: ``settings``, ``plans`` (a list), ``system``."""
        return {"settings": self.settings.to_dict(),
                "plans": [p.to_dict() for p in self.plans], "system": self.system}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> ValidationReport:
        """Inverse of :meth:`to_dict`."""
        return cls(ValidationSettings.from_dict(data["settings"]),
                   tuple(PlanValidation.from_dict(p) for p in data["plans"]),
                   dict(data.get("system", {})))

    def summary(self) -> dict[str, Any]:
        """``validation.json``: ``settings``, ``system``, ``models`` and ``plans`` by label."""
        s = self.settings
        return {
            "settings": s.to_dict(),
            "system": self.system,
            "models": {**_MODELS,
                       "confidence_interval": f"{s.ci_method}, {100 * s.confidence:g}%"},
            "plans": {p.plan.label: p.summary_entry() for p in self.plans},
        }


# =========================================================================== sweeps
def _usable(values: Sequence[float], limit: float) -> tuple[float, ...]:
    """The values a plan can be evaluated at: transition instants may not precede its start."""
    return tuple(v for v in values if v <= limit * (1.0 + TIME_SLACK) + TIME_SLACK)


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


def _plan_seed(seed: int, label: str) -> np.random.SeedSequence:
    return np.random.SeedSequence(seed, spawn_key=(zlib.crc32(label.encode("utf-8")),))


def validate_plan(
    system: Maneuver,
    plan: Plan,
    settings: ValidationSettings,
    check: SuccessCheck | None = None,
    progress: Progress | None = None,
) -> PlanValidation:
    """Run every sweep of ``settings`` on one plan.

    Parameters
    ----------
    system : Maneuver
    plan : Plan
        Its ``start`` and ``torque`` are used (its states are re-integrated with the scheme
        of the noisy motions, the last input held); its ``label`` keys the random streams.
    settings : ValidationSettings
    check : callable, optional
        ``check(x) -> bool array`` on transition states of shape (k, n); by default
        ``system.goal_margin(x) <= 0``.
    progress : callable, optional
        Called with the number of points just finished.

    Returns
    -------
    PlanValidation
    """
    s = settings
    s.check_system(system)
    n = s.samples
    tick = progress if progress is not None else (lambda _k: None)
    t_c = plan.detach_time
    jit, rates = _plan_points(plan, s)
    nj = min(s.noise_jitter, t_c)
    j_max = max([*jit, *(0.5 / f for f in rates), nj])
    dt = plan.dt
    first = max(0, int(math.floor((t_c - j_max) / dt + 1e-9)) - 1)
    last = int(math.ceil((t_c + j_max) / dt - 1e-9)) + 1
    seeds = _plan_seed(s.seed, plan.label).spawn(5)

    def est(states: FloatArray) -> SuccessEstimate:
        return estimate_success(system, states, s.confidence, s.ci_method, check)

    def draws(ss: np.random.SeedSequence, half: float) -> FloatArray:
        rng = np.random.default_rng(ss)
        return t_c + rng.uniform(-half, half, n) if half > 0 else np.full(n, t_c)

    def at(batch: SampleBatch, times: FloatArray) -> FloatArray:
        return transition_states(system, batch, times, s.substeps)

    # ---- noise-free: one nominal motion shared by every sample
    nominal, X, u = SampleBatch.nominal(system, plan, first, last, s.substeps)
    noise_free = []
    for ss, J in zip(seeds[0].spawn(len(jit)), jit, strict=True):
        noise_free.append(est(at(nominal, draws(ss, J))))
        tick(1)
    rate_est = []
    for ss, f in zip(seeds[1].spawn(len(rates)), rates, strict=True):
        rate_est.append(est(at(nominal, draws(ss, 0.5 / f))))
        tick(1)

    # ---- closed loop along the plan (nominal extended by the held input)
    ctrl = design_tvlqr(system, X, u, dt, s.lqr)

    def noisy_pair(ss: np.random.SeedSequence, noise: NoiseModel, halves: Sequence[float],
                   loops: Sequence[bool]) -> tuple[list[list[SuccessEstimate]], list[SampleBatch]]:
        swing_ss, *point_ss = ss.spawn(1 + len(halves))
        results: list[list[SuccessEstimate]] = []
        batches = []
        for closed in loops:
            # without any noise both loops follow the plan exactly: reuse the nominal motion
            batch = nominal if noise.is_zero else simulate_batch(
                system, plan, n, last, noise, swing_ss, ctrl if closed else None, first,
                s.substeps)
            row = []
            for pss, J in zip(point_ss, halves, strict=True):
                row.append(est(at(batch, draws(pss, J))))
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
    lo, hi = input_bounds(system)
    tracking = {
        "step": first + k_c,
        "open_loop_rms": np.sqrt(np.mean(err_o**2, axis=0)).tolist(),
        "closed_loop_rms": np.sqrt(np.mean(err_c**2, axis=0)).tolist(),
        "closed_loop_max_abs_command": b_closed.max_abs_command,
        "closed_loop_saturated_fraction": b_closed.saturated_fraction,
        "input_lower": lo.tolist(),
        "input_upper": hi.tolist(),
    }
    del b_open, b_closed

    torque_open, torque_closed = [], []
    for ss, sig in zip(seeds[3].spawn(len(s.torque_noise_levels)), s.torque_noise_levels,
                       strict=True):
        (o, c), _ = noisy_pair(ss, NoiseModel(torque_noise=sig), [nj], (False, True))
        torque_open.append(o[0])
        torque_closed.append(c[0])

    meas_ss = seeds[4].spawn(1 + len(s.measurement_noise_scales))
    (mo,), _ = noisy_pair(meas_ss[0], NoiseModel(s.torque_noise, s.initial_error),
                          [nj], (False,))
    meas_closed = []
    for ss, scale in zip(meas_ss[1:], s.measurement_noise_scales, strict=True):
        noise = NoiseModel(s.torque_noise, s.initial_error,
                           tuple(scale * v for v in s.measurement_noise))
        (c,), _ = noisy_pair(ss, noise, [nj], (True,))
        meas_closed.append(c[0])

    gain = np.max(np.abs(ctrl.gains), axis=0)  # (m, n)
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
                    "max_abs_gain": (gain[0] if gain.shape[0] == 1 else gain).tolist(),
                    "steps": ctrl.steps},
        samples=n,
    )


def validate_plans(
    system: Maneuver,
    plans: Sequence[Plan],
    settings: ValidationSettings,
    progress: Progress | None = None,
    check: SuccessCheck | None = None,
) -> ValidationReport:
    """Validate every plan on ``system`` (see :func:`validate_plan`).

    Parameters
    ----------
    system : Maneuver
    plans : sequence of Plan
        Distinct labels (they key the random streams and the report).
    settings : ValidationSettings
    progress : callable, optional
        Called with the number of points just finished (:func:`count_points` in all).
    check : callable, optional
        See :func:`validate_plan`.
    """
    if not plans:
        raise ConfigError("plans must hold at least one plan")
    labels = [p.label for p in plans]
    if len(set(labels)) != len(labels):
        raise ConfigError(f"plans must have distinct labels, got {labels}")
    settings.check_system(system)
    out = tuple(validate_plan(system, p, settings, check, progress) for p in plans)
    lo, hi = input_bounds(system)
    info = {"state_names": list(system.state_names), "input_names": list(system.input_names),
            "input_lower": lo.tolist(), "input_upper": hi.tolist()}
    return ValidationReport(settings=settings, plans=out, system=info)
