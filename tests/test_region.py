"""Convex subset of the goal preimage: inscribed ellipsoid, IRIS, certification, choice."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from robustjump.climbing.preimage import catch_margin, nominal_state
from robustjump.climbing.robot import ClimbingRobot
from robustjump.climbing.scenario import Scenario
from robustjump.core.certify import certify_polytope
from robustjump.core.ellipsoid import Ellipsoid, max_volume_inscribed_ellipsoid
from robustjump.core.iris import iris, sample_obstacles, separating_hyperplanes
from robustjump.core.polytope import Polytope
from robustjump.core.subset import ConvexSubsetResult
from robustjump.core.subset import convex_subset as _convex_subset
from robustjump.core.subset import robust_window as _robust_window
from robustjump.core.subset import user_subset as _user_subset
from robustjump.errors import CertificationError, ConfigError, DimensionError, RegionError


def convex_subset(scenario, *, certify_all=False, certify_options=None, **region):
    """The convex subset of a scenario, with ``[region]`` values overridden."""
    settings = dataclasses.replace(scenario.region, **region) if region else scenario.region
    return _convex_subset(
        ClimbingRobot.from_scenario(scenario), nominal_state(scenario), settings.half_widths,
        settings, scenario.synthesis.dt, scenario.synthesis.max_steps,
        certify_all=certify_all, certify_options=certify_options,
    )


def user_subset(scenario, F, g):
    return _user_subset(ClimbingRobot.from_scenario(scenario), F, g, nominal_state(scenario),
                        scenario.synthesis.dt, scenario.synthesis.max_steps)


def robust_window(scenario, polytope, nominal):
    return _robust_window(ClimbingRobot.from_scenario(scenario), polytope, nominal,
                          scenario.synthesis.dt, scenario.synthesis.max_steps)


def _random_points_in(poly: Polytope, k: int, rng: np.random.Generator) -> np.ndarray:
    V = poly.vertices()
    lo, hi = V.min(axis=0), V.max(axis=0)
    pts = rng.uniform(lo, hi, size=(8 * k, 2))
    pts = pts[poly.contains(pts, tol=0.0)]
    return pts[:k]


# --------------------------------------------------------------------------- ellipsoid
def test_mvie_of_triangle_is_steiner_inellipse():
    # The maximum-volume ellipse in a triangle is its Steiner inellipse: centre at the
    # centroid, area pi / (3 sqrt 3) times the triangle's area.
    V = np.array([[0.0, 0.0], [3.0, 0.5], [1.0, 2.0]])
    tri = Polytope.from_vertices(V)
    res = max_volume_inscribed_ellipsoid(tri.F, tri.g, gap_tol=1e-10)
    assert res.status == "optimal"
    assert res.max_residual <= 0.0
    np.testing.assert_allclose(res.ellipsoid.d, V.mean(axis=0), atol=1e-6)
    expected = math.pi / (3.0 * math.sqrt(3.0)) * tri.area()
    assert res.ellipsoid.volume == pytest.approx(expected, rel=1e-7)


@pytest.mark.parametrize("n", [2, 3, 4])
def test_mvie_matches_cvxpy_with_clarabel(n):
    cp = pytest.importorskip("cvxpy")
    rng = np.random.default_rng(10 + n)
    F = np.vstack([rng.normal(size=(10, n)), np.eye(n), -np.eye(n)])
    g = np.concatenate([rng.uniform(0.3, 2.0, 10), np.full(2 * n, 2.5)])
    res = max_volume_inscribed_ellipsoid(F, g, gap_tol=1e-9)
    C = cp.Variable((n, n), PSD=True)
    d = cp.Variable(n)
    cons = [cp.norm(C @ F[i]) + F[i] @ d <= g[i] for i in range(g.size)]
    prob = cp.Problem(cp.Maximize(cp.log_det(C)), cons)
    prob.solve(solver="CLARABEL")
    assert res.log_det == pytest.approx(prob.value, abs=1e-6)
    assert res.gap_bound <= 1e-9
    # strictly inside every facet
    w = np.linalg.norm(F @ res.ellipsoid.C, axis=1)
    assert np.all(w + F @ res.ellipsoid.d < g)


def test_mvie_rejects_unusable_input():
    with pytest.raises(RegionError, match="unbounded|no interior"):
        max_volume_inscribed_ellipsoid(np.array([[1.0, 0.0], [0.0, 1.0]]), np.ones(2))
    box = Polytope.from_box([0.0, 0.0], [1.0, 1.0])
    with pytest.raises(RegionError, match="not strictly inside"):
        max_volume_inscribed_ellipsoid(box.F, box.g, start=Ellipsoid(np.eye(2), [0.5, 0.5]))
    with pytest.raises(DimensionError, match="len\\(g\\)"):
        max_volume_inscribed_ellipsoid(box.F, box.g[:3])


# --------------------------------------------------------------------------- IRIS
def test_iris_in_three_dimensions_excludes_every_obstacle():
    rng = np.random.default_rng(3)
    pts = rng.uniform(-2.0, 2.0, size=(6000, 3))
    obstacles = pts[np.linalg.norm(pts, axis=1) > 1.0]
    domain = Polytope.from_box(-2.0 * np.ones(3), 2.0 * np.ones(3))
    seed = np.array([0.2, -0.1, 0.0])
    res = iris(obstacles, domain, seed, max_iterations=6)
    P = res.polytope
    assert P.contains(seed, tol=0.0)
    # no obstacle strictly inside
    assert np.all(np.max(obstacles @ P.F.T - P.g, axis=1) >= -1e-12)
    # the polytope lies in the domain and the ellipsoid in the polytope
    ell = res.ellipsoid
    assert np.all(np.linalg.norm(P.F @ ell.C, axis=1) + P.F @ ell.d <= P.g + 1e-9)
    # obstacles are dense outside the unit ball, so the ellipsoid is nearly inside it and
    # IRIS grows it well beyond the seed ellipsoid
    u = np.random.default_rng(4).normal(size=(500, 3))
    u /= np.linalg.norm(u, axis=1)[:, None]
    assert np.all(np.linalg.norm(u @ ell.C.T + ell.d, axis=1) <= 1.3)
    assert res.log_dets[-1] > res.log_dets[0] + 1.0
    assert math.exp(res.log_dets[-1]) > 0.3


def test_iris_in_a_domain_below_the_tolerances_is_a_region_error():
    """A 1e-9 box about (1.3, -3): every row looks redundant; the error says so."""
    c = np.array([1.3, -3.0])
    domain = Polytope.from_box(c - 1e-9, c + 1e-9)
    obstacles = c + np.array([[2e-9, 0.0], [0.0, 2e-9]])
    with pytest.raises(RegionError, match="too few to be bounded"):
        iris(obstacles, domain, c, max_iterations=3)
    wide = Polytope.from_box(c - 1e-6, c + 1e-6)
    assert iris(c + np.array([[2e-6, 0.0]]), wide, c, max_iterations=3).polytope.contains(c)


def test_iris_keeps_required_point_and_separating_step_checks_input():
    obstacles = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])
    domain = Polytope.from_box([-2.0, -2.0], [2.0, 2.0])
    res = iris(obstacles, domain, [0.1, 0.1], contain=[0.0, 0.0], max_iterations=5)
    assert res.polytope.contains([0.0, 0.0], tol=0.0)
    assert np.all(np.max(obstacles @ res.polytope.F.T - res.polytope.g, axis=1) >= -1e-12)
    with pytest.raises(RegionError, match="inside the ellipsoid"):
        separating_hyperplanes(Ellipsoid(2.0 * np.eye(2), [0.0, 0.0]), obstacles)


def test_sample_obstacles_puts_level_set_points_on_the_obstacle_side():
    def margin(X):
        return 1.0 - np.linalg.norm(X, axis=1)  # free set: the unit disc

    s = sample_obstacles(margin, [-2.0, -2.0], [2.0, 2.0], (21, 21), level=0.1)
    r = np.linalg.norm(s.obstacles, axis=1)
    assert np.all(r > 0.9)
    near = r[r < 0.95]
    assert near.size >= 32 and np.all(near - 0.9 < 1e-6)  # refined onto the level set
    assert np.all(np.linalg.norm(s.free, axis=1) <= 0.9)


# --------------------------------------------------------------------------- certification
@pytest.fixture(scope="module")
def paper():
    return Scenario.paper()


@pytest.fixture(scope="module")
def nominal(paper):
    return np.asarray(nominal_state(paper), float)


def test_cell_lower_bound_never_exceeds_the_true_margin(paper, nominal):
    # The certificate's Lipschitz argument, checked against the exact catch distance at
    # random states of random cells around the nominal state.
    robot = ClimbingRobot.from_scenario(paper)
    rng = np.random.default_rng(7)
    k = 4000
    centres = nominal + rng.uniform(-1, 1, size=(k, 2)) * [0.5, 1.0]
    half = rng.uniform(0.0, 1.0, size=(k, 2)) * [0.02, 0.04]
    x = centres + rng.uniform(-1, 1, size=(k, 2)) * half
    upper, _ = robot.margin_upper_bound(centres, half)
    lower = -upper
    true = catch_margin(robot, x[:, 0], x[:, 1])
    used = lower >= 0.0
    assert used.sum() > 50
    assert np.all(true[used] >= lower[used] - 1e-9)


def test_certification_rejects_bad_polytope_and_accepts_shrunk_one(paper, nominal):
    robot = ClimbingRobot.from_scenario(paper)
    bad = Polytope.from_box(nominal - [0.1, 0.3], nominal + [0.1, 0.3])
    cert = certify_polytope(robot, bad)
    assert not cert.certified and cert.reason == "counterexample"
    worst = np.asarray(cert.worst_point)
    assert bad.contains(worst)
    assert cert.min_sampled_margin < 0
    assert catch_margin(robot, *worst) == pytest.approx(cert.min_sampled_margin, abs=1e-9)

    good = bad.scale(0.1, nominal)
    cert = certify_polytope(robot, good)
    assert cert.certified, cert.describe()
    assert 0.0 < cert.margin_lower_bound <= cert.min_sampled_margin
    pts = _random_points_in(good, 3000, np.random.default_rng(1))
    assert catch_margin(robot, pts[:, 0], pts[:, 1]).min() >= cert.margin_lower_bound - 1e-9
    assert json.loads(json.dumps(cert.to_dict()))["certified"] is True


def test_certification_input_errors(paper):
    robot = ClimbingRobot.from_scenario(paper)
    with pytest.raises(RegionError, match="unbounded"):
        certify_polytope(robot, Polytope(np.array([[1.0, 0.0]]), np.array([1.0])))
    with pytest.raises(DimensionError, match="2-D"):
        certify_polytope(robot, Polytope.from_box(np.zeros(3), np.ones(3)))


# --------------------------------------------------------------------------- convex subset
@pytest.fixture(scope="module")
def paper_subset(paper):
    return convex_subset(paper)


def _check_subset(scenario, res: ConvexSubsetResult):
    robot = ClimbingRobot.from_scenario(scenario)
    nominal = np.asarray(nominal_state(scenario), float)
    P = res.polytope
    assert res.source == "iris"
    assert P.contains(nominal, tol=0.0)
    assert res.certificate.certified
    assert res.certificate.margin_lower_bound > 0.0
    # inside the neighbourhood box
    lo, hi = np.asarray(res.box[0]), np.asarray(res.box[1])
    V = P.vertices()
    assert np.all(V >= lo - 1e-9) and np.all(V <= hi + 1e-9)
    # an independent check: random states of the subset are in the preimage
    pts = _random_points_in(P, 5000, np.random.default_rng(2))
    assert pts.shape[0] > 1000
    assert catch_margin(robot, pts[:, 0], pts[:, 1]).min() > 0.0
    # chosen for robustness: at least as long as the largest-area candidate (for a
    # "dominated" candidate the listed window is the uncertified upper bound)
    listed = [c for c in res.candidates if c["status"] in ("ok", "dominated")]
    assert len(listed) >= 2
    largest = max(listed, key=lambda c: c["raw_area"])
    assert res.window_steps >= largest["window_steps"]
    assert res.window_steps == max(c["window_steps"] for c in listed)
    assert res.candidates[res.chosen]["certified"]
    assert res.window_s == pytest.approx(res.window_steps * scenario.synthesis.dt)
    for c in res.candidates:
        assert {"name", "area", "window_steps", "window_s", "certified_margin"} <= set(c)
    steps, sol = robust_window(scenario, P, nominal)
    assert steps == res.window_steps and steps > 0
    assert np.all(P.F @ sol.states.T <= P.g[:, None] + 1e-9)


def test_paper_subset_is_certified_and_chosen_for_robustness(paper, paper_subset):
    _check_subset(paper, paper_subset)
    assert paper_subset.timings["total"] < 15.0


def test_pruned_choice_equals_certifying_every_candidate(paper, paper_subset):
    full = convex_subset(paper, certify_all=True)
    ok = [c for c in full.candidates if c["status"] == "ok"]
    assert len(ok) > 5 and all(c["certified"] for c in ok)
    assert full.chosen == paper_subset.chosen
    assert full.window_steps == paper_subset.window_steps
    assert max(ok, key=lambda c: c["area"])["window_steps"] <= full.window_steps
    np.testing.assert_array_equal(full.F, paper_subset.F)


def test_subset_result_round_trips_through_json(paper_subset):
    text = json.dumps(paper_subset.to_dict())
    back = ConvexSubsetResult.from_dict(json.loads(text))
    np.testing.assert_array_equal(back.F, paper_subset.F)
    np.testing.assert_array_equal(back.g, paper_subset.g)
    assert back.window_steps == paper_subset.window_steps
    assert back.certificate == paper_subset.certificate
    assert back.candidates[back.chosen]["name"] == paper_subset.candidates[paper_subset.chosen][
        "name"
    ]


@pytest.mark.parametrize(
    "changes",
    [{"jump": {"peg_offset": [2.5, -1.5]}}, {"robot": {"gravity": 1.8}}],
    ids=["peg-2.5,-1.5", "gravity-1.8"],
)
def test_other_scenarios_get_a_certified_subset(changes):
    scenario = Scenario.paper().replace(**changes)
    _check_subset(scenario, convex_subset(scenario))


def test_failing_candidates_are_shrunk_until_certified(paper):
    # obstacles exactly on the preimage boundary: IRIS polytopes then poke out between
    # the sampled points, so certification fails until the candidate is shrunk
    res = convex_subset(
        paper, obstacle_margin=0.0, metric_axes=["preimage"], stretches=[1.0, 10.0],
        seed_shifts=[0.0], max_iterations=[1, 2],
    )
    scales = [c["scale"] for c in res.candidates if c["status"] == "ok"]
    assert min(scales) < 1.0
    assert res.certificate.certified


def test_no_certifiable_candidate_is_an_error(paper):
    with pytest.raises(CertificationError, match=r"no convex-subset candidate passed .*"
                       r"not_certified"):
        convex_subset(paper, metric_axes=["preimage"], stretches=[3.0], seed_shifts=[0.0],
                      max_shrinks=0, certify_options={"max_evaluations": 10})


def test_nominal_too_close_to_the_preimage_edge_is_refused(paper):
    # the catch margin is at most the catch radius (0.1 m), so no state clears 0.15 m
    with pytest.raises(CertificationError, match="nominal state .* has catch margin"):
        convex_subset(paper, obstacle_margin=0.15)


# --------------------------------------------------------------------------- user subsets
def test_user_subset_from_config_is_certified(paper, nominal):
    box = Polytope.from_box(nominal - [0.02, 0.04], nominal + [0.02, 0.04])
    scenario = paper.replace(region={"F": box.F.tolist(), "g": box.g.tolist()})
    res = convex_subset(scenario)
    assert res.source == "user" and res.certificate.certified
    assert res.candidates[0]["name"] == "user"
    assert res.window_steps > 0


def test_user_subset_leaving_the_preimage_is_rejected_with_the_worst_point(paper, nominal):
    box = Polytope.from_box(nominal - [0.1, 0.3], nominal + [0.1, 0.3])
    with pytest.raises(CertificationError, match=r"leaves the goal preimage: at \(.*\) the catch"
                       r" margin is -"):
        user_subset(paper, box.F, box.g)


def test_user_subset_must_contain_the_nominal_state(paper, nominal):
    box = Polytope.from_box(nominal + [0.01, 0.0], nominal + [0.03, 0.05])
    with pytest.raises(CertificationError, match="does not contain the nominal state"):
        user_subset(paper, box.F, box.g)
    with pytest.raises(DimensionError, match="g must have 4 entries"):
        user_subset(paper, box.F, box.g[:3])


def test_region_config_is_validated():
    with pytest.raises(ConfigError, match="region.F has 1 rows but region.g has 0"):
        Scenario.paper().replace(region={"F": [[1.0, 0.0]]})
    with pytest.raises(ConfigError, match="region.half_widths must be > 0"):
        Scenario.paper().replace(region={"half_widths": [0.0, 1.0]})
    with pytest.raises(ConfigError, match="region.metric_axes"):
        Scenario.paper().replace(region={"metric_axes": ["sideways"]})
    with pytest.raises(ConfigError, match="region.shrink must be in"):
        Scenario.paper().replace(region={"shrink": 1.0})


# --------------------------------------------------------------------------- plot
def test_plot_subset_draws_subset_over_preimage(paper, paper_subset):
    import matplotlib.pyplot as plt

    from robustjump.plots.region import plot_subset
    from robustjump.views import subset_grid

    robot = ClimbingRobot.from_scenario(paper)
    fig, ax = plt.subplots()
    out = plot_subset(paper_subset, subset_grid(paper_subset, robot, 41), ax=ax)
    assert out["subset"] in ax.patches
    np.testing.assert_allclose(out["subset"].get_xy()[:-1], paper_subset.polytope.vertices())
    assert out["nominal"].get_xydata()[0] == pytest.approx(paper_subset.nominal)
    assert "preimage" in out and len(out["candidates"]) >= 1
    states = np.array([[1.3, -3.05], [1.29, -3.08]])
    out2 = plot_subset(paper_subset.polytope, subset_grid(paper_subset.polytope, robot, 31),
                       window_states=states, dt=0.01)
    assert "nominal" not in out2
    np.testing.assert_allclose(out2["window"].get_xydata(), states)
    assert "1 steps = 0.01 s" in out2["window"].get_label()
    plt.close("all")
