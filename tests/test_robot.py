"""Flight model and swing dynamics of the climbing robot."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from robustjump import ClimbingRobot, ConfigError, DimensionError, Scenario


def _two_mass_flight(robot, theta0, thetadot0, t_eval):
    """Independent oracle: two point masses on a rigid massless link, integrated directly.

    The link force is a tension along the link whose size keeps |p2 - p1| constant:
    T = m |v2 - v1|^2 / (2 L) (second derivative of the constraint).
    """
    m, g, L = robot.mass, robot.gravity, robot.length

    def rhs(_t, s):
        p1, v1, p2, v2 = s[0:2], s[2:4], s[4:6], s[6:8]
        d = p2 - p1
        n = d / np.linalg.norm(d)
        dv = v2 - v1
        T = m * (dv @ dv) / (2.0 * np.linalg.norm(d))
        a1 = np.array([0.0, -g]) + T / m * n
        a2 = np.array([0.0, -g]) - T / m * n
        return np.concatenate([v1, a1, v2, a2])

    u = np.array([np.cos(theta0), np.sin(theta0)])
    up = np.array([-np.sin(theta0), np.cos(theta0)])
    s0 = np.concatenate([[0.0, 0.0], [0.0, 0.0], L * u, L * thetadot0 * up])
    sol = solve_ivp(rhs, (0.0, t_eval[-1]), s0, method="DOP853", t_eval=t_eval,
                    rtol=1e-13, atol=1e-13)
    assert sol.success
    return sol.y[0:2].T, sol.y[4:6].T


@pytest.mark.parametrize("seed", range(6))
def test_flight_matches_two_mass_integration(seed):
    rng = np.random.default_rng(seed)
    robot = ClimbingRobot(length=rng.uniform(0.5, 2.0), mass=rng.uniform(0.2, 3.0),
                          gravity=rng.uniform(1.0, 10.0))
    th0 = rng.uniform(-np.pi, np.pi)
    om0 = rng.uniform(-10, 10)
    t = np.linspace(0.0, 3.0, 61)
    p1_ref, p2_ref = _two_mass_flight(robot, th0, om0, t)
    p1 = robot.flight_end(th0, om0, t, end=1)
    p2 = robot.flight_end(th0, om0, t, end=2)
    assert np.max(np.abs(p1 - p1_ref)) < 1e-8
    assert np.max(np.abs(p2 - p2_ref)) < 1e-8


def test_printed_eq2_differs_from_physics():
    """The paper's eq. 2 has -thetadot0 t cos(theta0); the velocity at detach says +."""
    robot = ClimbingRobot()
    th0, om0, t = 1.3, -3.2, 0.5
    L, g = robot.length, robot.gravity
    y_printed = (L / 2 * np.sin(th0) - g * t**2 / 2
                 + L / 2 * (np.sin(th0 + om0 * t) - om0 * t * np.cos(th0)))
    y = robot.flight_end(th0, om0, t)[1]
    assert abs(y - y_printed) > 0.1
    x_printed = L / 2 * np.cos(th0) + L / 2 * (np.cos(th0 + om0 * t) - om0 * t * np.sin(th0))
    assert robot.flight_end(th0, om0, t)[0] == pytest.approx(x_printed, abs=1e-14)


def test_flight_starts_at_attached_state():
    robot = ClimbingRobot(length=1.3)
    th0, om0 = 0.7, 2.0
    _, p2 = robot.end_positions_attached(th0)
    assert np.allclose(robot.flight_end(th0, om0, 0.0, end=2), p2)
    assert np.allclose(robot.flight_end(th0, om0, 0.0, end=1), [0.0, 0.0])
    # velocity of end 2 at detach equals L * thetadot0 * u_perp
    h = 1e-6
    v = (robot.flight_end(th0, om0, h) - robot.flight_end(th0, om0, -h)) / (2 * h)
    assert np.allclose(v, 1.3 * om0 * np.array([-np.sin(th0), np.cos(th0)]), atol=1e-6)


def test_swing_rhs_and_jacobians_against_finite_differences():
    robot = ClimbingRobot(length=0.8, mass=1.7, gravity=3.0)
    rng = np.random.default_rng(3)
    for _ in range(5):
        x = rng.uniform(-3, 3, 2)
        tau = rng.uniform(-5, 5)
        A, B = robot.swing_jacobians(x, tau)
        h = 1e-6
        for j in range(2):
            e = np.zeros(2)
            e[j] = h
            fd = (robot.swing_rhs(x + e, tau) - robot.swing_rhs(x - e, tau)) / (2 * h)
            assert np.allclose(A[:, j], fd, atol=1e-7)
        fd = (robot.swing_rhs(x, tau + h) - robot.swing_rhs(x, tau - h)) / (2 * h)
        assert np.allclose(B[:, 0], fd, atol=1e-7)
    xdot = robot.swing_rhs([np.pi / 3, 1.0], 2.0)
    assert xdot[0] == 1.0
    assert xdot[1] == pytest.approx(-(3.0 / 0.8) * 0.5 + 2.0 / (1.7 * 0.64))


def test_swing_rhs_broadcasts_and_checks_shape():
    robot = ClimbingRobot()
    assert robot.swing_rhs(np.zeros((4, 3, 2)), np.ones((4, 3))).shape == (4, 3, 2)
    with pytest.raises(DimensionError, match="last dimension 2"):
        robot.swing_rhs(np.zeros(3))


def test_robot_from_scenario_and_bad_values():
    robot = ClimbingRobot.from_scenario(Scenario.paper())
    assert robot.gravity == 1.62 and robot.peg_offset == (2.0, -2.0)
    with pytest.raises(ConfigError, match="length"):
        ClimbingRobot(length=-1.0)
    with pytest.raises(ConfigError, match="catch_end"):
        ClimbingRobot(catch_end=3)
