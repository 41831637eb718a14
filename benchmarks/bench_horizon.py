"""How the synthesis core scales with the horizon N (Problems 3 and 4).

Systems: seeded random "box-staying" systems -- the zero-order hold (dt = 0.05 s) of
``xdot = (S + 0.3 I) x + B u + c`` with S skew-symmetric (every mode unstable), B normal,
the box ``|x_i| <= 1`` as the region and ``|u_j| <= 1``; ``c`` puts an equilibrium inside
the box with an input inside the bounds (so a window of any length exists) while the
uncontrolled equilibrium lies outside it (so staying takes effort).  For each n in (2, 4, 8),
m in (1, 2) and N in (50, 100, 200, 400) the script times

* ``most_robust(..., max_steps=N)`` (Problem 4: the window reaches N; every probe and the
  final minimum-norm solve included) and ``min_norm_trajectory(..., steps=N)`` (Problem 3),
* with the automatic choice (dense condensed QP for short horizons, the banded
  interior-point method of :mod:`robustjump.core.sparse` for long ones), with the banded
  method forced at every length, and with the dense formulation forced (the formulation
  before the banded solver), the last while one solve takes less than ``--dense-limit``,
* and the same Problem-3 QP written in cvxpy (states as variables, Clarabel) as an
  independent reference, whose objective is compared.

It prints medians in ms and the ratio against linear growth, ``t(N)/t(50) / (N/50)``
(<= 1: no faster than linear).  Last, a throwing-arm-sized case: 4 states, 2 inputs,
dt = 0.005 s, torque limits 40 and 20 N m, a 4-D polytope traversed in 40-80 steps;
Problem 4 there, against cvxpy (bisection over feasibility solves, then the QP).

Run:  python benchmarks/bench_horizon.py [--runs 5] [--dense-limit 3.0] [--quick]
      [--clock {wall,cpu}] [--engine {auto,numpy}]
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import time  # noqa: E402
from functools import partial  # noqa: E402

import cvxpy as cp  # noqa: E402
import numpy as np  # noqa: E402
import scipy.linalg  # noqa: E402

import robustjump.core.sparse as sparse  # noqa: E402
import robustjump.core.synthesis as synthesis  # noqa: E402
from robustjump import AffineSystem, Polytope, RobustJumpError  # noqa: E402

HORIZONS = (50, 100, 200, 400)
#: The clock of every timing: wall time, or with ``--clock cpu`` the process's CPU time
#: (steadier on a machine shared with other jobs).
CLOCK = time.perf_counter


def box_system(n: int, m: int, seed: int, dt: float = 0.05):
    """A random box-staying system (see the module docstring)."""
    rng = np.random.default_rng(seed)
    while True:
        S = rng.normal(size=(n, n))
        Ac = S - S.T + 0.3 * np.eye(n)
        Bc = rng.normal(size=(n, m))
        M = np.zeros((n + m, n + m))
        M[:n, :n], M[:n, n:] = Ac, Bc
        E = scipy.linalg.expm(M * dt)
        A, B = E[:n, :n], E[:n, n:]
        u_eq = rng.uniform(0.3, 0.6, m) * rng.choice([-1, 1], m)
        x_eq = rng.uniform(-0.3, 0.3, n)
        c = x_eq - A @ x_eq - B @ u_eq
        if np.max(np.abs(np.linalg.solve(np.eye(n) - A, c))) > 1.5:
            return (AffineSystem(A, B, c, dt=dt), Polytope.from_box(-np.ones(n), np.ones(n)),
                    -np.ones(m), np.ones(m))


def arm_system(seed: int = 0):
    """A 4-state, 2-input system sized like a planar throwing arm near its release.

    Joint angles and rates (q1, q2, q1dot, q2dot) with a coupled inertia, gravity-like
    stiffness and a constant drift, dt = 0.005 s, torques within 40 and 20 N m; the region
    is a 4-D polytope (a box in angle and rate about the release state, cut by oblique
    rows) that the arm crosses in 40-80 steps.
    """
    rng = np.random.default_rng(seed)
    dt = 0.005
    Minv = np.linalg.inv(np.array([[0.55, 0.16], [0.16, 0.11]]))
    K = np.array([[6.0, 1.5], [1.5, 2.0]])
    Ac = np.block([[np.zeros((2, 2)), np.eye(2)], [-Minv @ K, np.zeros((2, 2))]])
    Bc = np.vstack([np.zeros((2, 2)), Minv])
    x_rel = np.array([0.6, 0.9, 8.0, 16.0])
    cc = np.r_[0.0, 0.0, Minv @ K @ x_rel[:2] + np.array([-30.0, -20.0])]
    M = np.zeros((7, 7))
    M[:4, :4], M[:4, 4:6], M[:4, 6] = Ac, Bc, cc
    E = scipy.linalg.expm(M * dt)
    system = AffineSystem(E[:4, :4], E[:4, 4:6], E[:4, 6], dt=dt)
    half = np.array([1.0, 2.0, 1.5, 3.0])
    F = [np.eye(4), -np.eye(4)]
    g = [x_rel + half, -(x_rel - half)]
    W = rng.normal(size=(8, 4))
    W /= np.linalg.norm(W, axis=1, keepdims=True)
    F.append(W)
    g.append(W @ x_rel + 0.8 * np.abs(W) @ half)
    region = Polytope(np.vstack(F), np.concatenate(g))
    return system, region, np.array([-40.0, -20.0]), np.array([40.0, 20.0])


def median_ms(fn, runs: int) -> tuple[float, object]:
    times, out = [], None
    for _ in range(runs):
        t0 = CLOCK()
        out = fn()
        times.append(CLOCK() - t0)
    return 1e3 * float(np.median(times)), out


def cvx_min_norm(system, region, lo, hi, N):
    """Problem 3 in cvxpy + Clarabel (states as variables); (time ms, |u|, status)."""
    nx, nu = system.nx, system.nu
    x = cp.Variable((N + 1, nx))
    u = cp.Variable((N, nu))
    cons = [x[1:] == x[:-1] @ system.A.T + u @ system.B.T + system.c[None, :],
            u <= hi[None, :], u >= lo[None, :], x @ region.F.T <= region.g[None, :]]
    prob = cp.Problem(cp.Minimize(cp.sum_squares(u)), cons)
    t0 = CLOCK()
    prob.solve(solver=cp.CLARABEL)
    dt = CLOCK() - t0
    val = float(np.sqrt(max(prob.value, 0.0))) if prob.status == "optimal" else float("nan")
    return 1e3 * dt, val, prob.status


def cvx_most_robust(system, region, lo, hi, max_steps):
    """Problem 4 in cvxpy: bisection over feasibility solves, then the QP; (ms, N, |u|)."""
    nx, nu = system.nx, system.nu

    def feasible(N):
        x = cp.Variable((N + 1, nx))
        u = cp.Variable((N, nu))
        cons = [x[1:] == x[:-1] @ system.A.T + u @ system.B.T + system.c[None, :],
                u <= hi[None, :], u >= lo[None, :], x @ region.F.T <= region.g[None, :]]
        prob = cp.Problem(cp.Minimize(0), cons)
        prob.solve(solver=cp.CLARABEL)
        return prob.status == "optimal"

    t0 = CLOCK()
    lo_n, hi_n = 0, max_steps + 1
    while hi_n - lo_n > 1:
        mid = (lo_n + hi_n) // 2
        if feasible(mid):
            lo_n = mid
        else:
            hi_n = mid
    _, val, _ = cvx_min_norm(system, region, lo, hi, lo_n)
    return 1e3 * (CLOCK() - t0), lo_n, val


def with_threshold(value: int, fn):
    old = synthesis.DENSE_MAX_VARIABLES
    synthesis.DENSE_MAX_VARIABLES = value
    try:
        return fn()
    finally:
        synthesis.DENSE_MAX_VARIABLES = old


def dense(fn, *args):
    """``fn(*args)`` with the dense formulation forced at every length."""
    return with_threshold(10**9, partial(fn, *args))


def banded(fn, *args):
    """``fn(*args)`` with the banded interior-point method forced at every length."""
    return with_threshold(-1, partial(fn, *args))


def one_horizon(case, N: int, runs: int, with_dense: bool) -> tuple[dict[str, float], str]:
    """Timings (ms) of Problems 4 and 3 at one horizon, and the objective columns."""
    cells = {}
    t4, r4 = median_ms(partial(synthesis.most_robust, *case, N), runs)
    t3, r3 = median_ms(partial(synthesis.min_norm_trajectory, *case, N), runs)
    assert r4.steps == N and r4.max_residual <= 1e-9 and r3.max_residual <= 1e-9
    cells["P4 auto"], cells["P3 auto"] = t4, t3
    b4, s4 = median_ms(partial(banded, synthesis.most_robust, *case, N), runs)
    b3, s3 = median_ms(partial(banded, synthesis.min_norm_trajectory, *case, N), runs)
    assert s4.steps == N and abs(s3.objective - r3.objective) <= 1e-6 * (1 + r3.objective)
    cells["P4 banded"], cells["P3 banded"] = b4, b3
    if with_dense:
        try:
            d4, q4 = median_ms(partial(dense, synthesis.most_robust, *case, N), 1)
            d3, q3 = median_ms(partial(dense, synthesis.min_norm_trajectory, *case, N), 1)
        except RobustJumpError as err:  # the dense solvers can fail on long horizons
            print(f"   dense formulation failed at N = {N}: {err}")
            cells["P4 dense"] = cells["P3 dense"] = float("inf")
        else:
            assert q4.steps == N
            assert abs(q3.objective - r3.objective) <= 1e-6 * (1 + r3.objective)
            cells["P4 dense"], cells["P3 dense"] = d4, d3
    tc, vc, _ = cvx_min_norm(*case, N)
    cells["cvxpy P3"] = tc
    return cells, f"{r3.objective:10.6f} {vc:10.6f}"


def scaling(runs: int, dense_limit: float, horizons: tuple[int, ...],
            sizes: tuple[int, ...] = (2, 4, 8)) -> None:
    print("time per problem, median ms; ratio = t(N)/t(50) / (N/50)")
    keys = ("P4 auto", "P4 dense", "P4 banded", "P3 auto", "P3 dense", "P3 banded",
            "cvxpy P3")
    head = (f"{'n':>2} {'m':>2} {'N':>4} | " + " | ".join(f"{k:>9} {'ratio':>5}" for k in keys)
            + f" | {'|u| ours':>10} {'|u| cvxpy':>10}")
    print(head)
    print("-" * len(head))
    for n in sizes:
        for m in (1, 2):
            case = box_system(n, m, seed=10 * n + m)
            base: dict[str, float] = {}
            with_dense = True
            for N in horizons:
                cells, objectives = one_horizon(case, N, runs, with_dense)
                if with_dense:
                    with_dense = max(cells["P4 dense"], cells["P3 dense"]) < 1e3 * dense_limit
                cols = []
                for key in keys:
                    if key not in cells:
                        cols.append(f"{'-':>9} {'-':>5}")
                        continue
                    base.setdefault(key, cells[key])
                    ratio = cells[key] / base[key] / (N / horizons[0])
                    cols.append(f"{cells[key]:9.2f} {ratio:5.2f}")
                print(f"{n:>2} {m:>2} {N:>4} | " + " | ".join(cols) + f" | {objectives}",
                      flush=True)


def arm(runs: int) -> None:
    system, region, lo, hi = arm_system()
    max_steps = 80
    times, res = [], None
    for _ in range(max(runs, 10)):
        t0 = CLOCK()
        res = synthesis.most_robust(system, region, lo, hi, max_steps)
        times.append(CLOCK() - t0)
    t = 1e3 * float(np.median(times))
    p90 = 1e3 * float(np.quantile(times, 0.9))
    tc, nc, vc = cvx_most_robust(system, region, lo, hi, max_steps)
    print()
    print("throwing-arm-sized Problem 4 (4 states, 2 inputs, dt = 0.005 s, "
          f"{region.n_constraints} rows, max_steps = {max_steps})")
    print(f"  most_robust: median {t:.2f} ms (p90 {p90:.2f} ms), window {res.steps} steps "
          f"({res.duration:.3f} s), |u| = {res.objective:.6f}, solver {res.solver}, "
          f"probes {[p[0] for p in res.probes]}")
    print(f"  cvxpy (bisection + QP, Clarabel): {tc:.1f} ms, window {nc} steps, |u| = {vc:.6f}")
    print(f"  ratio {tc / t:.0f}x; target median <= 2 ms: {'met' if t <= 2.0 else 'NOT met'}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=5, help="repetitions per timing (median)")
    ap.add_argument("--dense-limit", type=float, default=3.0,
                    help="stop timing the dense formulation once one solve exceeds this (s)")
    ap.add_argument("--quick", action="store_true", help="N = 50 and 100 only")
    ap.add_argument("--n", type=int, nargs="+", default=[2, 4, 8], help="state dimensions")
    ap.add_argument("--clock", choices=("wall", "cpu"), default="wall",
                    help="wall time, or the process's CPU time (steadier under load)")
    ap.add_argument("--engine", choices=("auto", "numpy"), default="auto",
                    help="engine of the banded interior-point method (auto: compiled)")
    args = ap.parse_args()
    global CLOCK
    CLOCK = time.process_time if args.clock == "cpu" else time.perf_counter
    if args.engine != "auto":
        synthesis.solve_stages = partial(sparse.solve_stages, engine=args.engine)
    warm = banded(synthesis.min_norm_trajectory, *box_system(2, 1, 0), 5)  # compiles
    assert warm.solver == "ipm"
    print(f"DENSE_MAX_VARIABLES = {synthesis.DENSE_MAX_VARIABLES}, clock = {args.clock}, "
          f"banded engine = {args.engine} ({sparse.available_engines()[0]} available)")
    scaling(args.runs, args.dense_limit, HORIZONS[:2] if args.quick else HORIZONS,
            tuple(args.n))
    arm(max(args.runs, 50))


if __name__ == "__main__":
    main()
