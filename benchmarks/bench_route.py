"""Route jump evaluations: per jump on one core, jumps/s on Dask with 1 and 2 workers, quality.

Three measurements on the candidate jumps of the embedded field (robustjump/data/field.toml),
in the same run:

* one jump evaluation on one core (global window on the route's grid, two swings from rest,
  Monte-Carlo with ``route.samples`` = 2000 per plan): wall time per jump (mean, median,
  largest), in this process pinned to one CPU (the catch test's threads share it), after
  one warm-up jump with a window (imports and compiled kernels, paid once per process);
* jumps per second on a LocalCluster of 1 worker and of 2 workers (one thread each, worker
  ``i`` pinned to CPU ``i``), the same jumps, no cache, measured from the first submission
  to the last result (the clusters are started, and their workers warmed up on one jump,
  beforehand), with the workers' CPU time per jump and the cores they kept busy; the
  speed-up;
* window quality: the route's coarse grid against a finer one (``--fine`` cells, 16 starts,
  beam 64, 2000 shots, 30 SCP iterations): window steps, grid bound and catch probability
  on the same jumps, those with the shortest coarse windows first.

Run:  python benchmarks/bench_route.py [--jumps N] [--fine NX NY] [--quality M]
          [--parts core dask quality]
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import statistics
import time
from typing import Any

from robustjump.config import section_to_dict
from robustjump.routes.config import RouteConfig
from robustjump.routes.distributed import candidates, evaluate_task, local_client
from robustjump.routes.jump import evaluate_jump


def _pin(cpu: int) -> None:
    """Run this process on the ``cpu``-th allowed CPU only (where the OS allows it)."""
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[cpu]})


def _pin_workers(client: Any) -> None:
    """Pin worker ``i`` (in address order) to CPU ``i``."""
    for i, address in enumerate(sorted(client.scheduler_info()["workers"])):
        client.run(_pin, i, workers=[address])


def _pick(jobs: list, n: int) -> list:
    step = max(1, len(jobs) // n)
    return jobs[::step][:n]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--jumps", type=int, default=16, help="jumps per measurement")
    ap.add_argument("--quality", type=int, default=6, help="jumps of the quality comparison")
    ap.add_argument("--fine", type=int, nargs=2, default=(1200, 960), metavar=("NX", "NY"))
    ap.add_argument("--parts", nargs="+", default=["core", "dask", "quality"],
                    choices=["core", "dask", "quality"], help="measurements to run")
    args = ap.parse_args()
    cfg = RouteConfig.embedded()
    sc, rp = cfg.scenario, cfg.route
    jobs = _pick(list(candidates(cfg.build_field(), sc).jumps), args.jumps)

    cpus = sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else []
    if "core" in args.parts:
        _pin(0)
    warm = jobs[0]
    for warm in jobs:  # warm-up: imports and compiled kernels, once per process
        if evaluate_jump(sc, warm[0], warm[1], rp).status == "ok":
            break
    t0 = time.perf_counter()
    results = []
    times = []
    for off, end in jobs:
        t1 = time.perf_counter()
        results.append(evaluate_jump(sc, off, end, rp))
        times.append(time.perf_counter() - t1)
    per = (time.perf_counter() - t0) / len(jobs)
    ok = [r for r in results if r.status == "ok"]
    if "core" in args.parts:
        print(f"one core: {per:.3f} s per jump over {len(jobs)} jumps (median "
              f"{statistics.median(times):.3f} s, largest {max(times):.3f} s; {len(ok)} with a "
              f"window; {rp.samples} Monte-Carlo samples per plan)")
    if cpus:
        os.sched_setaffinity(0, set(cpus))

    rates = {}
    scd, rpd = sc.to_dict(), section_to_dict(rp)
    for workers in (1, 2) if "dask" in args.parts else ():
        with local_client(workers) as client:
            client.wait_for_workers(workers)
            if cpus:
                _pin_workers(client)
            client.gather([client.submit(evaluate_task, scd, list(warm[0]), warm[1], rpd, None,
                                         workers=[w], pure=False)  # one warm-up per worker
                           for w in client.scheduler_info()["workers"]])
            cpu0 = client.run(time.process_time)
            t0 = time.perf_counter()
            futs = [client.submit(evaluate_task, scd, list(off), end, rpd, None, pure=False)
                    for off, end in jobs]
            client.gather(futs)
            wall = time.perf_counter() - t0
            cpu = sum(client.run(time.process_time)[w] - c for w, c in cpu0.items())
            rates[workers] = len(jobs) / wall
        # CPU time of the worker processes: on a shared machine the speed-up is bounded by
        # the CPU the workers were given ("cores busy")
        print(f"{workers} worker(s): {rates[workers]:.2f} jumps/s ({cpu / len(jobs):.3f} CPU-s "
              f"per jump, {cpu / wall:.2f} cores busy)")
    if rates:
        print(f"speed-up with 2 workers: {rates[2] / rates[1]:.2f}")
    if "quality" not in args.parts:
        return

    fine = dataclasses.replace(rp, resolution=tuple(args.fine), starts=16, beam_width=64,
                               shots=2000, scp_max_iter=30)
    print(f"window quality, route grid {list(rp.resolution)} vs {list(args.fine)}:")
    # the shortest coarse windows first: where the window search stops at the length the
    # jitter needs, both grids reach it
    for r in sorted(ok, key=lambda r: (r.window["steps"], r.offset, r.end))[: args.quality]:
        t0 = time.perf_counter()
        f = evaluate_jump(sc, r.offset, r.end, fine)
        tf = time.perf_counter() - t0
        if f.status != "ok" or f.robust is None or r.robust is None:
            print(f"  {r.offset} end {r.end}: fine {f.status}")
            continue
        print(f"  {r.offset} end {r.end}: steps {r.window['steps']} (bound "
              f"{r.window['bound_steps']}) vs {f.window['steps']} (bound "
              f"{f.window['bound_steps']}); P {r.robust.probability:.3f} vs "
              f"{f.robust.probability:.3f}; {r.seconds:.2f} s vs {tf:.2f} s")


if __name__ == "__main__":
    main()
