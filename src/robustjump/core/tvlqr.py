r"""Closed-loop execution of a planned swing: a time-varying LQR along the plan.

The plan is a nominal swing :math:`(\bar x_k, \bar u_k)`, :math:`k = 0..N-1`, with the
torque piecewise constant over steps of length ``dt``.  Along it the nonlinear swing
dynamics :math:`\dot x = f(x, \tau)` are linearised at the middle of every step,
:math:`\bar x_{k+1/2} = (\bar x_k + \bar x_{k+1})/2`, and the local linear model is
discretised exactly under zero-order hold (matrix exponential of the augmented matrix):

.. math::

   \delta x_{k+1} \approx \Phi_k\,\delta x_k + \Gamma_k\,\delta u_k, \qquad
   \exp\!\left(\begin{bmatrix} A_k & B_k \\ 0 & 0 \end{bmatrix} dt\right)
   = \begin{bmatrix} \Phi_k & \Gamma_k \\ 0 & 1 \end{bmatrix}.

The finite-horizon LQR for the cost
:math:`\delta x_N^\top Q_f\,\delta x_N + \sum_k \delta x_k^\top Q\,\delta x_k + R\,\delta u_k^2`
is the backward Riccati recursion

.. math::

   K_k = (R + \Gamma_k^\top S_{k+1}\Gamma_k)^{-1}\Gamma_k^\top S_{k+1}\Phi_k, \qquad
   S_k = Q + K_k^\top R K_k + (\Phi_k - \Gamma_k K_k)^\top S_{k+1} (\Phi_k - \Gamma_k K_k)

(the Joseph form, which keeps :math:`S_k` symmetric positive definite).  The controller
commands :math:`u_k = \mathrm{sat}(\bar u_k - K_k(\hat x_k - \bar x_k))`, saturated at the
robot's torque limit, where :math:`\hat x_k` is the state it measures at step ``k``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.linalg import expm

from robustjump.climbing.robot import ClimbingRobot
from robustjump.errors import ConfigError, DimensionError

__all__ = [
    "LQRWeights",
    "TimeVaryingLQR",
    "discretise_swing_step",
    "design_tvlqr",
]

FloatArray = NDArray[np.float64]


def _weight_vector(value: Any, name: str) -> tuple[float, float]:
    arr = np.asarray(value, dtype=float)
    if arr.shape != (2,):
        raise ConfigError(f"{name} must be two numbers (theta, thetadot), got {value!r}")
    if not np.all(np.isfinite(arr)) or np.any(arr < 0):
        raise ConfigError(f"{name} must be finite and >= 0, got {value!r}")
    return float(arr[0]), float(arr[1])


@dataclass(frozen=True)
class LQRWeights:
    """Diagonal LQR weights on the tracking error and on the torque correction.

    Attributes
    ----------
    q : tuple of float
        State weights on (theta error, thetadot error), 1/rad^2 and s^2/rad^2.
    r : float
        Weight on the torque correction, 1/(N m)^2; must be > 0.
    qf : tuple of float
        Terminal state weights.
    """

    q: tuple[float, float] = (2500.0, 100.0)
    r: float = 1.0
    qf: tuple[float, float] = (2500.0, 100.0)

    def __post_init__(self) -> None:
        object.__setattr__(self, "q", _weight_vector(self.q, "lqr q"))
        object.__setattr__(self, "qf", _weight_vector(self.qf, "lqr qf"))
        r = float(self.r)
        if not np.isfinite(r) or r <= 0:
            raise ConfigError(f"lqr r must be a finite number > 0, got {self.r!r}")
        object.__setattr__(self, "r", r)


def discretise_swing_step(
    robot: ClimbingRobot, x: ArrayLike, dt: float
) -> tuple[FloatArray, FloatArray]:
    r"""Exact zero-order-hold discretisation of the swing linearised at state ``x``.

    Parameters
    ----------
    robot : ClimbingRobot
    x : array_like, shape (2,)
        Linearisation state (the torque enters linearly, so it does not matter).
    dt : float
        Step length, s.

    Returns
    -------
    Phi : ndarray, shape (2, 2)
    Gamma : ndarray, shape (2, 1)
    """
    A, B = robot.swing_jacobians(np.asarray(x, float))
    M = np.zeros((3, 3))
    M[:2, :2] = A
    M[:2, 2:] = B
    E = expm(M * float(dt))
    return E[:2, :2], E[:2, 2:]


@dataclass(frozen=True, eq=False)
class TimeVaryingLQR:
    """A time-varying LQR tracking a nominal swing.

    Attributes
    ----------
    dt : float
        Control step, s.
    nominal_states : ndarray, shape (N+1, 2)
        Nominal states at the step boundaries.
    nominal_torque : ndarray, shape (N,)
        Nominal torque of every step, N m.
    gains : ndarray, shape (N, 2)
        Feedback gains :math:`K_k` (row vectors), N m per unit of state error.
    cost_to_go : ndarray, shape (N+1, 2, 2)
        Riccati matrices :math:`S_k`.
    torque_limit : float
        Saturation of the commanded torque, N m.
    weights : LQRWeights
    riccati_residual : float
        Largest relative residual of the Riccati recursion re-evaluated in its standard
        (non-Joseph) form; the design is rejected if it exceeds ``tol``.
    min_eigenvalue : float
        Smallest eigenvalue of any :math:`S_k` (positive for a valid design).
    """

    dt: float
    nominal_states: FloatArray
    nominal_torque: FloatArray
    gains: FloatArray
    cost_to_go: FloatArray
    torque_limit: float
    weights: LQRWeights
    riccati_residual: float
    min_eigenvalue: float

    @property
    def steps(self) -> int:
        """Number of control steps N."""
        return int(self.nominal_torque.shape[0])

    def command(self, k: int, x_measured: ArrayLike) -> FloatArray:
        """Saturated torque command at step ``k`` for measured states.

        Parameters
        ----------
        k : int
            Step index, ``0 <= k < steps``.
        x_measured : array_like, shape (..., 2)
            The state(s) the controller measures at step ``k``.

        Returns
        -------
        ndarray, shape (...)
            Commands within ``[-torque_limit, torque_limit]``.
        """
        if not 0 <= k < self.steps:
            raise DimensionError(f"k must be in [0, {self.steps}), got {k}")
        x = np.asarray(x_measured, float)
        if x.shape[-1:] != (2,):
            raise DimensionError(f"x_measured must have last dimension 2, got shape {x.shape}")
        err = x - self.nominal_states[k]
        u = self.nominal_torque[k] - err @ self.gains[k]
        return np.clip(u, -self.torque_limit, self.torque_limit)

    def to_dict(self) -> dict[str, Any]:
        """JSON-serialisable summary (gains and design checks; not the Riccati matrices)."""
        return {
            "dt": self.dt,
            "steps": self.steps,
            "weights": {"q": list(self.weights.q), "r": self.weights.r,
                        "qf": list(self.weights.qf)},
            "torque_limit": self.torque_limit,
            "gains": self.gains.tolist(),
            "riccati_residual": self.riccati_residual,
            "min_eigenvalue": self.min_eigenvalue,
        }


def design_tvlqr(
    robot: ClimbingRobot,
    states: ArrayLike,
    torque: ArrayLike,
    dt: float,
    weights: LQRWeights | None = None,
    tol: float = 1e-9,
) -> TimeVaryingLQR:
    """Time-varying LQR along a nominal swing (see the module docstring).

    Parameters
    ----------
    robot : ClimbingRobot
    states : array_like, shape (N+1, 2)
        Nominal states at the step boundaries.
    torque : array_like, shape (N,)
        Nominal piecewise-constant torque, N m.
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
        If the shapes of ``states`` and ``torque`` do not match.
    ConfigError
        If ``dt`` is not > 0.
    """
    weights = LQRWeights() if weights is None else weights
    X = np.asarray(states, float)
    U = np.asarray(torque, float)
    if U.ndim != 1 or U.shape[0] < 1:
        raise DimensionError(f"torque must have shape (N,) with N >= 1, got {U.shape}")
    N = U.shape[0]
    if X.shape != (N + 1, 2):
        raise DimensionError(f"states must have shape ({N + 1}, 2) for {N} torques, got {X.shape}")
    dt = float(dt)
    if not np.isfinite(dt) or dt <= 0:
        raise ConfigError(f"dt must be a finite number > 0, got {dt}")
    if not (np.all(np.isfinite(X)) and np.all(np.isfinite(U))):
        raise ConfigError("states and torque must be finite")

    Q = np.diag(weights.q)
    R = weights.r
    S = np.empty((N + 1, 2, 2))
    K = np.empty((N, 2))
    S[N] = np.diag(weights.qf)
    residual = 0.0
    mid = 0.5 * (X[:-1] + X[1:])
    # every step's augmented matrix [[A_k, B], [0, 0]] dt, exponentiated in one batch
    Maug = np.zeros((N, 3, 3))
    Maug[:, 0, 1] = dt
    Maug[:, 1, 0] = (robot.gravity / robot.length) * np.sin(mid[:, 0]) * dt
    Maug[:, 1, 2] = dt / robot.inertia
    E = expm(Maug)
    for k in range(N - 1, -1, -1):
        Phi, Gam = E[k, :2, :2], E[k, :2, 2:]
        Sn = S[k + 1]
        GS = Gam.T @ Sn  # (1, 2)
        H = R + float((GS @ Gam)[0, 0])
        Kk = (GS @ Phi) / H  # (1, 2)
        Acl = Phi - Gam @ Kk
        Sk = Q + R * (Kk.T @ Kk) + Acl.T @ Sn @ Acl
        Sk = 0.5 * (Sk + Sk.T)
        # check against the standard form of the same recursion
        Sstd = Q + Phi.T @ Sn @ Phi - (Phi.T @ Sn @ Gam) @ (GS @ Phi) / H
        residual = max(residual, float(np.max(np.abs(Sk - Sstd)) / max(1.0, np.max(np.abs(Sk)))))
        S[k] = Sk
        K[k] = Kk[0]
    min_eig = float(np.min(np.linalg.eigvalsh(S)))
    if not (residual <= tol and np.all(np.isfinite(K))):
        raise ConfigError(
            f"time-varying LQR design failed: Riccati residual {residual:.3g} exceeds tol {tol:g}; "
            "check the lqr weights"
        )
    return TimeVaryingLQR(
        dt=dt,
        nominal_states=X.copy(),
        nominal_torque=U.copy(),
        gains=K,
        cost_to_go=S,
        torque_limit=float(robot.torque_limit),
        weights=weights,
        riccati_residual=residual,
        min_eigenvalue=min_eig,
    )
