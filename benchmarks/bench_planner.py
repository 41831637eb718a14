"""Benchmark of the randomized swing planner over many seeds.

For each planner (RRT, the default, and KPIECE1 as the baseline measured in the same run)
and each seed: success, OMPL search time, total time (search + exact-arrival steering +
verification) and the time the planned trajectory stays in the true goal preimage around
the detach instant.  Prints success rates, medians and spreads, and the ratio of the
median times against the baseline.

Usage::

    python benchmarks/bench_planner.py [--seeds 20] [--config FILE] [--baseline KPIECE1]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from robustjump.climbing.planner import plan_swing
from robustjump.climbing.preimage import nominal_state
from robustjump.climbing.robot import ClimbingRobot
from robustjump.climbing.scenario import Scenario
from robustjump.core.timing import time_in_goal
from robustjump.errors import PlanningError


def run(scenario: Scenario, algorithm: str, seeds: range) -> dict[str, np.ndarray]:
    robot = ClimbingRobot.from_scenario(scenario)
    ok, search, total, stay, arrival = [], [], [], [], []
    for seed in seeds:
        t0 = time.perf_counter()
        try:
            res = plan_swing(scenario, seed=seed, algorithm=algorithm)
        except PlanningError:
            ok.append(False)
            total.append(time.perf_counter() - t0)
            continue
        ok.append(res.verified)
        search.append(res.planning_time)
        total.append(res.total_time)
        arrival.append(res.arrival_error)
        stay.append(time_in_goal(robot, res.trajectory).duration)
    return {
        "ok": np.array(ok),
        "search": np.array(search),
        "total": np.array(total),
        "stay": np.array(stay),
        "arrival": np.array(arrival),
    }


def describe(name: str, r: dict[str, np.ndarray]) -> None:
    n = r["ok"].size
    print(f"{name}: success {int(r['ok'].sum())}/{n} ({100 * r['ok'].mean():.0f} %)")
    if r["search"].size:
        q = np.percentile
        print(
            f"  search time  median {np.median(r['search']):.3f} s, "
            f"IQR [{q(r['search'], 25):.3f}, {q(r['search'], 75):.3f}] s, "
            f"max {r['search'].max():.3f} s"
        )
        print(
            f"  total time   median {np.median(r['total']):.3f} s, "
            f"max {r['total'].max():.3f} s (reachability + search + steering + verification)"
        )
        print(
            f"  time in the goal preimage  median {np.median(r['stay']):.4f} s, "
            f"IQR [{q(r['stay'], 25):.4f}, {q(r['stay'], 75):.4f}] s, "
            f"range [{r['stay'].min():.4f}, {r['stay'].max():.4f}] s"
        )
        print(f"  worst arrival error {r['arrival'].max():.1e}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--config", default=None)
    ap.add_argument("--algorithm", default="RRT")
    ap.add_argument("--baseline", default="KPIECE1")
    args = ap.parse_args()
    scenario = Scenario.from_toml(args.config) if args.config else Scenario.paper()
    seeds = range(args.seeds)
    print(
        f"nominal state {np.round(nominal_state(scenario), 4).tolist()}, "
        f"goal tolerance {list(scenario.planner.goal_tolerance)}, dt {scenario.synthesis.dt} s, "
        f"{args.seeds} seeds"
    )
    main_r = run(scenario, args.algorithm, seeds)
    describe(args.algorithm, main_r)
    base_r = run(scenario, args.baseline, seeds)
    describe(f"{args.baseline} (baseline)", base_r)
    if main_r["search"].size and base_r["search"].size:
        print(
            f"ratio {args.algorithm} / {args.baseline}: median search time "
            f"{np.median(main_r['search']) / np.median(base_r['search']):.2f}, median total "
            f"time {np.median(main_r['total']) / np.median(base_r['total']):.2f}, median time in "
            f"the preimage {np.median(main_r['stay']) / np.median(base_r['stay']):.2f}"
        )
    target = 1.0
    med = float(np.median(main_r["total"]))
    print(
        f"target: median planning time <= {target:g} s -> {args.algorithm} total median "
        f"{med:.3f} s ({'met' if med <= target else 'NOT met'}); the paper's arbitrary "
        "trajectory stays about 0.1 s in the preimage"
    )


if __name__ == "__main__":
    main()
