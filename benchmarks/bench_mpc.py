"""Receding-horizon re-synthesis (MPC): time per control step, against the LQR's.

On the embedded scenario it synthesises the global-mode swing from rest for each
(headroom, margin) given (``--points``, default the untightened plan and one with
headroom 1 N m and margin 40 mm), runs ``--runs`` noisy closed loops under the MPC
(the noise of ``[validate]``: torque noise, initial error, measurement noise) one robot at
a time, as the controller would on the robot, and times every call
``RecedingHorizon.command(k, x_measured)`` in the MPC's region (from ``mpc_lead`` steps
before the window to its end) and ``TimeVaryingLQR.command`` at the same steps of the same
runs.  Printed per plan: median, 99th percentile and maximum of the time per step, the
share of steps that needed a QP, and the same statistics of the QP steps alone.

Targets: MPC median <= 1 ms and 99th percentile <= 3 ms per control step.  Each call is
timed twice: wall clock (``perf_counter``) and the CPU time of the calling thread
(``thread_time``).  On a shared machine the wall-clock tail is the scheduler's (a call
preempted for a time slice), not the controller's; the CPU time is what the controller
costs.  Both are printed, with the ratio of the MPC's median to the LQR's.

Run:  python benchmarks/bench_mpc.py [--runs N] [--points H,MU ...] [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from robustjump import Scenario
from robustjump.climbing.noiserobust import robust_plan
from robustjump.climbing.robot import ClimbingRobot
from robustjump.core.integrate import step
from robustjump.core.montecarlo import nominal_states
from robustjump.core.mpc import design_mpc
from robustjump.core.tvlqr import design_tvlqr


def _stats(ms: np.ndarray) -> dict[str, float]:
    if ms.size == 0:
        return {"median_ms": float("nan"), "p99_ms": float("nan"), "max_ms": float("nan")}
    return {"median_ms": float(np.median(ms)), "p99_ms": float(np.percentile(ms, 99)),
            "max_ms": float(np.max(ms))}


def bench(h: float, mu: float, runs: int, seed: int) -> dict[str, object]:
    """Time the MPC and the LQR along the global plan of one tightening."""
    sc = Scenario.paper()
    v = sc.validate
    robot = ClimbingRobot.from_scenario(sc)
    t0 = time.perf_counter()
    plan, _ = robust_plan(sc, h, mu)
    t_plan = time.perf_counter() - t0
    last = plan.window_start_index + plan.window_steps + 1
    X = nominal_states(robot, plan, last, v.substeps)
    lqr = design_tvlqr(robot, X, plan.torque_sequence(last), plan.dt, v.lqr)
    t0 = time.perf_counter()
    mpc = design_mpc(robot, lqr, plan.window_start_index, plan.window_steps, v.mpc_settings)
    t_design = time.perf_counter() - t0
    rng = np.random.default_rng(seed)
    sig_x0, sig_m = np.asarray(v.initial_error), np.asarray(v.measurement_noise)
    t_mpc, t_lqr, c_mpc, c_lqr, qp = [], [], [], [], []
    for _ in range(runs):
        x = plan.start + rng.standard_normal(2) * sig_x0
        for k in range(mpc.end):
            x_hat = x + rng.standard_normal(2) * sig_m
            if k >= mpc.first:
                before = mpc.counts()["qp"]
                c, t = time.thread_time(), time.perf_counter()
                u = mpc.command(k, x_hat)
                t_mpc.append(time.perf_counter() - t)
                c_mpc.append(time.thread_time() - c)
                qp.append(mpc.counts()["qp"] > before)
                c, t = time.thread_time(), time.perf_counter()
                lqr.command(k, x_hat)
                t_lqr.append(time.perf_counter() - t)
                c_lqr.append(time.thread_time() - c)
            else:
                u = lqr.command(k, x_hat)
            applied = u + v.torque_noise * rng.standard_normal(1)
            x = np.asarray(step(robot, x, applied, plan.dt, v.substeps))
    ms, lq, q = 1e3 * np.array(t_mpc), 1e3 * np.array(t_lqr), np.array(qp)
    cm, cl = 1e3 * np.array(c_mpc), 1e3 * np.array(c_lqr)
    return {"headroom": h, "margin": mu, "window_steps": plan.window_steps,
            "plan_time_s": t_plan, "design_time_s": t_design,
            "steps_timed": int(ms.size), "qp_share": float(q.mean()) if q.size else 0.0,
            "mpc": _stats(ms), "mpc_qp_steps": _stats(ms[q]), "tvlqr": _stats(lq),
            "mpc_cpu": _stats(cm), "mpc_qp_steps_cpu": _stats(cm[q]), "tvlqr_cpu": _stats(cl)}


def main() -> None:
    """Run the benchmark and print the table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=200)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--points", nargs="+", default=["0,0", "1,0.04"],
                    help="headroom,margin pairs (N m, m)")
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    rows = []
    for pt in args.points:
        h, mu = (float(x) for x in pt.split(","))
        r = bench(h, mu, args.runs, args.seed)
        rows.append(r)
        m, mq, lq = r["mpc"], r["mpc_qp_steps"], r["tvlqr"]
        assert isinstance(m, dict) and isinstance(mq, dict) and isinstance(lq, dict)
        print(f"h = {h:g} N m, mu = {1000 * mu:g} mm, window {r['window_steps']} steps, "
              f"{r['steps_timed']} steps timed, {100 * float(r['qp_share']):.1f}% needed a QP "
              f"(design {r['design_time_s']:.2f} s)")
        print(f"  MPC  per step: median {m['median_ms']:.3f} ms, p99 {m['p99_ms']:.3f} ms, "
              f"max {m['max_ms']:.3f} ms")
        print(f"  MPC  QP steps: median {mq['median_ms']:.3f} ms, p99 {mq['p99_ms']:.3f} ms")
        print(f"  LQR  per step: median {lq['median_ms']:.4f} ms, p99 {lq['p99_ms']:.4f} ms")
        cm, cq, cl = r["mpc_cpu"], r["mpc_qp_steps_cpu"], r["tvlqr_cpu"]
        assert isinstance(cm, dict) and isinstance(cq, dict) and isinstance(cl, dict)
        print(f"  CPU time per step: MPC median {cm['median_ms']:.3f} ms, p99 "
              f"{cm['p99_ms']:.3f} ms (QP steps: median {cq['median_ms']:.3f} ms, p99 "
              f"{cq['p99_ms']:.3f} ms); LQR median {cl['median_ms']:.4f} ms; "
              f"MPC / LQR median {cm['median_ms'] / cl['median_ms']:.1f}x")
    if args.json:
        with open(args.json, "w", encoding="utf-8") as f:
            json.dump(rows, f, indent=1)


if __name__ == "__main__":
    main()
