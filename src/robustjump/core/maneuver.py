r"""The maneuver contract: a system with one timed discrete transition.

The method of robustjump works for any system that moves under a bounded input and, at a
commanded instant, makes one discrete transition (a robot lets go of a peg, a gripper
releases a ball) whose success depends only on the state at that instant.  The core knows
such a system only through the :class:`Maneuver` protocol below; the climbing robot
(:class:`robustjump.climbing.robot.ClimbingRobot`) is its first implementation.

Conventions
-----------
* The state is a vector :math:`x \in \mathbb R^n`, the input :math:`u \in \mathbb R^m`.
  Every method is vectorised over leading axes: ``x`` has shape ``(..., n)``, ``u`` shape
  ``(..., m)``, and the leading shapes broadcast.
* Some state coordinates may be angles (period :math:`2\pi`); ``angle_coordinates``
  names them so that sets, windows and figures can wrap them.
* The goal margin :math:`m(x)` is :math:`\le 0` exactly when a transition at :math:`x`
  succeeds (for the climber: catch distance minus the catch radius, in metres).  The *goal
  preimage* is :math:`\{x : m(x) \le 0\}`.
* A certified local bound on :math:`m` over axis-aligned boxes lets the core prove that a
  set lies inside the preimage (:meth:`Maneuver.margin_upper_bound`) or that a cell misses it
  (:meth:`Maneuver.margin_lower_bound`).
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robustjump.core import checks
from robustjump.errors import ConfigError, DimensionError

__all__ = ["Maneuver", "input_bounds", "check_maneuver", "wrap_angles"]

FloatArray = NDArray[np.float64]


@runtime_checkable
class Maneuver(Protocol):
    """What the core needs to know of a system with one timed transition.

    Attributes
    ----------
    state_dim : int
        :math:`n`.
    input_dim : int
        :math:`m`.
    angle_coordinates : tuple of int
        Indices of the state coordinates that are angles (period :math:`2\\pi`).
    state_names, input_names : tuple of str
        Short names, one per coordinate (column headers of plan files, axis labels).
    state_units, input_units : tuple of str
        Units, one per coordinate.
    input_lower, input_upper : ndarray, shape (m,)
        Bounds of the input; :math:`u_{lo} < u_{hi}` elementwise.
    """

    @property
    def state_dim(self) -> int: ...

    @property
    def input_dim(self) -> int: ...

    @property
    def angle_coordinates(self) -> tuple[int, ...]: ...

    @property
    def state_names(self) -> tuple[str, ...]: ...

    @property
    def input_names(self) -> tuple[str, ...]: ...

    @property
    def state_units(self) -> tuple[str, ...]: ...

    @property
    def input_units(self) -> tuple[str, ...]: ...

    @property
    def input_lower(self) -> FloatArray: ...

    @property
    def input_upper(self) -> FloatArray: ...

    def dynamics(self, x: ArrayLike, u: ArrayLike) -> FloatArray:
        r"""Continuous dynamics :math:`\dot x = f(x, u)`, shape ``(..., n)``."""
        ...

    def jacobians(self, x: ArrayLike, u: ArrayLike) -> tuple[FloatArray, FloatArray]:
        r""":math:`\partial f/\partial x` ``(..., n, n)`` and :math:`\partial f/\partial u`
        ``(..., n, m)``."""
        ...

    def goal_margin(self, x: ArrayLike) -> FloatArray:
        r"""Goal margin :math:`m(x)`, shape ``x.shape[:-1]``; :math:`\le 0` iff success."""
        ...

    def goal_constraints(self, x: ArrayLike) -> tuple[FloatArray, FloatArray]:
        r"""Local linear constraints whose conjunction is the goal preimage near each state.

        For every state ``x`` (shape ``(..., n)``) a few smooth constraints, linearised:
        near ``x`` the goal preimage is :math:`\{x + \delta : g(x) + G(x)\,\delta \le 0\}`
        (all rows), in the units of the goal margin so that tightening every row by the
        same amount tightens the preimage evenly.  The model need not be the Taylor
        expansion at ``x``: a tangent plane at the nearest boundary point is better (for
        the climber: the tangent lines of the band's two boundaries, signed offset
        :math:`s \mp \varepsilon`; for a throw: :math:`\pm(x_{cross} - x_T) - w`).
        Sequential convex programming (:mod:`robustjump.core.scp`) uses it.

        Returns
        -------
        values : ndarray, shape (..., c)
            :math:`g(x)`.
        gradients : ndarray, shape (..., c, n)
            :math:`G(x)`.
        """
        ...

    def margin_upper_bound(
        self, centres: ArrayLike, half_widths: ArrayLike
    ) -> tuple[FloatArray, FloatArray]:
        r"""Certified upper bound of :math:`m` over boxes ``centre +- half_width``.

        Parameters
        ----------
        centres, half_widths : array_like, shape (k, n)

        Returns
        -------
        upper : ndarray, shape (k,)
            :math:`m(x) \le` ``upper`` for every ``x`` of each box.
        weights : ndarray, shape (k, n)
            How much each coordinate's half-width adds to ``upper`` (the core splits a box
            along its largest weight).
        """
        ...

    def margin_lower_bound(self, centres: ArrayLike, half_widths: ArrayLike) -> FloatArray:
        r"""Certified lower bound of :math:`m` over boxes, shape (k,).

        A box whose bound is ``> 0`` has no state in the goal preimage.
        """
        ...

    def after_transition(self, x: ArrayLike, t: ArrayLike) -> FloatArray:
        """The motion after a transition at ``x``: positions of the bodies ``t`` s later.

        Parameters
        ----------
        x : array_like, shape (n,)
            State at the transition.
        t : array_like, shape (T,)
            Times after the transition, s.

        Returns
        -------
        ndarray, shape (T, k, 2)
            Planar positions of the ``k`` points the system draws (for the climber: its
            two ends; for a throw: the ball), m.
        """
        ...


def input_bounds(system: Maneuver) -> tuple[FloatArray, FloatArray]:
    """``(input_lower, input_upper)`` as float arrays of shape (m,)."""
    checks.maneuver(system, "system")
    lo = np.asarray(system.input_lower, dtype=float).reshape(system.input_dim)
    hi = np.asarray(system.input_upper, dtype=float).reshape(system.input_dim)
    return lo, hi


def wrap_angles(system: Maneuver, x: ArrayLike, centre: ArrayLike | None = None) -> FloatArray:
    r"""``x`` with its angle coordinates wrapped into :math:`[c - \pi, c + \pi)`.

    ``centre`` (shape (n,)) defaults to zero.
    """
    checks.maneuver(system, "system")
    out = checks.array(x, "x", finite=False).copy()
    if out.shape[-1:] != (system.state_dim,):
        raise DimensionError(f"x must have last dimension {system.state_dim}, got {out.shape}")
    idx = list(system.angle_coordinates)
    if not idx:
        return out
    c = np.zeros(system.state_dim) if centre is None else checks.state(
        centre, system.state_dim, "centre")
    out[..., idx] = c[idx] + np.mod(out[..., idx] - c[idx] + np.pi, 2.0 * np.pi) - np.pi
    return out


def check_maneuver(system: object, at: ArrayLike | None = None) -> Maneuver:
    """Check that ``system`` honours the :class:`Maneuver` contract and return it.

    Calls every method once at the state ``at`` (zeros by default) with the input at the
    middle of its bounds and checks the shapes and the finiteness of what comes back.

    Raises
    ------
    ConfigError
        If a member is missing, the bounds are not ordered, or a value is not finite.
    DimensionError
        If a method returns an array of the wrong shape.
    """
    if not isinstance(system, Maneuver):
        missing = [
            name
            for name in (
                "state_dim", "input_dim", "angle_coordinates", "state_names", "input_names",
                "state_units", "input_units", "input_lower", "input_upper", "dynamics",
                "jacobians", "goal_margin", "goal_constraints", "margin_upper_bound",
                "margin_lower_bound",
                "after_transition",
            )
            if not hasattr(system, name)
        ]
        raise ConfigError(
            f"{type(system).__name__} is not a Maneuver: it lacks {', '.join(missing)}"
        )
    n, m = int(system.state_dim), int(system.input_dim)
    if n < 1 or m < 1:
        raise ConfigError(f"state_dim and input_dim must be >= 1, got {n} and {m}")
    for name, size in (
        ("state_names", n), ("state_units", n), ("input_names", m), ("input_units", m)
    ):
        if len(getattr(system, name)) != size:
            raise DimensionError(f"{name} must have {size} entries")
    if any(not 0 <= i < n for i in system.angle_coordinates):
        raise ConfigError(f"angle_coordinates must index the {n} state coordinates")
    lo, hi = input_bounds(system)
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)) and np.all(lo < hi)):
        raise ConfigError(f"input bounds must be finite with lower < upper, got {lo}, {hi}")
    x = np.zeros(n) if at is None else checks.state(at, n, "at")
    u = 0.5 * (lo + hi)
    f = np.asarray(system.dynamics(x, u))
    A, B = system.jacobians(x, u)
    for name, arr, shape in (
        ("dynamics", f, (n,)), ("jacobians[0]", np.asarray(A), (n, n)),
        ("jacobians[1]", np.asarray(B), (n, m)),
    ):
        if arr.shape != shape:
            raise DimensionError(f"{name} must return shape {shape}, got {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise ConfigError(f"{name} returned a non-finite value at x = {x}")
    margin = np.asarray(system.goal_margin(x[None, :]))
    if margin.shape != (1,):
        raise DimensionError(f"goal_margin must return shape (1,), got {margin.shape}")
    return system
