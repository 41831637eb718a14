"""Sweep of scenarios: every jump the physics allows, run end to end with the global mode.

Draws a deterministic sample of scenarios from the product of gravities, torque limits,
pegs on a grid around the robot and both catching ends, each with the automatic nominal
state (``nominal.theta0 = "auto"``: the middle of the most robust window anywhere in the
preimage), and runs the whole pipeline on each (:func:`robustjump.pipeline.run_pipeline`:
box-local method and global mode, every plan checked on the nonlinear model).  For every
scenario it prints and records:

* the outcome: ``ok``, ``refused`` (a typed refusal such as an unreachable peg or detach
  state, with its reason) or ``failed`` (any other error: a defect);
* the global grid bound and the global window, both counted in steps, and their ratio;
* the time of the global mode (the global window, and the swing planned to it) and of the
  whole run.

It ends with the share of completed runs among those not refused, and the median and the
worst ratio of the global window to the global bound (target: 100 % and >= 0.9).  A bound
capped at ``synthesis.max_steps`` (marked ``*``: an invariant set, e.g. hanging still above
a peg straight below) bounds nothing and is left out of the ratios.

Usage::

    python benchmarks/bench_sweep.py [--scenarios 40] [--seed 0] [--jobs 2] [--out sweep.json]
"""

from __future__ import annotations

import argparse
import itertools
import json
import statistics
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from typing import Any

import numpy as np

GRAVITIES = (1.0, 1.62, 3.5, 6.0, 9.81)
TORQUES = (2.0, 5.0, 10.0, 15.0)
PEGS = ((2.0, -2.0), (2.0, 0.0), (2.0, 1.5), (0.0, 2.0), (-2.0, 1.5), (-2.0, 0.0),
        (-2.0, -2.0), (0.0, -2.0), (1.5, -1.0), (-1.0, -1.5))
ENDS = (1, 2)


def sample(count: int, seed: int) -> list[dict[str, Any]]:
    """``count`` distinct scenario overrides drawn from the product, reproducibly."""
    combos = list(itertools.product(GRAVITIES, TORQUES, PEGS, ENDS))
    rng = np.random.default_rng(seed)
    picks = rng.choice(len(combos), size=min(count, len(combos)), replace=False)
    out = []
    for i in sorted(int(k) for k in picks):
        g, tau, peg, end = combos[i]
        out.append({
            "robot": {"gravity": g, "torque_limit": tau},
            "jump": {"peg_offset": list(peg), "catch_end": end},
            "nominal": {"theta0": "auto", "thetadot0": "auto"},
        })
    return out


def run_one(changes: dict[str, Any]) -> dict[str, Any]:
    """Run the pipeline on one scenario; never raises."""
    from robustjump.climbing.scenario import Scenario
    from robustjump.errors import PlanningError, UnreachableError
    from robustjump.pipeline import PipelineError, run_pipeline

    row: dict[str, Any] = {"changes": changes}
    t0 = time.perf_counter()
    try:
        scenario = Scenario.paper().replace(**changes)
        result = run_pipeline(scenario, preimage_resolution=200)
    except PipelineError as err:
        cause = err.cause
        refused = isinstance(cause, UnreachableError) or (
            isinstance(cause, PlanningError) and str(cause).startswith("unreachable")
        )
        row.update(status="refused" if refused else "failed", step=err.step,
                   error=type(cause).__name__, message=str(cause))
    except Exception as err:  # noqa: BLE001 - a benchmark records every failure
        row.update(status="failed", error=type(err).__name__, message=str(err))
    else:
        s = result.to_dict()
        gb, gl = s["global_bound"], s["global"]
        full = s["trajectories"]["global_full"]
        row.update(
            status="ok",
            bound_steps=gb["steps"],
            window_steps=gl["window_steps"],
            ratio=gl["achieved_over_bound"],
            capped=gb["capped"],
            where=gb["where"],
            global_full_time_in_preimage=full["time_in_preimage_nonlinear"],
            box_local_time_in_preimage=s["trajectories"]["most_robust_full"][
                "time_in_preimage_nonlinear"],
            # the global window (grid bound, read-off, SCP; computed in the nominal-state
            # step when the nominal state is automatic) and the swing planned to it
            global_window_s=result.global_jump.window.timing["total"],
            global_step_s=result.timings["most robust jump anywhere (Fig. 12)"]
            + (result.global_jump.window.timing["total"] if result.nominal_automatic else 0.0),
            timings={k: round(v, 2) for k, v in result.timings.items()},
        )
    row["total_s"] = time.perf_counter() - t0
    return row


def describe(changes: dict[str, Any]) -> str:
    r, j = changes["robot"], changes["jump"]
    return (f"g={r['gravity']:<5g} tau={r['torque_limit']:<4g} peg=({j['peg_offset'][0]:+.1f},"
            f"{j['peg_offset'][1]:+.1f}) end={j['catch_end']}")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenarios", type=int, default=40)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--out", default=None, help="write every row as JSON here")
    args = ap.parse_args()
    todo = sample(args.scenarios, args.seed)
    rows: list[dict[str, Any]] = []
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        for row in pool.map(run_one, todo):
            rows.append(row)
            head = describe(row["changes"])
            if row["status"] == "ok":
                cap = "*" if row.get("capped") else " "
                print(f"{head}  ok       bound {row['bound_steps']:3d}{cap} window "
                      f"{row['window_steps']:3d}  ratio {row['ratio']:.3f}  global step "
                      f"{row['global_step_s']:5.1f} s  run {row['total_s']:5.1f} s", flush=True)
            else:
                print(f"{head}  {row['status']:8s} {row.get('error')}: {row['message'][:160]}",
                      flush=True)
    ok = [r for r in rows if r["status"] == "ok"]
    refused = [r for r in rows if r["status"] == "refused"]
    failed = [r for r in rows if r["status"] == "failed"]
    # a capped bound (an invariant set: the window can last forever) is no bound to compare
    capped = [r for r in ok if r.get("capped")]
    ratios = [r["ratio"] for r in ok if r["ratio"] is not None and not r.get("capped")]
    print(f"\n{len(rows)} scenarios: {len(ok)} completed, {len(refused)} refused with a "
          f"reason, {len(failed)} failed")
    if rows and len(rows) > len(refused):
        print(f"completed / not refused: {100.0 * len(ok) / (len(rows) - len(refused)):.1f} %")
    if capped:
        print(f"{len(capped)} bounds capped at synthesis.max_steps (an invariant set); their "
              f"windows: {sorted(r['window_steps'] for r in capped)} steps")
    if ratios:
        print(f"global window / global bound (steps), over {len(ratios)} uncapped bounds: "
              f"median {statistics.median(ratios):.3f}, "
              f"worst {min(ratios):.3f}, below 0.9: {sum(r < 0.9 for r in ratios)}")
        times = [r["global_step_s"] for r in ok]
        print(f"global step: median {statistics.median(times):.1f} s, max {max(times):.1f} s")
    if args.out:
        with open(args.out, "w", encoding="utf-8") as fh:
            json.dump(rows, fh, indent=1)
    return 0 if not failed else 1


if __name__ == "__main__":
    sys.exit(main())
