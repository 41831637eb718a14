"""Compiled (numba) kernels of :func:`robustjump.core.sparse.solve_stages`.

The compiled engine runs the iterations of the numpy engine of :mod:`robustjump.core.sparse`
(Mehrotra's predictor-corrector from an infeasible start, the Jacobi-scaled inverse of each
stage's Hessian, the block-tridiagonal Schur complement of the dynamics, refinement passes
against the unregularised matrix once the duality measure is small, the same tolerances and
the same choice of the returned iterate, the rules compiled from the numpy engine's own
functions).  ``solve`` runs the whole loop over the iterations, on these kernels:

* ``residuals`` and ``measures``: the rows of the optimality conditions and their
  scaled norms (the region rows ``G`` by their nonzeros, zero stage Hessians skipped);
* ``factor`` (:mod:`robustjump.core.sparse_factor`): the stage Hessians, their inverses,
  and the block Cholesky factor of the Schur complement (the banded Cholesky factor of the
  numpy engine in another order of the same operations);
* ``direction``: one Newton direction through that factor;
* ``max_step``, ``trial_complementarity``, ``corrector_rhs`` and ``take_step``: the step to
  the boundary, Mehrotra's centring measure and corrector, and the update of the iterate.

So an iteration costs ``O(N r^3)`` flops and a solve one call from Python, whatever ``N``.
Every function is cached on disk (``cache=True``), so a second process compiles nothing.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from robustjump.core.sparse import (
    acceptable_iterate,
    centring,
    converged_iterate,
    degraded_iterate,
    refinement_passes,
)
from robustjump.core.sparse_factor import factor, reduced_solve

_jit = njit(cache=True, nogil=True, error_model="numpy", fastmath={"contract", "reassoc"})
# the rules of both engines, compiled from the functions the numpy engine calls
_acceptable = _jit(acceptable_iterate)
_converged = _jit(converged_iterate)
_degraded = _jit(degraded_iterate)
_refinements = _jit(refinement_passes)
_centring = _jit(centring)


@_jit
def solve(Y0, Y1, U, e, gn, gc, gv, h, Q, qnz, q, rho, select, lo_i, lo_v, hi_i, hi_v, reg,
          tol, max_iter, y, u, nu, z0, l0, z1, l1, z2, l2, y_best,
          u_best):  # pragma: no cover - compiled
    """The iterations of :func:`robustjump.core.sparse.solve_stages` from the given point.

    The iterate (``y, u, nu`` and the slacks and multipliers of the three inequality
    groups) is updated in place; the most accurate acceptable iterate is copied to
    ``y_best, u_best``.  Returns ``(converged, iterations, mu, best_iteration, best_mu)``,
    with ``best_iteration`` 0 when no iterate was acceptable.
    """
    N1, p = y.shape[0], y.shape[1]
    N = N1 - 1
    r, m, k = Y0.shape[0], U.shape[1], h.shape[0]
    nlo, nhi = lo_i.shape[0], hi_i.shape[0]
    rdy, rdu, re = np.empty((N1, p)), np.empty((N, m)), np.empty((N, r))
    riy, ril, rih = np.empty((N1, k)), np.empty((N, nlo)), np.empty((N, nhi))
    Phi_u = np.empty((N, m))
    PyS, Pu = np.empty((p, p, N1)), np.empty((N, m))
    Ld, Ms = np.zeros((max(N, 1), r, r)), np.zeros((max(N, 1), r, r))
    rc0, rc1, rc2 = np.empty((N1, k)), np.empty((N, nlo)), np.empty((N, nhi))
    rz0, rz1, rz2 = np.empty((N1, k)), np.empty((N, nlo)), np.empty((N, nhi))  # 1 / z
    # the predictor's direction in [0], the corrector's in [1] (one call site each)
    Dy, Du, Dn = np.empty((2, N1, p)), np.empty((2, N, m)), np.empty((2, N, r))
    Dz0, Dl0 = np.empty((2, N1, k)), np.empty((2, N1, k))
    Dz1, Dl1 = np.empty((2, N, nlo)), np.empty((2, N, nlo))
    Dz2, Dl2 = np.empty((2, N, nhi)), np.empty((2, N, nhi))
    converged = False
    mu = np.inf
    it = 0
    best_it = 0
    best_mu = 0.0
    best_res = np.inf
    for k_it in range(1, max_iter + 1):
        it = k_it
        residuals(Y0, Y1, U, e, gn, gc, gv, h, Q, qnz, q, rho, select, lo_i, lo_v, hi_i, hi_v,
                  y, u, nu, z0, l0, z1, l1, z2, l2, rdy, rdu, re, riy, ril, rih)
        mu, res_p, res_d = measures(Y0, Y1, U, e, gn, gc, gv, h, q, rho, u, nu, z0, l0, z1,
                                    l1, z2, l2, rdy, rdu, re, riy, ril, rih)
        if _acceptable(res_p, res_d, mu, tol) and (best_it == 0 or res_p <= best_res):
            # acceptable, and the most accurate so far: kept in case rounding wins later
            y_best[:] = y
            u_best[:] = u
            best_it, best_mu, best_res = it, mu, res_p
        if _converged(res_p, res_d, mu, tol):
            converged = True
            break
        if best_it > 0 and _degraded(res_p, tol):
            break
        _reciprocal(z0, rz0)
        _reciprocal(z1, rz1)
        _reciprocal(z2, rz2)
        if not factor(Y0, Y1, U, gn, gc, gv, Q, rho, lo_i, hi_i, rz0, l0, rz1, l1, rz2, l2,
                      reg, select, Phi_u, PyS, Pu, Ld, Ms):
            break
        refine = _refinements(mu)
        # predictor (affine scaling), then Mehrotra's corrector
        products(z0, l0, z1, l1, z2, l2, rc0, rc1, rc2)
        a = 1.0
        for ph in range(2):
            direction(Y0, Y1, U, gn, gc, gv, Q, qnz, Phi_u, PyS, Pu, Ld, Ms, select, lo_i,
                      hi_i, rdy, rdu, re, riy, ril, rih, rz0, l0, rz1, l1, rz2, l2, rc0, rc1,
                      rc2, refine, Dy[ph], Du[ph], Dn[ph], Dz0[ph], Dl0[ph], Dz1[ph], Dl1[ph],
                      Dz2[ph], Dl2[ph])
            a = max_step(z0, l0, z1, l1, z2, l2, Dz0[ph], Dl0[ph], Dz1[ph], Dl1[ph], Dz2[ph],
                         Dl2[ph])
            if ph == 0:
                sigma = _centring(trial_complementarity(z0, l0, z1, l1, z2, l2, Dz0[0], Dl0[0],
                                                        Dz1[0], Dl1[0], Dz2[0], Dl2[0], a), mu)
                corrector_rhs(z0, l0, z1, l1, z2, l2, Dz0[0], Dl0[0], Dz1[0], Dl1[0], Dz2[0],
                              Dl2[0], sigma * mu, rc0, rc1, rc2)
        take_step(0.995 * a, y, u, nu, z0, l0, z1, l1, z2, l2, Dy[1], Du[1], Dn[1], Dz0[1],
                  Dl0[1], Dz1[1], Dl1[1], Dz2[1], Dl2[1])
    return converged, it, mu, best_it, best_mu


@_jit
def residuals(Y0, Y1, U, e, gn, gc, gv, h, Q, qnz, q, rho, select, lo_i, lo_v, hi_i, hi_v, y,
              u, nu, z0, l0, z1, l1, z2, l2, rdy, rdu, re, riy, ril, rih):  # pragma: no cover
    """Dual rows ``rdy, rdu``, dynamics rows ``re`` and inequality rows ``ri*``.

    ``G`` is passed by its nonzeros (row ``a``: ``gv[a, :gn[a]]`` in the columns
    ``gc[a, :gn[a]]``) and ``Q_t`` is skipped where ``qnz[t]`` is False (a zero block).
    """
    N1, p = y.shape[0], y.shape[1]
    N = N1 - 1
    r, m, k = Y0.shape[0], U.shape[1], h.shape[0]
    for t in range(N1):
        for j in range(p):
            rdy[t, j] = q[t, j]
        for a in range(k):
            la = l0[t, a]
            s = z0[t, a] - h[a]
            for b in range(gn[a]):
                j = gc[a, b]
                g = gv[a, b]
                rdy[t, j] += la * g
                s += g * y[t, j]
            riy[t, a] = s
        if qnz[t]:
            for j in range(p):
                s = rdy[t, j]
                for a in range(p):
                    s += Q[t, j, a] * y[t, a]
                rdy[t, j] = s
        if t < N:
            for j in range(p):
                s = rdy[t, j]
                for i in range(r):
                    s += nu[t, i] * Y0[i, j]
                rdy[t, j] = s
        if t > 0:
            if select:
                for j in range(r):
                    rdy[t, j] += nu[t - 1, j]
            else:
                for j in range(p):
                    s = rdy[t, j]
                    for i in range(r):
                        s += nu[t - 1, i] * Y1[i, j]
                    rdy[t, j] = s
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
    _dynamics_rows(Y0, Y1, U, select, y, u, e.reshape((1, r)), -1.0, re)


@_jit
def _dynamics_rows(Y0, Y1, U, select, y, u, e, sign, out):  # pragma: no cover - compiled
    """``out[t] = Y1 y_{t+1} + Y0 y_t + U u_t + sign * e[t]`` (``e`` has one row per stage,
    or a single row for all)."""
    N, r = out.shape[0], out.shape[1]
    p, m = Y0.shape[1], U.shape[1]
    for t in range(N):
        te = t if e.shape[0] == N else 0
        for i in range(r):
            s = sign * e[te, i]
            if select:
                s += y[t + 1, i]
            else:
                for j in range(p):
                    s += Y1[i, j] * y[t + 1, j]
            for j in range(p):
                s += Y0[i, j] * y[t, j]
            for j in range(m):
                s += U[i, j] * u[t, j]
            out[t, i] = s


@_jit
def direction(Y0, Y1, U, gn, gc, gv, Q, qnz, Phi_u, PyS, Pu, Ld, Ms, select, lo_i, hi_i, rdy,
              rdu, re, riy, ril, rih, rz0, l0, rz1, l1, rz2, l2, rc0, rc1, rc2, refine,
              dy, du, dnu, dz0, dl0, dz1, dl1, dz2, dl2):  # pragma: no cover - compiled
    """Newton direction for the complementarity right-hand sides ``rc*`` (``G`` by its
    nonzeros, as in :func:`residuals`; ``rz*`` are the reciprocals of the slacks)."""
    N1, p = dy.shape[0], dy.shape[1]
    N = N1 - 1
    r, m, k = Y0.shape[0], U.shape[1], gn.shape[0]
    nlo, nhi = lo_i.shape[0], hi_i.shape[0]
    hy = rdy.copy()
    for t in range(N1):
        for a in range(k):
            w = (l0[t, a] * riy[t, a] - rc0[t, a]) * rz0[t, a]
            for b in range(gn[a]):
                hy[t, gc[a, b]] += w * gv[a, b]
    hu = rdu.copy()
    for t in range(N):
        for a in range(nlo):
            hu[t, lo_i[a]] -= (l1[t, a] * ril[t, a] - rc1[t, a]) * rz1[t, a]
        for a in range(nhi):
            hu[t, hi_i[a]] += (l2[t, a] * rih[t, a] - rc2[t, a]) * rz2[t, a]
    reduced_solve(Y0, Y1, U, PyS, Pu, Ld, Ms, select, hy, hu, re, dy, du, dnu)
    if refine > 0:
        ry = np.empty((N1, p))
        ru = np.empty((N, m))
        rr = np.empty((N, r))
        cy = np.empty((N1, p))
        cu = np.empty((N, m))
        cn = np.empty((N, r))
        for _ in range(refine):
            for t in range(N1):  # Phi_t dy_t = Q_t dy_t + G^T D_t G dy_t, D_t = l0_t rz0_t
                for i in range(p):
                    s = hy[t, i]
                    if qnz[t]:
                        for j in range(p):
                            s += Q[t, i, j] * dy[t, j]
                    ry[t, i] = s
                for a in range(k):
                    c = 0.0
                    for b in range(gn[a]):
                        c += gv[a, b] * dy[t, gc[a, b]]
                    c *= l0[t, a] * rz0[t, a]
                    for b in range(gn[a]):
                        ry[t, gc[a, b]] += c * gv[a, b]
                for i in range(p):
                    s = ry[t, i]
                    if t < N:
                        for a in range(r):
                            s += dnu[t, a] * Y0[a, i]
                    if t > 0:
                        if select:
                            if i < r:
                                s += dnu[t - 1, i]
                        else:
                            for a in range(r):
                                s += dnu[t - 1, a] * Y1[a, i]
                    ry[t, i] = s
            for t in range(N):
                for j in range(m):
                    s = Phi_u[t, j] * du[t, j] + hu[t, j]
                    for a in range(r):
                        s += dnu[t, a] * U[a, j]
                    ru[t, j] = s
            _dynamics_rows(Y0, Y1, U, select, dy, du, re, 1.0, rr)
            reduced_solve(Y0, Y1, U, PyS, Pu, Ld, Ms, select, ry, ru, rr, cy, cu, cn)
            dy += cy
            du += cu
            dnu += cn
    for t in range(N1):
        for a in range(k):
            c = 0.0
            for b in range(gn[a]):
                c += gv[a, b] * dy[t, gc[a, b]]
            dz0[t, a] = -riy[t, a] - c
            dl0[t, a] = (l0[t, a] * (riy[t, a] + c) - rc0[t, a]) * rz0[t, a]
    for t in range(N):
        for a in range(nlo):
            c = -du[t, lo_i[a]]
            dz1[t, a] = -ril[t, a] - c
            dl1[t, a] = (l1[t, a] * (ril[t, a] + c) - rc1[t, a]) * rz1[t, a]
        for a in range(nhi):
            c = du[t, hi_i[a]]
            dz2[t, a] = -rih[t, a] - c
            dl2[t, a] = (l2[t, a] * (rih[t, a] + c) - rc2[t, a]) * rz2[t, a]


@_jit
def _max_step_part(v, dv, a):  # pragma: no cover - compiled
    for t in range(v.shape[0]):
        for j in range(v.shape[1]):
            if dv[t, j] < 0.0 and v[t, j] + a * dv[t, j] < 0.0:  # the step a is too long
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
def measures(Y0, Y1, U, e, gn, gc, gv, h, q, rho, u, nu, z0, l0, z1, l1, z2, l2, rdy, rdu,
             re, riy, ril, rih):  # pragma: no cover - compiled
    """``(mu, res_p, res_d)``: duality measure, scaled primal and dual residuals."""
    n_comp = max(z0.size + z1.size + z2.size, 1)
    mu = (_dot(z0, l0) + _dot(z1, l1) + _dot(z2, l2)) / n_comp
    res_p = max(_maxabs(re) / (1.0 + _maxabs(e)),
                max(_maxabs(riy), max(_maxabs(ril), _maxabs(rih))) / (1.0 + _maxabs(h)))
    # dual residual relative to the largest term of the stationarity rows
    lg = 0.0
    row = np.empty(rdy.shape[1])
    for t in range(l0.shape[0]):
        row[:] = 0.0
        for a in range(gn.shape[0]):
            for b in range(gn[a]):
                row[gc[a, b]] += l0[t, a] * gv[a, b]
        for j in range(row.shape[0]):
            if abs(row[j]) > lg:
                lg = abs(row[j])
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


@_jit
def _corrector_part(z, lam, dz, dl, sigma_mu, rc):  # pragma: no cover - compiled
    for t in range(z.shape[0]):
        for j in range(z.shape[1]):
            rc[t, j] = z[t, j] * lam[t, j] + dz[t, j] * dl[t, j] - sigma_mu


@_jit
def corrector_rhs(z0, l0, z1, l1, z2, l2, dz0, dl0, dz1, dl1, dz2, dl2, sigma_mu,
                  rc0, rc1, rc2):  # pragma: no cover - compiled
    """Mehrotra's corrector: ``rc = z * l + dz * dl - sigma_mu`` per inequality group."""
    _corrector_part(z0, l0, dz0, dl0, sigma_mu, rc0)
    _corrector_part(z1, l1, dz1, dl1, sigma_mu, rc1)
    _corrector_part(z2, l2, dz2, dl2, sigma_mu, rc2)


@_jit
def _product_part(z, lam, rc):  # pragma: no cover - compiled
    for t in range(z.shape[0]):
        for j in range(z.shape[1]):
            rc[t, j] = z[t, j] * lam[t, j]


@_jit
def products(z0, l0, z1, l1, z2, l2, rc0, rc1, rc2):  # pragma: no cover - compiled
    """The predictor's right-hand sides ``rc = z * l`` per inequality group."""
    _product_part(z0, l0, rc0)
    _product_part(z1, l1, rc1)
    _product_part(z2, l2, rc2)


@_jit
def _reciprocal(z, out):  # pragma: no cover - compiled
    for t in range(z.shape[0]):
        for j in range(z.shape[1]):
            out[t, j] = 1.0 / z[t, j]


@_jit
def _axpy(a, x, v):  # pragma: no cover - compiled
    for t in range(v.shape[0]):
        for j in range(v.shape[1]):
            v[t, j] += a * x[t, j]


@_jit
def take_step(a, y, u, nu, z0, l0, z1, l1, z2, l2, dy, du, dnu, dz0, dl0, dz1, dl1, dz2,
              dl2):  # pragma: no cover - compiled
    """The iterate moved by ``a`` along the direction, in place."""
    _axpy(a, dy, y)
    _axpy(a, du, u)
    _axpy(a, dnu, nu)
    _axpy(a, dz0, z0)
    _axpy(a, dl0, l0)
    _axpy(a, dz1, z1)
    _axpy(a, dl1, l1)
    _axpy(a, dz2, z2)
    _axpy(a, dl2, l2)
