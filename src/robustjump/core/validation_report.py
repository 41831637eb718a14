"""The results of the Monte-Carlo validation (:mod:`robustjump.core.validation`)."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from robustjump.core.plan import Plan
from robustjump.core.record import Record
from robustjump.core.stats import SuccessEstimate, curve
from robustjump.core.validation_settings import ValidationSettings

__all__ = ["PlanValidation", "ValidationReport"]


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
    by_controller: dict[str, tuple[SuccessEstimate, ...]] = dataclasses.field(
        default_factory=dict)
    comparison_samples: int = 0
    mpc: dict[str, Any] = dataclasses.field(default_factory=dict)

    def noisy(self, controller: str) -> tuple[SuccessEstimate, ...]:
        """The noisy curve (every J of ``jitter``) of one controller.

        ``"open_loop"`` and ``"tvlqr"`` on all samples, ``"mpc"`` on
        ``comparison_samples``.
        """
        if controller == "open_loop":
            return self.noisy_open
        if controller == "tvlqr":
            return self.noisy_closed
        return self.by_controller[controller]

    def controllers(self) -> tuple[str, ...]:
        """The controllers with a noisy curve."""
        return ("open_loop", "tvlqr", *(c for c in self.by_controller
                                        if c not in ("open_loop", "tvlqr")))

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
            "by_controller": {k: est(v) for k, v in self.by_controller.items()},
            "comparison_samples": self.comparison_samples, "mpc": self.mpc,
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
            by_controller={k: tuple(SuccessEstimate.from_dict(e) for e in v)
                           for k, v in data.get("by_controller", {}).items()},
            comparison_samples=int(data.get("comparison_samples", 0)),
            mpc=dict(data.get("mpc", {})),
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
            "noisy_jitter": {
                "jitter": list(self.jitter), "open_loop": curve(self.noisy_open),
                "closed_loop": curve(self.noisy_closed),
                "samples": {c: (self.samples if c in ("open_loop", "tvlqr")
                                else self.comparison_samples) for c in self.controllers()},
                "by_controller": {c: curve(self.noisy(c)) for c in self.controllers()},
                "same_samples": {"samples": self.comparison_samples,
                                 "by_controller": {c: curve(v)
                                                   for c, v in self.by_controller.items()}},
            },
            "torque_noise": {"jitter": self.noise_jitter, "sigma_tau": list(self.torque_levels),
                             "open_loop": curve(self.torque_open),
                             "closed_loop": curve(self.torque_closed)},
            "measurement_noise": {"jitter": self.noise_jitter,
                                  "scale": list(self.measurement_scales),
                                  "open_loop": self.measurement_open.to_dict(),
                                  "closed_loop": curve(self.measurement_closed)},
            "tracking": self.tracking,
            "controller": self.controller,
            "mpc": self.mpc,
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
    "mpc": "the LQR plus a correction re-synthesised at every step from the measured state "
           "(minimum-norm most-robust problem on the linearisation along the plan, the "
           "remaining window as the target, corrections held over blocks of steps)",
    "recommendation": "the plan and controller with the highest lower confidence bound of "
                      "the noisy success rate at the objective jitter",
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
            "recommendation": self.recommendation(),
        }

    def recommendation(self) -> dict[str, Any] | None:
        """The plan and controller to fly: best lower confidence bound at the objective J.

        Every plan evaluated at ``settings.objective_jitter`` competes with each of its
        controllers (ties go to the higher rate, then the simpler controller).  Returns
        ``None`` when no plan reaches that jitter.  The entry lists every candidate.
        """
        J = self.settings.objective_jitter
        rows = []
        for p in self.plans:
            i = _index(p.jitter, J)
            if i is None:
                continue
            for rank, c in enumerate(p.controllers()):
                e = p.noisy(c)[i]
                rows.append({"plan": p.plan.label, "controller": c, **e.to_dict(),
                             "success_rate": e.rate, "window_duration": p.plan.window_duration,
                             "_key": (e.ci_low, e.rate, -rank)})
        if not rows:
            return None
        best = max(rows, key=lambda r: r["_key"])
        for r in rows:
            del r["_key"]
        return {"jitter": J, "plan": best["plan"], "controller": best["controller"],
                "success_rate": best["success_rate"], "ci_low": best["ci_low"],
                "ci_high": best["ci_high"], "samples": best["samples"], "candidates": rows}


def _index(values: Sequence[float], value: float) -> int | None:
    for i, v in enumerate(values):
        if abs(v - value) <= 1e-12:
            return i
    return None
