r"""Goal preimage of a jump: exact catch distance, membership, grids, centre curve.

The *catch distance* of a detach state :math:`(\theta_0, \dot\theta_0)` is the minimum,
over the whole flight, of the distance between the catching end and peg B, together with
the time at which it occurs.  The goal preimage is the set of detach states whose catch
distance is at most the catch radius :math:`\varepsilon`.

Whole flight
------------
The centre of mass follows :math:`c(t) = \tfrac L2 u(\theta_0) + \tfrac L2\dot\theta_0 t\,
u^\perp(\theta_0) - \tfrac12 g t^2 e_y`.  Either end stays within :math:`L/2` of it, so once
:math:`c_y(t) < y_B - (L/2 + \varepsilon)` on the descending branch of the parabola, no end
can come within :math:`\varepsilon` of peg B again.  The flight is therefore
:math:`t \in [0, t_\mathrm{end}]` with :math:`t_\mathrm{end}` the descending root of
:math:`c_y(t) = y_B - (L/2 + \varepsilon)` (closed form), or 0 if the centre of mass starts
below that level and never rises to it.

Exact minimum
-------------
With :math:`q(t) = p(t) - p_B` and :math:`f(t) = |q(t)|^2`, the minimum is found by a
rigorous branch-and-bound over time cells:

1. A cheap upper bound :math:`U` is the distance at two times: the coarse sample where
   the centre of mass is closest to the circle of radius :math:`L/2` around the peg, and the
   nearby time at which the end points at the peg.
2. :math:`|q(t)| \ge \bigl||c(t) - p_B| - L/2\bigr|`.  This lower bound needs no
   trigonometry; over a cell it is bounded from the samples of the quartic
   :math:`|c - p_B|^2` and a closed-form bound on its second derivative.  Cells whose lower
   bound exceeds :math:`U` are discarded, first on a coarse grid, then on a fine one.
3. Surviving fine cells have a width adapted to the spin rate (phase step) and to the speed
   of the end.  :math:`g_1 = f'/2` and :math:`g_2 = f''/2` are evaluated at their ends.
   With :math:`M_3 \ge |f'''|/2` and :math:`M_4 \ge |f''''|/2` over the cell (closed form
   from the speed, the spin rate and :math:`|q|`), a cell whose ends have the same sign of
   :math:`g_1` with :math:`\min|g_1| > M_3\Delta^2/8`, or on which :math:`f''` keeps one
   sign (:math:`g_2` at both ends beyond :math:`M_4\Delta^2/8`), holds no critical point
   or only a maximum; a cell where :math:`g_1` goes from negative to positive and
   :math:`f'' > 0` throughout (:math:`g_{1b} - g_{1a} > M_3\Delta^2/2`, or the :math:`g_2`
   test) holds exactly one minimum, refined by a safeguarded Halley iteration on
   :math:`f'` unless a tangent lower bound already exceeds the best distance.  Any other
   cell is discarded when a lower bound of :math:`f` integrated from the end values is
   above the best distance found, else split in four and examined again.  So no local
   minimum can hide in a cell; both flight ends are included, and the result is the exact
   global minimum to the refinement tolerance (1e-12 m predicted decrease).

Two engines run this search.  The compiled kernel (:mod:`robustjump.climbing.catch_kernel`, numba)
walks each state's cells in double precision, advancing the link's unit vector by an exact
rotation and carrying its bounded drift as a margin.  The numpy engine
(:class:`_Flight`) vectorises over states with flat ragged arrays and time-first grids
binned by cell count; it screens in single precision with per-state rounding bounds folded
into every comparison, and evaluates in double precision wherever it refines or splits.
"""

from __future__ import annotations

import functools
import math
import os
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robustjump.climbing.robot import ClimbingRobot
from robustjump.errors import ConfigError, DependencyError, DimensionError, UnreachableError

__all__ = [
    "CatchDistance",
    "available_engines",
    "catch_distance",
    "catch_margin",
    "in_preimage",
    "flight_end_time",
    "PreimageGrid",
    "compute_preimage_grid",
    "CentrePoint",
    "solve_centre_point",
    "auto_thetadot0",
    "centre_curve",
    "nearest_preimage_state",
    "check_reachable",
    "nominal_state",
]

FloatArray = NDArray[np.float64]

#: States handed to one worker at a time (numpy engine, compiled kernel).
_CHUNK = 32768
_KERNEL_CHUNK = 16384
#: States screened together (keeps the temporaries of the screening in cache).
_SUB = 4096
#: Fine points evaluated per call of the screening grid.
_POINTS_PER_CALL = 1 << 17
#: Coarse cells per state for the first, trigonometry-free pruning pass.
_COARSE_CELLS = 12
#: Largest phase advance of the link over one fine cell, rad.
_PHASE_STEP = 0.7
#: Largest distance travelled by the catching end over one fine cell, in units of L.
_PATH_STEP = 0.7
#: Relative slack on the pruning comparisons (guards against rounding).
_PRUNE_SLACK = 1e-12
#: Levels of four-way splitting of cells that the derivative test cannot decide.
_MAX_SPLIT_DEPTH = 24
#: Newton iterations before a bracket is accepted as it is.
_MAX_NEWTON = 60
#: Newton stops when the predicted remaining decrease of the distance is below this, m.
_NEWTON_TOL = 1e-12

_TWO_PI = 2.0 * math.pi


class CatchDistance(NamedTuple):
    """Minimum distance between the catching end and peg B over the flight.

    Attributes
    ----------
    distance : ndarray
        Minimum distance, m (shape of the broadcast inputs).
    time : ndarray
        Time after detach at which it occurs, s.
    """

    distance: FloatArray
    time: FloatArray


# --------------------------------------------------------------------------- engine
@dataclass
class _Cells:
    """Time cells [ta, ta + width] of several states."""

    state: NDArray[np.int64]
    ta: FloatArray
    width: FloatArray
    da: FloatArray  # distance at the ends (screening precision)
    db: FloatArray
    g1a: FloatArray  # f'/2 = q.q' at the ends
    g1b: FloatArray
    lb: FloatArray  # lower bound of the distance over the cell
    err: FloatArray  # bound on the error of g1a/g1b
    derr: FloatArray  # bound on the error of da/db
    vq: FloatArray  # max |q'| at the ends (error included)
    g2a: FloatArray  # f''/2 = |q'|^2 + q.q'' at the ends
    g2b: FloatArray
    err2: FloatArray  # bound on the error of g2a/g2b

    def take(self, sel: NDArray[np.int64]) -> _Cells:
        return _Cells(*(getattr(self, k)[sel] for k in self.__dataclass_fields__))

    @staticmethod
    def concat(parts: list[_Cells]) -> _Cells:
        if len(parts) == 1:
            return parts[0]
        return _Cells(
            *(np.concatenate([getattr(c, k) for c in parts]) for k in _Cells.__dataclass_fields__)
        )


def _bin_cap(m: int) -> int:
    """Padded cell count of the group holding states with ``m`` fine cells."""
    cap = 4
    while cap < m:
        cap = cap * 3 // 2
    return cap


class _Flight:
    """Per-robot constants and the vectorised evaluation of the catching end.

    State constants are rows of a (7, n) array: theta0, thetadot0, r0x, r0y, v0x, v0y,
    t_end, where r(t) = c(t) - peg = r0 + v0 t - g t^2/2 e_y.  Single-precision copies
    (rows theta0, thetadot0, r0x, r0y, v0x, v0y) serve the screening stage, whose rounding
    is bounded per state (``_bounds``) and carried as margins into every decision.
    """

    def __init__(self, robot: ClimbingRobot, end: int | None):
        end = robot.catch_end if end is None else end
        if end not in (1, 2):
            raise ConfigError(f"end must be 1 or 2, got {end!r}")
        self.h = 0.5 * robot.length
        self.g = robot.gravity
        self.eps = robot.catch_radius
        self.px, self.py = robot.peg_offset
        self.s = 1.0 if end == 2 else -1.0
        self.sh = self.s * self.h

    def state_constants(self, th: FloatArray, w: FloatArray) -> FloatArray:
        h, g = self.h, self.g
        ct, st = np.cos(th), np.sin(th)
        par = np.empty((7, th.size))
        par[0] = th
        par[1] = w
        par[2] = h * ct - self.px
        par[3] = h * st - self.py
        par[4] = -h * w * st
        par[5] = h * w * ct
        # descending root of r_y(t) = -(h + eps):  -g/2 t^2 + v0y t + (r0y + h + eps) = 0
        v0y = par[5]
        disc = v0y * v0y + 2.0 * g * (par[3] + h + self.eps)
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
        cp = np.cos(phi)
        sp = np.sin(phi)
        g, sh = self.g, self.sh
        cp *= sh  # s h cos(phi)
        sp *= sh
        rx = v0x * t
        rx += r0x
        gt = g * t
        ry = v0y - 0.5 * gt
        ry *= t
        ry += r0y
        qx = rx + cp
        qy = ry + sp
        dqx = v0x - w * sp
        dqy = v0y - gt
        dqy += w * cp
        if order == 1:
            return rx, ry, qx, qy, dqx, dqy
        w2 = w * w
        ddqx = -w2 * cp
        ddqy = -g - w2 * sp
        w3 = w2 * w
        return qx, qy, dqx, dqy, ddqx, ddqy, w3 * sp, -w3 * cp

    def exact_distance(self, par: FloatArray, t: FloatArray) -> FloatArray:
        _, _, qx, qy, _, _ = self.terms(par, t)
        return np.sqrt(qx * qx + qy * qy)

    def screen_terms(self, p32: NDArray[np.float32], t: NDArray[np.float32]):
        """r, q, q' in single precision (``p32``: rows th, w, r0x, r0y, v0x, v0y)."""
        th, w, r0x, r0y, v0x, v0y = p32[0], p32[1], p32[2], p32[3], p32[4], p32[5]
        g = np.float32(self.g)
        sh = np.float32(self.sh)
        phi = w * t
        phi += th
        cp = np.cos(phi)
        sp = np.sin(phi, out=phi)
        cp *= sh
        sp *= sh
        rx = v0x * t
        rx += r0x
        gt = g * t
        ry = v0y - np.float32(0.5) * gt
        ry *= t
        ry += r0y
        qx = rx + cp
        qy = ry + sp
        dqx = w * sp
        np.subtract(v0x, dqx, out=dqx)
        dqy = v0y - gt
        dqy += w * cp
        return rx, ry, qx, qy, dqx, dqy, cp, sp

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
        pending: list[_Cells] = []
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
            cap = _bin_cap(int(ms[i]))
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
            self._resolve(_Cells.concat(pending), par, qpp_hi, qpp_lo, U, best_d, best_t)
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
        K = _COARSE_CELLS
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
            _PHASE_STEP / np.maximum(absw, 1e-300), _PATH_STEP * 2.0 * h / np.maximum(vmax, 1e-300)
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
        lb = _annulus_lower_bound(Qc[ci, r].astype(np.float64), Qc[c1, r].astype(np.float64),
                                  qpp_hi[st], qpp_lo[st], wd, h)
        lb -= bnd["rho_err"][st]
        keep = np.flatnonzero(lb <= Ub[r] * (1.0 + _PRUNE_SLACK))
        r, ci, c1, st, wd, lb = r[keep], ci[keep], c1[keep], st[keep], wd[keep], lb[keep]
        w2 = np.take(p32[1], st).astype(np.float64) ** 2

        def ends(row):
            qxe, qye = qx[row, r].astype(np.float64), qy[row, r].astype(np.float64)
            dxe, dye = dqx[row, r].astype(np.float64), dqy[row, r].astype(np.float64)
            v2 = dxe * dxe + dye * dye
            # f''/2 = |q'|^2 + q.q'' with q'' = (-w^2 s h cos, -g - w^2 s h sin)
            g2 = v2 - w2 * (qxe * cp[row, r] + qye * sp[row, r]) - g * qye
            return np.sqrt(v2), g2

        vqa, g2a = ends(ci)
        vqb, g2b = ends(c1)
        vq = np.maximum(vqa, vqb) + bnd["dqp"][st]
        return _Cells(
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
                _update_best(best_d, best_t, sts, d, ends)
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
            ub = np.take(U, st) * slack
            undecided &= cell.lb <= ub
            if depth < _MAX_SPLIT_DEPTH - 1:
                # f'/2 >= (linear interpolation) - e on the cell: integrate from either end
                sel = np.flatnonzero(undecided)
                ee = e[sel] + err[sel]
                da, db, ga, gb, wsel = cell.da[sel], cell.db[sel], g1a[sel], g1b[sel], wd[sel]
                flo = _integrated_lower_bound(da * da, ga, gb, ee, wsel)
                flo2 = _integrated_lower_bound(db * db, -gb, -ga, ee, wsel)
                np.maximum(flo, flo2, out=flo)
                flo -= 2.0 * cell.derr[sel] * (np.maximum(da, db) + cell.derr[sel])
                ubs = ub[sel]
                sel = sel[flo <= ubs * ubs]
            else:
                sel = np.flatnonzero(undecided)
            if sel.size == 0:
                return
            cell = self._split(cell.take(sel), par, qpp_hi, qpp_lo, U)

    def _split(self, c, par, qpp_hi, qpp_lo, U) -> _Cells:
        """Split each cell in four, with every end point evaluated in double precision."""
        n = c.state.size
        frac = np.array([0.0, 0.25, 0.5, 0.75, 1.0])
        st5 = np.repeat(c.state, 5)
        t5 = (c.ta[:, None] + c.width[:, None] * frac[None, :]).ravel()
        p5 = np.take(par, st5, axis=1)
        rx, ry, qx, qy, dqx, dqy = self.terms(p5, t5)
        w2 = p5[1] * p5[1]
        ux, uy = qx - rx, qy - ry  # s h u(phi)
        g2_5 = (dqx * dqx + dqy * dqy - w2 * (qx * ux + qy * uy) - self.g * qy).reshape(n, 5)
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
        lb4 = _annulus_lower_bound(
            Q5[:, :4].ravel(), Q5[:, 1:].ravel(), np.take(qpp_hi, st4), np.take(qpp_lo, st4),
            w4, self.h,
        )
        return _Cells(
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
        _update_best(best_d, best_t, st, bd, bt)
        np.minimum(U, best_d, out=U)


def _update_best(best_d, best_t, state, d, t) -> None:
    """best_d[s] = min(best_d[s], d[i] for state[i] == s), with the matching time."""
    if state.size == 0:
        return
    imp = np.flatnonzero(d < best_d[state])
    if imp.size == 0:
        return
    s, dv, tv = state[imp], d[imp], t[imp]
    np.minimum.at(best_d, s, dv)
    hit = dv == best_d[s]
    best_t[s[hit]] = tv[hit]


def _annulus_lower_bound(Qa, Qb, qpp_max, qpp_min, width, h):
    """Lower bound of ||c - peg| - h| over a cell from Q = |c - peg|^2 at its ends.

    ``qpp_max``/``qpp_min`` bound Q''/2 over the cell; linear interpolation of Q errs by at
    most (width^2/4) * max|Q''/2|.
    """
    wq = 0.25 * width * width
    q_lo = np.minimum(Qa, Qb) - wq * np.maximum(qpp_max, 0.0)
    q_hi = np.maximum(Qa, Qb) + wq * np.maximum(-qpp_min, 0.0)
    r_lo = np.sqrt(np.maximum(q_lo, 0.0))
    r_hi = np.sqrt(np.maximum(q_hi, 0.0))
    return np.maximum(np.maximum(r_lo - h, h - r_hi), 0.0)


def _integrated_lower_bound(fa, ga, gb, e, width):
    """Lower bound of f over [0, width] given f(0) = fa and f'/2 >= ga + (gb - ga) s/width - e.

    The bound is the minimum over the cell of fa + 2 (integral of the right-hand side).
    """
    slope = (gb - ga) / width
    c1 = ga - e
    # phi(s) = fa + 2 (c1 s + slope s^2 / 2)
    with np.errstate(divide="ignore", invalid="ignore"):
        sv = np.where(slope > 0.0, -c1 / slope, 0.0)
    sv = np.clip(sv, 0.0, width)
    phi_v = fa + 2.0 * (c1 * sv + 0.5 * slope * sv * sv)
    phi_end = fa + 2.0 * (c1 * width + 0.5 * slope * width * width)
    return np.minimum(np.minimum(phi_v, phi_end), fa)


# --------------------------------------------------------------------------- public API
def _workers(workers: int | None) -> int:
    if workers is None:
        return max(1, min(2, os.cpu_count() or 1))
    if workers < 1:
        raise ConfigError(f"workers must be >= 1, got {workers}")
    return int(workers)


@functools.lru_cache(maxsize=1)
def _compiled_kernel():
    """The numba kernel module, or ``None`` when numba cannot be imported."""
    try:
        from robustjump.climbing import catch_kernel as _catch_kernel
    except ImportError:
        return None
    return _catch_kernel


def available_engines() -> tuple[str, ...]:
    """Engines of :func:`catch_distance` usable here (``"numba"`` needs numba)."""
    return ("numba", "numpy") if _compiled_kernel() is not None else ("numpy",)


def catch_distance(
    robot: ClimbingRobot,
    theta0: ArrayLike,
    thetadot0: ArrayLike,
    end: int | None = None,
    *,
    workers: int | None = None,
    progress: Callable[[int], Any] | None = None,
    engine: str = "auto",
) -> CatchDistance:
    """Minimum distance between the catching end and peg B over the whole flight.

    Parameters
    ----------
    robot : ClimbingRobot
        Robot and jump (peg B, catch radius, default catching end).
    theta0, thetadot0 : array_like
        Detach states (broadcast together), rad and rad/s.
    end : {1, 2}, optional
        Catching end; defaults to ``robot.catch_end``.
    workers : int, optional
        Threads (default: up to 2).
    progress : callable, optional
        Called with the number of states finished after each chunk.
    engine : {"auto", "numba", "numpy"}
        ``"numba"``: the compiled per-state kernel (:mod:`robustjump.climbing.catch_kernel`);
        ``"numpy"``: the vectorised engine of this module; ``"auto"``: numba when it
        can be imported.  Both implement the same certified search.

    Returns
    -------
    CatchDistance
        ``distance`` (m) and ``time`` (s after detach), arrays of the broadcast shape.
        The distance is the exact minimum over ``[0, flight_end_time]`` (see the module
        notes), to 1e-11 m or better.

    Raises
    ------
    ConfigError
        Non-finite states, a bad ``end``, ``workers`` or ``engine``.
    DependencyError
        ``engine="numba"`` without numba.
    """
    if engine not in ("auto", "numba", "numpy"):
        raise ConfigError(f'engine must be "auto", "numba" or "numpy", got {engine!r}')
    th, w = np.broadcast_arrays(np.asarray(theta0, float), np.asarray(thetadot0, float))
    shape = th.shape
    th = np.ascontiguousarray(th).ravel()
    w = np.ascontiguousarray(w).ravel()
    if not (np.all(np.isfinite(th)) and np.all(np.isfinite(w))):
        raise ConfigError("theta0 and thetadot0 must be finite")
    flight = _Flight(robot, end)
    kernel = None if engine == "numpy" else _compiled_kernel()
    if engine == "numba" and kernel is None:
        raise DependencyError('engine="numba" needs the numba package (pip install numba)')
    n = th.size
    d = np.empty(n)
    t = np.empty(n)
    chunk = _CHUNK if kernel is None else _KERNEL_CHUNK
    bounds = [(i, min(i + chunk, n)) for i in range(0, n, chunk)]

    def run(b: tuple[int, int]) -> int:
        i, k = b
        if kernel is None:
            d[i:k], t[i:k] = flight.solve(th[i:k], w[i:k])
        else:
            kernel.catch_many(th[i:k], w[i:k], flight.h, flight.g, flight.eps, flight.px,
                              flight.py, flight.s, _COARSE_CELLS, _PHASE_STEP, _PATH_STEP,
                              d[i:k], t[i:k])
        return k - i

    nw = min(_workers(workers), len(bounds))
    if nw <= 1:
        for b in bounds:
            done = run(b)
            if progress is not None:
                progress(done)
    else:
        with ThreadPoolExecutor(max_workers=nw) as pool:
            for done in pool.map(run, bounds):
                if progress is not None:
                    progress(done)
    return CatchDistance(d.reshape(shape), t.reshape(shape))


def flight_end_time(robot: ClimbingRobot, theta0: ArrayLike, thetadot0: ArrayLike) -> FloatArray:
    """End of the flight: after it the centre of mass stays farther than L/2 + eps from peg B."""
    th, w = np.broadcast_arrays(np.asarray(theta0, float), np.asarray(thetadot0, float))
    par = _Flight(robot, None).state_constants(th.ravel(), w.ravel())
    return par[6].reshape(th.shape)


def catch_margin(robot: ClimbingRobot, theta0: ArrayLike, thetadot0: ArrayLike) -> FloatArray:
    """``catch_radius - distance``: positive inside the goal preimage, m."""
    return robot.catch_radius - catch_distance(robot, theta0, thetadot0).distance


def in_preimage(robot: ClimbingRobot, theta0: ArrayLike, thetadot0: ArrayLike) -> NDArray[np.bool_]:
    """Whether each detach state lies in the goal preimage (distance <= catch radius)."""
    return catch_distance(robot, theta0, thetadot0).distance <= robot.catch_radius


def _check_range(rng: Sequence[float], name: str) -> tuple[float, float]:
    try:
        lo, hi = (float(v) for v in rng)
    except (TypeError, ValueError) as err:
        raise ConfigError(f"{name} must be two numbers [min, max], got {rng!r}") from err
    if not (math.isfinite(lo) and math.isfinite(hi)) or not lo < hi:
        raise ConfigError(f"{name} must be finite with minimum < maximum, got [{lo}, {hi}]")
    return lo, hi


# --------------------------------------------------------------------------- grids
@dataclass(frozen=True, eq=False)
class PreimageGrid:
    """Catch distance on a regular grid of detach states.

    Attributes
    ----------
    theta0 : ndarray, shape (n,)
        Detach angles, rad.
    thetadot0 : ndarray, shape (m,)
        Detach rates, rad/s.
    distance : ndarray, shape (n, m)
        Catch distance, m; ``distance[i, j]`` belongs to ``(theta0[i], thetadot0[j])``.
    catch_time : ndarray, shape (n, m)
        Time of the closest approach, s.
    inside : ndarray of bool, shape (n, m)
        ``distance <= catch_radius``.
    catch_radius : float
        The catch radius epsilon used for ``inside``, m.
    """

    theta0: FloatArray
    thetadot0: FloatArray
    distance: FloatArray
    catch_time: FloatArray
    inside: NDArray[np.bool_]
    catch_radius: float

    def __post_init__(self) -> None:
        th = np.asarray(self.theta0, float)
        om = np.asarray(self.thetadot0, float)
        if th.ndim != 1 or om.ndim != 1:
            raise DimensionError("theta0 and thetadot0 must be 1-D arrays")
        shape = (th.size, om.size)
        for name in ("distance", "catch_time", "inside"):
            arr = np.asarray(getattr(self, name))
            if arr.shape != shape:
                raise DimensionError(f"{name} must have shape {shape}, got {arr.shape}")
        object.__setattr__(self, "theta0", th)
        object.__setattr__(self, "thetadot0", om)
        object.__setattr__(self, "distance", np.asarray(self.distance, float))
        object.__setattr__(self, "catch_time", np.asarray(self.catch_time, float))
        object.__setattr__(self, "inside", np.asarray(self.inside, bool))
        object.__setattr__(self, "catch_radius", float(self.catch_radius))

    @property
    def fraction_inside(self) -> float:
        """Fraction of the grid states inside the preimage."""
        return float(self.inside.mean()) if self.inside.size else 0.0

    def save_npz(self, path: str | Path) -> None:
        """Write the arrays (and ``catch_radius``) to a compressed ``.npz`` file."""
        np.savez_compressed(
            Path(path),
            theta0=self.theta0,
            thetadot0=self.thetadot0,
            distance=self.distance,
            catch_time=self.catch_time,
            inside=self.inside,
            catch_radius=np.float64(self.catch_radius),
        )

    @classmethod
    def load_npz(cls, path: str | Path) -> PreimageGrid:
        """Read a grid written by :meth:`save_npz`."""
        try:
            with np.load(Path(path)) as data:
                return cls(
                    theta0=data["theta0"],
                    thetadot0=data["thetadot0"],
                    distance=data["distance"],
                    catch_time=data["catch_time"],
                    inside=data["inside"],
                    catch_radius=float(data["catch_radius"]),
                )
        except (OSError, KeyError, ValueError) as err:
            raise ConfigError(f"cannot read preimage grid {str(path)!r}: {err}") from err

    def to_dict(self) -> dict[str, Any]:
        """Plain (JSON-serialisable) dictionary."""
        return {
            "theta0": self.theta0.tolist(),
            "thetadot0": self.thetadot0.tolist(),
            "distance": self.distance.tolist(),
            "catch_time": self.catch_time.tolist(),
            "inside": self.inside.tolist(),
            "catch_radius": self.catch_radius,
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> PreimageGrid:
        """Inverse of :meth:`to_dict`."""
        return cls(**{k: data[k] for k in (
            "theta0", "thetadot0", "distance", "catch_time", "inside", "catch_radius"
        )})


def compute_preimage_grid(
    robot: ClimbingRobot,
    theta0_range: Sequence[float],
    thetadot0_range: Sequence[float],
    resolution: int | tuple[int, int] = (1000, 1000),
    progress: bool | Callable[[int], Any] = False,
    *,
    end: int | None = None,
    workers: int | None = None,
    engine: str = "auto",
) -> PreimageGrid:
    """Catch distance on an ``n x m`` grid spanning the window (end points included).

    Parameters
    ----------
    robot : ClimbingRobot
    theta0_range, thetadot0_range : (float, float)
        Window of detach angles (rad) and rates (rad/s).
    resolution : int or (int, int)
        Grid points along theta0 and thetadot0 (each >= 2).
    progress : bool or callable
        ``True`` shows a tqdm bar on stderr; a callable receives the number of states
        finished after each chunk.
    end : {1, 2}, optional
        Catching end (default ``robot.catch_end``).
    workers : int, optional
        Threads (default: up to 2).
    engine : {"auto", "numba", "numpy"}
        See :func:`catch_distance`.
    """
    lo_t, hi_t = _check_range(theta0_range, "theta0_range")
    lo_w, hi_w = _check_range(thetadot0_range, "thetadot0_range")
    if isinstance(resolution, (int, np.integer)):
        resolution = (int(resolution), int(resolution))
    n, m = (int(r) for r in resolution)
    if n < 2 or m < 2:
        raise ConfigError(f"resolution must be at least 2 x 2, got {n} x {m}")
    th = np.linspace(lo_t, hi_t, n)
    om = np.linspace(lo_w, hi_w, m)
    TH, OM = np.meshgrid(th, om, indexing="ij")
    bar = None
    callback: Callable[[int], Any] | None
    if progress is True:
        from tqdm import tqdm

        bar = tqdm(total=n * m, unit="state", unit_scale=True, desc="preimage", leave=False)
        callback = bar.update
    elif callable(progress):
        callback = progress
    else:
        callback = None
    try:
        cd = catch_distance(robot, TH, OM, end=end, workers=workers, progress=callback,
                            engine=engine)
    finally:
        if bar is not None:
            bar.close()
    return PreimageGrid(
        theta0=th,
        thetadot0=om,
        distance=cd.distance,
        catch_time=cd.time,
        inside=cd.distance <= robot.catch_radius,
        catch_radius=robot.catch_radius,
    )


# --------------------------------------------------------------------------- centre curve
class CentrePoint(NamedTuple):
    """A detach state whose catching end passes exactly through peg B.

    Attributes
    ----------
    theta0, thetadot0 : float
        The detach state.
    time : float
        Time after detach at which the end is on the peg, s.
    residual : float
        ``|p(time) - peg|`` actually achieved, m (the check of the solve).
    """

    theta0: float
    thetadot0: float
    time: float
    residual: float


def _end_and_jacobian(robot: ClimbingRobot, s: float, th: float, w: float, t: float):
    """Catching end minus the peg, and its partial derivatives in (theta0, thetadot0, t)."""
    h, g = 0.5 * robot.length, robot.gravity
    ct, st = math.cos(th), math.sin(th)
    phi = th + w * t
    cp, sp = math.cos(phi), math.sin(phi)
    fx = h * ct - h * w * t * st + s * h * cp - robot.peg_offset[0]
    fy = h * st + h * w * t * ct - 0.5 * g * t * t + s * h * sp - robot.peg_offset[1]
    # d/dtheta0
    jx_th = -h * st - h * w * t * ct - s * h * sp
    jy_th = h * ct - h * w * t * st + s * h * cp
    # d/dthetadot0
    jx_w = -h * t * st - s * h * t * sp
    jy_w = h * t * ct + s * h * t * cp
    # d/dt
    jx_t = -h * w * st - s * h * w * sp
    jy_t = h * w * ct - g * t + s * h * w * cp
    return fx, fy, (jx_th, jy_th), (jx_w, jy_w), (jx_t, jy_t)


def _end_sign(robot: ClimbingRobot, end: int | None) -> float:
    end = robot.catch_end if end is None else end
    if end not in (1, 2):
        raise ConfigError(f"end must be 1 or 2, got {end!r}")
    return 1.0 if end == 2 else -1.0


def solve_centre_point(
    robot: ClimbingRobot,
    theta0: float,
    thetadot0: float,
    time: float,
    *,
    free: str = "thetadot0",
    end: int | None = None,
    tol: float = 1e-12,
    max_iter: int = 50,
) -> CentrePoint | None:
    """Newton's method on ``p(t) = peg`` in ``(t, free)`` with the other state coordinate fixed.

    Parameters
    ----------
    robot : ClimbingRobot
    theta0, thetadot0, time : float
        Starting guess (e.g. a grid state and its catch time).
    free : {"thetadot0", "theta0"}
        Which state coordinate moves with ``time``.
    end : {1, 2}, optional
    tol : float
        Required residual ``|p - peg|``, m.
    max_iter : int

    Returns
    -------
    CentrePoint or None
        ``None`` if Newton does not reach ``tol`` or leaves ``t >= 0``.
    """
    if free not in ("thetadot0", "theta0"):
        raise ConfigError(f'free must be "thetadot0" or "theta0", got {free!r}')
    s = _end_sign(robot, end)
    th, w, t = float(theta0), float(thetadot0), float(time)
    fx, fy, jth, jw, jt = _end_and_jacobian(robot, s, th, w, t)
    res = math.hypot(fx, fy)
    for _ in range(max_iter):
        if res <= tol:
            break
        ja = jw if free == "thetadot0" else jth
        det = ja[0] * jt[1] - ja[1] * jt[0]
        if det == 0.0 or not math.isfinite(det):
            return None
        # solve [ja jt] [da, dt]^T = -f
        da = (-fx * jt[1] + fy * jt[0]) / det
        dt = (-ja[0] * fy + ja[1] * fx) / det
        lam = 1.0
        for _ in range(30):  # backtracking on the residual
            if free == "thetadot0":
                th_n, w_n = th, w + lam * da
            else:
                th_n, w_n = th + lam * da, w
            t_n = t + lam * dt
            f2 = _end_and_jacobian(robot, s, th_n, w_n, t_n)
            r2 = math.hypot(f2[0], f2[1])
            if r2 < res or r2 <= tol:
                break
            lam *= 0.5
        else:
            return None
        th, w, t = th_n, w_n, t_n
        fx, fy, jth, jw, jt = f2
        res = r2
    if res > tol or t < 0.0:
        return None
    return CentrePoint(th, w, t, res)


def _line_minima(values: FloatArray, limit: float) -> NDArray[np.int64]:
    """Indices of the local minima (plateaus included once) of a 1-D array below ``limit``."""
    v = values
    left = np.empty(v.size, bool)
    right = np.empty(v.size, bool)
    left[0] = True
    right[-1] = True
    left[1:] = v[1:] <= v[:-1]
    right[:-1] = v[:-1] < v[1:]
    return np.flatnonzero(left & right & (v <= limit))


def _crossings_on_line(
    robot: ClimbingRobot,
    theta0: float,
    thetadot0_range: tuple[float, float],
    end: int | None,
    samples: int,
) -> tuple[list[CentrePoint], FloatArray, FloatArray, FloatArray]:
    """All points of the epsilon = 0 curve on the line ``theta0 = const`` of the window."""
    om = np.linspace(thetadot0_range[0], thetadot0_range[1], samples)
    cd = catch_distance(robot, np.full_like(om, theta0), om, end=end, workers=1)
    found: list[CentrePoint] = []
    for i in _line_minima(cd.distance, robot.catch_radius):
        cp = solve_centre_point(robot, theta0, om[i], cd.time[i], end=end)
        if cp is None or not thetadot0_range[0] <= cp.thetadot0 <= thetadot0_range[1]:
            continue
        if any(abs(cp.thetadot0 - q.thetadot0) < 1e-9 for q in found):
            continue
        found.append(cp)
    return found, om, cd.distance, cd.time


def auto_thetadot0(
    robot: ClimbingRobot,
    theta0: float,
    hint: float,
    thetadot0_range: Sequence[float] = (-12.0, 12.0),
    *,
    end: int | None = None,
    samples: int = 4801,
) -> float:
    """The detach rate on the epsilon = 0 curve nearest ``hint`` at angle ``theta0``.

    A scan of the catch distance along ``theta0 = const`` over ``thetadot0_range``
    brackets every crossing of the centre curve (each is a local minimum of the distance);
    Newton's method on ``p(t) = peg`` in ``(t, thetadot0)`` then makes each exact
    (residual <= 1e-12 m).  If the centre curve does not cross the line but part of the
    line is in the preimage, the in-preimage local minimum of the distance nearest the
    hint is returned instead.

    Raises
    ------
    UnreachableError
        If no rate in ``thetadot0_range`` puts ``theta0`` in the preimage.
    """
    lo, hi = _check_range(thetadot0_range, "thetadot0_range")
    theta0, hint = float(theta0), float(hint)
    if not (math.isfinite(theta0) and math.isfinite(hint)):
        raise ConfigError(f"theta0 and hint must be finite, got {theta0}, {hint}")
    found, om, dist, _ = _crossings_on_line(robot, theta0, (lo, hi), end, samples)
    if found:
        return min(found, key=lambda cp: abs(cp.thetadot0 - hint)).thetadot0
    cand = _line_minima(dist, robot.catch_radius)
    if cand.size == 0:
        i = int(np.argmin(dist))
        raise UnreachableError(
            f"no detach rate in thetadot0 = [{lo}, {hi}] rad/s at theta0 = {theta0} rad "
            f"reaches peg B: the closest approach is {dist[i]:.4g} m at thetadot0 = "
            f"{om[i]:.4f} rad/s, above catch_radius = {robot.catch_radius} m"
        )
    i = int(cand[np.argmin(np.abs(om[cand] - hint))])
    from scipy.optimize import minimize_scalar

    a, b = om[max(i - 1, 0)], om[min(i + 1, om.size - 1)]
    r = minimize_scalar(
        lambda x: float(catch_distance(robot, theta0, x, end=end).distance),
        bounds=(a, b), method="bounded", options={"xatol": 1e-12},
    )
    return float(r.x) if r.fun <= dist[i] else float(om[i])


def _trace_direction(robot, s, z0, direction, scale, window, step, max_points):
    """Pseudo-arclength continuation of p(theta0, thetadot0, t) = peg from z0."""
    (t_lo, t_hi), (w_lo, w_hi) = window
    sth, sw = scale
    pts = [z0]
    z = np.array(z0, float)
    prev_tau = None
    h = step
    for _ in range(max_points):
        fx, fy, jth, jw, jt = _end_and_jacobian(robot, s, *z)
        J = np.array([[jth[0], jw[0], jt[0]], [jth[1], jw[1], jt[1]]])
        tau = np.cross(J[0], J[1])
        # measure the step in scaled plot coordinates (t does not count)
        norm = math.hypot(tau[0] / sth, tau[1] / sw)
        if norm == 0.0 or not math.isfinite(norm):
            break
        tau /= norm
        if prev_tau is None:
            tau *= direction
        elif tau @ prev_tau < 0:
            tau = -tau
        ok = False
        while h >= step * 1e-4:
            zp = z + h * tau
            zc = zp.copy()
            for _ in range(8):
                fx, fy, jth, jw, jt = _end_and_jacobian(robot, s, *zc)
                A = np.array(
                    [[jth[0], jw[0], jt[0]], [jth[1], jw[1], jt[1]], list(tau)]
                )
                rhs = -np.array([fx, fy, tau @ (zc - zp)])
                try:
                    dz = np.linalg.solve(A, rhs)
                except np.linalg.LinAlgError:
                    break
                zc = zc + dz
                if math.hypot(fx, fy) < 1e-12 and np.max(np.abs(dz)) < 1e-12:
                    break
            f = _end_and_jacobian(robot, s, *zc)
            moved = math.hypot((zc[0] - z[0]) / sth, (zc[1] - z[1]) / sw)
            if math.hypot(f[0], f[1]) < 1e-10 and moved < 2.0 * h:
                ok = True
                break
            h *= 0.5
        if not ok:
            break
        z = zc
        prev_tau = tau
        h = min(step, h * 1.5)
        if z[2] < 0.0:
            break
        outside = not (t_lo <= z[0] <= t_hi and w_lo <= z[1] <= w_hi)
        pts.append(z.copy())
        if outside:
            break
        # closed loop: back near the start after leaving it
        if len(pts) > 10 and math.hypot((z[0] - z0[0]) / sth, (z[1] - z0[1]) / sw) < 0.5 * step:
            pts.append(np.array(z0, float))
            return pts, True
    return pts, False


def centre_curve(
    robot: ClimbingRobot,
    theta0_range: Sequence[float],
    thetadot0_range: Sequence[float],
    *,
    end: int | None = None,
    lines: int = 48,
    samples: int = 2401,
    step: float = 2e-3,
    max_points: int = 20000,
) -> list[FloatArray]:
    """The epsilon = 0 curve(s) in the window, traced as ordered polylines.

    Seeds are the crossings of the curve with ``lines`` lines ``theta0 = const`` and
    ``lines`` lines ``thetadot0 = const`` (found as in :func:`auto_thetadot0`); each
    unseen seed is continued both ways by pseudo-arclength continuation of
    ``p(theta0, thetadot0, t) = peg`` (residual < 1e-10 m at every vertex) until it
    leaves the window, reaches ``t = 0``, or closes.

    Parameters
    ----------
    step : float
        Vertex spacing, as a fraction of the window (both axes scaled to [0, 1]).

    Returns
    -------
    list of ndarray, shape (k, 2)
        Polylines of ``(theta0, thetadot0)`` vertices; a closed loop repeats its first
        vertex at the end.
    """
    win = (_check_range(theta0_range, "theta0_range"), _check_range(thetadot0_range,
                                                                    "thetadot0_range"))
    s = _end_sign(robot, end)
    scale = (win[0][1] - win[0][0], win[1][1] - win[1][0])
    seeds: list[tuple[float, float, float]] = []
    for th in np.linspace(win[0][0], win[0][1], lines + 2)[1:-1]:
        found, *_ = _crossings_on_line(robot, float(th), win[1], end, samples)
        seeds.extend((cp.theta0, cp.thetadot0, cp.time) for cp in found)
    th_line = np.linspace(win[0][0], win[0][1], samples)
    for om in np.linspace(win[1][0], win[1][1], lines + 2)[1:-1]:
        cd = catch_distance(robot, th_line, np.full_like(th_line, om), end=end, workers=1)
        for i in _line_minima(cd.distance, robot.catch_radius):
            cp = solve_centre_point(robot, th_line[i], om, cd.time[i], free="theta0", end=end)
            if cp is not None and win[0][0] <= cp.theta0 <= win[0][1]:
                seeds.append((cp.theta0, cp.thetadot0, cp.time))
    curves: list[FloatArray] = []
    traced: list[FloatArray] = []  # scaled (theta0, thetadot0) of every vertex so far
    for z0 in seeds:
        zs = np.array([z0[0] / scale[0], z0[1] / scale[1]])
        if traced:
            allp = np.concatenate(traced)
            if np.min(np.sum((allp - zs) ** 2, axis=1)) < (3.0 * step) ** 2:
                continue
        fwd, closed = _trace_direction(robot, s, z0, 1.0, scale, win, step, max_points)
        if closed:
            pts = fwd
        else:
            bwd, _ = _trace_direction(robot, s, z0, -1.0, scale, win, step, max_points)
            pts = bwd[::-1] + fwd[1:]
        arr = np.array(pts)[:, :2]
        curves.append(arr)
        traced.append(arr / np.array(scale))
    return curves


# --------------------------------------------------------------------------- nearest state
def nearest_preimage_state(
    robot: ClimbingRobot,
    x: ArrayLike,
    theta0_range: Sequence[float],
    thetadot0_range: Sequence[float],
    scale: Sequence[float] = (1.0, 1.0),
    *,
    end: int | None = None,
    resolution: int = 400,
    tol: float = 1e-6,
) -> FloatArray:
    """The preimage state nearest to ``x`` in the window (Euclidean in scaled coordinates).

    The distance is ``sqrt(((th - x0) / scale[0])^2 + ((om - x1) / scale[1])^2)``.  Every
    grid state (``resolution`` per axis over the window, then a finer grid around ``x``
    out to the best distance found) and every centre-curve crossing on the two lines
    through ``x`` is a candidate; the best few are polished by constrained minimisation in
    ``(theta0, thetadot0, t)`` subject to ``|p(t) - peg| <= catch_radius``.  The returned
    state is verified to be in the preimage (catch distance <= catch_radius + 1e-12 m),
    and it is a local minimiser of the distance to ``x`` to within ``tol``; it is the
    global one unless a part of the preimage thinner than the grid spacing lies closer.

    Returns
    -------
    ndarray, shape (2,)
        ``x`` itself when it is already in the preimage.

    Raises
    ------
    UnreachableError
        If the window holds no preimage state at all.
    """
    x = np.asarray(x, float).reshape(-1)
    if x.shape != (2,):
        raise DimensionError(f"x must have shape (2,), got {x.shape}")
    lo_t, hi_t = _check_range(theta0_range, "theta0_range")
    lo_w, hi_w = _check_range(thetadot0_range, "thetadot0_range")
    sc = np.asarray(scale, float).reshape(-1)
    if sc.shape != (2,) or not np.all(sc > 0) or not np.all(np.isfinite(sc)):
        raise ConfigError(f"scale must be two finite numbers > 0, got {scale!r}")
    eps = robot.catch_radius
    if catch_distance(robot, x[0], x[1], end=end).distance <= eps:
        return x.copy()

    def gap(p: FloatArray) -> FloatArray:
        return np.hypot((p[..., 0] - x[0]) / sc[0], (p[..., 1] - x[1]) / sc[1])

    cands: list[tuple[float, float, float]] = []  # (theta0, thetadot0, t) in the preimage

    def add_grid(th_lo, th_hi, w_lo, w_hi, res):
        g = compute_preimage_grid(robot, (th_lo, th_hi), (w_lo, w_hi), (res, res), end=end)
        i, j = np.nonzero(g.inside)
        if i.size:
            pts = np.stack([g.theta0[i], g.thetadot0[j]], axis=1)
            k = np.argsort(gap(pts))[:8]
            cands.extend((pts[q, 0], pts[q, 1], g.catch_time[i[q], j[q]]) for q in k)

    add_grid(lo_t, hi_t, lo_w, hi_w, resolution)
    if lo_t <= x[0] <= hi_t:
        found, *_ = _crossings_on_line(robot, float(x[0]), (lo_w, hi_w), end, 2401)
        cands.extend((cp.theta0, cp.thetadot0, cp.time) for cp in found)
    if not cands:
        raise UnreachableError(
            f"the window theta0 = [{lo_t}, {hi_t}], thetadot0 = [{lo_w}, {hi_w}] holds no "
            "state of the goal preimage"
        )
    r0 = min(gap(np.array(c[:2])) for c in cands)
    # finer grid around x, out to the best distance found so far
    add_grid(max(lo_t, x[0] - r0 * sc[0]), min(hi_t, x[0] + r0 * sc[0]),
             max(lo_w, x[1] - r0 * sc[1]), min(hi_w, x[1] + r0 * sc[1]), 200)
    cands.sort(key=lambda c: float(gap(np.array(c[:2]))))
    s = _end_sign(robot, end)
    best = np.array(cands[0][:2])
    best_gap = float(gap(best))
    from scipy.optimize import minimize

    for c in cands[:6]:
        def obj(z):
            return ((z[0] - x[0]) / sc[0]) ** 2 + ((z[1] - x[1]) / sc[1]) ** 2

        def obj_grad(z):
            return np.array([2 * (z[0] - x[0]) / sc[0] ** 2, 2 * (z[1] - x[1]) / sc[1] ** 2, 0.0])

        def con(z):
            fx, fy, *_ = _end_and_jacobian(robot, s, *z)
            return eps * eps - fx * fx - fy * fy

        def con_grad(z):
            fx, fy, jth, jw, jt = _end_and_jacobian(robot, s, *z)
            return -2.0 * np.array([fx * jth[0] + fy * jth[1], fx * jw[0] + fy * jw[1],
                                    fx * jt[0] + fy * jt[1]])

        r = minimize(obj, np.array(c, float), jac=obj_grad, method="SLSQP",
                     constraints=[{"type": "ineq", "fun": con, "jac": con_grad}],
                     bounds=[(lo_t, hi_t), (lo_w, hi_w), (0.0, None)],
                     options={"ftol": tol * tol, "maxiter": 200})
        y = np.asarray(r.x[:2], float)
        # verified membership (the whole flight, not just the time found)
        if catch_distance(robot, y[0], y[1], end=end).distance > eps + 1e-12:
            # pull back towards the candidate until inside
            a, b = np.array(c[:2]), y
            for _ in range(60):
                mid = 0.5 * (a + b)
                if catch_distance(robot, mid[0], mid[1], end=end).distance <= eps:
                    a = mid
                else:
                    b = mid
            y = a
        gy = float(gap(y))
        if gy < best_gap:
            best, best_gap = y, gy
    return best


def check_reachable(
    robot: ClimbingRobot,
    theta0_range: Sequence[float],
    thetadot0_range: Sequence[float],
    *,
    end: int | None = None,
    resolution: int = 300,
) -> CentrePoint | FloatArray:
    """Check that some detach state of the window catches peg B.

    Returns a state of the preimage (a :class:`CentrePoint` when one on the centre curve
    was found from the grid's local minima, else the best grid state).

    Raises
    ------
    UnreachableError
        If no state of the window brings the catching end within the catch radius; the
        message gives the closest approach found.
    """
    g = compute_preimage_grid(robot, theta0_range, thetadot0_range, (resolution, resolution),
                              end=end)
    eps = robot.catch_radius
    flat = np.argsort(g.distance, axis=None)[:32]
    for k in flat:
        i, j = np.unravel_index(k, g.distance.shape)
        cp = solve_centre_point(robot, g.theta0[i], g.thetadot0[j], g.catch_time[i, j], end=end)
        if (cp is not None and g.theta0[0] <= cp.theta0 <= g.theta0[-1]
                and g.thetadot0[0] <= cp.thetadot0 <= g.thetadot0[-1]):
            return cp
    i, j = np.unravel_index(int(flat[0]), g.distance.shape)
    if g.distance[i, j] <= eps:
        return np.array([g.theta0[i], g.thetadot0[j]])
    lo_t, hi_t = _check_range(theta0_range, "theta0_range")
    lo_w, hi_w = _check_range(thetadot0_range, "thetadot0_range")
    raise UnreachableError(
        f"peg B at {tuple(robot.peg_offset)} m cannot be reached: no detach state with "
        f"theta0 in [{lo_t:.4g}, {hi_t:.4g}] rad and thetadot0 in [{lo_w:.4g}, {hi_w:.4g}] "
        f"rad/s brings end {robot.catch_end if end is None else end} within catch_radius = "
        f"{eps} m (closest approach {g.distance[i, j]:.4g} m at theta0 = {g.theta0[i]:.4f}, "
        f"thetadot0 = {g.thetadot0[j]:.4f})"
    )


# --------------------------------------------------------------------------- scenario glue
@functools.lru_cache(maxsize=64)
def _nominal_cached(
    robot: ClimbingRobot,
    theta0: float,
    thetadot0: float | str,
    hint: float,
    theta0_range: tuple[float, float],
    thetadot0_range: tuple[float, float],
) -> tuple[float, float]:
    if thetadot0 == "auto":
        try:
            rate = auto_thetadot0(robot, theta0, hint, thetadot0_range)
        except UnreachableError as err:
            raise UnreachableError(f"nominal.thetadot0 = \"auto\": {err}") from None
        return theta0, rate
    rate = float(thetadot0)
    d = float(catch_distance(robot, theta0, rate).distance)
    if d > robot.catch_radius:
        try:
            near = nearest_preimage_state(robot, (theta0, rate), theta0_range, thetadot0_range)
        except UnreachableError:
            near = None
        where = (
            f"the nearest preimage state is (theta0, thetadot0) = ({near[0]:.6f}, "
            f"{near[1]:.6f})" if near is not None else "the window holds no preimage state"
        )
        raise UnreachableError(
            f"nominal state (theta0, thetadot0) = ({theta0}, {rate}) is outside the goal "
            f"preimage: its catch distance is {d:.6f} m > catch_radius = "
            f"{robot.catch_radius} m; {where}"
        )
    return theta0, rate


def nominal_state(scenario: Any) -> FloatArray:
    """The nominal detach state of a :class:`~robustjump.climbing.scenario.Scenario` (see there)."""
    nom, win = scenario.nominal, scenario.preimage
    th, rate = _nominal_cached(
        ClimbingRobot.from_scenario(scenario), float(nom.theta0), nom.thetadot0,
        float(nom.thetadot0_hint), tuple(win.theta0_range), tuple(win.thetadot0_range),
    )
    return np.array([th, rate])
