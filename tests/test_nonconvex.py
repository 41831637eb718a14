"""Non-convex most-robust synthesis: verified on the nonlinear model, beats the convex plan,
close to the grid bound; the Figure 11 drawing."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import minimize_scalar

import robustjump.core.scp as nc
from robustjump.climbing.band import goal_constraints, signed_offset
from robustjump.climbing.nonconvex import (
    grid_bound,
    neighbourhood_box,
    non_convex_window,
    scp_settings,
)
from robustjump.climbing.preimage import catch_distance, nominal_state
from robustjump.climbing.robot import ClimbingRobot
from robustjump.climbing.scenario import Scenario
from robustjump.core.polytope import Polytope
from robustjump.core.scp import NonConvexResult, ScpSettings, non_convex_most_robust
from robustjump.core.synthesis import most_robust
from robustjump.core.windowcheck import WindowCheck, check_window
from robustjump.errors import ConfigError, DimensionError, InfeasibleError

DT = 0.01


def _centre_rate(robot, theta: float, guess: float) -> float:
    """Rate on the eps = 0 centre curve at ``theta`` (minimum of the catch distance)."""
    res = minimize_scalar(
        lambda w: float(catch_distance(robot, theta, w).distance),
        bracket=(guess - 0.2, guess, guess + 0.2),
        tol=1e-10,
    )
    return float(res.x)


def _independent_check(robot, x0, u, dt, box, step=5e-5):
    """Re-simulate with scipy's DOP853 (not the package's integrators) and sample densely.

    Returns the largest catch distance over the window, whether every sample is in the
    box, and the states at the control instants.
    """
    x = np.asarray(x0, float)
    u = np.asarray(u, float).reshape(-1)
    states = [x]
    pts = []
    m = int(round(dt / step))
    for tau in u:
        sol = solve_ivp(
            lambda _t, y, tau=tau: robot.swing_rhs(y, tau), (0.0, dt), x, method="DOP853",
            rtol=1e-11, atol=1e-12, dense_output=True,
        )
        pts.append(sol.sol(np.linspace(0.0, dt, m + 1)).T)
        x = sol.y[:, -1]
        states.append(x)
    P = np.concatenate(pts)
    d = catch_distance(robot, P[:, 0], P[:, 1]).distance
    in_box = bool(np.all((P >= box[0]) & (P <= box[1])))
    return float(d.max()), in_box, np.array(states)


@pytest.fixture(scope="module")
def paper() -> Scenario:
    return Scenario.paper()


@pytest.fixture(scope="module")
def box(paper: Scenario) -> np.ndarray:
    return neighbourhood_box(paper)


@pytest.fixture(scope="module")
def convex_init(paper: Scenario):
    """The most-robust plan of the linearised model in a thin quadrilateral along the band."""
    robot = ClimbingRobot.from_scenario(paper)
    nominal = nominal_state(paper)
    lo_th, hi_th = nominal[0] - 0.12, nominal[0] + 0.12
    w_lo = _centre_rate(robot, lo_th, nominal[1] - 0.2)
    w_hi = _centre_rate(robot, hi_th, nominal[1] + 0.2)
    V = [[lo_th, w_lo - 0.04], [hi_th, w_hi - 0.04], [hi_th, w_hi + 0.04], [lo_th, w_lo + 0.04]]
    poly = Polytope.from_vertices(V)
    system = robot.discrete_linearization(nominal, DT)
    res = most_robust(system, poly, -robot.torque_limit, robot.torque_limit, 200)
    assert res.steps >= 5
    return res


@pytest.fixture(scope="module")
def result(paper: Scenario, convex_init) -> NonConvexResult:
    return non_convex_window(paper, convex_init)


@pytest.fixture(scope="module")
def bound(paper: Scenario):
    return grid_bound(paper)


# --------------------------------------------------------------------------- geometry
def test_signed_offset_is_the_catch_distance_with_a_sign_and_its_gradient_is_exact(paper):
    robot = ClimbingRobot.from_scenario(paper)
    rng = np.random.default_rng(5)
    nominal = nominal_state(paper)
    x = nominal + rng.uniform([-0.2, -0.15], [0.2, 0.15], size=(30, 2))
    d, s, grad = signed_offset(robot, x)
    assert np.allclose(np.abs(s), d, atol=1e-12)
    e = 1e-7
    for j in range(2):
        dx = np.zeros(2)
        dx[j] = e
        fd = (signed_offset(robot, x + dx)[1] - signed_offset(robot, x - dx)[1]) / (2 * e)
        near = d < 0.3  # away from the centre curve's sign flip of a far-away minimum
        assert np.allclose(grad[near, j], fd[near], atol=1e-5, rtol=1e-5)
    # the two sides of the band carry opposite signs
    th = nominal[0]
    lo = signed_offset(robot, np.array([[th, nominal[1] - 0.05]]))[1][0]
    hi = signed_offset(robot, np.array([[th, nominal[1] + 0.05]]))[1][0]
    assert lo * hi < 0


def test_check_window_finds_the_first_exit(paper, box):
    robot = ClimbingRobot.from_scenario(paper)
    x0 = nominal_state(paper)
    u = np.full(40, 5.0)  # full positive torque leaves the band quickly
    chk = check_window(robot, x0, u, DT, box)
    assert not chk.ok
    dmax, _, states = _independent_check(robot, x0, u[: chk.verified_steps], DT, box)
    assert dmax <= robot.catch_radius
    # one more step includes the exit
    dmax2, _, _ = _independent_check(robot, x0, u[: chk.verified_steps + 1], DT, box)
    assert dmax2 > robot.catch_radius
    assert chk.first_failure == pytest.approx(chk.verified_steps * DT, abs=DT)
    assert WindowCheck.from_dict(json.loads(json.dumps(chk.to_dict()))) == chk


# --------------------------------------------------------------------------- the embedded scenario
def test_result_is_confirmed_by_an_independent_resimulation(paper, box, result):
    robot = ClimbingRobot.from_scenario(paper)
    assert result.window_steps == result.u.size and result.states.shape == (result.u.size + 1, 2)
    dmax, in_box, states = _independent_check(robot, result.x0, result.u, DT, box)
    assert dmax <= robot.catch_radius
    assert in_box
    assert np.allclose(states, result.states, atol=1e-8)
    assert np.all(np.abs(result.u) <= robot.torque_limit)
    assert result.min_margin > 0.0
    assert result.verification["rk4_vs_dop853"] < 1e-9
    assert result.time_in_preimage >= result.window_s - 1e-9


def test_result_beats_the_convex_plan(result, convex_init):
    assert result.init_steps == convex_init.steps
    assert result.window_steps >= max(result.init_verified_steps, 0)
    assert result.window_steps >= convex_init.steps + 5
    assert result.time_in_preimage > result.init_time_in_preimage
    assert result.ratio_to_init > 1.2


def test_result_reaches_90_percent_of_the_grid_bound(result, bound):
    assert np.allclose(bound.box, result.box)
    assert result.window_steps <= bound.bound_steps
    assert result.window_steps >= 0.9 * bound.bound_steps
    assert result.time_in_preimage < bound.continuous_bound_s + 1e-9 + DT  # from x0 on


def test_result_serialises(result):
    data = json.loads(json.dumps(result.to_dict()))
    back = NonConvexResult.from_dict(data)
    assert back.window_steps == result.window_steps
    assert np.array_equal(back.u, result.u) and np.array_equal(back.x0, result.x0)
    assert back.time_in_preimage == result.time_in_preimage
    assert len(back.iterations) == len(result.iterations) > 0
    assert any(e["verified"] for e in back.iterations)
    traj = result.to_trajectory()
    assert traj.n_steps == result.window_steps
    assert traj.detach_index == result.window_steps // 2


# --------------------------------------------------------------------------- tight boxes
def test_tight_box_window_is_verified_and_below_its_bound(paper):
    """A box that cuts the band short: the window must still be verified, and bounded."""
    robot = ClimbingRobot.from_scenario(paper)
    nominal = nominal_state(paper)
    tight = np.array([nominal - [0.08, 0.3], nominal + [0.08, 0.3]])
    x0 = nominal.copy()
    res = non_convex_window(
        paper, (x0, np.zeros(3)), box=tight, settings=scp_settings(paper.nonconvex, margin=0.0)
    )
    dmax, in_box, _ = _independent_check(robot, res.x0, res.u, DT, tight)
    assert dmax <= robot.catch_radius and in_box
    grid = grid_bound(paper, box=tight, resolution=(400, 600))
    assert 1 <= res.window_steps <= grid.bound_steps
    assert np.all((res.states >= tight[0]) & (res.states <= tight[1]))


def test_an_unverifiable_initial_plan_is_an_error(paper, box):
    far = np.array([1.3, -2.0])  # inside the box, far outside the band
    with pytest.raises(InfeasibleError, match="first state") as info:
        non_convex_window(
            paper, (far, np.zeros(5)), box=box, settings=scp_settings(paper.nonconvex, max_iter=3)
        )
    assert info.value.reason == "init_outside"


def test_bad_arguments_are_rejected(paper, box):
    x0 = nominal_state(paper)
    with pytest.raises(ConfigError, match="input bounds"):
        non_convex_window(paper, (x0, np.full(3, 9.0)), box=box)
    with pytest.raises(ConfigError, match="init must be"):
        non_convex_window(paper, "plan", box=box)
    with pytest.raises(DimensionError, match="init x0"):
        non_convex_window(paper, (np.zeros(3), np.zeros(3)), box=box)
    with pytest.raises(ConfigError, match="max_iter"):
        non_convex_window(
            paper, (x0, np.zeros(3)), box=box, settings=scp_settings(paper.nonconvex, max_iter=0)
        )
    with pytest.raises(ConfigError, match="margin"):
        non_convex_window(
            paper, (x0, np.zeros(3)), box=box, settings=scp_settings(paper.nonconvex, margin=-1.0)
        )
    with pytest.raises(DimensionError, match="box must have shape"):
        non_convex_window(paper, (x0, np.zeros(3)), box=np.zeros(3))
    with pytest.raises(DimensionError, match="init u"):
        non_convex_window(paper, (x0, np.zeros((3, 2))), box=box)
    with pytest.raises(ConfigError, match="check_resolution"):
        ScpSettings(check_resolution=0.0)


# --------------------------------------------------------------------------- figure
def test_figure_11_draws_both_windows(paper, result, convex_init, bound, tmp_path):
    from robustjump.plots.nonconvex import plot_non_convex
    from robustjump.views import box_grid

    grid = box_grid(ClimbingRobot.from_scenario(paper), result.box, resolution=41)
    drawn = plot_non_convex(
        grid, result, convex_states=convex_init.states, viability=bound,
    )
    right = drawn["right"]
    line = right["non_convex"]["line"]
    assert np.allclose(np.c_[line.get_xdata(), line.get_ydata()], result.states)
    assert "convex" in drawn["left"] and "bound_cells" in right
    assert f"{result.window_steps} steps" in right["legend"].get_texts()[-1].get_text()
    path = tmp_path / "fig11_non_convex.png"
    drawn["figure"].savefig(path, dpi=60)
    assert path.stat().st_size > 5000


def test_a_window_the_final_resimulation_rejects_is_never_returned(paper, box, monkeypatch):
    """Make the adaptive check reject every window longer than 12 steps."""
    real = nc.stays_in_goal

    def strict(system, x0, u, dt, sets, resolution=1e-4):
        stays, states = real(system, x0, u, dt, sets, resolution)
        if sets[0][1] is not None and len(u) > 12:
            stays[0] = dict(stays[0], t_exit=0.5 * len(u) * dt)
        return stays, states

    monkeypatch.setattr(nc, "stays_in_goal", strict)
    x0 = nominal_state(paper)
    res = non_convex_window(paper, (x0, np.zeros(3)), box=box, max_steps=16)
    assert res.window_steps <= 12
    assert res.verification["rejected_by_final_check"] >= 1
    robot = ClimbingRobot.from_scenario(paper)
    dmax, in_box, _ = _independent_check(robot, res.x0, res.u, DT, box)
    assert dmax <= robot.catch_radius and in_box


def test_the_adaptive_check_of_a_zero_step_window_checks_the_first_state(paper, box):
    """A window of no steps (a verified first state alone, as the SCP's final check may fall
    back to) is measured, not refused."""
    from robustjump.core.windowcheck import stays_in_goal

    robot = ClimbingRobot.from_scenario(paper)
    x0 = nominal_state(paper)
    (in_box, free), states = stays_in_goal(robot, x0, np.zeros((0, 1)), DT,
                                           [(0.0, box), (0.3, None)])
    assert in_box["t_exit"] >= 0.0  # the SCP's test of a 0-step window: t_exit >= 0 * dt
    assert 0.0 < free["t_exit"] <= 0.3
    np.testing.assert_allclose(states[0], x0)


# --------------------------------------------------------------------------- goal constraints
def test_goal_constraints_are_the_band_boundaries_near_each_state(paper):
    """The two linear constraints at x: tangent to the boundaries s = +-eps, gradients of s."""
    robot = ClimbingRobot.from_scenario(paper)
    eps = robot.catch_radius
    rng = np.random.default_rng(8)
    nominal = nominal_state(paper)
    x = nominal + rng.uniform([-0.15, -0.08], [0.15, 0.08], size=(40, 2))
    d, s, grad = signed_offset(robot, x)
    near = d < 2 * eps
    assert near.sum() > 10
    x, d, s, grad = x[near], d[near], s[near], grad[near]
    values, gradients = robot.goal_constraints(x)
    assert values.shape == (len(x), 2) and gradients.shape == (len(x), 2, 2)
    assert np.array_equal(values, goal_constraints(robot, x)[0])
    # to first order in the distance to its boundary, each constraint is s - eps (resp.
    # -s - eps) with gradient ds/dx (resp. -ds/dx)
    for q, sign in enumerate((1.0, -1.0)):
        exact = sign * s - eps
        assert np.all(np.abs(values[:, q] - exact) <= 0.25 * exact**2 + 1e-6)
        err = np.abs(gradients[:, q] - sign * grad).max(axis=1)
        assert np.all(err <= 0.5 * np.abs(exact) + 1e-4)
    # both hold exactly where the state is in the preimage (away from the boundary)
    clear = np.abs(d - eps) > 3e-3
    assert np.array_equal(values[clear].max(axis=1) <= 0, d[clear] <= eps)
    # the tangent points lie on the boundaries: stepping to where a constraint is zero
    # along its gradient lands on |s| = eps
    for q in range(2):
        g = gradients[:, q]
        y = x - (values[:, q] / np.einsum("ij,ij->i", g, g))[:, None] * g
        assert np.allclose(np.abs(signed_offset(robot, y)[1]), eps, atol=2e-4)


# --------------------------------------------------------------------------- any dimension
class _CartArm:
    """A 4-state, 2-input system with a curved goal band (for the generic SCP).

    Carriage position ``p`` and speed ``v`` (input ``u_0``, friction), an arm angle ``q``
    and rate ``w`` (input ``u_1``, gravity, pushed by the carriage).  A release succeeds when
    the horizontal speed of the arm's tip, ``h(x) = v + 0.5 w cos q``, is within ``0.05`` of
    ``1``: goal margin ``|h - 1| - 0.05``.
    """

    state_dim = 4
    input_dim = 2
    angle_coordinates = (2,)
    state_names = ("p", "v", "q", "w")
    state_units = ("m", "m/s", "rad", "rad/s")
    input_names = ("force", "torque")
    input_units = ("N", "N m")
    input_lower = np.array([-2.0, -2.0])
    input_upper = np.array([2.0, 2.0])
    target, width = 1.0, 0.05

    def dynamics(self, x, u):
        x, u = np.asarray(x, float), np.asarray(u, float)
        p, v, q, w = np.moveaxis(x, -1, 0)
        a = u[..., 0] - 0.2 * v
        b = u[..., 1] - 3.0 * np.sin(q) + 0.5 * v
        return np.stack(np.broadcast_arrays(v, a, w, b), axis=-1)

    def jacobians(self, x, u):
        x = np.asarray(x, float)
        lead = np.broadcast_shapes(x.shape[:-1], np.shape(u)[:-1])
        A = np.zeros(lead + (4, 4))
        A[..., 0, 1] = 1.0
        A[..., 1, 1] = -0.2
        A[..., 2, 3] = 1.0
        A[..., 3, 2] = -3.0 * np.cos(x[..., 2])
        A[..., 3, 1] = 0.5
        B = np.zeros(lead + (4, 2))
        B[..., 1, 0] = 1.0
        B[..., 3, 1] = 1.0
        return A, B

    def tip_speed(self, x):
        x = np.asarray(x, float)
        return x[..., 1] + 0.5 * x[..., 3] * np.cos(x[..., 2])

    def goal_margin(self, x):
        return np.abs(self.tip_speed(x) - self.target) - self.width

    def goal_constraints(self, x):
        x = np.asarray(x, float)
        h = self.tip_speed(x) - self.target
        g = np.zeros(x.shape[:-1] + (4,))
        g[..., 1] = 1.0
        g[..., 2] = -0.5 * x[..., 3] * np.sin(x[..., 2])
        g[..., 3] = 0.5 * np.cos(x[..., 2])
        values = np.stack([h - self.width, -h - self.width], axis=-1)
        return values, np.stack([g, -g], axis=-2)


def test_scp_lengthens_a_window_of_a_four_state_system():
    system = _CartArm()
    nominal = np.array([-0.2, 0.8, 0.3, 0.45])
    box = np.array([nominal - [0.3, 0.4, 0.6, 1.5], nominal + [0.5, 0.4, 0.6, 1.5]])
    dt = 0.02
    init = (nominal, np.zeros((12, 2)))  # drifts out of the band after a few steps
    accepted = []

    def progress(steps, total, *, success, x0, u):
        assert total == 25
        if success:
            accepted.append((x0.copy(), u.copy()))

    settings = ScpSettings(check_resolution=1e-3)
    res = non_convex_most_robust(system, init, box, dt, settings, max_steps=25, progress=progress)
    assert res.verification["window_check"]["ok"]
    assert res.u.shape == (res.window_steps, 2) and res.states.shape == (res.window_steps + 1, 4)
    assert 0 <= res.init_verified_steps < res.init_steps
    assert res.window_steps > res.init_steps
    # the linear programmes did the work: some LP step was accepted
    assert any(e["accepted"] and e["lp_status"] != "none" for e in res.iterations)
    assert res.window_steps == 25  # the box allows longer windows: the cap is reached
    assert res.verification["rk4_vs_dop853"] < 1e-9
    assert len(accepted) >= 2 and (accepted[-1][1] == res.u).all()

    # every accepted window is inside the goal and the box on the nonlinear model
    for x0, u in accepted:
        assert np.all(u >= system.input_lower) and np.all(u <= system.input_upper)
        assert _inside_on_nonlinear_model(system, x0, u, dt, box)
    # the stay in the goal, measured independently, covers the window
    assert res.time_in_preimage >= res.window_s - 1e-9


def _inside_on_nonlinear_model(system, x0, u, dt, box, samples=41):
    """Re-simulate with scipy's DOP853 (not the package's integrators), sample densely:
    every sample in the goal preimage and in the box?"""
    x = np.asarray(x0, float)
    for uk in u:
        sol = solve_ivp(
            lambda _t, y, uk=uk: system.dynamics(y, uk), (0.0, dt), x, method="DOP853",
            rtol=1e-11, atol=1e-12, dense_output=True,
        )
        P = sol.sol(np.linspace(0.0, dt, samples)).T
        if system.goal_margin(P).max() > 0.0 or not np.all((P >= box[0]) & (P <= box[1])):
            return False
        x = sol.y[:, -1]
    return True


def test_scp_on_the_shared_four_state_test_system():
    """The point mass of tests/fourstate.py (one thrust input, a disc-shaped goal)."""
    from fourstate import PointMassTarget

    system = PointMassTarget(inputs=1)
    x0 = np.array([0.5, 0.2, 1.0, 0.85])  # lands on the target
    assert system.goal_margin(x0) == pytest.approx(-system.radius)
    box = np.array([x0 - 0.6, x0 + 0.6])
    dt = 0.02
    res = non_convex_most_robust(
        system, (x0, np.zeros((20, 1))), box, dt, ScpSettings(check_resolution=1e-3),
        max_steps=40,
    )
    assert 0 <= res.init_verified_steps < res.init_steps == 20
    assert res.verification["window_check"]["ok"]
    assert res.window_steps > res.init_steps
    assert any(e["accepted"] and e["lp_status"] != "none" for e in res.iterations)
    assert _inside_on_nonlinear_model(system, res.x0, res.u, dt, box)
    # the growth stopped at the first length SCP could not verify (or at the cap)
    assert res.window_steps == 40 or not res.lengths[-1]["success"]


# --------------------------------------------------------------------------- kernel start
@pytest.mark.parametrize("peg,end,theta0,hint", [((2.0, -2.0), 2, 1.3, -3.2),
                                                 ((-2.0, -2.0), 2, 1.3, -3.2)])
def test_the_scp_starts_from_the_box_kernel_when_that_is_longer(peg, end, theta0, hint):
    """From a one-step plan the SCP has to grow the whole window; given the box's grid
    kernel it starts from the trajectory read off it instead, which is already verified
    longer, and never ends shorter than it."""
    sc = Scenario.paper().replace(jump={"peg_offset": list(peg), "catch_end": end},
                                  nominal={"theta0": theta0, "thetadot0_hint": hint})
    robot = ClimbingRobot.from_scenario(sc)
    box = neighbourhood_box(sc)
    kernel = grid_bound(sc)
    short = (nominal_state(sc), np.zeros(1))
    res = non_convex_window(sc, short, kernel=kernel)
    assert res.settings["init"] == "kernel"
    assert res.init_verified_steps >= 0.8 * kernel.bound_steps
    assert res.window_steps >= res.init_verified_steps
    assert res.window_steps >= 0.9 * kernel.bound_steps
    assert res.window_steps <= kernel.bound_steps
    d, in_box, _ = _independent_check(robot, res.x0, res.u, DT, box)
    assert d <= robot.catch_radius and in_box


def test_a_longer_given_plan_is_kept_over_a_coarse_kernel(paper, box, result):
    coarse = grid_bound(paper, resolution=(60, 75))
    res = non_convex_window(paper, (result.x0, result.u), kernel=coarse)
    assert res.settings["init"] == "given"
    assert res.init_verified_steps == result.window_steps
    assert res.window_steps >= result.window_steps
    plain = non_convex_window(paper, (result.x0, result.u))
    assert "init" not in plain.settings
