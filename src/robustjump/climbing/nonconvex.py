"""The non-convex synthesis and its grid bound for a climbing scenario.

Wiring only: the scenario's robot, step, box and ``[nonconvex]`` section turned into the
arguments of the robot-agnostic algorithms :func:`robustjump.core.scp.non_convex_most_robust`
and :func:`robustjump.core.viability.viability_bound`.  Given the grid bound of the same box,
:func:`non_convex_window` also reads a trajectory off its kernel
(:func:`robustjump.core.kernelpath.kernel_path`, settings of ``[global_mode]``) and starts the
SCP from it wherever it verifies longer than the initial plan, so the SCP cannot stall at a
short initialisation.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robustjump.climbing.cells import swing_step_enclosure
from robustjump.climbing.preimage import nominal_state
from robustjump.climbing.robot import ClimbingRobot
from robustjump.climbing.scenario import NonConvexParams, Scenario
from robustjump.core import checks
from robustjump.core.kernelpath import kernel_path
from robustjump.core.scp import NonConvexResult, ScpSettings, non_convex_most_robust
from robustjump.core.viability import ViabilityResult, check_box, viability_bound
from robustjump.core.windowcheck import check_window

__all__ = ["neighbourhood_box", "scp_settings", "non_convex_window", "grid_bound"]


def neighbourhood_box(scenario: Scenario) -> NDArray[np.float64]:
    """The neighbourhood box of the synthesis: nominal state +- ``region.half_widths``.

    Returns
    -------
    ndarray, shape (2, 2)
        Rows: lower corner, upper corner, each ``(theta, thetadot)``.
    """
    centre = np.asarray(nominal_state(scenario), dtype=float)
    half = np.asarray(scenario.region.half_widths, dtype=float)
    return np.stack([centre - half, centre + half])


def scp_settings(params: NonConvexParams, **changes: Any) -> ScpSettings:
    """The SCP settings of a ``[nonconvex]`` section, with optional overrides."""
    checks.instance(params, "params", NonConvexParams)
    values: dict[str, Any] = {
        "max_iter": params.scp_max_iter,
        "margin": params.margin,
        "trust_region": params.trust_region,
        "check_resolution": params.check_resolution,
    }
    values.update(changes)
    return ScpSettings(**values)


def non_convex_window(
    scenario: Scenario,
    init: Any,
    *,
    box: ArrayLike | None = None,
    settings: ScpSettings | None = None,
    max_steps: int | None = None,
    kernel: ViabilityResult | None = None,
    progress: Callable[..., None] | None = None,
) -> NonConvexResult:
    """:func:`~robustjump.core.scp.non_convex_most_robust` on a scenario's robot.

    With ``kernel`` (the :func:`grid_bound` of the box, with its per-cell depth) a
    trajectory is read off the kernel; when its verified prefix in the box is longer than
    that of ``init``, the SCP starts from it instead (the result's ``init_*`` fields then
    describe the kernel trajectory, and ``settings["init"]`` is ``"kernel"``; otherwise
    ``"given"``; without ``kernel`` the result is exactly that of the SCP from ``init``).

    Parameters
    ----------
    scenario : Scenario
    init : SynthesisResult or tuple (x0, u)
        The initial plan.
    box : array_like, shape (2, 2), optional
        Default :func:`neighbourhood_box`.
    settings : ScpSettings, optional
        Default :func:`scp_settings` of ``scenario.nonconvex``.
    max_steps : int, optional
        Default ``synthesis.max_steps``.
    kernel : ViabilityResult, optional
        The grid kernel of the box (per-cell depth kept), to start from its trajectory.
    progress : callable, optional
        See :func:`~robustjump.core.scp.non_convex_most_robust`.
    """
    checks.instance(scenario, "scenario", Scenario)
    if settings is not None:
        checks.instance(settings, "settings", ScpSettings)
    if kernel is not None:
        checks.instance(kernel, "kernel", ViabilityResult)
    checks.callback(progress, "progress")
    syn = scenario.synthesis
    robot = ClimbingRobot.from_scenario(scenario)
    b = neighbourhood_box(scenario) if box is None else check_box(box)
    s = scp_settings(scenario.nonconvex) if settings is None else settings
    start, used = init, "given"
    if kernel is not None and kernel.bound_steps > 0:
        x0, u = _plan_of(init)
        given = check_window(robot, x0, u, syn.dt, b, resolution=s.check_resolution,
                             tol=s.tol, substeps=s.substeps).verified_steps
        gm = scenario.global_mode
        path = kernel_path(robot, kernel, starts=gm.starts, levels=gm.torque_levels,
                           beam=gm.beam_width, substeps=s.substeps,
                           check_resolution=s.check_resolution, tol=s.tol)
        mine = check_window(robot, path.x0, path.u, syn.dt, b, resolution=s.check_resolution,
                            tol=s.tol, substeps=s.substeps).verified_steps
        if mine > given:
            start, used = (path.x0, path.u[: min(mine, syn.max_steps)]), "kernel"
    res = non_convex_most_robust(
        robot,
        start,
        b,
        syn.dt,
        s,
        max_steps=syn.max_steps if max_steps is None else max_steps,
        max_window=syn.max_window,
        progress=progress,
    )
    if kernel is None:
        return res
    return dataclasses.replace(res, settings={**res.settings, "init": used})


def _plan_of(init: Any) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``(x0, u)`` of an initial plan (an object with ``x0`` and ``u``, or a tuple)."""
    x0, u = (init.x0, init.u) if hasattr(init, "x0") and hasattr(init, "u") else init
    uu = np.asarray(u, dtype=float)
    return np.asarray(x0, dtype=float).reshape(-1), uu.reshape(uu.shape[0], -1)


def grid_bound(
    scenario: Scenario,
    *,
    box: ArrayLike | None = None,
    resolution: tuple[int, int] | None = None,
    max_steps: int | None = None,
) -> ViabilityResult:
    """:func:`~robustjump.core.viability.viability_bound` on a scenario's robot.

    Parameters
    ----------
    scenario : Scenario
    box : array_like, shape (2, 2), optional
        Default :func:`neighbourhood_box`.
    resolution : (int, int), optional
        Default ``nonconvex.grid_resolution``.
    max_steps : int, optional
        Default ``synthesis.max_steps``.
    """
    robot = ClimbingRobot.from_scenario(scenario)
    nc = scenario.nonconvex
    dt = scenario.synthesis.dt
    grid = (nc.grid_resolution[0], nc.grid_resolution[1])
    return viability_bound(
        robot,
        neighbourhood_box(scenario) if box is None else box,
        dt,
        swing_step_enclosure(robot, dt),
        resolution=grid if resolution is None else resolution,
        input_segments=nc.grid_torque_segments,
        max_steps=scenario.synthesis.max_steps if max_steps is None else max_steps,
        size_key=f"nonconvex.grid_resolution = {list(grid)} with synthesis.dt = {dt:g}",
    )
