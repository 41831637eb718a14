"""Problem 4 with row generation, against independent solvers.

The dense probes of ``most_robust`` start on the rows active at the last feasible probe and
add the rows they violate (:func:`robustjump.core.lazyqp.solve_rows`).  The oracles here
are independent: cvxpy + Clarabel on the formulation with the states as variables decides
feasibility at the window found and one step beyond, and gives the least input norm; and
DAQP on all rows at once checks ``solve_rows`` on random QPs, from good, poor and empty
guesses of the active rows.
"""

import cvxpy as cp
import daqp
import numpy as np
import pytest
import scipy.linalg

from robustjump import AffineSystem, InfeasibleError, Polytope, most_robust
from robustjump.core.lazyqp import MIN_ROWS, solve_rows

TOL = 1e-9


def drifting_system(seed):
    """A random system that drifts through a random polytope: the window ends inside.

    A zero-order hold of ``xdot = Ac x + Bc u + cc`` (2-4 states, 1-2 inputs) whose drift
    ``cc`` carries the state across the region in tens of steps, while the inputs can slow
    it down; the region is a box about the origin cut by oblique rows.
    """
    rng = np.random.default_rng(seed)
    nx = int(rng.integers(2, 5))
    nu = int(rng.integers(1, 3))
    dt = 0.05
    Ac = rng.normal(size=(nx, nx)) * 0.5
    Bc = rng.normal(size=(nx, nu))
    cc = rng.normal(size=nx)
    cc *= rng.uniform(2.0, 4.0) / np.linalg.norm(cc)
    M = np.zeros((nx + nu + 1, nx + nu + 1))
    M[:nx, :nx], M[:nx, nx : nx + nu], M[:nx, -1] = Ac, Bc, cc
    E = scipy.linalg.expm(M * dt)
    system = AffineSystem(E[:nx, :nx], E[:nx, nx : nx + nu], E[:nx, -1], dt=dt)
    W = rng.normal(size=(nx + 2, nx))
    W /= np.linalg.norm(W, axis=1, keepdims=True)
    F = np.vstack([np.eye(nx), -np.eye(nx), W])
    g = np.r_[np.ones(2 * nx), rng.uniform(0.6, 1.2, nx + 2)]
    lim = rng.uniform(0.1, 0.8, nu)
    return system, Polytope(F, g), -lim, lim


def cvx_window(system, region, lo, hi, steps, objective=True):
    """cvxpy + Clarabel: (status, least input norm) of a window of ``steps`` steps."""
    nx, nu = system.nx, system.nu
    x = cp.Variable((steps + 1, nx))
    u = cp.Variable((steps, nu))
    cons = [x[1:] == x[:-1] @ system.A.T + u @ system.B.T + system.c[None, :],
            u <= hi[None, :], u >= lo[None, :], x @ region.F.T <= region.g[None, :]]
    prob = cp.Problem(cp.Minimize(cp.sum_squares(u) if objective else 0), cons)
    prob.solve(solver=cp.CLARABEL)
    if prob.status != "optimal":
        return prob.status, None
    return prob.status, float(np.sqrt(max(prob.value, 0.0))) if objective else 0.0


@pytest.mark.parametrize("seed", range(24))
def test_most_robust_window_and_norm_match_cvxpy(seed):
    system, region, lo, hi = drifting_system(seed)
    max_steps = 40
    try:
        res = most_robust(system, region, lo, hi, max_steps)
    except InfeasibleError as err:
        status, _ = cvx_window(system, region, lo, hi, 1, objective=False)
        assert status == "infeasible" and err.longest_feasible == 0
        return
    assert res.max_residual <= TOL and res.status in ("optimal", "max_steps_reached")
    status, norm = cvx_window(system, region, lo, hi, res.steps)
    assert status == "optimal"
    assert res.objective == pytest.approx(norm, rel=1e-6, abs=1e-7)
    if res.steps < max_steps:
        beyond, _ = cvx_window(system, region, lo, hi, res.steps + 1, objective=False)
        assert beyond == "infeasible"
    # the re-simulated trajectory stays in the region with admissible inputs
    assert np.max(res.states @ region.F.T - region.g) <= TOL
    assert np.all(res.u >= lo - TOL) and np.all(res.u <= hi + TOL)


def test_the_drifting_systems_end_their_windows_inside_the_search():
    """The cases above exercise the search: most windows end before the limit."""
    inside = 0
    for seed in range(24):
        try:
            res = most_robust(*drifting_system(seed), 40)
        except InfeasibleError:
            continue
        inside += 3 <= res.steps < 40
    assert inside >= 12


def random_qp(seed, feasible=True):
    """A strictly convex QP with many rows, few of them active (or an infeasible one)."""
    rng = np.random.default_rng(seed)
    nz = int(rng.integers(25, 45))
    k = int(rng.integers(9, 14)) * nz  # more than MIN_ROWS: rows are generated
    M = rng.normal(size=(k, nz))
    b = rng.uniform(0.1, 1.0, k)  # z = 0 is feasible
    f = rng.normal(size=nz) * 3.0
    if not feasible:  # two opposite rows that exclude each other
        M = np.vstack([M, M[:1], -M[:1]])
        b = np.r_[b, -1.0, -1.0]
    lo = np.full(nz, -np.inf)
    hi = np.full(nz, np.inf)
    lo[: nz // 3] = -rng.uniform(0.1, 1.0, nz // 3)
    hi[: nz // 3] = rng.uniform(0.1, 1.0, nz // 3)
    return np.eye(nz), f, M, b, lo, hi


def daqp_bounds(b, lo, hi):
    """Bounds in DAQP's layout: simple bounds first, then one per row."""
    return (np.r_[np.minimum(hi, 1e30), b],
            np.r_[np.maximum(lo, -1e30), np.full(b.size, -1e30)])


def full_daqp(H, f, M, b, lo, hi):
    upper, lower = daqp_bounds(b, lo, hi)
    z, _, flag, _ = daqp.solve(H, f, M, upper, lower, primal_tol=1e-11, eps_prox=0.0)
    return flag, (np.asarray(z) if flag in (1, 2) else None)


@pytest.mark.parametrize("seed", range(12))
def test_solve_rows_equals_daqp_on_all_rows(seed):
    H, f, M, b, lo, hi = random_qp(seed)
    assert b.size > MIN_ROWS
    flag, ref = full_daqp(H, f, M, b, lo, hi)
    assert flag in (1, 2)
    active_ref = np.flatnonzero(M @ ref - b > -1e-9)
    rng = np.random.default_rng(100 + seed)
    guesses = [None, np.zeros(0, dtype=np.intp), active_ref,
               rng.choice(b.size, size=max(1, b.size // 10), replace=False)]
    for rows in guesses:
        start = None if rows is None else np.zeros(f.size)
        got_flag, z, active = solve_rows(H, f, M, *daqp_bounds(b, lo, hi), 1e-11,
                                         {"eps_prox": 0.0}, rows, start)
        assert got_flag in (1, 2)
        np.testing.assert_allclose(z, ref, rtol=1e-8, atol=1e-8)
        assert np.max(M @ z - b) <= 1e-9
        assert set(active.tolist()) <= set(active_ref.tolist())


@pytest.mark.parametrize("seed", range(6))
def test_solve_rows_reports_infeasibility(seed):
    H, f, M, b, lo, hi = random_qp(seed, feasible=False)
    assert full_daqp(H, f, M, b, lo, hi)[0] == -1
    for rows in (np.zeros(0, dtype=np.intp), np.arange(b.size - 2, b.size)):
        flag, z, _ = solve_rows(H, f, M, *daqp_bounds(b, lo, hi), 1e-11, {"eps_prox": 0.0},
                                rows, np.zeros(f.size))
        assert flag == -1 and z is None
