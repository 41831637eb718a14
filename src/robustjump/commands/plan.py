"""``robustjump plan``: the randomized "arbitrary" swing to the nominal state (Figure 4)."""

from __future__ import annotations

import argparse
import dataclasses

from robustjump.climbing import budget
from robustjump.climbing.robot import ClimbingRobot
from robustjump.commands.common import add_config_arg, load_resolved_scenario, output_folder
from robustjump.commands.figopts import add_figure_args, figure_options
from robustjump.core import checks
from robustjump.core.io import staged_output


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``plan`` sub-command."""
    p = subparsers.add_parser(
        "plan",
        help="plan a swing to the nominal detach state (randomized planner, Fig. 4)",
        description="Decide whether the nominal detach state can be reached from the start "
        "state, plan a swing to it with OMPL's control planners (the reachability witness when "
        "they find none), steer it onto the nominal state exactly, measure how long it stays "
        "in the goal preimage and write DIR/arbitrary.json, DIR/arbitrary.csv and "
        "DIR/fig4_arbitrary.png (and DIR/fig13_torque.png, its torque against time).",
    )
    add_config_arg(p)
    p.add_argument("--seed", type=int, default=None, help="planner seed (default: planner.seed)")
    p.add_argument(
        "--algorithm",
        choices=["RRT", "KPIECE1", "SST"],
        default=None,
        help="OMPL planner (default: planner.algorithm)",
    )
    p.add_argument(
        "--planner-time",
        "--time-limit",
        dest="time_limit",
        type=float,
        default=None,
        metavar="S",
        help="wall-time budget of the randomized search, s (default: planner.time_limit)",
    )
    p.add_argument(
        "--out", default="results", metavar="DIR", help="output folder (default: results)"
    )
    add_figure_args(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Plan, measure, write the files and print a summary."""
    if args.time_limit is not None:
        checks.positive(args.time_limit, "--planner-time")
    if args.seed is not None:
        checks.integer(args.seed, "--seed", 0, 2**32 - 2)
    formats, dpi = figure_options(args)
    out = output_folder(args.out)
    scenario = load_resolved_scenario(args)
    budget.check_scenario(scenario, synthesis=False, non_convex=False, global_mode=False)
    # the planner loads ompl and the integrators: imported once the input is checked
    from robustjump.climbing.noiserobust import synthesis_scenario
    from robustjump.climbing.planner import plan_swing
    from robustjump.core.timing import time_in_goal
    from robustjump.plots.style import save_figure
    from robustjump.plots.swing import figure_arbitrary
    from robustjump.plots.torque import figure_torques
    from robustjump.views import swing_view

    # the overrides go into the scenario, so the recorded scenario is the one that ran
    overrides = {k: v for k, v in (("seed", args.seed), ("algorithm", args.algorithm),
                                   ("time_limit", args.time_limit)) if v is not None}
    if overrides:
        scenario = scenario.replace(planner=overrides)
    robot = ClimbingRobot.from_scenario(scenario)
    # the swing keeps synthesis.headroom of torque, as every plan of reproduce does
    result = plan_swing(synthesis_scenario(scenario))
    stay = time_in_goal(robot, result.trajectory)
    traj = dataclasses.replace(
        result.trajectory,
        metadata={
            **result.trajectory.metadata,
            "plan": result.summary(),
            "time_in_preimage": stay.to_dict(),
            "scenario": scenario.to_dict(),
        },
    )
    view = swing_view(robot, traj, stay=stay)
    with staged_output(out, owner="plan") as stage:
        traj.save(stage / "arbitrary.json")
        traj.save(stage / "arbitrary.csv")
        save_figure(figure_arbitrary(view), stage / "fig4_arbitrary.png", formats, dpi)
        save_figure(figure_torques({"arbitrary": traj}, lower=-robot.torque_limit,
                                   upper=robot.torque_limit), stage / "fig13_torque.png",
                    formats, dpi)
    xd = traj.detach_state
    how = (
        "the randomized search found no path; this is the reachability witness, steered"
        if result.source == "witness" else ""
    )
    turns = f", after {abs(result.turns)} turn(s) over the top" if result.turns else ""
    print(
        f"Planned the arbitrary swing with {result.algorithm} (seed {result.seed}) in "
        f"{result.planning_time:.3f} s of search ({result.total_time:.3f} s in all): "
        f"{traj.detach_index} steps of {traj.dt:g} s ({traj.detach_time:.2f} s) from "
        f"({traj.start[0]:.4f}, {traj.start[1]:.4f}) to the nominal detach state "
        f"({xd[0]:.4f}, {xd[1]:.4f}){turns}{f' ({how})' if how else ''}, arrival error "
        f"{result.arrival_error:.1e} after "
        f"{result.steering_iterations} steering iterations on the last "
        f"{result.steered_steps} torques, |torque| <= {result.max_abs_torque:.3f} of "
        f"{result.torque_limit:g} N m.  It stays in the goal preimage for "
        f"{stay.duration:.4f} s ({stay.t_enter:+.4f} s to {stay.t_exit:+.4f} s about the "
        f"detach instant{', cut short by the trajectory end' if stay.truncated else ''}).  "
        f"Wrote arbitrary.json, arbitrary.csv, fig4_arbitrary and fig13_torque "
        f"({', '.join(formats)}) to {args.out}."
    )
    return 0
