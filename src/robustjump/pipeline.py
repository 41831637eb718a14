"""The whole method end to end: every figure of the paper, checked on the nonlinear model.

:func:`run_pipeline` runs, in order: the goal preimage (Fig. 3), the randomized swing
planner (Fig. 4), the certified convex subset, the most-robust window (Fig. 5) and its
nonlinear check (Fig. 6), the full most-robust swing from the start state (Fig. 7), the
most-precise window (Fig. 8), the robustness trade-off (Fig. 9), the non-convex synthesis
with its grid upper bound (Fig. 11), and what the figures and the animation draw.  It
returns a :class:`PipelineResult` of typed step results; its :meth:`~PipelineResult.to_dict`
is the content of ``summary.json``.  Every number in it is measured on the trajectories it
describes, and nothing in it depends on wall-clock time (timings go to ``timings.json``), so
two runs give identical summaries.

An optional part that fails (the exact planar entry sets of Fig. 5) does not stop the run:
it is recorded as a :class:`StepFailure` in the result, in ``summary.json`` under ``checks``
and in the report.  Any other failure raises :class:`PipelineError` naming its step.

:func:`robustjump.report.write_outputs` writes the figures, ``summary.json``,
``timings.json``, ``report.md`` and ``jump.gif`` of a result into a folder.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from robustjump import __version__
from robustjump.climbing import anywhere, nonconvex, planner, preimage
from robustjump.climbing.anywhere import GlobalWindow
from robustjump.climbing.autonominal import resolve_nominal
from robustjump.climbing.preimage import PreimageGrid
from robustjump.climbing.robot import ClimbingRobot
from robustjump.climbing.scenario import Scenario
from robustjump.core import planar, synthesis
from robustjump.core import subset as subsets
from robustjump.core.plan import Plan
from robustjump.core.planar import RobustEntrySets
from robustjump.core.polytope import Polytope
from robustjump.core.record import Record
from robustjump.core.scp import NonConvexResult
from robustjump.core.subset import ConvexSubsetResult
from robustjump.core.synthesis import SynthesisResult
from robustjump.core.systems import AffineSystem, ContinuousAffineSystem
from robustjump.core.viability import ViabilityResult
from robustjump.errors import ConfigError, RobustJumpError
from robustjump.measure import EvaluatedPlan, PlanCurves, PlanMetrics, evaluate_plan, rounded
from robustjump.views import JumpFrames, SwingView, box_grid, centred_box, jump_frames, swing_view

__all__ = [
    "ConvexSubsetStep",
    "FigureViews",
    "GlobalStep",
    "MOST_PRECISE_WINDOW",
    "NonConvexStep",
    "PipelineError",
    "PipelineResult",
    "PreimageStep",
    "RobustWindowStep",
    "STEPS",
    "StepFailure",
    "TradeoffStep",
    "run_pipeline",
    "tradeoff_windows",
]

FloatArray = NDArray[np.float64]

#: The pipeline's steps, in order, as the progress display names them.
STEPS: tuple[str, ...] = (
    "nominal state",
    "goal preimage (Fig. 3)",
    "swing planner (Fig. 4)",
    "convex subset",
    "most robust window (Figs. 5, 6)",
    "full most-robust swing (Fig. 7)",
    "most precise window (Fig. 8)",
    "robustness trade-off (Fig. 9)",
    "non-convex synthesis (Fig. 11)",
    "most robust jump anywhere (Fig. 12)",
    "figures, animation and report",
)

#: Required window of the most-precise solution (the paper's Fig. 8), s.
MOST_PRECISE_WINDOW = 0.1

#: Grid points per axis of the preimage behind Figs. 4, 5 and 8, and behind Fig. 11.
SWING_VIEW_RESOLUTION = 161
ZOOM_RESOLUTION = 241
NON_CONVEX_VIEW_RESOLUTION = 301
GLOBAL_VIEW_RESOLUTION = 241
#: Most window lengths of the trade-off curves (Fig. 9); longer windows are sampled.
TRADEOFF_POINTS = 40


class PipelineError(RobustJumpError, RuntimeError):
    """A step of the pipeline failed; the message names the step and the cause."""

    def __init__(self, step: str, cause: BaseException):
        super().__init__(f"step '{step}' failed: {cause}")
        self.step = step
        self.cause = cause


# --------------------------------------------------------------------------- step results
@dataclass(frozen=True)
class StepFailure(Record):
    """An optional part of a step that failed; the run went on without it.

    Attributes
    ----------
    step : str
        The step (one of :data:`STEPS`).
    part : str
        What failed within it.
    error : str
        The exception's class name.
    message : str
        The exception's message.
    """

    step: str
    part: str
    error: str
    message: str

    @classmethod
    def from_error(cls, step: str, part: str, err: BaseException) -> StepFailure:
        """The failure of ``part`` of ``step`` with exception ``err``."""
        return cls(step=step, part=part, error=type(err).__name__, message=str(err))

    def to_dict(self) -> dict[str, str]:
        """JSON-ready dict of every field."""
        return {"step": self.step, "part": self.part, "error": self.error,
                "message": self.message}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> StepFailure:
        """Inverse of :meth:`to_dict`."""
        return cls(str(data["step"]), str(data["part"]), str(data["error"]),
                   str(data["message"]))

    def __str__(self) -> str:
        return f"{self.part} ({self.step}) failed: {self.error}: {self.message}"


@dataclass(frozen=True, eq=False)
class PreimageStep(Record):
    """The goal preimage over the scenario's window (Fig. 3)."""

    grid: PreimageGrid
    resolution: int

    def summary_entry(self) -> dict[str, Any]:
        """The ``preimage`` entry of ``summary.json``."""
        return {"resolution": [self.resolution, self.resolution],
                "fraction_inside": rounded(float(np.mean(self.grid.inside)), 8)}

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict: the grid and the resolution."""
        return {"grid": self.grid.to_dict(), "resolution": self.resolution}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> PreimageStep:
        """Inverse of :meth:`to_dict`."""
        return cls(PreimageGrid.from_dict(data["grid"]), int(data["resolution"]))


@dataclass(frozen=True, eq=False)
class ConvexSubsetStep(Record):
    """The certified convex subset and the linear models about the nominal state."""

    subset: ConvexSubsetResult
    csys: ContinuousAffineSystem
    dsys: AffineSystem

    @property
    def polytope(self) -> Polytope:
        """The subset's polytope."""
        return self.subset.polytope

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict: the subset and both linear models."""
        return {"subset": self.subset.to_dict(), "csys": self.csys.to_dict(),
                "dsys": self.dsys.to_dict()}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> ConvexSubsetStep:
        """Inverse of :meth:`to_dict`."""
        return cls(ConvexSubsetResult.from_dict(data["subset"]),
                   ContinuousAffineSystem.from_dict(data["csys"]),
                   AffineSystem.from_dict(data["dsys"]))

    def summary_entry(self) -> dict[str, Any]:
        """The ``convex_subset`` entry of ``summary.json``."""
        poly = self.subset.polytope
        return {
            "F": np.asarray(poly.F).tolist(),
            "g": np.asarray(poly.g).tolist(),
            "area": rounded(float(poly.area()), 10),
            "certified_margin": rounded(float(self.subset.certificate.margin), 10),
        }


@dataclass(frozen=True, eq=False)
class RobustWindowStep(Record):
    """The most-robust window in the convex subset and its exact planar entry sets.

    Attributes
    ----------
    most_robust : SynthesisResult
    entry_sets : RobustEntrySets or None
        ``None`` when their computation failed (then ``entry_failure`` says why).
    entry_failure : StepFailure or None
    """

    most_robust: SynthesisResult
    entry_sets: RobustEntrySets | None
    entry_failure: StepFailure | None = None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict of the three parts."""
        return {
            "most_robust": self.most_robust.to_dict(),
            "entry_sets": None if self.entry_sets is None else self.entry_sets.to_dict(),
            "entry_failure": None if self.entry_failure is None else self.entry_failure.to_dict(),
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> RobustWindowStep:
        """Inverse of :meth:`to_dict`."""
        sets, failure = data.get("entry_sets"), data.get("entry_failure")
        return cls(SynthesisResult.from_dict(data["most_robust"]),
                   None if sets is None else RobustEntrySets.from_dict(sets),
                   None if failure is None else StepFailure.from_dict(failure))


@dataclass(frozen=True)
class TradeoffStep(Record):
    """Minimum input norm and minimum gamma against the required window (Fig. 9)."""

    window: tuple[float, ...]
    min_input_norm: tuple[float, ...]
    min_gamma: tuple[float, ...]

    def to_dict(self) -> dict[str, list[float]]:
        """The ``tradeoff`` entry of ``summary.json``."""
        return {"window": list(self.window), "min_input_norm": list(self.min_input_norm),
                "min_gamma": list(self.min_gamma)}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> TradeoffStep:
        """Inverse of :meth:`to_dict`."""
        return cls(tuple(map(float, data["window"])), tuple(map(float, data["min_input_norm"])),
                   tuple(map(float, data["min_gamma"])))


@dataclass(frozen=True, eq=False)
class NonConvexStep(Record):
    """The non-convex most-robust window and the grid bound on any window (Fig. 11)."""

    result: NonConvexResult
    viability: ViabilityResult

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict: the synthesis result and the viability bound."""
        return {"result": self.result.to_dict(), "viability": self.viability.to_dict()}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> NonConvexStep:
        """Inverse of :meth:`to_dict`."""
        return cls(NonConvexResult.from_dict(data["result"]),
                   ViabilityResult.from_dict(data["viability"]))

    def summary_entry(self) -> dict[str, Any]:
        """The ``non_convex`` entry of ``summary.json``."""
        nc, vb = self.result, self.viability
        return {
            "window_steps": int(nc.window_steps),
            "viability_bound_steps": int(vb.bound_steps),
            "viability_bound_s": rounded(vb.bound_s, 10),
            "viability_resolution": list(vb.resolution),
            # both windows counted at the control instants and inside the same box
            "achieved_over_bound": rounded(nc.window_steps / vb.bound_steps, 6)
            if vb.bound_steps > 0 else None,
        }


@dataclass(frozen=True, eq=False)
class GlobalStep(Record):
    """The most robust jump anywhere in the periodic preimage, and the swing that reaches it.

    Attributes
    ----------
    window : GlobalWindow
        The global grid bound, the kernel's trajectory and the SCP window
        (:func:`robustjump.climbing.anywhere.global_window`).
    swing : PlanResult
        The planned swing from the start state to the window's first state.
    """

    window: GlobalWindow
    swing: planner.PlanResult

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict: the global window and the swing."""
        return {"window": self.window.to_dict(), "swing": self.swing.to_dict()}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> GlobalStep:
        """Inverse of :meth:`to_dict`."""
        return cls(GlobalWindow.from_dict(data["window"]),
                   planner.PlanResult.from_dict(data["swing"]))

    def bound_entry(self) -> dict[str, Any]:
        """The ``global_bound`` entry of ``summary.json``."""
        vb = self.window.bound
        where = self.window.where
        return {
            "steps": int(vb.bound_steps),
            "seconds": rounded(vb.bound_s, 10),
            "resolution": list(vb.resolution),
            "where": [rounded(float(where[0]), 6), rounded(float(where[1]), 6)],
            # the iteration stopped at synthesis.max_steps: a lower bound on the grid's
            # answer, not an upper bound on the window
            "capped": bool(vb.capped),
        }

    def summary_entry(self) -> dict[str, Any]:
        """The ``global`` entry of ``summary.json``."""
        res, vb = self.window.window, self.window.bound
        return {
            "window_steps": int(res.window_steps),
            "window_start": [rounded(float(v), 10) for v in res.x0],
            "kernel_verified_steps": int(self.window.path.verified_steps),
            "achieved_over_bound": rounded(res.window_steps / vb.bound_steps, 6)
            if vb.bound_steps > 0 else None,
            "swing_planner_arrival_error": rounded(float(self.swing.arrival_error), 12),
        }


@dataclass(frozen=True, eq=False)
class FigureViews(Record):
    """What the figures and the animation draw beyond the step results.

    Attributes
    ----------
    zoom : PreimageGrid
        The preimage over the neighbourhood box (Figs. 5 and 8).
    swing : SwingView
        The planned swing near the nominal state (Fig. 4).
    scaled_subset : Polytope
        The convex subset scaled by the most-precise gamma about the nominal state (Fig. 8).
    non_convex : PreimageGrid or None
        The preimage over the non-convex synthesis's box (Fig. 11).
    global_zoom : PreimageGrid or None
        The preimage over a box around the global window (Fig. 12).
    jump : JumpFrames
        The animation of the full most-robust plan, detached at the middle of its window.
    """

    zoom: PreimageGrid
    swing: SwingView
    scaled_subset: Polytope
    non_convex: PreimageGrid | None
    jump: JumpFrames
    global_zoom: PreimageGrid | None = None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict of the six views."""
        return {"zoom": self.zoom.to_dict(), "swing": self.swing.to_dict(),
                "scaled_subset": self.scaled_subset.to_dict(),
                "non_convex": None if self.non_convex is None else self.non_convex.to_dict(),
                "jump": self.jump.to_dict(),
                "global_zoom": None if self.global_zoom is None
                else self.global_zoom.to_dict()}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> FigureViews:
        """Inverse of :meth:`to_dict`."""
        nc, gz = data.get("non_convex"), data.get("global_zoom")
        return cls(PreimageGrid.from_dict(data["zoom"]), SwingView.from_dict(data["swing"]),
                   Polytope.from_dict(data["scaled_subset"]),
                   None if nc is None else PreimageGrid.from_dict(nc),
                   JumpFrames.from_dict(data["jump"]),
                   None if gz is None else PreimageGrid.from_dict(gz))


@dataclass(eq=False)
class PipelineResult(Record):
    """Everything the pipeline computed, as typed step results.

    Attributes
    ----------
    scenario : Scenario
    robot : ClimbingRobot
    nominal : ndarray, shape (2,)
        The nominal detach state.
    preimage : PreimageStep
    plan : PlanResult
        The randomized planner's swing.
    subset : ConvexSubsetStep
    robust : RobustWindowStep
    most_precise : SynthesisResult
    tradeoff : TradeoffStep
    non_convex : NonConvexStep or None
        ``None`` when the run skipped it.
    global_jump : GlobalStep or None
        The most robust jump anywhere; ``None`` when the run skipped it.
    plans : dict of str to EvaluatedPlan
        Every plan measured on the linear and nonlinear models, by name.
    checks : dict
        Internal consistency numbers (``summary.json``'s ``checks``).
    failures : tuple of StepFailure
        Optional parts that failed.
    views : FigureViews or None
        What the figures draw (``None`` when not computed).
    timings : dict of str to float
        Wall time of each step, s (``timings.json``).
    """

    scenario: Scenario
    robot: ClimbingRobot
    nominal: FloatArray
    preimage: PreimageStep
    plan: planner.PlanResult
    subset: ConvexSubsetStep
    robust: RobustWindowStep
    most_precise: SynthesisResult
    tradeoff: TradeoffStep
    non_convex: NonConvexStep | None
    plans: dict[str, EvaluatedPlan]
    checks: dict[str, Any]
    failures: tuple[StepFailure, ...] = ()
    global_jump: GlobalStep | None = None
    nominal_automatic: bool = False
    views: FigureViews | None = None
    timings: dict[str, float] = field(default_factory=dict)

    @property
    def metrics(self) -> dict[str, PlanMetrics]:
        """Each plan's :class:`~robustjump.measure.PlanMetrics`, by name."""
        return {k: v.metrics for k, v in self.plans.items()}

    @property
    def plan_objects(self) -> dict[str, Plan]:
        """Each :class:`~robustjump.core.plan.Plan` as measured, by name."""
        return {k: v.plan for k, v in self.plans.items()}

    @property
    def curves(self) -> dict[str, PlanCurves]:
        """Each plan's :class:`~robustjump.measure.PlanCurves`, by name."""
        return {k: v.curves for k, v in self.plans.items()}

    def to_dict(self) -> dict[str, Any]:
        """The content of ``summary.json`` (deterministic)."""
        out: dict[str, Any] = {
            "robustjump_version": __version__,
            "scenario": self.scenario.to_dict(),
            "nominal": {"theta0": float(self.nominal[0]), "thetadot0": float(self.nominal[1]),
                        "auto": bool(self.nominal_automatic)},
            "preimage": self.preimage.summary_entry(),
            "convex_subset": self.subset.summary_entry(),
            "tradeoff": self.tradeoff.to_dict(),
        }
        if self.non_convex is not None:
            out["non_convex"] = self.non_convex.summary_entry()
        if self.global_jump is not None:
            out["global_bound"] = self.global_jump.bound_entry()
            out["global"] = self.global_jump.summary_entry()
        out["trajectories"] = {k: v.summary_entry() for k, v in self.plans.items()}
        out["checks"] = {k: (rounded(v, 12) if isinstance(v, float) else v)
                         for k, v in self.checks.items()}
        return out

    @property
    def summary(self) -> dict[str, Any]:
        """Same as :meth:`to_dict`."""
        return self.to_dict()

    # summary.json: key-sorted strict JSON without a format tag (its layout predates it)
    RECORD_TAGGED = False
    RECORD_SORT_KEYS = True
    RECORD_STRICT_JSON = True

    @classmethod
    def load(cls, path: str | Path) -> PipelineResult:
        """Not available: :meth:`save` writes ``summary.json``, a summary of the run.

        The summary holds the figures, not the grids, models and plans the run computed;
        :func:`run_pipeline` recomputes them (each step result saves and loads on its own).

        Raises
        ------
        ConfigError
            Always; the message names the file.
        """
        raise ConfigError(f"summary file {str(path)!r}: a pipeline result is not loaded "
                          "from its summary; run run_pipeline again")



# --------------------------------------------------------------------------- running
class _Steps:
    def __init__(self, report: Callable[[int, int, str], None] | None):
        self.report = report
        self.timings: dict[str, float] = {}
        self.i = 0

    @contextmanager
    def step(self, name: str) -> Iterator[None]:
        self.i += 1
        if self.report is not None:
            self.report(self.i, len(STEPS), name)
        t0 = time.perf_counter()
        try:
            yield
        except PipelineError:
            raise
        except Exception as err:  # noqa: BLE001 - every failure names its step
            raise PipelineError(name, err) from err
        self.timings[name] = time.perf_counter() - t0


def tradeoff_windows(steps: int, points: int = TRADEOFF_POINTS) -> list[int]:
    """Window lengths of Fig. 9: every one up to ``steps`` when they are few, else ``points``
    lengths spread evenly from 1 to ``steps`` (both included)."""
    if steps <= points:
        return list(range(1, steps + 1))
    return sorted({int(round(v)) for v in np.linspace(1, steps, points)})


def _gamma(result: SynthesisResult) -> float:
    """The gamma of a most-precise solution."""
    if result.gamma is None:  # pragma: no cover - most_precise always sets it
        raise RobustJumpError("the most-precise synthesis returned no gamma")
    return float(result.gamma)


def run_pipeline(
    scenario: Scenario,
    *,
    seed: int | None = None,
    report: Callable[[int, int, str], None] | None = None,
    preimage_resolution: int = 600,
    non_convex: bool = True,
    global_mode: bool = True,
) -> PipelineResult:
    """Run the whole method on ``scenario``.

    Parameters
    ----------
    scenario : Scenario
    seed : int, optional
        Seed of the randomized planner (default: the scenario's ``planner.seed``).
    report : callable, optional
        ``report(i, n, step_name)`` is called when each step starts.
    preimage_resolution : int
        Grid points per axis of Figure 3.
    non_convex : bool
        Run the non-convex synthesis and its grid bound (Fig. 11).
    global_mode : bool
        Search the whole periodic preimage for the most robust jump anywhere and plan the
        swing to it (Fig. 12).  Needed when ``nominal.theta0 = "auto"``.

    Returns
    -------
    PipelineResult

    Raises
    ------
    PipelineError
        When a step fails; the message names the step and the cause.
    """
    steps = _Steps(report)
    robot = ClimbingRobot.from_scenario(scenario)
    dt = scenario.synthesis.dt
    limit = robot.torque_limit
    max_steps = scenario.synthesis.max_steps
    hold = scenario.synthesis.max_window
    checks: dict[str, Any] = {}
    failures: list[StepFailure] = []
    plans: dict[str, EvaluatedPlan] = {}
    automatic = scenario.nominal.automatic
    if automatic and not global_mode:
        raise ConfigError('nominal.theta0 = "auto" takes the nominal state from the global '
                          "window: run with the global mode")
    window: GlobalWindow | None = None

    with steps.step(STEPS[0]):
        if automatic:
            window = anywhere.global_window(scenario)
            scenario = resolve_nominal(scenario, window)
        nominal = np.asarray(preimage.nominal_state(scenario), float)

    with steps.step(STEPS[1]):
        p = scenario.preimage
        grid = preimage.compute_preimage_grid(
            robot, p.theta0_range, p.thetadot0_range,
            resolution=(preimage_resolution, preimage_resolution),
        )
        pre = PreimageStep(grid, preimage_resolution)

    with steps.step(STEPS[2]):
        plan = planner.plan_swing(scenario, seed=seed, target=nominal)
        arb = plan.trajectory
        checks["planner_arrival_error"] = float(plan.arrival_error)

    with steps.step(STEPS[3]):
        sub = subsets.convex_subset(robot, nominal, scenario.region.half_widths,
                                    scenario.region, dt, scenario.synthesis.max_steps)
        poly = sub.polytope
        csys = robot.linearize(nominal)
        dsys = csys.discretize(dt)
        subset = ConvexSubsetStep(sub, csys, dsys)

    box = centred_box(nominal, scenario.region.half_widths)

    def evaluate(name: str, start: Any, u: Any, i0: int, n: int, **kw: Any) -> None:
        plans[name] = evaluate_plan(robot, poly, csys, start, u, dt, i0, n, hold_after=hold,
                                    label=name, **kw)

    with steps.step(STEPS[4]):
        d = arb.detach_index
        evaluate("arbitrary", arb.start, arb.torque, d, 0, box=(box[0], box[1]))
        mr = synthesis.most_robust(dsys, poly, -limit, limit, max_steps)
        evaluate("most_robust", mr.x0, mr.u, 0, mr.steps,
                 extra={"reached_max_steps": bool(mr.reached_max_steps),
                        "objective_input_norm": rounded(mr.objective, 10)})
        checks["most_robust_max_residual"] = float(mr.max_residual)
        entry: RobustEntrySets | None = None
        entry_failure: StepFailure | None = None
        try:
            entry = planar.robust_entry_sets(dsys, poly, -limit, limit, max_steps)
        except RobustJumpError as err:
            entry_failure = StepFailure.from_error(STEPS[4], "planar entry sets", err)
            failures.append(entry_failure)
            checks["planar_entry_sets_failure"] = entry_failure.to_dict()
        if entry is not None:
            checks["planar_most_robust_steps"] = int(entry.most_robust_steps)
        robust = RobustWindowStep(mr, entry, entry_failure)

    with steps.step(STEPS[5]):
        steer = planner.steer_arrival(robot, arb.start, arb.torque[:d, 0], dt, mr.x0)
        if steer.converged:
            full_start, lead_u, d_full = arb.start, steer.torque, d
            extra = {"steer_error": rounded(steer.error, 12),
                     "steered_steps": steer.steps_modified}
        else:
            # the window starts too far from the nominal state for the planned swing to be
            # bent onto it: plan a swing to the window's first state instead
            to_x0 = planner.plan_swing_between(robot, scenario.start.state, mr.x0, dt,
                                               scenario.planner, max_window=hold)
            t = to_x0.trajectory
            full_start, d_full = t.start, t.detach_index
            lead_u = np.asarray(t.torque, float)[:d_full, 0]
            extra = {"steer_error": rounded(float(to_x0.arrival_error), 12),
                     "steered_steps": int(to_x0.steered_steps), "replanned": True}
            checks["most_robust_full_replanned"] = True
        full_u = np.concatenate([lead_u, np.asarray(mr.u, float).reshape(-1)])
        evaluate("most_robust_full", full_start, full_u, d_full, mr.steps, extra=extra)

    with steps.step(STEPS[6]):
        n_prec = min(max(1, int(round(MOST_PRECISE_WINDOW / dt))), mr.steps)
        mp = synthesis.most_precise(dsys, poly, -limit, limit, n_prec, nominal)
        gamma = _gamma(mp)
        evaluate("most_precise", mp.x0, mp.u, 0, mp.steps,
                 extra={"gamma": rounded(gamma, 10), "required_window": n_prec * dt})

    with steps.step(STEPS[7]):
        ks = tradeoff_windows(mr.steps)
        norms = [synthesis.min_norm_trajectory(dsys, poly, -limit, limit, k).objective for k in ks]
        gammas = [_gamma(synthesis.most_precise(dsys, poly, -limit, limit, k, nominal)) for k in ks]
        tradeoff = TradeoffStep(
            window=tuple(rounded(k * dt, 10) for k in ks),
            min_input_norm=tuple(rounded(v, 9) for v in norms),
            min_gamma=tuple(rounded(v, 9) for v in gammas),
        )

    nc_step: NonConvexStep | None = None
    if non_convex:
        with steps.step(STEPS[8]):
            # the grid bound first: the SCP starts from its kernel's trajectory when that
            # verifies longer in the box than the convex plan
            vb = nonconvex.grid_bound(scenario)
            nc = nonconvex.non_convex_window(scenario, mr, kernel=vb)
            nc_step = NonConvexStep(nc, vb)
            evaluate("non_convex", nc.x0, nc.u[:, 0], 0, nc.window_steps,
                     extra={"min_margin": rounded(nc.min_margin, 10)})
    else:
        steps.i += 1

    g_step: GlobalStep | None = None
    if global_mode:
        with steps.step(STEPS[9]):
            if window is None:
                window = anywhere.global_window(scenario)
            g_step = _global_step(scenario, robot, window, evaluate)
    else:
        steps.i += 1

    with steps.step(STEPS[10]):
        full = plans["most_robust_full"]
        views = FigureViews(
            zoom=box_grid(robot, box, ZOOM_RESOLUTION),
            swing=swing_view(robot, arb, center=nominal, half_widths=scenario.region.half_widths,
                             resolution=SWING_VIEW_RESOLUTION),
            scaled_subset=poly.scale(gamma, nominal),
            non_convex=None if nc_step is None
            else box_grid(robot, np.asarray(nc_step.result.box, float),
                          NON_CONVEX_VIEW_RESOLUTION),
            jump=jump_frames(robot, full.curves.nonlinear, dt, full.plan.detach_index),
            global_zoom=None if g_step is None
            else box_grid(robot, _around(g_step.window.window.states), GLOBAL_VIEW_RESOLUTION),
        )

    return PipelineResult(
        scenario=scenario, robot=robot, nominal=nominal, preimage=pre, plan=plan,
        subset=subset, robust=robust, most_precise=mp, tradeoff=tradeoff, non_convex=nc_step,
        plans=plans, checks=checks, failures=tuple(failures), views=views,
        timings=steps.timings, global_jump=g_step, nominal_automatic=automatic,
    )


def _around(states: Any, pad: float = 0.35) -> FloatArray:
    """A box around a window's states, padded by a fraction of its size (at least a little)."""
    s = np.asarray(states, float).reshape(-1, 2)
    lo, hi = s.min(axis=0), s.max(axis=0)
    m = np.maximum(pad * (hi - lo), [0.05, 0.2])
    return np.stack([lo - m, hi + m])


def _global_step(
    scenario: Scenario, robot: ClimbingRobot, window: GlobalWindow,
    evaluate: Callable[..., None],
) -> GlobalStep:
    """Plan the swing to the global window's first state; measure the window and the swing."""
    res = window.window
    n = int(res.window_steps)
    u = np.asarray(res.u, float)[:, 0]
    swing = planner.plan_swing_between(
        robot, scenario.start.state, res.x0, scenario.synthesis.dt, scenario.planner,
        max_window=scenario.synthesis.max_window,
    )
    arb = swing.trajectory
    d = arb.detach_index
    # the fields of the most-robust entry, and what the global window adds
    extra = {"reached_max_steps": bool(n >= scenario.synthesis.max_steps),
             "objective_input_norm": rounded(float(np.linalg.norm(u)), 10),
             "min_margin": rounded(float(res.min_margin), 10),
             "kernel_verified_steps": int(window.path.verified_steps)}
    evaluate("global", res.x0, u, 0, n, extra=extra)
    full_u = np.concatenate([np.asarray(arb.torque, float)[:d, 0], u])
    evaluate("global_full", arb.start, full_u, d, n,
             extra=dict(extra, planner_arrival_error=rounded(float(swing.arrival_error), 12)))
    return GlobalStep(window, swing)
