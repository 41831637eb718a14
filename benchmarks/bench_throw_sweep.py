"""Sweep of generated throws: scenarios a user could plausibly write, run end to end.

Draws ``--scenarios`` throw scenarios from a seeded generator: the basket centre ``x`` in
[1.5, 3.5] m and ``y`` in [-0.5, 0.8] m, its half-width in [0.03, 0.1] m, the delay bound
``D`` in [0.02, 0.08] s, link lengths, masses and torque limits within +-30 % of the
embedded arm, ``dt`` of 0.005 or 0.01 s, gravity 9.81 m/s^2 or one of a few others, and
a start at rest hanging straight down, at rest elsewhere, or moving.  Each is run by
:func:`robustjump.throwing.pipeline.run_throw` with a small Monte-Carlo, and for each it
prints:

* the outcome: ``ok``, ``refused`` (a typed refusal, e.g. :class:`UnreachableError`, with
  its reason) or ``failed`` (any other error: a defect);
* the arbitrary throw's time in the release preimage, and whether it lands at zero delay;
* the best throw's time in the preimage (re-simulated from the start, DOP853), the ratio of
  the two, and the best throw's success rate at delays uniform in [0, D];
* the wall time of the run.

The summary counts the completed runs whose best window is >= D, >= 30x the arbitrary one,
whose arbitrary throw lands at zero delay, and whose success at D is 100 % of the samples.

Usage::

    python benchmarks/bench_throw_sweep.py [--scenarios 30] [--seed 0] [--jobs 1]
        [--samples-at-d 20000] [--only 3,7] [--out sweep.json]
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from concurrent.futures import ProcessPoolExecutor  # noqa: E402
from typing import Any  # noqa: E402

import numpy as np  # noqa: E402

GRAVITIES = (9.81, 9.81, 9.81, 1.62, 3.71, 6.0, 12.0)
EMBEDDED_ARM = {"link_lengths": (0.5, 0.5), "link_masses": (2.0, 1.0),
                "torque_limits": (40.0, 20.0)}


def generate(count: int, seed: int) -> list[dict[str, Any]]:
    """``count`` throw scenarios (as ``ThrowScenario.from_dict`` data), reproducibly."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(count):
        def vary(pair: tuple[float, float]) -> list[float]:
            return [round(float(v * rng.uniform(0.7, 1.3)), 3) for v in pair]

        start_kind = rng.choice(["hanging", "rest", "moving"], p=[0.5, 0.3, 0.2])
        if start_kind == "hanging":
            start = [-math.pi / 2, 0.0, 0.0, 0.0]
        else:
            start = [round(float(-math.pi / 2 + rng.uniform(-0.6, 0.6)), 3),
                     round(float(rng.uniform(-1.0, 1.0)), 3), 0.0, 0.0]
            if start_kind == "moving":
                start[2:] = [round(float(v), 3) for v in rng.uniform(-2.0, 2.0, 2)]
        out.append({
            "system": "throw",
            "arm": {"link_lengths": vary(EMBEDDED_ARM["link_lengths"]),
                    "link_masses": vary(EMBEDDED_ARM["link_masses"]),
                    "torque_limits": vary(EMBEDDED_ARM["torque_limits"]),
                    "gravity": float(rng.choice(GRAVITIES))},
            "target": {"x": round(float(rng.uniform(1.5, 3.5)), 3),
                       "y": round(float(rng.uniform(-0.5, 0.8)), 3),
                       "half_width": round(float(rng.uniform(0.03, 0.1)), 3)},
            "release": {"delay_max": round(float(rng.uniform(0.02, 0.08)), 3)},
            "start": {"state": start},
            "synthesis": {"dt": float(rng.choice([0.005, 0.01]))},
        })
    return out


def run_one(data: dict[str, Any], samples_at_d: int = 20000) -> dict[str, Any]:
    """Run one throw; never raises."""
    from robustjump.errors import RobustJumpError, UnreachableError
    from robustjump.throwing.pipeline import release_states, run_throw
    from robustjump.throwing.scenario import ThrowScenario

    row: dict[str, Any] = {"scenario": data}
    t0 = time.perf_counter()
    try:
        scenario = ThrowScenario.from_dict(data)
        run = run_throw(scenario, samples=200, samples_at_D=samples_at_d,
                        delays=[0.0, scenario.release.delay_max])
    except UnreachableError as err:
        row.update(status="refused", error=type(err).__name__, message=str(err))
    except RobustJumpError as err:
        row.update(status="failed", error=type(err).__name__, message=str(err))
    except Exception as err:  # noqa: BLE001 - a benchmark records every failure
        row.update(status="failed", error=type(err).__name__, message=str(err))
    else:
        arm, D = run.arm, scenario.release.delay_max
        arb, best = run.throws["arbitrary"], run.best
        t_arb, t_best = arb.time_in_preimage_nonlinear, best.time_in_preimage_nonlinear
        lands = float(arm.goal_margin(release_states(arm, arb, [0.0])[0])) <= 0.0
        row.update(status="ok", D=D, arbitrary_time=t_arb, arbitrary_lands=lands,
                   best=best.name, best_time=t_best,
                   best_window_steps=best.window_steps,
                   convex_time=run.throws["most_robust"].time_in_preimage_nonlinear,
                   ratio=t_best / t_arb if t_arb > 0 else math.inf,
                   success_at_D=run.success_at_D[best.name].rate,
                   arbitrary_success_at_D=run.success_at_D["arbitrary"].rate,
                   timings={k: round(v, 2) for k, v in run.timings.items()})
    row["total_s"] = time.perf_counter() - t0
    return row


def describe(i: int, data: dict[str, Any]) -> str:
    """One-line description of a generated scenario."""
    a, t = data["arm"], data["target"]
    s = data["start"]["state"]
    start = ("hang" if s == [-math.pi / 2, 0.0, 0.0, 0.0]
             else "rest" if s[2:] == [0.0, 0.0] else "move")
    return (f"{i:2d} x={t['x']:.2f} y={t['y']:+.2f} w={t['half_width']:.3f} "
            f"D={data['release']['delay_max']:.3f} dt={data['synthesis']['dt']:.3f} "
            f"g={a['gravity']:<5g} l=({a['link_lengths'][0]:.2f},{a['link_lengths'][1]:.2f}) "
            f"tau=({a['torque_limits'][0]:.0f},{a['torque_limits'][1]:.0f}) {start}")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenarios", type=int, default=30)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--samples-at-d", type=int, default=20000)
    ap.add_argument("--only", default=None, help="comma-separated scenario indices to run")
    ap.add_argument("--out", default=None, help="write every row as JSON here")
    args = ap.parse_args()
    todo = list(enumerate(generate(args.scenarios, args.seed)))
    if args.only:
        keep = {int(k) for k in args.only.split(",")}
        todo = [(i, d) for i, d in todo if i in keep]
    rows: list[dict[str, Any]] = []
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        futures = [pool.submit(run_one, d, args.samples_at_d) for _, d in todo]
        for (i, data), fut in zip(todo, futures, strict=True):
            row = fut.result()
            row["index"] = i
            rows.append(row)
            head = describe(i, data)
            if row["status"] == "ok":
                flag = ("" if row["best_time"] >= row["D"] and row["ratio"] >= 30
                        and row["arbitrary_lands"] else "  <-- short")
                print(f"{head}  ok  arb {row['arbitrary_time']:.4f} s "
                      f"{'lands' if row['arbitrary_lands'] else 'MISSES'}  best "
                      f"{row['best']:<11s} {row['best_time']:.4f} s  ratio "
                      f"{row['ratio']:6.1f}  success@D {100 * row['success_at_D']:7.3f} % "
                      f"(arb {100 * row['arbitrary_success_at_D']:5.1f} %)  "
                      f"{row['total_s']:5.1f} s{flag}", flush=True)
            else:
                print(f"{head}  {row['status']}  {row.get('error')}: {row['message'][:200]}"
                      f"  ({row['total_s']:.1f} s)", flush=True)
    ok = [r for r in rows if r["status"] == "ok"]
    refused = [r for r in rows if r["status"] == "refused"]
    failed = [r for r in rows if r["status"] == "failed"]
    print(f"\n{len(rows)} scenarios: {len(ok)} completed, {len(refused)} refused with a "
          f"reason, {len(failed)} failed")
    if ok:
        n = len(ok)
        meets = sum(r["best_time"] >= r["D"] and r["ratio"] >= 30 and r["arbitrary_lands"]
                    for r in ok)
        print(f"of {n} completed: window >= D {sum(r['best_time'] >= r['D'] for r in ok)}, "
              f">= 30x arbitrary {sum(r['ratio'] >= 30 for r in ok)}, arbitrary lands at "
              f"zero delay {sum(r['arbitrary_lands'] for r in ok)}, success at D = 100 % "
              f"{sum(r['success_at_D'] >= 1.0 for r in ok)}, all targets "
              f"{meets}")
        times = sorted(r["total_s"] for r in ok)
        print(f"run time: median {times[len(times) // 2]:.1f} s, max {times[-1]:.1f} s")
    if refused:
        print(f"refusals: median {sorted(r['total_s'] for r in refused)[len(refused) // 2]:.1f}"
              f" s, max {max(r['total_s'] for r in refused):.1f} s")
    if args.out:
        with open(args.out, "w", encoding="utf-8") as fh:
            json.dump(rows, fh, indent=1)
    return 0 if not failed else 1


if __name__ == "__main__":
    sys.exit(main())
