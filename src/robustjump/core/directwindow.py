r"""A window of given length by direct optimisation: the deepest stay of ``N`` steps.

The SCP of :mod:`robustjump.core.scp` grows a window one step at a time from a plan that
already verifies, and its convex subproblems ask for a goal-margin headroom of
``ScpSettings.margin``.  Where the preimage is a thin band and the windows are short, the
longest window may lie where neither the grid read-off nor one-step growth finds it.
:func:`direct_window` asks for it directly: over the first state :math:`x_0` and the held
inputs :math:`u_0, \dots, u_{N-1}` (within the input bounds) it solves

.. math::

    \max_{x_0, u, s} \; s \quad \text{s.t.} \quad
    m\bigl(x(t_{ij})\bigr) \le -s \quad \text{for every sampled instant } t_{ij},

where :math:`m` is the goal margin and :math:`t_{ij} = (i + j / S)\,\delta t`,
:math:`j = 0, \dots, S`, are the control instants and ``samples`` :math:`= S - 1` instants
inside every step (the RK4 step map of :func:`robustjump.core.integrate.step`).  The
problem is solved by SLSQP with the Jacobian of the constraints by forward differences,
all :math:`n + Nm + 1` perturbed rollouts in one vectorised batch.  A solution with
:math:`s > 0` samples a window of ``N`` steps; it is a candidate only, and the caller checks
it on the continuous model (the SCP's verification) before it is used.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import minimize

from robustjump.core import checks, integrate
from robustjump.core.maneuver import Maneuver, input_bounds
from robustjump.errors import DimensionError

__all__ = ["DirectWindow", "direct_window", "sampled_states"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class DirectWindow:
    """The result of :func:`direct_window`.

    Attributes
    ----------
    x0 : ndarray, shape (n,)
        First state.
    u : ndarray, shape (N, m)
        Held inputs, within the input bounds.
    headroom : float
        Smallest ``-goal_margin`` over the sampled instants (> 0: every sample inside).
    iterations : int
        SLSQP iterations.
    """

    x0: FloatArray
    u: FloatArray
    headroom: float
    iterations: int


def sampled_states(
    system: Maneuver, x0: ArrayLike, u: ArrayLike, dt: float, samples: int = 7,
    substeps: int = 4,
) -> FloatArray:
    """States at the control instants and ``samples`` instants inside every step.

    Parameters
    ----------
    system : Maneuver
    x0 : array_like, shape (B, n)
        First states of a batch of trajectories.
    u : array_like, shape (B, N, m)
        Their held inputs.
    dt : float
        Control step, s.
    samples : int
        Evenly spaced instants inside every step.
    substeps : int
        RK4 steps per control step.

    Returns
    -------
    ndarray, shape (B, N * (samples + 1) + 1, n)
    """
    checks.maneuver(system, "system")
    X = checks.array(x0, "x0")
    if X.ndim != 2 or X.shape[1] != system.state_dim:
        raise DimensionError(f"x0 must have shape (k, {system.state_dim}), got {X.shape}")
    U = checks.array(u, "u")
    if U.ndim != 3 or U.shape[0] != X.shape[0] or U.shape[2] != system.input_dim:
        raise DimensionError(f"u must have shape ({X.shape[0]}, N, {system.input_dim}), got "
                             f"{U.shape}")
    dt = checks.step_length(dt)
    samples = checks.integer(samples, "samples", 0, 10**4)
    fracs = np.arange(1, samples + 2) / (samples + 1)
    out = [X]
    x = X
    for i in range(U.shape[1]):
        for f in fracs:
            out.append(np.asarray(integrate.step(system, x, U[:, i], f * dt, substeps)))
        x = out[-1]
    return np.stack(out, axis=1)


def direct_window(
    system: Maneuver,
    x0: ArrayLike,
    u0: ArrayLike,
    dt: float,
    *,
    samples: int = 7,
    substeps: int = 4,
    max_iter: int = 100,
    fd_step: float = 1e-7,
) -> DirectWindow:
    """The first state and held inputs of ``N`` steps that stay deepest in the goal preimage.

    Parameters
    ----------
    system : Maneuver
    x0 : array_like, shape (n,)
        Initial guess of the first state.
    u0 : array_like, shape (N, m)
        Initial guess of the inputs (clipped to the input bounds); ``N`` is the window
        length sought.
    dt : float
        Control step, s.
    samples : int
        Instants inside every step at which the goal margin is constrained too.
    substeps : int
        RK4 steps per control step.
    max_iter : int
        SLSQP iterations.
    fd_step : float
        Forward-difference step of the constraint Jacobian.

    Returns
    -------
    DirectWindow
        ``headroom > 0`` when every sampled state is inside the preimage (a candidate
        window, to be verified on the continuous model).
    """
    checks.maneuver(system, "system")
    dt = checks.step_length(dt)
    n = system.state_dim
    x_init = checks.state(x0, n, "x0")
    u_init = np.asarray(u0, dtype=float)
    if u_init.ndim == 1:
        u_init = u_init[:, None]
    if u_init.ndim != 2 or u_init.shape[1] != system.input_dim or u_init.shape[0] < 1:
        raise DimensionError(
            f"u0 must have shape (N, {system.input_dim}) with N >= 1, got {u_init.shape}"
        )
    samples = checks.integer(samples, "samples", minimum=0)
    max_iter = checks.integer(max_iter, "max_iter", minimum=1)
    h = checks.positive(fd_step, "fd_step")
    N, m = u_init.shape
    lo, hi = input_bounds(system)
    u_init = np.clip(u_init, lo, hi)
    nz = n + N * m

    def margins(Z: FloatArray) -> FloatArray:
        X = sampled_states(system, Z[:, :n], Z[:, n:].reshape(-1, N, m), dt, samples,
                           substeps)
        return np.asarray(system.goal_margin(X), dtype=float)

    def constraint(z: FloatArray) -> FloatArray:
        return -margins(z[None, :nz])[0] - z[-1]

    def jacobian(z: FloatArray) -> FloatArray:
        Z = np.repeat(z[None, :nz], nz + 1, axis=0)
        Z[1:] += np.eye(nz) * h
        M = margins(Z)
        J = -(M[1:] - M[0]).T / h
        return np.hstack([J, -np.ones((J.shape[0], 1))])

    z_init = np.concatenate([x_init, u_init.ravel()])
    start = -float(margins(z_init[None])[0].max())
    bounds = ([(None, None)] * n
              + [(float(lo[j]), float(hi[j])) for _ in range(N) for j in range(m)]
              + [(None, None)])
    grad = np.zeros(nz + 1)
    grad[-1] = -1.0
    res = minimize(
        lambda z: -z[-1], np.concatenate([z_init, [start]]), jac=lambda z: grad,
        method="SLSQP", bounds=bounds,
        constraints=[{"type": "ineq", "fun": constraint, "jac": jacobian}],
        options={"maxiter": max_iter, "ftol": 1e-10},
    )
    z = np.asarray(res.x, dtype=float)
    if not np.all(np.isfinite(z)):
        z = np.concatenate([z_init, [start]])
    x_best = z[:n].copy()
    u_best = np.clip(z[n:nz].reshape(N, m), lo, hi)
    headroom = -float(margins(np.concatenate([x_best, u_best.ravel()])[None])[0].max())
    if headroom < start:  # never return worse than the guess
        x_best, u_best, headroom = x_init.copy(), u_init.copy(), start
    return DirectWindow(x0=x_best, u=u_best, headroom=headroom, iterations=int(res.nit))
