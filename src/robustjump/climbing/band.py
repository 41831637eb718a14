r"""The climber's goal preimage near a detach state: the band and its local constraints.

The goal preimage of one jump is a thin curved band in the ``(theta, thetadot)`` plane.
Near the band the catch distance is ``d = |s|`` with the *signed offset*

.. math::

   s(x) = (p(x, t^*) - p_B) \cdot n,

``p`` the catching end at the catch time ``t^*`` and ``n`` the unit left normal of its
path there.  ``s`` is smooth across the centre curve, with gradient ``n . dp/dx`` at
``t^*`` (the dependence through ``t^*`` and ``n`` drops out at the minimum), and the band is
``-eps <= s <= eps``.  The two boundary curves ``s = +eps`` and ``s = -eps`` are found along
the gradient by Newton steps with the exact catch distance
(:func:`robustjump.climbing.catch.catch_distance`); their tangent lines there are the
local constraints the sequential convex programme of :mod:`robustjump.core.scp` uses
(:func:`goal_constraints`, the climber's
:meth:`~robustjump.core.maneuver.Maneuver.goal_constraints`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robustjump.climbing.catch import catch_distance
from robustjump.climbing.flight import end_jacobian, end_position, end_sign, jump_model
from robustjump.core import checks
from robustjump.errors import DimensionError

if TYPE_CHECKING:  # pragma: no cover
    from robustjump.climbing.robot import ClimbingRobot

__all__ = [
    "flight_jet",
    "signed_offset",
    "boundary_points",
    "goal_constraints",
]

FloatArray = NDArray[np.float64]


def _states(x: ArrayLike, name: str) -> FloatArray:
    """Finite detach states, shape (..., 2)."""
    arr = checks.array(x, name)
    if arr.ndim == 0 or arr.shape[-1] != 2:
        raise DimensionError(f"{name} must have shape (..., 2) (theta0, thetadot0), got "
                             f"{arr.shape}")
    return arr


def flight_jet(
    robot: ClimbingRobot, th: FloatArray, om: FloatArray, t: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """The catching end in flight and its derivatives (:mod:`robustjump.climbing.flight`).

    Parameters
    ----------
    robot : ClimbingRobot
    th, om : ndarray, shape (k,)
        Detach states.
    t : ndarray, shape (k,)
        Flight times, s.

    Returns
    -------
    p, dp_dtheta0, dp_dthetadot0, dp_dt : ndarray, shape (k, 2)
        Position of the catching end, its derivatives with respect to the detach angle and
        rate, and its velocity, at flight time ``t``.
    """
    jump_model(robot, "robot")
    th, om, t = checks.broadcast("th, om and t", *(checks.array(v, n, finite=False) for v, n in (
        (th, "th"), (om, "om"), (t, "t"))))
    h = 0.5 * robot.length
    sh = h * end_sign(robot)
    phi = th + om * t
    c0, s0 = np.cos(th), np.sin(th)
    c1, s1 = np.cos(phi), np.sin(phi)
    g = robot.gravity
    px, py = end_position(c0, s0, c1, s1, h, sh, om, g, t)
    jx_th, jy_th, jx_w, jy_w, jx_t, jy_t = end_jacobian(c0, s0, c1, s1, h, sh, om, g, t)
    return (np.stack([px, py], -1), np.stack([jx_th, jy_th], -1), np.stack([jx_w, jy_w], -1),
            np.stack([jx_t, jy_t], -1))


def signed_offset(robot: ClimbingRobot, x: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Catch distance, signed offset and its gradient at detach states.

    The signed offset is ``s = sign((p - p_B) . n) * d``, with ``d`` the exact catch distance,
    ``p`` the catching end at the catch time and ``n`` the unit left normal of its velocity
    there.  At an interior minimum ``p - p_B`` is parallel to ``n``, so ``s`` is smooth
    across the centre curve and the preimage is ``-eps <= s <= eps``.

    Parameters
    ----------
    robot : ClimbingRobot
    x : array_like, shape (k, 2)
        Detach states.

    Returns
    -------
    d : ndarray, shape (k,)
        Catch distance, m.
    s : ndarray, shape (k,)
        Signed offset, m.
    grad : ndarray, shape (k, 2)
        ``ds/dx = n . dp/dx`` at the catch time.
    """
    x = _states(x, "x").reshape(-1, 2)
    cd = catch_distance(robot, x[:, 0], x[:, 1])
    d = np.asarray(cd.distance, float)
    t = np.asarray(cd.time, float)
    p, dth, dom, vel = flight_jet(robot, x[:, 0], x[:, 1], t)
    speed = np.maximum(np.hypot(vel[:, 0], vel[:, 1]), 1e-300)
    n = np.stack([-vel[:, 1], vel[:, 0]], -1) / speed[:, None]
    r = p - np.asarray(robot.peg_offset, float)
    s = np.where(np.einsum("ij,ij->i", r, n) >= 0.0, d, -d)
    grad = np.stack([np.einsum("ij,ij->i", n, dth), np.einsum("ij,ij->i", n, dom)], -1)
    return d, s, grad


def boundary_points(
    robot: ClimbingRobot, x: FloatArray, s: FloatArray, grad: FloatArray, iters: int = 3,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Points on the two boundaries ``s = +eps`` and ``s = -eps`` along the gradient from ``x``.

    Newton steps on ``alpha`` in ``x + alpha grad / |grad|^2`` with the exact catch distance
    (both boundaries in one vectorised call per step); where they do not converge, the
    first-order point and the gradient at ``x`` are used.

    Parameters
    ----------
    robot : ClimbingRobot
    x : ndarray, shape (k, 2)
        States.
    s, grad : ndarray, shapes (k,) and (k, 2)
        Their signed offsets and gradients (:func:`signed_offset`).
    iters : int
        Newton steps at most.

    Returns
    -------
    b_up, n_up, b_lo, n_lo : ndarray, shape (k, 2)
        Boundary points and the gradients of ``s`` there.
    """
    eps = jump_model(robot, "robot").catch_radius
    x = _states(x, "x")
    n = x.shape[0]
    if x.ndim != 2:
        raise DimensionError(f"x must have shape (n, 2), got {x.shape}")
    s = checks.array(s, "s", (n,))
    grad = checks.array(grad, "grad", (n, 2))
    iters = checks.integer(iters, "iters", 1, 100)
    xx = np.concatenate([x, x])
    gg = np.concatenate([grad, grad])
    target = np.concatenate([np.full(n, eps), np.full(n, -eps)])
    g2 = np.maximum(np.einsum("ij,ij->i", gg, gg), 1e-300)
    v = gg / g2[:, None]
    alpha = target - np.concatenate([s, s])
    ok = np.zeros(2 * n, dtype=bool)
    nb = gg.copy()
    for _ in range(iters):
        pts = xx + alpha[:, None] * v
        _, sb, gb = signed_offset(robot, pts)
        slope = np.einsum("ij,ij->i", gb, v)
        err = target - sb
        nb = gb
        good = slope > 0.2
        ok = good & (np.abs(err) < 1e-7)
        alpha = np.where(good, alpha + err / np.where(good, slope, 1.0), alpha)
        if ok.all():
            break
    pts = xx + alpha[:, None] * v
    if not ok.all():
        bad = ~ok
        pts[bad] = xx[bad] + (target - np.concatenate([s, s]))[bad, None] * v[bad]
        nb = np.where(bad[:, None], gg, nb)
    return pts[:n], nb[:n], pts[n:], nb[n:]


def goal_constraints(robot: ClimbingRobot, x: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Two local linear constraints whose conjunction is the band near each state.

    For each state ``x`` the tangent lines of the band's boundaries ``s = +eps`` and
    ``s = -eps`` at the points :func:`boundary_points` finds: ``n_up . (y - b_up) <= 0``
    and ``-n_lo . (y - b_lo) <= 0`` (in metres of signed offset, the units of the goal
    margin).

    Parameters
    ----------
    robot : ClimbingRobot
    x : array_like, shape (..., 2)
        States.

    Returns
    -------
    values : ndarray, shape (..., 2)
        The two linear models at ``x``: ``n_up . (x - b_up)`` and ``-n_lo . (x - b_lo)``.
    gradients : ndarray, shape (..., 2, 2)
        Their gradients ``n_up`` and ``-n_lo`` (rows).
    """
    x = _states(x, "x")
    lead = x.shape[:-1]
    flat = x.reshape(-1, 2)
    _, s, grad = signed_offset(robot, flat)
    b_up, n_up, b_lo, n_lo = boundary_points(robot, flat, s, grad)
    values = np.stack(
        [np.einsum("ij,ij->i", n_up, flat - b_up), -np.einsum("ij,ij->i", n_lo, flat - b_lo)], -1
    )
    gradients = np.stack([n_up, -n_lo], axis=-2)
    return values.reshape(lead + (2,)), gradients.reshape(lead + (2, 2))
