"""summary.json records the settings that ran: the recorded scenario reproduces the run."""

from __future__ import annotations

import json

from robustjump import Scenario
from robustjump.cli import main


def test_reproduce_with_the_recorded_scenario_gives_the_same_summary(tmp_path):
    flags = ["--resolution", "10", "--no-non-convex", "--no-global", "--quiet"]
    first = tmp_path / "first"
    assert main(["reproduce", "--seed", "1", "--planner-time", "3", "--out", str(first),
                 *flags]) == 0
    summary = json.loads((first / "summary.json").read_text())
    assert summary["scenario"]["planner"]["seed"] == 1
    assert summary["scenario"]["planner"]["time_limit"] == 3.0
    assert summary["run"] == {"command": "reproduce", "resolution": 10, "non_convex": False,
                              "global_mode": False}
    cfg = tmp_path / "recorded.toml"
    cfg.write_text(Scenario.from_dict(summary["scenario"]).to_toml())
    again = tmp_path / "again"
    assert main(["reproduce", "--config", str(cfg), "--out", str(again), *flags]) == 0
    assert (again / "summary.json").read_bytes() == (first / "summary.json").read_bytes()
