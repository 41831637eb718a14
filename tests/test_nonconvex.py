"""Non-convex most-robust synthesis: verified on the nonlinear model, beats the convex plan,
close to the grid bound; the Figure 11 drawing."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import minimize_scalar

from robustjump.climbing.preimage import catch_distance, nominal_state
from robustjump.climbing.robot import ClimbingRobot
from robustjump.climbing.scenario import Scenario
from robustjump.core.polytope import Polytope
from robustjump.core.scp import (
    NonConvexResult,
    WindowCheck,
    check_window,
    non_convex_most_robust,
    signed_offset,
)
from robustjump.core.synthesis import most_robust
from robustjump.core.viability import neighbourhood_box, viability_bound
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
    return non_convex_most_robust(paper, convex_init)


@pytest.fixture(scope="module")
def bound(paper: Scenario):
    return viability_bound(paper)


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
    res = non_convex_most_robust(paper, (x0, np.zeros(3)), box=tight, margin=0.0)
    dmax, in_box, _ = _independent_check(robot, res.x0, res.u, DT, tight)
    assert dmax <= robot.catch_radius and in_box
    grid = viability_bound(paper, box=tight, resolution=(400, 600))
    assert 1 <= res.window_steps <= grid.bound_steps
    assert np.all((res.states >= tight[0]) & (res.states <= tight[1]))


def test_an_unverifiable_initial_plan_is_an_error(paper, box):
    far = np.array([1.3, -2.0])  # inside the box, far outside the band
    with pytest.raises(InfeasibleError, match="first state") as info:
        non_convex_most_robust(paper, (far, np.zeros(5)), box=box, max_iter=3)
    assert info.value.reason == "init_outside"


def test_bad_arguments_are_rejected(paper, box):
    x0 = nominal_state(paper)
    with pytest.raises(ConfigError, match="torque_limit"):
        non_convex_most_robust(paper, (x0, np.full(3, 9.0)), box=box)
    with pytest.raises(ConfigError, match="init must be"):
        non_convex_most_robust(paper, "plan", box=box)
    with pytest.raises(DimensionError, match="init x0"):
        non_convex_most_robust(paper, (np.zeros(3), np.zeros(3)), box=box)
    with pytest.raises(ConfigError, match="max_iter"):
        non_convex_most_robust(paper, (x0, np.zeros(3)), box=box, max_iter=0)
    with pytest.raises(ConfigError, match="margin"):
        non_convex_most_robust(paper, (x0, np.zeros(3)), box=box, margin=-1.0)
    with pytest.raises(DimensionError, match="box must have shape"):
        non_convex_most_robust(paper, (x0, np.zeros(3)), box=np.zeros(3))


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
    import robustjump.core.scp as nc

    real = nc._time_in

    def strict(robot, x0, u, dt, max_window, box_, resolution):
        out = real(robot, x0, u, dt, max_window, box_, resolution)
        if box_ is not None and u.size > 12:
            out = dict(out, t_exit=0.5 * u.size * dt)
        return out

    monkeypatch.setattr(nc, "_time_in", strict)
    x0 = nominal_state(paper)
    res = nc.non_convex_most_robust(paper, (x0, np.zeros(3)), box=box, max_steps=16)
    assert res.window_steps <= 12
    assert res.verification["rejected_by_final_check"] >= 1
    dmax, in_box, _ = _independent_check(ClimbingRobot.from_scenario(paper), res.x0, res.u, DT, box)
    assert dmax <= ClimbingRobot.from_scenario(paper).catch_radius and in_box
