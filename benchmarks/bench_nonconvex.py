"""Benchmark of the non-convex synthesis against the convex plan and the grid upper bound.

On the embedded scenario (or ``--config``) and optionally on variants, measures in one run:

* the paper's method, the baseline: the certified convex subset and its most-robust plan on
  the linearised model (:func:`robustjump.core.subset.convex_subset`), with the time that plan
  stays in the true preimage on the nonlinear model;
* the non-convex SCP started from it (:func:`robustjump.core.scp.non_convex_most_robust`,
  through :func:`robustjump.climbing.nonconvex.non_convex_window`):
  window, verified time in the true preimage, wall time;
* the grid upper bound (:func:`robustjump.core.viability.viability_bound`, through
  :func:`robustjump.climbing.nonconvex.grid_bound`) at the configured
  resolution and at twice it (convergence), wall time;

and prints the ratios SCP / convex and SCP / bound.

Usage::

    python benchmarks/bench_nonconvex.py [--config FILE] [--variants]
"""

from __future__ import annotations

import argparse
import time

from robustjump.climbing.nonconvex import grid_bound, non_convex_window
from robustjump.climbing.preimage import nominal_state
from robustjump.climbing.robot import ClimbingRobot
from robustjump.climbing.scenario import Scenario
from robustjump.core.subset import convex_subset, robust_window

VARIANTS = {
    "gravity 1.7": {"robot": {"gravity": 1.7}},
    "peg (2.2, -1.8)": {"jump": {"peg_offset": [2.2, -1.8]}},
    "torque limit 2": {"robot": {"torque_limit": 2.0}},
}


def measure(name: str, scenario: Scenario) -> None:
    dt = scenario.synthesis.dt
    t0 = time.perf_counter()
    robot, nominal = ClimbingRobot.from_scenario(scenario), nominal_state(scenario)
    max_steps = scenario.synthesis.max_steps
    subset = convex_subset(robot, nominal, scenario.region.half_widths, scenario.region, dt,
                           max_steps)
    steps, init = robust_window(robot, subset.polytope, nominal, dt, max_steps)
    t_convex = time.perf_counter() - t0
    t0 = time.perf_counter()
    res = non_convex_window(scenario, init)
    t_scp = time.perf_counter() - t0
    t0 = time.perf_counter()
    bound = grid_bound(scenario)
    t_bound = time.perf_counter() - t0
    n_th, n_om = bound.resolution
    t0 = time.perf_counter()
    fine = grid_bound(scenario, resolution=(2 * n_th, 2 * n_om))
    t_fine = time.perf_counter() - t0

    print(f"== {name}")
    print(
        f"  convex (baseline): {steps} steps = {steps * dt:.3f} s window; "
        f"{res.init_time_in_preimage:.4f} s in the true preimage (nonlinear); "
        f"{t_convex:.2f} s to build and certify"
    )
    print(
        f"  non-convex SCP:    {res.window_steps} steps = {res.window_s:.3f} s window; "
        f"{res.time_in_preimage:.4f} s in the true preimage (nonlinear, DOP853); "
        f"{t_scp:.2f} s ({len(res.iterations)} SCP iterations, "
        f"{len(res.lengths)} lengths tried)"
    )
    print(
        f"  grid bound:        {bound.bound_steps} steps = {bound.bound_s:.3f} s at "
        f"{n_th} x {n_om} cells ({t_bound:.2f} s); {fine.bound_steps} steps at "
        f"{2 * n_th} x {2 * n_om} ({t_fine:.2f} s)"
    )
    ratio_convex = res.window_steps / steps if steps else float("inf")
    print(
        f"  ratios: SCP / convex window = {ratio_convex:.2f}, SCP / convex time in preimage "
        f"= {res.ratio_to_init:.2f}, SCP / bound = {res.window_steps / bound.bound_steps:.3f}"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default=None, help="scenario TOML (default: the paper's)")
    parser.add_argument("--variants", action="store_true", help="also run three variants")
    args = parser.parse_args()
    base = Scenario.from_toml(args.config) if args.config else Scenario.paper()
    measure("embedded scenario" if args.config is None else args.config, base)
    if args.variants:
        for name, change in VARIANTS.items():
            measure(name, base.replace(**change))


if __name__ == "__main__":
    main()
