"""The throwing arm: dynamics against MuJoCo, exact Jacobians, the closed-form margin
against the ball's flight, and the soundness of the certified bounds."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from robustjump.core.maneuver import check_maneuver
from robustjump.throwing.arm import ThrowingArm

ARMS = [
    ThrowingArm(),
    ThrowingArm(link_lengths=(0.7, 0.35), link_masses=(3.0, 0.6), ball_mass=0.4,
                torque_limits=(60.0, 15.0), gravity=3.7, target=(1.8, 0.4), half_width=0.1),
    ThrowingArm(link_lengths=(0.4, 0.6), link_masses=(1.2, 1.7), ball_mass=0.0,
                gravity=12.0, target=(3.0, -0.5)),
]


def _mjcf(arm: ThrowingArm) -> str:
    l1, l2 = arm.link_lengths
    m1, m2 = arm.link_masses
    mb = max(arm.ball_mass, 1e-300)
    tiny = 1e-14
    # the arm's plane is MuJoCo's x-z plane; hinges about -y turn x towards z
    return f"""
<mujoco>
  <option gravity="0 0 {-arm.gravity!r}" timestep="0.001"/>
  <worldbody>
    <body name="link1" pos="0 0 0">
      <joint name="q1" type="hinge" axis="0 -1 0" damping="0" armature="0"/>
      <inertial pos="{l1 / 2!r} 0 0" mass="{m1!r}"
                diaginertia="{tiny} {m1 * l1**2 / 12!r} {m1 * l1**2 / 12!r}"/>
      <body name="link2" pos="{l1!r} 0 0">
        <joint name="q2" type="hinge" axis="0 -1 0" damping="0" armature="0"/>
        <inertial pos="{l2 / 2!r} 0 0" mass="{m2!r}"
                  diaginertia="{tiny} {m2 * l2**2 / 12!r} {m2 * l2**2 / 12!r}"/>
        <body name="ball" pos="{l2!r} 0 0">
          <inertial pos="0 0 0" mass="{mb!r}" diaginertia="{tiny} {tiny} {tiny}"/>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
"""


@pytest.mark.parametrize("arm", ARMS)
def test_dynamics_match_mujoco(arm: ThrowingArm) -> None:
    mujoco = pytest.importorskip("mujoco")
    model = mujoco.MjModel.from_xml_string(_mjcf(arm))
    data = mujoco.MjData(model)
    rng = np.random.default_rng(1)
    lim = np.asarray(arm.torque_limits)
    worst = 0.0
    for _ in range(200):
        x = np.concatenate([rng.uniform(-np.pi, np.pi, 2), rng.uniform(-20, 20, 2)])
        u = rng.uniform(-lim, lim)
        data.qpos[:] = x[:2]
        data.qvel[:] = x[2:]
        data.qfrc_applied[:] = u
        mujoco.mj_forward(model, data)
        # q'' = M^-1 (tau - bias) from MuJoCo's own mass matrix and bias
        M = np.zeros((2, 2))
        mujoco.mj_fullM(model, data, M)
        ref = np.linalg.solve(M, u - data.qfrc_bias)
        got = arm.dynamics(x, u)
        assert np.allclose(got[:2], x[2:], atol=0, rtol=0)
        worst = max(worst, float(np.max(np.abs(got[2:] - ref) / (1 + np.abs(ref)))))
        assert np.allclose(got[2:], data.qacc, rtol=1e-9, atol=1e-9)
        Mo = arm.mass_matrix(x[1])
        assert np.allclose([M[0, 0], M[0, 1], M[1, 1]], Mo, rtol=1e-9, atol=1e-12)
        assert np.allclose(arm.bias(x), data.qfrc_bias, rtol=1e-9, atol=1e-9)
    assert worst < 1e-9


@pytest.mark.parametrize("arm", ARMS)
def test_inverse_dynamics_inverts(arm: ThrowingArm) -> None:
    rng = np.random.default_rng(2)
    x = rng.uniform(-5, 5, (50, 4))
    u = rng.uniform(-30, 30, (50, 2))
    acc = arm.dynamics(x, u)[:, 2:]
    assert np.allclose(arm.inverse_dynamics(x, acc), u, atol=1e-9)


@pytest.mark.parametrize("arm", ARMS)
def test_jacobians_are_exact(arm: ThrowingArm) -> None:
    check_maneuver(arm)
    rng = np.random.default_rng(3)
    x = rng.uniform(-3, 3, (20, 4))
    u = rng.uniform(-10, 10, (20, 2))
    A, B = arm.jacobians(x, u)
    h = 1e-6
    for i in range(4):
        e = np.zeros(4)
        e[i] = h
        fd = (arm.dynamics(x + e, u) - arm.dynamics(x - e, u)) / (2 * h)
        assert np.allclose(A[:, :, i], fd, rtol=1e-6, atol=1e-6)
    for j in range(2):
        e = np.zeros(2)
        e[j] = h
        fd = (arm.dynamics(x, u + e) - arm.dynamics(x, u - e)) / (2 * h)
        assert np.allclose(B[:, :, j], fd, rtol=1e-6, atol=1e-6)


def _flight_by_integration(arm: ThrowingArm, x: np.ndarray) -> float | None:
    """x where the ball, integrated as an ODE, crosses y_T going down (None: never)."""
    (p, v) = arm.tip(x)
    g, yT = arm.gravity, arm.target[1]

    def rhs(_t: float, y: np.ndarray) -> list[float]:
        return [y[2], y[3], 0.0, -g]

    def event(_t: float, y: np.ndarray) -> float:
        return y[1] - yT

    event.direction = -1  # type: ignore[attr-defined]
    sol = solve_ivp(rhs, (0.0, 6.0), [*p, *v], events=event, rtol=1e-12, atol=1e-12,
                    max_step=0.05)
    if sol.t_events[0].size == 0:
        return None
    return float(sol.y_events[0][0][0])


def _flight_by_sampling(arm: ThrowingArm, X: np.ndarray, dt: float = 2e-4,
                        horizon: float = 6.0) -> np.ndarray:
    """x of the first descending crossing of y_T of the sampled ball path (NaN: none)."""
    t = np.arange(0.0, horizon, dt)
    out = np.full(X.shape[0], np.nan)
    for i, x in enumerate(X):
        path = arm.after_transition(x, t)[:, 0]
        y = path[:, 1] - arm.target[1]
        down = np.flatnonzero((y[:-1] >= 0) & (y[1:] < 0))
        if down.size:
            k = down[0]
            a = y[k] / (y[k] - y[k + 1])
            out[i] = path[k, 0] + a * (path[k + 1, 0] - path[k, 0])
    return out


@pytest.mark.parametrize("arm", ARMS)
def test_margin_closed_form_matches_sampled_flight(arm: ThrowingArm) -> None:
    rng = np.random.default_rng(4)
    X = np.concatenate([rng.uniform(-np.pi, np.pi, (300, 2)), rng.uniform(-12, 12, (300, 2))],
                       -1)
    ref = _flight_by_sampling(arm, X)
    m = arm.goal_margin(X)
    f = arm.flight(X)
    late = f.t_cross > 5.9  # beyond the sampled horizon
    seen = np.isfinite(ref)
    assert np.array_equal(seen | late, f.reaches)
    assert np.allclose(m[seen], np.abs(ref[seen] - arm.target[0]) - arm.half_width, atol=1e-6)
    assert np.all(m[~f.reaches] > 0) and np.all(np.isfinite(m))
    assert seen.sum() > 50 and (~f.reaches).sum() > 10
    # and a few against an ODE integration with event location
    for x in X[:12]:
        r = _flight_by_integration(arm, x)
        if r is None:
            assert not arm.flight(x).reaches or arm.flight(x).t_cross > 5.9
        else:
            assert float(arm.goal_margin(x)) == pytest.approx(
                abs(r - arm.target[0]) - arm.half_width, abs=1e-8)


def test_never_reaching_margin_is_positive_and_continuous() -> None:
    arm = ThrowingArm(target=(2.5, 0.5))
    # the arm stretched along x, thrown straight up: the apex passes below, then above y_T
    rates = np.linspace(0.1, 6.0, 2001)
    z = np.zeros_like(rates)
    X = np.stack([z, z, rates, z], -1)
    m = arm.goal_margin(X)
    reach = arm.flight(X).reaches
    assert np.all(np.isfinite(m)) and np.any(~reach) and np.any(reach)
    assert np.all(m[~reach] > 0)
    assert np.max(np.abs(np.diff(m))) < 0.05  # no jump where the apex meets the plane


@pytest.mark.parametrize("arm", ARMS)
def test_goal_constraints_are_margin_and_its_gradient(arm: ThrowingArm) -> None:
    rng = np.random.default_rng(5)
    x = np.concatenate([rng.uniform(-2, 2, (200, 2)), rng.uniform(-10, 10, (200, 2))], -1)
    g, G = arm.goal_constraints(x)
    assert np.allclose(g.max(axis=-1), arm.goal_margin(x), atol=1e-12)
    h = 1e-7
    smooth = arm.flight(x).reaches & (np.abs(arm.goal_margin(x) + arm.half_width) > 1e-3)
    for i in range(4):
        e = np.zeros(4)
        e[i] = h
        fd = (arm.goal_margin(x + e) - arm.goal_margin(x - e)) / (2 * h)
        got = arm.margin_gradient(x)[:, i]
        ok = smooth & (arm.flight(x).t_cross > 1e-3)
        assert np.allclose(got[ok], fd[ok], rtol=1e-4, atol=1e-4)
        assert np.allclose(G[ok, 0, i] - G[ok, 1, i], 2 * G[ok, 0, i])


@pytest.mark.parametrize("arm", ARMS)
@pytest.mark.parametrize("size", [1e-3, 2e-2, 0.3])
def test_margin_bounds_are_sound(arm: ThrowingArm, size: float) -> None:
    rng = np.random.default_rng(6)
    k = 300
    c = np.concatenate([rng.uniform(-2, 2, (k, 2)), rng.uniform(-10, 10, (k, 2))], -1)
    hw = size * rng.uniform(0.2, 1.0, (k, 4)) * np.array([1, 1, 5, 5])
    lower = arm.margin_lower_bound(c, hw)
    upper, weights = arm.margin_upper_bound(c, hw)
    assert weights.shape == (k, 4) and np.all(weights >= 0)
    s = rng.uniform(-1, 1, (64, k, 4))
    s[:8] = np.sign(s[:8])  # corners too
    m = arm.goal_margin(c + s * hw)
    assert np.all(m >= lower - 1e-12), float((lower - m).max())
    assert np.all(m <= upper + 1e-12), float((m - upper).max())
    # and they are tight on small boxes
    if size == 1e-3:
        assert np.median(upper - lower) < 0.2


def test_bounds_tighten_with_the_box_near_the_nominal_release() -> None:
    arm = ThrowingArm()
    q = arm.inverse_kinematics(np.array([0.5, 0.6]))
    J = arm.tip_jacobian(q)
    x = np.concatenate([q, np.linalg.solve(J, np.array([3.0, 3.0]))])
    widths = []
    for s in (1e-2, 1e-3, 1e-4):
        hw = np.full((1, 4), s)
        up, _ = arm.margin_upper_bound(x[None], hw)
        lo = arm.margin_lower_bound(x[None], hw)
        widths.append(float(up[0] - lo[0]))
    assert widths[1] < 0.2 * widths[0] and widths[2] < 0.2 * widths[1]
