r"""The climbing robot's free flight in closed form: the one copy of its kinematics.

After letting go of peg A at :math:`(\theta_0, \dot\theta_0)` the centre of mass follows
a parabola and the link spins at the constant rate :math:`\dot\theta_0` (see
:mod:`robustjump.climbing.robot` for the derivation):

.. math::

   c(t) = h\,u(\theta_0) + h\dot\theta_0 t\,u^\perp(\theta_0) - \tfrac12 g t^2 e_y,
   \qquad p(t) = c(t) + s h\,u(\theta_0 + \dot\theta_0 t),

with :math:`h = L/2`, :math:`u(\phi) = (\cos\phi, \sin\phi)`,
:math:`u^\perp(\phi) = (-\sin\phi, \cos\phi)` and :math:`s = +1` for end 2, :math:`-1` for
end 1.

Every function of the first part is plain arithmetic on its arguments, with the cosines and sines
passed in: the same source runs on Python floats, on numpy arrays (of any float dtype:
float32 arrays with float32 scalars stay float32) and, compiled by numba, inside the
catch-distance kernel (:mod:`robustjump.climbing.catch_kernel`).  Callers supply
``math.cos``/``np.cos`` values as suits them.  (The compiled kernel's disk cache does not
see edits of this file: touch ``catch_kernel.py`` after changing a closed form.)

:func:`catch_time_bound` (numpy, interval arithmetic) bounds the times at which an end can
be near the peg over a box of states.
"""

from __future__ import annotations

from typing import Any, Protocol, cast

import numpy as np

from robustjump.core import checks
from robustjump.errors import ConfigError

__all__ = [
    "JumpModel",
    "jump_model",
    "end_sign",
    "detach_motion",
    "end_terms",
    "end_higher_derivatives",
    "end_position",
    "end_jacobian",
    "flight_end_discriminant",
    "half_second_derivative",
    "catch_time_bound",
]

# The functions take and return floats or arrays alike; ``Any`` keeps mypy out of the way
# of that duality.
Num = Any

#: What :func:`jump_model` asks of a model (the attributes of :class:`JumpModel`).
JUMP_MODEL_ATTRS = ("length", "gravity", "catch_radius", "peg_offset", "catch_end")


class JumpModel(Protocol):
    """What the flight computations need of a robot and its jump.

    :class:`robustjump.climbing.robot.ClimbingRobot` is one.
    """

    @property
    def length(self) -> float: ...

    @property
    def gravity(self) -> float: ...

    @property
    def catch_radius(self) -> float: ...

    @property
    def peg_offset(self) -> tuple[float, float]: ...

    @property
    def catch_end(self) -> int: ...


def jump_model(value: Any, name: str = "model") -> JumpModel:
    """``value`` if it has the attributes of a :class:`JumpModel`, else a ConfigError naming
    ``name``."""
    return cast(JumpModel, checks.protocol(
        value, name, "a JumpModel (e.g. a ClimbingRobot)", JUMP_MODEL_ATTRS))


def end_sign(model: JumpModel, end: int | None = None) -> float:
    """:math:`s`: ``+1.0`` for end 2, ``-1.0`` for end 1 (``end`` defaults to the catching end).

    Raises
    ------
    ConfigError
        If ``model`` is not a :class:`JumpModel` or ``end`` is not 1 or 2.
    """
    e = jump_model(model).catch_end if end is None else end
    if isinstance(e, (bool, np.bool_)) or not isinstance(e, (int, np.integer)) or e not in (1, 2):
        raise ConfigError(f"end must be 1 or 2, got {e!r:.40}")
    return 1.0 if e == 2 else -1.0


@checks.real_arguments
def detach_motion(ct: Num, st: Num, w: Num, h: Num) -> tuple[Num, Num, Num, Num]:
    r"""Centre of mass at detach and its velocity: :math:`h u(\theta_0)`, :math:`h\dot\theta_0
    u^\perp(\theta_0)`.

    Parameters
    ----------
    ct, st : float or ndarray
        :math:`\cos\theta_0`, :math:`\sin\theta_0`.
    w : float or ndarray
        :math:`\dot\theta_0`, rad/s.
    h : float
        Half the link length, m.

    Returns
    -------
    cx, cy, vx, vy
    """
    return h * ct, h * st, -h * w * st, h * w * ct


@checks.real_arguments
def end_terms(
    r0x: Num, r0y: Num, v0x: Num, v0y: Num, w: Num, g: Num, ux: Num, uy: Num, t: Num
) -> tuple[Num, Num, Num, Num, Num, Num]:
    r"""Centre of mass, end and end velocity at flight time ``t``, relative to a point.

    Parameters
    ----------
    r0x, r0y : float or ndarray
        Centre of mass at detach minus the reference point (e.g. peg B), m.
    v0x, v0y : float or ndarray
        Velocity of the centre of mass at detach, m/s.
    w : float or ndarray
        Spin rate :math:`\dot\theta_0`, rad/s.
    g : float
        Gravity, m/s^2.
    ux, uy : float or ndarray
        :math:`s h u(\phi)` at :math:`\phi = \theta_0 + \dot\theta_0 t`.
    t : float or ndarray
        Flight time, s.

    Returns
    -------
    rx, ry : centre of mass minus the point, :math:`r(t)`
    qx, qy : end minus the point, :math:`q(t) = r(t) + s h u(\phi)`
    dqx, dqy : :math:`q'(t)`
    """
    rx = r0x + v0x * t
    ry = r0y + (v0y - 0.5 * g * t) * t
    qx = rx + ux
    qy = ry + uy
    dqx = v0x - w * uy
    dqy = v0y - g * t + w * ux
    return rx, ry, qx, qy, dqx, dqy


@checks.real_arguments
def end_higher_derivatives(
    w: Num, g: Num, ux: Num, uy: Num
) -> tuple[Num, Num, Num, Num]:
    r""":math:`q''` and :math:`q'''` of the end (``ux, uy`` = :math:`s h u(\phi)`).

    Returns
    -------
    ddqx, ddqy, d3qx, d3qy
    """
    w2 = w * w
    w3 = w2 * w
    return -w2 * ux, -g - w2 * uy, w3 * uy, -w3 * ux


@checks.real_arguments
def half_second_derivative(
    qx: Num, qy: Num, dqx: Num, dqy: Num, w: Num, g: Num, ux: Num, uy: Num
) -> tuple[Num, Num]:
    r""":math:`|q'|^2` and :math:`f''/2 = |q'|^2 + q\cdot q''` of :math:`f = |q|^2`.

    Returns
    -------
    v2, g2
    """
    v2 = dqx * dqx + dqy * dqy
    return v2, v2 - w * w * (qx * ux + qy * uy) - g * qy


@checks.real_arguments
def end_position(
    ct: Num, st: Num, cp: Num, sp: Num, h: Num, sh: Num, w: Num, g: Num, t: Num
) -> tuple[Num, Num]:
    r"""The end at flight time ``t``, relative to peg A: :math:`c(t) + s h u(\phi)`.

    Parameters
    ----------
    ct, st : float or ndarray
        :math:`\cos\theta_0`, :math:`\sin\theta_0`.
    cp, sp : float or ndarray
        :math:`\cos\phi`, :math:`\sin\phi` at :math:`\phi = \theta_0 + \dot\theta_0 t`.
    h : float
        Half the link length, m.
    sh : float
        :math:`s h` (0 gives the centre of mass).
    w, g, t
        Spin rate (rad/s), gravity (m/s^2), flight time (s).

    Returns
    -------
    x, y
    """
    x = h * ct - h * w * t * st + sh * cp
    y = h * st + h * w * t * ct - 0.5 * g * t * t + sh * sp
    return x, y


@checks.real_arguments
def end_jacobian(
    ct: Num, st: Num, cp: Num, sp: Num, h: Num, sh: Num, w: Num, g: Num, t: Num
) -> tuple[Num, Num, Num, Num, Num, Num]:
    r"""Partial derivatives of the end position in :math:`(\theta_0, \dot\theta_0, t)`.

    Arguments as :func:`end_position`.

    Returns
    -------
    dx_th, dy_th, dx_w, dy_w, dx_t, dy_t
    """
    dx_th = -h * st - h * w * t * ct - sh * sp
    dy_th = h * ct - h * w * t * st + sh * cp
    dx_w = -h * t * st - sh * t * sp
    dy_w = h * t * ct + sh * t * cp
    dx_t = -h * w * st - sh * w * sp
    dy_t = h * w * ct - g * t + sh * w * cp
    return dx_th, dy_th, dx_w, dy_w, dx_t, dy_t


@checks.real_arguments
def flight_end_discriminant(r0y: Num, v0y: Num, h: Num, g: Num, eps: Num) -> Num:
    r"""Discriminant of :math:`r_y(t) = -(h + \varepsilon)`; the flight ends at its root.

    The flight end is :math:`t_\mathrm{end} = \max(0, (v_{0y} + \sqrt{D}) / g)` for
    :math:`D \ge 0` and 0 otherwise (the centre of mass never rises to the level from
    which an end could still reach the peg).
    """
    return v0y * v0y + 2.0 * g * (r0y + h + eps)


# --------------------------------------------------------------------------- interval bounds
def _interval_sin_max(lo: Num, hi: Num) -> Num:
    """Largest :math:`\\sin` over ``[lo, hi]`` (arrays)."""
    peak = np.floor((hi - 0.5 * np.pi) / (2 * np.pi)) >= np.ceil((lo - 0.5 * np.pi) / (2 * np.pi))
    return np.where(peak, 1.0, np.maximum(np.sin(lo), np.sin(hi)))


def _interval_cos(lo: Num, hi: Num) -> tuple[Num, Num]:
    """Smallest and largest :math:`\\cos` over ``[lo, hi]`` (arrays)."""
    top = np.floor(hi / (2 * np.pi)) >= np.ceil(lo / (2 * np.pi))
    bottom = np.floor((hi - np.pi) / (2 * np.pi)) >= np.ceil((lo - np.pi) / (2 * np.pi))
    c_lo, c_hi = np.cos(lo), np.cos(hi)
    cmax = np.where(top, 1.0, np.maximum(c_lo, c_hi))
    cmin = np.where(bottom, -1.0, np.minimum(c_lo, c_hi))
    return cmin, cmax


def catch_time_bound(
    model: JumpModel,
    theta_lo: Num,
    theta_hi: Num,
    thetadot_lo: Num,
    thetadot_hi: Num,
    radius: float | None = None,
) -> Num:
    r"""Upper bound on the flight times at which any state of a box comes within ``radius``.

    An end within ``radius`` of peg B needs the centre of mass within ``L/2 + radius`` of
    it, so at least as high as ``peg_y - L/2 - radius``; the height :math:`\tfrac L2
    \sin\theta_0 + \tfrac L2\dot\theta_0\cos\theta_0\, t - \tfrac12 g t^2` is bounded above
    by interval arithmetic over the box.

    Parameters
    ----------
    model : JumpModel
    theta_lo, theta_hi, thetadot_lo, thetadot_hi : array_like
        The boxes (broadcast together).
    radius : float, optional
        Distance from the peg, m (default ``model.catch_radius``).

    Returns
    -------
    ndarray
        The bound, s; ``-inf`` where no state of the box comes that close at any
        time ``t >= 0``.
    """
    jump_model(model)
    tl, th, ol, oh = checks.broadcast(
        "theta_lo, theta_hi, thetadot_lo and thetadot_hi",
        *(checks.array(v, n, finite=False) for v, n in (
            (theta_lo, "theta_lo"), (theta_hi, "theta_hi"), (thetadot_lo, "thetadot_lo"),
            (thetadot_hi, "thetadot_hi"))))
    half = 0.5 * model.length
    g = model.gravity
    eps = model.catch_radius if radius is None else checks.finite(radius, "radius")
    a = half * _interval_sin_max(tl, th)
    cmin, cmax = _interval_cos(tl, th)
    b = half * np.maximum.reduce([ol * cmin, ol * cmax, oh * cmin, oh * cmax])
    floor_y = model.peg_offset[1] - half - eps
    disc = b * b + 2.0 * g * (a - floor_y)
    with np.errstate(invalid="ignore"):
        root = (b + np.sqrt(np.maximum(disc, 0.0))) / g
    return np.where((disc >= 0.0) & (root >= 0.0), root, -np.inf)
