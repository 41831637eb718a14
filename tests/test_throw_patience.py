"""Throws whose torques cannot follow any swing the collocation tries: refused in seconds as
a failed search (``synthesis.swing_patience``), not after minutes, and never by a claim of
unreachability; and the patience changes no swing that arrives."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hostile.util import assert_refused, run_batch
from threadpoolctl import threadpool_limits

from robustjump.core import integrate
from robustjump.errors import ConfigError, UnreachableError
from robustjump.throwing.arm import ThrowingArm
from robustjump.throwing.release import release_candidates
from robustjump.throwing.scenario import ThrowScenario
from robustjump.throwing.swing import SWING_PATIENCE, SwingNotFound, smoothest_swing

HANGING = [-math.pi / 2, 0.0, 0.0, 0.0]


@pytest.fixture(autouse=True)
def _one_blas_thread():
    """One BLAS thread, as in a throw run (SLSQP's small dense solves are slower on more)."""
    with threadpool_limits(limits=1, user_api="blas"):
        yield
#: Throws the torques cannot swing to any release state the collocation tries (the embedded
#: arm with weak torques, or with a heavy ball); no energy bound excludes them.
WEAK = {
    "torques-4-2": "[arm]\ntorque_limits = [4.0, 2.0]\n",
    "ball-140-kg": "[arm]\nball_mass = 140.0\n",
}


def test_weak_throws_are_refused_quickly_as_a_failed_search(tmp_path):
    argvs = []
    for name, text in WEAK.items():
        cfg = tmp_path / f"{name}.toml"
        cfg.write_text('system = "throw"\n' + text)
        argvs.append(["reproduce", "--config", str(cfg), "--out", str(tmp_path / name)])
    for name, res in zip(WEAK, run_batch(argvs, timeout=240.0), strict=True):
        # the hardening target is 10 s (bench_throw_refusals.py); 30 s does not flake
        assert_refused(res, 3, ("arm.torque_limits", "synthesis.swing_patience",
                                "not a proof"), seconds=30.0)
        assert "unreachable" not in res.lines()[0], name
        assert not (tmp_path / name).exists()


def _weak_goal() -> tuple[ThrowingArm, np.ndarray]:
    arm = ThrowingArm(torque_limits=(4.0, 2.0))
    return arm, release_candidates(arm, (30.0, 30.0))[0][0]


def test_patience_abandons_collocations_that_never_satisfy_the_dynamics():
    arm, goal = _weak_goal()
    with pytest.raises(SwingNotFound) as info:
        smoothest_swing(arm, HANGING, goal, 0.01, horizons=(0.6, 0.8), hold=10, patience=4)
    err = info.value
    assert isinstance(err, UnreachableError)  # exit 3, caught like every swing failure
    assert err.stalled == 2 and err.patience == 4 and err.tried == (0.6, 0.8)
    text = str(err)
    assert "synthesis.swing_patience = 4" in text and "not a proof" in text
    assert "arm.torque_limits = [4, 2]" in text and "closest" not in text
    # without patience a collocation runs to its end, and still does not arrive
    with pytest.raises(SwingNotFound) as info:
        smoothest_swing(arm, HANGING, goal, 0.01, horizons=(0.8,), hold=20, patience=0)
    assert info.value.stalled == 0 and "closest scaled arrival error" in str(info.value)
    assert "swing_patience" not in str(info.value)


ARMS = [ThrowingArm(), ThrowingArm(link_lengths=(0.6, 0.4), link_masses=(2.6, 0.8),
                                   torque_limits=(30.0, 12.0), gravity=3.71)]


@pytest.mark.parametrize("seed", range(len(ARMS)))
def test_patience_changes_no_swing_that_arrives(seed):
    """Goals reached by torques within the limits (piecewise constant over 0.05 s): the
    swing with the default patience is the swing without it, to the last bit."""
    arm = ARMS[seed]
    rng = np.random.default_rng(40 + seed)
    u = np.repeat(rng.uniform(-0.6, 0.6, (4, 2)) * np.asarray(arm.torque_limits), 5, axis=0)
    goal = integrate.rollout(arm, HANGING, u, 0.01, 4)[-1]
    kept = smoothest_swing(arm, HANGING, goal, 0.01, horizons=(0.2,), patience=SWING_PATIENCE)
    full = smoothest_swing(arm, HANGING, goal, 0.01, horizons=(0.2,), patience=0)
    assert kept.arrival_error <= 1e-6
    assert np.array_equal(kept.torque, full.torque) and kept.cost == full.cost


def test_the_default_patience_is_the_scenario_default():
    assert ThrowScenario.embedded().synthesis.swing_patience == SWING_PATIENCE
    assert ThrowScenario().synthesis.swing_patience == SWING_PATIENCE


@pytest.mark.parametrize("value", [-1, 1.5, "10", True, 301])
def test_bad_patience_is_refused_by_name(value):
    with pytest.raises(ConfigError, match="synthesis.swing_patience"):
        ThrowScenario.embedded().replace(synthesis={"swing_patience": value})
