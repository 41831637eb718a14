r"""Closed-loop execution of a plan: a time-varying LQR along the nominal trajectory.

The plan is a nominal trajectory :math:`(\bar x_k, \bar u_k)`, :math:`k = 0..N-1`, of any
:class:`~robustjump.core.maneuver.Maneuver` (``n`` states, ``m`` inputs), with the input
piecewise constant over steps of length ``dt``.  Along it the nonlinear dynamics
:math:`\dot x = f(x, u)` are linearised at the middle of every step,
:math:`\bar x_{k+1/2} = (\bar x_k + \bar x_{k+1})/2` (with the step's input
:math:`\bar u_k`), and the local linear model is discretised exactly under zero-order hold
(matrix exponential of the augmented matrix):

.. math::

   \delta x_{k+1} \approx \Phi_k\,\delta x_k + \Gamma_k\,\delta u_k, \qquad
   \exp\!\left(\begin{bmatrix} A_k & B_k \\ 0 & 0 \end{bmatrix} dt\right)
   = \begin{bmatrix} \Phi_k & \Gamma_k \\ 0 & I \end{bmatrix}.

The finite-horizon LQR for the cost
:math:`\delta x_N^\top Q_f\,\delta x_N + \sum_k \delta x_k^\top Q\,\delta x_k
+ \delta u_k^\top R\,\delta u_k` is the backward Riccati recursion

.. math::

   K_k = (R + \Gamma_k^\top S_{k+1}\Gamma_k)^{-1}\Gamma_k^\top S_{k+1}\Phi_k, \qquad
   S_k = Q + K_k^\top R K_k + (\Phi_k - \Gamma_k K_k)^\top S_{k+1} (\Phi_k - \Gamma_k K_k)

(the Joseph form, which keeps :math:`S_k` symmetric positive definite).  The controller
commands :math:`u_k = \mathrm{sat}(\bar u_k - K_k(\hat x_k - \bar x_k))`, saturated at the
system's input bounds, where :math:`\hat x_k` is the state it measures at step ``k``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.linalg import expm

from robustjump.core import checks
from robustjump.core.integrate import inputs_array, step
from robustjump.core.maneuver import Maneuver, input_bounds
from robustjump.core.record import Record
from robustjump.errors import ConfigError, DimensionError

__all__ = [
    "LQRWeights",
    "TimeVaryingLQR",
    "discretise_step",
    "design_tvlqr",
    "closed_loop",
]

FloatArray = NDArray[np.float64]
Weight = float | tuple[float, ...] | tuple[tuple[float, ...], ...]


def _weight(value: Any, name: str, definite: bool) -> Weight:
    """A weight in canonical form: a float, a tuple (diagonal) or a tuple of rows."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as err:
        raise ConfigError(f"{name} must be a number, a list or a matrix, got {value!r}") from err
    bound = "> 0" if definite else ">= 0"
    if arr.ndim > 2 or arr.size == 0 or not np.all(np.isfinite(arr)):
        raise ConfigError(f"{name} must be a finite number, list or square matrix, got {value!r}")
    if arr.ndim < 2:
        if np.any(arr <= 0) if definite else np.any(arr < 0):
            raise ConfigError(f"{name} must be finite and {bound}, got {value!r}")
        return float(arr) if arr.ndim == 0 else tuple(float(v) for v in arr)
    if arr.shape[0] != arr.shape[1] or not np.allclose(arr, arr.T, rtol=0.0, atol=1e-12):
        raise ConfigError(f"{name} must be a symmetric square matrix, got {value!r}")
    low = float(np.min(np.linalg.eigvalsh(0.5 * (arr + arr.T))))
    if low <= 0 if definite else low < -1e-12 * max(1.0, float(np.max(np.abs(arr)))):
        raise ConfigError(f"{name} must be positive {'' if definite else 'semi-'}definite")
    return tuple(tuple(float(v) for v in row) for row in arr)


def _matrix(w: Weight, size: int, name: str) -> FloatArray:
    arr = np.asarray(w, dtype=float)
    if arr.ndim == 0:
        return float(arr) * np.eye(size)
    if arr.ndim == 1:
        if arr.shape != (size,):
            raise DimensionError(f"{name} must have {size} entries, got {arr.size}")
        return np.diag(arr)
    if arr.shape != (size, size):
        raise DimensionError(f"{name} must be {size} x {size}, got {arr.shape}")
    return arr


def _jsonable(w: Weight) -> Any:
    return w if isinstance(w, float) else [list(r) if isinstance(r, tuple) else r for r in w]


@dataclass(frozen=True)
class LQRWeights(Record):
    """LQR weights on the tracking error and on the input correction.

    Each weight is a number (that multiple of the identity), a list (the diagonal) or a
    symmetric matrix.  The defaults are the weights of the paper's scenario for a
    two-state system (``(theta, thetadot)``).

    Attributes
    ----------
    q : float, tuple or tuple of tuples
        State weight :math:`Q` (``n`` entries or ``n x n``), positive semi-definite.
    r : float, tuple or tuple of tuples
        Input weight :math:`R` (``m`` entries or ``m x m``), positive definite.
    qf : float, tuple or tuple of tuples
        Terminal state weight :math:`Q_f`, positive semi-definite.
    """

    q: Weight = (2500.0, 100.0)
    r: Weight = 1.0
    qf: Weight = (2500.0, 100.0)

    def __post_init__(self) -> None:
        object.__setattr__(self, "q", _weight(self.q, "lqr q", definite=False))
        object.__setattr__(self, "r", _weight(self.r, "lqr r", definite=True))
        object.__setattr__(self, "qf", _weight(self.qf, "lqr qf", definite=False))

    def matrices(self, n: int, m: int) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``(Q, R, Qf)`` as matrices for ``n`` states and ``m`` inputs.

        Raises
        ------
        DimensionError
            If a weight has the wrong size for the system.
        """
        return (
            _matrix(self.q, n, "lqr q"),
            _matrix(self.r, m, "lqr r"),
            _matrix(self.qf, n, "lqr qf"),
        )

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (numbers, lists or lists of rows)."""
        return {"q": _jsonable(self.q), "r": _jsonable(self.r), "qf": _jsonable(self.qf)}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> LQRWeights:
        """Inverse of :meth:`to_dict`."""
        return cls(q=data["q"], r=data["r"], qf=data["qf"])


def discretise_step(
    system: Maneuver, x: ArrayLike, u: ArrayLike, dt: float
) -> tuple[FloatArray, FloatArray]:
    r"""Exact zero-order-hold discretisation of the system linearised at ``(x, u)``.

    Vectorised over leading axes: one matrix exponential per state.

    Parameters
    ----------
    system : Maneuver
    x : array_like, shape (..., n)
        Linearisation state(s).
    u : array_like, shape (..., m)
        Linearisation input(s) (broadcast against ``x``).
    dt : float
        Step length, s.

    Returns
    -------
    Phi : ndarray, shape (..., n, n)
    Gamma : ndarray, shape (..., n, m)
    """
    checks.maneuver(system)
    n, m = system.state_dim, system.input_dim
    dt = checks.step_length(dt)
    x = checks.array(x, "x")
    u = checks.array(u, "u")
    if x.shape[-1:] != (n,) or u.shape[-1:] != (m,):
        raise DimensionError(
            f"x and u must have last dimensions {n} and {m}, got {x.shape} and {u.shape}"
        )
    A, B = system.jacobians(x, u)
    lead = np.broadcast_shapes(np.shape(A)[:-2], np.shape(B)[:-2])
    M = np.zeros(lead + (n + m, n + m))
    M[..., :n, :n] = np.asarray(A) * dt
    M[..., :n, n:] = np.asarray(B) * dt
    E = expm(M)
    return E[..., :n, :n], E[..., :n, n:]


@dataclass(frozen=True, eq=False)
class TimeVaryingLQR(Record):
    """A time-varying LQR tracking a nominal plan.

    Attributes
    ----------
    dt : float
        Control step, s.
    nominal_states : ndarray, shape (N+1, n)
        Nominal states at the step boundaries.
    nominal_u : ndarray, shape (N, m)
        Nominal input of every step.
    gains : ndarray, shape (N, m, n)
        Feedback gains :math:`K_k`.
    cost_to_go : ndarray, shape (N+1, n, n)
        Riccati matrices :math:`S_k`.
    input_lower, input_upper : ndarray, shape (m,)
        Saturation of the commanded input.
    weights : LQRWeights
    riccati_residual : float
        Largest relative residual of the Riccati recursion re-evaluated in its standard
        (non-Joseph) form; the design is rejected if it exceeds ``tol``.
    min_eigenvalue : float
        Smallest eigenvalue of any :math:`S_k` (positive for a valid design).
    phi, gamma : ndarray, shape (N, n, n) and (N, n, m), optional
        The discretised linearisation of every step (kept by :func:`design_tvlqr` for
        controllers built on top of this one; not serialised).
    """

    dt: float
    nominal_states: FloatArray
    nominal_u: FloatArray
    gains: FloatArray
    cost_to_go: FloatArray
    input_lower: FloatArray
    input_upper: FloatArray
    weights: LQRWeights
    riccati_residual: float
    min_eigenvalue: float
    phi: FloatArray | None = field(default=None, repr=False)
    gamma: FloatArray | None = field(default=None, repr=False)

    @property
    def steps(self) -> int:
        """Number of control steps N."""
        return int(self.nominal_u.shape[0])

    @property
    def state_dim(self) -> int:
        """n."""
        return int(self.nominal_states.shape[1])

    @property
    def input_dim(self) -> int:
        """m."""
        return int(self.nominal_u.shape[1])

    def command(self, k: int, x_measured: ArrayLike) -> FloatArray:
        """Saturated input command at step ``k`` for measured states.

        Parameters
        ----------
        k : int
            Step index, ``0 <= k < steps``.
        x_measured : array_like, shape (..., n)
            The state(s) the controller measures at step ``k``.

        Returns
        -------
        ndarray, shape (..., m)
            Commands within ``[input_lower, input_upper]``.
        """
        if not 0 <= k < self.steps:
            raise DimensionError(f"k must be in [0, {self.steps}), got {k}")
        x = np.asarray(x_measured, float)
        n = self.state_dim
        if x.shape[-1:] != (n,):
            raise DimensionError(f"x_measured must have last dimension {n}, got shape {x.shape}")
        err = x - self.nominal_states[k]
        u = self.nominal_u[k] - err @ self.gains[k].T
        return np.clip(u, self.input_lower, self.input_upper)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict of every field (the Riccati matrices included)."""
        return {
            "dt": self.dt,
            "steps": self.steps,
            "weights": self.weights.to_dict(),
            "input_lower": self.input_lower.tolist(),
            "input_upper": self.input_upper.tolist(),
            "nominal_states": self.nominal_states.tolist(),
            "nominal_u": self.nominal_u.tolist(),
            "gains": self.gains.tolist(),
            "cost_to_go": self.cost_to_go.tolist(),
            "riccati_residual": self.riccati_residual,
            "min_eigenvalue": self.min_eigenvalue,
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> TimeVaryingLQR:
        """Inverse of :meth:`to_dict`."""
        return cls(
            dt=float(data["dt"]),
            nominal_states=np.asarray(data["nominal_states"], float),
            nominal_u=np.asarray(data["nominal_u"], float),
            gains=np.asarray(data["gains"], float),
            cost_to_go=np.asarray(data["cost_to_go"], float),
            input_lower=np.asarray(data["input_lower"], float),
            input_upper=np.asarray(data["input_upper"], float),
            weights=LQRWeights.from_dict(data["weights"]),
            riccati_residual=float(data["riccati_residual"]),
            min_eigenvalue=float(data["min_eigenvalue"]),
        )


def design_tvlqr(
    system: Maneuver,
    states: ArrayLike,
    u: ArrayLike,
    dt: float,
    weights: LQRWeights | None = None,
    tol: float = 1e-9,
) -> TimeVaryingLQR:
    """Time-varying LQR along a nominal plan (see the module docstring).

    Parameters
    ----------
    system : Maneuver
    states : array_like, shape (N+1, n)
        Nominal states at the step boundaries.
    u : array_like, shape (N, m) (or (N,) when ``m = 1``)
        Nominal piecewise-constant input.
    dt : float
        Step length, s.
    weights : LQRWeights, optional
    tol : float
        Largest accepted relative residual of the Riccati recursion.

    Returns
    -------
    TimeVaryingLQR

    Raises
    ------
    DimensionError
        If the shapes of ``states``, ``u`` and the weights do not match the system.
    ConfigError
        If ``dt`` is not > 0, a value is not finite, or the recursion fails.
    """
    checks.maneuver(system)
    weights = LQRWeights() if weights is None else weights
    n, m = system.state_dim, system.input_dim
    U = inputs_array(system, u, "u")
    N = U.shape[0]
    if N < 1:
        raise DimensionError(f"u must have at least one step, got shape {U.shape}")
    X = np.asarray(states, float)
    if X.shape != (N + 1, n):
        raise DimensionError(f"states must have shape ({N + 1}, {n}) for {N} inputs, got {X.shape}")
    dt = checks.step_length(dt)
    if not np.all(np.isfinite(X)):
        raise ConfigError("states must be finite")
    Q, R, Qf = weights.matrices(n, m)

    S = np.empty((N + 1, n, n))
    K = np.empty((N, m, n))
    S[N] = Qf
    residual = 0.0
    # every step's exact ZOH at its middle state, exponentiated in one batch
    Phis, Gams = discretise_step(system, 0.5 * (X[:-1] + X[1:]), U, dt)
    single = m == 1  # scalar arithmetic for one input (no 1 x 1 solves)
    r11 = float(R[0, 0])
    for k in range(N - 1, -1, -1):
        Phi, Gam = Phis[k], Gams[k]
        Sn = S[k + 1]
        GS = Gam.T @ Sn  # (m, n)
        GSP = GS @ Phi
        if single:
            H = r11 + float((GS @ Gam)[0, 0])
            Kk = GSP / H
            KRK = r11 * (Kk.T @ Kk)
            corr = (Phi.T @ Sn @ Gam) @ GSP / H
        else:
            Hm = R + GS @ Gam
            Kk = np.linalg.solve(Hm, GSP)
            KRK = Kk.T @ R @ Kk
            corr = (Phi.T @ Sn @ Gam) @ Kk
        Acl = Phi - Gam @ Kk
        Sk = Q + KRK + Acl.T @ Sn @ Acl
        Sk = 0.5 * (Sk + Sk.T)
        # check against the standard form of the same recursion
        Sstd = Q + Phi.T @ Sn @ Phi - corr
        residual = max(residual, float(np.max(np.abs(Sk - Sstd)) / max(1.0, np.max(np.abs(Sk)))))
        S[k] = Sk
        K[k] = Kk
    min_eig = float(np.min(np.linalg.eigvalsh(S)))
    if not (residual <= tol and np.all(np.isfinite(K))):
        raise ConfigError(
            f"time-varying LQR design failed: Riccati residual {residual:.3g} exceeds tol {tol:g}; "
            "check the lqr weights"
        )
    lo, hi = input_bounds(system)
    return TimeVaryingLQR(
        dt=dt,
        nominal_states=X.copy(),
        nominal_u=U.copy(),
        gains=K,
        cost_to_go=S,
        input_lower=lo,
        input_upper=hi,
        weights=weights,
        riccati_residual=residual,
        min_eigenvalue=min_eig,
        phi=Phis,
        gamma=Gams,
    )


def closed_loop(
    system: Maneuver,
    controller: TimeVaryingLQR,
    x0: ArrayLike,
    substeps: int = 4,
) -> tuple[FloatArray, FloatArray]:
    """Run the controller on the nonlinear system from initial state(s) (exact measurement).

    Parameters
    ----------
    system : Maneuver
    controller : TimeVaryingLQR
    x0 : array_like, shape (n,) or (k, n)
        Initial state(s).
    substeps : int
        RK4 steps per control interval (:func:`robustjump.core.integrate.step`).

    Returns
    -------
    states : ndarray, shape (N+1, n) or (N+1, k, n)
        States at the control instants (time first).
    commands : ndarray, shape (N, m) or (N, k, m)
        The saturated commands.
    """
    checks.maneuver(system)
    n = system.state_dim
    x = np.asarray(x0, dtype=float)
    if x.shape[-1:] != (n,) or x.ndim not in (1, 2):
        raise DimensionError(f"x0 must have shape ({n},) or (k, {n}), got {x.shape}")
    if controller.state_dim != n or controller.input_dim != system.input_dim:
        raise DimensionError("controller and system dimensions differ")
    N = controller.steps
    X = np.empty((N + 1,) + x.shape)
    Ucmd = np.empty((N,) + x.shape[:-1] + (system.input_dim,))
    X[0] = x
    for k in range(N):
        Ucmd[k] = controller.command(k, X[k])
        nxt = step(system, X[k], Ucmd[k], controller.dt, substeps)
        assert isinstance(nxt, np.ndarray)
        X[k + 1] = nxt
    return X, Ucmd
