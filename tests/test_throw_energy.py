"""Energy bounds of the throwing arm against simulated motions: the identity dE/dt = tau.qdot,
the exact power constant against a brute-force maximum, the reach bound against the most
energetic torques, and the swing planner's refusal just above the bound and not below."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from robustjump.core import integrate
from robustjump.errors import UnreachableError
from robustjump.throwing import swing as swing_module
from robustjump.throwing.arm import ThrowingArm
from robustjump.throwing.energy import (
    energy_reach,
    energy_slack,
    lowest_potential,
    mechanical_energy,
    power_constant,
)
from robustjump.throwing.swing import smoothest_swing


def random_arm(rng: np.random.Generator) -> ThrowingArm:
    return ThrowingArm(link_lengths=tuple(rng.uniform(0.2, 1.5, 2)),
                       link_masses=tuple(rng.uniform(0.2, 5.0, 2)),
                       ball_mass=float(rng.choice([0.0, rng.uniform(0.01, 2.0)])),
                       torque_limits=tuple(rng.uniform(0.5, 60.0, 2)),
                       gravity=float(rng.choice([9.81, 1.62, 25.0, 1e-6])))


def random_start(rng: np.random.Generator) -> np.ndarray:
    return np.r_[rng.uniform(-math.pi, math.pi, 2), rng.normal(0.0, 4.0, 2)]


def greedy_torques(arm: ThrowingArm, x0, T: float, dt: float, sign: float) -> np.ndarray:
    """Bang-bang torques sign * limit * sign(qdot) held over dt: the energy pump (sign 1)
    or brake (sign -1); the states are those of the RK4 rollout."""
    lim = np.asarray(arm.torque_limits)
    x = np.asarray(x0, float)
    kick = np.array([1.0, -1.0])
    u = []
    for _ in range(int(round(T / dt))):
        w = x[2:]
        uk = sign * lim * np.where(np.abs(w) > 1e-9, np.sign(w), kick)
        u.append(uk)
        x = integrate.rollout(arm, x, uk[None, :], dt, 4)[-1]
    return np.array(u)


@pytest.mark.parametrize("seed", range(4))
def test_energy_changes_by_the_work_of_the_torques(seed):
    rng = np.random.default_rng(seed)
    arm = random_arm(rng)
    x0 = random_start(rng)
    dt = 0.01
    u = rng.uniform(-1, 1, (60, 2)) * np.asarray(arm.torque_limits)
    X = integrate.simulate(arm, x0, u, dt).states
    # each torque is held over a step: work = tau_k . (q_{k+1} - q_k), exactly
    work = float(np.sum(u * np.diff(X[:, :2], axis=0)))
    E = mechanical_energy(arm, X)
    assert E[-1] - E[0] == pytest.approx(work, rel=1e-7, abs=1e-7 * (1 + abs(E[0])))
    # and the potential is never below its floor, reached hanging straight down
    assert np.all(E >= lowest_potential(arm) - 1e-12)
    assert float(mechanical_energy(arm, [-math.pi / 2, 0, 0, 0])) == pytest.approx(
        lowest_potential(arm), abs=1e-12)


@pytest.mark.parametrize("seed", range(6))
def test_power_constant_is_the_maximum_over_elbow_angles_and_torques(seed):
    arm = random_arm(np.random.default_rng(100 + seed))
    q2 = np.linspace(-math.pi, math.pi, 20001)
    m11, m12, m22 = arm.mass_matrix(q2)
    M = np.stack([np.stack([m11, m12], -1), np.stack([m12, m22], -1)], -2)
    Minv = np.linalg.inv(M)
    t1, t2 = arm.torque_limits
    brute = 0.0
    for tau in ([t1, t2], [t1, -t2], [t1, 0.3 * t2], [0.5 * t1, -t2]):
        tau = np.asarray(tau)
        brute = max(brute, float(np.max(np.einsum("i,kij,j->k", tau, Minv, tau))))
    c = power_constant(arm)
    assert c >= math.sqrt(brute)
    assert c <= math.sqrt(brute) * (1 + 1e-6)


@pytest.mark.parametrize("seed", range(6))
def test_reach_holds_against_pumping_braking_and_random_torques(seed):
    rng = np.random.default_rng(200 + seed)
    arm = random_arm(rng)
    x0 = random_start(rng)
    dt, T = 0.01, float(rng.uniform(0.1, 0.8))
    e0 = float(mechanical_energy(arm, x0))
    reach = energy_reach(arm, x0, T)
    assert reach.low <= e0 <= reach.high
    signals = [greedy_torques(arm, x0, T, dt, 1.0), greedy_torques(arm, x0, T, dt, -1.0),
               rng.uniform(-1, 1, (int(round(T / dt)), 2)) * np.asarray(arm.torque_limits)]
    for u in signals:
        E = mechanical_energy(arm, integrate.simulate(arm, x0, u, dt).states)
        assert reach.low <= E.min() and E.max() <= reach.high
        assert not reach.excludes(float(E[-1]))
    # the pump gains energy, and a bound that ignored the kinetic term would be passed
    pumped = mechanical_energy(arm, integrate.simulate(arm, x0, signals[0], dt).states)
    assert pumped[-1] > e0


def test_slack_bounds_the_energy_change_within_the_arrival_error():
    rng = np.random.default_rng(7)
    for _ in range(20):
        arm = random_arm(rng)
        x = random_start(rng)
        err = 1e-3
        corners = err * np.array(list(itertools.product([-1.0, 1.0], repeat=4)))
        d = np.vstack([corners, rng.uniform(-err, err, (500, 4))])
        spread = np.abs(mechanical_energy(arm, x + d) - mechanical_energy(arm, x)).max()
        assert spread <= energy_slack(arm, x, err)


def _count_collocations(monkeypatch):
    calls = []

    def fake(arm, start, goal, K, hold, dt, substeps, patience=0):
        calls.append(K)
        return np.zeros((K, 2)), math.inf, False  # never arrives: only the calls are counted

    monkeypatch.setattr(swing_module, "_collocation", fake)
    return calls


def _state_with_energy(arm: ThrowingArm, energy: float) -> np.ndarray:
    """A state near the bottom, q = (-1.5, 0.05), moving with rates along (1, -1), with the
    given energy."""
    q = np.array([-1.5, 0.05])
    rest = float(mechanical_energy(arm, np.r_[q, 0.0, 0.0]))
    unit = float(mechanical_energy(arm, np.r_[q, 1.0, -1.0])) - rest
    assert energy > rest
    return np.r_[q, np.array([1.0, -1.0]) * math.sqrt((energy - rest) / unit)]


@pytest.mark.parametrize("seed", range(3))
def test_swing_is_refused_at_once_just_above_the_bound_and_tried_just_below(monkeypatch,
                                                                           seed):
    rng = np.random.default_rng(300 + seed)
    arm = ThrowingArm(torque_limits=tuple(rng.uniform(0.05, 0.5, 2)))
    x0 = np.array([-math.pi / 2, 0.0, 0.0, 0.0])
    dt, hold = 0.005, 4
    longest = round(1.2 / (hold * dt)) * hold * dt
    reach = energy_reach(arm, x0, longest)
    gain = reach.high - reach.start
    calls = _count_collocations(monkeypatch)
    above = _state_with_energy(arm, reach.start + 1.02 * gain)
    with pytest.raises(UnreachableError, match="torque limits") as err:
        smoothest_swing(arm, x0, above, dt, longer=(1.2,))
    assert calls == [] and " J " in str(err.value) and "1.2 s" in str(err.value)
    # just below the bound of the longest swing, but above those of the shorter ones
    below = _state_with_energy(arm, reach.start + 0.98 * gain)
    with pytest.raises(UnreachableError, match="closest scaled arrival error"):
        smoothest_swing(arm, x0, below, dt, longer=(1.2,))
    assert calls == [round(1.2 / (hold * dt))]


def test_a_reachable_goal_is_never_skipped(monkeypatch):
    """Goals reached by simulated torques within the limits: every horizon at least as long
    as the simulated motion is tried."""
    rng = np.random.default_rng(11)
    calls = _count_collocations(monkeypatch)
    for _ in range(5):
        arm = random_arm(rng)
        x0 = np.r_[rng.uniform(-math.pi, math.pi, 2), 0.0, 0.0]
        u = greedy_torques(arm, x0, 0.5, 0.01, 1.0)
        goal = integrate.simulate(arm, x0, u, 0.01).states[-1]
        calls.clear()
        with pytest.raises(UnreachableError):
            smoothest_swing(arm, x0, goal, 0.005, horizons=(0.5, 0.8))
        assert calls == [25, 40]
