r"""Certification that a polytope of states lies inside a system's goal preimage.

The system (a :class:`~robustjump.core.maneuver.Maneuver`) supplies a certified upper
bound of its goal margin :math:`m` over axis-aligned boxes
(:meth:`~robustjump.core.maneuver.Maneuver.margin_upper_bound`) and the margin itself at
points (:meth:`~robustjump.core.maneuver.Maneuver.goal_margin`).  A system may offer both
at once as an optional method ``margin_bounds(centres, half_widths) -> (margin at the
centres, upper, weights)``; the certifier then uses it (one evaluation instead of two).
The margin of the certificate is :math:`-m`, positive inside the preimage (for the climber,
the catch margin in metres), so the certificate proves :math:`-m >` ``min_margin`` on the
whole polytope.

Argument
--------
The certifier covers the polytope's bounding box with cells (``initial_cells`` per axis),
drops cells that one facet separates from the polytope, accepts a cell when the bound of
its margin exceeds the target, and otherwise halves it along the axis of the largest
weight the system returns.  Cells are widened by a hair (relative 1e-9, absolute 1e-12) so
that the accepted cells cover every point despite floating-point gaps between them.  Every
point of the polytope -- boundary and interior alike, so the preimage cannot have a hole
inside it -- then lies in an accepted cell.  A cell centre inside the polytope whose
margin is below ``-distance_tol`` is a counterexample.

Boundary points are evaluated first, so that a polytope that leaves the preimage is
rejected quickly with its worst boundary point: in two dimensions the vertices and points
along the edges; in more, the vertices (when the polytope has few facets) and points where
rays from the Chebyshev centre in quasi-random directions (Halton) leave the polytope.

For the climbing robot the bound is the Lipschitz argument of
:meth:`robustjump.climbing.robot.ClimbingRobot.margin_upper_bound`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import HalfspaceIntersection, QhullError
from scipy.special import ndtri

from robustjump.core import checks
from robustjump.core.maneuver import Maneuver
from robustjump.core.polytope import Polytope
from robustjump.core.record import Record
from robustjump.core.solvers import solve_lp
from robustjump.errors import DimensionError, RegionError, shorten

__all__ = ["Certificate", "certify_polytope", "bounding_box", "boundary_samples",
           "polytope_vertices"]

FloatArray = NDArray[np.float64]

#: Facets up to which the vertices of a polytope in more than two dimensions are enumerated.
_MAX_VERTEX_FACETS = 40


@dataclass(frozen=True)
class Certificate(Record):
    """Outcome of :func:`certify_polytope`.

    Attributes
    ----------
    certified : bool
        Whether every point of the polytope is proven to have margin > ``min_margin``.
    margin_lower_bound : float
        Rigorous lower bound of the catch margin (``-goal_margin``) over the polytope
        (``nan`` if not certified).
    min_sampled_margin : float
        Smallest margin evaluated at a point of the polytope (an upper bound of the true
        minimum), m.
    worst_point : tuple of float
        Where ``min_sampled_margin`` was found.
    lipschitz : tuple of float
        Largest Lipschitz constants used (weight per half-width), per state coordinate.
    initial_spacing, finest_spacing : tuple of float
        Cell sizes at the start and the smallest accepted, per axis.
    cells : int
        Accepted cells covering the polytope.
    evaluations : int
        Cells bounded plus boundary points evaluated.
    min_margin : float
        Margin the certificate had to prove, m.
    reason : str
        ``"certified"`` or why not (``"counterexample"``, ``"resolution"``).
    """

    certified: bool
    margin_lower_bound: float
    min_sampled_margin: float
    worst_point: tuple[float, ...]
    lipschitz: tuple[float, ...]
    initial_spacing: tuple[float, ...]
    finest_spacing: tuple[float, ...]
    cells: int
    evaluations: int
    min_margin: float
    reason: str

    @property
    def margin(self) -> float:
        """The certified margin: ``margin_lower_bound`` (m)."""
        return self.margin_lower_bound

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return {
            "certified": self.certified,
            "margin_lower_bound": self.margin_lower_bound,
            "min_sampled_margin": self.min_sampled_margin,
            "worst_point": list(self.worst_point),
            "lipschitz": list(self.lipschitz),
            "initial_spacing": list(self.initial_spacing),
            "finest_spacing": list(self.finest_spacing),
            "cells": self.cells,
            "evaluations": self.evaluations,
            "min_margin": self.min_margin,
            "reason": self.reason,
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Certificate:
        """Inverse of :meth:`to_dict`."""
        tup = ("worst_point", "lipschitz", "initial_spacing", "finest_spacing")
        kw: dict[str, Any] = {k: (tuple(v) if k in tup else v) for k, v in data.items()}
        if kw.get("margin_lower_bound") is None:
            kw["margin_lower_bound"] = float("nan")
        return cls(**kw)

    def describe(self) -> str:
        """One-line human-readable summary."""
        pt = ", ".join(f"{v:.6g}" for v in self.worst_point)
        if self.certified:
            lips = ", ".join(f"{v:.3g}" for v in self.lipschitz)
            cells = " x ".join(f"{v:.2e}" for v in self.finest_spacing)
            return (
                f"certified: -goal_margin >= {self.margin_lower_bound:.3e} everywhere "
                f"(smallest sampled {self.min_sampled_margin:.3e} at ({pt}); Lipschitz "
                f"{lips} per unit of each coordinate; finest cells {cells}; "
                f"{self.evaluations} evaluations)"
            )
        return (
            f"not certified ({self.reason}): -goal_margin {self.min_sampled_margin:.3e} at "
            f"({pt})"
        )


def bounding_box(poly: Polytope) -> tuple[FloatArray, FloatArray]:
    """Smallest axis-aligned box around a bounded polytope: ``(lo, hi)``.

    From the vertices in two dimensions, else from ``2 n`` linear programs.
    """
    checks.instance(poly, "poly", Polytope)
    if poly.dim == 2:
        V = np.asarray(poly.vertices(), dtype=float)
        return V.min(axis=0), V.max(axis=0)
    n = poly.dim
    F, g = np.asarray(poly.F, float), np.asarray(poly.g, float)
    lo, hi = np.empty(n), np.empty(n)
    free = np.full(n, np.inf)
    for i in range(n):
        for sign, out in ((1.0, lo), (-1.0, hi)):
            cost = np.zeros(n)
            cost[i] = sign
            res = solve_lp(cost, F, np.full(g.size, -np.inf), g, -free, free)
            if res.status != "optimal" or res.x is None:
                raise RegionError(f"cannot bound the polytope along axis {i}: {res.status}")
            out[i] = res.x[i]
    return lo, hi


def polytope_vertices(poly: Polytope, centre: ArrayLike) -> FloatArray:
    """Vertices of a bounded full-dimensional polytope with a strictly interior ``centre``.

    Raises
    ------
    RegionError
        If Qhull cannot compute them: the polytope is too thin or too elongated for its
        precision.
    """
    checks.instance(poly, "poly", Polytope)
    c = checks.state(centre, poly.dim, "centre")
    F, g = np.asarray(poly.F, float), np.asarray(poly.g, float)
    try:
        hs = HalfspaceIntersection(np.hstack([F, -g[:, None]]), c)
    except QhullError as err:
        lines = str(err).strip().splitlines()
        first = lines[0] if lines else type(err).__name__
        raise RegionError(f"the {poly.dim}-D polytope of {g.size} facets is too thin or too "
                          f"elongated for its vertices to be computed (Qhull: "
                          f"{shorten(first, 120)})") from err
    return np.asarray(hs.intersections, dtype=float)


def boundary_samples(poly: Polytope, spacing: float = 2e-3, count: int = 256) -> FloatArray:
    """Points on the boundary of a bounded polytope (see the module notes).

    Parameters
    ----------
    poly : Polytope
    spacing : float
        Two dimensions: distance between points along each edge.
    count : int
        More dimensions: number of rays from the Chebyshev centre.

    Returns
    -------
    ndarray, shape (k, n)
    """
    checks.instance(poly, "poly", Polytope)
    spacing = checks.positive(spacing, "spacing")
    count = checks.integer(count, "count", 1, 10**7)
    if poly.dim == 2:
        V = np.asarray(poly.vertices(), dtype=float)
        pts = [V]
        for i in range(V.shape[0]):
            a, b = V[i], V[(i + 1) % V.shape[0]]
            k = max(2, int(np.ceil(np.linalg.norm(b - a) / spacing)) + 1)
            s = np.linspace(0.0, 1.0, k)[1:-1, None]
            pts.append(a + s * (b - a))
        return np.concatenate(pts)
    n = poly.dim
    F, g = np.asarray(poly.F, float), np.asarray(poly.g, float)
    centre, radius = poly.chebyshev_center()
    centre = np.asarray(centre, dtype=float)
    out = []
    if radius > 0.0 and g.size <= _MAX_VERTEX_FACETS:
        out.append(polytope_vertices(poly, centre))
    # quasi-random directions: Halton points mapped to the sphere through the normal law
    # (scipy.stats takes most of a second to import: loaded on the first call)
    from scipy.stats import qmc

    u = qmc.Halton(d=n, scramble=False).random(int(count) + 1)[1:]
    d = ndtri(np.clip(u, 1e-12, 1.0 - 1e-12))
    d /= np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-300)
    Fd = d @ F.T  # (count, m)
    slack = g - F @ centre
    with np.errstate(divide="ignore"):
        steps = np.where(Fd > 0.0, slack[None, :] / Fd, np.inf)
    s = steps.min(axis=1)
    ok = np.isfinite(s)
    out.append(centre + s[ok, None] * d[ok])
    return np.concatenate(out) if out else np.zeros((0, n))


def certify_polytope(
    system: Maneuver,
    polytope: Polytope,
    *,
    min_margin: float = 0.0,
    distance_tol: float = 1e-9,
    initial_cells: int = 16,
    max_depth: int = 40,
    max_evaluations: int = 2_000_000,
    boundary_spacing: float = 2e-3,
    boundary_count: int = 256,
    target_fraction: float = 0.5,
) -> Certificate:
    """Prove that every state of a bounded polytope lies in the system's goal preimage.

    See the module notes for the argument.

    Parameters
    ----------
    system : Maneuver
        Supplies ``goal_margin`` and ``margin_upper_bound``.
    polytope : Polytope
        Bounded polytope of states, of the system's state dimension.
    min_margin : float
        The certificate proves ``-goal_margin > min_margin`` on the whole polytope.
    distance_tol : float
        Accuracy of ``goal_margin``; a sampled margin below ``-distance_tol`` is a
        counterexample.
    initial_cells : int
        Cells per axis of the first cover of the polytope's bounding box.
    max_depth : int
        Cap on halvings of a cell.
    max_evaluations : int
        Cap on bounded cells (plus boundary samples).
    boundary_spacing : float
        Two dimensions: spacing of the edge samples evaluated first.
    boundary_count : int
        More dimensions: number of boundary rays evaluated first.
    target_fraction : float
        The cells are refined until their bound exceeds
        ``max(min_margin, target_fraction * smallest margin sampled so far)``, so the
        certified lower bound is a meaningful fraction of the true minimum, not just
        above ``min_margin``.  0 proves only ``margin > min_margin`` (fewest evaluations).

    Returns
    -------
    Certificate
        ``certified`` is False (with the worst point) when the polytope leaves the
        preimage or the cap on depth/evaluations is hit.

    Raises
    ------
    DimensionError
        If the polytope's dimension is not the system's state dimension.
    RegionError
        If the polytope is empty or unbounded.
    """
    checks.maneuver(system)
    n = int(system.state_dim)
    if polytope.dim != n:
        raise DimensionError(
            f"polytope must be {n}-D like the system's state, got dimension {polytope.dim}"
        )
    if polytope.is_empty():
        raise RegionError("polytope is empty")
    if not polytope.is_bounded():
        raise RegionError("polytope is unbounded; certification needs a bounded polytope")
    F, g = np.asarray(polytope.F, float), np.asarray(polytope.g, float)
    absF = np.abs(F)
    g_tol = 1e-12 * (1.0 + np.abs(g))

    def catch_margin(X: FloatArray) -> FloatArray:
        return -np.asarray(system.goal_margin(X), dtype=float).reshape(-1)

    # optional: the margin at the centres and the bound over the cells from one evaluation
    both = getattr(system, "margin_bounds", None)

    edge = boundary_samples(polytope, boundary_spacing, boundary_count)
    edge_margin = catch_margin(edge)
    evaluations = edge.shape[0]
    k = int(np.argmin(edge_margin))
    worst_margin, worst_point = float(edge_margin[k]), edge[k]

    lo, hi = bounding_box(polytope)
    # a cover of the bounding box, slightly enlarged so that rounding leaves no gap
    init_half = (np.maximum(hi - lo, 1e-12) / (2.0 * initial_cells)) * (1.0 + 1e-9) + 1e-12
    mid = 0.5 * (lo + hi)
    offsets = 2.0 * (np.arange(initial_cells) - 0.5 * (initial_cells - 1))
    axes = [mid[i] + offsets * init_half[i] for i in range(n)]
    centres = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, n)
    half = np.tile(init_half, (centres.shape[0], 1))
    lower_min = math.inf
    finest = init_half * 2.0
    lips = np.zeros(n)
    accepted = 0
    reason = "certified"
    depth = 0

    def _result(certified: bool, reason: str) -> Certificate:
        return Certificate(
            certified=certified,
            margin_lower_bound=float(lower_min) if certified else float("nan"),
            min_sampled_margin=worst_margin,
            worst_point=tuple(float(v) for v in worst_point),
            lipschitz=tuple(float(v) for v in lips),
            initial_spacing=tuple(float(v) for v in 2 * init_half),
            finest_spacing=tuple(float(v) for v in finest),
            cells=accepted,
            evaluations=evaluations,
            min_margin=float(min_margin),
            reason=reason,
        )

    if worst_margin < -distance_tol:
        return _result(False, "counterexample")

    while centres.shape[0]:
        # drop cells that one facet strictly separates from the polytope
        meets = np.all(centres @ F.T - half @ absF.T <= g + g_tol, axis=1)
        centres, half = centres[meets], half[meets]
        if not centres.shape[0]:
            break
        if evaluations + centres.shape[0] > max_evaluations or depth > max_depth:
            return _result(False, "resolution")
        # cells are closed and tile their parent up to rounding: widen them by a hair so
        # that the accepted cells cover every point despite floating-point gaps between them
        wide = half * (1.0 + 1e-9) + 1e-12
        inside = np.flatnonzero(np.all(centres @ F.T <= g, axis=1))
        if both is not None:
            m_c, upper, weights = both(centres, wide)
            margin = -np.asarray(m_c, dtype=float)[inside]
        else:
            upper, weights = system.margin_upper_bound(centres, wide)
            margin = catch_margin(centres[inside]) if inside.size else np.zeros(0)
        upper = np.asarray(upper, dtype=float)
        weights = np.asarray(weights, dtype=float).reshape(-1, n)
        lower = -upper
        evaluations += centres.shape[0]
        if inside.size:
            j = int(np.argmin(margin))
            if margin[j] < worst_margin:
                worst_margin, worst_point = float(margin[j]), centres[inside[j]]
        if worst_margin < -distance_tol:
            return _result(False, "counterexample")
        target = max(float(min_margin), target_fraction * worst_margin)
        ok = lower > target
        if np.any(ok):
            accepted += int(ok.sum())
            lower_min = min(lower_min, float(lower[ok].min()))
            finest = np.minimum(finest, 2.0 * half[ok].min(axis=0))
            lips = np.maximum(lips, (weights[ok] / wide[ok]).max(axis=0))
        todo = ~ok
        centres, half, weights = centres[todo], half[todo], weights[todo]
        # halve each remaining cell along the axis with the largest weight
        axis = np.argmax(weights, axis=1)
        rows = np.arange(half.shape[0])
        step = np.zeros_like(half)
        step[rows, axis] = 0.5 * half[rows, axis]
        new_half = half - step
        centres = np.concatenate([centres - step, centres + step])
        half = np.concatenate([new_half, new_half])
        depth += 1
    return _result(True, reason)
