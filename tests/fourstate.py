r"""A small nonlinear four-state :class:`~robustjump.core.maneuver.Maneuver` for the tests.

:class:`PointMassTarget` is a point mass in the plane, pushed by a bounded force, under
gravity and a smooth quadratic-like drag, that lets go of a ball (its transition) which
then flies ballistically for a fixed time and must land within a radius of a target.

State :math:`x = (p_x, p_y, v_x, v_y)`; input :math:`u = (a_x, a_y)` (``input_dim = 2``)
or a single thrust :math:`a` along the fixed direction :math:`(\cos\phi, \sin\phi)`
(``input_dim = 1``):

.. math::

   \dot p = v, \qquad \dot v = F(u) - g e_y - d\,s\,v, \qquad s = \sqrt{1 + |v|^2}.

After letting go at :math:`x` the ball is at
:math:`q(t) = p + v t - \tfrac12 g t^2 e_y`; the goal margin is the distance of the
landing point :math:`q(T)` to the target minus the radius,
:math:`m(x) = |q(T) - c| - r`.  Since :math:`q(T)` is affine in :math:`x` with
:math:`\partial q/\partial p = I`, :math:`\partial q/\partial v = T I`, the margin is
Lipschitz: over a box :math:`x_c \pm h`,
:math:`|m(x) - m(x_c)| \le |(h_{p_x} + T h_{v_x},\; h_{p_y} + T h_{v_y})|`, which gives the
certified bounds.

It also implements the optional ``dynamics_scalar`` fast path (Python floats).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]

__all__ = ["PointMassTarget", "NoScalar"]


@dataclass(frozen=True)
class PointMassTarget:
    """The four-state test maneuver (see the module docstring).

    Parameters
    ----------
    inputs : {1, 2}
        Two force components, or one thrust along ``direction``.
    drag, gravity : float
        ``d`` and ``g``.
    limit : float
        Bound of every input component.
    direction : float
        Thrust angle :math:`\\phi` (one input only), rad.
    target : tuple of float
        Landing target :math:`c`, m.
    radius : float
        Landing radius :math:`r`, m.
    flight_time : float
        Flight time :math:`T` of the ball, s.
    """

    inputs: int = 2
    drag: float = 0.3
    gravity: float = 1.0
    limit: float = 3.0
    direction: float = 0.9
    target: tuple[float, float] = (1.0, 0.5)
    radius: float = 0.2
    flight_time: float = 0.5

    state_dim = 4
    angle_coordinates: tuple[int, ...] = ()
    state_names = ("px", "py", "vx", "vy")
    state_units = ("m", "m", "m/s", "m/s")

    @property
    def input_dim(self) -> int:
        return self.inputs

    @property
    def input_names(self) -> tuple[str, ...]:
        return ("ax", "ay") if self.inputs == 2 else ("thrust",)

    @property
    def input_units(self) -> tuple[str, ...]:
        return ("m/s^2",) * self.inputs

    @property
    def input_lower(self) -> FloatArray:
        return np.full(self.inputs, -self.limit)

    @property
    def input_upper(self) -> FloatArray:
        return np.full(self.inputs, self.limit)

    # ------------------------------------------------------------------ dynamics
    def _force(self, u: FloatArray) -> tuple[FloatArray, FloatArray]:
        if self.inputs == 2:
            return u[..., 0], u[..., 1]
        return math.cos(self.direction) * u[..., 0], math.sin(self.direction) * u[..., 0]

    def dynamics(self, x: ArrayLike, u: ArrayLike) -> FloatArray:
        x = np.asarray(x, dtype=float)
        u = np.asarray(u, dtype=float)
        vx, vy = x[..., 2], x[..., 3]
        s = np.sqrt(1.0 + vx * vx + vy * vy)
        fx, fy = self._force(u)
        ax = fx - self.drag * s * vx
        ay = fy - self.gravity - self.drag * s * vy
        return np.stack(np.broadcast_arrays(vx, vy, ax, ay), axis=-1)

    def dynamics_scalar(
        self, x: tuple[float, ...], u: tuple[float, ...]
    ) -> tuple[float, float, float, float]:
        # one expression per derivative (the integrators inline it): the operations of
        # dynamics, in its order
        return (
            x[2],
            x[3],
            (u[0] if self.inputs == 2 else math.cos(self.direction) * u[0])
            - self.drag * math.sqrt(1.0 + x[2] * x[2] + x[3] * x[3]) * x[2],
            (u[1] if self.inputs == 2 else math.sin(self.direction) * u[0])
            - self.gravity
            - self.drag * math.sqrt(1.0 + x[2] * x[2] + x[3] * x[3]) * x[3],
        )

    def jacobians(self, x: ArrayLike, u: ArrayLike) -> tuple[FloatArray, FloatArray]:
        x = np.asarray(x, dtype=float)
        u = np.asarray(u, dtype=float)
        lead = np.broadcast_shapes(x.shape[:-1], u.shape[:-1])
        vx, vy = x[..., 2], x[..., 3]
        s = np.sqrt(1.0 + vx * vx + vy * vy)
        d = self.drag
        A = np.zeros(lead + (4, 4))
        A[..., 0, 2] = 1.0
        A[..., 1, 3] = 1.0
        A[..., 2, 2] = -d * (s + vx * vx / s)
        A[..., 2, 3] = -d * vx * vy / s
        A[..., 3, 2] = -d * vx * vy / s
        A[..., 3, 3] = -d * (s + vy * vy / s)
        B = np.zeros(lead + (4, self.inputs))
        if self.inputs == 2:
            B[..., 2, 0] = 1.0
            B[..., 3, 1] = 1.0
        else:
            B[..., 2, 0] = math.cos(self.direction)
            B[..., 3, 0] = math.sin(self.direction)
        return A, B

    # ------------------------------------------------------------------ goal
    def landing(self, x: ArrayLike) -> FloatArray:
        """Landing point :math:`q(T)` of the ball, shape (..., 2)."""
        x = np.asarray(x, dtype=float)
        T = self.flight_time
        qx = x[..., 0] + T * x[..., 2]
        qy = x[..., 1] + T * x[..., 3] - 0.5 * self.gravity * T * T
        return np.stack([qx, qy], axis=-1)

    def goal_margin(self, x: ArrayLike) -> FloatArray:
        q = self.landing(x)
        return np.hypot(q[..., 0] - self.target[0], q[..., 1] - self.target[1]) - self.radius

    def goal_constraints(self, x: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """One smooth constraint, the margin itself, and its gradient: (..., 1), (..., 1, 4)."""
        q = self.landing(x)
        off = q - np.asarray(self.target, dtype=float)
        e = off / np.maximum(np.hypot(off[..., 0], off[..., 1]), 1e-300)[..., None]
        grad = np.concatenate([e, self.flight_time * e], axis=-1)
        return self.goal_margin(x)[..., None], grad[..., None, :]

    def _spread(self, half: FloatArray) -> FloatArray:
        T = self.flight_time
        return np.stack([half[..., 0], half[..., 1], T * half[..., 2], T * half[..., 3]], -1)

    def margin_upper_bound(
        self, centres: ArrayLike, half_widths: ArrayLike
    ) -> tuple[FloatArray, FloatArray]:
        c = np.asarray(centres, dtype=float)
        h = np.abs(np.asarray(half_widths, dtype=float))
        w = self._spread(h)
        reach = np.hypot(w[..., 0] + w[..., 2], w[..., 1] + w[..., 3])
        return self.goal_margin(c) + reach, w

    def margin_lower_bound(self, centres: ArrayLike, half_widths: ArrayLike) -> FloatArray:
        c = np.asarray(centres, dtype=float)
        w = self._spread(np.abs(np.asarray(half_widths, dtype=float)))
        return self.goal_margin(c) - np.hypot(w[..., 0] + w[..., 2], w[..., 1] + w[..., 3])

    def after_transition(self, x: ArrayLike, t: ArrayLike) -> FloatArray:
        x = np.asarray(x, dtype=float)
        t = np.asarray(t, dtype=float)
        qx = x[0] + x[2] * t
        qy = x[1] + x[3] * t - 0.5 * self.gravity * t * t
        return np.stack([qx, qy], axis=-1)[:, None, :]


class NoScalar(PointMassTarget):
    """:class:`PointMassTarget` without the ``dynamics_scalar`` fast path (numpy only)."""

    def __getattribute__(self, name: str):  # type: ignore[no-untyped-def]
        if name == "dynamics_scalar":
            raise AttributeError(name)
        return super().__getattribute__(name)
