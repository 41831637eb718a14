"""Affine systems, exact ZOH discretisation and linearisation."""

import json

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.signal import cont2discrete

from robustjump import (
    AffineSystem,
    ClimbingRobot,
    ConfigError,
    ContinuousAffineSystem,
    DimensionError,
    as_affine_system,
    linearize,
)


def random_continuous(seed, nx=3, nu=2):
    rng = np.random.default_rng(seed)
    return ContinuousAffineSystem(
        rng.normal(size=(nx, nx)), rng.normal(size=(nx, nu)), rng.normal(size=nx)
    )


# --------------------------------------------------------------------------- validation
@pytest.mark.parametrize(
    ("A", "B", "c", "match"),
    [
        (np.ones((2, 3)), np.ones((2, 1)), None, "A must be a non-empty square"),
        (np.eye(2), np.ones((3, 1)), None, "B must have 2 rows"),
        (np.eye(2), np.ones(3), None, "B must have 2 rows"),
        (np.eye(2), np.ones((2, 1, 1)), None, "B must be a 2-D matrix"),
        (np.eye(2), np.ones((2, 1)), np.ones(3), r"c must have shape \(2,\)"),
        (np.array([[np.nan, 0], [0, 1]]), np.ones((2, 1)), None, "A must contain only finite"),
        (np.eye(2), np.zeros((2, 0)), None, "at least one column"),
    ],
)
def test_affine_system_validation_names_the_matrix(A, B, c, match):
    with pytest.raises(DimensionError, match=match):
        AffineSystem(A, B, c)
    with pytest.raises(DimensionError, match=match):
        ContinuousAffineSystem(A, B, c)


def test_affine_system_shapes_and_defaults():
    s = AffineSystem([[1.0, 0.1], [0.0, 1.0]], [0.0, 0.1])  # 1-D B: one input column
    assert s.nx == 2 and s.nu == 1
    assert s.B.shape == (2, 1)
    np.testing.assert_array_equal(s.c, [0.0, 0.0])
    assert not s.A.flags.writeable
    with pytest.raises(ConfigError, match="dt must be"):
        AffineSystem(np.eye(2), np.ones((2, 1)), dt=-1.0)


def test_step_broadcasts_and_simulate_matches_the_recursion():
    rng = np.random.default_rng(1)
    s = AffineSystem(rng.normal(size=(3, 3)) * 0.5, rng.normal(size=(3, 2)), rng.normal(size=3))
    X = rng.normal(size=(4, 5, 3))
    U = rng.normal(size=(4, 5, 2))
    out = s.step(X, U)
    assert out.shape == (4, 5, 3)
    np.testing.assert_allclose(out[2, 3], s.A @ X[2, 3] + s.B @ U[2, 3] + s.c)
    u = rng.normal(size=(7, 2))
    states = s.simulate(X[0, 0], u)
    assert states.shape == (8, 3)
    x = X[0, 0]
    for t in range(7):
        x = s.A @ x + s.B @ u[t] + s.c
        np.testing.assert_allclose(states[t + 1], x, rtol=1e-14, atol=1e-14)
    assert s.simulate(X[0, 0], np.zeros((0, 2))).shape == (1, 3)
    with pytest.raises(DimensionError, match=r"u must have shape \(steps, 2\)"):
        s.simulate(X[0, 0], np.zeros((3, 3)))
    with pytest.raises(DimensionError, match="x0 must have"):
        s.simulate(np.zeros(2), u)


def test_round_trip_through_json():
    s = AffineSystem(np.eye(2), np.ones((2, 1)), [0.5, -0.5], dt=0.01)
    back = AffineSystem.from_dict(json.loads(json.dumps(s.to_dict())))
    assert back == s and back.dt == 0.01
    cs = random_continuous(0)
    assert ContinuousAffineSystem.from_dict(json.loads(json.dumps(cs.to_dict()))) == cs


# --------------------------------------------------------------------------- ZOH
@pytest.mark.parametrize("seed", range(4))
def test_zoh_matches_scipy_cont2discrete(seed):
    cs = random_continuous(seed)
    dt = 0.05 + 0.1 * seed
    ds = cs.discretize(dt)
    # the affine term is a constant extra input equal to 1
    Bc = np.hstack([cs.B, cs.c[:, None]])
    Ad, Bd, *_ = cont2discrete((cs.A, Bc, np.eye(3), np.zeros((3, 3))), dt, method="zoh")
    np.testing.assert_allclose(ds.A, Ad, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(ds.B, Bd[:, :2], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(ds.c, Bd[:, 2], rtol=1e-12, atol=1e-12)
    assert ds.dt == dt


def test_zoh_matches_fine_integration_and_is_not_euler():
    cs = random_continuous(7)
    dt = 0.3
    ds = cs.discretize(dt)
    rng = np.random.default_rng(7)
    x0, u = rng.normal(size=3), rng.normal(size=2)
    sol = solve_ivp(lambda _t, x: cs.rhs(x, u), (0.0, dt), x0, method="DOP853",
                    rtol=1e-12, atol=1e-12)
    exact = sol.y[:, -1]
    np.testing.assert_allclose(ds.step(x0, u), exact, rtol=1e-9, atol=1e-9)
    euler = x0 + dt * cs.rhs(x0, u)
    assert np.max(np.abs(euler - exact)) > 1e-3


def test_zoh_of_a_double_integrator_in_closed_form():
    cs = ContinuousAffineSystem([[0.0, 1.0], [0.0, 0.0]], [[0.0], [1.0]], [0.0, -2.0])
    h = 0.2
    ds = cs.discretize(h)
    np.testing.assert_allclose(ds.A, [[1.0, h], [0.0, 1.0]], atol=1e-15)
    np.testing.assert_allclose(ds.B[:, 0], [h * h / 2, h], atol=1e-15)
    np.testing.assert_allclose(ds.c, [-h * h, -2 * h], atol=1e-15)
    with pytest.raises(ConfigError, match="dt must be"):
        cs.discretize(0.0)


# --------------------------------------------------------------------------- linearisation
def pendulum(x, u):
    return np.array([x[1], -1.7 * np.cos(x[0]) - 0.1 * x[1] + u[0] * (1 + 0.2 * x[0] ** 2)])


def test_linearize_is_affine_in_absolute_coordinates():
    x_op, u_op = np.array([0.4, -1.2]), np.array([0.3])
    lin = linearize(pendulum, x_op, u_op)
    # exact at the operating point (not an equilibrium: f != 0 there)
    assert np.linalg.norm(pendulum(x_op, u_op)) > 0.1
    np.testing.assert_allclose(lin.rhs(x_op, u_op), pendulum(x_op, u_op), atol=1e-12)
    # first-order accurate nearby
    dx, du = np.array([1e-3, -2e-3]), np.array([1e-3])
    err = lin.rhs(x_op + dx, u_op + du) - pendulum(x_op + dx, u_op + du)
    assert np.max(np.abs(err)) < 1e-5
    A = np.array([[0.0, 1.0], [1.7 * np.sin(0.4), -0.1]])
    A[1, 0] += u_op[0] * 0.4 * x_op[0]
    np.testing.assert_allclose(lin.A, A, atol=1e-8)
    np.testing.assert_allclose(lin.B, [[0.0], [1 + 0.2 * 0.16]], atol=1e-8)
    np.testing.assert_allclose(lin.c, pendulum(x_op, u_op) - lin.A @ x_op - lin.B @ u_op)


def test_linearize_with_analytic_jacobian_and_errors():
    def jac(x, u):
        return (np.array([[0.0, 1.0], [1.7 * np.sin(x[0]) + 0.4 * x[0] * u[0], -0.1]]),
                np.array([[0.0], [1 + 0.2 * x[0] ** 2]]))

    x_op, u_op = np.array([0.4, -1.2]), 0.3
    a = linearize(pendulum, x_op, u_op, jac=jac)
    b = linearize(pendulum, x_op, u_op)
    np.testing.assert_allclose(a.A, b.A, atol=1e-8)
    np.testing.assert_allclose(a.c, b.c, atol=1e-8)
    with pytest.raises(DimensionError, match="jac must return B of shape"):
        linearize(pendulum, x_op, u_op, jac=lambda x, u: (np.eye(2), np.ones((3, 1))))
    with pytest.raises(DimensionError, match=r"f\(x, u\) must return shape \(2,\)"):
        linearize(lambda x, u: np.ones(3), x_op, u_op)
    with pytest.raises(DimensionError, match="x_op"):
        linearize(pendulum, np.ones((2, 2)), u_op)


# --------------------------------------------------------------------------- climbing robot
@pytest.mark.parametrize(("x_op", "tau"), [((1.3, -3.056), 0.0), ((-0.4, 2.0), 1.5)])
def test_robot_linearisation_matches_finite_differences(x_op, tau):
    robot = ClimbingRobot(length=1.3, mass=0.7, gravity=1.62)
    an = robot.linearize(x_op, tau)
    fd = linearize(lambda x, u: robot.swing_rhs(x, u[0]), x_op, tau)
    np.testing.assert_allclose(an.A, fd.A, atol=1e-8)
    np.testing.assert_allclose(an.B, fd.B, atol=1e-8)
    np.testing.assert_allclose(an.c, fd.c, atol=1e-8)
    # eqs. 10-12: A, B1 and the drift B2 = f(x_op, 0) in perturbation coordinates
    g_l = robot.gravity / robot.length
    np.testing.assert_allclose(an.A, [[0.0, 1.0], [g_l * np.sin(x_op[0]), 0.0]])
    np.testing.assert_allclose(an.B, [[0.0], [1.0 / (robot.mass * robot.length**2)]])
    B2 = np.array([x_op[1], -g_l * np.cos(x_op[0])])
    np.testing.assert_allclose(an.rhs(x_op, 0.0), B2, atol=1e-12)


def test_robot_discrete_linearisation_tracks_the_nonlinear_swing():
    robot = ClimbingRobot()
    x_op = np.array([1.3, -3.056])
    dt = 0.01
    ds = robot.discrete_linearization(x_op, dt, torque_op=0.0)
    assert isinstance(ds, AffineSystem) and ds.dt == dt
    np.testing.assert_allclose(ds.A, robot.linearize(x_op).discretize(dt).A)
    x, tau = x_op + np.array([0.02, 0.05]), 2.0
    sol = solve_ivp(lambda _t, s: robot.swing_rhs(s, tau), (0, dt), x, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(ds.step(x, tau), sol.y[:, -1], atol=1e-6)


# --------------------------------------------------------------------------- adapters
def test_as_affine_system_duck_typing():
    class StateSpaceLike:  # attributes of a discrete python-control StateSpace
        def __init__(self, dt):
            self.A = np.array([[1.0, 0.1], [0.0, 1.0]])
            self.B = np.array([[0.0], [0.1]])
            self.C = np.eye(2)
            self.D = np.zeros((2, 1))
            self.dt = dt

    s = as_affine_system(StateSpaceLike(0.1))
    assert s.dt == 0.1 and s.nu == 1
    np.testing.assert_array_equal(s.c, [0.0, 0.0])
    assert as_affine_system(StateSpaceLike(True)).dt is None  # discrete, unspecified step
    with pytest.raises(ConfigError, match="dt = 0"):
        as_affine_system(StateSpaceLike(0))
    with pytest.raises(ConfigError, match="continuous-time"):
        as_affine_system(random_continuous(0))
    with pytest.raises(ConfigError, match=r"carry matrices \.A and \.B"):
        as_affine_system(object())

    class WithOffset:
        A, B, c = np.eye(2), np.ones((2, 1)), np.array([1.0, 2.0])

    np.testing.assert_array_equal(as_affine_system(WithOffset()).c, [1.0, 2.0])
    assert as_affine_system(s) is s


# --------------------------------------------------------------------------- python-control
def test_from_statespace_round_trip_with_python_control():
    control = pytest.importorskip("control")
    rng = np.random.default_rng(11)
    A, B = rng.normal(size=(4, 4)), rng.normal(size=(4, 2))
    ss = control.ss(A, B, np.eye(4), np.zeros((4, 2)), 0.05)
    s = AffineSystem.from_statespace(ss)
    assert isinstance(s, AffineSystem) and s.dt == 0.05
    assert np.array_equal(s.A, A) and np.array_equal(s.B, B) and not np.any(s.c)
    back = s.to_statespace()
    assert isinstance(back, control.StateSpace) and back.dt == 0.05
    assert np.array_equal(back.A, A) and np.array_equal(back.B, B)
    assert np.array_equal(back.C, np.eye(4)) and not np.any(back.D)
    # same response as python-control's own simulation (full-state output)
    u = rng.normal(size=(2, 30))
    x0 = rng.normal(size=4)
    resp = control.forced_response(ss, U=u, X0=x0)
    assert np.allclose(s.simulate(x0, u.T)[:-1], resp.states.T, atol=1e-12)
    # with an affine term: kept on the way in, appended as an input column on the way out
    c = rng.normal(size=4)
    sc = AffineSystem.from_statespace(ss, c=c)
    assert np.array_equal(sc.c, c)
    with pytest.raises(ConfigError, match="affine_input=True"):
        sc.to_statespace()
    aug = sc.to_statespace(affine_input=True)
    assert np.array_equal(aug.B, np.column_stack([B, c]))
    x = rng.normal(size=4)
    assert np.allclose(sc.step(x, [0.3, -0.2]), aug.A @ x + aug.B @ [0.3, -0.2, 1.0])
    # an unspecified sample time (dt = True) is discrete without a value
    assert AffineSystem.from_statespace(control.ss(A, B, np.eye(4), 0, True)).dt is None
    assert AffineSystem(A, B).to_statespace().dt is True


def test_continuous_from_statespace_and_exact_discretisation():
    control = pytest.importorskip("control")
    rng = np.random.default_rng(12)
    A, B = rng.normal(size=(3, 3)), rng.normal(size=(3, 1))
    cs = control.ss(A, B, np.eye(3), np.zeros((3, 1)))
    cont = ContinuousAffineSystem.from_statespace(cs)
    assert np.array_equal(cont.A, A) and np.array_equal(cont.B, B)
    back = cont.to_statespace()
    assert back.dt == 0 and np.array_equal(back.A, A)
    # a continuous StateSpace discretised on the way in equals python-control's ZOH
    d = AffineSystem.from_statespace(cs, dt=0.1)
    ref = control.c2d(cs, 0.1, method="zoh")
    assert np.allclose(d.A, ref.A, atol=1e-13) and np.allclose(d.B, ref.B, atol=1e-13)
    assert d.dt == 0.1
    with pytest.raises(ConfigError, match="continuous-time"):
        AffineSystem.from_statespace(cs)
    with pytest.raises(ConfigError, match="discrete-time"):
        ContinuousAffineSystem.from_statespace(control.ss(A, B, np.eye(3), 0, 0.1))


def test_from_statespace_duck_typing_and_errors():
    class Plain:
        A = np.eye(2)
        B = np.ones((2, 1))
        C = np.eye(2)
        D = np.zeros((2, 1))
        dt = 0.2

    s = AffineSystem.from_statespace(Plain())
    assert s.dt == 0.2 and np.array_equal(s.B, np.ones((2, 1)))

    class NoC:
        A = np.eye(2)
        B = np.ones((2, 1))
        dt = 0.2

    with pytest.raises(ConfigError, match=r"lacks \.C, \.D"):
        AffineSystem.from_statespace(NoC())

    class BadD(Plain):
        D = np.zeros((2, 2))

    with pytest.raises(DimensionError, match="D must have shape"):
        AffineSystem.from_statespace(BadD())


def test_to_statespace_without_python_control(monkeypatch):
    import builtins

    from robustjump.errors import DependencyError

    real_import = builtins.__import__

    def fake_import(name, *args, **kwargs):
        if name == "control" or name.startswith("control."):
            raise ImportError("No module named 'control'")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", fake_import)
    with pytest.raises(DependencyError, match="pip install control"):
        AffineSystem(np.eye(2), np.ones((2, 1))).to_statespace()
