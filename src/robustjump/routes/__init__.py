"""Robust routes across a field of pegs, the jumps evaluated on Dask.

The Python API: :func:`~robustjump.routes.jump.evaluate_jump` (one jump, a plain
:class:`~robustjump.routes.jump.JumpResult`), :func:`~robustjump.routes.search.plan_route`
(the route over evaluated jumps) and :func:`~robustjump.routes.distributed.evaluate_field`
(every candidate jump of a field, on any Dask client).  See ``docs/algorithms/routes.md``.
"""

from robustjump.routes.config import Field, RouteConfig, RouteParams
from robustjump.routes.distributed import evaluate_field
from robustjump.routes.jump import JumpResult, evaluate_jump
from robustjump.routes.search import Route, plan_route

__all__ = ["Field", "RouteConfig", "RouteParams", "JumpResult", "Route", "evaluate_jump",
           "evaluate_field", "plan_route"]
