r"""The climbing robot: swing dynamics while attached, free flight, catch test.

Conventions
-----------
Peg A is the origin.  The state is :math:`x = (\theta, \dot\theta)`; :math:`\theta` is
the direction from the attached end (end 1, on peg A) to the other end (end 2),
counter-clockwise from the horizontal, so :math:`\theta = -\pi/2` hangs straight down.

Swing (eq. 8 of the paper).  End 1 sits on the pivot, so only the mass of end 2 swings:
:math:`mL^2\ddot\theta = -mgL\cos\theta + \tau`.

Free flight (derived here; eq. 2 of the paper has a sign error).  At detach, end 1 is at
rest at the origin and end 2 at :math:`L u(\theta_0)` with velocity
:math:`L\dot\theta_0 u^\perp(\theta_0)`, where :math:`u(\phi) = (\cos\phi, \sin\phi)` and
:math:`u^\perp(\phi) = (-\sin\phi, \cos\phi)`.  The centre of mass is at
:math:`\tfrac L2 u(\theta_0)` moving with :math:`\tfrac L2\dot\theta_0 u^\perp(\theta_0)`;
afterwards it follows a parabola under gravity while the link spins at the constant rate
:math:`\dot\theta_0` (gravity exerts no torque about the centre of mass).  Hence

.. math::

   c(t) = \tfrac L2 u(\theta_0) + \tfrac L2 \dot\theta_0 t\, u^\perp(\theta_0)
          - \tfrac12 g t^2 e_y, \qquad
   p_{2}(t) = c(t) + \tfrac L2 u(\theta_0 + \dot\theta_0 t), \qquad
   p_{1}(t) = c(t) - \tfrac L2 u(\theta_0 + \dot\theta_0 t).

In components, :math:`y_2(t) = \tfrac L2\sin\theta_0 - \tfrac12 g t^2 +
\tfrac L2(\sin(\theta_0+\dot\theta_0 t) + \dot\theta_0 t\cos\theta_0)`: the printed eq. 2
has :math:`-\dot\theta_0 t\cos\theta_0`, which does not match the velocity at detach.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robustjump.climbing import band
from robustjump.climbing.catch import catch_distance
from robustjump.climbing.flight import catch_time_bound, end_position, end_sign
from robustjump.climbing.scenario import JumpParams, RobotParams, Scenario
from robustjump.core import checks
from robustjump.core.systems import AffineSystem, ContinuousAffineSystem
from robustjump.errors import ConfigError, DimensionError

__all__ = ["ClimbingRobot"]

FloatArray = NDArray[np.float64]

#: The defaults of :class:`ClimbingRobot` are the scenario's (one place for them).
_ROBOT = RobotParams()
_JUMP = JumpParams()
#: Accuracy of the catch distance covered by :meth:`ClimbingRobot.margin_lower_bound`, m.
_DISTANCE_TOL = 1e-9


@dataclass(frozen=True)
class ClimbingRobot:
    """Physical model of the climbing robot and of one jump to peg B.

    Parameters
    ----------
    length, mass, gravity, torque_limit : float
        See :class:`robustjump.climbing.scenario.RobotParams` (the defaults are its).
    peg_offset : tuple of float
        Peg B relative to peg A, m.
    catch_radius : float
        Catch radius epsilon, m.
    catch_end : int
        End that must catch peg B (1 or 2).  The jump's defaults are those of
        :class:`robustjump.climbing.scenario.JumpParams`.
    """

    length: float = _ROBOT.length
    mass: float = _ROBOT.mass
    gravity: float = _ROBOT.gravity
    torque_limit: float = _ROBOT.torque_limit
    peg_offset: tuple[float, float] = _JUMP.peg_offset
    catch_radius: float = _JUMP.catch_radius
    catch_end: int = _JUMP.catch_end
    _inv_inertia: float = field(init=False, repr=False, compare=False, default=0.0)
    _g_over_l: float = field(init=False, repr=False, compare=False, default=0.0)

    def __post_init__(self) -> None:
        for name in ("length", "mass", "gravity", "torque_limit", "catch_radius"):
            object.__setattr__(self, name, checks.positive(getattr(self, name), name))
        object.__setattr__(self, "catch_end", checks.integer(self.catch_end, "catch_end", 1, 2))
        object.__setattr__(self, "peg_offset", checks.vector(self.peg_offset, "peg_offset", 2))
        object.__setattr__(self, "_inv_inertia", 1.0 / (self.mass * self.length**2))
        object.__setattr__(self, "_g_over_l", self.gravity / self.length)

    @classmethod
    def from_scenario(cls, scenario: Scenario) -> ClimbingRobot:
        """The robot and jump of a :class:`~robustjump.climbing.scenario.Scenario`."""
        robot, jump = getattr(scenario, "robot", None), getattr(scenario, "jump", None)
        if robot is None or jump is None:
            raise ConfigError(f"scenario must be a Scenario, got {type(scenario).__name__}")
        return cls.from_sections(robot, jump)

    @classmethod
    def from_sections(cls, r: RobotParams, j: JumpParams) -> ClimbingRobot:
        """The robot of a ``[robot]`` and a ``[jump]`` section."""
        return cls(
            length=r.length,
            mass=r.mass,
            gravity=r.gravity,
            torque_limit=r.torque_limit,
            peg_offset=j.peg_offset,
            catch_radius=j.catch_radius,
            catch_end=j.catch_end,
        )

    # ------------------------------------------------------------------ swing
    @property
    def inertia(self) -> float:
        """Moment of inertia about peg A, :math:`mL^2`."""
        return self.mass * self.length**2

    def swing_rhs(self, x: ArrayLike, torque: ArrayLike = 0.0) -> FloatArray:
        r"""Continuous-time swing dynamics :math:`\dot x = f(x, u)` (eq. 8).

        Parameters
        ----------
        x : array_like, shape (..., 2)
            States :math:`(\theta, \dot\theta)`.
        torque : array_like, broadcastable to ``x[..., 0]``
            Torque at peg A, N m.

        Returns
        -------
        ndarray, shape (..., 2)
        """
        x = np.asarray(x, dtype=float)
        if x.shape[-1:] != (2,):
            raise DimensionError(f"x must have last dimension 2, got shape {x.shape}")
        th, om = x[..., 0], x[..., 1]
        acc = -(self.gravity / self.length) * np.cos(th) + np.asarray(torque, float) / self.inertia
        return np.stack(np.broadcast_arrays(om, acc), axis=-1)

    def swing_jacobians(
        self, x: ArrayLike, torque: ArrayLike = 0.0
    ) -> tuple[FloatArray, FloatArray]:
        r"""Jacobians :math:`\partial f/\partial x` (2x2) and :math:`\partial f/\partial u` (2x1).

        At a single state ``x`` of shape (2,), eqs. 10 and 11 of the paper.
        """
        x = np.asarray(x, dtype=float)
        if x.shape != (2,):
            raise DimensionError(f"x must have shape (2,), got {x.shape}")
        A = np.array([[0.0, 1.0], [(self.gravity / self.length) * np.sin(x[0]), 0.0]])
        B = np.array([[0.0], [1.0 / self.inertia]])
        return A, B

    def end_positions_attached(self, theta: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Positions of end 1 (on peg A) and end 2 while attached, each shape (..., 2)."""
        th = np.asarray(theta, float)
        p1 = np.zeros(th.shape + (2,))
        p2 = self.length * np.stack([np.cos(th), np.sin(th)], axis=-1)
        return p1, p2

    # ------------------------------------------------------------------ flight
    def flight_com(self, theta0: ArrayLike, thetadot0: ArrayLike, t: ArrayLike) -> FloatArray:
        """Centre of mass during free flight, relative to peg A, shape (..., 2)."""
        th, om, t = np.broadcast_arrays(
            np.asarray(theta0, float), np.asarray(thetadot0, float), np.asarray(t, float)
        )
        h = 0.5 * self.length
        cx, cy = end_position(np.cos(th), np.sin(th), 0.0, 0.0, h, 0.0, om, self.gravity, t)
        return np.stack([cx, cy], axis=-1)

    def flight_end(
        self, theta0: ArrayLike, thetadot0: ArrayLike, t: ArrayLike, end: int | None = None
    ) -> FloatArray:
        """Position of one end during free flight, relative to peg A, shape (..., 2).

        Parameters
        ----------
        theta0, thetadot0 : array_like
            Detach state.
        t : array_like
            Time since detach, s (broadcast against the detach state).
        end : {1, 2}, optional
            Which end; defaults to ``catch_end``.
        """
        s = end_sign(self, end)
        th, om, t = np.broadcast_arrays(
            np.asarray(theta0, float), np.asarray(thetadot0, float), np.asarray(t, float)
        )
        h = 0.5 * self.length
        phi = th + om * t
        x, y = end_position(np.cos(th), np.sin(th), np.cos(phi), np.sin(phi), h, h * s, om,
                            self.gravity, t)
        return np.stack([x, y], axis=-1)

    def catch_test(
        self, theta0: ArrayLike, thetadot0: ArrayLike, t: ArrayLike, end: int | None = None
    ) -> NDArray[np.bool_]:
        """Eq. 3: is the catching end within ``catch_radius`` of peg B at time ``t``?"""
        p = self.flight_end(theta0, thetadot0, t, end)
        d = np.hypot(p[..., 0] - self.peg_offset[0], p[..., 1] - self.peg_offset[1])
        return d <= self.catch_radius

    # ------------------------------------------------------------------ maneuver contract
    #: The state is (theta, thetadot); theta is an angle.
    state_dim = 2
    #: One input, the torque at peg A.
    input_dim = 1
    angle_coordinates = (0,)
    state_names = ("theta", "thetadot")
    state_units = ("rad", "rad/s")
    input_names = ("torque",)
    input_units = ("N m",)

    @property
    def input_lower(self) -> FloatArray:
        """``[-torque_limit]``."""
        return np.array([-self.torque_limit])

    @property
    def input_upper(self) -> FloatArray:
        """``[torque_limit]``."""
        return np.array([self.torque_limit])

    def dynamics(self, x: ArrayLike, u: ArrayLike) -> FloatArray:
        r"""The swing :math:`\dot x = f(x, u)` with ``u`` of shape ``(..., 1)`` (contract form)."""
        if checks.is_complex(x) or checks.is_complex(u):
            raise DimensionError("x and u must be real arrays, got complex entries")
        x = np.asarray(x, dtype=float)
        u = np.asarray(u, dtype=float)
        if x.shape[-1:] != (2,) or u.shape[-1:] != (1,):
            raise DimensionError(f"x and u must have shapes (..., 2) and (..., 1), got "
                                 f"{x.shape} and {u.shape}")
        lead = x.shape[:-1]
        if u.shape[:-1] != lead:
            lead = np.broadcast_shapes(lead, u.shape[:-1])
        out = np.empty(lead + (2,))
        out[..., 0] = x[..., 1]
        # acc = u (1 / I) - (g / L) cos(theta): the operations of dynamics_scalar, in order
        acc = np.cos(x[..., 0])
        acc *= self._g_over_l
        np.subtract(u[..., 0] * self._inv_inertia, acc, out=out[..., 1])
        return out

    def dynamics_scalar(
        self, x: tuple[float, ...], u: tuple[float, ...]
    ) -> tuple[float, float]:
        """:meth:`dynamics` of one state, in Python floats (the fast path of one trajectory)."""
        return (x[1], u[0] * self._inv_inertia - self._g_over_l * math.cos(x[0]))

    def jacobians(self, x: ArrayLike, u: ArrayLike) -> tuple[FloatArray, FloatArray]:
        r""":math:`\partial f/\partial x` ``(..., 2, 2)`` and :math:`\partial f/\partial u`
        ``(..., 2, 1)`` (eqs. 10 and 11), vectorised."""
        x = np.asarray(x, dtype=float)
        lead = np.broadcast_shapes(x.shape[:-1], np.shape(u)[:-1])
        A = np.zeros(lead + (2, 2))
        A[..., 0, 1] = 1.0
        A[..., 1, 0] = (self.gravity / self.length) * np.sin(x[..., 0])
        B = np.zeros(lead + (2, 1))
        B[..., 1, 0] = 1.0 / self.inertia
        return A, B

    def goal_margin(self, x: ArrayLike) -> FloatArray:
        """Catch distance minus the catch radius, m: ``<= 0`` exactly when the jump succeeds."""
        x = np.asarray(x, dtype=float)
        d = catch_distance(self, x[..., 0], x[..., 1]).distance
        return np.asarray(d, dtype=float) - self.catch_radius

    def goal_constraints(self, x: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """The band's two boundary tangents near each state.

        See :func:`robustjump.climbing.band.goal_constraints`.
        """
        return band.goal_constraints(self, x)

    def margin_upper_bound(
        self, centres: ArrayLike, half_widths: ArrayLike
    ) -> tuple[FloatArray, FloatArray]:
        r"""Certified upper bound of the goal margin over boxes (see :meth:`margin_bounds`).

        Returns
        -------
        upper : ndarray, shape (k,)
        weights : ndarray, shape (k, 2)
        """
        _, upper, weights = self.margin_bounds(centres, half_widths)
        return upper, weights

    def margin_bounds(
        self, centres: ArrayLike, half_widths: ArrayLike
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        r"""The goal margin at box centres and its certified upper bound over the boxes.

        One catch-distance evaluation serves both (the certifier uses this optional
        method of the contract when a system has it).  The bound holds over the boxes
        ``centre +- half_width``.

        With :math:`q(x, t) = p(x, t) - p_B` and the catch time :math:`t_c` of the centre
        :math:`c`, the mean-value theorem along the segment from :math:`c` to :math:`x`
        gives :math:`|q(x, t_c)| \le |q(c, t_c)| + L_\theta r_\theta + L_{\dot\theta}
        r_{\dot\theta}` with :math:`L_\theta = \tfrac L2 (2 + |\dot\theta_0|_{\max}
        t_c)`, :math:`L_{\dot\theta} = L t_c` (the partial derivatives of :math:`p` are
        sums of unit vectors with these weights), and the catch distance of :math:`x` is
        at most :math:`|q(x, t_c)|`.  :math:`|q(c, t_c)|` is recomputed from the closed
        form, so the bound does not depend on how accurately :math:`t_c` minimises.  The
        argument needs :math:`t_c` inside the flight of :math:`x`, which holds when the bound
        is :math:`\le 0` (:math:`|q(x, t_c)| \le \varepsilon` keeps the centre of mass above
        the level where the flight ends); where it is positive, the larger of it and the
        bound from the distance at detach (:math:`t = 0`) is returned.

        Parameters
        ----------
        centres, half_widths : array_like, shape (k, 2)

        Returns
        -------
        margin : ndarray, shape (k,)
            :meth:`goal_margin` at the centres, m.
        upper : ndarray, shape (k,)
            Bound of ``distance - catch_radius`` on each box, m.
        weights : ndarray, shape (k, 2)
            :math:`L_\theta r_\theta` and :math:`L_{\dot\theta} r_{\dot\theta}`, m; where
            ``upper <= 0``, ``upper - weights.sum(axis=1)`` bounds the margin at the centre.
        """
        c = np.asarray(centres, dtype=float).reshape(-1, 2)
        half = np.asarray(half_widths, dtype=float).reshape(-1, 2)
        th, om = c[:, 0], c[:, 1]
        cd = catch_distance(self, th, om)
        t = np.asarray(cd.time, dtype=float)
        h = 0.5 * self.length
        sh = h * end_sign(self)
        ct, st = np.cos(th), np.sin(th)
        phi = th + om * t
        px, py = self.peg_offset
        x, y = end_position(ct, st, np.cos(phi), np.sin(phi), h, sh, om, self.gravity, t)
        f = np.hypot(x - px, y - py)
        l_th = h * (2.0 + (np.abs(om) + half[:, 1]) * t)
        l_om = 2.0 * h * t
        weights = np.stack([l_th * half[:, 0], l_om * half[:, 1]], axis=1)
        # rounding of f, computed with the closed-form flight, is far below 1e-12 m
        upper = f - self.catch_radius + weights.sum(axis=1) + 1e-12
        # Only a bound <= 0 puts t_c inside the flight of every state of the box; elsewhere
        # the distance at detach (t = 0 is in every flight) bounds the catch distance.
        far = upper > 0.0
        if np.any(far):
            cf, sf = ct[far], st[far]
            x0, y0 = end_position(cf, sf, cf, sf, h, sh, om[far], self.gravity, 0.0)
            reach = (h + sh) * half[far, 0]
            d0 = np.hypot(x0 - px, y0 - py)
            upper[far] = np.maximum(upper[far], d0 + reach - self.catch_radius + 1e-12)
        return np.asarray(cd.distance, dtype=float) - self.catch_radius, upper, weights

    def margin_lower_bound(self, centres: ArrayLike, half_widths: ArrayLike) -> FloatArray:
        r"""Certified lower bound of the goal margin over boxes ``centre +- half_width``.

        Let :math:`\lambda = \varepsilon` and :math:`T` bound the flight times at which a
        state of the box comes within :math:`\varepsilon + \lambda` of peg B
        (:func:`~robustjump.climbing.flight.catch_time_bound`).  Up to :math:`T` the end of
        any state of the box is within :math:`\mathrm{pad} = \tfrac L2 (2 + |\dot\theta_0|
        _{\max} T) r_\theta + L T r_{\dot\theta}` of the centre's end; after it, farther
        than :math:`\varepsilon + \lambda` from the peg.  With :math:`D` the centre's
        distance minimised over a flight that lasts until it is farther than
        :math:`\varepsilon' = \varepsilon + \lambda + \max \mathrm{pad} + 10^{-9}`,

        .. math:: m(x) \ge \min(\min(D, \varepsilon') - \mathrm{pad}, \varepsilon + \lambda)
                  - \varepsilon - 10^{-9},

        the last term covering the accuracy of the catch distance.  Boxes from which no end
        ever comes within :math:`\varepsilon + \lambda` get :math:`\lambda`.

        Parameters
        ----------
        centres, half_widths : array_like, shape (k, 2)

        Returns
        -------
        ndarray, shape (k,)
            m; ``> 0`` proves that no state of the box is in the goal preimage.
        """
        c = np.asarray(centres, dtype=float).reshape(-1, 2)
        half = np.asarray(half_widths, dtype=float).reshape(-1, 2)
        th, om = c[:, 0], c[:, 1]
        h_th, h_om = half[:, 0], half[:, 1]
        eps = self.catch_radius
        lam = eps
        tbar = catch_time_bound(self, th - h_th, th + h_th, om - h_om, om + h_om,
                                radius=eps + lam)
        out = np.full(th.shape, lam)
        near = np.flatnonzero(np.isfinite(tbar))
        if near.size == 0:
            return out
        tb = tbar[near]
        w = np.abs(om[near]) + h_om[near]
        pad = 0.5 * self.length * (2.0 + w * tb) * h_th[near] + self.length * tb * h_om[near]
        wide_eps = eps + lam + float(pad.max()) + _DISTANCE_TOL
        wide = dataclasses.replace(self, catch_radius=wide_eps)
        d = np.asarray(catch_distance(wide, th[near], om[near]).distance, dtype=float)
        bound = np.minimum(np.minimum(d, wide_eps) - pad, eps + lam)
        out[near] = bound - eps - _DISTANCE_TOL
        return out

    def after_transition(self, x: ArrayLike, t: ArrayLike) -> FloatArray:
        """Both ends in free flight ``t`` s after letting go at ``x``: shape (T, 2, 2)."""
        x = np.asarray(x, dtype=float)
        t = np.asarray(t, dtype=float)
        return np.stack(
            [self.flight_end(x[0], x[1], t, 1), self.flight_end(x[0], x[1], t, 2)], axis=-2
        )

    # ------------------------------------------------------------------ linear models
    def linearize(self, x_op: ArrayLike, torque_op: float = 0.0) -> ContinuousAffineSystem:
        r"""Analytic linearisation of the swing about ``(x_op, torque_op)`` (eqs. 9-12).

        The operating point need not be an equilibrium.  The model is returned in absolute
        coordinates, :math:`\dot x \approx A x + B u + c` with :math:`A` of eq. 10,
        :math:`B` of eq. 11 and :math:`c = f(x_{op}, u_{op}) - A x_{op} - B u_{op}`
        (eq. 12's :math:`B_2` is :math:`f(x_{op}, 0)`, the drift at the operating point).

        Parameters
        ----------
        x_op : array_like, shape (2,)
            Operating state :math:`(\theta_0, \dot\theta_0)`.
        torque_op : float
            Operating torque, N m.

        Returns
        -------
        robustjump.core.systems.ContinuousAffineSystem
        """
        x_op = np.asarray(x_op, dtype=float)
        A, B = self.swing_jacobians(x_op, torque_op)
        f0 = self.swing_rhs(x_op, torque_op)
        u_op = np.array([float(torque_op)])
        return ContinuousAffineSystem(A, B, f0 - A @ x_op - B @ u_op)

    def discrete_linearization(
        self, x_op: ArrayLike, dt: float, torque_op: float = 0.0
    ) -> AffineSystem:
        """:meth:`linearize`, then exact zero-order-hold discretisation with step ``dt``.

        Returns
        -------
        robustjump.core.systems.AffineSystem
        """
        return self.linearize(x_op, torque_op).discretize(dt)
