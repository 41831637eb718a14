r"""Randomized kinodynamic planner for the swing phase (the paper's "arbitrary" trajectory).

:func:`plan_swing` finds a swing from the scenario's start state to the nominal detach
state in three stages.

0. **Reachability** (:func:`robustjump.climbing.reach.decide_reachability`): a target that
   an energy bound proves unreachable within ``planner.max_duration`` is refused with
   :class:`~robustjump.errors.UnreachableStateError` ("unreachable: ..."); otherwise a grid
   search looks for a witness torque sequence.
1. **Randomized search** with one of OMPL's control-space planners (RRT, KPIECE1; SST when
   the installed bindings expose it).  The state space is :math:`(\theta, \dot\theta)` with
   :math:`\theta` real (not wrapped), so a trajectory never jumps by :math:`2\pi`, and
   :math:`|\dot\theta| \le` ``planner.thetadot_limit``.  When the witness reaches the
   target's own angle, :math:`\theta` keeps to
   :math:`[\min(\theta_s, \theta_n) - \pi, \max(\theta_s, \theta_n) + \pi]` and the goal is
   the nominal state; otherwise that window grows by a turn on each side (and to the
   witness's turn) and the goal is every :math:`2\pi`-equivalent of the nominal state in
   it, so swings over the top are in the space.  The control is the
   torque in ``[-torque_limit, torque_limit]``, held for whole multiples of ``dt``
   (``planner.control_steps`` gives the fewest and most steps per control); the propagator
   integrates eq. 8 with ``planner.substeps`` RK4 steps per ``dt``.  The goal region is the
   ellipse with semi-axes ``planner.goal_tolerance`` around the goal states (the planner
   works in the coordinates :math:`(\theta, \dot\theta\, r_\theta / r_{\dot\theta})`, where
   that ellipse is a disc).  OMPL's random generator is seeded, so the same seed gives the
   same trajectory.  When the search finds no path (or one longer than
   ``planner.max_duration``), the witness is used; without one the planner raises
   :class:`~robustjump.errors.PlanningError` ("the planner found no path in N s: ...").
2. **Exact arrival**
   (:func:`~robustjump.climbing.steering.steer_arrival`): a Gauss-Newton shooting step on
   the nonlinear dynamics changes the last ``planner.steer_steps`` torques (more when
   needed) so that the state at the end of the swing equals the goal state; the Jacobian
   comes from the variational equations, each step is a bound-constrained least-squares
   problem (torque bounds enforced), and the residual is measured with the adaptive
   integrator of :func:`robustjump.core.integrate.simulate`.

A swing that ends at :math:`\theta_n + 2\pi k` is shifted by :math:`-2\pi k` (the same
motion): it detaches at the nominal state itself and starts :math:`2\pi k` below the start
angle; ``k`` is ``PlanResult.turns``.  The start angle counts modulo :math:`2\pi`: the
search starts from its equivalent within half a turn of the target, and those turns are
in ``k`` too.  The returned trajectory continues past the
detach instant with its last torque held, up to ``synthesis.max_window`` (see
:meth:`robustjump.core.plan.Plan.extended`).
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robustjump.climbing.preimage import nominal_state
from robustjump.climbing.reach import Reachability, decide_reachability, direct_window
from robustjump.climbing.robot import ClimbingRobot
from robustjump.climbing.scenario import ARRIVAL_TOLERANCE, PlannerParams, Scenario
from robustjump.climbing.steering import SteeringResult, steer_arrival
from robustjump.core import checks, integrate
from robustjump.core.parallel import deferred_interrupt
from robustjump.core.plan import Plan
from robustjump.core.record import Record
from robustjump.errors import (
    ConfigError,
    DependencyError,
    DimensionError,
    PlanningError,
    UnreachableStateError,
)

__all__ = [
    "ALGORITHMS",
    "PlanResult",
    "SteeringResult",
    "plan_swing",
    "plan_swing_between",
    "steer_arrival",
    "load_ompl",
]

FloatArray = NDArray[np.float64]

_TWO_PI = 2.0 * math.pi

#: Planner names accepted by ``planner.algorithm``.
ALGORITHMS: tuple[str, ...] = ("RRT", "KPIECE1", "SST")


# --------------------------------------------------------------------------- OMPL
def load_ompl() -> tuple[Any, Any, Any]:
    """Import OMPL's Python bindings: ``(ompl.base, ompl.control, ompl.util)``.

    Raises
    ------
    DependencyError
        If the ``ompl`` package is missing or cannot be imported.
    """
    try:
        from ompl import base as ob
        from ompl import control as oc
        from ompl import util as ou
    except Exception as err:  # ImportError, or a broken binary install
        raise DependencyError(
            "the swing planner needs OMPL's Python bindings (ompl >= 2.0); install them with "
            f"`pip install ompl` (importing ompl failed: {type(err).__name__}: {err})"
        ) from err
    return ob, oc, ou


def _make_planner(oc: Any, si: Any, algorithm: str) -> Any:
    cls = getattr(oc, algorithm, None)
    if cls is None:
        raise DependencyError(
            f"planner.algorithm = {algorithm!r}: the installed ompl bindings have no "
            f"ompl.control.{algorithm}; use one of RRT, KPIECE1 or upgrade with "
            "`pip install -U ompl`"
        )
    try:
        return cls(si)
    except TypeError as err:
        raise DependencyError(
            f"planner.algorithm = {algorithm!r}: the installed ompl bindings cannot construct "
            f"ompl.control.{algorithm} ({err}); use RRT or KPIECE1, or upgrade with "
            "`pip install -U ompl`"
        ) from err


# --------------------------------------------------------------------------- results
@dataclass(frozen=True, eq=False)
class PlanResult(Record):
    """A planned swing and how it was found.

    Attributes
    ----------
    trajectory : Plan
        The swing, ``states[detach_index]`` = the nominal state, continued with the last
        torque held up to ``synthesis.max_window`` after the detach instant.
    algorithm : str
        OMPL planner used.
    seed : int
        Seed of the run (OMPL's generator receives ``seed + 1``; OMPL ignores 0).
    target : ndarray, shape (2,)
        The nominal detach state.
    planning_time : float
        Wall time of OMPL's search, s.
    total_time : float
        Wall time of the whole call (search, steering, verification), s.
    planner_state : ndarray, shape (2,)
        Where OMPL's path ended (inside the goal ellipse).
    planner_goal_distance : float
        Normalised ellipse distance of ``planner_state`` (<= 1).
    steering_iterations, steered_steps : int
        See :class:`~robustjump.climbing.steering.SteeringResult`.
    arrival_error : float
        ``max |trajectory.detach_state - target|``, re-measured on the returned states.
    arrival_tolerance : float
        Required bound on ``arrival_error``.
    max_abs_torque, torque_limit : float
        Largest torque magnitude used, and the bound.
    verified : bool
        ``arrival_error <= arrival_tolerance`` and ``max_abs_torque <= torque_limit``.
    turns : int
        The swing ends at ``target[0] + 2 pi turns`` physically; the returned trajectory is
        shifted by ``-2 pi turns`` so that it detaches at ``target`` itself (its start is
        the start angle minus ``2 pi turns``).
    source : {"search", "witness"}
        Whether the swing comes from OMPL's search or from the reachability witness (used
        when the search finds no path).
    reachability : Reachability or None
        The reachability decision made before the search.
    """

    trajectory: Plan
    algorithm: str
    seed: int
    target: FloatArray
    planning_time: float
    total_time: float
    planner_state: FloatArray
    planner_goal_distance: float
    steering_iterations: int
    steered_steps: int
    arrival_error: float
    arrival_tolerance: float
    max_abs_torque: float
    torque_limit: float
    verified: bool
    turns: int = 0
    source: str = "search"
    reachability: Reachability | None = None

    def summary(self) -> dict[str, Any]:
        """Everything except the trajectory, JSON-ready."""
        return {
            "algorithm": self.algorithm,
            "seed": self.seed,
            "target": self.target.tolist(),
            "planning_time": self.planning_time,
            "total_time": self.total_time,
            "planner_state": self.planner_state.tolist(),
            "planner_goal_distance": self.planner_goal_distance,
            "steering_iterations": self.steering_iterations,
            "steered_steps": self.steered_steps,
            "arrival_error": self.arrival_error,
            "arrival_tolerance": self.arrival_tolerance,
            "max_abs_torque": self.max_abs_torque,
            "torque_limit": self.torque_limit,
            "verified": self.verified,
            "n_steps": self.trajectory.detach_index,
            "swing_duration": self.trajectory.detach_time,
            "turns": self.turns,
            "source": self.source,
            "reachability": (
                None if self.reachability is None else self.reachability.summary()
            ),
        }

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict: :meth:`summary` plus the trajectory."""
        reach = None if self.reachability is None else self.reachability.to_dict()
        return {**self.summary(), "reachability": reach, "trajectory": self.trajectory.to_dict()}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> PlanResult:
        """Inverse of :meth:`to_dict`."""
        return cls(
            trajectory=Plan.from_dict(data["trajectory"]),
            algorithm=str(data["algorithm"]),
            seed=int(data["seed"]),
            target=np.asarray(data["target"], float),
            planning_time=float(data["planning_time"]),
            total_time=float(data["total_time"]),
            planner_state=np.asarray(data["planner_state"], float),
            planner_goal_distance=float(data["planner_goal_distance"]),
            steering_iterations=int(data["steering_iterations"]),
            steered_steps=int(data["steered_steps"]),
            arrival_error=float(data["arrival_error"]),
            arrival_tolerance=float(data["arrival_tolerance"]),
            max_abs_torque=float(data["max_abs_torque"]),
            torque_limit=float(data["torque_limit"]),
            verified=bool(data["verified"]),
            turns=int(data.get("turns", 0)),
            source=str(data.get("source", "search")),
            reachability=(
                None if data.get("reachability") is None
                else Reachability.from_dict(data["reachability"])
            ),
        )


# --------------------------------------------------------------------------- steering
# --------------------------------------------------------------------------- planning
def _check_target(target: ArrayLike, limit: float) -> FloatArray:
    x = checks.array(target, "target", finite=False)
    if x.shape != (2,):
        raise DimensionError(f"target must have shape (2,), got {x.shape}")
    if not np.all(np.isfinite(x)):
        raise ConfigError(f"target must be finite, got {x}")
    if abs(x[1]) >= limit:
        raise ConfigError(
            f"target thetadot {x[1]} lies outside planner.thetadot_limit = {limit}; "
            "raise planner.thetadot_limit"
        )
    return x


def plan_swing(
    scenario: Scenario,
    *,
    seed: int | None = None,
    algorithm: str | None = None,
    time_limit: float | None = None,
    target: ArrayLike | None = None,
    progress: Callable[[str], None] | None = None,
) -> PlanResult:
    """Plan a swing from ``scenario.start.state`` to the nominal detach state.

    The scenario's ``[planner]`` section, with the given overrides (validated as that
    section's fields), drives :func:`plan_swing_between`.

    Parameters
    ----------
    scenario : Scenario
        Robot, start state, nominal state, ``dt`` and the ``[planner]`` settings.
    seed : int or None
        Seed of OMPL's random generator; ``None`` takes ``planner.seed``.
    algorithm : {"RRT", "KPIECE1", "SST"}, optional
        Overrides ``planner.algorithm``.
    time_limit : float, optional
        Overrides ``planner.time_limit`` (s) for the randomized search.
    target : array_like, shape (2,), optional
        Detach state to reach; defaults to ``nominal_state(scenario)``.
    progress : callable, optional
        Receives the name of each stage (``"searching"``, ``"steering"``, ``"verifying"``).

    Returns
    -------
    PlanResult
    """
    checks.instance(scenario, "scenario", Scenario)
    checks.callback(progress, "progress")
    settings = scenario.planner
    if seed is not None:
        settings = dataclasses.replace(settings, seed=seed)
    if algorithm is not None:
        settings = dataclasses.replace(settings, algorithm=algorithm)
    if time_limit is not None:
        settings = dataclasses.replace(settings, time_limit=time_limit)
    return plan_swing_between(
        ClimbingRobot.from_scenario(scenario),
        scenario.start.state,
        nominal_state(scenario) if target is None else target,
        scenario.synthesis.dt,
        settings,
        max_window=scenario.synthesis.max_window,
        progress=progress,
    )


def plan_swing_between(
    robot: ClimbingRobot,
    start: ArrayLike,
    target: ArrayLike,
    dt: float,
    settings: PlannerParams,
    *,
    max_window: float,
    progress: Callable[[str], None] | None = None,
) -> PlanResult:
    """Plan a swing of ``robot`` from ``start`` to the detach state ``target``.

    Parameters
    ----------
    robot : ClimbingRobot
        The model and its torque limit.
    start, target : array_like, shape (2,)
        Start state and detach state to reach, ``(theta, thetadot)``.
    dt : float
        Control step, s.
    settings : PlannerParams
        The ``[planner]`` section (already validated).
    max_window : float
        The returned trajectory is extended past the detach instant with its last torque
        held until it covers this many seconds (:meth:`~robustjump.core.plan.Plan.extended`).
    progress : callable, optional
        Receives the name of each stage (``"searching"``, ``"steering"``, ``"verifying"``).

    Returns
    -------
    PlanResult

    Raises
    ------
    UnreachableStateError
        If the target is proven unreachable (:mod:`robustjump.climbing.reach`); the message
        starts ``"unreachable: "`` and gives the proof; also a
        :class:`~robustjump.errors.PlanningError`.
    PlanningError
        If neither the search (within the time limit) nor the reachability search finds a
        path ("the planner found no path in N s: ..."), or the steering cannot reach the
        target within the torque bounds; carries the closest approach (``closest_state``,
        ``closest_distance``).
    DependencyError
        If OMPL is missing or broken, or the chosen planner is not in its bindings.
    ConfigError
        If the start state lies outside the planner's rate limit.
    """
    checks.instance(robot, "robot", ClimbingRobot)
    checks.instance(settings, "settings", PlannerParams)
    checks.callback(progress, "progress")
    t_begin = time.perf_counter()
    cfg = settings
    seed, algorithm, time_limit = cfg.seed, cfg.algorithm, cfg.time_limit
    dt = checks.step_length(dt)
    target = _check_target(target, cfg.thetadot_limit)
    start = checks.state(start, 2, "start.state")
    # the same state a whole number of turns nearer the target: the search's angle window
    # spans start to target, so a start many turns away would make it as many turns wide;
    # the turns are given back in PlanResult.turns (the plan starts that far below start)
    wound = int(round((start[0] - target[0]) / _TWO_PI))
    start = checks.state(start - np.array([_TWO_PI * wound, 0.0]), 2, "start.state")
    if abs(start[1]) >= cfg.thetadot_limit:
        raise ConfigError(
            f"start.state thetadot {start[1]} lies outside planner.thetadot_limit = "
            f"{cfg.thetadot_limit}"
        )
    tol_th, tol_om = cfg.goal_tolerance
    tol_text = f"(1 = the goal tolerance {list(cfg.goal_tolerance)})"

    ob, oc, ou = load_ompl()
    hook = progress if progress is not None else (lambda _stage: None)
    hook("searching")
    reach = decide_reachability(robot, start, target, dt, cfg)
    if reach.status == "unreachable":
        c = reach.closest_state
        raise UnreachableStateError(
            f"unreachable: the detach state ({target[0]:.4g}, {target[1]:.4g}) cannot be "
            f"reached from ({start[0]:.4g}, {start[1]:.4g}): {reach.reason}; closest approach "
            f"of the grid search ({c[0]:.4g}, {c[1]:.4g}), normalised distance "
            f"{reach.closest_distance:.3g} {tol_text}",
            closest_state=c.copy(),
            closest_distance=reach.closest_distance,
        )
    bounds, goals = _search_space(start, target, reach)
    path_u, path_d, status, exact, t_plan = _search(
        ob, oc, ou, robot, dt, start, goals, seed, algorithm, time_limit, tol_th / tol_om,
        tol_th, bounds, cfg.thetadot_limit, cfg.control_steps, cfg.substeps,
    )
    torque = np.repeat(path_u, path_d)
    if torque.size:
        planned = integrate.simulate(robot, start, torque, dt).states
    else:
        planned = start.reshape(1, 2)
    end = planned[-1]
    k_search = int(round((end[0] - target[0]) / _TWO_PI))
    dist = float(math.hypot((end[0] - target[0] - _TWO_PI * k_search) / tol_th,
                            (end[1] - target[1]) / tol_om))
    too_long = exact and torque.size * dt > cfg.max_duration * (1 + 1e-9)
    candidates: list[tuple[str, FloatArray, int, FloatArray, float]] = []
    if exact and not too_long:
        candidates.append(("search", torque, k_search, end, dist))
    if reach.reachable and reach.witness_torque.size:
        candidates.append(("witness", reach.witness_torque, reach.turns, reach.witness_end,
                           reach.witness_distance))
    if not candidates:
        why = (f"its path of {torque.size * dt:.4g} s exceeds planner.max_duration = "
               f"{cfg.max_duration:g} s" if too_long else f"status: {status}")
        raise PlanningError(
            f"the planner found no path in {t_plan:.3g} s: {algorithm} ({why}) came closest "
            f"at ({end[0]:.4g}, {end[1]:.4g}) to the detach state ({target[0]:.4g}, "
            f"{target[1]:.4g}), closest approach at normalised distance {dist:.3g} "
            f"{tol_text}; reachability {reach.status}: {reach.reason}; try --planner-time, "
            "planner.algorithm or planner.max_duration",
            closest_state=end.copy(),
            closest_distance=dist,
        )
    hook("steering")
    steered: list[SteeringResult] = []
    for candidate in candidates:
        goal = target + np.array([_TWO_PI * candidate[2], 0.0])
        steer = steer_arrival(robot, start, candidate[1], dt, goal,
                              steer_steps=cfg.steer_steps, tol=ARRIVAL_TOLERANCE)
        steered.append(steer)
        if steer.converged:
            break
    source, _, turns, end, dist = candidates[len(steered) - 1]
    if not steer.converged:
        x = steer.states[-1]
        raise PlanningError(
            f"steering could not bring the swing from ({end[0]:.4g}, {end[1]:.4g}) onto "
            f"the nominal state ({goal[0]:.4g}, {goal[1]:.4g}) within the torque "
            f"bounds; closest approach ({x[0]:.8g}, {x[1]:.8g}), error {steer.error:.3g}",
            closest_state=x.copy(),
            closest_distance=steer.error,
        )
    hook("verifying")
    n = steer.torque.size
    shift = np.array([_TWO_PI * turns, 0.0])
    metadata = {
        "generator": "robustjump.climbing.planner.plan_swing",
        "algorithm": algorithm,
        "seed": seed,
        "target": target.tolist(),
        "turns": turns + wound,
        "source": source,
    }
    traj = Plan(
        dt, start - shift, steer.torque, steer.states - shift, n, label="arbitrary",
        metadata=metadata, state_names=robot.state_names, input_names=robot.input_names,
    ).extended(robot, max_window)
    arrival = float(np.max(np.abs(traj.detach_state - target)))
    max_tau = traj.max_abs_torque()
    verified = arrival <= ARRIVAL_TOLERANCE and max_tau <= robot.torque_limit * (1 + 1e-12)
    return PlanResult(
        trajectory=traj,
        algorithm=algorithm,
        seed=seed,
        target=target,
        planning_time=t_plan,
        total_time=time.perf_counter() - t_begin,
        planner_state=end - shift,
        planner_goal_distance=dist,
        steering_iterations=steer.iterations,
        steered_steps=steer.steps_modified,
        arrival_error=arrival,
        arrival_tolerance=ARRIVAL_TOLERANCE,
        max_abs_torque=max_tau,
        torque_limit=float(robot.torque_limit),
        verified=verified,
        turns=turns + wound,
        source=source,
        reachability=reach,
    )


def _search_space(
    start: FloatArray, target: FloatArray, reach: Reachability
) -> tuple[tuple[float, float], list[FloatArray]]:
    """Angle bounds of the search and its goal states (2 pi-equivalents of ``target``).

    When the reachability witness reaches the target's own angle, the search keeps to
    :func:`~robustjump.climbing.reach.direct_window` with that one goal; otherwise the
    window grows by a turn on each side (and to the witness's turn) and every
    2 pi-equivalent of the target inside it is a goal.
    """
    lo, hi = direct_window(start, target)
    if reach.reachable and reach.turns == 0:
        return (lo, hi), [target]
    shifted = target[0] + _TWO_PI * reach.turns
    lo = min(lo, shifted - math.pi) - _TWO_PI
    hi = max(hi, shifted + math.pi) + _TWO_PI
    j_lo = math.ceil((lo - target[0]) / _TWO_PI)
    j_hi = math.floor((hi - target[0]) / _TWO_PI)
    goals = [target + np.array([_TWO_PI * j, 0.0]) for j in range(j_lo, j_hi + 1)]
    return (lo, hi), goals


def _search(
    ob: Any,
    oc: Any,
    ou: Any,
    robot: ClimbingRobot,
    dt: float,
    start: FloatArray,
    goals: list[FloatArray],
    seed: int,
    algorithm: str,
    time_limit: float,
    scale: float,
    threshold: float,
    theta_bounds: tuple[float, float],
    om_lim: float,
    control_steps: tuple[int, int],
    substeps: int,
) -> tuple[FloatArray, NDArray[np.int_], str, bool, float]:
    """Run OMPL; returns torques and step counts of the path's controls, the status text,
    whether the solution is exact, and the search wall time."""
    # A torque above I (2 om_lim / t_min + g / L) moves the rate by more than the state
    # space's width within the shortest hold t_min, whatever the angle: it always leaves
    # the space, so controls are sampled up to that bound only (or the limit, if smaller).
    t_min = float(dt) * int(control_steps[0])
    useful = robot.inertia * (2.0 * float(om_lim) / t_min + robot.gravity / robot.length)
    lim = min(float(robot.torque_limit), useful)
    th_lo, th_hi = float(theta_bounds[0]), float(theta_bounds[1])
    z_lim = float(om_lim * scale)
    scale = float(scale)
    dt = float(dt)
    advance = integrate.scalar_stepper(robot)

    # The callbacks capture plain floats and a closure over the robot only: no OMPL object,
    # hence no reference cycle through C++ that Python's garbage collector could not see.
    def propagate(state: Any, control: Any, duration: float, result: Any) -> None:
        n = max(1, round(duration / dt)) * substeps
        th, om = advance((state[0], state[1] / scale), (control[0],), duration, n)
        result[0] = th
        result[1] = om * scale

    def valid(state: Any) -> bool:
        return th_lo <= state[0] <= th_hi and -z_lim <= state[1] <= z_lim

    ou.noOutputHandler()
    try:
        ou.RNG.setSeed(seed + 1)  # OMPL ignores the seed 0
        space = ob.RealVectorStateSpace(2)
        bounds = ob.RealVectorBounds(2)
        bounds.setLow(0, th_lo)
        bounds.setHigh(0, th_hi)
        bounds.setLow(1, -z_lim)
        bounds.setHigh(1, z_lim)
        space.setBounds(bounds)
        cspace = oc.RealVectorControlSpace(space, 1)
        cbounds = ob.RealVectorBounds(1)
        cbounds.setLow(-lim)
        cbounds.setHigh(lim)
        cspace.setBounds(cbounds)
        ss = oc.SimpleSetup(cspace)
        ss.setStatePropagator(propagate)
        ss.setStateValidityChecker(valid)
        si = ss.getSpaceInformation()
        si.setPropagationStepSize(dt)
        si.setMinMaxControlDuration(int(control_steps[0]), int(control_steps[1]))
        s0 = space.allocState()
        s0[0], s0[1] = float(start[0]), float(start[1] * scale)
        if len(goals) == 1:
            sg = space.allocState()
            sg[0], sg[1] = float(goals[0][0]), float(goals[0][1] * scale)
            ss.setStartAndGoalStates(s0, sg, threshold)
        else:
            ss.setStartState(s0)
            gs = ob.GoalStates(si)
            for g in goals:
                sg = space.allocState()
                sg[0], sg[1] = float(g[0]), float(g[1] * scale)
                gs.addState(sg)
            gs.setThreshold(threshold)
            ss.setGoal(gs)
        ss.setPlanner(_make_planner(oc, si, algorithm))
        ss.setup()
        t0 = time.perf_counter()
        # Ctrl-C ends the search through the termination condition, polled on every
        # iteration: it needs no exception to unwind through OMPL's C++ code
        with deferred_interrupt() as interrupted:
            ptc = ob.plannerOrTerminationCondition(
                ob.plannerOrTerminationCondition(
                    ob.timedPlannerTerminationCondition(time_limit),
                    ob.exactSolnPlannerTerminationCondition(ss.getProblemDefinition())),
                ob.PlannerTerminationCondition(interrupted),
            )
            status = ss.solve(ptc)
        t_plan = time.perf_counter() - t0
        status_text = str(status)
        exact = bool(ss.haveExactSolutionPath())
        if ss.haveSolutionPath():
            path = ss.getSolutionPath()
            ncon = path.getControlCount()
            durations = path.getControlDurations()
            u = np.array([path.getControl(i)[0] for i in range(ncon)], float)
            steps = np.array([max(1, round(d / dt)) for d in durations[:ncon]], int)
        else:
            u = np.zeros(0)
            steps = np.zeros(0, int)
    finally:
        ou.restorePreviousOutputHandler()
    return u, steps, status_text, exact, t_plan
