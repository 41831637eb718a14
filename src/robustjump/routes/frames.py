"""Positions of the bar along a whole route, for drawing and animation (no drawing here)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from robustjump.climbing.robot import ClimbingRobot
from robustjump.climbing.scenario import Scenario
from robustjump.core import checks, integrate
from robustjump.routes.config import Field
from robustjump.routes.jump import JumpResult
from robustjump.routes.search import Route

__all__ = ["TraverseFrames", "traverse_frames"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class TraverseFrames:
    """Both ends of the bar at evenly spaced instants of a route.

    Attributes
    ----------
    t : ndarray, shape (k,)
        Time since the start of the route, s (damping after each catch not drawn).
    p1, p2 : ndarray, shape (k, 2)
        The pivot end and the other end (the pivot end is the one on the current peg while
        swinging, the one that let go while flying), m.
    phase : ndarray of str, shape (k,)
        ``"swing"`` or ``"flight"``.
    jump : ndarray of int, shape (k,)
        Index of the jump along the route.
    """

    t: FloatArray
    p1: FloatArray
    p2: FloatArray
    phase: NDArray[np.str_]
    jump: NDArray[np.int_]


def traverse_frames(field: Field, route: Route, results: dict[str, JumpResult],
                    scenario: Scenario, frame_dt: float = 0.1) -> TraverseFrames:
    """The bar's ends every ``frame_dt`` seconds along ``route`` (its plans from ``results``).

    Parameters
    ----------
    field : Field
    route : Route
    results : dict
        Jump results by key.
    scenario : Scenario
        The robot.
    frame_dt : float
        Time between frames, s.
    """
    checks.instance(field, "field", Field)
    checks.instance(route, "route", Route)
    checks.instance(scenario, "scenario", Scenario)
    t_all: list[float] = []
    p1s: list[FloatArray] = []
    p2s: list[FloatArray] = []
    phases: list[str] = []
    jumps: list[int] = []
    clock = 0.0
    for k, key in enumerate(route.keys):
        r = results[key]
        plan = r.robust if route.kind == "robust" else r.arbitrary
        assert plan is not None
        peg = field.pegs[route.pegs[k]]
        robot = ClimbingRobot.from_scenario(
            scenario.replace(jump={"peg_offset": list(r.offset), "catch_end": r.end}))
        u = np.asarray(plan.torque, float)
        d = plan.window_start_index + plan.window_steps // 2
        states = np.asarray(integrate.rollout(robot, plan.start, u[:d, None], plan.dt, 2))
        every = max(1, int(round(frame_dt / plan.dt)))
        for i in range(0, d + 1, every):
            th = states[i, 0]
            t_all.append(clock + i * plan.dt)
            p1s.append(peg.copy())
            p2s.append(peg + robot.length * np.array([np.cos(th), np.sin(th)]))
            phases.append("swing")
            jumps.append(k)
        clock += d * plan.dt
        th0, w0 = states[d]
        flight = float(r.catch.get("flight_time", 0.0))
        for tf in np.arange(0.0, flight + 1e-12, frame_dt):
            t_all.append(clock + float(tf))
            p1s.append(peg + robot.flight_end(th0, w0, tf, 1))
            p2s.append(peg + robot.flight_end(th0, w0, tf, 2))
            phases.append("flight")
            jumps.append(k)
        clock += flight
    return TraverseFrames(np.asarray(t_all), np.asarray(p1s), np.asarray(p2s),
                          np.asarray(phases), np.asarray(jumps, dtype=int))
