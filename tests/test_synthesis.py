"""Problems 2-5 against closed forms and an independent oracle (cvxpy + Clarabel)."""

import json

import cvxpy as cp
import numpy as np
import pytest

from robustjump import (
    AffineSystem,
    ConfigError,
    DimensionError,
    EmptyRegionError,
    InfeasibleError,
    Polytope,
    RegionError,
    Scenario,
    SynthesisResult,
    feasible_trajectory,
    min_norm_trajectory,
    most_precise,
    most_robust,
)
from robustjump.climbing.robot import ClimbingRobot

RESIDUAL_TOL = 1e-9


# --------------------------------------------------------------------------- helpers
def random_instance(seed):
    """Seeded affine system (2-6 states, 1-3 inputs) and a random bounded polytope.

    The polytope is placed at a random offset from the uncontrolled fixed point, so that
    windows range from none to longer than the search limit.
    """
    rng = np.random.default_rng(seed)
    nx = int(rng.integers(2, 7))
    nu = int(rng.integers(1, 4))
    M = rng.normal(size=(nx, nx))
    A = M / np.max(np.abs(np.linalg.eigvals(M))) * rng.uniform(1.0, 1.3)
    B = rng.normal(size=(nx, nu)) * 0.15
    c = rng.normal(size=nx) * 0.2
    m = 2 * nx + int(rng.integers(0, 4))
    N = rng.normal(size=(m, nx))
    N /= np.linalg.norm(N, axis=1, keepdims=True)
    g = rng.uniform(0.5, 1.5, m)
    if not Polytope(N, g).is_bounded():
        N = np.vstack([N, np.eye(nx), -np.eye(nx)])
        g = np.r_[g, np.full(2 * nx, 2.0)]
    d = rng.normal(size=nx)
    d *= rng.uniform(0.5, 3.0) / np.linalg.norm(d)
    xf = np.linalg.solve(np.eye(nx) - A, c)
    region = Polytope(N, g + N @ (xf + d))
    lo = -rng.uniform(0.1, 1.0, nu)
    hi = rng.uniform(0.1, 1.0, nu)
    return AffineSystem(A, B, c), region, lo, hi


def cvx_window(system, region, lo, hi, steps, objective="feasible", center=None):
    """The window problems written directly in cvxpy, solved by Clarabel.

    Returns (status, value); value is |u|_2 for "min_norm" and gamma for "precise".
    """
    nx, nu = system.nx, system.nu
    x = cp.Variable((steps + 1, nx))
    cons = []
    if steps:
        u = cp.Variable((steps, nu))
        cons += [x[1:] == x[:-1] @ system.A.T + u @ system.B.T + system.c[None, :]]
        cons += [u <= hi[None, :], u >= lo[None, :]]
    if objective == "precise":
        gam = cp.Variable()
        h = region.g - region.F @ center
        cons += [(x - center[None, :]) @ region.F.T <= gam * h[None, :]]
        prob = cp.Problem(cp.Minimize(gam), cons)
    else:
        cons += [x @ region.F.T <= region.g[None, :]]
        obj = cp.Minimize(cp.sum_squares(u)) if objective == "min_norm" and steps else None
        prob = cp.Problem(obj if obj is not None else cp.Minimize(0), cons)
    prob.solve(solver=cp.CLARABEL)
    if prob.status not in ("optimal", "optimal_inaccurate"):
        return prob.status, None
    if objective == "min_norm":
        return prob.status, float(np.sqrt(max(prob.value, 0.0))) if steps else 0.0
    if objective == "precise":
        return prob.status, float(gam.value)
    return prob.status, None


def assert_trajectory_valid(res, system, region, lo, hi):
    """Re-simulate independently and check every constraint to 1e-9."""
    assert res.u.shape == (res.steps, system.nu)
    assert res.states.shape == (res.steps + 1, system.nx)
    x = res.x0.copy()
    states = [x]
    for t in range(res.steps):
        x = system.A @ x + system.B @ res.u[t] + system.c
        states.append(x)
    states = np.array(states)
    np.testing.assert_allclose(states, res.states, rtol=1e-12, atol=1e-12)
    assert np.max(states @ region.F.T - region.g) <= RESIDUAL_TOL
    if res.steps:
        assert np.all(res.u <= hi + RESIDUAL_TOL) and np.all(res.u >= lo - RESIDUAL_TOL)
    assert res.max_residual <= RESIDUAL_TOL


# --------------------------------------------------------------------------- oracle
SEEDS = range(40)
MAX_STEPS = 25


@pytest.mark.parametrize("seed", SEEDS)
def test_most_robust_matches_cvxpy(seed):
    system, region, lo, hi = random_instance(seed)
    try:
        res = most_robust(system, region, lo, hi, MAX_STEPS)
    except InfeasibleError as err:
        assert err.longest_feasible == 0
        assert cvx_window(system, region, lo, hi, 1)[0] == "infeasible"
        free = cvx_window(system, region, np.full(system.nu, -1e6), np.full(system.nu, 1e6), 1)
        assert err.reason == ("input_bounds" if free[0] == "optimal" else "no_one_step")
        return
    n = res.steps
    assert res.problem == "most_robust"
    assert_trajectory_valid(res, system, region, lo, hi)
    status, ref = cvx_window(system, region, lo, hi, n, "min_norm")
    assert status == "optimal"
    assert res.objective == pytest.approx(ref, rel=1e-6, abs=1e-7)
    if n < MAX_STEPS:
        assert not res.reached_max_steps and res.status == "optimal"
        assert cvx_window(system, region, lo, hi, n + 1)[0] == "infeasible"
    else:
        assert res.reached_max_steps and res.status == "max_steps_reached"


@pytest.mark.parametrize("seed", [s for s in SEEDS if s % 3 == 0])
def test_min_norm_and_most_precise_match_cvxpy(seed):
    system, region, lo, hi = random_instance(seed)
    center, _ = region.chebyshev_center()
    for steps in (0, 1, 3):
        try:
            mn = min_norm_trajectory(system, region, lo, hi, steps)
        except InfeasibleError:
            assert cvx_window(system, region, lo, hi, steps)[0] == "infeasible"
        else:
            assert_trajectory_valid(mn, system, region, lo, hi)
            ref = cvx_window(system, region, lo, hi, steps, "min_norm")[1]
            assert mn.objective == pytest.approx(ref, rel=1e-6, abs=1e-7)
            fe = feasible_trajectory(system, region, lo, hi, steps)
            assert_trajectory_valid(fe, system, region, lo, hi)
        mp = most_precise(system, region, lo, hi, steps, center)
        ref = cvx_window(system, region, lo, hi, steps, "precise", center)[1]
        assert mp.gamma == pytest.approx(ref, rel=1e-6, abs=1e-8)
        scaled = region.scale(mp.gamma, center)
        assert np.max(mp.states @ scaled.F.T - scaled.g) <= RESIDUAL_TOL
        assert mp.max_residual <= RESIDUAL_TOL


# --------------------------------------------------------------------------- closed forms
def drift_line(drift=0.3, u_bound=0.1, width=1.1):
    """x+ = x + drift + u on [0, width]: each step moves at least drift - u_bound."""
    system = AffineSystem([[1.0]], [[1.0]], [drift])
    return system, Polytope.from_box([0.0], [width]), -u_bound, u_bound


def test_most_robust_closed_form():
    system, region, lo, hi = drift_line()
    # x0 = 0 and u = -0.1 move 0.2 per step: x5 = 1.0 <= 1.1 < x6 = 1.2.
    res = most_robust(system, region, lo, hi, 50)
    assert res.steps == 5 and not res.reached_max_steps
    # least |u| with x0 + 5 * 0.3 + sum(u) <= 1.1: four tenths spread over five inputs
    assert res.objective == pytest.approx(0.4 / np.sqrt(5), rel=1e-9)
    np.testing.assert_allclose(res.u, -0.08, atol=1e-9)
    assert res.x0[0] == pytest.approx(0.0, abs=1e-9)
    feasible = [n for n, ok in res.probes if ok]
    infeasible = [n for n, ok in res.probes if not ok]
    assert max(feasible) == 5 and min(infeasible) == 6


def test_most_precise_closed_form():
    system = AffineSystem([[1.0]], [[0.0]], [0.2])
    region = Polytope.from_box([-1.0], [1.0])
    res = most_precise(system, region, 0.0, 0.0, 4, [0.0])
    # the four-step window spans 0.8 and is best centred: [-0.4, 0.4]
    assert res.gamma == pytest.approx(0.4, rel=1e-9)
    assert res.x0[0] == pytest.approx(-0.4, abs=1e-9)
    assert res.objective == res.gamma


def test_region_with_a_fixed_point_reaches_max_steps():
    system = AffineSystem([[1.0, 0.1], [0.0, 1.0]], [[0.0], [0.1]])
    region = Polytope.from_box([-1.0, -1.0], [1.0, 1.0])
    res = most_robust(system, region, -1.0, 1.0, 40)
    assert res.steps == 40
    assert res.reached_max_steps
    assert res.status == "max_steps_reached"
    assert res.objective == pytest.approx(0.0, abs=1e-9)
    assert_trajectory_valid(res, system, region, np.array([-1.0]), np.array([1.0]))


def test_steps_zero_everywhere():
    system, region, lo, hi = drift_line()
    for fn in (feasible_trajectory, min_norm_trajectory):
        res = fn(system, region, lo, hi, 0)
        assert res.steps == 0 and res.u.shape == (0, 1) and res.states.shape == (1, 1)
        assert region.contains(res.x0)
        assert res.objective == 0.0
    res = most_precise(system, region, lo, hi, 0, [0.55])
    assert res.gamma == pytest.approx(0.0, abs=1e-9)
    res = most_robust(system, region, lo, hi, 0)
    assert res.steps == 0 and res.reached_max_steps


# --------------------------------------------------------------------------- errors
def test_infeasible_reasons():
    region = Polytope.from_box([0.0], [1.0])
    jump = AffineSystem([[1.0]], [[1.0]], [5.0])
    with pytest.raises(InfeasibleError, match="survives one step") as err:
        most_robust(AffineSystem([[1.0]], [[0.0]], [5.0]), region, -1.0, 1.0, 10)
    assert err.value.reason == "no_one_step" and err.value.longest_feasible == 0
    with pytest.raises(InfeasibleError, match="input bounds are too tight") as err:
        most_robust(jump, region, -1.0, 1.0, 10)
    assert err.value.reason == "input_bounds" and err.value.longest_feasible == 0
    system, region, lo, hi = drift_line()
    with pytest.raises(InfeasibleError, match=r"within \[u_min, u_max\] is 5 steps") as err:
        min_norm_trajectory(system, region, lo, hi, 8)
    assert err.value.reason == "input_bounds"  # with free inputs x could stand still
    no_input = AffineSystem([[1.0]], [[0.0]], [0.3])
    with pytest.raises(InfeasibleError, match="for 5 steps") as err:
        feasible_trajectory(no_input, region, 0.0, 0.0, 5)
    assert err.value.reason == "too_many_steps" and err.value.longest_feasible == 3


def test_empty_and_unbounded_regions():
    system = AffineSystem(np.eye(2), np.eye(2))
    empty = Polytope([[1.0, 0.0], [-1.0, 0.0]], [0.0, -1.0])
    with pytest.raises(EmptyRegionError, match="empty") as err:
        most_robust(system, empty, -1, 1, 5)
    assert isinstance(err.value, RegionError) and isinstance(err.value, InfeasibleError)
    assert err.value.reason == "empty_region"
    half = Polytope([[1.0, 0.0]], [1.0])
    for fn in (feasible_trajectory, min_norm_trajectory):
        with pytest.raises(RegionError, match="unbounded"):
            fn(system, half, -1, 1, 3)


def test_argument_errors_name_the_argument():
    system = AffineSystem(np.eye(2), np.ones((2, 1)))
    box = Polytope.from_box([0, 0], [1, 1])
    with pytest.raises(DimensionError, match="region has dimension 3"):
        most_robust(system, Polytope.from_box([0, 0, 0], [1, 1, 1]), -1, 1, 5)
    with pytest.raises(DimensionError, match="u_max must be a scalar or have shape"):
        most_robust(system, box, -1, [1, 2], 5)
    with pytest.raises(ConfigError, match=r"u_min\[0\] = 2.0 exceeds u_max\[0\] = 1.0"):
        min_norm_trajectory(system, box, 2.0, 1.0, 5)
    with pytest.raises(ConfigError, match=r"u_min\[1\]"):
        most_robust(AffineSystem(np.eye(2), np.eye(2)), box, [0, 3], [1, 2], 5)
    with pytest.raises(ConfigError, match="steps must be a non-negative integer"):
        feasible_trajectory(system, box, -1, 1, -2)
    with pytest.raises(ConfigError, match="max_steps"):
        most_robust(system, box, -1, 1, 2.5)
    with pytest.raises(DimensionError, match="center must have shape"):
        most_precise(system, box, -1, 1, 3, [0.5])
    with pytest.raises(RegionError, match="interior"):
        most_precise(system, box, -1, 1, 3, [1.0, 0.5])


# --------------------------------------------------------------------------- results
def test_result_json_round_trip():
    system, region, lo, hi = drift_line()
    res = most_robust(system, region, lo, hi, 20)
    back = SynthesisResult.from_json(res.to_json())
    assert back.to_dict() == res.to_dict()
    assert json.loads(res.to_json())["reached_max_steps"] is False
    assert not res.u.flags.writeable
    mp = most_precise(system, region, lo, hi, 3, [0.5])
    assert SynthesisResult.from_dict(json.loads(mp.to_json())).gamma == mp.gamma
    zero = feasible_trajectory(system, region, lo, hi, 0)
    assert SynthesisResult.from_json(zero.to_json()).u.shape[0] == 0


def test_duck_typed_state_space_and_duration():
    class StateSpaceLike:  # what a python-control StateSpace with dt offers
        A = np.array([[1.0]])
        B = np.array([[1.0]])
        C = np.array([[1.0]])
        D = np.array([[0.0]])
        dt = 0.05

    res = most_robust(StateSpaceLike(), Polytope.from_box([0.0], [1.0]), -1, 1, 7)
    assert res.steps == 7 and res.dt == 0.05
    assert res.duration == pytest.approx(0.35)


def test_paper_scenario_linearised_window():
    """The climbing robot linearised at a detach state: both lengths agree."""
    robot = ClimbingRobot.from_scenario(Scenario.paper())
    x_op = np.array([1.3, -3.056])
    system = robot.discrete_linearization(x_op, 0.01)
    region = Polytope.from_vertices(
        x_op + np.array([[-0.2, -0.3], [0.2, 0.28], [0.2, 0.36], [-0.2, -0.22]])
    )
    res = most_robust(system, region, -5.0, 5.0, 200)
    assert 5 <= res.steps < 200
    assert_trajectory_valid(res, system, region, np.array([-5.0]), np.array([5.0]))
    assert cvx_window(system, region, np.array([-5.0]), np.array([5.0]), res.steps + 1)[0] \
        == "infeasible"


@pytest.mark.parametrize("call", ["feasible", "robust", "precise"])
def test_an_undecided_solver_is_a_solver_error_with_exit_3(monkeypatch, call):
    """HiGHS stopping without an answer is neither a proof of infeasibility nor a bug."""
    from robustjump.core import synthesis
    from robustjump.core.solvers import LPResult
    from robustjump.errors import EXIT_NO_ANSWER, RobustJumpError, SolverError, exit_status

    system, region, lo, hi = drift_line()
    monkeypatch.setattr(synthesis, "_qp_daqp", lambda *a, **k: ("failed", None, None))
    monkeypatch.setattr(synthesis, "_qp_highs", lambda *a, **k: ("Time limit reached", None))
    monkeypatch.setattr(synthesis, "solve_lp",
                        lambda *a, **k: LPResult("Time limit reached", None, np.nan))
    with pytest.raises(SolverError, match="HiGHS") as err:
        if call == "feasible":
            feasible_trajectory(system, region, lo, hi, 3)
        elif call == "robust":
            most_robust(system, region, lo, hi, 20)
        else:
            most_precise(system, region, lo, hi, 3, [0.5])
    assert err.value.solver == "highs" and err.value.status == "Time limit reached"
    assert not isinstance(err.value, InfeasibleError)
    assert isinstance(err.value, RobustJumpError) and isinstance(err.value, RuntimeError)
    assert exit_status(err.value) == EXIT_NO_ANSWER
