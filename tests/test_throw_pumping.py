"""Swings that must pump energy (several strokes under weak torques) are found from the
pumping guesses and verified on the nonlinear arm; the plain search does not find them; and
the shooting correction makes an approximate swing arrive."""

from __future__ import annotations

import math

import numpy as np
import pytest
from threadpoolctl import threadpool_limits

from robustjump.core import integrate
from robustjump.errors import ConfigError
from robustjump.throwing.arm import ThrowingArm
from robustjump.throwing.energy import mechanical_energy
from robustjump.throwing.pumping import pumping_guesses, pumping_rollout
from robustjump.throwing.release import release_candidates
from robustjump.throwing.scenario import ThrowScenario
from robustjump.throwing.swing import SwingNotFound, shooting_correction, smoothest_swing

HANGING = [-math.pi / 2, 0.0, 0.0, 0.0]
DT = 0.01


@pytest.fixture(autouse=True)
def _one_blas_thread():
    """One BLAS thread, as in a throw run."""
    with threadpool_limits(limits=1, user_api="blas"):
        yield


#: Weak torques (a tenth to a seventh of the embedded arm's) at two gravities, from
#: hanging, from rest elsewhere and from a moving start: torque limits, gravity, start
#: (also found: [1, 0.5] N m at g = 1.62 and [2, 1] N m at g = 3.71, 11-23 s each).
PUMPING = [
    ((5.0, 2.5), 9.81, HANGING),
    ((6.0, 3.0), 12.0, [-1.3, 0.4, 0.0, 0.0]),
    ((4.0, 2.0), 9.81, [-1.7, -0.3, 1.0, -1.0]),
]


@pytest.mark.parametrize(("torques", "gravity", "start"), PUMPING)
def test_pumping_swings_are_found_and_verified(torques, gravity, start):
    arm = ThrowingArm(torque_limits=torques, gravity=gravity)
    goal = release_candidates(arm, (30.0, 30.0))[0][0]  # the slowest release to the basket
    with pytest.raises(SwingNotFound) as info:  # not found without the pumping guesses
        smoothest_swing(arm, start, goal, DT)
    assert "synthesis.swing_pumping" in str(info.value)
    swing = smoothest_swing(arm, start, goal, DT, pumping=3.0)
    limit = np.asarray(torques)
    assert np.all(np.abs(swing.torque) <= limit + 1e-12)
    # re-simulated by the adaptive integrator from the start: it arrives, and the ball
    # released there lands in the basket
    end = integrate.simulate(arm, start, swing.torque, DT).states[-1]
    assert np.max(np.abs(end - goal)) <= 1e-6
    assert float(arm.goal_margin(end)) <= 0.0
    # it pumps: longer than any plain horizon, and the shoulder swings back and forth
    assert swing.duration > 1.0
    strokes = np.count_nonzero(np.diff(np.sign(swing.states[:, 2])) != 0)
    assert strokes >= 2
    assert mechanical_energy(arm, goal) - mechanical_energy(arm, np.asarray(start)) > 0


def test_pumping_rollouts_add_energy_forwards_and_end_at_the_state_backwards():
    arm = ThrowingArm(torque_limits=(5.0, 2.5))
    X, U = pumping_rollout(arm, HANGING, DT, 150)
    assert np.all(np.abs(U) <= np.asarray(arm.torque_limits) + 1e-12)
    E = mechanical_energy(arm, X)
    assert E[-1] - E[0] > 20.0  # joules pumped in 1.5 s
    goal = release_candidates(arm, (30.0, 30.0))[0][0]
    B, UB = pumping_rollout(arm, goal, DT, 100, backward=True)
    assert mechanical_energy(arm, B[-1]) < mechanical_energy(arm, goal) - 10.0
    # read forwards, the backward rollout is a motion under its torques ending at the goal
    fwd = integrate.rollout(arm, B[-1], UB[::-1], DT)
    assert np.max(np.abs(fwd[-1] - goal)) <= 1e-6
    # a guess runs from the start to the goal, one state per torque and one more
    guesses = pumping_guesses(arm, HANGING, goal, DT, 3.0, hold=5, tries=2)
    assert guesses and len({g.torque.shape[0] for g in guesses}) == len(guesses)
    for g in guesses:
        assert g.states.shape == (g.torque.shape[0] + 1, 4) and g.torque.shape[0] % 5 == 0
        assert np.array_equal(g.states[0], HANGING) and np.array_equal(g.states[-1], goal)
        assert g.joint <= 0.5


@pytest.mark.parametrize("seed", [0, 1])
def test_shooting_correction_makes_a_perturbed_swing_arrive(seed):
    rng = np.random.default_rng(seed)
    arm = ThrowingArm(gravity=float(rng.choice([3.71, 9.81, 12.0])))
    start = np.array([-1.5, 0.3, *rng.uniform(-1.0, 1.0, 2)])
    limit = np.asarray(arm.torque_limits)
    u = rng.uniform(-0.5, 0.5, (40, 2)) * limit
    goal = integrate.rollout(arm, start, u, DT)[-1]
    bad = np.clip(u + rng.normal(0.0, 0.08, u.shape) * limit, -limit, limit)
    before = np.max(np.abs((integrate.rollout(arm, start, bad, DT)[-1] - goal)
                           / [1.0, 1.0, 10.0, 10.0]))
    assert before > 1e-2  # the perturbation is felt
    fixed, err = shooting_correction(arm, start, goal, bad, DT)
    assert err <= 1e-9 and np.all(np.abs(fixed) <= limit)
    assert np.max(np.abs(integrate.rollout(arm, start, fixed, DT)[-1] - goal)) <= 1e-8


def test_the_pumping_key_is_checked_and_off_by_default():
    assert ThrowScenario.embedded().synthesis.swing_pumping == 0.0
    s = ThrowScenario.from_dict({"synthesis": {"swing_pumping": 3.0}})
    assert s.synthesis.swing_pumping == 3.0
    for bad in (-1.0, 11.0, float("nan"), "3"):
        with pytest.raises(ConfigError, match="synthesis.swing_pumping"):
            ThrowScenario.from_dict({"synthesis": {"swing_pumping": bad}})
