"""The settings of the Monte-Carlo validation (:mod:`robustjump.core.validation`)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, ClassVar

from robustjump.core import checks
from robustjump.core.maneuver import Maneuver
from robustjump.core.montecarlo import NoiseModel
from robustjump.core.mpc import MPCSettings
from robustjump.core.record import Record
from robustjump.core.stats import CI_METHODS
from robustjump.core.tvlqr import LQRWeights
from robustjump.errors import ConfigError, DimensionError

__all__ = ["ValidationSettings"]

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
    mpc : bool
        Also run the receding-horizon controller (:mod:`robustjump.core.mpc`) on the noisy
        curve.
    mpc_samples : int
        Samples of the receding-horizon curve (at most ``samples``); the open loop and the
        LQR are re-run on the same samples when it is smaller, so the three controllers
        are compared on the same draws.
    mpc_lead : int
        Steps before the window at which the receding-horizon correction starts.
    mpc_margin : float
        Goal margin the correction asks of the predicted window states.
    objective_jitter : float
        Transition jitter J at which the report names the plan and controller to use
        (highest lower confidence bound of the noisy success rate), s.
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
    mpc: bool = True
    mpc_samples: int = 2000
    mpc_lead: int = 20
    mpc_margin: float = 0.002
    objective_jitter: float = 0.1

    def __post_init__(self) -> None:
        def put(key: str, value: Any) -> None:
            object.__setattr__(self, key, value)

        put("samples", checks.integer(self.samples, "validate.samples", 1))
        put("seed", checks.seed(self.seed, "validate.seed"))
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
        if not isinstance(self.mpc, bool):
            raise ConfigError(f"validate.mpc must be true or false, got {self.mpc!r}")
        put("mpc_samples", checks.integer(self.mpc_samples, "validate.mpc_samples", 1))
        put("mpc_lead", checks.integer(self.mpc_lead, "validate.mpc_lead", 0))
        for key in ("mpc_margin", "objective_jitter"):
            put(key, checks.non_negative(getattr(self, key), f"validate.{key}"))
        put("confidence",
            checks.in_open_interval(self.confidence, "validate.confidence", 0.0, 1.0))
        if not isinstance(self.ci_method, str) or self.ci_method not in CI_METHODS:
            raise ConfigError(f'validate.ci_method must be "wilson" or "clopper-pearson", got '
                              f'{self.ci_method!r:.60}')

    @property
    def noise(self) -> NoiseModel:
        """The noise of the noisy curves."""
        return NoiseModel(self.torque_noise, self.initial_error, self.measurement_noise)

    @property
    def lqr(self) -> LQRWeights:
        """The weights of the time-varying LQR."""
        return LQRWeights(q=self.lqr_q, r=self.lqr_r, qf=self.lqr_qf)

    @property
    def mpc_settings(self) -> MPCSettings:
        """The settings of the receding-horizon controller."""
        return MPCSettings(lead=self.mpc_lead, margin=self.mpc_margin)

    @property
    def controllers(self) -> tuple[str, ...]:
        """Names of the controllers of the noisy curve, in report order."""
        return ("open_loop", "tvlqr", "mpc") if self.mpc else ("open_loop", "tvlqr")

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
            "mpc": {"enabled": self.mpc, "samples": self.mpc_samples, "lead": self.mpc_lead,
                    "margin": self.mpc_margin},
            "objective_jitter": self.objective_jitter,
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> ValidationSettings:
        """Inverse of :meth:`to_dict`."""
        noise, lqr = data["noise"], data["lqr"]
        mpc = data.get("mpc", {})
        extra: dict[str, Any] = {}
        if mpc:
            extra.update(mpc=mpc["enabled"], mpc_samples=mpc["samples"],
                         mpc_lead=mpc["lead"], mpc_margin=mpc["margin"])
        if "objective_jitter" in data:
            extra["objective_jitter"] = data["objective_jitter"]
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
            confidence=data["confidence"], ci_method=data["ci_method"], **extra,
        )


def _length(value: Any) -> int:
    try:
        return len(value)
    except TypeError as err:
        raise ConfigError(f"validate.initial_error must be a list of numbers, got {value!r}"
                          ) from err
