r"""Which pegs are out of reach: a cheap bound with a proof.

A jump from peg P to peg Q detaches at a state :math:`(\theta_0, \dot\theta_0)` that the
synthesis searches: :math:`|\dot\theta_0| \le \dot\theta_{lim}` (``planner.thetadot_limit``,
the box of the global grid and of the SCP), reached by a swing of at most
:math:`T` = ``planner.max_duration`` from the start state under :math:`|\tau| \le
\tau_{max}`.  With :math:`I = mL^2` and :math:`F = E + mgL \ge 0`, the energy bound of
:mod:`robustjump.climbing.reach` gives :math:`\sqrt{F} \le \sqrt{F_0} + \tau_{max}T/\sqrt{2I}`
and :math:`\dot\theta^2 \le 2F/I`.  So the centre of mass leaves with a speed of at most

.. math:: v = \tfrac L2 \min\bigl(\dot\theta_{lim},\ \sqrt{2F_{max}/I}\bigr).

In flight it moves by :math:`c(t) - c(0) = v_0 t - \tfrac12 g t^2 e_y`, which for every
:math:`t \ge 0` and :math:`|v_0| \le v` lies in the region under the *safety parabola*
:math:`B_v = \{(x, y): y \le v^2/(2g) - g x^2/(2 v^2)\}`.  At the catch the catching end is
within the catch radius :math:`\varepsilon` of Q, the centre of mass within :math:`L/2` of
the catching end, and at detach within :math:`L/2` of P.  Hence

.. math:: Q - P - (c(t) - c(0)) \in \text{disk}(0, L + \varepsilon),

and Q is **out of reach** when the disk of radius :math:`L + \varepsilon` about
:math:`d = Q - P` misses :math:`B_v`.  With :math:`f` the parabola, that happens exactly
when :math:`\max_{|x - d_x| \le R} f(x) + \sqrt{R^2 - (x - d_x)^2} < d_y` (the function is
concave, so a golden-section search finds its maximum); a small margin guards the rounding.
The bound holds for either catching end.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from robustjump.climbing.scenario import Scenario
from robustjump.core import checks
from robustjump.core.record import Record

__all__ = ["ReachBound", "reach_bound", "out_of_reach"]

_GOLDEN = (math.sqrt(5.0) - 1.0) / 2.0
#: Relative margin of the out-of-reach verdict (rounding of the bound itself).
MARGIN = 1e-9


@dataclass(frozen=True)
class ReachBound(Record):
    """The flight bound of a scenario (module notes).

    Attributes
    ----------
    speed : float
        Largest detach speed of the centre of mass, m/s.
    radius : float
        ``L + catch_radius``, m.
    gravity : float
        m/s^2.
    rate : float
        Largest detach rate, rad/s (the smaller of the rate limit and the energy bound).
    """

    speed: float
    radius: float
    gravity: float
    rate: float

    @property
    def apex(self) -> float:
        """Highest peg offset not screened out, m (``v^2 / 2g + R``)."""
        return self.speed**2 / (2.0 * self.gravity) + self.radius

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict of the fields."""
        return {"speed": self.speed, "radius": self.radius, "gravity": self.gravity,
                "rate": self.rate}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> ReachBound:
        """Inverse of :meth:`to_dict`."""
        return cls(float(data["speed"]), float(data["radius"]), float(data["gravity"]),
                   float(data["rate"]))

    def clearance(self, offset: tuple[float, float]) -> float:
        """``d_y - max (f + disk)``: positive exactly when ``offset`` is out of reach, m."""
        a, b = float(offset[0]), float(offset[1])
        v2, g, r = self.speed**2, self.gravity, self.radius

        def h(x: float) -> float:
            return v2 / (2 * g) - g * x * x / (2 * v2) + math.sqrt(max(0.0, r * r - (x - a) ** 2))

        lo, hi = a - r, a + r
        x1, x2 = hi - _GOLDEN * (hi - lo), lo + _GOLDEN * (hi - lo)
        h1, h2 = h(x1), h(x2)
        for _ in range(120):
            if h1 < h2:
                lo, x1, h1 = x1, x2, h2
                x2 = lo + _GOLDEN * (hi - lo)
                h2 = h(x2)
            else:
                hi, x2, h2 = x2, x1, h1
                x1 = hi - _GOLDEN * (hi - lo)
                h1 = h(x1)
        best = max(h1, h2, h(a), h(lo), h(hi), h(min(max(0.0, a - r), a + r)))
        return b - best


def reach_bound(scenario: Scenario) -> ReachBound:
    """The flight bound of ``scenario`` (module notes)."""
    checks.instance(scenario, "scenario", Scenario)
    r, p = scenario.robot, scenario.planner
    inertia = r.mass * r.length**2
    th0, w0 = scenario.start.state
    f0 = max(0.0, 0.5 * inertia * w0**2 + r.mass * r.gravity * r.length * (math.sin(th0) + 1.0))
    sqrt_f = math.sqrt(f0) + r.torque_limit * p.max_duration / math.sqrt(2.0 * inertia)
    rate = min(p.thetadot_limit, math.sqrt(2.0 * sqrt_f**2 / inertia))
    return ReachBound(speed=0.5 * r.length * rate, radius=r.length + scenario.jump.catch_radius,
                      gravity=r.gravity, rate=rate)


def out_of_reach(bound: ReachBound, offset: tuple[float, float]) -> bool:
    """Is a peg at ``offset`` (m, from the pivot peg) proven out of reach?"""
    checks.instance(bound, "bound", ReachBound)
    c = bound.clearance(offset)
    return bool(c > MARGIN * (1.0 + float(np.hypot(*offset))))
