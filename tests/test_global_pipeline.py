"""The global mode inside the pipeline: summary entries, the full swing, Fig. 12, the text."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from robustjump.cli import main
from robustjump.climbing.autonominal import window_middle
from robustjump.climbing.catch import catch_distance
from robustjump.climbing.robot import ClimbingRobot
from robustjump.climbing.scenario import Scenario
from robustjump.core import integrate
from robustjump.errors import ConfigError
from robustjump.pipeline import run_pipeline
from robustjump.report import is_paper_scenario, render_report, write_outputs


@pytest.fixture(scope="module")
def paper_run():
    return run_pipeline(Scenario.paper(), preimage_resolution=60)


def _stay(robot: ClimbingRobot, start, torque, dt, i0, resolution=1e-3) -> float:
    """Continuous time in the preimage from control instant ``i0``, by an independent
    re-simulation (DOP853) sampled every ``resolution`` seconds."""
    sim = integrate.simulate(robot, start, torque, dt, dense=True)
    t = np.arange(i0 * dt, len(torque) * dt, resolution)
    x = np.asarray(sim.dense(t), float)
    x = x if x.shape[-1] == 2 else x.T
    inside = catch_distance(robot, x[:, 0], x[:, 1]).distance <= robot.catch_radius
    if not inside[0]:
        return 0.0
    out = np.nonzero(~inside)[0]
    return float((out[0] if out.size else len(t)) * resolution)


def test_summary_has_the_global_entries(paper_run):
    s = paper_run.to_dict()
    gb = s["global_bound"]
    assert set(gb) == {"steps", "seconds", "resolution", "where", "capped"}
    assert gb["capped"] is False
    assert gb["steps"] > 0 and gb["seconds"] == pytest.approx(gb["steps"] * 0.01)
    assert len(gb["resolution"]) == 2 and len(gb["where"]) == 2
    assert -math.pi <= gb["where"][0] < math.pi
    tr = s["trajectories"]
    assert set(tr["most_robust"]) <= set(tr["global"])
    assert set(tr["most_robust_full"]) - {"steer_error", "steered_steps"} <= set(
        tr["global_full"])
    # the window never claims more than the bound it is compared with
    assert s["global"]["window_steps"] <= gb["steps"]
    assert s["global"]["achieved_over_bound"] == pytest.approx(
        s["global"]["window_steps"] / gb["steps"], abs=1e-6)


def test_global_window_beats_the_box_local_one_on_the_paper_scenario(paper_run):
    tr = paper_run.to_dict()["trajectories"]
    t_global = tr["global_full"]["time_in_preimage_nonlinear"]
    assert t_global >= 0.6
    assert t_global > tr["non_convex"]["time_in_preimage_nonlinear"]
    assert t_global > tr["most_robust_full"]["time_in_preimage_nonlinear"]


def test_full_global_swing_is_confirmed_by_an_independent_resimulation(paper_run):
    robot = paper_run.robot
    plan = paper_run.plans["global_full"].plan
    sc = paper_run.scenario
    start = np.asarray(plan.start, float)
    # the swing starts at the scenario's start state (up to whole turns)
    turns = (start[0] - sc.start.state[0]) / (2 * math.pi)
    assert turns == pytest.approx(round(turns), abs=1e-12)
    assert start[1] == pytest.approx(sc.start.state[1], abs=1e-12)
    assert np.max(np.abs(plan.torque)) <= robot.torque_limit * (1 + 1e-12)
    stay = _stay(robot, start, plan.torque[:, 0], plan.dt, plan.window_start_index)
    measured = paper_run.metrics["global_full"].time_in_preimage_nonlinear
    assert stay == pytest.approx(measured, abs=2e-3)
    assert stay >= 0.6


def test_files_hold_fig12_and_the_global_rows(paper_run, tmp_path):
    write_outputs(paper_run, tmp_path)
    assert (tmp_path / "fig12_global.png").stat().st_size > 10_000
    report = (tmp_path / "report.md").read_text()
    assert "most robust jump anywhere" in report and "fig12_global.png" in report
    s = json.loads((tmp_path / "summary.json").read_text())
    assert "global" in s["trajectories"] and "global_full" in s["trajectories"]


def test_report_text_describes_the_scenario_that_ran(paper_run):
    assert is_paper_scenario(paper_run.scenario)
    text = render_report(paper_run)
    assert "0.26 s" in text and "lunar" in text
    other = Scenario.paper().replace(robot={"gravity": 1.7})
    assert not is_paper_scenario(other)
    assert is_paper_scenario(Scenario.paper().replace(planner={"seed": 3}))


def test_automatic_nominal_state_is_the_middle_of_the_global_window():
    sc = Scenario.paper().replace(robot={"gravity": 2.0},
                                  nominal={"theta0": "auto", "thetadot0": "auto"})
    run = run_pipeline(sc, preimage_resolution=40, non_convex=False)
    assert run.nominal_automatic and run.to_dict()["nominal"]["auto"] is True
    robot = run.robot
    margin = 2 * sc.region.obstacle_margin
    middle = window_middle(run.global_jump.window, robot, margin)
    assert np.allclose(run.nominal, middle, atol=1e-12)
    # well inside the preimage, at a control instant of the window near its middle
    assert catch_distance(robot, *run.nominal).distance < robot.catch_radius - margin
    states = run.global_jump.window.window.states
    n = run.global_jump.window.window.window_steps
    d = np.abs(np.mod(states[: n + 1, 0] - run.nominal[0] + np.pi, 2 * np.pi) - np.pi) + \
        np.abs(states[: n + 1, 1] - run.nominal[1])
    k = int(np.argmin(d))
    assert d[k] < 1e-9 and abs(k - n / 2) <= n / 4
    text = render_report(run)
    assert "0.26 s" not in text and "lunar" not in text and "(1.3, −3.2)" not in text
    assert "automatic" in text
    with pytest.raises(ConfigError, match="global mode"):
        run_pipeline(sc, preimage_resolution=40, global_mode=False)


def test_console_names_the_paper_only_on_its_scenario(tmp_path, capsys):
    cfg = tmp_path / "g.toml"
    cfg.write_text("[robot]\ngravity = 1.7\n")
    out = tmp_path / "o"
    assert main(["reproduce", "--config", str(cfg), "--out", str(out), "--quiet",
                 "--resolution", "40", "--no-non-convex", "--planner-time", "10"]) == 0
    text = capsys.readouterr().out
    assert "paper:" not in text and "0.26 s" not in text
    assert "global mode:" in text
    assert "lunar" not in (out / "report.md").read_text()


def test_tradeoff_windows_sample_long_windows_evenly():
    from robustjump.pipeline import tradeoff_windows

    assert tradeoff_windows(21) == list(range(1, 22))
    ks = tradeoff_windows(200, 40)
    assert ks[0] == 1 and ks[-1] == 200 and len(ks) == 40
    assert ks == sorted(set(ks))
    assert max(np.diff(ks)) <= 6


def test_full_most_robust_swing_is_replanned_when_steering_cannot_bend_the_swing(
        monkeypatch):
    """When the planned swing cannot be steered onto the window's first state, a swing is
    planned to that state instead, and the full plan is still verified."""
    import inspect

    import robustjump.climbing.planner as planner_mod
    from robustjump.climbing.steering import SteeringResult

    real = planner_mod.steer_arrival

    def failing_in_the_pipeline(robot, start, torque, dt, target, **kw):
        res = real(robot, start, torque, dt, target, **kw)
        if inspect.stack()[1].function == "run_pipeline":  # bending the swing onto x0
            return SteeringResult(res.torque, res.states, 0.5, res.iterations,
                                  res.steps_modified, False)
        return res

    monkeypatch.setattr(planner_mod, "steer_arrival", failing_in_the_pipeline)
    run = run_pipeline(Scenario.paper(), preimage_resolution=30, non_convex=False,
                       global_mode=False)
    assert run.checks.get("most_robust_full_replanned") is True
    full = run.plans["most_robust_full"]
    x0 = run.robust.most_robust.x0
    assert np.allclose(full.plan.states[full.plan.window_start_index], x0, atol=1e-6)
    assert full.metrics.time_in_preimage_nonlinear > 0.15


@pytest.mark.parametrize("turns", [-2, 1, 3])
def test_nominal_angle_is_wrapped_into_one_period(turns):
    from robustjump.climbing.preimage import nominal_state

    base = nominal_state(Scenario.paper())
    shifted = nominal_state(Scenario.paper().replace(nominal={"theta0": 1.3 + turns * 2 * math.pi}))
    assert -math.pi <= shifted[0] < math.pi
    assert shifted == pytest.approx(base, abs=1e-12)
