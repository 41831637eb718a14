"""Speed of ``most_robust`` (Problem 4 + its minimum-norm solve) against plain cvxpy.

Problem: the paper scenario linearised at the nominal detach state (1.3, -3.056),
dt = 0.01 s, torque bounds +-5 N m, a fixed polygon inside the goal preimage around the
nominal state, max_steps = 200.  The polygon follows the preimage band: its lower edge is a
tangent of the band's lower boundary at theta0 = 1.3 and its upper edge a chain of chords of
the upper boundary, both pulled 0.008 rad/s inside; the script re-checks by brute force
that every sampled point of it is caught.

The baseline is the same problem written the way a user would in cvxpy: a bisection over
the window length with one ``cp.Problem`` feasibility solve per probe (states and inputs
as variables), then the minimum-norm QP at the length found, all with Clarabel -- once with
the dynamics as one vectorised constraint (cvxpy's fastest form, the strict comparison)
and once with one constraint per step (the common way of writing it).  Everything is timed
in the same run; the script prints the medians and the ratios.

Run:  python benchmarks/bench_synthesis.py [--runs 500] [--cvxpy-runs 7] [--cvxpy-loop-runs 3]
"""

from __future__ import annotations

import os

# Single-threaded BLAS (unless the caller chose otherwise): these matrices are tiny, and
# OpenBLAS' thread wake-ups only add noise (medians varied 0.25-0.44 ms between runs).
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import time  # noqa: E402

import cvxpy as cp  # noqa: E402
import numpy as np  # noqa: E402

from robustjump import Polytope, Scenario, most_robust  # noqa: E402
from robustjump.climbing.robot import ClimbingRobot

NOMINAL = np.array([1.3, -3.056])
DT = 0.01
MAX_STEPS = 200
# counter-clockwise vertices (theta0 [rad], thetadot0 [rad/s])
POLYGON = np.array(
    [
        (0.98, -3.6604),
        (1.55, -2.7399),
        (1.55, -2.7093),
        (1.45, -2.7939),
        (1.35, -2.9041),
        (1.25, -3.0433),
        (1.15, -3.2165),
        (1.05, -3.4323),
        (0.98, -3.6165),
    ]
)


def worst_catch_distance(robot, points, t_max=3.0, n_t=6001):
    """Largest over ``points`` of the closest approach of the catching end to peg B."""
    t = np.linspace(0.0, t_max, n_t)
    worst = 0.0
    for chunk in np.array_split(points, max(1, len(points) // 100)):
        p = robot.flight_end(chunk[:, :1], chunk[:, 1:], t[None, :])
        d = np.hypot(p[..., 0] - robot.peg_offset[0], p[..., 1] - robot.peg_offset[1])
        worst = max(worst, float(np.max(np.min(d, axis=1))))
    return worst


def polygon_samples(V, per_edge=60, grid=25):
    """Points on every edge and on a grid inside the polygon."""
    edges = [V[i] + np.linspace(0, 1, per_edge)[:, None] * (V[(i + 1) % len(V)] - V[i])
             for i in range(len(V))]
    lo, hi = V.min(axis=0), V.max(axis=0)
    g = np.stack(np.meshgrid(np.linspace(lo[0], hi[0], grid), np.linspace(lo[1], hi[1], grid)),
                 axis=-1).reshape(-1, 2)
    poly = Polytope.from_vertices(V)
    return np.concatenate(edges + [g[poly.contains(g)]])


def cvxpy_most_robust(system, region, u_min, u_max, max_steps, loop=False):
    """Problem 4 the direct way: bisection over cvxpy feasibility problems, then the QP.

    ``loop=False`` writes the dynamics as one vectorised constraint (the fastest cvxpy
    form); ``loop=True`` as one constraint per step, as in most cvxpy examples.
    """
    A, B, c, F, g = system.A, system.B, system.c, region.F, region.g

    def window(n, minimize_norm):
        x = cp.Variable((n + 1, system.nx))
        u = cp.Variable((n, system.nu))
        cons = [x @ F.T <= g[None, :]]
        if n and loop:
            cons += [x[t + 1] == A @ x[t] + B @ u[t] + c for t in range(n)]
            cons += [u >= u_min, u <= u_max]
        elif n:
            cons += [x[1:] == x[:-1] @ A.T + u @ B.T + c[None, :], u >= u_min, u <= u_max]
        obj = cp.Minimize(cp.sum_squares(u)) if minimize_norm and n else cp.Minimize(0)
        prob = cp.Problem(obj, cons)
        prob.solve(solver=cp.CLARABEL)
        return prob.status, u.value

    lo, hi = 0, max_steps  # lo feasible; answer in [lo, hi]
    while lo < hi:
        mid = (lo + hi + 1) // 2
        if window(mid, False)[0] in ("optimal", "optimal_inaccurate"):
            lo = mid
        else:
            hi = mid - 1
    _, u = window(lo, True)
    return lo, float(np.linalg.norm(u)) if lo else 0.0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=500, help="timed runs of most_robust")
    parser.add_argument("--cvxpy-runs", type=int, default=7,
                        help="timed runs of the vectorised cvxpy baseline")
    parser.add_argument("--cvxpy-loop-runs", type=int, default=3,
                        help="timed runs of the per-step cvxpy baseline")
    args = parser.parse_args()

    scenario = Scenario.paper()
    robot = ClimbingRobot.from_scenario(scenario)
    tau = scenario.robot.torque_limit
    system = robot.discrete_linearization(NOMINAL, DT)
    region = Polytope.from_vertices(POLYGON)

    worst = worst_catch_distance(robot, polygon_samples(POLYGON))
    print(f"problem: paper scenario linearised at {tuple(NOMINAL.tolist())}, dt = {DT} s, "
          f"|tau| <= {tau} N m, max_steps = {MAX_STEPS}")
    print(f"polygon: {len(POLYGON)} vertices, area {region.area():.4f}; worst catch distance "
          f"over its samples {worst:.4f} m (catch radius {robot.catch_radius} m): "
          f"{'inside' if worst <= robot.catch_radius else 'NOT inside'} the preimage")

    res = most_robust(system, region, -tau, tau, MAX_STEPS)  # warm-up (imports, caches)
    times = []
    for _ in range(args.runs):
        t0 = time.perf_counter()
        res = most_robust(system, region, -tau, tau, MAX_STEPS)
        times.append(time.perf_counter() - t0)
    ours = float(np.median(times))
    p10, p90 = np.percentile(times, [10, 90])
    print(f"robustjump.most_robust: steps = {res.steps} ({res.steps * DT:.2f} s), "
          f"|u| = {res.objective:.6f}, max_residual = {res.max_residual:.1e}, "
          f"probes = {[n for n, _ in res.probes]}")
    print(f"  median {ours * 1e3:.3f} ms (p10 {p10 * 1e3:.3f}, p90 {p90 * 1e3:.3f}) "
          f"over {args.runs} runs")

    for loop, runs, label in ((False, args.cvxpy_runs, "vectorised dynamics"),
                              (True, args.cvxpy_loop_runs, "one constraint per step")):
        base_times = []
        for _ in range(runs):
            t0 = time.perf_counter()
            n_ref, norm_ref = cvxpy_most_robust(system, region, -tau, tau, MAX_STEPS, loop)
            base_times.append(time.perf_counter() - t0)
        base = float(np.median(base_times))
        agree = n_ref == res.steps and abs(norm_ref - res.objective) <= 1e-6 * max(1.0, norm_ref)
        print(f"cvxpy + Clarabel, bisection + QP, {label}: steps = {n_ref}, "
              f"|u| = {norm_ref:.6f} (same answer: {'yes' if agree else 'NO'})")
        print(f"  median {base * 1e3:.1f} ms over {runs} runs; "
              f"ratio (cvxpy / robustjump): {base / ours:.0f}x")
    print(f"machine: {os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f} (1 min), "
          f"OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS')}")


if __name__ == "__main__":
    main()
