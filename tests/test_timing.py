"""Time in a set for any state dimension (robustjump.core.timing), on the 4-state system."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import pytest
from fourstate import PointMassTarget
from scipy.integrate import solve_ivp

from robustjump.core import integrate
from robustjump.core.timing import TimeInSet, in_goal, time_in_goal, time_in_set
from robustjump.errors import ConfigError, DimensionError

SYSTEM = PointMassTarget()
DT = 0.02
X0 = np.array([-0.2, 0.1, 1.2, 0.9])


def inputs(n: int = 50) -> np.ndarray:
    rng = np.random.default_rng(21)
    return rng.uniform(-1.0, 1.0, (n, 2)) + np.array([0.5, 1.0])


def dense_oracle(system, x0, u, dt, step=1e-5):
    """Independent dense solution: scipy's Radau per control interval, sampled every ``step``."""
    t_all, x_all = [], []
    x = np.asarray(x0, float)
    for k, uk in enumerate(u):
        ts = np.arange(0.0, dt, step)
        sol = solve_ivp(lambda _t, y, uk=uk: system.dynamics(y, uk), (0.0, dt), x,
                        method="Radau", rtol=1e-11, atol=1e-12, t_eval=np.append(ts, dt))
        t_all.append(k * dt + sol.t[:-1])
        x_all.append(sol.y.T[:-1])
        x = sol.y[:, -1]
    t_all.append([len(u) * dt])
    x_all.append(x[None])
    return np.concatenate(t_all), np.concatenate(x_all)


def stay(inside: np.ndarray, t: np.ndarray, t0: float) -> tuple[float, float]:
    k = int(np.argmin(np.abs(t - t0)))
    assert inside[k]
    lo = k - int(np.argmin(inside[k::-1])) if not inside[: k + 1].all() else None
    hi = k + int(np.argmin(inside[k:])) if not inside[k:].all() else None
    t_enter = t[lo] - t0 if lo is not None else -t0
    t_exit = t[hi] - t0 if hi is not None else t[-1] - t0
    return t_enter, t_exit


def test_time_in_an_ellipse_of_two_coordinates_against_dense_sampling():
    u = inputs()

    def member(x):  # an ellipse in (px, vy): both a position and a velocity coordinate
        return (x[..., 0] - 0.3) ** 2 / 0.09 + (x[..., 3] - 1.0) ** 2 / 0.5 <= 1.0

    states = integrate.simulate(SYSTEM, X0, u, DT).states
    index = int(np.flatnonzero(member(states))[len(np.flatnonzero(member(states))) // 2])
    res = time_in_set(SYSTEM, X0, u, DT, index, member, resolution=1e-4)
    t, x = dense_oracle(SYSTEM, X0, u, DT)
    t_enter, t_exit = stay(member(x), t, index * DT)
    assert res.contains_index and res.duration > 5 * DT
    assert res.t_enter == pytest.approx(t_enter, abs=2e-5)
    assert res.t_exit == pytest.approx(t_exit, abs=2e-5)
    assert res.duration == pytest.approx(t_exit - t_enter, abs=4e-5)
    # the same with the states given
    again = time_in_set(SYSTEM, X0, u, DT, index, member, resolution=1e-4, states=states)
    assert again == res


def test_a_short_excursion_between_two_instants_ends_the_stay():
    u = inputs()
    states = integrate.simulate(SYSTEM, X0, u, DT).states
    sim = integrate.simulate(SYSTEM, X0, u, DT, dense=True)
    assert sim.dense is not None
    t_mid = 10.5 * DT
    p_mid = sim.dense(t_mid)[0]

    def member(x):  # everything but a thin slab in px around the mid-interval state
        return np.abs(x[..., 0] - p_mid) > 1e-3

    assert member(states).all()  # no control instant sees the slab
    res = time_in_set(SYSTEM, X0, u, DT, 5, member, resolution=1e-4)
    assert res.t_exit < t_mid - 5 * DT + 1e-4
    assert res.t_exit > 5 * DT  # but not before interval 10
    assert res.truncated_start and not res.truncated_end


def test_time_in_goal_uses_the_goal_margin():
    u = inputs()
    states = integrate.simulate(SYSTEM, X0, u, DT).states
    m = SYSTEM.goal_margin(states)
    inside = np.flatnonzero(m <= 0)
    assert inside.size > 3  # the test trajectory passes through the goal preimage
    k = int(inside[inside.size // 2])

    @dataclass(frozen=True)
    class Trajectory:
        dt: float
        start: np.ndarray
        torque: np.ndarray
        detach_index: int

        def extended(self, system, max_window):
            extra = int(np.floor(max_window / self.dt + 1e-9))
            held = np.repeat(self.torque[-1:], extra, axis=0)
            return replace(self, torque=np.concatenate([self.torque, held]))

    plan = Trajectory(DT, X0, u[:k], k)
    cut = time_in_goal(SYSTEM, plan)
    assert cut.truncated_end and cut.t_exit == 0.0
    full = time_in_goal(SYSTEM, plan, max_window=0.5)
    t, x = dense_oracle(SYSTEM, X0, plan.extended(SYSTEM, 0.5).torque, DT)
    t_enter, t_exit = stay(SYSTEM.goal_margin(x) <= 0, t, k * DT)
    assert full.t_enter == pytest.approx(t_enter, abs=2e-5)
    assert full.t_exit == pytest.approx(t_exit, abs=2e-5)
    assert full.t_enter == cut.t_enter
    member = in_goal(SYSTEM)
    assert np.array_equal(member(states), m <= 0)


def test_time_in_set_outside_errors_and_round_trip():
    u = inputs(10)
    never = time_in_set(SYSTEM, X0, u, DT, 3, lambda x: x[..., 0] > 100.0)
    assert never == TimeInSet(0.0, 0.0, 0.0, 3, False, False, False, 1e-4)
    always = time_in_set(SYSTEM, X0, u, DT, 3, lambda x: x[..., 0] > -100.0)
    assert always.truncated and always.duration == pytest.approx(10 * DT)
    assert TimeInSet.from_dict(always.to_dict()) == always
    with pytest.raises(DimensionError, match="member must return one bool per state"):
        time_in_set(SYSTEM, X0, u, DT, 3, lambda x: True)
    with pytest.raises(DimensionError, match=r"states must have shape \(11, 4\)"):
        time_in_set(SYSTEM, X0, u, DT, 3, lambda x: x[..., 0] > 0, states=np.zeros((11, 2)))
    with pytest.raises(ConfigError, match="index must be an integer in"):
        time_in_set(SYSTEM, X0, u, DT, 11, lambda x: x[..., 0] > 0)
    with pytest.raises(DimensionError, match="x0 must have shape"):
        time_in_set(SYSTEM, X0[:2], u, DT, 3, lambda x: x[..., 0] > 0)
