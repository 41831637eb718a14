"""The automatic nominal state: ``nominal.theta0 = "auto"``.

The nominal detach state is where the box-local method (convex subset, Problems 2-5) is
built and where the planner aims.  With ``theta0 = "auto"`` it is taken from the global
window, the most robust jump anywhere in the periodic preimage
(:func:`robustjump.climbing.anywhere.global_window`): the detach command goes to the middle
of that window, so a jitter of the detach instant either way keeps the bar in the preimage
as long as possible.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from robustjump.climbing.anywhere import GlobalWindow, global_window
from robustjump.climbing.robot import ClimbingRobot
from robustjump.climbing.scenario import Scenario
from robustjump.core import checks
from robustjump.core.maneuver import Maneuver, wrap_angles

__all__ = ["window_middle", "resolve_nominal"]


def window_middle(
    window: GlobalWindow, system: Maneuver, margin: float = 0.0
) -> NDArray[np.float64]:
    """The state at the middle of a global window, angle in [-pi, pi).

    For a window of ``N`` steps that is the state after ``N // 2`` steps (the middle itself
    when ``N`` is even, half a step early otherwise), from the window's verified states.
    The synthesis holds its states just inside the preimage; when the middle state's goal
    margin is not below ``-margin`` (not well inside), the control instant nearest the
    middle whose state is well inside is taken instead (the deepest state of the window
    when none is).

    Parameters
    ----------
    window : GlobalWindow
    system : Maneuver
        The system whose :meth:`~robustjump.core.maneuver.Maneuver.goal_margin` decides
        what is well inside.
    margin : float
        How far inside the preimage the state must lie, in units of the goal margin (for
        the climber, metres of catch distance below the catch radius).
    """
    checks.instance(window, "window", GlobalWindow)
    checks.maneuver(system, "system")
    res = window.window
    n = int(res.window_steps)
    states = np.asarray(res.states, float)[: n + 1]
    k = n // 2
    g = np.asarray(system.goal_margin(states), float).reshape(-1)
    inside = np.nonzero(g < -margin)[0]
    if inside.size == 0:
        k = int(np.argmin(g))
    elif not g[k] < -margin:
        k = int(inside[np.argmin(np.abs(inside - n / 2.0))])
    return wrap_angles(system, states[k])


def resolve_nominal(scenario: Scenario, window: GlobalWindow | None = None) -> Scenario:
    """The scenario with an automatic nominal state replaced by the global window's middle.

    A scenario whose ``nominal.theta0`` is a number is returned unchanged.  The nominal
    state seeds the convex subset, so it must lie well inside the preimage: it is the
    :func:`window_middle` with twice ``region.obstacle_margin`` of catch margin.

    Parameters
    ----------
    scenario : Scenario
    window : GlobalWindow, optional
        The scenario's global window, when already computed (else it is computed).

    Returns
    -------
    Scenario
        ``nominal.theta0`` and ``nominal.thetadot0`` set to that state.
    """
    checks.instance(scenario, "scenario", Scenario)
    if window is not None:
        checks.instance(window, "window", GlobalWindow)
    if not scenario.nominal.automatic:
        return scenario
    w = global_window(scenario) if window is None else window
    robot = ClimbingRobot.from_scenario(scenario)
    x = window_middle(w, robot, 2.0 * scenario.region.obstacle_margin)
    th, rate = (float(v) for v in x)
    return scenario.replace(nominal={"theta0": th, "thetadot0": rate})
