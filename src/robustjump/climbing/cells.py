r"""The climber's certified enclosure of the one-step image of a grid cell.

Used by the viability grid (:mod:`robustjump.core.viability`) beside the climber's goal
margin bound (:meth:`robustjump.climbing.robot.ClimbingRobot.margin_lower_bound`).

The variational equation ``Y' = A(t) Y`` of the swing with ``|A| <= [[0, 1], [g/L, 0]]``
elementwise gives ``|DPhi| <= expm([[0, 1], [g/L, 0]] dt)``, so every point of a cell
lands within that matrix times the half sizes of the image of its centre; and both
coordinates of ``Phi(x, u)`` increase with the torque ``u`` (its sensitivity ``z`` obeys
``z_2(t) >= (2t - sinh(sqrt(g/L) t) / sqrt(g/L)) / (m L^2) > 0`` while
``sqrt(g/L) t < 2``).  :func:`swing_step_enclosure` returns that enclosure.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from robustjump.climbing.flight import jump_model
from robustjump.core import checks
from robustjump.core.viability import StepEnclosure
from robustjump.errors import ConfigError

if TYPE_CHECKING:  # pragma: no cover
    from robustjump.climbing.robot import ClimbingRobot

__all__ = ["swing_step_enclosure"]


def swing_step_enclosure(robot: ClimbingRobot, dt: float) -> StepEnclosure:
    """The certified enclosure of the swing's one-step image of a cell (module notes).

    Raises
    ------
    ConfigError
        If ``sqrt(g/L) * dt >= 2`` (then the torque-monotonicity argument fails).
    """
    dt = checks.step_length(dt)
    jump_model(robot, "robot")
    rk = math.sqrt(robot.gravity / robot.length)
    if rk * dt >= 2.0:
        raise ConfigError(
            f"the torque-monotonicity argument needs sqrt(g/L) * dt < 2, got {rk * dt:.3g}"
        )
    c = math.cosh(rk * dt)
    s1 = math.sinh(rk * dt) / rk
    s2 = rk * math.sinh(rk * dt)
    return StepEnclosure(np.array([[c, s1], [s2, c]]))
