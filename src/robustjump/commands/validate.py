"""``robustjump validate``: Monte-Carlo success rates of planned swings, open and closed loop."""

from __future__ import annotations

import argparse
import dataclasses
import time
from pathlib import Path

from robustjump.climbing import budget
from robustjump.commands.common import (
    add_config_arg,
    config_path,
    load_scenario,
    note,
    output_folder,
    progress,
    progress_bar,
)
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
open loop, with a time-varying LQR along the plan and with receding-horizon re-synthesis
(MPC).  The report names the plan and controller to fly (best lower confidence bound at
validate.objective_jitter).  With --robust, a plan is first synthesised in the global mode
for every torque headroom and catch margin of [robustness], all are scored by their
closed-loop catch probability under the noise model (common random numbers) and the best
joins the validated plans as "robust" (robustness.json).  Writes validation.json, one
figure per question (fig10_success_vs_jitter, fig10b_controller_rate, fig10c_torque_noise,
fig10d_measurement_noise) and fig14_robustness.png.  Settings: the [validate] and
[robustness] sections of the scenario (--config, else the scenario stored with the
plans)."""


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
    p.add_argument("--robust", action="store_true",
                   help="synthesise a plan for every (headroom, margin) of [robustness], choose "
                        "by the closed-loop catch probability and validate it with the others")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the validation; returns the exit status."""
    # the Monte-Carlo engine and matplotlib load when the command runs, not for --help
    from robustjump.climbing.noiserobust import choose_robust_plan
    from robustjump.climbing.plans import load_plans
    from robustjump.climbing.robot import ClimbingRobot
    from robustjump.core.validation import count_points, validate_plans
    from robustjump.plots.robustness import save_robustness_figure
    from robustjump.plots.validation import save_validation_figures

    formats, dpi = figure_options(args)
    if args.samples is not None:
        checks.integer(args.samples, "--samples", 1)
    if args.seed is not None:
        checks.integer(args.seed, "--seed", 0, 2**64 - 1)
    if args.out is not None:
        output_folder(args.out)
    given = config_path(args, "the scenario stored with the plans")
    sources = [Path(p) for p in args.plans]
    for src in sources:
        if not src.exists():
            what = "folder" if not src.suffix else "file"
            raise ConfigError(
                f"--plans: {what} {str(src)!r} does not exist; run `robustjump reproduce "
                f"--out {src}` or `robustjump plan` first"
            )
    plan_set = load_plans(sources)
    if given is not None:
        scenario = load_scenario(args)
        if (scenario.robot, scenario.jump) != (plan_set.scenario.robot, plan_set.scenario.jump):
            note(args, "the robot or jump of --config differ from those the plans were made "
                 "for; validating on the --config model")
    else:
        scenario = plan_set.scenario
    settings = scenario.validate.with_overrides(args.samples, args.seed)
    robot = ClimbingRobot.from_scenario(scenario)
    first = sources[0]
    out_dir = output_folder(args.out if args.out else (first if first.is_dir() else first.parent))
    budget.check_scenario(scenario.replace(validate={"samples": settings.samples}),
                          planner=False, synthesis=False, non_convex=False, global_mode=False,
                          validate=True)

    t0 = time.perf_counter()
    plans = list(plan_set.plans)
    choice = None
    if args.robust:
        grid = scenario.robustness.grid()
        with progress_bar(args, len(grid) + 1, "robust", "step") as bar:
            def tell(text: str) -> None:
                if bar is None:
                    return
                if text.endswith("synthesis") or text.startswith("scoring"):
                    bar.update(1)
                bar.set_postfix_str(text)

            choice, candidates = choose_robust_plan(
                scenario.replace(validate={"samples": settings.samples, "seed": settings.seed}),
                progress=tell)
        best = candidates[choice.best.label]
        plans = [p for p in plans if p.label != "robust"]
        plans.append(dataclasses.replace(best, label="robust"))
    total = count_points(plans, settings)
    with progress(args, total, "validate", "point") as update:
        report = validate_plans(robot, plans, settings, progress=update)
    data = report.summary()
    data["robot"] = {f.name: getattr(robot, f.name) for f in dataclasses.fields(robot)
                     if not f.name.startswith("_")}
    choice_data = None if choice is None else choice.to_dict()
    with staged_output(out_dir, owner="validate") as stage:
        write_json(stage / "validation.json", data)
        figures = save_validation_figures(data, stage, formats, dpi)
        figures.append(save_robustness_figure(choice_data, data,
                                              stage / "fig14_robustness.png", formats, dpi))
        if choice_data is not None:
            write_json(stage / "robustness.json", choice_data)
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
    J = settings.objective_jitter
    print(f"under all the noise at J = {J:g} s (success, {100 * settings.confidence:g}% "
          "interval), by controller:")
    for pv in report.plans:
        i = next((k for k, j in enumerate(pv.jitter) if abs(j - J) <= 1e-12), None)
        if i is None:
            print(f"  {pv.plan.label:18s} not evaluable (J beyond the plan's start)")
            continue
        parts = [f"{c} {_pct(pv.noisy(c)[i])}" for c in pv.controllers()]
        print(f"  {pv.plan.label:18s} " + ", ".join(parts))
    rec = data["recommendation"]
    if rec is not None:
        print(f"fly: {rec['plan']} with {rec['controller']}: {100 * rec['success_rate']:.2f}% "
              f"[{100 * rec['ci_low']:.2f}, {100 * rec['ci_high']:.2f}] at J = {J:g} s "
              f"({rec['samples']} samples)")
    if choice is not None:
        b, cost = choice.best, choice.cost()
        print(f"robust: chose headroom {b.headroom:g} N m, margin {1000 * b.margin:g} mm: "
              f"window {b.window_duration:.2f} s (untightened {cost['reference_window']:.2f} s, "
              f"the margin and headroom cost {cost['window_cost']:.2f} s of window)")
    written = ["validation.json", *(f.name for f in figures)]
    if choice is not None:
        written.append("robustness.json")
    print(f"wrote {', '.join(written)} to {out_dir}")
    return 0


def _pct(e: object) -> str:
    from robustjump.core.stats import SuccessEstimate

    assert isinstance(e, SuccessEstimate)
    return f"{100 * e.rate:.2f}% [{100 * e.ci_low:.2f}, {100 * e.ci_high:.2f}]"
