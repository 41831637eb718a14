"""Compiled (numba) kernel of :func:`robustjump.climbing.catch.catch_distance`.

Imported by :mod:`robustjump.climbing.catch` only when numba is installed (an optional
dependency); the pure-numpy engine (:mod:`robustjump.climbing.catch_numpy`) is the fallback.
The flight itself is not written here: the closed forms of :mod:`robustjump.climbing.flight`
are compiled as they are.  Every function is cached on disk (``cache=True``), so a second
process compiles nothing.  numba keys that cache on this file alone: after editing
:mod:`robustjump.climbing.flight`, touch this file (or delete its ``__pycache__/*.nbi``)
so that the kernel is compiled again with the new closed forms.

Per detach state, in double precision:

1. the exact distance at both ends of the flight ``[0, t_end]``;
2. an upper bound ``U`` from two trial times (where the centre of mass is closest to the
   circle of radius L/2 around the peg, and the nearby time at which the end points at the
   peg);
3. ``K`` coarse cells; a cell is skipped when the trigonometry-free lower bound
   ``||c(t) - peg| - L/2|`` (from the quartic ``|c - peg|^2`` at its ends and a closed-form
   bound on its second derivative) exceeds ``U``;
4. the kept coarse cells are walked in fine cells whose width bounds the phase advance of
   the link and the path of the end (the unit vector of the link advances by an exact
   rotation, restarted from exact cos/sin at every coarse cell); with ``g1 = f'/2`` and
   ``g2 = f''/2`` (``f = |q|^2``) at the cell ends and bounds ``M3 >= |f'''/2|``,
   ``M4 >= |f''''/2|`` over the cell, a cell is certified to hold no local minimum, or
   exactly one (refined by a safeguarded Halley iteration), or it is split in four
   (exact evaluations) until it is; cells whose lower bounds exceed the best distance
   found are skipped.  So no local minimum can hide in a cell.

The search terminates for every finite input: a state that would need more than
``max_evals`` fine evaluations (an extremely fast spin or an extremely long flight) returns
``nan``, and :func:`robustjump.climbing.catch.catch_distance` refuses it (it also refuses
such states before calling the kernel, from an estimate of their work).

All comparisons carry a margin for the rounding of the recurrence (bounded by
``_REC_TOL`` per step, relative).
"""

from __future__ import annotations

import inspect
import math

import numpy as np
from numba import njit

from robustjump.climbing import flight

_inline = njit(cache=True, nogil=True, inline="always", fastmath={"contract"})
_end_terms = _inline(inspect.unwrap(flight.end_terms))
_end_higher = _inline(inspect.unwrap(flight.end_higher_derivatives))
_half_second = _inline(inspect.unwrap(flight.half_second_derivative))
_detach_motion = _inline(inspect.unwrap(flight.detach_motion))
_discriminant = _inline(inspect.unwrap(flight.flight_end_discriminant))

_REC_TOL = 1e-13
_NEWTON_TOL = 1e-12
_STACK = 256


@njit(cache=True, nogil=True, inline="always", fastmath={"contract"})
def _point(w, r0x, r0y, v0x, v0y, g, sh, t, cph, sph):
    """q, q', q'' pieces at time t given cos/sin of the link angle there."""
    rx, ry, qx, qy, dqx, dqy = _end_terms(r0x, r0y, v0x, v0y, w, g, sh * cph, sh * sph, t)
    g1 = qx * dqx + qy * dqy
    v2, g2 = _half_second(qx, qy, dqx, dqy, w, g, sh * cph, sh * sph)
    d = math.sqrt(qx * qx + qy * qy)
    return d, g1, g2, v2, rx * rx + ry * ry


@njit(cache=True, nogil=True, fastmath={"contract"})
def _halley(th, w, r0x, r0y, v0x, v0y, g, sh, lo, hi, t):
    """Safeguarded Halley on f'/2 in [lo, hi] with f'(lo) < 0 < f'(hi); best (d, t)."""
    bd = np.inf
    bt = t
    for _ in range(60):
        phi = th + w * t
        ux = sh * math.cos(phi)
        uy = sh * math.sin(phi)
        _, _, qx, qy, dqx, dqy = _end_terms(r0x, r0y, v0x, v0y, w, g, ux, uy, t)
        ddqx, ddqy, d3x, d3y = _end_higher(w, g, ux, uy)
        f = qx * qx + qy * qy
        d = math.sqrt(f)
        if d < bd:
            bd = d
            bt = t
        g1 = qx * dqx + qy * dqy
        g2 = dqx * dqx + dqy * dqy + qx * ddqx + qy * ddqy
        g3 = 3.0 * (dqx * ddqx + dqy * ddqy) + qx * d3x + qy * d3y
        if g1 < 0.0:
            lo = t
        else:
            hi = t
        if g1 == 0.0:
            break
        ok = g2 > 0.0
        tn = 0.5 * (lo + hi)
        pred = d
        if ok:
            newton = g1 / g2
            den = 1.0 - 0.5 * newton * g3 / g2
            step = newton
            if den != 0.0:
                st = newton / den
                if abs(st) <= 2.0 * abs(newton):
                    step = st
            tn2 = t - step
            if lo <= tn2 <= hi:
                tn = tn2
                pred = d - math.sqrt(max(f - g1 * newton, 0.0))
            else:
                ok = False
        if ok and pred < _NEWTON_TOL:
            break
        if hi - lo <= 4e-16 * (1.0 + hi):
            break
        t = tn
    return bd, bt


@njit(cache=True, nogil=True, inline="always", fastmath={"contract"})
def _annulus_lb(Qa, Qb, qpp_hi, qpp_lo, width, h):
    wq = 0.25 * width * width
    q_lo = min(Qa, Qb) - wq * max(qpp_hi, 0.0)
    q_hi = max(Qa, Qb) + wq * max(-qpp_lo, 0.0)
    r_lo = math.sqrt(max(q_lo, 0.0))
    r_hi = math.sqrt(max(q_hi, 0.0))
    return max(r_lo - h, h - r_hi, 0.0)


@njit(cache=True, nogil=True, inline="always", fastmath={"contract"})
def _classify(da, db, ga, gb, g2a, g2b, vq, width, aw, g, h, err, err2):
    """0: nothing inside, 1: exactly one minimum, 2: undecided."""
    acc = g + h * aw * aw
    v = vq + 0.5 * width * acc
    qmax = max(da, db) + 0.5 * v * width
    aw3 = h * aw * aw * aw
    e = (3.0 * v * acc + qmax * aw3) * 0.125 * width * width
    e2 = (3.0 * acc * acc + 4.0 * v * aw3 + qmax * aw3 * aw) * 0.125 * width * width + err2
    convex = min(g2a, g2b) > e2
    concave = max(g2a, g2b) < -e2
    if ga < -err and gb > err and (gb - ga > 4.0 * e + 2.0 * err or convex):
        return 1
    same = (ga > err and gb > err) or (ga < -err and gb < -err)
    if same and (min(abs(ga), abs(gb)) > e + err or convex or concave):
        return 0
    if concave or (ga - gb > 4.0 * e + 2.0 * err):
        return 0  # f' decreasing throughout: no minimum inside
    return 2


@njit(cache=True, nogil=True, inline="always", fastmath={"contract"})
def _integrated_lb(fa, ga, gb, e, width):
    slope = (gb - ga) / width
    c1 = ga - e
    sv = 0.0
    if slope > 0.0:
        sv = min(max(-c1 / slope, 0.0), width)
    phi_v = fa + 2.0 * (c1 * sv + 0.5 * slope * sv * sv)
    phi_end = fa + 2.0 * (c1 * width + 0.5 * slope * width * width)
    return min(phi_v, phi_end, fa)


@njit(cache=True, nogil=True, fastmath={"contract"})
def catch_one(th, w, h, g, eps, px, py, s, K, phase_step, path_step, stack, max_evals):
    """Exact minimum distance (and its time) of one detach state; see the module notes.

    ``stack`` is scratch space of shape (_STACK, 3).  At most about ``max_evals`` fine
    evaluations are spent: a state that needs more returns ``(nan, nan)`` (the search
    terminates for every finite input).
    """
    evals = 0
    sh = s * h
    ct = math.cos(th)
    st = math.sin(th)
    cx, cy, v0x, v0y = _detach_motion(ct, st, w, h)
    r0x = cx - px
    r0y = cy - py
    disc = _discriminant(r0y, v0y, h, g, eps)
    te = 0.0
    if disc >= 0.0:
        te = max((v0y + math.sqrt(disc)) / g, 0.0)
    best = math.hypot(r0x + sh * ct, r0y + sh * st)
    best_t = 0.0
    if te <= 0.0 or best <= 0.0:  # no flight, or the end starts on the peg: nothing is closer
        return best, best_t
    aw = abs(w)
    v0x2 = v0x * v0x
    vye = v0y - g * te
    vmax = math.sqrt(max(v0x2 + v0y * v0y, v0x2 + vye * vye)) + h * aw
    # Q''/2 = |c'|^2 - g r_y, a convex quadratic in t
    qpp0 = v0x2 + v0y * v0y - g * r0y
    qppe = v0x2 + vye * vye - g * (r0y + (v0y - 0.5 * g * te) * te)
    qpp_hi = max(qpp0, qppe)
    tv = v0y / g
    if 0.0 <= tv <= te:
        qpp_lo = v0x2 - 0.5 * v0y * v0y - g * r0y
    else:
        qpp_lo = min(qpp0, qppe)
    dt0 = te / K
    # ---- trial times
    hh = h * h
    jbest = 0
    dev_best = np.inf
    for k in range(K + 1):
        t = k * dt0
        rx = r0x + v0x * t
        ry = r0y + (v0y - 0.5 * g * t) * t
        dev = abs(rx * rx + ry * ry - hh)
        if dev < dev_best:
            dev_best = dev
            jbest = k
    tj = jbest * dt0
    rxj = r0x + v0x * tj
    vyj = v0y - g * tj
    ryj = r0y + (v0y - 0.5 * g * tj) * tj
    Qj = max(rxj * rxj + ryj * ryj, 1e-300)
    psi = math.atan2(ryj, rxj)
    if s > 0:
        psi += math.pi
    dphi = (th + w * tj - psi + math.pi) % (2.0 * math.pi) - math.pi
    omega = w - (rxj * vyj - ryj * v0x) / Qj
    shift = 0.0
    if omega != 0.0:
        shift = -dphi / omega
        if not math.isfinite(shift):
            shift = 0.0
    ta = min(max(tj + min(max(shift, -dt0), dt0), 0.0), te)
    U = best
    for tt in (tj, ta):
        ph = th + w * tt
        dtr, _, _, _, _ = _point(w, r0x, r0y, v0x, v0y, g, sh, tt, math.cos(ph), math.sin(ph))
        U = min(U, dtr)
    # ---- fine cells inside the coarse cells that can beat U
    step = min(phase_step / max(aw, 1e-300), path_step * 2.0 * h / max(vmax, 1e-300))
    m = max(1, min(int(math.ceil(dt0 / max(step, 1e-300))), 1 << 22))
    dts = dt0 / m
    cw = math.cos(w * dts)
    sw = math.sin(w * dts)
    acc = g + aw * aw * h
    aw3h = h * aw * aw * aw
    e_v = 3.0 * vmax * acc
    wq = 0.25 * dts * dts
    up_lo = wq * max(qpp_hi, 0.0)
    up_hi = wq * max(-qpp_lo, 0.0)
    e8 = 0.125 * dts * dts
    restart = True
    nsteps = 0
    c = 1.0
    sn = 0.0
    d_p = g1_p = g2_p = v_p = Q_p = 0.0
    last_kept = False
    wq0 = 0.25 * dt0 * dt0
    up_lo0 = wq0 * max(qpp_hi, 0.0)
    up_hi0 = wq0 * max(-qpp_lo, 0.0)
    Qb = r0x * r0x + r0y * r0y
    for k in range(K):
        ta_k = k * dt0
        tb_k = ta_k + dt0
        Qa = Qb
        Qb = (r0x + v0x * tb_k) ** 2 + (r0y + (v0y - 0.5 * g * tb_k) * tb_k) ** 2
        # lower bound ||c - peg| - h| > U on the coarse cell?  (squared, no roots)
        ub = U * (1.0 + 1e-12)
        if min(Qa, Qb) - up_lo0 > (h + ub) * (h + ub):
            restart = True
            continue
        if h > ub and max(Qa, Qb) + up_hi0 < (h - ub) * (h - ub):
            restart = True
            continue
        last_kept = k == K - 1
        if restart:
            # exact cos/sin at the start of a run of kept coarse cells
            phi0 = th + w * ta_k
            c = math.cos(phi0)
            sn = math.sin(phi0)
            nsteps = 0
            d_p, g1_p, g2_p, v_p, Q_p = _point(w, r0x, r0y, v0x, v0y, g, sh, ta_k, c, sn)
            U = min(U, d_p + h * 4.0 * _REC_TOL)
            restart = False
        t_prev = ta_k
        evals += m
        if evals > max_evals:
            return np.nan, np.nan
        for jj in range(1, m + 1):
            c, sn = c * cw - sn * sw, sn * cw + c * sw
            nsteps += 1
            t = ta_k + jj * dts
            d_c, g1_c, g2_c, v_c, Q_c = _point(w, r0x, r0y, v0x, v0y, g, sh, t, c, sn)
            # the rotated unit vector has drifted by at most hd from the exact one
            hd = h * (nsteps + 4) * _REC_TOL
            U = min(U, d_c + hd)
            ub = U * (1.0 + 1e-12)
            # lower bound ||c - peg| - h| > U on the cell?  (squared, no roots)
            skip = min(Q_p, Q_c) - up_lo > (h + ub) * (h + ub)
            if not skip and h > ub:
                skip = max(Q_p, Q_c) + up_hi < (h - ub) * (h - ub)
            if not skip:
                # quick test with the flight-wide speed bound: no critical point inside
                qm = max(d_p, d_c) + hd + 0.5 * vmax * dts
                e = (e_v + qm * aw3h) * e8
                errf = hd * (vmax + qm * aw) + 1e-14 * (qm + 1.0) * vmax
                same = (g1_p > 0.0) == (g1_c > 0.0)
                skip = same and min(abs(g1_p), abs(g1_c)) > e + errf
                if not skip:
                    skip = g1_p - g1_c > 4.0 * e + 2.0 * errf  # f' decreasing throughout
            if not skip:
                # error bounds of g1 = q.q' and g2 = |q'|^2 + q.q'' from the drift of the
                # unit vector and double-precision rounding
                vm = math.sqrt(max(v_p, v_c)) + aw * hd
                qm = max(d_p, d_c) + hd + 1.0
                err = hd * (vm + qm * aw) + 1e-14 * qm * vm
                err2 = hd * (2.0 * vm * aw + aw * aw * (h + qm) + g) + 1e-14 * (vm * vm + qm * acc)
                kind = _classify(d_p, d_c, g1_p, g1_c, g2_p, g2_c, vm, dts, aw, g, h, err, err2)
                if kind == 1:
                    best, best_t, U = _refine_min(th, w, r0x, r0y, v0x, v0y, g, sh, t_prev,
                                                  dts, d_p, d_c, g1_p, g1_c, err, best,
                                                  best_t, U)
                elif kind == 2:
                    best, best_t, U, used = _split_cell(th, w, r0x, r0y, v0x, v0y, g, h, sh,
                                                        aw, t_prev, dts, qpp_hi, qpp_lo, best,
                                                        best_t, U, stack,
                                                        max_evals - evals)
                    evals += used
                    if evals > max_evals:
                        return np.nan, np.nan
            t_prev = t
            d_p, g1_p, g2_p, v_p, Q_p = d_c, g1_c, g2_c, v_c, Q_c
    if last_kept:
        phe = th + w * te
        de, _, _, _, _ = _point(w, r0x, r0y, v0x, v0y, g, sh, te, math.cos(phe), math.sin(phe))
        if de < best:
            best = de
            best_t = te
    return best, best_t


@njit(cache=True, nogil=True, fastmath={"contract"})
def _refine_min(th, w, r0x, r0y, v0x, v0y, g, sh, ta, width, da, db, ga, gb, err, best,
                best_t, U):
    """Refine a certified single-minimum cell unless its tangent lower bound exceeds U."""
    fa = da * da
    fb = db * db
    x = min(max((fb - fa - 2.0 * gb * width) / (2.0 * (ga - gb)), 0.0), width)
    flo = fa + 2.0 * ga * x - 2.0 * err * width - 1e-12 * (1.0 + fa)
    ub = U * (1.0 + 1e-12)
    if flo > ub * ub:
        return best, best_t, U
    # start: root of the quadratic model of f'/2 (from the cubic Hermite interpolant)
    mean = 0.5 * (fb - fa) / width
    C = 3.0 * (ga + gb) - 6.0 * mean
    B = gb - ga - C
    disc = max(B * B - 4.0 * C * ga, 0.0)
    den = B + math.sqrt(disc)
    sq = -1.0
    if den != 0.0:
        sq = -2.0 * ga / den
    if not (0.0 < sq < 1.0):
        sq = -ga / (gb - ga)
    t0 = ta + min(max(sq, 0.0), 1.0) * width
    d, t = _halley(th, w, r0x, r0y, v0x, v0y, g, sh, ta, ta + width, t0)
    if d < best:
        best = d
        best_t = t
    return best, best_t, min(U, best)


@njit(cache=True, nogil=True, fastmath={"contract"})
def _split_cell(th, w, r0x, r0y, v0x, v0y, g, h, sh, aw, ta, width, qpp_hi, qpp_lo, best,
                best_t, U, stack, budget):
    """Split an undecided cell in four, recursively, with exact evaluations.

    Returns ``(best, best_t, U, evaluations)``; stops once ``budget`` evaluations are spent
    (the caller then gives up on the state).
    """
    used = 0
    n = 1
    stack[0, 0] = ta
    stack[0, 1] = width
    stack[0, 2] = 0.0
    while n > 0:
        n -= 1
        a = stack[n, 0]
        wd = stack[n, 1]
        depth = stack[n, 2]
        used += 5
        if used > budget:
            return best, best_t, U, used
        if best <= 0.0:  # the end touches the peg: no distance is smaller
            return best, best_t, U, used
        q = 0.25 * wd
        vals = np.empty((5, 5))
        for i in range(5):
            t = a + i * q
            ph = th + w * t
            d, g1, g2, v, Q = _point(w, r0x, r0y, v0x, v0y, g, sh, t, math.cos(ph), math.sin(ph))
            vals[i, 0] = d
            vals[i, 1] = g1
            vals[i, 2] = g2
            vals[i, 3] = v
            vals[i, 4] = Q
            if d < best:
                best = d
                best_t = t
        U = min(U, best)
        for i in range(4):
            da, ga, g2a, va, Qa = vals[i, 0], vals[i, 1], vals[i, 2], vals[i, 3], vals[i, 4]
            db, gb, g2b, vb, Qb = (vals[i + 1, 0], vals[i + 1, 1], vals[i + 1, 2],
                                   vals[i + 1, 3], vals[i + 1, 4])
            # split only what may improve the minimum by more than the cut (CUT_REL,
            # CUT_ABS of catch_numpy): a flat distance would split without end
            ub = U * (1.0 - 1e-12) - 1e-12
            if _annulus_lb(Qa, Qb, qpp_hi, qpp_lo, q, h) > ub:
                continue
            qm = max(da, db) + 1.0
            vm = math.sqrt(max(va, vb)) + 1e-12
            err = 1e-13 * qm * vm
            err2 = 1e-13 * (vm * vm + qm * (g + aw * aw * h))
            t = a + i * q
            kind = _classify(da, db, ga, gb, g2a, g2b, vm, q, aw, g, h, err, err2)
            if kind == 1:
                best, best_t, U = _refine_min(th, w, r0x, r0y, v0x, v0y, g, sh, t, q, da, db,
                                              ga, gb, err, best, best_t, U)
            elif kind == 2:
                if depth >= 24 or n >= _STACK - 1:
                    # a cell ~1e-15 of the flight wide: its ends (evaluated) decide, and a
                    # sign change is refined anyway
                    if ga < 0.0 < gb:
                        best, best_t, U = _refine_min(th, w, r0x, r0y, v0x, v0y, g, sh, t, q,
                                                      da, db, ga, gb, 0.0, best, best_t, U)
                    continue
                # prune with the integrated bound f'/2 >= interpolation - e
                acc = g + h * aw * aw
                v = vm + 0.5 * q * acc
                qmax = max(da, db) + 0.5 * v * q
                e = (3.0 * v * acc + qmax * h * aw * aw * aw) * 0.125 * q * q + err
                flo = max(_integrated_lb(da * da, ga, gb, e, q),
                          _integrated_lb(db * db, -gb, -ga, e, q))
                if flo > ub * ub:
                    continue
                stack[n, 0] = t
                stack[n, 1] = q
                stack[n, 2] = depth + 1.0
                n += 1
    return best, best_t, U, used


@njit(cache=True, nogil=True, fastmath={"contract"})
def catch_many(th, w, h, g, eps, px, py, s, K, phase_step, path_step, max_evals, out_d,
               out_t):
    """:func:`catch_one` over arrays (in place)."""
    stack = np.empty((_STACK, 3))
    for i in range(th.size):
        d, t = catch_one(th[i], w[i], h, g, eps, px, py, s, K, phase_step, path_step, stack,
                         max_evals)
        out_d[i] = d
        out_t[i] = t
