"""Trajectories read off a grid viability kernel: re-simulated, verified, near the bound."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from robustjump.climbing.cells import swing_step_enclosure
from robustjump.climbing.nonconvex import grid_bound, neighbourhood_box
from robustjump.climbing.robot import ClimbingRobot
from robustjump.climbing.scenario import Scenario
from robustjump.core import integrate
from robustjump.core.kernelpath import KernelPath, candidate_inputs, kernel_path
from robustjump.core.viability import (
    StepEnclosure,
    ViabilityResult,
    box_cell_test,
    margin_cell_test,
    viability_kernel,
)
from robustjump.core.windowcheck import check_window
from robustjump.errors import ConfigError, DimensionError, InfeasibleError

DT = 0.01


class _Rise:
    """``x_1' = 1``, ``x_2' = 0.5 + u`` with ``|u| <= 0.25``; the set is ``0 <= x_2 <= 1``.

    The longest window holds the slowest rise (``u = -0.25``) from ``x_2 = 0``: 400 steps,
    or the crossing of a non-periodic unit box in ``x_1``: 100 steps.
    """

    state_dim = 2
    input_dim = 1
    input_lower = np.array([-0.25])
    input_upper = np.array([0.25])

    def dynamics(self, x, u):
        x, u = np.asarray(x, float), np.asarray(u, float)
        one, rise = np.broadcast_arrays(np.ones(x.shape[:-1]), 0.5 + u[..., 0])
        return np.stack([one, rise], axis=-1)

    def goal_margin(self, x):
        b = np.asarray(x, float)[..., 1]
        return np.maximum(-b, b - 1.0)


def _rise_kernel(periodic):
    box = np.array([[0.0, -0.5], [1.0, 1.5]])
    return viability_kernel(
        _Rise(), box, DT, box_cell_test([-np.inf, 0.0], [np.inf, 1.0]),
        StepEnclosure(np.eye(2)), resolution=(100, 2000), input_segments=2, max_steps=600,
        periodic=periodic,
    )


@pytest.mark.parametrize("periodic,exact", [((None, None), 100), ((1.0, None), 400)])
def test_the_read_off_window_is_the_known_longest_one(periodic, exact):
    system = _Rise()
    kernel = _rise_kernel(periodic)
    path = kernel_path(system, kernel, starts=8)
    # a real controller: never longer than the true longest window, close to it
    assert exact - 3 <= path.verified_steps <= exact
    assert path.verified_steps <= kernel.bound_steps
    # re-simulated independently, every state is in the set (and in the unit box when it
    # is not periodic)
    X = integrate.rollout(system, path.x0, path.u, DT)
    assert np.allclose(X, path.states, atol=1e-12)
    assert np.all(system.goal_margin(X) <= 0.0)
    if periodic[0] is None:
        assert np.all((X[:, 0] >= 0.0) & (X[:, 0] <= 1.0))
    else:
        assert X[-1, 0] - X[0, 0] > 3.0  # it wrapped around the periodic coordinate
    assert np.all(path.u >= -0.25) and np.all(path.u <= 0.25)
    assert len(path.depths) == path.verified_steps + 1
    assert path.start_depth == path.depths[0] >= path.verified_steps - 3


def test_candidate_inputs_span_the_bounds():
    class Two(_Rise):
        input_dim = 2
        input_lower = np.array([-1.0, 0.0])
        input_upper = np.array([1.0, 2.0])

    c = candidate_inputs(Two(), 3)
    assert c.shape == (9, 2)
    assert {tuple(r) for r in c} >= {(-1.0, 0.0), (1.0, 2.0), (0.0, 1.0)}
    with pytest.raises(ConfigError, match="levels"):
        candidate_inputs(Two(), 1)


@pytest.mark.parametrize("gravity,peg,end", [(1.62, (2.0, -2.0), 2), (4.0, (-1.5, -2.0), 1),
                                             (9.0, (2.5, -1.0), 1)])
def test_climber_read_off_is_verified_and_close_to_the_box_bound(gravity, peg, end):
    paper = Scenario.paper()
    sc = paper.replace(robot={"gravity": gravity}, jump={"peg_offset": list(peg),
                                                       "catch_end": end})
    robot = ClimbingRobot.from_scenario(sc)
    kernel = viability_kernel(
        robot, [[-math.pi, -10.0], [math.pi, 10.0]], DT, margin_cell_test(robot),
        swing_step_enclosure(robot, DT), resolution=(1257, 2000), periodic=(2 * math.pi, None),
    )
    path = kernel_path(robot, kernel)
    assert path.verified_steps <= kernel.bound_steps
    assert path.verified_steps >= 0.8 * kernel.bound_steps, (path.verified_steps, kernel)
    chk = check_window(robot, path.x0, path.u, DT, path.box, resolution=1e-4)
    assert chk.ok and chk.verified_steps == path.verified_steps
    # independent re-simulation (adaptive DOP853), sampled densely: all in the preimage
    sim = integrate.simulate(robot, path.x0, path.u, DT, dense=True)
    assert np.allclose(sim.states, path.states, atol=1e-7)
    t = np.linspace(0.0, path.verified_steps * DT, 20 * path.verified_steps + 1)
    assert np.all(robot.goal_margin(sim.dense(t)) <= 0.0)
    again = KernelPath.from_dict(json.loads(json.dumps(path.to_dict())))
    assert again.to_dict() == path.to_dict()
    assert 0.8 <= path.ratio_to_bound <= 1.0


def test_read_off_refuses_what_it_cannot_use():
    paper = Scenario.paper()
    robot = ClimbingRobot.from_scenario(paper)
    kernel = grid_bound(paper, resolution=(60, 75))
    with pytest.raises(ConfigError, match="per-cell depth"):
        kernel_path(robot, ViabilityResult.from_dict(kernel.to_dict()))
    with pytest.raises(ConfigError, match="starts"):
        kernel_path(robot, kernel, starts=0)
    empty = viability_kernel(
        robot, neighbourhood_box(paper), DT, box_cell_test([10.0, 0.0], [11.0, 1.0]),
        swing_step_enclosure(robot, DT), resolution=(20, 20),
    )
    with pytest.raises(InfeasibleError, match="empty"):
        kernel_path(robot, empty)

    class Four(_Rise):
        state_dim = 4

    with pytest.raises(DimensionError, match="2 states"):
        kernel_path(Four(), kernel)


def test_shooting_read_off_finds_a_window_the_centre_read_off_misses():
    """On a thin part of the band (gravity 1, peg straight above, end 1) the read-off from
    cell centres verifies about half the bound; shooting held torques from many states of
    the deep cells finds a window within one step of it, and an independent dense
    re-simulation confirms every step of it."""
    from robustjump.climbing.anywhere import global_bound
    from robustjump.climbing.robot import ClimbingRobot
    from robustjump.climbing.scenario import Scenario
    from robustjump.core import integrate as integ
    from robustjump.core.kernelpath import kernel_path, shooting_path

    sc = Scenario.paper().replace(robot={"gravity": 1.0, "torque_limit": 2.0},
                                  jump={"peg_offset": [0.0, 2.0], "catch_end": 1})
    robot = ClimbingRobot.from_scenario(sc)
    bound = global_bound(sc)
    centre = kernel_path(robot, bound)
    shot = shooting_path(robot, bound)
    again = shooting_path(robot, bound)
    assert np.array_equal(shot.x0, again.x0) and shot.verified_steps == again.verified_steps
    assert shot.verified_steps > centre.verified_steps
    assert shot.verified_steps >= bound.bound_steps - 1
    assert shot.verified_steps <= bound.bound_steps
    sim = integ.simulate(robot, shot.x0, shot.u, shot.dt, dense=True)
    t = np.linspace(0.0, shot.verified_steps * shot.dt, 4001)
    x = np.asarray(sim.dense(t), float)
    x = x if x.shape[-1] == 2 else x.T
    assert np.all(robot.goal_margin(x) < 0.0)
    assert np.all(np.abs(shot.u) <= robot.torque_limit + 1e-12)
