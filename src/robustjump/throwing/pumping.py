r"""Initial guesses for swings that must pump energy: rollouts of an energy-pumping law.

A swing whose torques are weak against the arm's weight cannot reach a fast release state
in one stroke: it must swing back and forth, adding energy on each pass, and the
collocation of :func:`robustjump.throwing.swing.smoothest_swing` started from a straight
line in state space then never satisfies the dynamics.  A guess that already swings is
built from two rollouts of the saturated pumping law

.. math::

   \tau_i = \bar\tau_i \tanh(\dot q_i / \omega_0),

which makes the power :math:`\tau^\top\dot q` of each joint as large as the limits allow
(:math:`\dot E = \tau^\top \dot q`, :mod:`robustjump.throwing.energy`):

* *forwards* from the start, pumping energy in;
* *backwards in time* from the goal (RK4 of :func:`robustjump.core.integrate.step` with a
  negative step), where the same law takes energy out as time runs back, so that the arm
  settles, looking back from the goal, towards its low-energy states.

Read forwards, the backward rollout is a motion that ends exactly at the goal under
torques within the limits.  The guess of a swing of ``n`` steps joins the forward rollout
at step ``i`` to the backward one at step ``n - i``, with ``i`` where the two states are
closest (the scaled distance of the collocation: rad, and 0.1 s times rad/s); only that
joint breaks the dynamics, and the collocation mends it.  From a start at rest hanging
down the backward rollout alone usually comes within a few hundredths of the start.
Durations are proposed in order: the shortest whose joint is within :data:`CLOSE_JOINT`,
then the one of the closest joint of all.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robustjump.core import checks, integrate
from robustjump.throwing.arm import ThrowingArm

__all__ = ["PumpingGuess", "pumping_rollout", "pumping_guesses", "CLOSE_JOINT", "FAR_JOINT",
           "PUMP_RATE"]

FloatArray = NDArray[np.float64]

#: Joint rate at which the pumping law reaches 76 % of the limit (tanh(1)), rad/s.
PUMP_RATE = 0.5
#: A joint of the two rollouts this close (scaled) makes a good guess.
CLOSE_JOINT = 0.15
#: Guesses whose joint is further than this (scaled) are not proposed.
FAR_JOINT = 0.5
_SCALE = np.array([1.0, 1.0, 10.0, 10.0])
#: States of each rollout compared at most (the rollouts are subsampled beyond).
_SAMPLES = 700


@dataclass(frozen=True, eq=False)
class PumpingGuess:
    """An initial guess of a swing of ``torque.shape[0]`` steps.

    Attributes
    ----------
    states : ndarray, shape (n + 1, 4)
        From the start to the goal.
    torque : ndarray, shape (n, 2)
        Within the torque limits, N m.
    joint : float
        Scaled distance between the two rollouts where they are joined.
    """

    states: FloatArray
    torque: FloatArray
    joint: float


def pumping_rollout(arm: ThrowingArm, x: ArrayLike, dt: float, steps: int, *,
                    backward: bool = False, substeps: int = 4
                    ) -> tuple[FloatArray, FloatArray]:
    """States and torques of the pumping law (module notes) from ``x``.

    Parameters
    ----------
    arm : ThrowingArm
    x : array_like, shape (4,)
    dt : float
        Control step, s (the torque is held over each).
    steps : int
    backward : bool
        Run back in time (the states before ``x``).
    substeps : int
        RK4 steps per control step.

    Returns
    -------
    states : ndarray, shape (steps + 1, 4)
        ``states[k]`` is ``k`` steps after (or before) ``x``.
    torque : ndarray, shape (steps, 2)
        The torque held between ``states[k]`` and ``states[k + 1]``, N m.
    """
    checks.instance(arm, "arm", ThrowingArm)
    x0 = checks.state(x, arm.state_dim, "x")
    dt = checks.step_length(dt)
    steps = checks.integer(steps, "steps", 0, 10**7)
    backward = checks.flag(backward, "backward")
    substeps = checks.integer(substeps, "substeps", 1, 10**4)
    limit = np.asarray(arm.torque_limits, float)
    h = -dt if backward else dt
    X = np.empty((steps + 1, 4))
    U = np.empty((steps, 2))
    X[0] = x0
    for k in range(steps):
        w = X[k, 2:]
        # at rest the law gives no torque: a full push starts the motion
        U[k] = limit * np.tanh(w / PUMP_RATE) if np.any(np.abs(w) > 1e-9) else limit
        nxt = integrate.step(arm, X[k], U[k], h, substeps)
        assert isinstance(nxt, np.ndarray)
        if not np.all(np.isfinite(nxt)):  # the rates overflowed: the rollout ends here
            return X[:k + 1], U[:k]
        X[k + 1] = nxt
    return X, U


def pumping_guesses(arm: ThrowingArm, start: ArrayLike, goal: ArrayLike, dt: float,
                    horizon: float, *, hold: int = 1, tries: int = 2,
                    substeps: int = 4) -> list[PumpingGuess]:
    """Guesses of swings from ``start`` to ``goal`` of at most ``horizon`` s (module notes).

    Parameters
    ----------
    arm : ThrowingArm
    start, goal : array_like, shape (4,)
    dt : float
        Control step, s.
    horizon : float
        Longest swing, s.
    hold : int
        The guesses' step counts are multiples of ``hold``.
    tries : int
        Guesses at most.
    substeps : int
        RK4 steps per control step.

    Returns
    -------
    list of PumpingGuess
        At most ``tries``, of distinct durations, each joined within :data:`FAR_JOINT`,
        in the order to try them.
    """
    checks.instance(arm, "arm", ThrowingArm)
    x0 = checks.state(start, arm.state_dim, "start")
    xg = checks.state(goal, arm.state_dim, "goal")
    dt = checks.step_length(dt)
    horizon = checks.positive(horizon, "horizon")
    hold = checks.integer(hold, "hold", 1, 10**4)
    tries = checks.integer(tries, "tries", 1, 10**3)
    substeps = checks.integer(substeps, "substeps", 1, 10**4)
    steps = checks.integer(int(horizon / dt + 1e-9), "horizon / dt", 1, 10**6)
    F, UF = pumping_rollout(arm, x0, dt, steps, substeps=substeps)
    B, UB = pumping_rollout(arm, xg, dt, steps, backward=True, substeps=substeps)
    # scaled distance of every forward state to every backward one, on a grid of at most
    # _SAMPLES states of each: (a, b) for the steps (a * stride, b * stride)
    stride = max(1, -(-(steps + 1) // _SAMPLES))
    Fs, Bs = F[::stride], B[::stride]
    gap = np.max(np.abs((Fs[:, None, :] - Bs[None, :, :]) / _SCALE), axis=-1)
    best: list[tuple[float, int, int]] = []  # (distance, i, j) per total, i + j = n
    for m in range(1, Fs.shape[0] + Bs.shape[0] - 1):
        a = np.arange(max(0, m - Bs.shape[0] + 1), min(m, Fs.shape[0] - 1) + 1)
        d = gap[a, m - a]
        k = int(np.argmin(d))
        i = int(a[k]) * stride
        n = -(-(i + int(m - a[k]) * stride) // hold) * hold  # a multiple of hold
        if n - i < B.shape[0] and n * dt <= horizon + 1e-9:
            best.append((float(d[k]), i, n - i))
    if not best:
        return []
    totals = np.array([i + j for _, i, j in best])
    dist = np.array([b[0] for b in best])
    order: list[int] = []
    close = np.flatnonzero(dist <= CLOSE_JOINT)
    if close.size:
        order.append(int(close[0]))
    order += [int(k) for k in np.argsort(dist, kind="stable")]
    out: list[PumpingGuess] = []
    used: list[int] = []
    for k in order:
        d, i, j = best[k]
        if len(out) >= tries or not d <= FAR_JOINT:
            break
        if any(abs(int(totals[k]) - u) * dt < 0.25 for u in used):
            continue
        used.append(int(totals[k]))
        out.append(PumpingGuess(states=np.vstack([F[:i + 1], B[:j][::-1]]),
                                torque=np.vstack([UF[:i], UB[:j][::-1]]), joint=d))
    return out
