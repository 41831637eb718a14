"""The throw's targets on generated throws (not the embedded one): the arbitrary throw lands
at zero delay, and the non-convex throw, re-simulated from rest by an independent
integrator, lands for every delay up to D."""

from __future__ import annotations

import time

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from robustjump.errors import UnreachableError
from robustjump.throwing.arm import ThrowingArm
from robustjump.throwing.pipeline import non_convex_throw, run_throw
from robustjump.throwing.release import auto_release
from robustjump.throwing.scenario import ThrowScenario

# drawn by benchmarks/bench_throw_sweep.py (seed 0: scenarios 9 and 10)
GENERATED = [
    {"arm": {"link_lengths": [0.423, 0.616], "link_masses": [1.671, 0.775],
             "torque_limits": [34.92, 21.033], "gravity": 12.0},
     "target": {"x": 3.119, "y": 0.229, "half_width": 0.05},
     "release": {"delay_max": 0.045},
     "start": {"state": [-np.pi / 2, 0.0, 0.0, 0.0]},
     "synthesis": {"dt": 0.01, "max_window": 0.15}},
    {"arm": {"link_lengths": [0.528, 0.604], "link_masses": [1.575, 0.944],
             "torque_limits": [49.839, 14.517], "gravity": 3.71},
     "target": {"x": 2.331, "y": 0.579, "half_width": 0.031},
     "release": {"delay_max": 0.042},
     "start": {"state": [-1.419, 0.918, -0.522, 0.21]},
     "synthesis": {"dt": 0.01, "max_window": 0.15}},
]


def _states_at(arm: ThrowingArm, start: np.ndarray, torque: np.ndarray, dt: float,
               times: np.ndarray) -> np.ndarray:
    """States at ``times`` under the held torques (the last one held on), by scipy's RK45
    at tight tolerances, step by step."""
    out = np.empty((times.size, 4))
    x, t0 = np.asarray(start, float), 0.0
    order = np.argsort(times)
    k = 0
    for j in order:
        while t0 + dt <= times[j] + 1e-15:
            u = torque[min(k, torque.shape[0] - 1)]
            x = solve_ivp(lambda _t, y, u=u: arm.dynamics(y, u), (0.0, dt), x, rtol=1e-11,
                          atol=1e-12).y[:, -1]
            t0 += dt
            k += 1
        u = torque[min(k, torque.shape[0] - 1)]
        h = times[j] - t0
        out[j] = x if h <= 0 else solve_ivp(lambda _t, y, u=u: arm.dynamics(y, u), (0.0, h),
                                            x, rtol=1e-11, atol=1e-12).y[:, -1]
    return out


def _lands(arm: ThrowingArm, states: np.ndarray) -> np.ndarray:
    """Whether the ball released at each state crosses ``y = y_T`` going down within the
    basket, from its sampled flight (not the closed-form margin)."""
    pos, vel = arm.tip(states)
    g, (xT, yT), w = arm.gravity, arm.target, arm.half_width
    t = np.linspace(0.0, 3.0, 300_001)
    out = []
    for p, v in zip(pos, vel, strict=True):
        y = p[1] + v[1] * t - 0.5 * g * t**2
        down = np.nonzero((y[:-1] >= yT) & (y[1:] < yT))[0]
        if not down.size:
            out.append(False)
            continue
        i = down[-1]
        tc = t[i] + (y[i] - yT) / (y[i] - y[i + 1]) * (t[i + 1] - t[i])
        out.append(abs(p[0] + v[0] * tc - xT) <= w)
    return np.array(out)


@pytest.mark.parametrize("data", GENERATED, ids=["hang-g12", "moving-g3.71"])
def test_generated_throw_meets_its_targets(data: dict) -> None:
    sc = ThrowScenario.from_dict({"system": "throw", **data})
    arm = ThrowingArm.from_scenario(sc)
    start = np.asarray(sc.start.state, float)
    dt, D = sc.synthesis.dt, sc.release.delay_max
    nominal, swing = auto_release(arm, start, sc.arm.joint_rate_limits, dt)
    # the arbitrary throw lands at zero delay
    arrival = _states_at(arm, start, swing.torque, dt, np.array([swing.duration]))
    assert _lands(arm, arrival)[0]
    _, throw = non_convex_throw(arm, start, swing.states, sc.arm.joint_rate_limits, dt, D,
                                max_steps=sc.synthesis.max_steps,
                                horizon=sc.synthesis.max_window)
    assert np.array_equal(throw.start, start)
    assert np.all(np.abs(throw.torque) <= np.asarray(arm.torque_limits) + 1e-9)
    assert throw.time_in_preimage_nonlinear >= D
    assert throw.window_steps * dt >= D
    # every delay up to D lands, re-simulated from the start by another integrator
    t_c = throw.window_start_index * dt
    delays = np.linspace(0.0, D, 41)
    assert np.all(_lands(arm, _states_at(arm, start, throw.torque, dt, t_c + delays)))


def test_basket_out_of_reach_is_refused_quickly_with_the_reason() -> None:
    sc = ThrowScenario.embedded().replace(target={"x": 9.0},
                                          arm={"joint_rate_limits": [2.0, 2.0]})
    t0 = time.perf_counter()
    with pytest.raises(UnreachableError, match="joint rates within"):
        run_throw(sc, samples=10, samples_at_D=10)
    assert time.perf_counter() - t0 < 10.0
