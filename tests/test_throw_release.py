"""Release states, the smoothest swing and the free-fall carry of the throwing arm."""

from __future__ import annotations

import numpy as np
import pytest

from robustjump.core import integrate
from robustjump.errors import UnreachableError
from robustjump.throwing.arm import ThrowingArm
from robustjump.throwing.release import carry_states, freefall_carry, release_candidates
from robustjump.throwing.swing import smoothest_swing

ARMS = [
    ThrowingArm(),
    ThrowingArm(link_masses=(3.0, 1.5), ball_mass=0.3, target=(2.0, 0.3), half_width=0.08),
    ThrowingArm(link_lengths=(0.6, 0.4), gravity=5.0, target=(3.0, -0.4)),
]


@pytest.mark.parametrize("arm", ARMS)
def test_release_candidates_land_at_the_centre_slowest_first(arm: ThrowingArm) -> None:
    X, S = release_candidates(arm, (30.0, 30.0), angles=181)
    assert X.shape[0] > 10 and np.all(np.diff(S) >= 0)
    assert np.allclose(arm.goal_margin(X), -arm.half_width, atol=1e-9)
    pos, vel = arm.tip(X)
    assert np.allclose(np.linalg.norm(vel, axis=1), S)
    assert np.all(np.linalg.norm(pos, axis=1) <= 0.9 * arm.reach + 1e-9)
    assert np.all(np.abs(X[:, 2:]) <= 30.0)
    # no tip position of the 90 % circle lands the ball at the centre more slowly
    phi = np.linspace(-np.pi, np.pi, 3601)
    p = 0.9 * arm.reach * np.stack([np.cos(phi), np.sin(phi)], -1)
    d = np.array(arm.target) - p
    vmin = np.sqrt(arm.gravity * (d[:, 1] + np.hypot(d[:, 0], d[:, 1])))
    assert S[0] >= vmin.min() - 1e-9
    assert S[0] <= vmin.min() + 0.05


def test_embedded_nominal_speed_and_rates() -> None:
    X, S = release_candidates(ThrowingArm(), (30.0, 30.0))
    assert S[0] == pytest.approx(3.6, abs=0.05)
    assert sorted(np.abs(X[0, 2:])) == pytest.approx([8.26, 16.5], abs=0.1)


def test_rate_limits_refuse_too_fast_releases() -> None:
    X, _ = release_candidates(ThrowingArm(), (5.0, 5.0), angles=181)
    assert np.all(np.abs(X[:, 2:]) <= 5.0)
    X, _ = release_candidates(ThrowingArm(target=(9.0, 0.0)), (2.0, 2.0), angles=91)
    assert X.shape[0] == 0


def _reachable_goal(arm: ThrowingArm, T: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    knots = rng.uniform(-0.5, 0.5, (4, 2)) * np.asarray(arm.torque_limits)
    u = np.repeat(knots, int(round(T / 0.005)) // 4, axis=0)
    X = integrate.rollout(arm, [-np.pi / 2, 0, 0, 0], u, 0.005, 4)
    return X[-1], u


@pytest.mark.parametrize(("arm", "seed"), [(ARMS[0], 0), (ARMS[1], 1), (ARMS[2], 2)])
def test_smoothest_swing_arrives_and_beats_a_known_swing(arm: ThrowingArm, seed: int) -> None:
    goal, u_known = _reachable_goal(arm, 0.2, seed)
    sw = smoothest_swing(arm, [-np.pi / 2, 0, 0, 0], goal, 0.005, horizons=(0.2,))
    assert sw.arrival_error <= 1e-6
    assert np.all(np.abs(sw.torque) <= np.asarray(arm.torque_limits) + 1e-9)
    sim = integrate.simulate(arm, sw.start, sw.torque, 0.005)
    assert np.max(np.abs(sim.states[-1] - goal)) <= 1e-6
    # least effort: no more than the torques that made the goal reachable
    assert sw.cost <= float(np.sum(u_known**2) * 0.005) + 1e-6


def test_unreachable_goal_is_refused() -> None:
    arm = ThrowingArm()
    with pytest.raises(UnreachableError, match="unreachable"):
        smoothest_swing(arm, [-np.pi / 2, 0, 0, 0], [1.5, 0.0, 29.0, -29.0], 0.005,
                        horizons=(0.1,))


def test_carry_states_are_releases_into_the_centre() -> None:
    arm = ARMS[1]
    launch = np.array([[0.3, 0.5], [3.0, 2.0]])
    # the parabola through the launch point reaches the basket only for the right speed;
    # whatever it is, every carried state releases onto that one parabola
    t = np.linspace(-0.1, 0.1, 4001)
    x, tq = carry_states(arm, launch, t, 1.0)
    f = arm.flight(x)
    assert np.ptp(f.x_cross) < 1e-9
    # the torques are those of the inverse dynamics: the simulated motion follows the path
    acc = arm.dynamics(x, tq)[:, 2:]
    fd = np.gradient(x[:, 2:], t, axis=0)
    assert np.allclose(acc[2:-2], fd[2:-2], rtol=1e-4, atol=1e-3)


def test_embedded_freefall_carry_is_long_and_within_limits() -> None:
    arm = ThrowingArm()
    c = freefall_carry(arm, (30.0, 30.0), angles=12, launch_angles=8)
    assert c.duration >= 0.2
    assert np.allclose(arm.goal_margin(c.states), -arm.half_width, atol=1e-9)
    assert np.all(np.abs(c.torques) <= 0.9 * np.asarray(arm.torque_limits) + 1e-9)
    assert np.all(np.abs(c.states[:, 2:]) <= 30.0)
    assert np.max(np.abs(np.diff(c.states[:, :2], axis=0))) < 0.1  # one continuous motion


def test_impossible_carry_is_refused() -> None:
    arm = ThrowingArm(torque_limits=(0.5, 0.5))
    with pytest.raises(UnreachableError, match="unreachable"):
        freefall_carry(arm, (30.0, 30.0), angles=8, launch_angles=4)
