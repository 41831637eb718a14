"""Exact planar entry sets; the LP-based most_robust and cvxpy are the oracles."""

import json

import cvxpy as cp
import numpy as np
import pytest

from robustjump import (
    AffineSystem,
    ConfigError,
    DimensionError,
    InfeasibleError,
    Polytope,
    RobustEntrySets,
    most_robust,
    robust_entry_sets,
)


def random_planar(seed):
    """Seeded two-state system and random polygon placed off the uncontrolled fixed point."""
    rng = np.random.default_rng(seed)
    nu = int(rng.integers(1, 4))
    M = rng.normal(size=(2, 2))
    A = M / np.max(np.abs(np.linalg.eigvals(M))) * rng.uniform(0.95, 1.25)
    B = rng.normal(size=(2, nu)) * 0.15
    c = rng.normal(size=2) * 0.2
    pts = rng.normal(size=(int(rng.integers(4, 9)), 2))
    xf = np.linalg.solve(np.eye(2) - A, c)
    d = rng.normal(size=2)
    d *= rng.uniform(0.3, 2.0) / np.linalg.norm(d)
    region = Polytope.from_vertices(pts + xf + d)
    return AffineSystem(A, B, c), region, -rng.uniform(0.1, 1.0, nu), rng.uniform(0.1, 1.0, nu)


def window_from(system, region, lo, hi, x0, steps):
    """cvxpy + Clarabel: can a window of ``steps`` steps start at the fixed state x0?"""
    x = cp.Variable((steps + 1, 2))
    u = cp.Variable((steps, system.nu))
    cons = [
        x[0] == x0,
        x[1:] == x[:-1] @ system.A.T + u @ system.B.T + system.c[None, :],
        x @ region.F.T <= region.g[None, :],
        u <= hi[None, :],
        u >= lo[None, :],
    ]
    prob = cp.Problem(cp.Minimize(0), cons)
    prob.solve(solver=cp.CLARABEL)
    return prob.status


MAX_STEPS = 30


@pytest.mark.parametrize("seed", range(30))
def test_planar_and_lp_lengths_agree(seed):
    system, region, lo, hi = random_planar(seed)
    sets = robust_entry_sets(system, region, lo, hi, MAX_STEPS)
    n = sets.most_robust_steps
    assert len(sets.sets) == len(sets.vertices) == n + 1
    assert sets.reached_max_steps == (n == MAX_STEPS)
    try:
        res = most_robust(system, region, lo, hi, MAX_STEPS)
    except InfeasibleError:
        assert n == 0
        return
    assert res.steps == n
    # the LP's start state is a robust entry state, and so are the sets' vertices
    assert sets.entry_set.contains(res.x0, tol=1e-7)
    for k in range(1, n + 1):  # nested sets
        assert np.all(sets.sets[k - 1].contains(sets.vertices[k], tol=1e-7))


@pytest.mark.parametrize("seed", [2, 24, 26])
def test_entry_set_boundary_against_cvxpy(seed):
    system, region, lo, hi = random_planar(seed)
    sets = robust_entry_sets(system, region, lo, hi, MAX_STEPS)
    n = sets.most_robust_steps
    assert 0 < n < MAX_STEPS, "seed chosen for a finite, non-trivial window"
    K, V = sets.entry_set, sets.vertices[-1]
    center = V.mean(axis=0)
    checked_outside = 0
    for v in V:
        # just inside K_n (towards its centre) an n-step window starts ...
        assert window_from(system, region, lo, hi, v + 1e-2 * (center - v), n) == "optimal"
        # ... and just outside it none does
        outside = v + 0.1 * (v - center)
        if K.residual(outside) > 1e-5:
            assert window_from(system, region, lo, hi, outside, n) == "infeasible"
            checked_outside += 1
    assert checked_outside >= 2


def test_fixed_point_converges_and_reaches_max_steps():
    system = AffineSystem([[0.9, 0.0], [0.0, 0.8]], [[1.0], [0.0]])
    region = Polytope.from_box([-1, -1], [1, 1])
    sets = robust_entry_sets(system, region, -0.1, 0.1, 50)
    assert sets.reached_max_steps and sets.most_robust_steps == 50
    assert sets.converged_at == 0  # the box is invariant already
    assert sets.entry_set.area() == pytest.approx(4.0)


def test_singular_dynamics_and_a_closed_form():
    # x+ = (x1 + 0.3 + u, 0): the second state is reset; the first drifts at least 0.2 a step
    system = AffineSystem([[1.0, 0.0], [0.0, 0.0]], [[1.0], [0.0]], [0.3, 0.0])
    region = Polytope.from_box([0.0, -1.0], [1.1, 1.0])
    sets = robust_entry_sets(system, region, -0.1, 0.1, 20)
    assert sets.most_robust_steps == 5
    V = sets.vertices[-1]  # K_5 = {x1 in [0, 0.1]} x [-1, 1]
    np.testing.assert_allclose(np.sort(V[:, 0]), [0, 0, 0.1, 0.1], atol=1e-12)
    assert sets.entry_set.area() == pytest.approx(0.2)


def test_errors_and_round_trip():
    box3 = Polytope.from_box([0, 0, 0], [1, 1, 1])
    with pytest.raises(DimensionError, match="two-state systems only"):
        robust_entry_sets(AffineSystem(np.eye(3), np.ones((3, 1))), box3, -1, 1, 3)
    system = AffineSystem(np.eye(2), np.ones((2, 1)))
    box = Polytope.from_box([0, 0], [1, 1])
    with pytest.raises(ConfigError, match="finite"):
        robust_entry_sets(system, box, -np.inf, 1, 3)
    sets = robust_entry_sets(system, box, -0.1, 0.1, 3)
    back = RobustEntrySets.from_dict(json.loads(json.dumps(sets.to_dict())))
    assert back.most_robust_steps == sets.most_robust_steps
    assert back.sets[-1] == sets.sets[-1]
    assert robust_entry_sets(system, box, -0.1, 0.1, 0).sets == (box,)
