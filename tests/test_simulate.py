"""Nonlinear rollouts of the swing (robustjump.core.integrate) and time-in-set
(robustjump.core.timing)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from robustjump.climbing.preimage import nominal_state
from robustjump.climbing.robot import ClimbingRobot
from robustjump.core.integrate import rollout
from robustjump.core.integrate import simulate as simulate_swing
from robustjump.core.timing import TimeInSet, time_in_set
from robustjump.errors import ConfigError, DimensionError

ROBOT = ClimbingRobot()  # the paper's robot: L = 1, m = 1, g = 1.62, |tau| <= 5
#: Gravity so weak that the swing is a free rotor over a few seconds (error ~ 1e-12 rad).
ROTOR = ClimbingRobot(gravity=1e-12)


def energy(robot: ClimbingRobot, x: np.ndarray) -> np.ndarray:
    """Kinetic + potential energy of the swinging end (end 1 is on the pivot)."""
    return 0.5 * robot.inertia * x[..., 1] ** 2 + robot.mass * robot.gravity * robot.length * (
        np.sin(x[..., 0])
    )


# --------------------------------------------------------------------------- simulate_swing
def test_small_oscillation_matches_closed_form():
    # Linearised about the hanging state: phi'' = -(g/L) phi, phi = theta + pi/2.
    # With amplitude 1e-4 the nonlinear correction is O(phi0^3) ~ 1e-13 rad.
    phi0, dt, n = 1e-4, 0.01, 300
    sim = simulate_swing(ROBOT, (-math.pi / 2 + phi0, 0.0), np.zeros(n), dt)
    w = math.sqrt(ROBOT.gravity / ROBOT.length)
    t = sim.times
    assert np.allclose(sim.states[:, 0] + math.pi / 2, phi0 * np.cos(w * t), atol=1e-11)
    assert np.allclose(sim.states[:, 1], -phi0 * w * np.sin(w * t), atol=1e-11)


def test_work_energy_balance_under_piecewise_torque():
    # Each step: E_{k+1} - E_k = tau_k (theta_{k+1} - theta_k), exactly.
    rng = np.random.default_rng(1)
    u = rng.uniform(-5, 5, 200)
    sim = simulate_swing(ROBOT, (-1.2, 0.5), u, 0.01)
    dE = np.diff(energy(ROBOT, sim.states))
    work = u * np.diff(sim.states[:, 0])
    assert np.max(np.abs(dE - work)) < 1e-9


def test_constant_torque_matches_independent_integration():
    # One smooth ODE (no torque switches): solve_ivp on robot.swing_rhs over the whole span.
    n, dt, tau = 150, 0.01, 2.5
    sim = simulate_swing(ROBOT, (-1.0, 0.3), np.full(n, tau), dt)
    ref = solve_ivp(
        lambda _t, x: ROBOT.swing_rhs(x, tau),
        (0.0, n * dt),
        [-1.0, 0.3],
        method="Radau",
        rtol=1e-12,
        atol=1e-13,
        t_eval=sim.times,
    )
    assert np.allclose(ref.y.T, sim.states, atol=1e-8)


def test_dense_output_agrees_with_states_and_between_instants():
    rng = np.random.default_rng(2)
    u = rng.uniform(-5, 5, 40)
    sim = simulate_swing(ROBOT, (0.2, -1.0), u, 0.01, dense=True)
    fast = simulate_swing(ROBOT, (0.2, -1.0), u, 0.01)
    assert np.allclose(sim.states, fast.states, atol=1e-9)
    assert np.allclose(sim.dense(sim.times), sim.states, atol=1e-9)
    # mid-interval state: integrate interval 17 up to its middle independently
    mid = 17.5 * 0.01
    ref = simulate_swing(ROBOT, sim.states[17], [u[17]], 0.005).states[-1]
    assert np.allclose(sim.dense(mid), ref, atol=1e-9)
    assert sim.dense(np.zeros((3, 4))).shape == (3, 4, 2)
    with pytest.raises(ConfigError, match="t must lie in"):
        sim.dense(1.0)


def test_simulate_swing_rejects_bad_arguments():
    with pytest.raises(DimensionError, match="x0 must have shape"):
        simulate_swing(ROBOT, [0.0, 0.0, 0.0], [0.0], 0.01)
    with pytest.raises(DimensionError, match="u must have shape"):
        simulate_swing(ROBOT, [0.0, 0.0], [[0.0, 1.0]], 0.01)
    with pytest.raises(ConfigError, match="dt must be"):
        simulate_swing(ROBOT, [0.0, 0.0], [0.0], 0.0)


# --------------------------------------------------------------------------- rollout_batch
def test_rollout_batch_matches_adaptive_integrator():
    rng = np.random.default_rng(3)
    x0 = np.column_stack([rng.uniform(-2, 2, 5), rng.uniform(-3, 3, 5)])
    u = rng.uniform(-5, 5, (5, 60))
    out = rollout(ROBOT, x0, u, 0.01, substeps=4)
    assert out.shape == (5, 61, 2)
    for i in range(5):
        ref = simulate_swing(ROBOT, x0[i], u[i], 0.01).states
        assert np.max(np.abs(out[i] - ref)) < 1e-8


def test_rollout_batch_shared_torque_and_shape_errors():
    x0 = np.array([[-1.0, 0.0], [0.5, 1.0]])
    u = np.linspace(-2, 2, 30)
    shared = rollout(ROBOT, x0, u, 0.01)
    each = rollout(ROBOT, x0, np.tile(u, (2, 1)), 0.01)
    assert np.array_equal(shared, each)
    with pytest.raises(DimensionError, match=r"x0 must have shape \(2,\) or \(k, 2\)"):
        rollout(ROBOT, [[[0.0, 0.0]]], u, 0.01)
    with pytest.raises(DimensionError, match="u must have shape"):
        rollout(ROBOT, x0, np.zeros((3, 30)), 0.01)
    with pytest.raises(ConfigError, match="substeps"):
        rollout(ROBOT, x0, u, 0.01, substeps=0)


# --------------------------------------------------------------------------- time_in_set
def band(lo: float, hi: float):
    def member(x):
        theta = x[..., 0]
        return (theta >= lo) & (theta <= hi)

    return member


def test_time_in_set_constant_velocity_closed_form():
    # Free rotor at 2 rad/s from theta = 0: theta(t) = 2 t.  Set 0.31 <= theta <= 0.77 is
    # occupied for t in [0.155, 0.385]; around instant 25 (t = 0.25) that is [-0.095, 0.135].
    n, dt = 60, 0.01
    res = time_in_set(ROTOR, (0.0, 2.0), np.zeros(n), dt, 25, band(0.31, 0.77))
    assert res.contains_index and not res.truncated
    assert res.t_enter == pytest.approx(-0.095, abs=1e-6)
    assert res.t_exit == pytest.approx(0.135, abs=1e-6)
    assert res.duration == pytest.approx(0.23, abs=2e-6)


def test_time_in_set_uniform_acceleration_closed_form():
    # Constant torque 3 on the rotor: theta = t + 1.5 t^2.  Leaves theta <= 0.5 at the root
    # of 1.5 t^2 + t - 0.5 = 0, t = 1/3; enters theta >= 0.1 at 1.5 t^2 + t - 0.1 = 0.
    n, dt = 50, 0.01
    res = time_in_set(ROTOR, (0.0, 1.0), np.full(n, 3.0), dt, 20, band(0.1, 0.5))
    t_in = (-1 + math.sqrt(1 + 0.6)) / 3.0
    assert res.t_exit == pytest.approx(1 / 3 - 0.2, abs=1e-6)
    assert res.t_enter == pytest.approx(t_in - 0.2, abs=1e-6)


def test_time_in_set_detects_an_exit_between_two_samples():
    # theta = 0.1 + 2 t crosses the forbidden strip 0.503 < theta < 0.509 during t in
    # (0.2015, 0.2045), strictly between the control instants 0.20 and 0.21.
    def member(x):
        theta = x[..., 0]
        return (theta >= 0.0) & ~((theta > 0.503) & (theta < 0.509))

    n, dt = 60, 0.01
    res = time_in_set(ROTOR, (0.1, 2.0), np.zeros(n), dt, 10, member)
    sampled = 0.1 + 2.0 * dt * np.arange(n + 1)
    # a sample-point test sees no exit at all
    assert np.all(member(np.stack([sampled, 0 * sampled], axis=-1)))
    assert res.t_exit == pytest.approx(0.2015 - 0.1, abs=1e-6)
    assert not res.truncated_end
    assert res.truncated_start  # in the set since instant 0


def test_time_in_set_matches_event_oracle_on_the_pendulum():
    # Independent oracle: solve_ivp with events on a smooth constant-torque swing.
    n, dt, tau = 200, 0.01, 1.0
    x0 = (-1.5, 2.0)
    res = time_in_set(ROBOT, x0, np.full(n, tau), dt, 40, band(-0.9, 0.3))

    def make(level):
        def ev(_t, x):
            return x[0] - level

        return ev

    ref = solve_ivp(
        lambda _t, x: ROBOT.swing_rhs(x, tau),
        (0.0, n * dt),
        x0,
        rtol=1e-12,
        atol=1e-13,
        events=[make(-0.9), make(0.3)],
    )
    t_enter = ref.t_events[0][0] - 0.4
    t_exit = ref.t_events[1][0] - 0.4
    assert res.t_enter == pytest.approx(t_enter, abs=1e-6)
    assert res.t_exit == pytest.approx(t_exit, abs=1e-6)


def test_time_in_set_outside_truncated_and_errors():
    n, dt = 20, 0.01
    out = time_in_set(ROTOR, (0.0, 1.0), np.zeros(n), dt, 5, band(1.0, 2.0))
    assert out == TimeInSet(0.0, 0.0, 0.0, 5, False, False, False, 1e-4)
    whole = time_in_set(ROTOR, (0.0, 1.0), np.zeros(n), dt, 5, band(-1.0, 2.0))
    assert whole.truncated_start and whole.truncated_end and whole.truncated
    assert whole.duration == pytest.approx(n * dt)
    assert TimeInSet.from_dict(whole.to_dict()) == whole
    with pytest.raises(ConfigError, match="index must be an integer in"):
        time_in_set(ROTOR, (0.0, 1.0), np.zeros(n), dt, n + 1, band(0, 1))
    with pytest.raises(ConfigError, match="resolution"):
        time_in_set(ROTOR, (0.0, 1.0), np.zeros(n), dt, 0, band(0, 1), resolution=0.0)
    with pytest.raises(DimensionError, match="member must return one bool per state"):
        time_in_set(ROTOR, (0.0, 1.0), np.zeros(n), dt, 0, lambda x: True)


# --------------------------------------------------------------------------- goal preimage
def test_time_in_preimage_against_dense_sampling_and_extension():
    from robustjump.climbing.preimage import in_preimage
    from robustjump.climbing.scenario import Scenario
    from robustjump.core.plan import Plan
    from robustjump.core.timing import time_in_goal as time_in_preimage

    sc = Scenario.paper()
    nominal = nominal_state(sc)
    # 0.2 s of free swing *into* the nominal state: integrate backwards by reversing time
    # (theta(t) -> theta(-t), thetadot -> -thetadot solves the same unforced dynamics).
    back = simulate_swing(ROBOT, (nominal[0], -nominal[1]), np.zeros(20), 0.01).states[-1]
    start = (back[0], -back[1])
    traj = Plan.from_inputs(ROBOT, start, np.zeros(20), 0.01)
    assert np.allclose(traj.detach_state, nominal, atol=1e-9)

    cut = time_in_preimage(ROBOT, traj)
    assert cut.truncated_end and cut.t_exit == 0.0
    full = time_in_preimage(ROBOT, traj, max_window=0.5)
    assert not full.truncated
    # oracle: membership sampled every 1e-5 s along the dense solution
    ext = traj.extended(ROBOT, 0.5)
    sim = simulate_swing(ROBOT, ext.start, ext.torque[:, 0], ext.dt, dense=True)
    t = np.arange(0.0, ext.duration, 1e-5)
    x = sim.dense(t)
    inside = in_preimage(ROBOT, x[:, 0], x[:, 1])
    k = int(round(0.2 / 1e-5))
    assert inside[k]
    lo = k - np.argmin(inside[k::-1])  # first outside sample going back
    hi = k + np.argmin(inside[k:])
    assert full.t_enter == pytest.approx(t[lo] - 0.2, abs=2e-5)
    assert full.t_exit == pytest.approx(t[hi] - 0.2, abs=2e-5)
    assert full.t_enter == cut.t_enter


def test_time_in_set_reuses_given_states():
    from robustjump import ClimbingRobot, ConfigError, DimensionError

    robot = ClimbingRobot()
    x0 = np.array([1.2, -3.0])
    u = np.full(30, 0.5)

    def member(x):
        return x[..., 0] > 0.9

    states = simulate_swing(robot, x0, u, 0.01).states
    a = time_in_set(robot, x0, u, 0.01, 5, member)
    b = time_in_set(robot, x0, u, 0.01, 5, member, states=states)
    assert a == b
    with pytest.raises(DimensionError, match="states must have shape"):
        time_in_set(robot, x0, u, 0.01, 5, member, states=states[:-1])
    with pytest.raises(ConfigError, match="must equal x0"):
        time_in_set(robot, x0, u, 0.01, 5, member, states=states + 1.0)
