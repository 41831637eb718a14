r"""Certified convex subset of the goal preimage around the nominal detach state.

Section 4 of the paper synthesises inside a convex subset :math:`F x \le g` of the goal
preimage but does not say how to build it.  This module builds it in three stages.

1. **Neighbourhood.**  A box of half-widths ``[region] half_widths`` about the nominal
   state is the domain; the goal preimage's complement inside the box is sampled on a
   grid (every grid state whose catch margin is below ``obstacle_margin``) and refined
   onto the level set ``margin = obstacle_margin`` by bisection along the grid lines.
2. **IRIS** (Deits & Tedrake, *Computing large convex regions of obstacle-free space
   through semidefinite programming*, WAFR 2014), written here for point obstacles in any
   dimension: starting from an ellipsoid at a seed, alternate (a) separating hyperplanes --
   take the obstacle point closest to the ellipsoid in its own metric, add the hyperplane
   tangent to the grown ellipsoid through that point, drop every point it separates,
   repeat -- and (b) the maximum-volume ellipsoid inscribed in the resulting polytope
   (:func:`robustjump.core.ellipsoid.max_volume_inscribed_ellipsoid`).  An iterate that no
   longer contains the nominal state is discarded (IRIS's containment rule).
3. **Certification** (:func:`certify_polytope`) against the exact catch distance, and
   **selection for robustness** (:func:`convex_subset`).  Candidates differ in the seed
   ellipsoid's long axis (the preimage's principal axis, or the swing vector field at the
   nominal state under torque -max, 0, +max), its stretch, the seed point and the
   iteration cap.  Each one's ``most_robust`` window on the model linearised at the
   nominal state is computed; candidates are certified -- shrunk about the nominal state
   until they pass -- in decreasing order of (window, area), and the longest certified
   window is kept (ties: the larger area).  A candidate whose uncertified window and area
   cannot beat the best certified one is not certified ("dominated"): shrinking never
   lengthens a window, so the choice is the one certifying every candidate would make.

Certification argument
----------------------
Let :math:`q(x, t) = p(x, t) - p_B`, with :math:`p(x, t)` the catching end at flight time
:math:`t` after detaching in :math:`x = (\theta_0, \dot\theta_0)`.  A state is in the goal
preimage exactly when :math:`|q(x, t)| \le \varepsilon` for some flight time (after the
flight end of :mod:`robustjump.climbing.preimage` no end comes that close), and then its catch
margin :math:`m(x) = \varepsilon - d(x)` satisfies :math:`m(x) \ge \varepsilon - |q(x, t)|`.
Take any state :math:`c` and its catch time :math:`t_c`.  By the mean-value theorem along
the segment from :math:`c` to :math:`x`,

.. math::

   |q(x, t_c)| \le |q(c, t_c)| + L_\theta |\Delta\theta_0|
                 + L_{\dot\theta} |\Delta\dot\theta_0|,
   \qquad L_\theta = \tfrac L2 (2 + |\dot\theta_0|_{\max} t_c),
   \quad L_{\dot\theta} = L t_c,

because :math:`\partial p/\partial\theta_0 = \tfrac L2(u^\perp(\theta_0) - \dot\theta_0 t\,
u(\theta_0) \pm u^\perp(\theta_0 + \dot\theta_0 t))` and :math:`\partial p/\partial\dot\theta_0
= \tfrac L2 t\,(u^\perp(\theta_0) \pm u^\perp(\theta_0 + \dot\theta_0 t))` with unit vectors
:math:`u, u^\perp`.  So on a cell :math:`c \pm r`, whenever the right-hand side is
:math:`\ge 0`,

.. math::

   m(x) \ge \varepsilon - |q(c, t_c)| - L_\theta r_\theta - L_{\dot\theta} r_{\dot\theta},

with :math:`|\dot\theta_0|_{\max} = |\dot\theta_c| + r_{\dot\theta}`.  The bound uses
:math:`|q(c, t_c)|` recomputed from the closed-form flight, so it does not depend on how
accurately :math:`t_c` minimises the distance.  The certifier covers the polytope's
bounding box with cells, drops cells that one facet separates from the polytope, accepts
a cell when its bound exceeds the target margin, and otherwise halves it along the axis
with the larger Lipschitz term.  Every point of the polytope -- boundary and interior
alike, so the preimage cannot have a hole inside it -- then lies in an accepted cell.  A
cell centre inside the polytope whose margin is below ``-distance_tol`` is a
counterexample.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robustjump.core.ellipsoid import Ellipsoid, max_volume_inscribed_ellipsoid
from robustjump.core.polytope import Polytope
from robustjump.errors import CertificationError, DimensionError, InfeasibleError, RegionError

__all__ = [
    "ObstacleSample",
    "IrisResult",
    "Certificate",
    "ConvexSubsetResult",
    "sample_obstacles",
    "separating_hyperplanes",
    "iris",
    "certify_polytope",
    "robust_window",
    "convex_subset",
    "user_subset",
]

FloatArray = NDArray[np.float64]
MarginFn = Callable[[FloatArray], FloatArray]


# =========================================================================== obstacles
@dataclass(frozen=True)
class ObstacleSample:
    """States of a box sampled for IRIS.

    Attributes
    ----------
    obstacles : ndarray, shape (k, n)
        Grid states with margin below the level (see ``interior_stride``), and level-set
        points on the obstacle side.
    free : ndarray, shape (j, n)
        Grid states with margin at or above the level.
    free_mask : ndarray of bool, shape ``shape``
        Which grid states are free (grid axis k is ``linspace(lo[k], hi[k], shape[k])``).
    lo, hi : ndarray, shape (n,)
        The box.
    shape : tuple of int
        Grid points per axis.
    level : float
        Margin threshold; states below it are obstacles.
    evaluations : int
        Margin evaluations spent.
    """

    obstacles: FloatArray
    free: FloatArray
    free_mask: NDArray[np.bool_]
    lo: FloatArray
    hi: FloatArray
    shape: tuple[int, ...]
    level: float
    evaluations: int


def sample_obstacles(
    margin: MarginFn,
    lo: ArrayLike,
    hi: ArrayLike,
    shape: Sequence[int],
    *,
    level: float = 0.0,
    refine_steps: int = 30,
    interior_stride: int = 4,
) -> ObstacleSample:
    """Sample ``{x in box : margin(x) < level}`` on a grid, refined onto its boundary.

    Parameters
    ----------
    margin : callable
        Vectorised function, states of shape (k, n) -> margins of shape (k,); the free
        set is ``margin >= level``.
    lo, hi : array_like, shape (n,)
        The box.
    shape : sequence of int
        Grid points per axis (each >= 2).
    level : float
        Threshold.
    refine_steps : int
        Bisection steps placing a point on the level set between every pair of grid
        neighbours (along each axis) that straddles it; the obstacle-side end of the final
        bracket is kept, so every returned obstacle has ``margin < level``.
    interior_stride : int
        Obstacle grid states with a free grid neighbour (any of the 3^n - 1 around them)
        are all kept; the others, farther inside the obstacle region, only on every
        ``interior_stride``-th grid line of each axis (1 keeps all).

    Returns
    -------
    ObstacleSample
    """
    lo = np.asarray(lo, dtype=float).reshape(-1)
    hi = np.asarray(hi, dtype=float).reshape(-1)
    n = lo.size
    shape = tuple(int(s) for s in shape)
    if hi.size != n or len(shape) != n:
        raise DimensionError(f"lo, hi and shape must have the same length, got {n}, {hi.size}, "
                             f"{len(shape)}")
    if np.any(hi <= lo):
        raise RegionError(f"box must have lo < hi, got lo={lo.tolist()}, hi={hi.tolist()}")
    if min(shape) < 2:
        raise RegionError(f"shape must have >= 2 points per axis, got {list(shape)}")
    axes = [np.linspace(lo[k], hi[k], shape[k]) for k in range(n)]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1)  # shape + (n,)
    values = np.asarray(margin(grid.reshape(-1, n)), dtype=float).reshape(shape) - level
    evaluations = int(values.size)
    bad = values < 0.0
    starts: list[FloatArray] = []
    ends: list[FloatArray] = []
    for k in range(n):
        a = [slice(None)] * n
        b = [slice(None)] * n
        a[k] = slice(0, -1)
        b[k] = slice(1, None)
        cross = bad[tuple(a)] != bad[tuple(b)]
        if not np.any(cross):
            continue
        pa, pb = grid[tuple(a)][cross], grid[tuple(b)][cross]
        obstacle_first = bad[tuple(a)][cross]
        # order each pair as (obstacle end, free end)
        starts.append(np.where(obstacle_first[:, None], pa, pb))
        ends.append(np.where(obstacle_first[:, None], pb, pa))
    refined = np.empty((0, n))
    if starts:
        out = np.concatenate(starts)
        inn = np.concatenate(ends)
        for _ in range(refine_steps):
            mid = 0.5 * (out + inn)
            vm = np.asarray(margin(mid), dtype=float) - level
            evaluations += int(mid.shape[0])
            is_bad = vm < 0.0
            out = np.where(is_bad[:, None], mid, out)
            inn = np.where(is_bad[:, None], inn, mid)
        refined = out
    flat = grid.reshape(-1, n)
    free = ~bad
    padded = np.pad(free, 1, constant_values=False)
    near_free = np.zeros_like(bad)
    for offset in np.ndindex(*([3] * n)):
        if all(o == 1 for o in offset):
            continue
        near_free |= padded[tuple(slice(o, o + shape[k]) for k, o in enumerate(offset))]
    stride = max(1, int(interior_stride))
    on_subgrid = np.ones(shape, dtype=bool)
    for k in range(n):
        idx = [None] * n
        idx[k] = slice(None)
        on_subgrid &= (np.arange(shape[k]) % stride == 0)[tuple(idx)]
    keep = bad & (near_free | on_subgrid)
    obstacles = np.concatenate([flat[keep.reshape(-1)], refined])
    return ObstacleSample(
        obstacles=obstacles,
        free=flat[~bad.reshape(-1)],
        free_mask=~bad,
        lo=lo,
        hi=hi,
        shape=shape,
        level=float(level),
        evaluations=evaluations,
    )


# =========================================================================== IRIS
@dataclass(frozen=True)
class IrisResult:
    """Result of :func:`iris`.

    Attributes
    ----------
    polytope : Polytope
        The obstacle-free polytope (domain rows included, redundant rows removed).
    ellipsoid : Ellipsoid
        The last inscribed ellipsoid.
    iterations : int
        Hyperplane/ellipsoid rounds whose polytope was kept.
    log_dets : tuple of float
        :math:`\\log\\det C` of the seed ellipsoid and of every inscribed ellipsoid.
    termination : str
        ``"converged"``, ``"max_iterations"`` or ``"containment"`` (the next polytope
        would have lost a point that must stay inside).
    """

    polytope: Polytope
    ellipsoid: Ellipsoid
    iterations: int
    log_dets: tuple[float, ...]
    termination: str

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return {
            "polytope": self.polytope.to_dict(),
            "ellipsoid": self.ellipsoid.to_dict(),
            "iterations": self.iterations,
            "log_dets": list(self.log_dets),
            "termination": self.termination,
        }


def separating_hyperplanes(
    ellipsoid: Ellipsoid, obstacles: ArrayLike
) -> tuple[FloatArray, FloatArray]:
    """IRIS step (a): hyperplanes separating point obstacles from an ellipsoid.

    Repeatedly takes the remaining obstacle closest to the ellipsoid in its metric
    :math:`\\|C^{-1}(p - d)\\|`, adds the hyperplane through it tangent to the ellipsoid
    grown to reach it, and drops every obstacle on or beyond that hyperplane.

    Parameters
    ----------
    ellipsoid : Ellipsoid
        No obstacle may lie strictly inside it.
    obstacles : array_like, shape (k, n)

    Returns
    -------
    A : ndarray, shape (q, n)
    b : ndarray, shape (q,)
        Unit-normal rows: the ellipsoid lies in ``A x <= b``, every obstacle violates or
        meets at least one row.
    """
    P = np.asarray(obstacles, dtype=float).reshape(-1, ellipsoid.dim)
    Cinv = np.linalg.inv(ellipsoid.C)
    Y = (P - ellipsoid.d) @ Cinv.T
    dist = np.linalg.norm(Y, axis=1)
    if P.shape[0] and dist.min() < 1.0 - 1e-9:
        raise RegionError("an obstacle lies inside the ellipsoid; cannot separate it")
    remaining = np.argsort(dist, kind="stable")
    rows: list[FloatArray] = []
    offsets: list[float] = []
    while remaining.size:
        i = remaining[0]
        a = Cinv.T @ Y[i]
        a = a / np.linalg.norm(a)
        b = float(a @ P[i])
        rows.append(a)
        offsets.append(b)
        keep = P[remaining] @ a < b
        keep[0] = False
        remaining = remaining[keep]
    n = ellipsoid.dim
    return np.array(rows).reshape(-1, n), np.array(offsets)


def _irredundant(poly: Polytope) -> Polytope:
    """Drop redundant rows: in 2-D keep the rows holding an edge, else one LP per row."""
    if poly.dim != 2:
        return poly.remove_redundant()
    F, g = np.asarray(poly.F, float), np.asarray(poly.g, float)
    norms = np.linalg.norm(F, axis=1)
    F, g = F / norms[:, None], g / norms
    V = np.asarray(poly.vertices(), float)
    scale = max(1.0, float(np.max(np.abs(V))))
    on = np.abs(V @ F.T - g) <= 1e-9 * scale  # (vertices, rows)
    keep = on.sum(axis=0) >= 2
    # exact duplicates: keep the first
    _, first = np.unique(np.round(np.hstack([F, g[:, None]]), 12), axis=0, return_index=True)
    unique = np.zeros(F.shape[0], dtype=bool)
    unique[first] = True
    keep &= unique
    return Polytope(F[keep], g[keep])


def _inscribed_scale(C: FloatArray, d: FloatArray, F: FloatArray, g: FloatArray,
                     obstacles: FloatArray) -> float:
    """Largest factor s with the ellipsoid (s C, d) inside {F x <= g} and obstacle-free."""
    slack = g - F @ d
    if np.any(slack <= 0.0):
        raise RegionError("the IRIS seed must lie strictly inside the domain")
    s = float(np.min(slack / np.linalg.norm(F @ C, axis=1)))
    if obstacles.shape[0]:
        y = np.linalg.solve(C, (obstacles - d).T).T
        s = min(s, float(np.min(np.linalg.norm(y, axis=1))))
    if s <= 0.0:
        raise RegionError("the IRIS seed is an obstacle point")
    return s


def iris(
    obstacles: ArrayLike,
    domain: Polytope,
    seed: ArrayLike,
    *,
    metric: ArrayLike | None = None,
    contain: ArrayLike | None = None,
    max_iterations: int = 10,
    rel_tol: float = 2e-2,
    gap_tol: float = 1e-4,
) -> IrisResult:
    """IRIS: a large convex polytope in ``domain`` free of the point ``obstacles``.

    Parameters
    ----------
    obstacles : array_like, shape (k, n)
        Points the polytope must exclude (they may lie on its boundary).
    domain : Polytope
        Bounded domain (e.g. the neighbourhood box).
    seed : array_like, shape (n,)
        Centre of the seed ellipsoid; strictly inside the domain, not an obstacle.
    metric : array_like, shape (n, n), optional
        Shape of the seed ellipsoid (symmetric positive definite); it decides which
        obstacles the first hyperplanes are drawn through.  Defaults to the identity.
    contain : array_like, shape (j, n) or (n,), optional
        Points every kept polytope must contain (default: the seed).  An iterate that
        loses one ends the iteration and the previous polytope is returned.
    max_iterations : int
        Cap on hyperplane/ellipsoid rounds (>= 1).
    rel_tol : float
        Stop when the inscribed ellipsoid's volume grows by less than this fraction.
    gap_tol : float
        Optimality tolerance of the inscribed-ellipsoid solves.

    Returns
    -------
    IrisResult

    Raises
    ------
    RegionError
        If the seed is not strictly inside the domain, is an obstacle, or the first
        polytope does not contain the points of ``contain``.
    """
    d = np.asarray(seed, dtype=float).reshape(-1)
    n = d.size
    if domain.dim != n:
        raise DimensionError(f"domain has dimension {domain.dim}, seed has {n}")
    P = np.asarray(obstacles, dtype=float).reshape(-1, n)
    if max_iterations < 1:
        raise RegionError(f"max_iterations must be >= 1, got {max_iterations}")
    C = np.eye(n) if metric is None else np.asarray(metric, dtype=float)
    if C.shape != (n, n):
        raise DimensionError(f"metric must have shape ({n}, {n}), got {C.shape}")
    keep_in = d[None, :] if contain is None else np.asarray(contain, float).reshape(-1, n)
    Fd = np.asarray(domain.F, float)
    gd = np.asarray(domain.g, float)
    Fd_norm = Fd / np.linalg.norm(Fd, axis=1)[:, None]
    gd_norm = gd / np.linalg.norm(Fd, axis=1)
    P = P[np.all(P @ Fd_norm.T <= gd_norm + 1e-12, axis=1)]  # obstacles outside need nothing
    ell = Ellipsoid(C * 0.5 * _inscribed_scale(C, d, Fd_norm, gd_norm, P), d)
    log_dets = [ell.log_det]
    best: Polytope | None = None
    best_ell = ell
    termination = "max_iterations"
    iterations = 0
    for _ in range(max_iterations):
        A, b = separating_hyperplanes(ell, P)
        F = np.vstack([A, Fd_norm])
        g = np.concatenate([b, gd_norm])
        if np.any(keep_in @ F.T > g - 1e-12):
            if best is None:
                raise RegionError(
                    "the first IRIS polytope does not contain the required point(s) "
                    f"{keep_in.tolist()}; choose a seed nearer to them"
                )
            termination = "containment"
            break
        best = _irredundant(Polytope(F, g))
        iterations += 1
        mvie = max_volume_inscribed_ellipsoid(best.F, best.g, start=ell.scaled(0.99),
                                              gap_tol=gap_tol)
        growth = math.exp(mvie.log_det - log_dets[-1]) - 1.0
        ell = mvie.ellipsoid
        best_ell = ell
        log_dets.append(mvie.log_det)
        if growth < rel_tol:
            termination = "converged"
            break
    assert best is not None  # the loop runs at least once
    return IrisResult(
        polytope=best,
        ellipsoid=best_ell,
        iterations=iterations,
        log_dets=tuple(log_dets),
        termination=termination,
    )


# =========================================================================== certification
@dataclass(frozen=True)
class Certificate:
    """Outcome of :func:`certify_polytope`.

    Attributes
    ----------
    certified : bool
        Whether every point of the polytope is proven to have margin > ``min_margin``.
    margin_lower_bound : float
        Rigorous lower bound of the catch margin over the polytope, m (``nan`` if not
        certified).
    min_sampled_margin : float
        Smallest margin evaluated at a point of the polytope (an upper bound of the true
        minimum), m.
    worst_point : tuple of float
        Where ``min_sampled_margin`` was found.
    lipschitz : tuple of float
        Largest Lipschitz weights used, m per rad and m per rad/s.
    initial_spacing, finest_spacing : tuple of float
        Cell sizes at the start and the smallest accepted, per axis.
    cells : int
        Accepted cells covering the polytope.
    evaluations : int
        Catch-distance evaluations spent.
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
        kw = {k: (tuple(v) if k in tup else v) for k, v in data.items()}
        if kw.get("margin_lower_bound") is None:
            kw["margin_lower_bound"] = float("nan")
        return cls(**kw)

    def describe(self) -> str:
        """One-line human-readable summary."""
        pt = ", ".join(f"{v:.6g}" for v in self.worst_point)
        if self.certified:
            return (
                f"certified: catch margin >= {self.margin_lower_bound:.3e} m everywhere "
                f"(smallest sampled {self.min_sampled_margin:.3e} m at ({pt}); Lipschitz "
                f"{self.lipschitz[0]:.3g} m/rad, {self.lipschitz[1]:.3g} m/(rad/s); finest "
                f"cells {self.finest_spacing[0]:.2e} x {self.finest_spacing[1]:.2e}; "
                f"{self.evaluations} evaluations)"
            )
        return (
            f"not certified ({self.reason}): margin {self.min_sampled_margin:.3e} m at "
            f"({pt})"
        )


def _polytope_bbox(poly: Polytope) -> tuple[FloatArray, FloatArray]:
    V = np.asarray(poly.vertices(), dtype=float)
    return V.min(axis=0), V.max(axis=0)


def _cell_bounds(robot, centres: FloatArray, half: FloatArray) -> tuple[FloatArray, ...]:
    """Margin at cell centres, its rigorous lower bound on each cell, Lipschitz weights."""
    from robustjump.climbing.preimage import catch_distance

    th, om = centres[:, 0], centres[:, 1]
    cd = catch_distance(robot, th, om)
    t = np.asarray(cd.time, dtype=float)
    p = robot.flight_end(th, om, t)
    f = np.hypot(p[:, 0] - robot.peg_offset[0], p[:, 1] - robot.peg_offset[1])
    h = 0.5 * robot.length
    # cells are closed and tile their parent up to rounding: widen them by a hair so that
    # the accepted cells cover every point despite floating-point gaps between them
    half = half * (1.0 + 1e-9) + 1e-12
    l_th = h * (2.0 + (np.abs(om) + half[:, 1]) * t)
    l_om = 2.0 * h * t
    terms = np.stack([l_th * half[:, 0], l_om * half[:, 1]], axis=1)
    # rounding of f, computed with the closed-form flight, is far below 1e-12 m
    lower = robot.catch_radius - f - terms.sum(axis=1) - 1e-12
    margin = robot.catch_radius - np.asarray(cd.distance, dtype=float)
    return margin, lower, l_th, l_om, terms


def _boundary_samples(poly: Polytope, spacing: float) -> FloatArray:
    V = np.asarray(poly.vertices(), dtype=float)
    pts = [V]
    for i in range(V.shape[0]):
        a, b = V[i], V[(i + 1) % V.shape[0]]
        k = max(2, int(np.ceil(np.linalg.norm(b - a) / spacing)) + 1)
        s = np.linspace(0.0, 1.0, k)[1:-1, None]
        pts.append(a + s * (b - a))
    return np.concatenate(pts)


def certify_polytope(
    robot,
    polytope: Polytope,
    *,
    min_margin: float = 0.0,
    distance_tol: float = 1e-9,
    initial_cells: int = 16,
    max_depth: int = 40,
    max_evaluations: int = 2_000_000,
    boundary_spacing: float = 2e-3,
    target_fraction: float = 0.5,
) -> Certificate:
    """Prove that every state of a 2-D polytope lies in the goal preimage.

    See the module docstring for the argument.  Vertices and edge points (spacing
    ``boundary_spacing``) are evaluated first, so a polytope that leaves the preimage is
    rejected quickly with its worst boundary point.

    Parameters
    ----------
    robot : ClimbingRobot
        The robot and jump (catch radius, peg, catching end).
    polytope : Polytope
        Bounded 2-D polytope in absolute coordinates ``(theta0, thetadot0)``.
    min_margin : float
        The certificate proves ``margin > min_margin`` (m) on the whole polytope.
    distance_tol : float
        Accuracy of :func:`robustjump.climbing.preimage.catch_distance`; a sampled margin below
        ``-distance_tol`` is a counterexample.
    initial_cells : int
        Cells per axis of the first cover of the polytope's bounding box.
    max_depth : int
        Cap on halvings of a cell.
    max_evaluations : int
        Cap on catch-distance evaluations.
    boundary_spacing : float
        Spacing of the edge samples evaluated first.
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
    """
    from robustjump.climbing.preimage import catch_distance

    if polytope.dim != 2:
        raise DimensionError(f"polytope must be 2-D (theta0, thetadot0), got {polytope.dim}")
    if polytope.is_empty():
        raise RegionError("polytope is empty")
    if not polytope.is_bounded():
        raise RegionError("polytope is unbounded; certification needs a bounded polytope")
    F, g = np.asarray(polytope.F, float), np.asarray(polytope.g, float)
    absF = np.abs(F)
    g_tol = 1e-12 * (1.0 + np.abs(g))

    edge = _boundary_samples(polytope, boundary_spacing)
    edge_margin = robot.catch_radius - np.asarray(
        catch_distance(robot, edge[:, 0], edge[:, 1]).distance, float
    )
    evaluations = edge.shape[0]
    k = int(np.argmin(edge_margin))
    worst_margin, worst_point = float(edge_margin[k]), edge[k]

    lo, hi = _polytope_bbox(polytope)
    # a cover of the bounding box, slightly enlarged so that rounding leaves no gap
    init_half = (np.maximum(hi - lo, 1e-12) / (2.0 * initial_cells)) * (1.0 + 1e-9) + 1e-12
    mid = 0.5 * (lo + hi)
    offsets = 2.0 * (np.arange(initial_cells) - 0.5 * (initial_cells - 1))
    axes = [mid[i] + offsets * init_half[i] for i in range(2)]
    centres = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 2)
    half = np.tile(init_half, (centres.shape[0], 1))
    lower_min = math.inf
    finest = init_half * 2.0
    lips = np.zeros(2)
    accepted = 0
    reason = "certified"
    depth = 0

    def _fail(reason: str) -> Certificate:
        return Certificate(
            certified=False,
            margin_lower_bound=float("nan"),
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
        return _fail("counterexample")

    while centres.shape[0]:
        # drop cells that one facet strictly separates from the polytope
        meets = np.all(centres @ F.T - half @ absF.T <= g + g_tol, axis=1)
        centres, half = centres[meets], half[meets]
        if not centres.shape[0]:
            break
        if evaluations + centres.shape[0] > max_evaluations or depth > max_depth:
            reason = "resolution"
            return _fail(reason)
        margin, lower, l_th, l_om, terms = _cell_bounds(robot, centres, half)
        evaluations += centres.shape[0]
        inside = np.all(centres @ F.T <= g, axis=1)
        if np.any(inside):
            j = int(np.argmin(np.where(inside, margin, np.inf)))
            if margin[j] < worst_margin:
                worst_margin, worst_point = float(margin[j]), centres[j]
        if worst_margin < -distance_tol:
            return _fail("counterexample")
        target = max(float(min_margin), target_fraction * worst_margin)
        ok = lower > target
        if np.any(ok):
            accepted += int(ok.sum())
            lower_min = min(lower_min, float(lower[ok].min()))
            finest = np.minimum(finest, 2.0 * half[ok].min(axis=0))
            lips = np.maximum(lips, [l_th[ok].max(), l_om[ok].max()])
        todo = ~ok
        centres, half, terms = centres[todo], half[todo], terms[todo]
        # halve each remaining cell along the axis with the larger Lipschitz term
        axis = np.argmax(terms, axis=1)
        step = np.zeros_like(half)
        step[np.arange(half.shape[0]), axis] = 0.5 * half[np.arange(half.shape[0]), axis]
        new_half = half - step
        centres = np.concatenate([centres - step, centres + step])
        half = np.concatenate([new_half, new_half])
        depth += 1
    return Certificate(
        certified=True,
        margin_lower_bound=float(lower_min),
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


# =========================================================================== windows
def robust_window(scenario, polytope: Polytope, nominal: ArrayLike | None = None):
    """Longest most-robust window in ``polytope`` on the model linearised at the nominal state.

    Linearises the swing at the nominal state (zero-order hold, ``synthesis.dt``), bounds
    the torque by ``+-robot.torque_limit`` and searches up to ``synthesis.max_steps``.

    Returns
    -------
    steps : int
        Window length in steps (0 when no state of the polytope survives one step).
    result : SynthesisResult or None
        The most-robust solution (``None`` when ``steps`` is 0).
    """
    from robustjump.climbing.preimage import nominal_state
    from robustjump.climbing.robot import ClimbingRobot
    from robustjump.core.synthesis import most_robust

    x_op = np.asarray(nominal_state(scenario) if nominal is None else nominal, dtype=float)
    robot = ClimbingRobot.from_scenario(scenario)
    system = robot.discrete_linearization(x_op, scenario.synthesis.dt)
    tau = robot.torque_limit
    try:
        res = most_robust(system, polytope, -tau, tau, scenario.synthesis.max_steps)
    except InfeasibleError:
        return 0, None
    return int(res.steps), res


def _window_steps(system, polytope: Polytope, tau: float, max_steps: int) -> int:
    from robustjump.core.synthesis import most_robust

    try:
        return int(most_robust(system, polytope, -tau, tau, max_steps).steps)
    except InfeasibleError:
        return 0


# =========================================================================== subsets
@dataclass(frozen=True)
class ConvexSubsetResult:
    """A certified convex subset of the goal preimage and how it was chosen.

    Attributes
    ----------
    polytope : Polytope
        The chosen subset ``F x <= g``, absolute coordinates ``x = (theta0, thetadot0)``.
    certificate : Certificate
        Its certification against the exact catch distance.
    candidates : tuple of dict
        Every candidate tried: ``name``, ``status`` (``"ok"`` or why it was dropped),
        ``area``, ``window_steps``, ``window_s``, ``certified_margin``,
        ``min_sampled_margin``, ``scale`` (shrink factor about the nominal state that made
        it pass), ``facets``, the IRIS settings and outcome, and its ``F``, ``g``.
    chosen : int
        Index of the chosen candidate.
    nominal : tuple of float
        The nominal detach state.
    box : tuple of tuple of float
        The neighbourhood box ``(lo, hi)``.
    window_steps : int
        The chosen subset's most-robust window on the linearised model, steps.
    window_s : float
        The same in seconds.
    dt : float
        Step of the window, s.
    source : str
        ``"iris"`` (automatic) or ``"user"`` (F and g given).
    timings : dict
        Wall time of each stage, s (not part of :meth:`to_dict`, which is deterministic).
    """

    polytope: Polytope
    certificate: Certificate
    candidates: tuple[dict[str, Any], ...]
    chosen: int
    nominal: tuple[float, float]
    box: tuple[tuple[float, ...], tuple[float, ...]]
    window_steps: int
    window_s: float
    dt: float
    source: str
    timings: dict[str, float] = field(default_factory=dict, compare=False)

    @property
    def F(self) -> FloatArray:
        """Rows of the chosen subset ``F x <= g``."""
        return np.asarray(self.polytope.F, float)

    @property
    def g(self) -> FloatArray:
        """Right-hand side of the chosen subset."""
        return np.asarray(self.polytope.g, float)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (``F`` and ``g`` of every candidate included)."""
        from robustjump.core.io import to_jsonable

        return to_jsonable(
            {
                "F": self.F,
                "g": self.g,
                "certificate": self.certificate.to_dict(),
                "candidates": list(self.candidates),
                "chosen": self.chosen,
                "nominal": list(self.nominal),
                "box": [list(self.box[0]), list(self.box[1])],
                "window_steps": self.window_steps,
                "window_s": self.window_s,
                "dt": self.dt,
                "source": self.source,
            }
        )

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> ConvexSubsetResult:
        """Inverse of :meth:`to_dict`."""
        return cls(
            polytope=Polytope(np.asarray(data["F"], float), np.asarray(data["g"], float)),
            certificate=Certificate.from_dict(data["certificate"]),
            candidates=tuple(dict(c) for c in data["candidates"]),
            chosen=int(data["chosen"]),
            nominal=tuple(float(v) for v in data["nominal"]),
            box=(tuple(data["box"][0]), tuple(data["box"][1])),
            window_steps=int(data["window_steps"]),
            window_s=float(data["window_s"]),
            dt=float(data["dt"]),
            source=str(data["source"]),
        )


def _area(poly: Polytope) -> float:
    return float(poly.area()) if poly.dim == 2 else float("nan")


def _principal_axis(sample: ObstacleSample, nominal: FloatArray, half: FloatArray) -> FloatArray:
    """Unit principal axis, in box-normalised coordinates, of the free component at nominal."""
    from scipy import ndimage

    shape = sample.shape
    n = len(shape)
    axes = [np.linspace(sample.lo[k], sample.hi[k], shape[k]) for k in range(n)]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, n)
    free_mask = sample.free_mask.reshape(-1)
    labels, _ = ndimage.label(sample.free_mask)
    labels = labels.reshape(-1)
    pts = grid[free_mask]
    lab = labels[free_mask]
    if pts.shape[0] < n + 1:
        raise RegionError("too few preimage samples in the box to orient the seed ellipsoids; "
                          "refine region.grid or enlarge region.half_widths")
    nearest = int(np.argmin(np.linalg.norm((pts - nominal) / half, axis=1)))
    comp = (pts[lab == lab[nearest]] - nominal) / half
    if comp.shape[0] < n + 1:
        comp = (pts - nominal) / half
    w, V = np.linalg.eigh(np.cov(comp.T))
    v = V[:, -1]
    return v / np.linalg.norm(v)


def _metric_axis(name: str, robot, nominal: FloatArray, half: FloatArray,
                 preimage_axis: FloatArray) -> FloatArray:
    """Unit seed-ellipsoid axis, box-normalised: the preimage's or the swing flow's."""
    if name == "preimage":
        return preimage_axis
    tau = {"flow-": -1.0, "flow0": 0.0, "flow+": 1.0}[name] * robot.torque_limit
    v = np.asarray(robot.swing_rhs(nominal, tau), dtype=float) / half
    norm = float(np.linalg.norm(v))
    return preimage_axis if norm == 0.0 else v / norm


def _seed_metric(axis_z: FloatArray, stretch: float, half: FloatArray) -> FloatArray:
    """Symmetric square root of D S^2 D with S = stretch v v^T + (I - v v^T), D = diag(half)."""
    n = axis_z.size
    vv = np.outer(axis_z, axis_z)
    S = stretch * vv + (np.eye(n) - vv)
    D = np.diag(half)
    Q = D @ S @ S @ D
    w, V = np.linalg.eigh(0.5 * (Q + Q.T))
    return (V * np.sqrt(w)) @ V.T


def _certify_shrinking(
    robot, poly: Polytope, nominal: FloatArray, *, shrink: float, max_shrinks: int,
    cert_kw: dict[str, Any]
) -> tuple[Polytope, Certificate, float]:
    """Certify, scaling about the nominal state by ``shrink`` after every failure."""
    scale = 1.0
    cert = certify_polytope(robot, poly, **cert_kw)
    current = poly
    for _ in range(max_shrinks):
        if cert.certified:
            break
        scale *= shrink
        current = poly.scale(scale, nominal)
        cert = certify_polytope(robot, current, **cert_kw)
    return current, cert, scale


def _choose(candidates: list[dict[str, Any]]) -> int:
    ok = [i for i, c in enumerate(candidates)
          if c["status"] == "ok" and c.get("same_as") is None]
    if not ok:
        counts: dict[str, int] = {}
        for c in candidates:
            counts[c["status"]] = counts.get(c["status"], 0) + 1
        raise CertificationError(
            f"no convex-subset candidate passed certification ({len(candidates)} tried: "
            + ", ".join(f"{v} {k}" for k, v in sorted(counts.items()))
            + "); try a smaller region.obstacle_margin, more region.max_shrinks or other "
            "seed settings"
        )
    return max(ok, key=lambda i: (candidates[i]["window_steps"], candidates[i]["area"], -i))


def convex_subset(
    scenario,
    *,
    nominal: ArrayLike | None = None,
    progress: bool = False,
    half_widths: Sequence[float] | None = None,
    grid: Sequence[int] | None = None,
    obstacle_margin: float | None = None,
    metric_axes: Sequence[str] | None = None,
    stretches: Sequence[float] | None = None,
    seed_shifts: Sequence[float] | None = None,
    max_iterations: Sequence[int] | None = None,
    shrink: float | None = None,
    max_shrinks: int | None = None,
    certify_all: bool = False,
    certify_options: dict[str, Any] | None = None,
) -> ConvexSubsetResult:
    """Certified convex subset of the goal preimage around the nominal state, chosen for robustness.

    With ``[region] F`` and ``g`` set in the scenario this is :func:`user_subset` of them.
    Otherwise: sample the preimage's complement in the neighbourhood box, run IRIS for
    every combination of seed-ellipsoid axis, stretch, seed shift and iteration cap, certify
    each result (shrinking it about the nominal state until it passes), compute its
    most-robust window on the linearised model, and keep the longest window (ties: the
    larger area).  Keyword arguments override the scenario's ``[region]`` values.

    Parameters
    ----------
    scenario : Scenario
    nominal : array_like, shape (2,), optional
        The nominal detach state (default ``nominal_state(scenario)``).
    progress : bool
        Show a progress bar over the candidates on stderr.
    half_widths, grid, obstacle_margin, metric_axes, stretches, seed_shifts, \
max_iterations, shrink, max_shrinks
        See :class:`robustjump.climbing.scenario.RegionParams`.
    certify_all : bool
        Certify every candidate.  By default candidates are certified in decreasing order
        of their uncertified (window, area), and one that cannot beat the best certified
        candidate so far is listed as ``"dominated"`` without being certified (the choice
        is the same: shrinking never lengthens a window or grows an area).
    certify_options : dict, optional
        Extra keyword arguments of :func:`certify_polytope`.

    Returns
    -------
    ConvexSubsetResult

    Raises
    ------
    CertificationError
        If no candidate can be certified.
    """
    import time

    from tqdm import tqdm

    from robustjump.climbing.preimage import catch_margin

    cfg = scenario.region
    if len(cfg.F):
        return user_subset(scenario, cfg.F, cfg.g, nominal=nominal,
                           certify_options=certify_options)
    half = np.asarray(cfg.half_widths if half_widths is None else half_widths, float)
    grid = tuple(cfg.grid if grid is None else grid)
    level = float(cfg.obstacle_margin if obstacle_margin is None else obstacle_margin)
    axes = tuple(cfg.metric_axes if metric_axes is None else metric_axes)
    stretches = tuple(cfg.stretches if stretches is None else stretches)
    seed_shifts = tuple(cfg.seed_shifts if seed_shifts is None else seed_shifts)
    iteration_caps = tuple(cfg.max_iterations if max_iterations is None else max_iterations)
    shrink = float(cfg.shrink if shrink is None else shrink)
    max_shrinks = int(cfg.max_shrinks if max_shrinks is None else max_shrinks)
    cert_kw = dict(certify_options or {})

    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    from robustjump.climbing.preimage import nominal_state
    from robustjump.climbing.robot import ClimbingRobot

    robot = ClimbingRobot.from_scenario(scenario)
    nominal = np.asarray(nominal_state(scenario) if nominal is None else nominal, float)
    if nominal.shape != (2,):
        raise DimensionError(f"nominal must have shape (2,), got {nominal.shape}")
    lo, hi = nominal - half, nominal + half
    box = Polytope.from_box(lo, hi)

    def margin(X: FloatArray) -> FloatArray:
        return np.asarray(catch_margin(robot, X[:, 0], X[:, 1]), float)

    if margin(nominal[None, :])[0] <= level:
        raise CertificationError(
            f"the nominal state ({nominal[0]:.6g}, {nominal[1]:.6g}) has catch margin "
            f"{margin(nominal[None, :])[0]:.3e} m, not above region.obstacle_margin = {level}; "
            "it must lie well inside the goal preimage"
        )
    sample = sample_obstacles(margin, lo, hi, grid, level=level)
    axis_z = _principal_axis(sample, nominal, half)
    timings["sample"] = time.perf_counter() - t0

    directions = {a: _metric_axis(a, robot, nominal, half, axis_z) for a in axes}
    specs = [
        (a, s, f, k) for a in axes for s in stretches for f in seed_shifts
        for k in iteration_caps
    ]
    system = robot.discrete_linearization(nominal, scenario.synthesis.dt)
    dt = float(scenario.synthesis.dt)

    def window(poly: Polytope) -> int:
        return _window_steps(system, poly, robot.torque_limit, scenario.synthesis.max_steps)

    # ---- stage 1: every IRIS candidate and its (uncertified) window, an upper bound
    candidates: list[dict[str, Any]] = []
    raw: dict[int, Polytope] = {}
    seen: dict[bytes, int] = {}
    t_iris = t_cert = t_win = 0.0
    for axis, stretch, shift, cap in tqdm(specs, desc="convex subset: IRIS",
                                          disable=not progress, leave=False):
        entry: dict[str, Any] = {
            "name": f"{axis} x{stretch:g} shift {shift:+g} iterations<={cap}",
            "axis": axis, "stretch": float(stretch), "seed_shift": float(shift),
            "max_iterations": int(cap), "status": "ok", "certified": False,
            "iterations": 0, "termination": None, "raw_area": 0.0, "raw_window_steps": 0,
            "area": 0.0, "window_steps": 0, "window_s": 0.0, "certified_margin": None,
            "min_sampled_margin": None, "scale": None, "facets": 0, "F": None, "g": None,
        }
        candidates.append(entry)
        seed = nominal + shift * axis_z * half
        if shift != 0.0 and not margin(seed[None, :])[0] > level:
            entry["status"] = "seed_outside_preimage"
            continue
        ta = time.perf_counter()
        try:
            res = iris(sample.obstacles, box, seed,
                       metric=_seed_metric(directions[axis], stretch, half),
                       contain=nominal, max_iterations=int(cap))
        except RegionError as err:
            entry["status"] = "iris_failed"
            entry["error"] = str(err)
            continue
        finally:
            t_iris += time.perf_counter() - ta
        entry["iterations"] = res.iterations
        entry["termination"] = res.termination
        key = np.round(np.concatenate([res.polytope.F.ravel(), res.polytope.g]), 9).tobytes()
        if key in seen:
            entry["same_as"] = seen[key]
            continue
        seen[key] = len(candidates) - 1
        raw[len(candidates) - 1] = res.polytope
        tc = time.perf_counter()
        entry["raw_window_steps"] = window(res.polytope)
        t_win += time.perf_counter() - tc
        entry["raw_area"] = _area(res.polytope)

    # ---- stage 2: certify (shrinking on failure) in order of the upper bound; a
    # candidate whose uncertified (window, area) cannot beat the best certified one so far
    # is "dominated" and skipped (shrinking never lengthens the window or grows the area)
    order = sorted(raw, key=lambda i: (candidates[i]["raw_window_steps"],
                                       candidates[i]["raw_area"]), reverse=True)
    best: tuple[int, float] | None = None
    polys: dict[int, Polytope] = {}
    certs: dict[int, Certificate] = {}
    for i in tqdm(order, desc="convex subset: certify", disable=not progress, leave=False):
        entry = candidates[i]
        bound = (entry["raw_window_steps"], entry["raw_area"])
        if not certify_all and best is not None and bound <= best:
            entry.update(status="dominated", area=entry["raw_area"],
                         window_steps=entry["raw_window_steps"],
                         window_s=entry["raw_window_steps"] * dt,
                         facets=int(len(raw[i].g)),
                         F=np.asarray(raw[i].F).tolist(), g=np.asarray(raw[i].g).tolist())
            continue
        tb = time.perf_counter()
        poly, cert, scale = _certify_shrinking(
            robot, raw[i], nominal, shrink=shrink, max_shrinks=max_shrinks, cert_kw=cert_kw
        )
        t_cert += time.perf_counter() - tb
        entry.update(
            scale=scale, facets=int(len(poly.g)), area=_area(poly),
            min_sampled_margin=cert.min_sampled_margin,
            F=np.asarray(poly.F).tolist(), g=np.asarray(poly.g).tolist(),
        )
        if not cert.certified:
            entry["status"] = "not_certified"
            continue
        tc = time.perf_counter()
        steps = entry["raw_window_steps"] if scale == 1.0 else window(poly)
        t_win += time.perf_counter() - tc
        entry.update(certified=True, certified_margin=cert.margin_lower_bound,
                     window_steps=steps, window_s=steps * dt)
        polys[i], certs[i] = poly, cert
        if best is None or (steps, entry["area"]) > best:
            best = (steps, entry["area"])
    for entry in candidates:
        j = entry.get("same_as")
        if j is not None:
            for k in ("status", "certified", "raw_area", "raw_window_steps", "area",
                      "window_steps", "window_s", "certified_margin", "min_sampled_margin",
                      "scale", "facets", "F", "g"):
                entry[k] = candidates[j][k]
    timings.update(iris=t_iris, certify=t_cert, window=t_win)
    chosen = _choose(candidates)
    poly, cert = polys[chosen], certs[chosen]
    timings["total"] = time.perf_counter() - t0
    return ConvexSubsetResult(
        polytope=poly,
        certificate=cert,
        candidates=tuple(candidates),
        chosen=chosen,
        nominal=(float(nominal[0]), float(nominal[1])),
        box=(tuple(float(v) for v in lo), tuple(float(v) for v in hi)),
        window_steps=int(candidates[chosen]["window_steps"]),
        window_s=float(candidates[chosen]["window_s"]),
        dt=float(scenario.synthesis.dt),
        source="iris",
        timings=timings,
    )


def user_subset(
    scenario,
    F: ArrayLike,
    g: ArrayLike,
    *,
    nominal: ArrayLike | None = None,
    certify_options: dict[str, Any] | None = None,
) -> ConvexSubsetResult:
    """Certify a user's convex subset ``F x <= g`` (absolute coordinates) of the preimage.

    Parameters
    ----------
    scenario : Scenario
    F : array_like, shape (m, 2)
    g : array_like, shape (m,)
    nominal : array_like, shape (2,), optional
        The nominal detach state (default ``nominal_state(scenario)``).
    certify_options : dict, optional
        Extra keyword arguments of :func:`certify_polytope`.

    Returns
    -------
    ConvexSubsetResult
        With a single candidate, ``"user"``.

    Raises
    ------
    DimensionError
        If ``F`` is not (m, 2) or ``g`` does not have m entries.
    CertificationError
        If the polytope does not contain the nominal state strictly, is empty or
        unbounded, or leaves the goal preimage (the message gives the worst point found
        and its catch margin).
    """
    F = np.atleast_2d(np.asarray(F, dtype=float))
    g = np.asarray(g, dtype=float).reshape(-1)
    if F.ndim != 2 or F.shape[1] != 2:
        raise DimensionError(f"F must have shape (m, 2), got {F.shape}")
    if g.size != F.shape[0]:
        raise DimensionError(f"g must have {F.shape[0]} entries (rows of F), got {g.size}")
    from robustjump.climbing.preimage import nominal_state
    from robustjump.climbing.robot import ClimbingRobot

    robot = ClimbingRobot.from_scenario(scenario)
    nominal = np.asarray(nominal_state(scenario) if nominal is None else nominal, float)
    if nominal.shape != (2,):
        raise DimensionError(f"nominal must have shape (2,), got {nominal.shape}")
    poly = Polytope(F, g)
    slack = g - F @ nominal
    if np.any(slack <= 0.0):
        i = int(np.argmin(slack))
        raise CertificationError(
            f"the region F x <= g does not contain the nominal state "
            f"({nominal[0]:.6g}, {nominal[1]:.6g}) in its interior: row {i} gives "
            f"F x - g = {-slack[i]:.3e} >= 0"
        )
    try:
        empty, bounded = poly.is_empty(), poly.is_bounded()
    except RegionError as err:
        raise CertificationError(f"the region F x <= g is unusable: {err}") from err
    if empty or not bounded:
        raise CertificationError("the region F x <= g must be bounded and non-empty")
    cert = certify_polytope(robot, poly, **dict(certify_options or {}))
    if not cert.certified:
        x = cert.worst_point
        where = f"({x[0]:.6g}, {x[1]:.6g})"
        if cert.reason == "counterexample":
            msg = (f"the region F x <= g leaves the goal preimage: at {where} the catch "
                   f"margin is {cert.min_sampled_margin:.3e} m (< 0)")
        else:
            msg = (f"the region F x <= g could not be certified inside the goal preimage "
                   f"({cert.reason}): smallest catch margin found {cert.min_sampled_margin:.3e}"
                   f" m at {where}")
        raise CertificationError(msg)
    steps, _ = robust_window(scenario, poly, nominal)
    lo, hi = _polytope_bbox(poly)
    entry = {
        "name": "user", "status": "ok", "area": _area(poly), "window_steps": steps,
        "window_s": steps * scenario.synthesis.dt,
        "certified_margin": cert.margin_lower_bound,
        "min_sampled_margin": cert.min_sampled_margin, "scale": 1.0,
        "facets": int(len(g)), "F": F.tolist(), "g": g.tolist(),
    }
    return ConvexSubsetResult(
        polytope=poly,
        certificate=cert,
        candidates=(entry,),
        chosen=0,
        nominal=(float(nominal[0]), float(nominal[1])),
        box=(tuple(float(v) for v in lo), tuple(float(v) for v in hi)),
        window_steps=steps,
        window_s=steps * scenario.synthesis.dt,
        dt=float(scenario.synthesis.dt),
        source="user",
    )
