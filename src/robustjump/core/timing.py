r"""The time a continuous trajectory spends in a set, resolved between the control instants.

A plan is a piecewise-constant input held over control intervals of length ``dt``; the
state is only *known* at the control instants, but a transition may be commanded at any
time in between (jitter).  :func:`time_in_set` measures the longest contiguous interval
around a control instant during which the *continuous* state stays in a set, for a system
of any state dimension: the nonlinear dynamics are integrated in every control interval
with a dense (continuous) solution (:func:`robustjump.core.integrate.interval_solution`,
DOP853), sampled at a spacing of at most ``resolution`` and every change of membership is
refined by bisection.  :func:`time_in_goal` does this for the goal preimage
:math:`\{x : m(x) \le 0\}` of a :class:`~robustjump.core.maneuver.Maneuver`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robustjump.core import checks
from robustjump.core.integrate import inputs_array, interval_solution, simulate
from robustjump.core.maneuver import Maneuver
from robustjump.core.record import Record
from robustjump.errors import ConfigError, DimensionError

__all__ = [
    "TimeInSet",
    "Member",
    "PlanLike",
    "time_in_set",
    "bisect_boundary",
    "in_goal",
    "time_in_goal",
]

FloatArray = NDArray[np.float64]
#: ``member(x)`` for states ``x`` of shape ``(..., n)`` returns bools of shape ``(...)``.
Member = Callable[[FloatArray], ArrayLike]


@dataclass(frozen=True)
class TimeInSet(Record):
    """The longest contiguous stay in a set around one control instant.

    Times are relative to the instant ``index * dt`` (``t_enter <= 0 <= t_exit``).

    Attributes
    ----------
    duration : float
        ``t_exit - t_enter``, s; 0 when the state at the instant is outside the set.
    t_enter, t_exit : float
        When the continuous state enters and leaves the set, s.
    index : int
        The control instant.
    contains_index : bool
        Whether the state at the instant itself is in the set.
    truncated_start, truncated_end : bool
        Whether the stay reaches the first / last instant of the trajectory (then the true
        stay may be longer than reported).
    resolution : float
        Sampling step of the continuous state between control instants, s; crossings are
        refined by bisection to ``resolution * 1e-3``.
    """

    duration: float
    t_enter: float
    t_exit: float
    index: int
    contains_index: bool
    truncated_start: bool
    truncated_end: bool
    resolution: float

    @property
    def truncated(self) -> bool:
        """Whether either end of the trajectory cut the stay short."""
        return self.truncated_start or self.truncated_end

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict of every field."""
        return {
            "duration": self.duration,
            "t_enter": self.t_enter,
            "t_exit": self.t_exit,
            "index": self.index,
            "contains_index": self.contains_index,
            "truncated_start": self.truncated_start,
            "truncated_end": self.truncated_end,
            "resolution": self.resolution,
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> TimeInSet:
        """Inverse of :meth:`to_dict`."""
        return cls(
            duration=float(data["duration"]),
            t_enter=float(data["t_enter"]),
            t_exit=float(data["t_exit"]),
            index=int(data["index"]),
            contains_index=bool(data["contains_index"]),
            truncated_start=bool(data["truncated_start"]),
            truncated_end=bool(data["truncated_end"]),
            resolution=float(data["resolution"]),
        )


def _members(member: Member, x: FloatArray) -> NDArray[np.bool_]:
    out = np.asarray(member(x), dtype=bool)
    if out.shape != x.shape[:-1]:
        raise DimensionError(
            f"member must return one bool per state, shape {x.shape[:-1]}, got {out.shape}"
        )
    return out


def bisect_boundary(member: Member, sol: Any, s_in: float, s_out: float, tol: float) -> float:
    """Boundary between ``s_in`` (inside the set) and ``s_out`` (outside) of one interval.

    ``sol(s)`` is the continuous state at local time ``s``; the bracket is halved until it
    is at most ``tol`` wide, and its middle returned.
    """
    checks.callback(member, "member", optional=False)
    checks.callback(sol, "sol", optional=False)
    s_in, s_out = checks.finite(s_in, "s_in"), checks.finite(s_out, "s_out")
    tol = checks.positive(tol, "tol")
    while abs(s_out - s_in) > tol:
        mid = 0.5 * (s_in + s_out)
        if _members(member, np.asarray(sol(mid), float).reshape(1, -1))[0]:
            s_in = mid
        else:
            s_out = mid
    return 0.5 * (s_in + s_out)


def _first_exit(
    system: Maneuver,
    states: FloatArray,
    u: FloatArray,
    dt: float,
    k: int,
    forward: bool,
    member: Member,
    resolution: float,
    rtol: float,
    atol: float,
) -> float | None:
    """Exit time from the set inside interval ``k`` (local time in ``[0, dt]``), scanning
    forward from its start or backward from its end; ``None`` if it stays inside."""
    sol = interval_solution(system, states[k], u[k], dt, rtol, atol).sol
    m = max(1, math.ceil(dt / resolution - 1e-9))
    s = np.linspace(0.0, dt, m + 1)
    if not forward:
        s = s[::-1]
    x = sol(s).T
    x[0] = states[k] if forward else states[k + 1]
    inside = _members(member, x)
    if inside.all():
        return None
    j = int(np.argmin(inside))  # first outside sample along the scan
    if j == 0:  # the scan starts on the boundary
        return float(s[0])
    return bisect_boundary(member, sol, float(s[j - 1]), float(s[j]), resolution * 1e-3)


def time_in_set(
    system: Maneuver,
    x0: ArrayLike,
    u: ArrayLike,
    dt: float,
    index: int,
    member: Member,
    resolution: float = 1e-4,
    rtol: float = 1e-10,
    atol: float = 1e-12,
    *,
    states: ArrayLike | None = None,
) -> TimeInSet:
    """Longest contiguous interval around instant ``index`` with the state in a set.

    The continuous nonlinear state is integrated in every control interval (DOP853 dense
    output), sampled at a spacing of at most ``resolution`` and every change of membership
    is refined by bisection, so that excursions between two control instants are seen.
    The search walks outwards from the instant, interval by interval, and stops at the
    first exit on each side.

    Parameters
    ----------
    system : Maneuver
    x0 : array_like, shape (n,)
        State at instant 0.
    u : array_like, shape (N, m) (or (N,) when ``m = 1``)
        Piecewise-constant input.
    dt : float
        Control step, s.
    index : int
        Control instant ``0 <= index <= N`` the stay must contain.
    member : callable
        ``member(x)`` for states of shape ``(..., n)`` -> bools of shape ``(...)``.
    resolution : float
        Sampling step between control instants, s.
    rtol, atol : float
        Integrator tolerances.
    states : array_like, shape (N + 1, n), optional
        The states at the control instants under ``u`` from ``x0``, as
        ``integrate.simulate(system, x0, u, dt, rtol, atol).states`` returns them (so
        several sets can be measured on one rollout); computed when omitted.

    Returns
    -------
    TimeInSet
    """
    checks.maneuver(system, "system")
    n_x = system.state_dim
    x0 = checks.state(x0, n_x)
    uu = inputs_array(system, u)
    dt = checks.step_length(dt)
    n = uu.shape[0]
    if isinstance(index, bool) or int(index) != index or not 0 <= index <= n:
        raise ConfigError(f"index must be an integer in [0, {n}], got {index!r}")
    index = int(index)
    resolution = checks.positive(resolution, "resolution")
    if states is None:
        X = simulate(system, x0, uu, dt, rtol=rtol, atol=atol).states
    else:
        X = np.asarray(states, dtype=float)
        if X.shape != (n + 1, n_x):
            raise DimensionError(f"states must have shape ({n + 1}, {n_x}), got {X.shape}")
        if not np.allclose(X[0], x0, rtol=0.0, atol=1e-12):
            raise ConfigError(f"states[0] = {X[0]} must equal x0 = {x0}")
    if not _members(member, X[index].reshape(1, n_x))[0]:
        return TimeInSet(0.0, 0.0, 0.0, index, False, False, False, resolution)

    t_exit: float | None = None
    for k in range(index, n):
        s = _first_exit(system, X, uu, dt, k, True, member, resolution, rtol, atol)
        if s is not None:
            t_exit = (k - index) * dt + s
            break
    truncated_end = t_exit is None
    if t_exit is None:
        t_exit = (n - index) * dt

    t_enter: float | None = None
    for k in range(index - 1, -1, -1):
        s = _first_exit(system, X, uu, dt, k, False, member, resolution, rtol, atol)
        if s is not None:
            t_enter = (k - index) * dt + s
            break
    truncated_start = t_enter is None
    if t_enter is None:
        t_enter = -index * dt
    return TimeInSet(
        duration=float(t_exit - t_enter),
        t_enter=float(t_enter),
        t_exit=float(t_exit),
        index=index,
        contains_index=True,
        truncated_start=truncated_start,
        truncated_end=truncated_end,
        resolution=resolution,
    )


class PlanLike(Protocol):
    """What :func:`time_in_goal` reads of a plan (e.g. :class:`robustjump.core.plan.Plan`)."""

    @property
    def dt(self) -> float: ...

    @property
    def start(self) -> Any: ...

    @property
    def torque(self) -> Any: ...

    @property
    def detach_index(self) -> int: ...

    def extended(self, system: Any, max_window: float) -> Any: ...


def in_goal(system: Maneuver) -> Member:
    """Membership of the goal preimage: ``member(x) = system.goal_margin(x) <= 0``."""

    def member(x: FloatArray) -> NDArray[np.bool_]:
        return np.asarray(system.goal_margin(x), dtype=float) <= 0.0

    return member


def time_in_goal(
    system: Maneuver,
    plan: PlanLike,
    index: int | None = None,
    *,
    max_window: float | None = None,
    resolution: float = 1e-4,
) -> TimeInSet:
    """Time the continuous trajectory of a plan spends in the goal preimage around an instant.

    Membership is ``system.goal_margin(x) <= 0`` (for the climbing robot: catch distance
    <= catch radius, the exact catch test).

    Parameters
    ----------
    system : Maneuver
    plan : plan-like
        Anything with ``dt``, ``start``, ``torque`` (the input, (N, m) or (N,)),
        ``detach_index`` and ``extended(system, max_window)``.
    index : int, optional
        Control instant; defaults to ``plan.detach_index``.
    max_window : float, optional
        If given, first extend the plan past the detach instant with its last input held
        (``plan.extended``), so that the stay after the detach instant is not cut short by
        the end of the trajectory.
    resolution : float
        See :func:`time_in_set`.
    """
    checks.maneuver(system, "system")
    if max_window is not None:
        plan = plan.extended(system, max_window)
    index = plan.detach_index if index is None else index
    return time_in_set(
        system, plan.start, plan.torque, plan.dt, index, in_goal(system), resolution=resolution
    )
