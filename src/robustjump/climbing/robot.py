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

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robustjump.errors import ConfigError, DimensionError

if TYPE_CHECKING:  # pragma: no cover
    from robustjump.climbing.scenario import Scenario

__all__ = ["ClimbingRobot"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class ClimbingRobot:
    """Physical model of the climbing robot and of one jump to peg B.

    Parameters
    ----------
    length, mass, gravity, torque_limit : float
        See :class:`robustjump.climbing.scenario.RobotParams`.
    peg_offset : tuple of float
        Peg B relative to peg A, m.
    catch_radius : float
        Catch radius epsilon, m.
    catch_end : int
        End that must catch peg B (1 or 2).
    """

    length: float = 1.0
    mass: float = 1.0
    gravity: float = 1.62
    torque_limit: float = 5.0
    peg_offset: tuple[float, float] = (2.0, -2.0)
    catch_radius: float = 0.1
    catch_end: int = 2
    _inv_inertia: float = field(init=False, repr=False, compare=False, default=0.0)
    _g_over_l: float = field(init=False, repr=False, compare=False, default=0.0)

    def __post_init__(self) -> None:
        for name in ("length", "mass", "gravity", "torque_limit", "catch_radius"):
            v = float(getattr(self, name))
            if not np.isfinite(v) or v <= 0:
                raise ConfigError(f"{name} must be a finite number > 0, got {v}")
        if self.catch_end not in (1, 2):
            raise ConfigError(f"catch_end must be 1 or 2, got {self.catch_end!r}")
        peg = tuple(float(v) for v in self.peg_offset)
        if len(peg) != 2 or not all(np.isfinite(peg)):
            raise ConfigError(f"peg_offset must be two finite numbers, got {self.peg_offset!r}")
        object.__setattr__(self, "peg_offset", peg)
        object.__setattr__(self, "_inv_inertia", 1.0 / (self.mass * self.length**2))
        object.__setattr__(self, "_g_over_l", self.gravity / self.length)

    @classmethod
    def from_scenario(cls, scenario: Scenario) -> ClimbingRobot:
        """The robot and jump of a :class:`~robustjump.climbing.scenario.Scenario`."""
        r, j = scenario.robot, scenario.jump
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

    def swing_rhs(self, x: ArrayLike, tau: ArrayLike = 0.0) -> FloatArray:
        r"""Continuous-time swing dynamics :math:`\dot x = f(x, \tau)` (eq. 8).

        Parameters
        ----------
        x : array_like, shape (..., 2)
            States :math:`(\theta, \dot\theta)`.
        tau : array_like, broadcastable to ``x[..., 0]``
            Torque, N m.

        Returns
        -------
        ndarray, shape (..., 2)
        """
        x = np.asarray(x, dtype=float)
        if x.shape[-1:] != (2,):
            raise DimensionError(f"x must have last dimension 2, got shape {x.shape}")
        th, om = x[..., 0], x[..., 1]
        acc = -(self.gravity / self.length) * np.cos(th) + np.asarray(tau, float) / self.inertia
        return np.stack(np.broadcast_arrays(om, acc), axis=-1)

    def swing_jacobians(self, x: ArrayLike, tau: ArrayLike = 0.0) -> tuple[FloatArray, FloatArray]:
        r"""Jacobians :math:`\partial f/\partial x` (2x2) and :math:`\partial f/\partial\tau` (2x1).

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
        cx = h * np.cos(th) - h * om * t * np.sin(th)
        cy = h * np.sin(th) + h * om * t * np.cos(th) - 0.5 * self.gravity * t * t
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
            Which end; defaults to :attr:`catch_end`.
        """
        end = self.catch_end if end is None else end
        if end not in (1, 2):
            raise ConfigError(f"end must be 1 or 2, got {end!r}")
        th, om, t = np.broadcast_arrays(
            np.asarray(theta0, float), np.asarray(thetadot0, float), np.asarray(t, float)
        )
        c = self.flight_com(th, om, t)
        phi = th + om * t
        s = 0.5 * self.length * (1.0 if end == 2 else -1.0)
        return c + s * np.stack([np.cos(phi), np.sin(phi)], axis=-1)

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
        x = np.asarray(x, dtype=float)
        u = np.asarray(u, dtype=float)
        th = x[..., 0]
        acc = u[..., 0] / self.inertia - (self.gravity / self.length) * np.cos(th)
        om, acc = np.broadcast_arrays(x[..., 1], acc)
        return np.stack([om, acc], axis=-1)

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
        from robustjump.climbing.preimage import catch_distance  # TODO(layout): no cycle

        x = np.asarray(x, dtype=float)
        d = catch_distance(self, x[..., 0], x[..., 1]).distance
        return np.asarray(d, dtype=float) - self.catch_radius

    def after_transition(self, x: ArrayLike, t: ArrayLike) -> FloatArray:
        """Both ends in free flight ``t`` s after letting go at ``x``: shape (T, 2, 2)."""
        x = np.asarray(x, dtype=float)
        t = np.asarray(t, dtype=float)
        return np.stack(
            [self.flight_end(x[0], x[1], t, 1), self.flight_end(x[0], x[1], t, 2)], axis=-2
        )

    # ------------------------------------------------------------------ linear models
    def linearize(self, x_op: ArrayLike, tau_op: float = 0.0):
        r"""Analytic linearisation of the swing about ``(x_op, tau_op)`` (eqs. 9-12).

        The operating point need not be an equilibrium.  The model is returned in absolute
        coordinates, :math:`\dot x \approx A x + B \tau + c` with :math:`A` of eq. 10,
        :math:`B` of eq. 11 and :math:`c = f(x_{op}, \tau_{op}) - A x_{op} - B \tau_{op}`
        (eq. 12's :math:`B_2` is :math:`f(x_{op}, 0)`, the drift at the operating point).

        Parameters
        ----------
        x_op : array_like, shape (2,)
            Operating state :math:`(\theta_0, \dot\theta_0)`.
        tau_op : float
            Operating torque, N m.

        Returns
        -------
        robustjump.core.systems.ContinuousAffineSystem
        """
        from robustjump.core.systems import ContinuousAffineSystem

        x_op = np.asarray(x_op, dtype=float)
        A, B = self.swing_jacobians(x_op, tau_op)
        f0 = self.swing_rhs(x_op, tau_op)
        tau = np.array([float(tau_op)])
        return ContinuousAffineSystem(A, B, f0 - A @ x_op - B @ tau)

    def discrete_linearization(self, x_op: ArrayLike, dt: float, tau_op: float = 0.0):
        """:meth:`linearize`, then exact zero-order-hold discretisation with step ``dt``.

        Returns
        -------
        robustjump.core.systems.AffineSystem
        """
        return self.linearize(x_op, tau_op).discretize(dt)
