"""The vectorised (numpy) engine of :func:`robustjump.climbing.catch.catch_distance`.

It runs the certified search described in :mod:`robustjump.climbing.catch` over many
states at once, with flat ragged arrays and time-first grids binned by cell count; it
screens in single precision with per-state rounding bounds folded into every comparison,
and evaluates in double precision wherever it refines or splits.  The flight is evaluated
by the closed forms of :mod:`robustjump.climbing.flight`.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from robustjump.climbing.catch_cells import (
    Cells,
    annulus_lower_bound,
    bin_cap,
    integrated_lower_bound,
    update_best,
)
from robustjump.climbing.flight import (
    JumpModel,
    detach_motion,
    end_higher_derivatives,
    end_sign,
    end_terms,
    flight_end_discriminant,
    half_second_derivative,
)

__all__ = ["NumpyEngine", "COARSE_CELLS", "PHASE_STEP", "PATH_STEP", "CUT_REL", "CUT_ABS"]

FloatArray = NDArray[np.float64]

#: States screened together (keeps the temporaries of the screening in cache).
_SUB = 4096
#: Fine points evaluated per call of the screening grid.
_POINTS_PER_CALL = 1 << 17
#: Coarse cells per state for the first, trigonometry-free pruning pass.
COARSE_CELLS = 12
#: Largest phase advance of the link over one fine cell, rad.
PHASE_STEP = 0.7
#: Largest distance travelled by the catching end over one fine cell, in units of L.
PATH_STEP = 0.7
#: Relative slack on the pruning comparisons (guards against rounding).
_PRUNE_SLACK = 1e-12
#: A cell is split further only when its lower bound is below ``U (1 - CUT_REL) - CUT_ABS``
#: (``U`` the best distance found): a cell that cannot improve the minimum by more than that
#: is dropped.  Without it a distance that is flat to 1e-12 m over an interval (an end that
#: starts at rest beside a level peg) keeps every cell of the interval, four times more at
#: every level.  The minimum is exact to ``CUT_ABS + CUT_REL U`` m plus rounding.
CUT_REL = 1e-12
CUT_ABS = 1e-12
#: Levels of four-way splitting of cells that the derivative test cannot decide.
_MAX_SPLIT_DEPTH = 24
#: Newton iterations before a bracket is accepted as it is.
_MAX_NEWTON = 60
#: Newton stops when the predicted remaining decrease of the distance is below this, m.
_NEWTON_TOL = 1e-12

_TWO_PI = 2.0 * math.pi


class NumpyEngine:
    """Per-robot constants and the vectorised evaluation of the catching end.

    State constants are rows of a (7, n) array: theta0, thetadot0, r0x, r0y, v0x, v0y,
    t_end, where r(t) = c(t) - peg = r0 + v0 t - g t^2/2 e_y.  Single-precision copies
    (rows theta0, thetadot0, r0x, r0y, v0x, v0y) serve the screening stage, whose rounding
    is bounded per state (``_bounds``) and carried as margins into every decision.
    """

    def __init__(self, model: JumpModel, end: int | None = None):
        self.s = end_sign(model, end)
        self.h = 0.5 * model.length
        self.g = model.gravity
        self.eps = model.catch_radius
        self.px, self.py = model.peg_offset
        self.sh = self.s * self.h

    def state_constants(self, th: FloatArray, w: FloatArray) -> FloatArray:
        """Rows theta0, thetadot0, r0x, r0y, v0x, v0y, t_end of the states ``(th, w)``."""
        h, g = self.h, self.g
        ct, st = np.cos(th), np.sin(th)
        cx, cy, vx, vy = detach_motion(ct, st, w, h)
        par = np.empty((7, th.size))
        par[0] = th
        par[1] = w
        par[2] = cx - self.px
        par[3] = cy - self.py
        par[4] = vx
        par[5] = vy
        # descending root of r_y(t) = -(h + eps):  -g/2 t^2 + v0y t + (r0y + h + eps) = 0
        v0y = par[5]
        disc = flight_end_discriminant(par[3], v0y, h, g, self.eps)
        te = (v0y + np.sqrt(np.maximum(disc, 0.0))) / g
        te[disc < 0.0] = 0.0
        par[6] = np.maximum(te, 0.0)
        return par

    # ---------------------------------------------------------------- evaluations
    def terms(self, par: FloatArray, t: FloatArray, order: int = 1):
        """r, q, q' (and q'', q''' for ``order=3``) at times ``t`` in double precision."""
        th, w, r0x, r0y, v0x, v0y = par[0], par[1], par[2], par[3], par[4], par[5]
        phi = w * t
        phi += th
        ux = np.cos(phi)
        uy = np.sin(phi)
        ux *= self.sh  # s h cos(phi)
        uy *= self.sh
        rx, ry, qx, qy, dqx, dqy = end_terms(r0x, r0y, v0x, v0y, w, self.g, ux, uy, t)
        if order == 1:
            return rx, ry, qx, qy, dqx, dqy
        ddqx, ddqy, d3x, d3y = end_higher_derivatives(w, self.g, ux, uy)
        return qx, qy, dqx, dqy, ddqx, ddqy, d3x, d3y

    def exact_distance(self, par: FloatArray, t: FloatArray) -> FloatArray:
        """Distance of the end from the peg at times ``t`` (double precision)."""
        _, _, qx, qy, _, _ = self.terms(par, t)
        return np.sqrt(qx * qx + qy * qy)

    def screen_terms(self, p32: NDArray[np.float32], t: NDArray[np.float32]):
        """r, q, q' and s h u(phi) in single precision (``p32``: th, w, r0x, r0y, v0x, v0y)."""
        th, w, r0x, r0y, v0x, v0y = p32[0], p32[1], p32[2], p32[3], p32[4], p32[5]
        sh = np.float32(self.sh)
        phi = w * t
        phi += th
        ux = np.cos(phi)
        uy = np.sin(phi, out=phi)
        ux *= sh
        uy *= sh
        rx, ry, qx, qy, dqx, dqy = end_terms(r0x, r0y, v0x, v0y, w, np.float32(self.g),
                                             ux, uy, t)
        return rx, ry, qx, qy, dqx, dqy, ux, uy

    def _bounds(self, par: FloatArray) -> dict[str, FloatArray]:
        """Per-state bounds over the flight, and the rounding margins of the screening."""
        h, g = self.h, self.g
        te = par[6]
        absw = np.abs(par[1])
        v0x, v0y = par[4], par[5]
        v0x2 = v0x * v0x
        # |c'| is convex in t: its maximum over [0, te] is at an end
        vmax = np.sqrt(np.maximum(v0x2 + v0y * v0y, v0x2 + (v0y - g * te) ** 2))
        vmax += h * absw
        # magnitudes of the terms summed in q and q' (for the rounding bounds)
        big = np.abs(par[2]) + np.abs(par[3]) + (np.abs(v0x) + np.abs(v0y)) * te
        big += g * te * te + 2.0 * h
        bigp = np.abs(v0x) + np.abs(v0y) + g * te + 2.0 * h * absw
        # single precision: unit roundoff 6e-8 per operation, a handful of operations;
        # the phase th + w t is itself rounded, then cos/sin add ~1.6e-7 (measured)
        eta = 1e-6 * (np.abs(par[0]) + 2.0 * absw * te + 1.0)
        dq = 1e-6 * big + h * eta
        dqp = 1e-6 * bigp + h * absw * eta
        derr = dq + 1e-6 * big
        err = dq * (vmax + dqp) + (big + dq) * dqp + 4e-6 * big * vmax
        acc = g + h * absw * absw
        dqpp = 1e-6 * acc + h * absw * absw * eta
        err2 = 2.0 * vmax * dqp + dqp * dqp + acc * dq + (big + dq) * dqpp
        err2 += 4e-6 * (vmax * vmax + big * acc)
        return {
            "err2": err2,
            "absw": absw,
            "vmax": vmax,
            "derr": derr,
            "err": err,
            "dqp": dqp,
            "rho_err": 2e-6 * big,
        }

    # -------------------------------------------------------------- a batch of states
    def solve(self, th: FloatArray, w: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Catch distance and time of a batch of detach states.

        Parameters
        ----------
        th, w : ndarray, shape (n,)
            Detach angles (rad) and rates (rad/s).

        Returns
        -------
        distance, time : ndarray, shape (n,)
            Minimum distance between the catching end and peg B over the flight (m), and
            when it occurs (s).
        """
        n = th.size
        par = self.state_constants(th, w)
        p32 = par[:6].astype(np.float32)
        bnd = self._bounds(par)
        te = par[6]
        r0x, r0y = par[2], par[3]
        # exact values at both ends of the flight; at t = 0 the link points along theta0
        k0 = 1.0 + self.s
        best_d = np.sqrt((r0x * k0 + self.s * self.px) ** 2 + (r0y * k0 + self.s * self.py) ** 2)
        best_t = np.zeros(n)
        U = np.empty(n)
        qpp_hi = np.empty(n)
        qpp_lo = np.empty(n)
        pending: list[Cells] = []
        last_kept = np.zeros(n, dtype=bool)
        t_lo = np.empty(n)
        dts = np.empty(n)
        m_state = np.empty(n, dtype=np.int64)
        for i in range(0, n, _SUB):
            sl = slice(i, min(i + _SUB, n))
            self._screen(sl, par, bnd, U, best_d, qpp_hi, qpp_lo, last_kept, t_lo, dts, m_state)
        # fine cells, in groups of states with similar cell counts
        order = np.argsort(m_state, kind="stable")
        ms = m_state[order]
        i = int(np.searchsorted(ms, 1))
        while i < n:
            cap = bin_cap(int(ms[i]))
            k = int(np.searchsorted(ms, cap, side="right"))
            k = min(k, i + max(1, _POINTS_PER_CALL // (cap + 1)))
            c = self._fine_cells(order[i:k], cap, p32, t_lo, dts, m_state, bnd, qpp_hi,
                                 qpp_lo, U)
            i = k
            if c is not None:
                pending.append(c)
        # the last flight instant matters only where its coarse cell could beat U
        sel = np.flatnonzero(last_kept)
        if sel.size:
            d_end = self.exact_distance(np.take(par, sel, axis=1), te[sel])
            later = d_end < best_d[sel]
            best_d[sel[later]] = d_end[later]
            best_t[sel[later]] = te[sel[later]]
        np.minimum(U, best_d, out=U)
        if pending:
            self._resolve(Cells.concat(pending), par, qpp_hi, qpp_lo, U, best_d, best_t)
        return best_d, best_t

    def _screen(self, sl, par, bnd, U, best_d, qpp_hi_all, qpp_lo_all, last_kept, t_lo_all,
                dts_all, m_all):
        """Coarse pruning, the upper bound and the window of fine cells of a sub-chunk."""
        h, g = self.h, self.g
        th, w, r0x, r0y, v0x, v0y, te = (par[k, sl] for k in range(7))
        n = te.size
        absw, vmax = bnd["absw"][sl], bnd["vmax"][sl]
        v0x2 = v0x * v0x
        # ---- per-state bounds of Q''/2 = |v|^2 - g r_y (a convex quadratic in t) -----
        tv = v0y / g  # its vertex
        qpp_vertex = v0x2 - 0.5 * v0y * v0y - g * r0y
        qpp0 = v0x2 + v0y * v0y - g * r0y
        vye = v0y - g * te
        qppe = v0x2 + vye * vye - g * (r0y + 0.5 * (v0y + vye) * te)
        qpp_hi = np.maximum(qpp0, qppe)
        qpp_lo = np.where((tv >= 0) & (tv <= te), qpp_vertex, np.minimum(qpp0, qppe))
        qpp_hi_all[sl] = qpp_hi
        qpp_lo_all[sl] = qpp_lo
        # ---- coarse trigonometry-free grid of the centre of mass (single precision) --
        # time-first layout: row k holds t = k t_end / K for every state
        K = COARSE_CELLS
        dt0 = te / K
        f32 = np.float32
        g32 = f32(g)
        tk = np.arange(K + 1, dtype=f32)[:, None] * dt0.astype(f32)
        r0x32, r0y32 = r0x.astype(f32), r0y.astype(f32)
        v0x32, v0y32 = v0x.astype(f32), v0y.astype(f32)
        rx = v0x32 * tk
        rx += r0x32
        vy = g32 * tk
        np.subtract(v0y32, vy, out=vy)
        ry = vy + v0y32
        ry *= f32(0.5)
        ry *= tk
        ry += r0y32
        Q = rx * rx
        Q += ry * ry
        del rx, tk
        # ---- upper bound from two trial times ---------------------------------------
        dev = Q - f32(h * h)
        np.abs(dev, out=dev)
        j = np.argmin(dev, axis=0)
        del dev
        tj = j * dt0
        rxj = r0x + v0x * tj
        vyj = v0y - g * tj
        ryj = r0y + 0.5 * (v0y + vyj) * tj
        Qj = rxj * rxj + ryj * ryj
        psi = np.arctan2(ryj, rxj)
        if self.s > 0:
            psi += np.pi
        dphi = np.remainder(th + w * tj - psi + np.pi, _TWO_PI) - np.pi
        omega = w - (rxj * vyj - ryj * v0x) / np.maximum(Qj, 1e-300)
        with np.errstate(divide="ignore", invalid="ignore"):
            shift = -dphi / omega
        shift[~np.isfinite(shift)] = 0.0
        ta = np.clip(tj + np.clip(shift, -dt0, dt0), 0.0, te)
        p2 = np.concatenate([par[:6, sl]] * 2, axis=1).astype(np.float32)
        _, _, qx, qy, *_ = self.screen_terms(p2, np.concatenate([tj, ta]).astype(np.float32))
        dtr = np.sqrt(qx.astype(np.float64) ** 2 + qy.astype(np.float64) ** 2)
        Ub = np.minimum(np.minimum(dtr[:n], dtr[n:]) + bnd["derr"][sl], best_d[sl])
        U[sl] = Ub
        # ---- coarse cells that can beat U: h - U <= |c - peg| <= h + U somewhere -------
        # linear interpolation of Q over a cell errs by at most (dt^2/4) max|Q''/2|
        rerr = bnd["rho_err"][sl]
        hi_thr = (h + Ub * (1.0 + _PRUNE_SLACK) + rerr) ** 2 * (1.0 + 1e-5) + 1e-12
        lo_thr = np.maximum(h - Ub * (1.0 + _PRUNE_SLACK) - rerr, 0.0) ** 2 * (1.0 - 1e-5)
        wq = 0.25 * dt0 * dt0
        qpp = vy * vy
        qpp -= g32 * ry
        qpp += v0x32 * v0x32
        del ry, vy
        qm = np.maximum(qpp[:-1], qpp[1:])
        np.maximum(qm, f32(0.0), out=qm)
        qm *= wq.astype(f32)
        lo_cell = np.minimum(Q[:-1], Q[1:])
        lo_cell -= qm
        keep = lo_cell <= hi_thr.astype(f32)
        if np.any(lo_thr > 0.0):
            up = np.maximum(Q[:-1], Q[1:])
            up += (wq * np.maximum(-qpp_lo, 0.0)).astype(f32)
            keep &= up >= lo_thr.astype(f32)
        del Q, qpp, qm, lo_cell
        last_kept[sl] = keep[-1]
        has = keep.any(axis=0)
        k_lo = np.argmax(keep, axis=0)
        k_hi = K - np.argmax(keep[::-1], axis=0)
        step = np.minimum(
            PHASE_STEP / np.maximum(absw, 1e-300), PATH_STEP * 2.0 * h / np.maximum(vmax, 1e-300)
        )
        t_lo = k_lo * dt0
        span = (k_hi - k_lo) * dt0
        m_state = np.ceil(span / np.maximum(step, 1e-300))
        m_state = np.clip(m_state, 1.0, float(1 << 22)).astype(np.int64)
        m_state[~has | (te <= 0.0)] = 0
        dts = np.zeros(n)
        np.divide(span, m_state, out=dts, where=m_state > 0)
        t_lo_all[sl] = t_lo
        dts_all[sl] = dts
        m_all[sl] = m_state

    def _fine_cells(self, sel, M, p32, t_lo, dts, m_state, bnd, qpp_hi, qpp_lo, U):
        """Evaluate an (M + 1, states) single-precision grid; return the cells still open.

        ``sel`` are the states (indices into the batch).  A cell is closed here when both
        ends have the same sign of f' with |f'/2| above a per-state bound of the
        interpolation error plus the rounding margin (no critical point inside), or when
        its lower bound exceeds the best distance found; the rest are classified precisely
        by :meth:`_resolve`.
        """
        h, g = self.h, self.g
        p = np.take(p32, sel, axis=1)[:, None, :]
        dt = dts[sel]
        ms = m_state[sel]
        rows = np.arange(M + 1, dtype=np.float32)[:, None]
        T = np.minimum(rows, ms.astype(np.float32))
        T *= dt.astype(np.float32)
        T += t_lo[sel].astype(np.float32)
        rx, ry, qx, qy, dqx, dqy, cp, sp = self.screen_terms(p, T)
        d = qx * qx
        d += qy * qy
        np.sqrt(d, out=d)
        g1 = qx * dqx
        g1 += qy * dqy
        Qc = rx * rx
        Qc += ry * ry
        del rx, ry, T
        derr = bnd["derr"][sel]
        Ub = np.minimum(U[sel], d.min(axis=0).astype(np.float64) + derr)
        U[sel] = Ub
        # per-state bound of the interpolation error of f'/2 (see _resolve for the cell one)
        aw, v, err = bnd["absw"][sel], bnd["vmax"][sel], bnd["err"][sel]
        dmax = d.max(axis=0).astype(np.float64) + derr
        e_state = 3.0 * v * (g + h * aw * aw) + (dmax + 0.5 * v * dt) * h * aw * aw * aw
        e_state *= 0.125 * dt * dt
        e_state += err
        ag = np.abs(g1)
        e32 = e_state.astype(np.float32)
        openc = np.minimum(ag[:-1], ag[1:]) <= e32
        sg = g1 > 0
        openc |= sg[:-1] != sg[1:]
        # f'/2 falling by more than 4 e over a cell means f'' < 0 throughout: no minimum
        # inside (a minimum at an end is a critical point, opened in the next cell)
        drop = g1[:-1] - g1[1:]
        openc &= drop <= 4.0 * e32 + (2.0 * err).astype(np.float32)
        openc &= rows[:-1] < ms
        ci, r = np.nonzero(openc)
        if r.size == 0:
            return None
        st = sel[r]
        wd = dt[r]
        c1 = ci + 1
        lb = annulus_lower_bound(Qc[ci, r].astype(np.float64), Qc[c1, r].astype(np.float64),
                                  qpp_hi[st], qpp_lo[st], wd, h)
        lb -= bnd["rho_err"][st]
        keep = np.flatnonzero(lb <= Ub[r] * (1.0 + _PRUNE_SLACK))
        r, ci, c1, st, wd, lb = r[keep], ci[keep], c1[keep], st[keep], wd[keep], lb[keep]
        w = np.take(p32[1], st).astype(np.float64)

        def ends(row):
            qxe, qye = qx[row, r].astype(np.float64), qy[row, r].astype(np.float64)
            dxe, dye = dqx[row, r].astype(np.float64), dqy[row, r].astype(np.float64)
            v2, g2 = half_second_derivative(qxe, qye, dxe, dye, w, g, cp[row, r], sp[row, r])
            return np.sqrt(v2), g2

        vqa, g2a = ends(ci)
        vqb, g2b = ends(c1)
        vq = np.maximum(vqa, vqb) + bnd["dqp"][st]
        return Cells(
            state=st,
            ta=t_lo[st] + ci * wd,
            width=wd,
            da=d[ci, r].astype(np.float64),
            db=d[c1, r].astype(np.float64),
            g1a=g1[ci, r].astype(np.float64),
            g1b=g1[c1, r].astype(np.float64),
            lb=lb,
            err=bnd["err"][st],
            derr=bnd["derr"][st],
            vq=vq,
            g2a=g2a,
            g2b=g2b,
            err2=bnd["err2"][st],
        )

    def _resolve(self, cell, par, qpp_hi, qpp_lo, U, best_d, best_t) -> None:
        """Refine the single-minimum cells; split the undecided ones until decided."""
        h, g = self.h, self.g
        slack = 1.0 + _PRUNE_SLACK
        for depth in range(_MAX_SPLIT_DEPTH + 1):
            if cell.state.size == 0:
                return
            st = cell.state
            aw = np.abs(np.take(par[1], st))
            wd = cell.width
            # bounds over the cell: |q''| <= g + h w^2, |q'| <= V, |q| <= Q
            acc = g + h * aw * aw
            v = cell.vq + 0.5 * wd * acc
            qmax = np.maximum(cell.da, cell.db)
            qmax += cell.derr + 0.5 * v * wd
            # |f'''/2| = |3 q'.q'' + q.q'''| <= 3 V (g + h w^2) + Q h |w|^3
            e = 3.0 * v * acc + qmax * h * aw * aw * aw
            e *= 0.125 * wd * wd
            g1a, g1b, err = cell.g1a, cell.g1b, cell.err
            if depth == _MAX_SPLIT_DEPTH:
                # cells of width ~1e-15 of the flight: the ends decide
                ends = np.concatenate([cell.ta, cell.ta + cell.width])
                sts = np.concatenate([st, st])
                d = self.exact_distance(np.take(par, sts, axis=1), ends)
                update_best(best_d, best_t, sts, d, ends)
                one = np.flatnonzero((g1a < 0.0) & (g1b > 0.0))
                if one.size:
                    self._newton(st[one], cell.ta[one], wd[one], cell.da[one], cell.db[one],
                                 g1a[one], g1b[one], par, U, best_d, best_t)
                return
            # no critical point: same sign and |f'/2| above the interpolation error
            no_root = np.minimum(np.abs(g1a), np.abs(g1b)) > e + err
            no_root &= (g1a > 0.0) == (g1b > 0.0)
            # exactly one minimum: f'/2 from - to + and f'' > 0 throughout the cell
            e4 = 4.0 * e + 2.0 * err
            one_min = (g1a < -err) & (g1b > err) & (g1b - g1a > e4)
            one_max = (g1a > err) & (g1b < -err) & (g1a - g1b > e4)
            # the sign of f'' on the whole cell from its end values:
            # |f''''/2| = |3 |q''|^2 + 4 q'.q''' + q.q''''| <= 3 acc^2 + 4 V h|w|^3 + Q h w^4
            aw3 = h * aw * aw * aw
            e2 = 3.0 * acc * acc + 4.0 * v * aw3 + qmax * aw3 * aw
            e2 *= 0.125 * wd * wd
            e2 += cell.err2
            convex = np.minimum(cell.g2a, cell.g2b) > e2
            concave = np.maximum(cell.g2a, cell.g2b) < -e2
            pos = (g1a > err) & (g1b > err)
            negs = (g1a < -err) & (g1b < -err)
            no_root |= (convex | concave) & (pos | negs)
            one_min |= convex & (g1a < -err) & (g1b > err)
            one_max |= concave & (g1a > err) & (g1b < -err)
            undecided = ~(no_root | one_min | one_max)
            if one_min.any():
                # f is convex on such a cell: its tangents at both ends bound it from below
                sel = np.flatnonzero(one_min)
                da, db, ga, gb, wsel = cell.da[sel], cell.db[sel], g1a[sel], g1b[sel], wd[sel]
                fa, fb = da * da, db * db
                x = np.clip((fb - fa - 2.0 * gb * wsel) / (2.0 * (ga - gb)), 0.0, wsel)
                flo = fa + 2.0 * ga * x
                flo -= 2.0 * cell.derr[sel] * (np.maximum(da, db) + cell.derr[sel])
                flo -= 2.0 * err[sel] * wsel
                ub = np.take(U, st[sel]) * slack
                k = np.flatnonzero(flo <= ub * ub)
                if k.size:
                    sel = sel[k]
                    self._newton(st[sel], cell.ta[sel], wd[sel], cell.da[sel], cell.db[sel],
                                 g1a[sel], g1b[sel], par, U, best_d, best_t)
            if not undecided.any():
                return
            ub = np.take(U, st) * (1.0 - CUT_REL) - CUT_ABS
            undecided &= cell.lb <= ub
            if depth < _MAX_SPLIT_DEPTH - 1:
                # f'/2 >= (linear interpolation) - e on the cell: integrate from either end
                sel = np.flatnonzero(undecided)
                ee = e[sel] + err[sel]
                da, db, ga, gb, wsel = cell.da[sel], cell.db[sel], g1a[sel], g1b[sel], wd[sel]
                flo = integrated_lower_bound(da * da, ga, gb, ee, wsel)
                flo2 = integrated_lower_bound(db * db, -gb, -ga, ee, wsel)
                np.maximum(flo, flo2, out=flo)
                flo -= 2.0 * cell.derr[sel] * (np.maximum(da, db) + cell.derr[sel])
                ubs = ub[sel]
                sel = sel[flo <= ubs * ubs]
            else:
                sel = np.flatnonzero(undecided)
            if sel.size == 0:
                return
            cell = self._split(cell.take(sel), par, qpp_hi, qpp_lo, U)

    def _split(self, c, par, qpp_hi, qpp_lo, U) -> Cells:
        """Split each cell in four, with every end point evaluated in double precision."""
        n = c.state.size
        frac = np.array([0.0, 0.25, 0.5, 0.75, 1.0])
        st5 = np.repeat(c.state, 5)
        t5 = (c.ta[:, None] + c.width[:, None] * frac[None, :]).ravel()
        p5 = np.take(par, st5, axis=1)
        rx, ry, qx, qy, dqx, dqy = self.terms(p5, t5)
        ux, uy = qx - rx, qy - ry  # s h u(phi)
        _, g2_5 = half_second_derivative(qx, qy, dqx, dqy, p5[1], self.g, ux, uy)
        g2_5 = g2_5.reshape(n, 5)
        d5 = np.sqrt(qx * qx + qy * qy)
        np.minimum.at(U, st5, d5)
        d5 = d5.reshape(n, 5)
        g5 = (qx * dqx + qy * dqy).reshape(n, 5)
        Q5 = (rx * rx + ry * ry).reshape(n, 5)
        v5 = np.sqrt(dqx * dqx + dqy * dqy)
        # double-precision rounding of q.q'
        e5 = (1e-13 * (d5.ravel() + 1.0) * (v5 + 1.0)).reshape(n, 5)
        v5 = v5.reshape(n, 5)
        t5 = t5.reshape(n, 5)
        st4 = np.repeat(c.state, 4)
        w4 = np.repeat(c.width * 0.25, 4)
        lb4 = annulus_lower_bound(
            Q5[:, :4].ravel(), Q5[:, 1:].ravel(), np.take(qpp_hi, st4), np.take(qpp_lo, st4),
            w4, self.h,
        )
        return Cells(
            state=st4,
            ta=t5[:, :4].ravel(),
            width=w4,
            da=d5[:, :4].ravel(),
            db=d5[:, 1:].ravel(),
            g1a=g5[:, :4].ravel(),
            g1b=g5[:, 1:].ravel(),
            lb=lb4,
            err=np.maximum(e5[:, :4], e5[:, 1:]).ravel(),
            derr=np.full(st4.size, 1e-15),
            vq=np.maximum(v5[:, :4], v5[:, 1:]).ravel() + 1e-12,
            g2a=g2_5[:, :4].ravel(),
            g2b=g2_5[:, 1:].ravel(),
            err2=1e-12 * (1.0 + np.maximum(v5[:, :4], v5[:, 1:]).ravel()) ** 2
            * (1.0 + np.repeat(np.abs(p5[1].reshape(n, 5)[:, 0]), 4)) ** 2,
        )

    def _newton(self, st, ta, wd, da, db, ga, gb, par, U, best_d, best_t) -> None:
        """Safeguarded Halley iteration on f'/2 in brackets [ta, ta + wd], f'(ta) < 0 < f'(tb).

        ``da``, ``db``, ``ga``, ``gb``: distance and f'/2 at the bracket ends (screening
        precision, used only for the starting point).
        """
        lo = ta.copy()
        hi = ta + wd
        # start: root of the quadratic model of f'/2 matching g1 at both ends and the
        # change of f over the cell (from the cubic Hermite interpolant of f)
        mean = 0.5 * (db * db - da * da) / wd  # average of f'/2 over the cell
        # g(s) = ga + B s + C s^2 on s in [0, 1]:  ga + B + C = gb,  ga + B/2 + C/3 = mean
        C = 3.0 * (ga + gb) - 6.0 * mean
        B = gb - ga - C
        disc = np.maximum(B * B - 4.0 * C * ga, 0.0)
        with np.errstate(divide="ignore", invalid="ignore"):
            s_quad = -2.0 * ga / (B + np.sqrt(disc))
        s_lin = -ga / (gb - ga)
        s = np.where(np.isfinite(s_quad) & (s_quad > 0.0) & (s_quad < 1.0), s_quad, s_lin)
        t = lo + np.clip(s, 0.0, 1.0) * wd
        p = np.take(par[:6], st, axis=1)
        nb = st.size
        bd = np.full(nb, np.inf)
        bt = np.zeros(nb)
        idx = np.arange(nb)
        for _ in range(_MAX_NEWTON):
            qx, qy, dqx, dqy, ddqx, ddqy, d3x, d3y = self.terms(p, t, order=3)
            f = qx * qx
            f += qy * qy
            g1 = qx * dqx
            g1 += qy * dqy
            g2 = dqx * dqx
            g2 += dqy * dqy
            g2 += qx * ddqx
            g2 += qy * ddqy
            g3 = dqx * ddqx
            g3 += dqy * ddqy
            g3 *= 3.0
            g3 += qx * d3x
            g3 += qy * d3y
            d = np.sqrt(f)
            better = d < bd[idx]
            if better.all():
                bd[idx] = d
                bt[idx] = t
            else:
                bd[idx[better]] = d[better]
                bt[idx[better]] = t[better]
            neg = g1 < 0.0
            np.copyto(lo, t, where=neg)
            np.copyto(hi, t, where=~neg)
            with np.errstate(divide="ignore", invalid="ignore"):
                newton = g1 / g2
                step = newton / (1.0 - 0.5 * newton * g3 / g2)  # Halley
                step = np.where(np.isfinite(step) & (np.abs(step) <= 2.0 * np.abs(newton)),
                                step, newton)
                tn = t - step
                # predicted remaining decrease of the distance under the quadratic model
                pred = d - np.sqrt(np.maximum(f - g1 * newton, 0.0))
            ok = (g2 > 0.0) & (tn >= lo) & (tn <= hi)
            tn = np.where(ok, tn, 0.5 * (lo + hi))
            done = (ok & (pred < _NEWTON_TOL)) | (hi - lo <= 4e-16 * (1.0 + hi)) | (g1 == 0.0)
            if done.all():
                break
            sel = np.flatnonzero(~done)
            idx, t, lo, hi = idx[sel], tn[sel], lo[sel], hi[sel]
            p = np.take(p, sel, axis=1)
        update_best(best_d, best_t, st, bd, bt)
        np.minimum(U, best_d, out=U)
