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
it is recorded as a :class:`~robustjump.stepresults.StepFailure` in the result, in
``summary.json`` under ``checks`` and in the report.  Any other failure raises
:class:`PipelineError` naming its step.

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
from robustjump.climbing.noiserobust import synthesis_scenario
from robustjump.climbing.robot import ClimbingRobot
from robustjump.climbing.scenario import Scenario
from robustjump.core import checks, planar, synthesis
from robustjump.core import subset as subsets
from robustjump.core.plan import Plan
from robustjump.core.planar import RobustEntrySets
from robustjump.core.record import Record
from robustjump.core.synthesis import SynthesisResult
from robustjump.errors import ConfigError, RobustJumpError
from robustjump.measure import EvaluatedPlan, PlanCurves, PlanMetrics, evaluate_plan, rounded
from robustjump.stepresults import (
    ConvexSubsetStep,
    FigureViews,
    GlobalStep,
    NonConvexStep,
    PreimageStep,
    RobustWindowStep,
    StepFailure,
    TradeoffStep,
)
from robustjump.views import box_grid, centred_box, jump_frames, swing_view

# the step results live in robustjump.stepresults and are imported from there
__all__ = [
    "MOST_PRECISE_WINDOW",
    "PipelineError",
    "PipelineResult",
    "STEPS",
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
#: Time between two frames of the animation, s.
ANIMATION_FRAME_DT = 0.08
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
def _flags(**flags: Any) -> tuple[bool, ...]:
    """The boolean options of :func:`run_pipeline`, checked by name."""
    return tuple(checks.flag(v, k) for k, v in flags.items())


class _Steps:
    def __init__(self, report: Callable[[int, int, str], None] | None):
        self.report = checks.callback(report, "report")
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
    steps = checks.integer(steps, "steps", 0, 10**9)
    points = checks.integer(points, "points", 1, 10**6)
    if steps <= points:
        return list(range(1, steps + 1))
    return sorted({int(round(v)) for v in np.linspace(1, steps, points)})


def _gamma(result: SynthesisResult) -> float:
    """The gamma of a most-precise solution."""
    if result.gamma is None:  # pragma: no cover - most_precise always sets it
        # a broken invariant of core.synthesis.most_precise, not bad input: a bug (exit 1)
        raise RuntimeError("internal: the most-precise synthesis returned no gamma")
    return float(result.gamma)


def _check_nominal(scenario: Scenario, nominal: FloatArray) -> None:
    """The settings that must hold the nominal state: the planner's rate bound, and a
    user's region (``region.F``, ``region.g``)."""
    limit = scenario.planner.thetadot_limit
    if not abs(nominal[1]) < limit:
        raise ConfigError(
            f"planner.thetadot_limit = {limit:g} rad/s must exceed the nominal state's rate "
            f"|{nominal[1]:.6g}| rad/s (the swing and the global grid keep within it)")
    F, g = scenario.region.F, scenario.region.g
    if not F:
        return
    slack = np.asarray(g, float) - np.asarray(F, float) @ nominal
    if np.all(slack > 0.0):
        return
    i = int(np.argmin(slack))
    raise ConfigError(
        f"region.F x <= region.g does not hold the nominal state ({nominal[0]:.6g}, "
        f"{nominal[1]:.6g}) inside it: row {i} gives F x - g = {-slack[i]:.3e} >= 0"
    )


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
    non_convex, global_mode = _flags(non_convex=non_convex, global_mode=global_mode)
    steps = _Steps(report)
    robot = ClimbingRobot.from_scenario(scenario)  # the true robot: every plan is measured on it
    # every synthesis works on the scenario tightened by synthesis.headroom / margin
    syn = synthesis_scenario(scenario)
    srobot = robot if syn is scenario else ClimbingRobot.from_scenario(syn)
    dt = scenario.synthesis.dt
    limit = srobot.torque_limit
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
            window = anywhere.global_window(syn)
            scenario = resolve_nominal(scenario, window)
            syn = synthesis_scenario(scenario)
        nominal = np.asarray(preimage.nominal_state(scenario), float)
    _check_nominal(scenario, nominal)  # before the preimage and the swing are computed

    with steps.step(STEPS[1]):
        p = scenario.preimage
        grid = preimage.compute_preimage_grid(
            robot, p.theta0_range, p.thetadot0_range,
            resolution=(preimage_resolution, preimage_resolution),
        )
        pre = PreimageStep(grid, preimage_resolution)

    with steps.step(STEPS[2]):
        plan = planner.plan_swing(syn, seed=seed, target=nominal)
        arb = plan.trajectory
        checks["planner_arrival_error"] = float(plan.arrival_error)

    with steps.step(STEPS[3]):
        sub = subsets.convex_subset(srobot, nominal, scenario.region.half_widths,
                                    scenario.region, dt, scenario.synthesis.max_steps)
        poly = sub.polytope
        csys = srobot.linearize(nominal)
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
        steer = planner.steer_arrival(srobot, arb.start, arb.torque[:d, 0], dt, mr.x0)
        if steer.converged:
            full_start, lead_u, d_full = arb.start, steer.torque, d
            extra = {"steer_error": rounded(steer.error, 12),
                     "steered_steps": steer.steps_modified}
        else:
            # the window starts too far from the nominal state for the planned swing to be
            # bent onto it: plan a swing to the window's first state instead
            to_x0 = planner.plan_swing_between(srobot, scenario.start.state, mr.x0, dt,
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
            vb = nonconvex.grid_bound(syn)
            nc = nonconvex.non_convex_window(syn, mr, kernel=vb)
            nc_step = NonConvexStep(nc, vb)
            evaluate("non_convex", nc.x0, nc.u[:, 0], 0, nc.window_steps,
                     extra={"min_margin": rounded(nc.min_margin, 10)})
    else:
        steps.i += 1

    g_step: GlobalStep | None = None
    if global_mode:
        with steps.step(STEPS[9]):
            if window is None:
                window = anywhere.global_window(syn)
            g_step = _global_step(syn, srobot, window, evaluate)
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
            jump=jump_frames(robot, full.curves.nonlinear, dt, full.plan.detach_index,
                             frame_dt=ANIMATION_FRAME_DT),
            global_zoom=None if g_step is None
            else box_grid(robot, _around(g_step.window.window.states), GLOBAL_VIEW_RESOLUTION),
            centre_curve=tuple(preimage.centre_curve(robot, p.theta0_range, p.thetadot0_range)),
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
