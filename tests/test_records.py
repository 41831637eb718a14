"""Every result saves and loads the same way (robustjump.core.record)."""

from __future__ import annotations

import importlib
import inspect
import json
import pkgutil
from dataclasses import dataclass
from typing import Any

import numpy as np
import pytest

import robustjump
from robustjump.climbing.anywhere import global_bound, global_window
from robustjump.climbing.robot import ClimbingRobot
from robustjump.climbing.scenario import Scenario
from robustjump.core.ellipsoid import max_volume_inscribed_ellipsoid
from robustjump.core.io import to_jsonable
from robustjump.core.iris import iris
from robustjump.core.mpc import MPCSettings
from robustjump.core.polytope import Polytope
from robustjump.core.record import Record, record_format
from robustjump.core.robustness import (
    Candidate,
    RobustnessChoice,
    RobustnessSettings,
    choose,
    score_plans,
)
from robustjump.core.scp import ScpSettings
from robustjump.core.stats import SuccessEstimate
from robustjump.core.tvlqr import LQRWeights, design_tvlqr
from robustjump.core.validation import ValidationSettings, validate_plans
from robustjump.core.windowcheck import WindowCheck
from robustjump.errors import ConfigError
from robustjump.pipeline import PipelineResult, StepFailure, run_pipeline
from robustjump.routes.config import Field, RouteParams
from robustjump.routes.distributed import FieldEvaluation
from robustjump.routes.jump import evaluate_jump
from robustjump.routes.screen import reach_bound
from robustjump.routes.search import plan_route

#: Classes with ``to_dict`` that are not records, and why.
NOT_RECORDS = {"SectionedConfig": "configuration, read and written as TOML",
               "FieldParams": "a table of a route file, read as TOML",
               "RouteConfig": "a route file, read as TOML"}


#: Records whose JSON is a lossy summary, and so have no load.
SUMMARIES = {"PipelineResult": "summary.json holds the figures of a run, not its arrays"}


def _classes_with_to_dict() -> dict[str, type]:
    found: dict[str, type] = {}
    for info in pkgutil.walk_packages(robustjump.__path__, "robustjump."):
        name = info.name
        if name in ("robustjump.cli", "robustjump.__main__", "robustjump.commands") or \
                name.startswith("robustjump.commands."):
            continue
        module = importlib.import_module(name)
        for _, cls in inspect.getmembers(module, inspect.isclass):
            if cls.__module__ == name and "to_dict" in vars(cls):
                found[cls.__qualname__] = cls
    return found


CLASSES = _classes_with_to_dict()


def test_every_result_type_saves_and_loads():
    assert len(CLASSES) > 30
    missing = [n for n, c in CLASSES.items() if n not in NOT_RECORDS and not (
        issubclass(c, Record) and (n in SUMMARIES or callable(getattr(c, "from_dict", None))))]
    assert missing == [], "classes with to_dict but without Record save/load/from_dict"
    assert set(NOT_RECORDS) <= set(CLASSES)
    tags = [record_format(c) for n, c in CLASSES.items() if n not in NOT_RECORDS]
    assert len(set(tags)) == len(tags)
    assert record_format(CLASSES["PlanResult"]) == "robustjump.plan_result"
    assert record_format(CLASSES["Plan"]) == "robustjump.plan"


# --------------------------------------------------------------------------- instances
def canonical(data: Any) -> str:
    """Exact text of a dict (NaN compares equal to NaN, every float bit for bit)."""
    return json.dumps(to_jsonable(data, strict=False), sort_keys=True)


@pytest.fixture(scope="module")
def run() -> PipelineResult:
    return run_pipeline(Scenario.paper(), preimage_resolution=30)


def _instances(run: PipelineResult) -> dict[str, list[Any]]:
    robot = ClimbingRobot.from_scenario(run.scenario)
    plan = run.plans["arbitrary"].plan
    nc = run.non_convex
    assert nc is not None and run.views is not None
    tri = Polytope(np.array([[-1.0, 0.0], [0.0, -1.0], [1.0, 1.0]]), np.array([0.0, 0.0, 1.0]))
    rng = np.random.default_rng(3)
    pts = rng.uniform(-2.0, 2.0, size=(400, 2))
    iris_res = iris(pts[np.linalg.norm(pts, axis=1) > 1.0],
                    Polytope.from_box(-2.0 * np.ones(2), 2.0 * np.ones(2)), [0.1, 0.0],
                    max_iterations=3)
    weights = LQRWeights(q=(10.0, 1.0), r=1.0, qf=(10.0, 1.0))
    ctrl = design_tvlqr(robot, plan.states, plan.torque, plan.dt, weights)
    views = run.views
    settings = ValidationSettings(samples=40, seed=2, jitter=(0.0, 0.02), controller_rates=(20.0,),
                                  torque_noise_levels=(0.0, 0.5), measurement_noise_scales=(1.0,))
    report = validate_plans(robot, [plan, run.plans["most_robust"].plan], settings)
    coarse = global_window(run.scenario, bound=global_bound(run.scenario, resolution=(628, 500)))
    field = Field(np.array([[0.0, 0.0], [2.0, -1.0]]), 0, 1)
    tiny = RouteParams(samples=50, resolution=(120, 96), starts=2, beam_width=2, scp_max_iter=3)
    jump = evaluate_jump(run.scenario, (2.0, -1.0), 2, tiny)
    empty = evaluate_jump(run.scenario, (0.0, 9.0), 1, tiny)
    ev = FieldEvaluation((jump, empty), 2, 1, reach_bound(run.scenario), 0, 2, 1.5)
    route = plan_route(field, [jump])
    rob = RobustnessSettings(headroom=(0.0, 0.5), margin=(0.0,), samples=30)
    scored = [run.plans["most_robust"].plan, run.plans["most_precise"].plan]
    ests = score_plans(robot, scored, settings, 30)
    cands = (Candidate(0.0, 0.0, 21, 0.21, ests[0], "a"),
             Candidate(0.5, 0.0, 10, 0.1, ests[1], "b"),
             Candidate(0.5, 0.01, 0, 0.0, None, "", "InfeasibleError: none"))
    return {
        "Field": [field],
        "ReachBound": [ev.bound],
        "JumpResult": [jump, empty],
        "PlanOutcome": [p for p in (jump.robust, jump.arbitrary) if p is not None],
        "FieldEvaluation": [ev],
        "Route": [route],
        "MPCSettings": [MPCSettings(), MPCSettings(lead=3, margin=0.01, block=2)],
        "RobustnessSettings": [rob, RobustnessSettings()],
        "Candidate": list(cands),
        "RobustnessChoice": [RobustnessChoice(rob, 0.1, 0, cands, choose(cands),
                                              {"note": "x"})],
        "GlobalWindow": [coarse],
        "KernelPath": [coarse.path],
        "PlanValidation": list(report.plans),
        "ValidationReport": [report],
        "PlanResult": [run.plan],
        "Reachability": [run.plan.reachability],
        "PreimageGrid": [run.preimage.grid, views.zoom],
        "Certificate": [run.subset.subset.certificate],
        "Ellipsoid": [iris_res.ellipsoid],
        "InscribedEllipsoid": [max_volume_inscribed_ellipsoid(tri.F, tri.g)],
        "IrisResult": [iris_res],
        "NoiseModel": [ValidationSettings().noise],
        "Plan": [p.plan for p in run.plans.values()],
        "RobustEntrySets": [run.robust.entry_sets],
        "Polytope": [run.subset.polytope, tri],
        "ScpSettings": [ScpSettings(max_iter=7, margin=0.003)],
        "NonConvexResult": [nc.result],
        "SuccessEstimate": [SuccessEstimate(7, 10, 0.4, 0.9)],
        "ConvexSubsetResult": [run.subset.subset],
        "SynthesisResult": [run.robust.most_robust, run.most_precise],
        "AffineSystem": [run.subset.dsys],
        "ContinuousAffineSystem": [run.subset.csys],
        "TimeInSet": [views.swing.stay],
        "LQRWeights": [weights, LQRWeights()],
        "TimeVaryingLQR": [ctrl],
        "ValidationSettings": [ValidationSettings(), ValidationSettings(samples=50, seed=3)],
        "ViabilityResult": [nc.viability],
        "WindowCheck": [WindowCheck.from_dict(nc.result.verification["window_check"])],
        "PlanMetrics": [p.metrics for p in run.plans.values()],
        "PlanCurves": [p.curves for p in run.plans.values()],
        "EvaluatedPlan": list(run.plans.values()),
        "StepFailure": [StepFailure("s", "part", "InfeasibleError", "why")],
        "PreimageStep": [run.preimage],
        "ConvexSubsetStep": [run.subset],
        "RobustWindowStep": [run.robust],
        "TradeoffStep": [run.tradeoff],
        "NonConvexStep": [nc],
        "GlobalStep": [run.global_jump],
        "FigureViews": [views],
        "SwingView": [views.swing],
        "JumpFrames": [views.jump],
    }


def test_every_record_round_trips_exactly(run, tmp_path):
    instances = _instances(run)
    assert set(instances) | set(SUMMARIES) == set(CLASSES) - set(NOT_RECORDS)
    for name, objs in instances.items():
        cls = CLASSES[name]
        for i, obj in enumerate(objs):
            assert type(obj) is cls, name
            suffixes = (".json", *cls.RECORD_SUFFIXES)
            for suffix in suffixes:
                path = tmp_path / f"{name}{i}{suffix}"
                assert obj.save(path) == path
                back = cls.load(path)
                assert type(back) is cls
                assert canonical(back.to_dict()) == canonical(obj.to_dict()), (name, suffix)
            assert canonical(cls.from_dict(obj.to_dict()).to_dict()) == canonical(
                obj.to_dict()), name
            data = json.loads((tmp_path / f"{name}{i}.json").read_text())
            assert data["format"] == record_format(cls), name
            assert list(tmp_path.glob(".*partial")) == []


def test_pipeline_result_saves_its_summary(run, tmp_path):
    from robustjump.core.io import write_json

    run.save(tmp_path / "summary.json")
    write_json(tmp_path / "ref.json", run.to_dict())
    assert (tmp_path / "summary.json").read_bytes() == (tmp_path / "ref.json").read_bytes()
    with pytest.raises(ConfigError, match="summary.json"):
        PipelineResult.load(tmp_path / "summary.json")


def test_plan_files_keep_their_bytes(run, tmp_path):
    plan = run.plans["arbitrary"].plan
    plan.save(tmp_path / "a.json")
    assert (tmp_path / "a.json").read_text() == json.dumps(plan.to_dict(), indent=2) + "\n"
    # files written before the format tag existed still load
    untagged = {k: v for k, v in plan.to_dict().items() if k != "format"}
    (tmp_path / "old.json").write_text(json.dumps(untagged))
    assert type(plan).load(tmp_path / "old.json") == plan


# --------------------------------------------------------------------------- the writer
@dataclass(frozen=True)
class Pair(Record):
    a: float
    b: float

    def to_dict(self) -> dict[str, Any]:
        if self.b < 0:
            raise RuntimeError("cannot serialise a negative b")
        return {"a": self.a, "b": self.b}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Pair:
        return cls(float(data["a"]), float(data["b"]))


def test_floats_and_non_finite_values_round_trip_exactly(tmp_path):
    p = Pair(0.1 + 0.2, float("inf"))
    p.save(tmp_path / "p.json")
    back = Pair.load(tmp_path / "p.json")
    assert back.a == 0.30000000000000004 and back.b == float("inf")
    text = (tmp_path / "p.json").read_text()
    assert json.loads(text)["format"] == "robustjump.pair"
    nan = Pair.load(tmp_path / "p.json")
    assert nan == back


def test_a_failed_save_leaves_the_existing_file_untouched(tmp_path):
    path = tmp_path / "p.json"
    Pair(1.0, 2.0).save(path)
    before = path.read_bytes()
    with pytest.raises(RuntimeError, match="negative"):
        Pair(1.0, -1.0).save(path)
    assert path.read_bytes() == before
    # a writer that fails half-way leaves neither a half file nor its temporary file
    from robustjump.core.record import atomic_write

    def half(tmp):
        tmp.write_text('{"a": 1')
        raise OSError("disk full")

    with pytest.raises(OSError, match="disk full"):
        atomic_write(path, half)
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["p.json"]


def test_malformed_files_raise_config_error_naming_the_file(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(ConfigError, match=r"pair file .*bad\.json.* is not valid JSON"):
        Pair.load(bad)
    with pytest.raises(ConfigError, match=r"cannot read pair file .*missing\.json"):
        Pair.load(tmp_path / "missing.json")
    other = tmp_path / "other.json"
    SuccessEstimate(1, 2, 0.1, 0.9).save(other)
    with pytest.raises(ConfigError, match=r"other\.json.*'robustjump.success_estimate' is "
                                          r"not 'robustjump.pair'"):
        Pair.load(other)
    lacking = tmp_path / "lacking.json"
    lacking.write_text('{"format": "robustjump.pair", "a": 1.0}')
    with pytest.raises(ConfigError, match=r"lacking\.json.*missing key 'b'"):
        Pair.load(lacking)
    listed = tmp_path / "list.json"
    listed.write_text("[1, 2]")
    with pytest.raises(ConfigError, match="expected a JSON object"):
        Pair.load(listed)
    with pytest.raises(ConfigError, match="suffix must be .json"):
        Pair(1.0, 2.0).save(tmp_path / "p.txt")
