"""Reachability and planning over a sweep of scenarios.

For each scenario (gravity 1-10 m/s^2, torque limit 2-15 N m, pegs on a grid around the
robot, both catching ends) the detach angle is the first of a few candidates at which some
detach rate catches the peg; then :func:`robustjump.climbing.planner.plan_swing` either
plans (arrival, torque bound and turns checked on the result) or refuses with its reason.
Prints one line per scenario (outcome, reachability status, turns, where the plan came
from, time) and the totals.

Usage::

    python benchmarks/bench_reach.py [--time-limit 2.0] [--scenarios 40]
"""

from __future__ import annotations

import argparse
import itertools
import time

import numpy as np

from robustjump.climbing.planner import plan_swing
from robustjump.climbing.preimage import nominal_state
from robustjump.climbing.scenario import Scenario
from robustjump.errors import PlanningError, UnreachableError, UnreachableStateError

#: Candidate detach angles (rad) and rate hints (rad/s) tried in turn for each peg.
THETA0 = ((1.3, -3.2), (1.0, -4.0), (1.8, 3.2), (2.2, 4.0), (0.6, -3.0), (-0.5, 3.0))


def scenarios(count: int) -> list[tuple[str, Scenario]]:
    """``count`` scenarios cycling through gravities, torques, pegs and catching ends."""
    paper = Scenario.paper()
    gravities = (1.0, 1.62, 3.5, 6.0, 8.0, 9.81, 10.0)
    torques = (2.0, 5.0, 8.0, 15.0)
    pegs = ((2.0, -2.0), (-2.0, -2.0), (1.5, 0.5), (-1.5, 0.5), (2.5, -0.5), (0.5, -2.5))
    out = []
    combos = itertools.product(range(len(pegs)), (2, 1))
    for i, (p, end) in enumerate(itertools.islice(itertools.cycle(combos), count)):
        g, tau = gravities[i % len(gravities)], torques[(i // 2) % len(torques)]
        base = paper.replace(robot={"gravity": g, "torque_limit": tau},
                             jump={"peg_offset": list(pegs[p]), "catch_end": end})
        name = f"g={g:<5g} tau={tau:<4g} peg={pegs[p]} end={end}"
        chosen = None
        for theta0, hint in THETA0:
            sc = base.replace(nominal={"theta0": theta0, "thetadot0_hint": hint})
            try:
                x = nominal_state(sc)
            except UnreachableError:
                continue
            if abs(x[1]) < sc.planner.thetadot_limit:
                chosen = sc
                break
        out.append((name, chosen if chosen is not None else base))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--time-limit", type=float, default=2.0)
    ap.add_argument("--scenarios", type=int, default=40)
    args = ap.parse_args()
    counts: dict[str, int] = {}
    times = []
    for name, sc in scenarios(args.scenarios):
        t0 = time.perf_counter()
        try:
            target = nominal_state(sc)
            res = plan_swing(sc, time_limit=args.time_limit)
        except UnreachableStateError as err:
            kind, text = "unreachable", str(err)[:110]
        except UnreachableError as err:
            kind, text = "no detach state", str(err)[:110]
        except PlanningError as err:
            kind, text = "PLANNER FAILED", str(err)[:160]
        else:
            ok = res.verified and np.max(np.abs(res.trajectory.detach_state - target)) <= 1e-6
            kind = "planned" if ok else "NOT VERIFIED"
            text = (f"theta0 {target[0]:.2f}, reachability {res.reachability.status}, turns "
                    f"{res.turns:+d}, {res.source}, swing {res.trajectory.detach_time:.2f} s")
        dt = time.perf_counter() - t0
        times.append(dt)
        counts[kind] = counts.get(kind, 0) + 1
        print(f"{name:44s} {kind:16s} {dt:6.2f} s  {text}", flush=True)
    print(", ".join(f"{k}: {v}" for k, v in sorted(counts.items())),
          f"| median time {np.median(times):.2f} s, max {max(times):.2f} s")


if __name__ == "__main__":
    main()
