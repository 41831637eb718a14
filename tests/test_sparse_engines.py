"""The compiled and the numpy engine of the banded interior-point method agree.

Both implement the same iterations (:mod:`robustjump.core.sparse`); the compiled one
(:mod:`robustjump.core.sparse_kernel`) factorises the Schur complement block by block where
the numpy one calls LAPACK's banded Cholesky, so they agree up to rounding.  Each case is
checked against its own optimality conditions too, and against an independent solver
(cvxpy) in tests/test_sparse.py through the default engine.
"""

from __future__ import annotations

import dataclasses

import cvxpy as cp
import numpy as np
import pytest
from test_sparse import box_system, random_instance

from robustjump import ConfigError, RobustJumpError
from robustjump.core import sparse
from robustjump.core import synthesis as synthesis_mod

pytestmark = pytest.mark.skipif("numba" not in sparse.available_engines(),
                                reason="numba is not installed")


def stage_problem(kind, system, region, lo, hi, N):
    prob = synthesis_mod.problem(system, region, lo, hi)
    A, B, c = system.A, system.B, system.c
    if kind == "min_norm":
        P = sparse.min_norm_stages(A, B, c, prob.Fn, prob.gn, prob.u_lo, prob.u_hi, N)
        y0 = np.tile(prob.x_ref, (N + 1, 1))
    elif kind == "elastic":
        P = sparse.elastic_stages(A, B, c, prob.Fn, prob.gn, prob.u_lo, prob.u_hi, N,
                                  prob.x_ref, 1e-6)
        y0 = np.zeros((N + 1, system.nx + 1))
        y0[:, : system.nx] = prob.x_ref
    else:
        P = sparse.precise_stages(A, B, c, prob.Fn, prob.gn, prob.u_lo, prob.u_hi, N,
                                  prob.x_ref)
        y0 = np.zeros((N + 1, system.nx + 1))
        y0[:, : system.nx] = prob.x_ref
    return P, y0


def objective(P, sol):
    y, u = sol.y, sol.u
    return float(np.einsum("ti,tij,tj->", y, P.Q, y) / 2 + np.sum(P.q * y)
                 + P.rho * np.sum(u * u) / 2)


def primal_violation(P, sol):
    y, u = sol.y, sol.u
    dyn = y[1:] @ P.Y1.T + y[:-1] @ P.Y0.T + u @ P.U.T - P.e
    ineq = y @ P.G.T - P.h
    return max(np.max(np.abs(dyn), initial=0.0), np.max(ineq, initial=0.0),
               np.max(P.u_lo - u, initial=0.0), np.max(u - P.u_hi, initial=0.0))


def cvx_stage(P):
    """The stage QP in cvxpy (Clarabel): an independent optimum."""
    N = P.steps
    y = cp.Variable((N + 1, P.Y0.shape[1]))
    u = cp.Variable((N, P.U.shape[1]))
    cost = cp.sum(cp.multiply(P.q, y)) + P.rho / 2 * cp.sum_squares(u)
    for t in range(N + 1):
        if np.any(P.Q[t]):
            cost += cp.quad_form(y[t], cp.psd_wrap(P.Q[t])) / 2
    cons = [y @ P.G.T <= P.h[None, :]]
    if N:
        cons.append(y[1:] @ P.Y1.T + y[:-1] @ P.Y0.T + u @ P.U.T == P.e[None, :])
        for j in range(P.U.shape[1]):
            if np.isfinite(P.u_lo[j]):
                cons.append(u[:, j] >= P.u_lo[j])
            if np.isfinite(P.u_hi[j]):
                cons.append(u[:, j] <= P.u_hi[j])
    prob = cp.Problem(cp.Minimize(cost), cons)
    prob.solve(solver=cp.CLARABEL)
    assert prob.status == "optimal"
    return float(prob.value)


CASES = [(kind, seed) for kind in ("min_norm", "elastic", "precise") for seed in range(8)]


@pytest.mark.parametrize(("kind", "seed"), CASES)
def test_engines_agree_on_random_problems(kind, seed):
    rng = np.random.default_rng(100 + seed)
    if seed % 2:
        system, region, lo, hi = random_instance(seed)
        N = int(rng.integers(3, 12))
    else:
        system, region, lo, hi = box_system(int(rng.integers(2, 6)), int(rng.integers(1, 3)),
                                            seed)
        N = int(rng.integers(20, 120))
    if kind == "min_norm" and seed % 2:
        # random_instance regions are not always feasible for N steps: use the elastic form
        kind = "elastic"
    P, y0 = stage_problem(kind, system, region, lo, hi, N)
    a = sparse.solve_stages(P, y_start=y0, engine="numpy")
    b = sparse.solve_stages(P, y_start=y0, engine="numba")
    assert b.converged
    assert primal_violation(P, b) <= 1e-8
    fb = objective(P, b)
    assert fb == pytest.approx(cvx_stage(P), rel=1e-6, abs=1e-7)
    if not a.converged:
        # the numpy engine stops where LAPACK's banded factorisation fails; the compiled
        # one factorises each stage by Cholesky and goes on (checked above against cvxpy)
        return
    assert fb == pytest.approx(objective(P, a), rel=1e-7, abs=1e-9)
    assert abs(b.iterations - a.iterations) <= 3
    # Problem 3's optimum is unique and well conditioned (|u|^2 / 2 with weight 1); the
    # probe's u is weighted by 1e-6 only, and the precise LP may have many optima
    if kind == "min_norm":
        np.testing.assert_allclose(b.u, a.u, atol=1e-5 * (1 + np.max(np.abs(a.u))))


def test_engines_agree_on_a_long_horizon_and_one_sided_bounds():
    system, region, lo, hi = box_system(6, 2, seed=3)
    hi = np.array([np.inf, hi[1]])
    P, y0 = stage_problem("min_norm", system, region, lo, hi, 300)
    a = sparse.solve_stages(P, y_start=y0, engine="numpy")
    b = sparse.solve_stages(P, y_start=y0, engine="numba")
    assert a.converged and b.converged
    assert objective(P, b) == pytest.approx(objective(P, a), rel=1e-7)
    assert primal_violation(P, b) <= 1e-8


def test_zero_steps_and_free_inputs():
    system, region, _, _ = box_system(3, 1, seed=5)
    for N in (0, 1):
        P, y0 = stage_problem("min_norm", system, region, -np.inf, np.inf, N)
        a = sparse.solve_stages(P, y_start=y0, engine="numpy")
        b = sparse.solve_stages(P, y_start=y0, engine="numba")
        assert a.converged and b.converged and b.u.shape == (N, 1)
        np.testing.assert_allclose(b.y, a.y, atol=1e-9)


def test_the_engine_name_is_checked():
    system, region, lo, hi = box_system(2, 1, seed=1)
    P, _ = stage_problem("min_norm", system, region, lo, hi, 5)
    with pytest.raises(ConfigError, match="engine"):
        sparse.solve_stages(P, engine="fortran")


BAD = [None, "x", np.nan, np.array([1 + 1j]), np.zeros((0,)), np.full((3, 3, 3), np.nan), {},
       [[1, 2], [3]]]


@pytest.mark.parametrize("field", [f.name for f in dataclasses.fields(sparse.StageProblem)])
def test_a_bad_stage_problem_is_refused_by_name(field):
    system, region, lo, hi = box_system(2, 1, seed=0)
    good, _ = stage_problem("min_norm", system, region, lo, hi, 5)
    for bad in BAD:
        with pytest.raises(RobustJumpError, match=field if field != "Q" else "Q|stage"):
            sparse.solve_stages(dataclasses.replace(good, **{field: bad}))


@pytest.mark.parametrize("kwargs", [dict(tol=-1.0), dict(tol="x"), dict(max_iter=0),
                                    dict(y_start=np.zeros(3)), dict(u_start="a"),
                                    dict(engine=3)])
def test_bad_solver_arguments_are_refused(kwargs):
    system, region, lo, hi = box_system(2, 1, seed=0)
    good, _ = stage_problem("min_norm", system, region, lo, hi, 5)
    with pytest.raises(RobustJumpError):
        sparse.solve_stages(good, **kwargs)
    with pytest.raises(ConfigError, match="StageProblem"):
        sparse.solve_stages("not a problem")


@pytest.mark.parametrize(("kind", "seed"), [("min_norm", 0), ("min_norm", 1), ("elastic", 2),
                                            ("precise", 3)])
def test_dynamics_rows_premultiplied_give_the_same_solution(kind, seed):
    """``T Y1 y_{t+1} + T Y0 y_t + T U u_t = T e`` is the same QP for an invertible ``T``.

    ``Y1 = T [I 0]`` no longer selects, so the compiled engine takes its general products
    (``Y1`` multiplied, not read off); it must give the answer of the selecting form, and
    so must the numpy engine.
    """
    rng = np.random.default_rng(seed)
    system, region, lo, hi = box_system(int(rng.integers(2, 6)), int(rng.integers(1, 3)), seed)
    P, y0 = stage_problem(kind, system, region, lo, hi, int(rng.integers(5, 60)))
    r = P.Y0.shape[0]
    T = np.eye(r) + 0.3 * rng.normal(size=(r, r))
    Pt = dataclasses.replace(P, Y0=T @ P.Y0, Y1=T @ P.Y1, U=T @ P.U, e=T @ P.e)
    ref = sparse.solve_stages(P, y_start=y0, engine="numba")
    general = sparse.solve_stages(Pt, y_start=y0, engine="numba")
    numpy = sparse.solve_stages(Pt, y_start=y0, engine="numpy")
    assert ref.converged and general.converged
    assert primal_violation(Pt, general) <= 1e-8
    assert objective(Pt, general) == pytest.approx(objective(P, ref), rel=1e-7, abs=1e-9)
    if numpy.converged:
        assert objective(Pt, general) == pytest.approx(objective(Pt, numpy), rel=1e-7,
                                                       abs=1e-9)
    if kind == "min_norm":
        np.testing.assert_allclose(general.u, ref.u, atol=1e-5 * (1 + np.max(np.abs(ref.u))))


@pytest.mark.parametrize("seed", range(4))
def test_long_horizons_agree_between_engines_and_with_cvxpy(seed):
    """Problem 3 over 150-250 stages (several blocks of stages), 2-8 states, 1-3 inputs."""
    rng = np.random.default_rng(50 + seed)
    n, m = int(rng.integers(2, 9)), int(rng.integers(1, 4))
    system, region, lo, hi = box_system(n, m, seed)
    P, y0 = stage_problem("min_norm", system, region, lo, hi, int(rng.integers(150, 251)))
    a = sparse.solve_stages(P, y_start=y0, engine="numpy")
    b = sparse.solve_stages(P, y_start=y0, engine="numba")
    assert b.converged and primal_violation(P, b) <= 1e-8
    assert objective(P, b) == pytest.approx(cvx_stage(P), rel=1e-6, abs=1e-7)
    if a.converged:
        assert objective(P, b) == pytest.approx(objective(P, a), rel=1e-7, abs=1e-9)
        assert abs(b.iterations - a.iterations) <= 3
