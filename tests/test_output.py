"""Progress on stderr only when stderr is a terminal: redirected logs hold results and errors
only, for every command that draws a bar or stage lines."""

from __future__ import annotations

import argparse
import contextlib
import io
import json

import numpy as np
import pytest

from robustjump import ClimbingRobot, Scenario
from robustjump.cli import main
from robustjump.commands import common
from robustjump.core.plan import Plan


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


class _Stop(Exception):
    pass


def _run(argv: list[str], stream: io.StringIO) -> tuple[int, str]:
    with contextlib.redirect_stderr(stream), contextlib.redirect_stdout(io.StringIO()):
        status = main(argv)
    return status, stream.getvalue()


@pytest.fixture
def plans_dir(tmp_path):
    robot = ClimbingRobot.from_scenario(Scenario.paper())
    plan = Plan.from_inputs(robot, [-1.5, 0.0], np.full(30, 1.0), 0.01, 20, 5, "a")
    d = tmp_path / "plans"
    d.mkdir()
    (d / "summary.json").write_text(json.dumps(
        {"scenario": Scenario.paper().to_dict(), "trajectories": {"a": plan.compact_dict()}}))
    return d


@pytest.mark.parametrize("terminal", [False, True])
def test_the_robust_validation_bar_is_drawn_only_on_a_terminal(monkeypatch, plans_dir,
                                                               terminal):
    """The robust choice reports its stages; a bar shows them on a terminal only (the choice
    itself is stopped after its first stage, the bar is what is tested)."""
    import robustjump.climbing.noiserobust as noiserobust

    def choose(scenario, progress=None):
        for text in ("h = 0, mu = 0: synthesis", "scoring 1 candidates"):
            if progress is not None:
                progress(text)
        raise _Stop("stopped after the first stages")

    monkeypatch.setattr(noiserobust, "choose_robust_plan", choose)
    stream = _Terminal() if terminal else io.StringIO()
    status, err = _run(["validate", "--plans", str(plans_dir), "--samples", "10", "--robust"],
                       stream)
    assert status == 1 and "stopped after the first stages" in err
    lines = [ln for ln in err.replace("\r", "\n").splitlines() if ln.strip()]
    if terminal:
        assert any("robust" in ln and "step" in ln for ln in lines[:-1]), err
    else:
        assert len(lines) == 1, err


@pytest.mark.parametrize("terminal", [False, True])
def test_progress_helpers_are_silent_off_a_terminal(monkeypatch, terminal):
    monkeypatch.setattr("sys.stderr", _Terminal() if terminal else io.StringIO())
    args = argparse.Namespace(quiet=False, command="x")
    with common.progress_bar(args, 3, "work", "step") as bar:
        assert (bar is not None) == terminal
        if bar is not None:
            bar.update(1)
    assert (common.step_reporter(args) is not None) == terminal
    quiet = argparse.Namespace(quiet=True, command="x")
    with common.progress_bar(quiet, 3, "work") as bar:
        assert bar is None


def test_the_throw_prints_its_stages_only_on_a_terminal(monkeypatch, tmp_path):
    """The throw's stage lines go to a terminal only; the stages are stopped at the first."""
    import robustjump.throwing.pipeline as pipeline

    def run_throw(scenario, progress=None, **kw):
        if progress is not None:
            progress("arbitrary")
        raise _Stop("stopped at the first stage")

    monkeypatch.setattr(pipeline, "run_throw", run_throw)
    for terminal in (False, True):
        stream = _Terminal() if terminal else io.StringIO()
        status, err = _run(["reproduce", "--system", "throw", "--out", str(tmp_path / "o")],
                           stream)
        assert status == 1
        assert ("[throw] arbitrary" in err) == terminal, err
