"""Monte-Carlo validation of plans (robustjump.core.validation) and `robustjump validate`."""

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq
from scipy.special import betaincinv, ndtri
from scipy.stats import binomtest

from robustjump import ClimbingRobot, ConfigError, DimensionError, Scenario
from robustjump.cli import main
from robustjump.climbing.plans import load_plans, load_summary_plans
from robustjump.climbing.preimage import catch_distance
from robustjump.climbing.scenario import ValidateParams
from robustjump.core.integrate import advance
from robustjump.core.montecarlo import (
    NoiseModel,
    SampleBatch,
    nominal_states,
    transition_states,
)
from robustjump.core.plan import Plan
from robustjump.core.stats import binomial_ci
from robustjump.core.validation import ValidationSettings, validate_plan, validate_plans

NOMINAL = np.array([1.3, -3.06])  # inside the paper's goal preimage (checked below)


def flight_check(robot, th, om):
    """A transition succeeds where the goal margin is <= 0."""
    return robot.goal_margin(np.stack(np.broadcast_arrays(th, om), axis=-1)) <= 0.0


def _plan(robot, name, dt, start, torque, window_start_index, window_steps):
    return Plan.from_inputs(robot, start, np.asarray(torque, float), dt, window_start_index,
                            window_steps, label=name)


# ----------------------------------------------------------------------------- statistics
def _wilson(k, n, confidence):
    """Wilson score interval without continuity correction (Newcombe 1998), by hand."""
    z = float(ndtri(0.5 + 0.5 * confidence))
    p = k / n
    denom = 2.0 * (n + z * z)
    center = (2.0 * n * p + z * z) / denom
    delta = z / denom * math.sqrt(4.0 * n * p * (1.0 - p) + z * z)
    return (0.0 if k == 0 else center - delta), (1.0 if k == n else center + delta)


def _clopper_pearson(k, n, confidence):
    """Exact interval from the quantiles of the beta distribution."""
    alpha = 0.5 * (1.0 - confidence)
    lo = 0.0 if k == 0 else float(betaincinv(k, n - k + 1, alpha))
    hi = 1.0 if k == n else float(betaincinv(k + 1, n - k, 1.0 - alpha))
    return lo, hi


@pytest.mark.parametrize("n", [1, 7, 100, 10000])
@pytest.mark.parametrize("confidence", [0.9, 0.95, 0.99])
def test_confidence_intervals_match_an_independent_computation(n, confidence):
    for k in sorted({0, 1, n // 3, n // 2, n - 1, n}):
        if not 0 <= k <= n:
            continue
        for method, oracle in (("wilson", _wilson), ("clopper-pearson", _clopper_pearson)):
            ref_lo, ref_hi = oracle(k, n, confidence)
            lo, hi = binomial_ci(k, n, confidence, method)
            assert lo == pytest.approx(ref_lo, abs=1e-12), (k, n, method)
            assert hi == pytest.approx(ref_hi, abs=1e-12), (k, n, method)


@pytest.mark.parametrize("n", [1, 7, 100, 10000])
@pytest.mark.parametrize("confidence", [0.9, 0.95, 0.99])
def test_confidence_intervals_match_scipy(n, confidence):
    for k in sorted({0, 1, n // 3, n // 2, n - 1, n}):
        if not 0 <= k <= n:
            continue
        res = binomtest(k, n)
        for method, ref_method in (("wilson", "wilson"), ("clopper-pearson", "exact")):
            ref = res.proportion_ci(confidence_level=confidence, method=ref_method)
            lo, hi = binomial_ci(k, n, confidence, method)
            assert lo == pytest.approx(ref.low, abs=1e-12), (k, n, method)
            assert hi == pytest.approx(ref.high, abs=1e-12), (k, n, method)
            assert lo <= k / n <= hi


def test_confidence_interval_bad_input():
    with pytest.raises(ConfigError, match="successes <= samples"):
        binomial_ci(5, 4)
    with pytest.raises(ConfigError, match="confidence"):
        binomial_ci(1, 4, confidence=1.0)
    with pytest.raises(ConfigError, match="ci method"):
        binomial_ci(1, 4, method="wald")


# ----------------------------------------------------------------------------- integration
def _reference_swing(robot, x0, torque, dt, t_end):
    """Adaptive high-accuracy integration of the swing, restarted at every torque step."""
    x = np.asarray(x0, float)
    t = 0.0
    k = 0
    while t < t_end - 1e-15:
        h = min(dt, t_end - t)
        tau = torque[min(k, len(torque) - 1)]
        sol = solve_ivp(lambda _t, s, tau=tau: robot.swing_rhs(s, tau), (0.0, h), x,
                        method="DOP853", rtol=1e-12, atol=1e-12)
        x = sol.y[:, -1]
        t += h
        k += 1
    return x


def test_batched_rk4_matches_adaptive_integration():
    robot = ClimbingRobot()
    rng = np.random.default_rng(1)
    plan = _plan(robot, "p", 0.01, (-np.pi / 2, 0.0), rng.uniform(-5, 5, 150), 0, 0)
    X = nominal_states(robot, plan, 150, substeps=2)
    ref = _reference_swing(robot, plan.start, plan.torque[:, 0], plan.dt, 1.5)
    assert np.max(np.abs(X[-1] - ref)) < 1e-7
    # a partial step of a batch, per-sample step length
    x = rng.uniform([-2, -4], [2, 4], (5, 2))
    tau = rng.uniform(-5, 5, 5)
    h = rng.uniform(0, 0.01, 5)
    out = advance(robot, x, tau[:, None], h, substeps=2)
    for i in range(5):
        sol = solve_ivp(lambda _t, s, i=i: robot.swing_rhs(s, tau[i]), (0, h[i]), x[i],
                        method="DOP853", rtol=1e-13, atol=1e-13)
        assert np.max(np.abs(out[i] - sol.y[:, -1])) < 1e-10


def test_detach_states_interpolate_between_steps_and_hold_the_last_torque():
    robot = ClimbingRobot()
    plan = _plan(robot, "p", 0.01, (-1.0, 2.0), (1.0, -2.0, 3.0), 0, 0)
    assert plan.torque_sequence(5)[:, 0].tolist() == [1.0, -2.0, 3.0, 3.0, 3.0]
    X = nominal_states(robot, plan, 6)
    tau = plan.torque_sequence(6)
    b = SampleBatch(0.01, 0, X[:, None], tau[:, None], tau[:, None], 3.0, 0.0)
    t = np.array([0.0, 0.005, 0.0237, 0.0561, 0.06])
    got = transition_states(robot, b, t)
    for ti, xi in zip(t, got, strict=True):
        np.testing.assert_allclose(
            xi, _reference_swing(robot, plan.start, plan.torque[:, 0], 0.01, ti), atol=1e-9)
    with pytest.raises(DimensionError, match="times must lie in"):
        transition_states(robot, b, np.array([0.07]))


# ----------------------------------------------------------------------------- plans
def _plan_through(robot, x_mid, lead=0.5, tau=1.0, dt=0.01, after=20, name="p"):
    """A plan under constant torque whose window's middle (at t = lead) is ``x_mid``."""
    sol = solve_ivp(lambda _t, s: robot.swing_rhs(s, tau), (0.0, -lead), x_mid,
                    method="DOP853", rtol=1e-12, atol=1e-12)
    steps = int(round(lead / dt))
    return _plan(robot, name, dt, sol.y[:, -1], [tau] * (steps + after), steps - 4, 8)


def _summary(tmp_path, plans, scenario=None):
    scenario = Scenario.paper() if scenario is None else scenario
    entries = {p.label: p.compact_dict() for p in plans}
    path = Path(tmp_path) / "summary.json"
    path.write_text(json.dumps({"scenario": scenario.to_dict(), "trajectories": entries}))
    return path


def test_plan_validation_and_loading(tmp_path):
    two = [(0.0, 0.0), (0.0, 0.0)]
    with pytest.raises(ConfigError, match="dt must be"):
        Plan(0.0, (0, 0), (1.0,), two, 0, 0, "x")
    with pytest.raises(ConfigError, match="window_steps"):
        Plan(0.01, (0, 0), (1.0,), two, 0, -1, "x")
    with pytest.raises(DimensionError, match="torque must be"):
        Plan(0.01, (0, 0), np.zeros((0, 1)), two[:1], 0, 0, "x")
    (tmp_path / "lacks").mkdir()
    (tmp_path / "lacks" / "summary.json").write_text(json.dumps({"trajectories": {"x": {
        "dt": 0.01, "start": [0, 0], "window_start_index": 0, "window_steps": 0}}}))
    with pytest.raises(ConfigError, match=r"trajectories.x lacks torque"):
        load_plans(tmp_path / "lacks")
    with pytest.raises(ConfigError, match="cannot read plans file"):
        load_summary_plans(tmp_path / "nothing.json")
    (tmp_path / "bad.json").write_text("{")
    with pytest.raises(ConfigError, match="not valid JSON"):
        load_summary_plans(tmp_path / "bad.json")
    with pytest.raises(ConfigError, match="not valid JSON"):
        load_plans(tmp_path / "bad.json")
    robot = ClimbingRobot.from_scenario(Scenario.paper())
    p = _plan_through(robot, NOMINAL)
    path = _summary(tmp_path, [p])
    ps = load_plans(tmp_path)
    assert ps.plans == (p,) and ps.scenario == Scenario.paper() and ps.source == str(path)
    assert p.detach_time == pytest.approx(0.5)


# ----------------------------------------------------------------------------- physics
def test_zero_jitter_catches_iff_the_window_middle_is_in_the_preimage():
    robot = ClimbingRobot.from_scenario(Scenario.paper())
    outside = NOMINAL + [0.0, 0.3]
    assert catch_distance(robot, *NOMINAL).distance < robot.catch_radius
    assert catch_distance(robot, *outside).distance > robot.catch_radius
    s = ValidationSettings(samples=500, jitter=(0.0,), controller_rates=(1000.0,),
                           torque_noise_levels=(0.0,), measurement_noise_scales=(0.0,))
    for x_mid, expected in ((NOMINAL, 1.0), (outside, 0.0)):
        v = validate_plan(robot, _plan_through(robot, x_mid), s)
        assert v.noise_free[0].rate == expected
        assert v.noise_free[0].samples == 500


def _band_check(lo, hi):
    """Stand-in success check: success when theta0 lies in [lo, hi]."""
    def check(x):
        return (x[:, 0] >= lo) & (x[:, 0] <= hi)
    return check


def test_jitter_success_matches_the_exact_fraction_of_time_in_a_set():
    """With a set {theta in [lo, hi]} the success rate is the fraction of [t_c - J, t_c + J]
    that the continuous swing spends in it, computed here by root finding on solve_ivp."""
    robot = ClimbingRobot()
    plan = _plan(robot, "swing", 0.01, (-np.pi / 2, 0.0), [2.0] * 150, 80, 20)  # t_c = 0.9 s
    sol = solve_ivp(lambda _t, s: robot.swing_rhs(s, 2.0), (0, 1.5), plan.start,
                    method="DOP853", rtol=1e-12, atol=1e-12, dense_output=True)
    th = lambda t: sol.sol(t)[0]  # noqa: E731 - increasing on [0.5, 1.3]
    t_lo, t_hi = 0.83, 1.01
    check = _band_check(th(t_lo), th(t_hi))
    s = ValidationSettings(samples=20000, jitter=(0.05, 0.1, 0.2), controller_rates=(5.0,),
                           torque_noise_levels=(0.0,), measurement_noise_scales=(0.0,))
    v = validate_plan(robot, plan, s, check=check)
    for J, est in zip(v.jitter, v.noise_free, strict=True):
        a, b = 0.9 - J, 0.9 + J
        expected = max(0.0, min(b, t_hi) - max(a, t_lo)) / (b - a)
        lo, hi = est.ci_low, est.ci_high
        widen = 0.5 * (hi - lo)  # a 95 % interval misses 5 % of the time: allow twice it
        assert lo - widen <= expected <= hi + widen, (J, est.rate, expected)
    assert v.rate_estimates[0].rate == pytest.approx(v.noise_free[1].rate, abs=0.03)
    # the band's edge, found by root finding, agrees with the check
    assert brentq(lambda t: th(t) - th(t_lo), 0.5, 1.3) == pytest.approx(t_lo)


def test_window_alone_plans_are_evaluated_only_where_they_are_defined():
    robot = ClimbingRobot()
    plan = _plan(robot, "alone", 0.01, (-np.pi / 2, 0.0), [2.0] * 20, 0, 10)  # t_c = 0.05
    s = ValidationSettings(samples=50, jitter=(0.0, 0.04, 0.05, 0.1),
                           controller_rates=(5.0, 10.0, 50.0), noise_jitter=0.2,
                           torque_noise_levels=(0.0,), measurement_noise_scales=(0.0,))
    v = validate_plan(robot, plan, s, check=_band_check(-10, 10))
    assert v.jitter == (0.0, 0.04, 0.05)
    assert v.rates == (10.0, 50.0)
    assert v.noise_jitter == pytest.approx(0.05)
    assert all(e.rate == 1.0 for e in v.noise_free)


# ----------------------------------------------------------------------------- reports
def _small_settings(**kw):
    base = dict(samples=300, seed=3, jitter=(0.0, 0.05, 0.1), controller_rates=(10.0,),
                torque_noise_levels=(0.0, 0.5), measurement_noise_scales=(0.0, 2.0),
                torque_noise=0.3, initial_error=(0.01, 0.05), measurement_noise=(0.002, 0.01))
    base.update(kw)
    return ValidationSettings(**base)


def test_report_is_deterministic_and_follows_the_schema():
    sc = Scenario.paper()
    robot = ClimbingRobot.from_scenario(sc)
    plans = [_plan_through(robot, NOMINAL, name="a"), _plan_through(robot, NOMINAL, tau=-1.0,
                                                                   name="b")]
    s = _small_settings()
    d1 = validate_plans(robot, plans, s).summary()
    d2 = validate_plans(robot, plans, s).summary()
    assert json.dumps(d1, sort_keys=True) == json.dumps(d2, sort_keys=True)
    d3 = validate_plans(robot, plans, _small_settings(seed=4)).summary()
    assert json.dumps(d1, sort_keys=True) != json.dumps(d3, sort_keys=True)
    # a plan's numbers do not depend on which other plans are validated with it
    d4 = validate_plans(robot, plans[1:], s).summary()
    assert d4["plans"]["b"] == d1["plans"]["b"]

    for name in ("a", "b"):
        p = d1["plans"][name]
        n = len(p["jitter"])
        assert p["samples"] == 300
        assert p["jitter"] == [0.0, 0.04, 0.05, 0.1]  # 0.04: half the window, added
        assert p["half_window"] == pytest.approx(0.04)
        for key in ("success_rate", "ci_low", "ci_high"):
            assert len(p[key]) == n and all(0.0 <= v <= 1.0 for v in p[key])
        assert all(lo <= r <= hi for lo, r, hi in zip(p["ci_low"], p["success_rate"],
                                                      p["ci_high"], strict=True))
        assert p["controller_rate"]["jitter"] == [0.05]
        for loop in ("open_loop", "closed_loop"):
            assert len(p["noisy_jitter"][loop]["success_rate"]) == n
            assert len(p["torque_noise"][loop]["success_rate"]) == 2
        assert len(p["measurement_noise"]["closed_loop"]["success_rate"]) == 2
        assert p["tracking"]["closed_loop_max_abs_command"] <= robot.torque_limit
        # feedback shrinks the tracking error at the detach instant
        assert np.all(np.array(p["tracking"]["closed_loop_rms"])
                      < np.array(p["tracking"]["open_loop_rms"]))
    assert d1["settings"]["seed"] == 3
    json.dumps(d1, allow_nan=False)


def _sampled_distance(robot, th, om, t_max=10.0, step=2e-4):
    """Independent oracle: the catching end's distance to peg B on a dense time grid."""
    t = np.arange(0.0, t_max, step)
    out = np.empty(th.size)
    for i in range(th.size):
        p = robot.flight_end(th[i], om[i], t)
        out[i] = np.min(np.hypot(p[:, 0] - robot.peg_offset[0], p[:, 1] - robot.peg_offset[1]))
    return out


@pytest.mark.parametrize("robot", [
    ClimbingRobot.from_scenario(Scenario.paper()),
    ClimbingRobot(gravity=9.81, peg_offset=(1.0, 0.5), catch_end=1, catch_radius=0.15),
])
def test_flight_check_agrees_with_dense_sampling_of_the_flight(robot):
    """Sampling every 2e-4 s over 10 s overestimates the minimum by at most speed * 1e-4 s,
    below 3e-3 m here (end speed < 30 m/s): states farther than 5e-3 m from the boundary
    must be classified the same way (every catch of these states happens within 10 s)."""
    rng = np.random.default_rng(0)
    th = np.concatenate([NOMINAL[0] + rng.uniform(-0.3, 0.3, 150), rng.uniform(-np.pi, np.pi, 150)])
    om = np.concatenate([NOMINAL[1] + rng.uniform(-0.5, 0.5, 150), rng.uniform(-12, 12, 150)])
    ok = flight_check(robot, th, om)
    d = _sampled_distance(robot, th, om)
    clear = np.abs(d - robot.catch_radius) > 5e-3
    assert clear.sum() > 250 and 0 < ok.sum() < ok.size
    np.testing.assert_array_equal(ok[clear], d[clear] <= robot.catch_radius)
    assert flight_check(robot, th.reshape(2, -1), om.reshape(2, -1)).shape == (2, 150)


# ----------------------------------------------------------------------------- CLI
def test_cli_missing_plans_dir_is_one_line_and_status_2(tmp_path, capsys):
    assert main(["validate", "--plans", str(tmp_path / "none")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--plans" in err[0] and "does not exist" in err[0]
    assert main(["validate", "--plans", str(tmp_path)]) == 2  # folder without summary.json
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "summary.json" in err[0]
    assert main(["validate", "--plans", str(tmp_path), "--samples", "0"]) == 2
    assert "--samples" in capsys.readouterr().err


def test_cli_writes_identical_files_for_the_same_seed(tmp_path, capsys):
    robot = ClimbingRobot.from_scenario(Scenario.paper())
    sc = Scenario.paper().replace(validate={
        "jitter": [0.0, 0.1], "controller_rates": [10.0], "torque_noise_levels": [0.2],
        "measurement_noise_scales": [1.0]})
    plans_dir = tmp_path / "plans"
    plans_dir.mkdir()
    _summary(plans_dir, [_plan_through(robot, NOMINAL, name="arbitrary")], sc)
    outs = []
    for out in ("o1", "o2"):
        code = main(["validate", "--plans", str(plans_dir), "--out", str(tmp_path / out),
                     "--samples", "200", "--seed", "5"])
        assert code == 0
        outs.append((tmp_path / out / "validation.json").read_bytes())
        assert (tmp_path / out / "fig10_success_vs_jitter.png").stat().st_size > 10000
    assert outs[0] == outs[1]
    data = json.loads(outs[0])
    assert data["settings"]["samples"] == 200 and data["settings"]["seed"] == 5
    assert data["plans"]["arbitrary"]["jitter"] == [0.0, 0.04, 0.1]
    assert "validated 1 plans" in capsys.readouterr().out


def test_swings_do_not_depend_on_the_number_of_threads(monkeypatch):
    import robustjump.core.montecarlo as V

    robot = ClimbingRobot()
    plan = _plan(robot, "swing", 0.01, (-np.pi / 2, 0.0), [2.0] * 30, 10, 10)
    noise = NoiseModel(0.3, (0.01, 0.05), (0.002, 0.01))
    runs = []
    for workers in (1, 2):
        monkeypatch.setattr(V, "WORKERS", workers)
        b = V.simulate_batch(robot, plan, V.SIM_BLOCK + 7, 30, noise, 11, None, 5)
        runs.append(b.states)
    np.testing.assert_array_equal(runs[0], runs[1])
    assert runs[0].shape == (26, V.SIM_BLOCK + 7, 2)


@pytest.mark.parametrize("change, message", [
    ({"samples": 0}, "validate.samples"),
    ({"seed": -1}, "validate.seed"),
    ({"jitter": []}, "validate.jitter"),
    ({"jitter": [0.1, -0.1]}, "validate.jitter"),
    ({"controller_rates": [0.0]}, "validate.controller_rates"),
    ({"initial_error": [0.1]}, "validate.initial_error"),
    ({"measurement_noise": [0.1, -1.0]}, "validate.measurement_noise"),
    ({"lqr_r": 0.0}, "validate.lqr_r"),
    ({"confidence": 1.0}, "validate.confidence"),
    ({"ci_method": "wald"}, "validate.ci_method"),
])
def test_validate_section_is_checked(change, message):
    with pytest.raises(ConfigError, match=message):
        Scenario.paper().replace(validate=change)


def test_validate_section_maps_to_settings():
    sc = Scenario.paper().replace(validate={
        "samples": 123, "seed": 9, "torque_noise": 0.7, "lqr_q": [1.0, 2.0],
        "ci_method": "clopper-pearson"})
    s = sc.validate
    assert isinstance(s, ValidationSettings)
    assert (s.samples, s.seed, s.noise.torque_noise, s.lqr.q, s.ci_method) == (
        123, 9, 0.7, (1.0, 2.0), "clopper-pearson")
    assert Scenario.paper().validate == ValidateParams()
    assert dataclasses.astuple(Scenario.paper().validate) == dataclasses.astuple(
        ValidationSettings())
    assert s.with_overrides(samples=5).samples == 5 and s.with_overrides(seed=1).seed == 1


# ----------------------------------------------------------------------------- plan files
def _small_scenario():
    return Scenario.paper().replace(validate={
        "jitter": [0.0, 0.1], "controller_rates": [10.0], "torque_noise_levels": [0.2],
        "measurement_noise_scales": [1.0]})


def test_cli_validates_plan_files_as_it_validates_summary_entries(tmp_path, capsys):
    sc = _small_scenario()
    robot = ClimbingRobot.from_scenario(sc)
    a = dataclasses.replace(_plan_through(robot, NOMINAL, name="a"),
                            metadata={"scenario": sc.to_dict()})
    b = _plan_through(robot, NOMINAL, tau=-1.0, name="b")
    a.save(tmp_path / "a.json")
    b.save(tmp_path / "b.csv")
    run = tmp_path / "run"
    run.mkdir()
    _summary(run, [a, b], sc)
    cfg = tmp_path / "small.toml"
    cfg.write_text(sc.to_toml())
    common = ["--samples", "150", "--seed", "2"]

    def validate(*plans, config=True):
        out = tmp_path / f"out{len(list(tmp_path.iterdir()))}"
        args = ["validate", "--plans", *map(str, plans), "--out", str(out), *common]
        assert main(args + (["--config", str(cfg)] if config else [])) == 0
        return json.loads((out / "validation.json").read_text())["plans"]

    from_summary = validate(run)
    assert set(from_summary) == {"a", "b"}
    # the JSON plan file carries its scenario; the CSV one is validated on --config's
    assert validate(tmp_path / "a.json", config=False)["a"] == from_summary["a"]
    both = validate(tmp_path / "a.json", tmp_path / "b.csv")
    assert both == from_summary
    assert "validated 2 plans" in capsys.readouterr().out
    # a missing plan file is one line, status 2
    assert main(["validate", "--plans", str(tmp_path / "none.json")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "does not exist" in err[0]


def test_cli_validates_what_the_plan_command_writes(tmp_path, capsys):
    out = tmp_path / "planned"
    assert main(["plan", "--seed", "3", "--out", str(out)]) == 0
    cfg = tmp_path / "small.toml"
    cfg.write_text(_small_scenario().to_toml())
    results = []
    for name in ("arbitrary.json", "arbitrary.csv"):
        dest = tmp_path / name.replace(".", "_")
        assert main(["validate", "--plans", str(out / name), "--config", str(cfg), "--out",
                     str(dest), "--samples", "100"]) == 0
        results.append(json.loads((dest / "validation.json").read_text()))
    assert results[0]["plans"] == results[1]["plans"]
    p = results[0]["plans"]["arbitrary"]
    assert p["window_steps"] == 0 and p["samples"] == 100
    # the plan ends exactly on the nominal state, inside the goal preimage
    assert p["success_rate"][0] == 1.0
    assert "validated 1 plans" in capsys.readouterr().out


# ----------------------------------------------------------------------------- any system
class Glider:
    """Three states (x, v, phi), two inputs: xdot = v, vdot = u0, phidot = u1 - phi.

    A transition succeeds where ``|x - 1| <= 0.1``.
    """

    state_dim = 3
    input_dim = 2
    angle_coordinates = ()
    state_names = ("x", "v", "phi")
    input_names = ("force", "rate")
    state_units = ("m", "m/s", "rad")
    input_units = ("N", "rad/s")
    input_lower = np.array([-1.0, -1.0])
    input_upper = np.array([1.0, 1.0])

    def dynamics(self, x, u):
        x, u = np.asarray(x, float), np.asarray(u, float)
        return np.stack(np.broadcast_arrays(x[..., 1], u[..., 0], u[..., 1] - x[..., 2]), -1)

    def jacobians(self, x, u):
        lead = np.broadcast_shapes(np.shape(x)[:-1], np.shape(u)[:-1])
        A = np.zeros(lead + (3, 3))
        A[..., 0, 1] = 1.0
        A[..., 2, 2] = -1.0
        B = np.zeros(lead + (3, 2))
        B[..., 1, 0] = 1.0
        B[..., 2, 1] = 1.0
        return A, B

    def goal_margin(self, x):
        return np.abs(np.asarray(x, float)[..., 0] - 1.0) - 0.1


def test_validation_of_a_three_state_two_input_system():
    """Coasting at 2 m/s from x = 0 the glider is within 0.1 of x = 1 for t in [0.45, 0.55]
    s: with the transition commanded at 0.5 s and jittered by U(-J, J) the success
    probability is min(1, 0.05 / J)."""
    sys3 = Glider()
    plan = Plan.from_inputs(sys3, (0.0, 2.0, 0.3), np.zeros((60, 2)), 0.01, 45, 10, "glide")
    s = ValidationSettings(samples=4000, seed=1, jitter=(0.0, 0.05, 0.1, 0.2),
                           controller_rates=(5.0,), torque_noise=0.05,
                           torque_noise_levels=(0.0, 0.1), initial_error=(0.01, 0.02, 0.0),
                           measurement_noise=(0.001, 0.001, 0.001),
                           measurement_noise_scales=(1.0,), lqr_q=(100.0, 10.0, 1.0),
                           lqr_qf=(100.0, 10.0, 1.0), noise_jitter=0.05)
    rep = validate_plans(sys3, [plan], s)
    v = rep.plan("glide")
    assert v.jitter == (0.0, 0.05, 0.1, 0.2)  # half the window (0.05) already listed
    for J, e in zip(v.jitter, v.noise_free, strict=True):
        expected = 1.0 if J <= 0.05 else 0.05 / J
        widen = 0.5 * (e.ci_high - e.ci_low)
        assert e.ci_low - widen <= expected <= e.ci_high + widen, (J, e.rate)
    assert v.noise_free[0].rate == 1.0 and v.noise_free[1].rate == 1.0
    assert v.rate_estimates[0].rate == pytest.approx(0.05 / 0.1, abs=0.05)  # 5 Hz: +-0.1 s
    d = rep.summary()
    assert d["system"]["state_names"] == ["x", "v", "phi"]
    tr = d["plans"]["glide"]["tracking"]
    assert len(tr["closed_loop_rms"]) == 3
    assert tr["closed_loop_rms"][0] < tr["open_loop_rms"][0]  # feedback on position
    assert tr["closed_loop_max_abs_command"] <= 1.0
    json.dumps(d, allow_nan=False)
    with pytest.raises(DimensionError, match="validate.initial_error must have 3 entries"):
        validate_plans(sys3, [plan], ValidationSettings(samples=10))
    with pytest.raises(ConfigError, match="validate.lqr_q must have 3 entries"):
        ValidationSettings(initial_error=(0.0, 0.0, 0.0), measurement_noise=(0.0,) * 3,
                           lqr_q=(1.0, 1.0), lqr_qf=(1.0,) * 3)
    with pytest.raises(ConfigError, match="distinct labels"):
        validate_plans(sys3, [plan, plan], s)
