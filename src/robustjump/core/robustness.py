r"""Choosing headroom and margin by the real objective: the closed-loop catch probability.

A plan synthesised with torque headroom :math:`h` and state margin :math:`\mu`
(:mod:`robustjump.core.tighten`) has a shorter window but leaves feedback room to act and
errors room to happen.  Which :math:`(h, \mu)` is best is decided here by what a user
means by robustness: the probability that the transition succeeds under *all* the errors
of the noise model -- torque noise, initial-state error, measurement noise and the
transition jitter :math:`\Delta \sim U(-J, J)` -- with the plan's feedback in the loop.

:func:`score_plans` estimates that probability for every candidate plan by Monte Carlo
with **common random numbers**: every candidate meets the same draws (the same seed gives
the same initial errors, the same torque noise and measurement noise at every step and
the same jitter for every sample), so the comparison is fair and its differences have
far less variance than independent estimates.  :class:`RobustnessChoice` records the
candidates (the trade-off curve: window length and catch probability against
:math:`(h, \mu)`) and the chosen one: the highest lower confidence bound, ties to the
longer window.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from robustjump.core import checks
from robustjump.core.maneuver import Maneuver
from robustjump.core.montecarlo import (
    SampleBatch,
    estimate_success,
    nominal_states,
    seed_child,
    simulate_batch,
    transition_states,
)
from robustjump.core.mpc import design_mpc
from robustjump.core.plan import Plan
from robustjump.core.record import Record
from robustjump.core.stats import SuccessEstimate
from robustjump.core.tvlqr import design_tvlqr
from robustjump.core.validation_settings import ValidationSettings
from robustjump.errors import ConfigError

__all__ = [
    "RobustnessSettings",
    "Candidate",
    "RobustnessChoice",
    "crn_batch",
    "score_plans",
    "choose",
]

FloatArray = np.ndarray
SCORE_CONTROLLERS = ("open_loop", "tvlqr", "mpc")


@dataclass(frozen=True)
class RobustnessSettings(Record):
    """The ``[robustness]`` section: the grids of the selection and how it scores.

    Attributes
    ----------
    headroom : tuple of float
        Input headrooms :math:`h` tried (units of the input).
    margin : tuple of float
        State margins :math:`\\mu` tried (units of the goal margin).
    samples : int
        Monte-Carlo samples per candidate (common random numbers).
    controller : str
        Feedback of the scored closed loop: ``"tvlqr"``, ``"mpc"`` or ``"open_loop"``.
    """

    headroom: tuple[float, ...] = (0.0, 1.0, 2.0)
    margin: tuple[float, ...] = (0.0, 0.02, 0.04)
    samples: int = 2000
    controller: str = "tvlqr"

    def __post_init__(self) -> None:
        for key in ("headroom", "margin"):
            object.__setattr__(self, key, checks.number_list(
                getattr(self, key), f"robustness.{key}", lower=0.0))
        object.__setattr__(self, "samples",
                           checks.integer(self.samples, "robustness.samples", 1))
        if not isinstance(self.controller, str) or self.controller not in SCORE_CONTROLLERS:
            raise ConfigError(
                f"robustness.controller must be one of {list(SCORE_CONTROLLERS)}, got "
                f"{self.controller!r:.60}")

    def grid(self) -> list[tuple[float, float]]:
        """Every ``(headroom, margin)`` pair, ``(0, 0)`` first (the untightened reference)."""
        pairs = [(float(h), float(m)) for h in self.headroom for m in self.margin]
        return [(0.0, 0.0)] + [p for p in pairs if p != (0.0, 0.0)]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict of the four fields."""
        return {"headroom": list(self.headroom), "margin": list(self.margin),
                "samples": self.samples, "controller": self.controller}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> RobustnessSettings:
        """Inverse of :meth:`to_dict`."""
        return cls(tuple(data["headroom"]), tuple(data["margin"]), data["samples"],
                   data["controller"])


@dataclass(frozen=True)
class Candidate(Record):
    """One point of the trade-off: a tightening, its window and its catch probability.

    Attributes
    ----------
    headroom, margin : float
    window_steps : int
        Window of the plan synthesised with this tightening (0 when none was found).
    window_duration : float
        s.
    estimate : SuccessEstimate or None
        Closed-loop catch probability under the noise model (None: no plan).
    label : str
        The plan's label.
    error : str
        Why no plan was made (empty when one was).
    """

    headroom: float
    margin: float
    window_steps: int
    window_duration: float
    estimate: SuccessEstimate | None
    label: str = ""
    error: str = ""

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (the estimate as its dict)."""
        return {"headroom": self.headroom, "margin": self.margin,
                "window_steps": self.window_steps, "window_duration": self.window_duration,
                "estimate": None if self.estimate is None else self.estimate.to_dict(),
                "label": self.label, "error": self.error}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Candidate:
        """Inverse of :meth:`to_dict`."""
        est = data.get("estimate")
        return cls(float(data["headroom"]), float(data["margin"]), int(data["window_steps"]),
                   float(data["window_duration"]),
                   None if est is None else SuccessEstimate.from_dict(est),
                   str(data.get("label", "")), str(data.get("error", "")))


@dataclass(frozen=True)
class RobustnessChoice(Record):
    """The scored candidates and the chosen one (``robustness.json``).

    Attributes
    ----------
    settings : RobustnessSettings
    jitter : float
        Transition jitter J of the objective, s.
    seed : int
        Root seed of the common random numbers.
    candidates : tuple of Candidate
        In grid order, ``(0, 0)`` first.
    chosen : int
        Index of the chosen candidate.
    """

    settings: RobustnessSettings
    jitter: float
    seed: int
    candidates: tuple[Candidate, ...]
    chosen: int
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def best(self) -> Candidate:
        """The chosen candidate."""
        return self.candidates[self.chosen]

    def cost(self) -> dict[str, Any]:
        """What the chosen margin and headroom cost in window against ``(0, 0)``."""
        ref, best = self.candidates[0], self.best
        return {"reference_window": ref.window_duration, "chosen_window": best.window_duration,
                "window_cost": ref.window_duration - best.window_duration,
                "reference_rate": None if ref.estimate is None else ref.estimate.rate,
                "chosen_rate": None if best.estimate is None else best.estimate.rate}

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict of every field, with the chosen point and its cost."""
        return {"settings": self.settings.to_dict(), "jitter": self.jitter, "seed": self.seed,
                "candidates": [c.to_dict() for c in self.candidates], "chosen": self.chosen,
                "chosen_point": self.best.to_dict(), "cost": self.cost(), "extra": self.extra}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> RobustnessChoice:
        """Inverse of :meth:`to_dict`."""
        return cls(RobustnessSettings.from_dict(data["settings"]), float(data["jitter"]),
                   int(data["seed"]), tuple(Candidate.from_dict(c) for c in data["candidates"]),
                   int(data["chosen"]), dict(data.get("extra", {})))


def crn_batch(system: Maneuver, plan: Plan, validation: ValidationSettings, samples: int,
              controller: str, seed: int) -> tuple[SampleBatch, FloatArray]:
    """One candidate's noisy motions and transition instants, from the common draws.

    The swing noise comes from ``SeedSequence(seed)``'s child 0 and the jitter from its
    child 1, whatever the plan: every candidate meets the same draws.

    Parameters
    ----------
    system : Maneuver
    plan : Plan
    validation : ValidationSettings
        The noise model (``torque_noise``, ``initial_error``, ``measurement_noise``), the
        objective jitter ``objective_jitter``, the LQR and MPC settings, ``substeps``.
    samples : int
    controller : {"open_loop", "tvlqr", "mpc"}
    seed : int

    Returns
    -------
    batch : SampleBatch
    times : ndarray, shape (samples,)
        Transition instants (the window's middle plus the jitter).
    """
    checks.maneuver(system)
    checks.instance(plan, "plan", Plan)
    v = checks.instance(validation, "validation", ValidationSettings)
    n = checks.integer(samples, "samples", 1)
    checks.choice(controller, "controller", SCORE_CONTROLLERS)
    root = np.random.SeedSequence(checks.integer(seed, "seed", 0))
    t_c = plan.detach_time
    J = min(v.objective_jitter, t_c)
    dt = plan.dt
    first = max(0, int(np.floor((t_c - J) / dt + 1e-9)) - 1)
    last = int(np.ceil((t_c + J) / dt - 1e-9)) + 1
    ctrl = None
    if controller != "open_loop":
        X = nominal_states(system, plan, last, v.substeps)
        lqr = design_tvlqr(system, X, plan.torque_sequence(last), dt, v.lqr)
        ctrl = lqr if controller == "tvlqr" else design_mpc(
            system, lqr, plan.window_start_index, plan.window_steps, v.mpc_settings)
    batch = simulate_batch(system, plan, n, last, v.noise, seed_child(root, 0), ctrl, first,
                           v.substeps)
    u = np.random.default_rng(seed_child(root, 1)).uniform(-1.0, 1.0, n)
    return batch, t_c + J * u


def score_plans(system: Maneuver, plans: Sequence[Plan], validation: ValidationSettings,
                samples: int, controller: str = "tvlqr", seed: int | None = None,
                progress: Callable[[int], None] | None = None) -> list[SuccessEstimate]:
    """Catch probability of every plan under the noise model, with common random numbers.

    Parameters
    ----------
    system : Maneuver
        The true system (its own input bounds and goal margin: not a tightened one).
    plans : sequence of Plan
    validation : ValidationSettings
        See :func:`crn_batch`.
    samples : int
    controller : {"open_loop", "tvlqr", "mpc"}
    seed : int, optional
        Default ``validation.seed``.
    progress : callable, optional
        Called with 1 after every plan.

    Returns
    -------
    list of SuccessEstimate
    """
    checks.maneuver(system)
    plans = checks.instances(plans, "plans", Plan)
    checks.instance(validation, "validation", ValidationSettings)
    checks.callback(progress)
    s = validation.seed if seed is None else seed
    out = []
    for p in plans:
        batch, times = crn_batch(system, p, validation, samples, controller, s)
        states = transition_states(system, batch, times, validation.substeps)
        out.append(estimate_success(system, states, validation.confidence,
                                    validation.ci_method))
        if progress is not None:
            progress(1)
    return out


def choose(candidates: Sequence[Candidate]) -> int:
    """Index of the best candidate: highest lower confidence bound, then rate, then window.

    Candidates without an estimate never win; raises ConfigError if none has one.
    """
    candidates = checks.instances(candidates, "candidates", Candidate)
    scored = [(c.estimate.ci_low, c.estimate.rate, c.window_steps, -i)
              for i, c in enumerate(candidates) if c.estimate is not None]
    if not scored:
        raise ConfigError("no candidate of the robustness grid produced a plan")
    return -max(scored)[3]
