r"""The swing from rest to a detach state, built in milliseconds: pump, coast, steer.

Every jump of a route starts from the same state, at rest under the pivot peg, so the
swing's job is the same for every jump: reach a given detach state
:math:`x^* = (\theta^*, \dot\theta^*)` at a control instant.  With the energy
:math:`E = \tfrac12 I\dot\theta^2 + mgL\sin\theta` and :math:`\dot E = \tau\dot\theta`:

1. *Pump*: hold :math:`\tau = \pm a\,\mathrm{sgn}\,\dot\theta` (``a`` =
   ``route.pump_torque`` times the torque limit) step by step, which changes the energy
   monotonically, until a step would pass :math:`E(x^*)`; that step's torque is reduced
   (bisection) so that it ends on the energy level of the target.
2. *Coast*: hold :math:`\tau = 0`; the energy is conserved, so the motion runs along the
   level curve through :math:`x^*` and passes the target angle with the target's sign of
   rate within one period.  The first control instant after the crossing ends the swing.
3. *Steer*: :func:`robustjump.climbing.steering.steer_arrival` changes the last
   ``planner.steer_steps`` torques (Gauss-Newton shooting on the adaptive integrator, the
   torque bounds kept) so that the swing ends exactly on :math:`x^*`.

When the coast turns the wrong way round (a level above the top runs one way only) the
pump starts with the opposite sign.  The randomized planner (:mod:`robustjump.climbing.planner`)
solves the same problem for any start, in seconds; this construction is what makes one jump
evaluation of a route cost about a second.
"""

from __future__ import annotations

import functools
import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robustjump.climbing.robot import ClimbingRobot
from robustjump.climbing.steering import steer_arrival
from robustjump.core import checks, integrate, limits
from robustjump.errors import DimensionError, PlanningError

__all__ = ["pump_swing", "swing_energy"]

FloatArray = NDArray[np.float64]
TWO_PI = 2.0 * math.pi
#: RK4 steps per control step while pumping and coasting.
SUBSTEPS = 4


def swing_energy(robot: ClimbingRobot, x: ArrayLike) -> FloatArray:
    """``E = I thetadot^2 / 2 + m g L sin(theta)`` of states ``x`` (..., 2), J."""
    checks.instance(robot, "robot", ClimbingRobot)
    s = checks.array(x, "x", finite=False)
    if s.shape[-1:] != (2,):
        raise DimensionError(f"x must have shape (..., 2), got {s.shape}")
    return np.asarray(0.5 * robot.inertia * s[..., 1] ** 2
                      + robot.mass * robot.gravity * robot.length * np.sin(s[..., 0]))


def _step(robot: ClimbingRobot, x: FloatArray, tau: float, dt: float) -> FloatArray:
    return np.asarray(_stepper(robot)(tuple(x.tolist()), (tau,), dt, SUBSTEPS))


@functools.lru_cache(maxsize=8)
def _stepper(robot: ClimbingRobot) -> integrate.ScalarAdvance:
    return integrate.scalar_stepper(robot)


def _pump(robot: ClimbingRobot, start: FloatArray, e_target: float, dt: float, a: float,
          first: float, max_steps: int) -> tuple[list[float], FloatArray]:
    """Torques that bring the energy to ``e_target`` (the last step reduced), and the state."""
    x = start.copy()
    u: list[float] = []
    e0 = float(swing_energy(robot, x))
    up = 1.0 if e_target >= e0 else -1.0
    for _ in range(max_steps):
        if (float(swing_energy(robot, x)) - e_target) * up >= 0.0:
            return u, x
        w = x[1]
        tau = up * a * (first if abs(w) < 1e-12 else math.copysign(1.0, w))
        nxt = _step(robot, x, tau, dt)
        if (float(swing_energy(robot, nxt)) - e_target) * up >= 0.0:
            lo, hi = 0.0, 1.0  # fraction of this step's torque
            for _ in range(50):
                mid = 0.5 * (lo + hi)
                if (float(swing_energy(robot, _step(robot, x, mid * tau, dt))) - e_target) * up < 0:
                    lo = mid
                else:
                    hi = mid
            tau *= hi
            nxt = _step(robot, x, tau, dt)
        u.append(tau)
        x = nxt
    raise PlanningError(
        f"the swing did not reach the target energy {e_target:.4g} J within "
        f"{max_steps * dt:g} s of pumping with {a:g} N m"
    )


def _coast(robot: ClimbingRobot, x: FloatArray, target: FloatArray, dt: float,
           max_steps: int) -> int | None:
    """Steps of zero torque after which the motion has passed the target (None: it does not)."""
    sign = math.copysign(1.0, target[1]) if abs(target[1]) > 1e-12 else 0.0
    prev = float((x[0] - target[0] + math.pi) % TWO_PI - math.pi)
    for k in range(1, max_steps + 1):
        x = _step(robot, x, 0.0, dt)
        cur = float((x[0] - target[0] + math.pi) % TWO_PI - math.pi)
        crossed = (prev <= 0.0 < cur or prev >= 0.0 > cur) and abs(cur - prev) < math.pi
        if crossed and (sign == 0.0 or x[1] * sign > 0):
            return k
        prev = cur
    return None


def pump_swing(
    robot: ClimbingRobot,
    start: ArrayLike,
    target: ArrayLike,
    dt: float,
    *,
    pump: float = 0.8,
    max_duration: float = 20.0,
    steer_steps: int = 40,
    tol: float = 1e-6,
) -> FloatArray:
    """Torques of a swing from ``start`` that ends exactly at ``target`` (module notes).

    Parameters
    ----------
    robot : ClimbingRobot
    start, target : array_like, shape (2,)
        ``(theta, thetadot)``; the target's angle is taken modulo ``2 pi``.
    dt : float
        Control step, s.
    pump : float
        Pumping torque as a fraction of the torque limit, in (0, 1).
    max_duration : float
        Longest swing, s.
    steer_steps : int
        Trailing torques the steering changes first.
    tol : float
        Required arrival error (max over both coordinates, adaptive integrator).

    Returns
    -------
    ndarray, shape (N,)
        Within the torque limit; the adaptive integration from ``start`` ends within
        ``tol`` of ``target + (2 pi k, 0)`` for some integer ``k``.

    Raises
    ------
    PlanningError
        If no such swing of at most ``max_duration`` is found.
    """
    checks.instance(robot, "robot", ClimbingRobot)
    x0 = checks.state(start, 2, "start")
    xt = checks.state(target, 2, "target")
    dt = checks.step_length(dt)
    pump = checks.in_open_interval(pump, "pump", 0.0, 1.0 + 1e-12)
    max_duration = checks.positive(max_duration, "max_duration")
    limits.require("max_duration / dt (swing steps)", count=max_duration / dt)
    steer_steps = checks.integer(steer_steps, "steer_steps", 1)
    tol = checks.positive(tol, "tol")
    a = pump * robot.torque_limit
    n_max = int(math.floor(max_duration / dt + 1e-9))
    e_t = float(swing_energy(robot, xt))
    last = "no crossing of the target angle"
    for first in (1.0, -1.0):
        u, x = _pump(robot, x0, e_t, dt, a, first, n_max)
        k = _coast(robot, x, xt, dt, n_max - len(u))
        if k is None:
            last = f"the coast at {e_t:.4g} J never passes ({xt[0]:.4g}, {xt[1]:.4g})"
            continue
        torque = np.concatenate([np.asarray(u, float), np.zeros(k)])
        # the angle reached, unwrapped: the target plus the turns the swing made
        states = integrate.simulate(robot, x0, torque, dt).states
        turns = round((states[-1, 0] - xt[0]) / TWO_PI)
        goal = xt + np.array([TWO_PI * turns, 0.0])
        m = min(torque.size, max(steer_steps, 1))
        head = torque[: torque.size - m]
        x_head = states[head.size]
        steer = steer_arrival(robot, x_head, torque[head.size:], dt, goal, steer_steps=m,
                              tol=tol)
        if steer.converged:
            return np.concatenate([head, steer.torque])
        last = f"the steering ended {steer.error:.3g} from the target"
    raise PlanningError(f"no pumped swing from ({x0[0]:.4g}, {x0[1]:.4g}) reaches the detach "
                        f"state ({xt[0]:.4g}, {xt[1]:.4g}): {last}")
