"""Hostile command lines: every bad input is one stderr line and exit 2 (bad input) or 3 (no
answer), quickly and within 1 GB, never a traceback.  Cases run in-process (traced memory)
unless they need a real process (devices, pipes, address-space limits, Ctrl-C)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from hostile.util import SRC, assert_refused, run_batch, run_inprocess, run_subprocess, warm

from robustjump import ClimbingRobot, Scenario
from robustjump.core.plan import Plan

CMDS = ("preimage", "plan", "reproduce")


@pytest.fixture(scope="module", autouse=True)
def _warm():
    warm()


def _argv(cmd: str, cfg: str, out: str) -> list[str]:
    extra = {"preimage": ["--resolution", "10"], "reproduce": ["--resolution", "10"],
             "plan": []}[cmd]
    return [cmd, "--config", cfg, "--out", out, *extra]


# --------------------------------------------------------------------------- config bytes
BYTES_CASES = {
    "latin-1": ("[robot]\n# caf\xe9\nlength = 1.0\n".encode("latin-1"), "not UTF-8"),
    "utf-16": ("[robot]\nlength = 1.0\n".encode("utf-16"), "not UTF-8"),
    "random": (bytes(np.random.default_rng(3).integers(0, 256, 4000, dtype=np.uint8)),
               "not UTF-8"),
    "surrogate": (b"[robot]\nx = '\xed\xa0\x80'\n", "not UTF-8"),
    "nul": (b"[robot]\nlength = 1.0\x00\n", "not valid TOML"),
    "deep-arrays": (b"a = " + b"[" * 50000 + b"]" * 50000 + b"\n", "nested"),
    "deep-tables": (b"a = " + b"{b = " * 2000 + b"1" + b"}" * 2000 + b"\n", "nested"),
    "arrays-17": (b"[robot]\nlength = " + b"[" * 17 + b"1" + b"]" * 17 + b"\n", "nested"),
    "long-string": (b'[robot]\nlength = "' + b"x" * 5000 + b'"\n', "string of 5000"),
    "long-key": (b"[robot]\n" + b"k" * 3000 + b" = 1\n", "key of 3000"),
    "huge-file": (b"# " + b"c" * (2 << 20) + b"\n", "at most 1048576"),
    "syntax": (b"[robot\nlength = 1\n", "not valid TOML"),
    "double-eq": (b"[robot]\nlength = = 1\n", "not valid TOML"),
    "array-of-tables": (b"[[robot]]\nlength = 1\n", "[robot] must be a table"),
    "unknown-section": (b"[robots]\nlength = 1\n", "unknown section [robots]"),
    "unknown-key": (b"[robot]\nlenght = 1\n", "unknown key robot.lenght"),
    "unknown-long-key": (b"[robot]\n" + b"z" * 900 + b" = 1\n", "unknown key robot.zzz"),
    "top-level-value": (b"length = 1\n", "unknown section [length]"),
    "section-value": (b"robot = 5\n", "[robot] must be a table"),
}


@pytest.mark.parametrize("cmd", CMDS)
@pytest.mark.parametrize("case", sorted(BYTES_CASES))
def test_config_bytes(tmp_path, case, cmd):
    data, match = BYTES_CASES[case]
    cfg = tmp_path / "c.toml"
    cfg.write_bytes(data)
    res = run_inprocess(_argv(cmd, str(cfg), str(tmp_path / "o")))
    assert_refused(res, 2, match)
    assert not (tmp_path / "o").exists()


# --------------------------------------------------------------------------- config values
FLOAT_KEYS = ("robot.length", "robot.mass", "robot.gravity", "robot.torque_limit",
              "jump.catch_radius", "synthesis.dt", "synthesis.max_window",
              "planner.time_limit", "planner.max_duration", "nonconvex.check_resolution")
BAD_FLOATS = {"string": '"x"', "bool": "true", "list": "[1.0]", "table": "{a = 1}",
              "nan": "nan", "inf": "inf", "negative": "-1.0", "zero": "0.0",
              "overflow": "1e400", "date": "1979-05-27"}


@pytest.mark.parametrize("value", sorted(BAD_FLOATS))
@pytest.mark.parametrize("key", FLOAT_KEYS)
def test_bad_number(tmp_path, key, value):
    section, name = key.split(".")
    cfg = tmp_path / "c.toml"
    cfg.write_text(f"[{section}]\n{name} = {BAD_FLOATS[value]}\n")
    res = run_inprocess(_argv("preimage", str(cfg), str(tmp_path / "o")))
    assert_refused(res, 2, key)


INT_CASES = {
    "catch_end-0": ("jump", "catch_end", "0"), "catch_end-3": ("jump", "catch_end", "3"),
    "catch_end-float": ("jump", "catch_end", "1.5"), "catch_end-str": ("jump", "catch_end", '"2"'),
    "seed-negative": ("planner", "seed", "-1"), "seed-2^32": ("planner", "seed", "4294967296"),
    "seed-2^64": ("planner", "seed", "18446744073709551616"),
    "seed-float": ("planner", "seed", "1.0"),
    "validate-seed-2^64": ("validate", "seed", "18446744073709551616"),
    "validate-seed-2^70": ("validate", "seed", "1180591620717411303424"),
    "samples-0": ("validate", "samples", "0"), "samples-float": ("validate", "samples", "1.5"),
    "samples-bool": ("validate", "samples", "true"),
    "reach_grid-short": ("planner", "reach_grid", "[10]"),
    "reach_grid-str": ("planner", "reach_grid", '"ab"'),
    "reach_grid-small": ("planner", "reach_grid", "[1, 1]"),
    "region-grid-float": ("region", "grid", "[1.5, 10]"),
    "grid_resolution-neg": ("nonconvex", "grid_resolution", "[-5, 10]"),
    "global-resolution-str": ("global_mode", "resolution", '["a", "b"]'),
    "steer_steps-0": ("planner", "steer_steps", "0"),
    "control_steps-reversed": ("planner", "control_steps", "[5, 1]"),
    "peg_offset-3": ("jump", "peg_offset", "[1.0, 2.0, 3.0]"),
    "peg_offset-nan": ("jump", "peg_offset", "[nan, 2.0]"),
    "peg_offset-pivot": ("jump", "peg_offset", "[0.0, 0.0]"),
    "peg_offset-near-pivot": ("jump", "peg_offset", "[0.05, 0.0]"),
    "theta0_range-reversed": ("preimage", "theta0_range", "[1.0, -1.0]"),
    "theta0_range-inf": ("preimage", "theta0_range", "[-inf, 1.0]"),
    "start-len": ("start", "state", "[0.0]"),
    "nominal-word": ("nominal", "theta0", '"middle"'),
    "margin-over-eps": ("nonconvex", "margin", "0.5"),
    "margin-at-eps": ("nonconvex", "margin", "0.1"),
    "half_widths-below-tolerance": ("region", "half_widths", "[1e-9, 1e-9]"),
    "half_widths-one-tiny": ("region", "half_widths", "[0.6, 1e-7]"),
    "stretches-beyond-precision": ("region", "stretches", "[3.0, 1e9]"),
    "obstacle_margin-over-eps": ("region", "obstacle_margin", "0.1"),
}


@pytest.mark.parametrize("case", sorted(INT_CASES))
def test_bad_value(tmp_path, case):
    section, key, value = INT_CASES[case]
    cfg = tmp_path / "c.toml"
    cfg.write_text(f"[{section}]\n{key} = {value}\n")
    res = run_inprocess(_argv("preimage", str(cfg), str(tmp_path / "o")))
    assert_refused(res, 2, f"{section}.{key}" if case != "peg_offset-pivot" else "peg_offset")


# --------------------------------------------------------------------------- sizes
SIZE_CASES = {
    "preimage-resolution": ("preimage", "", ["--resolution", "100000"], "--resolution"),
    "reproduce-resolution": ("reproduce", "", ["--resolution", "20000"], "--resolution"),
    "check_resolution": ("reproduce", "[nonconvex]\ncheck_resolution = 1e-9\n", [],
                         "nonconvex.check_resolution"),
    "max_window-reproduce": ("reproduce", "[synthesis]\nmax_window = 1e6\n", [],
                             "synthesis.max_window"),
    "max_window-plan": ("plan", "[synthesis]\nmax_window = 1e6\n", [], "synthesis.max_window"),
    "dt-tiny": ("plan", "[synthesis]\ndt = 1e-9\nmax_window = 2.0\n", [], "synthesis.dt"),
    "region-grid": ("reproduce", "[region]\ngrid = [1000000, 1000000]\n", [], "region.grid"),
    "nonconvex-grid": ("reproduce", "[nonconvex]\ngrid_resolution = [100000, 100000]\n", [],
                       "nonconvex.grid_resolution"),
    "global-grid": ("reproduce", "[global_mode]\nresolution = [100000, 100000]\n", [],
                    "global_mode.resolution"),
    "global-shots": ("reproduce", "[global_mode]\nshots = 1000000000000\n", [],
                     "global_mode.shots"),
    "global-beam": ("reproduce", "[global_mode]\nbeam_width = 1000000000\n", [],
                    "global_mode.beam_width"),
    "reach-grid": ("plan", "[planner]\nreach_grid = [100000, 100000]\n", [],
                   "planner.reach_grid"),
    "max_duration": ("plan", "[planner]\nmax_duration = 1e9\n", [], "planner.max_duration"),
    "steer_steps": ("plan", "[planner]\nsteer_steps = 1000000000000\n", [],
                    "planner.steer_steps"),
    "rates-1e300": ("preimage", "[preimage]\nthetadot0_range = [-1e300, 1e300]\n", [],
                    "preimage.thetadot0_range"),
    "rates-1e90": ("preimage", "[preimage]\nthetadot0_range = [-1e90, 1e90]\n", [],
                   "preimage.thetadot0_range"),
    "rates-1e6": ("preimage", "[preimage]\nthetadot0_range = [-1e6, 1e6]\n", [],
                  "preimage.thetadot0_range"),
    "gravity-1e-12": ("preimage", "[robot]\ngravity = 1e-12\n", [], "robot.gravity"),
    "gravity-1e-12-reproduce": ("reproduce", "[robot]\ngravity = 1e-12\n", [],
                                "robot.gravity"),
    "max-memory-flag": ("preimage", "", ["--resolution", "1000", "--max-memory", "1"],
                        "over the limit of 1 MB"),
    "max-seconds-flag": ("preimage", "", ["--resolution", "5000", "--max-seconds", "0.01"],
                         "over the limit of 0.01 s"),
}


@pytest.mark.parametrize("case", sorted(SIZE_CASES))
def test_size_guard(tmp_path, case):
    cmd, text, extra, match = SIZE_CASES[case]
    argv = [cmd, "--out", str(tmp_path / "o"), *extra]
    if text:
        cfg = tmp_path / "c.toml"
        cfg.write_text(text)
        argv += ["--config", str(cfg)]
    if cmd == "reproduce" and "--resolution" not in extra:
        argv += ["--resolution", "10"]
    res = run_inprocess(argv)
    assert_refused(res, 2, match)
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("value", ["1", "abc", "-5", "nan"])
def test_limit_environment(tmp_path, monkeypatch, value):
    monkeypatch.setenv("ROBUSTJUMP_MAX_MEMORY_MB", value)
    res = run_inprocess(["preimage", "--out", str(tmp_path / "o"), "--resolution", "1000"])
    assert_refused(res, 2, "ROBUSTJUMP_MAX_MEMORY_MB")


# --------------------------------------------------------------------------- arguments
ARG_CASES = {
    "seed-negative": (["plan", "--seed", "-1"], "--seed"),
    "seed-huge": (["plan", "--seed", str(2**64)], "--seed"),
    "seed-text": (["plan", "--seed", "abc"], "--seed"),
    "seed-float": (["reproduce", "--seed", "1.5"], "--seed"),
    "reproduce-seed-huge": (["reproduce", "--seed", str(2**40), "--resolution", "10"],
                            "planner.seed"),
    "validate-seed-huge": (["validate", "--seed", str(2**64)], "--seed"),
    "resolution-1": (["preimage", "--resolution", "1"], "--resolution"),
    "resolution-text": (["preimage", "--resolution", "abc"], "--resolution"),
    "resolution-negative": (["reproduce", "--resolution", "-5"], "--resolution"),
    "resolution-float": (["reproduce", "--resolution", "1e3"], "--resolution"),
    "samples-0": (["validate", "--samples", "0"], "--samples"),
    "samples-text": (["validate", "--samples", "x"], "--samples"),
    "planner-time-0": (["plan", "--planner-time", "0"], "--planner-time"),
    "planner-time-negative": (["reproduce", "--planner-time", "-1", "--resolution", "10"],
                              "--planner-time"),
    "planner-time-nan": (["plan", "--planner-time", "nan"], "--planner-time"),
    "planner-time-inf": (["plan", "--planner-time", "inf"], "--planner-time"),
    "planner-time-text": (["plan", "--planner-time", "soon"], "--planner-time"),
    "algorithm": (["plan", "--algorithm", "A*"], "--algorithm"),
    "unknown-option": (["preimage", "--frobnicate"], "unrecognized"),
    "unknown-command": (["fly"], "invalid choice"),
    "max-memory-0": (["preimage", "--max-memory", "0"], "--max-memory"),
    "max-memory-nan": (["preimage", "--max-memory", "nan"], "--max-memory"),
    "max-seconds-text": (["plan", "--max-seconds", "x"], "--max-seconds"),
    "config-empty": (["plan", "--config", ""], "--config"),
    "config-missing": (["preimage", "--config", "/nonexistent/c.toml"], "cannot read"),
    "config-folder": (["reproduce", "--config", "/tmp", "--resolution", "10"], "folder"),
    "config-devnull": (["preimage", "--config", "/dev/null"], "not a regular file"),
    "config-devzero": (["plan", "--config", "/dev/zero"], "not a regular file"),
    "config-long-name": (["preimage", "--config", "/nonexistent/" + "n" * 5000],
                         "cannot read"),
    "plans-missing": (["validate", "--plans", "/nonexistent/dir"], "--plans"),
    "format-bad": (["preimage", "--format", "bmp"], "bmp"),
    "dpi-zero": (["plan", "--dpi", "0"], "--dpi"),
    "dpi-huge": (["reproduce", "--dpi", "1e9", "--resolution", "10"], "--dpi"),
    "dpi-nan": (["preimage", "--dpi", "nan"], "--dpi"),
}


@pytest.mark.parametrize("case", sorted(ARG_CASES))
def test_bad_argument(tmp_path, case):
    argv, match = ARG_CASES[case]
    if argv[0] != "validate" and "--out" not in argv and len(argv) > 1:
        argv = [*argv, "--out", str(tmp_path / "o")]
    res = run_inprocess(argv)
    assert_refused(res, 2, match)
    assert not (tmp_path / "o").exists()


def test_no_command_is_a_usage_error():
    res = run_inprocess([])
    assert res.status == 2 and "Traceback" not in res.stderr


# --------------------------------------------------------------------------- output folders
def _out(tmp_path, kind):
    if kind == "file":
        p = tmp_path / "f"
        p.write_text("mine")
        return str(p), "not a folder"
    if kind == "dangling":
        p = tmp_path / "link"
        p.symlink_to(tmp_path / "nowhere")
        return str(p), "dangling"
    if kind == "under-file":
        (tmp_path / "f").write_text("mine")
        return str(tmp_path / "f" / "sub"), "not a folder"
    if kind == "empty":
        return "", "empty path"
    raise AssertionError(kind)


@pytest.mark.parametrize("cmd", ["preimage", "plan", "reproduce", "validate"])
@pytest.mark.parametrize("kind", ["file", "dangling", "under-file", "empty"])
def test_unusable_out_is_refused_before_any_work(tmp_path, plans_dir, cmd, kind):
    out, match = _out(tmp_path, kind)
    argv = [cmd, "--out", out]
    if cmd == "validate":
        argv += ["--plans", str(plans_dir), "--samples", "10"]
    elif cmd != "plan":
        argv += ["--resolution", "10"]
    res = run_inprocess(argv)
    assert_refused(res, 2, ("--out", match), seconds=3.0)
    if kind == "file":
        assert (tmp_path / "f").read_text() == "mine"


@pytest.mark.parametrize("cmd", ["preimage", "plan", "reproduce"])
def test_read_only_out_is_refused_before_any_work(tmp_path, monkeypatch, cmd):
    out = tmp_path / "ro"
    out.mkdir()
    real = os.access
    monkeypatch.setattr(os, "access", lambda p, m, **k: False if str(p) == str(out)
                        else real(p, m, **k))
    res = run_inprocess([cmd, "--out", str(out)] + ([] if cmd == "plan" else
                                                     ["--resolution", "10"]))
    assert_refused(res, 2, ("--out", "not writable"), seconds=3.0)


@pytest.mark.parametrize("value", ["", "   "])
@pytest.mark.parametrize("cmd", [["reproduce"], ["reproduce", "--system", "throw"], ["plan"],
                                 ["validate"], ["preimage"], ["route"]])
def test_empty_config_is_refused_naming_config(tmp_path, plans_dir, cmd, value):
    """An empty --config never falls back to the embedded scenario, in every command."""
    argv = [*cmd, "--config", value, "--out", str(tmp_path / "o")]
    if cmd == ["validate"]:
        argv += ["--plans", str(plans_dir), "--samples", "10"]
    res = run_inprocess(argv)
    assert_refused(res, 2, ("--config", "empty path"), seconds=3.0)
    assert not (tmp_path / "o").exists()
    assert sorted(p.name for p in plans_dir.iterdir()) == ["summary.json"]


# --------------------------------------------------------------------------- validate inputs
@pytest.fixture(scope="module")
def plan_entry():
    robot = ClimbingRobot.from_scenario(Scenario.paper())
    plan = Plan.from_inputs(robot, [-1.5, 0.0], np.full(30, 1.0), 0.01, 20, 5, "a")
    return plan.compact_dict()


@pytest.fixture
def plans_dir(tmp_path, plan_entry):
    d = tmp_path / "plans"
    d.mkdir()
    (d / "summary.json").write_text(json.dumps(
        {"scenario": Scenario.paper().to_dict(), "trajectories": {"a": plan_entry}}))
    return d


SUMMARY_CASES = {
    "trajectories-null": (lambda e: {"trajectories": None}, "trajectories"),
    "trajectories-str": (lambda e: {"trajectories": "x"}, "trajectories"),
    "trajectories-list": (lambda e: {"trajectories": [e]}, "trajectories"),
    "trajectories-empty": (lambda e: {"trajectories": {}}, "empty"),
    "entry-null": (lambda e: {"trajectories": {"a": None}}, "trajectories.a"),
    "entry-str": (lambda e: {"trajectories": {"a": "x"}}, "trajectories.a"),
    "missing-torque": (lambda e: {"trajectories": {"a": {k: v for k, v in e.items()
                                                        if k != "torque"}}}, "torque"),
    "torque-null": (lambda e: {"trajectories": {"a": {**e, "torque": None}}}, "torque"),
    "torque-str": (lambda e: {"trajectories": {"a": {**e, "torque": "abc"}}}, "torque"),
    "torque-nested": (lambda e: {"trajectories": {"a": {**e, "torque": [[[1.0]]]}}},
                      "torque"),
    "torque-mixed": (lambda e: {"trajectories": {"a": {**e, "torque": [1.0, "x"]}}},
                     "torque"),
    "torque-over-limit": (lambda e: {"trajectories": {"a": {**e, "torque": [1e6] * 30}}},
                          "torque_limit"),
    "torque-nan": (lambda e: {"trajectories": {"a": {**e, "torque": [float("nan")] * 30}}},
                   "torque"),
    "window-1e9": (lambda e: {"trajectories": {"a": {**e, "window_start_index": 10**9}}},
                   "window_start_index"),
    "window-negative": (lambda e: {"trajectories": {"a": {**e, "window_start_index": -1}}},
                        "window_start_index"),
    "window-null": (lambda e: {"trajectories": {"a": {**e, "window_start_index": None}}},
                    "window_start_index"),
    "window-str": (lambda e: {"trajectories": {"a": {**e, "window_start_index": "5"}}},
                   "window_start_index"),
    "window-float": (lambda e: {"trajectories": {"a": {**e, "window_start_index": 1e9}}},
                     "window_start_index"),
    "window-steps-huge": (lambda e: {"trajectories": {"a": {**e, "window_steps": 10**12}}},
                          "window_steps"),
    "dt-zero": (lambda e: {"trajectories": {"a": {**e, "dt": 0}}}, "dt"),
    "dt-null": (lambda e: {"trajectories": {"a": {**e, "dt": None}}}, "dt"),
    "dt-str": (lambda e: {"trajectories": {"a": {**e, "dt": "x"}}}, "dt"),
    "start-short": (lambda e: {"trajectories": {"a": {**e, "start": [0.0]}}}, "start"),
    "start-null": (lambda e: {"trajectories": {"a": {**e, "start": [None, 0.0]}}}, "start"),
    "scenario-bad": (lambda e: {"scenario": {"robot": {"length": -1}},
                                "trajectories": {"a": e}}, "robot.length"),
    "scenario-str": (lambda e: {"scenario": "paper", "trajectories": {"a": e}}, "scenario"),
    "scenario-unknown": (lambda e: {"scenario": {"rocket": {}}, "trajectories": {"a": e}},
                         "unknown section"),
    "scenario-long-string": (lambda e: {"scenario": {"robot": {"length": "y" * 5000}},
                                        "trajectories": {"a": e}}, "string of 5000"),
    "not-an-object": (lambda e: [1, 2, 3], "trajectories"),
}


@pytest.mark.parametrize("case", sorted(SUMMARY_CASES))
def test_validate_summary_fields(tmp_path, plan_entry, case):
    make, match = SUMMARY_CASES[case]
    d = tmp_path / "p"
    d.mkdir()
    (d / "summary.json").write_text(json.dumps(make(plan_entry)))
    res = run_inprocess(["validate", "--plans", str(d), "--samples", "10"])
    assert_refused(res, 2, match)
    assert sorted(p.name for p in d.iterdir()) == ["summary.json"]


RAW_SUMMARY = {
    "binary": (bytes(range(256)) * 4, "not UTF-8"),
    "not-json": (b"{trajectories: 1", "not valid JSON"),
    "deep": (b"[" * 100000 + b"]" * 100000, "nested"),
    "empty": (b"", "not valid JSON"),
    "huge-number": (b'{"trajectories": {"a": {"dt": 1e999}}}', "trajectories.a"),
}


@pytest.mark.parametrize("case", sorted(RAW_SUMMARY))
def test_validate_summary_bytes(tmp_path, case):
    data, match = RAW_SUMMARY[case]
    d = tmp_path / "p"
    d.mkdir()
    (d / "summary.json").write_bytes(data)
    res = run_inprocess(["validate", "--plans", str(d), "--samples", "10"])
    assert_refused(res, 2, match)


PLAN_FILES = {
    "csv-garbage": ("p.csv", b"a,b\n1,2\n", "expected the header"),
    "csv-text": ("p.csv", b"t,theta,thetadot,u\n0,a,b,c\n0.01,1,2,\n0.02,1,2,\n",
                 "malformed"),
    "csv-binary": ("p.csv", bytes(range(256)), "not UTF-8"),
    "json-list": ("p.json", b"[1, 2]", "plan"),
    "json-empty-object": ("p.json", b"{}", "dt"),
    "json-null-states": ("p.json", b'{"dt": 0.01, "start": [0, 0], "torque": [1], '
                         b'"states": null, "window_start_index": 0}', "states"),
}


@pytest.mark.parametrize("case", sorted(PLAN_FILES))
def test_validate_plan_files(tmp_path, case):
    name, data, match = PLAN_FILES[case]
    f = tmp_path / name
    f.write_bytes(data)
    res = run_inprocess(["validate", "--plans", str(f), "--samples", "10"])
    assert_refused(res, 2, match)


def test_validate_plans_device(tmp_path):
    res = run_inprocess(["validate", "--plans", "/dev/zero", "--out", str(tmp_path / "o")])
    assert_refused(res, 2, "/dev/zero")


REGION_CASES = {
    "empty": ("F = [[1.0, 0.0], [-1.0, 0.0]]\ng = [0.0, -1.0]\n", "is empty"),
    "unbounded-one-row": ("F = [[1.0, 0.0]]\ng = [1.3]\n", "is unbounded"),
    "unbounded-strip": ("F = [[1.0, 0.0], [-1.0, 0.0]]\ng = [2.0, 0.0]\n", "is unbounded"),
}


@pytest.mark.parametrize("case", sorted(REGION_CASES))
def test_unusable_user_region_is_refused_at_once(tmp_path, case):
    text, match = REGION_CASES[case]
    cfg = tmp_path / "c.toml"
    cfg.write_text("[region]\n" + text)
    res = run_inprocess(_argv("preimage", str(cfg), str(tmp_path / "o")))
    assert_refused(res, 2, "region.F")
    assert match in res.stderr


def test_rate_limit_below_the_nominal_rate_is_refused_before_the_swing(tmp_path):
    cfg = tmp_path / "c.toml"
    cfg.write_text("[planner]\nthetadot_limit = 2.5\n")  # the nominal rate is -3.056 rad/s
    res = run_inprocess(["reproduce", "--config", str(cfg), "--out", str(tmp_path / "o")])
    assert_refused(res, 2, "planner.thetadot_limit = 2.5 rad/s must exceed")
    assert not (tmp_path / "o").exists()


def test_user_region_without_the_nominal_state_is_refused_before_the_swing(tmp_path):
    """Found right after the nominal state, not after the preimage and the planner."""
    cfg = tmp_path / "c.toml"
    cfg.write_text("[region]\nF = [[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]]\n"
                   "g = [3.0, -2.0, -1.0, 5.0]\n")
    res = run_inprocess(["reproduce", "--config", str(cfg), "--out", str(tmp_path / "o")])
    assert_refused(res, 2, "region.F")
    assert "nominal state" in res.stderr and "(1.3, -3.05582)" in res.stderr
    assert not (tmp_path / "o").exists()


# --------------------------------------------------------------------------- no answer: 3
@pytest.mark.parametrize("text,match", [
    ("[jump]\npeg_offset = [0.0, 30.0]\n", "cannot be reached"),
    ("[jump]\npeg_offset = [40.0, 0.0]\n", "cannot be reached"),
    ("[nominal]\nthetadot0 = -3.2\n", "nearest preimage state"),
])
def test_valid_question_without_answer_is_3(tmp_path, text, match):
    cfg = tmp_path / "c.toml"
    cfg.write_text(text)
    res = run_inprocess(["preimage", "--config", str(cfg), "--out", str(tmp_path / "o"),
                         "--resolution", "10"])
    assert_refused(res, 3, match)
    assert not (tmp_path / "o").exists()


def test_window_without_the_nominal_state_gets_a_note(tmp_path):
    cfg = tmp_path / "c.toml"
    cfg.write_text("[nominal]\ntheta0 = 1.3\nthetadot0 = -3.0558\n"
                   "[preimage]\ntheta0_range = [1.35, 1.6]\nthetadot0_range = [-6.0, 6.0]\n")
    res = run_inprocess(["preimage", "--config", str(cfg), "--out", str(tmp_path / "o"),
                         "--resolution", "12"])
    if res.status == 0:
        assert "note:" in res.stderr and "outside" in res.stderr
    else:
        assert_refused(res, (2, 3), "")


# --------------------------------------------------------------------------- real processes
def test_subprocess_refusals_within_budget(tmp_path, plans_dir):
    """Devices, pipes and memory classes, under a real address-space limit."""
    fifo = tmp_path / "fifo.toml"
    os.mkfifo(fifo)
    deep = tmp_path / "deep.toml"
    deep.write_bytes(b"a = " + b"[" * 50000 + b"]" * 50000)
    cr = tmp_path / "cr.toml"
    cr.write_text("[nonconvex]\ncheck_resolution = 1e-9\n")
    entry = json.loads((plans_dir / "summary.json").read_text())
    entry["trajectories"]["a"]["window_start_index"] = 10**9
    (plans_dir / "summary.json").write_text(json.dumps(entry))
    cases = [
        (["preimage", "--config", "/dev/zero"], "not a regular file"),
        (["plan", "--config", str(fifo)], "not a regular file"),
        (["preimage", "--config", str(deep)], "nested"),
        (["reproduce", "--config", str(cr), "--out", str(tmp_path / "o")],
         "nonconvex.check_resolution"),
        (["reproduce", "--resolution", "20000", "--out", str(tmp_path / "o")], "--resolution"),
        (["validate", "--plans", str(plans_dir)], "window_start_index"),
    ]
    # one real process end to end (its exit status and stderr); the others share one
    # interpreter under the same address-space limit, each through the real main()
    argv, match = cases[0]
    # a cold interpreter on a loaded machine: the budget is the target's 10 s
    assert_refused(run_subprocess(argv, timeout=60), 2, match, seconds=20.0)
    for (_argv, match), res in zip(cases[1:], run_batch([a for a, _ in cases[1:]]),
                                  strict=True):
        assert_refused(res, 2, match, seconds=20.0)
    assert not (tmp_path / "o").exists()


def test_ctrl_c_stops_a_long_grid_with_130(tmp_path):
    env = {**os.environ, "PYTHONPATH": str(SRC)}
    proc = subprocess.Popen(
        [sys.executable, "-m", "robustjump", "preimage", "--resolution", "4000", "--no-nominal",
         "--out", str(tmp_path / "o")], stderr=subprocess.PIPE, stdout=subprocess.PIPE, env=env,
        # SIGINT back to its default: a test run started in the background inherits it ignored
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    time.sleep(8.0)  # imports, then well into the grid
    assert proc.poll() is None
    t0 = time.perf_counter()
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=30)
    waited = time.perf_counter() - t0
    assert proc.returncode == 130, err
    assert waited <= 2.0, waited
    assert err.decode().strip().count("\n") == 0 and b"interrupted" in err
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("resolution", [600, 1000, 2000])
def test_the_defaults_are_within_the_limits(resolution):
    from robustjump.climbing import budget

    for text in ("", "[robot]\ngravity = 3.5\n", "[jump]\npeg_offset = [1.5, -1.0]\n"):
        from robustjump.config import parse_toml

        scenario = Scenario.from_dict(parse_toml(text)) if text else Scenario.paper()
        budget.check_scenario(scenario, preimage_resolution=resolution, validate=True)
