r"""Most-robust synthesis over the curved goal preimage with the nonlinear swing model.

The paper synthesises inside a convex subset of the preimage on a model linearised once at
the nominal state, and names the non-convex problem as future work.  This module solves
it locally by sequential convex programming (SCP) with a trust region, started from the
convex most-robust plan, and maximises the window length.

For a window of ``N`` steps the unknowns are the first state ``x_0`` and the torques
``u_0 .. u_{N-1}``; the states are the nonlinear rollout ``x_{k+1} = Phi(x_k, u_k)``
(:func:`robustjump.core.viability.step_map`).  Each SCP iteration

1. linearises the nonlinear step map along the current rollout with its exact derivatives
   ``A_k = dPhi/dx``, ``B_k = dPhi/du`` (time-varying; no fixed operating point);
2. replaces the preimage near every state ``x_k`` by two half-planes.  Near the band the
   catch distance is ``d = |s|`` with the *signed offset*
   ``s(x) = (p(x, t*) - p_B) . n``, ``n`` the unit normal of the catching end's path at the
   catch time ``t*``; ``s`` is smooth, with gradient ``n . dp/dx`` at ``t*`` (the
   dependence through ``t*`` and ``n`` drops out at the minimum).  The band's two boundary
   curves are ``s = +eps`` and ``s = -eps``; for each state the boundary point along the
   gradient is found by Newton steps with the exact catch distance
   (:func:`robustjump.climbing.preimage.catch_distance`), and the tangent half-planes there,
   tightened by ``margin`` metres of catch distance, bound ``x_k``;
3. adds the neighbourhood box, the torque bounds and a trust region, and solves the
   elastic linear programme "minimise the total constraint violation" with HiGHS;
4. re-simulates the candidate on the nonlinear model and accepts it when its true
   violation (exact catch distance) decreased, adapting the trust region.

When the violation reaches zero, the rollout is *verified*: the continuous nonlinear state
sampled every ``resolution`` seconds over the whole window (not only at the control
instants) must have catch distance ``<= eps`` and stay in the box.  A candidate that fails
gets a larger margin at the offending states and the iteration goes on.  Only verified
windows are accepted.  The length then grows one step at a time (warm start: the last
accepted plan with one step appended, or prepended by integrating backwards), and stops
at the first length SCP cannot make feasible.  The final plan is verified once more with
an independent adaptive integrator (:func:`robustjump.core.timing.time_in_set`, DOP853); if
that check were ever to disagree, the previous accepted plan would be returned instead.
The result therefore never claims a window the re-simulation does not confirm, and it is
never shorter than the verified part of the initial (convex) plan.

Compare with :func:`robustjump.core.viability.viability_bound`, an upper bound on the window of
any torque-bounded controller in the same box.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import highspy
import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike, NDArray

from robustjump.core.integrate import simulate
from robustjump.core.solvers import new_highs
from robustjump.core.timing import time_in_set
from robustjump.core.viability import _check_box, neighbourhood_box, step_map
from robustjump.errors import ConfigError, DimensionError, InfeasibleError

if TYPE_CHECKING:  # pragma: no cover
    from robustjump.climbing.robot import ClimbingRobot
    from robustjump.climbing.scenario import Scenario
    from robustjump.core.plan import SwingTrajectory

__all__ = [
    "NonConvexResult",
    "WindowCheck",
    "signed_offset",
    "check_window",
    "non_convex_most_robust",
]

FloatArray = NDArray[np.float64]


# --------------------------------------------------------------------------- geometry
def _flight_jet(robot: ClimbingRobot, th: FloatArray, om: FloatArray, t: FloatArray):
    """Catching end ``p``, ``dp/dtheta0``, ``dp/dthetadot0`` and ``dp/dt`` at flight time t."""
    h = 0.5 * robot.length
    sig = 1.0 if robot.catch_end == 2 else -1.0
    phi = th + om * t
    c0, s0 = np.cos(th), np.sin(th)
    c1, s1 = np.cos(phi), np.sin(phi)
    g = robot.gravity
    px = h * c0 - h * om * t * s0 + sig * h * c1
    py = h * s0 + h * om * t * c0 - 0.5 * g * t * t + sig * h * s1
    # u(a) = (cos a, sin a), u_perp(a) = (-sin a, cos a)
    dth = np.stack(
        [-h * s0 - h * om * t * c0 - sig * h * s1, h * c0 - h * om * t * s0 + sig * h * c1], -1
    )
    dom = np.stack([-h * t * s0 - sig * h * t * s1, h * t * c0 + sig * h * t * c1], -1)
    vel = np.stack([-h * om * s0 - sig * h * om * s1, h * om * c0 - g * t + sig * h * om * c1], -1)
    return np.stack([px, py], -1), dth, dom, vel


def signed_offset(robot: ClimbingRobot, x: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Catch distance, signed offset and its gradient at detach states.

    The signed offset is ``s = sign((p - p_B) . n) * d``, with ``d`` the exact catch distance,
    ``p`` the catching end at the catch time and ``n`` the unit left normal of its velocity
    there.  At an interior minimum ``p - p_B`` is parallel to ``n``, so ``s`` is smooth
    across the centre curve and the preimage is ``-eps <= s <= eps``.

    Parameters
    ----------
    robot : ClimbingRobot
    x : array_like, shape (n, 2)
        Detach states.

    Returns
    -------
    d : ndarray, shape (n,)
        Catch distance, m.
    s : ndarray, shape (n,)
        Signed offset, m.
    grad : ndarray, shape (n, 2)
        ``ds/dx = n . dp/dx`` at the catch time.
    """
    from robustjump.climbing.preimage import catch_distance

    x = np.asarray(x, dtype=float).reshape(-1, 2)
    cd = catch_distance(robot, x[:, 0], x[:, 1])
    d = np.asarray(cd.distance, float)
    t = np.asarray(cd.time, float)
    p, dth, dom, vel = _flight_jet(robot, x[:, 0], x[:, 1], t)
    speed = np.maximum(np.hypot(vel[:, 0], vel[:, 1]), 1e-300)
    n = np.stack([-vel[:, 1], vel[:, 0]], -1) / speed[:, None]
    r = p - np.asarray(robot.peg_offset, float)
    s = np.where(np.einsum("ij,ij->i", r, n) >= 0.0, d, -d)
    grad = np.stack([np.einsum("ij,ij->i", n, dth), np.einsum("ij,ij->i", n, dom)], -1)
    return d, s, grad


def _boundary_points(
    robot: ClimbingRobot, x: FloatArray, s: FloatArray, grad: FloatArray, iters: int = 3,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Points on the two boundaries ``s = +eps`` and ``s = -eps`` along the gradient from ``x``.

    Newton steps on ``alpha`` in ``x + alpha grad / |grad|^2`` with the exact catch distance
    (both boundaries in one vectorised call per step); where they do not converge, the
    first-order point and the gradient at ``x`` are used.

    Returns
    -------
    b_up, n_up, b_lo, n_lo : ndarray, shape (n, 2)
        Boundary points and the gradients of ``s`` there.
    """
    eps = robot.catch_radius
    n = x.shape[0]
    xx = np.concatenate([x, x])
    gg = np.concatenate([grad, grad])
    target = np.concatenate([np.full(n, eps), np.full(n, -eps)])
    g2 = np.maximum(np.einsum("ij,ij->i", gg, gg), 1e-300)
    v = gg / g2[:, None]
    alpha = target - np.concatenate([s, s])
    ok = np.zeros(2 * n, dtype=bool)
    nb = gg.copy()
    for _ in range(iters):
        pts = xx + alpha[:, None] * v
        _, sb, gb = signed_offset(robot, pts)
        slope = np.einsum("ij,ij->i", gb, v)
        err = target - sb
        nb = gb
        good = slope > 0.2
        ok = good & (np.abs(err) < 1e-7)
        alpha = np.where(good, alpha + err / np.where(good, slope, 1.0), alpha)
        if ok.all():
            break
    pts = xx + alpha[:, None] * v
    if not ok.all():
        bad = ~ok
        pts[bad] = xx[bad] + (target - np.concatenate([s, s]))[bad, None] * v[bad]
        nb = np.where(bad[:, None], gg, nb)
    return pts[:n], nb[:n], pts[n:], nb[n:]


# --------------------------------------------------------------------------- rollouts
def _rollout(
    robot: ClimbingRobot, x0: FloatArray, u: FloatArray, dt: float, jacobian: bool,
    substeps: int = 4,
) -> tuple[FloatArray, FloatArray | None, FloatArray | None]:
    """States (N+1, 2) of the RK4 step map, and its exact Jacobians (N, 2, 2), (N, 2).

    The same arithmetic as :func:`robustjump.core.viability.step_map`, written with Python
    floats because one trajectory is sequential (numpy's per-call overhead dominates on
    2-vectors).
    """
    n = u.size
    X = np.empty((n + 1, 2))
    X[0] = x0
    A = np.empty((n, 2, 2)) if jacobian else None
    B = np.empty((n, 2)) if jacobian else None
    k = robot.gravity / robot.length
    inv_i = 1.0 / robot.inertia
    h = dt / substeps
    h2, h6 = 0.5 * h, h / 6.0
    cos, sin = math.cos, math.sin
    th, om = float(x0[0]), float(x0[1])
    for j in range(n):
        a = float(u[j]) * inv_i
        if not jacobian:
            for _ in range(substeps):
                k1t, k1o = om, a - k * cos(th)
                k2t = om + h2 * k1o
                k2o = a - k * cos(th + h2 * k1t)
                k3t = om + h2 * k2o
                k3o = a - k * cos(th + h2 * k2t)
                k4t = om + h * k3o
                k4o = a - k * cos(th + h * k3t)
                th += h6 * (k1t + 2.0 * k2t + 2.0 * k3t + k4t)
                om += h6 * (k1o + 2.0 * k2o + 2.0 * k3o + k4o)
            X[j + 1, 0], X[j + 1, 1] = th, om
            continue
        # tangents: columns (d theta0, d thetadot0, d tau) of the step, as 3-tuples
        pt = [1.0, 0.0, 0.0]
        po = [0.0, 1.0, 0.0]
        da = (0.0, 0.0, inv_i)
        for _ in range(substeps):
            k1t, k1o = om, a - k * cos(th)
            s1 = k * sin(th)
            d1t = po
            d1o = [da[i] + s1 * pt[i] for i in range(3)]
            t2 = th + h2 * k1t
            k2t = om + h2 * k1o
            k2o = a - k * cos(t2)
            s2 = k * sin(t2)
            e2t = [pt[i] + h2 * d1t[i] for i in range(3)]
            d2t = [po[i] + h2 * d1o[i] for i in range(3)]
            d2o = [da[i] + s2 * e2t[i] for i in range(3)]
            t3 = th + h2 * k2t
            k3t = om + h2 * k2o
            k3o = a - k * cos(t3)
            s3 = k * sin(t3)
            e3t = [pt[i] + h2 * d2t[i] for i in range(3)]
            d3t = [po[i] + h2 * d2o[i] for i in range(3)]
            d3o = [da[i] + s3 * e3t[i] for i in range(3)]
            t4 = th + h * k3t
            k4t = om + h * k3o
            k4o = a - k * cos(t4)
            s4 = k * sin(t4)
            e4t = [pt[i] + h * d3t[i] for i in range(3)]
            d4t = [po[i] + h * d3o[i] for i in range(3)]
            d4o = [da[i] + s4 * e4t[i] for i in range(3)]
            th += h6 * (k1t + 2.0 * k2t + 2.0 * k3t + k4t)
            om += h6 * (k1o + 2.0 * k2o + 2.0 * k3o + k4o)
            pt = [pt[i] + h6 * (d1t[i] + 2.0 * d2t[i] + 2.0 * d3t[i] + d4t[i]) for i in range(3)]
            po = [po[i] + h6 * (d1o[i] + 2.0 * d2o[i] + 2.0 * d3o[i] + d4o[i]) for i in range(3)]
        X[j + 1, 0], X[j + 1, 1] = th, om
        A[j, 0, 0], A[j, 0, 1], A[j, 1, 0], A[j, 1, 1] = pt[0], pt[1], po[0], po[1]
        B[j, 0], B[j, 1] = pt[2], po[2]
    return X, A, B


def _dense_states(
    robot: ClimbingRobot, X: FloatArray, u: FloatArray, dt: float, resolution: float
) -> tuple[FloatArray, FloatArray]:
    """Continuous states every ``resolution`` seconds over the window (RK4 from each sample)."""
    n = u.size
    m = max(1, math.ceil(dt / resolution - 1e-9))
    s = np.arange(1, m) * (dt / m)  # interior offsets within one interval
    times = [np.arange(n + 1) * dt]
    pts = [X]
    if s.size and n:
        th = np.repeat(X[:-1, 0], s.size)
        om = np.repeat(X[:-1, 1], s.size)
        tau = np.repeat(u, s.size)
        hh = np.tile(s, n)
        inner = _rk4_variable(robot, th, om, tau, hh)
        pts.append(inner)
        times.append((np.arange(n)[:, None] * dt + s[None, :]).ravel())
    t = np.concatenate(times)
    P = np.concatenate(pts)
    order = np.argsort(t, kind="stable")
    return t[order], P[order]


def _rk4_variable(
    robot: ClimbingRobot, th: FloatArray, om: FloatArray, tau: FloatArray, h: FloatArray,
    substeps: int = 4,
) -> FloatArray:
    """RK4 over per-element step lengths ``h`` (vectorised), states (n, 2)."""
    k = robot.gravity / robot.length
    a = tau / robot.inertia
    hs = h / substeps
    th = th.astype(float, copy=True)
    om = om.astype(float, copy=True)
    for _ in range(substeps):
        k1t, k1o = om, a - k * np.cos(th)
        k2t = om + 0.5 * hs * k1o
        k2o = a - k * np.cos(th + 0.5 * hs * k1t)
        k3t = om + 0.5 * hs * k2o
        k3o = a - k * np.cos(th + 0.5 * hs * k2t)
        k4t = om + hs * k3o
        k4o = a - k * np.cos(th + hs * k3t)
        th = th + (hs / 6.0) * (k1t + 2.0 * k2t + 2.0 * k3t + k4t)
        om = om + (hs / 6.0) * (k1o + 2.0 * k2o + 2.0 * k3o + k4o)
    return np.stack([th, om], -1)


# --------------------------------------------------------------------------- verification
@dataclass(frozen=True)
class WindowCheck:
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
        Smallest ``eps - distance`` over the sampled window (``-inf`` for no samples), m.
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


def check_window(
    robot: ClimbingRobot,
    x0: ArrayLike,
    torque: ArrayLike,
    dt: float,
    box: ArrayLike,
    *,
    resolution: float = 1e-4,
    tol: float = 1e-9,
) -> WindowCheck:
    """Check a window on the nonlinear model: continuous state in the preimage and the box.

    The swing is rolled out with the RK4 step map and the continuous state is sampled every
    ``resolution`` seconds (each sample integrated from the preceding control instant); each
    sample must have exact catch distance ``<= eps - tol`` and lie in the closed box.

    Parameters
    ----------
    robot : ClimbingRobot
    x0 : array_like, shape (2,)
    torque : array_like, shape (N,)
    dt : float
    box : array_like, shape (2, 2)
        Rows lower and upper corner.
    resolution : float
        Sampling step, s.
    tol : float
        Required catch margin, m.

    Returns
    -------
    WindowCheck
    """
    from robustjump.climbing.preimage import catch_distance

    x0 = np.asarray(x0, dtype=float)
    if x0.shape != (2,):
        raise DimensionError(f"x0 must have shape (2,), got {x0.shape}")
    u = np.asarray(torque, dtype=float).reshape(-1)
    box = _check_box(box)
    X, _, _ = _rollout(robot, x0, u, dt, jacobian=False)
    t, P = _dense_states(robot, X, u, dt, resolution)
    d = np.asarray(catch_distance(robot, P[:, 0], P[:, 1]).distance, float)
    margin = robot.catch_radius - d
    box_margin = np.minimum(P - box[0], box[1] - P).min(axis=1)
    good = (margin >= tol) & (box_margin >= 0.0)
    n = u.size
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


# --------------------------------------------------------------------------- result
@dataclass(frozen=True, eq=False)
class NonConvexResult:
    """The most-robust window found over the curved preimage on the nonlinear model.

    Attributes
    ----------
    x0 : ndarray, shape (2,)
        First state of the window (absolute ``(theta, thetadot)``).
    u : ndarray, shape (N,)
        Torques, N m, each held for ``dt``.
    states : ndarray, shape (N + 1, 2)
        Nonlinear states at the control instants (adaptive DOP853 re-simulation).
    dt : float
        Control step, s.
    window_steps : int
        ``N``: every sampled continuous state of ``[0, N dt]`` is verified inside the goal
        preimage and the box.
    window_s : float
        ``N * dt``, s.
    time_in_preimage : float
        Continuous time from ``x_0`` until the nonlinear state (torque held at ``u[-1]``
        after the window) leaves the goal preimage, resolved to ``resolution`` (DOP853,
        :func:`robustjump.core.timing.time_in_set`), s.
    min_margin : float
        Smallest catch margin ``eps - distance`` over the sampled window, m.
    box : ndarray, shape (2, 2)
        Neighbourhood box (rows lower, upper corner).
    init_steps : int
        Length of the initial (convex) plan.
    init_verified_steps : int
        Longest prefix of the initial plan verified on the nonlinear model (-1: none).
    init_time_in_preimage : float
        Continuous time in the preimage of the initial plan (same measure), s.
    iterations : tuple of dict
        One entry per SCP iteration: ``steps``, ``iteration``, ``merit`` (true violation
        before the step), ``candidate_merit``, ``predicted``, ``accepted``, ``trust``,
        ``lp_status``, ``verified`` (None unless checked).
    lengths : tuple of dict
        One entry per window length tried: ``steps``, ``success``, ``iterations``,
        ``warm_start``.
    verification : dict
        Final checks: ``rk4_vs_dop853`` (largest state difference at the control instants),
        ``window_check`` (:class:`WindowCheck` as dict), ``time_in_set`` (dict),
        ``max_abs_torque``, ``torque_limit``.
    timing : dict
        Seconds: ``total``, ``lp``, ``geometry``, ``verify``.
    settings : dict
        The settings used (margin, trust region, max_iter, resolution).
    resolution : float
        Time resolution of the continuous checks, s.
    """

    x0: FloatArray
    u: FloatArray
    states: FloatArray
    dt: float
    window_steps: int
    window_s: float
    time_in_preimage: float
    min_margin: float
    box: FloatArray
    init_steps: int
    init_verified_steps: int
    init_time_in_preimage: float
    iterations: tuple[dict[str, Any], ...] = ()
    lengths: tuple[dict[str, Any], ...] = ()
    verification: dict[str, Any] = field(default_factory=dict)
    timing: dict[str, float] = field(default_factory=dict)
    settings: dict[str, Any] = field(default_factory=dict)
    resolution: float = 1e-4

    @property
    def ratio_to_init(self) -> float:
        """``time_in_preimage / init_time_in_preimage`` (inf when the latter is 0)."""
        if self.init_time_in_preimage <= 0.0:
            return math.inf
        return self.time_in_preimage / self.init_time_in_preimage

    def to_trajectory(self, label: str = "non_convex") -> SwingTrajectory:
        """The window as a :class:`~robustjump.core.plan.SwingTrajectory`.

        It starts at ``x0`` and its detach instant is the middle of the window.
        """
        from robustjump.core.plan import SwingTrajectory

        return SwingTrajectory(
            dt=self.dt,
            start=self.x0,
            torque=self.u,
            states=self.states,
            detach_index=self.window_steps // 2,
            label=label,
            metadata={"method": "non-convex SCP", "window_steps": self.window_steps},
        )

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict of every field."""
        from robustjump.core.io import to_jsonable

        return to_jsonable(
            {
                "x0": self.x0,
                "u": self.u,
                "states": self.states,
                "dt": self.dt,
                "window_steps": self.window_steps,
                "window_s": self.window_s,
                "time_in_preimage": self.time_in_preimage,
                "min_margin": self.min_margin,
                "box": self.box,
                "init_steps": self.init_steps,
                "init_verified_steps": self.init_verified_steps,
                "init_time_in_preimage": self.init_time_in_preimage,
                "ratio_to_init": self.ratio_to_init,
                "iterations": list(self.iterations),
                "lengths": list(self.lengths),
                "verification": self.verification,
                "timing": self.timing,
                "settings": self.settings,
                "resolution": self.resolution,
            }
        )

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> NonConvexResult:
        """Inverse of :meth:`to_dict`."""
        return cls(
            x0=np.asarray(data["x0"], float),
            u=np.asarray(data["u"], float).reshape(-1),
            states=np.asarray(data["states"], float).reshape(-1, 2),
            dt=float(data["dt"]),
            window_steps=int(data["window_steps"]),
            window_s=float(data["window_s"]),
            time_in_preimage=float(data["time_in_preimage"]),
            min_margin=float(data["min_margin"]),
            box=np.asarray(data["box"], float),
            init_steps=int(data["init_steps"]),
            init_verified_steps=int(data["init_verified_steps"]),
            init_time_in_preimage=float(data["init_time_in_preimage"]),
            iterations=tuple(dict(v) for v in data.get("iterations", [])),
            lengths=tuple(dict(v) for v in data.get("lengths", [])),
            verification=dict(data.get("verification", {})),
            timing={str(k): float(v) for k, v in data.get("timing", {}).items()},
            settings=dict(data.get("settings", {})),
            resolution=float(data.get("resolution", 1e-4)),
        )


# --------------------------------------------------------------------------- the SCP
class _SCP:
    """Sequential convex programming for one problem (robot, box, settings)."""

    def __init__(
        self,
        robot: ClimbingRobot,
        dt: float,
        box: FloatArray,
        *,
        margin: float,
        trust_region: float,
        max_iter: int,
        resolution: float,
        tol: float,
    ) -> None:
        self.robot = robot
        self.dt = dt
        self.box = box
        self.margin = margin
        self.trust0 = trust_region
        self.max_iter = max_iter
        self.resolution = resolution
        self.tol = tol
        self.tau = robot.torque_limit
        self.eps = robot.catch_radius
        half = 0.5 * (box[1] - box[0])
        # trust-region scale of the state deviations (rad, rad/s) per unit radius
        self.x_scale = 0.1 * half
        # keep planned states off the box faces by a hair (rounding)
        self.box_tol = 1e-9 * np.maximum(1.0, np.abs(box).max(axis=0))
        self.highs = new_highs()
        self.log: list[dict[str, Any]] = []
        self.t_lp = 0.0
        self.t_geom = 0.0
        self.t_verify = 0.0

    # ---------------------------------------------------------------- merit
    def evaluate(self, X: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Catch distance, signed offset and its gradient at the states (one exact call)."""
        t0 = time.perf_counter()
        out = signed_offset(self.robot, X)
        self.t_geom += time.perf_counter() - t0
        return out

    def merit(self, X: FloatArray, d: FloatArray, delta: FloatArray) -> float:
        """True violation of the preimage tightened by ``delta`` and of the box."""
        band = np.maximum(0.0, d - self.eps + delta).sum()
        box = (np.maximum(0.0, self.box[0] - X) + np.maximum(0.0, X - self.box[1])).sum()
        return float(band + box)

    # ---------------------------------------------------------------- subproblem
    def solve_lp(
        self, X: FloatArray, u: FloatArray, A: FloatArray, B: FloatArray, s: FloatArray,
        grad: FloatArray, delta: FloatArray, trust: float,
    ) -> tuple[FloatArray | None, FloatArray | None, float, str]:
        """The elastic LP about the rollout ``X, u``; returns dx0, du, predicted merit."""
        t0 = time.perf_counter()
        n = u.size
        ns = n + 1
        b_up, n_up, b_lo, n_lo = _boundary_points(self.robot, X, s, grad)
        self.t_geom += time.perf_counter() - t0
        t1 = time.perf_counter()
        # variables: dx (2 ns) | du (n) | e_up (ns) | e_lo (ns) | e_box (4 ns)
        ix = 0
        iu = 2 * ns
        iup = iu + n
        ilo = iup + ns
        ibx = ilo + ns
        nv = ibx + 4 * ns
        rows, cols, vals = [], [], []
        lo_r, hi_r = [], []
        r = 0
        k = np.arange(n)
        # dynamics: dx_{k+1} - A_k dx_k - B_k du_k = 0
        for i in range(2):
            rr = r + k
            rows += [rr]
            cols += [ix + 2 * (k + 1) + i]
            vals += [np.ones(n)]
            for j in range(2):
                rows += [rr]
                cols += [ix + 2 * k + j]
                vals += [-A[:, i, j]]
            rows += [rr]
            cols += [iu + k]
            vals += [-B[:, i]]
            lo_r += [np.zeros(n)]
            hi_r += [np.zeros(n)]
            r += n
        kk = np.arange(ns)
        inf = highspy.kHighsInf
        # upper boundary: n_up . dx_k - e_up_k <= -delta_k - n_up . (X_k - b_up_k)
        rr = r + kk
        for j in range(2):
            rows += [rr]
            cols += [ix + 2 * kk + j]
            vals += [n_up[:, j]]
        rows += [rr]
        cols += [iup + kk]
        vals += [-np.ones(ns)]
        lo_r += [np.full(ns, -inf)]
        hi_r += [-delta - np.einsum("ij,ij->i", n_up, X - b_up)]
        r += ns
        # lower boundary: -n_lo . dx_k - e_lo_k <= -delta_k + n_lo . (X_k - b_lo_k)
        rr = r + kk
        for j in range(2):
            rows += [rr]
            cols += [ix + 2 * kk + j]
            vals += [-n_lo[:, j]]
        rows += [rr]
        cols += [ilo + kk]
        vals += [-np.ones(ns)]
        lo_r += [np.full(ns, -inf)]
        hi_r += [-delta + np.einsum("ij,ij->i", n_lo, X - b_lo)]
        r += ns
        # box: +-dx_k,j - e <= ...
        for q, (sign, j) in enumerate(((1.0, 0), (1.0, 1), (-1.0, 0), (-1.0, 1))):
            rr = r + kk
            rows += [rr, rr]
            cols += [ix + 2 * kk + j, ibx + 4 * kk + q]
            vals += [np.full(ns, sign), -np.ones(ns)]
            lo_r += [np.full(ns, -inf)]
            if sign > 0:
                hi_r += [self.box[1, j] - self.box_tol[j] - X[:, j]]
            else:
                hi_r += [X[:, j] - self.box[0, j] - self.box_tol[j]]
            r += ns
        nr = r
        M = sp.csc_matrix(
            (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(nr, nv)
        )
        col_lo = np.zeros(nv)
        col_hi = np.full(nv, inf)
        sx = np.tile(self.x_scale * trust, ns)
        col_lo[: 2 * ns] = -sx
        col_hi[: 2 * ns] = sx
        du_tr = self.tau * trust
        col_lo[iu:iup] = np.maximum(-self.tau - u, -du_tr)
        col_hi[iu:iup] = np.minimum(self.tau - u, du_tr)
        cost = np.zeros(nv)
        cost[iup:] = 1.0
        lp = highspy.HighsLp()
        lp.num_col_ = nv
        lp.num_row_ = nr
        lp.col_cost_ = cost
        lp.col_lower_ = col_lo
        lp.col_upper_ = np.maximum(col_hi, col_lo)
        lp.row_lower_ = np.concatenate(lo_r)
        lp.row_upper_ = np.concatenate(hi_r)
        lp.a_matrix_.format_ = highspy.MatrixFormat.kColwise
        lp.a_matrix_.start_ = M.indptr
        lp.a_matrix_.index_ = M.indices
        lp.a_matrix_.value_ = M.data
        lp.a_matrix_.num_col_ = nv
        lp.a_matrix_.num_row_ = nr
        h = self.highs
        h.clearModel()
        h.passModel(lp)
        h.run()
        status = h.modelStatusToString(h.getModelStatus())
        self.t_lp += time.perf_counter() - t1
        if h.getModelStatus() != highspy.HighsModelStatus.kOptimal:
            return None, None, math.inf, status
        z = np.asarray(h.getSolution().col_value, float)
        # residual check of the LP answer
        row = M @ z
        res = max(
            float(np.max(np.concatenate(lo_r) - row, initial=0.0)),
            float(np.max(row - np.concatenate(hi_r), initial=0.0)),
            float(np.max(col_lo - z, initial=0.0)),
            float(np.max(z - np.maximum(col_hi, col_lo), initial=0.0)),
        )
        if res > 1e-6:
            return None, None, math.inf, f"{status} (residual {res:.2e})"
        return z[0:2], z[iu:iup], float(cost @ z), status

    # ---------------------------------------------------------------- one length
    def verify(self, x0: FloatArray, u: FloatArray) -> WindowCheck:
        t0 = time.perf_counter()
        chk = check_window(
            self.robot, x0, u, self.dt, self.box, resolution=self.resolution, tol=self.tol
        )
        self.t_verify += time.perf_counter() - t0
        return chk

    def run(self, x0: FloatArray, u: FloatArray) -> tuple[bool, FloatArray, FloatArray, int]:
        """SCP for a fixed length from ``(x0, u)``; returns success, x0, u, iterations.

        The subproblems tighten the preimage by ``delta`` (``margin`` to start with); an
        iterate goes to verification once its states satisfy a quarter of that tightening
        (the rest absorbs the linearisation error).  A failed verification doubles the
        tightening at the states around the failing intervals.
        """
        n = u.size
        delta = np.full(n + 1, self.margin)
        trust = self.trust0
        X, A, B = _rollout(self.robot, x0, u, self.dt, jacobian=True)
        d, sg, grad = self.evaluate(X)
        it = 0
        for it in range(self.max_iter):
            phi = self.merit(X, d, delta)
            entry: dict[str, Any] = {
                "steps": n, "iteration": it, "merit": phi, "trust": trust, "verified": None
            }
            if self.merit(X, d, 0.25 * delta) <= 0.0:
                chk = self.verify(x0, u)
                entry.update(
                    candidate_merit=phi, predicted=phi, accepted=True, lp_status="none",
                    verified=chk.ok,
                )
                self.log.append(entry)
                if chk.ok:
                    return True, x0, u, it + 1
                for i in chk.failing_intervals:
                    delta[i : i + 2] = 2.0 * delta[i : i + 2] + self.margin
                continue
            dx0, du, pred, status = self.solve_lp(X, u, A, B, sg, grad, delta, trust)
            entry.update(lp_status=status, predicted=pred)
            if dx0 is None:
                entry.update(candidate_merit=math.inf, accepted=False)
                self.log.append(entry)
                trust *= 0.5
                if trust < 1e-3:
                    break
                continue
            expected = phi - pred
            if expected <= max(1e-4 * phi, 1e-10):
                # the linearised problem is no better: a stationary point of the violation
                entry.update(candidate_merit=phi, accepted=False)
                self.log.append(entry)
                break
            x0_c = x0 + dx0
            u_c = np.clip(u + du, -self.tau, self.tau)
            X_c, A_c, B_c = _rollout(self.robot, x0_c, u_c, self.dt, jacobian=True)
            d_c, sg_c, grad_c = self.evaluate(X_c)
            phi_c = self.merit(X_c, d_c, delta)
            reduction = phi - phi_c
            ratio = reduction / expected
            accepted = reduction > 0.0 and ratio > 1e-3
            entry.update(candidate_merit=phi_c, accepted=accepted)
            self.log.append(entry)
            if accepted:
                x0, u, X, A, B = x0_c, u_c, X_c, A_c, B_c
                d, sg, grad = d_c, sg_c, grad_c
                if ratio > 0.75:
                    trust = min(2.0 * trust, 4.0 * self.trust0)
                elif ratio < 0.25:
                    trust *= 0.5
            else:
                trust *= 0.5
                if trust < 1e-3:
                    break
        return False, x0, u, it + 1


def _back_step(robot: ClimbingRobot, x: FloatArray, tau: float, dt: float) -> FloatArray:
    """The state one step before ``x`` under ``tau`` (the step map inverted by Newton)."""
    y = x.copy()
    # initial guess: integrate backwards with the time-reversed RK4
    y = _rk4_variable(robot, y[None, 0], y[None, 1], np.array([tau]), np.array([-dt]))[0]
    for _ in range(5):
        fx, A, _ = step_map(robot, y, tau, dt, jacobian=True)
        y = y - np.linalg.solve(A, fx - x)
    return y


def _init_plan(init: Any) -> tuple[FloatArray, FloatArray]:
    if isinstance(init, tuple) and len(init) == 2:
        x0, u = init
    elif hasattr(init, "x0") and hasattr(init, "u"):
        x0, u = init.x0, init.u
    else:
        raise ConfigError(
            "init must be a SynthesisResult-like object with x0 and u, or a tuple (x0, u); "
            f"got {type(init).__name__}"
        )
    x0 = np.asarray(x0, dtype=float).reshape(-1)
    if x0.shape != (2,):
        raise DimensionError(f"init x0 must have 2 entries, got shape {x0.shape}")
    u = np.asarray(u, dtype=float)
    if u.ndim == 2 and u.shape[1] == 1:
        u = u[:, 0]
    if u.ndim != 1:
        raise DimensionError(f"init u must have shape (N,) or (N, 1), got {u.shape}")
    if not (np.all(np.isfinite(x0)) and np.all(np.isfinite(u))):
        raise ConfigError("init x0 and u must be finite")
    return x0, u


def _time_in(
    robot: ClimbingRobot, x0: FloatArray, u: FloatArray, dt: float, max_window: float,
    box: FloatArray | None, resolution: float,
) -> dict[str, Any]:
    """Continuous stay from ``x0`` (last torque held afterwards) in the preimage [and box].

    :func:`robustjump.core.timing.time_in_set` at instant 0 (DOP853); the held-torque
    continuation grows until the state leaves the set or ``max_window`` is covered.
    """
    from robustjump.climbing.preimage import in_preimage

    def member(x: FloatArray) -> NDArray[np.bool_]:
        th, om = x[..., 0], x[..., 1]
        inside = np.asarray(in_preimage(robot, th, om), dtype=bool)
        if box is not None:
            inside &= (th >= box[0, 0]) & (th <= box[1, 0]) & (om >= box[0, 1]) & (om <= box[1, 1])
        return inside

    total = max(u.size, int(math.floor(max_window / dt + 1e-9)), 1)
    last = u[-1] if u.size else 0.0
    horizon = min(total, u.size + 16)
    while True:
        torque = np.concatenate([u, np.full(max(horizon - u.size, 0), last)])
        if torque.size == 0:
            torque = np.zeros(1)
        out = time_in_set(robot, x0, torque, dt, 0, member, resolution=resolution)
        if not out.truncated_end or horizon >= total:
            return out.to_dict()
        horizon = min(total, 2 * horizon)


def non_convex_most_robust(
    scenario: Scenario,
    init: Any,
    *,
    box: ArrayLike | None = None,
    max_iter: int | None = None,
    margin: float | None = None,
    trust_region: float | None = None,
    max_steps: int | None = None,
    resolution: float | None = None,
    tol: float = 1e-9,
) -> NonConvexResult:
    """Longest window in the true goal preimage on the nonlinear model, by SCP (module notes).

    Parameters
    ----------
    scenario : Scenario
        Robot, jump, ``synthesis.dt``, ``synthesis.max_steps`` and the ``[nonconvex]``
        settings.
    init : SynthesisResult or tuple (x0, u)
        The initial plan (the convex most-robust plan): first state, absolute
        coordinates, and torques of shape (N,) or (N, 1).
    box : array_like, shape (2, 2), optional
        Neighbourhood box (rows lower, upper corner); default
        :func:`robustjump.core.viability.neighbourhood_box`.
    max_iter : int, optional
        SCP iterations per window length (default ``nonconvex.scp_max_iter``).
    margin : float, optional
        Catch-distance tightening of the convex subproblems, m (default
        ``nonconvex.margin``).
    trust_region : float, optional
        Initial trust radius: the fraction of the torque range a torque may change, and of
        10 % of the box half-widths a state may move, per iteration (default
        ``nonconvex.trust_region``).
    max_steps : int, optional
        Longest window tried (default ``synthesis.max_steps``).
    resolution : float, optional
        Time step of the continuous checks, s (default ``nonconvex.check_resolution``).
    tol : float
        Required catch margin of every checked state, m.

    Returns
    -------
    NonConvexResult

    Raises
    ------
    InfeasibleError
        If neither the initial plan nor any SCP iterate has a verified state.
    """
    t_start = time.perf_counter()
    nc = scenario.nonconvex
    max_iter = nc.scp_max_iter if max_iter is None else max_iter
    if isinstance(max_iter, bool) or not isinstance(max_iter, (int, np.integer)) or max_iter < 1:
        raise ConfigError(f"max_iter must be an integer >= 1, got {max_iter!r}")
    max_iter = int(max_iter)
    margin = float(nc.margin if margin is None else margin)
    trust_region = float(nc.trust_region if trust_region is None else trust_region)
    resolution = float(nc.check_resolution if resolution is None else resolution)
    if not math.isfinite(resolution) or resolution <= 0.0:
        raise ConfigError(f"resolution must be a finite number > 0, got {resolution}")
    if not math.isfinite(margin) or margin < 0.0:
        raise ConfigError(f"margin must be a finite number >= 0, got {margin}")
    if not math.isfinite(trust_region) or trust_region <= 0.0:
        raise ConfigError(f"trust_region must be a finite number > 0, got {trust_region}")
    max_steps = scenario.synthesis.max_steps if max_steps is None else int(max_steps)
    if max_steps < 1:
        raise ConfigError(f"max_steps must be >= 1, got {max_steps}")
    from robustjump.climbing.robot import ClimbingRobot

    robot = ClimbingRobot.from_scenario(scenario)
    dt = scenario.synthesis.dt
    box = neighbourhood_box(scenario) if box is None else _check_box(box)
    x0_init, u_init = _init_plan(init)
    if np.any(np.abs(u_init) > robot.torque_limit * (1 + 1e-9) + 1e-12):
        raise ConfigError(
            f"init torques must satisfy |u| <= torque_limit = {robot.torque_limit}, "
            f"got max {np.max(np.abs(u_init)):.6g}"
        )
    u_init = np.clip(u_init, -robot.torque_limit, robot.torque_limit)
    scp = _SCP(
        robot, dt, box, margin=margin, trust_region=trust_region, max_iter=max_iter,
        resolution=resolution, tol=tol,
    )

    # ---- the initial plan as it is on the nonlinear model
    chk0 = scp.verify(x0_init, u_init)
    init_verified = chk0.verified_steps
    lengths: list[dict[str, Any]] = []
    # every verified plan, shortest first (the final check falls back along this list)
    accepted: list[tuple[FloatArray, FloatArray]] = []
    if init_verified >= 0:
        accepted.append((x0_init.copy(), u_init[:init_verified].copy()))
    n0 = u_init.size
    if init_verified < n0 and n0 >= 1:
        ok, x0, u, its = scp.run(x0_init.copy(), u_init.copy())
        lengths.append({"steps": n0, "success": ok, "iterations": its, "warm_start": "init"})
        if ok:
            accepted.append((x0, u))
    if not accepted:
        raise InfeasibleError(
            "the initial plan leaves the goal preimage at its first state and SCP found no "
            "verified window",
            reason="init_outside",
            longest_feasible=None,
        )

    # ---- grow the window one step at a time
    while accepted[-1][1].size < max_steps:
        x0b, ub = accepted[-1]
        n = ub.size + 1
        last = ub[-1] if ub.size else 0.0
        first = ub[0] if ub.size else 0.0
        starts = {
            "append": (x0b.copy(), np.concatenate([ub, [last]])),
            "prepend": (_back_step(robot, x0b, first, dt), np.concatenate([[first], ub])),
        }
        merits = {}
        for name, (xs, us) in starts.items():
            X, _, _ = _rollout(robot, xs, us, dt, jacobian=False)
            d = scp.evaluate(X)[0]
            merits[name] = scp.merit(X, d, np.full(n + 1, margin))
        success = False
        for name in sorted(starts, key=lambda k: merits[k]):
            xs, us = starts[name]
            ok, x0, u, its = scp.run(xs, us)
            lengths.append({"steps": n, "success": ok, "iterations": its, "warm_start": name})
            if ok:
                accepted.append((x0, u))
                success = True
                break
        if not success:
            break

    # ---- final, independent verification (adaptive integrator, continuous time)
    t_v = time.perf_counter()
    rejected = 0
    while True:
        x0, u = accepted[-1]
        n = u.size
        sim = simulate(robot, x0, u, dt)
        X_rk4, _, _ = _rollout(robot, x0, u, dt, jacobian=False)
        in_box = _time_in(robot, x0, u, dt, n * dt, box, resolution)
        chk = scp.verify(x0, u)
        if in_box["t_exit"] >= n * dt - 1e-12 and chk.ok:
            break
        # safety net: the RK4 and DOP853 checks agree in practice
        rejected += 1
        accepted.pop()
        if not accepted:
            raise InfeasibleError(
                "no window passed the adaptive re-simulation check",
                reason="verification",
                longest_feasible=None,
            )
    max_window = scenario.synthesis.max_window
    t_pre = _time_in(robot, x0, u, dt, max_window, None, resolution)
    init_t = (
        _time_in(robot, x0_init, u_init, dt, max_window, None, resolution)["t_exit"]
        if init_verified >= 0
        else 0.0
    )
    scp.t_verify += time.perf_counter() - t_v
    verification = {
        "rk4_vs_dop853": float(np.max(np.abs(sim.states - X_rk4))),
        "window_check": chk.to_dict(),
        "time_in_set": in_box,
        "rejected_by_final_check": rejected,
        "max_abs_torque": float(np.max(np.abs(u))) if n else 0.0,
        "torque_limit": robot.torque_limit,
    }
    return NonConvexResult(
        x0=x0,
        u=u,
        states=sim.states,
        dt=dt,
        window_steps=n,
        window_s=n * dt,
        time_in_preimage=float(t_pre["t_exit"]),
        min_margin=chk.min_margin,
        box=box,
        init_steps=n0,
        init_verified_steps=init_verified,
        init_time_in_preimage=float(init_t),
        iterations=tuple(scp.log),
        lengths=tuple(lengths),
        verification=verification,
        timing={
            "total": time.perf_counter() - t_start,
            "lp": scp.t_lp,
            "geometry": scp.t_geom,
            "verify": scp.t_verify,
        },
        settings={
            "margin": margin,
            "trust_region": trust_region,
            "max_iter": max_iter,
            "max_steps": max_steps,
            "tol": tol,
        },
        resolution=resolution,
    )
