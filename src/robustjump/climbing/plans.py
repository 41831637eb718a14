"""Plans of the climbing robot on file, with the scenario they were made for.

Two sources: the ``summary.json`` of ``robustjump reproduce`` (every entry of its
``trajectories``, states integrated from ``start`` and ``torque``) and the plan files that
``robustjump plan`` writes (JSON or CSV, :meth:`robustjump.core.plan.Plan.load`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from robustjump.climbing.robot import ClimbingRobot
from robustjump.climbing.scenario import Scenario
from robustjump.config import check_shape
from robustjump.core import checks, limits
from robustjump.core.io import read_json_file
from robustjump.core.plan import Plan
from robustjump.errors import ConfigError, shorten

__all__ = ["PlanSet", "load_plans", "load_summary_plans", "load_plan_files"]


@dataclass(frozen=True)
class PlanSet:
    """Plans read from files and the scenario they were made for.

    Attributes
    ----------
    scenario : Scenario
        The scenario stored with the plans (the paper's when none is stored).
    plans : tuple of Plan
        Labelled by their ``summary.json`` key or their file's label (else its stem).
    source : str
        The file(s) read.
    """

    scenario: Scenario
    plans: tuple[Plan, ...]
    source: str


def load_summary_plans(summary_path: str | Path) -> PlanSet:
    """Read every entry of ``trajectories`` in a reproduce ``summary.json``.

    Parameters
    ----------
    summary_path : path
        The ``summary.json`` file, or the folder that holds it.

    Raises
    ------
    ConfigError
        If the file is missing, is not JSON, or an entry is malformed.
    """
    checks.path(summary_path, "summary_path")
    path = Path(summary_path)
    if path.is_dir():
        path = path / "summary.json"
    shown = repr(shorten(str(path)))
    if not path.exists():
        raise ConfigError(f"cannot read plans file {shown}: no such file; run `robustjump "
                          "reproduce` first or pass --plans DIR")
    data = read_json_file(path, f"plans file {shown}")
    if not isinstance(data, dict) or not isinstance(data.get("trajectories"), dict):
        raise ConfigError(f"plans file {shown} has no 'trajectories' table")
    if not data["trajectories"]:
        raise ConfigError(f"plans file {shown} has an empty 'trajectories' table")
    scenario = _stored_scenario(data.get("scenario"), f"{shown}: scenario")
    robot = ClimbingRobot.from_scenario(scenario)
    plans = tuple(
        _within_limit(Plan.from_compact(robot, entry, name, f"trajectories.{name}"), robot,
                      f"trajectories.{shorten(str(name))}")
        for name, entry in data["trajectories"].items()
    )
    return PlanSet(scenario=scenario, plans=plans, source=str(path))


def _stored_scenario(data: object, where: str) -> Scenario:
    """The scenario stored with plans, validated as a TOML file would be (paper if none)."""
    if data is None:
        return Scenario.paper()
    if not isinstance(data, dict):
        raise ConfigError(f"{where} must be a table, got {type(data).__name__}")
    check_shape(data, where)
    try:
        return Scenario.from_dict(data)
    except ConfigError as err:
        raise ConfigError(f"{where}: {err}") from err


def _within_limit(plan: Plan, robot: ClimbingRobot, where: str) -> Plan:
    """``plan`` when its torques respect the robot's limit (and its size the limits)."""
    limits.require(f"{where}.torque", count=float(plan.n_steps),
                   nbytes=float(plan.n_steps) * 512)
    peak = float(np.max(np.abs(plan.torque))) if plan.torque.size else 0.0
    if peak > robot.torque_limit * (1.0 + 1e-9) + 1e-12:
        raise ConfigError(f"{where}.torque reaches |torque| = {peak:.6g} N m, over "
                          f"robot.torque_limit = {robot.torque_limit:g} N m")
    return plan


def load_plan_files(paths: Sequence[str | Path]) -> PlanSet:
    """Read plan files (JSON or CSV, as ``robustjump plan`` writes them).

    The scenario is the one stored in the first JSON file's ``metadata.scenario``, else the
    paper's.  A plan without a label takes its file's stem.

    Raises
    ------
    ConfigError
        If a file cannot be read, two plans share a label, or the stored scenarios differ.
    """
    if not isinstance(paths, (list, tuple)):
        raise ConfigError(f"paths must be a list of paths, got {type(paths).__name__}")
    if not paths:
        raise ConfigError("no plan files given")
    plans: list[Plan] = []
    scenario: Scenario | None = None
    for p in paths:
        if not isinstance(p, (str, Path)) or not str(p).strip():
            raise ConfigError(f"plan file paths must be non-empty paths, got {p!r}")
        plan = Plan.load(p)
        if not plan.label:
            plan = Plan(plan.dt, plan.start, plan.torque, plan.states, plan.window_start_index,
                        plan.window_steps, Path(p).stem, plan.metadata, plan.state_names,
                        plan.input_names)
        stored = plan.metadata.get("scenario")
        if stored is not None:
            here = _stored_scenario(stored, f"{shorten(str(p))!r}: metadata.scenario")
            if scenario is not None and here != scenario:
                raise ConfigError(f"{str(p)!r} was made for another scenario than the plans "
                                  "before it; validate them separately")
            scenario = here
        plans.append(plan)
    labels = [p.label for p in plans]
    if len(set(labels)) != len(labels):
        raise ConfigError(f"the plans must have distinct labels, got "
                          f"{shorten(str(labels), 200)}")
    final = scenario if scenario is not None else Scenario.paper()
    robot = ClimbingRobot.from_scenario(final)
    for p, plan in zip(paths, plans, strict=True):
        _within_limit(plan, robot, f"plan {shorten(str(p))!r}")
    return PlanSet(scenario=final, plans=tuple(plans), source=", ".join(str(p) for p in paths))


def load_plans(source: str | Path | Sequence[str | Path]) -> PlanSet:
    """Plans from a reproduce folder / ``summary.json``, or from plan files.

    Parameters
    ----------
    source : path or sequence of paths
        A folder (its ``summary.json``), a ``summary.json``, or one or more ``.json`` /
        ``.csv`` plan files.
    """
    if isinstance(source, (str, Path)):
        paths: list[Any] = [source]
    elif isinstance(source, (list, tuple)):
        paths = list(source)
    else:
        raise ConfigError(f"source must be a path or a list of paths, got "
                          f"{type(source).__name__}")
    if len(paths) == 1 and isinstance(paths[0], (str, Path)):
        one = Path(paths[0])
        if one.is_dir() or one.name == "summary.json":
            return load_summary_plans(one)
        if one.suffix.lower() == ".json":
            try:
                data = read_json_file(one, f"plan file {shorten(str(one))!r}")
            except ConfigError:
                data = None  # Plan.load names the problem
            if isinstance(data, dict) and "trajectories" in data:
                return load_summary_plans(one)
    return load_plan_files(paths)
