r"""H-polytopes :math:`\{x : F x \le g\}` and the planar polygon operations behind them.

:class:`Polytope` is an immutable value type.  Linear programs (Chebyshev centre,
emptiness, boundedness, redundancy) are solved with HiGHS; the results of the checks that
synthesis needs on every call (emptiness, boundedness, planar vertices) are computed once
per instance and cached.

Conventions
-----------
``F`` has shape ``(m, n)`` (one row per facet), ``g`` shape ``(m,)``.  Containment is
tested on the raw residual ``F x - g <= tol``.  Vertices of planar polytopes are returned
counter-clockwise without repetition; a degenerate polygon (a segment or a point) has two
or one vertex.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robustjump.core import checks
from robustjump.core.record import Record
from robustjump.core.solvers import solve_lp
from robustjump.errors import DimensionError, RegionError

__all__ = ["Polytope", "convex_hull_2d", "hrep_from_hull", "clip_polygon"]

FloatArray = NDArray[np.float64]

# --------------------------------------------------------------------------- planar helpers
def _cross(o: FloatArray, a: FloatArray, b: FloatArray) -> float:
    return float((a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]))


def _planar(value: ArrayLike, name: str) -> FloatArray:
    """Finite planar points as a ``(k, 2)`` array (a flat array of ``2 k`` numbers too)."""
    arr = checks.array(value, name)
    if arr.size % 2 or arr.ndim > 2 or (arr.ndim == 2 and arr.shape[1] != 2):
        raise DimensionError(f"{name} must be planar points, shape (k, 2), got {arr.shape}")
    return arr.reshape(-1, 2)


def convex_hull_2d(points: ArrayLike, tol: float) -> FloatArray:
    """Counter-clockwise hull vertices of planar points (Andrew's monotone chain).

    A point within distance ``tol`` of the line through its neighbours is dropped, as are
    duplicates.  Returns shape (k, 2) with k = 0 (no points), 1 (a point), 2 (a segment) or
    more.
    """
    P = _planar(points, "points")
    tol = checks.non_negative(tol, "tol")
    if P.shape[0] == 0:
        return np.zeros((0, 2))
    P = P[np.lexsort((P[:, 1], P[:, 0]))]
    if np.max(np.ptp(P, axis=0)) <= tol:
        return P.mean(axis=0, keepdims=True)
    pts = list(P)

    def chain(seq: list[FloatArray]) -> list[FloatArray]:
        out: list[FloatArray] = []
        for p in seq:
            while len(out) >= 2:
                o, a = out[-2], out[-1]
                if _cross(o, a, p) <= tol * float(np.hypot(p[0] - o[0], p[1] - o[1])):
                    out.pop()
                else:
                    break
            if out and np.hypot(p[0] - out[-1][0], p[1] - out[-1][1]) <= tol:
                continue
            out.append(p)
        return out

    lower = chain(pts)
    upper = chain(pts[::-1])
    hull = lower[:-1] + upper[:-1]
    H = np.array(hull, dtype=float).reshape(-1, 2)
    if H.shape[0] == 2 and np.hypot(*(H[1] - H[0])) <= tol:
        H = H.mean(axis=0, keepdims=True)
    return H


def hrep_from_hull(V: FloatArray) -> tuple[FloatArray, FloatArray]:
    """H-representation (unit rows) of the convex hull of CCW vertices ``V`` (k >= 1)."""
    V = _planar(V, "V")
    k = V.shape[0]
    if k >= 3:
        E = np.roll(V, -1, axis=0) - V
        N = np.stack([E[:, 1], -E[:, 0]], axis=1)
        N /= np.linalg.norm(N, axis=1, keepdims=True)
        return N, np.einsum("ij,ij->i", N, V)
    if k == 2:
        d = V[1] - V[0]
        d /= np.linalg.norm(d)
        n = np.array([-d[1], d[0]])
        F = np.stack([n, -n, d, -d])
        g = np.array([n @ V[0], -(n @ V[0]), d @ V[1], -(d @ V[0])])
        return F, g
    if k == 1:
        F = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])
        p = V[0]
        return F, np.array([p[0], -p[0], p[1], -p[1]])
    raise RegionError("cannot build a polygon from zero vertices")


def clip_polygon(V: FloatArray, a: FloatArray, b: float, tol: float) -> FloatArray:
    """Clip the convex polygon with CCW vertices ``V`` by the half-plane ``a @ x <= b``.

    Vertices within ``tol`` (in units of ``a @ x``) of the line count as inside.  Works for
    degenerate polygons (segments, points); returns shape (0, 2) when nothing is left.
    """
    V = _planar(V, "V")
    a = checks.array(a, "a", (2,))
    b = checks.finite(b, "b")
    tol = checks.non_negative(tol, "tol")
    k = V.shape[0]
    if k == 0:
        return V
    s = V @ a - b
    inside = s <= tol
    if np.all(inside):
        return V
    if not np.any(inside):
        return np.zeros((0, 2))
    if k == 1:
        return V if inside[0] else np.zeros((0, 2))
    out: list[FloatArray] = []
    for i in range(k):
        j = (i + 1) % k
        if k == 2 and i == 1:
            break  # a segment has one edge
        if inside[i]:
            out.append(V[i])
        if inside[i] != inside[j] and abs(s[i] - s[j]) > 0:
            lam = s[i] / (s[i] - s[j])
            out.append(V[i] + lam * (V[j] - V[i]))
    if k == 2 and inside[1]:
        out.append(V[1])
    W = np.array(out, dtype=float).reshape(-1, 2)
    if W.shape[0] > 1:  # drop repeated points (an intersection on a kept vertex)
        step = np.linalg.norm(W - np.roll(W, 1, axis=0), axis=1)
        W = W[step > 1e-15 * (1.0 + np.max(np.abs(W)))]
        if W.shape[0] == 0:
            W = np.array(out[:1], dtype=float)
    return W


# --------------------------------------------------------------------------- polytope
def _frozen(a: np.ndarray) -> FloatArray:
    out = np.array(a, dtype=float, copy=True)
    out.flags.writeable = False
    return out


@dataclass(frozen=True, eq=False)
class Polytope(Record):
    r"""The H-polytope :math:`\{x \in \mathbb R^n : F x \le g\}`.

    Parameters
    ----------
    F : array_like, shape (m, n)
        One row per half-space.
    g : array_like, shape (m,)

    Raises
    ------
    DimensionError
        If ``F`` is not 2-D, ``g`` does not have one entry per row of ``F``, or an entry is
        not finite.
    """

    F: FloatArray
    g: FloatArray

    def __post_init__(self) -> None:
        if checks.is_complex(self.F) or checks.is_complex(self.g):
            raise DimensionError("F and g must be real arrays, got complex entries")
        try:
            F = np.asarray(self.F, dtype=float)
            g = np.asarray(self.g, dtype=float)
        except (TypeError, ValueError) as err:
            raise DimensionError(f"F and g must be numeric arrays: {err}") from err
        if F.ndim != 2 or F.shape[1] == 0:
            raise DimensionError(f"F must be a 2-D array of shape (m, n), got shape {F.shape}")
        if g.ndim == 2 and g.shape[1] == 1:
            g = g.reshape(-1)
        if g.shape != (F.shape[0],):
            raise DimensionError(
                f"g must have shape ({F.shape[0]},) (one entry per row of F), got {g.shape}"
            )
        if not np.all(np.isfinite(F)):
            raise DimensionError("F must contain only finite numbers")
        if not np.all(np.isfinite(g)):
            raise DimensionError("g must contain only finite numbers")
        object.__setattr__(self, "F", _frozen(F))
        object.__setattr__(self, "g", _frozen(g))

    # ------------------------------------------------------------------ basics
    @property
    def dim(self) -> int:
        """Dimension n of the ambient space."""
        return self.F.shape[1]

    @property
    def n_constraints(self) -> int:
        """Number m of half-spaces."""
        return self.F.shape[0]

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Polytope):
            return NotImplemented
        return (
            self.F.shape == other.F.shape
            and np.array_equal(self.F, other.F)
            and np.array_equal(self.g, other.g)
        )

    __hash__ = None  # type: ignore[assignment]

    def _point(self, x: ArrayLike, name: str) -> FloatArray:
        x = np.asarray(x, dtype=float)
        if x.shape[-1:] != (self.dim,):
            raise DimensionError(f"{name} must have last dimension {self.dim}, got {x.shape}")
        return x

    def residual(self, x: ArrayLike) -> FloatArray:
        """Largest constraint value ``max_i (F_i x - g_i)`` (<= 0 inside), shape (...)."""
        x = self._point(x, "x")
        if self.n_constraints == 0:
            return np.full(x.shape[:-1], -np.inf)
        return np.max(x @ self.F.T - self.g, axis=-1)

    def contains(self, x: ArrayLike, tol: float = 1e-9) -> NDArray[np.bool_]:
        """Whether ``F x <= g + tol``, broadcasting over points ``x`` of shape (..., n)."""
        return self.residual(x) <= tol

    # ------------------------------------------------------------------ cached geometry
    @functools.cached_property
    def unit_rows(self) -> tuple[FloatArray, FloatArray, bool]:
        """Rows scaled to unit norm, zero rows dropped; flag: a zero row has g < 0."""
        norms = np.linalg.norm(self.F, axis=1)
        keep = norms > 0
        infeasible_zero_row = bool(np.any(self.g[~keep] < 0))
        return self.F[keep] / norms[keep, None], self.g[keep] / norms[keep], infeasible_zero_row

    @functools.cached_property
    def _chebyshev(self) -> tuple[str, FloatArray | None, float]:
        Fn, gn, bad = self.unit_rows
        n = self.dim
        if bad:
            return "infeasible", None, -np.inf
        if Fn.shape[0] == 0:
            return "unbounded", np.zeros(n), np.inf
        A = np.hstack([Fn, np.ones((Fn.shape[0], 1))])
        cost = np.zeros(n + 1)
        cost[-1] = -1.0
        res = solve_lp(
            cost, A, np.full(Fn.shape[0], -np.inf), gn,
            np.r_[np.full(n, -np.inf), 0.0], np.full(n + 1, np.inf),
        )
        if res.status == "optimal" and res.x is not None:
            return "optimal", res.x[:n], max(float(res.x[n]), 0.0) + 0.0
        if res.status == "unbounded":
            return "unbounded", None, np.inf
        if res.status == "infeasible":
            return "infeasible", None, -np.inf
        raise RegionError(f"Chebyshev-centre LP failed with HiGHS status {res.status!r}")

    @functools.cached_property
    def _empty(self) -> bool:
        return self._chebyshev[0] == "infeasible"

    @functools.cached_property
    def _bounded(self) -> bool:
        if self._empty:
            return True
        if self._chebyshev[0] == "unbounded":
            return False
        Fn, _, _ = self.unit_rows
        m, n = Fn.shape
        if m <= n or np.linalg.matrix_rank(Fn) < n:
            return False
        # The rows positively span R^n iff some strictly positive combination vanishes.
        res = solve_lp(np.ones(m), Fn.T, np.zeros(n), np.zeros(n), np.ones(m),
                        np.full(m, np.inf))
        return res.status == "optimal"

    @functools.cached_property
    def vertices_array(self) -> FloatArray:
        """Vertices of a planar polytope, counter-clockwise (cached; see :meth:`vertices`)."""
        Fn, gn, _ = self.unit_rows
        m = Fn.shape[0]
        scale = max(1.0, float(np.max(np.abs(gn))) if m else 1.0)
        tol = 1e-9 * scale
        i, j = np.triu_indices(m, k=1)
        a, b = Fn[i], Fn[j]
        det = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
        ok = np.abs(det) > 1e-12
        a, b, det = a[ok], b[ok], det[ok]
        gi, gj = gn[i][ok], gn[j][ok]
        pts = np.stack(
            [(gi * b[:, 1] - gj * a[:, 1]) / det, (a[:, 0] * gj - b[:, 0] * gi) / det], axis=1
        )
        if pts.shape[0]:
            pts = pts[np.max(pts @ Fn.T - gn, axis=1) <= tol]
        V = convex_hull_2d(pts, tol)
        if V.shape[0] == 0:
            # numerically a point where no two lines cross cleanly: use the Chebyshev centre
            V = np.asarray(self._chebyshev[1], float).reshape(1, 2)
        return _frozen(V)

    # ------------------------------------------------------------------ queries
    def chebyshev_center(self) -> tuple[FloatArray, float]:
        """Centre and radius of the largest ball inside the polytope.

        Returns
        -------
        center : ndarray, shape (n,)
        radius : float
            0 for a non-empty polytope without interior.

        Raises
        ------
        RegionError
            If the polytope is empty, or unbounded with an infinite inscribed radius.
        """
        status, center, radius = self._chebyshev
        if status == "infeasible":
            raise RegionError("the polytope is empty: it has no Chebyshev centre")
        if status == "unbounded":
            raise RegionError("the polytope contains arbitrarily large balls (it is unbounded)")
        assert center is not None
        return center.copy(), radius

    def is_empty(self) -> bool:
        """Whether no point satisfies ``F x <= g`` (LP, HiGHS tolerance 1e-10)."""
        return self._empty

    def is_bounded(self) -> bool:
        """Whether the set is bounded (the empty set is bounded)."""
        return self._bounded

    def _require_2d_bounded(self, what: str) -> None:
        if self.dim != 2:
            raise DimensionError(
                f"{what} is implemented for 2-D polytopes only, got dim {self.dim}"
            )
        if not self._bounded:
            raise RegionError(f"{what} needs a bounded polytope; this one is unbounded")

    def vertices(self) -> FloatArray:
        """Vertices of a bounded 2-D polytope, counter-clockwise, shape (k, 2).

        ``k = 0`` for an empty polytope, 1 for a point and 2 for a segment.

        Raises
        ------
        DimensionError
            If ``dim != 2``.
        RegionError
            If the polytope is unbounded.
        """
        self._require_2d_bounded("vertices()")
        if self._empty:
            return np.zeros((0, 2))
        return self.vertices_array.copy()

    def area(self) -> float:
        """Area of a bounded 2-D polytope (0 when empty or flat)."""
        self._require_2d_bounded("area()")
        if self._empty:
            return 0.0
        V = self.vertices_array
        if V.shape[0] < 3:
            return 0.0
        x, y = V[:, 0], V[:, 1]
        return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))

    # ------------------------------------------------------------------ transformations
    def translate(self, d: ArrayLike) -> Polytope:
        """The polytope moved by ``d``: ``{x + d : F x <= g}``."""
        d = self._point(d, "d")
        if d.ndim != 1:
            raise DimensionError(f"d must have shape ({self.dim},), got {d.shape}")
        return Polytope(self.F, self.g + self.F @ d)

    def scale(self, gamma: float, about: ArrayLike | None = None) -> Polytope:
        r"""Homothety with ratio ``gamma`` about a point.

        Returns :math:`\{x : F (x - a) \le \gamma (g - F a)\}` -- the set of Problem 5 of
        the paper.  For ``gamma > 0`` it is :math:`\{a + \gamma (y - a) : y \in P\}`; for
        ``gamma = 0`` and ``a`` inside a bounded polytope it is the point ``a``.

        Parameters
        ----------
        gamma : float
            Ratio, >= 0.
        about : array_like, shape (n,), optional
            Centre ``a``; default the Chebyshev centre.
        """
        gamma_f = float(gamma)
        if not np.isfinite(gamma_f) or gamma_f < 0:
            raise RegionError(f"gamma must be a finite number >= 0, got {gamma!r}")
        a = self.chebyshev_center()[0] if about is None else self._point(about, "about")
        if a.ndim != 1:
            raise DimensionError(f"about must have shape ({self.dim},), got {a.shape}")
        Fa = self.F @ a
        return Polytope(self.F, Fa + gamma_f * (self.g - Fa))

    def intersect(self, other: Polytope) -> Polytope:
        """Intersection with another polytope of the same dimension (rows stacked)."""
        if not isinstance(other, Polytope):
            raise DimensionError(f"other must be a Polytope, got {type(other).__name__}")
        if other.dim != self.dim:
            raise DimensionError(f"other must have dimension {self.dim}, got {other.dim}")
        return Polytope(np.vstack([self.F, other.F]), np.concatenate([self.g, other.g]))

    def remove_redundant(self, tol: float = 1e-9) -> Polytope:
        """An equivalent polytope without redundant rows (one LP per row, HiGHS).

        Rows are scaled to unit norm.  An empty polytope is returned unchanged.
        """
        if self._empty:
            return self
        Fn, gn, _ = self.unit_rows
        # exact duplicates first
        key = np.round(np.hstack([Fn, gn[:, None]]), 12)
        _, first = np.unique(key, axis=0, return_index=True)
        order = np.sort(first)
        Fn, gn = Fn[order], gn[order]
        keep = np.ones(Fn.shape[0], dtype=bool)
        n = self.dim
        for i in range(Fn.shape[0]):
            others = keep.copy()
            others[i] = False
            upper = np.append(gn[others], gn[i] + 1.0)
            A = np.vstack([Fn[others], Fn[i]])
            res = solve_lp(-Fn[i], A, np.full(A.shape[0], -np.inf), upper,
                            np.full(n, -np.inf), np.full(n, np.inf))
            if res.status == "optimal" and -res.objective <= gn[i] + tol:
                keep[i] = False
        return Polytope(Fn[keep], gn[keep])

    # ------------------------------------------------------------------ constructors
    @classmethod
    def from_box(cls, lo: ArrayLike, hi: ArrayLike) -> Polytope:
        """The box ``lo <= x <= hi`` (rows ``+e_i`` then ``-e_i``).

        Raises
        ------
        RegionError
            If some ``lo[i] > hi[i]``.
        """
        lo = np.atleast_1d(np.asarray(lo, dtype=float))
        hi = np.atleast_1d(np.asarray(hi, dtype=float))
        if lo.ndim != 1 or lo.shape != hi.shape:
            raise DimensionError(
                f"lo and hi must be 1-D of equal length, got {lo.shape} and {hi.shape}"
            )
        bad = np.flatnonzero(lo > hi)
        if bad.size:
            i = int(bad[0])
            raise RegionError(f"lo[{i}] = {lo[i]} exceeds hi[{i}] = {hi[i]}: the box is empty")
        n = lo.size
        return cls(np.vstack([np.eye(n), -np.eye(n)]), np.concatenate([hi, -lo]))

    @classmethod
    def from_vertices(cls, V: ArrayLike, tol: float = 1e-12) -> Polytope:
        """The convex hull of planar points, shape (k, 2), k >= 1.

        Degenerate hulls (a segment, a point) give flat polytopes.
        """
        V = np.asarray(V, dtype=float)
        if V.ndim != 2 or V.shape[1] != 2:
            raise DimensionError(f"V must have shape (k, 2) (planar points), got {V.shape}")
        if V.shape[0] == 0:
            raise RegionError("V must contain at least one point")
        if not np.all(np.isfinite(V)):
            raise DimensionError("V must contain only finite numbers")
        scale = max(1.0, float(np.max(np.abs(V))))
        H = convex_hull_2d(V, tol * scale)
        return cls(*hrep_from_hull(H))

    # ------------------------------------------------------------------ serialisation
    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-serialisable dict ``{"F": [[...]], "g": [...]}``."""
        return {"F": self.F.tolist(), "g": self.g.tolist()}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Polytope:
        """Inverse of :meth:`to_dict`."""
        F = np.asarray(data["F"], dtype=float)
        g = np.asarray(data["g"], dtype=float)
        if F.size == 0 and F.ndim == 1:
            raise DimensionError("F must be a 2-D array; an empty list has no dimension")
        return cls(F, g)
