"""The throw: Problem 4 on its linearisation (4 states, 2 inputs, its certified subset)
against cvxpy, and the time of every stage of the run.

Problem 4 (``most_robust``) is solved on the arm linearised at the nominal release state,
in the certified subset of :func:`robustjump.throwing.pipeline.run_throw`; the baseline is
the same problem in cvxpy (bisection over the window length, one feasibility problem per
probe, then the minimum-norm QP), timed in the same run.  Then the whole run (arbitrary,
most-robust and non-convex throws, Monte-Carlo with ``--samples-at-d`` samples at delays
uniform in [0, D]) is timed once and its windows and success rates printed.

Run:  python benchmarks/bench_throw.py [--runs 200] [--cvxpy-runs 5] [--samples-at-d 100000]
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from robustjump.core.maneuver import input_bounds  # noqa: E402
from robustjump.core.subset import linearized_model  # noqa: E402
from robustjump.core.synthesis import most_robust  # noqa: E402
from robustjump.throwing.arm import ThrowingArm  # noqa: E402
from robustjump.throwing.pipeline import run_throw, slab_subset  # noqa: E402
from robustjump.throwing.release import release_candidates  # noqa: E402
from robustjump.throwing.scenario import ThrowScenario  # noqa: E402


def _cvxpy_most_robust(model, F, g, lo, hi, max_steps):  # type: ignore[no-untyped-def]
    import cvxpy as cp

    A, B, c = model.A, model.B, model.offset

    def feasible(N: int, norm: bool = False):  # type: ignore[no-untyped-def]
        x = cp.Variable((N + 1, 4))
        u = cp.Variable((N, 2))
        cons = [x[1:].T == A @ x[:-1].T + B @ u.T + c[:, None], F @ x.T <= g[:, None],
                u >= lo, u <= hi]
        prob = cp.Problem(cp.Minimize(cp.sum_squares(u) if norm else 0), cons)
        prob.solve(solver=cp.CLARABEL)
        return prob.status == cp.OPTIMAL

    lo_n, hi_n = 0, max_steps
    if feasible(max_steps):
        lo_n = max_steps
    while hi_n - lo_n > 1:
        mid = (lo_n + hi_n) // 2
        if feasible(mid):
            lo_n = mid
        else:
            hi_n = mid
    if lo_n:
        feasible(lo_n, norm=True)
    return lo_n


def main() -> None:
    """Run the benchmark and print the medians."""
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=200)
    ap.add_argument("--cvxpy-runs", type=int, default=5)
    ap.add_argument("--samples-at-d", type=int, default=100_000)
    ap.add_argument("--no-run", action="store_true", help="only the Problem 4 comparison")
    args = ap.parse_args()
    sc = ThrowScenario.embedded()
    arm = ThrowingArm.from_scenario(sc)
    dt, max_steps = sc.synthesis.dt, sc.synthesis.max_steps
    X, _ = release_candidates(arm, sc.arm.joint_rate_limits)
    nominal = X[0]
    poly, info = slab_subset(arm, nominal, dt, max_steps)
    model = linearized_model(arm, nominal, dt)
    lo, hi = input_bounds(arm)
    times = []
    for _ in range(args.runs):
        t = time.perf_counter()
        res = most_robust(model, poly, lo, hi, max_steps)
        times.append(time.perf_counter() - t)
    med = float(np.median(times))
    print(f"Problem 4 on the throw's linearisation: {res.steps} steps, median "
          f"{1e3 * med:.3f} ms over {args.runs} runs")
    F, g = np.asarray(poly.F), np.asarray(poly.g)
    ct = []
    for _ in range(args.cvxpy_runs):
        t = time.perf_counter()
        n_cp = _cvxpy_most_robust(model, F, g, lo, hi, max_steps)
        ct.append(time.perf_counter() - t)
    cmed = float(np.median(ct))
    print(f"cvxpy (Clarabel, bisection + min-norm QP): {n_cp} steps, median "
          f"{1e3 * cmed:.1f} ms over {args.cvxpy_runs} runs; ratio {cmed / med:.0f}x")
    if args.no_run:
        return
    t = time.perf_counter()
    run = run_throw(sc, samples_at_D=args.samples_at_d)
    total = time.perf_counter() - t
    s = run.summary()
    print(f"whole run: {total:.1f} s; stages {run.timing_summary()}")
    for name, tr in s["trajectories"].items():
        e = s["success_at_delay_max"][name]
        print(f"  {name}: window {tr['window_steps']} steps, time in the preimage "
              f"{tr['time_in_preimage_nonlinear']:.4f} s, success at delays in [0, D] "
              f"{100 * e['success_rate']:.3f} % [{100 * e['ci_low']:.3f}, "
              f"{100 * e['ci_high']:.3f}] ({e['samples']} samples)")


if __name__ == "__main__":
    main()
