"""Misuse of every public callable of every module: only the package's exceptions.

The callables are found, not listed: every module of the package that has an ``__all__``
(walked with :mod:`pkgutil`), each callable of it defined by the package, and the
``from_*``/``load`` constructors of its classes.  So a new public function is covered
without editing this file.

Each callable gets every required argument bad at once (ten kinds of bad value).  Where
each required argument has a known good value (a robot, a scenario, a state, a step, ...),
it then gets one argument bad at a time, by keyword, with the others good.  Any exception
that is not a :class:`~robustjump.errors.RobustJumpError` fails the test, as does a call
that does not return within :data:`CALL_SECONDS`.
"""

from __future__ import annotations

import functools
import importlib
import inspect
import pkgutil
import signal
import time
import warnings
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np
import pytest

import robustjump
from robustjump import ClimbingRobot, Scenario
from robustjump.climbing.preimage import nominal_state
from robustjump.core import integrate, limits
from robustjump.errors import (
    EXIT_INTERNAL,
    EXIT_NO_ANSWER,
    RobustJumpError,
    SolverError,
    exit_status,
)
from robustjump.pipeline import PipelineError
from robustjump.throwing.arm import ThrowingArm
from robustjump.throwing.scenario import ThrowScenario

#: Modules not walked, with the reason.
SKIP_MODULES = {
    # importing it runs the command line
    "robustjump.__main__": "runs the CLI on import",
    # the command line and its commands: tests/test_hostile_cli.py
    "robustjump.cli": "command line",
    "robustjump.commands": "command line",
    # starts and stops Dask clusters: tests/test_route_dask.py
    "robustjump.routes.distributed": "launches a Dask cluster",
}

#: Callables that cannot be called meaningfully here, with the reason (qualified names).
SKIP_CALLABLES: dict[str, str] = {}

#: Longest a single call may take, s.
CALL_SECONDS = 5.0

BAD_ALL = [None, "x", float("nan"), -1.0, np.array([1 + 2j, 3j]), np.zeros((0,)),
           np.full((3, 3, 3), np.nan), {}, [[1, 2], [3]], 10**30]
BAD_ONE = [None, "x", float("nan"), np.array([1 + 2j, 3j]), [[1, 2], [3]], 10**30]

CONSTRUCTORS = ("from_dict", "from_toml", "load", "from_json", "from_npz", "from_scenario",
                "from_compact")


def _skipped(name: str) -> bool:
    return any(name == m or name.startswith(m + ".") for m in SKIP_MODULES)


@functools.lru_cache(maxsize=1)
def public_modules() -> list[str]:
    """Every module of the package with an ``__all__`` (the package itself first)."""
    out = ["robustjump"]
    for info in pkgutil.walk_packages(robustjump.__path__, "robustjump."):
        if _skipped(info.name):
            continue
        if hasattr(importlib.import_module(info.name), "__all__"):
            out.append(info.name)
    return out


@functools.lru_cache(maxsize=1)
def _owners() -> dict[int, str]:
    """Each public callable's module: the one defining it if that one is walked, else the
    first that lists it (so that a re-exported callable is tested once)."""
    listed: dict[str, set[int]] = {}
    for module in public_modules():
        mod = importlib.import_module(module)
        listed[module] = {id(getattr(mod, n, None)) for n in mod.__all__}
    out: dict[int, str] = {}
    for module in public_modules():
        mod = importlib.import_module(module)
        for name in mod.__all__:
            obj = getattr(mod, name, None)
            if obj is None or not callable(obj) or id(obj) in out:
                continue
            home = getattr(obj, "__module__", "") or ""
            if home.startswith("robustjump"):
                out[id(obj)] = home if id(obj) in listed.get(home, ()) else module
    return out


def public_callables(module: str) -> Iterator[tuple[str, Callable[..., Any]]]:
    """``(qualified name, callable)`` of the module's ``__all__`` that the package defines
    (a re-exported one only in the module that owns it, see :func:`_owners`)."""
    mod = importlib.import_module(module)
    owners = _owners()
    for name in mod.__all__:
        obj = getattr(mod, name, None)
        if obj is None or not callable(obj) or owners.get(id(obj)) != module:
            continue
        if inspect.isclass(obj):
            if issubclass(obj, BaseException) or getattr(obj, "_is_protocol", False):
                continue
            yield f"{module}.{name}", obj
            for meth in CONSTRUCTORS:
                if hasattr(obj, meth):
                    yield f"{module}.{name}.{meth}", getattr(obj, meth)
        else:
            yield f"{module}.{name}", obj


class _Timeout(Exception):
    pass


def _alarm(*_: Any) -> None:
    raise _Timeout()


def _call(f: Callable[..., Any], args: list[Any], kwargs: dict[str, Any],
          seconds: float = CALL_SECONDS) -> str | None:
    """None, or what was wrong: a foreign exception or a timeout."""
    old = signal.signal(signal.SIGALRM, _alarm)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        f(*args, **kwargs)
    except _Timeout:
        return f"no answer within {seconds:g} s"
    except RobustJumpError:
        pass
    except Exception as err:  # noqa: BLE001 - the foreign exception is the finding
        return f"{type(err).__name__}: {' '.join(str(err).split())[:120]}"
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        signal.signal(signal.SIGALRM, old)
    return None


@functools.lru_cache(maxsize=1)
def _good() -> dict[str, Any]:
    scenario = Scenario.paper()
    throw = ThrowScenario.embedded()
    return {"robot": ClimbingRobot.from_scenario(scenario), "scenario": scenario,
            "state": nominal_state(scenario), "throw": throw,
            "arm": ThrowingArm.from_scenario(throw)}


_NO = object()


def good_value(p: inspect.Parameter, arm: bool = False) -> Any:
    """A valid value for a parameter, judged by its annotation and name, or ``_NO``
    (``arm``: the call is about the throwing arm, whose states have 4 entries)."""
    g = _good()
    if arm and p.name in ("x0", "x", "state", "start", "nominal", "goal"):
        return np.array([-1.0, 0.5, 0.0, 0.0])
    if arm and p.name in ("u", "torque"):
        return np.zeros((3, 2))
    a = p.annotation if isinstance(p.annotation, str) else ""
    n = p.name
    if "ThrowingArm" in a or n == "arm":
        return g["arm"]
    if "ThrowScenario" in a:
        return g["throw"]
    if "ClimbingRobot" in a or "JumpModel" in a or "Maneuver" in a or n in ("robot", "model",
                                                                             "system"):
        return g["robot"]
    if a.startswith("Scenario") or n == "scenario":
        return g["scenario"]
    if n in ("x0", "x", "state", "start", "nominal", "x_op", "target", "goal"):
        return g["state"].copy()
    if n == "theta0":
        return float(g["state"][0])
    if n == "thetadot0":
        return float(g["state"][1])
    if n == "dt":
        return 0.01
    if n in ("u", "torque"):
        return np.zeros((3, 1))
    return _NO


def _parameters(f: Callable[..., Any]) -> list[inspect.Parameter] | None:
    try:
        sig = inspect.signature(f)
    except (TypeError, ValueError):
        return None
    kinds = (inspect.Parameter.POSITIONAL_ONLY, inspect.Parameter.POSITIONAL_OR_KEYWORD,
             inspect.Parameter.KEYWORD_ONLY)
    return [p for p in sig.parameters.values() if p.kind in kinds]


def foreign_exceptions(module: str) -> list[str]:
    """Every misuse of the module's public callables that raises a foreign exception."""
    found: list[str] = []
    for qual, f in public_callables(module):
        if qual in SKIP_CALLABLES:
            continue
        params = _parameters(f)
        if params is None:
            continue
        positional = [p for p in params if p.default is p.empty
                      and p.kind != p.KEYWORD_ONLY]
        keyword = [p.name for p in params if p.default is p.empty and p.kind == p.KEYWORD_ONLY]
        if inspect.isclass(f) and not positional:
            positional = [p for p in params if p.kind == p.POSITIONAL_OR_KEYWORD][:1]
        if positional or keyword:
            for bad in BAD_ALL:
                why = _call(f, [bad] * len(positional), {k: bad for k in keyword})
                if why:
                    found.append(f"{qual}(all {bad!r:.30}): {why}")
        required = [p for p in params if p.default is p.empty]
        arm = any(good_value(p) is _good()["arm"] for p in required)
        good = {p.name: good_value(p, arm) for p in required}
        if any(v is _NO for v in good.values()):
            continue
        t0 = time.perf_counter()
        why = _call(f, [], dict(good), seconds=1.0)
        if why or time.perf_counter() - t0 > 0.25:
            continue  # the good call itself is slow or refused: one bad argument says little
        for p in params:
            if p.kind == p.POSITIONAL_ONLY:
                continue
            for bad in BAD_ONE:
                why = _call(f, [], {**good, p.name: bad})
                if why:
                    found.append(f"{qual}({p.name}={bad!r:.30}): {why}")
    return found


def test_the_walk_finds_the_submodules():
    mods = public_modules()
    for expected in ("robustjump.climbing.preimage", "robustjump.climbing.flight",
                     "robustjump.climbing.catch", "robustjump.throwing.release",
                     "robustjump.core.iris", "robustjump.core.polytope", "robustjump.core.stats",
                     "robustjump.core.statespace", "robustjump.routes.config",
                     "robustjump.scenarios", "robustjump.views", "robustjump.report",
                     "robustjump.plots.style"):
        assert expected in mods
    assert not any(m.startswith("robustjump.commands") for m in mods)
    assert sum(1 for m in mods for _ in public_callables(m)) > 300


@pytest.mark.parametrize("module", public_modules())
def test_misuse_raises_only_package_errors(module, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # a bad path such as "x" is created here, if anywhere
    # limits.set_limits is among the callables: whatever it accepts is undone after
    with warnings.catch_warnings(), limits.override():
        warnings.simplefilter("ignore")
        found = foreign_exceptions(module)
    assert not found, f"{len(found)} foreign exception(s):\n" + "\n".join(found[:40])


# --------------------------------------------------------------------------- failures typed
class BlowUp:
    """``x' = x^2 + u``: from ``x = 1`` the state leaves every bound at ``t = 1``."""

    state_dim = 1
    input_dim = 1
    angle_coordinates = ()
    input_lower = np.array([-1.0])
    input_upper = np.array([1.0])

    def dynamics(self, x, u):
        x = np.asarray(x, float)
        return x * x + np.asarray(u, float)[..., :1] * 0.0


def _blow_up(dense: bool = False):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # scipy warns before it gives up
        return integrate.simulate(BlowUp(), [1.0], [[0.0]], 2.0, dense=dense)


@pytest.mark.parametrize("dense", [False, True])
def test_an_integration_that_cannot_finish_is_a_solver_error(dense):
    """DOP853 stopping on valid input is a solver without an answer (exit 3), not a bug."""
    with pytest.raises(SolverError, match="integration failed") as info:
        _blow_up(dense)
    assert info.value.solver == "dop853"
    assert exit_status(info.value) == EXIT_NO_ANSWER
    assert exit_status(PipelineError("plan", info.value)) == EXIT_NO_ANSWER


def test_a_broken_invariant_stays_an_internal_error():
    """A step that fails with a non-package error (a bug) exits 1, wrapped or not."""
    bug = RuntimeError("internal: the most-precise synthesis returned no gamma")
    assert exit_status(bug) == EXIT_INTERNAL
    assert exit_status(PipelineError("most_precise", bug)) == EXIT_INTERNAL


@pytest.mark.parametrize("failure,status,kind", [
    (lambda *a, **k: _blow_up(), EXIT_NO_ANSWER, "error: integration failed"),
    (lambda *a, **k: (_ for _ in ()).throw(RuntimeError("internal: no gamma")), EXIT_INTERNAL,
     "internal error: RuntimeError: internal: no gamma"),
])
def test_the_cli_maps_them_as_documented(tmp_path, monkeypatch, capsys, failure, status, kind):
    """README exit codes: 3 for a solver without an answer, 1 for an internal error; one line."""
    import robustjump.climbing.planner as planner
    from robustjump.cli import main

    monkeypatch.setattr(planner, "plan_swing", failure)
    code = main(["plan", "--out", str(tmp_path / "out"), "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == status
    assert len(err) == 1 and kind in err[0], err
