"""Routes across a field of pegs: configuration, reach screen, swing, jump evaluation, search."""

from __future__ import annotations

import dataclasses
import itertools
import math

import numpy as np
import pytest

from robustjump.climbing.robot import ClimbingRobot
from robustjump.climbing.scenario import Scenario
from robustjump.core import integrate
from robustjump.errors import ConfigError, UnreachableError
from robustjump.routes.config import Field, GenerateParams, RouteConfig, RouteParams, generate_pegs
from robustjump.routes.distributed import candidates
from robustjump.routes.jump import JumpResult, PlanOutcome, evaluate_jump
from robustjump.routes.screen import out_of_reach, reach_bound
from robustjump.routes.search import plan_route
from robustjump.routes.swing import pump_swing, swing_energy

#: Coarse evaluation settings: a jump in about half a second.
TINY = RouteParams(samples=300, resolution=(120, 96), starts=2, beam_width=2, shots=0,
                   scp_max_iter=3)


def scenarios() -> list[Scenario]:
    base = Scenario.paper().replace(planner={"thetadot_limit": 5.0})
    return [base, base.replace(robot={"gravity": 3.0, "length": 0.8}),
            base.replace(robot={"gravity": 9.81, "torque_limit": 12.0},
                         planner={"thetadot_limit": 7.0}, jump={"catch_radius": 0.15})]


# --------------------------------------------------------------------------- config
def test_the_embedded_field_is_generated_reproducibly():
    cfg = RouteConfig.embedded()
    f = cfg.build_field()
    assert f.size >= 60
    again = RouteConfig.embedded().build_field()
    assert np.array_equal(f.pegs, again.pegs)
    d = np.hypot(*(f.pegs[:, None] - f.pegs[None]).transpose(2, 0, 1))
    np.fill_diagonal(d, np.inf)
    assert d.min() >= cfg.field_params.generate.min_spacing - 1e-9
    assert f.start == 0 and f.goal == f.size - 1
    assert f.pegs[0, 0] == f.pegs[:, 0].min() and f.pegs[-1, 0] == f.pegs[:, 0].max()
    other = generate_pegs(GenerateParams(n=60, width=14, height=5, min_spacing=1, seed=2,
                                         lattice=1.0))
    assert not np.array_equal(other, f.pegs)
    assert np.allclose(other, np.round(other))  # on the 1 m lattice


@pytest.mark.parametrize(("data", "name"), [
    ({"field": {"pegs": [[0, 0], [1, 0]], "colour": 1}}, "field.colour"),
    ({"field": {"generate": {"n": 5, "spread": 2}}}, "field.generate.spread"),
    ({"field": {"pegs": [[0, 0], [1, 0]]}, "route": {"jiter": 0.1}}, "route.jiter"),
    ({"field": {"pegs": [[0, 0], [1, 0]]}, "robot": {"lenght": 1}}, "robot.lenght"),
])
def test_unknown_keys_are_refused_by_name(data, name):
    with pytest.raises(ConfigError, match=name.replace(".", r"\.")):
        RouteConfig.from_dict(data)


@pytest.mark.parametrize(("data", "match"), [
    ({}, "needs a .field. table"),
    ({"field": {"pegs": [[0, 0], [1, 0]], "generate": {"n": 3}}}, "not both"),
    ({"field": {"pegs": [[0, 0]]}}, "at least 2 pegs"),
    ({"field": {"pegs": [[0, 0], [1, 0]], "goal": 0}}, "same peg"),
    ({"field": {"pegs": [[0, 0], [1, 0]], "goal": 5}}, "field.goal = 5"),
    ({"field": {"pegs": [[0, 0], [0, 0]]}}, "same position"),
    ({"field": {"pegs": [[0, 0], [1, 0]]}, "route": {"samples": 0}}, "route.samples"),
    ({"field": {"generate": {"n": 8, "width": 1, "height": 1}}}, "cannot place 8 pegs"),
])
def test_bad_route_configs_are_refused(data, match):
    with pytest.raises(ConfigError, match=match):
        RouteConfig.from_dict(data).build_field()


def test_a_route_config_round_trips_and_keeps_the_scenario_sections():
    cfg = RouteConfig.from_dict({"robot": {"gravity": 3.0}, "field": {"pegs": [[0, 0], [2, 1]]},
                                 "route": {"controller_rate": 20.0}})
    assert cfg.scenario.robot.gravity == 3.0
    assert cfg.route.half_width == pytest.approx(0.025)
    assert RouteConfig.from_dict(cfg.to_dict()).to_dict() == cfg.to_dict()


# --------------------------------------------------------------------------- reach screen
@pytest.mark.parametrize("k", range(3))
def test_the_reach_screen_never_screens_a_catch(k):
    """Every point any end passes near, from any detach state the search allows, is kept."""
    sc = scenarios()[k]
    robot = ClimbingRobot.from_scenario(sc)
    bound = reach_bound(sc)
    lim = sc.planner.thetadot_limit
    rng = np.random.default_rng(k)
    n = 700
    th = rng.uniform(-math.pi, math.pi, n)
    w = rng.uniform(-lim, lim, n)
    t = rng.exponential(1.5, n)
    for end in (1, 2):
        p = robot.flight_end(th, w, t, end)
        a = rng.uniform(0, 2 * math.pi, n)
        r = sc.jump.catch_radius * np.sqrt(rng.uniform(0, 1, n))
        q = p + np.stack([r * np.cos(a), r * np.sin(a)], axis=1)
        kept = [not out_of_reach(bound, (float(x), float(y))) for x, y in q]
        assert all(kept)
    # and it is not vacuous: straight up, exactly past the apex of the bound
    assert out_of_reach(bound, (0.0, bound.apex + 1e-3))
    assert not out_of_reach(bound, (0.0, bound.apex - 1e-3))
    assert out_of_reach(bound, (3 * bound.apex, bound.apex))


def test_the_reach_clearance_matches_a_brute_force_distance():
    bound = reach_bound(scenarios()[1])
    v2, g, r = bound.speed**2, bound.gravity, bound.radius
    xs = np.linspace(-40, 40, 160001)
    ys = v2 / (2 * g) - g * xs**2 / (2 * v2)
    rng = np.random.default_rng(5)
    for _ in range(25):
        a, b = rng.uniform(-6, 6), rng.uniform(-2, 6)
        inside = b <= v2 / (2 * g) - g * a * a / (2 * v2)
        dist = 0.0 if inside else float(np.min(np.hypot(xs - a, ys - b)))
        assert out_of_reach(bound, (a, b)) == (dist > r + 1e-4) or abs(dist - r) < 1e-4


def test_screened_pegs_have_an_empty_band():
    sc = scenarios()[0]
    bound = reach_bound(sc)
    for k, off in enumerate([(0.0, bound.apex + 0.05), (-4.0, bound.apex - 0.5), (5.0, 2.5)]):
        assert out_of_reach(bound, off)
        assert evaluate_jump(sc, off, 1 + k % 2, TINY).status == "empty_band"


# --------------------------------------------------------------------------- swing
@pytest.mark.parametrize("k", range(3))
def test_the_pumped_swing_arrives_exactly_within_the_limits(k):
    sc = scenarios()[k]
    robot = ClimbingRobot.from_scenario(sc)
    rng = np.random.default_rng(10 + k)
    lim = sc.planner.thetadot_limit
    for _ in range(4):
        target = np.array([rng.uniform(-math.pi, math.pi), rng.uniform(-0.8 * lim, 0.8 * lim)])
        u = pump_swing(robot, sc.start.state, target, sc.synthesis.dt)
        assert np.max(np.abs(u)) <= robot.torque_limit + 1e-12
        assert u.size * sc.synthesis.dt <= sc.planner.max_duration
        end = integrate.simulate(robot, sc.start.state, u, sc.synthesis.dt).states[-1]
        dth = (end[0] - target[0] + math.pi) % (2 * math.pi) - math.pi
        assert abs(dth) < 1e-6 and abs(end[1] - target[1]) < 1e-6
        assert swing_energy(robot, end) == pytest.approx(swing_energy(robot, target), abs=1e-5)


# --------------------------------------------------------------------------- one jump
@pytest.fixture(scope="module")
def jumps() -> list[tuple[Scenario, JumpResult]]:
    out = []
    for sc, off, end in [(scenarios()[0], (2.0, -1.0), 1), (scenarios()[0], (2.0, -1.0), 2),
                         (scenarios()[1], (-1.5, -0.5), 2), (scenarios()[2], (2.0, 0.5), 1)]:
        out.append((sc, evaluate_jump(sc, off, end, TINY)))
    return out


def _detach_catches(sc: Scenario, r: JumpResult, plan: PlanOutcome, times: np.ndarray
                    ) -> np.ndarray:
    """Independent check: DOP853 to each detach instant, then the exact catch test."""
    robot = ClimbingRobot.from_scenario(sc.replace(jump={"peg_offset": list(r.offset),
                                                         "catch_end": r.end}))
    u = np.asarray(plan.torque)
    extra = int(math.ceil(TINY.half_width / plan.dt)) + 2
    u = np.concatenate([u, np.full(extra, u[-1])])
    sim = integrate.simulate(robot, plan.start, u, plan.dt, dense=True)
    assert sim.dense is not None
    states = np.array([np.asarray(sim.dense(t)).reshape(2) for t in times])
    return np.asarray(robot.goal_margin(states) <= 0.0)


def test_an_evaluated_jump_is_verified_and_repeatable(jumps, tmp_path):
    oks = [(sc, r) for sc, r in jumps if r.status == "ok"]
    assert len(oks) >= 3
    for sc, r in oks:
        assert not out_of_reach(reach_bound(sc), r.offset)
        assert r.robust is not None and r.arbitrary is not None
        for plan in (r.robust, r.arbitrary):
            assert max(abs(v) for v in plan.torque) <= sc.robot.torque_limit + 1e-9
            assert plan.arrival_error < 1e-6
            assert plan.ci_low <= plan.probability <= plan.ci_high
            t_c = plan.swing_time
            assert t_c == pytest.approx(
                (plan.window_start_index + plan.window_steps / 2) * plan.dt)
            times = t_c + np.linspace(-TINY.half_width, TINY.half_width, 41)
            ok = _detach_catches(sc, r, plan, times)
            if plan.method == "window":
                assert plan.probability == 1.0 and ok.all()
                assert TINY.half_width <= plan.window_steps * plan.dt / 2 + 1e-12
            else:
                assert abs(ok.mean() - plan.probability) < 0.12
        assert r.window["steps"] <= r.window["bound_steps"]
        assert r.window["steps"] <= r.window["max_steps"] == TINY.window_steps(sc.synthesis.dt)
        assert r.robust.window_steps == r.window["steps"]
        assert r.catch["damped"] and 0 < r.catch["damping_time"] < 30
        assert r.catch["caught"]
        back = JumpResult.load(r.save(tmp_path / f"{r.key}.json"))
        assert back.to_dict() == r.to_dict()
    sc, r = oks[0]
    again = evaluate_jump(sc, r.offset, r.end, TINY)
    assert {**again.to_dict(), "seconds": 0} == {**r.to_dict(), "seconds": 0}


def test_the_window_search_stops_at_the_length_the_jitter_needs():
    sc = scenarios()[0]
    assert sc.synthesis.dt == 0.01 and sc.synthesis.max_steps == 200
    for rp, steps in [(RouteParams(), 14), (RouteParams(window_spare=0), 10),
                      (RouteParams(controller_rate=25.0), 8), (RouteParams(jitter=0.0), 4),
                      (RouteParams(jitter=0.053), 15), (RouteParams(window_spare=100), 210)]:
        assert rp.window_steps(0.01) == steps
        js = rp.jump_scenario(sc, (2.0, -1.0), 1)
        assert js.synthesis.max_steps == min(steps, 200)
        assert js.synthesis.dt == sc.synthesis.dt
    with pytest.raises(ConfigError, match="route.window_spare"):
        RouteParams(window_spare=-1)


def test_the_capped_search_loses_no_probability(jumps):
    """The same jumps with the search allowed the whole 2 s: no more likely to catch."""
    whole = dataclasses.replace(TINY, window_spare=100)
    for sc, r in jumps[:2]:
        assert r.status == "ok" and r.robust is not None
        w = evaluate_jump(sc, r.offset, r.end, whole)
        assert w.window["max_steps"] == 200
        assert w.window["steps"] > r.window["max_steps"]  # it could grow past the cut ...
        assert w.robust is not None and w.robust.probability <= r.robust.probability  # no use


def test_the_catch_is_a_plastic_impact(jumps):
    """Kinetic energy is lost at the catch, and the caught end's rate follows the momentum."""
    for sc, r in jumps:
        if r.status != "ok":
            continue
        robot = ClimbingRobot.from_scenario(sc.replace(jump={"peg_offset": list(r.offset),
                                                             "catch_end": r.end}))
        plan = r.robust
        sim = integrate.simulate(robot, plan.start, np.asarray(plan.torque), plan.dt,
                                 dense=True)
        assert sim.dense is not None
        t = np.asarray(sim.dense(plan.swing_time)).reshape(2)
        tc, h = r.catch["flight_time"], 1e-6
        ke = 0.0
        for end in (1, 2):
            v = (robot.flight_end(t[0], t[1], tc + h, end)
                 - robot.flight_end(t[0], t[1], tc - h, end)) / (2 * h)
            ke += 0.5 * robot.mass * float(v @ v)
        after = 0.5 * robot.inertia * r.catch["impact_rate"] ** 2
        assert after <= ke + 1e-6


# --------------------------------------------------------------------------- search
def _synthetic(field: Field, seed: int) -> list[JumpResult]:
    rng = np.random.default_rng(seed)
    out = []
    offsets = {field.offset(i, j) for i in range(field.size) for j in range(field.size) if i != j}
    for off in sorted(offsets):
        for end in (1, 2):
            p = float(rng.choice([0.0, 1.0, rng.uniform(0.2, 1.0)], p=[0.4, 0.2, 0.4]))
            q = float(rng.uniform(0.0, 1.0))

            def outcome(prob: float) -> PlanOutcome | None:
                if prob <= 0:
                    return None
                k = int(round(prob * 1000))
                method = "window" if prob == 1.0 else "monte-carlo"
                return PlanOutcome(prob, max(0.0, prob - 0.03), min(1.0, prob + 0.03), k, 1000,
                                   method, float(rng.uniform(1, 3)), (0.0, 0.0), (0.0,), 0.01,
                                   0, 0, 0.0)

            out.append(JumpResult(off, end, "ok", "", f"k{off}{end}", {}, outcome(p),
                                  outcome(q), {"flight_time": 1.0, "damping_time": 2.0}))
    return out


def _brute(field: Field, results: list[JumpResult], kind: str) -> tuple[float, float]:
    table = {(r.offset, r.end): r for r in results}
    best = (math.inf, math.inf)
    others = [i for i in range(field.size) if i not in (field.start, field.goal)]
    for n in range(len(others) + 1):
        for mid in itertools.permutations(others, n):
            path = [field.start, *mid, field.goal]
            w = t = 0.0
            for a, b in itertools.pairwise(path):
                opts = [table[(field.offset(a, b), e)] for e in (1, 2)]
                opts = [o for o in opts if o.probability(kind) > 0]
                if not opts:
                    break
                c = min((round(-math.log(o.probability(kind)), 12), o.total_time(kind))
                        for o in opts)
                w, t = w + c[0], t + c[1]
            else:
                best = min(best, (round(w, 12), t))
    return best


@pytest.mark.parametrize("seed", range(6))
def test_the_route_maximises_the_product_and_breaks_ties_by_time(seed):
    rng = np.random.default_rng(100 + seed)
    field = Field(rng.uniform(0, 5, (6, 2)), 0, 5)
    results = _synthetic(field, seed)
    for kind in ("robust", "arbitrary"):
        w, t = _brute(field, results, kind)
        if math.isinf(w):
            with pytest.raises(UnreachableError):
                plan_route(field, results, kind=kind)
            continue
        r = plan_route(field, results, kind=kind)
        assert r.pegs[0] == field.start and r.pegs[-1] == field.goal
        assert -math.log(r.probability) == pytest.approx(w, abs=1e-9)
        assert r.total_time == pytest.approx(t)
        assert r.ci_low <= r.probability <= r.ci_high
        few = plan_route(field, results, kind=kind, objective="jumps")
        assert few.jumps <= r.jumps and few.probability <= r.probability + 1e-12


def test_the_candidates_are_distinct_offsets_of_reachable_pairs():
    sc = scenarios()[0]
    field = Field(np.array([[0, 0], [2, -1], [4, -2], [0, 4.5]]), 0, 2)
    c = candidates(field, sc)
    offs = {o for o, _ in c.jumps}
    assert (2.0, -1.0) in offs and (-2.0, 1.0) in offs  # (0,0)->(2,-1) and (2,-1)->(4,-2)
    assert c.pairs == 12 and c.screened >= 1
    assert len(c.jumps) == 2 * len(offs)
    assert len(offs) + c.screened <= c.pairs


def test_the_readme_route_example_runs():
    import re
    from pathlib import Path

    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text("utf-8")
    (code,) = [b for b in re.findall(r"```python\n(.*?)```", readme, flags=re.S)
               if "plan_route" in b]
    exec(compile(code, "README.md", "exec"), {})
