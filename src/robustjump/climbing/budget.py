"""Estimates of the memory and time a scenario's sizes ask for, checked before any work.

Each size of a :class:`~robustjump.climbing.scenario.Scenario` that a command uses (the
preimage grid, the synthesis window, the planner's horizon and reachability grid, the
region grid, the viability grids, the check resolution, the Monte-Carlo samples) is turned
into an order-of-magnitude estimate of its memory and time and checked against the limits
of :mod:`robustjump.core.limits`; the error names the key.  The estimates are deliberately
generous upper bounds: they refuse absurd inputs at once, not realistic ones.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from robustjump.climbing.catch import EVAL_SECONDS, STATE_EVALS, catch_work
from robustjump.climbing.robot import ClimbingRobot
from robustjump.climbing.scenario import Scenario
from robustjump.core import checks, limits
from robustjump.errors import ResourceLimitError

__all__ = ["check_scenario", "check_preimage"]

#: Bytes per state of a preimage grid (distance, time, inside, the two axes and scratch).
_GRID_BYTES = 64
#: Bytes and seconds per step of a planned, extended or checked trajectory.
_STEP_BYTES = 256
_STEP_S = 2e-4
#: Bytes per cell of a viability grid and seconds per cell and step of the reachability grid.
_CELL_BYTES = 48
_CELL_S = 2e-7
#: Bytes per cell of a refined global grid (its depth grid and summed-area table).
_FINE_BYTES = 16
#: Seconds of one direct search from one start (an SLSQP solve over at most 20 steps).
_DIRECT_S = 0.5
#: Seconds per Monte-Carlo sample and step.
_SAMPLE_STEP_S = 2e-7


def check_preimage(scenario: Any, resolution: int, key: str = "--resolution") -> None:
    """Refuse a preimage grid of ``resolution`` x ``resolution`` states over the window that
    needs more memory or time than the limits (or a window whose fastest flights the catch
    test cannot afford, e.g. a vanishing gravity)."""
    checks.instance(scenario, "scenario", Scenario)
    states = float(checks.integer(resolution, key, 2)) ** 2
    limits.require(key, count=states, nbytes=states * _GRID_BYTES)
    p = scenario.preimage
    th = np.linspace(float(p.theta0_range[0]), float(p.theta0_range[1]), 17)
    w = np.linspace(float(p.thetadot0_range[0]), float(p.thetadot0_range[1]), 33)
    TH, W = np.meshgrid(th, w, indexing="ij")
    work = catch_work(ClimbingRobot.from_scenario(scenario), TH, W)
    per = float(np.max(work))
    where = (f"preimage.thetadot0_range = {list(p.thetadot0_range)} with robot.gravity = "
             f"{scenario.robot.gravity:g}")
    if not per <= STATE_EVALS:
        raise ResourceLimitError(
            f"{where}: the catch test of the fastest or longest flights needs about "
            f"{per:.3g} evaluations per detach state, over the limit of {STATE_EVALS:.3g}",
            "preimage.thetadot0_range", per, STATE_EVALS)
    limits.require(f"{key} over {where}", seconds=states * float(np.mean(work)) * EVAL_SECONDS)


def check_scenario(
    scenario: Any, *, preimage_resolution: int | None = None, planner: bool = True,
    synthesis: bool = True, non_convex: bool = True, global_mode: bool = True,
    validate: bool = False,
) -> None:
    """Refuse a scenario whose sizes ask for more memory or time than the limits.

    Parameters
    ----------
    scenario : Scenario
    preimage_resolution : int, optional
        Grid points per axis of the preimage grid the command computes.
    planner, synthesis, non_convex, global_mode, validate : bool
        The parts the command runs.

    Raises
    ------
    ResourceLimitError
        Naming the key, the estimate and the limit.
    """
    checks.instance(scenario, "scenario", Scenario)
    planner, synthesis = checks.flag(planner, "planner"), checks.flag(synthesis, "synthesis")
    non_convex = checks.flag(non_convex, "non_convex")
    global_mode = checks.flag(global_mode, "global_mode")
    validate = checks.flag(validate, "validate")
    dt = float(scenario.synthesis.dt)
    if preimage_resolution is not None:
        check_preimage(scenario, preimage_resolution)
    steps = float(scenario.synthesis.max_window) / dt
    limits.require("synthesis.max_window / synthesis.dt", count=steps,
                   nbytes=steps * _STEP_BYTES, seconds=steps * _STEP_S)
    if planner or synthesis:
        pl = scenario.planner
        horizon = float(pl.max_duration) / dt
        limits.require("planner.max_duration / synthesis.dt", count=horizon,
                       nbytes=horizon * _STEP_BYTES, seconds=horizon * _STEP_S)
        cells = float(pl.reach_grid[0]) * float(pl.reach_grid[1])
        limits.require("planner.reach_grid", count=cells, nbytes=cells * _CELL_BYTES,
                       seconds=cells * _CELL_S * min(horizon, 1e4))
        limits.require("planner.time_limit", seconds=float(pl.time_limit))
        limits.require("planner.steer_steps", count=float(pl.steer_steps),
                       seconds=float(pl.steer_steps) * _STEP_S * 10)
    if synthesis:
        rg = scenario.region
        pts = float(rg.grid[0]) * float(rg.grid[1])
        limits.require("region.grid", count=pts, nbytes=pts * _GRID_BYTES,
                       seconds=pts * 1e-6)
    if non_convex or global_mode:
        nc = scenario.nonconvex
        samples = float(scenario.synthesis.max_window) / float(nc.check_resolution)
        limits.require("nonconvex.check_resolution", count=samples,
                       nbytes=samples * _STEP_BYTES, seconds=samples * _STEP_S * 0.1)
    if non_convex:
        nc = scenario.nonconvex
        cells = float(nc.grid_resolution[0]) * float(nc.grid_resolution[1])
        limits.require("nonconvex.grid_resolution", count=cells, nbytes=cells * _CELL_BYTES)
        limits.require("nonconvex.grid_torque_segments",
                       count=cells * float(nc.grid_torque_segments))
    if global_mode:
        gm = scenario.global_mode
        cells = float(gm.resolution[0]) * float(gm.resolution[1])
        seg = float(gm.torque_segments) * (1.0 + float(gm.interior))
        limits.require("global_mode.resolution", count=cells, nbytes=cells * _CELL_BYTES)
        limits.require("global_mode.torque_segments / global_mode.interior", count=cells * seg)
        limits.require("global_mode.beam_width",
                       count=float(gm.beam_width) * gm.starts * gm.torque_levels * steps)
        limits.require("global_mode.shots", count=float(gm.shots) * gm.torque_levels * steps)
        # the closing stages: each refinement halves the cells (x4 per level), and the direct
        # search tries 3 lengths x 3 torque levels from each start (one SLSQP solve each)
        fine = cells * 4.0 ** int(gm.refine)
        limits.require(f"global_mode.refine = {gm.refine} over global_mode.resolution",
                       count=fine, nbytes=fine * _FINE_BYTES,
                       seconds=fine * seg * _CELL_S * 4.0)
        limits.require("global_mode.direct_starts", count=float(gm.direct_starts),
                       seconds=float(gm.direct_starts) * 9.0 * _DIRECT_S)
    if validate:
        v = scenario.validate
        per_plan = float(v.samples) * (len(v.jitter) + len(v.controller_rates)
                                       + len(v.torque_noise_levels)
                                       + len(v.measurement_noise_scales) + 4)
        limits.require("validate.samples", count=float(v.samples),
                       nbytes=float(v.samples) * steps * 8 * 8 * float(v.substeps),
                       seconds=per_plan * steps * float(v.substeps) * _SAMPLE_STEP_S)
