"""The whole method end to end: every figure of the paper, checked on the nonlinear model.

:func:`run_pipeline` runs, in order: the goal preimage (Fig. 3), the randomized swing
planner (Fig. 4), the certified convex subset, the most-robust window (Fig. 5) and its
nonlinear check (Fig. 6), the full most-robust swing from the start state (Fig. 7), the
most-precise window (Fig. 8), the robustness trade-off (Fig. 9), the non-convex synthesis
with its grid upper bound (Fig. 11) and an animation of the jump.  It returns a
:class:`PipelineResult` whose ``summary`` is the content of ``summary.json``; every number
in it is measured on the trajectories it describes, and nothing in it depends on wall-clock
time (timings go to ``timings.json``), so two runs give identical summaries.

:func:`write_outputs` writes the figures, ``summary.json``, ``timings.json``, ``report.md``
and ``jump.gif`` into a folder.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robustjump import __version__
from robustjump.climbing.robot import ClimbingRobot
from robustjump.climbing.scenario import Scenario
from robustjump.errors import RobustJumpError

__all__ = [
    "PipelineError",
    "PipelineResult",
    "PlanRecord",
    "evaluate_plan",
    "linear_time_in_set",
    "run_pipeline",
    "write_outputs",
    "STEPS",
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
    "figures, animation and report",
)

#: Required window of the most-precise solution (the paper's Fig. 8), s.
MOST_PRECISE_WINDOW = 0.1


class PipelineError(RobustJumpError, RuntimeError):
    """A step of the pipeline failed; the message names the step and the cause."""

    def __init__(self, step: str, cause: BaseException):
        super().__init__(f"step '{step}' failed: {cause}")
        self.step = step
        self.cause = cause


# --------------------------------------------------------------------------- time in sets
def linear_time_in_set(
    csys,
    x_start: ArrayLike,
    torque: ArrayLike,
    dt: float,
    index: int,
    member: Callable[[FloatArray], NDArray[np.bool_]],
    resolution: float = 1e-4,
) -> tuple[float, FloatArray, FloatArray]:
    """Time the continuous-time *linear* model stays in a set around control instant ``index``.

    The affine model ``xdot = A x + B u + c`` is propagated exactly (matrix exponential)
    on a grid of spacing ``dt / ceil(dt / resolution)`` under the piecewise-constant
    ``torque``; the longest run of grid points in the set that contains instant ``index``
    gives the duration.

    Returns
    -------
    duration : float
        Seconds (0 when the state at ``index`` is outside the set).
    t : ndarray
        The fine time grid, s.
    states : ndarray, shape (len(t), 2)
        The linear model's states on that grid.
    """
    from scipy.linalg import expm

    u = np.asarray(torque, float)
    n_sub = max(1, math.ceil(dt / resolution - 1e-9))
    h = dt / n_sub
    A, B, c = np.asarray(csys.A), np.asarray(csys.B), np.asarray(csys.c)
    nx, nu = B.shape
    M = np.zeros((nx + nu + 1, nx + nu + 1))
    M[:nx, :nx] = A
    M[:nx, nx : nx + nu] = B
    M[:nx, -1] = c
    E = expm(M * h)
    Ad, Bd, cd = E[:nx, :nx], E[:nx, nx : nx + nu], E[:nx, -1]
    x = np.asarray(x_start, float).copy()
    out = np.empty((u.size * n_sub + 1, nx))
    out[0] = x
    k = 0
    for j in range(u.size):
        uj = np.atleast_1d(u[j])
        for _ in range(n_sub):
            x = Ad @ x + Bd @ uj + cd
            k += 1
            out[k] = x
    t = np.arange(out.shape[0]) * h
    inside = np.asarray(member(out), bool)
    i0 = index * n_sub
    if i0 >= inside.size or not inside[i0]:
        return 0.0, t, out
    lo = i0
    while lo > 0 and inside[lo - 1]:
        lo -= 1
    hi = i0
    while hi + 1 < inside.size and inside[hi + 1]:
        hi += 1
    return float((hi - lo) * h), t, out


@dataclass(frozen=True)
class PlanRecord:
    """One plan as ``summary.json`` stores it, with its measured times.

    Attributes
    ----------
    dt : float
        Control step, s.
    start : ndarray, shape (2,)
        First state of the plan (absolute).
    torque : ndarray, shape (N,)
        Piecewise-constant torque from ``start``, N m, including the held extension past
        the window (or past the detach instant for the arbitrary plan).
    window_start_index, window_steps : int
        The robust window is ``states[window_start_index : window_start_index +
        window_steps + 1]``; the arbitrary plan has its detach index and 0.
    time_in_subset_linear, time_in_subset_nonlinear, time_in_preimage_nonlinear : float
        Longest contiguous time, around the middle of the window, that the linear model,
        resp. the nonlinear model, stays in the convex subset, and that the nonlinear model
        stays in the true goal preimage, s (resolved to 1e-4 s).
    max_linear_deviation : float
        Largest ``|x_nonlinear - x_linear|`` (infinity norm) over the window.
    """

    dt: float
    start: FloatArray
    torque: FloatArray
    window_start_index: int
    window_steps: int
    time_in_subset_linear: float
    time_in_subset_nonlinear: float
    time_in_preimage_nonlinear: float
    max_linear_deviation: float
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def window_middle_index(self) -> int:
        """Control instant at the middle of the window (rounded down)."""
        return self.window_start_index + self.window_steps // 2

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict with the keys of ``summary.json``."""
        out = {
            "dt": self.dt,
            "start": [float(v) for v in self.start],
            "torque": [float(v) for v in self.torque],
            "window_start_index": int(self.window_start_index),
            "window_steps": int(self.window_steps),
            "time_in_subset_linear": self.time_in_subset_linear,
            "time_in_subset_nonlinear": self.time_in_subset_nonlinear,
            "time_in_preimage_nonlinear": self.time_in_preimage_nonlinear,
            "max_linear_deviation": self.max_linear_deviation,
        }
        out.update(self.extra)
        return out


def _round(x: float, nd: int = 10) -> float:
    return float(round(float(x), nd))


def evaluate_plan(
    robot: ClimbingRobot,
    subset,
    csys,
    start: ArrayLike,
    torque: ArrayLike,
    dt: float,
    window_start_index: int,
    window_steps: int,
    *,
    hold_after: float,
    box: tuple[ArrayLike, ArrayLike] | None = None,
    resolution: float = 1e-4,
    extra: dict[str, Any] | None = None,
) -> tuple[PlanRecord, dict[str, FloatArray]]:
    """Measure a plan on the linear and nonlinear models.

    The torque is extended by holding its last value for ``hold_after`` seconds past the
    end of the window (the detach command may come late).  The linear model is a local
    model of the neighbourhood of the nominal state, not of the whole swing: it starts from
    the nonlinear state at the first control instant of the last stretch, up to
    ``window_start_index``, that lies in ``box`` (``(lower, upper)`` corners; without a box,
    at ``window_start_index``) and runs under the same torques.

    Returns
    -------
    record : PlanRecord
    curves : dict
        ``nonlinear`` states at the control instants, ``t_linear`` and ``linear`` (fine
        grid from the window start), for the figures.
    """
    from robustjump.climbing.preimage import in_preimage
    from robustjump.core.simulate import simulate_swing, time_in_set

    u = np.asarray(torque, float)
    if u.ndim == 2 and u.shape[1] == 1:
        u = u[:, 0]
    end = window_start_index + window_steps
    n_hold = int(math.ceil(hold_after / dt - 1e-9))
    need = end + n_hold
    if u.size < need:
        u = np.concatenate([u, np.full(need - u.size, u[-1])])
    start = np.asarray(start, float)
    sim = simulate_swing(robot, start, u, dt)
    states = sim.states
    mid = window_start_index + window_steps // 2

    def member_pre(th, om):
        return in_preimage(robot, th, om)

    def member_sub(th, om):
        return subset.contains(np.stack([th, om], axis=-1))

    t_pre = time_in_set(robot, start, u, dt, mid, member_pre, resolution=resolution,
                        states=states)
    t_sub = time_in_set(robot, start, u, dt, mid, member_sub, resolution=resolution,
                        states=states)
    j = window_start_index
    if box is not None:
        lo, hi = np.asarray(box[0], float), np.asarray(box[1], float)
        while j > 0 and np.all((states[j - 1] >= lo) & (states[j - 1] <= hi)):
            j -= 1
    t_lin, t_grid, lin = linear_time_in_set(
        csys, states[j], u[j:], dt, mid - j, subset.contains, resolution
    )
    n_sub = max(1, math.ceil(dt / resolution - 1e-9))
    lin_ctrl = lin[:: n_sub][window_start_index - j : window_start_index - j + window_steps + 1]
    dev = float(np.max(np.abs(lin_ctrl - states[window_start_index : end + 1])))
    rec = PlanRecord(
        dt=float(dt),
        start=start,
        torque=u,
        window_start_index=int(window_start_index),
        window_steps=int(window_steps),
        time_in_subset_linear=_round(t_lin, 6),
        time_in_subset_nonlinear=_round(t_sub.duration, 6),
        time_in_preimage_nonlinear=_round(t_pre.duration, 6),
        max_linear_deviation=_round(dev, 10),
        extra=dict(extra or {}),
    )
    curves = {
        "nonlinear": states,
        "t_linear": t_grid + j * dt,
        "linear": lin,
    }
    return rec, curves


# --------------------------------------------------------------------------- pipeline
@dataclass
class PipelineResult:
    """Everything the pipeline computed.

    Attributes
    ----------
    summary : dict
        Content of ``summary.json`` (deterministic).
    timings : dict
        Wall time of each step, s (``timings.json``).
    artifacts : dict
        Objects the figures are drawn from.
    """

    summary: dict[str, Any]
    timings: dict[str, float]
    artifacts: dict[str, Any]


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


def run_pipeline(
    scenario: Scenario,
    *,
    seed: int | None = None,
    report: Callable[[int, int, str], None] | None = None,
    preimage_resolution: int = 600,
    non_convex: bool = True,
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
    """
    from robustjump.climbing import preimage
    from robustjump.climbing.planner import plan_swing, steer_arrival
    from robustjump.core import planar, region, synthesis

    steps = _Steps(report)
    robot = scenario.robot_model
    dt = scenario.synthesis.dt
    tau = robot.torque_limit
    max_steps = scenario.synthesis.max_steps
    hold = scenario.synthesis.max_window
    art: dict[str, Any] = {"robot": robot, "scenario": scenario}
    summary: dict[str, Any] = {"robustjump_version": __version__, "scenario": scenario.to_dict()}
    checks: dict[str, Any] = {}

    with steps.step(STEPS[0]):
        nominal = np.asarray(scenario.nominal_state(), float)
        summary["nominal"] = {"theta0": float(nominal[0]), "thetadot0": float(nominal[1])}
        art["nominal"] = nominal

    with steps.step(STEPS[1]):
        p = scenario.preimage
        grid = preimage.compute_preimage_grid(
            robot, p.theta0_range, p.thetadot0_range,
            resolution=(preimage_resolution, preimage_resolution),
        )
        art["grid"] = grid
        summary["preimage"] = {
            "resolution": [preimage_resolution, preimage_resolution],
            "fraction_inside": _round(float(np.mean(grid.inside)), 8),
        }

    with steps.step(STEPS[2]):
        plan = plan_swing(scenario, seed=seed, target=nominal)
        arb = plan.trajectory
        art["plan"] = plan
        checks["planner_arrival_error"] = float(plan.arrival_error)

    with steps.step(STEPS[3]):
        sub = region.convex_subset(scenario, nominal=nominal)
        poly = sub.polytope
        art["subset"] = sub
        summary["convex_subset"] = {
            "F": np.asarray(poly.F).tolist(),
            "g": np.asarray(poly.g).tolist(),
            "area": _round(float(poly.area()), 10),
            "certified_margin": _round(float(sub.certificate.margin), 10),
        }
        csys = robot.linearize(nominal)
        dsys = csys.discretize(dt)
        art["csys"], art["dsys"] = csys, dsys

    hw = np.asarray(scenario.region.half_widths, float)
    box = (nominal - hw, nominal + hw)
    records: dict[str, PlanRecord] = {}
    curves: dict[str, dict[str, FloatArray]] = {}

    with steps.step(STEPS[4]):
        d = arb.detach_index
        records["arbitrary"], curves["arbitrary"] = evaluate_plan(
            robot, poly, csys, arb.start, arb.torque, dt, d, 0, hold_after=hold, box=box,
        )
        mr = synthesis.most_robust(dsys, poly, -tau, tau, max_steps)
        art["most_robust"] = mr
        records["most_robust"], curves["most_robust"] = evaluate_plan(
            robot, poly, csys, mr.x0, mr.u, dt, 0, mr.steps, hold_after=hold,
            extra={"reached_max_steps": bool(mr.reached_max_steps),
                   "objective_input_norm": _round(mr.objective, 10)},
        )
        checks["most_robust_max_residual"] = float(mr.max_residual)
        try:
            entry = planar.robust_entry_sets(dsys, poly, -tau, tau, max_steps)
        except RobustJumpError:
            entry = None
        art["entry_sets"] = entry
        if entry is not None:
            checks["planar_most_robust_steps"] = int(entry.most_robust_steps)

    with steps.step(STEPS[5]):
        d = arb.detach_index
        steer = steer_arrival(robot, arb.start, arb.torque[:d], dt, mr.x0)
        if not steer.converged:
            raise RobustJumpError(
                f"could not steer the planned swing to the window start x0 = {mr.x0.tolist()} "
                f"(closest {steer.error:.2e})"
            )
        full_u = np.concatenate([steer.torque, np.asarray(mr.u, float).reshape(-1)])
        records["most_robust_full"], curves["most_robust_full"] = evaluate_plan(
            robot, poly, csys, arb.start, full_u, dt, d, mr.steps, hold_after=hold,
            extra={"steer_error": _round(steer.error, 12), "steered_steps": steer.steps_modified},
        )

    with steps.step(STEPS[6]):
        n_prec = max(1, int(round(MOST_PRECISE_WINDOW / dt)))
        n_prec = min(n_prec, mr.steps)
        mp = synthesis.most_precise(dsys, poly, -tau, tau, n_prec, nominal)
        art["most_precise"] = mp
        records["most_precise"], curves["most_precise"] = evaluate_plan(
            robot, poly, csys, mp.x0, mp.u, dt, 0, mp.steps, hold_after=hold,
            extra={"gamma": _round(mp.gamma, 10), "required_window": n_prec * dt},
        )

    with steps.step(STEPS[7]):
        ks = np.arange(1, mr.steps + 1)
        norms, gammas = [], []
        for k in ks:
            norms.append(synthesis.min_norm_trajectory(dsys, poly, -tau, tau, int(k)).objective)
            gammas.append(synthesis.most_precise(dsys, poly, -tau, tau, int(k), nominal).gamma)
        summary["tradeoff"] = {
            "window": [_round(k * dt, 10) for k in ks],
            "min_input_norm": [_round(v, 9) for v in norms],
            "min_gamma": [_round(v, 9) for v in gammas],
        }

    if non_convex:
        with steps.step(STEPS[8]):
            from robustjump.core import scp as nonconvex
            from robustjump.core import viability

            nc = nonconvex.non_convex_most_robust(scenario, mr)
            vb = viability.viability_bound(scenario)
            art["non_convex"], art["viability"] = nc, vb
            records["non_convex"], curves["non_convex"] = evaluate_plan(
                robot, poly, csys, nc.x0, nc.u, dt, 0, nc.window_steps, hold_after=hold,
                extra={"min_margin": _round(nc.min_margin, 10)},
            )
            summary["non_convex"] = {
                "window_steps": int(nc.window_steps),
                "viability_bound_steps": int(vb.bound_steps),
                "viability_bound_s": _round(vb.bound_s, 10),
                "viability_resolution": list(vb.resolution),
                # both windows counted at the control instants and inside the same box
                "achieved_over_bound": _round(nc.window_steps / vb.bound_steps, 6)
                if vb.bound_steps > 0 else None,
            }
    else:
        steps.i += 1

    summary["trajectories"] = {k: v.to_dict() for k, v in records.items()}
    summary["checks"] = {k: (_round(v, 12) if isinstance(v, float) else v)
                         for k, v in checks.items()}
    art["records"], art["curves"] = records, curves
    return PipelineResult(summary=summary, timings=steps.timings, artifacts=art)


# --------------------------------------------------------------------------- outputs
def _fmt(x: float | None, nd: int = 3) -> str:
    return "n/a" if x is None else f"{x:.{nd}f}"


def render_report(result: PipelineResult) -> str:
    """``report.md``: the paper's numbers beside ours, the figures, and why they differ."""
    s = result.summary
    tr = s["trajectories"]
    arb, mr = tr["arbitrary"], tr["most_robust"]
    mrf, mp = tr["most_robust_full"], tr["most_precise"]
    t_arb = arb["time_in_preimage_nonlinear"]
    t_mr = mrf["time_in_preimage_nonlinear"]
    ratio = t_mr / t_arb if t_arb > 0 else float("inf")
    sc = s["scenario"]
    nom = s["nominal"]
    lines = [
        "# robustjump reproduction report",
        "",
        f"robustjump {s['robustjump_version']}. Scenario: L = {sc['robot']['length']} m, "
        f"m = {sc['robot']['mass']} kg, g = {sc['robot']['gravity']} m/s², "
        f"|τ| ≤ {sc['robot']['torque_limit']} N·m, peg B at {sc['jump']['peg_offset']} m, "
        f"ε = {sc['jump']['catch_radius']} m, catching end {sc['jump']['catch_end']}, "
        f"dt = {sc['synthesis']['dt']} s. Nominal detach state "
        f"(θ0, θ̇0) = ({nom['theta0']:.4f}, {nom['thetadot0']:.4f}).",
        "",
        "## Paper vs robustjump",
        "",
        "| quantity | paper | robustjump |",
        "|---|---|---|",
        f"| arbitrary (planner) trajectory: time in the goal preimage | 0.1 s | "
        f"{_fmt(t_arb)} s |",
        f"| most-robust window in the convex subset (linear synthesis, at the control "
        f"instants) | 0.26 s | {mr['window_steps'] * mr['dt']:.2f} s ({mr['window_steps']} "
        "steps) |",
        f"| most-robust trajectory: time in the convex subset (continuous linear model) | — | "
        f"{_fmt(mr['time_in_subset_linear'])} s |",
        f"| most-robust trajectory: time in the convex subset (nonlinear model) | — | "
        f"{_fmt(mrf['time_in_subset_nonlinear'])} s |",
        f"| most-robust trajectory: time in the goal preimage (nonlinear model) | — | "
        f"{_fmt(t_mr)} s |",
        f"| robustness gain (most robust / arbitrary, goal preimage) | > 2 (0.26 / 0.1) | "
        f"{_fmt(ratio, 2)} |",
        f"| most precise, T = {_fmt(mp.get('required_window', 0.1), 2)} s: minimum γ | "
        f"not given | {_fmt(mp.get('gamma'), 4)} |",
        f"| largest linear-vs-nonlinear deviation over the most-robust window | "
        f"\"very close\" | {mr['max_linear_deviation']:.2e} |",
    ]
    nc = s.get("non_convex")
    if nc is not None and "non_convex" in tr:
        t_nc = tr["non_convex"]["time_in_preimage_nonlinear"]
        lines += [
            f"| non-convex synthesis: time in the goal preimage (nonlinear) | future work | "
            f"{_fmt(t_nc)} s ({_fmt(t_nc / t_mr if t_mr > 0 else None, 2)}× the convex "
            "most-robust) |",
            f"| grid upper bound on any torque-bounded controller's window in the box | — | "
            f"{nc['viability_bound_steps']} steps = {_fmt(nc['viability_bound_s'])} s (grid "
            f"{nc['viability_resolution']}); non-convex window {nc['window_steps']} steps, "
            f"achieved / bound = {_fmt(nc['achieved_over_bound'], 3)} |",
        ]
    lines += ["", "## Nonlinear validation", ""]
    lin, non = mrf["time_in_subset_linear"], mrf["time_in_subset_nonlinear"]
    if non + 1e-9 < lin:
        lines.append(
            f"**The nonlinear window falls short of the linear one**: under the same torque "
            f"the nonlinear model stays {non:.4f} s in the convex subset against {lin:.4f} s "
            "for the linear model."
        )
    else:
        lines.append(
            f"Under the same torque the nonlinear model stays {non:.4f} s in the convex subset "
            f"(linear model: {lin:.4f} s); the largest deviation between the two over the "
            f"window is {mr['max_linear_deviation']:.2e} (rad, rad/s)."
        )
    lines += [
        "",
        "## Figures",
        "",
        "| | |",
        "|---|---|",
        "| ![Fig. 3](fig3_preimage.png) | ![Fig. 4](fig4_arbitrary.png) |",
        "| ![Fig. 5](fig5_most_robust.png) | ![Fig. 6](fig6_linear_vs_nonlinear.png) |",
        "| ![Fig. 7](fig7_full_trajectories.png) | ![Fig. 8](fig8_most_precise.png) |",
        "| ![Fig. 9](fig9_tradeoff.png) | ![Fig. 11](fig11_non_convex.png) |",
        "",
        "![jump](jump.gif)",
        "",
        "## Where and why the numbers differ",
        "",
        "* The paper leaves gravity, the torque limit, ε and the time step open; this run uses "
        "the values above. With L = 1 m and peg B at (2, −2) m the nominal detach state "
        "(1.3, −3.2) lands the free end on peg B only at a low gravity, hence the lunar default.",
        "* The paper's eq. 2 has a sign error (the term −θ̇0 t cos θ0 must be +θ̇0 t cos θ0); "
        "with the corrected flight model (1.3, −3.2) lies just outside the ε = 0.1 m preimage, "
        f"so the nominal rate is taken on the ε = 0 centre curve: θ̇0 = {nom['thetadot0']:.4f}.",
        "* The arbitrary trajectory comes from a randomized planner: its time in the preimage "
        "depends on the seed and on where the planner happens to cross the thin band.",
        "* The paper does not say how its convex subset was built; the window it allows depends "
        "on its shape. robustjump builds it with IRIS, certifies it against the exact catch "
        "distance and picks the candidate with the longest most-robust window.",
        "* Times in the preimage are measured on the continuous nonlinear trajectory (resolved "
        "to 1e-4 s), the linear times on the continuous linear model; the window of the "
        "synthesis itself is a whole number of steps of dt and constrains the states at the "
        "control instants only, so the continuous trajectory can cut a corner of the subset "
        "between two instants: that is why the continuous times in the subset are shorter than "
        "the synthesised window. The time in the true preimage is longer, because the subset "
        "is only part of the preimage.",
        "",
    ]
    return "\n".join(lines)


def _zoom(ax, poly, pad: float = 0.25) -> None:
    """Limit ``ax`` to the bounding box of a 2-D polytope, padded by a fraction of its size."""
    V = np.asarray(poly.vertices())
    lo, hi = V.min(axis=0), V.max(axis=0)
    m = pad * (hi - lo)
    ax.set_xlim(lo[0] - m[0], hi[0] + m[0])
    ax.set_ylim(lo[1] - 2 * m[1], hi[1] + m[1])


def write_outputs(result: PipelineResult, out_dir: str | Path) -> list[Path]:
    """Write every figure, ``summary.json``, ``timings.json``, ``report.md`` and ``jump.gif``.

    ``out_dir`` must exist (use :func:`robustjump.core.io.staged_output` around this call so a
    failure leaves the final folder untouched). Returns the paths written.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from robustjump.core.io import write_json
    from robustjump.plots import preimage as ppre
    from robustjump.plots import region as preg
    from robustjump.plots import swing as pswing
    from robustjump.plots import synthesis as psyn
    from robustjump.plots.animation import write_jump_gif

    out = Path(out_dir)
    art = result.artifacts
    robot: ClimbingRobot = art["robot"]
    scenario: Scenario = art["scenario"]
    nominal = art["nominal"]
    sub = art["subset"]
    poly = sub.polytope
    records, curves = art["records"], art["curves"]
    dt = scenario.synthesis.dt
    written: list[Path] = []

    def save(fig, name: str) -> None:
        fig.tight_layout()
        path = out / name
        fig.savefig(path, dpi=110, metadata={"Software": None})
        plt.close(fig)
        written.append(path)

    # Fig. 3
    fig, ax = plt.subplots(figsize=(7, 5))
    ppre.plot_preimage(art["grid"], ax=ax, nominal=nominal)
    ax.set_title("Fig. 3: goal preimage")
    save(fig, "fig3_preimage.png")

    # Fig. 4
    fig, ax = plt.subplots(figsize=(7, 5))
    pswing.plot_arbitrary(
        robot, art["plan"].trajectory, ax=ax, nominal=nominal,
        time_in_preimage=records["arbitrary"].time_in_preimage_nonlinear,
        half_widths=scenario.region.half_widths,
    )
    ax.set_title("Fig. 4: arbitrary trajectory through the nominal detach state")
    save(fig, "fig4_arbitrary.png")

    # Fig. 5
    mr = art["most_robust"]
    fig, ax = plt.subplots(figsize=(7, 5))
    preg.draw_preimage(robot, nominal, scenario.region.half_widths, ax=ax, resolution=241)
    entry = art.get("entry_sets")
    pairs = []
    if entry is not None:
        ks = sorted({max(1, mr.steps * q // 4) for q in (1, 2, 3)} | {mr.steps})
        pairs = [(k, entry.sets[k]) for k in ks if k < len(entry.sets)]
    psyn.plot_most_robust(poly, mr.states, entry_sets=pairs, nominal=nominal, dt=dt, ax=ax)
    _zoom(ax, poly)
    ax.set_title(f"Fig. 5: most-robust window, {mr.steps * dt:.2f} s in the convex subset")
    save(fig, "fig5_most_robust.png")

    # Fig. 6
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
    c = curves["most_robust"]
    t_ctrl = np.arange(mr.steps + 1) * dt
    non = c["nonlinear"][: mr.steps + 1]
    psyn.plot_linear_vs_nonlinear(t_ctrl, mr.states, t_ctrl, non, subset=poly, axes=axes)
    axes[0].set_title("Fig. 6: most-robust window, linear vs nonlinear model")
    save(fig, "fig6_linear_vs_nonlinear.png")

    # Fig. 7
    fig, ax = plt.subplots(figsize=(7, 5))
    arb_states = curves["arbitrary"]["nonlinear"][: records["arbitrary"].window_start_index + 1]
    full = curves["most_robust_full"]["nonlinear"]
    rf = records["most_robust_full"]
    ws, we = rf.window_start_index, rf.window_start_index + rf.window_steps
    psyn.plot_full_trajectories(
        arb_states, full[: we + 1], nominal=nominal, x0=mr.x0, window=full[ws : we + 1], ax=ax
    )
    ax.set_title("Fig. 7: full arbitrary and most-robust swings")
    save(fig, "fig7_full_trajectories.png")

    # Fig. 8
    mp = art["most_precise"]
    fig, ax = plt.subplots(figsize=(7, 5))
    preg.draw_preimage(robot, nominal, scenario.region.half_widths, ax=ax, resolution=241)
    scaled = poly.scale(mp.gamma, nominal)
    psyn.plot_most_precise(poly, scaled, mp.states, nominal=nominal, gamma=mp.gamma, dt=dt,
                           ax=ax)
    _zoom(ax, poly)
    ax.set_title(f"Fig. 8: most-precise window, T = {mp.steps * dt:.2f} s")
    save(fig, "fig8_most_precise.png")

    # Fig. 9
    t = result.summary["tradeoff"]
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    psyn.plot_tradeoff(t["window"], t["min_input_norm"], t["min_gamma"], axes=axes)
    fig.suptitle("Fig. 9: trade-off between required robustness and the achievable objectives")
    save(fig, "fig9_tradeoff.png")

    # Fig. 11
    if "non_convex" in art:
        from robustjump.plots import nonconvex as pnc

        fig, axes = plt.subplots(1, 2, figsize=(12, 5))
        pnc.plot_non_convex(
            robot, art["non_convex"],
            convex_states=curves["most_robust"]["nonlinear"][: mr.steps + 1],
            polytope=poly, viability=art.get("viability"), axes=axes,
        )
        save(fig, "fig11_non_convex.png")

    # animation: the full most-robust plan, detach at the middle of its window
    mid = rf.window_middle_index
    th0, om0 = full[mid]
    from robustjump.climbing.preimage import catch_distance

    cd = catch_distance(robot, th0, om0)
    caught = bool(cd.distance <= robot.catch_radius)
    gif = out / "jump.gif"
    write_jump_gif(gif, robot, full, dt, mid, float(cd.time), caught=caught,
                   title="most-robust plan")
    written.append(gif)

    write_json(out / "summary.json", result.summary)
    write_json(out / "timings.json", result.timings)
    (out / "report.md").write_text(render_report(result), "utf-8")
    written += [out / "summary.json", out / "timings.json", out / "report.md"]
    return written
