"""The automatic nominal state: ``nominal.theta0 = "auto"``.

The nominal detach state is where the box-local method (convex subset, Problems 2-5) is
built and where the planner aims.  With ``theta0 = "auto"`` it is taken from the global
window, the most robust jump anywhere in the periodic preimage
(:func:`robustjump.climbing.anywhere.global_window`): the detach command goes to the middle
of that window, so a jitter of the detach instant either way keeps the bar in the preimage
as long as possible.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from robustjump.climbing.anywhere import GlobalWindow, global_window
from robustjump.climbing.scenario import Scenario

__all__ = ["window_middle", "resolve_nominal"]


def window_middle(window: GlobalWindow) -> NDArray[np.float64]:
    """The state at the middle control instant of a global window, angle in [-pi, pi).

    For a window of ``N`` steps that is the state after ``N // 2`` steps (the middle itself
    when ``N`` is even, half a step early otherwise), from the window's verified states.
    """
    res = window.window
    x = np.array(np.asarray(res.states, float)[int(res.window_steps) // 2], float)
    x[0] = (x[0] + math.pi) % (2.0 * math.pi) - math.pi
    return x


def resolve_nominal(scenario: Scenario, window: GlobalWindow | None = None) -> Scenario:
    """The scenario with an automatic nominal state replaced by the global window's middle.

    A scenario whose ``nominal.theta0`` is a number is returned unchanged.

    Parameters
    ----------
    scenario : Scenario
    window : GlobalWindow, optional
        The scenario's global window, when already computed (else it is computed).

    Returns
    -------
    Scenario
        ``nominal.theta0`` and ``nominal.thetadot0`` set to :func:`window_middle`.
    """
    if not scenario.nominal.automatic:
        return scenario
    w = global_window(scenario) if window is None else window
    th, rate = (float(v) for v in window_middle(w))
    return scenario.replace(nominal={"theta0": th, "thetadot0": rate})
