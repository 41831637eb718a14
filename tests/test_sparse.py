"""The banded interior-point formulation against the dense one and against cvxpy + Clarabel.

``DENSE_MAX_VARIABLES`` picks the formulation per length; the tests force one or the other
on the same seeded random systems (2-6 states, one and two inputs, windows from none
to longer than the search limit) and require equal windows, equal infeasibility diagnoses,
objectives within 1e-6 and every trajectory re-simulated within the tolerance.
"""

import cvxpy as cp
import numpy as np
import pytest
import scipy.linalg

import robustjump.core.synthesis as synthesis
from robustjump import AffineSystem, InfeasibleError, Polytope
from robustjump.core import sparse

TOL = 1e-9


def random_instance(seed, nu=None):
    """Seeded affine system and bounded polytope (as in test_synthesis, inputs selectable)."""
    rng = np.random.default_rng(seed)
    nx = int(rng.integers(2, 7))
    nu = int(rng.integers(1, 3)) if nu is None else nu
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


def box_system(n, m, seed, dt=0.05):
    """Unstable system that can stay in the unit box forever, but only with effort."""
    rng = np.random.default_rng(seed)
    while True:
        S = rng.normal(size=(n, n))
        Mc = np.zeros((n + m, n + m))
        Mc[:n, :n] = S - S.T + 0.3 * np.eye(n)
        Mc[:n, n:] = rng.normal(size=(n, m))
        E = scipy.linalg.expm(Mc * dt)
        A, B = E[:n, :n], E[:n, n:]
        u_eq = rng.uniform(0.3, 0.6, m) * rng.choice([-1, 1], m)
        x_eq = rng.uniform(-0.3, 0.3, n)
        c = x_eq - A @ x_eq - B @ u_eq
        if np.max(np.abs(np.linalg.solve(np.eye(n) - A, c))) > 1.5:
            return (AffineSystem(A, B, c, dt=dt), Polytope.from_box(-np.ones(n), np.ones(n)),
                    -np.ones(m), np.ones(m))


def solve(kind, fn, *args):
    """``fn(*args)`` with one formulation forced at every length; result or the error."""
    old = synthesis.DENSE_MAX_VARIABLES
    synthesis.DENSE_MAX_VARIABLES = 10**9 if kind == "dense" else -1
    try:
        return fn(*args)
    except InfeasibleError as err:
        return err
    finally:
        synthesis.DENSE_MAX_VARIABLES = old


def check(res, system, region, lo, hi):
    """Independent re-simulation: every constraint within TOL."""
    x = res.x0.copy()
    states = [x]
    for t in range(res.steps):
        x = system.A @ x + system.B @ res.u[t] + system.c
        states.append(x)
    states = np.array(states)
    assert np.max(states @ region.F.T - region.g) <= TOL
    assert np.all(res.u <= hi + TOL) and np.all(res.u >= lo - TOL)
    assert res.max_residual <= TOL


def cvx_min_norm(system, region, lo, hi, steps):
    nx, nu = system.nx, system.nu
    x = cp.Variable((steps + 1, nx))
    u = cp.Variable((steps, nu))
    cons = [x[1:] == x[:-1] @ system.A.T + u @ system.B.T + system.c[None, :],
            u <= hi[None, :], u >= lo[None, :], x @ region.F.T <= region.g[None, :]]
    prob = cp.Problem(cp.Minimize(cp.sum_squares(u)), cons)
    prob.solve(solver=cp.CLARABEL)
    if prob.status != "optimal":
        return prob.status, None
    return prob.status, float(np.sqrt(max(prob.value, 0.0)))


# --------------------------------------------------------------------------- agreement
@pytest.mark.parametrize("seed", range(16))
def test_most_robust_banded_equals_dense(seed):
    system, region, lo, hi = random_instance(seed, nu=1 + seed % 2)
    dense = solve("dense", synthesis.most_robust, system, region, lo, hi, 25)
    banded = solve("banded", synthesis.most_robust, system, region, lo, hi, 25)
    if isinstance(dense, InfeasibleError):
        assert isinstance(banded, InfeasibleError)
        assert (banded.reason, banded.longest_feasible) == (dense.reason, dense.longest_feasible)
        return
    assert not isinstance(banded, InfeasibleError)
    assert banded.steps == dense.steps and banded.status == dense.status
    assert banded.objective == pytest.approx(dense.objective, rel=1e-6, abs=1e-7)
    check(banded, system, region, lo, hi)
    if banded.steps:
        assert banded.solver in ("ipm", "daqp", "highs")


@pytest.mark.parametrize("seed", range(0, 16, 3))
def test_min_norm_feasible_precise_banded_equal_dense_and_cvxpy(seed):
    system, region, lo, hi = random_instance(seed, nu=1 + seed % 2)
    center, _ = region.chebyshev_center()
    for steps in (1, 4, 12):
        dense = solve("dense", synthesis.min_norm_trajectory, system, region, lo, hi, steps)
        banded = solve("banded", synthesis.min_norm_trajectory, system, region, lo, hi, steps)
        status, ref = cvx_min_norm(system, region, lo, hi, steps)
        if isinstance(dense, InfeasibleError):
            assert status == "infeasible"
            assert isinstance(banded, InfeasibleError)
            assert banded.reason == dense.reason
            assert banded.longest_feasible == dense.longest_feasible
            feas = solve("banded", synthesis.feasible_trajectory, system, region, lo, hi, steps)
            assert isinstance(feas, InfeasibleError) and feas.reason == dense.reason
        else:
            assert not isinstance(banded, InfeasibleError)
            assert banded.objective == pytest.approx(dense.objective, rel=1e-6, abs=1e-7)
            assert banded.objective == pytest.approx(ref, rel=1e-6, abs=1e-7)
            check(banded, system, region, lo, hi)
            feas = solve("banded", synthesis.feasible_trajectory, system, region, lo, hi, steps)
            check(feas, system, region, lo, hi)
        mp_dense = solve("dense", synthesis.most_precise, system, region, lo, hi, steps, center)
        mp = solve("banded", synthesis.most_precise, system, region, lo, hi, steps, center)
        assert mp.gamma == pytest.approx(mp_dense.gamma, rel=1e-6, abs=1e-8)
        assert mp.max_residual <= TOL


@pytest.mark.parametrize(("n", "m"), [(2, 1), (4, 2), (3, 2)])
def test_long_horizon_banded_equals_dense_and_cvxpy(n, m):
    """Box-staying systems over 120 steps, both formulations and cvxpy."""
    system, region, lo, hi = box_system(n, m, seed=7 * n + m)
    N = 120
    banded = solve("banded", synthesis.min_norm_trajectory, system, region, lo, hi, N)
    assert banded.solver == "ipm"
    dense = solve("dense", synthesis.min_norm_trajectory, system, region, lo, hi, N)
    _, ref = cvx_min_norm(system, region, lo, hi, N)
    assert banded.objective == pytest.approx(dense.objective, rel=1e-6)
    assert banded.objective == pytest.approx(ref, rel=1e-6)
    check(banded, system, region, lo, hi)
    robust = solve("banded", synthesis.most_robust, system, region, lo, hi, N)
    assert robust.steps == N and robust.reached_max_steps and robust.solver == "ipm"
    assert robust.objective == pytest.approx(dense.objective, rel=1e-6)


def test_the_default_picks_the_banded_method_beyond_the_threshold():
    system, region, lo, hi = box_system(2, 2, seed=1)
    short = (synthesis.DENSE_MAX_VARIABLES - 2) // 2
    assert synthesis.min_norm_trajectory(system, region, lo, hi, short).solver == "daqp"
    assert synthesis.min_norm_trajectory(system, region, lo, hi, short + 1).solver == "ipm"


def test_long_horizon_window_and_infeasible_diagnosis_match_dense():
    """A window shorter than the search limit, found with banded probes, and the diagnosis."""
    system, region, lo, hi = box_system(2, 2, seed=3)
    tight = 0.2 * lo, 0.2 * hi  # too little authority to stay forever: 87 steps
    dense = solve("dense", synthesis.most_robust, system, region, *tight, 160)
    banded = solve("banded", synthesis.most_robust, system, region, *tight, 160)
    assert 0 < dense.steps < 160
    assert banded.steps == dense.steps
    assert banded.objective == pytest.approx(dense.objective, rel=1e-6)
    assert (dense.steps + 1, False) in banded.probes or any(
        n > dense.steps and not ok for n, ok in banded.probes)
    err = solve("banded", synthesis.min_norm_trajectory, system, region, *tight,
                dense.steps + 1)
    ref = solve("dense", synthesis.min_norm_trajectory, system, region, *tight,
                dense.steps + 1)
    assert isinstance(err, InfeasibleError) and isinstance(ref, InfeasibleError)
    assert (err.reason, err.longest_feasible) == (ref.reason, ref.longest_feasible)
    assert err.longest_feasible == dense.steps


def test_long_probe_goes_to_max_steps_when_the_doubling_would_reach_it_next():
    """After 64 feasible steps the doubling would probe 128, then 200: it probes 200 once."""
    system, region, lo, hi = box_system(3, 2, seed=1)  # 3-D: no drift bound, plain doubling
    tight = 0.2 * lo, 0.2 * hi  # 80 steps
    dense = solve("dense", synthesis.most_robust, system, region, *tight, 200)
    banded = solve("banded", synthesis.most_robust, system, region, *tight, 200)
    lengths = [n for n, _ in banded.probes]
    assert lengths[:8] == [1, 2, 4, 8, 16, 32, 64, 200] and 128 not in lengths
    assert (200, False) in banded.probes
    assert banded.steps == dense.steps == 80
    assert banded.objective == pytest.approx(dense.objective, rel=1e-6)
    free = solve("banded", synthesis.most_robust, system, region, lo, hi, 200)
    # with the full bounds an admissible equilibrium lies in the box: one solve at 200
    assert [n for n, _ in free.probes] == [200]
    assert free.steps == 200 and free.reached_max_steps
    check(free, system, region, lo, hi)


def drifting(box_lo):
    """3 states: x1+ = 1.05 x1 + 0.1 u - 0.2 (equilibria x1 in [2, 6] for |u| <= 1), two
    stable states; the region is ``box_lo <= x1 <= box_lo + 1.5``, ``|x2|, |x3| <= 1``."""
    A = np.diag([1.05, 0.5, 0.8])
    B = np.array([[0.1], [0.3], [-0.2]])
    c = np.array([-0.2, 0.0, 0.0])
    region = Polytope.from_box([box_lo, -1.0, -1.0], [box_lo + 1.5, 1.0, 1.0])
    return AffineSystem(A, B, c), region, -np.ones(1), np.ones(1)


@pytest.mark.parametrize(("box_lo", "rests"), [(1.5, True), (-1.0, False), (4.6, True),
                                               (6.1, False)])
def test_an_admissible_equilibrium_sends_the_search_to_max_steps_at_once(box_lo, rests):
    """Every length is feasible exactly when an admissible equilibrium lies in the region
    (the mean of a long window is one, to within its width over its length); then the
    long search is one Problem-3 solve at max_steps, else it doubles as before."""
    system, region, lo, hi = drifting(box_lo)
    res = synthesis.most_robust(system, region, lo, hi, 250)  # 3 + 250 variables: banded
    check(res, system, region, lo, hi)
    if rests:
        assert res.probes == ((250, True),) and res.reached_max_steps
        assert res.solver == "ipm"
        status, ref = cvx_min_norm(system, region, lo, hi, 250)
        assert status == "optimal" and res.objective == pytest.approx(ref, rel=1e-6)
        p3 = synthesis.min_norm_trajectory(system, region, lo, hi, 250)
        assert p3.objective == pytest.approx(res.objective, rel=1e-9) and p3.solver == "ipm"
    else:  # a short window, where the dense formulation is reliable
        dense = solve("dense", synthesis.most_robust, system, region, lo, hi, 250)
        assert res.steps == dense.steps < 250
        assert res.objective == pytest.approx(dense.objective, rel=1e-6, abs=1e-9)
        assert res.probes[0] == (1, True) and 250 not in [n for n, _ in res.probes]


def test_the_equilibrium_shortcut_on_box_systems_matches_cvxpy():
    for n, m, N in ((4, 2, 150), (8, 1, 220)):
        system, region, lo, hi = box_system(n, m, seed=n + m)
        res = synthesis.most_robust(system, region, lo, hi, N)
        assert res.probes == ((N, True),) and res.steps == N
        check(res, system, region, lo, hi)
        status, ref = cvx_min_norm(system, region, lo, hi, N)
        assert status == "optimal" and res.objective == pytest.approx(ref, rel=1e-6)


# --------------------------------------------------------------------------- the solver
def test_band_index_rebuilds_the_block_tridiagonal_matrix():
    rng = np.random.default_rng(0)
    N, r = 5, 3
    Sd = rng.normal(size=(N, r, r))
    Ss = rng.normal(size=(N - 1, r, r))
    full = np.zeros((N * r, N * r))
    for t in range(N):
        full[t * r:(t + 1) * r, t * r:(t + 1) * r] = Sd[t]
    for t in range(N - 1):
        full[(t + 1) * r:(t + 2) * r, t * r:(t + 1) * r] = Ss[t]
    band = np.concatenate([Sd.ravel(), Ss.ravel(), [0.0]])[sparse._band_index(N, r)]
    for d in range(2 * r):
        np.testing.assert_array_equal(band[d, : N * r - d], np.diagonal(full, -d))


def test_iterations_do_not_grow_with_the_horizon():
    """Work per iteration is linear in N by construction; the count must stay flat."""
    system, region, lo, hi = box_system(4, 2, seed=11)
    prob = synthesis.problem(system, region, lo, hi)
    counts = []
    for N in (25, 100, 400):
        P = sparse.min_norm_stages(system.A, system.B, system.c, prob.Fn, prob.gn, prob.u_lo,
                                   prob.u_hi, N)
        sol = sparse.solve_stages(P, y_start=np.tile(prob.x_ref, (N + 1, 1)))
        assert sol.converged
        counts.append(sol.iterations)
    assert counts[-1] <= counts[0] + 10


def test_infinite_input_bounds_and_zero_steps():
    system, region, lo, hi = box_system(2, 1, seed=5)
    free = solve("banded", synthesis.min_norm_trajectory, system, region, -np.inf, np.inf, 30)
    ref = solve("dense", synthesis.min_norm_trajectory, system, region, -np.inf, np.inf, 30)
    assert free.objective == pytest.approx(ref.objective, rel=1e-6)
    P = sparse.min_norm_stages(system.A, system.B, system.c, region.F, region.g, lo, hi, 0)
    sol = sparse.solve_stages(P)
    assert sol.converged and sol.u.shape == (0, 1)
    assert np.all(region.F @ sol.y[0] <= region.g + TOL)
