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


# --------------------------------------------------------------------------- margin bounds
def _random_robot(rng):
    return ClimbingRobot(
        length=float(rng.uniform(0.5, 1.5)), mass=1.0, gravity=float(rng.uniform(1.0, 9.81)),
        torque_limit=5.0, peg_offset=(float(rng.uniform(0.5, 2.5)), float(rng.uniform(-2.5, 0.5))),
        catch_radius=float(rng.uniform(0.05, 0.2)), catch_end=int(rng.integers(1, 3)),
    )


def _boxes_near_the_preimage(robot, rng, k):
    """Box centres: half near the preimage boundary (smallest |margin| of a grid), half anywhere."""
    th = rng.uniform(-np.pi, np.pi, 20000)
    om = rng.uniform(-8.0, 8.0, 20000)
    m = robot.goal_margin(np.stack([th, om], axis=1))
    near = np.argsort(np.abs(m))[: k // 2]
    anywhere = rng.integers(0, th.size, k - k // 2)
    idx = np.concatenate([near, anywhere])
    centres = np.stack([th[idx], om[idx]], axis=1)
    half = rng.uniform(0.0, 1.0, size=(k, 2)) * [0.04, 0.15]
    return centres, half


def _sampled_margins(robot, centres, half, rng, per_box):
    """The goal margin at the corners and at random points of every box: (k, per_box + 4)."""
    corners = np.array([[-1, -1], [-1, 1], [1, -1], [1, 1]], float)
    u = np.concatenate([np.broadcast_to(corners, (centres.shape[0], 4, 2)),
                        rng.uniform(-1, 1, size=(centres.shape[0], per_box, 2))], axis=1)
    x = centres[:, None, :] + u * half[:, None, :]
    return robot.goal_margin(x.reshape(-1, 2)).reshape(x.shape[:2])


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_margin_bounds_enclose_the_margin_sampled_in_each_box(seed):
    rng = np.random.default_rng(100 + seed)
    robot = ClimbingRobot() if seed == 0 else _random_robot(rng)
    centres, half = _boxes_near_the_preimage(robot, rng, 400)
    m = _sampled_margins(robot, centres, half, rng, 40)
    upper, weights = robot.margin_upper_bound(centres, half)
    lower = robot.margin_lower_bound(centres, half)
    assert upper.shape == lower.shape == (400,) and weights.shape == (400, 2)
    assert np.all(weights >= 0.0)
    # the catch distance is exact to 1e-11 m; the bounds must hold beyond that
    assert np.all(upper >= m.max(axis=1) - 1e-10)
    assert np.all(lower <= m.min(axis=1) + 1e-10)
    # the weights are what the half-widths add: the bound at the centre itself is tight
    centre_m = robot.goal_margin(centres)
    lip = upper <= 0.0
    assert np.all(np.abs(upper - weights.sum(axis=1) - centre_m)[lip] < 1e-9)
    # informative, not just valid: some boxes are proven inside, some outside
    assert np.any(upper < 0.0) or np.all(m.min(axis=1) > 0.0)
    assert np.sum(lower > 0.0) >= 100
    zero = robot.margin_upper_bound(centres, np.zeros_like(half))[0]
    np.testing.assert_allclose(zero[centre_m < 0.0], centre_m[centre_m < 0.0], atol=1e-9)


def test_margin_lower_bound_of_a_box_far_below_the_peg_is_positive():
    robot = ClimbingRobot()
    # hanging still: the robot falls straight down, far from peg B at (2, -2)
    lower = robot.margin_lower_bound([[-np.pi / 2, 0.0]], [[0.01, 0.01]])
    m = robot.goal_margin(np.array([[-np.pi / 2, 0.0]]))
    assert 0.0 < lower[0] <= m[0]


def test_robot_defaults_are_the_scenario_sections():
    from robustjump.climbing.scenario import JumpParams, RobotParams

    r, j = RobotParams(), JumpParams()
    robot = ClimbingRobot()
    assert (robot.length, robot.mass, robot.gravity, robot.torque_limit) == (
        r.length, r.mass, r.gravity, r.torque_limit)
    assert (robot.peg_offset, robot.catch_radius, robot.catch_end) == (
        j.peg_offset, j.catch_radius, j.catch_end)
    assert ClimbingRobot.from_scenario(Scenario.paper()) == robot
