"""Scenario validation: every bad input is a ConfigError whose message names the field."""

import math

import pytest

from robustjump import ConfigError, RobustJumpError, Scenario
from robustjump.climbing.robot import ClimbingRobot
from robustjump.climbing.scenario import JumpParams, RobotParams


def _bad(data, match):
    with pytest.raises(ConfigError, match=match):
        Scenario.from_dict(data)


@pytest.mark.parametrize("key", ["length", "mass", "gravity", "torque_limit"])
@pytest.mark.parametrize("value", [0.0, -1.0])
def test_robot_values_must_be_positive(key, value):
    _bad({"robot": {key: value}}, rf"robot\.{key} must be > 0")


@pytest.mark.parametrize("value", [0.0, -0.1])
def test_catch_radius_must_be_positive(value):
    _bad({"jump": {"catch_radius": value}}, r"jump\.catch_radius must be > 0")


@pytest.mark.parametrize(
    "section,key,value",
    [
        ("robot", "length", math.nan),
        ("robot", "gravity", math.inf),
        ("robot", "torque_limit", -math.inf),
        ("jump", "catch_radius", math.nan),
        ("nominal", "theta0", math.inf),
        ("nominal", "thetadot0", math.nan),
        ("nominal", "thetadot0_hint", math.inf),
        ("synthesis", "dt", math.nan),
    ],
)
def test_non_finite_values(section, key, value):
    _bad({section: {key: value}}, rf"{section}\.{key} must be finite")


@pytest.mark.parametrize(
    "section,key,value,name",
    [
        ("jump", "peg_offset", [2.0, math.nan], r"jump\.peg_offset\[1\] must be finite"),
        ("start", "state", [math.inf, 0.0], r"start\.state\[0\] must be finite"),
        ("preimage", "theta0_range", [math.nan, 1.0], r"preimage\.theta0_range\[0\]"),
        ("preimage", "thetadot0_range", [-12.0, math.inf], r"preimage\.thetadot0_range\[1\]"),
    ],
)
def test_non_finite_vector_entries(section, key, value, name):
    _bad({section: {key: value}}, name)


@pytest.mark.parametrize("key", ["theta0_range", "thetadot0_range"])
@pytest.mark.parametrize("value", [[1.0, 1.0], [2.0, -2.0]])
def test_range_minimum_must_be_below_maximum(key, value):
    _bad({"preimage": {key: value}}, rf"preimage\.{key} must have minimum < maximum")


@pytest.mark.parametrize("value", [0, 3, -1, 2.0, "2", True])
def test_catch_end_must_be_1_or_2(value):
    _bad({"jump": {"catch_end": value}}, r"jump\.catch_end must be 1 or 2")


def test_unknown_keys_and_sections():
    _bad({"robot": {"lenght": 1.0}}, r"unknown key robot\.lenght")
    _bad({"robots": {}}, r"unknown section \[robots\]")


@pytest.mark.parametrize(
    "data,match",
    [
        ({"robot": {"length": "1.0"}}, r"robot\.length must be a number, got str"),
        ({"robot": {"mass": True}}, r"robot\.mass must be a number, got bool"),
        ({"robot": {"gravity": [1.62]}}, r"robot\.gravity must be a number, got list"),
        ({"jump": {"peg_offset": 2.0}}, r"jump\.peg_offset must be a list of 2 numbers"),
        ({"jump": {"peg_offset": [1.0, 2.0, 3.0]}}, r"jump\.peg_offset must have 2 entries"),
        ({"nominal": {"thetadot0": "fast"}}, r'nominal\.thetadot0 must be a number or "auto"'),
        ({"preimage": {"theta0_range": "wide"}}, r"preimage\.theta0_range must be a list"),
        ({"robot": 1.0}, r"\[robot\] must be a table"),
    ],
)
def test_wrong_types(data, match):
    _bad(data, match)


def test_malformed_and_missing_toml_files(tmp_path):
    p = tmp_path / "broken.toml"
    p.write_text("[robot]\nlength = = 1\n")
    with pytest.raises(ConfigError, match=r"broken\.toml.* is not valid TOML"):
        Scenario.from_toml(p)
    with pytest.raises(ConfigError, match=r"cannot read config file .*nothere\.toml"):
        Scenario.from_toml(tmp_path / "nothere.toml")
    q = tmp_path / "nan.toml"
    q.write_text("[robot]\ngravity = nan\n")
    with pytest.raises(ConfigError, match=r"robot\.gravity must be finite"):
        Scenario.from_toml(q)


def test_errors_are_typed_and_subclass_builtins():
    with pytest.raises(ValueError):
        RobotParams(length=-1.0)
    with pytest.raises(RobustJumpError):
        JumpParams(catch_end=5)


def test_paper_round_trips_through_toml(tmp_path):
    paper = Scenario.paper()
    path = tmp_path / "paper.toml"
    path.write_text(paper.to_toml())
    again = Scenario.from_toml(path)
    assert again == paper
    assert again.to_dict() == paper.to_dict()
    assert Scenario.from_dict(paper.to_dict()) == paper


def test_paper_values_and_partial_files(tmp_path):
    paper = Scenario.paper()
    assert paper.robot.gravity == 1.62 and paper.jump.peg_offset == (2.0, -2.0)
    assert paper.nominal.thetadot0 == "auto" and paper.jump.catch_end == 2
    p = tmp_path / "partial.toml"
    p.write_text("[robot]\ngravity = 1.7\n")
    sc = Scenario.from_toml(p)
    assert sc.robot.gravity == 1.7 and sc.jump == paper.jump
    assert ClimbingRobot.from_scenario(paper.replace(jump={"catch_end": 1})).catch_end == 1


# --------------------------------------------------------------------------- config machinery
def test_config_machinery_is_generic(tmp_path):
    """robustjump.config knows nothing of the robot: a toy two-section configuration."""
    from dataclasses import dataclass, field
    from typing import ClassVar

    from robustjump.config import SectionedConfig, section_to_dict, set_field
    from robustjump.core import checks

    @dataclass(frozen=True)
    class Arm:
        reach: float = 1.0
        joints: tuple[int, int] = (1, 2)

        def __post_init__(self):
            set_field(self, "reach", checks.positive(self.reach, "arm.reach"))
            set_field(self, "joints", tuple(self.joints))

    @dataclass(frozen=True)
    class Name:
        label: str = 'say "hi"'

    @dataclass(frozen=True)
    class Toy(SectionedConfig):
        SECTIONS: ClassVar[dict[str, type]] = {"arm": Arm, "name": Name}
        arm: Arm = field(default_factory=Arm)
        name: Name = field(default_factory=Name)

        def __post_init__(self):
            self.check_sections()

    toy = Toy.from_dict({"arm": {"reach": 2}})
    assert toy.arm.reach == 2.0 and toy.name == Name()
    assert section_to_dict(toy.arm) == {"reach": 2.0, "joints": [1, 2]}
    path = tmp_path / "toy.toml"
    path.write_text(toy.to_toml())
    assert Toy.from_toml(path) == toy
    assert toy.replace(arm={"reach": 3.0}).arm.reach == 3.0
    assert toy.with_sections(name=Name("x")).name.label == "x"
    with pytest.raises(ConfigError, match=r"arm\.reach must be > 0"):
        toy.replace(arm={"reach": -1.0})
    with pytest.raises(ConfigError, match=r"unknown key arm\.length; expected one of"):
        Toy.from_dict({"arm": {"length": 1.0}})
    with pytest.raises(ConfigError, match=r"unknown section \[leg\]"):
        toy.replace(leg={})
    with pytest.raises(ConfigError, match=r"\[name\] must be a table"):
        Toy.from_dict({"name": "bob"})
    with pytest.raises(ConfigError, match="arm must be a Arm"):
        Toy(arm=Name())


def test_toml_values_round_trip():
    import tomllib

    from robustjump.config import dump_toml

    data = {"s": {"text": 'a "quoted" \\ path', "flag": True, "x": 0.1, "n": 3,
                  "rows": [[1.0, 2.0], [3.0, 4.0]], "empty": []}}
    assert tomllib.loads(dump_toml(data)) == data
