"""Hostile throw and route inputs: every bad configuration is one stderr line naming the key
and exit 2 (bad input) or 3 (no answer), before any long work; misuse of the throw and route
API raises only the package's exceptions, naming the argument."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
from hostile.util import assert_refused, run_inprocess, warm

from robustjump import RobustJumpError
from robustjump.core import limits
from robustjump.errors import ResourceLimitError
from robustjump.routes.config import Field, FieldParams, GenerateParams, RouteConfig, RouteParams
from robustjump.throwing.arm import ThrowingArm
from robustjump.throwing.budget import check_throw, collocation_size
from robustjump.throwing.scenario import ThrowScenario


@pytest.fixture(scope="module", autouse=True)
def _warm():
    """Import what the throw and route commands load on first use, outside the measurements."""
    warm()
    import robustjump.commands.reproduce_throw  # noqa: F401
    import robustjump.routes.budget  # noqa: F401
    import robustjump.routes.distributed  # noqa: F401
    import robustjump.routes.output  # noqa: F401
    import robustjump.throwing.pipeline  # noqa: F401
    import robustjump.throwreport  # noqa: F401


BAD = {"nan": "nan", "inf": "inf", "negative": "-1.0", "zero": "0.0", "string": '"x"',
       "bool": "true", "table": "{a = 1}", "overflow": "1e400"}
THROW_SCALARS = ("arm.gravity", "target.half_width", "release.delay_max", "synthesis.dt",
                 "synthesis.max_window")
THROW_PAIRS = ("arm.link_lengths", "arm.link_masses", "arm.torque_limits",
               "arm.joint_rate_limits")
PAIR_BAD = {"short": "[1.0]", "nan": "[nan, 1.0]", "negative": "[-1.0, 1.0]",
            "string": '"ab"', "nested": "[[1.0], [1.0]]"}


def _throw(tmp_path, text: str, *extra: str):
    cfg = tmp_path / "throw.toml"
    cfg.write_text('system = "throw"\n' + text)
    return run_inprocess(["reproduce", "--config", str(cfg), "--out", str(tmp_path / "o"),
                          *extra])


@pytest.mark.parametrize("value", sorted(BAD))
@pytest.mark.parametrize("key", THROW_SCALARS)
def test_throw_bad_number(tmp_path, key, value):
    section, name = key.split(".")
    res = _throw(tmp_path, f"[{section}]\n{name} = {BAD[value]}\n")
    assert_refused(res, 2, section + ".")
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("value", sorted(PAIR_BAD))
@pytest.mark.parametrize("key", THROW_PAIRS)
def test_throw_bad_pair(tmp_path, key, value):
    section, name = key.split(".")
    res = _throw(tmp_path, f"[{section}]\n{name} = {PAIR_BAD[value]}\n")
    assert_refused(res, 2, key)


THROW_CASES = {
    "unknown-key": ("[arm]\nlenght = 1.0\n", 2, "arm.lenght"),
    "unknown-section": ("[planner]\nseed = 1\n", 2, "[planner]"),
    "malformed": ("[arm\ngravity = 1\n", 2, "not valid TOML"),
    "start-short": ("[start]\nstate = [0.0, 0.0]\n", 2, "start.state"),
    "start-nan": ("[start]\nstate = [nan, 0.0, 0.0, 0.0]\n", 2, "start.state"),
    "start-fast": ("[start]\nstate = [0.0, 0.0, 100.0, 0.0]\n", 2, "start.state"),
    "nominal-word": ('[nominal]\nrelease = "best"\n', 2, "nominal.release"),
    "nominal-nan": ("[nominal]\nrelease = [nan, 0.0, 0.0, 0.0]\n", 2, "nominal.release"),
    "nominal-misses": ("[nominal]\nrelease = [0.0, 0.0, 0.0, 0.0]\n", 2, "nominal.release"),
    "target-x-nan": ("[target]\nx = nan\n", 2, "target.x"),
    "target-string": ('[target]\ny = "up"\n', 2, "target.y"),
    "basket-within-reach": ("[target]\nx = 0.5\n", 2, "reach"),
    "basket-1e300": ("[target]\nx = 1e300\n", 2, "target.x"),
    "basket-far-below": ("[target]\nx = 2.0\ny = -1e6\n", 2, "target.x and target.y"),
    "link-masses-tiny": ("[arm]\nlink_masses = [1e-300, 1e-300]\nball_mass = 0.0\n", 2,
                         "arm.link_masses"),
    "link-lengths-huge": ("[arm]\nlink_lengths = [1e6, 1e6]\n", 2, "arm.link_lengths"),
    "ball-mass-huge": ("[arm]\nball_mass = 1e300\n", 2, "arm.ball_mass"),
    "delay-over-window": ("[release]\ndelay_max = 1.0\n", 2, "release.delay_max"),
    "window-under-dt": ("[synthesis]\ndt = 0.1\nmax_window = 0.05\n", 2,
                        "synthesis.max_window"),
    "system-unknown": ("", 2, "system"),
    # sizes: refused before any work, with the key, the estimate and the limit
    "dt-tiny": ("[synthesis]\ndt = 1e-6\n", 2, "synthesis."),
    "dt-collocation": ("[synthesis]\ndt = 0.001\n", 2, "synthesis.dt"),
    "max-window-huge": ("[synthesis]\nmax_window = 1e6\n", 2, "synthesis.max_window"),
    "max-window-long": ("[synthesis]\nmax_window = 100.0\n", 2, "synthesis.max_window"),
    # a valid question without an answer
    "basket-out-of-reach": ("[target]\nx = 900.0\n", 3, "unreachable"),
    # ... refused by a proof, in seconds, not after minutes of failing swings
    "torque-tiny": ("[arm]\ntorque_limits = [1e-6, 1e-6]\n", 3, "free-fall path"),
    "basket-high": ("[target]\ny = 50.0\n", 3, "free-fall path"),
    "rates-tiny": ("[arm]\njoint_rate_limits = [0.01, 0.01]\n", 3, "lands the ball"),
    "ball-heavy": ("[arm]\nball_mass = 1000.0\n", 3, "J more than the start"),
    "nominal-energy": ("[arm]\njoint_rate_limits = [2e4, 2e4]\n[nominal]\nrelease = "
                       "{release}\n", 3, "J more than the start"),
}


def _energetic_release(y_speed: float) -> list[float]:
    """A release state of the embedded arm landing at the basket centre with the tip rising
    at ``y_speed`` m/s: far more energy than its torques give in any swing tried."""
    arm = ThrowingArm()
    q = np.array([0.3, 0.8])
    (px, py), _ = arm.tip(np.r_[q, 0.0, 0.0])
    t_cross = (y_speed + math.sqrt(y_speed**2 + 2 * arm.gravity * py)) / arm.gravity
    qd = np.linalg.solve(arm.tip_jacobian(q), [(2.5 - px) / t_cross, y_speed])
    x = np.r_[q, qd]
    assert float(arm.goal_margin(x)) <= 0.0
    return [float(v) for v in x]


@pytest.mark.parametrize("case", sorted(THROW_CASES))
def test_throw_refusals(tmp_path, case):
    text, status, match = THROW_CASES[case]
    if case == "system-unknown":
        cfg = tmp_path / "t.toml"
        cfg.write_text('system = "rocket"\n')
        res = run_inprocess(["reproduce", "--config", str(cfg), "--out", str(tmp_path / "o")])
    else:
        res = _throw(tmp_path, text.format(release=_energetic_release(1000.0)))
    assert_refused(res, status, match)
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("flag", [["--seed", "-1"], ["--seed", "3"], ["--resolution", "100000"],
                                  ["--no-non-convex"], ["--no-global"], ["--planner-time", "1"],
                                  ["--headroom", "0.1"], ["--margin", "0.01"]])
def test_throw_refuses_the_climbing_options(tmp_path, flag):
    res = run_inprocess(["reproduce", "--system", "throw", "--out", str(tmp_path / "o"), *flag])
    assert_refused(res, 2, (flag[0], "throw"))


def test_throw_refuses_an_unusable_out_before_any_work(tmp_path):
    (tmp_path / "f").write_text("mine")
    res = run_inprocess(["reproduce", "--system", "throw", "--out", str(tmp_path / "f")])
    assert_refused(res, 2, ("--out", "not a folder"), seconds=3.0)
    assert (tmp_path / "f").read_text() == "mine"


def test_throw_collocation_is_held_to_the_blocking_limit():
    """The smoothest swing's SLSQP iterations are single compiled calls: their size is held
    to the limit on an uninterruptible call, and that limit is settable."""
    sc = ThrowScenario.embedded()
    check_throw(sc)
    check_throw(sc.replace(synthesis={"dt": 0.004}))
    small = sc.replace(synthesis={"dt": 0.0018})
    with limits.override(seconds=1e9), pytest.raises(ResourceLimitError) as info:
        check_throw(small)
    err = info.value
    assert "synthesis.dt" in err.key and err.limit == 1.0 and err.estimate > 1.0
    n, m = collocation_size(0.0018)
    assert "Ctrl-C" in str(err) and f"{n} unknowns" in str(err)
    with limits.override(blocking=10.0, seconds=1e6):
        check_throw(small)
    with limits.override(memory_mb=1):
        with pytest.raises(ResourceLimitError, match="synthesis.max_window"):
            check_throw(sc.replace(synthesis={"max_window": 10.0}))


# --------------------------------------------------------------------------- routes
def _route(tmp_path, text: str, *extra: str):
    cfg = tmp_path / "route.toml"
    cfg.write_text(text)
    return run_inprocess(["route", "--config", str(cfg), "--out", str(tmp_path / "o"),
                          *extra])


TWO = "[field]\npegs = [[0.0, 0.0], [1.2, 0.3]]\n"
ROUTE_KEYS = {"jitter": "nonneg", "controller_rate": "nonneg", "samples": "int",
              "seed": "int", "starts": "int", "beam_width": "int", "scp_max_iter": "int",
              "check_resolution": "pos", "pump_torque": "unit", "damping_rate": "pos"}
ROUTE_BAD = {"nan": "nan", "inf": "inf", "negative": "-1", "string": '"x"', "list": "[1]"}


@pytest.mark.parametrize("value", sorted(ROUTE_BAD))
@pytest.mark.parametrize("key", sorted(ROUTE_KEYS))
def test_route_bad_value(tmp_path, key, value):
    res = _route(tmp_path, TWO + f"[route]\n{key} = {ROUTE_BAD[value]}\n")
    assert_refused(res, 2, f"route.{key}")
    assert not (tmp_path / "o").exists()


ROUTE_CASES = {
    "malformed": ("[field\npegs = 1\n", 2, "not valid TOML"),
    "no-field": ("[route]\njitter = 0.1\n", 2, "[field]"),
    "unknown-route-key": (TWO + "[route]\njiter = 0.1\n", 2, "route.jiter"),
    "unknown-field-key": ("[field]\npegs = [[0.0, 0.0], [1.0, 0.0]]\nstrat = 1\n", 2,
                          "field.strat"),
    "unknown-generate-key": ("[field.generate]\nspread = 2\n", 2, "field.generate.spread"),
    "scenario-section-bad": (TWO + "[robot]\nlength = nan\n", 2, "robot.length"),
    "pegs-string": ('[field]\npegs = "abc"\n', 2, "field.pegs"),
    "pegs-one": ("[field]\npegs = [[0.0, 0.0]]\n", 2, "field.pegs"),
    "pegs-triple": ("[field]\npegs = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]]\n", 2, "field.pegs"),
    "pegs-nan": ("[field]\npegs = [[nan, 0.0], [1.0, 0.0]]\n", 2, "field.pegs[0]"),
    "pegs-huge": ("[field]\npegs = [[0.0, 0.0], [1e300, 0.0]]\n", 2, "field.pegs[1]"),
    "pegs-duplicate": ("[field]\npegs = [[0.0, 0.0], [1.0, 0.0], [1.0, 0.0]]\n", 2,
                       "same position"),
    "start-is-goal": (TWO.replace("\n", "\nstart = 1\ngoal = 1\n", 1), 2, "same peg"),
    "start-out-of-range": (TWO.replace("\n", "\nstart = 5\n", 1), 2, "field.start"),
    "goal-out-of-range": (TWO.replace("\n", "\ngoal = -3\n", 1), 2, "field.goal"),
    "start-float": (TWO.replace("\n", "\nstart = 0.5\n", 1), 2, "field.start"),
    "both-pegs-and-generate": (TWO + "[field.generate]\nn = 3\n", 2, "not both"),
    "generate-n-1": ("[field.generate]\nn = 1\n", 2, "field.generate.n"),
    "generate-too-dense": ("[field.generate]\nn = 500\nwidth = 5.0\nheight = 5.0\n", 2,
                           "cannot place 500 pegs"),
    "generate-huge-field": ("[field.generate]\nn = 10\nwidth = 1e300\n", 2,
                            "field.generate.width"),
    "generate-nan-shear": ("[field.generate]\nn = 10\nshear = nan\n", 2,
                           "field.generate.shear"),
    "resolution-short": (TWO + "[route]\nresolution = [10]\n", 2, "route.resolution"),
    "pump-over-1": (TWO + "[route]\npump_torque = 1.5\n", 2, "route.pump_torque"),
    # sizes
    "generate-n-huge": ("[field.generate]\nn = 1000000000\nwidth = 1e6\nheight = 1e6\n", 2,
                        "field.generate.n"),
    "samples-huge": (TWO + "[route]\nsamples = 1000000000000\n", 2, "route.samples"),
    "resolution-huge": (TWO + "[route]\nresolution = [100000, 100000]\n", 2,
                        "route.resolution"),
    "beam-huge": (TWO + "[route]\nbeam_width = 1000000000\n", 2, "route.beam_width"),
    "check-resolution-tiny": (TWO + "[route]\ncheck_resolution = 1e-12\n", 2,
                              "route.check_resolution"),
    "jitter-huge": (TWO + "[route]\njitter = 1e12\n", 2, "route.jitter"),
    "scenario-dt-tiny": (TWO + "[synthesis]\ndt = 1e-6\n", 2, "synthesis.dt"),
    "scenario-torque-segments": (TWO + "[global_mode]\ntorque_segments = 100000\n", 2,
                                 "global_mode.torque_segments"),
    # a valid question without an answer, found by the reach screen before any jump
    "goal-unreachable": ("[field]\npegs = [[0.0, 0.0], [1.0, 0.0], [1.0, 100.0]]\ngoal = 2\n",
                         3, "goal peg 2"),
}


@pytest.mark.parametrize("case", sorted(ROUTE_CASES))
def test_route_refusals(tmp_path, case):
    text, status, match = ROUTE_CASES[case]
    res = _route(tmp_path, text)
    assert_refused(res, status, match)
    assert not (tmp_path / "o").exists()


def test_route_many_listed_pegs_are_refused_by_size(tmp_path):
    pegs = ", ".join(f"[{1.5 * i}, {i % 7}.0]" for i in range(12000))
    res = _route(tmp_path, f"[field]\npegs = [{pegs}]\n")
    assert_refused(res, 2, ("field.pegs", "over the limit"))


@pytest.mark.parametrize("argv,match", [
    (["--config", ""], "empty"),
    (["--workers", "0"], "--workers"),
    (["--config", "/dev/zero"], "not a regular file"),
    (["--workers", "1000000"], "--workers"),
    (["--scheduler", "xyz:::"], "--scheduler"),
    (["--scheduler", "tcp://localhost:port"], "--scheduler"),
    (["--dpi", "nan"], "--dpi"),
])
def test_route_bad_arguments(tmp_path, argv, match):
    res = run_inprocess(["route", "--out", str(tmp_path / "o"), *argv])
    assert_refused(res, 2, match)


def test_route_size_refusal_names_the_route_key_at_the_limit():
    """The jump's global grid is the route's resolution: its refusal names route.resolution,
    and a raised limit lets the same route through."""
    from robustjump.routes.budget import check_jumps

    cfg = RouteConfig.from_dict({"field": {"pegs": [[0.0, 0.0], [1.2, 0.3]]},
                                 "route": {"resolution": [4000, 4000]}})
    field = cfg.build_field()
    with limits.override(memory_mb=100):
        with pytest.raises(ResourceLimitError) as info:
            check_jumps(cfg, field)
    assert info.value.key == "route.resolution" and "global_mode" not in str(info.value)
    assert check_jumps(cfg, field) == 4  # two offsets, two catching ends each


# --------------------------------------------------------------------------- API misuse
A = ThrowingArm()
T = ThrowScenario.embedded()
PEGS = np.array([[0.0, 0.0], [1.0, 0.0]])
API = {
    "arm-lengths-str": (lambda: ThrowingArm(link_lengths="ab"), "link_lengths"),
    "arm-lengths-1": (lambda: ThrowingArm(link_lengths=(1.0,)), "link_lengths"),
    "arm-lengths-nan": (lambda: ThrowingArm(link_lengths=(np.nan, 1.0)), "link_lengths"),
    "arm-masses-negative": (lambda: ThrowingArm(link_masses=(-1.0, 1.0)), "link_masses"),
    "arm-ball-str": (lambda: ThrowingArm(ball_mass="x"), "ball_mass"),
    "arm-ball-complex": (lambda: ThrowingArm(ball_mass=1j), "ball_mass"),
    "arm-torque-none": (lambda: ThrowingArm(torque_limits=None), "torque_limits"),
    "arm-gravity-inf": (lambda: ThrowingArm(gravity=math.inf), "gravity"),
    "arm-target-3": (lambda: ThrowingArm(target=(1.0, 2.0, 3.0)), "target"),
    "arm-half-width-0": (lambda: ThrowingArm(half_width=0.0), "half_width"),
    "arm-from-str": (lambda: ThrowingArm.from_scenario("x"), "ThrowScenario"),
    "arm-dynamics-complex": (lambda: A.dynamics(np.array([1j, 0, 0, 0]), np.zeros(2)), "x"),
    "arm-dynamics-shape": (lambda: A.dynamics(np.zeros(3), np.zeros(2)), "x"),
    "arm-dynamics-u": (lambda: A.dynamics(np.zeros(4), np.zeros(3)), "u"),
    "arm-dynamics-str": (lambda: A.dynamics("abcd", np.zeros(2)), "x"),
    "arm-dynamics-broadcast": (lambda: A.dynamics(np.zeros((3, 4)), np.zeros((2, 2))),
                               "broadcast"),
    "arm-jacobians-shape": (lambda: A.jacobians(np.zeros(2), np.zeros(2)), "x"),
    "arm-tip-shape": (lambda: A.tip(np.zeros(3)), "x"),
    "arm-flight-shape": (lambda: A.flight(np.zeros(5)), "x"),
    "arm-margin-complex": (lambda: A.goal_margin(np.zeros(4) * 1j), "x"),
    "arm-margin-str": (lambda: A.goal_margin("x"), "x"),
    "ts-toml-int": (lambda: ThrowScenario.from_toml(123), "path"),
    "ts-toml-none": (lambda: ThrowScenario.from_toml(None), "path"),
    "ts-toml-empty": (lambda: ThrowScenario.from_toml(""), "empty"),
    "ts-dict-none": (lambda: ThrowScenario.from_dict(None), "table"),
    "ts-dict-list": (lambda: ThrowScenario.from_dict([1]), "table"),
    "ts-dict-system": (lambda: ThrowScenario.from_dict({"system": "climbing"}), "system"),
    "ts-dict-section-list": (lambda: ThrowScenario.from_dict({"arm": [1]}), "[arm]"),
    "ts-replace-bad": (lambda: T.replace(arm={"gravity": "x"}), "arm.gravity"),
    "ts-replace-not-table": (lambda: T.replace(arm=5), "arm"),
    "ts-replace-unknown": (lambda: T.replace(foo={}), "foo"),
    "ts-replace-key": (lambda: T.replace(arm={"foo": 1}), "arm.foo"),
    "ts-nominal-3": (lambda: T.replace(nominal={"release": [1, 2, 3]}), "nominal.release"),
    "ts-start-nan": (lambda: T.replace(start={"state": [np.nan, 0, 0, 0]}), "start.state"),
    "check-throw-str": (lambda: check_throw("throw"), "ThrowScenario"),
    "rc-dict-list": (lambda: RouteConfig.from_dict([1]), "table"),
    "rc-dict-none": (lambda: RouteConfig.from_dict(None), "table"),
    "rc-toml-int": (lambda: RouteConfig.from_toml(5), "path"),
    "rc-toml-empty": (lambda: RouteConfig.from_toml(""), "empty"),
    "rc-field-list": (lambda: RouteConfig.from_dict({"field": [1]}), "field"),
    "rc-field-nested": (lambda: RouteConfig.from_dict({"field": {"pegs": [[[1, 2]], [0, 0]]}}),
                        "field.pegs[0]"),
    "rc-generate-str": (lambda: RouteConfig.from_dict({"field": {"generate": "x"}}),
                        "field.generate"),
    "rc-route-str": (lambda: RouteConfig.from_dict({"field": {"pegs": [[0, 0], [1, 0]]},
                                                    "route": "x"}), "route"),
    "rp-resolution-str": (lambda: RouteParams(resolution="ab"), "route.resolution"),
    "rp-resolution-float": (lambda: RouteParams(resolution=(1.5, 2)), "route.resolution"),
    "rp-jitter-complex": (lambda: RouteParams(jitter=1j), "route.jitter"),
    "rp-samples-str": (lambda: RouteParams(samples="10"), "route.samples"),
    "gp-n-str": (lambda: GenerateParams(n="5"), "field.generate.n"),
    "gp-width-nan": (lambda: GenerateParams(width=np.nan), "field.generate.width"),
    "fp-pegs-none": (lambda: FieldParams(pegs=None), "field.pegs"),
    "fp-start-str": (lambda: FieldParams(pegs=((0, 0), (1, 0)), start="0"), "field.start"),
    "field-pegs-str": (lambda: Field("ab", 0, 1), "pegs"),
    "field-pegs-1d": (lambda: Field(np.zeros(4), 0, 1), "pegs"),
    "field-pegs-complex": (lambda: Field(PEGS * 1j, 0, 1), "pegs"),
    "field-pegs-huge": (lambda: Field(np.array([[0.0, 0], [1e300, 0]]), 0, 1), "field.pegs"),
    "field-start-str": (lambda: Field(PEGS, "a", 1), "field.start"),
    "field-start-float": (lambda: Field(PEGS, 0.5, 1), "field.start"),
    "field-start-none": (lambda: Field(PEGS, None, 1), "field.start"),
    "field-from-dict-empty": (lambda: Field.from_dict({}), ""),
    "field-offset-index": (lambda: Field(PEGS, 0, 1).offset(5, 0), "i"),
    "field-many-pegs": (lambda: Field(np.arange(2 * 40000.0).reshape(-1, 2), 0, 1),
                        "field.pegs"),
}


@pytest.mark.parametrize("case", sorted(API))
def test_api_misuse_raises_only_package_errors(case):
    call, match = API[case]
    t0 = time.perf_counter()
    with pytest.raises(RobustJumpError) as info:
        call()
    assert time.perf_counter() - t0 < 10.0
    assert isinstance(info.value, (ValueError, TypeError, RuntimeError, OSError))
    assert match in str(info.value), str(info.value)
    assert len(str(info.value)) <= 400
