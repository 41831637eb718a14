"""``robustjump preimage``: the exact goal preimage over the scenario's window (Figure 3)."""

from __future__ import annotations

import argparse
import time

from robustjump.climbing import budget
from robustjump.climbing.robot import ClimbingRobot
from robustjump.commands.common import (
    add_config_arg,
    load_resolved_scenario,
    note,
    output_folder,
    progress,
)
from robustjump.commands.figopts import add_figure_args, figure_options
from robustjump.core import checks
from robustjump.core.io import staged_output
from robustjump.errors import ConfigError

DESCRIPTION = """\
Compute the exact catch distance (minimum over the whole flight of the distance between the
catching end and peg B) on an N x N grid of detach states over the scenario's [preimage]
window, and write DIR/preimage.npz (arrays theta0 (n,), thetadot0 (m,), distance (n, m),
catch_time (n, m), inside (n, m), catch_radius) and DIR/fig3_preimage.png (the preimage
shaded, its epsilon = 0 centre curve traced so that thin fast-spinning bands stay continuous,
and the nominal detach state marked)."""

#: Grids with more states than this show a progress bar.
_BAR_THRESHOLD = 200_000


def _resolution(text: str) -> int:
    try:
        value: object = int(text)
    except ValueError:
        value = text
    try:
        return checks.integer(value, "N", 2)
    except ConfigError as err:
        raise argparse.ArgumentTypeError(str(err)) from None


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``preimage`` sub-command."""
    p = subparsers.add_parser(
        "preimage",
        help="exact goal preimage on a grid of detach states (Figure 3)",
        description=DESCRIPTION,
    )
    add_config_arg(p)
    p.add_argument("--out", metavar="DIR", default="results",
                   help="output folder (default: results)")
    p.add_argument("--resolution", metavar="N", type=_resolution, default=1000,
                   help="grid points per axis (default: 1000)")
    p.add_argument("--no-nominal", action="store_true",
                   help="do not resolve, check or mark the nominal detach state")
    add_figure_args(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Compute the grid, write the files, print a summary; returns the exit status."""
    # numba and matplotlib load when the command runs, not for --help
    from robustjump.climbing.preimage import (
        centre_curve,
        check_reachable,
        compute_preimage_grid,
        nominal_state,
    )
    from robustjump.plots.preimage import figure_preimage
    from robustjump.plots.style import save_figure

    formats, dpi = figure_options(args)
    out_dir = output_folder(args.out)
    scenario = load_resolved_scenario(args)
    budget.check_preimage(scenario, args.resolution)
    robot = ClimbingRobot.from_scenario(scenario)
    win = scenario.preimage

    t0 = time.perf_counter()
    check_reachable(robot, win.theta0_range, win.thetadot0_range)
    nominal = None if args.no_nominal else nominal_state(scenario)
    n = args.resolution
    t_grid = time.perf_counter()
    with progress(args, n * n, "preimage", "state", threshold=_BAR_THRESHOLD) as update:
        grid = compute_preimage_grid(robot, win.theta0_range, win.thetadot0_range, (n, n),
                                     progress=update)
    t_grid = time.perf_counter() - t_grid
    curves = centre_curve(robot, win.theta0_range, win.thetadot0_range)

    with staged_output(out_dir, owner="preimage") as stage:
        grid.save(stage / "preimage.npz")
        fig = figure_preimage(grid, nominal=nominal, curves=curves, peg=robot.peg_offset,
                              catch_end=robot.catch_end)
        save_figure(fig, stage / "fig3_preimage.png", formats, dpi)
    total = time.perf_counter() - t0
    print(f"wrote {out_dir / 'preimage.npz'} ({n} x {n} states) and "
          f"{out_dir / 'fig3_preimage.png'}"
          + (f" ({', '.join(formats)})" if formats != ("png",) else ""))
    print(f"inside the preimage: {100.0 * grid.fraction_inside:.3f} % of the window; "
          f"centre curve: {len(curves)} polylines")
    if nominal is not None:
        print(f"nominal detach state: theta0 = {nominal[0]:.6f} rad, "
              f"thetadot0 = {nominal[1]:.6f} rad/s")
    if grid.fraction_inside == 0.0:
        note(args, "no state of the grid is inside the goal preimage (the window of "
             "[preimage] misses it, or the grid is too coarse)")
    if nominal is not None and not (win.theta0_range[0] <= nominal[0] <= win.theta0_range[1]
                                    and win.thetadot0_range[0] <= nominal[1]
                                    <= win.thetadot0_range[1]):
        note(args, f"the nominal detach state ({nominal[0]:.4f}, {nominal[1]:.4f}) lies outside "
             "the window of [preimage] (theta0_range, thetadot0_range)")
    print(f"grid {t_grid:.2f} s ({n * n / max(t_grid, 1e-9) / 1e6:.2f} M states/s), "
          f"total {total:.2f} s")
    return 0
