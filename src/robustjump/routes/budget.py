"""Estimates of the memory and time a route's sizes ask for, checked before any work.

:func:`check_field` bounds the field itself (the pegs listed or drawn, their pairs and the
reach screen over them) before the field is built.  :func:`check_jumps` bounds the jumps
the screen leaves (each a coarse global window on ``route.resolution``, two swings and
``route.samples`` Monte-Carlo draws per plan), and refuses at once a goal that no chain of
them reaches, before any jump is evaluated.  Sizes over a limit raise
:class:`~robustjump.errors.ResourceLimitError` naming the key
(:mod:`robustjump.core.limits`).
"""

from __future__ import annotations

from robustjump.climbing import budget
from robustjump.core import checks, limits
from robustjump.errors import ResourceLimitError, UnreachableError
from robustjump.routes.config import Field, RouteConfig
from robustjump.routes.screen import out_of_reach, reach_bound

__all__ = ["check_field", "check_jumps"]

#: Bytes per ordered peg pair (the distance matrix and its temporaries) and seconds per pair
#: of the reach screen.
_PAIR_BYTES = 48
_PAIR_S = 3e-4
#: The draw of ``[field.generate]``: tries per peg, seconds per try and per distance.
_TRIES = 300
_TRY_S = 3e-5
_DISTANCE_S = 1e-8
#: One jump: seconds per cell, step and torque segment of its global grid bound, and per
#: Monte-Carlo sample (two plans).
_CELL_STEP_S = 2e-7
_SAMPLE_S = 2e-4
_SAMPLE_BYTES = 1024
#: Keys of the route table that replace the scenario's in every jump.
_RENAMED = {"global_mode.resolution": "route.resolution", "global_mode.starts": "route.starts",
            "global_mode.beam_width": "route.beam_width", "global_mode.shots": "route.shots",
            "nonconvex.check_resolution": "route.check_resolution"}


def check_field(cfg: RouteConfig) -> None:
    """Refuse a field whose pegs (listed or drawn) ask for more memory or time than the limits.

    Raises
    ------
    ResourceLimitError
        Naming ``field.pegs`` or ``field.generate.n``.
    """
    checks.instance(cfg, "cfg", RouteConfig)
    fp = cfg.field_params
    gen = fp.generate
    n = float(gen.n if gen is not None else len(fp.pegs))
    key = "field.generate.n" if gen is not None else "field.pegs (pegs listed)"
    pairs = n * (n - 1.0)
    draw = 0.0 if gen is None else _TRIES * n * _TRY_S + _TRIES * n * n * _DISTANCE_S
    limits.require(key, count=pairs, nbytes=n * n * _PAIR_BYTES,
                   seconds=pairs * _PAIR_S + draw)


def check_jumps(cfg: RouteConfig, field: Field) -> int:
    """Refuse a route whose jumps (those the reach screen leaves) ask for more than the limits,
    or whose goal no chain of them reaches.

    Returns
    -------
    int
        The number of jumps to evaluate (cached or not).

    Raises
    ------
    ResourceLimitError
        Naming the ``[route]`` key (``route.resolution``, ``route.samples``, ...) or the
        scenario key at fault.
    UnreachableError
        If no chain of jumps the screen leaves leads from the start peg to the goal.
    """
    checks.instance(cfg, "cfg", RouteConfig)
    checks.instance(field, "field", Field)
    check_field(cfg)
    rp = cfg.route
    offsets = _reachable_offsets(field, cfg)
    scenario = rp.jump_scenario(cfg.scenario, min(offsets), 1)
    try:
        budget.check_scenario(scenario, planner=False, synthesis=False, non_convex=False,
                              global_mode=True)
    except ResourceLimitError as err:
        text = str(err)
        for old, new in _RENAMED.items():
            text = text.replace(old, new)
        raise ResourceLimitError(text, _RENAMED.get(err.key, err.key), err.estimate,
                                 err.limit) from None
    held = (rp.half_width + 2 * cfg.scenario.synthesis.dt) / cfg.scenario.synthesis.dt
    limits.require("route.jitter / route.controller_rate (steps of the held continuation)",
                   count=held, nbytes=held * 256.0, seconds=held * 2e-4)
    samples = float(rp.samples)
    limits.require("route.samples", count=samples, nbytes=samples * _SAMPLE_BYTES,
                   seconds=samples * _SAMPLE_S)
    cells = float(rp.resolution[0]) * float(rp.resolution[1])
    gm = scenario.global_mode
    # the grid bound of each jump iterates over the cells once per step of its window
    steps = float(scenario.synthesis.max_window) / float(scenario.synthesis.dt)
    per_jump = (cells * steps * float(gm.torque_segments) * (1.0 + float(gm.interior))
                * _CELL_STEP_S + samples * _SAMPLE_S)
    jumps = 2 * len(offsets)
    limits.require(f"the field's {jumps} jumps (route.resolution, route.samples, route.jitter "
                   "/ synthesis.dt)", seconds=jumps * per_jump)
    return jumps


def _reachable_offsets(field: Field, cfg: RouteConfig) -> set[tuple[float, float]]:
    """The distinct offsets of the pairs the reach screen leaves (those a route may use).

    Raises
    ------
    UnreachableError
        If every chain of jumps from the start peg to the goal peg has a jump the flight
        bound proves out of reach.
    """
    bound = reach_bound(cfg.scenario)
    verdict: dict[tuple[float, float], bool] = {}
    nexts: list[list[int]] = [[] for _ in range(field.size)]
    for i in range(field.size):
        for j in range(field.size):
            if i != j:
                off = field.offset(i, j)
                if off not in verdict:
                    verdict[off] = out_of_reach(bound, off)
                if not verdict[off]:
                    nexts[i].append(j)
    seen, todo = {field.start}, [field.start]
    while todo:
        for j in nexts[todo.pop()]:
            if j not in seen:
                seen.add(j)
                todo.append(j)
    if field.goal not in seen:
        raise UnreachableError(
            f"unreachable: no chain of jumps leads from peg {field.start} to the goal peg "
            f"{field.goal}: from the {len(seen)} pegs the start reaches, every jump on is "
            f"proven out of reach (flight speed at most {bound.speed:.3g} m/s, planner."
            "thetadot_limit and planner.max_duration)")
    return {off for off, out in verdict.items() if not out}
