r"""Receding-horizon re-synthesis (MPC): re-solve the window problem at every control step.

A plan :math:`(\bar x_k, \bar u_k)` with a window of states :math:`\bar x_{w_0..w_1}` in the
goal preimage is tracked by the time-varying LQR of :mod:`robustjump.core.tvlqr`
(:math:`u = \bar u_k - K_k\,\delta\hat x_k`, :math:`\delta\hat x_k = \hat x_k - \bar x_k`).
From ``lead`` steps before the window to its end, the controller adds a correction
:math:`v_k` that it re-synthesises at every step from the measured state: the
minimum-norm variant of Problem 4 with the *remaining window* as the target, on the
linearisation along the plan,

.. math::

   \min_{v, s \ge 0}\; \tfrac12 r \|v\|^2 + \rho \sum_i s_i + \tfrac12 \epsilon \|s\|^2
   \quad\text{s.t.}\quad
   g_i + G_i\,\delta x_i \le -\mu + s_i \;\; (i \in (k, w_1]),\qquad
   u_{lo} \le \bar u_j - K_j \delta x_j + v_j \le u_{hi} \;\; (j \in [k, w_1)),

with :math:`\delta x_{j+1} = (\Phi_j - \Gamma_j K_j)\,\delta x_j + \Gamma_j v_j` from the
measured :math:`\delta x_k` (the pre-stabilised prediction), :math:`g_i, G_i` the local
goal constraints at :math:`\bar x_i` (:meth:`~robustjump.core.maneuver.Maneuver.goal_constraints`,
in the units of the goal margin), :math:`\mu` a margin kept by the correction and the slacks
:math:`s_i` (one per window state) making every instance feasible.  The first correction
:math:`v_k` is applied, the rest discarded.

Fast
----
Everything that does not depend on the measured state is built once, when the controller
is made: the closed-loop transition matrices :math:`\Psi(i, j)`, the condensed constraint
matrices over the whole region (the problem at step ``k`` is their trailing block) and the
free responses.  At a step only the right-hand sides change.  When the free response
(:math:`v = 0`) already meets every constraint, :math:`v = 0` *is* the solution (the
objective is zero there and nowhere negative) and no QP is solved; this is decided for
all samples of a batch at once.  The other states get one small dense QP each, solved by
DAQP (a dual active-set solver for small dense QPs).
"""

from __future__ import annotations

import threading
from dataclasses import dataclass, field
from typing import Any

import daqp
import numpy as np
from numpy.typing import ArrayLike, NDArray

from robustjump.core import checks
from robustjump.core.maneuver import Maneuver
from robustjump.core.record import Record
from robustjump.core.tvlqr import TimeVaryingLQR, discretise_step
from robustjump.errors import DimensionError

__all__ = ["MPCSettings", "RecedingHorizon", "design_mpc"]

FloatArray = NDArray[np.float64]
_BIG = 1e30


@dataclass(frozen=True)
class MPCSettings(Record):
    """Weights and reach of the receding-horizon correction (module notes).

    Attributes
    ----------
    lead : int
        Steps before the window's first state at which the correction starts acting.
    margin : float
        :math:`\\mu`, goal margin the predicted window states are asked to keep.
    input_weight : float
        :math:`r`, weight of the squared correction.
    slack_weight : float
        :math:`\\rho`, price of a unit of the largest predicted margin violation.
    input_slack_weight : float
        Price of a unit of the largest predicted violation of the input bounds.
    block : int
        Steps over which one correction is held (move blocking: fewer unknowns).
    """

    lead: int = 20
    margin: float = 0.0
    input_weight: float = 1.0
    slack_weight: float = 1.0e4
    input_slack_weight: float = 1.0e2
    block: int = 4

    def __post_init__(self) -> None:
        object.__setattr__(self, "lead", checks.integer(self.lead, "mpc lead", 0))
        object.__setattr__(self, "margin", checks.non_negative(self.margin, "mpc margin"))
        object.__setattr__(self, "input_weight",
                           checks.positive(self.input_weight, "mpc input_weight"))
        object.__setattr__(self, "slack_weight",
                           checks.positive(self.slack_weight, "mpc slack_weight"))
        object.__setattr__(self, "input_slack_weight",
                           checks.positive(self.input_slack_weight, "mpc input_slack_weight"))
        object.__setattr__(self, "block", checks.integer(self.block, "mpc block", 1))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict of the four fields."""
        return {"lead": self.lead, "margin": self.margin, "input_weight": self.input_weight,
                "slack_weight": self.slack_weight,
                "input_slack_weight": self.input_slack_weight, "block": self.block}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> MPCSettings:
        """Inverse of :meth:`to_dict`."""
        return cls(**data)


@dataclass(frozen=True, eq=False)
class RecedingHorizon:
    """The MPC of one plan, with everything independent of the measured state prebuilt.

    Build with :func:`design_mpc`.  ``command(k, x)`` has the signature of
    :meth:`robustjump.core.tvlqr.TimeVaryingLQR.command` (vectorised over states).

    Attributes
    ----------
    lqr : TimeVaryingLQR
        The pre-stabilising feedback along the plan.
    first, end : int
        The correction acts at steps ``first <= k < end`` (``end`` = the window's last
        state ``w_1``).
    window_start : int
        :math:`w_0`.
    settings : MPCSettings
    """

    lqr: TimeVaryingLQR
    first: int
    end: int
    window_start: int
    settings: MPCSettings
    _psi: FloatArray      # (R+1, R+1, n, n): Psi(i, j), region-relative
    _gvals: FloatArray    # (R+1, c): g_i (zero outside the window)
    _gm: FloatArray       # (R+1, c, R, m): d(G_i dx_i)/d v_l
    _gfree: FloatArray    # (R+1, R+1, c, n): G_i Psi(i, k)
    _um: FloatArray       # (R, m, R, m): d u_j / d v_l
    _ufree: FloatArray    # (R, R, m, n): -K_j Psi(j, k)
    _counts: dict[str, int] = field(default_factory=dict, repr=False)
    _lock: threading.Lock = field(default_factory=threading.Lock, repr=False)
    _cache: dict[int, tuple[FloatArray, FloatArray, FloatArray, FloatArray]] = field(
        default_factory=dict, repr=False)

    def counts(self) -> dict[str, int]:
        """How many states :meth:`command` was asked about in its region, and how many of
        them needed a QP (``qp``) or got no correction because DAQP failed (``failed``)."""
        with self._lock:
            return {k: int(self._counts.get(k, 0)) for k in ("states", "qp", "failed")}

    def _count(self, key: str, k: int) -> None:
        with self._lock:
            self._counts[key] = self._counts.get(key, 0) + k

    @property
    def steps(self) -> int:
        """Steps covered by the underlying LQR."""
        return self.lqr.steps

    @property
    def nominal_states(self) -> FloatArray:
        """The plan's states."""
        return self.lqr.nominal_states

    def _blocks(self, k: int) -> tuple[int, NDArray[np.int64]]:
        """Region-relative step and the window rows (region-relative states) ahead of it."""
        r = k - self.first
        rows = np.arange(max(r + 1, self.window_start - self.first), self.end - self.first + 1)
        return r, rows

    def free_response(self, k: int, dx: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Constraint values with no correction, for errors ``dx`` of shape (s, n).

        Returns
        -------
        margins : ndarray, shape (s, rows, c)
            :math:`g_i + G_i \\Psi(i, k)\\,\\delta x_k` of the window states ahead.
        inputs : ndarray, shape (s, R - r, m)
            Predicted commands :math:`\\bar u_j - K_j \\Psi(j, k) \\delta x_k`, unsaturated.
        """
        r, rows = self._blocks(k)
        marg = self._gvals[rows][None] + np.einsum("icn,sn->sic", self._gfree[rows, r], dx)
        ubar = self.lqr.nominal_u[self.first + r: self.end]
        inp = ubar[None] + np.einsum("jmn,sn->sjm", self._ufree[r:, r], dx)
        return marg, inp

    def solve(self, k: int, dx: ArrayLike) -> tuple[FloatArray, FloatArray, str]:
        """The correction sequence re-synthesised at step ``k`` from one error ``dx``.

        Returns
        -------
        v : ndarray, shape (end - k, m)
            Corrections of steps ``k .. end - 1`` (zero when none is needed).
        s : ndarray, shape (2,)
            The two slacks: the largest predicted violation of ``-margin`` by a window
            state ahead, and the largest predicted excess of a command over its bounds.
        how : str
            ``"free"`` (no QP needed), ``"qp"`` or ``"failed"`` (DAQP gave up: no
            correction).
        """
        if not self.first <= k < self.end:
            raise DimensionError(f"k must be in [{self.first}, {self.end}), got {k}")
        e = np.asarray(dx, dtype=float).reshape(1, -1)
        marg, inp = self.free_response(k, e)
        lo, hi = self.lqr.input_lower, self.lqr.input_upper
        if np.all(marg <= -self.settings.margin) and np.all((inp >= lo) & (inp <= hi)):
            return np.zeros((self.end - k, self.lqr.input_dim)), np.zeros(2), "free"
        return self._correction(k, marg[0], inp[0])

    def _correction(self, k: int, marg: FloatArray, inp: FloatArray,
                    ) -> tuple[FloatArray, FloatArray, str]:
        """The QP of step ``k`` from one free response (``marg`` (rows, c), ``inp`` (R - r, m))."""
        m = self.lqr.input_dim
        lo, hi = self.lqr.input_lower, self.lqr.input_upper
        steps = self.end - k
        nv = steps * m
        A, H, f, T = self._qp(k)
        nz = T.shape[1]
        nm = marg.size
        # bounds of the rows of _qp: variables, the two slacks, margins, inputs (twice)
        upper = np.empty(nz + 2 + nm + 2 * nv)
        lower = np.empty_like(upper)
        upper[:nz + 2] = _BIG
        lower[:nz] = -_BIG
        lower[nz:nz + 2] = 0.0
        a = nz + 2
        upper[a:a + nm] = -self.settings.margin - marg.reshape(-1)
        lower[a:a + nm] = -_BIG
        a += nm
        upper[a:a + nv] = (hi[None] - inp).reshape(-1)
        lower[a:a + nv] = -_BIG
        a += nv
        upper[a:] = _BIG
        lower[a:] = (lo[None] - inp).reshape(-1)
        z, _, flag, _ = daqp.solve(H, f, A, upper, lower, primal_tol=1e-9)
        if flag not in (1, 2):
            return np.zeros((steps, m)), np.zeros(2), "failed"
        z = np.asarray(z, float)
        return (T @ z[:nz]).reshape(steps, m), z[nz:], "qp"

    def _qp(self, k: int) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """The QP of step ``k`` that does not depend on the measured state, built once.

        Returns the constraint matrix (margin rows, then the input rows twice: upper bound
        with the input slack subtracted, lower bound with it added), the Hessian, the
        linear cost and the blocking matrix ``T`` (corrections ``v = T z``).
        """
        with self._lock:
            cached = self._cache.get(k)
        if cached is not None:
            return cached
        r, rows = self._blocks(k)
        m = self.lqr.input_dim
        ns = rows.size
        c = self._gvals.shape[1]
        steps = self.end - k
        nv = steps * m
        blk = self.settings.block
        nb = -(-steps // blk)
        # corrections held over blocks of `block` steps: v = T z
        T = np.kron(np.repeat(np.eye(nb), blk, axis=0)[:steps], np.eye(m))
        A_m = self._gm[rows][:, :, r:, :].reshape(ns * c, nv) @ T
        A_u = self._um[r:, :, r:, :].reshape(nv, nv) @ T
        nz = nb * m
        # two slacks: the largest margin violation and the largest input-bound violation
        # (a held correction cannot always keep every step of its block within the bounds)
        A = np.vstack([np.hstack([A_m, -np.ones((ns * c, 1)), np.zeros((ns * c, 1))]),
                       np.hstack([A_u, np.zeros((nv, 1)), -np.ones((nv, 1))]),
                       np.hstack([A_u, np.zeros((nv, 1)), np.ones((nv, 1))])])
        st = self.settings
        H = np.diag(np.concatenate([np.full(nz, st.input_weight * blk), [1e-3, 1e-3]]))
        f = np.concatenate([np.zeros(nz), [st.slack_weight, st.input_slack_weight]])
        out = (np.asarray(A, dtype=np.float64), np.asarray(H, dtype=np.float64),
               np.asarray(f, dtype=np.float64), np.asarray(T, dtype=np.float64))
        with self._lock:
            self._cache[k] = out
        return out

    def command(self, k: int, x_measured: ArrayLike) -> FloatArray:
        """Saturated commands at step ``k`` for measured states, shape (..., m).

        The LQR command plus the first re-synthesised correction (zero outside
        ``first <= k < end`` and wherever the free response meets every constraint).
        """
        x = np.asarray(x_measured, dtype=float)
        base = self.lqr.nominal_u[k] - (x - self.lqr.nominal_states[k]) @ self.lqr.gains[k].T
        if not self.first <= k < self.end:
            return np.clip(base, self.lqr.input_lower, self.lqr.input_upper)
        flat = x.reshape(-1, x.shape[-1])
        dx = flat - self.lqr.nominal_states[k]
        marg, inp = self.free_response(k, dx)
        lo, hi = self.lqr.input_lower, self.lqr.input_upper
        ok = (np.all(marg <= -self.settings.margin, axis=(1, 2))
              & np.all((inp >= lo) & (inp <= hi), axis=(1, 2)))
        out = base.reshape(-1, base.shape[-1]).copy()
        need = np.flatnonzero(~ok)
        failed = 0
        for i in need:  # the free response is known: straight to the QP
            v, _, how = self._correction(k, marg[i], inp[i])
            out[i] += v[0]
            failed += how == "failed"
        self._count("states", flat.shape[0])
        self._count("qp", need.size)
        self._count("failed", failed)
        return np.clip(out.reshape(base.shape), lo, hi)


def _local_constraints(system: Maneuver, X: FloatArray) -> tuple[FloatArray, FloatArray]:
    """The local goal constraints at ``X``; the margin's own linearisation for a system
    without :meth:`~robustjump.core.maneuver.Maneuver.goal_constraints` (central
    differences)."""
    own = getattr(system, "goal_constraints", None)
    if own is not None:
        return own(X)
    n = X.shape[-1]
    g = np.asarray(system.goal_margin(X), dtype=float)
    grads = np.empty(X.shape[:-1] + (n,))
    for i in range(n):
        h = 1e-6 * max(1.0, float(np.max(np.abs(X[..., i])))) if X.size else 1e-6
        e = np.zeros(n)
        e[i] = h
        grads[..., i] = (np.asarray(system.goal_margin(X + e), dtype=float)
                         - np.asarray(system.goal_margin(X - e), dtype=float)) / (2.0 * h)
    return g[..., None], grads[..., None, :]


def design_mpc(system: Maneuver, lqr: TimeVaryingLQR, window_start: int, window_steps: int,
               settings: MPCSettings | None = None) -> RecedingHorizon:
    """Build the receding-horizon controller of a plan (module notes).

    Parameters
    ----------
    system : Maneuver
    lqr : TimeVaryingLQR
        The time-varying LQR along the plan (its horizon must cover the window).
    window_start, window_steps : int
        The plan's window: states ``window_start .. window_start + window_steps``.
    settings : MPCSettings, optional

    Returns
    -------
    RecedingHorizon
    """
    checks.maneuver(system)
    checks.instance(lqr, "lqr", TimeVaryingLQR)
    s = checks.instance(MPCSettings() if settings is None else settings, "settings",
                        MPCSettings)
    w0 = checks.integer(window_start, "window_start", 0)
    W = checks.integer(window_steps, "window_steps", 0)
    end = w0 + W
    if end > lqr.steps:
        raise DimensionError(f"the window ends at step {end}, after the LQR's {lqr.steps} steps")
    first = max(0, w0 - s.lead) if W > 0 else end
    n, m = lqr.state_dim, lqr.input_dim
    R = end - first
    X = lqr.nominal_states
    U = lqr.nominal_u
    if R > 0 and lqr.phi is not None and lqr.gamma is not None:
        Phi, Gam = lqr.phi[first:end], lqr.gamma[first:end]
    elif R > 0:
        Phi, Gam = discretise_step(system, 0.5 * (X[first:end] + X[first + 1:end + 1]),
                                   U[first:end], lqr.dt)
    else:
        Phi, Gam = np.zeros((0, n, n)), np.zeros((0, n, m))
    K = lqr.gains[first:end]
    Acl = Phi - Gam @ K
    psi = np.zeros((R + 1, R + 1, n, n))
    for j in range(R + 1):
        psi[j, j] = np.eye(n)
        for i in range(j, R):
            psi[i + 1, j] = Acl[i] @ psi[i, j]
    vals, grads = _local_constraints(system, X[first:end + 1])
    vals = np.asarray(vals, float).reshape(R + 1, -1)
    grads = np.asarray(grads, float).reshape(R + 1, vals.shape[1], n)
    in_window = np.arange(first, end + 1) >= w0
    vals = np.where(in_window[:, None], vals, 0.0)
    grads = np.where(in_window[:, None, None], grads, 0.0)
    # response of state i to correction l: Psi(i, l + 1) Gamma_l for l < i
    resp = np.zeros((R + 1, R, n, m))
    for i in range(R + 1):
        for q in range(min(i, R)):
            resp[i, q] = psi[i, q + 1] @ Gam[q]
    gm = np.einsum("icn,ilnm->iclm", grads, resp)
    gfree = np.einsum("icn,ijnp->ijcp", grads, psi)
    um = np.zeros((R, m, R, m))
    for j in range(R):
        um[j, :, j, :] = np.eye(m)
        for q in range(j):
            um[j, :, q, :] = -K[j] @ resp[j, q]
    ufree = -np.einsum("jmn,jknp->jkmp", K, psi[:R, :R]) if R else np.zeros((0, 0, m, n))
    return RecedingHorizon(lqr=lqr, first=first, end=end, window_start=w0, settings=s,
                           _psi=psi, _gvals=vals, _gm=gm, _gfree=gfree, _um=um,
                           _ufree=ufree)
