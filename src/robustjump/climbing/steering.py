r"""Exact arrival of a swing: Gauss-Newton shooting on the last torques.

:func:`steer_arrival` changes the last torques of a swing so that its final state equals a
target state; :mod:`robustjump.climbing.planner` uses it on the randomized search's path
and on the reachability witness.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import lsq_linear

from robustjump.climbing.robot import ClimbingRobot
from robustjump.core import checks, integrate
from robustjump.errors import ConfigError

__all__ = ["SteeringResult", "steer_arrival"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class SteeringResult:
    """Outcome of :func:`steer_arrival`.

    Attributes
    ----------
    torque : ndarray, shape (N,)
        Corrected torques (within the bounds).
    states : ndarray, shape (N + 1, 2)
        States under ``torque`` (adaptive integrator).
    error : float
        ``max |states[-1] - target|`` over both coordinates.
    iterations : int
        Gauss-Newton iterations taken.
    steps_modified : int
        Number of trailing torques the final iterations were allowed to change.
    converged : bool
        Whether ``error <= tol``.
    """

    torque: FloatArray
    states: FloatArray
    error: float
    iterations: int
    steps_modified: int
    converged: bool


def _arrival_jacobian(
    robot: ClimbingRobot, states: FloatArray, torque: FloatArray, dt: float, n_last: int
) -> FloatArray:
    """d x_N / d tau_j for the last ``n_last`` steps, shape (2, n_last).

    The per-step derivatives of the RK4 map (8 steps per interval) come from
    :func:`robustjump.core.integrate.step`, vectorised over the steps.
    """
    n = torque.size
    lo = n - n_last
    _, A, B = integrate.step(
        robot, states[lo:n], torque[lo:n, None], dt, substeps=8, sensitivities=True
    )
    J = np.empty((2, n_last))
    M = np.eye(2)
    for i in range(n_last - 1, -1, -1):
        J[:, i] = M @ B[i, :, 0]
        M = M @ A[i]
    return J


def steer_arrival(
    robot: ClimbingRobot,
    start: ArrayLike,
    torque: ArrayLike,
    dt: float,
    target: ArrayLike,
    *,
    steer_steps: int = 40,
    tol: float = 1e-6,
    max_iterations: int = 30,
    rtol: float = 1e-10,
    atol: float = 1e-12,
) -> SteeringResult:
    """Change the last torques so that the swing ends exactly at ``target``.

    Gauss-Newton shooting on the nonlinear dynamics: each iteration linearises the final
    state in the last ``m`` torques (variational equations) and solves
    ``min |J du + r|^2 + mu^2 |du|^2`` subject to the torque bounds (a small damping
    ``mu`` keeps the change near the least-norm one).  ``m`` starts at ``steer_steps`` and
    doubles, up to all ``N`` torques, whenever an iteration fails to halve the residual.

    Parameters
    ----------
    robot : ClimbingRobot
        Model; ``robot.torque_limit`` bounds the torques.
    start : array_like, shape (2,)
        Initial state.
    torque : array_like, shape (N,)
        Initial torques (clipped to the bounds first).
    dt : float
        Control step, s.
    target : array_like, shape (2,)
        Required final state.
    steer_steps : int
        Trailing torques modified at first.
    tol : float
        Required ``max |x_N - target|``.
    max_iterations : int
        Iteration cap.
    rtol, atol : float
        Tolerances of the adaptive integrator that measures the residual.
    """
    checks.instance(robot, "robot", ClimbingRobot)
    start = checks.state(start, 2, "start")
    target = checks.state(target, 2, "target")
    dt = checks.step_length(dt)
    steer_steps = checks.integer(steer_steps, "steer_steps", 1)
    tol = checks.positive(tol, "tol")
    max_iterations = checks.integer(max_iterations, "max_iterations", 0, 10**6)
    lim = float(robot.torque_limit)
    u = np.clip(checks.array(torque, "torque").reshape(-1), -lim, lim)
    n = u.size
    if n == 0:
        raise ConfigError("torque must have at least one step to steer")
    m = int(min(max(1, steer_steps), n))
    states = integrate.simulate(robot, start, u, dt, rtol=rtol, atol=atol).states
    r = states[-1] - target
    err = float(np.max(np.abs(r)))
    it = 0
    target_err = 0.05 * tol
    while err > target_err and it < max_iterations:
        it += 1
        J = _arrival_jacobian(robot, states, u, dt, m)
        mu = 1e-4 * max(1.0, float(np.linalg.norm(J, 2)))
        A = np.vstack([J, mu * np.eye(m)])
        rhs = np.concatenate([-r, np.zeros(m)])
        lb = -lim - u[n - m :]
        ub = lim - u[n - m :]
        sol = lsq_linear(A, rhs, bounds=(lb, ub))
        du = sol.x
        # backtracking on the true residual keeps the iteration monotone
        step = 1.0
        accepted = False
        for _ in range(8):
            trial = u.copy()
            trial[n - m :] = np.clip(u[n - m :] + step * du, -lim, lim)
            tstates = integrate.simulate(robot, start, trial, dt, rtol=rtol, atol=atol).states
            tr = tstates[-1] - target
            terr = float(np.max(np.abs(tr)))
            if terr < err:
                accepted = True
                break
            step *= 0.5
        if accepted:
            progress = terr / err
            u, states, r, err = trial, tstates, tr, terr
        else:
            progress = 1.0
        if progress > 0.5 and err > target_err:
            if m == n and not accepted:
                break
            m = min(n, 2 * m)
    return SteeringResult(u, states, err, it, m, err <= tol)
