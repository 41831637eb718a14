"""Plans robust to timing, torque and state errors together: headroom and margin for the climber.

:func:`tightened_scenario` gives every synthesis mode of the climber (the convex subset,
the box-local SCP, the global mode) a torque headroom ``h`` and a state margin ``mu``: the
scenario's robot gets the torque limit ``tau_max - h`` and the catch radius
``epsilon - mu``, so its goal margin is the true one plus ``mu`` -- exactly the
tightening of :func:`robustjump.core.tighten.tightened`, carried by the scenario so that
every part built from it (cells, grids, planner) sees the same problem.  With
``h = mu = 0`` the scenario itself is returned.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from robustjump.climbing import planner
from robustjump.climbing.anywhere import GlobalWindow, global_window
from robustjump.climbing.robot import ClimbingRobot
from robustjump.climbing.scenario import Scenario
from robustjump.core import checks
from robustjump.core.plan import Plan
from robustjump.core.robustness import (
    Candidate,
    RobustnessChoice,
    RobustnessSettings,
    choose,
    score_plans,
)
from robustjump.errors import ConfigError, RobustJumpError

__all__ = ["tightened_scenario", "synthesis_scenario", "robust_plan", "choose_robust_plan"]


def tightened_scenario(scenario: Scenario, headroom: float = 0.0,
                       margin: float = 0.0) -> Scenario:
    """The scenario whose plans keep ``headroom`` N m of torque and ``margin`` m of catch margin.

    Parameters
    ----------
    scenario : Scenario
    headroom : float
        N m, ``0 <= headroom < robot.torque_limit``.
    margin : float
        m, ``0 <= margin < jump.catch_radius``.

    Returns
    -------
    Scenario
        With ``robot.torque_limit - headroom`` and ``jump.catch_radius - margin``; the
        scenario itself when both are zero.

    Raises
    ------
    ConfigError
        If a value is negative or leaves no torque range or no catch radius.
    """
    checks.instance(scenario, "scenario", Scenario)
    h = checks.non_negative(headroom, "headroom")
    mu = checks.non_negative(margin, "margin")
    tau, eps = scenario.robot.torque_limit, scenario.jump.catch_radius
    if not h < tau:
        raise ConfigError(f"headroom must be below robot.torque_limit = {tau:g} N m, got {h:g}")
    if not mu < eps:
        raise ConfigError(f"margin must be below jump.catch_radius = {eps:g} m, got {mu:g}")
    if h == 0.0 and mu == 0.0:
        return scenario
    return scenario.replace(robot={"torque_limit": tau - h}, jump={"catch_radius": eps - mu})


def synthesis_scenario(scenario: Scenario) -> Scenario:
    """The scenario every synthesis of ``robustjump reproduce`` works on.

    :func:`tightened_scenario` by the scenario's own ``synthesis.headroom`` and
    ``synthesis.margin`` (which the returned scenario holds as zero, the tightening being in
    its robot and catch radius); the scenario itself when both are zero.
    """
    checks.instance(scenario, "scenario", Scenario)
    h, mu = scenario.synthesis.headroom, scenario.synthesis.margin
    if h == 0.0 and mu == 0.0:
        return scenario
    return tightened_scenario(scenario.replace(synthesis={"headroom": 0.0, "margin": 0.0}),
                              h, mu)


def robust_plan(scenario: Scenario, headroom: float, margin: float, label: str = "",
                progress: Callable[[str], None] | None = None) -> tuple[Plan, GlobalWindow]:
    """The full swing from the start state through the global window of the tightened scenario.

    :func:`~robustjump.climbing.anywhere.global_window` of
    :func:`tightened_scenario`, then the swing planned (under the tightened torque limit)
    from ``start.state`` to the window's first state.

    Returns
    -------
    plan : Plan
        The whole swing; its window is the global window (verified on the tightened
        model, so the true margin is ``<= -margin`` along it).
    window : GlobalWindow
    """
    checks.instance(scenario, "scenario", Scenario)
    checks.callback(progress, "progress")
    tight = tightened_scenario(scenario, headroom, margin)
    robot = ClimbingRobot.from_scenario(tight)
    if progress is not None:
        progress("window")
    gw = global_window(tight)
    res = gw.window
    n = int(res.window_steps)
    if progress is not None:
        progress("swing")
    swing = planner.plan_swing_between(robot, tight.start.state, res.x0, tight.synthesis.dt,
                                       tight.planner, max_window=tight.synthesis.max_window)
    arb = swing.trajectory
    d = arb.detach_index
    u = np.concatenate([np.asarray(arb.torque, float)[:d, 0], np.asarray(res.u, float)[:, 0]])
    true_robot = ClimbingRobot.from_scenario(scenario)
    plan = Plan.from_inputs(true_robot, arb.start, u, tight.synthesis.dt, d, n,
                            label or f"robust_h{headroom:g}_mu{margin:g}",
                            {"headroom": headroom, "margin": margin,
                             "min_margin": float(res.min_margin)})
    return plan, gw


def choose_robust_plan(
    scenario: Scenario,
    settings: RobustnessSettings | None = None,
    progress: Callable[[str], None] | None = None,
) -> tuple[RobustnessChoice, dict[str, Plan]]:
    """Synthesise a plan for every ``(h, mu)`` of the grid and choose by the catch probability.

    Every candidate is :func:`robust_plan`; all are scored by
    :func:`robustjump.core.robustness.score_plans` on the true robot under the noise model of
    ``[validate]`` at ``validate.objective_jitter``, with common random numbers.

    Parameters
    ----------
    scenario : Scenario
    settings : RobustnessSettings, optional
        Default ``scenario.robustness``.
    progress : callable, optional
        Receives a short text before every candidate and every score.

    Returns
    -------
    choice : RobustnessChoice
    plans : dict
        The candidates' plans by label (the chosen one is ``choice.best.label``).
    """
    checks.instance(scenario, "scenario", Scenario)
    if settings is not None:
        checks.instance(settings, "settings", RobustnessSettings)
    checks.callback(progress, "progress")
    s = scenario.robustness if settings is None else settings
    v = scenario.validate
    robot = ClimbingRobot.from_scenario(scenario)
    tell = progress if progress is not None else (lambda _t: None)
    plans: dict[str, Plan] = {}
    rows: list[tuple[float, float, Plan | None, str]] = []
    for h, mu in s.grid():
        tell(f"h = {h:g}, mu = {mu:g}: synthesis")
        try:
            plan, _ = robust_plan(scenario, h, mu)
        except (RobustJumpError, ValueError) as err:
            rows.append((h, mu, None, f"{type(err).__name__}: {err}"))
            continue
        plans[plan.label] = plan
        rows.append((h, mu, plan, ""))
    made = [p for _, _, p, _ in rows if p is not None]
    tell(f"scoring {len(made)} plans, {s.samples} samples each")
    scores = dict(zip([p.label for p in made],
                      score_plans(robot, made, v, s.samples, s.controller), strict=True))
    cands = tuple(
        Candidate(h, mu, p.window_steps if p else 0, p.window_duration if p else 0.0,
                  scores[p.label] if p else None, p.label if p else "", err)
        for h, mu, p, err in rows)
    choice = RobustnessChoice(s, v.objective_jitter, v.seed, cands, choose(cands))
    return choice, plans
