"""``robustjump validate``: Monte-Carlo success rates of planned swings, open and closed loop."""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from pathlib import Path

from robustjump.commands.common import add_config_arg, load_scenario
from robustjump.commands.figopts import add_figure_args, figure_options
from robustjump.core import checks
from robustjump.core.io import staged_output, write_json
from robustjump.errors import ConfigError

DESCRIPTION = """\
For every plan of a reproduce run (DIR/summary.json), or of plan files written by
`robustjump plan` (.json or .csv), estimate by Monte Carlo the probability that the
catching end comes within epsilon of peg B when the detach instant jitters (uniform in +-J
about the middle of the plan's window), when a digital controller at f Hz commands the
detach (+-1/(2f)), and under torque noise, an initial-state error and measurement noise,
open loop and with a time-varying LQR along the plan.  Writes validation.json and one
figure per question: fig10_success_vs_jitter, fig10b_controller_rate, fig10c_torque_noise
and fig10d_measurement_noise.  Settings: the [validate] section of the scenario (--config,
else the scenario stored with the plans)."""


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``validate`` sub-command."""
    p = subparsers.add_parser(
        "validate",
        help="Monte-Carlo success rates of the plans, open and closed loop",
        description=DESCRIPTION,
    )
    add_config_arg(p)
    p.add_argument("--plans", metavar="PATH", nargs="+", default=["results"],
                   help="folder holding summary.json from `robustjump reproduce`, or one or "
                        "more plan files from `robustjump plan` (default: results)")
    p.add_argument("--out", metavar="DIR", default=None,
                   help="output folder (default: the plans folder, or that of the first "
                        "plan file)")
    p.add_argument("--samples", type=int, default=None,
                   help="Monte-Carlo samples per point (default: validate.samples)")
    p.add_argument("--seed", type=int, default=None,
                   help="root random seed (default: validate.seed)")
    add_figure_args(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the validation; returns the exit status."""
    # tqdm, the Monte-Carlo engine and matplotlib load when the command runs, not for --help
    from tqdm import tqdm

    from robustjump.climbing.plans import load_plans
    from robustjump.climbing.robot import ClimbingRobot
    from robustjump.core.validation import count_points, validate_plans
    from robustjump.plots.validation import save_validation_figures

    formats, dpi = figure_options(args)
    if args.samples is not None:
        checks.integer(args.samples, "--samples", 1)
    if args.seed is not None:
        checks.integer(args.seed, "--seed", 0)
    sources = [Path(p) for p in args.plans]
    for src in sources:
        if not src.exists():
            what = "folder" if not src.suffix else "file"
            raise ConfigError(
                f"--plans: {what} {str(src)!r} does not exist; run `robustjump reproduce "
                f"--out {src}` or `robustjump plan` first"
            )
    plan_set = load_plans(sources)
    if args.config:
        scenario = load_scenario(args)
        if (scenario.robot, scenario.jump) != (plan_set.scenario.robot, plan_set.scenario.jump):
            print("robustjump validate: note: the robot or jump of --config differ from those "
                  "the plans were made for; validating on the --config model", file=sys.stderr)
    else:
        scenario = plan_set.scenario
    settings = scenario.validate.with_overrides(args.samples, args.seed)
    robot = ClimbingRobot.from_scenario(scenario)
    first = sources[0]
    out_dir = Path(args.out) if args.out else (first if first.is_dir() else first.parent)

    t0 = time.perf_counter()
    total = count_points(plan_set.plans, settings)
    with tqdm(total=total, desc="validate", unit="point", file=sys.stderr,
              mininterval=0.5) as bar:
        report = validate_plans(robot, plan_set.plans, settings, progress=bar.update)
    data = report.summary()
    data["robot"] = {f.name: getattr(robot, f.name) for f in dataclasses.fields(robot)
                     if not f.name.startswith("_")}
    with staged_output(out_dir) as stage:
        write_json(stage / "validation.json", data)
        figures = save_validation_figures(data, stage, formats, dpi)
    elapsed = time.perf_counter() - t0

    print(f"validated {len(report.plans)} plans, {settings.samples} samples per point, "
          f"seed {settings.seed}, in {elapsed:.1f} s")
    for pv in report.plans:
        d = pv.summary_entry()
        below = d["jitter_below_99"]
        below_txt = "never below 99%" if below is None else f"below 99% from J = {below:g} s"
        nj = d["torque_noise"]["jitter"]
        o = d["noisy_jitter"]["open_loop"]["success_rate"]
        c = d["noisy_jitter"]["closed_loop"]["success_rate"]
        try:
            i = d["jitter"].index(nj)
            noisy = f"; noisy at J = {nj:g} s: open {100 * o[i]:.2f}%, closed {100 * c[i]:.2f}%"
        except ValueError:
            noisy = ""
        upto = f"J evaluated up to {max(d['jitter']):g} s" if d["jitter"] else "no J evaluable"
        print(f"  {pv.plan.label:18s} half window {d['half_window']:.3f} s, "
              f"{upto}: {below_txt}{noisy}")
    print(f"wrote {out_dir / 'validation.json'} and {', '.join(f.name for f in figures)} to "
          f"{out_dir}")
    return 0
