"""Compiled (numba) kernels of :func:`robustjump.core.sparse.solve_stages`.

The compiled engine runs the iterations of the numpy engine of :mod:`robustjump.core.sparse`
(Mehrotra's predictor-corrector from an infeasible start, the Jacobi-scaled inverse of each
stage's Hessian, the block-tridiagonal Schur complement of the dynamics, refinement passes
against the unregularised matrix once the duality measure is small, the same tolerances and
the same choice of the returned iterate); the loop over the iterations stays in Python, and
every loop over the stages runs here:

* ``residuals`` and ``measures``: the rows of the optimality conditions and their
  scaled norms;
* ``factor``: the stage Hessians, their inverses, and the block Cholesky factor of the
  Schur complement (``L_t L_t^T = S_tt - M_t M_t^T`` with ``M_t = S_{t,t-1} L_{t-1}^{-T}``,
  the banded Cholesky factor of the numpy engine in another order of the same operations);
* ``direction``: one Newton direction through that factor;
* ``max_step`` and ``trial_complementarity``: the step to the boundary and
  Mehrotra's centring measure.

So an iteration costs ``O(N r^3)`` flops and a few calls from Python, whatever ``N``.  Every
function is cached on disk (``cache=True``), so a second process compiles nothing.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

_jit = njit(cache=True, nogil=True, error_model="numpy", fastmath={"contract", "reassoc"})


@_jit
def _chol(A, L):  # pragma: no cover - compiled
    """Lower Cholesky factor of the small symmetric ``A`` into ``L``; False if not PD."""
    n = A.shape[0]
    for j in range(n):
        s = A[j, j]
        for k in range(j):
            s -= L[j, k] * L[j, k]
        if not s > 0.0:
            return False
        d = math.sqrt(s)
        L[j, j] = d
        for i in range(j + 1, n):
            s = A[i, j]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            L[i, j] = s / d
        for i in range(j):
            L[i, j] = 0.0
    return True


@_jit
def _lower_solve(L, b):  # pragma: no cover - compiled
    """``b <- L^{-1} b`` in place (``L`` lower triangular)."""
    n = L.shape[0]
    for i in range(n):
        s = b[i]
        for k in range(i):
            s -= L[i, k] * b[k]
        b[i] = s / L[i, i]


@_jit
def _upper_solve(L, b):  # pragma: no cover - compiled
    """``b <- L^{-T} b`` in place (``L`` lower triangular)."""
    n = L.shape[0]
    for i in range(n - 1, -1, -1):
        s = b[i]
        for k in range(i + 1, n):
            s -= L[k, i] * b[k]
        b[i] = s / L[i, i]


@_jit
def factor(Y0, Y1, U, G, Q, rho, lo_i, hi_i, z0, l0, z1, l1, z2, l2, reg, select,
            Phi_y, Phi_u, Py, Pu, Ld, Ms):  # pragma: no cover - compiled
    """Stage Hessians, their inverses and the block Cholesky factor of the Schur complement.

    ``select``: ``Y1`` is ``[I 0]`` (it selects the first ``r`` entries of ``y``), so its
    products are read off instead of multiplied.  Returns False when a stage matrix or the
    Schur complement is not positive definite (numerically).
    """
    N1, p = Q.shape[0], Q.shape[1]
    N = N1 - 1
    r, m, k = Y0.shape[0], U.shape[1], G.shape[0]
    A = np.empty((p, p))
    C = np.empty((p, p))
    sq = np.empty(p)
    d = np.empty(k)
    for t in range(N1):
        for a in range(k):
            d[a] = l0[t, a] / z0[t, a]
        for i in range(p):
            for j in range(p):
                Phi_y[t, i, j] = Q[t, i, j]
        for a in range(k):
            for i in range(p):
                c = d[a] * G[a, i]
                if c != 0.0:
                    for j in range(i, p):
                        Phi_y[t, i, j] += c * G[a, j]
        for i in range(p):
            for j in range(i):
                Phi_y[t, i, j] = Phi_y[t, j, i]
        # inverse of the Jacobi-scaled stage matrix (unit diagonal), for accuracy
        for i in range(p):
            sq[i] = 1.0 / math.sqrt(Phi_y[t, i, i] + reg)
        for i in range(p):
            for j in range(p):
                A[i, j] = Phi_y[t, i, j] * sq[i] * sq[j]
            A[i, i] += reg
        if not _chol(A, C):
            return False
        _lower_inverse(C, A)  # A <- C^{-1};  Py = S C^{-T} C^{-1} S,  S = diag(sq)
        for i in range(p):
            for j in range(p):
                Py[t, i, j] = 0.0
        for a in range(p):
            for i in range(a + 1):
                c = A[a, i]
                for j in range(i, a + 1):
                    Py[t, i, j] += c * A[a, j]
        for i in range(p):
            for j in range(i, p):
                v = Py[t, i, j] * sq[i] * sq[j]
                Py[t, i, j] = v
                Py[t, j, i] = v
    for t in range(N):
        for j in range(m):
            Phi_u[t, j] = rho
        for a in range(lo_i.shape[0]):
            Phi_u[t, lo_i[a]] += l1[t, a] / z1[t, a]
        for a in range(hi_i.shape[0]):
            Phi_u[t, hi_i[a]] += l2[t, a] / z2[t, a]
        for j in range(m):
            Pu[t, j] = 1.0 / (Phi_u[t, j] + reg)
    if N == 0:
        return True
    W0 = np.empty((r, p))  # Y0 Py_t
    W1 = np.empty((r, p))  # Y1 Py_{t+1}
    S = np.empty((r, r))
    row = np.empty(r)
    dinv = np.empty(r)  # reciprocal diagonal of L_{t-1}
    Y0T = np.ascontiguousarray(Y0.T)
    Y1T = np.ascontiguousarray(Y1.T)
    UT = np.ascontiguousarray(U.T)
    for t in range(N):
        for i in range(r):
            for j in range(p):
                W0[i, j] = 0.0
            for a in range(p):
                c = Y0[i, a]
                if c != 0.0:
                    for j in range(p):
                        W0[i, j] += c * Py[t, a, j]
        if not select:
            for i in range(r):
                for j in range(p):
                    W1[i, j] = 0.0
                for a in range(p):
                    c = Y1[i, a]
                    if c != 0.0:
                        for j in range(p):
                            W1[i, j] += c * Py[t + 1, a, j]
        # S_tt = Y0 Py_t Y0^T + U Pu_t U^T + Y1 Py_{t+1} Y1^T (lower triangle, row by row)
        for i in range(r):
            for j in range(i + 1):
                S[i, j] = Py[t + 1, i, j] if select else 0.0
            for a in range(p):
                c = W0[i, a]
                for j in range(i + 1):
                    S[i, j] += c * Y0T[a, j]
            if not select:
                for a in range(p):
                    c = W1[i, a]
                    for j in range(i + 1):
                        S[i, j] += c * Y1T[a, j]
            for a in range(m):
                c = U[i, a] * Pu[t, a]
                for j in range(i + 1):
                    S[i, j] += c * UT[a, j]
        if t > 0:
            # S_{t,t-1} = Y0 Py_t Y1^T;  M_t = S_{t,t-1} L_{t-1}^{-T};  S_tt -= M_t M_t^T
            for i in range(r):
                if select:
                    for j in range(r):
                        row[j] = W0[i, j]
                else:
                    for j in range(r):
                        s = 0.0
                        for a in range(p):
                            s += W0[i, a] * Y1[j, a]
                        row[j] = s
                for j in range(r):  # row <- L_{t-1}^{-1} row
                    v = row[j]
                    for a in range(j):
                        v -= Ld[t - 1, j, a] * row[a]
                    row[j] = v * dinv[j]
                for j in range(r):
                    Ms[t, i, j] = row[j]
            for i in range(r):
                for j in range(i + 1):
                    s = 0.0
                    for a in range(r):
                        s += Ms[t, i, a] * Ms[t, j, a]
                    S[i, j] -= s
        for i in range(r):
            for j in range(i + 1, r):
                S[i, j] = S[j, i]
        if not _chol(S, Ld[t]):
            return False
        for j in range(r):
            dinv[j] = 1.0 / Ld[t, j, j]
    return True


@_jit
def _lower_inverse(L, out):  # pragma: no cover - compiled
    """``out <- L^{-1}`` (lower triangular) for the lower triangular ``L``."""
    n = L.shape[0]
    for i in range(n):
        for j in range(n):
            out[i, j] = 0.0
        out[i, i] = 1.0 / L[i, i]
    for j in range(n):
        for i in range(j + 1, n):
            s = 0.0
            for a in range(j, i):
                s += L[i, a] * out[a, j]
            out[i, j] = -s * out[i, i]


@_jit
def _reduced(Y0, Y1, U, Py, Pu, Ld, Ms, hy, hu, he, dy, du, dnu):  # pragma: no cover
    """``Phi dw + E^T dnu = -hw``, ``E dw = -he`` through the factorised Schur complement."""
    N1, p = hy.shape[0], hy.shape[1]
    N = N1 - 1
    r, m = Y0.shape[0], U.shape[1]
    py = np.empty((N1, p))
    for t in range(N1):
        for i in range(p):
            s = 0.0
            for j in range(p):
                s += Py[t, i, j] * hy[t, j]
            py[t, i] = s
    pu = np.empty((N, m))
    for t in range(N):
        for j in range(m):
            pu[t, j] = Pu[t, j] * hu[t, j]
    # rhs, then the forward and backward block solves, in dnu
    for t in range(N):
        for i in range(r):
            s = he[t, i]
            for a in range(p):
                s -= Y1[i, a] * py[t + 1, a] + Y0[i, a] * py[t, a]
            for a in range(m):
                s -= U[i, a] * pu[t, a]
            dnu[t, i] = s
    for t in range(N):
        if t > 0:
            for i in range(r):
                s = 0.0
                for a in range(r):
                    s += Ms[t, i, a] * dnu[t - 1, a]
                dnu[t, i] -= s
        _lower_solve(Ld[t], dnu[t])
    for t in range(N - 1, -1, -1):
        if t < N - 1:
            for i in range(r):
                s = 0.0
                for a in range(r):
                    s += Ms[t + 1, a, i] * dnu[t + 1, a]
                dnu[t, i] -= s
        _upper_solve(Ld[t], dnu[t])
    ety = np.zeros((N1, p))
    for t in range(N):
        for j in range(p):
            s0 = 0.0
            s1 = 0.0
            for i in range(r):
                s0 += dnu[t, i] * Y0[i, j]
                s1 += dnu[t, i] * Y1[i, j]
            ety[t, j] += s0
            ety[t + 1, j] += s1
    for t in range(N1):
        for i in range(p):
            s = 0.0
            for j in range(p):
                s += Py[t, i, j] * ety[t, j]
            dy[t, i] = -(py[t, i] + s)
    for t in range(N):
        for j in range(m):
            s = 0.0
            for i in range(r):
                s += dnu[t, i] * U[i, j]
            du[t, j] = -(pu[t, j] + Pu[t, j] * s)


@_jit
def residuals(Y0, Y1, U, e, G, h, Q, q, rho, lo_i, lo_v, hi_i, hi_v, y, u, nu,
               z0, l0, z1, l1, z2, l2, rdy, rdu, re, riy, ril, rih):  # pragma: no cover
    """Dual rows ``rdy, rdu``, dynamics rows ``re`` and inequality rows ``ri*``."""
    N1, p = y.shape[0], y.shape[1]
    N = N1 - 1
    r, m, k = Y0.shape[0], U.shape[1], G.shape[0]
    for t in range(N1):
        for j in range(p):
            s = q[t, j]
            for a in range(k):
                s += l0[t, a] * G[a, j]
            for a in range(p):
                s += Q[t, j, a] * y[t, a]
            if t < N:
                for i in range(r):
                    s += nu[t, i] * Y0[i, j]
            if t > 0:
                for i in range(r):
                    s += nu[t - 1, i] * Y1[i, j]
            rdy[t, j] = s
        for a in range(k):
            s = z0[t, a] - h[a]
            for j in range(p):
                s += G[a, j] * y[t, j]
            riy[t, a] = s
    for t in range(N):
        for j in range(m):
            s = rho * u[t, j]
            for i in range(r):
                s += nu[t, i] * U[i, j]
            rdu[t, j] = s
        for a in range(lo_i.shape[0]):
            rdu[t, lo_i[a]] -= l1[t, a]
            ril[t, a] = -u[t, lo_i[a]] + z1[t, a] + lo_v[a]
        for a in range(hi_i.shape[0]):
            rdu[t, hi_i[a]] += l2[t, a]
            rih[t, a] = u[t, hi_i[a]] + z2[t, a] - hi_v[a]
        for i in range(r):
            s = -e[i]
            for j in range(p):
                s += Y1[i, j] * y[t + 1, j] + Y0[i, j] * y[t, j]
            for j in range(m):
                s += U[i, j] * u[t, j]
            re[t, i] = s


@_jit
def direction(Y0, Y1, U, G, Phi_y, Phi_u, Py, Pu, Ld, Ms, lo_i, hi_i, rdy, rdu, re,
               riy, ril, rih, z0, l0, z1, l1, z2, l2, rc0, rc1, rc2, refine,
               dy, du, dnu, dz0, dl0, dz1, dl1, dz2, dl2):  # pragma: no cover - compiled
    """Newton direction for the complementarity right-hand sides ``rc*``."""
    N1, p = dy.shape[0], dy.shape[1]
    N = N1 - 1
    r, m, k = Y0.shape[0], U.shape[1], G.shape[0]
    nlo, nhi = lo_i.shape[0], hi_i.shape[0]
    hy = rdy.copy()
    for t in range(N1):
        for a in range(k):
            w = (l0[t, a] * riy[t, a] - rc0[t, a]) / z0[t, a]
            for j in range(p):
                hy[t, j] += w * G[a, j]
    hu = rdu.copy()
    for t in range(N):
        for a in range(nlo):
            hu[t, lo_i[a]] -= (l1[t, a] * ril[t, a] - rc1[t, a]) / z1[t, a]
        for a in range(nhi):
            hu[t, hi_i[a]] += (l2[t, a] * rih[t, a] - rc2[t, a]) / z2[t, a]
    _reduced(Y0, Y1, U, Py, Pu, Ld, Ms, hy, hu, re, dy, du, dnu)
    if refine > 0:
        ry = np.empty((N1, p))
        ru = np.empty((N, m))
        rr = np.empty((N, r))
        cy = np.empty((N1, p))
        cu = np.empty((N, m))
        cn = np.empty((N, r))
        for _ in range(refine):
            for t in range(N1):
                for i in range(p):
                    s = hy[t, i]
                    for j in range(p):
                        s += Phi_y[t, i, j] * dy[t, j]
                    if t < N:
                        for a in range(r):
                            s += dnu[t, a] * Y0[a, i]
                    if t > 0:
                        for a in range(r):
                            s += dnu[t - 1, a] * Y1[a, i]
                    ry[t, i] = s
            for t in range(N):
                for j in range(m):
                    s = Phi_u[t, j] * du[t, j] + hu[t, j]
                    for a in range(r):
                        s += dnu[t, a] * U[a, j]
                    ru[t, j] = s
                for i in range(r):
                    s = re[t, i]
                    for j in range(p):
                        s += Y1[i, j] * dy[t + 1, j] + Y0[i, j] * dy[t, j]
                    for j in range(m):
                        s += U[i, j] * du[t, j]
                    rr[t, i] = s
            _reduced(Y0, Y1, U, Py, Pu, Ld, Ms, ry, ru, rr, cy, cu, cn)
            dy += cy
            du += cu
            dnu += cn
    for t in range(N1):
        for a in range(k):
            c = 0.0
            for j in range(p):
                c += G[a, j] * dy[t, j]
            dz0[t, a] = -riy[t, a] - c
            dl0[t, a] = (l0[t, a] * (riy[t, a] + c) - rc0[t, a]) / z0[t, a]
    for t in range(N):
        for a in range(nlo):
            c = -du[t, lo_i[a]]
            dz1[t, a] = -ril[t, a] - c
            dl1[t, a] = (l1[t, a] * (ril[t, a] + c) - rc1[t, a]) / z1[t, a]
        for a in range(nhi):
            c = du[t, hi_i[a]]
            dz2[t, a] = -rih[t, a] - c
            dl2[t, a] = (l2[t, a] * (rih[t, a] + c) - rc2[t, a]) / z2[t, a]


@_jit
def _max_step_part(v, dv, a):  # pragma: no cover - compiled
    for t in range(v.shape[0]):
        for j in range(v.shape[1]):
            if dv[t, j] < 0.0:
                b = -v[t, j] / dv[t, j]
                if b < a:
                    a = b
    return a


@_jit
def max_step(z0, l0, z1, l1, z2, l2, dz0, dl0, dz1, dl1, dz2, dl2):  # pragma: no cover
    a = 1.0
    a = _max_step_part(z0, dz0, a)
    a = _max_step_part(z1, dz1, a)
    a = _max_step_part(z2, dz2, a)
    a = _max_step_part(l0, dl0, a)
    a = _max_step_part(l1, dl1, a)
    return _max_step_part(l2, dl2, a)


@_jit
def _dot(a, b):  # pragma: no cover - compiled
    s = 0.0
    for t in range(a.shape[0]):
        for j in range(a.shape[1]):
            s += a[t, j] * b[t, j]
    return s


@_jit
def _maxabs(a):  # pragma: no cover - compiled
    s = 0.0
    for v in a.ravel():
        if abs(v) > s:
            s = abs(v)
    return s


@_jit
def _trial_complementarity(z, lam, dz, dl, a):  # pragma: no cover - compiled
    s = 0.0
    for t in range(z.shape[0]):
        for j in range(z.shape[1]):
            s += (z[t, j] + a * dz[t, j]) * (lam[t, j] + a * dl[t, j])
    return s


@_jit
def measures(Y0, Y1, U, e, G, h, q, rho, u, nu, z0, l0, z1, l1, z2, l2, rdy, rdu, re,
             riy, ril, rih):  # pragma: no cover - compiled
    """``(mu, res_p, res_d)``: duality measure, scaled primal and dual residuals."""
    n_comp = max(z0.size + z1.size + z2.size, 1)
    mu = (_dot(z0, l0) + _dot(z1, l1) + _dot(z2, l2)) / n_comp
    res_p = max(_maxabs(re) / (1.0 + _maxabs(e)),
                max(_maxabs(riy), max(_maxabs(ril), _maxabs(rih))) / (1.0 + _maxabs(h)))
    # dual residual relative to the largest term of the stationarity rows
    lg = 0.0
    for t in range(l0.shape[0]):
        for j in range(G.shape[1]):
            s = 0.0
            for a in range(G.shape[0]):
                s += l0[t, a] * G[a, j]
            if abs(s) > lg:
                lg = abs(s)
    scale_y = max(_maxabs(Y0), max(_maxabs(Y1), _maxabs(U)))
    terms = max(rho * _maxabs(u), max(lg, _maxabs(nu) * scale_y))
    res_d = max(_maxabs(rdy), _maxabs(rdu)) / (1.0 + _maxabs(q) + terms)
    return mu, res_p, res_d


@_jit
def trial_complementarity(z0, l0, z1, l1, z2, l2, dz0, dl0, dz1, dl1, dz2, dl2,
                          a):  # pragma: no cover - compiled
    """Mean complementarity product after a step ``a`` along the direction."""
    n_comp = max(z0.size + z1.size + z2.size, 1)
    return (_trial_complementarity(z0, l0, dz0, dl0, a)
            + _trial_complementarity(z1, l1, dz1, dl1, a)
            + _trial_complementarity(z2, l2, dz2, dl2, a)) / n_comp
