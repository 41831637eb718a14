"""How long a plan stays in a set, measured on the linear and on the nonlinear model.

:func:`evaluate_plan` runs a plan (start state and piecewise-constant torque) on the
nonlinear swing and on the local linear model, and measures the longest contiguous time
around the middle of its window that each stays in the convex subset, and that the
nonlinear model stays in the true goal preimage.  It returns an :class:`EvaluatedPlan`:
the :class:`~robustjump.core.plan.Plan` as measured and its :class:`PlanMetrics` (together
the plan's entry of ``summary.json``), and the :class:`PlanCurves` the figures draw.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.linalg import expm

from robustjump.climbing.preimage import in_preimage
from robustjump.climbing.robot import ClimbingRobot
from robustjump.core import checks
from robustjump.core.integrate import simulate
from robustjump.core.plan import Plan
from robustjump.core.polytope import Polytope
from robustjump.core.record import Record
from robustjump.core.systems import ContinuousAffineSystem
from robustjump.core.timing import time_in_set
from robustjump.errors import ConfigError

__all__ = [
    "EvaluatedPlan",
    "PlanCurves",
    "PlanMetrics",
    "evaluate_plan",
    "linear_time_in_set",
    "rounded",
]

FloatArray = NDArray[np.float64]


def rounded(x: float, nd: int = 10) -> float:
    """``x`` as a float rounded to ``nd`` decimals (the precision ``summary.json`` keeps)."""
    value = checks.real(x, "x")
    if np.ndim(value) != 0:
        raise ConfigError(f"x must be a number, got an array of shape {np.shape(value)}")
    return float(round(float(value), checks.integer(nd, "nd", -400, 400)))


# --------------------------------------------------------------------------- linear model
def linear_time_in_set(
    csys: Any,
    x_start: ArrayLike,
    torque: ArrayLike,
    dt: float,
    index: int,
    member: Callable[[FloatArray], NDArray[np.bool_]],
    resolution: float = 1e-4,
) -> tuple[float, FloatArray, FloatArray]:
    """Time the continuous-time *linear* model stays in a set around control instant ``index``.

    The affine model ``xdot = A x + B u + c`` is propagated exactly (matrix exponential)
    on a grid of spacing ``dt / ceil(dt / resolution)`` under the piecewise-constant
    ``torque``; the longest run of grid points in the set that contains instant ``index``
    gives the duration.

    Parameters
    ----------
    csys : ContinuousAffineSystem
        Anything with arrays ``A`` (n, n), ``B`` (n, m) and ``c`` (n,).
    x_start : array_like, shape (n,)
        State at the first control instant.
    torque : array_like, shape (N,) or (N, m)
        Inputs held over each control step.
    dt : float
        Control step, s.
    index : int
        Control instant about which the stay is measured.
    member : callable
        ``member(states)`` -> bool array, for states of shape (k, n).
    resolution : float
        Largest spacing of the fine grid, s.

    Returns
    -------
    duration : float
        Seconds (0 when the state at ``index`` is outside the set).
    t : ndarray
        The fine time grid, s.
    states : ndarray, shape (len(t), n)
        The linear model's states on that grid.
    """
    checks.callback(member, "member", optional=False)
    checks.protocol(csys, "csys", "an affine system (arrays A, B, c)", ("A", "B", "c"))
    dt = checks.step_length(dt)
    resolution = checks.positive(resolution, "resolution")
    n_sub = max(1, math.ceil(dt / resolution - 1e-9))
    h = dt / n_sub
    A, B, c = np.asarray(csys.A), np.asarray(csys.B), np.asarray(csys.c)
    nx, nu = B.shape
    u = np.asarray(torque, float).reshape(-1, nu)
    M = np.zeros((nx + nu + 1, nx + nu + 1))
    M[:nx, :nx] = A
    M[:nx, nx : nx + nu] = B
    M[:nx, -1] = c
    E = expm(M * h)
    Ad, Bd, cd = E[:nx, :nx], E[:nx, nx : nx + nu], E[:nx, -1]
    x = np.asarray(x_start, float).copy()
    out: FloatArray = np.empty((u.shape[0] * n_sub + 1, nx))
    out[0] = x
    k = 0
    for j in range(u.shape[0]):
        uj = u[j]
        for _ in range(n_sub):
            x = Ad @ x + Bd @ uj + cd
            k += 1
            out[k] = x
    t: FloatArray = np.arange(out.shape[0], dtype=float) * h
    inside = np.asarray(member(out), bool)
    i0 = index * n_sub
    if i0 >= inside.size or not inside[i0]:
        return 0.0, t, out
    lo = i0
    while lo > 0 and inside[lo - 1]:
        lo -= 1
    hi = i0
    while hi + 1 < inside.size and inside[hi + 1]:
        hi += 1
    return float((hi - lo) * h), t, out


# --------------------------------------------------------------------------- results
@dataclass(frozen=True)
class PlanMetrics(Record):
    """What :func:`evaluate_plan` measured on one plan.

    With the plan's :meth:`~robustjump.core.plan.Plan.compact_dict` it makes the plan's
    entry of ``summary.json`` (:meth:`EvaluatedPlan.summary_entry`).

    Attributes
    ----------
    time_in_subset_linear, time_in_subset_nonlinear, time_in_preimage_nonlinear : float
        Longest contiguous time, around the middle of the window, that the linear model,
        resp. the nonlinear model, stays in the convex subset, and that the nonlinear model
        stays in the true goal preimage, s (resolved to 1e-4 s).
    max_linear_deviation : float
        Largest ``|x_nonlinear - x_linear|`` (infinity norm) over the window.
    extra : dict
        Further JSON-ready entries of the plan's ``summary.json`` record.
    """

    time_in_subset_linear: float
    time_in_subset_nonlinear: float
    time_in_preimage_nonlinear: float
    max_linear_deviation: float
    extra: dict[str, Any] = field(default_factory=dict)

    _KEYS = (
        "time_in_subset_linear", "time_in_subset_nonlinear", "time_in_preimage_nonlinear",
        "max_linear_deviation",
    )

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict with the keys of ``summary.json``."""
        return {
            "time_in_subset_linear": self.time_in_subset_linear,
            "time_in_subset_nonlinear": self.time_in_subset_nonlinear,
            "time_in_preimage_nonlinear": self.time_in_preimage_nonlinear,
            "max_linear_deviation": self.max_linear_deviation,
            **self.extra,
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> PlanMetrics:
        """Inverse of :meth:`to_dict` (keys beyond the fixed ones go to ``extra``; the
        plan's own keys of a ``summary.json`` entry are skipped)."""
        plan_keys = ("dt", "start", "torque", "window_start_index", "window_steps")
        return cls(
            time_in_subset_linear=float(data["time_in_subset_linear"]),
            time_in_subset_nonlinear=float(data["time_in_subset_nonlinear"]),
            time_in_preimage_nonlinear=float(data["time_in_preimage_nonlinear"]),
            max_linear_deviation=float(data["max_linear_deviation"]),
            extra={k: v for k, v in data.items() if k not in (*cls._KEYS, *plan_keys)},
        )


@dataclass(frozen=True, eq=False)
class PlanCurves(Record):
    """The trajectories of one plan that the figures draw.

    Attributes
    ----------
    nonlinear : ndarray, shape (N + 1, 2)
        Nonlinear states at the control instants, from the plan's start.
    t_linear : ndarray, shape (K,)
        Times of the linear model's fine grid, s from the plan's start.
    linear : ndarray, shape (K, 2)
        The linear model's states on that grid.
    """

    nonlinear: FloatArray
    t_linear: FloatArray
    linear: FloatArray

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict of the three arrays."""
        return {"nonlinear": self.nonlinear.tolist(), "t_linear": self.t_linear.tolist(),
                "linear": self.linear.tolist()}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> PlanCurves:
        """Inverse of :meth:`to_dict`."""
        return cls(nonlinear=np.asarray(data["nonlinear"], float).reshape(-1, 2),
                   t_linear=np.asarray(data["t_linear"], float),
                   linear=np.asarray(data["linear"], float).reshape(-1, 2))


@dataclass(frozen=True, eq=False)
class EvaluatedPlan(Record):
    """A :class:`~robustjump.core.plan.Plan` as measured, its :class:`PlanMetrics` and its
    :class:`PlanCurves`."""

    plan: Plan
    metrics: PlanMetrics
    curves: PlanCurves

    def summary_entry(self) -> dict[str, Any]:
        """The plan's entry of ``summary.json``: the plan without states, and its metrics."""
        return {**self.plan.compact_dict(), **self.metrics.to_dict()}

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict: ``plan``, ``metrics`` and ``curves``."""
        return {"plan": self.plan.to_dict(), "metrics": self.metrics.to_dict(),
                "curves": self.curves.to_dict()}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> EvaluatedPlan:
        """Inverse of :meth:`to_dict`."""
        return cls(Plan.from_dict(dict(data["plan"])), PlanMetrics.from_dict(data["metrics"]),
                   PlanCurves.from_dict(data["curves"]))


# --------------------------------------------------------------------------- evaluation
def evaluate_plan(
    robot: ClimbingRobot,
    subset: Polytope,
    csys: ContinuousAffineSystem,
    start: ArrayLike,
    torque: ArrayLike,
    dt: float,
    window_start_index: int,
    window_steps: int,
    *,
    hold_after: float,
    box: tuple[ArrayLike, ArrayLike] | None = None,
    resolution: float = 1e-4,
    extra: dict[str, Any] | None = None,
    label: str = "",
) -> EvaluatedPlan:
    """Measure a plan on the linear and nonlinear models.

    The torque is extended by holding its last value for ``hold_after`` seconds past the
    end of the window (the detach command may come late).  The linear model is a local
    model of the neighbourhood of the nominal state, not of the whole swing: it starts from
    the nonlinear state at the first control instant of the last stretch, up to
    ``window_start_index``, that lies in ``box`` (``(lower, upper)`` corners; without a box,
    at ``window_start_index``) and runs under the same torques.

    Parameters
    ----------
    robot : ClimbingRobot
        The nonlinear model and the jump (for the goal preimage).
    subset : Polytope
        The convex subset.
    csys : ContinuousAffineSystem
        The linear model about the nominal state.
    start : array_like, shape (2,)
        First state of the plan.
    torque : array_like, shape (N,) or (N, 1)
        Piecewise-constant torque from ``start``, N m.
    dt : float
        Control step, s.
    window_start_index, window_steps : int
        The robust window (control instants).
    hold_after : float
        How long the last torque is held past the window, s.
    box : (lower, upper), optional
        Neighbourhood box in which the linear model is valid.
    resolution : float
        Time resolution of the stays, s.
    extra : dict, optional
        Further entries of the metrics.
    label : str
        Label of the plan.

    Returns
    -------
    EvaluatedPlan
        The plan as measured (the held torque included, its nonlinear states), its metrics
        and the curves.
    """
    checks.instance(robot, "robot", ClimbingRobot)
    checks.instance(subset, "subset", Polytope)
    checks.instance(csys, "csys", ContinuousAffineSystem)
    u = np.asarray(torque, float)
    if u.ndim == 2 and u.shape[1] == 1:
        u = u[:, 0]
    end = window_start_index + window_steps
    n_hold = int(math.ceil(hold_after / dt - 1e-9))
    need = end + n_hold
    if u.size < need:
        u = np.concatenate([u, np.full(need - u.size, u[-1])])
    x_start = np.asarray(start, float)
    states = simulate(robot, x_start, u, dt).states
    mid = window_start_index + window_steps // 2

    def member_pre(x: FloatArray) -> NDArray[np.bool_]:
        return np.asarray(in_preimage(robot, x[..., 0], x[..., 1]), bool)

    def member_sub(x: FloatArray) -> NDArray[np.bool_]:
        return subset.contains(x)

    t_pre = time_in_set(robot, x_start, u, dt, mid, member_pre, resolution=resolution,
                        states=states)
    t_sub = time_in_set(robot, x_start, u, dt, mid, member_sub, resolution=resolution,
                        states=states)
    j = window_start_index
    if box is not None:
        lo, hi = np.asarray(box[0], float), np.asarray(box[1], float)
        while j > 0 and np.all((states[j - 1] >= lo) & (states[j - 1] <= hi)):
            j -= 1
    t_lin, t_grid, lin = linear_time_in_set(
        csys, states[j], u[j:], dt, mid - j, subset.contains, resolution
    )
    n_sub = max(1, math.ceil(dt / resolution - 1e-9))
    lin_ctrl = lin[::n_sub][window_start_index - j : window_start_index - j + window_steps + 1]
    dev = float(np.max(np.abs(lin_ctrl - states[window_start_index : end + 1])))
    plan = Plan(float(dt), x_start, u, states, int(window_start_index), int(window_steps),
                label, state_names=robot.state_names, input_names=robot.input_names)
    metrics = PlanMetrics(
        time_in_subset_linear=rounded(t_lin, 6),
        time_in_subset_nonlinear=rounded(t_sub.duration, 6),
        time_in_preimage_nonlinear=rounded(t_pre.duration, 6),
        max_linear_deviation=rounded(dev, 10),
        extra=dict(extra or {}),
    )
    return EvaluatedPlan(plan, metrics, PlanCurves(states, t_grid + j * dt, lin))
