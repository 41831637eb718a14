"""Benchmark of the drawing step: every figure and the animation, old code against new.

Two worker processes, one on this tree and one on an older commit of the repository
(extracted with ``git archive``), each run the pipeline once and then draw all of its
outputs whenever asked; the runs alternate old, new, old, new, ... so that both see the
same load.  Printed: each time, and the medians.

* ``--system climbing`` (default): :func:`robustjump.report.write_outputs` of
  ``robustjump reproduce`` (every figure, ``jump.gif``, the JSON files, the report); the old
  code is the commit before the figures took the common style (``7eaf220^``).
* ``--system throw``: :func:`robustjump.throwreport.write_throw_outputs` of
  ``robustjump reproduce --system throw``; the old code is the commit before the throw
  figures took the common style (``484932e^``).

Usage: ``python benchmarks/bench_figures.py [--system climbing|throw] [--old REV]
[--repeats N] [--resolution N]``
"""

from __future__ import annotations

import argparse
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
    """Run the pipeline once, then draw everything at each line read from stdin."""
    if system == "throw":
        from robustjump.throwing.pipeline import run_throw
        from robustjump.throwing.scenario import ThrowScenario
        from robustjump.throwreport import write_throw_outputs

        run = run_throw(ThrowScenario.embedded())

        def draw(out: str) -> None:
            write_throw_outputs(run, Path(out))
    else:
        from robustjump.climbing.scenario import Scenario
        from robustjump.pipeline import run_pipeline
        from robustjump.report import write_outputs

        result = run_pipeline(Scenario.paper(), preimage_resolution=resolution)

        def draw(out: str) -> None:
            write_outputs(result, out)

    print("ready", flush=True)
    for _ in sys.stdin:
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            draw(tmp)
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


def _time(proc: subprocess.Popen[str]) -> float:
    assert proc.stdin is not None and proc.stdout is not None
    proc.stdin.write("go\n")
    proc.stdin.flush()
    return float(proc.stdout.readline())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--system", choices=("climbing", "throw"), default="climbing")
    parser.add_argument("--old", default=None, help="commit of the old code")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--resolution", type=int, default=600)
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        worker(args.system, args.resolution)
        return
    rev = args.old or OLD[args.system]
    times: dict[str, list[float]] = {"old": [], "new": []}
    with tempfile.TemporaryDirectory() as tmp:
        procs = {"old": _start(_extract(rev, Path(tmp)), args.system, args.resolution),
                 "new": _start(ROOT / "src", args.system, args.resolution)}
        try:
            _time(procs["old"]), _time(procs["new"])  # first drawing: fonts, caches
            for _ in range(args.repeats):
                for name in ("old", "new"):
                    times[name].append(_time(procs[name]))
                    print(f"{name}: {times[name][-1]:.2f} s", flush=True)
        finally:
            for p in procs.values():
                assert p.stdin is not None
                p.stdin.close()
                p.wait()
    old, new = (statistics.median(times[k]) for k in ("old", "new"))
    print(f"{args.system}: drawing every output, old code ({rev}) median {old:.2f} s, new "
          f"median {new:.2f} s, new / old = {new / old:.2f} ({args.repeats} runs each, "
          "alternated)")


if __name__ == "__main__":
    main()
