"""The most robust window anywhere: achieved window against the global grid bound.

For a sweep of scenarios (gravity 1-10 m/s^2, torque limit 2-15 N m, peg B on a grid
around peg A, both catching ends) it runs
:func:`robustjump.climbing.anywhere.global_window` with every setting at its default and
prints, per scenario: the global grid bound (steps), the verified SCP window (steps), their
ratio, the window's continuous time in the preimage (DOP853 re-simulation), the kernel
trajectory's length and the time of the global step (bound + read-off + SCP).  Scenarios
whose band is empty within ``|thetadot| <= planner.thetadot_limit`` are listed as skipped.
The median and the worst ratio close the table.

Run:  python benchmarks/bench_global.py [--count N] [--seed S] [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import numpy as np

from robustjump import Scenario
from robustjump.climbing.anywhere import global_window
from robustjump.errors import InfeasibleError

PEGS = [(dx, dy) for dx in (-2.5, -1.5, 1.5, 2.5) for dy in (-2.0, -1.0, 0.0, 1.0)]


def scenarios(count: int, seed: int) -> list[tuple[str, Scenario]]:
    """``count`` varied scenarios: the embedded one first, then a seeded random sweep."""
    rng = np.random.default_rng(seed)
    out = [("paper", Scenario.paper())]
    while len(out) < count:
        g = float(np.round(rng.uniform(1.0, 10.0), 2))
        tau = float(np.round(rng.uniform(2.0, 15.0), 1))
        peg = PEGS[int(rng.integers(len(PEGS)))]
        end = int(rng.integers(1, 3))
        sc = Scenario.paper().replace(
            robot={"gravity": g, "torque_limit": tau},
            jump={"peg_offset": list(peg), "catch_end": end},
        )
        out.append((f"g={g:g} tau={tau:g} peg=({peg[0]:g},{peg[1]:g}) end={end}", sc))
    return out


def main() -> None:
    """Run the sweep and print the table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--count", type=int, default=24, help="scenarios (the embedded one first)")
    ap.add_argument("--seed", type=int, default=0, help="seed of the sweep")
    ap.add_argument("--json", default=None, help="also write the rows to this JSON file")
    args = ap.parse_args()
    rows = []
    print(f"{'scenario':44s} {'bound':>5s} {'steps':>5s} {'ratio':>6s} {'t_pre':>6s} "
          f"{'kernel':>6s} {'time':>6s}")
    for name, sc in scenarios(args.count, args.seed):
        t0 = time.perf_counter()
        try:
            gw = global_window(sc)
        except InfeasibleError as err:
            print(f"{name:44s} skipped: {err}")
            rows.append({"scenario": name, "skipped": str(err)})
            continue
        secs = time.perf_counter() - t0
        row = {
            "scenario": name,
            "bound_steps": gw.bound.bound_steps,
            "steps": gw.steps,
            "ratio": gw.ratio_to_bound,
            "time_in_preimage": gw.window.time_in_preimage,
            "kernel_steps": gw.path.verified_steps,
            "seconds": secs,
            "where": list(gw.where),
        }
        rows.append(row)
        print(f"{name:44s} {row['bound_steps']:5d} {row['steps']:5d} {row['ratio']:6.3f} "
              f"{row['time_in_preimage']:6.3f} {row['kernel_steps']:6d} {secs:6.2f}")
    done = [r for r in rows if "ratio" in r]
    if done:
        ratios = [r["ratio"] for r in done]
        times = [r["seconds"] for r in done]
        print(f"\n{len(done)} scenarios ({len(rows) - len(done)} skipped): ratio median "
              f"{statistics.median(ratios):.3f}, worst {min(ratios):.3f}; "
              f"global step median {statistics.median(times):.2f} s, "
              f"longest {max(times):.2f} s")
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(rows, fh, indent=2)


if __name__ == "__main__":
    main()
