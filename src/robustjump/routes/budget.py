"""Estimates of the memory and time a route's sizes ask for, checked before any work.

:func:`check_field` bounds the field itself (the pegs listed or drawn, their pairs and the
reach screen over them) before the field is built; :func:`check_jumps` bounds the jumps
left after the screen (each a coarse global window on ``route.resolution``, two swings
and ``route.samples`` Monte-Carlo draws per plan) before any is evaluated.  Both raise
:class:`~robustjump.errors.ResourceLimitError` naming the key (:mod:`robustjump.core.limits`).
"""

from __future__ import annotations

from robustjump.climbing import budget
from robustjump.core import limits
from robustjump.errors import ResourceLimitError
from robustjump.routes.config import Field, RouteConfig
from robustjump.routes.distributed import candidates

__all__ = ["check_field", "check_jumps"]

#: Bytes per ordered peg pair (the distance matrix and its temporaries) and seconds per pair
#: of the reach screen.
_PAIR_BYTES = 48
_PAIR_S = 3e-4
#: The draw of ``[field.generate]``: tries per peg, seconds per try and per distance.
_TRIES = 300
_TRY_S = 3e-5
_DISTANCE_S = 1e-8
#: One jump: seconds per cell of its global grid and per Monte-Carlo sample (two plans).
_CELL_S = 1e-5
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
    fp = cfg.field_params
    gen = fp.generate
    n = float(gen.n if gen is not None else len(fp.pegs))
    key = "field.generate.n" if gen is not None else "field.pegs (pegs listed)"
    pairs = n * (n - 1.0)
    draw = 0.0 if gen is None else _TRIES * n * _TRY_S + _TRIES * n * n * _DISTANCE_S
    limits.require(key, count=pairs, nbytes=n * n * _PAIR_BYTES,
                   seconds=pairs * _PAIR_S + draw)


def check_jumps(cfg: RouteConfig, field: Field) -> int:
    """Refuse a route whose jumps (those the reach screen leaves) ask for more than the limits.

    Returns
    -------
    int
        The number of jumps to evaluate (cached or not).

    Raises
    ------
    ResourceLimitError
        Naming the ``[route]`` key (``route.resolution``, ``route.samples``, ...) or the
        scenario key at fault.
    """
    check_field(cfg)
    rp = cfg.route
    jobs = candidates(field, cfg.scenario).jumps
    scenario = rp.jump_scenario(cfg.scenario, jobs[0][0] if jobs else (1.0, 0.0), 1)
    try:
        budget.check_scenario(scenario, planner=False, synthesis=False, non_convex=False,
                              global_mode=True)
    except ResourceLimitError as err:
        text = str(err)
        for old, new in _RENAMED.items():
            text = text.replace(old, new)
        raise ResourceLimitError(text, _RENAMED.get(err.key, err.key), err.estimate,
                                 err.limit) from None
    samples = float(rp.samples)
    limits.require("route.samples", count=samples, nbytes=samples * _SAMPLE_BYTES,
                   seconds=samples * _SAMPLE_S)
    cells = float(rp.resolution[0]) * float(rp.resolution[1])
    per_jump = cells * _CELL_S + samples * _SAMPLE_S
    limits.require(f"the field's {len(jobs)} jumps (route.resolution, route.samples)",
                   seconds=len(jobs) * per_jump)
    return len(jobs)
