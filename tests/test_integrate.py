"""The one integrator (robustjump.core.integrate) on two- and four-state systems."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest
from fourstate import NoScalar, PointMassTarget
from scipy.integrate import solve_ivp

from robustjump.climbing.robot import ClimbingRobot
from robustjump.core import codegen, integrate
from robustjump.errors import ConfigError, DimensionError

ROBOT = ClimbingRobot()
SYSTEMS = {
    "climber n=2 m=1": ROBOT,
    "point mass n=4 m=2": PointMassTarget(),
    "point mass n=4 m=1": PointMassTarget(inputs=1),
}


def random_point(system, rng, k=None):
    shape = () if k is None else (k,)
    x = rng.uniform(-1.5, 1.5, shape + (system.state_dim,))
    u = rng.uniform(-2.0, 2.0, shape + (system.input_dim,))
    return x, u


# --------------------------------------------------------------------------- sensitivities
@pytest.mark.parametrize("name", list(SYSTEMS))
def test_step_sensitivities_match_central_differences(name):
    system = SYSTEMS[name]
    rng = np.random.default_rng(1)
    n, m = system.state_dim, system.input_dim
    x, u = random_point(system, rng, 5)
    dt, s = 0.05, 3
    nxt, A, B = integrate.step(system, x, u, dt, s, sensitivities=True)
    assert A.shape == (5, n, n) and B.shape == (5, n, m)
    assert np.array_equal(nxt, integrate.step(system, x, u, dt, s))
    eps = 1e-6
    for i in range(n):
        e = np.zeros(n)
        e[i] = eps
        fd = (integrate.step(system, x + e, u, dt, s) - integrate.step(system, x - e, u, dt, s))
        np.testing.assert_allclose(A[:, :, i], fd / (2 * eps), rtol=0, atol=1e-8)
    for j in range(m):
        e = np.zeros(m)
        e[j] = eps
        fd = (integrate.step(system, x, u + e, dt, s) - integrate.step(system, x, u - e, dt, s))
        np.testing.assert_allclose(B[:, :, j], fd / (2 * eps), rtol=0, atol=1e-8)


@pytest.mark.parametrize("name", list(SYSTEMS))
def test_rollout_sensitivities_chain_to_the_trajectory_derivative(name):
    system = SYSTEMS[name]
    rng = np.random.default_rng(2)
    m = system.input_dim
    x0, _ = random_point(system, rng)
    u = rng.uniform(-2, 2, (12, m))
    X, A, B = integrate.rollout(system, x0, u, 0.02, 2, sensitivities=True)
    # the per-step derivatives are those of step at the visited states
    _, A1, B1 = integrate.step(system, X[:-1], u, 0.02, 2, sensitivities=True)
    np.testing.assert_allclose(A, A1, rtol=0, atol=1e-14)
    np.testing.assert_allclose(B, B1, rtol=0, atol=1e-14)
    # d x_N / d u_3 = A_{N-1} ... A_4 B_3, against finite differences of the whole rollout
    J = B[3]
    for k in range(4, 12):
        J = A[k] @ J
    eps = 1e-6
    for j in range(m):
        up, dn = u.copy(), u.copy()
        up[3, j] += eps
        dn[3, j] -= eps
        fd = (integrate.rollout(system, x0, up, 0.02, 2)[-1]
              - integrate.rollout(system, x0, dn, 0.02, 2)[-1]) / (2 * eps)
        np.testing.assert_allclose(J[:, j], fd, rtol=0, atol=1e-8)


# --------------------------------------------------------------------------- batches
@pytest.mark.parametrize("name", list(SYSTEMS))
def test_rollout_batch_equals_single_trajectories(name):
    system = SYSTEMS[name]
    rng = np.random.default_rng(3)
    m = system.input_dim
    x0, _ = random_point(system, rng, 4)
    u = rng.uniform(-2, 2, (4, 15, m))
    batch = integrate.rollout(system, x0, u, 0.01, 3)
    assert batch.shape == (4, 16, system.state_dim)
    for i in range(4):
        single = integrate.rollout(system, x0[i], u[i], 0.01, 3)
        np.testing.assert_allclose(batch[i], single, rtol=0, atol=1e-14)
    shared = integrate.rollout(system, x0, u[0], 0.01, 3)
    np.testing.assert_allclose(shared[2], integrate.rollout(system, x0[2], u[0], 0.01, 3),
                               rtol=0, atol=1e-14)


@pytest.mark.parametrize("name", list(SYSTEMS))
def test_rollout_scalar_equals_rollout(name):
    system = SYSTEMS[name]
    rng = np.random.default_rng(4)
    x0, _ = random_point(system, rng)
    u = rng.uniform(-2, 2, (40, system.input_dim))
    fast = integrate.rollout_scalar(system, x0, u, 0.01, 4)
    ref = integrate.rollout(system, x0, u, 0.01, 4)
    np.testing.assert_allclose(fast, ref, rtol=0, atol=1e-13)
    # without the fast path, rollout_scalar is rollout itself
    plain = NoScalar(inputs=system.input_dim) if system.state_dim == 4 else None
    if plain is not None:
        fast = integrate.rollout_scalar(plain, x0, u, 0.01, 4)
        assert np.array_equal(fast, integrate.rollout(plain, x0, u, 0.01, 4))


def test_scalar_stepper_matches_step_and_a_hand_written_rk4():
    rng = np.random.default_rng(5)
    for system in SYSTEMS.values():
        adv = integrate.scalar_stepper(system)
        x, u = random_point(system, rng)
        got = np.array(adv(tuple(x), tuple(u), 0.03, 5))
        ref = integrate.step(system, x, u, 0.03, 5)
        np.testing.assert_allclose(got, ref, rtol=0, atol=1e-14)
    # the climber's stepper is generated (dynamics written into the stages): bit-identical
    # to RK4 calling dynamics_scalar once per stage
    adv = integrate.scalar_stepper(ROBOT)
    f = ROBOT.dynamics_scalar
    for _ in range(200):
        x = (rng.uniform(-3, 3), rng.uniform(-6, 6))
        u = (rng.uniform(-5, 5),)
        a, b = x
        h = 0.01 / 2
        for _ in range(2):
            p1, q1 = f((a, b), u)
            p2, q2 = f((a + 0.5 * h * p1, b + 0.5 * h * q1), u)
            p3, q3 = f((a + 0.5 * h * p2, b + 0.5 * h * q2), u)
            p4, q4 = f((a + h * p3, b + h * q3), u)
            a += h / 6.0 * (p1 + 2.0 * p2 + 2.0 * p3 + p4)
            b += h / 6.0 * (q1 + 2.0 * q2 + 2.0 * q3 + q4)
        assert adv(x, u, 0.01, 2) == (a, b)


@dataclass(frozen=True)
class TwoPendula:
    """Four states, one expression per derivative: the generated stepper's n > 2 path."""

    k: float = 2.0
    c: float = 0.1
    state_dim = 4
    input_dim = 2

    def dynamics(self, x, u):
        x, u = np.asarray(x, float), np.asarray(u, float)
        return np.stack([x[..., 1], u[..., 0] - self.k * np.sin(x[..., 0]) - self.c * x[..., 1],
                         x[..., 3], u[..., 1] * self.k - np.sin(x[..., 2] - x[..., 0])], -1)

    def dynamics_scalar(self, x, u):
        return (x[1], u[0] - self.k * math.sin(x[0]) - self.c * x[1],
                x[3], u[1] * self.k - math.sin(x[2] - x[0]))


def test_generated_stepper_for_four_states_equals_the_called_one():
    system = TwoPendula()
    adv = integrate.scalar_stepper(system)
    assert "stepper" in adv.__code__.co_filename  # generated, not the generic loop
    rng = np.random.default_rng(6)
    f = system.dynamics_scalar
    for _ in range(50):
        x = tuple(rng.uniform(-2, 2, 4))
        u = tuple(rng.uniform(-1, 1, 2))
        y = x
        h = 0.02 / 3
        for _ in range(3):
            k1 = f(y, u)
            k2 = f(tuple(y[i] + 0.5 * h * k1[i] for i in range(4)), u)
            k3 = f(tuple(y[i] + 0.5 * h * k2[i] for i in range(4)), u)
            k4 = f(tuple(y[i] + h * k3[i] for i in range(4)), u)
            y = tuple(y[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
                      for i in range(4))
        assert adv(x, u, 0.02, 3) == y


# --------------------------------------------------------------------------- generated batch step
def rk4_calling_dynamics(system, x, u, dt, substeps):
    """RK4 calling the vectorised ``dynamics`` per stage (the generic arithmetic)."""
    x, u = np.asarray(x, float), np.asarray(u, float)
    lead = np.broadcast_shapes(x.shape[:-1], u.shape[:-1])
    x = np.broadcast_to(x, lead + x.shape[-1:]).copy()
    f = system.dynamics
    h = dt / substeps
    for _ in range(substeps):
        k1 = f(x, u)
        k2 = f(x + 0.5 * h * k1, u)
        k3 = f(x + 0.5 * h * k2, u)
        k4 = f(x + h * k3, u)
        x = x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return x


class CountingRobot(ClimbingRobot):
    """The climber, counting the calls of its vectorised dynamics."""

    calls = [0]

    def dynamics(self, x, u):
        self.calls[0] += 1
        return super().dynamics(x, u)


class DividingRobot(ClimbingRobot):
    """The climber whose vectorised dynamics divides by the inertia (dynamics_scalar
    multiplies by its inverse): the two do different operations."""

    def dynamics(self, x, u):
        x, u = np.asarray(x, float), np.asarray(u, float)
        acc = u[..., 0] / self.inertia - self.gravity / self.length * np.cos(x[..., 0])
        return np.stack(np.broadcast_arrays(x[..., 1], acc), axis=-1)


class StatementsPointMass(PointMassTarget):
    """The point mass with a ``dynamics_scalar`` of several statements."""

    def dynamics_scalar(self, x, u):
        vx, vy = x[2], x[3]
        s = math.sqrt(1.0 + vx * vx + vy * vy)
        return (vx, vy, u[0] - self.drag * s * vx, u[1] - self.gravity - self.drag * s * vy)


GENERATED = {
    "climber": ROBOT,
    "climber m=0.7 L=1.3 g=9.5": ClimbingRobot(mass=0.7, length=1.3, gravity=9.5),
    "point mass n=4 m=2": PointMassTarget(drag=0.45, gravity=1.7),
}


@pytest.mark.parametrize("name", list(GENERATED))
def test_generated_batch_step_is_bit_identical_to_rk4_calling_dynamics(name):
    system = GENERATED[name]
    assert integrate.vectorised_stepper(system) is not None
    assert integrate.vectorised_stepper(system) is integrate.vectorised_stepper(system)
    rng = np.random.default_rng(9)
    n, m = system.state_dim, system.input_dim
    k = 1000
    cases = [
        (rng.uniform(-4, 4, (k, n)), rng.uniform(-6, 6, (k, m))),  # the Monte-Carlo batch
        (rng.uniform(-4, 4, (k, n)), rng.uniform(-6, 6, m)),  # one shared input
        (rng.uniform(-4, 4, n), rng.uniform(-6, 6, m)),  # one state
        (rng.uniform(-4, 4, n), rng.uniform(-6, 6, (7, m))),  # one state, many inputs
        (rng.uniform(-4, 4, (2, 5, n)), rng.uniform(-6, 6, (5, m))),  # broadcast leads
    ]
    for x, u in cases:
        for dt, s in ((0.01, 1), (0.037, 3), (-0.02, 2)):
            got = integrate.step(system, x, u, dt, s)
            ref = rk4_calling_dynamics(system, x, u, dt, s)
            assert got.shape == ref.shape
            assert np.array_equal(got, ref)
    # and the batch helpers built on step
    x, u = cases[0]
    X = integrate.rollout(system, x[:50], rng.uniform(-3, 3, (50, 12, m)), 0.02, 2)
    assert np.all(np.isfinite(X)) and X.shape == (50, 13, n)


def test_generated_batch_step_calls_no_dynamics():
    robot = CountingRobot(mass=1.3)
    x, u = np.zeros((10, 2)), np.ones((10, 1))
    integrate.step(robot, x, u, 0.01, 2)  # generates and checks the stepper
    before = CountingRobot.calls[0]
    out = integrate.step(robot, x, u, 0.01, 2)
    assert CountingRobot.calls[0] == before
    assert np.array_equal(out, rk4_calling_dynamics(robot, x, u, 0.01, 2))
    # per-state step lengths keep calling the system (4 stages x 2 steps)
    before = CountingRobot.calls[0]
    integrate.step(robot, x, u, np.full(10, 0.01), 2)
    assert CountingRobot.calls[0] == before + 8


def test_batch_step_falls_back_for_other_forms():
    rng = np.random.default_rng(10)
    # several statements; an input index beyond input_dim; no dynamics_scalar at all
    for system in (StatementsPointMass(), PointMassTarget(inputs=1), NoScalar()):
        assert codegen.vectorised_rk4_stepper(system) is None
        assert integrate.vectorised_stepper(system) is None
        x, u = random_point(system, rng, 20)
        assert np.array_equal(integrate.step(system, x, u, 0.03, 2),
                              rk4_calling_dynamics(system, x, u, 0.03, 2))
    # generated, but dynamics does other operations: the check on probe states refuses it
    robot = DividingRobot(mass=0.7, length=1.3)
    assert codegen.vectorised_rk4_stepper(robot) is not None
    assert integrate.vectorised_stepper(robot) is None
    x, u = random_point(robot, rng, 20)
    assert np.array_equal(integrate.step(robot, x, u, 0.03, 2),
                          rk4_calling_dynamics(robot, x, u, 0.03, 2))


# --------------------------------------------------------------------------- reference
@pytest.mark.parametrize("name", list(SYSTEMS))
def test_rk4_converges_to_the_dop853_reference_at_fourth_order(name):
    system = SYSTEMS[name]
    rng = np.random.default_rng(7)
    x0, _ = random_point(system, rng)
    u = rng.uniform(-2, 2, (20, system.input_dim))
    dt = 0.1
    ref = integrate.simulate(system, x0, u, dt).states
    errs = [np.max(np.abs(integrate.rollout(system, x0, u, dt, s) - ref)) for s in (1, 2, 4)]
    assert errs[2] < 1e-6
    for coarse, fine in zip(errs, errs[1:], strict=False):
        assert 10.0 < coarse / fine < 24.0  # 2^4 = 16


def test_simulate_matches_an_independent_solver_on_four_states():
    system = PointMassTarget()
    u = np.tile([1.0, 2.0], (30, 1))  # constant input: one smooth ODE
    x0 = np.array([0.0, 0.0, 0.5, -0.2])
    sim = integrate.simulate(system, x0, u, 0.02, dense=True)
    ref = solve_ivp(lambda _t, x: system.dynamics(x, u[0]), (0, 0.6), x0, method="Radau",
                    rtol=1e-12, atol=1e-13, t_eval=sim.times)
    np.testing.assert_allclose(sim.states, ref.y.T, rtol=0, atol=1e-9)
    assert sim.dense is not None
    np.testing.assert_allclose(sim.dense(sim.times), sim.states, rtol=0, atol=1e-9)
    assert sim.dense(np.zeros((2, 3))).shape == (2, 3, 4)
    assert sim.u.shape == (30, 2)


def test_advance_by_per_state_durations():
    system = PointMassTarget()
    rng = np.random.default_rng(8)
    x, u = random_point(system, rng, 3)
    d = np.array([0.0, 0.01, 0.03])
    out = integrate.advance(system, x, u, d, substeps=6)
    assert np.array_equal(out[0], x[0])
    np.testing.assert_allclose(out[2], integrate.step(system, x[2], u[2], 0.03, 6), atol=1e-15)
    with pytest.raises(ConfigError, match="duration"):
        integrate.advance(system, x, u, -d)


def test_shape_errors_name_the_argument():
    system = PointMassTarget()
    with pytest.raises(DimensionError, match="x must have last dimension 4"):
        integrate.step(system, np.zeros(3), np.zeros(2), 0.1)
    with pytest.raises(DimensionError, match="u must have last dimension 2"):
        integrate.step(system, np.zeros(4), np.zeros(1), 0.1)
    with pytest.raises(DimensionError, match="u must have shape"):
        integrate.simulate(system, np.zeros(4), np.zeros((3, 3)), 0.1)
    with pytest.raises(DimensionError, match="x0 must have shape"):
        integrate.rollout(system, np.zeros(3), np.zeros((3, 2)), 0.1)
    # a one-input system takes (N,) inputs
    assert integrate.inputs_array(PointMassTarget(inputs=1), np.zeros(5)).shape == (5, 1)


class FailingRobot(ClimbingRobot):
    """The climber whose dynamics raise from their 50th evaluation on."""

    calls = [0]
    error: type[BaseException] = KeyboardInterrupt

    def dynamics_scalar(self, x, u):
        self.calls[0] += 1
        if self.calls[0] >= 50:
            raise self.error("raised in the right-hand side")
        return super().dynamics_scalar(x, u)


@pytest.mark.parametrize("error", [KeyboardInterrupt, ConfigError, ZeroDivisionError])
def test_simulate_passes_on_what_the_dynamics_raise(error):
    """DOP853 is Fortran: an exception in its callback would come back as a ValueError."""
    robot = FailingRobot()
    FailingRobot.calls[0] = 0
    FailingRobot.error = error
    with pytest.raises(error, match="right-hand side"):
        integrate.simulate(robot, [-1.5, 0.0], np.full((20, 1), 2.0), 0.01)
    assert FailingRobot.calls[0] == 50  # the first raise ends the integration
