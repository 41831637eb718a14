"""Grid viability-kernel bound: the one-step map, a closed-form toy window, soundness."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from robustjump.climbing.cells import swing_step_enclosure
from robustjump.climbing.flight import catch_time_bound
from robustjump.climbing.nonconvex import grid_bound, neighbourhood_box
from robustjump.climbing.preimage import catch_distance, nominal_state
from robustjump.climbing.robot import ClimbingRobot
from robustjump.climbing.scenario import Scenario
from robustjump.core import integrate
from robustjump.core.viability import (
    StepEnclosure,
    ViabilityResult,
    box_cell_test,
    margin_cell_test,
    strip_cell_test,
    viability_kernel,
)
from robustjump.errors import ConfigError, DimensionError

DT = 0.01


@pytest.fixture(scope="module")
def paper() -> Scenario:
    return Scenario.paper()


@pytest.fixture(scope="module")
def paper_bound(paper: Scenario) -> ViabilityResult:
    return grid_bound(paper)


# --------------------------------------------------------------------------- step map
def step_map(robot, x, tau, dt, substeps=4, jacobian=False):
    """The grid's one-step map: :func:`robustjump.core.integrate.step` with a scalar torque."""
    u = np.asarray(tau, float)[..., None]
    return integrate.step(robot, x, u, dt, substeps, sensitivities=jacobian)


def test_step_map_matches_an_adaptive_integration_of_eq8():
    robot = ClimbingRobot()
    rng = np.random.default_rng(1)
    x = rng.uniform([-3.0, -6.0], [3.0, 6.0], size=(20, 2))
    tau = rng.uniform(-5.0, 5.0, size=20)
    nxt = step_map(robot, x, tau, DT)
    for xi, ti, ni in zip(x, tau, nxt, strict=True):
        sol = solve_ivp(
            lambda _t, y, ti=ti: robot.swing_rhs(y, ti), (0.0, DT), xi, method="DOP853",
            rtol=1e-12, atol=1e-13,
        )
        assert np.allclose(sol.y[:, -1], ni, rtol=0.0, atol=1e-11)


def test_step_map_jacobians_match_finite_differences():
    robot = ClimbingRobot()
    x = np.array([1.1, -3.2])
    nxt, A, B = step_map(robot, x, 2.0, DT, jacobian=True)
    B = B[:, 0]
    assert np.array_equal(nxt, step_map(robot, x, 2.0, DT))
    e = 1e-6
    for j in range(2):
        dx = np.zeros(2)
        dx[j] = e
        fd = (step_map(robot, x + dx, 2.0, DT) - step_map(robot, x - dx, 2.0, DT)) / (2 * e)
        assert np.allclose(A[:, j], fd, atol=1e-8)
    fd = (step_map(robot, x, 2.0 + e, DT) - step_map(robot, x, 2.0 - e, DT)) / (2 * e)
    assert np.allclose(B, fd, atol=1e-9)
    assert np.all(B > 0)  # both coordinates increase with the torque


def test_step_map_rejects_bad_input():
    robot = ClimbingRobot()
    with pytest.raises(DimensionError, match="last dimension 2"):
        step_map(robot, np.zeros(3), 0.0, DT)
    with pytest.raises(ConfigError, match="dt must be"):
        integrate.rollout(robot, np.zeros(2), np.zeros((1, 1)), -1.0)
    with pytest.raises(ConfigError, match="dt must be"):
        swing_step_enclosure(robot, -1.0)
    with pytest.raises(ConfigError, match="substeps"):
        step_map(robot, np.zeros(2), 0.0, DT, substeps=0)


# --------------------------------------------------------------------------- closed form
def test_strip_window_of_a_near_double_integrator_is_bounded_tightly():
    """A horizontal strip -1.1 <= thetadot <= -0.9 in the box 0 <= theta <= 1.

    With negligible gravity the sampled states keep thetadot <= -0.9, so each step moves
    theta by at least 0.9 dt and the longest window is floor(1 / (0.9 dt)) = 111 steps
    (reached with thetadot = -0.9 held from theta = 1).  The grid bound must be at least
    that, and may exceed it by at most the one-cell drift per step of the abstraction.
    """
    robot = ClimbingRobot(gravity=1e-6, torque_limit=1.0)
    box = np.array([[0.0, -1.5], [1.0, -0.5]])
    exact = math.floor(1.0 / (0.9 * DT))
    assert exact == 111
    previous = None
    for n_theta in (250, 1000, 4000):
        res = viability_kernel(
            robot, box, DT, strip_cell_test((-1.1, -0.9)), swing_step_enclosure(robot, DT),
            resolution=(n_theta, 100), input_segments=2, max_steps=400,
        )
        d_theta = 1.0 / n_theta
        slack = math.floor((1.0 + 2 * d_theta) / (0.9 * DT - 1.01 * d_theta))
        assert exact <= res.bound_steps <= slack, (n_theta, res.bound_steps, slack)
        assert not res.capped
        if previous is not None:
            assert res.bound_steps <= previous
        previous = res.bound_steps
    assert previous <= 115


def test_images_over_too_many_columns_are_refused_before_they_are_stored():
    """A long step spreads one cell's image over many columns: the row ranges would take
    (cells x columns) integers; over the memory limit the key and the span are named."""
    from robustjump.core import limits
    from robustjump.errors import ResourceLimitError

    robot = ClimbingRobot(gravity=1e-6, torque_limit=1.0)
    box = np.array([[0.0, -1.5], [1.0, -0.5]])
    args = (robot, box, 0.2, strip_cell_test((-1.1, -0.9)), swing_step_enclosure(robot, 0.2))
    with limits.override(memory_mb=1.0):
        with pytest.raises(ResourceLimitError, match=r"my\.key \(one step's images span \d+"):
            viability_kernel(*args, resolution=(800, 100), input_segments=2, max_steps=5,
                             size_key="my.key")
        # the same grid with a short step spans a few columns and fits
        short = viability_kernel(robot, box, DT, strip_cell_test((-1.1, -0.9)),
                                 swing_step_enclosure(robot, DT), resolution=(100, 40),
                                 input_segments=2, max_steps=5)
    assert short.bound_steps >= 1


def test_an_invariant_kernel_is_reported_as_capped():
    # theta in [0, 1] with thetadot near 0: the torque limit 5 > g/L * m L^2 holds the bar
    robot = ClimbingRobot()
    res = viability_kernel(
        robot, np.array([[0.0, -0.5], [1.0, 0.5]]), DT, strip_cell_test((-0.2, 0.2)),
        swing_step_enclosure(robot, DT), resolution=(80, 80), max_steps=50,
    )
    assert res.fixed_point and res.capped
    assert res.bound_steps == 50


def test_an_empty_target_gives_a_zero_bound():
    robot = ClimbingRobot()
    res = viability_kernel(
        robot, np.array([[0.0, -0.5], [1.0, 0.5]]), DT, strip_cell_test((3.0, 4.0)),
        swing_step_enclosure(robot, DT), resolution=(40, 40),
    )
    assert res.bound_steps == 0 and res.kernel_sizes == (0,)


# --------------------------------------------------------------------------- soundness
def test_catch_time_bound_covers_every_catch_time(paper: Scenario):
    robot = ClimbingRobot.from_scenario(paper)
    rng = np.random.default_rng(2)
    centre = nominal_state(paper)
    x = centre + rng.uniform([-0.6, -1.5], [0.6, 1.5], size=(4000, 2))
    cd = catch_distance(robot, x[:, 0], x[:, 1])
    inside = cd.distance <= robot.catch_radius
    assert inside.sum() > 100
    h_th, h_om = 0.01, 0.02
    th, om = x[:, 0], x[:, 1]
    bound = catch_time_bound(robot, th - h_th, th + h_th, om - h_om, om + h_om)
    assert np.all(bound[inside] >= cd.time[inside])


def test_every_preimage_state_lies_in_a_kernel_cell(paper: Scenario, paper_bound):
    """V_0 over-approximates: random preimage states all fall into V_0 cells."""
    robot = ClimbingRobot.from_scenario(paper)
    res = paper_bound
    box = res.box
    rng = np.random.default_rng(3)
    x = rng.uniform(box[0], box[1], size=(60000, 2))
    inside = catch_distance(robot, x[:, 0], x[:, 1]).distance <= robot.catch_radius
    assert inside.sum() > 1000
    depth = res.depth_grid()
    i = np.minimum(((x[inside, 0] - box[0, 0]) / res.cell_size[0]).astype(int), depth.shape[0] - 1)
    j = np.minimum(((x[inside, 1] - box[0, 1]) / res.cell_size[1]).astype(int), depth.shape[1] - 1)
    assert np.all(depth[i, j] >= 0)
    # and the grid excludes most of the box (the test is not vacuous)
    assert (depth >= 0).mean() < 0.2


def test_random_controllers_never_beat_the_bound(paper: Scenario, paper_bound):
    """Lower bounds from random piecewise-constant torques stay below the grid bound."""
    robot = ClimbingRobot.from_scenario(paper)
    box = paper_bound.box
    rng = np.random.default_rng(4)
    starts = paper_bound.final_cells[rng.integers(0, len(paper_bound.final_cells), 300)]
    starts = np.concatenate([starts, rng.uniform(box[0], box[1], size=(300, 2))])
    best = 0
    for taus in (rng.uniform(-5, 5, size=(600, 1)) * np.ones((1, 60)),
                 rng.choice([-5.0, 5.0], size=(600, 60))):
        x = starts.copy()
        alive = np.ones(len(x), dtype=bool)
        for k in range(60):
            ok = catch_distance(robot, x[:, 0], x[:, 1]).distance <= robot.catch_radius
            ok &= np.all((x >= box[0]) & (x <= box[1]), axis=1)
            alive &= ok
            if not alive.any():
                break
            best = max(best, k)
            x = step_map(robot, x, taus[:, k], DT)
    assert best >= 10
    assert best <= paper_bound.bound_steps


def test_paper_bound_summary_and_json(paper: Scenario, paper_bound):
    res = paper_bound
    assert res.resolution == tuple(paper.nonconvex.grid_resolution)
    assert 20 <= res.bound_steps < 60
    assert not res.capped
    assert res.bound_s == pytest.approx(res.bound_steps * DT)
    assert res.continuous_bound_s == pytest.approx((res.bound_steps + 1) * DT)
    assert res.kernel_sizes[-1] == 0 and len(res.kernel_sizes) == res.bound_steps + 2
    assert np.all(np.diff(res.kernel_sizes) <= 0)
    assert np.allclose(res.box, neighbourhood_box(paper))
    back = ViabilityResult.from_dict(json.loads(json.dumps(res.to_dict())))
    assert back.bound_steps == res.bound_steps and back.resolution == res.resolution
    assert np.allclose(back.final_cells, res.final_cells)
    with pytest.raises(ConfigError, match="depth_grid needs"):
        back.depth_grid()
    assert res.timing["total"] < 20.0


def test_preimage_cell_test_is_conservative_at_cell_scale(paper: Scenario):
    """A cell whose centre is just outside the band but whose corner is inside is kept."""
    robot = ClimbingRobot.from_scenario(paper)
    th = 1.3
    om = np.linspace(-3.3, -2.8, 2001)
    d = catch_distance(robot, th, om).distance
    edge = om[np.argmax(d <= robot.catch_radius)]  # lowest rate inside at theta = 1.3
    h = 0.01
    centre = np.array([edge - 0.9 * h])  # centre outside, upper part of the cell inside
    assert catch_distance(robot, th, centre).distance[0] > robot.catch_radius
    lower = robot.margin_lower_bound(np.array([[th, centre[0]]]), np.array([[0.001, h]]))
    assert lower[0] <= 0.0


# --------------------------------------------------------------------------- bad input
def test_bad_arguments_are_rejected(paper: Scenario):
    robot = ClimbingRobot.from_scenario(paper)
    box = neighbourhood_box(paper)
    test = strip_cell_test((-1.0, 1.0))
    enc = swing_step_enclosure(robot, DT)
    with pytest.raises(DimensionError, match="box must have shape"):
        viability_kernel(robot, np.zeros(4), DT, test, enc)
    with pytest.raises(ConfigError, match="lower < upper"):
        viability_kernel(robot, box[::-1], DT, test, enc)
    with pytest.raises(ConfigError, match="resolution"):
        viability_kernel(robot, box, DT, test, enc, resolution=(10,))
    with pytest.raises(ConfigError, match="resolution entries"):
        viability_kernel(robot, box, DT, test, enc, resolution=(10, 1))
    with pytest.raises(ConfigError, match="input_segments"):
        viability_kernel(robot, box, DT, test, enc, input_segments=0)
    with pytest.raises(ConfigError, match=r"sqrt\(g/L\) \* dt < 2"):
        viability_kernel(
            ClimbingRobot(gravity=100.0), box, 0.5, test,
            swing_step_enclosure(ClimbingRobot(gravity=100.0), 0.5),
        )
    with pytest.raises(DimensionError, match="growth must have shape"):
        viability_kernel(robot, box, DT, test, StepEnclosure(np.eye(3)))
    with pytest.raises(ConfigError, match="non-negative"):
        StepEnclosure(-np.eye(2))


# --------------------------------------------------------------------------- other systems
class _DriftTwoInputs:
    """``x1' = 1``, ``x2' = u0 + u1 - 1.5`` with ``0 <= u <= 1``: only both inputs together
    can hold ``x2`` still, so the input sub-boxes of the image enclosure must span both."""

    state_dim = 2
    input_dim = 2
    input_lower = np.zeros(2)
    input_upper = np.ones(2)

    def dynamics(self, x, u):
        x, u = np.asarray(x, float), np.asarray(u, float)
        one, drift = np.broadcast_arrays(np.ones(x.shape[:-1]), u[..., 0] + u[..., 1] - 1.5)
        return np.stack([one, drift], axis=-1)


def test_two_inputs_hold_a_strip_for_the_whole_box():
    """The longest window is 100 steps (theta crosses the unit box at speed 1, dt = 0.01,
    with u = (0.75, 0.75) holding x2 in the strip); one input alone would leave the strip
    within 20 steps.  The grid bound must cover 100 and stay close to it."""
    system = _DriftTwoInputs()
    box = np.array([[0.0, -0.5], [1.0, 0.5]])
    res = viability_kernel(
        system, box, DT, strip_cell_test((-0.05, 0.05)), StepEnclosure(np.eye(2)),
        resolution=(1000, 100), input_segments=2, max_steps=300,
    )
    assert res.input_segments == 2
    assert 100 <= res.bound_steps <= 112
    assert not res.capped
    # a box target: the same answer as its strip within the box
    same = viability_kernel(
        system, box, DT, box_cell_test([-np.inf, -0.05], [np.inf, 0.05]),
        StepEnclosure(np.eye(2)), resolution=(1000, 100), input_segments=2, max_steps=300,
    )
    assert same.bound_steps == res.bound_steps


def test_the_grid_needs_two_states():
    class FourStates(_DriftTwoInputs):
        state_dim = 4

    with pytest.raises(DimensionError, match="2 states, got 4"):
        viability_kernel(
            FourStates(), np.array([[0.0, 0.0], [1.0, 1.0]]), DT, strip_cell_test((0, 1)),
            StepEnclosure(np.eye(2)),
        )


def test_paper_bound_is_33_steps(paper_bound):
    """The value of the embedded scenario (1200 x 1500 cells, 4 torque sub-ranges)."""
    assert paper_bound.bound_steps == 33


def test_margin_lower_bound_is_below_the_margin_on_every_cell_state(paper: Scenario):
    robot = ClimbingRobot.from_scenario(paper)
    rng = np.random.default_rng(6)
    centres = nominal_state(paper) + rng.uniform([-0.3, -0.6], [0.3, 0.6], size=(400, 2))
    half = np.array([0.004, 0.006])
    lower = robot.margin_lower_bound(centres, np.broadcast_to(half, centres.shape))
    assert (lower <= 0.0).any() and (lower > 0.0).any()
    corners = centres[:, None, :] + half * rng.uniform(-1.0, 1.0, size=(400, 30, 2))
    margin = robot.goal_margin(corners)
    assert np.all(lower[:, None] <= margin + 1e-12)


# --------------------------------------------------------------------------- periodic grids
class _Drift:
    """``x_a' = 4`` and ``x_b' = 0.5 + u`` with ``|u| <= 0.25`` (``a, b`` the two
    coordinates, in the order ``order``): ``x_b`` rises at 0.25 to 0.75 per second."""

    state_dim = 2
    input_dim = 1
    input_lower = np.array([-0.25])
    input_upper = np.array([0.25])

    def __init__(self, order=(0, 1)):
        self.order = order

    def dynamics(self, x, u):
        x, u = np.asarray(x, float), np.asarray(u, float)
        four, rise = np.broadcast_arrays(np.full(x.shape[:-1], 4.0), 0.5 + u[..., 0])
        out = [four, rise] if self.order == (0, 1) else [rise, four]
        return np.stack(out, axis=-1)

    def goal_margin(self, x):
        b = np.asarray(x, float)[..., self.order[1]]
        return np.maximum(-b, b - 0.25)


@pytest.mark.parametrize("axis", [0, 1])
def test_a_periodic_coordinate_lets_the_window_wrap(axis):
    """The strip 0 <= x_b <= 0.25 is held longest by the slowest rise, 0.25 / 0.25 = 1 s =
    100 steps; along x_a (speed 4) a non-periodic unit box ends every window after 25 steps,
    a periodic one (period 1) never does.  Checked along either grid axis (column and row
    wrapping).  The cells are a little narrower than a tenth (x_a) and a fifth (x_b) of a
    step, so the grid's drift adds at most a few steps."""
    order = (0, 1) if axis == 0 else (1, 0)
    system = _Drift(order)
    lo, hi = np.zeros(2), np.zeros(2)
    lo[order[0]], hi[order[0]] = 0.0, 1.0
    lo[order[1]], hi[order[1]] = -0.1, 0.35
    lower = np.full(2, -np.inf)
    upper = np.full(2, np.inf)
    lower[order[1]], upper[order[1]] = 0.0, 0.25
    res = [258, 258]
    res[order[1]] = 953
    periods = [None, None]
    periods[order[0]] = 1.0
    common = dict(resolution=tuple(res), input_segments=2, max_steps=300)
    plain = viability_kernel(system, np.stack([lo, hi]), DT, box_cell_test(lower, upper),
                             StepEnclosure(np.eye(2)), **common)
    wrapped = viability_kernel(system, np.stack([lo, hi]), DT, box_cell_test(lower, upper),
                               StepEnclosure(np.eye(2)), periodic=periods, **common)
    assert 25 <= plain.bound_steps <= 27
    assert 100 <= wrapped.bound_steps <= 107
    assert not wrapped.capped
    assert wrapped.periodic == tuple(periods)
    again = ViabilityResult.from_dict(json.loads(json.dumps(wrapped.to_dict())))
    assert again.periodic == tuple(periods)


def test_the_periodic_band_equals_the_middle_of_three_periods(paper: Scenario):
    """The periodic kernel on one period of theta equals the non-periodic kernel on three
    periods, restricted to the middle one (windows travel less than a period, so the outer
    faces do not limit the middle cells); the cells line up, up to rounding."""
    robot = ClimbingRobot.from_scenario(paper)
    enc = swing_step_enclosure(robot, DT)
    test = margin_cell_test(robot)
    n_th, n_w = 400, 400
    one = viability_kernel(robot, [[-math.pi, -10.0], [math.pi, 10.0]], DT, test, enc,
                           resolution=(n_th, n_w), periodic=(2 * math.pi, None))
    three = viability_kernel(robot, [[-3 * math.pi, -10.0], [3 * math.pi, 10.0]], DT, test,
                             enc, resolution=(3 * n_th, n_w))
    middle = three.depth_grid()[n_th : 2 * n_th]
    periodic = one.depth_grid()
    assert abs(one.bound_steps - three.bound_steps) <= 1
    assert one.bound_steps >= 40
    agree = np.mean(middle == periodic)
    assert agree > 0.999, agree
    # the periodic grid needs a box one period wide
    with pytest.raises(ConfigError, match="one period wide"):
        viability_kernel(robot, [[-3.0, -10.0], [3.0, 10.0]], DT, test, enc,
                         resolution=(10, 10), periodic=(2 * math.pi, None))
    with pytest.raises(ConfigError, match="one entry per state coordinate"):
        viability_kernel(robot, [[-math.pi, -10.0], [math.pi, 10.0]], DT, test, enc,
                         resolution=(10, 10), periodic=(2 * math.pi,))
    with pytest.raises(ConfigError, match="periodic"):
        viability_kernel(robot, [[-math.pi, -10.0], [math.pi, 10.0]], DT, test, enc,
                         resolution=(10, 10), periodic=(-1.0, None))


class _Crossing:
    """``x_1' = 1``, ``x_2' = u`` (``|u| <= 0.1``); the set is the strip ``|x_2| <= 0.05``
    without the thin cut ``0.5 < x_1 < 0.507``, narrower than one step (0.01)."""

    state_dim = 2
    input_dim = 1
    input_lower = np.array([-0.1])
    input_upper = np.array([0.1])

    def dynamics(self, x, u):
        x, u = np.asarray(x, float), np.asarray(u, float)
        one, v = np.broadcast_arrays(np.ones(x.shape[:-1]), u[..., 0])
        return np.stack([one, v], axis=-1)

    def goal_margin(self, x):
        x = np.asarray(x, float)
        strip = np.abs(x[..., 1]) - 0.05
        cut = np.minimum(x[..., 0] - 0.5, 0.507 - x[..., 0])
        return np.maximum(strip, cut)


def _crossing_test(centres, half):
    c, h = np.asarray(centres, float), np.asarray(half, float)
    strip = np.abs(c[:, 1]) - h[1] <= 0.05
    outside_cut = (c[:, 0] - h[0] <= 0.5) | (c[:, 0] + h[0] >= 0.507)
    return strip & outside_cut


def test_interior_instants_stop_windows_that_hop_over_a_cut():
    """Sampled states hop over the cut (a sampled window of 100 steps crosses the unit
    box), a continuous window cannot: it lasts at most 50 steps on either side.  With the
    image checked at three instants inside each step the grid sees the cut."""
    system = _Crossing()
    box = np.array([[0.0, -0.1], [1.0, 0.1]])
    common = dict(resolution=(1030, 50), input_segments=2, max_steps=300)
    hop = viability_kernel(system, box, DT, _crossing_test, StepEnclosure(np.eye(2)), **common)
    seen = viability_kernel(system, box, DT, _crossing_test, StepEnclosure(np.eye(2)),
                            interior=3, **common)
    assert 100 <= hop.bound_steps <= 103
    assert 50 <= seen.bound_steps <= 53
    # nothing changes without a cut
    strip = box_cell_test([-np.inf, -0.05], [np.inf, 0.05])
    assert viability_kernel(system, box, DT, strip, StepEnclosure(np.eye(2)), interior=3,
                            **common).bound_steps == hop.bound_steps
