r"""The route across a field: a shortest-path search over the jumps' weights.

A jump's weight is :math:`-\log p`, with :math:`p` its catch probability, so the route of
least total weight maximises the product of the probabilities (the jumps are independent:
each starts from rest).  :func:`plan_route` runs Dijkstra's search with costs compared
lexicographically: ``objective="probability"`` minimises (weight, total time) -- ties of
probability, such as routes of closed-form certain jumps, go to the faster route;
``objective="jumps"`` minimises (number of jumps, weight, time), the fewest-jumps route.
``kind`` chooses whose probabilities are used: the robust plans' or the arbitrary plans'.

End to end, the probability is the product of the jumps' probabilities.  Its interval is a
Bonferroni product: each of the ``k`` jumps' intervals at level :math:`1 - (1 - c)/k`
(closed-form jumps contribute ``[1, 1]``), so all of them hold together with probability at
least ``c``, and then the product lies between the products of their ends.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

from robustjump.core import checks
from robustjump.core.record import Record
from robustjump.errors import ConfigError, UnreachableError
from robustjump.routes.config import Field
from robustjump.routes.jump import JumpResult

__all__ = ["Route", "plan_route", "index_results", "WEIGHT_DECIMALS"]

#: Weights are rounded to this many decimals, so that equal probabilities tie exactly.
WEIGHT_DECIMALS = 12
OBJECTIVES = ("probability", "jumps")


@dataclass(frozen=True)
class Route(Record):
    """A route and its end-to-end success probability.

    Attributes
    ----------
    name : str
    kind : str
        ``"robust"`` or ``"arbitrary"``: whose plans the jumps use.
    pegs : tuple of int
        Peg indices from start to goal.
    ends : tuple of int
        Catching end of each jump.
    keys : tuple of str
        Cache key of each jump's evaluation.
    probabilities : tuple of float
        Catch probability of each jump.
    probability : float
        Their product.
    ci_low, ci_high : float
        Its Bonferroni interval (module notes).
    total_time : float
        Swings, flights and damping of every jump, s.
    """

    name: str
    kind: str
    pegs: tuple[int, ...]
    ends: tuple[int, ...]
    keys: tuple[str, ...]
    probabilities: tuple[float, ...]
    probability: float
    ci_low: float
    ci_high: float
    total_time: float

    @property
    def jumps(self) -> int:
        """Number of jumps."""
        return len(self.ends)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict of the fields."""
        return {"name": self.name, "kind": self.kind, "pegs": list(self.pegs),
                "ends": list(self.ends), "keys": list(self.keys),
                "probabilities": list(self.probabilities), "probability": self.probability,
                "ci_low": self.ci_low, "ci_high": self.ci_high, "total_time": self.total_time,
                "jumps": self.jumps}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Route:
        """Inverse of :meth:`to_dict`."""
        return cls(str(data["name"]), str(data["kind"]), tuple(int(v) for v in data["pegs"]),
                   tuple(int(v) for v in data["ends"]), tuple(str(v) for v in data["keys"]),
                   tuple(float(v) for v in data["probabilities"]), float(data["probability"]),
                   float(data["ci_low"]), float(data["ci_high"]), float(data["total_time"]))


def index_results(results: Iterable[JumpResult]) -> dict[tuple[float, float, int], JumpResult]:
    """Results by ``(dx, dy, end)``."""
    if isinstance(results, (str, bytes)) or not hasattr(results, "__iter__"):
        raise ConfigError(f"results must be an iterable of JumpResult, got "
                          f"{type(results).__name__}")
    rs = checks.instances(list(results), "results", JumpResult)
    return {(r.offset[0], r.offset[1], r.end): r for r in rs}


def _weight(p: float) -> float:
    return round(-math.log(p), WEIGHT_DECIMALS) + 0.0


def plan_route(
    field: Field,
    results: Iterable[JumpResult],
    *,
    kind: str = "robust",
    objective: str = "probability",
    confidence: float = 0.95,
    ci_method: str = "wilson",
    name: str = "",
) -> Route:
    """The best route from ``field.start`` to ``field.goal`` (module notes).

    Parameters
    ----------
    field : Field
    results : iterable of JumpResult
        Evaluated jumps, looked up by offset and catching end; a pair without a result (out
        of reach) or with probability 0 is no edge.
    kind : {"robust", "arbitrary"}
    objective : {"probability", "jumps"}
    confidence : float
        Level of the end-to-end interval.
    ci_method : {"wilson", "clopper-pearson"}
    name : str
        Label of the route (default ``"<objective>/<kind>"``).

    Returns
    -------
    Route

    Raises
    ------
    UnreachableError
        If no route joins the start to the goal.
    """
    checks.instance(field, "field", Field)
    checks.choice(kind, "kind", ("robust", "arbitrary"))
    checks.choice(objective, "objective", tuple(OBJECTIVES))
    checks.in_open_interval(confidence, "confidence", 0.0, 1.0)
    table = index_results(results)
    n = field.size
    edges: list[list[tuple[int, int, JumpResult, float, float]]] = [[] for _ in range(n)]
    for i in range(n):
        for j in range(n):
            if i == j:
                continue
            dx, dy = field.offset(i, j)
            best: tuple[float, float, int, JumpResult] | None = None
            for end in (1, 2):
                r = table.get((dx, dy, end))
                if r is None or r.probability(kind) <= 0.0:
                    continue
                cand = (_weight(r.probability(kind)), r.total_time(kind), end, r)
                if best is None or cand[:3] < best[:3]:
                    best = cand
            if best is not None:
                edges[i].append((j, best[2], best[3], best[0], best[1]))
    start, goal = field.start, field.goal
    inf = (math.inf, math.inf, math.inf)

    def cost(c: tuple[float, float, float], w: float, t: float) -> tuple[float, float, float]:
        if objective == "jumps":
            return (c[0] + 1, round(c[1] + w, WEIGHT_DECIMALS), c[2] + t)
        return (round(c[0] + w, WEIGHT_DECIMALS), c[1] + t, c[2] + 1)

    dist = [inf] * n
    prev: list[tuple[int, int, JumpResult] | None] = [None] * n
    dist[start] = (0.0, 0.0, 0.0)
    heap = [(dist[start], start)]
    while heap:
        c, i = heapq.heappop(heap)
        if c > dist[i]:
            continue
        if i == goal:
            break
        for j, end, r, w, t in edges[i]:
            nc = cost(c, w, t)
            if nc < dist[j]:
                dist[j] = nc
                prev[j] = (i, end, r)
                heapq.heappush(heap, (nc, j))
    if prev[goal] is None:
        raise UnreachableError(
            f"no route of jumps with a positive catch probability ({kind} plans) joins peg "
            f"{start} to peg {goal}")
    pegs, ends, jumps = [goal], [], []
    k = goal
    while k != start:
        step = prev[k]
        assert step is not None
        k, end, r = step
        pegs.append(k)
        ends.append(end)
        jumps.append(r)
    pegs.reverse()
    ends.reverse()
    jumps.reverse()
    probs = tuple(r.probability(kind) for r in jumps)
    level = 1.0 - (1.0 - confidence) / len(jumps)
    lo = hi = 1.0
    for r in jumps:
        plan = r.robust if kind == "robust" else r.arbitrary
        assert plan is not None
        a, b = plan.interval(level, ci_method)
        lo, hi = lo * a, hi * b
    return Route(name or f"{objective}/{kind}", kind, tuple(pegs), tuple(ends),
                 tuple(r.key for r in jumps), probs, math.prod(probs), lo, hi,
                 sum(r.total_time(kind) for r in jumps))
