r"""Energy bounds of the throwing arm: which states no swing of a given length can reach.

The mechanical energy of the arm and ball is
:math:`E = \tfrac12\dot q^\top M(q)\dot q + V(q)` with
:math:`V = k_1\sin q_1 + k_2\sin(q_1 + q_2)` (:math:`G = \partial V/\partial q`, the
constants of :attr:`~robustjump.throwing.arm.ThrowingArm.parameters`), so
:math:`V \ge V_{min} = -(k_1 + k_2)`.  Along any motion :math:`\dot E = \tau^\top\dot q`:
only the joint torques change it.  With :math:`W = E - V_{min} \ge K` (the kinetic energy)
and the Cauchy-Schwarz inequality in the metric of :math:`M`,

.. math::

   |\dot W| = |\tau^\top \dot q| \le \sqrt{\tau^\top M^{-1}\tau}\,\sqrt{\dot q^\top M\dot q}
   \le c\,\sqrt{2W}, \qquad
   c^2 = \max_{q,\ |\tau_i| \le \bar\tau_i} \tau^\top M(q)^{-1}\tau,

hence :math:`|\tfrac{d}{dt}\sqrt W| \le c/\sqrt2` and, after a swing of length :math:`T`
from :math:`W_0`,

.. math::

   \max(\sqrt{W_0} - cT/\sqrt2,\ 0)^2 \;\le\; W(T) \;\le\; (\sqrt{W_0} + cT/\sqrt2)^2 .

The bound holds for every torque signal within the limits and assumes nothing about the
joint rates on the way (the swing planner bounds the torques, not the rates).  The
maximum :math:`c^2` is exact: :math:`\tau^\top M^{-1}\tau` is convex in :math:`\tau`, so its
maximum over the box is at a vertex :math:`(\bar\tau_1, \pm\bar\tau_2)`; at a vertex it is
:math:`(\alpha + \beta\cos q_2)/(\gamma - a^2\cos^2 q_2)` (the adjugate over the
determinant of :math:`M`), maximised over :math:`\cos q_2 \in [-1, 1]` at an end or at a
root of its derivative's quadratic.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robustjump.core import checks
from robustjump.errors import DimensionError
from robustjump.throwing.arm import ThrowingArm

__all__ = ["mechanical_energy", "lowest_potential", "power_constant", "EnergyReach",
           "energy_reach", "energy_slack"]

FloatArray = NDArray[np.float64]

#: Arrival error (rad, rad/s) against which :func:`energy_slack` protects a verdict: a
#: hundred times the swing planner's acceptance tolerance.
ARRIVAL_ERROR = 1e-4


def _states(x: ArrayLike, name: str) -> FloatArray:
    """Arm states, shape (..., 4) (angles and rates of the two joints)."""
    arr = checks.array(x, name, finite=False)
    if arr.shape[-1:] != (4,):
        raise DimensionError(f"{name} must have shape (..., 4), got {arr.shape}")
    return arr


def mechanical_energy(arm: ThrowingArm, x: ArrayLike) -> FloatArray:
    """Kinetic plus potential energy of arm and ball at states ``x`` (..., 4), J."""
    checks.instance(arm, "arm", ThrowingArm)
    x = _states(x, "x")
    q1, q2, w1, w2 = (x[..., i] for i in range(4))
    m11, m12, m22 = arm.mass_matrix(q2)
    p = arm.parameters
    kinetic = 0.5 * (m11 * w1**2 + 2 * m12 * w1 * w2 + m22 * w2**2)
    return np.asarray(kinetic + p["k1"] * np.sin(q1) + p["k2"] * np.sin(q1 + q2))


def lowest_potential(arm: ThrowingArm) -> float:
    """:math:`V_{min} = -(k_1 + k_2)`, J: both links hanging straight down."""
    checks.instance(arm, "arm", ThrowingArm)
    p = arm.parameters
    return -(p["k1"] + p["k2"])


def power_constant(arm: ThrowingArm) -> float:
    r""":math:`c = \max \sqrt{\tau^\top M(q)^{-1}\tau}` over all :math:`q` and the torque box
    (module notes), in :math:`\sqrt{\mathrm{J}}/\mathrm{s}`; rounded up by 1e-9 relative."""
    checks.instance(arm, "arm", ThrowingArm)
    p = arm.parameters
    t1, t2 = (float(v) for v in arm.torque_limits)
    l1 = arm.link_lengths[0]
    i2, a = p["I2"], p["a"]
    a0 = p["I1"] + p["M2"] * l1**2
    gamma, a2 = a0 * i2, a * a
    best = 0.0
    for s in (1.0, -1.0):
        alpha = i2 * t1**2 - 2 * s * i2 * t1 * t2 + (a0 + i2) * t2**2
        beta = 2 * a * t2**2 - 2 * s * a * t1 * t2
        cands = [-1.0, 1.0]
        # d/dc (alpha + beta c) / (gamma - a2 c^2) = 0  <=>  a2 beta c^2 + 2 a2 alpha c
        # + beta gamma = 0
        if beta == 0.0:
            cands.append(0.0)
        else:
            disc = (2 * a2 * alpha) ** 2 - 4 * a2 * beta * beta * gamma
            if disc >= 0.0:
                r = math.sqrt(disc)
                cands += [(-2 * a2 * alpha + r) / (2 * a2 * beta),
                          (-2 * a2 * alpha - r) / (2 * a2 * beta)]
        for c in cands:
            if -1.0 <= c <= 1.0:
                best = max(best, (alpha + beta * c) / (gamma - a2 * c * c))
    return math.sqrt(best) * (1.0 + 1e-9)


@dataclass(frozen=True)
class EnergyReach:
    """The energies a swing of ``duration`` s from ``start`` can end with, J.

    Attributes
    ----------
    start : float
        Energy of the start state.
    low, high : float
        Every state reached after ``duration`` s under the torque limits has its energy in
        ``[low, high]``.
    duration : float
        s.
    """

    start: float
    low: float
    high: float
    duration: float

    def excludes(self, energy: float, slack: float = 0.0) -> bool:
        """Whether an energy, widened by ``slack`` J either way, lies outside the range."""
        return bool(energy - slack > self.high or energy + slack < self.low)


def energy_reach(arm: ThrowingArm, start: ArrayLike, duration: float) -> EnergyReach:
    """The range of energies after a swing of ``duration`` s from ``start`` (module notes).

    Parameters
    ----------
    arm : ThrowingArm
    start : array_like, shape (4,)
    duration : float
        Length of the swing, s.

    Returns
    -------
    EnergyReach
    """
    checks.instance(arm, "arm", ThrowingArm)
    e0 = float(mechanical_energy(arm, checks.state(start, 4, "start")))
    duration = checks.non_negative(duration, "duration")
    floor = lowest_potential(arm)
    root = math.sqrt(max(e0 - floor, 0.0))
    gain = power_constant(arm) * float(duration) / math.sqrt(2.0)
    return EnergyReach(start=e0, low=floor + max(root - gain, 0.0) ** 2,
                       high=floor + (root + gain) ** 2, duration=float(duration))


def energy_slack(arm: ThrowingArm, x: ArrayLike, error: float = ARRIVAL_ERROR) -> float:
    r"""How much the energy can differ between ``x`` and any state within ``error`` of it in
    every coordinate (the arrival error a swing planner accepts), J.

    The mean-value bound: the infinity-norm of the displacement times the 1-norm of the
    gradient :math:`(G + \tfrac12\dot q^\top\partial_q M\dot q,\ M\dot q)`, each entry
    bounded over the box, doubled.
    """
    checks.instance(arm, "arm", ThrowingArm)
    x = checks.state(x, 4, "x")
    error = checks.non_negative(error, "error")
    w1, w2 = np.abs(x[2:]) + error
    p = arm.parameters
    l1 = arm.link_lengths[0]
    m11 = p["I1"] + p["I2"] + p["M2"] * l1**2 + 2 * p["a"]  # largest entries of M
    m12 = p["I2"] + p["a"]
    m22 = p["I2"]
    grad = (p["k1"] + 2 * p["k2"]                        # |dV/dq1| + |dV/dq2|
            + p["a"] * (w1 * w1 + w1 * w2)               # |dK/dq2|
            + (m11 + m12) * w1 + (m12 + m22) * w2)       # |M qdot|_1
    return float(2.0 * error * grad)
