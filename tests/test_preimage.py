"""Goal preimage: exact catch distance, grids, centre curve, auto rate, nearest state."""

import math

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from robustjump import ClimbingRobot, ConfigError, DimensionError, Scenario, UnreachableError
from robustjump.climbing.preimage import (
    PreimageGrid,
    auto_thetadot0,
    available_engines,
    catch_distance,
    catch_margin,
    centre_curve,
    check_reachable,
    compute_preimage_grid,
    flight_end_time,
    in_preimage,
    nearest_preimage_state,
    nominal_state,
    solve_centre_point,
)

PAPER = ClimbingRobot()
ENGINES = available_engines()


def _distance_fn(robot, th, om, end):
    """Scalar distance of the catching end to the peg at time t (independent formula)."""
    h, g = robot.length / 2, robot.gravity
    s = 1.0 if end == 2 else -1.0
    px, py = robot.peg_offset

    def d(t):
        cx = h * math.cos(th) - h * om * t * math.sin(th)
        cy = h * math.sin(th) + h * om * t * math.cos(th) - 0.5 * g * t * t
        return math.hypot(cx + s * h * math.cos(th + om * t) - px,
                          cy + s * h * math.sin(th + om * t) - py)

    return d


def _brute_force(robot, th, om, end=2, samples=20001, refine=10):
    """Oracle: dense sampling of the flight, then bounded Brent on the best cells."""
    te = float(flight_end_time(robot, th, om))
    t = np.linspace(0.0, te, samples)
    p = robot.flight_end(th, om, t, end)
    dd = np.hypot(p[:, 0] - robot.peg_offset[0], p[:, 1] - robot.peg_offset[1])
    is_min = np.r_[True, dd[1:] <= dd[:-1]] & np.r_[dd[:-1] <= dd[1:], True]
    idx = np.flatnonzero(is_min)
    idx = idx[np.argsort(dd[idx])][:refine]
    f = _distance_fn(robot, th, om, end)
    best_d, best_t = float(dd.min()), float(t[dd.argmin()])
    for i in idx:
        a, b = t[max(i - 1, 0)], t[min(i + 1, samples - 1)]
        r = minimize_scalar(f, bounds=(a, b), method="bounded", options={"xatol": 1e-14})
        if r.fun < best_d:
            best_d, best_t = float(r.fun), float(r.x)
    return best_d, best_t, dd, t


def _local_minima_below(dd, t, limit, min_gap):
    is_min = np.r_[False, (dd[1:-1] < dd[:-2]) & (dd[1:-1] <= dd[2:]), False]
    i = np.flatnonzero(is_min & (dd < limit))
    if i.size < 2:
        return False
    return np.ptp(t[i]) > min_gap


# ---------------------------------------------------------------- exactness
def test_numba_engine_is_available():
    assert "numba" in ENGINES  # a runtime dependency: the fast path must be in use


@pytest.mark.parametrize("engine", ENGINES)
def test_matches_brute_force_on_random_states(engine):
    rng = np.random.default_rng(20240501)
    th = rng.uniform(-np.pi, np.pi, 40)
    om = rng.uniform(-12.0, 12.0, 40)
    cd = catch_distance(PAPER, th, om, engine=engine)
    for i in range(th.size):
        ref, _, _, _ = _brute_force(PAPER, th[i], om[i])
        assert abs(cd.distance[i] - ref) <= 1e-9, (th[i], om[i], cd.distance[i], ref)


_FLAT = """
import math, sys
import numpy as np
from robustjump import ClimbingRobot
from robustjump.climbing.preimage import catch_distance
rows = []
for end in (1, 2):
    for px in (-5.0, -2.0, 3.0):
        robot = ClimbingRobot(peg_offset=(px, 0.0), catch_end=end)
        th = np.array([-math.pi / 2, math.pi / 2, 0.0, math.pi])
        cd = catch_distance(robot, th, np.zeros(4), engine=sys.argv[1])
        rows.append([end, px, *cd.distance.tolist()])
print(rows)
"""


@pytest.mark.parametrize("engine", ENGINES)
def test_a_flat_distance_terminates(engine):
    # an end that starts at rest beside a level peg: the distance is flat to 1e-12 m near
    # t = 0, and a search that splits every cell it cannot prune never ends; run in a
    # subprocess so that a regression fails instead of hanging the suite
    import ast
    import subprocess
    import sys

    out = subprocess.run([sys.executable, "-c", _FLAT, engine], capture_output=True,
                         text=True, timeout=240, check=True)
    for end, px, *dist in ast.literal_eval(out.stdout.strip()):
        robot = ClimbingRobot(peg_offset=(px, 0.0), catch_end=end)
        for th, d in zip((-math.pi / 2, math.pi / 2, 0.0, math.pi), dist, strict=True):
            ref, _, _, _ = _brute_force(robot, th, 0.0, end)
            assert abs(d - ref) <= 1e-9, (end, px, th, d, ref)


@pytest.mark.parametrize("engine", ENGINES)
def test_time_returned_realises_the_distance(engine):
    rng = np.random.default_rng(7)
    th = rng.uniform(-np.pi, np.pi, 200)
    om = rng.uniform(-12.0, 12.0, 200)
    cd = catch_distance(PAPER, th, om, engine=engine)
    p = PAPER.flight_end(th, om, cd.time)
    d = np.hypot(p[:, 0] - 2.0, p[:, 1] + 2.0)
    np.testing.assert_allclose(d, cd.distance, atol=1e-12, rtol=0)
    te = flight_end_time(PAPER, th, om)
    assert np.all(cd.time >= 0.0) and np.all(cd.time <= te + 1e-12)


def _double_pass_states(robot, rng, limit=0.3, min_gap=0.05):
    """States whose catching end passes within ``limit`` of the peg at least twice.

    Candidates are points of the preimage's fast-spinning tails (from the centre curve,
    jittered); a coarse sampling of each flight keeps those with two separate passes.
    """
    curves = centre_curve(robot, (-np.pi, np.pi), (-12.0, 12.0), lines=16, samples=1201)
    pts = np.concatenate(curves)
    tail = (np.abs(pts[:, 1]) > 6.0) & ((np.abs(pts[:, 0]) < 0.3) | (np.abs(pts[:, 0]) > 2.8))
    pts = pts[tail]
    pts = pts[rng.integers(0, len(pts), 400)] + rng.normal(0.0, 1.0, (400, 2)) * [0.003, 0.02]
    te = flight_end_time(robot, pts[:, 0], pts[:, 1])
    t = te[:, None] * np.linspace(0.0, 1.0, 4001)[None, :]
    p = robot.flight_end(pts[:, :1], pts[:, 1:], t)
    dd = np.hypot(p[..., 0] - robot.peg_offset[0], p[..., 1] - robot.peg_offset[1])
    keep = [k for k in range(len(pts)) if _local_minima_below(dd[k], t[k], limit, min_gap)]
    return pts[keep]


@pytest.mark.parametrize("engine", ENGINES)
def test_flights_passing_near_the_peg_twice(engine):
    """Fast spins sweep the end past the peg several times; every pass is a local minimum."""
    states = _double_pass_states(PAPER, np.random.default_rng(3))
    assert len(states) >= 10  # the sample really exercises flights with two close passes
    got = catch_distance(PAPER, states[:25, 0], states[:25, 1], engine=engine).distance
    for (th, om), g in zip(states[:25], got, strict=True):
        ref, _, dd, t = _brute_force(PAPER, th, om)
        assert _local_minima_below(dd, t, 0.3, 0.05)
        assert abs(g - ref) <= 1e-9, (th, om, g, ref)


@pytest.mark.parametrize("engine", ENGINES)
def test_catch_end_1_matches_brute_force(engine):
    robot = ClimbingRobot(catch_end=1)
    rng = np.random.default_rng(11)
    th = rng.uniform(-np.pi, np.pi, 25)
    om = rng.uniform(-12.0, 12.0, 25)
    cd = catch_distance(robot, th, om, engine=engine)
    cd_arg = catch_distance(PAPER, th, om, end=1, engine=engine)
    np.testing.assert_array_equal(cd.distance, cd_arg.distance)
    for i in range(th.size):
        ref, _, _, _ = _brute_force(robot, th[i], om[i], end=1)
        assert abs(cd.distance[i] - ref) <= 1e-9
    # end 1 differs from end 2
    assert np.max(np.abs(cd.distance - catch_distance(PAPER, th, om).distance)) > 0.1


@pytest.mark.parametrize("engine", ENGINES)
def test_other_robot_and_peg_match_brute_force(engine):
    robot = ClimbingRobot(length=1.7, gravity=9.81, peg_offset=(-1.0, 0.5), catch_radius=0.05)
    rng = np.random.default_rng(5)
    th = rng.uniform(-np.pi, np.pi, 20)
    om = rng.uniform(-15.0, 15.0, 20)
    cd = catch_distance(robot, th, om, engine=engine)
    for i in range(th.size):
        ref, _, _, _ = _brute_force(robot, th[i], om[i])
        assert abs(cd.distance[i] - ref) <= 1e-9


@pytest.mark.parametrize("seed", range(4))
def test_random_robots_and_pegs_both_engines(seed):
    """Property: for any robot, peg and catching end both engines equal the oracle."""
    rng = np.random.default_rng(100 + seed)
    robot = ClimbingRobot(
        length=rng.uniform(0.3, 3.0), gravity=rng.uniform(0.5, 12.0),
        peg_offset=(rng.uniform(-3, 3), rng.uniform(-3, 3)),
        catch_radius=rng.uniform(0.01, 0.5), catch_end=int(rng.integers(1, 3)),
    )
    th = rng.uniform(-np.pi, np.pi, 12)
    om = rng.uniform(-20.0, 20.0, 12)
    got = {e: catch_distance(robot, th, om, engine=e).distance for e in ENGINES}
    for i in range(th.size):
        ref, _, _, _ = _brute_force(robot, th[i], om[i], end=robot.catch_end)
        for e in ENGINES:
            assert abs(got[e][i] - ref) <= 1e-9, (e, robot, th[i], om[i])


def test_flight_end_time_is_the_descending_crossing():
    th = np.array([1.3, -2.0, 0.3])
    om = np.array([-3.2, 5.0, 0.0])
    te = flight_end_time(PAPER, th, om)
    c = PAPER.flight_com(th, om, te)
    np.testing.assert_allclose(c[:, 1], -2.0 - 0.5 - 0.1, atol=1e-12)
    later = PAPER.flight_com(th, om, te + 1e-3)
    assert np.all(later[:, 1] < c[:, 1])


def test_broadcasting_threads_and_bad_input():
    th = np.linspace(-3, 3, 3)[:, None]
    om = np.linspace(-10, 10, 4)[None, :]
    cd = catch_distance(PAPER, th, om)
    assert cd.distance.shape == cd.time.shape == (3, 4)
    assert catch_distance(PAPER, 1.3, -3.0).distance.shape == ()
    big_t = np.random.default_rng(0).uniform(-3, 3, 20000)
    big_w = np.random.default_rng(1).uniform(-12, 12, 20000)
    one = catch_distance(PAPER, big_t, big_w, workers=1)
    two = catch_distance(PAPER, big_t, big_w, workers=2)
    np.testing.assert_array_equal(one.distance, two.distance)
    # the two engines agree to the refinement tolerance on a whole grid
    other = catch_distance(PAPER, big_t, big_w, engine="numpy")
    assert np.max(np.abs(other.distance - one.distance)) < 1e-10
    with pytest.raises(ConfigError, match="engine"):
        catch_distance(PAPER, 1.0, 1.0, engine="fast")
    with pytest.raises(ConfigError, match="finite"):
        catch_distance(PAPER, np.nan, 1.0)
    with pytest.raises(ConfigError, match="end must be 1 or 2"):
        catch_distance(PAPER, 1.0, 1.0, end=3)
    with pytest.raises(ConfigError, match="workers"):
        catch_distance(PAPER, 1.0, 1.0, workers=0)


def test_margin_and_membership():
    th = np.array([1.3, 1.3, 1.3, 1.3])
    om = np.array([-3.2, -3.1, -3.0, -2.9])
    np.testing.assert_array_equal(in_preimage(PAPER, th, om), [False, True, True, False])
    m = catch_margin(PAPER, th, om)
    np.testing.assert_allclose(m, 0.1 - catch_distance(PAPER, th, om).distance)


# ---------------------------------------------------------------- paper sanity values
def test_paper_sanity_values():
    # the "auto" rate at theta0 = 1.3 (hint -3.2) lies on the epsilon = 0 curve near -3.056
    w = auto_thetadot0(PAPER, 1.3, -3.2)
    assert w == pytest.approx(-3.056, abs=1e-3)
    assert float(catch_distance(PAPER, 1.3, w).distance) < 1e-9
    # the paper's printed nominal (1.3, -3.2) misses: minimum distance about 0.149 m
    assert float(catch_distance(PAPER, 1.3, -3.2).distance) == pytest.approx(0.149, abs=1e-3)
    # the band at theta0 = 1.3 spans roughly [-3.15, -2.96]
    om = np.linspace(-3.4, -2.7, 1401)
    inside = om[in_preimage(PAPER, np.full_like(om, 1.3), om)]
    assert inside.min() == pytest.approx(-3.15, abs=0.02)
    assert inside.max() == pytest.approx(-2.96, abs=0.02)
    assert nominal_state(Scenario.paper()) == pytest.approx([1.3, w], abs=1e-12)


def test_solve_centre_point_is_on_the_peg():
    cd = catch_distance(PAPER, 1.3, -3.0)
    cp = solve_centre_point(PAPER, 1.3, -3.0, float(cd.time))
    assert cp is not None and cp.residual <= 1e-12 and cp.theta0 == 1.3
    p = PAPER.flight_end(cp.theta0, cp.thetadot0, cp.time)
    assert math.hypot(p[0] - 2.0, p[1] + 2.0) <= 1e-12
    cp2 = solve_centre_point(PAPER, 1.32, -3.0558, float(cd.time), free="theta0")
    assert cp2 is not None and cp2.thetadot0 == -3.0558 and cp2.residual <= 1e-12
    with pytest.raises(ConfigError, match="free"):
        solve_centre_point(PAPER, 1.3, -3.0, 1.0, free="t")


def test_centre_curve_vertices_catch_exactly():
    curves = centre_curve(PAPER, (1.0, 1.6), (-4.0, -2.5), lines=6, samples=601)
    assert curves
    pts = np.concatenate(curves)
    assert np.max(catch_distance(PAPER, pts[:, 0], pts[:, 1]).distance) < 1e-8
    # it passes through the nominal state of the paper scenario
    nom = np.array([1.3, auto_thetadot0(PAPER, 1.3, -3.2)])
    gap = np.min(np.hypot((pts[:, 0] - nom[0]) / 0.6, (pts[:, 1] - nom[1]) / 1.5))
    assert gap < 5e-3


# ---------------------------------------------------------------- nearest state, reachability
def test_nearest_preimage_state_from_the_printed_nominal():
    x = np.array([1.3, -3.2])
    y = nearest_preimage_state(PAPER, x, (-np.pi, np.pi), (-12.0, 12.0))
    d = float(catch_distance(PAPER, *y).distance)
    assert d <= 0.1 + 1e-12
    assert d == pytest.approx(0.1, abs=1e-6)  # on the boundary
    r = np.hypot(*(y - x))
    # no state of a fine local grid that is in the preimage is closer than the answer
    g = compute_preimage_grid(PAPER, (x[0] - r, x[0] + r), (x[1] - r, x[1] + r), (201, 201))
    i, j = np.nonzero(g.inside)
    closest = np.min(np.hypot(g.theta0[i] - x[0], g.thetadot0[j] - x[1]))
    assert r <= closest + 1e-6
    assert nearest_preimage_state(PAPER, y, (-np.pi, np.pi), (-12, 12)) == pytest.approx(y)
    with pytest.raises(DimensionError, match="x must have shape"):
        nearest_preimage_state(PAPER, [1.0, 2.0, 3.0], (-1, 1), (-1, 1))
    with pytest.raises(ConfigError, match="scale"):
        nearest_preimage_state(PAPER, x, (-1, 1), (-1, 1), scale=(0.0, 1.0))


def test_nominal_outside_preimage_names_the_nearest_state():
    sc = Scenario.paper().replace(nominal={"thetadot0": -3.2})
    with pytest.raises(UnreachableError, match=r"outside the goal preimage") as exc:
        nominal_state(sc)
    msg = str(exc.value)
    assert "catch distance is 0.149" in msg
    assert "nearest preimage state is (theta0, thetadot0) = (1.27" in msg


def test_unreachable_peg_is_a_clear_error():
    far = ClimbingRobot(peg_offset=(0.0, 30.0))
    with pytest.raises(UnreachableError, match=r"cannot be reached.*closest approach"):
        check_reachable(far, (-np.pi, np.pi), (-12.0, 12.0), resolution=60)
    with pytest.raises(UnreachableError, match="no detach rate"):
        auto_thetadot0(far, 1.3, -3.2)
    sc = Scenario.paper().replace(jump={"peg_offset": [0.0, 30.0]})
    with pytest.raises(UnreachableError, match="nominal.thetadot0"):
        nominal_state(sc)
    assert check_reachable(PAPER, (-np.pi, np.pi), (-12.0, 12.0), resolution=60).residual < 1e-12


# ---------------------------------------------------------------- grids
def test_grid_round_trips(tmp_path):
    g = compute_preimage_grid(PAPER, (1.0, 1.6), (-4.0, -2.0), (7, 5))
    assert g.distance.shape == g.catch_time.shape == g.inside.shape == (7, 5)
    np.testing.assert_array_equal(g.inside, g.distance <= 0.1)
    np.testing.assert_allclose(
        g.distance[3, 2], catch_distance(PAPER, g.theta0[3], g.thetadot0[2]).distance
    )
    g.save(tmp_path / "g.npz")
    h = PreimageGrid.load(tmp_path / "g.npz")
    for k in ("theta0", "thetadot0", "distance", "catch_time", "inside"):
        np.testing.assert_array_equal(getattr(g, k), getattr(h, k))
    assert h.catch_radius == 0.1
    k = PreimageGrid.from_dict(g.to_dict())
    np.testing.assert_array_equal(k.distance, g.distance)
    seen = []
    compute_preimage_grid(PAPER, (0, 1), (0, 1), 10, progress=seen.append)
    assert sum(seen) == 100
    with pytest.raises(ConfigError, match="resolution"):
        compute_preimage_grid(PAPER, (0, 1), (0, 1), (1, 5))
    with pytest.raises(ConfigError, match="theta0_range"):
        compute_preimage_grid(PAPER, (1, 0), (0, 1), 5)
    with pytest.raises(DimensionError, match="distance must have shape"):
        PreimageGrid(np.zeros(2), np.zeros(3), np.zeros((3, 2)), np.zeros((2, 3)),
                     np.zeros((2, 3), bool), 0.1)
    with pytest.raises(ConfigError, match="cannot read preimage grid"):
        PreimageGrid.load(tmp_path / "missing.npz")


def test_plots_return_what_they_drew():
    import matplotlib.pyplot as plt

    from robustjump.plots.preimage import plot_preimage
    from robustjump.views import box_grid, centred_box

    fig, ax = plt.subplots()
    zoom = box_grid(PAPER, centred_box((1.3, -3.05), (0.2, 0.5)), resolution=41)
    drawn = plot_preimage(zoom, ax=ax, nominal=(1.3, -3.05))
    assert drawn["ax"] is ax and drawn["fill"] is not None and drawn["nominal"] is not None
    assert drawn["grid"].distance.shape == (41, 41)
    curves = [np.array([[1.2, -3.0], [1.3, -3.05]])]
    drawn2 = plot_preimage(drawn["grid"], curves=curves)
    assert len(drawn2["curves"].get_segments()) == 1
    plt.close("all")


def test_compiled_kernel_is_cached_on_disk():
    # a second process loads the kernel from numba's disk cache and compiles nothing
    pytest.importorskip("numba")
    import os
    import subprocess
    import sys
    from pathlib import Path

    import robustjump

    code = ("from robustjump.climbing.robot import ClimbingRobot\n"
            "from robustjump.climbing.catch import catch_distance\n"
            "catch_distance(ClimbingRobot(), 1.3, -3.0, engine='numba')\n")
    src = str(Path(robustjump.__file__).resolve().parents[1])
    env = {**os.environ, "NUMBA_DEBUG_CACHE": "1",
           "PYTHONPATH": os.pathsep.join([src, os.environ.get("PYTHONPATH", "")])}
    logs = []
    for _ in range(2):
        run = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                             text=True, timeout=300, check=True)
        logs.append(run.stdout + run.stderr)
    assert "catch_many" in logs[1] and "data loaded" in logs[1]
    assert "data saved" not in logs[1]
