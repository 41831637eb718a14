r"""A structure-exploiting interior-point solver for horizon problems (linear in the horizon).

The synthesis problems (:mod:`robustjump.core.synthesis`) keep the states as variables:
stage ``t = 0..N`` carries ``y_t`` (the state, possibly with one extra scalar) and stage
``t = 0..N-1`` the input ``u_t``, linked by the dynamics rows

.. math::  Y_1 y_{t+1} + Y_0 y_t + U u_t = e, \qquad G y_t \le h, \qquad
           u_{lo} \le u_t \le u_{hi},

with the cost :math:`\sum_t (q_t^\top y_t + \tfrac12 y_t^\top Q_t y_t) + \tfrac{\rho}{2}
\sum_t |u_t|^2`.  :func:`solve_stages` is a primal-dual interior-point method (Mehrotra
predictor-corrector, infeasible start).  Its Newton step eliminates the inequalities into a
block-diagonal Hessian and the stage variables into the Schur complement
:math:`E \Phi^{-1} E^\top` of the dynamics, which is block tridiagonal with ``r x r`` blocks;
one factorisation serves the predictor and the corrector.  An iteration costs ``O(N r^3)``
flops, and the iteration count barely depends on ``N``.  Two engines run the same
iterations: a compiled one (:mod:`robustjump.core.sparse_kernel`, numba), which loops over
the stages and factorises the Schur complement block by block, and a numpy one, which
batches every operation over the stages (a fixed number of array calls per iteration) and
calls LAPACK's banded Cholesky (``pbtrf``).

The solver assumes the problem is feasible (callers make it so: an elastic variable for
feasibility probes, or a length already proven feasible) and that ``Q_t + G^T D G`` is
positive definite for positive ``D`` (``G`` of full column rank: a bounded region).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from types import ModuleType

import numpy as np
import scipy.linalg
from numpy.typing import NDArray

from robustjump.core import checks
from robustjump.errors import ConfigError, DependencyError, DimensionError

__all__ = ["StageProblem", "StageSolution", "available_engines", "solve_stages"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]

# Primal regularisation of the factorised Newton matrix (not of the problem: the Newton
# system itself is refined against the unregularised matrix).
_REG = 1e-12


@dataclass(frozen=True)
class StageProblem:
    """Data of a stage-structured QP over ``N`` steps (see the module docstring).

    Attributes
    ----------
    Y0, Y1 : ndarray, shape (r, p)
        Dynamics coefficients of ``y_t`` and ``y_{t+1}``.
    U : ndarray, shape (r, m)
        Dynamics coefficient of ``u_t``.
    e : ndarray, shape (r,)
        Right-hand side of the dynamics rows.
    G : ndarray, shape (k, p)
        Stage inequality rows ``G y_t <= h`` (the same at every stage).
    h : ndarray, shape (k,)
    Q : ndarray, shape (N + 1, p, p)
        Stage Hessians of ``y_t``.
    q : ndarray, shape (N + 1, p)
        Stage linear costs of ``y_t``.
    rho : float
        Weight of ``|u|^2 / 2`` (0 for a linear program).
    u_lo, u_hi : ndarray, shape (m,)
        Input bounds (infinite entries allowed).
    """

    Y0: FloatArray
    Y1: FloatArray
    U: FloatArray
    e: FloatArray
    G: FloatArray
    h: FloatArray
    Q: FloatArray
    q: FloatArray
    rho: float
    u_lo: FloatArray
    u_hi: FloatArray

    def __post_init__(self) -> None:
        r, p = checks.array(self.Y0, "Y0", (None, None)).shape
        m = checks.array(self.U, "U", (r, None)).shape[1]
        k = checks.array(self.G, "G", (None, p)).shape[0]
        n1 = checks.array(self.Q, "Q", (None, p, p)).shape[0]
        if n1 < 1:
            raise DimensionError("Q must hold at least one stage (N + 1 >= 1)")
        shapes = {"Y0": (r, p), "Y1": (r, p), "U": (r, m), "e": (r,), "G": (k, p), "h": (k,),
                  "Q": (n1, p, p), "q": (n1, p)}
        for name, shape in shapes.items():
            object.__setattr__(self, name, np.ascontiguousarray(
                checks.array(getattr(self, name), name, shape)))
        object.__setattr__(self, "rho", checks.non_negative(self.rho, "rho"))
        for name in ("u_lo", "u_hi"):
            bound = checks.array(getattr(self, name), name, finite=False)
            if bound.shape != (m,) or np.any(np.isnan(bound)):
                raise DimensionError(f"{name} must be {m} numbers (infinite allowed), got "
                                     f"shape {bound.shape}")
            object.__setattr__(self, name, bound)
        if np.any(self.u_lo > self.u_hi):
            raise ConfigError("u_lo must not exceed u_hi")

    @property
    def steps(self) -> int:
        """Horizon N."""
        return int(self.Q.shape[0]) - 1


@dataclass(frozen=True)
class StageSolution:
    """Outcome of :func:`solve_stages`.

    Attributes
    ----------
    converged : bool
        Whether the residuals and the duality measure reached their tolerances.
    y : ndarray, shape (N + 1, p)
    u : ndarray, shape (N, m)
    iterations : int
    mu : float
        Final duality measure (mean complementarity product).
    """

    converged: bool
    y: FloatArray
    u: FloatArray
    iterations: int
    mu: float


@lru_cache(maxsize=64)
def _band_index(N: int, r: int) -> IntArray:
    """Gather index of the lower band storage of the block-tridiagonal Schur complement.

    The blocks are passed as one flat array ``[diag (N, r, r), sub (N - 1, r, r), 0]``;
    entry ``[d, j]`` of the band (``S[j + d, j]``) is ``flat[index[d, j]]``.
    """
    size = N * r
    d = np.arange(2 * r)[:, None]
    j = np.arange(size)[None, :]
    i = j + d
    s, b = np.divmod(j, r)
    t, a = np.divmod(i, r)
    zero = N * r * r + max(N - 1, 0) * r * r
    idx = np.full((2 * r, size), zero, dtype=np.intp)
    diag = (t == s) & (i < size)
    sub = (t == s + 1) & (i < size)
    idx[diag] = (s * r * r + a * r + b)[diag]
    idx[sub] = (N * r * r + s * r * r + a * r + b)[sub]
    return idx


def _step_length(v: FloatArray, dv: FloatArray) -> float:
    neg = dv < 0
    if not np.any(neg):
        return 1.0
    return float(min(1.0, np.min(-v[neg] / dv[neg])))


class _Iterate:
    """Primal-dual point: ``y``, ``u``, dynamics multipliers ``nu`` and, per inequality
    group (region rows ``y``, lower bounds ``l``, upper bounds ``h``), slacks ``z*`` and
    multipliers ``l*``."""

    def __init__(self, y: FloatArray, u: FloatArray, nu: FloatArray, z: list[FloatArray],
                 lam: list[FloatArray]):
        self.y, self.u, self.nu, self.z, self.lam = y, u, nu, z, lam

    def moved(self, a: float, d: _Iterate) -> _Iterate:
        return _Iterate(self.y + a * d.y, self.u + a * d.u, self.nu + a * d.nu,
                        [v + a * dv for v, dv in zip(self.z, d.z, strict=True)],
                        [v + a * dv for v, dv in zip(self.lam, d.lam, strict=True)])


class _Newton:
    """The Newton system at one iterate, factorised once for predictor and corrector."""

    def __init__(self, P: StageProblem, lo_i: IntArray, hi_i: IntArray, it: _Iterate,
                 res: list[FloatArray], band: IntArray | None):
        self.P, self.lo_i, self.hi_i, self.it, self.res = P, lo_i, hi_i, it, res
        N, (r, p) = P.steps, P.Y0.shape
        self.N, self.r, self.p = N, r, p
        D = [lam / z for lam, z in zip(it.lam, it.z, strict=True)]
        self.Phi_y = P.Q + np.einsum("ki,tk,kj->tij", P.G, D[0], P.G)
        self.Phi_u = np.full((N, P.U.shape[1]), P.rho)
        self.Phi_u[:, lo_i] += D[1]
        self.Phi_u[:, hi_i] += D[2]
        # inverse of the Jacobi-scaled stage matrix (unit diagonal), for accuracy
        sq = np.sqrt(np.einsum("tii->ti", self.Phi_y) + _REG)
        outer = sq[:, :, None] * sq[:, None, :]
        self.Py = np.linalg.inv(self.Phi_y / outer + _REG * np.eye(p)) / outer
        self.Pu = 1.0 / (self.Phi_u + _REG)
        self.chol: FloatArray | None = None
        if N:
            Y0P = P.Y0 @ self.Py  # (N + 1, r, p)
            Sd = (Y0P[:-1] @ P.Y0.T + (P.U * self.Pu[:, None, :]) @ P.U.T
                  + P.Y1 @ self.Py[1:] @ P.Y1.T)
            Ss = Y0P[1:-1] @ P.Y1.T
            flat = np.concatenate([Sd.ravel(), Ss.ravel(), [0.0]])
            assert band is not None
            self.chol = scipy.linalg.cholesky_banded(flat[band], lower=True,
                                                     check_finite=False)

    def _reduced(self, hy: FloatArray, hu: FloatArray, he: FloatArray,
                 ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``Phi dw + E^T dnu = -hw``, ``E dw = -he`` through the banded Schur complement."""
        P, N, r = self.P, self.N, self.r
        py = np.einsum("tij,tj->ti", self.Py, hy)
        pu = self.Pu * hu
        if not N:
            return -py, -pu, np.zeros((0, r))
        rhs = he - (py[1:] @ P.Y1.T + py[:-1] @ P.Y0.T + pu @ P.U.T)
        dnu = scipy.linalg.cho_solve_banded((self.chol, True), rhs.reshape(-1),
                                            check_finite=False).reshape(N, r)
        ety = np.zeros((N + 1, self.p))
        ety[:N] += dnu @ P.Y0
        ety[1:] += dnu @ P.Y1
        return (-(py + np.einsum("tij,tj->ti", self.Py, ety)), -(pu + self.Pu * (dnu @ P.U)),
                dnu)

    def direction(self, rc: list[FloatArray], refine: int) -> _Iterate:
        """Newton direction for the complementarity right-hand sides ``rc`` (per group)."""
        P, N, it = self.P, self.N, self.it
        rdy, rdu, re, riy, ril, rih = self.res
        ri = [riy, ril, rih]
        # reduced dual residual r_d + C^T Z^{-1} (Lambda r_i - r_c)
        w = [(lam * q - c) / z for lam, q, c, z in zip(it.lam, ri, rc, it.z, strict=True)]
        hy = rdy + w[0] @ P.G
        hu = rdu.copy()
        hu[:, self.lo_i] -= w[1]
        hu[:, self.hi_i] += w[2]
        dy, du, dnu = self._reduced(hy, hu, re)
        for _ in range(refine):  # iterative refinement against the unregularised matrix
            ry = np.einsum("tij,tj->ti", self.Phi_y, dy) + hy
            ry[:N] += dnu @ P.Y0
            ry[1:] += dnu @ P.Y1
            ru = self.Phi_u * du + dnu @ P.U + hu
            rr = dy[1:] @ P.Y1.T + dy[:-1] @ P.Y0.T + du @ P.U.T + re
            cy, cu, cn = self._reduced(ry, ru, rr)
            dy, du, dnu = dy + cy, du + cu, dnu + cn
        cw = [dy @ P.G.T, -du[:, self.lo_i], du[:, self.hi_i]]
        dz = [-q - c for q, c in zip(ri, cw, strict=True)]
        dl = [(lam * (q + c) - rcg) / z
              for lam, q, c, rcg, z in zip(it.lam, ri, cw, rc, it.z, strict=True)]
        return _Iterate(dy, du, dnu, dz, dl)


def _max_step(it: _Iterate, d: _Iterate) -> float:
    v = np.concatenate([a.ravel() for a in it.z + it.lam])
    dv = np.concatenate([a.ravel() for a in d.z + d.lam])
    return _step_length(v, dv)


def _complementarity(z: list[FloatArray], lam: list[FloatArray]) -> float:
    return sum(float(np.vdot(a, b)) for a, b in zip(z, lam, strict=True))


# ---- the rules both engines follow (tolerances, refinement, centring); public for the
# compiled engine, which compiles these very functions
def acceptable_iterate(res_p: float, res_d: float, mu: float, tol: float) -> bool:
    """An iterate worth keeping: residuals and duality measure within 10-100 tol."""
    return res_p <= 1e1 * tol and res_d <= 1e2 * tol and mu <= 1e1 * tol


def converged_iterate(res_p: float, res_d: float, mu: float, tol: float) -> bool:
    """A converged iterate: residuals and duality measure within their tolerances."""
    return res_p <= tol and res_d <= 1e1 * tol and mu <= 1e-2 * tol


def degraded_iterate(res_p: float, tol: float) -> bool:
    """The iterates lose accuracy after an acceptable one (ill-conditioned Newton matrix)."""
    return res_p > 1e3 * tol


def refinement_passes(mu: float) -> int:
    """Refinement passes per direction: the Newton matrix grows ill-conditioned as mu
    falls, so the late directions are refined against the unregularised matrix (once,
    then twice)."""
    return 0 if mu > 1e-6 else (1 if mu > 1e-8 else 2)


def centring(mu_aff: float, mu: float) -> float:
    """Mehrotra's centring parameter from the predictor's duality measure."""
    return min(1.0, (mu_aff / mu) ** 3) if mu > 0 else 0.0


@lru_cache(maxsize=1)
def _compiled() -> ModuleType | None:
    """The numba engine (:mod:`robustjump.core.sparse_kernel`), or ``None`` without numba."""
    try:  # imported here, on first use: numba is slow to import
        from robustjump.core import sparse_kernel
    except ImportError:  # pragma: no cover - numba is a dependency
        return None
    return sparse_kernel


def available_engines() -> tuple[str, ...]:
    """Engines of :func:`solve_stages` usable here (``"numba"`` needs numba)."""
    return ("numba", "numpy") if _compiled() is not None else ("numpy",)


def solve_stages(
    P: StageProblem, tol: float = 1e-11, max_iter: int = 80,
    y_start: FloatArray | None = None, u_start: FloatArray | None = None,
    engine: str = "auto",
) -> StageSolution:
    """Solve a stage-structured QP by a primal-dual interior-point method.

    Parameters
    ----------
    P : StageProblem
        The problem (feasible, with a positive definite reduced Hessian; see the module).
    tol : float
        Tolerance on the scaled primal residual and on the duality measure (the dual
        residual is allowed ten times more).
    max_iter : int
        Iteration limit.
    y_start, u_start : ndarray, optional
        Starting primal point (shapes (N + 1, p) and (N, m)); need not be feasible.
    engine : {"auto", "numba", "numpy"}
        ``"numba"``: the compiled engine (:mod:`robustjump.core.sparse_kernel`), whose
        iterations are those of ``"numpy"`` up to rounding; ``"numpy"``: batched array
        operations and LAPACK's banded Cholesky; ``"auto"``: numba when it can be imported.

    Returns
    -------
    StageSolution
        The last iterate (or the last acceptable one, when rounding makes later iterates
        worse), with ``converged`` telling whether the tolerances were met.

    Raises
    ------
    ConfigError
        ``P`` is not a :class:`StageProblem`, or a bad ``tol``, ``max_iter`` or ``engine``.
    DimensionError
        A starting point of the wrong shape.
    """
    if not isinstance(P, StageProblem):
        raise ConfigError(f"P must be a StageProblem, got {type(P).__name__}")
    N = P.steps
    r, p = P.Y0.shape
    tol = checks.positive(tol, "tol")
    max_iter = checks.integer(max_iter, "max_iter", 1)
    lo_i = np.flatnonzero(np.isfinite(P.u_lo))
    hi_i = np.flatnonzero(np.isfinite(P.u_hi))
    lo_v, hi_v = P.u_lo[lo_i], P.u_hi[hi_i]
    G, h = P.G, P.h
    # ---- start
    y = np.zeros((N + 1, p)) if y_start is None else checks.array(y_start, "y_start",
                                                                   (N + 1, p)).copy()
    if u_start is None:
        both = np.isfinite(P.u_lo) & np.isfinite(P.u_hi)
        mid = np.clip(0.0, P.u_lo, P.u_hi)
        mid[both] = 0.5 * (P.u_lo[both] + P.u_hi[both])
        u = np.tile(mid, (N, 1))
    else:
        u = checks.array(u_start, "u_start", (N, P.U.shape[1])).copy()
    z = [np.maximum(h - y @ G.T, 1.0), np.maximum(u[:, lo_i] - lo_v, 1.0),
         np.maximum(hi_v - u[:, hi_i], 1.0)]
    if not isinstance(engine, str) or engine not in ("auto", "numba", "numpy"):
        raise ConfigError(f'engine must be "auto", "numba" or "numpy", got {engine!r:.40}')
    kernel = _compiled() if engine != "numpy" else None
    if engine == "numba" and kernel is None:  # pragma: no cover - numba is a dependency
        raise DependencyError('engine="numba" needs numba')
    if kernel is not None:
        return _solve_compiled(kernel, P, lo_i, hi_i, y, u, z, tol, max_iter)
    it = _Iterate(y, u, np.zeros((N, r)), z, [np.ones_like(v) for v in z])
    n_comp = max(sum(v.size for v in z), 1)
    band = _band_index(N, r) if N else None
    scale_e = 1.0 + float(np.max(np.abs(P.e), initial=0.0))
    scale_h = 1.0 + float(np.max(np.abs(h), initial=0.0))
    scale_d = 1.0 + float(np.max(np.abs(P.q), initial=0.0))
    scale_y = float(max(np.max(np.abs(P.Y0)), np.max(np.abs(P.Y1)), np.max(np.abs(P.U))))
    converged = False
    mu = float("inf")
    k = 0
    best: tuple[FloatArray, FloatArray, int, float, float] | None = None
    for k in range(1, max_iter + 1):  # noqa: B007 - the count is reported
        # ---- residuals
        y, u, nu = it.y, it.u, it.nu
        rdy = it.lam[0] @ G + np.einsum("tij,tj->ti", P.Q, y) + P.q
        rdy[:N] += nu @ P.Y0
        rdy[1:] += nu @ P.Y1
        rdu = P.rho * u + nu @ P.U
        rdu[:, lo_i] -= it.lam[1]
        rdu[:, hi_i] += it.lam[2]
        re = y[1:] @ P.Y1.T + y[:-1] @ P.Y0.T + u @ P.U.T - P.e
        riy = y @ G.T + it.z[0] - h
        ril = -u[:, lo_i] + it.z[1] + lo_v
        rih = u[:, hi_i] + it.z[2] - hi_v
        mu = _complementarity(it.z, it.lam) / n_comp
        res_p = max(np.max(np.abs(re), initial=0.0) / scale_e,
                    max(np.max(np.abs(v), initial=0.0) for v in (riy, ril, rih)) / scale_h)
        # dual residual relative to the largest term of the stationarity rows
        terms = max(P.rho * float(np.max(np.abs(u), initial=0.0)),
                    float(np.max(np.abs(it.lam[0] @ G), initial=0.0)),
                    float(np.max(np.abs(nu), initial=0.0)) * scale_y)
        res_d = max(np.max(np.abs(rdy), initial=0.0), np.max(np.abs(rdu), initial=0.0)) / (
            scale_d + terms)
        if acceptable_iterate(res_p, res_d, mu, tol) and (best is None or res_p <= best[4]):
            # acceptable, and the most accurate so far: kept in case rounding wins later
            best = (y.copy(), u.copy(), k, mu, res_p)
        if converged_iterate(res_p, res_d, mu, tol):
            converged = True
            break
        if best is not None and degraded_iterate(res_p, tol):
            break  # keep the best
        try:
            newton = _Newton(P, lo_i, hi_i, it, [rdy, rdu, re, riy, ril, rih], band)
        except np.linalg.LinAlgError:
            break
        # ---- predictor (affine scaling), then Mehrotra's corrector
        refine = refinement_passes(mu)
        aff = newton.direction([zi * li for zi, li in zip(it.z, it.lam, strict=True)], refine)
        a_aff = _max_step(it, aff)
        trial = it.moved(a_aff, aff)
        sigma = centring(_complementarity(trial.z, trial.lam) / n_comp, mu)
        rc = [zi * li + dz * dl - sigma * mu
              for zi, li, dz, dl in zip(it.z, it.lam, aff.z, aff.lam, strict=True)]
        d = newton.direction(rc, refine)
        it = it.moved(0.995 * _max_step(it, d), d)
    if best is not None:  # the most accurate acceptable iterate
        return StageSolution(True, best[0], best[1], best[2], best[3])
    return StageSolution(converged, it.y, it.u, k, mu)


def _solve_compiled(K: ModuleType, P: StageProblem, lo_i: IntArray, hi_i: IntArray,
                    y: FloatArray, u: FloatArray, z: list[FloatArray], tol: float,
                    max_iter: int) -> StageSolution:
    """The iterations of :func:`solve_stages` on the compiled engine (same rules)."""
    N = P.steps
    r, p = P.Y0.shape
    # StageProblem holds C-contiguous float arrays; y, u and z are fresh ones
    G, Q = P.G, P.Q
    z0, z1, z2 = (np.ascontiguousarray(v) for v in z)
    select = r <= p and bool(np.array_equal(P.Y1, np.eye(r, p)))
    # G by its nonzeros (row a: gv[a, :gn[a]] in the columns gc[a, :gn[a]]), Q by stage
    nonzero = G != 0.0
    gn = np.count_nonzero(nonzero, axis=1).astype(np.intp)
    gc = np.ascontiguousarray(np.argsort(~nonzero, axis=1, kind="stable"), dtype=np.intp)
    gv = np.ascontiguousarray(np.take_along_axis(G, gc, axis=1))
    qnz = np.any(Q != 0.0, axis=(1, 2))
    y_best, u_best = np.empty_like(y), np.empty_like(u)
    converged, it, mu, best_it, best_mu = K.solve(
        P.Y0, P.Y1, P.U, P.e, gn, gc, gv, P.h, Q, qnz, P.q, float(P.rho), select,
        lo_i, np.ascontiguousarray(P.u_lo[lo_i]), hi_i, np.ascontiguousarray(P.u_hi[hi_i]),
        _REG, tol, max_iter, y, u, np.zeros((N, r)), z0, np.ones_like(z0), z1,
        np.ones_like(z1), z2, np.ones_like(z2), y_best, u_best)
    if best_it:  # the most accurate acceptable iterate
        return StageSolution(True, y_best, u_best, int(best_it), float(best_mu))
    return StageSolution(bool(converged), y, u, int(it), float(mu))


# --------------------------------------------------------------------------- problems
def _stack(Q0: FloatArray, Q: FloatArray, N: int) -> FloatArray:
    out = np.broadcast_to(Q, (N + 1, *Q.shape)).copy()
    out[0] = Q0
    return out


def min_norm_stages(A: FloatArray, B: FloatArray, c: FloatArray, F: FloatArray,
                    g: FloatArray, u_lo: FloatArray, u_hi: FloatArray, N: int) -> StageProblem:
    """Problem 3: least ``|u|^2 / 2`` with ``x(0..N)`` in ``{F x <= g}`` (states ``y = x``)."""
    n = A.shape[0]
    zeros = np.zeros((N + 1, n))
    return StageProblem(-A, np.eye(n), -B, c, F, g, np.zeros((N + 1, n, n)), zeros, 1.0,
                        u_lo, u_hi)


def elastic_stages(A: FloatArray, B: FloatArray, c: FloatArray, F: FloatArray, g: FloatArray,
                   u_lo: FloatArray, u_hi: FloatArray, N: int, x_ref: FloatArray,
                   eps: float) -> StageProblem:
    r"""Feasibility probe: ``y_t = (x_t, s_t)`` with ``F x_t - g <= s_t``, ``s_t >= 0``.

    Cost :math:`\sum_t s_t + \epsilon (|x_0 - x_{ref}|^2 + |u|^2) / 2`: the violations are
    an exact penalty of the strictly convex probe, so ``s = 0`` at the optimum whenever a
    window exists and :math:`1/\epsilon` exceeds the probe's multipliers; ``s > 0``
    whenever none exists.
    """
    n = A.shape[0]
    k = F.shape[0]
    Y0 = np.hstack([-A, np.zeros((n, 1))])
    Y1 = np.hstack([np.eye(n), np.zeros((n, 1))])
    G = np.block([[F, -np.ones((k, 1))], [np.zeros((1, n)), -np.ones((1, 1))]])
    h = np.r_[g, 0.0]
    Q0 = np.zeros((n + 1, n + 1))
    Q0[:n, :n] = eps * np.eye(n)
    q = np.zeros((N + 1, n + 1))
    q[:, n] = 1.0
    q[0, :n] = -eps * x_ref
    return StageProblem(Y0, Y1, -B, c, G, h, _stack(Q0, np.zeros((n + 1, n + 1)), N), q, eps,
                        u_lo, u_hi)


def precise_stages(A: FloatArray, B: FloatArray, c: FloatArray, F: FloatArray, g: FloatArray,
                   u_lo: FloatArray, u_hi: FloatArray, N: int, center: FloatArray,
                   ) -> StageProblem:
    r"""Problem 5: least :math:`\gamma` with :math:`F (x_t - x_c) \le \gamma (g - F x_c)`.

    :math:`\gamma` is carried as a constant extra state, ``y_t = (x_t, \gamma_t)`` with
    :math:`\gamma_{t+1} = \gamma_t`, which keeps the problem banded.
    """
    n = A.shape[0]
    slack = g - F @ center
    Y0 = -np.block([[A, np.zeros((n, 1))], [np.zeros((1, n)), np.ones((1, 1))]])
    U = -np.vstack([B, np.zeros((1, B.shape[1]))])
    G = np.block([[F, -slack[:, None]], [np.zeros((1, n)), -np.ones((1, 1))]])
    h = np.r_[F @ center, 0.0]
    q = np.zeros((N + 1, n + 1))
    q[0, n] = 1.0
    return StageProblem(Y0, np.eye(n + 1), U, np.r_[c, 0.0], G, h,
                        np.zeros((N + 1, n + 1, n + 1)), q, 0.0, u_lo, u_hi)
