"""The plan object (robustjump.core.plan)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from robustjump.climbing.robot import ClimbingRobot
from robustjump.core.integrate import simulate
from robustjump.core.plan import Plan
from robustjump.errors import ConfigError, DimensionError

ROBOT = ClimbingRobot()


@pytest.fixture
def traj() -> Plan:
    rng = np.random.default_rng(7)
    u = rng.uniform(-5, 5, 37)
    return Plan.from_inputs(
        ROBOT,
        (-math.pi / 2, 0.0),
        u,
        0.01,
        window_start_index=30,
        label="test, run 1",
        metadata={"seed": 7},
    )


def test_from_torque_states_and_properties(traj):
    assert traj.n_steps == 37 and traj.states.shape == (38, 2)
    assert np.array_equal(traj.states, simulate(ROBOT, traj.start, traj.torque, 0.01).states)
    assert traj.detach_time == pytest.approx(0.30)
    assert np.array_equal(traj.detach_state, traj.states[30])
    assert traj.duration == pytest.approx(0.37)
    assert traj.times[-1] == pytest.approx(0.37)
    assert traj.max_abs_torque() == pytest.approx(np.max(np.abs(traj.torque)))
    with pytest.raises(ValueError):
        traj.states[0, 0] = 1.0  # arrays are read-only


def test_validation_names_the_field(traj):
    with pytest.raises(DimensionError, match=r"states must have shape \(38, 2\)"):
        Plan(0.01, traj.start, traj.torque, traj.states[:-1], 3)
    with pytest.raises(ConfigError, match="window_start_index must be an integer"):
        Plan(0.01, traj.start, traj.torque, traj.states, 38)
    with pytest.raises(ConfigError, match="must equal states"):
        Plan(0.01, traj.start + 1.0, traj.torque, traj.states, 3)
    with pytest.raises(ConfigError, match="dt must be"):
        Plan(-0.01, traj.start, traj.torque, traj.states, 3)
    with pytest.raises(DimensionError, match="start must have shape"):
        Plan(0.01, [0.0], traj.torque, traj.states, 3)


def test_json_round_trip_is_exact(traj, tmp_path):
    path = tmp_path / "t.json"
    traj.save(path)
    back = Plan.load(path)
    assert back == traj
    assert back.metadata == {"seed": 7}
    assert back.label == "test, run 1"
    data = json.loads(path.read_text())
    assert data["format"] == "robustjump.plan"
    assert Plan.from_dict(traj.to_dict()) == traj


def test_csv_round_trip_is_exact(traj, tmp_path):
    path = tmp_path / "t.csv"
    traj.to_csv(path)
    lines = path.read_text().splitlines()
    assert lines[1] == "t,theta,thetadot,torque"
    assert len(lines) == 2 + traj.n_steps + 1  # comment, header, one row per instant
    assert lines[-1].endswith(",")  # no torque after the last instant
    back = Plan.from_csv(path)
    assert back == traj


def test_csv_without_comment_line_infers_dt(traj, tmp_path):
    path = tmp_path / "t.csv"
    traj.to_csv(path)
    plain = tmp_path / "plain.csv"
    plain.write_text("\n".join(path.read_text().splitlines()[1:]) + "\n")
    back = Plan.from_csv(plain)
    assert back.dt == pytest.approx(0.01, abs=1e-15)
    assert back.detach_index == traj.n_steps
    assert np.array_equal(back.torque, traj.torque)


def test_bad_files_raise_config_error(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(ConfigError, match="not valid JSON"):
        Plan.load(bad)
    with pytest.raises(ConfigError, match="cannot read plan file"):
        Plan.load(tmp_path / "missing.json")
    with pytest.raises(ConfigError, match="missing the key 'torque'"):
        Plan.from_dict({"dt": 0.01, "detach_index": 0, "start": [0, 0], "states": []})
    with pytest.raises(ConfigError, match="format must be"):
        Plan.from_dict({"format": "other"})
    csv = tmp_path / "bad.csv"
    csv.write_text("a,b\n1,2\n")
    with pytest.raises(ConfigError, match="expected the header"):
        Plan.from_csv(csv)


def test_extended_holds_the_last_torque(traj):
    ext = traj.extended(ROBOT, 0.5)
    # 0.5 s after the detach instant (index 30) -> 30 + 50 steps
    assert ext.n_steps == 80 and ext.detach_index == 30
    assert np.array_equal(ext.torque[:37], traj.torque)
    assert np.all(ext.torque[37:] == traj.torque[-1])
    assert np.array_equal(ext.states[:38], traj.states)
    tail = simulate(ROBOT, traj.states[-1], ext.torque[37:], 0.01).states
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
    assert traj.truncated(37) == traj


# --------------------------------------------------------------------------- any system
class Cart:
    """Three states (x, v, phi) and two inputs: xdot = v, vdot = u0, phidot = u1 - phi."""

    state_dim = 3
    input_dim = 2
    angle_coordinates = (2,)
    state_names = ("x", "v", "phi")
    input_names = ("force", "rate")
    state_units = ("m", "m/s", "rad")
    input_units = ("N", "rad/s")
    input_lower = np.array([-1.0, -1.0])
    input_upper = np.array([1.0, 1.0])

    def dynamics(self, x, u):
        x, u = np.asarray(x, float), np.asarray(u, float)
        v, phi = np.broadcast_arrays(x[..., 1], x[..., 2])
        return np.stack(np.broadcast_arrays(v, u[..., 0], u[..., 1] - phi), axis=-1)


def _cart_exact(x0, u, dt):
    """Closed-form states of :class:`Cart` under a piecewise-constant input."""
    x, v, phi = x0
    out = [(x, v, phi)]
    for a, r in u:
        x, v = x + v * dt + 0.5 * a * dt * dt, v + a * dt
        phi = r + (phi - r) * math.exp(-dt)
        out.append((x, v, phi))
    return np.array(out)


def test_plan_of_a_three_state_two_input_system(tmp_path):
    cart = Cart()
    rng = np.random.default_rng(3)
    u = rng.uniform(-1, 1, (12, 2))
    plan = Plan.from_inputs(cart, (0.5, -1.0, 0.2), u, 0.05, window_start_index=4,
                            window_steps=5, label="cart")
    assert plan.torque.shape == (12, 2) and plan.states.shape == (13, 3)
    np.testing.assert_allclose(plan.states, _cart_exact((0.5, -1.0, 0.2), u, 0.05), atol=1e-9)
    assert plan.detach_index == 6 and plan.detach_time == pytest.approx(6.5 * 0.05)
    assert plan.window_end_index == 9 and plan.window_duration == pytest.approx(0.25)
    for suffix in (".json", ".csv"):
        path = tmp_path / f"cart{suffix}"
        plan.save(path)
        back = Plan.load(path)
        assert back == plan
        assert back.state_names == ("x", "v", "phi")
        assert back.input_names == ("force", "rate")
    header = (tmp_path / "cart.csv").read_text().splitlines()[1]
    assert header == "t,x,v,phi,force,rate"
    ext = plan.extended(cart, 0.5)  # 0.5 s after instant 6: 16 steps
    assert ext.n_steps == 16 and np.all(ext.torque[12:] == u[-1])
    np.testing.assert_allclose(ext.states, _cart_exact((0.5, -1.0, 0.2), ext.torque, 0.05),
                               atol=1e-9)
    with pytest.raises(ConfigError, match="window_steps must be an integer"):
        Plan(0.05, plan.start, plan.torque, plan.states, 10, 5)
    with pytest.raises(ConfigError, match="suffix"):
        plan.save(tmp_path / "cart.txt")
    # without names the columns are x0.. and u0..
    bare = Plan(0.05, plan.start, plan.torque, plan.states, 4, 5)
    bare.to_csv(tmp_path / "bare.csv")
    assert (tmp_path / "bare.csv").read_text().splitlines()[1] == "t,x0,x1,x2,u0,u1"
    assert Plan.from_csv(tmp_path / "bare.csv") == bare


def test_files_of_the_earlier_swing_trajectory_format_load(traj, tmp_path):
    legacy = {
        "format": "robustjump.swing_trajectory", "label": "old", "dt": 0.01,
        "detach_index": 30, "start": traj.start.tolist(),
        "torque": traj.torque[:, 0].tolist(), "states": traj.states.tolist(),
        "metadata": {"seed": 7},
    }
    (tmp_path / "old.json").write_text(json.dumps(legacy))
    back = Plan.load(tmp_path / "old.json")
    assert back.window_start_index == 30 and back.window_steps == 0
    assert np.array_equal(back.torque, traj.torque) and back.metadata == {"seed": 7}
    rows = ["# robustjump swing trajectory: dt=0.01, detach_index=30, label=a, b",
            "t,theta,thetadot,torque"]
    for k in range(traj.n_steps + 1):
        tau = repr(float(traj.torque[k, 0])) if k < traj.n_steps else ""
        th, om = traj.states[k]
        rows.append(f"{k * 0.01!r},{float(th)!r},{float(om)!r},{tau}")
    (tmp_path / "old.csv").write_text("\n".join(rows) + "\n")
    old = Plan.load(tmp_path / "old.csv")
    assert old.label == "a, b" and old.detach_index == 30
    assert np.array_equal(old.states, traj.states) and np.array_equal(old.torque, traj.torque)
