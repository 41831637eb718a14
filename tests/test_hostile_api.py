"""Misuse of the public API: only the package's exceptions (which also subclass the matching
builtin ValueError/TypeError/...), each naming the argument; never a hang."""

from __future__ import annotations

import time

import numpy as np
import pytest

from robustjump import (
    AffineSystem,
    ClimbingRobot,
    Polytope,
    RobustJumpError,
    Scenario,
    SynthesisResult,
    linearize,
)
from robustjump.climbing.catch import catch_distance
from robustjump.climbing.preimage import compute_preimage_grid, nominal_state
from robustjump.config import parse_toml, read_toml
from robustjump.core import checks, integrate, limits
from robustjump.core.io import check_output_dir, read_json_file
from robustjump.core.plan import Plan
from robustjump.core.validation import ValidationSettings
from robustjump.errors import ResourceLimitError

P = Scenario.paper()
R = ClimbingRobot.from_scenario(P)
A = np.array([[1.0, 0.01], [0.0, 1.0]])
B = np.array([[0.0], [0.01]])

RAGGED = [[1.0, 2.0], [3.0]]


def _core(module: str, name: str):
    """A core function, imported by name (the system is checked before anything else)."""
    import importlib

    return getattr(importlib.import_module(f"robustjump.core.{module}"), name)


#: Core functions whose first argument is the system (a Maneuver).
SYSTEM_FIRST = [("integrate", "step", 4), ("integrate", "simulate", 4),
                ("integrate", "rollout", 4), ("integrate", "rollout_scalar", 4),
                ("montecarlo", "simulate_batch", 6), ("montecarlo", "nominal_states", 3),
                ("montecarlo", "transition_states", 4), ("subset", "convex_subset", 6),
                ("subset", "user_subset", 6), ("subset", "robust_window", 5),
                ("subset", "linearized_model", 3), ("certify", "certify_polytope", 2),
                ("tvlqr", "design_tvlqr", 4), ("tvlqr", "closed_loop", 4),
                ("tighten", "tightened", 3), ("viability", "viability_kernel", 5)]

CASES = {
    "polytope-ragged": (lambda: Polytope(RAGGED, [1.0, 1.0]), "F"),
    "affine-ragged": (lambda: AffineSystem(RAGGED, B), "A"),
    "linearize-ragged": (lambda: linearize(R, RAGGED, 0.0), ""),
    "record-load-int": (lambda: Polytope.load(123), "path"),
    "record-load-none": (lambda: SynthesisResult.load(None), "path"),
    "record-save-list": (lambda: Polytope.from_box([0.0], [1.0]).save(["a"]), "path"),
    "result-json-garbage": (lambda: SynthesisResult.from_json("x"), "JSON"),
    "result-json-none": (lambda: SynthesisResult.from_json(None), "JSON"),
    "result-steps-str": (lambda: SynthesisResult("most_robust", "x", [0.0], [], [[0.0]], 0.0,
                                                 "optimal", 0.0, 0.0), "steps"),
    "result-x0-str": (lambda: SynthesisResult("most_robust", 0, "x", [], [[0.0]], 0.0,
                                              "optimal", 0.0, 0.0), "x0"),
    "result-u-ragged": (lambda: SynthesisResult("most_robust", 2, [0.0], RAGGED, [[0.0]], 0.0,
                                                "optimal", 0.0, 0.0), "u"),
    "result-u-rows": (lambda: SynthesisResult("most_robust", 2, [0.0], [1.0, 2.0, 3.0],
                                              [[0.0]], 0.0, "optimal", 0.0, 0.0), "u"),
    "robot-length-str": (lambda: ClimbingRobot(length="x"), "length"),
    "robot-length-nan": (lambda: ClimbingRobot(length=float("nan")), "length"),
    "robot-length-complex": (lambda: ClimbingRobot(length=1j), "length"),
    "robot-length-none": (lambda: ClimbingRobot(length=None), "length"),
    "robot-mass-negative": (lambda: ClimbingRobot(mass=-1.0), "mass"),
    "robot-gravity-inf": (lambda: ClimbingRobot(gravity=float("inf")), "gravity"),
    "robot-peg-str": (lambda: ClimbingRobot(peg_offset="ab"), "peg_offset"),
    "robot-peg-none": (lambda: ClimbingRobot(peg_offset=None), "peg_offset"),
    "robot-peg-3": (lambda: ClimbingRobot(peg_offset=(1.0, 2.0, 3.0)), "peg_offset"),
    "robot-peg-complex": (lambda: ClimbingRobot(peg_offset=(1j, 2.0)), "peg_offset"),
    "robot-catch-end": (lambda: ClimbingRobot(catch_end=3), "catch_end"),
    "robot-catch-end-float": (lambda: ClimbingRobot(catch_end=1.0), "catch_end"),
    "from-scenario-str": (lambda: ClimbingRobot.from_scenario("paper"), ""),
    "toml-int": (lambda: Scenario.from_toml(123), "path"),
    "toml-none": (lambda: Scenario.from_toml(None), "path"),
    "toml-bytes": (lambda: Scenario.from_toml(b"x.toml"), "path"),
    "toml-empty": (lambda: Scenario.from_toml(""), "empty"),
    "toml-dir": (lambda: Scenario.from_toml("/tmp"), "folder"),
    "toml-devzero": (lambda: Scenario.from_toml("/dev/zero"), "regular"),
    "toml-missing": (lambda: Scenario.from_toml("/nonexistent.toml"), "cannot read"),
    "read-toml-list": (lambda: read_toml(["a"]), "path"),
    "parse-toml-bytes": (lambda: parse_toml(b"[robot]"), "TOML text"),
    "parse-toml-deep": (lambda: parse_toml("a = " + "[" * 5000 + "]" * 5000), "nested"),
    "parse-toml-long": (lambda: parse_toml('a = "' + "x" * 5000 + '"'), "string"),
    "dict-list": (lambda: Scenario.from_dict([1]), "table"),
    "dict-none": (lambda: Scenario.from_dict(None), "table"),
    "dict-section-list": (lambda: Scenario.from_dict({"robot": [1]}), "[robot]"),
    "dict-int-key": (lambda: Scenario.from_dict({1: {}}), "unknown section"),
    "dict-bad-value": (lambda: Scenario.from_dict({"robot": {"length": [1]}}), "robot.length"),
    "replace-bad": (lambda: P.replace(robot={"length": "x"}), "robot.length"),
    "replace-section": (lambda: P.replace(foo={}), "foo"),
    "replace-not-mapping": (lambda: P.replace(robot=5), "robot"),
    "synthesis-empty": (lambda: SynthesisResult.from_dict({}), "missing key"),
    "synthesis-none": (lambda: SynthesisResult.from_dict(None), "mapping"),
    "synthesis-list": (lambda: SynthesisResult.from_dict([1, 2]), "mapping"),
    "synthesis-load-missing": (lambda: SynthesisResult.load("/nonexistent.json"), "cannot"),
    "synthesis-load-devzero": (lambda: SynthesisResult.load("/dev/zero"), ""),
    "settings-empty": (lambda: ValidationSettings.from_dict({}), ""),
    "settings-seed": (lambda: ValidationSettings(seed=2**64), "seed"),
    "settings-samples": (lambda: ValidationSettings(samples=0), "samples"),
    "plan-empty": (lambda: Plan.from_dict({}), "dt"),
    "plan-dt-str": (lambda: Plan.from_dict({"dt": "x", "start": [0, 0], "torque": [1],
                                            "states": [[0, 0], [0, 0]],
                                            "window_start_index": 0}), "dt"),
    "plan-complex": (lambda: Plan(0.01, [0, 0], [1j], [[0, 0], [0, 0]], 0), "torque"),
    "plan-nan": (lambda: Plan(0.01, [np.nan, 0], [1], [[np.nan, 0], [0, 0]], 0), "states"),
    "plan-window": (lambda: Plan(0.01, [0, 0], [1], [[0, 0], [0, 0]], 5), "window"),
    "plan-shape": (lambda: Plan(0.01, [0, 0], [1, 2], [[0, 0], [0, 0]], 0), "states"),
    "plan-compact-null": (lambda: Plan.from_compact(R, {"dt": None}), "dt"),
    "plan-compact-window": (lambda: Plan.from_compact(
        R, {"dt": 0.01, "start": [0, 0], "torque": [1.0], "window_start_index": 10**9,
            "window_steps": 0}), "window_start_index"),
    "plan-extended-huge": (lambda: Plan.from_inputs(R, [-1.5, 0.0], [1.0], 0.01, 0, 1)
                           .extended(R, 1e9), "max_window"),
    "catch-str": (lambda: catch_distance(R, "a", 1.0), "theta0"),
    "catch-complex": (lambda: catch_distance(R, 1j, 1.0), "theta0"),
    "catch-nan": (lambda: catch_distance(R, np.nan, 1.0), "theta0"),
    "catch-inf": (lambda: catch_distance(R, 1.0, np.inf), "thetadot0"),
    "catch-1e90": (lambda: catch_distance(R, 1.3, 1e90), "thetadot0"),
    "catch-1e300": (lambda: catch_distance(R, 1.3, 1e300), "thetadot0"),
    "catch-1e90-numpy": (lambda: catch_distance(R, 1.3, 1e90, engine="numpy"), "thetadot0"),
    "catch-shapes": (lambda: catch_distance(R, np.zeros(3), np.zeros(4)), "broadcast"),
    "catch-end": (lambda: catch_distance(R, 1.3, 1.0, end=5), "end"),
    "catch-workers-0": (lambda: catch_distance(R, 1.3, 1.0, workers=0), "workers"),
    "catch-workers-str": (lambda: catch_distance(R, 1.3, 1.0, workers="2"), "workers"),
    "catch-engine": (lambda: catch_distance(R, 1.3, 1.0, engine=3), "engine"),
    "catch-weak-gravity": (lambda: catch_distance(ClimbingRobot(gravity=1e-12), 1.3, 3.0),
                           "thetadot0"),
    "grid-res-str": (lambda: compute_preimage_grid(R, (-1, 1), (-1, 1), "ab"), "resolution"),
    "grid-res-huge": (lambda: compute_preimage_grid(R, (-1, 1), (-1, 1), (10**6, 10**6)),
                      "resolution"),
    "grid-res-float": (lambda: compute_preimage_grid(R, (-1, 1), (-1, 1), 2.5), "resolution"),
    "grid-res-1": (lambda: compute_preimage_grid(R, (-1, 1), (-1, 1), 1), "resolution"),
    "grid-range": (lambda: compute_preimage_grid(R, (1, -1), (-1, 1), 10), "theta0_range"),
    "grid-range-nan": (lambda: compute_preimage_grid(R, (np.nan, 1), (-1, 1), 10),
                       "theta0_range"),
    "nominal-str": (lambda: nominal_state("x"), "Scenario"),
    "dynamics-complex": (lambda: R.dynamics(np.array([1j, 0]), np.array([0.0])), "real"),
    "dynamics-shape": (lambda: R.dynamics(np.zeros(3), np.zeros(1)), "shape"),
    "simulate-nan": (lambda: integrate.simulate(R, [np.nan, 0], np.zeros((3, 1)), 0.01), "x0"),
    "simulate-complex": (lambda: integrate.simulate(R, [1j, 0], np.zeros((3, 1)), 0.01), "x0"),
    "simulate-shape": (lambda: integrate.simulate(R, [0, 0, 0], np.zeros((3, 1)), 0.01), "x0"),
    "simulate-dt": (lambda: integrate.simulate(R, [0, 0], np.zeros((3, 1)), "a"), "dt"),
    "affine-complex": (lambda: AffineSystem(A * 1j, B, np.zeros(2)), "real"),
    "affine-nan": (lambda: AffineSystem(A * np.nan, B, np.zeros(2)), "finite"),
    "affine-shape": (lambda: AffineSystem(A, np.zeros((3, 1)), np.zeros(2)), "B"),
    "affine-str": (lambda: AffineSystem("A", B, np.zeros(2)), "A"),
    "polytope-complex": (lambda: Polytope(np.eye(2) * 1j, np.ones(2)), "real"),
    "polytope-nan": (lambda: Polytope(np.eye(2), np.array([np.nan, 1])), "finite"),
    "polytope-shape": (lambda: Polytope(np.eye(2), np.ones(3)), "g"),
    "polytope-str": (lambda: Polytope("x", "y"), "F"),
    "linearize-str": (lambda: linearize(R, "x", [0.0]), "x_op"),
    "linearize-complex": (lambda: linearize(R, [1j, 0], [0.0]), "x_op"),
    "checks-array-complex": (lambda: checks.array([1j], "v"), "v"),
    "checks-array-str": (lambda: checks.array("12", "v"), "v"),
    "checks-array-shape": (lambda: checks.array([1.0, 2.0], "v", (3,)), "v"),
    "checks-seed": (lambda: checks.seed(2**64, "seed"), "seed"),
    "checks-long-repr": (lambda: checks.finite("y" * 10**6, "k"), "k"),
    "limits-bad": (lambda: limits.set_limits(memory_mb=-1), "MEMORY"),
    "limits-str": (lambda: limits.set_limits(seconds="x"), "SECONDS"),
    "out-empty": (lambda: check_output_dir(""), "empty"),
    "out-int": (lambda: check_output_dir(5), "path"),
    "json-devzero": (lambda: read_json_file("/dev/zero"), "regular"),
}


@pytest.mark.parametrize("module,name,nargs", SYSTEM_FIRST)
@pytest.mark.parametrize("bad", [None, "arm", 1.5, {}, np.zeros(3)])
def test_a_non_system_is_refused_by_name(module, name, nargs, bad):
    with pytest.raises(RobustJumpError, match="system must be a Maneuver"):
        _core(module, name)(bad, *[0.0] * (nargs - 1))


@pytest.mark.parametrize("case", sorted(CASES))
def test_misuse_raises_only_package_errors(case):
    call, match = CASES[case]
    t0 = time.perf_counter()
    with pytest.raises(RobustJumpError) as info:
        call()
    assert time.perf_counter() - t0 < 10.0
    err = info.value
    assert isinstance(err, (ValueError, TypeError, RuntimeError, OSError, ImportError))
    assert match in str(err), str(err)
    assert len(str(err)) <= 400, len(str(err))


def test_resource_limit_error_carries_key_estimate_and_limit():
    with limits.override(memory_mb=1):
        with pytest.raises(ResourceLimitError) as info:
            compute_preimage_grid(R, (-1, 1), (-1, 1), 500)
    err = info.value
    assert err.limit == 1 and err.estimate > 1 and "resolution" in err.key
    assert isinstance(err, ValueError)
    # restored after the block
    assert limits.current().memory_mb == 4096


def test_the_catch_kernel_terminates_and_agrees_below_the_cutoff():
    """Fast spins the kernel still answers are answered as before; faster ones are refused."""
    w = np.array([-30.0, -3.0, 5.0, 40.0])
    th = np.full(4, 1.3)
    a = catch_distance(R, th, w).distance
    b = catch_distance(R, th, w, engine="numpy").distance
    np.testing.assert_allclose(a, b, atol=1e-9)
    for big in (1e9, 1e50, 1e90, 1e200):
        t0 = time.perf_counter()
        with pytest.raises(ResourceLimitError):
            catch_distance(R, 1.3, big)
        assert time.perf_counter() - t0 < 1.0


def test_an_endless_viability_iteration_is_refused_by_its_count():
    """``max_steps`` beyond the count limit is refused before the grid is built."""
    from robustjump.climbing.nonconvex import grid_bound
    from robustjump.climbing.scenario import Scenario

    t0 = time.perf_counter()
    with pytest.raises(ResourceLimitError, match="max_steps"):
        grid_bound(Scenario.paper(), max_steps=10**30)
    assert time.perf_counter() - t0 < 5.0
    with limits.override(count=10):
        with pytest.raises(ResourceLimitError, match="max_steps"):
            grid_bound(Scenario.paper(), max_steps=11)


def test_an_interval_too_long_for_dop853_is_a_solver_error_with_its_reason(recwarn):
    """An interval DOP853 cannot cross raises SolverError naming the cause, without a warning."""
    from robustjump.errors import SolverError

    with pytest.raises(SolverError, match=r"status -2 \(more than 100000 steps"):
        integrate.simulate(R, np.array([0.1, 0.0]), np.zeros((2, 1)), 1e30)
    assert not [w for w in recwarn if issubclass(w.category, UserWarning)]
