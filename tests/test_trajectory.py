"""The swing trajectory object (robustjump.core.plan)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from robustjump.climbing.robot import ClimbingRobot
from robustjump.core.integrate import simulate as simulate_swing
from robustjump.core.plan import SwingTrajectory
from robustjump.errors import ConfigError, DimensionError

ROBOT = ClimbingRobot()


@pytest.fixture
def traj() -> SwingTrajectory:
    rng = np.random.default_rng(7)
    u = rng.uniform(-5, 5, 37)
    return SwingTrajectory.from_torque(
        ROBOT,
        (-math.pi / 2, 0.0),
        u,
        0.01,
        detach_index=30,
        label="test, run 1",
        metadata={"seed": 7},
    )


def test_from_torque_states_and_properties(traj):
    assert traj.n_steps == 37 and traj.states.shape == (38, 2)
    assert np.array_equal(traj.states, simulate_swing(ROBOT, traj.start, traj.torque, 0.01).states)
    assert traj.detach_time == pytest.approx(0.30)
    assert np.array_equal(traj.detach_state, traj.states[30])
    assert traj.duration == pytest.approx(0.37)
    assert traj.times[-1] == pytest.approx(0.37)
    assert traj.max_abs_torque() == pytest.approx(np.max(np.abs(traj.torque)))
    with pytest.raises(ValueError):
        traj.states[0, 0] = 1.0  # arrays are read-only


def test_validation_names_the_field(traj):
    with pytest.raises(DimensionError, match=r"states must have shape \(38, 2\)"):
        SwingTrajectory(0.01, traj.start, traj.torque, traj.states[:-1], 3)
    with pytest.raises(ConfigError, match="detach_index must be an integer in"):
        SwingTrajectory(0.01, traj.start, traj.torque, traj.states, 38)
    with pytest.raises(ConfigError, match="must equal states"):
        SwingTrajectory(0.01, traj.start + 1.0, traj.torque, traj.states, 3)
    with pytest.raises(ConfigError, match="dt must be"):
        SwingTrajectory(-0.01, traj.start, traj.torque, traj.states, 3)
    with pytest.raises(DimensionError, match="start must have shape"):
        SwingTrajectory(0.01, [0.0], traj.torque, traj.states, 3)


def test_json_round_trip_is_exact(traj, tmp_path):
    path = tmp_path / "t.json"
    traj.to_json(path)
    back = SwingTrajectory.from_json(path)
    assert back == traj
    assert back.metadata == {"seed": 7}
    assert back.label == "test, run 1"
    data = json.loads(path.read_text())
    assert data["format"] == "robustjump.swing_trajectory"
    assert SwingTrajectory.from_dict(traj.to_dict()) == traj


def test_csv_round_trip_is_exact(traj, tmp_path):
    path = tmp_path / "t.csv"
    traj.to_csv(path)
    lines = path.read_text().splitlines()
    assert lines[1] == "t,theta,thetadot,torque"
    assert len(lines) == 2 + traj.n_steps + 1  # comment, header, one row per instant
    assert lines[-1].endswith(",")  # no torque after the last instant
    back = SwingTrajectory.from_csv(path)
    assert back == traj


def test_csv_without_comment_line_infers_dt(traj, tmp_path):
    path = tmp_path / "t.csv"
    traj.to_csv(path)
    plain = tmp_path / "plain.csv"
    plain.write_text("\n".join(path.read_text().splitlines()[1:]) + "\n")
    back = SwingTrajectory.from_csv(plain)
    assert back.dt == pytest.approx(0.01, abs=1e-15)
    assert back.detach_index == traj.n_steps
    assert np.array_equal(back.torque, traj.torque)


def test_bad_files_raise_config_error(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(ConfigError, match="not valid JSON"):
        SwingTrajectory.from_json(bad)
    with pytest.raises(ConfigError, match="cannot read trajectory file"):
        SwingTrajectory.from_json(tmp_path / "missing.json")
    with pytest.raises(ConfigError, match="missing the key 'torque'"):
        SwingTrajectory.from_dict({"dt": 0.01, "detach_index": 0, "start": [0, 0], "states": []})
    with pytest.raises(ConfigError, match="format must be"):
        SwingTrajectory.from_dict({"format": "other"})
    csv = tmp_path / "bad.csv"
    csv.write_text("a,b\n1,2\n")
    with pytest.raises(ConfigError, match="expected the header"):
        SwingTrajectory.from_csv(csv)


def test_extended_holds_the_last_torque(traj):
    ext = traj.extended(ROBOT, 0.5)
    # 0.5 s after the detach instant (index 30) -> 30 + 50 steps
    assert ext.n_steps == 80 and ext.detach_index == 30
    assert np.array_equal(ext.torque[:37], traj.torque)
    assert np.all(ext.torque[37:] == traj.torque[-1])
    assert np.array_equal(ext.states[:38], traj.states)
    tail = simulate_swing(ROBOT, traj.states[-1], ext.torque[37:], 0.01).states
    assert np.array_equal(ext.states[37:], tail)
    # the whole extended trajectory is the nonlinear model's response to its torques
    assert np.allclose(ext.resimulated(ROBOT).states, ext.states, atol=1e-9)
    # already long enough: unchanged
    assert traj.extended(ROBOT, 0.05) is traj
    assert ext.extended(ROBOT, 0.5) is ext
    with pytest.raises(ConfigError, match="max_window"):
        traj.extended(ROBOT, -1.0)


def test_truncated(traj):
    short = traj.truncated(30)
    assert short.n_steps == 30 and np.array_equal(short.states, traj.states[:31])
    with pytest.raises(ConfigError, match="n_steps must be in"):
        traj.truncated(10)
