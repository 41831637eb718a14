r"""IRIS: large convex regions free of point obstacles, in any dimension.

Deits & Tedrake, *Computing large convex regions of obstacle-free space through
semidefinite programming*, WAFR 2014, written here for point obstacles: starting from an
ellipsoid at a seed, alternate (a) separating hyperplanes -- take the obstacle point
closest to the ellipsoid in its own metric, add the hyperplane tangent to the grown
ellipsoid through that point, drop every point it separates, repeat -- and (b) the
maximum-volume ellipsoid inscribed in the resulting polytope
(:func:`robustjump.core.ellipsoid.max_volume_inscribed_ellipsoid`).  An iterate that no
longer contains the required points is discarded (IRIS's containment rule).

The obstacles of a goal preimage are sampled by :func:`sample_obstacles`: the grid states
of a box whose margin is below a level, refined onto the level set by bisection along the
grid lines.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robustjump.core import checks
from robustjump.core.ellipsoid import Ellipsoid, max_volume_inscribed_ellipsoid
from robustjump.core.polytope import Polytope
from robustjump.core.record import Record
from robustjump.errors import ConfigError, DimensionError, RegionError

__all__ = [
    "MarginFn",
    "ObstacleSample",
    "IrisResult",
    "sample_obstacles",
    "separating_hyperplanes",
    "iris",
]

FloatArray = NDArray[np.float64]
#: A vectorised function of states, shape (k, n), to values, shape (k,).
MarginFn = Callable[[FloatArray], FloatArray]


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


def _points(value: ArrayLike, name: str, n: int) -> FloatArray:
    """Finite points as a ``(k, n)`` array (a flat array of ``k n`` numbers is reshaped)."""
    arr = checks.array(value, name)
    if arr.size % max(n, 1) or (arr.ndim == 2 and arr.shape[1] != n) or arr.ndim > 2:
        raise DimensionError(f"{name} must be points of dimension {n}, got shape {arr.shape}")
    return arr.reshape(-1, n)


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
    if not callable(margin):
        raise ConfigError(f"margin must be callable, got {type(margin).__name__}")
    lo = checks.array(lo, "lo").reshape(-1)
    hi = checks.array(hi, "hi").reshape(-1)
    n = lo.size
    if isinstance(shape, (str, bytes)) or not hasattr(shape, "__len__"):
        raise ConfigError(f"shape must be a list of integers, got {type(shape).__name__}")
    shape = tuple(checks.integer(s, f"shape[{i}]", 0, 10**7) for i, s in enumerate(shape))
    level = checks.finite(level, "level")
    refine_steps = checks.integer(refine_steps, "refine_steps", 0, 200)
    interior_stride = checks.integer(interior_stride, "interior_stride", 1)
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
        idx: list[slice | None] = [None] * n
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
class IrisResult(Record):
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

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> IrisResult:
        """Inverse of :meth:`to_dict`."""
        return cls(Polytope.from_dict(data["polytope"]), Ellipsoid.from_dict(data["ellipsoid"]),
                   int(data["iterations"]), tuple(float(v) for v in data["log_dets"]),
                   str(data["termination"]))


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
    checks.instance(ellipsoid, "ellipsoid", Ellipsoid)
    P = _points(obstacles, "obstacles", ellipsoid.dim)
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
    checks.instance(domain, "domain", Polytope)
    d = checks.array(seed, "seed").reshape(-1)
    n = d.size
    if domain.dim != n:
        raise DimensionError(f"domain has dimension {domain.dim}, seed has {n}")
    P = _points(obstacles, "obstacles", n)
    max_iterations = checks.integer(max_iterations, "max_iterations", 1, 10**4)
    rel_tol = checks.positive(rel_tol, "rel_tol")
    gap_tol = checks.positive(gap_tol, "gap_tol")
    C = np.eye(n) if metric is None else checks.array(metric, "metric", (n, n))
    keep_in = d[None, :] if contain is None else _points(contain, "contain", n)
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
        if best.n_constraints <= n:
            raise RegionError(
                f"the IRIS polytope kept {best.n_constraints} rows in {n}-D, too few to be "
                "bounded: the domain is too small for the geometric tolerances")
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
