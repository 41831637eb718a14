"""The most robust window anywhere in the periodic preimage: against its global bound,
verified by an independent re-simulation, on several scenarios."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from robustjump.climbing.anywhere import (
    GlobalWindow,
    deepest_state,
    global_bound,
    global_box,
    global_window,
)
from robustjump.climbing.preimage import catch_distance
from robustjump.climbing.robot import ClimbingRobot
from robustjump.climbing.scenario import GlobalParams, Scenario
from robustjump.core import limits
from robustjump.core.directwindow import direct_window, sampled_states
from robustjump.core.viability import IMAGE_RANGE_BYTES
from robustjump.core.windowcheck import window_time_in_goal
from robustjump.errors import (
    ConfigError,
    DimensionError,
    EmptyBandError,
    InfeasibleError,
    UnreachableError,
)

DT = 0.01


def _independent_max_distance(robot, x0, u, dt, step=5e-5):
    """Largest catch distance over the window, re-simulated with scipy's DOP853."""
    x = np.asarray(x0, float)
    worst = -math.inf
    m = int(round(dt / step))
    for tau in np.asarray(u, float).reshape(-1):
        sol = solve_ivp(lambda _t, y, tau=tau: robot.swing_rhs(y, tau), (0.0, dt), x,
                        method="DOP853", rtol=1e-11, atol=1e-12, dense_output=True)
        P = sol.sol(np.linspace(0.0, dt, m + 1)).T
        worst = max(worst, float(catch_distance(robot, P[:, 0], P[:, 1]).distance.max()))
        x = sol.y[:, -1]
    return worst


@pytest.fixture(scope="module")
def paper() -> Scenario:
    return Scenario.paper()


@pytest.fixture(scope="module")
def paper_global(paper: Scenario) -> GlobalWindow:
    return global_window(paper)


def test_paper_global_window_is_long_and_close_to_its_bound(paper, paper_global):
    g = paper_global
    assert g.window.time_in_preimage >= 0.6
    assert g.steps >= 60
    assert g.ratio_to_bound >= 0.9
    assert g.steps <= g.bound.bound_steps
    # the SCP never loses what the kernel trajectory had
    assert g.steps >= g.path.verified_steps >= 0.85 * g.bound.bound_steps
    assert g.window.init_verified_steps == g.path.verified_steps
    # the window's first state is wrapped, the kernel trajectory's too
    assert -math.pi <= g.window.x0[0] < math.pi
    assert -math.pi <= g.path.x0[0] < math.pi
    # far from the nominal state, where the widened box found it
    assert abs(g.where[0] - 2.7) < 0.2 and abs(g.where[1] + 3.2) < 0.3
    robot = ClimbingRobot.from_scenario(paper)
    d = _independent_max_distance(robot, g.window.x0, g.window.u, DT)
    assert d <= robot.catch_radius


def test_global_bound_summary_and_round_trip(paper, paper_global, tmp_path):
    g = paper_global
    s = g.bound_summary()
    assert set(s) == {"steps", "seconds", "resolution", "where", "capped"}
    assert s["capped"] is False
    assert s["steps"] == g.bound.bound_steps and s["resolution"] == list(
        paper.global_mode.resolution)
    assert s["seconds"] == pytest.approx(g.bound.bound_steps * DT)
    assert g.bound.periodic == (2 * math.pi, None)
    assert np.allclose(g.bound.box, global_box(paper))
    path = g.save(tmp_path / "global.json")
    again = GlobalWindow.load(path)
    assert again.to_dict() == g.to_dict()
    assert again.steps == g.steps and again.where == g.where
    assert set(g.timing) == {"bound", "path", "scp", "closing", "total"}
    assert g.closing == {}  # the embedded window is within 90 % of its bound at once


def test_deepest_state_is_a_deepest_cell(paper_global):
    b = paper_global.bound
    th, w = deepest_state(b)
    d = np.hypot(np.mod(b.final_cells[:, 0] - th + math.pi, 2 * math.pi) - math.pi,
                 b.final_cells[:, 1] - w)
    assert d.min() < 1e-9


@pytest.mark.parametrize(
    "gravity,torque,peg,end",
    [(9.42, 12.6, (1.5, 0.0), 1), (2.58, 13.2, (-2.5, -2.0), 2), (4.0, 4.0, (2.5, -1.0), 1),
     (6.73, 5.5, (-1.5, -2.0), 1)],
)
def test_global_window_on_other_scenarios(paper, gravity, torque, peg, end):
    sc = paper.replace(robot={"gravity": gravity, "torque_limit": torque},
                       jump={"peg_offset": list(peg), "catch_end": end})
    g = global_window(sc, bound=global_bound(sc, resolution=(2513, 4000)))
    assert g.steps <= g.bound.bound_steps
    assert g.ratio_to_bound >= 0.9, (g.steps, g.bound.bound_steps)
    assert g.steps >= g.path.verified_steps
    robot = ClimbingRobot.from_scenario(sc)
    assert _independent_max_distance(robot, g.window.x0, g.window.u, DT) <= robot.catch_radius
    assert np.all(np.abs(g.window.u) <= torque + 1e-12)


def _thin(paper, gravity, torque, peg, end, **gm):
    return paper.replace(robot={"gravity": gravity, "torque_limit": torque},
                         jump={"peg_offset": list(peg), "catch_end": end}, global_mode=gm)


@pytest.mark.parametrize(
    "gravity,torque,peg,end,stage",
    [(1.0, 5.0, (0.0, 2.0), 2, "direct"), (3.5, 15.0, (0.0, 2.0), 1, "thin_margin")],
)
def test_short_windows_on_thin_bands_reach_the_bound(paper, gravity, torque, peg, end, stage):
    # pegs straight above: the band is thin, the windows a few steps; the read-off and the
    # SCP stop one step short of the bound, the closing stages find the last step
    sc = _thin(paper, gravity, torque, peg, end)
    g = global_window(sc)
    assert g.closing["from_steps"] < 0.9 * g.bound.bound_steps
    assert g.steps == g.bound.bound_steps, g.closing
    if stage == "direct":
        assert g.closing["direct"]["steps"] == g.steps
        assert g.closing["thin_margin"] < g.steps
    else:
        assert g.closing["thin_margin"] == g.steps and "direct" not in g.closing
    assert "refined_bound" not in g.closing
    robot = ClimbingRobot.from_scenario(sc)
    assert _independent_max_distance(robot, g.window.x0, g.window.u, DT) <= robot.catch_radius
    assert np.all(np.abs(g.window.u) <= torque + 1e-12)
    again = GlobalWindow.from_dict(g.to_dict())
    assert again.closing == g.closing


def test_a_loose_bound_is_refined(paper):
    # no window of the coarse bound's length exists here: halving the cells tightens it
    sc = _thin(paper, 3.5, 5.0, (2.0, 1.5), 2, direct_starts=0, resolution=[629, 500])
    coarse = global_bound(sc)
    g = global_window(sc, bound=coarse)
    ref = g.closing["refined_bound"]
    assert ref[0]["resolution"] == [1258, 1000]
    assert ref[0]["steps"] == g.bound.bound_steps < coarse.bound_steps
    assert g.bound.resolution == (1258, 1000)
    assert g.steps <= g.bound.bound_steps
    # refine = 0 keeps the coarse bound
    g0 = global_window(sc.replace(global_mode={"refine": 0}), bound=coarse)
    assert g0.bound.bound_steps == coarse.bound_steps and "refined_bound" not in g0.closing
    # a refinement whose image ranges (about 8x the coarse grid's) exceed the memory limit
    # is skipped and recorded; the coarse bound stands and nothing else changes
    coarse_mb = coarse.kernel_sizes[0] * coarse.image_columns * IMAGE_RANGE_BYTES / 2**20
    assert coarse.image_columns >= 1
    with limits.override(memory_mb=4 * coarse_mb):
        gs = global_window(sc, bound=coarse)
    skipped = gs.closing["refined_bound"]
    assert skipped == [{"resolution": [1258, 1000], "steps": None,
                        "skipped": skipped[0]["skipped"]}]
    assert "global_mode.refine" in skipped[0]["skipped"] and "MB" in skipped[0]["skipped"]
    assert gs.skipped_refinement == skipped[0]["skipped"] and g.skipped_refinement is None
    assert gs.bound.bound_steps == coarse.bound_steps and gs.steps == g0.steps
    assert GlobalWindow.from_dict(gs.to_dict()).closing == gs.closing


def test_direct_window_finds_a_verified_window(paper):
    sc = _thin(paper, 1.0, 5.0, (0.0, 2.0), 2)
    robot = ClimbingRobot.from_scenario(sc)
    guess = np.full((9, 1), -5.0)
    x0 = np.array([3.136, -3.782])
    start = -float(robot.goal_margin(sampled_states(robot, x0[None], guess[None], DT)[0]).max())
    res = direct_window(robot, x0, guess, DT)
    assert start < 0 < res.headroom
    assert res.u.shape == (9, 1) and np.all(np.abs(res.u) <= 5.0)
    stay = window_time_in_goal(robot, res.x0, res.u, DT, 1.0)["t_exit"]
    assert stay >= 9 * DT - 1e-9
    assert _independent_max_distance(robot, res.x0, res.u, DT) <= robot.catch_radius
    with pytest.raises(DimensionError):
        direct_window(robot, x0, np.zeros((9, 2)), DT)
    with pytest.raises(DimensionError):
        direct_window(robot, x0, np.zeros((0, 1)), DT)


def test_an_empty_band_is_refused(paper):
    sc = paper.replace(jump={"peg_offset": [9.0, 9.0]})
    with pytest.raises(EmptyBandError, match="^unreachable: .*empty") as err:
        global_window(sc, bound=global_bound(sc, resolution=(200, 200)))
    assert err.value.reason == "empty_band"
    assert isinstance(err.value, UnreachableError) and isinstance(err.value, InfeasibleError)


def test_global_section_is_validated(paper):
    assert paper.global_mode == GlobalParams()
    for key, bad in [("resolution", [10]), ("resolution", [1, 10]), ("torque_segments", 0),
                     ("starts", 0), ("torque_levels", 1), ("beam_width", 0),
                     ("direct_starts", -1), ("refine", 4), ("refine", 1.0)]:
        with pytest.raises(ConfigError, match=f"global_mode.{key}"):
            paper.replace(global_mode={key: bad})
    with pytest.raises(ConfigError, match="unknown key global_mode.nope"):
        paper.replace(global_mode={"nope": 1})
