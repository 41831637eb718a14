r"""The most robust window anywhere in the periodic goal preimage of a climbing scenario.

The box-local method (:mod:`robustjump.climbing.nonconvex`) looks for the longest window
near a hand-given nominal state.  This module searches the whole band instead:

1. :func:`global_bound` -- the grid viability kernel
   (:func:`robustjump.core.viability.viability_kernel`) of the goal preimage over one period
   of theta, periodic (``theta`` in ``[c - pi, c + pi)``, images wrap), and
   ``|thetadot| <= planner.thetadot_limit``: an upper bound on the window of any
   torque-bounded controller anywhere, and where the longest windows start.
2. :func:`robustjump.core.kernelpath.kernel_path` -- a trajectory read off that kernel from
   its deepest cells and verified on the nonlinear model.
3. :func:`robustjump.core.scp.non_convex_most_robust` -- the SCP started from that
   trajectory in a box wide enough for a continuous (unwrapped) trajectory (first angle
   ``+- 2 pi``, ``|thetadot| <= planner.thetadot_limit``); every accepted iterate is verified
   with the exact catch distance, the final window by an independent adaptive
   re-simulation.

4. When the window still falls short of 90 % of the bound (:data:`SHOOT_BELOW`), where
   the band is thin and the windows short, three further stages run in turn until it does
   not: the SCP again from its window with a quarter of its goal-constraint tightening
   (``nonconvex.margin``); and, on bounds of at most :data:`CLOSE_MAX_STEPS` steps,
   :func:`robustjump.core.directwindow.direct_window` (the deepest
   stay of the bound's length, and of one step less, sought directly over the first state
   and the torques) from ``global_mode.direct_starts`` deepest cells, each candidate handed
   to the SCP, which verifies it; and ``global_mode.refine`` halvings of the grid cells,
   which tighten the bound where it was loose (the finer bound replaces the coarser one
   only when it is smaller: both are upper bounds).  ``GlobalWindow.closing`` records what
   each stage gave.

:func:`global_window` runs these and returns a :class:`GlobalWindow`, whose window's
first state has its angle wrapped to ``[-pi, pi)``.  The grid settings are the scenario's
``[global_mode]`` section (:class:`~robustjump.climbing.scenario.GlobalParams`), the SCP
settings its ``[nonconvex]`` section.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from robustjump.climbing.cells import swing_step_enclosure
from robustjump.climbing.nonconvex import scp_settings
from robustjump.climbing.robot import ClimbingRobot
from robustjump.climbing.scenario import Scenario
from robustjump.core import checks, limits
from robustjump.core.directwindow import direct_window
from robustjump.core.io import to_jsonable
from robustjump.core.kernelpath import KernelPath, kernel_path, shooting_path
from robustjump.core.maneuver import input_bounds, wrap_angles
from robustjump.core.record import Record
from robustjump.core.scp import NonConvexResult, ScpSettings, non_convex_most_robust
from robustjump.core.viability import (
    IMAGE_RANGE_BYTES,
    ViabilityResult,
    margin_cell_test,
    viability_kernel,
)
from robustjump.errors import ConfigError, EmptyBandError, InfeasibleError, ResourceLimitError

__all__ = [
    "GlobalWindow",
    "global_box",
    "global_bound",
    "deepest_state",
    "global_window",
]

FloatArray = NDArray[np.float64]
TWO_PI = 2.0 * math.pi
#: The shooting read-off runs when the kernel read-off verifies fewer than this share of the
#: bound's steps.
SHOOT_BELOW = 0.9
#: The direct search and the finer bound of the closing stages run only on bounds of at
#: most this many steps (thin bands: short windows, where one step is 5 % or more).
CLOSE_MAX_STEPS = 20


def global_box(scenario: Scenario, centre: float = 0.0) -> FloatArray:
    """The global grid's box: ``theta`` in ``[centre - pi, centre + pi)``, ``|thetadot| <= L``.

    ``L`` is ``planner.thetadot_limit`` (the swing never exceeds it).

    Returns
    -------
    ndarray, shape (2, 2)
        Rows: lower corner, upper corner.
    """
    checks.instance(scenario, "scenario", Scenario)
    c = checks.finite(centre, "centre")
    lim = scenario.planner.thetadot_limit
    return np.array([[c - math.pi, -lim], [c + math.pi, lim]])


def global_bound(
    scenario: Scenario,
    *,
    resolution: tuple[int, int] | None = None,
    max_steps: int | None = None,
) -> ViabilityResult:
    """The grid upper bound on the longest window anywhere in the periodic band.

    :func:`~robustjump.core.viability.viability_kernel` with the climber's certified margin
    test and step enclosure on :func:`global_box`, periodic in theta.

    Parameters
    ----------
    scenario : Scenario
    resolution : (int, int), optional
        Cells along theta and thetadot (default ``global_mode.resolution``).
    max_steps : int, optional
        Iteration limit (default ``synthesis.max_steps``).

    Returns
    -------
    ViabilityResult
        With ``periodic = (2 pi, None)``; its per-cell ``depth`` feeds
        :func:`~robustjump.core.kernelpath.kernel_path`.
    """
    robot = ClimbingRobot.from_scenario(scenario)
    gm = scenario.global_mode
    dt = scenario.synthesis.dt
    if resolution is not None and (isinstance(resolution, (str, bytes)) or not hasattr(
            resolution, "__len__") or len(resolution) != 2):
        raise ConfigError(f"resolution must be two integers (cells along theta and "
                          f"thetadot), got {resolution!r:.60}")
    grid = gm.resolution if resolution is None else resolution
    return viability_kernel(
        robot,
        global_box(scenario),
        dt,
        margin_cell_test(robot),
        swing_step_enclosure(robot, dt),
        resolution=(grid[0], grid[1]),
        input_segments=gm.torque_segments,
        max_steps=scenario.synthesis.max_steps if max_steps is None else max_steps,
        periodic=(TWO_PI, None),
        interior=gm.interior,
        size_key=(f"global_mode.resolution = {list(grid)}" if resolution is None else
                  f"global_mode.refine = {gm.refine} (a grid of {list(grid)})")
        + f" with synthesis.dt = {dt:g}",
    )


def deepest_state(bound: ViabilityResult) -> tuple[float, float]:
    """Where the longest windows start: the deepest kernel cell nearest their centre.

    The centre is the circular mean of the deepest cells' angles and the mean of their
    rates; the cell of ``final_cells`` nearest it (angle distance modulo ``2 pi``) is
    returned, its angle wrapped to ``[-pi, pi)``.  ``(nan, nan)`` for an empty kernel.
    """
    checks.instance(bound, "bound", ViabilityResult)
    cells = np.asarray(bound.final_cells, dtype=float).reshape(-1, 2)
    if cells.shape[0] == 0:
        return (math.nan, math.nan)
    mean_t = math.atan2(float(np.sin(cells[:, 0]).mean()), float(np.cos(cells[:, 0]).mean()))
    mean_w = float(cells[:, 1].mean())
    dth = np.mod(cells[:, 0] - mean_t + math.pi, TWO_PI) - math.pi
    scale = np.asarray(bound.cell_size, dtype=float)
    i = int(np.argmin((dth / scale[0]) ** 2 + ((cells[:, 1] - mean_w) / scale[1]) ** 2))
    theta = float(np.mod(cells[i, 0] + math.pi, TWO_PI) - math.pi)
    return (theta, float(cells[i, 1]))


@dataclass(frozen=True, eq=False)
class GlobalWindow(Record):
    """The most robust window anywhere in the periodic preimage, with its bound.

    Attributes
    ----------
    bound : ViabilityResult
        The global grid bound (:func:`global_bound`; per-cell arrays are not serialised).
    where : tuple of float
        ``(theta0, thetadot0)`` of the deepest kernel cell (:func:`deepest_state`).
    path : KernelPath
        The trajectory read off the kernel, its angle wrapped like the window's.
    window : NonConvexResult
        The SCP window started from ``path``; first state's angle in ``[-pi, pi)``.
    timing : dict
        Seconds: ``bound``, ``path``, ``scp``, ``closing``, ``total``.
    closing : dict
        What the stages that close a gap to the bound gave (module notes, step 4): the
        window's steps before them (``from_steps``), and per stage run its result
        (``thin_margin``, ``direct``, ``refined_bound``); empty when none ran.  A
        refinement whose grid would exceed the memory limit is not computed: its entry has
        ``steps = None`` and the reason under ``skipped``, and the bound before it stands.
    """

    bound: ViabilityResult
    where: tuple[float, float]
    path: KernelPath
    window: NonConvexResult
    timing: dict[str, float] = field(default_factory=dict)
    closing: dict[str, Any] = field(default_factory=dict)

    @property
    def steps(self) -> int:
        """Verified window length, steps."""
        return self.window.window_steps

    @property
    def ratio_to_bound(self) -> float:
        """``steps / bound.bound_steps`` (1 when the bound is 0)."""
        b = self.bound.bound_steps
        return 1.0 if b <= 0 else self.steps / b

    @property
    def skipped_refinement(self) -> str | None:
        """Why a refinement of the bound was not computed (``None``: none was skipped)."""
        for entry in self.closing.get("refined_bound", []):
            if entry.get("skipped"):
                return str(entry["skipped"])
        return None

    def bound_summary(self) -> dict[str, Any]:
        """The bound as ``{"steps", "seconds", "resolution", "where", "capped"}`` (JSON-ready).

        ``capped``: the iteration stopped at its step limit with cells left (then ``steps``
        is that limit, not an upper bound on the window).
        """
        return {
            "steps": self.bound.bound_steps,
            "seconds": self.bound.bound_s,
            "resolution": list(self.bound.resolution),
            "where": list(self.where),
            "capped": bool(self.bound.capped),
        }

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict of every field (and the bound summary)."""
        return {
            "bound": self.bound.to_dict(),
            "global_bound": self.bound_summary(),
            "where": list(self.where),
            "path": self.path.to_dict(),
            "window": self.window.to_dict(),
            "ratio_to_bound": self.ratio_to_bound,
            "timing": dict(self.timing),
            "closing": to_jsonable(self.closing),
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> GlobalWindow:
        """Inverse of :meth:`to_dict`."""
        w = data["where"]
        return cls(
            bound=ViabilityResult.from_dict(data["bound"]),
            where=(float(w[0]), float(w[1])),
            path=KernelPath.from_dict(data["path"]),
            window=NonConvexResult.from_dict(data["window"]),
            timing={str(k): float(v) for k, v in data.get("timing", {}).items()},
            closing=dict(data.get("closing", {})),
        )


def _shift_path(path: KernelPath, shift: FloatArray) -> KernelPath:
    return dataclasses.replace(
        path, x0=path.x0 + shift, states=path.states + shift, box=path.box + shift
    )


def _shift_window(res: NonConvexResult, shift: FloatArray) -> NonConvexResult:
    return dataclasses.replace(
        res, x0=res.x0 + shift, states=res.states + shift, box=res.box + shift
    )


def global_window(
    scenario: Scenario,
    *,
    bound: ViabilityResult | None = None,
    settings: ScpSettings | None = None,
    progress: Callable[..., None] | None = None,
) -> GlobalWindow:
    """The most robust window anywhere in the periodic band (module notes).

    Parameters
    ----------
    scenario : Scenario
    bound : ViabilityResult, optional
        A :func:`global_bound` of the scenario, with its per-cell depth (computed when not
        given).
    settings : ScpSettings, optional
        Default :func:`~robustjump.climbing.nonconvex.scp_settings` of ``[nonconvex]``.
    progress : callable, optional
        Passed to :func:`~robustjump.core.scp.non_convex_most_robust` (called after every
        window length tried).

    Returns
    -------
    GlobalWindow

    Raises
    ------
    EmptyBandError
        If the band is empty (no state of the grid may lead to a catch): the peg is out of
        reach (an :class:`~robustjump.errors.UnreachableError`).
    InfeasibleError
        If no verified window is found.
    """
    t0 = time.perf_counter()
    robot = ClimbingRobot.from_scenario(scenario)
    syn = scenario.synthesis
    gm = scenario.global_mode
    nc = scenario.nonconvex
    if bound is None:
        bound = global_bound(scenario)
        t_bound = time.perf_counter() - t0
    else:
        t_bound = float(bound.timing.get("total", 0.0))
    t1 = time.perf_counter()
    if bound.kernel_sizes[0] == 0:
        raise EmptyBandError(
            "unreachable: no detach state with |thetadot| <= planner.thetadot_limit = "
            f"{scenario.planner.thetadot_limit:g} rad/s brings end {robot.catch_end} within "
            f"catch_radius = {robot.catch_radius:g} m of peg B at "
            f"{list(scenario.jump.peg_offset)} m (the goal preimage is empty)"
        )
    path = kernel_path(
        robot, bound, starts=gm.starts, levels=gm.torque_levels, beam=gm.beam_width,
        check_resolution=nc.check_resolution,
    )
    if gm.shots and path.verified_steps < SHOOT_BELOW * bound.bound_steps:
        # the read-off fell short of the bound: shoot held torques from many states of the
        # deep cells too, and start from whichever verifies longer
        shot = shooting_path(robot, bound, count=gm.shots, levels=gm.torque_levels,
                             check_resolution=nc.check_resolution)
        if shot.verified_steps > path.verified_steps:
            path = shot
    shift = wrap_angles(robot, path.x0) - path.x0
    path = _shift_path(path, shift)
    t2 = time.perf_counter()
    lim = scenario.planner.thetadot_limit
    th = float(path.x0[0])
    box = np.array([[th - 2.0 * math.pi, -lim], [th + 2.0 * math.pi, lim]])
    # the SCP looks for windows of at most max_steps: a longer read-off (a kernel that is
    # invariant, the bound capped) starts it at that length
    window = non_convex_most_robust(
        robot,
        (path.x0, path.u[: syn.max_steps]),
        box,
        syn.dt,
        scp_settings(nc) if settings is None else settings,
        max_steps=syn.max_steps,
        max_window=syn.max_window,
        progress=progress,
    )
    t3 = time.perf_counter()
    settings = scp_settings(nc) if settings is None else settings
    closing: dict[str, Any] = {}
    if window.window_steps < SHOOT_BELOW * bound.bound_steps:
        window, bound, closing = _close_gap(scenario, robot, bound, window, settings)
    window = _shift_window(window, wrap_angles(robot, window.x0) - window.x0)
    t4 = time.perf_counter()
    return GlobalWindow(
        bound=bound,
        where=deepest_state(bound),
        path=path,
        window=window,
        timing={"bound": t_bound, "path": t2 - t1, "scp": t3 - t2, "closing": t4 - t3,
                "total": t_bound + (t4 - t1)},
        closing=closing,
    )


def _scp_box(scenario: Scenario, theta: float) -> FloatArray:
    lim = scenario.planner.thetadot_limit
    return np.array([[theta - TWO_PI, -lim], [theta + TWO_PI, lim]])


def _spread(cells: FloatArray, count: int) -> FloatArray:
    """``count`` rows of ``cells`` evenly spaced in lexicographic order (deterministic)."""
    order = np.lexsort((cells[:, 1], cells[:, 0]))
    pick = np.unique(np.linspace(0, cells.shape[0] - 1, num=min(count, cells.shape[0]))
                     .round().astype(int))
    return cells[order[pick]]


def _close_gap(
    scenario: Scenario, robot: ClimbingRobot, bound: ViabilityResult,
    window: NonConvexResult, settings: ScpSettings,
) -> tuple[NonConvexResult, ViabilityResult, dict[str, Any]]:
    """Step 4 of the module notes: the stages run while the window is short of the bound."""
    syn = scenario.synthesis
    gm = scenario.global_mode
    dt = syn.dt
    closing: dict[str, Any] = {"from_steps": window.window_steps}
    thin = dataclasses.replace(settings, margin=settings.margin / 4.0)

    def short() -> bool:
        return window.window_steps < SHOOT_BELOW * bound.bound_steps

    def scp(x0: FloatArray, u: FloatArray) -> NonConvexResult | None:
        try:
            return non_convex_most_robust(
                robot, (x0, u[: syn.max_steps]), _scp_box(scenario, float(x0[0])), dt, thin,
                max_steps=syn.max_steps, max_window=syn.max_window,
            )
        except InfeasibleError:
            return None

    # (a) the SCP again, with a quarter of the tightening
    res = scp(window.x0, window.u)
    closing["thin_margin"] = None if res is None else res.window_steps
    if res is not None and res.window_steps > window.window_steps:
        window = res
    # (b) the deepest stay of the bound's length (and one step less), sought directly
    if short() and gm.direct_starts and bound.bound_steps <= CLOSE_MAX_STEPS:
        lo, hi = input_bounds(robot)
        cells = np.asarray(bound.final_cells, dtype=float).reshape(-1, 2)
        lengths = range(bound.bound_steps, max(window.window_steps, bound.bound_steps - 2), -1)
        tries = [(steps, x0, level) for steps in lengths
                 for x0 in _spread(cells, gm.direct_starts) for level in (lo, 0.5 * (lo + hi), hi)]
        tried = 0
        found = False
        for steps, x0, level in tries:
            tried += 1
            cand = direct_window(robot, x0, np.tile(level, (steps, 1)), dt,
                                 substeps=settings.substeps)
            res = scp(cand.x0, cand.u) if cand.headroom > 0 else None
            if res is not None and res.window_steps > window.window_steps:
                window, found = res, True
                break
        closing["direct"] = {"tried": tried, "steps": window.window_steps if found else None}
    # (c) the bound on a grid with cells halved: four times the cells, each image spanning
    # twice the columns, so about eight times the image ranges of the grid before; a
    # refinement over the memory limit is skipped (the bound before it stands) and recorded
    for _ in range(gm.refine if short() and bound.bound_steps <= CLOSE_MAX_STEPS else 0):
        resolution = (2 * bound.resolution[0], 2 * bound.resolution[1])
        key = f"global_mode.refine = {gm.refine} (a grid of {list(resolution)})"
        try:
            limits.require(f"{key} with synthesis.dt = {dt:g}", nbytes=8.0 * IMAGE_RANGE_BYTES
                           * bound.kernel_sizes[0] * max(bound.image_columns, 1))
            finer = global_bound(scenario, resolution=resolution)
        except ResourceLimitError as err:
            closing.setdefault("refined_bound", []).append(
                {"resolution": list(resolution), "steps": None, "skipped": str(err)})
            break
        closing.setdefault("refined_bound", []).append(
            {"resolution": list(finer.resolution), "steps": finer.bound_steps}
        )
        if finer.bound_steps > bound.bound_steps:
            break
        bound = finer
        if not short():
            break
    return window, bound, closing
