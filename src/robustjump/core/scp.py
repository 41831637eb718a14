r"""Most-robust synthesis over the curved goal preimage on the nonlinear model.

The paper synthesises inside a convex subset of the preimage on a model linearised once at
the nominal state, and names the non-convex problem as future work.  This module solves
it locally by sequential convex programming (SCP) with a trust region, started from a
given plan (e.g. the convex most-robust one), and maximises the window length.  It works
on any :class:`~robustjump.core.maneuver.Maneuver`, of any state and input dimension.

For a window of ``N`` steps the unknowns are the first state ``x_0`` and the inputs
``u_0 .. u_{N-1}``; the states are the nonlinear rollout ``x_{k+1} = Phi(x_k, u_k)`` of
the RK4 step map (:mod:`robustjump.core.integrate`).  Each SCP iteration

1. linearises the step map along the current rollout with its exact derivatives
   ``A_k = dPhi/dx``, ``B_k = dPhi/du`` (time-varying; no fixed operating point),
   vectorised over the steps (:func:`robustjump.core.integrate.step`);
2. replaces the preimage near every state ``x_k`` by the system's local linear constraints
   ``g(x_k) + G(x_k) dx <= 0`` (:meth:`~robustjump.core.maneuver.Maneuver.goal_constraints`;
   for the climber the tangent lines of the band's two boundaries), tightened by
   ``margin`` (units of the goal margin);
3. adds the neighbourhood box, the input bounds and a trust region, and solves the
   elastic linear programme "minimise the total constraint violation" with HiGHS;
4. re-simulates the candidate on the nonlinear model and accepts it when its true
   violation (exact goal margin, :meth:`~robustjump.core.maneuver.Maneuver.goal_margin`)
   decreased, adapting the trust region.

When the violation reaches zero, the rollout is *verified*
(:func:`robustjump.core.windowcheck.check_window`): the continuous nonlinear state sampled
every ``check_resolution`` seconds over the whole window (not only at the control instants)
must have goal margin ``<= -tol`` and stay in the box.  A candidate that fails gets a
larger margin at the offending states and the iteration goes on.  Only verified windows
are accepted.  The length then grows one step at a time (warm start: the last accepted plan
with one step appended, or prepended by integrating backwards), and stops at the first
length SCP cannot make feasible.  The final plan is verified once more with an independent
adaptive integrator (:func:`robustjump.core.windowcheck.window_time_in_goal`, DOP853);
if that check were ever to disagree, the previous accepted plan would be returned instead.  The
result therefore never claims a window the re-simulation does not confirm, and it is never
shorter than the verified part of the initial plan.

Compare with :func:`robustjump.core.viability.viability_bound`, an upper bound on the window
of any input-bounded controller in the same box (two-state systems).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import highspy
import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike, NDArray

from robustjump.core import checks, integrate
from robustjump.core.codegen import ScalarAdvance
from robustjump.core.maneuver import Maneuver, input_bounds
from robustjump.core.record import Record
from robustjump.core.scp_result import NonConvexResult
from robustjump.core.solvers import new_highs
from robustjump.core.viability import check_box
from robustjump.core.windowcheck import (
    WindowCheck,
    check_window,
    stays_in_goal,
    window_time_in_goal,
)
from robustjump.errors import ConfigError, DimensionError, InfeasibleError

__all__ = ["ScpSettings", "NonConvexResult", "non_convex_most_robust"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class ScpSettings(Record):
    """Settings of :func:`non_convex_most_robust`.

    Attributes
    ----------
    max_iter : int
        SCP iterations per window length.
    margin : float
        Tightening of the goal constraints in the convex subproblems (units of the goal
        margin, >= 0).
    trust_region : float
        Initial trust radius: the fraction of the half input range by which an input, and
        of 10 % of the box half-widths by which a state, may move in one iteration.
    check_resolution : float
        Sampling step of the continuous-time checks of a window, s.
    tol : float
        Required goal margin of every checked state (``goal_margin <= -tol``).
    substeps : int
        RK4 steps per control interval.
    """

    max_iter: int = 30
    margin: float = 0.002
    trust_region: float = 0.25
    check_resolution: float = 1e-4
    tol: float = 1e-9
    substeps: int = 4

    def __post_init__(self) -> None:
        put = object.__setattr__
        put(self, "max_iter", checks.integer(self.max_iter, "max_iter", minimum=1))
        put(self, "margin", checks.non_negative(self.margin, "margin"))
        put(self, "trust_region", checks.positive(self.trust_region, "trust_region"))
        put(self, "check_resolution",
            checks.positive(self.check_resolution, "check_resolution"))
        put(self, "tol", checks.non_negative(self.tol, "tol"))
        put(self, "substeps", checks.integer(self.substeps, "substeps", minimum=1))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return {
            "max_iter": self.max_iter,
            "margin": self.margin,
            "trust_region": self.trust_region,
            "check_resolution": self.check_resolution,
            "tol": self.tol,
            "substeps": self.substeps,
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> ScpSettings:
        """Inverse of :meth:`to_dict`."""
        return cls(**{f: data[f] for f in (
            "max_iter", "margin", "trust_region", "check_resolution", "tol", "substeps")})


# --------------------------------------------------------------------------- the SCP
class _SCP:
    """Sequential convex programming for one problem (system, box, settings)."""

    def __init__(
        self, system: Maneuver, dt: float, box: FloatArray, settings: ScpSettings
    ) -> None:
        self.system = system
        self.n = int(system.state_dim)
        self.m = int(system.input_dim)
        self.dt = dt
        self.box = box
        self.settings = settings
        self.margin = settings.margin
        self.trust0 = settings.trust_region
        self.u_lo, self.u_hi = input_bounds(system)
        self.u_half = 0.5 * (self.u_hi - self.u_lo)
        half = 0.5 * (box[1] - box[0])
        # trust-region scale of the state deviations per unit radius
        self.x_scale = 0.1 * half
        # keep planned states off the box faces by a hair (rounding)
        self.box_tol = 1e-9 * np.maximum(1.0, np.abs(box).max(axis=0))
        self.advance = integrate.scalar_stepper(system)
        self.highs = new_highs()
        self.log: list[dict[str, Any]] = []
        self.t_lp = 0.0
        self.t_geom = 0.0
        self.t_verify = 0.0

    # ---------------------------------------------------------------- model
    def rollout(self, x0: FloatArray, u: FloatArray) -> FloatArray:
        """States (N + 1, n) of the RK4 step map (:func:`robustjump.core.integrate.rollout_scalar`,
        with the stepper made once per problem)."""
        N = u.shape[0]
        X = np.empty((N + 1, self.n))
        x: tuple[float, ...] = tuple(x0.tolist())
        X[0] = x
        dt, s = self.dt, self.settings.substeps
        for j in range(N):
            x = self.advance(x, tuple(u[j].tolist()), dt, s)
            X[j + 1] = x
        return X

    def sensitivities(self, X: FloatArray, u: FloatArray) -> tuple[FloatArray, FloatArray]:
        """``A_k`` (N, n, n) and ``B_k`` (N, n, m) along a rollout, vectorised over k."""
        _, A, B = integrate.step(
            self.system, X[:-1], u, self.dt, self.settings.substeps, sensitivities=True
        )
        return A, B

    def margin_of(self, X: FloatArray) -> FloatArray:
        """Exact goal margin at the states (one call)."""
        t0 = time.perf_counter()
        out = np.asarray(self.system.goal_margin(X), dtype=float)
        self.t_geom += time.perf_counter() - t0
        return out

    def merit(self, X: FloatArray, g: FloatArray, delta: FloatArray) -> float:
        """True violation of the preimage tightened by ``delta`` and of the box."""
        band = np.maximum(0.0, g + delta).sum()
        box = (np.maximum(0.0, self.box[0] - X) + np.maximum(0.0, X - self.box[1])).sum()
        return float(band + box)

    # ---------------------------------------------------------------- subproblem
    def solve_lp(
        self, X: FloatArray, u: FloatArray, A: FloatArray, B: FloatArray,
        delta: FloatArray, trust: float,
    ) -> tuple[FloatArray | None, FloatArray | None, float, str]:
        """The elastic LP about the rollout ``X, u``; returns dx0, du, predicted merit."""
        t0 = time.perf_counter()
        values, grads = self.system.goal_constraints(X)
        values = np.asarray(values, dtype=float)  # (ns, c)
        grads = np.asarray(grads, dtype=float)  # (ns, c, n)
        self.t_geom += time.perf_counter() - t0
        t1 = time.perf_counter()
        nx, nu = self.n, self.m
        N = u.shape[0]
        ns = N + 1
        nc = values.shape[1]
        # variables: dx (n ns) | du (m N) | e_goal (c ns, constraint-major) | e_box (2n ns)
        ix = 0
        iu = nx * ns
        ig = iu + nu * N
        ibx = ig + nc * ns
        nv = ibx + 2 * nx * ns
        rows: list[Any] = []
        cols: list[Any] = []
        vals: list[Any] = []
        lo_r: list[Any] = []
        hi_r: list[Any] = []
        r = 0
        k = np.arange(N)
        # dynamics: dx_{k+1} - A_k dx_k - B_k du_k = 0
        for i in range(nx):
            rr = r + k
            rows += [rr]
            cols += [ix + nx * (k + 1) + i]
            vals += [np.ones(N)]
            for j in range(nx):
                rows += [rr]
                cols += [ix + nx * k + j]
                vals += [-A[:, i, j]]
            for j in range(nu):
                rows += [rr]
                cols += [iu + nu * k + j]
                vals += [-B[:, i, j]]
            lo_r += [np.zeros(N)]
            hi_r += [np.zeros(N)]
            r += N
        kk = np.arange(ns)
        inf = highspy.kHighsInf
        # goal: G_q . dx_k - e_q,k <= -delta_k - g_q(x_k)
        for q in range(nc):
            rr = r + kk
            for j in range(nx):
                rows += [rr]
                cols += [ix + nx * kk + j]
                vals += [grads[:, q, j]]
            rows += [rr]
            cols += [ig + q * ns + kk]
            vals += [-np.ones(ns)]
            lo_r += [np.full(ns, -inf)]
            hi_r += [-delta - values[:, q]]
            r += ns
        # box: +-dx_k,j - e <= distance to the face
        faces = [(1.0, j) for j in range(nx)] + [(-1.0, j) for j in range(nx)]
        for q, (sign, j) in enumerate(faces):
            rr = r + kk
            rows += [rr, rr]
            cols += [ix + nx * kk + j, ibx + 2 * nx * kk + q]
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
        col_lo[:iu] = -sx
        col_hi[:iu] = sx
        du_tr = self.u_half * trust
        col_lo[iu:ig] = np.maximum(self.u_lo - u, -du_tr).ravel()
        col_hi[iu:ig] = np.minimum(self.u_hi - u, du_tr).ravel()
        cost = np.zeros(nv)
        cost[ig:] = 1.0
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
        return z[0:nx], z[iu:ig].reshape(N, nu), float(cost @ z), status

    # ---------------------------------------------------------------- one length
    def verify(self, x0: FloatArray, u: FloatArray) -> WindowCheck:
        t0 = time.perf_counter()
        s = self.settings
        chk = check_window(
            self.system, x0, u, self.dt, self.box, resolution=s.check_resolution, tol=s.tol,
            substeps=s.substeps, states=self.rollout(x0, u),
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
        N = u.shape[0]
        delta = np.full(N + 1, self.margin)
        trust = self.trust0
        X = self.rollout(x0, u)
        AB: tuple[FloatArray, FloatArray] | None = None  # sensitivities along X, when needed
        g = self.margin_of(X)
        it = 0
        for it in range(self.settings.max_iter):
            phi = self.merit(X, g, delta)
            entry: dict[str, Any] = {
                "steps": N, "iteration": it, "merit": phi, "trust": trust, "verified": None
            }
            if self.merit(X, g, 0.25 * delta) <= 0.0:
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
            if AB is None:
                AB = self.sensitivities(X, u)
            dx0, du, pred, status = self.solve_lp(X, u, AB[0], AB[1], delta, trust)
            entry.update(lp_status=status, predicted=pred)
            if dx0 is None or du is None:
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
            u_c = np.clip(u + du, self.u_lo, self.u_hi)
            X_c = self.rollout(x0_c, u_c)
            g_c = self.margin_of(X_c)
            phi_c = self.merit(X_c, g_c, delta)
            reduction = phi - phi_c
            ratio = reduction / expected
            accepted = reduction > 0.0 and ratio > 1e-3
            entry.update(candidate_merit=phi_c, accepted=accepted)
            self.log.append(entry)
            if accepted:
                x0, u, X, g, AB = x0_c, u_c, X_c, g_c, None
                if ratio > 0.75:
                    trust = min(2.0 * trust, 4.0 * self.trust0)
                elif ratio < 0.25:
                    trust *= 0.5
            else:
                trust *= 0.5
                if trust < 1e-3:
                    break
        return False, x0, u, it + 1


def _previous_state(
    system: Maneuver, advance: ScalarAdvance, x: FloatArray, u: FloatArray,
    dt: float, substeps: int,
) -> FloatArray:
    """The state one step before ``x`` under the held input ``u`` (the step map inverted).

    The time-reversed RK4 step is the initial guess (error of order ``dt^5``); Newton steps
    with the step map's exact derivative there refine it.
    """
    y = np.asarray(integrate.step(system, x, u, -dt, substeps))
    _, A, _ = integrate.step(system, y, u, dt, substeps, sensitivities=True)
    held = tuple(u.tolist())
    for _ in range(5):
        fx = np.array(advance(tuple(y.tolist()), held, dt, substeps))
        step = np.linalg.solve(A, fx - x)
        if not np.any(step):
            break  # a fixed point: further steps change nothing
        y = y - step
    return y


def _init_plan(init: Any, system: Maneuver) -> tuple[FloatArray, FloatArray]:
    if isinstance(init, tuple) and len(init) == 2:
        x0, u = init
    elif hasattr(init, "x0") and hasattr(init, "u"):
        x0, u = init.x0, init.u
    else:
        raise ConfigError(
            "init must be a SynthesisResult-like object with x0 and u, or a tuple (x0, u); "
            f"got {type(init).__name__}"
        )
    n, m = system.state_dim, system.input_dim
    x0 = np.asarray(x0, dtype=float).reshape(-1)
    if x0.shape != (n,):
        raise DimensionError(f"init x0 must have {n} entries, got shape {x0.shape}")
    uu = np.asarray(u, dtype=float)
    if uu.ndim == 1 and m == 1:
        uu = uu[:, None]
    if uu.ndim != 2 or uu.shape[1] != m:
        shapes = f"(N, {m})" + (" or (N,)" if m == 1 else "")
        raise DimensionError(f"init u must have shape {shapes}, got {np.shape(u)}")
    if not (np.all(np.isfinite(x0)) and np.all(np.isfinite(uu))):
        raise ConfigError("init x0 and u must be finite")
    return x0, uu


def non_convex_most_robust(
    system: Maneuver,
    init: Any,
    box: ArrayLike,
    dt: float,
    settings: ScpSettings | None = None,
    *,
    max_steps: int = 200,
    max_window: float | None = None,
    progress: Callable[..., None] | None = None,
) -> NonConvexResult:
    """Longest window in the true goal preimage on the nonlinear model, by SCP (module notes).

    Parameters
    ----------
    system : Maneuver
        The system; it must provide
        :meth:`~robustjump.core.maneuver.Maneuver.goal_constraints`.
    init : SynthesisResult or tuple (x0, u)
        The initial plan (e.g. the convex most-robust plan): first state, absolute
        coordinates, and inputs of shape (N, m) ((N,) when m = 1).
    box : array_like, shape (2, n)
        Neighbourhood box (rows lower, upper corner) the window must stay in.
    dt : float
        Control step, s.
    settings : ScpSettings, optional
        Iteration settings (defaults of :class:`ScpSettings`).
    max_steps : int
        Longest window tried.
    max_window : float, optional
        Horizon of the reported continuous stay in the preimage, s (default
        ``max_steps * dt``).
    progress : callable, optional
        Called after every window length tried as
        ``progress(steps, max_steps, success=..., x0=..., u=...)`` (the plan is the
        verified one when ``success``).

    Returns
    -------
    NonConvexResult

    Raises
    ------
    InfeasibleError
        If neither the initial plan nor any SCP iterate has a verified state.
    """
    t_start = time.perf_counter()
    checks.maneuver(system)
    settings = checks.instance(ScpSettings() if settings is None else settings, "settings",
                               ScpSettings)
    checks.callback(progress)
    dt = checks.step_length(dt)
    max_steps = checks.integer(max_steps, "max_steps", minimum=1)
    max_window = max_steps * dt if max_window is None else checks.positive(
        max_window, "max_window"
    )
    box = check_box(box, system.state_dim)
    x0_init, u_init = _init_plan(init, system)
    lo, hi = input_bounds(system)
    slack = 1e-9 * np.maximum(np.abs(lo), np.abs(hi)) + 1e-12
    if np.any(u_init < lo - slack) or np.any(u_init > hi + slack):
        raise ConfigError(
            f"init inputs must lie within the input bounds [{lo.tolist()}, {hi.tolist()}], "
            f"got range [{u_init.min():.6g}, {u_init.max():.6g}]"
        )
    u_init = np.clip(u_init, lo, hi)
    scp = _SCP(system, dt, box, settings)
    resolution = settings.check_resolution
    substeps = settings.substeps

    def report(n: int, ok: bool, x0: FloatArray, u: FloatArray) -> None:
        if progress is not None:
            progress(n, max_steps, success=ok, x0=x0, u=u)

    # ---- the initial plan as it is on the nonlinear model
    chk0 = scp.verify(x0_init, u_init)
    init_verified = chk0.verified_steps
    lengths: list[dict[str, Any]] = []
    # every verified plan, shortest first (the final check falls back along this list)
    accepted: list[tuple[FloatArray, FloatArray]] = []
    if init_verified >= 0:
        accepted.append((x0_init.copy(), u_init[:init_verified].copy()))
    n0 = u_init.shape[0]
    if init_verified < n0 and n0 >= 1:
        ok, x0, u, its = scp.run(x0_init.copy(), u_init.copy())
        lengths.append({"steps": n0, "success": ok, "iterations": its, "warm_start": "init"})
        report(n0, ok, x0, u)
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
    while accepted[-1][1].shape[0] < max_steps:
        x0b, ub = accepted[-1]
        n = ub.shape[0] + 1
        zero = np.zeros((1, system.input_dim))
        last = ub[-1:] if ub.shape[0] else zero
        first = ub[:1] if ub.shape[0] else zero
        starts = {
            "append": (x0b.copy(), np.concatenate([ub, last])),
            "prepend": (
                _previous_state(system, scp.advance, x0b, first[0], dt, substeps),
                np.concatenate([first, ub]),
            ),
        }
        merits = {}
        for name, (xs, us) in starts.items():
            X = scp.rollout(xs, us)
            merits[name] = scp.merit(X, scp.margin_of(X), np.full(n + 1, settings.margin))
        success = False
        for name in sorted(starts, key=lambda k: merits[k]):
            xs, us = starts[name]
            ok, x0, u, its = scp.run(xs, us)
            lengths.append({"steps": n, "success": ok, "iterations": its, "warm_start": name})
            report(n, ok, x0, u)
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
        n = u.shape[0]
        (in_box, t_pre), dop853 = stays_in_goal(
            system, x0, u, dt, [(n * dt, box), (max_window, None)], resolution
        )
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
    states = dop853[: n + 1]
    init_t = (
        window_time_in_goal(system, x0_init, u_init, dt, max_window, None, resolution)["t_exit"]
        if init_verified >= 0
        else 0.0
    )
    scp.t_verify += time.perf_counter() - t_v
    verification = {
        "rk4_vs_dop853": float(np.max(np.abs(states - scp.rollout(x0, u)))),
        "window_check": chk.to_dict(),
        "time_in_set": in_box,
        "rejected_by_final_check": rejected,
        "input_range": [u.min(axis=0).tolist(), u.max(axis=0).tolist()] if n else None,
        "input_bounds": [lo.tolist(), hi.tolist()],
    }
    return NonConvexResult(
        x0=x0,
        u=u,
        states=states,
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
        settings=dict(settings.to_dict(), max_steps=max_steps),
        resolution=resolution,
    )
