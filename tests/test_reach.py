"""Reachability before planning, and swings over the top (robustjump.climbing.reach)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from robustjump.climbing import planner
from robustjump.climbing.planner import plan_swing
from robustjump.climbing.preimage import nominal_state
from robustjump.climbing.reach import (
    Reachability,
    decide_reachability,
    direct_window,
    energy_proof,
    reachability,
)
from robustjump.climbing.robot import ClimbingRobot
from robustjump.climbing.scenario import Scenario
from robustjump.core.integrate import rollout, simulate
from robustjump.errors import (
    ConfigError,
    PlanningError,
    UnreachableError,
    UnreachableStateError,
)

PAPER = Scenario.paper()
TWO_PI = 2 * math.pi


def _scenario(g=1.62, tau=5.0, peg=(2.0, -2.0), end=2, theta0=1.3, hint=-3.2, **planner_keys):
    return PAPER.replace(
        robot={"gravity": g, "torque_limit": tau},
        jump={"peg_offset": list(peg), "catch_end": end},
        nominal={"theta0": theta0, "thetadot0_hint": hint},
        planner=planner_keys,
    )


def _energy(robot, x):
    return 0.5 * robot.inertia * x[1] ** 2 + robot.mass * robot.gravity * robot.length * math.sin(
        x[0])


def _check_plan(scenario, res):
    """Arrival at the target, torque bounds and an independent fixed-step re-simulation."""
    robot = ClimbingRobot.from_scenario(scenario)
    traj = res.trajectory
    target = nominal_state(scenario)
    assert res.verified
    assert np.max(np.abs(traj.detach_state - target)) <= 1e-6
    assert np.max(np.abs(traj.torque)) <= robot.torque_limit * (1 + 1e-12)
    # the plan starts at the physical start state, shifted by whole turns
    shift = np.array([TWO_PI * res.turns, 0.0])
    assert np.allclose(traj.start + shift, scenario.start.state, atol=1e-12)
    assert traj.metadata["turns"] == res.turns
    n = traj.detach_index
    rk4 = rollout(robot, traj.start[None], traj.torque[None, :n], traj.dt, substeps=20)[0]
    assert np.max(np.abs(rk4[-1] - target)) <= 1e-6
    assert np.max(np.abs(rk4[:, 1])) < scenario.planner.thetadot_limit + 0.5
    # the same physical swing from the unshifted start ends at the target plus the turns
    again = simulate(robot, scenario.start.state, traj.torque[:n, 0], traj.dt).states[-1]
    assert np.max(np.abs(again - shift - target)) <= 1e-6


# --------------------------------------------------------------------------- the cases
#: Cases the planner used to refuse with "RRT did not reach the nominal state": the detach
#: state is reachable only after a turn over the top.
OVER_THE_TOP = [
    _scenario(g=3.5),
    _scenario(g=4.5),
    _scenario(g=6.0),
    _scenario(g=8.0),
    _scenario(g=9.81, end=1, theta0=1.0),
]


@pytest.mark.parametrize("scenario", OVER_THE_TOP, ids=["g3.5", "g4.5", "g6", "g8", "earth-end1"])
def test_detach_states_over_the_top_now_plan(scenario):
    robot = ClimbingRobot.from_scenario(scenario)
    target = nominal_state(scenario)
    # no swing that stays below the top can be this fast here: E exceeds the top's m g L
    top = robot.mass * robot.gravity * robot.length
    assert _energy(robot, target) > top
    res = plan_swing(scenario)
    _check_plan(scenario, res)
    assert res.reachability.status == "reachable"


def test_embedded_plan_keeps_to_the_direct_window():
    res = plan_swing(PAPER)
    assert res.turns == 0 and res.source == "search"
    assert res.reachability.reachable and res.reachability.turns == 0
    lo, hi = direct_window(PAPER.start.state, nominal_state(PAPER))
    states = res.trajectory.states[: res.trajectory.detach_index + 1]
    assert lo <= states[:, 0].min() and states[:, 0].max() <= hi
    assert np.array_equal(res.trajectory.start, PAPER.start.state)


# --------------------------------------------------------------------------- sweep
SWEEP = [
    dict(g=1.0, tau=2.0, theta0=1.3),
    dict(g=2.5, tau=15.0, end=1, theta0=1.0),
    dict(g=5.0, tau=8.0, peg=(-2.0, -2.0), theta0=1.84, hint=3.2),
    dict(g=7.0, tau=4.0, peg=(-2.0, -1.0), end=1, theta0=2.2, hint=4.0),
    dict(g=9.81, tau=6.0),
    dict(g=1.62, tau=5.0, end=1, theta0=-0.5, hint=3.0),
    dict(g=2.0, tau=2.0, peg=(-2.5, -2.5), end=1, theta0=2.0, hint=3.0),
    dict(g=10.0, tau=12.0, peg=(1.5, 1.0), theta0=1.0, hint=-5.0),  # no detach rate catches
    dict(g=4.0, tau=2.0, peg=(2.5, -1.0), theta0=0.6, hint=-3.0),  # no detach rate catches
    dict(g=1.62, tau=0.05),  # too weak: proven unreachable
    dict(g=6.0, tau=3.0, max_duration=0.5),  # too short a horizon: proven unreachable
]


def _outcome(case):
    scenario = _scenario(**case)
    try:
        nominal_state(scenario)
    except UnreachableError as err:
        assert "reaches peg B" in str(err) and "closest approach" in str(err)
        return "no detach state", None
    try:
        res = plan_swing(scenario, time_limit=1.0)
    except UnreachableStateError as err:
        assert str(err).startswith("unreachable: ")
        return "unreachable", err
    _check_plan(scenario, res)
    return "planned", res


def test_sweep_every_case_plans_or_is_refused_with_a_reason():
    outcomes = [_outcome(case) for case in SWEEP]
    kinds = [k for k, _ in outcomes]
    assert kinds == ["planned"] * 7 + ["no detach state"] * 2 + ["unreachable"] * 2
    assert any(res.turns != 0 for k, res in outcomes if k == "planned")
    # the unreachable ones really are: the energy bound the proof quotes, re-derived here
    for case, (kind, err) in zip(SWEEP, outcomes, strict=True):
        if kind != "unreachable":
            continue
        scenario = _scenario(**case)
        robot = ClimbingRobot.from_scenario(scenario)
        xs, xt = np.asarray(scenario.start.state), nominal_state(scenario)
        T, tau = scenario.planner.max_duration, robot.torque_limit
        floor = robot.mass * robot.gravity * robot.length
        gap = abs(math.sqrt(_energy(robot, xt) + floor) - math.sqrt(_energy(robot, xs) + floor))
        assert gap > tau * T / math.sqrt(2 * robot.inertia)
        assert err.closest_distance > 1.0 and err.closest_state.shape == (2,)


@pytest.mark.parametrize("case", SWEEP[:7], ids=[f"sweep{i}" for i in range(7)])
def test_the_witness_plans_when_the_search_finds_nothing(case, monkeypatch):
    scenario = _scenario(**case)

    def nothing(*args, **kwargs):
        return np.zeros(0), np.zeros(0, int), "Timeout", False, 0.0

    monkeypatch.setattr(planner, "_search", nothing)
    res = plan_swing(scenario)
    assert res.source == "witness"
    # the search starts from the start angle brought within half a turn of the target
    wound = round((scenario.start.state[0] - res.reachability.start[0]) / (2 * math.pi))
    assert res.reachability.start[0] == pytest.approx(
        scenario.start.state[0] - 2 * math.pi * wound, abs=1e-12)
    assert abs(res.reachability.start[0] - res.reachability.target[0]) <= math.pi + 1e-12
    assert res.turns == res.reachability.turns + wound
    _check_plan(scenario, res)


# --------------------------------------------------------------------------- the proof
def test_the_energy_bounds_hold_along_random_swings():
    """The inequalities behind "unreachable" hold on simulated swings (random and pumping)."""
    rng = np.random.default_rng(5)
    for g, tau in ((1.62, 0.3), (9.81, 5.0), (3.0, 12.0)):
        robot = ClimbingRobot.from_scenario(_scenario(g=g, tau=tau))
        floor = robot.mass * robot.gravity * robot.length
        for trial in range(4):
            n, dt = 400, 0.01
            if trial == 0:  # pumping: torque along the motion
                x, states = np.array([-math.pi / 2, 0.0]), []
                u = np.zeros(n)
                for i in range(n):
                    u[i] = tau if x[1] >= 0 else -tau
                    x = simulate(robot, x, u[i:i + 1], dt).states[-1]
                    states.append(x)
                states = np.vstack([[-math.pi / 2, 0.0], states])
            else:
                u = rng.uniform(-tau, tau, n)
                states = simulate(robot, (-math.pi / 2, 0.0), u, dt).states
            t = np.arange(n + 1) * dt
            E = np.array([_energy(robot, s) for s in states])
            rate = np.abs(states[:, 1]).max()
            assert np.all(np.abs(E - E[0]) <= tau * rate * t + 1e-9)
            root = np.sqrt(np.maximum(E + floor, 0.0))
            assert np.all(np.abs(root - root[0]) <= tau * t / math.sqrt(2 * robot.inertia) + 1e-9)


def test_energy_proof_reasons_and_silence():
    robot = ClimbingRobot.from_scenario(PAPER)
    start, target = PAPER.start.state, nominal_state(PAPER)
    assert energy_proof(robot, start, target, horizon=20.0, thetadot_limit=10.0) is None
    fast = energy_proof(robot, start, (1.3, -10.5), horizon=20.0, thetadot_limit=10.0)
    assert "thetadot_limit = 10" in fast and "10.5" in fast
    short = energy_proof(robot, start, target, horizon=0.05, thetadot_limit=10.0)
    assert "planner.max_duration = 0.05 s" in short and "J" in short
    weak = ClimbingRobot.from_scenario(PAPER.replace(robot={"torque_limit": 0.05}))
    text = energy_proof(weak, start, target, horizon=20.0, thetadot_limit=10.0)
    assert "sqrt(E + m g L)" in text and "0.05 N m" in text


def test_unreachable_targets_are_refused_with_the_proof():
    weak = PAPER.replace(robot={"torque_limit": 0.05})
    with pytest.raises(UnreachableStateError, match=r"^unreachable: .*0\.7071") as info:
        plan_swing(weak, time_limit=0.2)
    assert isinstance(info.value, UnreachableError) and isinstance(info.value, PlanningError)
    short = PAPER.replace(planner={"max_duration": 0.5})
    with pytest.raises(UnreachableError, match=r"^unreachable: .*max_duration = 0.5 s"):
        plan_swing(short)


def test_no_path_and_no_witness_says_what_to_try(monkeypatch):
    # 0.5 N m from rest: not proven unreachable, and the grid search finds no witness
    scenario = PAPER.replace(robot={"torque_limit": 0.5})
    reach = reachability(scenario)
    assert reach.status == "undecided" and reach.closest_distance > 1.0
    assert "grid search reached" in reach.reason
    with pytest.raises(PlanningError, match=r"^the planner found no path in [0-9.]+ s: ") as info:
        plan_swing(scenario, time_limit=0.3)
    text = str(info.value)
    assert "closest approach" in text and "reachability undecided" in text
    assert "try --planner-time, planner.algorithm or planner.max_duration" in text
    assert not isinstance(info.value, UnreachableError)
    assert info.value.closest_state.shape == (2,)


def test_a_peg_no_detach_state_catches_is_a_typed_error():
    far = PAPER.replace(jump={"peg_offset": [8.0, -2.0]})
    with pytest.raises(UnreachableError, match=r"no detach rate .* reaches peg B"):
        plan_swing(far)
    with pytest.raises(UnreachableError, match="reaches peg B"):
        reachability(far)


# --------------------------------------------------------------------------- the record
def test_witness_re_simulates_to_the_target_and_the_record_round_trips(tmp_path):
    scenario = OVER_THE_TOP[0]
    robot = ClimbingRobot.from_scenario(scenario)
    target = nominal_state(scenario)
    reach = reachability(scenario)
    assert reach.status == "reachable" and reach.turns != 0
    assert np.max(np.abs(reach.witness_torque)) <= robot.torque_limit
    end = simulate(robot, scenario.start.state, reach.witness_torque, scenario.synthesis.dt)
    d = end.states[-1] - target - [TWO_PI * reach.turns, 0.0]
    tol = scenario.planner.goal_tolerance
    assert math.hypot(d[0] / tol[0], d[1] / tol[1]) <= 1.0
    assert reach.witness_torque.size * scenario.synthesis.dt <= scenario.planner.max_duration
    assert np.max(np.abs(end.states[:, 1])) < scenario.planner.thetadot_limit
    back = Reachability.load(reach.save(tmp_path / "reach.json"))
    assert back.to_dict() == reach.to_dict()
    assert back.summary()["witness_steps"] == reach.witness_torque.size
    # deterministic
    again = reachability(scenario)
    assert np.array_equal(again.witness_torque, reach.witness_torque)


def test_decide_reachability_takes_angles_modulo_two_pi():
    robot = ClimbingRobot.from_scenario(PAPER)
    target = nominal_state(PAPER)
    a = decide_reachability(robot, PAPER.start.state, target, 0.01, PAPER.planner,
                            prefer_direct=False)
    b = decide_reachability(robot, PAPER.start.state, target + [TWO_PI, 0.0], 0.01,
                            PAPER.planner, prefer_direct=False)
    assert a.status == b.status == "reachable"
    assert np.array_equal(a.witness_torque, b.witness_torque)
    assert b.turns == a.turns - 1


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"max_duration": 0.0}, "planner.max_duration"),
        ({"reach_grid": [180]}, "planner.reach_grid"),
        ({"reach_grid": [2, 200]}, r"planner.reach_grid\[0\]"),
        ({"reach_hold_steps": 0}, "planner.reach_hold_steps"),
    ],
)
def test_new_planner_keys_are_validated(change, message):
    with pytest.raises(ConfigError, match=message):
        PAPER.replace(planner=change)
