r"""The centre curve of the goal preimage: detach states whose end passes through peg B.

At :math:`\varepsilon = 0` the preimage shrinks to a curve in the detach plane, the states
:math:`(\theta_0, \dot\theta_0)` for which :math:`p(\theta_0, \dot\theta_0, t) = p_B` at
some flight time.  Its points are found exactly by Newton's method on that equation
(:func:`solve_centre_point`), seeded from the local minima of the catch distance along
lines of the window, and traced as polylines by pseudo-arclength continuation
(:func:`centre_curve`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import minimize_scalar

from robustjump.climbing.catch import catch_distance
from robustjump.climbing.flight import end_jacobian, end_position, end_sign
from robustjump.climbing.robot import ClimbingRobot
from robustjump.core import checks
from robustjump.core.checks import interval
from robustjump.errors import ConfigError, UnreachableError

__all__ = [
    "CentrePoint",
    "end_offset",
    "solve_centre_point",
    "line_minima",
    "crossings_on_line",
    "auto_thetadot0",
    "centre_curve",
]

FloatArray = NDArray[np.float64]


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


def end_offset(robot: ClimbingRobot, s: float, th: float, w: float, t: float):
    """Catching end minus the peg, and its partial derivatives in (theta0, thetadot0, t).

    Python floats in and out (the fast path of Newton's method and the continuation).

    Returns
    -------
    fx, fy : float
    jac_theta0, jac_thetadot0, jac_t : (float, float)
    """
    checks.instance(robot, "robot", ClimbingRobot)
    s, th = checks.finite(s, "s"), checks.finite(th, "th")
    w, t = checks.finite(w, "w"), checks.finite(t, "t")
    h, g = 0.5 * robot.length, robot.gravity
    ct, st = math.cos(th), math.sin(th)
    phi = th + w * t
    cp, sp = math.cos(phi), math.sin(phi)
    sh = s * h
    x, y = end_position(ct, st, cp, sp, h, sh, w, g, t)
    jx_th, jy_th, jx_w, jy_w, jx_t, jy_t = end_jacobian(ct, st, cp, sp, h, sh, w, g, t)
    return (x - robot.peg_offset[0], y - robot.peg_offset[1], (jx_th, jy_th), (jx_w, jy_w),
            (jx_t, jy_t))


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
    checks.instance(robot, "robot", ClimbingRobot)
    theta0 = checks.finite(theta0, "theta0")
    thetadot0 = checks.finite(thetadot0, "thetadot0")
    time = checks.finite(time, "time")
    tol = checks.positive(tol, "tol")
    max_iter = checks.integer(max_iter, "max_iter", 0, 10**6)
    if not isinstance(free, str) or free not in ("thetadot0", "theta0"):
        raise ConfigError(f'free must be "thetadot0" or "theta0", got {free!r:.40}')
    s = end_sign(robot, end)
    th, w, t = float(theta0), float(thetadot0), float(time)
    fx, fy, jth, jw, jt = end_offset(robot, s, th, w, t)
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
            f2 = end_offset(robot, s, th_n, w_n, t_n)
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


def line_minima(values: FloatArray, limit: float) -> NDArray[np.int64]:
    """Indices of the local minima (plateaus included once) of a 1-D array below ``limit``."""
    values = checks.array(values, "values", (None,), finite=False)
    limit = checks.finite(limit, "limit")
    v = values
    left = np.empty(v.size, bool)
    right = np.empty(v.size, bool)
    left[0] = True
    right[-1] = True
    left[1:] = v[1:] <= v[:-1]
    right[:-1] = v[:-1] < v[1:]
    return np.flatnonzero(left & right & (v <= limit))


def crossings_on_line(
    robot: ClimbingRobot,
    theta0: float,
    thetadot0_range: tuple[float, float],
    end: int | None,
    samples: int,
) -> tuple[list[CentrePoint], FloatArray, FloatArray, FloatArray]:
    """All points of the epsilon = 0 curve on the line ``theta0 = const`` of the window."""
    checks.instance(robot, "robot", ClimbingRobot)
    theta0 = checks.finite(theta0, "theta0")
    lo, hi = interval(thetadot0_range, "thetadot0_range")
    samples = checks.integer(samples, "samples", 2, 10**7)
    om = np.linspace(lo, hi, samples)
    cd = catch_distance(robot, np.full_like(om, theta0), om, end=end, workers=1)
    found: list[CentrePoint] = []
    for i in line_minima(cd.distance, robot.catch_radius):
        cp = solve_centre_point(robot, theta0, om[i], cd.time[i], end=end)
        if cp is None or not lo <= cp.thetadot0 <= hi:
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
    lo, hi = interval(thetadot0_range, "thetadot0_range")
    theta0, hint = checks.finite(theta0, "theta0"), checks.finite(hint, "hint")
    found, om, dist, _ = crossings_on_line(robot, theta0, (lo, hi), end, samples)
    if found:
        return min(found, key=lambda cp: abs(cp.thetadot0 - hint)).thetadot0
    cand = line_minima(dist, robot.catch_radius)
    if cand.size == 0:
        i = int(np.argmin(dist))
        raise UnreachableError(
            f"no detach rate in thetadot0 = [{lo}, {hi}] rad/s at theta0 = {theta0} rad "
            f"reaches peg B: the closest approach is {dist[i]:.4g} m at thetadot0 = "
            f"{om[i]:.4f} rad/s, above catch_radius = {robot.catch_radius} m"
        )
    i = int(cand[np.argmin(np.abs(om[cand] - hint))])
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
    prev_tangent = None
    h = step
    for _ in range(max_points):
        fx, fy, jth, jw, jt = end_offset(robot, s, *z)
        J = np.array([[jth[0], jw[0], jt[0]], [jth[1], jw[1], jt[1]]])
        tangent = np.cross(J[0], J[1])
        # measure the step in scaled plot coordinates (t does not count)
        norm = math.hypot(tangent[0] / sth, tangent[1] / sw)
        if norm == 0.0 or not math.isfinite(norm):
            break
        tangent /= norm
        if prev_tangent is None:
            tangent *= direction
        elif tangent @ prev_tangent < 0:
            tangent = -tangent
        ok = False
        while h >= step * 1e-4:
            zp = z + h * tangent
            zc = zp.copy()
            for _ in range(8):
                fx, fy, jth, jw, jt = end_offset(robot, s, *zc)
                A = np.array(
                    [[jth[0], jw[0], jt[0]], [jth[1], jw[1], jt[1]], list(tangent)]
                )
                rhs = -np.array([fx, fy, tangent @ (zc - zp)])
                try:
                    dz = np.linalg.solve(A, rhs)
                except np.linalg.LinAlgError:
                    break
                zc = zc + dz
                if math.hypot(fx, fy) < 1e-12 and np.max(np.abs(dz)) < 1e-12:
                    break
            f = end_offset(robot, s, *zc)
            moved = math.hypot((zc[0] - z[0]) / sth, (zc[1] - z[1]) / sw)
            if math.hypot(f[0], f[1]) < 1e-10 and moved < 2.0 * h:
                ok = True
                break
            h *= 0.5
        if not ok:
            break
        z = zc
        prev_tangent = tangent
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
    win = (interval(theta0_range, "theta0_range"), interval(thetadot0_range,
                                                                    "thetadot0_range"))
    s = end_sign(robot, end)
    scale = (win[0][1] - win[0][0], win[1][1] - win[1][0])
    seeds: list[tuple[float, float, float]] = []
    for th in np.linspace(win[0][0], win[0][1], lines + 2)[1:-1]:
        found, *_ = crossings_on_line(robot, float(th), win[1], end, samples)
        seeds.extend((cp.theta0, cp.thetadot0, cp.time) for cp in found)
    th_line = np.linspace(win[0][0], win[0][1], samples)
    for om in np.linspace(win[1][0], win[1][1], lines + 2)[1:-1]:
        cd = catch_distance(robot, th_line, np.full_like(th_line, om), end=end, workers=1)
        for i in line_minima(cd.distance, robot.catch_radius):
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
