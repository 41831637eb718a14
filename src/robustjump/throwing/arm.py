r"""A planar two-link arm that throws a ball: the second implementation of the Maneuver contract.

Conventions
-----------
The arm moves in a vertical plane; the shoulder is the origin, :math:`y` points up.
:math:`q_1` is the angle of link 1 from the horizontal, :math:`q_2` that of link 2
relative to link 1, so :math:`(q_1, q_2) = (-\pi/2, 0)` hangs straight down.  The state is
:math:`x = (q_1, q_2, \dot q_1, \dot q_2)`, the inputs are the joint torques
:math:`(\tau_1, \tau_2)`, each bounded by its limit.  The links are uniform rods of lengths
:math:`l_1, l_2` and masses :math:`m_1, m_2`; a ball of mass :math:`m_b` sits in the
gripper at the tip.  The joint angles are not wrapped (``angle_coordinates`` is empty): a
throw is a continuous motion and its states are compared as they are.

Dynamics (derived here).  Link 2 and the ball form one body of mass
:math:`M_2 = m_2 + m_b` whose first moment about the elbow is
:math:`b = m_2 l_2/2 + m_b l_2` and whose inertia about the elbow is
:math:`I_2 = m_2 l_2^2/3 + m_b l_2^2`; link 1 has inertia :math:`I_1 = m_1 l_1^2/3` about
the shoulder.  With :math:`a = l_1 b`, the Lagrangian gives
:math:`M(q)\ddot q + c(q, \dot q) + G(q) = \tau` with

.. math::

   M = \begin{pmatrix} I_1 + I_2 + M_2 l_1^2 + 2a\cos q_2 & I_2 + a\cos q_2 \\
                       I_2 + a\cos q_2 & I_2 \end{pmatrix},\quad
   c = a\sin q_2 \begin{pmatrix} -2\dot q_1\dot q_2 - \dot q_2^2 \\ \dot q_1^2 \end{pmatrix},
   \quad
   G = g\begin{pmatrix} l_1(m_1/2 + M_2)\cos q_1 + b\cos(q_1+q_2) \\ b\cos(q_1+q_2)
   \end{pmatrix}.

Release.  The ball leaves the tip :math:`p = (l_1 c_1 + l_2 c_{12}, l_1 s_1 + l_2 s_{12})`
with the tip's velocity :math:`v = J(q)\dot q` and flies ballistically.  It crosses the
basket plane :math:`y = y_T` going down at

.. math::

   t^* = \frac{v_y + \sqrt{v_y^2 + 2g(p_y - y_T)}}{g}, \qquad
   x_{cross} = p_x + v_x t^*,

and the goal margin is :math:`m = |x_{cross} - x_T| - w`.  The descending crossing exists
exactly when the apex height :math:`y_{apex} = p_y + \max(v_y, 0)^2/(2g)` is at least
:math:`y_T`.  When it is not (:math:`h = y_{apex} - y_T < 0`) the margin is
:math:`\max(|x_{apex} - x_T| - w, 0) - h > 0` with :math:`x_{apex} = p_x + v_x\max(v_y,
0)/g`: the height by which the ball misses the plane plus the horizontal miss at the
apex.  It is finite, positive and continuous where it meets the crossing branch at
:math:`h = 0` (both equal :math:`|x_{apex} - x_T| - w` there) except where a grazing apex
lands inside the basket; the sign changes only on the true boundary of the goal preimage,
so bisection on the margin finds that boundary.

Certified bounds over boxes of states use interval arithmetic
(:mod:`robustjump.throwing.interval`): the tip's position and velocity by their natural
extension, the crossing time by its monotonicity in :math:`p_y` and :math:`v_y`, and
:math:`x_{cross}` as the intersection of its natural extension with its mean-value form
(the gradient bounded over the box).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robustjump.core import checks
from robustjump.errors import ConfigError, DimensionError
from robustjump.throwing.interval import Interval, icos, isin, isqrt, isquare, widen
from robustjump.throwing.scenario import ThrowScenario, check_arm_ranges

__all__ = ["ThrowingArm", "ReleaseFlight"]

FloatArray = NDArray[np.float64]


def _real(value: ArrayLike, width: int, name: str) -> FloatArray:
    """``value`` as a real float array of shape ``(..., width)``, or a DimensionError."""
    if isinstance(value, (str, bytes)) or checks.is_complex(value):
        raise DimensionError(f"{name} must be a real array of shape (..., {width})")
    try:
        out = np.asarray(value, float)
    except (TypeError, ValueError):
        raise DimensionError(f"{name} must be a real array of shape (..., {width})") from None
    if out.shape[-1:] != (width,):
        raise DimensionError(f"{name} must have shape (..., {width}), got {out.shape}")
    return out


def _lead(x: FloatArray, u: FloatArray) -> None:
    try:
        np.broadcast_shapes(x.shape[:-1], u.shape[:-1])
    except ValueError:
        raise DimensionError(f"x and u must broadcast, got shapes {x.shape} and {u.shape}"
                             ) from None


#: Smallest square root used in the margin's gradient (a grazing crossing), m/s.
_SQRT_FLOOR = 1e-9


@dataclass(frozen=True)
class ReleaseFlight:
    """The ball's flight after a release, per state (arrays of the states' leading shape).

    Attributes
    ----------
    x_cross : ndarray
        Where the ball crosses ``y = y_T`` going down, m (the apex's ``x`` when it never
        does).
    t_cross : ndarray
        When, s after the release (the apex time when it never does).
    apex_clearance : ndarray
        :math:`h = y_{apex} - y_T`, m; ``< 0`` when the ball never comes down to the plane.
    """

    x_cross: FloatArray
    t_cross: FloatArray
    apex_clearance: FloatArray

    @property
    def reaches(self) -> NDArray[np.bool_]:
        """Whether the ball crosses the basket plane going down."""
        return np.asarray(self.apex_clearance >= 0.0)


@dataclass(frozen=True, eq=False)
class ThrowingArm:
    """Planar RR arm with a ball at the tip (module notes).

    It implements :class:`~robustjump.core.maneuver.Maneuver`.

    Parameters
    ----------
    link_lengths, link_masses : tuple of float
        :math:`(l_1, l_2)` m and :math:`(m_1, m_2)` kg.
    ball_mass : float
        kg.
    torque_limits : tuple of float
        :math:`|\\tau_i| \\le` limit, N m.
    gravity : float
        m/s^2.
    target : tuple of float
        Basket centre :math:`(x_T, y_T)`, m.
    half_width : float
        Basket half-width :math:`w`, m.
    """

    link_lengths: tuple[float, float] = (0.5, 0.5)
    link_masses: tuple[float, float] = (2.0, 1.0)
    ball_mass: float = 0.1
    torque_limits: tuple[float, float] = (40.0, 20.0)
    gravity: float = 9.81
    target: tuple[float, float] = (2.5, 0.0)
    half_width: float = 0.05

    state_dim = 4
    input_dim = 2
    angle_coordinates: tuple[int, ...] = ()
    state_names = ("q1", "q2", "q1dot", "q2dot")
    input_names = ("tau1", "tau2")
    state_units = ("rad", "rad", "rad/s", "rad/s")
    input_units = ("N m", "N m")

    def __post_init__(self) -> None:
        put = object.__setattr__
        for name in ("link_lengths", "link_masses", "torque_limits"):
            vals = checks.vector(getattr(self, name), name, 2)
            if min(vals) <= 0:
                raise ConfigError(f"{name} must be > 0, got {list(vals)}")
            put(self, name, vals)
        put(self, "ball_mass", checks.non_negative(self.ball_mass, "ball_mass"))
        check_arm_ranges(self, "")
        put(self, "gravity", checks.positive(self.gravity, "gravity"))
        put(self, "target", checks.vector(self.target, "target", 2))
        put(self, "half_width", checks.positive(self.half_width, "half_width"))

    @classmethod
    def from_scenario(cls, scenario: ThrowScenario) -> ThrowingArm:
        """The arm and basket of a :class:`~robustjump.throwing.scenario.ThrowScenario`."""
        if not hasattr(scenario, "arm") or not hasattr(scenario, "target"):
            raise ConfigError(f"scenario must be a ThrowScenario, got {type(scenario).__name__}")
        a, t = scenario.arm, scenario.target
        return cls(link_lengths=a.link_lengths, link_masses=a.link_masses,
                   ball_mass=a.ball_mass, torque_limits=a.torque_limits, gravity=a.gravity,
                   target=(t.x, t.y), half_width=t.half_width)

    # ------------------------------------------------------------------ parameters
    @property
    def reach(self) -> float:
        """:math:`l_1 + l_2`, m."""
        return self.link_lengths[0] + self.link_lengths[1]

    @property
    def parameters(self) -> dict[str, float]:
        """Lumped constants of the equations of motion (module notes)."""
        l1, l2 = self.link_lengths
        m1, m2 = self.link_masses
        mb, g = self.ball_mass, self.gravity
        b = m2 * l2 / 2 + mb * l2
        return {
            "I1": m1 * l1**2 / 3, "I2": m2 * l2**2 / 3 + mb * l2**2, "M2": m2 + mb,
            "a": l1 * b, "k1": g * l1 * (m1 / 2 + m2 + mb), "k2": g * b,
        }

    @property
    def input_lower(self) -> FloatArray:
        """``-torque_limits``."""
        return -np.asarray(self.torque_limits, float)

    @property
    def input_upper(self) -> FloatArray:
        """``torque_limits``."""
        return np.asarray(self.torque_limits, float)

    # ------------------------------------------------------------------ dynamics
    def mass_matrix(self, q2: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Entries ``(M11, M12, M22)`` of the mass matrix at elbow angle(s) ``q2``."""
        p = self.parameters
        c2 = np.cos(np.asarray(q2, float))
        l1 = self.link_lengths[0]
        m11 = p["I1"] + p["I2"] + p["M2"] * l1**2 + 2 * p["a"] * c2
        m12 = p["I2"] + p["a"] * c2
        return m11, m12, np.full_like(c2, p["I2"])

    def bias(self, x: ArrayLike) -> FloatArray:
        """Coriolis, centrifugal and gravity torques :math:`c + G`, shape ``(..., 2)``."""
        x = np.asarray(x, float)
        q1, q2, w1, w2 = (x[..., i] for i in range(4))
        p = self.parameters
        s2 = np.sin(q2)
        c12 = np.cos(q1 + q2)
        b1 = -p["a"] * s2 * (2 * w1 * w2 + w2**2) + p["k1"] * np.cos(q1) + p["k2"] * c12
        b2 = p["a"] * s2 * w1**2 + p["k2"] * c12
        return np.stack([b1, b2], axis=-1)

    def accelerations(self, x: ArrayLike, u: ArrayLike) -> FloatArray:
        r""":math:`\ddot q = M^{-1}(\tau - c - G)`, shape ``(..., 2)``."""
        x = np.asarray(x, float)
        r = np.asarray(u, float) - self.bias(x)
        m11, m12, m22 = self.mass_matrix(x[..., 1])
        det = m11 * m22 - m12**2
        a1 = (m22 * r[..., 0] - m12 * r[..., 1]) / det
        a2 = (m11 * r[..., 1] - m12 * r[..., 0]) / det
        return np.stack([a1, a2], axis=-1)

    def inverse_dynamics(self, x: ArrayLike, qdd: ArrayLike) -> FloatArray:
        r"""Torques :math:`M\ddot q + c + G` that produce accelerations ``qdd`` at ``x``."""
        x = np.asarray(x, float)
        a = np.asarray(qdd, float)
        m11, m12, m22 = self.mass_matrix(x[..., 1])
        t1 = m11 * a[..., 0] + m12 * a[..., 1]
        t2 = m12 * a[..., 0] + m22 * a[..., 1]
        return np.stack([t1, t2], axis=-1) + self.bias(x)

    def dynamics(self, x: ArrayLike, u: ArrayLike) -> FloatArray:
        """:math:`\\dot x = (\\dot q, M^{-1}(\\tau - c - G))`, shape ``(..., 4)``."""
        x, u = _real(x, 4, "x"), _real(u, 2, "u")
        _lead(x, u)
        acc = self.accelerations(x, u)
        rates = np.broadcast_to(x[..., 2:4], acc.shape)
        return np.concatenate([rates, acc], axis=-1)

    def jacobians(self, x: ArrayLike, u: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Exact :math:`\\partial f/\\partial x` ``(..., 4, 4)`` and :math:`\\partial f/\\partial
        u` ``(..., 4, 2)``."""
        x, u = _real(x, 4, "x"), _real(u, 2, "u")
        _lead(x, u)
        x, _ = np.broadcast_arrays(x, np.concatenate([u, u], axis=-1))
        q1, q2, w1, w2 = (x[..., i] for i in range(4))
        p = self.parameters
        a, k1, k2 = p["a"], p["k1"], p["k2"]
        s2, c2 = np.sin(q2), np.cos(q2)
        s1, s12 = np.sin(q1), np.sin(q1 + q2)
        acc = self.accelerations(x, u)
        m11, m12, m22 = self.mass_matrix(q2)
        det = m11 * m22 - m12**2
        inv = np.stack([np.stack([m22, -m12], -1), np.stack([-m12, m11], -1)], -2) / det[
            ..., None, None]
        # derivative of the bias (4 columns: q1, q2, w1, w2) and of M(q2) q'' (q2 column)
        db = np.zeros(x.shape[:-1] + (2, 4))
        db[..., 0, 0] = -k1 * s1 - k2 * s12
        db[..., 1, 0] = -k2 * s12
        db[..., 0, 1] = -a * c2 * (2 * w1 * w2 + w2**2) - k2 * s12
        db[..., 1, 1] = a * c2 * w1**2 - k2 * s12
        db[..., 0, 2] = -2 * a * s2 * w2
        db[..., 0, 3] = -2 * a * s2 * (w1 + w2)
        db[..., 1, 2] = 2 * a * s2 * w1
        dm = np.zeros_like(db)
        dm[..., 0, 1] = -2 * a * s2 * acc[..., 0] - a * s2 * acc[..., 1]
        dm[..., 1, 1] = -a * s2 * acc[..., 0]
        dacc = -np.einsum("...ij,...jk->...ik", inv, db + dm)
        A = np.zeros(x.shape[:-1] + (4, 4))
        A[..., 0, 2] = 1.0
        A[..., 1, 3] = 1.0
        A[..., 2:, :] = dacc
        B = np.zeros(x.shape[:-1] + (4, 2))
        B[..., 2:, :] = inv
        return A, B

    # ------------------------------------------------------------------ kinematics
    def tip(self, x: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Tip (ball) position and velocity, each shape ``(..., 2)``."""
        x = _real(x, 4, "x")
        l1, l2 = self.link_lengths
        q1, q12 = x[..., 0], x[..., 0] + x[..., 1]
        w1, w12 = x[..., 2], x[..., 2] + x[..., 3]
        c1, s1, c12, s12 = np.cos(q1), np.sin(q1), np.cos(q12), np.sin(q12)
        pos = np.stack([l1 * c1 + l2 * c12, l1 * s1 + l2 * s12], axis=-1)
        vel = np.stack([-l1 * s1 * w1 - l2 * s12 * w12, l1 * c1 * w1 + l2 * c12 * w12],
                       axis=-1)
        return pos, vel

    def elbow(self, q1: ArrayLike) -> FloatArray:
        """Elbow position(s), shape ``(..., 2)``."""
        q = np.asarray(q1, float)
        return self.link_lengths[0] * np.stack([np.cos(q), np.sin(q)], axis=-1)

    def inverse_kinematics(self, p: ArrayLike, elbow: float = 1.0) -> FloatArray:
        """Joint angles ``(..., 2)`` placing the tip at ``p`` (``elbow`` = sign of ``q2``).

        Points beyond reach give NaN.
        """
        p = np.asarray(p, float)
        l1, l2 = self.link_lengths
        r2 = p[..., 0] ** 2 + p[..., 1] ** 2
        c2 = (r2 - l1**2 - l2**2) / (2 * l1 * l2)
        with np.errstate(invalid="ignore"):
            q2 = math.copysign(1.0, elbow) * np.arccos(np.where(np.abs(c2) <= 1, c2, np.nan))
        q1 = np.arctan2(p[..., 1], p[..., 0]) - np.arctan2(l2 * np.sin(q2), l1 + l2 * np.cos(q2))
        return np.stack([q1, q2], axis=-1)

    def tip_jacobian(self, q: ArrayLike) -> FloatArray:
        """:math:`\\partial p/\\partial q`, shape ``(..., 2, 2)``."""
        q = np.asarray(q, float)
        l1, l2 = self.link_lengths
        q1, q12 = q[..., 0], q[..., 0] + q[..., 1]
        J = np.empty(q.shape[:-1] + (2, 2))
        J[..., 0, 0] = -l1 * np.sin(q1) - l2 * np.sin(q12)
        J[..., 0, 1] = -l2 * np.sin(q12)
        J[..., 1, 0] = l1 * np.cos(q1) + l2 * np.cos(q12)
        J[..., 1, 1] = l2 * np.cos(q12)
        return J

    # ------------------------------------------------------------------ the release
    def ballistic(self, pos: ArrayLike, vel: ArrayLike) -> ReleaseFlight:
        """The ball's crossing of the basket plane from release positions and velocities."""
        p, v = np.asarray(pos, float), np.asarray(vel, float)
        g, yT = self.gravity, self.target[1]
        px, py, vx, vy = p[..., 0], p[..., 1], v[..., 0], v[..., 1]
        vup = np.maximum(vy, 0.0)
        h = py + vup**2 / (2 * g) - yT
        s = np.sqrt(np.maximum(vy**2 + 2 * g * (py - yT), 0.0))
        reach = h >= 0.0
        t = np.where(reach, (vy + s) / g, vup / g)
        return ReleaseFlight(x_cross=px + vx * t, t_cross=t, apex_clearance=h)

    def flight(self, x: ArrayLike) -> ReleaseFlight:
        """:meth:`ballistic` of the tip state of each arm state ``x`` ``(..., 4)``."""
        return self.ballistic(*self.tip(x))

    def goal_margin(self, x: ArrayLike) -> FloatArray:
        """:math:`|x_{cross} - x_T| - w` (module notes for a ball that never comes down)."""
        f = self.flight(x)
        miss = np.abs(f.x_cross - self.target[0]) - self.half_width
        return np.where(f.reaches, miss, np.maximum(miss, 0.0) - f.apex_clearance)

    def _gradients(self, x: FloatArray) -> dict[str, Any]:
        """Tip state, flight and the state gradients of ``x_cross``, ``x_apex``, ``h``."""
        l2 = self.link_lengths[1]
        g = self.gravity
        (px, py), (vx, vy) = (np.moveaxis(a, -1, 0) for a in self.tip(x))
        q12 = x[..., 0] + x[..., 1]
        w12 = x[..., 2] + x[..., 3]
        c12, s12 = np.cos(q12), np.sin(q12)
        z = np.zeros_like(px)
        # rows: d/d(q1, q2, w1, w2) of px, py, vx, vy
        dpx = np.stack([-py, -l2 * s12, z, z], -1)
        dpy = np.stack([px, l2 * c12, z, z], -1)
        dvx = np.stack([-vy, -l2 * c12 * w12, -py, -l2 * s12], -1)
        dvy = np.stack([vx, -l2 * s12 * w12, px, l2 * c12], -1)
        f = self.ballistic(np.stack([px, py], -1), np.stack([vx, vy], -1))
        s = np.maximum(np.sqrt(np.maximum(vy**2 + 2 * g * (py - self.target[1]), 0.0)),
                       _SQRT_FLOOR)
        dxc = (dpx + f.t_cross[..., None] * dvx + (vx / s)[..., None] * dpy
               + (vx * (1 + vy / s) / g)[..., None] * dvy)
        up = (vy > 0)[..., None]
        vup = np.maximum(vy, 0.0)[..., None]
        dh = dpy + np.where(up, vy[..., None] * dvy / g, 0.0)
        dxa = dpx + vup / g * dvx + np.where(up, vx[..., None] * dvy / g, 0.0)
        return {"flight": f, "dxc": dxc, "dxa": dxa, "dh": dh}

    def margin_gradient(self, x: ArrayLike) -> FloatArray:
        """:math:`\\partial m/\\partial x`, shape ``(..., 4)`` (where the margin is smooth)."""
        x = np.asarray(x, float)
        d = self._gradients(x)
        f: ReleaseFlight = d["flight"]
        e = f.x_cross - self.target[0]
        sgn = np.sign(e)[..., None]
        never = np.where((np.abs(e) > self.half_width)[..., None], sgn * d["dxa"], 0.0) - d["dh"]
        return np.where(f.reaches[..., None], sgn * d["dxc"], never)

    def goal_constraints(self, x: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """:math:`\\pm(x_{cross} - x_T) - w \\le 0` and their gradients (two rows).

        Where the ball never comes down both rows are the margin and its gradient.
        """
        x = np.asarray(x, float)
        d = self._gradients(x)
        f: ReleaseFlight = d["flight"]
        e = f.x_cross - self.target[0]
        w = self.half_width
        vals = np.stack([e - w, -e - w], -1)
        grads = np.stack([d["dxc"], -d["dxc"]], -2)
        m = self.goal_margin(x)
        gm = self.margin_gradient(x)
        reach = f.reaches
        vals = np.where(reach[..., None], vals, np.stack([m, m], -1))
        grads = np.where(reach[..., None, None], grads, np.stack([gm, gm], -2))
        return vals, grads

    # ------------------------------------------------------------------ certified bounds
    def tip_intervals(self, centres: ArrayLike, half_widths: ArrayLike) -> dict[str, Interval]:
        """Intervals of the tip state over boxes, and of the pieces of its derivatives."""
        c = np.asarray(centres, float)
        hw = np.asarray(half_widths, float)
        l1, l2 = self.link_lengths
        Q1 = Interval.around(c[:, 0], hw[:, 0])
        Q12 = Interval.around(c[:, 0] + c[:, 1], hw[:, 0] + hw[:, 1])
        W1 = Interval.around(c[:, 2], hw[:, 2])
        W12 = Interval.around(c[:, 2] + c[:, 3], hw[:, 2] + hw[:, 3])
        c1, s1, c12, s12 = icos(Q1), isin(Q1), icos(Q12), isin(Q12)
        px = l1 * c1 + l2 * c12
        py = l1 * s1 + l2 * s12
        vx = -(l1 * s1 * W1) - l2 * s12 * W12
        vy = l1 * c1 * W1 + l2 * c12 * W12
        return {"px": px, "py": py, "vx": vx, "vy": vy, "c12": c12, "s12": s12, "W12": W12}

    def cross_interval(self, centres: ArrayLike, half_widths: ArrayLike
                       ) -> tuple[Interval, Interval, NDArray[np.bool_], FloatArray]:
        """Certified intervals of :math:`x_{cross}` (over the part of each box whose ball comes
        down), of :math:`h`, the boxes wholly above the plane, and split weights."""
        c = np.asarray(centres, float)
        hw = np.asarray(half_widths, float)
        g, yT = self.gravity, self.target[1]
        l2 = self.link_lengths[1]
        T = self.tip_intervals(c, hw)
        px, py, vx, vy = T["px"], T["py"], T["vx"], T["vy"]
        vy_up = Interval(np.maximum(vy.lo, 0.0), np.maximum(vy.hi, 0.0))
        h = py + isquare(vy_up) * (1 / (2 * g)) - yT
        # crossing time: increasing in py and vy; its infimum over the part of the box that
        # comes down is at least max(vy, 0) / g
        def tstar(pyv: FloatArray, vyv: FloatArray) -> FloatArray:
            s = np.sqrt(np.maximum(vyv**2 + 2 * g * (pyv - yT), 0.0))
            return (vyv + s) / g

        ok_lo = (py.lo + np.maximum(vy.lo, 0.0) ** 2 / (2 * g) - yT) >= 0
        t_lo = np.where(ok_lo, tstar(py.lo, vy.lo), np.maximum(vy.lo, 0.0) / g)
        t_hi = tstar(py.hi, vy.hi)
        t = Interval(np.maximum(t_lo, 0.0), np.maximum(t_hi, t_lo))
        X = px + vx * t
        whole = h.lo > 0
        weights = np.zeros_like(c)
        if np.any(whole):
            i = np.flatnonzero(whole)
            ci, hi_ = c[i], hw[i]
            d = self._gradients(ci)
            xc = d["flight"].x_cross
            # the gradient of x_cross bounded over the box (mean-value form)
            sub = {k: Interval(v.lo[i], v.hi[i]) for k, v in T.items()}
            pxi, pyi, vxi, vyi = sub["px"], sub["py"], sub["vx"], sub["vy"]
            D = isquare(vyi) + 2 * g * (pyi - yT)
            s = isqrt(Interval(np.maximum(D.lo, 2 * g * h.lo[i]), D.hi))
            inv_s = Interval(1.0 / s.hi, 1.0 / s.lo)
            ti = Interval(t.lo[i], t.hi[i])
            k_py = vxi * inv_s
            k_vy = vxi * ((vyi * inv_s) + 1.0) * (1 / g)
            c12, s12, W12 = sub["c12"], sub["s12"], sub["W12"]
            cols = [
                -pyi + ti * (-vyi) + k_py * pxi + k_vy * vxi,
                -(l2 * s12) + ti * (-(l2 * c12 * W12)) + k_py * (l2 * c12)
                + k_vy * (-(l2 * s12 * W12)),
                ti * (-pyi) + k_vy * pxi,
                ti * (-(l2 * s12)) + k_vy * (l2 * c12),
            ]
            spread = sum(col.mag * hi_[:, j] for j, col in enumerate(cols))
            mv = Interval(xc - spread, xc + spread)
            Xi = Interval(X.lo[i], X.hi[i]).intersect(mv)
            X.lo[i], X.hi[i] = Xi.lo, Xi.hi
            weights[i] = np.stack([col.mag * hi_[:, j] for j, col in enumerate(cols)], -1)
        rest = ~whole
        if np.any(rest):
            gm = np.abs(self.margin_gradient(c[rest]))
            weights[rest] = gm * hw[rest]
        weights = np.where(np.isfinite(weights), weights, 1.0) + 1e-12 * hw
        return X, h, whole, weights

    def margin_bounds(self, centres: ArrayLike, half_widths: ArrayLike
                      ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Margin at the centres, certified upper bound over the boxes, split weights."""
        c = np.asarray(centres, float)
        hw = np.asarray(half_widths, float)
        lower, upper, weights = self._margin_interval(c, hw)
        return self.goal_margin(c), upper, weights

    def _margin_interval(self, c: FloatArray, hw: FloatArray
                         ) -> tuple[FloatArray, FloatArray, FloatArray]:
        xT, w, g = self.target[0], self.half_width, self.gravity
        X, h, whole, weights = self.cross_interval(c, hw)
        T = self.tip_intervals(c, hw)
        e = X - xT
        dist_lo = np.where((e.lo <= 0) & (e.hi >= 0), 0.0, np.minimum(np.abs(e.lo),
                                                                     np.abs(e.hi)))
        lo_cross, up_cross = dist_lo - w, e.mag - w
        # the part of a box whose ball never comes down (h < 0)
        vy_up = Interval(np.maximum(T["vy"].lo, 0.0), np.maximum(T["vy"].hi, 0.0))
        xa = T["px"] + T["vx"] * vy_up * (1 / g) - xT
        xa_lo = np.where((xa.lo <= 0) & (xa.hi >= 0), 0.0,
                         np.minimum(np.abs(xa.lo), np.abs(xa.hi)))
        lo_never = np.maximum(xa_lo - w, 0.0) + np.maximum(-h.hi, 0.0)
        up_never = np.maximum(xa.mag - w, 0.0) - h.lo
        has_cross = h.hi >= 0
        has_never = h.lo < 0
        lower = np.minimum(np.where(has_cross, lo_cross, np.inf),
                           np.where(has_never, lo_never, np.inf))
        upper = np.maximum(np.where(has_cross, up_cross, -np.inf),
                           np.where(has_never, up_never, -np.inf))
        lower, upper = widen(lower, upper, 1.0 + abs(xT))
        return lower, upper, weights

    def margin_upper_bound(self, centres: ArrayLike, half_widths: ArrayLike
                           ) -> tuple[FloatArray, FloatArray]:
        """Certified upper bound of the margin over boxes ``centre +- half_width``, weights."""
        _, upper, weights = self._margin_interval(np.asarray(centres, float),
                                                  np.asarray(half_widths, float))
        return upper, weights

    def margin_lower_bound(self, centres: ArrayLike, half_widths: ArrayLike) -> FloatArray:
        """Certified lower bound of the margin over boxes (``> 0``: no release succeeds)."""
        lower, _, _ = self._margin_interval(np.asarray(centres, float),
                                            np.asarray(half_widths, float))
        return lower

    def after_transition(self, x: ArrayLike, t: ArrayLike) -> FloatArray:
        """Ball positions ``t`` s after a release at ``x``, shape ``(T, 1, 2)``."""
        p, v = self.tip(np.asarray(x, float))
        tt = np.asarray(t, float).reshape(-1, 1)
        out = p[None, :] + v[None, :] * tt
        out[:, 1] -= 0.5 * self.gravity * tt[:, 0] ** 2
        return out[:, None, :]
