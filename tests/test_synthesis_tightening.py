"""``[synthesis] headroom`` and ``margin``: every plan of ``reproduce`` keeps them."""

from __future__ import annotations

import numpy as np
import pytest

from robustjump import Scenario
from robustjump.climbing.noiserobust import synthesis_scenario, tightened_scenario
from robustjump.climbing.robot import ClimbingRobot
from robustjump.errors import ConfigError
from robustjump.pipeline import run_pipeline

H, MU = 1.0, 0.01


@pytest.fixture(scope="module")
def tight_run():
    sc = Scenario.paper().replace(synthesis={"headroom": H, "margin": MU})
    return sc, run_pipeline(sc, preimage_resolution=30, global_mode=False)


def test_untightened_scenario_is_synthesised_as_it_is():
    sc = Scenario.paper()
    assert synthesis_scenario(sc) is sc


def test_synthesis_scenario_moves_the_tightening_into_the_robot():
    sc = Scenario.paper().replace(synthesis={"headroom": 0.5, "margin": 0.02})
    syn = synthesis_scenario(sc)
    assert syn.robot.torque_limit == pytest.approx(sc.robot.torque_limit - 0.5)
    assert syn.jump.catch_radius == pytest.approx(sc.jump.catch_radius - 0.02)
    assert syn.synthesis.headroom == 0.0 and syn.synthesis.margin == 0.0
    assert syn == tightened_scenario(sc.replace(synthesis={"headroom": 0, "margin": 0}),
                                     0.5, 0.02)


@pytest.mark.parametrize("section, message", [
    ({"headroom": 5.0}, "synthesis.headroom"),
    ({"headroom": 7.5}, "synthesis.headroom"),
    ({"headroom": -0.1}, "synthesis.headroom"),
    ({"margin": 0.1}, "synthesis.margin"),
    ({"margin": 0.099}, "synthesis.margin"),  # with nonconvex.margin = 0.002
    ({"margin": float("nan")}, "synthesis.margin"),
])
def test_impossible_tightenings_are_refused_by_name(section, message):
    with pytest.raises(ConfigError, match=message):
        Scenario.paper().replace(synthesis=section)


def test_every_plan_keeps_the_headroom(tight_run):
    sc, run = tight_run
    for name, ev in run.plans.items():
        assert ev.plan.max_abs_torque() <= sc.robot.torque_limit - H + 1e-9, name


def test_windows_keep_the_margin_on_the_true_robot(tight_run):
    sc, run = tight_run
    robot = ClimbingRobot.from_scenario(sc)
    assert run.robot.torque_limit == sc.robot.torque_limit  # measured on the true robot
    for name, slack in (("non_convex", 1e-9), ("most_robust", MU / 2)):
        p = run.plans[name].plan.resimulated(robot)
        i0, n = p.window_start_index, p.window_steps
        assert n > 0
        margin = robot.goal_margin(p.states[i0:i0 + n + 1])
        assert np.max(margin) <= -MU + slack, name


def test_recorded_scenario_holds_the_tightening(tight_run):
    _, run = tight_run
    assert run.scenario.synthesis.headroom == H
    assert run.scenario.synthesis.margin == MU


@pytest.mark.parametrize("argv, named", [
    (["--headroom", "nan"], "--headroom"),
    (["--margin", "-0.01"], "--margin"),
    (["--headroom", "9"], "synthesis.headroom"),
    (["--margin", "0.2"], "synthesis.margin"),
    (["--system", "throw", "--headroom", "1"], "--headroom"),
])
def test_reproduce_refuses_bad_tightenings_before_computing(argv, named, tmp_path, capsys):
    from robustjump.cli import main

    out = tmp_path / "out"
    assert main(["reproduce", "--out", str(out), "--quiet", *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and named in err[0]
    assert not out.exists()



def test_report_says_what_the_plans_keep(tight_run):
    from robustjump.report import render_report

    _, run = tight_run
    text = render_report(run)
    assert "torque headroom h = 1 N·m" in text and "catch margin μ = 0.01 m" in text
    assert "torque headroom" not in render_report(run.__class__(**{
        **{f: getattr(run, f) for f in run.__dataclass_fields__},
        "scenario": Scenario.paper()}))
