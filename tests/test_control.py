"""Time-varying LQR along a planned swing (robustjump.core.tvlqr)."""

import numpy as np
import pytest
from scipy.integrate import quad_vec
from scipy.linalg import solve_discrete_are

from robustjump import ClimbingRobot, ConfigError, DimensionError
from robustjump.core.montecarlo import NoiseModel, nominal_states, simulate_batch
from robustjump.core.plan import Plan
from robustjump.core.tvlqr import LQRWeights, design_tvlqr, discretise_step


def _analytic_phi(a, t):
    """exp([[0, 1], [a, 0]] t) in closed form (cosh/sinh for a > 0, cos/sin for a < 0)."""
    if a > 0:
        w = np.sqrt(a)
        c, s = np.cosh(w * t), np.sinh(w * t)
        return np.array([[c, s / w], [w * s, c]])
    w = np.sqrt(-a)
    c, s = np.cos(w * t), np.sin(w * t)
    return np.array([[c, s / w], [-w * s, c]])


@pytest.mark.parametrize("theta", [-1.2, 0.3, 1.3, 2.5])
def test_zoh_discretisation_matches_closed_form(theta):
    robot = ClimbingRobot(length=0.8, mass=1.5, gravity=3.0)
    dt = 0.05
    Phi, Gam = discretise_step(robot, [theta, -2.0], [0.0], dt)
    a = robot.gravity / robot.length * np.sin(theta)
    B = np.array([0.0, 1.0 / robot.inertia])
    Gam_ref, _ = quad_vec(lambda s: _analytic_phi(a, s) @ B, 0.0, dt, epsabs=1e-14)
    np.testing.assert_allclose(Phi, _analytic_phi(a, dt), rtol=0, atol=1e-13)
    np.testing.assert_allclose(Gam[:, 0], Gam_ref, rtol=0, atol=1e-13)


def test_gains_converge_to_the_infinite_horizon_lqr_at_an_equilibrium():
    """Hanging at rest is an equilibrium: far from the horizon the gain is the DARE gain."""
    robot = ClimbingRobot()
    dt, N = 0.01, 3000
    X = np.tile([-np.pi / 2, 0.0], (N + 1, 1))
    w = LQRWeights(q=(50.0, 5.0), r=2.0, qf=(50.0, 5.0))
    ctrl = design_tvlqr(robot, X, np.zeros(N), dt, w)
    Phi, Gam = discretise_step(robot, X[0], [0.0], dt)
    P = solve_discrete_are(Phi, Gam, np.diag(w.q), np.array([[w.r]]))
    K_ref = np.linalg.solve(w.r + Gam.T @ P @ Gam, Gam.T @ P @ Phi)[0]
    np.testing.assert_allclose(ctrl.gains[0, 0], K_ref, rtol=1e-8)
    np.testing.assert_allclose(ctrl.cost_to_go[0], P, rtol=1e-8)
    assert ctrl.riccati_residual < 1e-12
    assert ctrl.min_eigenvalue > 0
    assert np.allclose(ctrl.cost_to_go, np.swapaxes(ctrl.cost_to_go, 1, 2))


def _swing_plan(robot, steps=120):
    """A swing from hanging at rest under a constant torque: a plan with a real trajectory
    (its window, steps 80 to 100, cut to the plan's length)."""
    w0 = min(80, steps)
    return Plan.from_inputs(robot, (-np.pi / 2, 0.0), np.full(steps, 2.0), 0.01, w0,
                            min(20, steps - w0), label="swing")


def test_tvlqr_reduces_tracking_error_and_respects_torque_bounds():
    robot = ClimbingRobot(torque_limit=3.0)
    plan = _swing_plan(robot)
    N = 120
    X = nominal_states(robot, plan, N)
    ctrl = design_tvlqr(robot, X, plan.torque_sequence(N), plan.dt)
    noise = NoiseModel(torque_noise=0.3, initial_error=(0.02, 0.05),
                       measurement_noise=(0.001, 0.005))
    open_b = simulate_batch(robot, plan, 400, N, noise, 7, None, first_step=0)
    closed_b = simulate_batch(robot, plan, 400, N, noise, 7, ctrl, first_step=0)
    err_open = np.sqrt(np.mean((open_b.states - X[:, None]) ** 2, axis=1))
    err_closed = np.sqrt(np.mean((closed_b.states - X[:, None]) ** 2, axis=1))
    # same initial errors (common random numbers), then feedback shrinks them
    np.testing.assert_array_equal(open_b.states[0], closed_b.states[0])
    assert np.all(err_closed[-1] < 0.3 * err_open[-1])
    assert np.mean(err_closed[60:]) < 0.3 * np.mean(err_open[60:])
    assert closed_b.max_abs_command <= robot.torque_limit
    assert np.all(np.abs(closed_b.commands) <= robot.torque_limit)


def test_saturation_is_active_and_bounded_with_a_tight_limit():
    robot = ClimbingRobot(torque_limit=2.05)
    plan = _swing_plan(robot)
    N = 120
    X = nominal_states(robot, plan, N)
    ctrl = design_tvlqr(robot, X, plan.torque_sequence(N), plan.dt)
    b = simulate_batch(robot, plan, 200, N, NoiseModel(initial_error=(0.05, 0.2)), 3, ctrl)
    assert b.saturated_fraction > 0.01
    assert b.max_abs_command == pytest.approx(robot.torque_limit)
    assert np.all(np.abs(b.commands) <= robot.torque_limit)


def test_noise_free_closed_loop_reproduces_the_plan():
    robot = ClimbingRobot()
    plan = _swing_plan(robot)
    N = 120
    X = nominal_states(robot, plan, N)
    ctrl = design_tvlqr(robot, X, plan.torque_sequence(N), plan.dt)
    b = simulate_batch(robot, plan, 3, N, NoiseModel(), 0, ctrl)
    np.testing.assert_allclose(b.states, np.broadcast_to(X[:, None], b.states.shape), atol=1e-12)


def test_command_is_vectorised_and_saturated():
    robot = ClimbingRobot(torque_limit=1.0)
    X = np.tile([0.0, 0.0], (4, 1))
    ctrl = design_tvlqr(robot, X, np.zeros(3), 0.01)
    u = ctrl.command(1, np.array([[0.0, 0.0], [1.0, 1.0], [-1.0, -1.0]]))
    assert u.shape == (3, 1)
    u = u[:, 0]
    assert u[0] == 0.0 and u[1] == -1.0 and u[2] == 1.0
    with pytest.raises(DimensionError, match="k must be in"):
        ctrl.command(3, [0.0, 0.0])
    d = ctrl.to_dict()
    assert d["steps"] == 3 and len(d["gains"]) == 3


def test_bad_inputs_are_named():
    robot = ClimbingRobot()
    with pytest.raises(DimensionError, match="states must have shape"):
        design_tvlqr(robot, np.zeros((3, 2)), np.zeros(3), 0.01)
    with pytest.raises(DimensionError, match="u must have shape"):
        design_tvlqr(robot, np.zeros((3, 2)), np.zeros((2, 2)), 0.01)
    with pytest.raises(ConfigError, match="dt must be"):
        design_tvlqr(robot, np.zeros((3, 2)), np.zeros(2), 0.0)
    with pytest.raises(ConfigError, match="lqr r"):
        LQRWeights(r=0.0)
    with pytest.raises(ConfigError, match="lqr q"):
        LQRWeights(q=(1.0, -1.0))


def test_riccati_recursion_along_a_curved_swing_matches_a_direct_loop():
    """Independent re-derivation: per-step ZOH at the step midpoints, textbook recursion."""
    robot = ClimbingRobot()
    plan = _swing_plan(robot, 60)
    X = nominal_states(robot, plan, 60)
    w = LQRWeights(q=(30.0, 3.0), r=0.5, qf=(300.0, 30.0))
    ctrl = design_tvlqr(robot, X, plan.torque_sequence(60), plan.dt, w)
    S = np.diag(w.qf)
    for k in range(59, -1, -1):
        Phi, Gam = discretise_step(robot, 0.5 * (X[k] + X[k + 1]), [0.0], plan.dt)
        K = np.linalg.solve(w.r + Gam.T @ S @ Gam, Gam.T @ S @ Phi)
        S = np.diag(w.q) + Phi.T @ S @ Phi - Phi.T @ S @ Gam @ K
        np.testing.assert_allclose(ctrl.gains[k], K, rtol=1e-9)
    np.testing.assert_allclose(ctrl.cost_to_go[0], S, rtol=1e-9)
