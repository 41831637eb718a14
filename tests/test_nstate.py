"""Core algorithms on a four-state system: the contract check and the time-varying LQR."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest
from fourstate import PointMassTarget
from scipy.linalg import expm, solve_discrete_are

from robustjump.core import integrate
from robustjump.core.maneuver import check_maneuver
from robustjump.core.tvlqr import (
    LQRWeights,
    TimeVaryingLQR,
    closed_loop,
    design_tvlqr,
    discretise_step,
)
from robustjump.errors import ConfigError, DimensionError

DT = 0.02
W4 = LQRWeights(q=(50.0, 50.0, 5.0, 5.0), r=(0.5, 0.5), qf=(500.0, 500.0, 50.0, 50.0))


def nominal(system, n=60):
    rng = np.random.default_rng(31)
    u = np.clip(rng.normal(0.0, 0.4, (n, system.input_dim)) + 0.8, -1.2, 1.2)
    x0 = np.array([0.0, 0.0, 0.5, 0.2])
    return x0, u, integrate.simulate(system, x0, u, DT).states


# --------------------------------------------------------------------------- the contract
def test_check_maneuver_accepts_the_four_state_systems():
    for system in (PointMassTarget(), PointMassTarget(inputs=1)):
        assert check_maneuver(system) is system
        assert check_maneuver(system, at=[0.1, -0.2, 0.3, 0.4]) is system


def test_check_maneuver_rejects_broken_systems():
    class NoMargin:
        state_dim = 4
        input_dim = 2

        def dynamics(self, x, u):
            return np.zeros(4)

    with pytest.raises(ConfigError, match="lacks .*goal_margin"):
        check_maneuver(NoMargin())

    @dataclass(frozen=True)
    class BadJacobian(PointMassTarget):
        def jacobians(self, x, u):
            A, B = super().jacobians(x, u)
            return A, B[..., :1]

    with pytest.raises(DimensionError, match=r"jacobians\[1\] must return shape \(4, 2\)"):
        check_maneuver(BadJacobian())

    with pytest.raises(ConfigError, match="lower < upper"):
        check_maneuver(PointMassTarget(limit=-1.0))

    @dataclass(frozen=True)
    class BadNames(PointMassTarget):
        state_names = ("px", "py", "vx")

    with pytest.raises(DimensionError, match="state_names must have 4 entries"):
        check_maneuver(BadNames())

    @dataclass(frozen=True)
    class NaNDynamics(PointMassTarget):
        def dynamics(self, x, u):
            return super().dynamics(x, u) * np.nan

    with pytest.raises(ConfigError, match="dynamics returned a non-finite value"):
        check_maneuver(NaNDynamics())


def test_margin_bounds_of_the_four_state_system_are_honest():
    system = PointMassTarget()
    rng = np.random.default_rng(32)
    c = rng.uniform(-1, 1, (200, 4))
    h = rng.uniform(0, 0.3, (200, 4))
    upper, weights = system.margin_upper_bound(c, h)
    lower = system.margin_lower_bound(c, h)
    assert weights.shape == (200, 4) and upper.shape == lower.shape == (200,)
    pts = c[:, None] + h[:, None] * rng.uniform(-1, 1, (200, 500, 4))
    m = system.goal_margin(pts)
    assert np.all(m <= upper[:, None] + 1e-12) and np.all(m >= lower[:, None] - 1e-12)
    # exact at zero width, and the reach grows with the box
    up0, _ = system.margin_upper_bound(c, 0 * h)
    assert np.array_equal(up0, system.goal_margin(c))
    assert np.array_equal(system.margin_lower_bound(c, 0 * h), system.goal_margin(c))
    up2, _ = system.margin_upper_bound(c, 2 * h)
    assert np.all(up2 - up0 >= 2 * (upper - up0) - 1e-12)


# --------------------------------------------------------------------------- TVLQR
def test_zoh_step_matches_the_matrix_exponential_of_the_jacobians():
    system = PointMassTarget()
    x = np.array([0.1, 0.2, 0.7, -0.4])
    u = np.array([0.3, 1.1])
    Phi, Gam = discretise_step(system, x, u, DT)
    A, B = system.jacobians(x, u)
    M = np.zeros((6, 6))
    M[:4, :4], M[:4, 4:] = A, B
    E = expm(M * DT)
    np.testing.assert_allclose(Phi, E[:4, :4], rtol=0, atol=1e-15)
    np.testing.assert_allclose(Gam, E[:4, 4:], rtol=0, atol=1e-15)
    # and it is the derivative of the flow to O(dt^2) (the Jacobian is frozen over the step)
    _, Ad, Bd = integrate.step(system, x, u, DT, 8, sensitivities=True)
    assert np.max(np.abs(Ad - Phi)) < 10 * DT**2 and np.max(np.abs(Bd - Gam)) < 10 * DT**2
    # vectorised over states
    P2, G2 = discretise_step(system, np.stack([x, x]), np.stack([u, u]), DT)
    assert P2.shape == (2, 4, 4) and G2.shape == (2, 4, 2)
    np.testing.assert_allclose(P2[1], Phi, rtol=0, atol=0)


def test_gains_at_a_hover_converge_to_the_infinite_horizon_lqr():
    system = PointMassTarget()
    N = 2000
    hover = np.array([0.3, -0.2, 0.0, 0.0])
    u = np.tile([0.0, system.gravity], (N, 1))
    X = np.tile(hover, (N + 1, 1))
    assert np.allclose(system.dynamics(hover, u[0]), 0.0)  # an equilibrium
    ctrl = design_tvlqr(system, X, u, DT, W4)
    assert ctrl.gains.shape == (N, 2, 4) and ctrl.cost_to_go.shape == (N + 1, 4, 4)
    Phi, Gam = discretise_step(system, hover, u[0], DT)
    Q, R, _ = W4.matrices(4, 2)
    P = solve_discrete_are(Phi, Gam, Q, R)
    K = np.linalg.solve(R + Gam.T @ P @ Gam, Gam.T @ P @ Phi)
    np.testing.assert_allclose(ctrl.gains[0], K, rtol=1e-7)
    np.testing.assert_allclose(ctrl.cost_to_go[0], P, rtol=1e-7)
    assert ctrl.min_eigenvalue > 0 and ctrl.riccati_residual < 1e-10


def test_riccati_along_a_curved_plan_matches_a_textbook_loop():
    system = PointMassTarget()
    _, u, X = nominal(system, 40)
    ctrl = design_tvlqr(system, X, u, DT, W4)
    Q, R, Qf = W4.matrices(4, 2)
    S = Qf
    for k in range(39, -1, -1):
        Phi, Gam = discretise_step(system, 0.5 * (X[k] + X[k + 1]), u[k], DT)
        K = np.linalg.solve(R + Gam.T @ S @ Gam, Gam.T @ S @ Phi)
        S = Q + Phi.T @ S @ Phi - Phi.T @ S @ Gam @ K
        np.testing.assert_allclose(ctrl.gains[k], K, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(ctrl.cost_to_go[0], S, rtol=1e-9)


def test_weights_as_numbers_diagonals_and_matrices_agree():
    system = PointMassTarget()
    _, u, X = nominal(system, 20)
    diag = design_tvlqr(system, X, u, DT, LQRWeights(q=(3.0,) * 4, r=(2.0, 2.0), qf=(9.0,) * 4))
    num = design_tvlqr(system, X, u, DT, LQRWeights(q=3.0, r=2.0, qf=9.0))
    mat = design_tvlqr(
        system, X, u, DT, LQRWeights(q=3.0 * np.eye(4), r=2.0 * np.eye(2), qf=9.0 * np.eye(4))
    )
    np.testing.assert_allclose(num.gains, diag.gains, rtol=1e-12)
    np.testing.assert_allclose(mat.gains, diag.gains, rtol=1e-12)
    with pytest.raises(DimensionError, match="lqr q must have 4 entries"):
        design_tvlqr(system, X, u, DT, LQRWeights())  # the two-state defaults
    with pytest.raises(ConfigError, match="lqr q must be a symmetric"):
        LQRWeights(q=[[1.0, 2.0], [0.0, 1.0]])
    with pytest.raises(ConfigError, match="lqr r must be positive definite"):
        LQRWeights(r=[[1.0, 0.0], [0.0, 0.0]])


@pytest.mark.parametrize("inputs", [1, 2])
def test_closed_loop_tracks_a_perturbed_nominal_better_than_open_loop(inputs):
    system = PointMassTarget(inputs=inputs)
    x0, u, X = nominal(system)
    w = LQRWeights(q=(50.0, 50.0, 5.0, 5.0), r=0.5, qf=(500.0, 500.0, 50.0, 50.0))
    ctrl = design_tvlqr(system, X, u, DT, w)
    assert ctrl.gains.shape == (60, inputs, 4) and ctrl.nominal_u.shape == (60, inputs)
    rng = np.random.default_rng(33)
    starts = x0 + rng.normal(0.0, [0.05, 0.05, 0.1, 0.1], (30, 4))
    closed, cmd = closed_loop(system, ctrl, starts, substeps=4)
    assert closed.shape == (61, 30, 4) and cmd.shape == (60, 30, inputs)
    open_ = integrate.rollout(system, starts, u, DT, 4)  # (30, 61, 4)
    e_closed, e_open = closed[-1] - X[-1], open_[:, -1] - X[-1]
    err_closed = np.linalg.norm(e_closed, axis=-1)
    err_open = np.linalg.norm(e_open, axis=-1)
    assert np.mean(err_closed) < (0.3 if inputs == 2 else 0.9) * np.mean(err_open)
    # along the actuated direction the error shrinks for one input too
    d = np.array([np.cos(system.direction), np.sin(system.direction)])
    for part in (slice(0, 2), slice(2, 4)):
        assert np.mean(np.abs(e_closed[:, part] @ d)) < 0.3 * np.mean(np.abs(e_open[:, part] @ d))
    # the unperturbed start follows the nominal (up to RK4 against DOP853)
    same, _ = closed_loop(system, ctrl, x0, substeps=8)
    np.testing.assert_allclose(same, X, rtol=0, atol=1e-9)


def test_commands_saturate_at_the_input_bounds():
    system = PointMassTarget(limit=1.3)
    x0, u, X = nominal(system)
    ctrl = design_tvlqr(system, X, u, DT, W4)
    rng = np.random.default_rng(34)
    starts = x0 + rng.normal(0.0, [0.3, 0.3, 0.5, 0.5], (40, 4))
    _, cmd = closed_loop(system, ctrl, starts)
    assert np.all(cmd >= -1.3) and np.all(cmd <= 1.3)
    assert np.mean(np.abs(cmd) == 1.3) > 0.05  # the bounds are reached, and held
    raw = ctrl.nominal_u[0] - (starts - X[0]) @ ctrl.gains[0].T
    np.testing.assert_array_equal(ctrl.command(0, starts), np.clip(raw, -1.3, 1.3))


def test_controller_round_trip(tmp_path):
    system = PointMassTarget()
    _, u, X = nominal(system, 10)
    ctrl = design_tvlqr(system, X, u, DT, W4)
    ctrl.save(tmp_path / "lqr.json")
    back = TimeVaryingLQR.load(tmp_path / "lqr.json")
    for name in ("nominal_states", "nominal_u", "gains", "cost_to_go", "input_lower"):
        assert np.array_equal(getattr(back, name), getattr(ctrl, name))
    assert back.weights == ctrl.weights and back.dt == ctrl.dt
    mat = LQRWeights(q=np.eye(4), r=0.5, qf=(1.0, 2.0, 3.0, 4.0))
    assert LQRWeights.from_dict(mat.to_dict()) == mat
