"""Benchmark of the drawing step: every figure and the animation, old code against new.

Two worker processes, one on this tree and one on an older commit of the repository
(extracted with ``git archive``), each run the pipeline once and then draw all of its
outputs whenever asked; the runs alternate old, new, old, new, ... so that both see the
same load.  The new code draws with each number of processes of ``--drawing-workers``
(the ``workers`` of the drawing functions, :func:`robustjump.plots.batch.run_jobs`; 1: every
figure in turn in one process, as the old code does), in the same alternation.  Printed:
each time, the medians, and new / old for each number of processes.

* ``--system climbing`` (default): :func:`robustjump.report.write_outputs` of
  ``robustjump reproduce`` (every figure, ``jump.gif``, the JSON files, the report); the old
  code is the commit before the figures took the common style (``7eaf220^``).
* ``--system throw``: :func:`robustjump.throwreport.write_throw_outputs` of
  ``robustjump reproduce --system throw``; the old code is the commit before the throw
  figures took the common style (``484932e^``).

Usage: ``python benchmarks/bench_figures.py [--system climbing|throw] [--old REV]
[--repeats N] [--resolution N] [--drawing-workers N [N ...]]`` (default ``1 2``)
"""

from __future__ import annotations

import argparse
import inspect
import os
import statistics
import subprocess
import sys
import tarfile
import tempfile
import time
from io import BytesIO
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OLD = {"climbing": "7eaf220^", "throw": "484932e^"}


def worker(system: str, resolution: int) -> None:
    """Run the pipeline once, then draw everything at each line read from stdin.

    Each line holds the number of drawing processes (ignored by code that has no such
    parameter: the old code draws in one process).
    """
    if system == "throw":
        from robustjump.throwing.pipeline import run_throw
        from robustjump.throwing.scenario import ThrowScenario
        from robustjump.throwreport import write_throw_outputs as write

        run: object = run_throw(ThrowScenario.embedded())
    else:
        from robustjump.climbing.scenario import Scenario
        from robustjump.pipeline import run_pipeline
        from robustjump.report import write_outputs as write

        run = run_pipeline(Scenario.paper(), preimage_resolution=resolution)
    takes_workers = "workers" in inspect.signature(write).parameters

    print("ready", flush=True)
    for line in sys.stdin:
        kwargs = {"workers": int(line)} if takes_workers else {}
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            write(run, Path(tmp), **kwargs)
            print(f"{time.perf_counter() - t0:.4f}", flush=True)


def _extract(rev: str, into: Path) -> Path:
    data = subprocess.run(["git", "-C", str(ROOT), "archive", rev, "src"], check=True,
                          capture_output=True).stdout
    with tarfile.open(fileobj=BytesIO(data)) as tar:
        tar.extractall(into, filter="data")
    return into / "src"


def _start(src: Path, system: str, resolution: int) -> subprocess.Popen[str]:
    env = {**os.environ, "PYTHONPATH": str(src), "OPENBLAS_NUM_THREADS": "1"}
    proc = subprocess.Popen([sys.executable, __file__, "--worker", "--system", system,
                             "--resolution", str(resolution)], stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, text=True, env=env)
    assert proc.stdout is not None
    line = proc.stdout.readline().strip()
    if line != "ready":
        raise RuntimeError(f"the worker on {src} did not start (got {line!r})")
    return proc


def _time(proc: subprocess.Popen[str], workers: int = 1) -> float:
    assert proc.stdin is not None and proc.stdout is not None
    proc.stdin.write(f"{workers}\n")
    proc.stdin.flush()
    return float(proc.stdout.readline())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--system", choices=("climbing", "throw"), default="climbing")
    parser.add_argument("--old", default=None, help="commit of the old code")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--resolution", type=int, default=600)
    parser.add_argument("--drawing-workers", type=int, nargs="+", default=[1, 2],
                        metavar="N", help="processes the new code draws with (default 1 2)")
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        worker(args.system, args.resolution)
        return
    rev = args.old or OLD[args.system]
    counts = list(dict.fromkeys(max(1, n) for n in args.drawing_workers))
    runs = ["old", *(f"new, {n} worker{'s' if n > 1 else ''}" for n in counts)]
    workers = dict(zip(runs, [1, *counts], strict=True))
    times: dict[str, list[float]] = {name: [] for name in runs}
    with tempfile.TemporaryDirectory() as tmp:
        procs = {"old": _start(_extract(rev, Path(tmp)), args.system, args.resolution),
                 "new": _start(ROOT / "src", args.system, args.resolution)}
        try:
            _time(procs["old"]), _time(procs["new"])  # first drawing: fonts, caches
            for _ in range(args.repeats):
                for name in runs:
                    proc = procs["old" if name == "old" else "new"]
                    times[name].append(_time(proc, workers[name]))
                    print(f"{name}: {times[name][-1]:.2f} s", flush=True)
        finally:
            for p in procs.values():
                assert p.stdin is not None
                p.stdin.close()
                p.wait()
    old = statistics.median(times["old"])
    print(f"{args.system}: drawing every output, old code ({rev}) median {old:.2f} s "
          f"({args.repeats} runs each, alternated)")
    for name in runs[1:]:
        new = statistics.median(times[name])
        print(f"  {name}: median {new:.2f} s, new / old = {new / old:.2f}")


if __name__ == "__main__":
    main()
