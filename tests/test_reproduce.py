"""End to end: ``robustjump reproduce`` on the embedded paper scenario."""

import json

import numpy as np
import pytest

from robustjump import Scenario
from robustjump.cli import main
from robustjump.core.io import staged_output
from robustjump.measure import linear_time_in_set
from robustjump.pipeline import STEPS, run_pipeline
from robustjump.report import write_outputs

FIGURES = [
    "fig3_preimage.png",
    "fig4_arbitrary.png",
    "fig5_most_robust.png",
    "fig6_linear_vs_nonlinear.png",
    "fig7_full_trajectories.png",
    "fig8_most_precise.png",
    "fig9_tradeoff.png",
    "fig11_non_convex.png",
    "jump.gif",
]
TRAJ_KEYS = {
    "dt", "start", "torque", "window_start_index", "window_steps",
    "time_in_subset_linear", "time_in_subset_nonlinear", "time_in_preimage_nonlinear",
}


@pytest.fixture(scope="module")
def pipeline():
    return run_pipeline(Scenario.paper(), preimage_resolution=80)


@pytest.fixture(scope="module")
def written(pipeline, tmp_path_factory):
    out = tmp_path_factory.mktemp("results")
    with staged_output(out) as stage:
        write_outputs(pipeline, stage)
    return out


def test_every_file_is_written(written):
    for name in FIGURES + ["summary.json", "report.md", "timings.json"]:
        path = written / name
        assert path.is_file() and path.stat().st_size > 0, name


def test_summary_schema(written):
    s = json.loads((written / "summary.json").read_text())
    assert Scenario.from_dict(s["scenario"]) == Scenario.paper()
    assert set(s["nominal"]) == {"theta0", "thetadot0", "auto"}
    assert s["nominal"]["auto"] is False
    assert s["nominal"]["thetadot0"] == pytest.approx(-3.056, abs=2e-3)
    F, g = np.array(s["convex_subset"]["F"]), np.array(s["convex_subset"]["g"])
    x = np.array([s["nominal"]["theta0"], s["nominal"]["thetadot0"]])
    assert np.all(F @ x <= g)
    tr = s["trajectories"]
    assert {"arbitrary", "most_robust", "most_robust_full", "most_precise", "non_convex",
            "global", "global_full"} <= set(tr)
    for name, entry in tr.items():
        assert TRAJ_KEYS <= set(entry), name
    assert tr["arbitrary"]["window_steps"] == 0
    assert set(s["tradeoff"]) == {"window", "min_input_norm", "min_gamma"}
    assert len(s["tradeoff"]["window"]) == tr["most_robust"]["window_steps"]
    assert s["robustjump_version"]


def test_targets_on_the_paper_scenario(pipeline):
    tr = pipeline.summary["trajectories"]
    arb = tr["arbitrary"]["time_in_preimage_nonlinear"]
    full = tr["most_robust_full"]["time_in_preimage_nonlinear"]
    assert arb > 0
    assert full >= 2 * arb
    # the full swing passes through the window start x0 of the robust window
    x0 = np.array(tr["most_robust"]["start"])
    rec = pipeline.plans["most_robust_full"].plan
    states = pipeline.curves["most_robust_full"].nonlinear
    assert np.max(np.abs(states[rec.window_start_index] - x0)) < 1e-6
    assert np.max(np.abs(rec.torque)) <= Scenario.paper().robot.torque_limit + 1e-12
    # non-convex synthesis: longer than the convex window and close to the grid bound
    nc = pipeline.summary["non_convex"]
    t_nc = tr["non_convex"]["time_in_preimage_nonlinear"]
    assert t_nc > tr["most_robust"]["time_in_preimage_nonlinear"]
    assert nc["window_steps"] <= nc["viability_bound_steps"]
    assert nc["achieved_over_bound"] >= 0.9


def test_two_runs_give_identical_summaries(pipeline):
    again = run_pipeline(Scenario.paper(), preimage_resolution=80)
    a = json.dumps(pipeline.summary, sort_keys=True)
    b = json.dumps(again.summary, sort_keys=True)
    assert a == b


def test_report_puts_paper_beside_ours(written):
    text = (written / "report.md").read_text()
    assert "| arbitrary (planner) trajectory: time in the goal preimage | 0.1 s |" in text
    assert "0.26 s" in text
    assert "Where and why the numbers differ" in text


def test_linear_time_in_set_closed_form():
    """A double integrator at constant speed 1 through the strip 0 <= x <= 0.5."""

    class Csys:
        A = np.array([[0.0, 1.0], [0.0, 0.0]])
        B = np.array([[0.0], [0.0]])
        c = np.zeros(2)

    def member(x):
        return (x[:, 0] >= 0.0) & (x[:, 0] <= 0.5)

    dur, t, states = linear_time_in_set(Csys, [0.0, 1.0], np.zeros(100), 0.01, 20, member)
    assert dur == pytest.approx(0.5, abs=1e-4)
    assert states[-1, 0] == pytest.approx(1.0)
    dur, *_ = linear_time_in_set(Csys, [0.0, 1.0], np.zeros(100), 0.01, 60, member)
    assert dur == 0.0


def test_failed_step_leaves_existing_folder_untouched(tmp_path, monkeypatch, capsys):
    out = tmp_path / "results"
    out.mkdir()
    (out / "summary.json").write_text("old")

    def broken(*_a, **_k):
        raise ValueError("synthetic failure")

    import robustjump.core.subset

    monkeypatch.setattr(robustjump.core.subset, "convex_subset", broken)
    status = main(["reproduce", "--out", str(out), "--resolution", "40", "--quiet"])
    err = capsys.readouterr().err
    assert status == 1  # an internal failure, not bad input
    assert err.count("\n") == 1 and "convex subset" in err and "synthetic failure" in err
    assert (out / "summary.json").read_text() == "old"
    assert sorted(p.name for p in out.iterdir()) == ["summary.json"]
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".results")]


def test_bad_config_is_one_line(tmp_path, capsys):
    cfg = tmp_path / "bad.toml"
    cfg.write_text("[robot]\nlength = -1.0\n")
    assert main(["reproduce", "--config", str(cfg), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "robot.length" in err
    assert not (tmp_path / "o").exists()


def test_steps_are_named():
    assert len(STEPS) == 11 and STEPS[1].startswith("goal preimage")
    assert STEPS[9].startswith("most robust jump anywhere")


def test_outputs_are_drawn_without_computing(pipeline, tmp_path, monkeypatch):
    """write_outputs only draws: no simulation, no preimage grid, no catch distance."""
    import matplotlib.pyplot as plt

    import robustjump.climbing.preimage
    import robustjump.core.integrate
    import robustjump.core.timing
    import robustjump.views

    def forbidden(*_a, **_k):
        raise AssertionError("drawing must not compute")

    for module in (robustjump.climbing.preimage, robustjump.core.integrate,
                   robustjump.core.timing, robustjump.views):
        for name in ("simulate", "time_in_goal", "time_in_set",
                     "compute_preimage_grid", "catch_distance"):
            if hasattr(module, name):
                monkeypatch.setattr(module, name, forbidden)
    open_before = plt.get_fignums()
    written = write_outputs(pipeline, tmp_path)
    assert {p.name for p in written} >= set(FIGURES)
    assert plt.get_fignums() == open_before  # no pyplot figure left open (or made)


def test_no_module_selects_a_matplotlib_backend():
    import subprocess
    import sys

    code = (
        "import matplotlib; matplotlib.use('svg'); "
        "import robustjump.report, robustjump.plots.validation, robustjump.plots.animation, "
        "robustjump.cli, robustjump.commands.reproduce, robustjump.commands.plan, "
        "robustjump.commands.preimage, robustjump.commands.validate; "
        "print(matplotlib.get_backend())"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120, check=True)
    assert out.stdout.strip() == "svg"


def test_a_failed_planar_step_is_recorded_not_dropped(tmp_path, monkeypatch):
    import robustjump.core.planar
    from robustjump.errors import InfeasibleError
    from robustjump.pipeline import StepFailure

    def broken(*_a, **_k):
        raise InfeasibleError("synthetic planar failure", reason="no_one_step")

    monkeypatch.setattr(robustjump.core.planar, "robust_entry_sets", broken)
    result = run_pipeline(Scenario.paper(), preimage_resolution=30, non_convex=False)
    assert result.robust.entry_sets is None
    (failure,) = result.failures
    assert failure == result.robust.entry_failure
    assert failure.error == "InfeasibleError" and failure.message == "synthetic planar failure"
    assert failure.step == STEPS[4]
    assert StepFailure.from_dict(json.loads(json.dumps(failure.to_dict()))) == failure
    checks = result.to_dict()["checks"]
    assert "planar_most_robust_steps" not in checks
    assert checks["planar_entry_sets_failure"]["message"] == "synthetic planar failure"
    # the rest of the run is complete, and the failure reaches the files
    assert result.plans["most_robust"].plan.window_steps > 0
    write_outputs(result, tmp_path)
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["checks"]["planar_entry_sets_failure"]["error"] == "InfeasibleError"
    report = (tmp_path / "report.md").read_text()
    assert "## Parts that failed" in report and "synthetic planar failure" in report
    assert (tmp_path / "fig5_most_robust.png").stat().st_size > 0


def test_the_cli_notes_a_failed_planar_step(pipeline, tmp_path, monkeypatch, capsys):
    import dataclasses

    import robustjump.pipeline
    from robustjump.pipeline import StepFailure

    failure = StepFailure(STEPS[4], "planar entry sets", "InfeasibleError", "synthetic")
    failed = dataclasses.replace(pipeline, failures=(failure,))
    monkeypatch.setattr(robustjump.pipeline, "run_pipeline", lambda *_a, **_k: failed)
    out = tmp_path / "o"
    assert main(["reproduce", "--out", str(out), "--quiet"]) == 0
    text = capsys.readouterr().out
    assert "NOTE: planar entry sets (most robust window (Figs. 5, 6)) failed: " \
        "InfeasibleError: synthetic" in text
    assert "synthetic" in (out / "report.md").read_text()


def test_plan_records_round_trip(pipeline):
    from robustjump.measure import EvaluatedPlan, PlanMetrics

    for name, plan in pipeline.plans.items():
        back = PlanMetrics.from_dict(json.loads(json.dumps(plan.metrics.to_dict())))
        assert back.to_dict() == plan.metrics.to_dict(), name
        # the summary.json entry reads back into the same metrics
        entry = json.loads(json.dumps(plan.summary_entry()))
        assert PlanMetrics.from_dict(entry).to_dict() == plan.metrics.to_dict(), name
        assert plan.plan.label == name
        again = EvaluatedPlan.from_dict(json.loads(json.dumps(plan.to_dict())))
        assert again.plan == plan.plan, name
        np.testing.assert_array_equal(again.curves.nonlinear, plan.curves.nonlinear)
        np.testing.assert_array_equal(again.curves.linear, plan.curves.linear)


def test_step_results_round_trip(pipeline, tmp_path):
    from robustjump.pipeline import TradeoffStep

    t = pipeline.tradeoff
    assert TradeoffStep.from_dict(json.loads(json.dumps(t.to_dict()))) == t
    pipeline.save(tmp_path / "summary.json")
    assert json.loads((tmp_path / "summary.json").read_text()) == json.loads(
        json.dumps(pipeline.to_dict()))
