"""Randomized swing planner with exact arrival (robustjump.climbing.planner)."""

from __future__ import annotations

import math
import sys

import numpy as np
import pytest

from robustjump.climbing.planner import PlanResult, load_ompl, plan_swing, steer_arrival
from robustjump.climbing.preimage import nominal_state
from robustjump.climbing.robot import ClimbingRobot
from robustjump.climbing.scenario import Scenario
from robustjump.core.integrate import rollout
from robustjump.core.integrate import simulate as simulate_swing
from robustjump.errors import ConfigError, DependencyError, DimensionError, PlanningError

PAPER = Scenario.paper()
ROBOT = ClimbingRobot.from_scenario(PAPER)
#: Nominal detach state of the paper scenario (the epsilon = 0 curve at theta0 = 1.3).
NOMINAL = nominal_state(PAPER)


@pytest.fixture(scope="module")
def plan() -> PlanResult:
    return plan_swing(PAPER, seed=3)  # default target: the scenario's nominal state


def test_nominal_state_is_the_papers():
    assert NOMINAL == pytest.approx([1.3, -3.056], abs=1e-3)


def test_arrival_within_1e6_checked_by_an_independent_integrator(plan):
    traj = plan.trajectory
    assert plan.verified
    assert plan.arrival_error <= 1e-6
    assert np.max(np.abs(traj.detach_state - NOMINAL)) <= 1e-6
    # fixed-step RK4 (a different integrator) from the start under the planned torques
    n = traj.detach_index
    rk4 = rollout(ROBOT, traj.start[None], traj.torque[None, :n], traj.dt, substeps=20)[0]
    assert np.max(np.abs(rk4[-1] - NOMINAL)) <= 1e-6
    assert np.max(np.abs(rk4 - traj.states[: n + 1])) <= 1e-8
    assert np.array_equal(traj.start, PAPER.start.state)
    assert np.array_equal(plan.target, NOMINAL)


def test_torque_bounds_respected(plan):
    assert plan.max_abs_torque <= ROBOT.torque_limit
    assert np.max(np.abs(plan.trajectory.torque)) <= ROBOT.torque_limit


def test_trajectory_continues_with_the_last_torque_held(plan):
    traj = plan.trajectory
    n = traj.detach_index
    assert traj.n_steps == n + PAPER.synthesis.max_steps
    assert np.all(traj.torque[n:] == traj.torque[n - 1])
    tail = simulate_swing(ROBOT, traj.states[n], traj.torque[n:, 0], traj.dt).states
    assert np.array_equal(tail, traj.states[n:])


def test_same_seed_same_trajectory_other_seed_other_trajectory(plan):
    again = plan_swing(PAPER, seed=3, target=NOMINAL)
    assert again.trajectory == plan.trajectory
    from_config = plan_swing(PAPER.replace(planner={"seed": 3}))  # seed=None: planner.seed
    assert from_config.seed == 3 and from_config.trajectory == plan.trajectory
    other = plan_swing(PAPER, seed=4, target=NOMINAL)
    assert other.trajectory != plan.trajectory
    assert other.verified


def test_plan_result_round_trip_and_summary(plan):
    back = PlanResult.from_dict(plan.to_dict())
    assert back.trajectory == plan.trajectory
    assert back.summary() == plan.summary()
    assert plan.summary()["n_steps"] == plan.trajectory.detach_index
    assert plan.trajectory.metadata["seed"] == 3


def test_kpiece1_plans_too():
    res = plan_swing(PAPER, seed=1, algorithm="KPIECE1", target=NOMINAL)
    assert res.algorithm == "KPIECE1" and res.verified


def test_sst_plans_or_says_the_bindings_lack_it():
    try:
        res = plan_swing(PAPER, seed=1, algorithm="SST", time_limit=2.0, target=NOMINAL)
    except DependencyError as err:
        assert "SST" in str(err) and "pip install" in str(err)
    else:
        assert res.verified


@pytest.mark.parametrize("torque_limit", [1e4, 1e6])
def test_a_huge_torque_limit_still_plans(torque_limit):
    """Torques that leave the rate bounds in one hold are not sampled: with 1e6 N m almost
    every sample used to, and the search ended without a path."""
    strong = PAPER.replace(robot={"torque_limit": torque_limit})
    res = plan_swing(strong, seed=0)
    assert res.verified and res.arrival_error <= 1e-6
    traj = res.trajectory
    n = traj.detach_index
    rk4 = rollout(ClimbingRobot.from_scenario(strong), traj.start[None], traj.torque[None, :n],
                  traj.dt, substeps=20)[0]
    gap = rk4[-1] - NOMINAL
    gap[0] = math.remainder(gap[0], 2 * math.pi)  # the swing may arrive turns away
    assert np.max(np.abs(gap)) <= 1e-6
    assert np.max(np.abs(traj.torque)) <= torque_limit


def test_unreachable_nominal_reports_closest_approach():
    weak = PAPER.replace(robot={"torque_limit": 0.05})
    with pytest.raises(PlanningError, match="closest approach") as info:
        plan_swing(weak, seed=0, time_limit=0.3, target=NOMINAL)
    err = info.value
    assert err.closest_state.shape == (2,)
    assert err.closest_distance > 1.0  # outside the goal ellipse
    # with |tau| <= 0.05 the swing cannot climb far from the hanging position
    assert err.closest_state[0] < 0.0


def test_missing_ompl_raises_dependency_error(monkeypatch):
    monkeypatch.setitem(sys.modules, "ompl", None)
    with pytest.raises(DependencyError, match="pip install ompl"):
        load_ompl()
    with pytest.raises(DependencyError, match="pip install ompl"):
        plan_swing(PAPER, seed=0, target=NOMINAL)


def test_bad_arguments():
    with pytest.raises(ConfigError, match="thetadot_limit"):
        plan_swing(PAPER, target=(1.3, -30.0))
    with pytest.raises(DimensionError, match="target must have shape"):
        plan_swing(PAPER, target=(1.3, -3.0, 0.0))
    with pytest.raises(ConfigError, match="algorithm must be one of"):
        plan_swing(PAPER, algorithm="PRM", target=NOMINAL)
    with pytest.raises(ConfigError, match="seed must be an integer"):
        plan_swing(PAPER, seed=-1, target=NOMINAL)
    with pytest.raises(ConfigError, match="time_limit"):
        plan_swing(PAPER, time_limit=0.0, target=NOMINAL)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"algorithm": "PRM"}, "planner.algorithm"),
        ({"time_limit": -1.0}, "planner.time_limit"),
        ({"goal_tolerance": [0.05, 0.0]}, "planner.goal_tolerance"),
        ({"goal_tolerance": [0.05]}, "planner.goal_tolerance"),
        ({"goal_tolerance": [1e-12, 0.2]}, "planner.goal_tolerance must be at least 1e-06"),
        ({"goal_tolerance": [0.05, 9e-7]}, "planner.goal_tolerance must be at least 1e-06"),
        ({"seed": -2}, "planner.seed"),
        ({"control_steps": [5, 2]}, "planner.control_steps"),
        ({"control_steps": [0, 2]}, r"planner.control_steps\[0\]"),
        ({"substeps": 0}, "planner.substeps"),
        ({"steer_steps": 1.5}, "planner.steer_steps"),
        ({"max_duration": -1.0}, "planner.max_duration"),
        ({"reach_grid": [180, 1.5]}, "planner.reach_grid"),
        ({"reach_hold_steps": 1.5}, "planner.reach_hold_steps"),
    ],
)
def test_planner_section_is_validated(change, message):
    with pytest.raises(ConfigError, match=message):
        PAPER.replace(planner=change)


# --------------------------------------------------------------------------- steering
def test_steering_reaches_a_target_with_active_torque_bounds():
    # A swing of 1.5 s at the torque limit for half of it; ask for a nearby final state.
    n, dt = 150, 0.01
    u = np.where(np.arange(n) < 75, ROBOT.torque_limit, 1.0)
    free_end = simulate_swing(ROBOT, (-math.pi / 2, 0.0), u, dt).states[-1]
    target = free_end + np.array([0.03, -0.1])
    res = steer_arrival(ROBOT, (-math.pi / 2, 0.0), u, dt, target, steer_steps=20)
    assert res.converged and res.error <= 1e-6
    assert np.max(np.abs(res.torque)) <= ROBOT.torque_limit
    check = simulate_swing(ROBOT, (-math.pi / 2, 0.0), res.torque, dt).states[-1]
    assert np.max(np.abs(check - target)) <= 1e-6
    assert np.array_equal(res.torque[:75], u[:75])  # the early (saturated) steps untouched


def test_steering_reports_failure_for_an_unreachable_target():
    n, dt = 50, 0.01
    u = np.zeros(n)
    res = steer_arrival(ROBOT, (-math.pi / 2, 0.0), u, dt, (1.0, 0.0), steer_steps=10)
    assert not res.converged
    assert res.error > 0.1
    assert np.max(np.abs(res.torque)) <= ROBOT.torque_limit
    assert res.steps_modified == n  # it tried every torque before giving up


def test_progress_callback_receives_each_stage():
    stages: list[str] = []
    plan_swing(PAPER, seed=2, target=NOMINAL, progress=stages.append)
    assert stages == ["searching", "steering", "verifying"]


# --------------------------------------------------------------------------- Figure 4
def test_figure4_draws_the_stay_inside_the_preimage(plan):
    import matplotlib.pyplot as plt

    from robustjump.climbing.preimage import in_preimage
    from robustjump.core.timing import time_in_goal as time_in_preimage
    from robustjump.plots.swing import plot_arbitrary
    from robustjump.views import swing_view

    stay = time_in_preimage(ROBOT, plan.trajectory)
    assert 0.0 < stay.duration < 1.0 and not stay.truncated
    drawn = plot_arbitrary(swing_view(ROBOT, plan.trajectory, stay=stay, resolution=41))
    inside = np.asarray(drawn["inside"].get_xydata())
    assert np.all(in_preimage(ROBOT, inside[1:-1, 0], inside[1:-1, 1]))
    assert f"{stay.duration:.3f} s" in drawn["annotation"].get_text()
    star = np.asarray(drawn["detach"].get_xydata())[0]
    assert np.allclose(star, NOMINAL, atol=1e-6)
    plt.close(drawn["ax"].figure)


# --------------------------------------------------------------------------- command
def test_plan_command_writes_trajectory_and_figure(tmp_path, capsys):
    from robustjump.cli import main
    from robustjump.core.plan import Plan

    out = tmp_path / "out"
    assert main(["plan", "--seed", "3", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "RRT (seed 3)" in text and "stays in the goal preimage for" in text
    traj = Plan.load(out / "arbitrary.json")
    assert Plan.from_csv(out / "arbitrary.csv") == traj
    assert np.max(np.abs(traj.detach_state - NOMINAL)) <= 1e-6
    stay = traj.metadata["time_in_preimage"]
    assert f"{stay['duration']:.4f} s" in text
    assert traj.metadata["plan"]["seed"] == 3
    assert (out / "fig4_arbitrary.png").stat().st_size > 10_000


def test_plan_command_failure_leaves_no_files(tmp_path, capsys):
    from robustjump.cli import main

    cfg = tmp_path / "weak.toml"
    cfg.write_text("[robot]\ntorque_limit = 0.05\n[planner]\ntime_limit = 0.2\n")
    out = tmp_path / "out"
    assert main(["plan", "--config", str(cfg), "--out", str(out)]) == 3
    assert "closest approach" in capsys.readouterr().err
    assert not out.exists()


def test_plan_command_planner_time_and_its_alias(tmp_path, capsys):
    from robustjump.cli import main
    from robustjump.core.plan import Plan

    cfg = tmp_path / "g35.toml"
    cfg.write_text("[robot]\ngravity = 3.5\n")
    for flag in ("--planner-time", "--time-limit"):
        out = tmp_path / flag.strip("-")
        assert main(["plan", "--config", str(cfg), flag, "2", "--out", str(out)]) == 0
        text = capsys.readouterr().out
        assert "turn(s) over the top" in text
        traj = Plan.load(out / "arbitrary.json")
        target = nominal_state(Scenario.from_toml(cfg))
        assert np.max(np.abs(traj.detach_state - target)) <= 1e-6
        assert traj.metadata["turns"] != 0
        assert traj.metadata["plan"]["reachability"]["status"] == "reachable"
    assert main(["plan", "--planner-time", "0", "--out", str(tmp_path / "x")]) == 2
    assert "--planner-time must be > 0" in capsys.readouterr().err


def test_plan_command_refuses_a_proven_unreachable_state(tmp_path, capsys):
    from robustjump.cli import main

    cfg = tmp_path / "weak.toml"
    cfg.write_text("[robot]\ntorque_limit = 0.05\n")
    assert main(["plan", "--config", str(cfg), "--out", str(tmp_path / "out")]) == 3
    err = capsys.readouterr().err
    assert "unreachable: the detach state" in err and "0.05 N m" in err
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("theta", [-np.pi / 2 + 6 * np.pi, -np.pi / 2 - 10 * np.pi, 1e6])
def test_a_start_whole_turns_away_is_planned_from_its_equivalent_angle(theta):
    """The start angle counts modulo 2 pi: the plan starts 2 pi turns below it."""
    res = plan_swing(PAPER.replace(start={"state": [theta, 0.0]}), seed=3)
    traj = res.trajectory
    assert res.verified
    assert np.max(np.abs(traj.detach_state - NOMINAL)) <= 1e-6
    x0 = traj.states[0]
    assert x0[0] == pytest.approx(theta - 2 * np.pi * res.turns, abs=1e-6)
    assert abs(x0[0]) < 4 * np.pi and x0[1] == 0.0
    assert traj.metadata["turns"] == res.turns
