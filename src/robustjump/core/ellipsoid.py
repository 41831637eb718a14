r"""Ellipsoids and the maximum-volume ellipsoid inscribed in a polytope.

An ellipsoid is written :math:`E = \{C u + d : \|u\|_2 \le 1\}` with :math:`C` symmetric
positive definite, so :math:`\operatorname{vol} E \propto \det C`.  It lies in the
polytope :math:`\{x : a_i^T x \le b_i\}` exactly when :math:`\|C a_i\|_2 + a_i^T d \le b_i`
for every row, hence the maximum-volume inscribed ellipsoid (MVIE) is the convex problem

.. math::

   \max_{C \succ 0,\, d}\ \log\det C \quad\text{s.t.}\quad
   \|C a_i\|_2 \le b_i - a_i^T d, \quad i = 1..m

(Boyd & Vandenberghe, *Convex Optimization*, sec. 8.4.2).  :func:`max_volume_inscribed_ellipsoid`
solves it with a dedicated barrier method: the unknowns are the upper triangle of
:math:`C` and :math:`d` (:math:`n(n+1)/2 + n` numbers), each second-order cone constraint
gets the logarithmic barrier :math:`-\log\big((b_i - a_i^T d)^2 - \|C a_i\|^2\big)`
(self-concordant, parameter 2), and every centring step is a damped Newton method with the
analytic gradient and Hessian.  On the central path the duality gap is at most
:math:`2m/t`; the method stops when that bound is below ``gap_tol``.  The returned
ellipsoid is checked for strict feasibility before it is returned.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import linprog

from robustjump.core import checks
from robustjump.core.record import Record
from robustjump.errors import DimensionError, RegionError

__all__ = ["Ellipsoid", "InscribedEllipsoid", "max_volume_inscribed_ellipsoid"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Ellipsoid(Record):
    r"""The ellipsoid :math:`\{C u + d : \|u\|_2 \le 1\}`.

    Parameters
    ----------
    C : array_like, shape (n, n)
        Symmetric positive definite shape matrix.
    d : array_like, shape (n,)
        Centre.
    """

    C: FloatArray
    d: FloatArray

    def __post_init__(self) -> None:
        C = np.array(checks.array(self.C, "C", finite=False))
        d = np.array(checks.array(self.d, "d", finite=False)).reshape(-1)
        n = d.size
        if C.shape != (n, n):
            raise DimensionError(f"C must have shape ({n}, {n}) to match d, got {C.shape}")
        if not (np.all(np.isfinite(C)) and np.all(np.isfinite(d))):
            raise RegionError("ellipsoid C and d must be finite")
        C = 0.5 * (C + C.T)
        if np.linalg.eigvalsh(C)[0] <= 0.0:
            raise RegionError("ellipsoid C must be positive definite")
        C.setflags(write=False)
        d.setflags(write=False)
        object.__setattr__(self, "C", C)
        object.__setattr__(self, "d", d)

    @property
    def dim(self) -> int:
        """State dimension n."""
        return int(self.d.size)

    @property
    def log_det(self) -> float:
        """:math:`\\log\\det C` (volume up to the unit-ball constant)."""
        return float(np.linalg.slogdet(self.C)[1])

    @property
    def volume(self) -> float:
        """Volume: :math:`\\det C` times the volume of the unit n-ball."""
        n = self.dim
        return float(math.pi ** (n / 2) / math.gamma(n / 2 + 1) * math.exp(self.log_det))

    def metric_distance(self, x: ArrayLike) -> FloatArray:
        """:math:`\\|C^{-1}(x - d)\\|_2` for points ``x`` of shape (..., n); <= 1 inside."""
        x = np.asarray(x, dtype=float)
        if x.shape[-1:] != (self.dim,):
            raise DimensionError(f"x must have last dimension {self.dim}, got shape {x.shape}")
        y = np.linalg.solve(self.C, (x - self.d).reshape(-1, self.dim).T).T
        return np.linalg.norm(y, axis=1).reshape(x.shape[:-1])

    def contains(self, x: ArrayLike, tol: float = 0.0) -> NDArray[np.bool_]:
        """Whether points ``x`` (shape (..., n)) lie in the ellipsoid (distance <= 1 + tol)."""
        return self.metric_distance(x) <= 1.0 + tol

    def scaled(self, factor: float) -> Ellipsoid:
        """The ellipsoid scaled by ``factor`` about its centre."""
        return Ellipsoid(self.C * float(factor), self.d)

    def boundary(self, num: int = 200) -> FloatArray:
        """Points on the boundary of a 2-D ellipsoid, shape (num, 2)."""
        if self.dim != 2:
            raise DimensionError(f"boundary needs a 2-D ellipsoid, got dimension {self.dim}")
        a = np.linspace(0.0, 2.0 * np.pi, num)
        return self.d + np.stack([np.cos(a), np.sin(a)], axis=1) @ self.C.T

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return {"C": self.C.tolist(), "d": self.d.tolist()}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Ellipsoid:
        """Inverse of :meth:`to_dict`."""
        return cls(np.asarray(data["C"], float), np.asarray(data["d"], float))


@dataclass(frozen=True)
class InscribedEllipsoid(Record):
    """Result of :func:`max_volume_inscribed_ellipsoid`.

    Attributes
    ----------
    ellipsoid : Ellipsoid
        The inscribed ellipsoid found.
    log_det : float
        Its :math:`\\log\\det C`.
    gap_bound : float
        Upper bound on ``optimum - log_det`` (the barrier method's :math:`2m/t`).
    max_residual : float
        :math:`\\max_i (\\|C a_i\\| + a_i^T d - b_i)` over the normalised rows (<= 0: inside).
    newton_steps : int
        Newton iterations used in total.
    status : str
        ``"optimal"`` when ``gap_bound <= gap_tol``, else ``"max_iterations"``.
    """

    ellipsoid: Ellipsoid
    log_det: float
    gap_bound: float
    max_residual: float
    newton_steps: int
    status: str

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return {
            "ellipsoid": self.ellipsoid.to_dict(),
            "log_det": self.log_det,
            "gap_bound": self.gap_bound,
            "max_residual": self.max_residual,
            "newton_steps": self.newton_steps,
            "status": self.status,
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> InscribedEllipsoid:
        """Inverse of :meth:`to_dict`."""
        return cls(Ellipsoid.from_dict(data["ellipsoid"]), float(data["log_det"]),
                   float(data["gap_bound"]), float(data["max_residual"]),
                   int(data["newton_steps"]), str(data["status"]))


def _sym_basis(n: int) -> FloatArray:
    """Basis E_k of symmetric n x n matrices with C_{jl} = z_k for the k-th pair j <= l."""
    iu = np.triu_indices(n)
    E = np.zeros((iu[0].size, n, n))
    k = np.arange(iu[0].size)
    E[k, iu[0], iu[1]] = 1.0
    E[k, iu[1], iu[0]] = 1.0
    return E


def _chebyshev_ball(A: FloatArray, b: FloatArray) -> tuple[FloatArray, float]:
    """Centre and radius of the largest ball in {A x <= b} (rows of A have unit norm)."""
    n = A.shape[1]
    cost = np.zeros(n + 1)
    cost[-1] = -1.0
    res = linprog(
        cost,
        A_ub=np.hstack([A, np.ones((A.shape[0], 1))]),
        b_ub=b,
        bounds=[(None, None)] * n + [(0.0, None)],
        method="highs",
    )
    if res.status != 0 or res.x is None:
        raise RegionError(f"polytope has no interior or is unbounded (LP status {res.status})")
    return res.x[:n], float(res.x[-1])


def max_volume_inscribed_ellipsoid(
    F: ArrayLike,
    g: ArrayLike,
    *,
    start: Ellipsoid | None = None,
    gap_tol: float = 1e-8,
    mu: float = 20.0,
    t_init: float = 1.0,
    newton_tol: float = 1e-9,
    max_newton: int = 500,
) -> InscribedEllipsoid:
    """Maximum-volume ellipsoid inscribed in the bounded polytope ``{x : F x <= g}``.

    Parameters
    ----------
    F : array_like, shape (m, n)
    g : array_like, shape (m,)
        The polytope; it must be bounded with a non-empty interior.
    start : Ellipsoid, optional
        A strictly inscribed ellipsoid to start from (e.g. the previous IRIS iterate,
        slightly shrunk).  Without it the method starts from a ball at the Chebyshev centre.
    gap_tol : float
        Stop when the bound on ``optimal log det - log det`` is below this.
    mu : float
        Factor by which the barrier weight grows between centring steps.
    t_init : float
        Initial barrier weight t (larger suits a warm start close to the optimum).
    newton_tol : float
        A centring step ends when the squared Newton decrement, divided by the barrier
        weight t, is below this (its suboptimality in units of log det).
    max_newton : int
        Cap on the total number of Newton iterations.

    Returns
    -------
    InscribedEllipsoid

    Raises
    ------
    DimensionError
        If ``F`` and ``g`` do not match.
    RegionError
        If the polytope is unbounded, has an empty interior, or ``start`` is not strictly
        inside it.
    """
    F = np.atleast_2d(checks.array(F, "F", finite=False))
    g = checks.array(g, "g", finite=False).reshape(-1)
    if F.ndim != 2 or F.shape[0] != g.size:
        raise DimensionError(f"F must have shape (m, n) with m = len(g) = {g.size}, got {F.shape}")
    if not (np.all(np.isfinite(F)) and np.all(np.isfinite(g))):
        raise RegionError("F and g must be finite")
    m, n = F.shape
    norms = np.linalg.norm(F, axis=1)
    if np.any(norms == 0.0):
        raise RegionError("F has a zero row")
    A = F / norms[:, None]
    b = g / norms

    if start is None:
        d0, radius = _chebyshev_ball(A, b)
        if radius <= 0.0:
            raise RegionError("polytope has an empty interior")
        C0 = 0.5 * radius * np.eye(n)
    else:
        if start.dim != n:
            raise DimensionError(f"start must have dimension {n}, got {start.dim}")
        C0, d0 = np.array(start.C), np.array(start.d)

    E = _sym_basis(n)
    p = E.shape[0]
    iu = np.triu_indices(n)
    M = np.einsum("knl,il->ink", E, A)  # M[i] @ zC = C a_i, shape (m, n, p)
    MtM = np.einsum("inp,inq->ipq", M, M)  # (m, p, p)
    AAt = np.einsum("ij,ik->ijk", A, A)  # (m, n, n)

    def unpack(z: FloatArray) -> tuple[FloatArray, FloatArray]:
        C = np.empty((n, n))
        C[iu] = z[:p]
        C[iu[1], iu[0]] = z[:p]
        return C, z[p:]

    def value(z: FloatArray, t: float) -> float:
        """Barrier objective; +inf outside the domain (C not PD or a cone violated)."""
        C, d = unpack(z)
        s = b - A @ d
        w = A @ C  # rows C a_i (C symmetric)
        psi = s * s - np.einsum("ij,ij->i", w, w)
        if np.any(s <= 0.0) or np.any(psi <= 0.0):
            return math.inf
        try:
            L = np.linalg.cholesky(C)
        except np.linalg.LinAlgError:
            return math.inf
        return float(-2.0 * t * np.sum(np.log(np.diag(L))) - np.sum(np.log(psi)))

    def derivatives(z: FloatArray, t: float) -> tuple[FloatArray, FloatArray]:
        C, d = unpack(z)
        s = b - A @ d
        w = A @ C
        psi = s * s - np.einsum("ij,ij->i", w, w)
        dpsi = np.concatenate(
            [-2.0 * np.einsum("inp,in->ip", M, w), -2.0 * s[:, None] * A], axis=1
        )  # (m, p + n)
        grad = -np.sum(dpsi / psi[:, None], axis=0)
        hess = np.einsum("ia,ib->ab", dpsi / psi[:, None], dpsi / psi[:, None])
        hess[:p, :p] += np.einsum("ipq,i->pq", 2.0 * MtM, 1.0 / psi)
        hess[p:, p:] -= np.einsum("ijk,i->jk", 2.0 * AAt, 1.0 / psi)
        G = np.linalg.inv(C)
        P = np.einsum("ab,kbc->kac", G, E)  # G E_k
        grad[:p] += -t * np.einsum("kaa->k", P)
        hess[:p, :p] += t * np.einsum("kab,lba->kl", P, P)
        return grad, hess

    z = np.concatenate([C0[iu], d0])
    if not math.isfinite(value(z, 1.0)):
        raise RegionError("start ellipsoid is not strictly inside the polytope")
    t = float(t_init)
    steps = 0
    status = "max_iterations"
    while steps < max_newton:
        # centring: damped Newton on t * (-log det C) + barrier
        while steps < max_newton:
            grad, hess = derivatives(z, t)
            try:
                dz = -np.linalg.solve(hess, grad)
            except np.linalg.LinAlgError:
                dz = -np.linalg.lstsq(hess, grad, rcond=None)[0]
            lam2 = float(-grad @ dz)
            steps += 1
            if lam2 < newton_tol * t:  # suboptimality of the centring ~ lam2 / (2 t)
                break
            step = 1.0
            f0 = value(z, t)
            while step > 1e-9:
                zn = z + step * dz
                if value(zn, t) <= f0 - 0.25 * step * lam2:
                    break
                step *= 0.5
            else:
                break  # no further decrease resolvable in floating point
            z = zn
        if 2.0 * m / t <= gap_tol:
            status = "optimal"
            break
        t *= mu

    C, d = unpack(z)
    w = A @ C
    residual = float(np.max(np.linalg.norm(w, axis=1) + A @ d - b))
    if not residual < 0.0:
        raise RegionError(f"inscribed ellipsoid check failed: residual {residual:.3e} > 0")
    ell = Ellipsoid(C, d)
    return InscribedEllipsoid(
        ellipsoid=ell,
        log_det=ell.log_det,
        gap_bound=2.0 * m / t,
        max_residual=residual,
        newton_steps=steps,
        status=status,
    )
