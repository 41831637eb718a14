r"""Problems 2-5 of the paper for any discrete-time affine system.

For the system :math:`x(t+1) = A x(t) + B u(t) + c` (:class:`~robustjump.core.systems.AffineSystem`)
and a bounded region :math:`P = \{x : F x \le g\}` (:class:`~robustjump.core.polytope.Polytope`):

* :func:`feasible_trajectory` -- Problem 2: find :math:`x_0` and
  :math:`u(0), \dots, u(N-1)` with :math:`u_{min} \le u(t) \le u_{max}` such that
  :math:`x(0), \dots, x(N)` all lie in :math:`P`.
* :func:`min_norm_trajectory` -- Problem 3: the solution of Problem 2 of least
  :math:`\|u\|_2`.
* :func:`most_robust` -- Problem 4: the largest :math:`N \le N_{max}` for which Problem 2 is
  feasible, with the minimum-norm solution at that length.
* :func:`most_precise` -- Problem 5: the least :math:`\gamma` such that a trajectory stays
  in :math:`\{x : F (x - x_c) \le \gamma (g - F x_c)\}` for :math:`N` steps.

Convention: a window of ``steps`` steps has states ``x(0..steps)`` (all in the region) and
inputs ``u(0..steps-1)``; it lasts ``steps * dt`` seconds.

Method
------
States are eliminated (eq. 7 of the paper): :math:`x(t) = A^t x_0 + \sum_{k<t} A^{t-1-k}
B u(k) + d_t` with :math:`d_t = \sum_{j<t} A^j c`, so the decision variables are
:math:`(x_0, u)` only.  The matrices :math:`F A^t` are computed by repeated squaring and the
block-Toeplitz input map :math:`F A^{t-1-k} B` is one strided view of a stacked array; both
are built once for the longest length needed and sliced for shorter ones (the constraint
matrix of length :math:`N` is the top-left block of that of any longer length).

Problem 4 exploits monotonicity (feasible for :math:`N` implies feasible for every shorter
length).  Every probe is a strictly convex QP at one length, solved by DAQP (a dual
active-set solver for small dense QPs).  A probe starts on the region rows active at the
answer of the longest feasible probe so far and adds the rows it violates until all hold
(:func:`~robustjump.core.lazyqp.solve_rows`; exact, since a subset without a solution
proves there is none), so its cost follows the rows that matter rather than all
:math:`(N + 1) m` of them.  Problem 3 is solved once, at the length found, warm-started from
the last feasible probe.  In two dimensions a drift bound gives a first guess: if every
step moves :math:`w^\top x` by at least :math:`\delta > 0` inside :math:`P` for every
admissible input, no window is longer than :math:`(\max_P w^\top x - \min_P w^\top
x)/\delta`.  The search then brackets and bisects; correctness never depends on the guess.
Problems 2 and 5 are single LPs solved with HiGHS.  Every answer is re-simulated with the
system matrices and its largest constraint violation is stored in the result
(``max_residual``).

Long horizons.  The condensed matrices are dense, ``(N + 1) m x (nx + N nu)``, and the
active-set QP on them costs up to cubic in N (and loses accuracy through the powers of an
unstable A).  A length whose ``nx + N nu`` exceeds :data:`DENSE_MAX_VARIABLES` is solved
with the states kept as variables, by the banded interior-point method of
:mod:`robustjump.core.sparse` (cost linear in N): an elastic probe (one violation per
stage, an exact penalty of the strictly convex probe) decides feasibility, Problem 3 is
solved once at the length found (at ``max_steps`` it is tried first: a converged, verified
answer proves that length feasible and ends the search), Problem 5 carries gamma as a
constant extra state.  Windows of every length exist exactly when an admissible equilibrium
lies in the region (the mean of a long window is one, to within the region's width over its
length); a small QP looks for one first, and when it finds one the search starts at a long
``max_steps`` (and a long Problem 3 skips its feasibility probe).  Its
answers are re-simulated and checked like every other; when the method does not converge,
or its answer misses the tolerance, the dense path decides (solver ``"daqp"``/``"highs"``).
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass, field
from typing import Any

import highspy
import numpy as np
import scipy.sparse
from numpy.typing import ArrayLike, NDArray

from robustjump.core import checks
from robustjump.core.lazyqp import solve_rows
from robustjump.core.polytope import Polytope
from robustjump.core.record import Record
from robustjump.core.solvers import new_highs, solve_lp
from robustjump.core.sparse import (
    elastic_stages,
    min_norm_stages,
    precise_stages,
    solve_stages,
)
from robustjump.core.systems import AffineSystem, as_affine_system
from robustjump.errors import (
    ConfigError,
    DimensionError,
    EmptyRegionError,
    InfeasibleError,
    RegionError,
    SolverError,
)

__all__ = [
    "Problem",
    "problem",
    "step_count",
    "SynthesisResult",
    "feasible_trajectory",
    "min_norm_trajectory",
    "most_robust",
    "most_precise",
]

FloatArray = NDArray[np.float64]

_BIG = 1e30  # "infinite" bound for DAQP
# Stopping tolerance of DAQP's proximal-point iterations (needed because x0 carries no
# cost); DAQP's default stops early enough to leave 1e-7 errors in the minimum norm.
_ETA_PROX = 1e-12
_EPS_PROX = 1e-3  # proximal weight; DAQP's automatic choice misjudges some feasible QPs
_HIGHS_TIME_LIMIT = 60.0  # s, guard of the fallback QP solver


# --------------------------------------------------------------------------- result
def _frozen(a: ArrayLike) -> FloatArray:
    if isinstance(a, np.ndarray) and a.dtype == np.float64 and not a.flags.writeable:
        return a  # already an immutable float array (made by this module)
    out = np.array(a, dtype=float, copy=True)
    out.flags.writeable = False
    return out


@dataclass(frozen=True, eq=False)
class SynthesisResult(Record):
    """Answer of one of Problems 2-5.

    Attributes
    ----------
    problem : str
        ``"feasible"``, ``"min_norm"``, ``"most_robust"`` or ``"most_precise"``.
    steps : int
        Window length N: states ``x(0..N)``, inputs ``u(0..N-1)``.
    x0 : ndarray, shape (nx,)
        Initial state.
    u : ndarray, shape (steps, nu)
        Inputs.
    states : ndarray, shape (steps + 1, nx)
        States re-simulated from ``x0`` and ``u`` with the system matrices.
    objective : float
        0 for Problem 2, :math:`\\|u\\|_2` for Problems 3 and 4, :math:`\\gamma` for Problem 5.
    status : str
        ``"optimal"``; ``"max_steps_reached"`` when Problem 4 is feasible at ``max_steps``
        (a lower bound, not an optimum); ``"inaccurate"`` when ``max_residual`` exceeds the
        requested tolerance.
    max_residual : float
        Largest violation of the problem's constraints (region rows, scaled region rows for
        Problem 5, input bounds) by the re-simulated trajectory; <= 0 means all hold.
    solve_time : float
        Wall-clock time of the whole call, s.
    reached_max_steps : bool or None
        Problem 4 only: whether the window reached ``max_steps``.
    gamma : float or None
        Problem 5 only: the smallest scaling of the region.
    dt : float or None
        Sample time of the system when known, s.
    solver : str
        Back-end that produced the answer (``"daqp"``, ``"highs"``, ``"ipm"`` for the banded
        interior-point method of long horizons, or ``"none"``).
    probes : tuple of (int, bool)
        Problem 4 only: the lengths tested and whether each was feasible, in order.
    """

    problem: str
    steps: int
    x0: FloatArray
    u: FloatArray
    states: FloatArray
    objective: float
    status: str
    max_residual: float
    solve_time: float
    reached_max_steps: bool | None = None
    gamma: float | None = None
    dt: float | None = None
    solver: str = ""
    probes: tuple[tuple[int, bool], ...] = field(default_factory=tuple)

    def __post_init__(self) -> None:
        steps = step_count(self.steps, "steps")
        object.__setattr__(self, "steps", steps)
        for name in ("x0", "u", "states"):
            object.__setattr__(self, name, checks.array(getattr(self, name), name))
        u = self.u
        if u.ndim != 2:
            try:
                u = u.reshape(steps, -1) if steps else u.reshape(0, 0)
            except ValueError as err:
                raise DimensionError(f"u must have {steps} rows (one per step), got shape "
                                     f"{u.shape}") from err
        object.__setattr__(self, "x0", _frozen(self.x0))
        object.__setattr__(self, "u", _frozen(u))
        object.__setattr__(self, "states", _frozen(self.states))
        try:
            probes = tuple((int(n), bool(f)) for n, f in self.probes)
        except (TypeError, ValueError) as err:
            raise ConfigError(f"probes must be (length, feasible) pairs: {err}") from err
        object.__setattr__(self, "probes", probes)

    @property
    def duration(self) -> float | None:
        """Window length in seconds, ``steps * dt`` (None when dt is unknown)."""
        return None if self.dt is None else self.steps * self.dt

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-serialisable dict."""
        return {
            "problem": self.problem,
            "steps": self.steps,
            "x0": self.x0.tolist(),
            "u": self.u.tolist(),
            "states": self.states.tolist(),
            "objective": self.objective,
            "status": self.status,
            "max_residual": self.max_residual,
            "solve_time": self.solve_time,
            "reached_max_steps": self.reached_max_steps,
            "gamma": self.gamma,
            "dt": self.dt,
            "solver": self.solver,
            "probes": [list(p) for p in self.probes],
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> SynthesisResult:
        """Inverse of :meth:`to_dict`."""
        steps = int(data["steps"])
        u = np.asarray(data["u"], float)
        nu = u.shape[1] if u.ndim == 2 and u.size else 0
        return cls(
            problem=str(data["problem"]),
            steps=steps,
            x0=np.asarray(data["x0"], float),
            u=u.reshape(steps, nu) if steps else np.zeros((0, nu)),
            states=np.asarray(data["states"], float),
            objective=float(data["objective"]),
            status=str(data["status"]),
            max_residual=float(data["max_residual"]),
            solve_time=float(data["solve_time"]),
            reached_max_steps=data.get("reached_max_steps"),
            gamma=data.get("gamma"),
            dt=data.get("dt"),
            solver=str(data.get("solver", "")),
            probes=tuple(tuple(p) for p in data.get("probes", ())),
        )

    def to_json(self) -> str:
        """JSON text of :meth:`to_dict`."""
        return json.dumps(self.to_dict())

    @classmethod
    def from_json(cls, text: str) -> SynthesisResult:
        """Inverse of :meth:`to_json`; text that is not such JSON is a ConfigError."""
        if not isinstance(text, (str, bytes, bytearray)):
            raise ConfigError(f"text must be a JSON string, got {type(text).__name__}")
        try:
            data = json.loads(text)
        except (ValueError, RecursionError) as err:
            raise ConfigError(f"text is not valid JSON: {err}") from err
        return cls.from_dict(data)


# --------------------------------------------------------------------------- validation
def step_count(value: Any, name: str) -> int:
    """``value`` as a number of steps: an integer >= 0 (integral floats are accepted)."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        if isinstance(value, (float, np.floating)) and float(value).is_integer():
            value = int(value)
        else:
            raise ConfigError(f"{name} must be a non-negative integer, got {value!r}")
    if value < 0:
        raise ConfigError(f"{name} must be a non-negative integer, got {value}")
    return int(value)


def _bounds(u_min: ArrayLike, u_max: ArrayLike, nu: int) -> tuple[FloatArray, FloatArray]:
    if isinstance(u_min, (int, float)) and isinstance(u_max, (int, float)):  # fast path
        lo_f, hi_f = float(u_min), float(u_max)
        if lo_f <= hi_f and lo_f < np.inf and hi_f > -np.inf:
            return np.full(nu, lo_f), np.full(nu, hi_f)
    out = []
    for name, val in (("u_min", u_min), ("u_max", u_max)):
        try:
            arr = np.asarray(val, dtype=float)
        except (TypeError, ValueError) as err:
            raise DimensionError(f"{name} must be a number or an array of {nu}") from err
        if arr.ndim == 0:
            arr = np.full(nu, float(arr))
        if arr.shape != (nu,):
            raise DimensionError(
                f"{name} must be a scalar or have shape ({nu},) (one bound per input), "
                f"got shape {arr.shape}"
            )
        if np.any(np.isnan(arr)):
            raise ConfigError(f"{name} must not contain NaN")
        out.append(arr)
    lo, hi = out
    bad = np.flatnonzero(lo > hi)
    if bad.size:
        i = int(bad[0])
        raise ConfigError(
            f"u_min[{i}] = {lo[i]} exceeds u_max[{i}] = {hi[i]}: the input bounds are empty"
        )
    if np.any(lo == np.inf) or np.any(hi == -np.inf):
        raise ConfigError("u_min must be < +inf and u_max must be > -inf")
    return lo, hi


@dataclass(frozen=True)
class Problem:
    """Validated inputs shared by every synthesis problem (see :func:`problem`)."""

    system: AffineSystem
    region: Polytope
    Fn: FloatArray  # unit rows of the region
    gn: FloatArray
    u_lo: FloatArray
    u_hi: FloatArray
    x_ref: FloatArray  # Chebyshev centre of the region, anchor of the probe QP


def problem(system: Any, region: Any, u_min: ArrayLike, u_max: ArrayLike) -> Problem:
    """Check a system, a bounded non-empty region and input bounds; the shared inputs.

    Raises
    ------
    DimensionError, RegionError, EmptyRegionError, ConfigError
        On a mismatch of dimensions, an unbounded or empty region, or bad bounds.
    """
    system = as_affine_system(system)
    if not isinstance(region, Polytope):
        if hasattr(region, "F") and hasattr(region, "g"):
            region = Polytope(region.F, region.g)
        else:
            raise RegionError(f"region must be a Polytope, got {type(region).__name__}")
    if region.dim != system.nx:
        raise DimensionError(
            f"region has dimension {region.dim} but the system has {system.nx} states"
        )
    if region.is_empty():
        raise EmptyRegionError("the region is empty: no state satisfies F x <= g")
    if not region.is_bounded():
        raise RegionError("the region is unbounded; synthesis needs a bounded polytope")
    u_lo, u_hi = _bounds(u_min, u_max, system.nu)
    Fn, gn, _ = region.unit_rows
    x_ref, _ = region.chebyshev_center()
    return Problem(system, region, Fn, gn, u_lo, u_hi, x_ref)


# --------------------------------------------------------------------------- prediction
class _Prediction:
    """Condensed constraint data ``F x(t) <= g`` over ``t = 0..N`` for ``N <= n_max``.

    ``matrix`` has shape ``((n_max + 1) m, nx + n_max nu)``; the problem of length N uses
    its top-left ``((N + 1) m, nx + N nu)`` block and the first ``(N + 1) m`` entries of
    ``rhs``.
    """

    def __init__(self, system: AffineSystem, F: FloatArray, g: FloatArray, n_max: int):
        A, B, c = system.A, system.B, system.c
        assert c is not None  # AffineSystem always sets c
        m, nx = F.shape
        nu = B.shape[1]
        # F A^t for t = 0..n_max by repeated squaring (log2(n_max) batched products)
        FP = np.empty((n_max + 1, m, nx))
        FP[0] = F
        filled, Ak = 1, A
        while filled < n_max + 1:
            k = min(filled, n_max + 1 - filled)
            np.matmul(FP[:k], Ak, out=FP[filled : filled + k])
            filled += k
            if filled < n_max + 1:
                Ak = Ak @ Ak
        self.m, self.nx, self.nu, self.n_max = m, nx, nu, n_max
        # e_t = F d_t with d_t = sum_{j<t} A^j c
        e = np.empty((n_max + 1, m))
        e[0] = 0.0
        M = np.empty(((n_max + 1) * m, nx + n_max * nu))
        M[:, :nx] = FP.reshape(-1, nx)
        if n_max:
            np.cumsum(FP[:-1] @ c, axis=0, out=e[1:])
            # R[n_max - 1 - j] = F A^j B, R[n_max:] = 0; row block t, column block k of the
            # input map is R[n_max - t + k]: a strided view with a negative step over t
            R = np.empty((2 * n_max, m, nu))
            np.matmul(FP[n_max - 1 :: -1], B, out=R[:n_max])
            R[n_max:] = 0.0
            s0, s1, s2 = R.strides
            T = np.ndarray((n_max + 1, m, n_max, nu), dtype=float, buffer=R,
                           offset=n_max * s0, strides=(-s0, s1, s0, s2))
            M[:, nx:] = T.reshape((n_max + 1) * m, n_max * nu)
        self.matrix = M
        self.rhs = (g[None, :] - e).reshape(-1)
        self.offset = e  # F d_t, shape (n_max + 1, m)

    def rows(self, n: int) -> tuple[FloatArray, FloatArray]:
        r = (n + 1) * self.m
        return self.matrix[:r, : self.nx + n * self.nu], self.rhs[:r]


class _Workspace:
    """Prediction data grown on demand (doubling) for one validated problem."""

    def __init__(self, prob: Problem):
        self.prob = prob
        self.pred: _Prediction | None = None

    def reserve(self, n: int) -> None:
        """Build the prediction data for lengths up to at least n."""
        if self.pred is None or self.pred.n_max < n:
            n_build = n if self.pred is None else max(n, 2 * self.pred.n_max)
            self.pred = _Prediction(self.prob.system, self.prob.Fn, self.prob.gn, n_build)

    def rows(self, n: int) -> tuple[FloatArray, FloatArray]:
        self.reserve(n)
        assert self.pred is not None
        return self.pred.rows(n)


# --------------------------------------------------------------------------- solvers
#: A warm start of the dense solves: a point ``z = (x0, u)`` (of any length) and the rows
#: of the region active at it.
_Warm = tuple[FloatArray, NDArray[np.intp]]


def _qp_daqp(
    ws: _Workspace, n: int, u_lo: FloatArray, u_hi: FloatArray, tol: float, probe: bool = False,
    start: FloatArray | None = None, warm: _Warm | None = None,
) -> tuple[str, FloatArray | None, _Warm | None]:
    """One dense QP over ``z = (x0, u)`` with DAQP.

    ``probe=False``: Problem 3, objective ``|u|^2 / 2``; ``x0`` carries no cost, and DAQP's
    proximal-point iterations handle the semidefinite Hessian.  ``probe=True``: the
    strictly convex ``(|x0 - x_ref|^2 + |u|^2) / 2``, whose infeasibility verdicts are
    reliable; used to test lengths.  ``start`` warm-starts DAQP (e.g. a probe's answer).
    ``warm`` (the answer of another length and its active rows) starts the solve on those
    rows only, grown by :func:`~robustjump.core.lazyqp.solve_rows` until every row holds.

    Returns ("optimal", z, warm start for the next solve), ("infeasible", None, None) or
    ("failed", None, None).
    """
    M, b = ws.rows(n)
    nx, nu = ws.prob.system.nx, ws.prob.system.nu
    nz = nx + n * nu
    H = np.eye(nz)
    f = np.zeros(nz)
    if probe:
        f[:nx] = -ws.prob.x_ref
        settings: dict[str, Any] = {"eps_prox": 0.0}
    else:
        H[:nx, :nx] = 0.0
        settings = {"eps_prox": _EPS_PROX, "eta_prox": _ETA_PROX}
    upper = np.empty(nz + b.size)
    lower = np.empty(nz + b.size)
    upper[:nx] = _BIG
    lower[:nx] = -_BIG
    upper[nx:nz].reshape(n, nu)[:] = np.minimum(u_hi, _BIG)
    lower[nx:nz].reshape(n, nu)[:] = np.maximum(u_lo, -_BIG)
    upper[nz:] = b
    lower[nz:] = -_BIG
    rows = None
    if warm is not None:
        zw, rows = warm
        k = min(nz, zw.size)
        start = np.empty(nz)
        start[:k] = zw[:k]
        if k < nz:  # the steps beyond the warm start: inputs nearest zero
            start[k:] = np.minimum(np.maximum(0.0, lower[k:nz]), upper[k:nz])
    flag, z, active = solve_rows(H, f, M, upper, lower, tol, settings, rows, start)
    if flag in (1, 2):
        assert z is not None
        return "optimal", z, (z, active)
    if flag == -1:
        return "infeasible", None, None
    return "failed", None, None


def _lp_feasible(ws: _Workspace, n: int, u_lo: FloatArray, u_hi: FloatArray) -> bool:
    """Feasibility of length n by an LP with HiGHS (fallback of the DAQP probe)."""
    M, b = ws.rows(n)
    nx, nu = ws.prob.system.nx, ws.prob.system.nu
    res = solve_lp(
        np.zeros(nx + n * nu), M, np.full(b.size, -np.inf), b,
        np.concatenate([np.full(nx, -np.inf), np.tile(u_lo, n)]),
        np.concatenate([np.full(nx, np.inf), np.tile(u_hi, n)]),
    )
    if res.status not in ("optimal", "infeasible"):
        raise SolverError(f"HiGHS could not decide feasibility of {n} steps ({res.status})",
                          solver="highs", status=res.status)
    return res.status == "optimal"


def _qp_highs(
    ws: _Workspace, n: int, u_lo: FloatArray, u_hi: FloatArray
) -> tuple[str, FloatArray | None]:
    """Problem 3 at length n with the HiGHS QP solver (fallback)."""
    M, b = ws.rows(n)
    nx, nu = ws.prob.system.nx, ws.prob.system.nu
    nz = nx + n * nu
    h = new_highs()
    h.setOptionValue("primal_feasibility_tolerance", 1e-10)
    h.setOptionValue("time_limit", _HIGHS_TIME_LIMIT)
    model = highspy.HighsModel()
    lp = model.lp_
    lp.num_col_ = nz
    lp.num_row_ = b.size
    lp.col_cost_ = np.zeros(nz)
    lp.col_lower_ = np.concatenate([np.full(nx, -np.inf), np.tile(u_lo, n)])
    lp.col_upper_ = np.concatenate([np.full(nx, np.inf), np.tile(u_hi, n)])
    lp.row_lower_ = np.full(b.size, -np.inf)
    lp.row_upper_ = b
    S = scipy.sparse.csc_matrix(M)
    lp.a_matrix_.format_ = highspy.MatrixFormat.kColwise
    lp.a_matrix_.start_ = S.indptr.astype(np.int32)
    lp.a_matrix_.index_ = S.indices.astype(np.int32)
    lp.a_matrix_.value_ = S.data.astype(float)
    hess = model.hessian_
    hess.dim_ = nz
    hess.format_ = highspy.HessianFormat.kTriangular
    # every column carries its diagonal entry (0 for x0): HiGHS' QP solver can stall on
    # columns without one
    hess.start_ = np.arange(nz + 1, dtype=np.int32)
    hess.index_ = np.arange(nz, dtype=np.int32)
    hess.value_ = np.concatenate([np.zeros(nx), np.ones(n * nu)])
    h.passModel(model)
    h.run()
    status = h.getModelStatus()
    if status == highspy.HighsModelStatus.kOptimal:
        return "optimal", np.array(h.getSolution().col_value, dtype=float)
    if status == highspy.HighsModelStatus.kInfeasible:
        return "infeasible", None
    return "failed", None


#: Largest number of decision variables (nx + N nu) solved by the condensed dense
#: formulation; longer horizons go to the banded interior-point method (measured crossover,
#: benchmarks/bench_horizon.py).
DENSE_MAX_VARIABLES = 200
#: Iteration limit of the banded Problem 3 tried first at ``max_steps`` (it fails quickly
#: when that length is infeasible; a converged, verified answer settles the search).
_IPM_FIRST_ITERATIONS = 40
_EPS_PENALTY = 1e-6  # regularisation weight of the elastic probe (1 / exact-penalty weight)


def _dense(prob: Problem, n: int) -> bool:
    """Whether length n is solved by the condensed (dense) formulation."""
    return prob.system.nx + n * prob.system.nu <= DENSE_MAX_VARIABLES


def _flat(x0: FloatArray, u: FloatArray) -> FloatArray:
    return np.concatenate([x0, u.reshape(-1)])


def _ipm_probe(prob: Problem, n: int, u_lo: FloatArray, u_hi: FloatArray, tol: float,
               ) -> tuple[bool | None, FloatArray | None]:
    """Feasibility of length n by the banded elastic probe: (verdict, z of the probe).

    The smallest total violation is 0 exactly when a window exists; an answer with a small
    violation is re-checked with a 1000 times stronger penalty (so that a large multiplier
    of the probe cannot pass for infeasibility).  The verdict is None when the
    interior-point method did not converge.
    """
    sys_ = prob.system
    assert sys_.c is not None
    eps = _EPS_PENALTY
    for _ in range(3):
        P = elastic_stages(sys_.A, sys_.B, sys_.c, prob.Fn, prob.gn, u_lo, u_hi, n,
                           prob.x_ref, eps)
        y0 = np.zeros((n + 1, sys_.nx + 1))
        y0[:, : sys_.nx] = prob.x_ref
        sol = solve_stages(P, y_start=y0)
        violation = float(np.max(sol.y[:, -1]))
        if not sol.converged:
            return None, None
        z = _flat(sol.y[0, : sys_.nx], sol.u)
        if violation <= 0.1 * tol:
            return True, z
        if violation > 1e-6:
            return False, None
        eps *= 1e-3
    return False, None


def _ipm_min_norm(prob: Problem, n: int, tol: float, max_iter: int = 80,
                  ) -> tuple[FloatArray, _Trajectory] | None:
    """Problem 3 at a feasible length n by the banded interior-point method (None: failed).

    The answer ``z`` is returned with its re-simulation from ``(x0, u)``; through unstable
    dynamics the solver's rounding can grow into a violation above ``tol``, and then the
    region is tightened by twice that violation and the problem solved once more.
    ``max_iter`` limits each solve.
    """
    sys_ = prob.system
    assert sys_.c is not None
    margin = 0.0
    found: tuple[FloatArray, _Trajectory] | None = None
    for _ in range(2):
        P = min_norm_stages(sys_.A, sys_.B, sys_.c, prob.Fn, prob.gn - margin, prob.u_lo,
                            prob.u_hi, n)
        sol = solve_stages(P, y_start=np.tile(prob.x_ref, (n + 1, 1)), max_iter=max_iter)
        if not sol.converged:
            return found
        z = _flat(sol.y[0], sol.u)
        found = z, _trajectory(prob, z, n)
        if found[1].residual <= tol:
            return found
        margin = 2.0 * found[1].residual
    return found


@dataclass(frozen=True)
class _Trajectory:
    x0: FloatArray
    u: FloatArray
    states: FloatArray
    residual: float


def _trajectory(prob: Problem, z: FloatArray, n: int, region: Polytope | None = None,
                ) -> _Trajectory:
    """Re-simulate ``z = (x0, u)`` and measure its largest constraint violation."""
    sys_ = prob.system
    x0 = z[: sys_.nx]
    u_raw = z[sys_.nx : sys_.nx + n * sys_.nu].reshape(n, sys_.nu)
    u = np.minimum(np.maximum(u_raw, prob.u_lo), prob.u_hi)  # bounds hold exactly
    states = sys_._simulate(x0, u)
    reg = prob.region if region is None else region
    res = float(np.max(states @ reg.F.T - reg.g)) if reg.n_constraints else -np.inf
    x0 = x0.copy()
    for arr in (x0, u, states):
        arr.flags.writeable = False
    return _Trajectory(x0, u, states, res)


def _verified(prob: Problem, ws: _Workspace, n: int, z: FloatArray, solver: str, tol: float,
              traj: _Trajectory | None = None) -> tuple[_Trajectory, str]:
    """Re-simulate a Problem-3 answer (unless ``traj`` is its re-simulation); re-solve with
    DAQP or HiGHS if it violates ``tol``."""
    traj = _trajectory(prob, z, n) if traj is None else traj
    if traj.residual > tol and solver == "ipm":
        status, z2, _ = _qp_daqp(ws, n, prob.u_lo, prob.u_hi, 1e-2 * tol)
        if status == "optimal":
            assert z2 is not None
            traj2 = _trajectory(prob, z2, n)
            if traj2.residual < traj.residual:
                traj, solver = traj2, "daqp"
    if traj.residual > tol and solver != "highs":
        status, z2 = _qp_highs(ws, n, prob.u_lo, prob.u_hi)
        if status == "optimal":
            assert z2 is not None
            traj2 = _trajectory(prob, z2, n)
            if traj2.residual < traj.residual:
                return traj2, "highs"
    return traj, solver


def _feasible(prob: Problem, ws: _Workspace, n: int, tol: float, free_inputs: bool = False,
              ) -> bool:
    """Whether a window of n steps exists (with or without the input bounds)."""
    if n == 0:
        return True
    lo = np.full(prob.system.nu, -np.inf) if free_inputs else prob.u_lo
    hi = np.full(prob.system.nu, np.inf) if free_inputs else prob.u_hi
    if not _dense(prob, n):
        ok, _ = _ipm_probe(prob, n, lo, hi, tol)
        if ok is not None:
            return ok
    status, _, _ = _qp_daqp(ws, n, lo, hi, 1e-2 * tol, probe=True)
    if status == "failed":
        return _lp_feasible(ws, n, lo, hi)
    return status == "optimal"


def _min_norm(prob: Problem, ws: _Workspace, n: int, tol: float, known_feasible: bool = False,
              start: FloatArray | None = None, warm: _Warm | None = None,
              ) -> tuple[str, _Trajectory | None, str]:
    """Problem 3 at length n, verified: (status, trajectory, solver).

    DAQP first (warm-started from ``warm``, a probe's answer and active rows, when given);
    a failure, or an infeasibility verdict that the strictly convex probe contradicts,
    hands over to the HiGHS QP solver.
    """
    if n == 0:
        center, _ = prob.region.chebyshev_center()
        return "optimal", _trajectory(prob, center, 0), "highs"
    if not _dense(prob, n):
        # an admissible equilibrium in the region makes every length feasible (a hint: the
        # dense path below decides when the banded solve does not verify)
        if not known_feasible and not _rests(prob) and not _feasible(prob, ws, n, tol):
            return "infeasible", None, "ipm"
        found = _ipm_min_norm(prob, n, tol)
        if found is not None:
            traj, solver = _verified(prob, ws, n, found[0], "ipm", tol, found[1])
            return "optimal", traj, solver
        start = warm = None  # the dense path below is the fallback
    status, z, _ = _qp_daqp(ws, n, prob.u_lo, prob.u_hi, 1e-2 * tol, start=start, warm=warm)
    solver = "daqp"
    if status == "infeasible" and not known_feasible and not _feasible(prob, ws, n, tol):
        return "infeasible", None, solver
    if status != "optimal":
        status, z = _qp_highs(ws, n, prob.u_lo, prob.u_hi)
        solver = "highs"
        if status != "optimal":
            raise SolverError(
                f"neither DAQP nor HiGHS solved the {n}-step minimum-norm problem "
                f"(HiGHS: {status})", solver="highs", status=status,
            )
    assert z is not None
    traj, solver = _verified(prob, ws, n, z, solver, tol)
    return "optimal", traj, solver


# --------------------------------------------------------------------------- search
def _drift_bound(prob: Problem) -> int | None:
    """Upper bound on the window length from a monotone drift (2-D regions), or None.

    For a direction w, if every step from a state of the region under an admissible input
    changes ``w @ x`` by at least ``delta > 0`` (or at most ``-delta``), no window is longer
    than ``width_w / delta``.  Directions tried: the two axes and the mean drift over the
    vertices.  (Plain floats: for a handful of vertices this beats array overheads.)
    """
    sys_ = prob.system
    lo_l, hi_l = prob.u_lo.tolist(), prob.u_hi.tolist()
    if sys_.nx != 2 or not all(map(math.isfinite, lo_l + hi_l)):
        return None
    verts = prob.region.vertices_array.tolist()
    (a11, a12), (a21, a22) = sys_.A.tolist()
    assert sys_.c is not None
    c1, c2 = sys_.c.tolist()
    B1, B2 = sys_.B.tolist()
    um = [0.5 * (h + lo) for lo, h in zip(lo_l, hi_l, strict=True)]
    du = [0.5 * (h - lo) for lo, h in zip(lo_l, hi_l, strict=True)]
    xs = [v[0] for v in verts]
    ys = [v[1] for v in verts]
    d1 = [(a11 - 1.0) * x + a12 * y + c1 for x, y in verts]  # drift without input
    d2 = [a21 * x + (a22 - 1.0) * y + c2 for x, y in verts]

    def bound(prog: list[float], proj: list[float], wb: list[float]) -> float:
        u_mid = sum(w * u for w, u in zip(wb, um, strict=True))
        u_rad = sum(abs(w) * d for w, d in zip(wb, du, strict=True))
        delta = max(min(prog) + u_mid - u_rad, -(max(prog) + u_mid + u_rad))
        return (max(proj) - min(proj)) / delta if delta > 0 else math.inf

    best = min(bound(d1, xs, B1), bound(d2, ys, B2))
    m1 = sum(d1) / len(d1) + sum(b * u for b, u in zip(B1, um, strict=True))
    m2 = sum(d2) / len(d2) + sum(b * u for b, u in zip(B2, um, strict=True))
    norm = math.hypot(m1, m2)
    if norm > 0:
        w1, w2 = m1 / norm, m2 / norm
        best = min(best, bound([w1 * p + w2 * q for p, q in zip(d1, d2, strict=True)],
                               [w1 * x + w2 * y for x, y in verts],
                               [w1 * b1 + w2 * b2 for b1, b2 in zip(B1, B2, strict=True)]))
    if not math.isfinite(best):
        return None
    return int(math.floor(best * (1 + 1e-9) + 1e-9))


def _rests(prob: Problem) -> bool:
    """Whether an admissible equilibrium lies in the region (one small QP with DAQP).

    A state ``x = A x + B u + c`` of the region under an input within the bounds is a
    window of every length, so the longest window then reaches any ``max_steps``.  The QP
    (the equilibrium nearest ``(x_ref, 0)``, the dynamics as rows with equal bounds)
    answers to its tolerance only: it is a hint, and the search confirms it with a
    verified trajectory.
    """
    sys_ = prob.system
    nx, nu = sys_.nx, sys_.nu
    k = prob.Fn.shape[0]
    assert sys_.c is not None
    rows = np.block([[sys_.A - np.eye(nx), sys_.B], [prob.Fn, np.zeros((k, nu))]])
    upper = np.concatenate([np.full(nx, _BIG), np.minimum(prob.u_hi, _BIG), -sys_.c, prob.gn])
    lower = np.concatenate([np.full(nx, -_BIG), np.maximum(prob.u_lo, -_BIG), -sys_.c,
                            np.full(k, -_BIG)])
    cost = np.concatenate([-prob.x_ref, np.zeros(nu)])
    flag, _, _ = solve_rows(np.eye(nx + nu), cost, rows, upper, lower, 1e-11,
                            {"eps_prox": 0.0})
    return flag in (1, 2)


def _dense_probe(prob: Problem, ws: _Workspace, n: int, tol: float, warm: _Warm | None,
                 ) -> tuple[bool, FloatArray | None, _Warm | None]:
    """Feasibility of length n by DAQP: (verdict, z, warm start for the next solve).

    The strictly convex probe decides, started on the rows active at ``warm``, and the LP
    when DAQP fails.
    """
    status, z, out = _qp_daqp(ws, n, prob.u_lo, prob.u_hi, 1e-2 * tol, probe=True, warm=warm)
    if status == "failed":
        return _lp_feasible(ws, n, prob.u_lo, prob.u_hi), None, None
    return status == "optimal", z, out


def _longest(prob: Problem, ws: _Workspace, max_steps: int, tol: float, hint: int | None,
             ) -> tuple[int, _Trajectory | None, str, list[tuple[int, bool]]]:
    """Largest feasible length <= max_steps, with its verified minimum-norm trajectory.

    Feasibility is monotone in the length, so the search keeps a feasible ``lo`` and an
    infeasible ``hi``.  A hint (an upper bound that is not trusted: it is confirmed by a
    probe) starts the search at 85 % of its value and brackets it; without a hint, or when
    the hint proves wrong, the search doubles upwards; a doubling that would reach a long
    (banded) ``max_steps`` at the next step goes there at once, where Problem 3 is tried
    first.  A long ``max_steps`` is tried first of all when an admissible equilibrium lies in
    the region (:func:`_rests`).
    Then it bisects.  Every dense probe starts from the answer of the longest feasible probe
    so far and the rows active there, and Problem 3 is solved once, at the length found,
    from the last feasible probe.
    """
    probes: list[tuple[int, bool]] = []
    lo, hi = 0, max_steps + 1  # lo feasible; hi infeasible, or max_steps + 1 (not needed)
    z_lo: FloatArray | None = None
    warm: _Warm | None = None  # answer and active rows of the dense probe at lo
    # Problem 3's answer at lo and its re-simulation, when already solved
    z_final: tuple[FloatArray, _Trajectory] | None = None
    top: int | None = None  # upper end of the current bracket (tentative while > hi - 1)
    pending: int | None = None
    if hint is not None and max_steps > 0:
        top = min(hint + 1, hi)
        pending = min(max(1, int(0.85 * hint)), max_steps)
        if _dense(prob, min(top, max_steps)):
            ws.reserve(min(top, max_steps))
    elif max_steps > 0 and not _dense(prob, max_steps) and _rests(prob):
        pending = max_steps  # every length is feasible: one long solve settles the search
    while hi - lo > 1:
        if pending is not None:
            n, pending = pending, None
        elif top is not None and lo + 1 < top:
            n = (lo + top) // 2
        elif top is not None and top < hi:
            n = top  # confirm the hinted bound
        else:
            n = min(2 * lo, hi - 1) if lo else 1
            if hi > max_steps and not _dense(prob, max_steps) and 2 * n >= max_steps:
                # the doubling would reach a long (banded) max_steps next: one long solve
                # instead of two (Problem 3 is tried first there, and a verified answer
                # ends the search)
                n = max_steps
        out: _Warm | None = None
        solved: tuple[FloatArray, _Trajectory] | None = None  # Problem 3's answer at n
        if _dense(prob, n):
            ok, z, out = _dense_probe(prob, ws, n, tol, warm)
        else:  # long horizon: the banded elastic probe, Problem 3 once at the end
            if n == max_steps:  # Problem 3 first: its verified answer would end the search
                solved = _ipm_min_norm(prob, n, tol, _IPM_FIRST_ITERATIONS)
                if solved is not None and solved[1].residual > tol:
                    solved = None
            verdict, z = (True, solved[0]) if solved is not None else _ipm_probe(
                prob, n, prob.u_lo, prob.u_hi, tol)
            if verdict is None:  # not converged: the dense formulation decides
                ok, z, out = _dense_probe(prob, ws, n, tol, None)
            else:
                ok = verdict
        probes.append((n, ok))
        if ok:
            lo, z_lo, warm, z_final = n, z, out, solved
        else:
            hi = n
        if top is not None and lo >= top:
            top = None  # the hint was too small
        if hi <= max_steps:
            top = hi if top is None else min(top, hi)
    if lo == 0:
        return 0, None, "none", probes
    if z_final is not None:
        verified, solver = _verified(prob, ws, lo, z_final[0], "ipm", tol, z_final[1])
        return lo, verified, solver, probes
    _, traj, solver = _min_norm(prob, ws, lo, tol, known_feasible=True, start=z_lo, warm=warm)
    return lo, traj, solver, probes


def _diagnose(prob: Problem, ws: _Workspace, steps: int, tol: float) -> InfeasibleError:
    """The reason why no window of ``steps`` steps exists."""
    longest, _, _, _ = _longest(prob, ws, steps - 1, tol, _drift_bound(prob))
    if longest == 0:
        if _feasible(prob, ws, 1, tol, free_inputs=True):
            return InfeasibleError(
                "the input bounds are too tight: without them some state of the region "
                "survives one step, within [u_min, u_max] none does",
                reason="input_bounds", longest_feasible=0,
            )
        return InfeasibleError(
            "no state of the region survives one step: A x + B u + c leaves the region for "
            "every x in it and every input, even without input bounds",
            reason="no_one_step", longest_feasible=0,
        )
    if _feasible(prob, ws, steps, tol, free_inputs=True):
        return InfeasibleError(
            f"the input bounds are too tight for a {steps}-step window (it exists without "
            f"them); the longest feasible window within [u_min, u_max] is {longest} steps",
            reason="input_bounds", longest_feasible=longest,
        )
    return InfeasibleError(
        f"no trajectory stays in the region for {steps} steps; the longest feasible window "
        f"is {longest} steps",
        reason="too_many_steps", longest_feasible=longest,
    )


def _status(residual: float, tol: float, default: str = "optimal") -> str:
    return default if residual <= tol else "inaccurate"


# --------------------------------------------------------------------------- public API
def feasible_trajectory(
    system: Any, region: Polytope, u_min: ArrayLike, u_max: ArrayLike, steps: int,
    tol: float = 1e-9,
) -> SynthesisResult:
    """Problem 2: some ``(x0, u)`` keeping ``x(0..steps)`` in the region (LP, HiGHS).

    Parameters
    ----------
    system : AffineSystem or object with ``.A``, ``.B`` (and optionally ``.c``)
        Discrete-time dynamics.
    region : Polytope
        Bounded, non-empty region of dimension ``nx``.
    u_min, u_max : float or array_like, shape (nu,)
        Input bounds (infinite values allowed).
    steps : int
        Window length N >= 0.
    tol : float
        Largest constraint violation accepted as ``status == "optimal"``.

    Returns
    -------
    SynthesisResult
        ``objective`` is 0.

    Raises
    ------
    InfeasibleError
        With ``reason`` ``"no_one_step"``, ``"input_bounds"`` or ``"too_many_steps"`` and
        ``longest_feasible``; :class:`~robustjump.errors.EmptyRegionError` (reason
        ``"empty_region"``, also a RegionError) for an empty region.
    RegionError
        If the region is unbounded.
    DimensionError, ConfigError
        For inconsistent shapes or invalid bounds / steps; the message names the argument.
    """
    t0 = time.perf_counter()
    prob = problem(system, region, u_min, u_max)
    steps = step_count(steps, "steps")
    ws = _Workspace(prob)
    traj: _Trajectory | None
    if steps == 0:
        center, _ = prob.region.chebyshev_center()
        traj, solver = _trajectory(prob, center, 0), "highs"
    elif not _dense(prob, steps) and (
            probe := _ipm_probe(prob, steps, prob.u_lo, prob.u_hi, tol))[0] is not None:
        if not probe[0]:
            raise _diagnose(prob, ws, steps, tol)
        assert probe[1] is not None
        traj, solver = _trajectory(prob, probe[1], steps), "ipm"
        if traj.residual > tol:
            _, traj2, solver2 = _min_norm(prob, ws, steps, tol, known_feasible=True)
            if traj2 is not None and traj2.residual < traj.residual:
                traj, solver = traj2, solver2
    else:
        M, b = ws.rows(steps)
        nx, nu = prob.system.nx, prob.system.nu
        res = solve_lp(
            np.zeros(nx + steps * nu), M, np.full(b.size, -np.inf), b,
            np.concatenate([np.full(nx, -np.inf), np.tile(prob.u_lo, steps)]),
            np.concatenate([np.full(nx, np.inf), np.tile(prob.u_hi, steps)]),
        )
        if res.status == "infeasible":
            raise _diagnose(prob, ws, steps, tol)
        if res.status != "optimal":
            status, traj, solver = _min_norm(prob, ws, steps, tol)
            if traj is None:
                raise _diagnose(prob, ws, steps, tol)
        else:
            assert res.x is not None
            traj, solver = _trajectory(prob, res.x, steps), "highs"
    return SynthesisResult(
        problem="feasible", steps=steps, x0=traj.x0, u=traj.u, states=traj.states,
        objective=0.0, status=_status(traj.residual, tol), max_residual=traj.residual,
        solve_time=time.perf_counter() - t0, dt=prob.system.dt, solver=solver,
    )


def min_norm_trajectory(
    system: Any, region: Polytope, u_min: ArrayLike, u_max: ArrayLike, steps: int,
    tol: float = 1e-9,
) -> SynthesisResult:
    """Problem 3: the solution of Problem 2 with the least :math:`\\|u\\|_2` (QP, DAQP).

    Parameters and errors as :func:`feasible_trajectory`; ``objective`` is
    :math:`\\|u\\|_2` (the input sequence is unique, ``x0`` may not be).
    """
    t0 = time.perf_counter()
    prob = problem(system, region, u_min, u_max)
    steps = step_count(steps, "steps")
    ws = _Workspace(prob)
    status, traj, solver = _min_norm(prob, ws, steps, tol)
    if traj is None:
        raise _diagnose(prob, ws, steps, tol)
    return SynthesisResult(
        problem="min_norm", steps=steps, x0=traj.x0, u=traj.u, states=traj.states,
        objective=float(np.linalg.norm(traj.u)), status=_status(traj.residual, tol),
        max_residual=traj.residual, solve_time=time.perf_counter() - t0, dt=prob.system.dt,
        solver=solver,
    )


def most_robust(
    system: Any, region: Polytope, u_min: ArrayLike, u_max: ArrayLike, max_steps: int,
    tol: float = 1e-9,
) -> SynthesisResult:
    """Problem 4: the longest window (at most ``max_steps``) and its minimum-norm solution.

    Parameters
    ----------
    system, region, u_min, u_max, tol
        As :func:`feasible_trajectory`.
    max_steps : int
        Longest window searched.

    Returns
    -------
    SynthesisResult
        ``steps`` is the largest feasible length, ``objective`` its least
        :math:`\\|u\\|_2`.  When ``steps == max_steps`` the window may be longer:
        ``reached_max_steps`` is True and ``status`` is ``"max_steps_reached"``.
        ``probes`` lists the lengths tested.

    Raises
    ------
    InfeasibleError
        ``"no_one_step"`` or ``"input_bounds"`` when not even one step is possible (and
        ``max_steps >= 1``); EmptyRegionError for an empty region.
    """
    t0 = time.perf_counter()
    prob = problem(system, region, u_min, u_max)
    max_steps = step_count(max_steps, "max_steps")
    ws = _Workspace(prob)
    n, traj, solver, probes = _longest(prob, ws, max_steps, tol, _drift_bound(prob))
    if n == 0:
        if max_steps >= 1:
            raise _diagnose(prob, ws, 1, tol)
        status, traj, solver = _min_norm(prob, ws, 0, tol)
    assert traj is not None
    reached = n == max_steps
    return SynthesisResult(
        problem="most_robust", steps=n, x0=traj.x0, u=traj.u, states=traj.states,
        objective=float(np.linalg.norm(traj.u)),
        status=_status(traj.residual, tol, "max_steps_reached" if reached else "optimal"),
        max_residual=traj.residual, solve_time=time.perf_counter() - t0,
        reached_max_steps=reached, dt=prob.system.dt, solver=solver, probes=tuple(probes),
    )


def most_precise(
    system: Any, region: Polytope, u_min: ArrayLike, u_max: ArrayLike, steps: int,
    center: ArrayLike, tol: float = 1e-9,
) -> SynthesisResult:
    r"""Problem 5: the least :math:`\gamma` keeping a window in the scaled region (LP, HiGHS).

    The region is written about ``center`` as :math:`\{x : F (x - x_c) \le \gamma (g - F
    x_c)\}` (``gamma = 1`` is the region itself, smaller values shrink it towards
    ``center``).  The answer may exceed 1 when no window of ``steps`` steps fits in the
    region.

    Parameters
    ----------
    system, region, u_min, u_max, steps, tol
        As :func:`feasible_trajectory`.
    center : array_like, shape (nx,)
        A point in the interior of the region (e.g. the nominal detach state).

    Returns
    -------
    SynthesisResult
        ``gamma`` and ``objective`` hold :math:`\gamma`; ``max_residual`` is measured
        against the scaled region.

    Raises
    ------
    RegionError
        If ``center`` is not in the interior of the region.
    """
    t0 = time.perf_counter()
    prob = problem(system, region, u_min, u_max)
    steps = step_count(steps, "steps")
    nx, nu = prob.system.nx, prob.system.nu
    xc = np.asarray(center, dtype=float)
    if xc.shape != (nx,):
        raise DimensionError(f"center must have shape ({nx},), got shape {xc.shape}")
    slack = prob.gn - prob.Fn @ xc
    if not np.all(slack > 0):
        i = int(np.argmin(slack))
        raise RegionError(
            f"center must lie in the interior of the region; row {i} of F x <= g has slack "
            f"{slack[i]:.3g}"
        )
    if not _dense(prob, steps) and (
            fast := _ipm_precise(prob, steps, xc, tol, t0)) is not None:
        return fast
    ws = _Workspace(prob)
    M, b = ws.rows(steps)
    # F x(t) - F xc <= gamma (g - F xc)  <=>  M z - gamma * tile(slack) <= F xc - e_t
    assert ws.pred is not None
    e = ws.pred.offset[: steps + 1]
    rhs = (prob.Fn @ xc)[None, :] - e
    A = np.hstack([M, -np.tile(slack, steps + 1)[:, None]])
    cost = np.zeros(nx + steps * nu + 1)
    cost[-1] = 1.0
    res = solve_lp(
        cost, A, np.full(A.shape[0], -np.inf), rhs.reshape(-1),
        np.concatenate([np.full(nx, -np.inf), np.tile(prob.u_lo, steps), [0.0]]),
        np.concatenate([np.full(nx, np.inf), np.tile(prob.u_hi, steps), [np.inf]]),
    )
    if res.status != "optimal":
        raise SolverError(f"the most-precise LP did not solve (HiGHS status {res.status!r})",
                          solver="highs", status=res.status)
    assert res.x is not None
    gamma = float(res.x[-1])
    scaled = prob.region.scale(gamma, xc)
    traj = _trajectory(prob, res.x[:-1], steps, region=scaled)
    return SynthesisResult(
        problem="most_precise", steps=steps, x0=traj.x0, u=traj.u, states=traj.states,
        objective=gamma, status=_status(traj.residual, tol), max_residual=traj.residual,
        solve_time=time.perf_counter() - t0, gamma=gamma, dt=prob.system.dt, solver="highs",
    )


def _ipm_precise(prob: Problem, steps: int, xc: FloatArray, tol: float, t0: float,
                 ) -> SynthesisResult | None:
    """Problem 5 for a long horizon by the banded interior-point method (None: failed)."""
    sys_ = prob.system
    assert sys_.c is not None
    P = precise_stages(sys_.A, sys_.B, sys_.c, prob.Fn, prob.gn, prob.u_lo, prob.u_hi, steps,
                       xc)
    y0 = np.zeros((steps + 1, sys_.nx + 1))
    y0[:, : sys_.nx] = xc
    y0[:, -1] = 1.0
    sol = solve_stages(P, y_start=y0)
    if not sol.converged:
        return None
    gamma = float(sol.y[0, -1])
    traj = _trajectory(prob, _flat(sol.y[0, : sys_.nx], sol.u), steps,
                       region=prob.region.scale(gamma, xc))
    if traj.residual > tol:
        return None
    return SynthesisResult(
        problem="most_precise", steps=steps, x0=traj.x0, u=traj.u, states=traj.states,
        objective=gamma, status=_status(traj.residual, tol), max_residual=traj.residual,
        solve_time=time.perf_counter() - t0, gamma=gamma, dt=prob.system.dt, solver="ipm",
    )
