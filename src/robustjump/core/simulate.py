r"""Nonlinear rollouts of the swing and the time a continuous trajectory spends in a set.

Every function here integrates the swing dynamics of eq. 8,
:math:`mL^2\ddot\theta = -mgL\cos\theta + \tau`, with the torque held constant over each
control interval of length ``dt`` (zero-order hold).  Arrays are time-first: a trajectory
of ``N`` control steps has torques of shape ``(N,)`` and states of shape ``(N + 1, 2)``,
the state at each control instant ``t_k = k dt``.

* :func:`simulate_swing` -- one trajectory with an adaptive 8th-order Runge-Kutta method
  (DOP853), restarted at every control instant so that the torque jumps never fall inside
  a step; optionally with a dense (continuous) output.
* :func:`rollout_batch` -- many trajectories at once with a vectorised fixed-step RK4, for
  Monte-Carlo studies.
* :func:`time_in_set` -- the longest contiguous interval around a control instant during
  which the *continuous* state stays in a set, resolved between the control instants.
* :func:`time_in_preimage` -- the same for the goal preimage of the jump.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.integrate import ode, solve_ivp

from robustjump.errors import ConfigError, DimensionError, RobustJumpError

if TYPE_CHECKING:  # pragma: no cover
    from robustjump.climbing.robot import ClimbingRobot
    from robustjump.core.plan import SwingTrajectory

__all__ = [
    "SwingSimulation",
    "TimeInSet",
    "simulate_swing",
    "rollout_batch",
    "time_in_set",
    "time_in_preimage",
]

FloatArray = NDArray[np.float64]
Member = Callable[[FloatArray, FloatArray], ArrayLike]


# --------------------------------------------------------------------------- checks
def _state(x0: ArrayLike, name: str = "x0") -> FloatArray:
    x = np.asarray(x0, dtype=float)
    if x.shape != (2,):
        raise DimensionError(f"{name} must have shape (2,), got {x.shape}")
    if not np.all(np.isfinite(x)):
        raise ConfigError(f"{name} must be finite, got {x}")
    return x


def _torque(torque: ArrayLike, name: str = "torque") -> FloatArray:
    u = np.asarray(torque, dtype=float)
    if u.ndim != 1:
        raise DimensionError(f"{name} must be one-dimensional (N,), got shape {u.shape}")
    if not np.all(np.isfinite(u)):
        raise ConfigError(f"{name} must be finite")
    return u


def _dt(dt: float) -> float:
    dt = float(dt)
    if not math.isfinite(dt) or dt <= 0.0:
        raise ConfigError(f"dt must be a finite number > 0, got {dt}")
    return dt


# --------------------------------------------------------------------------- one trajectory
@dataclass(frozen=True, eq=False)
class SwingSimulation:
    """A simulated swing under a piecewise-constant torque.

    Attributes
    ----------
    dt : float
        Control step, s.
    torque : ndarray, shape (N,)
        Torque held on ``[k dt, (k + 1) dt)``, N m.
    states : ndarray, shape (N + 1, 2)
        State at every control instant.
    dense : callable or None
        ``dense(t)`` for ``t`` (scalar or array, ``0 <= t <= N dt``) returns the state(s),
        shape ``t.shape + (2,)``; ``None`` unless requested.
    """

    dt: float
    torque: FloatArray
    states: FloatArray
    dense: Callable[[ArrayLike], FloatArray] | None = None

    @property
    def times(self) -> FloatArray:
        """Control instants ``k dt``, shape (N + 1,)."""
        return self.dt * np.arange(self.states.shape[0])


class _PiecewiseDense:
    """Dense output glued from one continuous solution per control interval."""

    def __init__(self, dt: float, pieces: list[Any], states: FloatArray) -> None:
        self.dt = dt
        self.pieces = pieces
        self.states = states

    def __call__(self, t: ArrayLike) -> FloatArray:
        t = np.asarray(t, dtype=float)
        n = len(self.pieces)
        flat = t.reshape(-1)
        if flat.size and (flat.min() < -1e-12 or flat.max() > n * self.dt * (1 + 1e-12) + 1e-12):
            raise ConfigError(f"t must lie in [0, {n * self.dt}], got [{flat.min()}, {flat.max()}]")
        k = np.clip(np.floor(flat / self.dt).astype(int), 0, max(n - 1, 0))
        out = np.empty((flat.size, 2))
        if n == 0:
            out[:] = self.states[0]
            return out.reshape(t.shape + (2,))
        for j in np.unique(k):
            sel = k == j
            out[sel] = self.pieces[j](flat[sel] - j * self.dt).T
        return out.reshape(t.shape + (2,))


def _swing_fun(robot: ClimbingRobot) -> Callable[[float, FloatArray, float], FloatArray]:
    g_over_l = robot.gravity / robot.length
    inv_i = 1.0 / robot.inertia

    def fun(_t: float, x: FloatArray, tau: float) -> FloatArray:
        return np.array([x[1], -g_over_l * math.cos(x[0]) + tau * inv_i])

    return fun


def _dense_interval(
    robot: ClimbingRobot, x: FloatArray, tau: float, dt: float, rtol: float, atol: float
) -> Any:
    """Continuous solution on ``[0, dt]`` from ``x`` under the constant torque ``tau``."""
    sol = solve_ivp(
        _swing_fun(robot),
        (0.0, dt),
        x,
        method="DOP853",
        rtol=rtol,
        atol=atol,
        dense_output=True,
        args=(float(tau),),
    )
    if not sol.success:  # pragma: no cover - smooth bounded dynamics
        raise RobustJumpError(f"swing integration failed: {sol.message}")
    return sol


def simulate_swing(
    robot: ClimbingRobot,
    x0: ArrayLike,
    torque: ArrayLike,
    dt: float,
    rtol: float = 1e-10,
    atol: float = 1e-12,
    dense: bool = False,
) -> SwingSimulation:
    """Integrate the nonlinear swing under a piecewise-constant torque.

    Parameters
    ----------
    robot : ClimbingRobot
        The model (eq. 8).
    x0 : array_like, shape (2,)
        Initial state ``(theta, thetadot)``.
    torque : array_like, shape (N,)
        Torque held over each control interval, N m (not clipped to the torque limit).
    dt : float
        Control step, s.
    rtol, atol : float
        Tolerances of the adaptive DOP853 integrator.
    dense : bool
        Also return a continuous solution (slower).

    Returns
    -------
    SwingSimulation
    """
    x = _state(x0)
    u = _torque(torque)
    dt = _dt(dt)
    n = u.size
    states = np.empty((n + 1, 2))
    states[0] = x
    if dense:
        pieces = []
        for k in range(n):
            sol = _dense_interval(robot, states[k], u[k], dt, rtol, atol)
            pieces.append(sol.sol)
            states[k + 1] = sol.y[:, -1]
        return SwingSimulation(dt, u, states, _PiecewiseDense(dt, pieces, states))
    fun = _swing_fun(robot)
    solver = ode(lambda t, y, tau: fun(t, y, tau)).set_integrator(
        "dop853", rtol=rtol, atol=atol, nsteps=100000
    )
    for k in range(n):
        solver.set_initial_value(states[k], 0.0).set_f_params(float(u[k]))
        states[k + 1] = solver.integrate(dt)
        if not solver.successful():  # pragma: no cover - smooth bounded dynamics
            raise RobustJumpError(f"swing integration failed in control interval {k}")
    return SwingSimulation(dt, u, states, None)


# --------------------------------------------------------------------------- many at once
def rollout_batch(
    robot: ClimbingRobot,
    x0: ArrayLike,
    torque: ArrayLike,
    dt: float,
    substeps: int = 4,
) -> FloatArray:
    """Roll out many swings at once with a fixed-step RK4 (vectorised over trajectories).

    Parameters
    ----------
    robot : ClimbingRobot
        The model (eq. 8).
    x0 : array_like, shape (k, 2)
        Initial states.
    torque : array_like, shape (k, N) or (N,)
        Torques per trajectory, or one sequence shared by every trajectory.
    dt : float
        Control step, s.
    substeps : int
        RK4 steps per control interval (local error of order ``(dt/substeps)^5``).

    Returns
    -------
    ndarray, shape (k, N + 1, 2)
        States at the control instants, time-first per trajectory.
    """
    x = np.asarray(x0, dtype=float)
    if x.ndim != 2 or x.shape[1] != 2:
        raise DimensionError(f"x0 must have shape (k, 2), got {x.shape}")
    u = np.asarray(torque, dtype=float)
    k = x.shape[0]
    if u.ndim == 1:
        u = np.broadcast_to(u, (k, u.size))
    elif u.ndim != 2 or u.shape[0] != k:
        raise DimensionError(f"torque must have shape ({k}, N) or (N,), got {u.shape}")
    dt = _dt(dt)
    if isinstance(substeps, bool) or int(substeps) != substeps or substeps < 1:
        raise ConfigError(f"substeps must be an integer >= 1, got {substeps!r}")
    h = dt / int(substeps)
    g_over_l = robot.gravity / robot.length
    acc = u / robot.inertia
    n = u.shape[1]
    out = np.empty((k, n + 1, 2))
    out[:, 0] = x
    th, om = x[:, 0].copy(), x[:, 1].copy()
    for j in range(n):
        a = acc[:, j]
        for _ in range(int(substeps)):
            k1t, k1o = om, a - g_over_l * np.cos(th)
            k2t = om + 0.5 * h * k1o
            k2o = a - g_over_l * np.cos(th + 0.5 * h * k1t)
            k3t = om + 0.5 * h * k2o
            k3o = a - g_over_l * np.cos(th + 0.5 * h * k2t)
            k4t = om + h * k3o
            k4o = a - g_over_l * np.cos(th + h * k3t)
            th = th + (h / 6.0) * (k1t + 2.0 * k2t + 2.0 * k3t + k4t)
            om = om + (h / 6.0) * (k1o + 2.0 * k2o + 2.0 * k3o + k4o)
        out[:, j + 1, 0] = th
        out[:, j + 1, 1] = om
    return out


# --------------------------------------------------------------------------- time in a set
@dataclass(frozen=True)
class TimeInSet:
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
    out = np.asarray(member(x[..., 0], x[..., 1]), dtype=bool)
    if out.shape != x.shape[:-1]:
        raise DimensionError(
            f"member must return one bool per state, shape {x.shape[:-1]}, got {out.shape}"
        )
    return out


def _bisect(member: Member, sol: Any, s_in: float, s_out: float, tol: float) -> float:
    """Boundary between ``s_in`` (inside) and ``s_out`` (outside) of one interval."""
    while abs(s_out - s_in) > tol:
        mid = 0.5 * (s_in + s_out)
        if _members(member, sol(mid).reshape(1, 2))[0]:
            s_in = mid
        else:
            s_out = mid
    return 0.5 * (s_in + s_out)


def _first_exit(
    robot: ClimbingRobot,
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
    sol = _dense_interval(robot, states[k], u[k], dt, rtol, atol).sol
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
    return _bisect(member, sol, float(s[j - 1]), float(s[j]), resolution * 1e-3)


def time_in_set(
    robot: ClimbingRobot,
    x0: ArrayLike,
    torque: ArrayLike,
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
    robot : ClimbingRobot
        The model (eq. 8).
    x0 : array_like, shape (2,)
        State at instant 0.
    torque : array_like, shape (N,)
        Piecewise-constant torque.
    dt : float
        Control step, s.
    index : int
        Control instant ``0 <= index <= N`` the stay must contain.
    member : callable
        ``member(theta, thetadot)`` -> bool array of the same shape (vectorised).
    resolution : float
        Sampling step between control instants, s.
    rtol, atol : float
        Integrator tolerances.
    states : array_like, shape (N + 1, 2), optional
        The states at the control instants under ``torque`` from ``x0``, as
        ``simulate_swing(robot, x0, torque, dt, rtol, atol).states`` returns them (so
        several sets can be measured on one rollout); computed when omitted.

    Returns
    -------
    TimeInSet
    """
    x0 = _state(x0)
    u = _torque(torque)
    dt = _dt(dt)
    n = u.size
    if isinstance(index, bool) or int(index) != index or not 0 <= index <= n:
        raise ConfigError(f"index must be an integer in [0, {n}], got {index!r}")
    index = int(index)
    resolution = float(resolution)
    if not math.isfinite(resolution) or resolution <= 0.0:
        raise ConfigError(f"resolution must be a finite number > 0, got {resolution}")
    if states is None:
        states = simulate_swing(robot, x0, u, dt, rtol=rtol, atol=atol).states
    else:
        states = np.asarray(states, dtype=float)
        if states.shape != (n + 1, 2):
            raise DimensionError(f"states must have shape ({n + 1}, 2), got {states.shape}")
        if not np.allclose(states[0], x0, rtol=0.0, atol=1e-12):
            raise ConfigError(f"states[0] = {states[0]} must equal x0 = {x0}")
    if not _members(member, states[index].reshape(1, 2))[0]:
        return TimeInSet(0.0, 0.0, 0.0, index, False, False, False, resolution)

    t_exit: float | None = None
    for k in range(index, n):
        s = _first_exit(robot, states, u, dt, k, True, member, resolution, rtol, atol)
        if s is not None:
            t_exit = (k - index) * dt + s
            break
    truncated_end = t_exit is None
    if t_exit is None:
        t_exit = (n - index) * dt

    t_enter: float | None = None
    for k in range(index - 1, -1, -1):
        s = _first_exit(robot, states, u, dt, k, False, member, resolution, rtol, atol)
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


def time_in_preimage(
    robot: ClimbingRobot,
    traj: SwingTrajectory,
    index: int | None = None,
    *,
    max_window: float | None = None,
    resolution: float = 1e-4,
) -> TimeInSet:
    """Time the continuous trajectory spends in the true goal preimage around an instant.

    Membership is the exact catch test of :func:`robustjump.climbing.preimage.in_preimage`
    (catch distance <= epsilon).

    Parameters
    ----------
    robot : ClimbingRobot
        The model and the jump.
    traj : SwingTrajectory
        The trajectory.
    index : int, optional
        Control instant; defaults to ``traj.detach_index``.
    max_window : float, optional
        If given, first extend the trajectory past the detach instant with its last torque
        held (:meth:`SwingTrajectory.extended`), so that the stay after the detach instant
        is not cut short by the end of the trajectory.
    resolution : float
        See :func:`time_in_set`.
    """
    from robustjump.climbing.preimage import in_preimage

    if max_window is not None:
        traj = traj.extended(robot, max_window)
    index = traj.detach_index if index is None else index

    def member(theta: FloatArray, thetadot: FloatArray) -> NDArray[np.bool_]:
        return np.asarray(in_preimage(robot, theta, thetadot), dtype=bool)

    return time_in_set(
        robot, traj.start, traj.torque, traj.dt, index, member, resolution=resolution
    )
