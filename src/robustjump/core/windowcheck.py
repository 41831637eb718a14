r"""Checks of a window on the nonlinear model: the continuous state in the goal preimage.

A *window* is a first state ``x_0`` and inputs ``u_0 .. u_{N-1}`` held for ``dt`` each; it
is good when the continuous nonlinear state stays in the goal preimage (goal margin
``<= -tol``) and in a state box over the whole of ``[0, N dt]``, not only at the control
instants.

* :func:`check_window` -- the fast check of :mod:`robustjump.core.scp`: the RK4 step map
  (:func:`robustjump.core.integrate.rollout_scalar`) at the control instants and, between
  them, the state every ``resolution`` seconds integrated from the preceding instant
  (:func:`robustjump.core.integrate.advance`); the exact goal margin at every sample.
* :func:`stays_in_goal`, :func:`window_time_in_goal` -- the independent check: the
  continuous stay from ``x_0`` in the preimage (optionally also a box) on the adaptive
  DOP853 solution
  (:func:`robustjump.core.integrate.interval_solution`), sampled every ``resolution``
  seconds with every exit refined by bisection.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robustjump.core import checks, integrate, limits
from robustjump.core.maneuver import Maneuver
from robustjump.core.record import Record
from robustjump.core.timing import bisect_boundary
from robustjump.errors import ConfigError

__all__ = [
    "WindowCheck",
    "check_window",
    "dense_states",
    "stays_in_goal",
    "window_time_in_goal",
]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class WindowCheck(Record):
    """Verification of a window on the nonlinear model.

    Attributes
    ----------
    ok : bool
        Every sampled continuous state of ``[0, steps * dt]`` is in the preimage and the box.
    steps : int
        Window length checked.
    verified_steps : int
        Longest prefix ``[0, k dt]`` (in whole steps) that passes; ``-1`` if ``x_0`` fails.
    min_margin : float
        Smallest ``-goal_margin`` over the sampled window (``-inf`` for no samples).
    min_box_margin : float
        Smallest distance to the box faces over the sampled window (negative: outside).
    first_failure : float or None
        Earliest failing sample time, s.
    failing_intervals : tuple of int
        Control intervals containing a failing sample.
    resolution : float
        Sampling step, s.
    """

    ok: bool
    steps: int
    verified_steps: int
    min_margin: float
    min_box_margin: float
    first_failure: float | None
    failing_intervals: tuple[int, ...]
    resolution: float

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return {
            "ok": self.ok,
            "steps": self.steps,
            "verified_steps": self.verified_steps,
            "min_margin": self.min_margin,
            "min_box_margin": self.min_box_margin,
            "first_failure": self.first_failure,
            "failing_intervals": list(self.failing_intervals),
            "resolution": self.resolution,
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> WindowCheck:
        """Inverse of :meth:`to_dict`."""
        first = data["first_failure"]
        return cls(
            ok=bool(data["ok"]),
            steps=int(data["steps"]),
            verified_steps=int(data["verified_steps"]),
            min_margin=float(data["min_margin"]),
            min_box_margin=float(data["min_box_margin"]),
            first_failure=None if first is None else float(first),
            failing_intervals=tuple(int(i) for i in data["failing_intervals"]),
            resolution=float(data["resolution"]),
        )


def dense_states(
    system: Maneuver, X: FloatArray, u: FloatArray, dt: float, resolution: float,
    substeps: int = 4,
) -> tuple[FloatArray, FloatArray]:
    """Continuous states every ``resolution`` seconds over a window, in time order.

    Parameters
    ----------
    system : Maneuver
    X : ndarray, shape (N + 1, n)
        States at the control instants.
    u : ndarray, shape (N, m)
        Inputs.
    dt, resolution : float
        Control step and sampling step, s.
    substeps : int
        RK4 steps per interval (each sample is integrated from the preceding instant).

    Returns
    -------
    t : ndarray, shape (T,)
    states : ndarray, shape (T, n)
    """
    checks.maneuver(system, "system")
    N = u.shape[0]
    m = max(1, math.ceil(dt / resolution - 1e-9))
    s = np.arange(1, m) * (dt / m)  # interior offsets within one interval
    times = [np.arange(N + 1) * dt]
    pts = [X]
    if s.size and N:
        start = np.repeat(X[:-1], s.size, axis=0)
        held = np.repeat(u, s.size, axis=0)
        pts.append(integrate.advance(system, start, held, np.tile(s, N), substeps))
        times.append((np.arange(N)[:, None] * dt + s[None, :]).ravel())
    t = np.concatenate(times)
    P = np.concatenate(pts)
    order = np.argsort(t, kind="stable")
    return t[order], P[order]


def check_window(
    system: Maneuver,
    x0: ArrayLike,
    u: ArrayLike,
    dt: float,
    box: FloatArray,
    *,
    resolution: float = 1e-4,
    tol: float = 1e-9,
    substeps: int = 4,
    states: FloatArray | None = None,
) -> WindowCheck:
    """Check a window on the nonlinear model: continuous state in the preimage and the box.

    The window is rolled out with the RK4 step map and the continuous state is sampled every
    ``resolution`` seconds (each sample integrated from the preceding control instant); each
    sample must have goal margin ``<= -tol`` and lie in the closed box.

    Parameters
    ----------
    system : Maneuver
    x0 : array_like, shape (n,)
    u : array_like, shape (N, m) (or (N,) when m = 1)
    dt : float
    box : ndarray, shape (2, n)
        Rows lower and upper corner (already checked).
    resolution : float
        Sampling step, s.
    tol : float
        Required goal margin, in the units of the margin.
    substeps : int
        RK4 steps per interval.
    states : ndarray, shape (N + 1, n), optional
        The RK4 states at the control instants, when the caller has them
        (:func:`robustjump.core.integrate.rollout_scalar` of the window otherwise).

    Returns
    -------
    WindowCheck
    """
    checks.maneuver(system, "system")
    x0 = checks.state(x0, system.state_dim)
    uu = integrate.inputs_array(system, u)
    X = integrate.rollout_scalar(system, x0, uu, dt, substeps) if states is None else states
    t, P = dense_states(system, X, uu, dt, resolution, substeps)
    margin = -np.asarray(system.goal_margin(P), dtype=float)
    box_margin = np.minimum(P - box[0], box[1] - P).min(axis=1)
    good = (margin >= tol) & (box_margin >= 0.0)
    n = uu.shape[0]
    if good.all():
        return WindowCheck(
            True, n, n, float(margin.min()), float(box_margin.min()), None, (), resolution
        )
    bad_t = t[~good]
    first = float(bad_t.min())
    intervals = np.unique(np.clip(np.ceil(bad_t / dt - 1e-9).astype(int) - 1, 0, max(n - 1, 0)))
    verified = int(math.floor(first / dt + 1e-9))
    if first <= 1e-12:
        verified = -1
    elif abs(first - verified * dt) <= 1e-12:
        verified -= 1
    verified = min(verified, n)
    return WindowCheck(
        False,
        n,
        verified,
        float(margin.min()),
        float(box_margin.min()),
        first,
        tuple(int(i) for i in intervals),
        resolution,
    )


# --------------------------------------------------------------------------- adaptive check
def _sets(sets: Any, n: int, dt: float) -> list[tuple[float, FloatArray | None]]:
    """Checked ``(window, box)`` pairs: a window >= 0, s (0: the first state alone), and a
    box of shape (2, n) or None."""
    if isinstance(sets, (str, bytes, dict)) or not hasattr(sets, "__iter__"):
        raise ConfigError(f"sets must be a list of (window, box) pairs, got "
                          f"{type(sets).__name__}")
    out: list[tuple[float, FloatArray | None]] = []
    for i, pair in enumerate(sets):
        if not isinstance(pair, (tuple, list)) or len(pair) != 2:
            raise ConfigError(f"sets[{i}] must be a (window, box) pair")
        w = checks.non_negative(pair[0], f"sets[{i}] window")
        limits.require(f"sets[{i}] window / dt (steps)", count=w / dt, seconds=w / dt * 2e-4)
        box = None if pair[1] is None else checks.array(pair[1], f"sets[{i}] box", (2, n),
                                                        finite=False)
        out.append((w, box))
    return out


def stays_in_goal(
    system: Maneuver,
    x0: ArrayLike,
    u: ArrayLike,
    dt: float,
    sets: Sequence[tuple[float, FloatArray | None]],
    resolution: float = 1e-4,
    rtol: float = 1e-10,
    atol: float = 1e-12,
) -> tuple[list[dict[str, Any]], FloatArray]:
    """Continuous stays from ``x0`` in several sets along one trajectory, the last input held.

    The window's inputs are extended by holding the last one; the trajectory is integrated
    interval by interval (adaptive DOP853, :func:`robustjump.core.integrate.interval_solution`)
    until the state has left every set or every horizon is covered.  In each interval the
    state is sampled every ``resolution`` seconds; an exit is refined by bisection to
    ``resolution * 1e-3``.

    Parameters
    ----------
    system : Maneuver
    x0 : array_like, shape (n,)
    u : array_like, shape (N, m) (or (N,) when m = 1)
    dt : float
        Control step, s.
    sets : sequence of (max_window, box)
        For each set: the longest stay measured, s (0 checks the first state alone), and
        the box (shape (2, n), rows lower and upper corner) the state must also stay in, or
        ``None`` for the goal preimage alone.
    resolution : float
        Sampling step, s.
    rtol, atol : float
        Integrator tolerances.

    Returns
    -------
    stays : list of dict
        One per set: ``duration``, ``t_enter`` (0), ``t_exit``, ``index`` (0),
        ``contains_index``, ``truncated_start`` (the stay starts at ``x0``: true when it is
        inside), ``truncated_end`` (the stay reached the horizon), ``resolution``.
    states : ndarray, shape (K + 1, n)
        The states at the control instants integrated on the way.
    """
    checks.maneuver(system, "system")
    x = checks.state(x0, system.state_dim)
    uu = integrate.inputs_array(system, u)
    dt = checks.step_length(dt)
    resolution = checks.positive(resolution, "resolution")
    rtol, atol = checks.positive(rtol, "rtol"), checks.positive(atol, "atol")
    limits.require("resolution (samples per control step)", count=dt / resolution)
    sets = _sets(sets, system.state_dim, dt)
    n = uu.shape[0]
    last = uu[-1] if n else np.zeros(system.input_dim)

    def member_of(box: FloatArray | None) -> Callable[[FloatArray], NDArray[np.bool_]]:
        def member(y: FloatArray) -> NDArray[np.bool_]:
            inside = np.asarray(system.goal_margin(y), dtype=float) <= 0.0
            if box is not None:
                inside &= np.all((y >= box[0]) & (y <= box[1]), axis=-1)
            return inside

        return member

    members = [member_of(box) for _, box in sets]
    horizons = [max(n, int(math.floor(w / dt + 1e-9)), 1) for w, _ in sets]
    exits: list[tuple[float, bool, bool] | None] = [None] * len(sets)
    active = []
    for i, member in enumerate(members):
        if member(x[None, :])[0]:
            active.append(i)
        else:
            exits[i] = (0.0, False, False)
    states = [x]
    k = 0
    m = max(1, math.ceil(dt / resolution - 1e-9))
    offsets = np.linspace(0.0, dt, m + 1)
    while active:
        sol = integrate.interval_solution(system, x, uu[k] if k < n else last, dt, rtol, atol)
        samples = sol.sol(offsets).T
        samples[0] = x
        goal = np.asarray(system.goal_margin(samples), dtype=float) <= 0.0  # shared by the sets
        for i in list(active):
            box = sets[i][1]
            inside = goal if box is None else goal & np.all(
                (samples >= box[0]) & (samples <= box[1]), axis=-1
            )
            if not inside.all():
                j = int(np.argmin(inside))  # first outside sample
                s = 0.0 if j == 0 else bisect_boundary(
                    members[i], sol.sol, float(offsets[j - 1]), float(offsets[j]),
                    resolution * 1e-3,
                )
                exits[i] = (k * dt + s, True, False)
            elif k + 1 >= horizons[i]:
                exits[i] = ((k + 1) * dt, True, True)
            else:
                continue
            active.remove(i)
        x = np.asarray(sol.y[:, -1], dtype=float)
        states.append(x)
        k += 1
    stays = []
    for ex in exits:
        assert ex is not None
        t_exit, inside, lasts = ex
        stays.append({
            "duration": float(t_exit),
            "t_enter": 0.0,
            "t_exit": float(t_exit),
            "index": 0,
            "contains_index": inside,
            "truncated_start": inside,
            "truncated_end": lasts,
            "resolution": float(resolution),
        })
    return stays, np.array(states)


def window_time_in_goal(
    system: Maneuver,
    x0: ArrayLike,
    u: ArrayLike,
    dt: float,
    max_window: float,
    box: FloatArray | None = None,
    resolution: float = 1e-4,
    rtol: float = 1e-10,
    atol: float = 1e-12,
) -> dict[str, Any]:
    """Continuous stay from ``x0`` in the goal preimage [and the box], the last input held.

    :func:`stays_in_goal` for one set: the stay is measured up to ``max_window`` seconds.
    """
    checks.maneuver(system, "system")
    stays, _ = stays_in_goal(system, x0, u, dt, [(max_window, box)], resolution, rtol, atol)
    return stays[0]
