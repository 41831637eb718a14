"""The throw's scenario: its keys, the embedded defaults, refusals, and the dispatcher."""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

import pytest

from robustjump.climbing.scenario import Scenario
from robustjump.errors import ConfigError
from robustjump.scenarios import load_scenario, system_of
from robustjump.throwing.scenario import ThrowScenario

ROOT = Path(__file__).resolve().parents[1]
KEYS = {
    "arm": {"link_lengths", "link_masses", "ball_mass", "torque_limits", "joint_rate_limits",
            "gravity"},
    "target": {"x", "y", "half_width"},
    "release": {"delay_max"},
    "start": {"state"},
    "synthesis": {"dt", "max_window", "swing_patience", "swing_pumping"},
    "nominal": {"release"},
}


def test_exactly_the_keys_of_the_format() -> None:
    s = ThrowScenario.embedded()
    d = s.resolved_dict()
    assert d["system"] == "throw"
    assert {k: set(v) for k, v in d.items() if k != "system"} == KEYS


def test_embedded_values_and_defaults_agree() -> None:
    s = ThrowScenario.embedded()
    assert s == ThrowScenario() == ThrowScenario.from_dict({})
    assert s.arm.link_lengths == (0.5, 0.5) and s.arm.link_masses == (2.0, 1.0)
    assert s.arm.ball_mass == 0.1 and s.arm.torque_limits == (40.0, 20.0)
    assert s.arm.joint_rate_limits == (30.0, 30.0) and s.arm.gravity == 9.81
    assert (s.target.x, s.target.y, s.target.half_width) == (2.5, 0.0, 0.05)
    assert s.release.delay_max == 0.04 and s.synthesis.dt == 0.005
    assert s.nominal.release == "auto"


def test_missing_keys_take_embedded_values_and_toml_round_trips(tmp_path: Path) -> None:
    s = ThrowScenario.from_dict({"system": "throw", "target": {"x": 3.0}})
    assert s.target.x == 3.0 and s.target.y == 0.0 and s.arm == ThrowScenario().arm
    path = tmp_path / "t.toml"
    path.write_text(s.to_toml(), "utf-8")
    assert ThrowScenario.from_toml(path) == s
    assert isinstance(load_scenario(path), ThrowScenario)
    assert load_scenario(path) == s
    assert tomllib.loads(s.to_toml())["system"] == "throw"


@pytest.mark.parametrize(
    ("data", "named"),
    [
        ({"arm": {"link_length": [0.5, 0.5]}}, "arm.link_length"),
        ({"target": {"radius": 0.1}}, "target.radius"),
        ({"basket": {}}, "[basket]"),
        ({"arm": {"torque_limits": [40.0, -1.0]}}, "arm.torque_limits"),
        ({"arm": {"link_masses": [1.0]}}, "arm.link_masses"),
        ({"arm": {"torque_limits": [1e300, 1e300]}}, "arm.torque_limits must be within"),
        ({"arm": {"torque_limits": [40.0, 1e13]}}, "arm.torque_limits must be within"),
        ({"arm": {"gravity": 0.0}}, "arm.gravity"),
        ({"target": {"half_width": 0.0}}, "target.half_width"),
        ({"release": {"delay_max": -0.1}}, "release.delay_max"),
        ({"release": {"delay_max": 0.6}}, "release.delay_max"),
        ({"start": {"state": [0.0, 0.0]}}, "start.state"),
        ({"start": {"state": [0.0, 0.0, 40.0, 0.0]}}, "start.state"),
        ({"synthesis": {"dt": 0.0}}, "synthesis.dt"),
        ({"synthesis": {"max_window": 0.001}}, "synthesis.max_window"),
        ({"nominal": {"release": "fast"}}, "nominal.release"),
        ({"nominal": {"release": [1.0, 2.0, 3.0]}}, "nominal.release"),
        ({"target": {"x": 0.5}}, "reach"),
        ({"system": "climbing"}, "system"),
    ],
)
def test_refusals_name_the_key(data: dict, named: str) -> None:
    with pytest.raises(ConfigError, match=re.escape(named)):
        ThrowScenario.from_dict(data)


@pytest.mark.parametrize(("key", "value"), [("torque_limits", (1e300, 20.0)),
                                            ("link_masses", (2.0, 1e300)),
                                            ("link_lengths", (1e-9, 0.5)), ("ball_mass", 1e7)])
def test_the_arm_model_refuses_sizes_its_dynamics_cannot_hold(key: str, value) -> None:
    """The model checks the scenario's ranges itself, for direct API callers."""
    from robustjump.throwing.arm import ThrowingArm

    with pytest.raises(ConfigError, match=f"^{key} must be within"):
        ThrowingArm(**{key: value})


def test_dispatcher_picks_the_system() -> None:
    assert isinstance(load_scenario({}), Scenario)
    assert isinstance(load_scenario({"system": "climbing"}), Scenario)
    assert load_scenario({"system": "climbing"}) == Scenario.from_dict({})
    assert isinstance(load_scenario({"system": "throw"}), ThrowScenario)
    assert Scenario.from_dict({"system": "climbing"}) == Scenario.from_dict({})
    with pytest.raises(ConfigError, match="system"):
        Scenario.from_dict({"system": "throw"})
    with pytest.raises(ConfigError, match="system must be one of"):
        system_of({"system": "juggle"})
    with pytest.raises(ConfigError, match="unknown key arm.mass"):
        load_scenario({"system": "throw", "arm": {"mass": 1.0}})


def _throw_tables(text: str) -> dict[str, dict[str, str]]:
    body = text[text.index('# The throw (`system = "throw"`)'):]
    out = {}
    for section, rows in re.findall(r"(?m)^### `\[(\w+)\]`\n(.*?)(?=^### |\Z)", body, re.S):
        out[section] = dict(re.findall(r"(?m)^\| `(\w+)` \| `?(.*?)`? \| .* \|$", rows))
    return out


def test_configuration_reference_lists_every_key_with_its_default() -> None:
    tables = _throw_tables((ROOT / "docs" / "configuration.md").read_text("utf-8"))
    values = ThrowScenario.embedded().to_dict()
    assert set(tables) == set(values)
    for section, keys in values.items():
        assert set(tables[section]) == set(keys), section
        for key, cell in tables[section].items():
            assert tomllib.loads(f"v = {cell}")["v"] == pytest.approx(keys[key]) if not \
                isinstance(keys[key], str) else tomllib.loads(f"v = {cell}")["v"] == keys[key]


def test_reproduce_picks_the_system_from_the_flag_or_the_file(tmp_path: Path) -> None:
    import argparse

    from robustjump.cli import build_parser
    from robustjump.commands.reproduce_throw import chosen_system

    throw = tmp_path / "throw.toml"
    throw.write_text(ThrowScenario.embedded().to_toml(), "utf-8")
    climb = tmp_path / "climb.toml"
    climb.write_text('system = "climbing"\n', "utf-8")
    plain = tmp_path / "plain.toml"
    plain.write_text("[robot]\nmass = 2.0\n", "utf-8")
    ns = argparse.Namespace
    assert chosen_system(ns(config=None, system=None)) == "climbing"
    assert chosen_system(ns(config=None, system="throw")) == "throw"
    assert chosen_system(ns(config=str(throw), system=None)) == "throw"
    assert chosen_system(ns(config=str(throw), system="throw")) == "throw"
    assert chosen_system(ns(config=str(climb), system=None)) == "climbing"
    assert chosen_system(ns(config=str(plain), system=None)) == "climbing"
    with pytest.raises(ConfigError, match="contradicts"):
        chosen_system(ns(config=str(climb), system="throw"))
    args = build_parser().parse_args(["reproduce", "--system", "throw", "--out", "x"])
    assert args.system == "throw"
