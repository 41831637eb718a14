"""What the figures draw is computed in robustjump.views, from results, with real oracles."""

import numpy as np
import pytest

from robustjump import ClimbingRobot, ConfigError, DimensionError, Scenario
from robustjump.climbing.preimage import catch_distance, nominal_state
from robustjump.views import box_grid, centred_box, jump_frames

PAPER = Scenario.paper()
ROBOT = ClimbingRobot.from_scenario(PAPER)
NOMINAL = nominal_state(PAPER)


def test_box_grid_spans_the_box_and_is_the_exact_distance():
    box = centred_box(NOMINAL, (0.2, 0.5))
    np.testing.assert_allclose(box, [NOMINAL - [0.2, 0.5], NOMINAL + [0.2, 0.5]])
    grid = box_grid(ROBOT, box, resolution=9)
    assert grid.theta0[0] == box[0, 0] and grid.theta0[-1] == box[1, 0]
    assert grid.thetadot0[0] == box[0, 1] and grid.thetadot0[-1] == box[1, 1]
    i, j = 3, 5
    d = catch_distance(ROBOT, grid.theta0[i], grid.thetadot0[j]).distance
    assert grid.distance[i, j] == pytest.approx(float(d), abs=1e-12)
    with pytest.raises(DimensionError, match="box must have shape"):
        box_grid(ROBOT, np.zeros(2))
    with pytest.raises(ConfigError, match="half_widths"):
        centred_box(NOMINAL, (0.2, 0.0))
    with pytest.raises(ConfigError, match="resolution"):
        box_grid(ROBOT, box, resolution=1)


def test_jump_frames_follow_the_swing_and_catch_the_peg():
    dt, n = 0.01, 40
    # swing states at the control instants that end at the nominal detach state
    back = np.column_stack([np.linspace(-1.5, NOMINAL[0], n + 1), np.full(n + 1, NOMINAL[1])])
    frames = jump_frames(ROBOT, back, dt, n, frame_dt=0.05)
    assert frames.caught
    # the catching end ends within the catch radius of peg B
    end = frames.p2 if frames.catch_end == 2 else frames.p1
    assert np.linalg.norm(end[-1] - frames.peg) <= ROBOT.catch_radius + 1e-9
    # during the swing end 1 stays on peg A and the bar keeps its length
    swing = [k for k, ph in enumerate(frames.phase) if ph == "swing"]
    np.testing.assert_allclose(frames.p1[swing], 0.0, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(frames.p2 - frames.p1, axis=1), ROBOT.length,
                               atol=1e-9)
    assert frames.phase[-1] == "caught" and np.all(np.diff(frames.t) >= 0)
    d = frames.to_dict()
    assert len(d["t"]) == len(d["phase"]) == len(frames.t)
    far = np.array([NOMINAL + [0.0, 2.0]] * 2)
    assert not jump_frames(ROBOT, far, dt, 1, flight_time=0.5).caught
