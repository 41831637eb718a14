r"""One jump of a route, evaluated: window, plans, catch probabilities, catch and damping.

:func:`evaluate_jump` is a pure function of the scenario sections it reads, the peg offset,
the catching end and the ``[route]`` settings; its :class:`JumpResult` is plain data.

1. The most robust window anywhere (:func:`robustjump.climbing.anywhere.global_window`) on
   the route's coarse grid (:meth:`~robustjump.routes.config.RouteParams.jump_scenario`).
   An empty band is a proof that the peg cannot be caught with that end.  The search stops
   at the length the jitter needs (:meth:`~robustjump.routes.config.RouteParams.window_steps`,
   ``2 J`` and ``route.window_spare`` steps at each end): every longer window has the same
   catch probability, 1.
2. The *robust plan*: the swing from rest (:func:`robustjump.routes.swing.pump_swing`) to
   the window's first state, then the window's torques; the detach is commanded at the
   middle of the window.  The *arbitrary plan*: the swing from rest to the window's middle
   state (``theta0 = "auto"``, :func:`robustjump.climbing.autonominal.window_middle`),
   detached on arrival, its last torque held afterwards.
3. The catch probability of each plan under the jitter model (detach uniform in ``+-J``
   about the commanded instant): Monte-Carlo over ``route.samples`` instants on the
   re-simulated plan, with the Wilson or Clopper-Pearson interval of ``[validate]``.
   *Closed form*: when ``J`` is at most half the window and every sample succeeds, every
   instant of ``+-J`` lies in the window, which the SCP verified by an adaptive
   re-simulation sampled every ``route.check_resolution`` seconds; the probability is then
   1 (``method = "window"``), exact up to that sampling and to the swing's arrival error
   (below 1e-6).  Otherwise the Monte-Carlo estimate is the answer (``"monte-carlo"``).
4. The catch and the rest after it, on the robust plan's commanded detach: the first instant
   the catching end comes within the catch radius; a plastic impact fixes that end on the
   peg (angular momentum about it is conserved: :math:`\omega' = ((r_o - r_c) \times v_o)
   / L^2` with :math:`r_o, v_o` the other end's position and velocity), after which the
   saturated controller :math:`\tau = \mathrm{sat}(mgL\cos\theta - I(\omega_n^2 e +
   2\omega_n\dot\theta))` (``e`` the angle from the rest state, ``omega_n`` =
   ``route.damping_rate``) brings the bar to rest; the damping time is when
   ``|e| < 1e-3`` rad and ``|thetadot| < 1e-3`` rad/s.  The bar is symmetric, so the
   caught end is the new pivot and the next jump starts from the same rest state.
"""

from __future__ import annotations

import hashlib
import json
import math
import time
import zlib
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from robustjump.climbing.anywhere import global_window
from robustjump.climbing.autonominal import window_middle
from robustjump.climbing.catch import catch_distance
from robustjump.climbing.robot import ClimbingRobot
from robustjump.climbing.scenario import Scenario
from robustjump.core import checks, integrate
from robustjump.core.montecarlo import SampleBatch, estimate_success, transition_states
from robustjump.core.plan import Plan
from robustjump.core.record import Record
from robustjump.core.stats import binomial_ci
from robustjump.errors import ConfigError, EmptyBandError, RobustJumpError, shorten
from robustjump.routes.config import RouteParams
from robustjump.routes.swing import pump_swing

__all__ = ["PlanOutcome", "JumpResult", "evaluate_jump", "jump_inputs", "inputs_key",
           "EVALUATION_VERSION", "STATUSES"]

FloatArray = NDArray[np.float64]
#: Bumped whenever the evaluation changes what it computes (part of every cache key).
EVALUATION_VERSION = 2
#: Outcomes of an evaluation.
STATUSES = ("ok", "empty_band", "no_window", "no_swing")
#: Sections of the scenario an evaluation reads.
SECTIONS = ("robot", "jump", "start", "synthesis", "planner", "nonconvex", "global_mode")
#: Longest damping simulated, s.
DAMPING_HORIZON = 60.0


@dataclass(frozen=True)
class PlanOutcome(Record):
    """A plan of a jump and its catch probability.

    Attributes
    ----------
    probability : float
        Catch probability used by the route (the Monte-Carlo rate, or 1 in closed form).
    ci_low, ci_high : float
        Its confidence interval.
    successes, samples : int
        Monte-Carlo counts.
    method : str
        ``"window"`` (closed form) or ``"monte-carlo"``.
    swing_time : float
        Commanded detach instant after the start at rest, s.
    start : tuple of float
    torque : tuple of float
        The plan's torques, one per step of ``dt``.
    dt : float
    window_start_index, window_steps : int
    arrival_error : float
        Largest error of the swing's arrival at its target state.
    """

    probability: float
    ci_low: float
    ci_high: float
    successes: int
    samples: int
    method: str
    swing_time: float
    start: tuple[float, float]
    torque: tuple[float, ...]
    dt: float
    window_start_index: int
    window_steps: int
    arrival_error: float

    def interval(self, confidence: float, method: str) -> tuple[float, float]:
        """The interval at another confidence level (``[1, 1]`` in closed form)."""
        if self.method == "window":
            return (1.0, 1.0)
        return binomial_ci(self.successes, self.samples, confidence, method)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict of the fields."""
        return {"probability": self.probability, "ci_low": self.ci_low, "ci_high": self.ci_high,
                "successes": self.successes, "samples": self.samples, "method": self.method,
                "swing_time": self.swing_time, "start": list(self.start),
                "torque": list(self.torque), "dt": self.dt,
                "window_start_index": self.window_start_index,
                "window_steps": self.window_steps, "arrival_error": self.arrival_error}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> PlanOutcome:
        """Inverse of :meth:`to_dict`."""
        return cls(float(data["probability"]), float(data["ci_low"]), float(data["ci_high"]),
                   int(data["successes"]), int(data["samples"]), str(data["method"]),
                   float(data["swing_time"]), (float(data["start"][0]), float(data["start"][1])),
                   tuple(float(v) for v in data["torque"]), float(data["dt"]),
                   int(data["window_start_index"]), int(data["window_steps"]),
                   float(data["arrival_error"]))


@dataclass(frozen=True)
class JumpResult(Record):
    """One evaluated jump (module notes); plain data.

    Attributes
    ----------
    offset : tuple of float
        Target peg relative to the pivot peg, m.
    end : int
        Catching end (1 or 2).
    status : str
        One of :data:`STATUSES`.
    reason : str
        Why there is no plan (empty for ``"ok"``).
    key : str
        Content hash of the inputs (:func:`inputs_key`).
    window : dict
        ``x0``, ``steps``, ``seconds``, ``bound_steps``, ``bound_capped``, and
        ``max_steps``, the length at which the search stopped.
    robust, arbitrary : PlanOutcome or None
    catch : dict
        ``flight_time``, ``impact_rate``, ``damping_time``, ``damped``.
    seconds : float
        Wall time of the evaluation (not part of the route's results).
    """

    offset: tuple[float, float]
    end: int
    status: str
    reason: str
    key: str
    window: dict[str, Any] = field(default_factory=dict)
    robust: PlanOutcome | None = None
    arbitrary: PlanOutcome | None = None
    catch: dict[str, Any] = field(default_factory=dict)
    seconds: float = 0.0

    def probability(self, kind: str = "robust") -> float:
        """Catch probability of the ``"robust"`` or ``"arbitrary"`` plan (0 without one)."""
        plan = self.robust if kind == "robust" else self.arbitrary
        return 0.0 if plan is None else plan.probability

    def total_time(self, kind: str = "robust") -> float:
        """Swing, flight and damping time of the jump, s (inf without a plan)."""
        plan = self.robust if kind == "robust" else self.arbitrary
        if plan is None:
            return math.inf
        damp = self.catch.get("damping_time")
        if damp is None:
            return math.inf
        return plan.swing_time + float(self.catch.get("flight_time", 0.0)) + float(damp)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict of the fields."""
        return {"offset": list(self.offset), "end": self.end, "status": self.status,
                "reason": self.reason, "key": self.key, "window": dict(self.window),
                "robust": None if self.robust is None else self.robust.to_dict(),
                "arbitrary": None if self.arbitrary is None else self.arbitrary.to_dict(),
                "catch": dict(self.catch), "seconds": self.seconds}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> JumpResult:
        """Inverse of :meth:`to_dict`."""
        def plan(v: Any) -> PlanOutcome | None:
            return None if v is None else PlanOutcome.from_dict(v)

        return cls((float(data["offset"][0]), float(data["offset"][1])), int(data["end"]),
                   str(data["status"]), str(data["reason"]), str(data["key"]),
                   dict(data["window"]), plan(data["robust"]), plan(data["arbitrary"]),
                   dict(data["catch"]), float(data["seconds"]))


def jump_inputs(scenario: Scenario, offset: tuple[float, float], end: int,
                route: RouteParams) -> dict[str, Any]:
    """Everything an evaluation depends on, as plain data (hashed by :func:`inputs_key`)."""
    checks.instance(scenario, "scenario", Scenario)
    checks.instance(route, "route", RouteParams)
    s = route.jump_scenario(scenario, offset, end).to_dict()
    v = scenario.validate
    return {"version": EVALUATION_VERSION, "sections": {k: s[k] for k in SECTIONS},
            "confidence": v.confidence, "ci_method": v.ci_method,
            "route": {"half_width": route.half_width, "samples": route.samples,
                      "seed": route.seed, "pump_torque": route.pump_torque,
                      "damping_rate": route.damping_rate, "substeps": v.substeps}}


def inputs_key(inputs: dict[str, Any]) -> str:
    """SHA-256 of the canonical JSON of ``inputs`` (the cache key)."""
    if not isinstance(inputs, dict):
        raise ConfigError(f"inputs must be a dict, got {type(inputs).__name__}")
    try:
        text = json.dumps(inputs, sort_keys=True, separators=(",", ":"), allow_nan=False)
    except (TypeError, ValueError) as err:
        raise ConfigError(f"inputs must hold plain JSON values: {shorten(str(err))}") from None
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def _seed(route_seed: int, key: str, label: str) -> np.random.SeedSequence:
    return np.random.SeedSequence(route_seed, spawn_key=(zlib.crc32(f"{key}:{label}".encode()),))


def _outcome(robot: ClimbingRobot, plan: Plan, arrival: float, route: RouteParams,
             confidence: float, method: str, substeps: int, ss: np.random.SeedSequence
             ) -> PlanOutcome:
    """Monte-Carlo of the detach instant on ``plan`` (module notes, item 3)."""
    j = route.half_width
    ext = plan.extended(robot, j + 2 * plan.dt)
    t_c = plan.detach_time
    first = max(0, int(math.floor((t_c - j) / plan.dt)) - 1)
    last = min(ext.n_steps, int(math.ceil((t_c + j) / plan.dt)) + 1)
    batch, _, _ = SampleBatch.nominal(robot, ext, first, last, substeps)
    rng = np.random.default_rng(ss)
    times = t_c + rng.uniform(-j, j, route.samples) if j > 0 else np.full(route.samples, t_c)
    est = estimate_success(robot, transition_states(robot, batch, times, substeps), confidence,
                           method)
    exact = (j <= 0.5 * plan.window_duration * (1 + 1e-12) and est.successes == est.samples
             and plan.window_steps > 0)
    p, lo, hi = (1.0, 1.0, 1.0) if exact else (est.rate, est.ci_low, est.ci_high)
    return PlanOutcome(p, lo, hi, est.successes, est.samples, "window" if exact else "monte-carlo",
                       t_c, (float(plan.start[0]), float(plan.start[1])),
                       tuple(float(v) for v in plan.torque[:, 0]), plan.dt,
                       plan.window_start_index, plan.window_steps, arrival)


def _catch(robot: ClimbingRobot, x: FloatArray, rest: FloatArray, route: RouteParams,
           dt: float) -> dict[str, Any]:
    """The catch and the damping after it (module notes, item 4)."""
    th, w = float(x[0]), float(x[1])
    cd = catch_distance(robot, th, w)
    t_min = float(cd.time)
    ts = np.linspace(0.0, t_min, max(2, int(math.ceil(t_min / 1e-3)) + 1))
    p = robot.flight_end(th, w, ts)
    d = np.hypot(p[:, 0] - robot.peg_offset[0], p[:, 1] - robot.peg_offset[1])
    inside = np.nonzero(d <= robot.catch_radius)[0]
    t_catch = float(ts[inside[0]]) if inside.size else t_min
    other = 3 - robot.catch_end
    h = 1e-6
    r_c = robot.flight_end(th, w, t_catch)
    r_o = robot.flight_end(th, w, t_catch, other)
    v_o = (robot.flight_end(th, w, t_catch + h, other)
           - robot.flight_end(th, w, max(0.0, t_catch - h), other)) / (h + min(h, t_catch))
    rel = r_o - r_c
    omega = float(rel[0] * v_o[1] - rel[1] * v_o[0]) / robot.length**2
    state = np.array([math.atan2(rel[1], rel[0]), omega])
    wn = route.damping_rate
    mgl = robot.mass * robot.gravity * robot.length
    n_max = int(DAMPING_HORIZON / dt)
    t_damp, damped = math.inf, False
    for k in range(n_max + 1):
        e = (state[0] - rest[0] + math.pi) % (2 * math.pi) - math.pi
        de = state[1] - rest[1]
        if abs(e) < 1e-3 and abs(de) < 1e-3:
            t_damp, damped = k * dt, True
            break
        tau = mgl * math.cos(state[0]) - robot.inertia * (wn * wn * e + 2 * wn * de)
        tau = min(max(tau, -robot.torque_limit), robot.torque_limit)
        nxt = integrate.step(robot, state, np.array([tau]), dt, 4)
        assert isinstance(nxt, np.ndarray)
        state = nxt
    return {"flight_time": t_catch, "caught": bool(inside.size > 0), "impact_rate": omega,
            "damping_time": t_damp if damped else None, "damped": damped}


def evaluate_jump(scenario: Scenario, offset: tuple[float, float], end: int,
                  route: RouteParams | None = None) -> JumpResult:
    """Evaluate one jump (module notes).

    Parameters
    ----------
    scenario : Scenario
        Robot, catch radius, start state at rest, planner bounds, ``[validate]`` intervals.
    offset : (float, float)
        Target peg relative to the pivot peg, m.
    end : {1, 2}
        Catching end.
    route : RouteParams, optional
        Jitter model and evaluation settings (defaults of ``[route]``).

    Returns
    -------
    JumpResult
        ``status = "ok"`` with both plans, or the reason there is none.
    """
    t0 = time.perf_counter()
    checks.instance(scenario, "scenario", Scenario)
    rp = checks.instance(RouteParams() if route is None else route, "route", RouteParams)
    ox, oy = checks.vector(offset, "offset", 2)
    off = (ox, oy)
    if end not in (1, 2) or isinstance(end, bool):
        raise ConfigError(f"end must be 1 or 2, got {shorten(repr(end))}")
    key = inputs_key(jump_inputs(scenario, off, end, rp))
    s = rp.jump_scenario(scenario, off, end)
    robot = ClimbingRobot.from_scenario(s)
    v = s.validate
    dt = s.synthesis.dt

    def fail(status: str, err: Exception) -> JumpResult:
        return JumpResult(off, end, status, str(err), key, seconds=time.perf_counter() - t0)

    try:
        gw = global_window(s)
    except EmptyBandError as err:
        return fail("empty_band", err)
    except RobustJumpError as err:
        return fail("no_window", err)
    res = gw.window
    n = int(res.window_steps)
    window = {"x0": [float(c) for c in res.x0], "steps": n, "seconds": n * dt,
              "bound_steps": int(gw.bound.bound_steps), "bound_capped": bool(gw.bound.capped),
              "max_steps": int(s.synthesis.max_steps)}
    start = np.asarray(s.start.state, float)
    mid = window_middle(gw, robot)
    pump, horizon, steer = rp.pump_torque, s.planner.max_duration, s.planner.steer_steps
    try:
        lead = pump_swing(robot, start, res.x0, dt, pump=pump, max_duration=horizon,
                          steer_steps=steer)
        lead_arb = pump_swing(robot, start, mid, dt, pump=pump, max_duration=horizon,
                              steer_steps=steer)
    except RobustJumpError as err:
        return JumpResult(off, end, "no_swing", str(err), key, window,
                          seconds=time.perf_counter() - t0)
    u = np.concatenate([lead, np.asarray(res.u, float)[:, 0]])
    robust = Plan.from_inputs(robot, start, u, dt, lead.size, n, "robust")
    arb = Plan.from_inputs(robot, start, lead_arb, dt, lead_arb.size, 0, "arbitrary")

    def arrival(plan: Plan, target: FloatArray) -> float:
        x = plan.states[plan.window_start_index]
        dth = (x[0] - target[0] + math.pi) % (2 * math.pi) - math.pi
        return float(max(abs(dth), abs(x[1] - target[1])))

    args = (rp, v.confidence, v.ci_method, v.substeps)
    out_r = _outcome(robot, robust, arrival(robust, res.x0), *args, _seed(rp.seed, key, "robust"))
    out_a = _outcome(robot, arb, arrival(arb, mid), *args, _seed(rp.seed, key, "arbitrary"))
    ext = robust.extended(robot, 2 * dt)
    i_c = robust.detach_index
    x_c = integrate.advance(robot, ext.states[i_c][None], ext.torque[i_c][None],
                            robust.detach_time - i_c * dt, v.substeps)[0]
    catch = _catch(robot, np.asarray(x_c, float), start, rp, dt)
    return JumpResult(off, end, "ok", "", key, window, out_r, out_a, catch,
                      time.perf_counter() - t0)
