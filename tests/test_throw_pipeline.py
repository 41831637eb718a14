"""The throw end to end on a coarse setting: the three throws, their windows re-simulated,
Monte-Carlo, and the files of ``reproduce --system throw``."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from robustjump.throwing.pipeline import release_states, run_throw
from robustjump.throwing.scenario import ThrowScenario
from robustjump.throwreport import write_throw_outputs

KEYS = {"start", "torque", "dt", "window_start_index", "window_steps",
        "time_in_preimage_nonlinear"}


@pytest.fixture(scope="module")
def run():  # type: ignore[no-untyped-def]
    return run_throw(ThrowScenario.embedded().replace(synthesis={"dt": 0.01}), samples=200,
                     samples_at_D=5000, delays=[0.0, 0.04, 0.1])


def test_three_throws_from_rest(run) -> None:  # type: ignore[no-untyped-def]
    arm = run.arm
    for name, t in run.throws.items():
        assert np.array_equal(t.start, run.scenario.start.state), name
        assert np.all(np.abs(t.torque) <= np.asarray(arm.torque_limits) + 1e-9), name
    # the arbitrary throw lands in the basket at zero delay
    arb = run.throws["arbitrary"]
    assert float(arm.goal_margin(release_states(arm, arb, [0.0])[0])) <= 0.0


def test_the_most_robust_throw_tolerates_its_window(run) -> None:  # type: ignore[no-untyped-def]
    arm, best = run.arm, run.best
    D = run.scenario.release.delay_max
    t_best = best.time_in_preimage_nonlinear
    t_arb = run.throws["arbitrary"].time_in_preimage_nonlinear
    assert t_best >= 0.2 and t_best >= D
    assert t_best >= 30 * t_arb
    # every delay in the window lands (dense, on the re-simulated throw)
    d = np.linspace(0.0, best.window_steps * best.dt, 400)
    assert np.all(arm.goal_margin(release_states(arm, best, d)) <= 0.0)
    assert run.success_at_D[best.name].rate >= 0.999
    assert run.success_at_D["arbitrary"].rate < run.success_at_D[best.name].rate


def test_outputs(run, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    summary = write_throw_outputs(run, tmp_path)
    for f in ("summary.json", "report.md", "throw.gif", "throw_torques.png",
              "throw_preimage_sections.png", "throw_success_vs_delay.png",
              "throw_strobe_most_robust.png"):
        assert (tmp_path / f).stat().st_size > 0, f
    data = json.loads((tmp_path / "summary.json").read_text("utf-8"))
    assert data == json.loads(json.dumps(summary))
    assert set(data["trajectories"]) == {"arbitrary", "most_robust", "non_convex"}
    for t in data["trajectories"].values():
        assert set(t) == KEYS
        assert len(t["start"]) == 4 and np.asarray(t["torque"]).shape[1] == 2
    assert ThrowScenario.from_dict(data["scenario"]) == run.scenario
    assert "tube acceleration" in (tmp_path / "report.md").read_text("utf-8").lower()
    times = json.loads((tmp_path / "timings.json").read_text("utf-8"))
    assert times["total"] == run.timings["total"]
    assert set(times["synthesis"]) == {k for k, v in run.synthesis.items() if "solve_time" in v}


def test_summary_and_report_do_not_depend_on_the_clock(run) -> None:  # type: ignore[no-untyped-def]
    """Only timings.json holds wall times: other clocks, the same summary and report."""
    from robustjump.throwreport import throw_report

    slower = dataclasses.replace(
        run, timings={k: 2.0 * v + 1.0 for k, v in run.timings.items()},
        synthesis={k: {**v, **({"solve_time": 9.0} if "solve_time" in v else {})}
                   for k, v in run.synthesis.items()})
    assert json.dumps(slower.summary()) == json.dumps(run.summary())
    assert throw_report(slower) == throw_report(run)
    assert slower.timing_summary() != run.timing_summary()


@pytest.mark.parametrize("half_width", [0.05, 0.5, 10.0, 1e300])
@pytest.mark.parametrize("x", [2.0, 2.5, 3.0])
def test_the_slab_subset_is_certified_for_narrow_and_wide_baskets(half_width, x) -> None:
    """A wide basket's slab is shrunk across the basket too, and stays within half a turn."""
    from robustjump.core.certify import certify_polytope
    from robustjump.throwing.arm import ThrowingArm
    from robustjump.throwing.pipeline import slab_subset
    from robustjump.throwing.release import release_candidates

    arm = ThrowingArm(half_width=half_width, target=(x, 0.0))
    nominal = release_candidates(arm, (30.0, 30.0))[0][0]
    poly, info = slab_subset(arm, nominal, 0.005, 50)
    assert poly.contains(nominal)
    assert info["slab_half_width"] <= np.pi
    assert certify_polytope(arm, poly).certified
