"""``robustjump reproduce``: the whole method, every figure, summary.json and report.md."""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from robustjump.climbing import budget
from robustjump.commands.common import (
    add_config_arg,
    load_scenario,
    output_folder,
    step_reporter,
)
from robustjump.commands.figopts import add_figure_args, figure_options
from robustjump.core import checks
from robustjump.core.io import staged_output, write_json


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``reproduce`` sub-command."""
    p = sub.add_parser(
        "reproduce",
        help="run the whole method and write Figs. 3-9, 11, 12, summary.json and report.md",
        description="Run the whole method on the scenario (the embedded paper scenario by "
        "default): goal preimage, swing planner, convex subset, most-robust, most-precise and "
        "non-convex synthesis, and the most robust jump anywhere in the preimage (global "
        "mode), each checked on the nonlinear model. Files are written to a "
        "temporary folder and moved into DIR only when every step succeeded.",
    )
    add_config_arg(p)
    p.add_argument("--out", metavar="DIR", default="results", help="output folder (results)")
    p.add_argument("--seed", type=int, default=None,
                   help="seed of the swing planner (default: planner.seed of the scenario)")
    p.add_argument("--resolution", type=int, default=600, metavar="N",
                   help="grid points per axis of Figure 3 (600)")
    p.add_argument("--no-non-convex", action="store_true",
                   help="skip the non-convex synthesis and Fig. 11")
    p.add_argument("--no-global", action="store_true",
                   help="skip the most robust jump anywhere (global mode) and Fig. 12")
    p.add_argument("--planner-time", type=float, default=None, metavar="S",
                   help="time budget of each randomized swing search, s "
                        "(default: planner.time_limit)")
    p.add_argument("--headroom", type=float, default=None, metavar="H",
                   help="torque headroom every plan keeps, N m (default: synthesis.headroom)")
    p.add_argument("--margin", type=float, default=None, metavar="MU",
                   help="catch margin every window keeps, m (default: synthesis.margin)")
    p.add_argument("--quiet", action="store_true",
                   help="no progress display and no notes on stderr")
    add_figure_args(p)
    p.add_argument("--system", choices=("climbing", "throw"), default=None,
                   help="the system (default: the scenario's system key, else climbing); "
                        "throw runs the throwing arm (robustjump.throwing)")
    p.set_defaults(func=run)


def _record_run(path: Path, args: argparse.Namespace) -> None:
    """Add the options that are not scenario keys to summary.json (``run``)."""
    data = json.loads(path.read_text("utf-8"))
    data["run"] = {"command": "reproduce", "resolution": int(args.resolution),
                   "non_convex": not args.no_non_convex, "global_mode": not args.no_global}
    write_json(path, data)


def run(args: argparse.Namespace) -> int:
    """Run the pipeline and write its files."""
    from robustjump.commands import reproduce_throw

    if reproduce_throw.chosen_system(args) == "throw":  # it refuses the climber's options
        return reproduce_throw.run(args)
    checks.integer(args.resolution, "--resolution", 10)
    formats, dpi = figure_options(args)
    out = output_folder(args.out)
    scenario = load_scenario(args)
    # every override is written into the scenario, so summary.json records what ran
    if args.planner_time is not None:
        checks.positive(args.planner_time, "--planner-time")
        scenario = scenario.replace(planner={"time_limit": float(args.planner_time)})
    if args.seed is not None:
        scenario = scenario.replace(planner={"seed": args.seed})
    tighten = {k: checks.non_negative(v, f"--{k}")
               for k, v in (("headroom", args.headroom), ("margin", args.margin))
               if v is not None}
    if tighten:
        scenario = scenario.replace(synthesis=tighten)
    budget.check_scenario(scenario, preimage_resolution=args.resolution,
                          non_convex=not args.no_non_convex, global_mode=not args.no_global)
    # the pipeline loads the solvers and numba: imported once the input is checked
    from robustjump.pipeline import STEPS, PipelineError, run_pipeline

    t0 = time.perf_counter()
    result = run_pipeline(scenario, report=step_reporter(args),
                          preimage_resolution=args.resolution,
                          non_convex=not args.no_non_convex,
                          global_mode=not args.no_global)
    # the report loads matplotlib (about a second): imported once there is a result to write
    from robustjump.report import is_paper_scenario, write_outputs

    with staged_output(out, owner="reproduce", supersedes=None) as stage:
        try:
            write_outputs(result, stage, formats=formats, dpi=dpi)
            _record_run(stage / "summary.json", args)
        except Exception as err:  # noqa: BLE001 - every failure names its step
            raise PipelineError(STEPS[-1], err) from err
    tr = result.metrics
    t_arb = tr["arbitrary"].time_in_preimage_nonlinear
    full = tr["most_robust_full"]
    t_mr = full.time_in_preimage_nonlinear
    print(f"wrote {args.out}/ in {time.perf_counter() - t0:.1f} s")
    paper = "; paper: 0.1 s vs 0.26 s" if is_paper_scenario(scenario) else ""
    print(f"  time in the goal preimage: arbitrary {t_arb:.4f} s, most robust {t_mr:.4f} s "
          f"(x{t_mr / t_arb if t_arb > 0 else float('inf'):.2f}{paper})")
    lin, non = full.time_in_subset_linear, full.time_in_subset_nonlinear
    if non + 1e-9 < lin:
        print(f"  NOTE: the nonlinear window falls short of the linear one: {non:.4f} s in the "
              f"convex subset against {lin:.4f} s on the linear model")
    if result.non_convex is not None:
        t_nc = tr["non_convex"].time_in_preimage_nonlinear
        nc = result.non_convex.summary_entry()
        print(f"  non-convex synthesis: {nc['window_steps']} steps, {t_nc:.4f} s in the goal "
              f"preimage; grid bound {nc['viability_bound_steps']} steps "
              f"(achieved/bound {nc['achieved_over_bound']:.3f})")
    if result.global_jump is not None:
        t_g = tr["global_full"].time_in_preimage_nonlinear
        g = result.global_jump.summary_entry()
        b = result.global_jump.bound_entry()
        ratio = g["achieved_over_bound"]
        print(f"  global mode: {g['window_steps']} steps, {t_g:.4f} s in the goal preimage "
              f"with the full swing from the start state; grid bound {b['steps']} steps "
              f"anywhere in the band (achieved/bound "
              f"{'n/a' if ratio is None else format(ratio, '.3f')})")
        skipped = result.global_jump.window.skipped_refinement
        if skipped is not None:
            print(f"  NOTE: the global bound was not refined ({skipped}); the coarser bound "
                  "stands")
    for failure in result.failures:
        print(f"  NOTE: {failure}; the run went on without it")
    return 0
