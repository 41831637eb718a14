"""Headroom and margin (core.tighten, climbing.noiserobust), the MPC (core.mpc) and the
choice by the closed-loop catch probability (core.robustness)."""

from __future__ import annotations

import json

import highspy
import numpy as np
import pytest
import scipy.sparse

from robustjump.climbing.cells import swing_step_enclosure
from robustjump.climbing.noiserobust import tightened_scenario
from robustjump.climbing.preimage import nominal_state
from robustjump.climbing.robot import ClimbingRobot
from robustjump.climbing.scenario import Scenario
from robustjump.core.montecarlo import nominal_states
from robustjump.core.mpc import MPCSettings, design_mpc
from robustjump.core.plan import Plan
from robustjump.core.robustness import (
    Candidate,
    RobustnessSettings,
    choose,
    crn_batch,
    score_plans,
)
from robustjump.core.solvers import new_highs
from robustjump.core.tighten import TightenedManeuver, tightened
from robustjump.core.tvlqr import design_tvlqr, discretise_step
from robustjump.core.validation import ValidationSettings, validate_plans
from robustjump.core.viability import margin_cell_test, viability_kernel
from robustjump.errors import ConfigError

DT = 0.01
SCENARIOS = {
    "paper": {},
    "earth": {"robot": {"gravity": 9.81, "torque_limit": 12.0}},
    "long_bar": {"robot": {"length": 1.2}, "jump": {"catch_radius": 0.15}},
}


def _scenario(name: str) -> Scenario:
    return Scenario.paper().replace(**SCENARIOS[name]) if SCENARIOS[name] else Scenario.paper()


def _box(sc: Scenario) -> np.ndarray:
    x = nominal_state(sc)
    return np.array([x - [0.5, 1.5], x + [0.5, 1.5]])


def _kernel(system, sc: Scenario, box: np.ndarray, resolution=(120, 150), enclosure=None):
    return viability_kernel(system, box, DT, margin_cell_test(system),
                            enclosure or swing_step_enclosure(system, DT),
                            resolution=resolution, max_steps=60)


# ----------------------------------------------------------------------------- tightening
def test_zero_tightening_reproduces_the_untightened_results_bit_for_bit():
    sc = Scenario.paper()
    robot = ClimbingRobot.from_scenario(sc)
    assert tightened(robot, 0.0, 0.0) is robot
    assert tightened_scenario(sc, 0.0, 0.0) is sc
    # the wrapper itself with h = mu = 0: every quantity the synthesis reads is unchanged
    wrap = TightenedManeuver(robot, 0.0, 0.0)
    rng = np.random.default_rng(0)
    x = nominal_state(sc) + rng.normal(size=(200, 2)) * [0.3, 0.5]
    half = np.full((200, 2), [0.01, 0.03])
    assert np.array_equal(wrap.goal_margin(x), robot.goal_margin(x))
    assert np.array_equal(wrap.margin_lower_bound(x, half), robot.margin_lower_bound(x, half))
    for a, b in zip(wrap.margin_upper_bound(x, half), robot.margin_upper_bound(x, half),
                    strict=True):
        assert np.array_equal(a, b)
    for a, b in zip(wrap.goal_constraints(x), robot.goal_constraints(x), strict=True):
        assert np.array_equal(a, b)
    box = _box(sc)
    enc = swing_step_enclosure(robot, DT)
    k0 = _kernel(robot, sc, box, enclosure=enc)
    k1 = _kernel(wrap, sc, box, enclosure=enc)
    assert k0.bound_steps == k1.bound_steps
    assert np.array_equal(k0.depth, k1.depth)


@pytest.mark.parametrize("name", list(SCENARIOS))
def test_tightened_windows_are_never_longer(name):
    sc = _scenario(name)
    box = _box(sc)
    eps = sc.jump.catch_radius
    steps = {}
    for h in (0.0, 1.0):
        for mu in (0.0, 0.2 * eps, 0.5 * eps):
            t = tightened_scenario(sc, h, mu)
            robot = ClimbingRobot.from_scenario(t)
            assert robot.torque_limit == pytest.approx(sc.robot.torque_limit - h)
            steps[h, mu] = _kernel(robot, t, box).bound_steps
    for (h, mu), n in steps.items():
        for (h2, mu2), n2 in steps.items():
            if h2 >= h and mu2 >= mu:
                assert n2 <= n, (h, mu, h2, mu2, steps)
    # the margin costs something somewhere on the grid
    assert steps[1.0, 0.5 * eps] < steps[0.0, 0.0] or steps[0.0, 0.0] == 0


def test_wrapper_and_tightened_robot_agree():
    sc = Scenario.paper()
    robot = ClimbingRobot.from_scenario(sc)
    mu, h = 0.03, 1.5
    wrap = tightened(robot, h, mu)
    small = ClimbingRobot.from_scenario(tightened_scenario(sc, h, mu))
    rng = np.random.default_rng(1)
    x = nominal_state(sc) + rng.normal(size=(300, 2)) * [0.3, 0.5]
    mw, ms = wrap.goal_margin(x), small.goal_margin(x)
    # the catch distance is exact near the peg (far away only a bound of it is needed)
    near = np.abs(mw) < 0.1
    assert near.sum() > 30 and np.any(mw[near] <= 0) and np.any(mw[near] > 0)
    assert np.allclose(mw[near], ms[near], atol=1e-9)
    assert np.array_equal(wrap.input_upper, small.input_upper)
    assert np.array_equal(wrap.input_lower, small.input_lower)
    # the tightened preimage is the true preimage shrunk: m <= -mu
    assert np.array_equal(ms <= 0.0, robot.goal_margin(x) <= -mu)


@pytest.mark.parametrize("h, mu, message", [(-1.0, 0.0, "headroom"), (0.0, -0.1, "margin"),
                                            (5.0, 0.0, "headroom"), (0.0, float("nan"), "margin")])
def test_bad_tightenings_are_refused(h, mu, message):
    with pytest.raises(ConfigError, match=message):
        tightened(ClimbingRobot(), h, mu)


def test_tightened_scenario_refuses_what_leaves_nothing():
    sc = Scenario.paper()
    with pytest.raises(ConfigError, match="torque_limit"):
        tightened_scenario(sc, sc.robot.torque_limit, 0.0)
    with pytest.raises(ConfigError, match="catch_radius"):
        tightened_scenario(sc, 0.0, sc.jump.catch_radius)


# ----------------------------------------------------------------------------- MPC
def _oracle(robot, mpc, lqr, k: int, dx: np.ndarray) -> np.ndarray:
    """The same re-synthesis, uncondensed (states are unknowns) and solved by HiGHS' QP."""
    s = mpc.settings
    end, w0, blk = mpc.end, mpc.window_start, s.block
    n, m = 2, 1
    X, U = lqr.nominal_states, lqr.nominal_u
    steps = end - k
    nb = -(-steps // blk)
    Phi, Gam = discretise_step(robot, 0.5 * (X[k:end] + X[k + 1:end + 1]), U[k:end], lqr.dt)
    K = lqr.gains[k:end]
    vals, grads = robot.goal_constraints(X[k:end + 1])
    # columns: z (nb), dx_k..dx_end ((steps+1) * n), s_margin, s_input
    nz, nxv = nb, (steps + 1) * n
    ncol = nz + nxv + 2
    ix = lambda j: nz + j * n  # noqa: E731 - first column of dx_{k+j}
    rows, lo, hi = [], [], []

    def row(coefs, a, b):
        r = np.zeros(ncol)
        for c, v in coefs:
            r[c] += v
        rows.append(r)
        lo.append(a)
        hi.append(b)

    for i in range(n):  # dx_k fixed
        row([(ix(0) + i, 1.0)], dx[i], dx[i])
    for j in range(steps):  # dx_{j+1} = (Phi - Gam K) dx_j + Gam v_j
        A = Phi[j] - Gam[j] @ K[j]
        for i in range(n):
            coefs = [(ix(j + 1) + i, 1.0)] + [(ix(j) + q, -A[i, q]) for q in range(n)]
            coefs.append((j // blk, -Gam[j][i, 0]))
            row(coefs, 0.0, 0.0)
    for j in range(steps + 1):  # window rows: g + G dx - s_margin <= -mu
        if k + j < w0 or j == 0:
            continue
        for c in range(vals.shape[1]):
            coefs = [(ix(j) + q, grads[j, c, q]) for q in range(n)] + [(ncol - 2, -1.0)]
            row(coefs, -np.inf, -s.margin - vals[j, c])
    for j in range(steps):  # inputs: lo <= ubar - K dx + v (+-) s_input <= hi
        base = [(ix(j) + q, -K[j][0, q]) for q in range(n)] + [(j // blk, 1.0)]
        row(base + [(ncol - 1, -1.0)], -np.inf, lqr.input_upper[0] - U[k + j, 0])
        row(base + [(ncol - 1, 1.0)], lqr.input_lower[0] - U[k + j, 0], np.inf)
    A = scipy.sparse.csc_matrix(np.array(rows))
    h = new_highs()
    h.setOptionValue("primal_feasibility_tolerance", 1e-10)
    h.setOptionValue("dual_feasibility_tolerance", 1e-10)
    model = highspy.HighsModel()
    lp = model.lp_
    lp.num_col_, lp.num_row_ = ncol, len(rows)
    lp.col_cost_ = np.concatenate([np.zeros(nz + nxv), [s.slack_weight, s.input_slack_weight]])
    lp.col_lower_ = np.concatenate([np.full(nz + nxv, -np.inf), [0.0, 0.0]])
    lp.col_upper_ = np.full(ncol, np.inf)
    lp.row_lower_, lp.row_upper_ = np.array(lo), np.array(hi)
    lp.a_matrix_.format_ = highspy.MatrixFormat.kColwise
    lp.a_matrix_.start_ = A.indptr.astype(np.int32)
    lp.a_matrix_.index_ = A.indices.astype(np.int32)
    lp.a_matrix_.value_ = A.data.astype(float)
    hess = model.hessian_
    hess.dim_ = ncol
    hess.format_ = highspy.HessianFormat.kTriangular
    hess.start_ = np.arange(ncol + 1, dtype=np.int32)
    hess.index_ = np.arange(ncol, dtype=np.int32)
    hess.value_ = np.concatenate([np.full(nz, s.input_weight * blk), np.zeros(nxv),
                                  [1e-3, 1e-3]])
    h.passModel(model)
    h.run()
    assert h.getModelStatus() == highspy.HighsModelStatus.kOptimal
    z = np.array(h.getSolution().col_value)[:nz]
    return np.repeat(z, blk)[:steps].reshape(steps, m)


@pytest.mark.parametrize("name", ["paper", "earth"])
def test_mpc_step_equals_a_fresh_solve_of_the_same_problem(name):
    sc = _scenario(name)
    robot = ClimbingRobot.from_scenario(sc)
    x0 = nominal_state(sc)
    plan = Plan.from_inputs(robot, x0 - [0.05, 0.0], np.full(30, 0.3 * robot.torque_limit), DT,
                            10, 12, "w")
    X = nominal_states(robot, plan, 30)
    lqr = design_tvlqr(robot, X, plan.torque_sequence(30), DT)
    mpc = design_mpc(robot, lqr, 10, 12, MPCSettings(lead=6, margin=0.01, block=3))
    rng = np.random.default_rng(4)
    solved = 0
    for k in (mpc.first, 10, 15):
        for _ in range(2):
            dx = rng.normal(size=2) * [0.02, 0.1]
            v, _, how = mpc.solve(k, dx)
            ref = _oracle(robot, mpc, lqr, k, dx)
            assert v.shape == ref.shape
            assert np.allclose(v, ref, atol=1e-5), (k, how, v.ravel(), ref.ravel())
            solved += how == "qp"
            # the batched command is the LQR command plus the first correction
            u = mpc.command(k, X[k] + dx)
            expected = np.clip(lqr.nominal_u[k] - lqr.gains[k] @ dx + v[0],
                               lqr.input_lower, lqr.input_upper)
            assert np.allclose(u, expected, atol=1e-9)
    assert solved >= 2  # the test exercised real QPs, not only free responses


def test_mpc_needs_no_correction_on_the_plan_and_none_outside_its_region():
    sc = Scenario.paper()
    robot = ClimbingRobot.from_scenario(sc)
    x0 = nominal_state(sc)

    def window(tau):  # the first run of states inside the band's linear model
        plan = Plan.from_inputs(robot, x0, np.full(25, tau), DT, 0, 0)
        X = nominal_states(robot, plan, 25)
        inside = np.max(robot.goal_constraints(X)[0], axis=-1) <= 0.0
        w0 = int(np.argmax(inside))
        w = int(np.argmin(inside[w0:])) - 1 if not inside[w0:].all() else 25 - w0
        return w, w0, plan, X

    w, w0, plan, X = max((window(t) for t in np.linspace(-5.0, 5.0, 11)), key=lambda r: r[0])
    assert w >= 3  # the plan has a window in the band's linear model
    lqr = design_tvlqr(robot, X, plan.torque_sequence(25), DT)
    mpc = design_mpc(robot, lqr, w0, w, MPCSettings(lead=4, margin=0.0))
    for k in range(25):
        assert np.allclose(mpc.command(k, X[k]), lqr.command(k, X[k]), atol=1e-12)
    assert mpc.first == max(0, w0 - 4) and mpc.end == w0 + w
    assert mpc.counts()["qp"] == 0 and mpc.counts()["states"] == mpc.end - mpc.first


# ----------------------------------------------------------------------------- choice
def _two_plans(robot, sc):
    x0 = nominal_state(sc)
    a = Plan.from_inputs(robot, x0 - [0.04, 0.0], np.full(20, 0.5), DT, 5, 8, "a")
    b = Plan.from_inputs(robot, x0 - [0.03, 0.1], np.full(26, -0.5), DT, 7, 10, "b")
    return a, b


def test_candidates_meet_common_random_numbers():
    sc = Scenario.paper()
    robot = ClimbingRobot.from_scenario(sc)
    a, b = _two_plans(robot, sc)
    v = ValidationSettings(samples=50, objective_jitter=0.04)
    ba, ta = crn_batch(robot, a, v, 300, "open_loop", 7)
    bb, tb = crn_batch(robot, b, v, 300, "open_loop", 7)
    # the same torque noise at every step both keep, the same jitter draws
    k0 = max(ba.first_step, bb.first_step)
    k1 = min(ba.last_step, bb.last_step)
    assert k1 > k0
    na = (ba.torque - ba.commands)[k0 - ba.first_step:k1 - ba.first_step]
    nb = (bb.torque - bb.commands)[k0 - bb.first_step:k1 - bb.first_step]
    # (applied minus commanded: equal up to the rounding of the subtraction)
    assert np.allclose(na, nb, rtol=0.0, atol=1e-14) and np.any(na != 0.0)
    assert np.allclose((ta - a.detach_time), (tb - b.detach_time), atol=1e-12)
    # and a different seed gives different draws
    bc, _ = crn_batch(robot, a, v, 300, "open_loop", 8)
    assert not np.array_equal(bc.torque - bc.commands, ba.torque - ba.commands)
    # the scores are reproducible and the closed loop helps
    s1 = score_plans(robot, [a, b], v, 300, "tvlqr", seed=7)
    s2 = score_plans(robot, [a, b], v, 300, "tvlqr", seed=7)
    assert s1 == s2


def test_the_choice_takes_the_best_lower_bound_and_never_a_missing_plan():
    from robustjump.core.stats import SuccessEstimate

    e = lambda k, n=100: SuccessEstimate.from_outcomes(np.arange(n) < k)  # noqa: E731
    cands = [Candidate(0.0, 0.0, 30, 0.3, e(90)), Candidate(1.0, 0.01, 20, 0.2, e(99)),
             Candidate(1.0, 0.02, 0, 0.0, None, error="InfeasibleError"),
             Candidate(2.0, 0.02, 10, 0.1, e(99))]
    assert choose(cands) == 1  # same rate as 3, longer window
    with pytest.raises(ConfigError, match="no candidate"):
        choose([cands[2]])
    grid = RobustnessSettings(headroom=(1.0, 0.0), margin=(0.02, 0.0)).grid()
    assert grid[0] == (0.0, 0.0) and len(grid) == 4 and len(set(grid)) == 4


def test_validation_with_mpc_is_deterministic_and_names_a_plan():
    sc = Scenario.paper()
    robot = ClimbingRobot.from_scenario(sc)
    a, b = _two_plans(robot, sc)
    s = ValidationSettings(samples=120, seed=5, jitter=(0.0, 0.03), controller_rates=(20.0,),
                           torque_noise_levels=(0.2,), measurement_noise_scales=(1.0,),
                           objective_jitter=0.04, mpc_samples=60)
    d1 = validate_plans(robot, [a, b], s).summary()
    d2 = validate_plans(robot, [a, b], s).summary()
    assert json.dumps(d1, sort_keys=True) == json.dumps(d2, sort_keys=True)
    rec = d1["recommendation"]
    assert rec["plan"] in ("a", "b") and rec["controller"] in ("open_loop", "tvlqr", "mpc")
    best = max(rec["candidates"], key=lambda r: r["ci_low"])
    assert rec["ci_low"] == best["ci_low"]
    for p in d1["plans"].values():
        nj = p["noisy_jitter"]
        assert 0.04 in nj["jitter"]
        assert set(nj["by_controller"]) == {"open_loop", "tvlqr", "mpc"}
        assert nj["samples"] == {"open_loop": 120, "tvlqr": 120, "mpc": 60}
        same = nj["same_samples"]["by_controller"]
        assert set(same) == {"open_loop", "tvlqr", "mpc"}
        assert p["mpc"]["states"] > 0
    s_off = ValidationSettings(samples=120, seed=5, jitter=(0.0, 0.03), controller_rates=(20.0,),
                               torque_noise_levels=(0.2,), measurement_noise_scales=(1.0,),
                               objective_jitter=0.04, mpc=False)
    d3 = validate_plans(robot, [a, b], s_off).summary()
    # switching the MPC off changes nothing else
    for name in ("a", "b"):
        for key in ("open_loop", "closed_loop"):
            assert d3["plans"][name]["noisy_jitter"][key] == d1["plans"][name]["noisy_jitter"][key]
        assert set(d3["plans"][name]["noisy_jitter"]["by_controller"]) == {"open_loop", "tvlqr"}


def test_the_code_defaults_are_the_paper_preset():
    """A scenario stored without the newer keys (an older summary.json) gets the preset's."""
    sc = Scenario.paper()
    assert RobustnessSettings().to_dict() == sc.robustness.to_dict()
    v = ValidationSettings()
    for key in ("mpc", "mpc_samples", "mpc_lead", "mpc_margin", "objective_jitter"):
        assert getattr(v, key) == getattr(sc.validate, key)
    data = sc.to_dict()
    del data["robustness"]
    assert Scenario.from_dict(data).robustness.grid() == sc.robustness.grid()
