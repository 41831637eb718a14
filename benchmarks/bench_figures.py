"""Benchmark of the drawing step of ``robustjump reproduce``: every figure and the animation.

Runs the pipeline once on the paper scenario, then prints, measured in this run (median of
``--repeats`` runs each): the time of :func:`robustjump.report.write_outputs` (every figure,
the animation, the JSON files and the report), and of the animation alone.

Usage: ``python benchmarks/bench_figures.py [--repeats N] [--resolution N] [--dpi N]``
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

from robustjump.climbing.scenario import Scenario
from robustjump.pipeline import run_pipeline
from robustjump.plots.animation import write_jump_animation
from robustjump.plots.style import DPI
from robustjump.report import write_outputs


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--resolution", type=int, default=600)
    parser.add_argument("--dpi", type=float, default=DPI)
    args = parser.parse_args()
    result = run_pipeline(Scenario.paper(), preimage_resolution=args.resolution)
    assert result.views is not None
    views = result.views
    total, anim = [], []
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            write_outputs(result, tmp, dpi=args.dpi)
            total.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            write_jump_animation(Path(tmp) / "a.gif", views.jump, result.preimage.grid,
                                 curves=list(views.centre_curve), mp4=False)
            anim.append(time.perf_counter() - t0)
    print(f"write_outputs (every figure at {args.dpi:g} dpi, the animation, JSON, report): "
          f"median {statistics.median(total):.2f} s over {args.repeats} runs")
    print(f"  of which the animation ({len(views.jump.t)} frames): median "
          f"{statistics.median(anim):.2f} s")


if __name__ == "__main__":
    main()
