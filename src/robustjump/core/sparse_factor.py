"""Compiled (numba) factorisation of the Newton matrix of the banded interior-point method.

Used by :mod:`robustjump.core.sparse_kernel` (the compiled engine of
:func:`robustjump.core.sparse.solve_stages`):

* ``factor``: the stage Hessians ``Phi_t = Q_t + G^T D_t G``, the inverses of their
  Jacobi-scaled forms, and the block Cholesky factor of the block-tridiagonal Schur
  complement of the dynamics (``L_t L_t^T = S_tt - M_t M_t^T`` with ``M_t = S_{t,t-1}
  L_{t-1}^{-T}``; ``L_t^{-1}`` is kept, so that the block solves are products);
* ``reduced_solve``: one solve of the Newton system through that factor.

The work that is independent from stage to stage (the stage matrices, their inverses, the
blocks of the Schur complement, the products with the inverses) runs on blocks of stages
held stage-innermost, so that its loops run over the stages and vectorise; only the
recursion of the block factor and the block forward and backward solves go stage by stage.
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
        dinv = 1.0 / d
        for i in range(j + 1, n):
            s = A[i, j]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            L[i, j] = s * dinv
        for i in range(j):
            L[i, j] = 0.0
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


#: Stages per block of the stage-inner loops (the arrays of one block stay in cache).
_BLOCK = 64


@_jit
def _stage_inverses(gn, gc, gv, Q, l0, rz0, reg, PyS):  # pragma: no cover - compiled
    """The inverse ``PyS[:, :, t]`` of ``Phi_t = Q_t + G^T diag(l0_t rz0_t) G`` (``rz0`` the
    reciprocals of the slacks ``z0``).

    The inverse is that of the Jacobi-scaled matrix (unit diagonal), for accuracy.  Blocks
    of stages are held stage-innermost (``[i, j, s]``), so that every loop over a block
    runs over the stages and vectorises; the inverses are stored in that order too.
    Returns False when a stage matrix is not positive definite (numerically).
    """
    N1, p = Q.shape[0], Q.shape[1]
    k = gn.shape[0]
    B = _BLOCK
    d = np.empty((k, B))
    Ph = np.empty((p, p, B))  # upper triangle of Phi_t
    L = np.empty((p, p, B))  # lower triangle: the scaled matrix, then its Cholesky factor
    Li = np.empty((p, p, B))  # lower triangle: the inverse of that factor
    sq = np.empty((p, B))
    w = np.empty(B)
    for c0 in range(0, N1, B):
        nc = min(B, N1 - c0)
        for a in range(k):
            for s in range(nc):
                d[a, s] = l0[c0 + s, a] * rz0[c0 + s, a]
        for i in range(p):
            for j in range(i, p):
                for s in range(nc):
                    Ph[i, j, s] = Q[c0 + s, i, j]
        for a in range(k):
            for b in range(gn[a]):
                i, gi = gc[a, b], gv[a, b]
                for b2 in range(b, gn[a]):
                    j, gj = gc[a, b2], gv[a, b2]
                    for s in range(nc):
                        Ph[i, j, s] += (d[a, s] * gi) * gj
        for i in range(p):
            for s in range(nc):
                sq[i, s] = 1.0 / math.sqrt(Ph[i, i, s] + reg)
        for i in range(p):
            for j in range(i + 1):
                for s in range(nc):
                    L[i, j, s] = Ph[j, i, s] * sq[i, s] * sq[j, s]
            for s in range(nc):
                L[i, i, s] += reg
        # Cholesky factor, in place (column by column)
        for j in range(p):
            for s in range(nc):
                w[s] = L[j, j, s]
            for a in range(j):
                for s in range(nc):
                    w[s] -= L[j, a, s] * L[j, a, s]
            for s in range(nc):
                if not w[s] > 0.0:
                    return False
            for s in range(nc):
                L[j, j, s] = math.sqrt(w[s])
            for i in range(j + 1, p):
                for s in range(nc):
                    w[s] = L[i, j, s]
                for a in range(j):
                    for s in range(nc):
                        w[s] -= L[i, a, s] * L[j, a, s]
                for s in range(nc):
                    L[i, j, s] = w[s] / L[j, j, s]
        # Li = L^{-1}
        for i in range(p):
            for s in range(nc):
                Li[i, i, s] = 1.0 / L[i, i, s]
        for j in range(p):
            for i in range(j + 1, p):
                for s in range(nc):
                    w[s] = 0.0
                for a in range(j, i):
                    for s in range(nc):
                        w[s] += L[i, a, s] * Li[a, j, s]
                for s in range(nc):
                    Li[i, j, s] = -w[s] * Li[i, i, s]
        # Py = S Li^T Li S, S = diag(sq)
        for i in range(p):
            for j in range(i, p):
                for s in range(nc):
                    w[s] = 0.0
                for a in range(j, p):
                    for s in range(nc):
                        w[s] += Li[a, i, s] * Li[a, j, s]
                for s in range(nc):
                    v = w[s] * sq[i, s] * sq[j, s]
                    PyS[i, j, c0 + s] = v
                    PyS[j, i, c0 + s] = v
    return True


@_jit
def _schur_blocks(Y0, Y1, U, Pu, PyS, select, Sd, Ss):  # pragma: no cover - compiled
    """Blocks of the Schur complement: ``Sd[t]`` (lower triangle) ``= Y0 Py_t Y0^T +
    U Pu_t U^T + Y1 Py_{t+1} Y1^T`` and ``Ss[t] = Y0 Py_t Y1^T`` (``S_{t,t-1}``, t >= 1),
    by blocks of stages held stage-innermost (see :func:`_stage_inverses`)."""
    N = Pu.shape[0]
    r, p, m = Y0.shape[0], Y0.shape[1], U.shape[1]
    if select:
        _schur_blocks_select(Y0, U, Pu, PyS, Sd, Ss)
        return
    B = _BLOCK
    W0 = np.empty((r, p, B))  # Y0 Py_t
    W1 = np.empty((r, p, B))  # Y1 Py_{t+1}
    S = np.empty((r, r, B))
    for c0 in range(0, N, B):
        nc = min(B, N - c0)
        for i in range(r):
            for j in range(p):
                for s in range(nc):
                    W0[i, j, s] = 0.0
            for a in range(p):
                c = Y0[i, a]
                if c != 0.0:
                    for j in range(p):
                        for s in range(nc):
                            W0[i, j, s] += c * PyS[a, j, c0 + s]
        if not select:
            for i in range(r):
                for j in range(p):
                    for s in range(nc):
                        W1[i, j, s] = 0.0
                for a in range(p):
                    c = Y1[i, a]
                    if c != 0.0:
                        for j in range(p):
                            for s in range(nc):
                                W1[i, j, s] += c * PyS[a, j, c0 + 1 + s]
        for i in range(r):
            for j in range(i + 1):
                if select:
                    for s in range(nc):
                        S[i, j, s] = PyS[i, j, c0 + 1 + s]
                else:
                    for s in range(nc):
                        S[i, j, s] = 0.0
                for a in range(p):
                    c = Y0[j, a]
                    for s in range(nc):
                        S[i, j, s] += W0[i, a, s] * c
                if not select:
                    for a in range(p):
                        c = Y1[j, a]
                        for s in range(nc):
                            S[i, j, s] += W1[i, a, s] * c
                for a in range(m):
                    c = U[j, a]
                    ui = U[i, a]
                    for s in range(nc):
                        S[i, j, s] += (ui * Pu[c0 + s, a]) * c
        for s in range(nc):
            t = c0 + s
            for i in range(r):
                for j in range(i + 1):
                    Sd[t, i, j] = S[i, j, s]
        for i in range(r):
            for j in range(r):
                if select:
                    for s in range(nc):
                        S[i, j, s] = W0[i, j, s]
                else:
                    for s in range(nc):
                        S[i, j, s] = 0.0
                    for a in range(p):
                        c = Y1[j, a]
                        for s in range(nc):
                            S[i, j, s] += W0[i, a, s] * c
        for s in range(nc):
            t = c0 + s
            for i in range(r):
                for j in range(r):
                    Ss[t, j, i] = S[i, j, s]


@_jit
def _schur_blocks_select(Y0, U, Pu, PyS, Sd, Ss):  # pragma: no cover - compiled
    """:func:`_schur_blocks` for ``Y1 = [I 0]``: ``Y0 Py_t`` for every stage in one matrix
    product (``PyS`` is ``(p, p (N + 1))`` stage-innermost), then ``Y0 Py_t Y0^T`` in one
    product per row."""
    N = Pu.shape[0]
    r, p, m = Y0.shape[0], Y0.shape[1], U.shape[1]
    N1 = PyS.shape[2]
    W = np.dot(Y0, PyS.reshape((p, p * N1))).reshape((r, p, N1))  # W[i, j, t] = (Y0 Py_t)_ij
    for i in range(r):
        Si = np.dot(Y0, W[i])  # Si[j, t] = (Y0 Py_t Y0^T)_ij
        for t in range(N):
            for j in range(i + 1):
                s = PyS[i, j, t + 1] + Si[j, t]
                for a in range(m):
                    s += (U[i, a] * Pu[t, a]) * U[j, a]
                Sd[t, i, j] = s
            if t > 0:
                for j in range(r):
                    Ss[t, j, i] = W[i, j, t]


@_jit
def factor(Y0, Y1, U, gn, gc, gv, Q, rho, lo_i, hi_i, rz0, l0, rz1, l1, rz2, l2, reg, select,
           Phi_u, PyS, Pu, Ld, Ms):  # pragma: no cover - compiled
    """Inverses of the stage Hessians and the block Cholesky factor of the Schur complement.

    ``select``: ``Y1`` is ``[I 0]`` (it selects the first ``r`` entries of ``y``), so its
    products are read off instead of multiplied; ``rz*`` are the reciprocals of the slacks
    and ``G`` is passed by its nonzeros (as in
    :func:`robustjump.core.sparse_kernel.residuals`).  The stage inverses ``PyS`` are stored
    stage-innermost (shape ``(p, p, N + 1)``), and ``Ld[t]`` holds ``L_t^{-1}``.  Returns
    False when a stage matrix or the Schur complement is not positive definite
    (numerically).
    """
    N = Q.shape[0] - 1
    r, m = Y0.shape[0], U.shape[1]
    if not _stage_inverses(gn, gc, gv, Q, l0, rz0, reg, PyS):
        return False
    for t in range(N):
        for j in range(m):
            Phi_u[t, j] = rho
        for a in range(lo_i.shape[0]):
            Phi_u[t, lo_i[a]] += l1[t, a] * rz1[t, a]
        for a in range(hi_i.shape[0]):
            Phi_u[t, hi_i[a]] += l2[t, a] * rz2[t, a]
        for j in range(m):
            Pu[t, j] = 1.0 / (Phi_u[t, j] + reg)
    if N == 0:
        return True
    _schur_blocks(Y0, Y1, U, Pu, PyS, select, Ld, Ms)
    # the block Cholesky recursion: M_t = S_{t,t-1} L_{t-1}^{-T}, L_t L_t^T = S_tt - M_t M_t^T;
    # Ms[t] holds S_{t,t-1}^T, then M_t^T (rows contiguous for the products below), and Ld[t]
    # is overwritten with L_t^{-1} (lower triangular), so that the solves are products
    row = np.empty(r)
    Lt = np.empty((r, r))
    for t in range(N):
        if t > 0:
            for j in range(r - 1, -1, -1):  # row j of M_t^T = L_{t-1}^{-1}[j] S_{t,t-1}^T
                for i in range(r):
                    row[i] = 0.0
                for a in range(j + 1):
                    c = Ld[t - 1, j, a]
                    for i in range(r):
                        row[i] += c * Ms[t, a, i]
                for i in range(r):
                    Ms[t, j, i] = row[i]
            for a in range(r):  # S_tt -= M_t M_t^T (both triangles)
                for i in range(r):
                    c = Ms[t, a, i]
                    for j in range(r):
                        Ld[t, i, j] -= c * Ms[t, a, j]
        if not _chol(Ld[t], Lt):
            return False
        _lower_inverse(Lt, Ld[t])
    return True


@_jit
def reduced_solve(Y0, Y1, U, PyS, Pu, Ld, Ms, select, hy, hu, he, dy, du,
             dnu):  # pragma: no cover - compiled
    """``Phi dw + E^T dnu = -hw``, ``E dw = -he`` through the factorised Schur complement.

    The products with the stage inverses run stage-innermost (vectorised over the stages);
    the block forward and backward solves run stage by stage.
    """
    N1, p = hy.shape[0], hy.shape[1]
    N = N1 - 1
    r, m = Y0.shape[0], U.shape[1]
    hs = np.empty((p, N1))  # hy, stage-innermost
    for t in range(N1):
        for j in range(p):
            hs[j, t] = hy[t, j]
    ps = np.zeros((p, N1))  # Py hy
    for i in range(p):
        for j in range(p):
            for t in range(N1):
                ps[i, t] += PyS[i, j, t] * hs[j, t]
    pu = np.empty((N, m))
    for t in range(N):
        for j in range(m):
            pu[t, j] = Pu[t, j] * hu[t, j]
    # rhs = he - E (py, pu), then the forward and backward block solves, in dnu
    rs = np.empty((r, N))
    for i in range(r):
        for t in range(N):
            rs[i, t] = he[t, i]
        if select:
            for t in range(N):
                rs[i, t] -= ps[i, t + 1]
        else:
            for a in range(p):
                c = Y1[i, a]
                for t in range(N):
                    rs[i, t] -= c * ps[a, t + 1]
        for a in range(p):
            c = Y0[i, a]
            for t in range(N):
                rs[i, t] -= c * ps[a, t]
    for t in range(N):
        for i in range(r):
            s = rs[i, t]
            for a in range(m):
                s -= U[i, a] * pu[t, a]
            dnu[t, i] = s
    v = np.empty(r)
    for t in range(N):  # dnu_t <- L_t^{-1} (dnu_t - M_t dnu_{t-1})
        for i in range(r):
            s = dnu[t, i]
            v[i] = s
        if t > 0:
            for a in range(r):
                c = dnu[t - 1, a]
                for i in range(r):
                    v[i] -= Ms[t, a, i] * c
        for i in range(r):
            s = 0.0
            for a in range(i + 1):
                s += Ld[t, i, a] * v[a]
            dnu[t, i] = s
    for t in range(N - 1, -1, -1):  # dnu_t <- L_t^{-T} (dnu_t - M_{t+1}^T dnu_{t+1})
        for i in range(r):
            v[i] = dnu[t, i]
        if t < N - 1:
            for i in range(r):
                s = v[i]
                for a in range(r):
                    s -= Ms[t + 1, i, a] * dnu[t + 1, a]
                v[i] = s
        for i in range(r):
            dnu[t, i] = 0.0
        for a in range(r):
            c = v[a]
            for i in range(a + 1):
                dnu[t, i] += Ld[t, a, i] * c
    # E^T dnu, stage-innermost; dy = -(py + Py E^T dnu)
    ns = np.empty((r, N))
    for t in range(N):
        for i in range(r):
            ns[i, t] = dnu[t, i]
    es = np.zeros((p, N1))
    for j in range(p):
        for i in range(r):
            c = Y0[i, j]
            for t in range(N):
                es[j, t] += ns[i, t] * c
        if select:
            if j < r:
                for t in range(N):
                    es[j, t + 1] += ns[j, t]
        else:
            for i in range(r):
                c = Y1[i, j]
                for t in range(N):
                    es[j, t + 1] += ns[i, t] * c
    for i in range(p):
        for j in range(p):
            for t in range(N1):
                ps[i, t] += PyS[i, j, t] * es[j, t]
    for t in range(N1):
        for i in range(p):
            dy[t, i] = -ps[i, t]
    for t in range(N):
        for j in range(m):
            s = 0.0
            for i in range(r):
                s += dnu[t, i] * U[i, j]
            du[t, j] = -(pu[t, j] + Pu[t, j] * s)
