"""Figure functions fed a JSON table with a bad entry deep inside refuse it by name."""

from __future__ import annotations

import copy
import random
from collections.abc import Iterator
from typing import Any

import figinputs as fi
import pytest

from robustjump.errors import ConfigError, RobustJumpError
from robustjump.plots import robustness as pr
from robustjump.plots import validation as pv

BAD: tuple[Any, ...] = (None, "x", [], {}, [1, "a"], True)


def _paths(node: Any, pre: tuple[Any, ...] = ()) -> Iterator[tuple[Any, ...]]:
    if isinstance(node, dict):
        for k, v in node.items():
            yield (*pre, k)
            yield from _paths(v, (*pre, k))
    elif isinstance(node, list):
        for i, v in enumerate(node[:2]):
            yield (*pre, i)
            yield from _paths(v, (*pre, i))


def _mutated(data: dict[str, Any], path: tuple[Any, ...], bad: Any) -> dict[str, Any]:
    out = copy.deepcopy(data)
    node = out
    for k in path[:-1]:
        node = node[k]
    if bad is _DELETE:
        node.pop(path[-1])
    else:
        node[path[-1]] = bad
    return out


_DELETE = object()
_VALIDATION = fi.validation(samples=2000)
_CHOICE, _ROBUST_VALIDATION = fi.robustness()
CASES = {
    "figure_jitter": (pv.figure_jitter, _VALIDATION),
    "figure_controller_rate": (pv.figure_controller_rate, _VALIDATION),
    "figure_torque_noise": (pv.figure_torque_noise, _VALIDATION),
    "figure_measurement_noise": (pv.figure_measurement_noise, _VALIDATION),
    "figure_robustness/choice": (lambda d: pr.figure_robustness(d, _ROBUST_VALIDATION), _CHOICE),
    "figure_robustness/validation": (lambda d: pr.figure_robustness(_CHOICE, d),
                                     _ROBUST_VALIDATION),
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_a_bad_nested_entry_raises_only_package_errors(name):
    draw, data = CASES[name]
    draw(copy.deepcopy(data))  # the intact table draws
    cases = [(p, b) for p in _paths(data) for b in (_DELETE, *BAD)]
    random.Random(name).shuffle(cases)
    refused = 0
    for path, bad in cases[:25]:
        try:
            draw(_mutated(data, path, bad))
        except RobustJumpError:
            refused += 1
        except Exception as err:  # pragma: no cover - the failure being tested
            pytest.fail(f"{name}: {path} = {bad!r} raised {type(err).__name__}: {err}")
    assert refused > 0


def test_the_refusal_names_the_function_the_table_and_the_entry():
    data = copy.deepcopy(_VALIDATION)
    name = next(iter(data["plans"]))
    del data["plans"][name]["controller_rate"]
    with pytest.raises(ConfigError, match=r"figure_controller_rate: not the content of "
                                          r"validation.json: missing key 'controller_rate'"):
        pv.figure_controller_rate(data)
