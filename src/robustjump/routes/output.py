"""What ``robustjump route`` writes: the three routes, ``route.json`` and ``report.md``.

Both are deterministic: the same configuration gives the same bytes, whatever the number of
workers, the order in which jumps finished, or how many came from the cache (wall times
go to ``run.json`` only).
"""

from __future__ import annotations

import math
from typing import Any

from robustjump.core import checks
from robustjump.core.io import to_jsonable
from robustjump.errors import UnreachableError
from robustjump.routes.config import Field, RouteConfig
from robustjump.routes.distributed import FieldEvaluation
from robustjump.routes.search import Route, plan_route

__all__ = ["three_routes", "route_document", "route_report", "ROUTE_NAMES"]

#: The routes compared, in order: (name, kind, objective).
ROUTE_NAMES = (("most_robust", "robust", "probability"),
               ("fewest_jumps", "robust", "jumps"),
               ("arbitrary_plans", "arbitrary", "probability"))
FORMAT = "robustjump.route"


def three_routes(field: Field, ev: FieldEvaluation, cfg: RouteConfig) -> list[Route]:
    """The most robust, the fewest-jumps and the arbitrary-plan routes (that order).

    Raises
    ------
    UnreachableError
        If the goal cannot be reached with the robust plans (the arbitrary-plan route,
        when it has none, is reported as such by :func:`route_document`).
    """
    checks.instance(field, "field", Field)
    checks.instance(ev, "ev", FieldEvaluation)
    checks.instance(cfg, "cfg", RouteConfig)
    v = cfg.scenario.validate
    out = []
    for name, kind, objective in ROUTE_NAMES:
        try:
            out.append(plan_route(field, ev.results, kind=kind, objective=objective,
                                  confidence=v.confidence, ci_method=v.ci_method, name=name))
        except UnreachableError:
            if kind == "robust":
                raise
            out.append(Route(name, kind, (), (), (), (), 0.0, 0.0, 0.0, math.inf))
    return out


def route_document(cfg: RouteConfig, field: Field, ev: FieldEvaluation,
                   routes: list[Route]) -> dict[str, Any]:
    """The content of ``route.json`` (JSON-ready, deterministic)."""
    checks.instance(cfg, "cfg", RouteConfig)
    checks.instance(field, "field", Field)
    checks.instance(ev, "ev", FieldEvaluation)
    pairs: dict[tuple[float, float], list[list[int]]] = {}
    for i in range(field.size):
        for j in range(field.size):
            if i != j:
                pairs.setdefault(field.offset(i, j), []).append([i, j])
    jumps = []
    for r in ev.results:
        d = r.to_dict()
        d.pop("seconds")
        d["pairs"] = pairs.get(r.offset, [])
        jumps.append(d)
    doc = {"format": FORMAT, "config": cfg.to_dict(), "field": field.to_dict(),
           "pairs": ev.pairs, "screened_out_of_reach": ev.screened,
           "reach_bound": ev.bound.to_dict(), "jitter_half_width": cfg.route.half_width,
           "jumps": jumps, "routes": {r.name: r.to_dict() for r in routes}}
    out = to_jsonable(doc)
    assert isinstance(out, dict)
    return out


def route_report(cfg: RouteConfig, field: Field, ev: FieldEvaluation,
                 routes: list[Route]) -> str:
    """``report.md``: the field, the screening, the three routes and their jumps."""
    checks.instance(cfg, "cfg", RouteConfig)
    checks.instance(field, "field", Field)
    checks.instance(ev, "ev", FieldEvaluation)
    by_key = {r.key: r for r in ev.results}
    ok = sum(r.status == "ok" for r in ev.results)
    exact = sum(r.robust is not None and r.robust.method == "window" for r in ev.results)
    j = cfg.route.half_width
    conf = cfg.scenario.validate.confidence
    lines = [
        "# Route across a field of pegs", "",
        f"{field.size} pegs, start peg {field.start} at {field.pegs[field.start].tolist()}, goal "
        f"peg {field.goal} at {field.pegs[field.goal].tolist()}.  Jitter model: detach uniform "
        f"in +-{j:g} s about the commanded instant; {cfg.route.samples} Monte-Carlo samples "
        f"per plan, seed {cfg.route.seed}.", "",
        f"Of {ev.pairs} ordered peg pairs, {ev.screened} are proven out of reach (flight "
        f"bound: detach speed <= {ev.bound.speed:.3g} m/s, reach radius "
        f"{ev.bound.radius:.3g} m).  The others share {len(ev.results) // 2} distinct offsets, "
        f"each evaluated once per catching end: {len(ev.results)} jumps, {ok} with a window "
        f"and plans, {exact} of them certain in closed form (the jitter inside the verified "
        f"window).", "",
        f"| route | jumps | P(success) | {conf:.0%} interval | time (s) |",
        "| --- | --- | --- | --- | --- |",
    ]
    for r in routes:
        lines.append(f"| {r.name} | {r.jumps} | {r.probability:.4f} | [{r.ci_low:.4f}, "
                     f"{r.ci_high:.4f}] | {r.total_time:.1f} |")
    lines += ["", "The interval of a route is the Bonferroni product of its jumps' intervals.",
              ""]
    for r in routes:
        lines += [f"## {r.name}", "", "| from | to | end | P | method | swing (s) | flight (s) "
                  "| damping (s) |", "| --- | --- | --- | --- | --- | --- | --- | --- |"]
        for k, key in enumerate(r.keys):
            jr = by_key[key]
            plan = jr.robust if r.kind == "robust" else jr.arbitrary
            assert plan is not None
            damp = jr.catch.get("damping_time")
            lines.append(
                f"| {r.pegs[k]} | {r.pegs[k + 1]} | {r.ends[k]} | {plan.probability:.4f} | "
                f"{plan.method} | {plan.swing_time:.2f} | "
                f"{float(jr.catch.get('flight_time', 0.0)):.2f} | "
                f"{'-' if damp is None else f'{float(damp):.2f}'} |")
        lines.append("")
    return "\n".join(lines)
