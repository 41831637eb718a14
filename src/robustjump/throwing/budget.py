"""Estimates of the memory and time a throw's sizes ask for, checked before any work.

The sizes of a :class:`~robustjump.throwing.scenario.ThrowScenario` (the control steps of
the longest window, the smoothest swing's collocation, the free-fall carry search, the
continuous checks) and of the Monte-Carlo run are turned into order-of-magnitude
estimates and checked against the limits of :mod:`robustjump.core.limits`; the error
names the key.  The collocation is solved by SLSQP, whose every iteration is one dense
compiled call that Ctrl-C cannot interrupt, so its size is also held to the limit on an
uninterruptible call (``ROBUSTJUMP_MAX_BLOCKING_SECONDS``).
"""

from __future__ import annotations

import numpy as np

from robustjump.core import checks, limits
from robustjump.errors import ConfigError
from robustjump.throwing.arm import ThrowingArm
from robustjump.throwing.release import LONGER_SWINGS
from robustjump.throwing.scenario import ThrowScenario

__all__ = ["check_throw", "collocation_size"]

#: Longest swing horizon of the collocation, s (the longer swings the automatic release
#: tries too), and control steps per collocation segment
#: (:func:`robustjump.throwing.swing.smoothest_swing`'s defaults).
_SWING_HORIZON = max(0.8, *LONGER_SWINGS)
_HOLD = 4
#: SLSQP: seconds per cubed size of one iteration, iterations per solve, solves per run.
_SLSQP_S = 1e-9
_SLSQP_ITERATIONS = 300
_SLSQP_SOLVES = 12
#: The carry search: parabolas tried, time span searched (s), bytes and seconds per sample.
_PARABOLAS = 36 * 16 * 2
_CARRY_SPAN = 2.4
_CARRY_BYTES = 400
_CARRY_S = 1.5e-5
#: Bytes and seconds per control step of the synthesis, SCP and certification.
_STEP_BYTES = 4096
_STEP_S2 = 1e-5
#: Sampling step of the continuous checks of a window, s, and bytes per sample.
_CHECK_STEP = 1e-4
_CHECK_BYTES = 256
#: Bytes and seconds per Monte-Carlo sample.
_SAMPLE_BYTES = 512
_SAMPLE_S = 2e-5


def collocation_size(dt: float) -> tuple[int, int]:
    """Unknowns and equality constraints of the longest swing's collocation at step ``dt``."""
    segments = max(2, int(round(_SWING_HORIZON / (_HOLD * checks.step_length(dt)))))
    return 2 * segments + 4 * (segments - 1), 4 * segments


def check_throw(scenario: ThrowScenario, *, samples: int = 2000,
                samples_at_delay_max: int = 100_000, delays: int = 11) -> None:
    """Refuse a throw whose sizes ask for more memory or time than the limits.

    Parameters
    ----------
    scenario : ThrowScenario
    samples : int
        Monte-Carlo samples per point of the success curves.
    samples_at_delay_max : int
        Samples of the success rate at ``release.delay_max``.
    delays : int
        Points of the success curves.

    Raises
    ------
    ResourceLimitError
        Naming the key, the estimate and the limit.
    ConfigError
        If a given ``nominal.release`` does not land the ball in the basket.
    """
    if not isinstance(scenario, ThrowScenario):
        raise ConfigError(f"scenario must be a ThrowScenario, got {type(scenario).__name__}")
    samples = checks.integer(samples, "samples", 1)
    samples_at_delay_max = checks.integer(samples_at_delay_max, "samples_at_delay_max", 1)
    delays = checks.integer(delays, "delays", 1)
    if not scenario.nominal.automatic:
        x = ThrowingArm.from_scenario(scenario).goal_margin(
            np.asarray(scenario.nominal.release, float))
        if not float(x) <= 0.0:
            raise ConfigError(f"nominal.release = {list(scenario.nominal.release)} does not land "
                              f"the ball in the basket (misses by {float(x):.3g} m)")
    syn = scenario.synthesis
    dt = float(syn.dt)
    steps = float(syn.max_window) / dt
    limits.require("synthesis.max_window / synthesis.dt", count=steps,
                   nbytes=steps * _STEP_BYTES, seconds=steps * steps * _STEP_S2)
    checked = float(syn.max_window) / _CHECK_STEP
    limits.require("synthesis.max_window (continuous checks every 1e-4 s)", count=checked,
                   nbytes=checked * _CHECK_BYTES, seconds=checked * 2e-5)
    unknowns, equations = collocation_size(dt)
    size = float(unknowns + equations)
    per_iteration = size**3 * _SLSQP_S
    limits.require(
        f"synthesis.dt = {dt:g} (the smoothest swing's collocation: {unknowns} unknowns, "
        f"{equations} constraints)", count=size, nbytes=8.0 * size * size * 4,
        seconds=per_iteration * _SLSQP_ITERATIONS * _SLSQP_SOLVES, blocking=per_iteration)
    carry = _CARRY_SPAN / (0.5 * dt)
    limits.require("synthesis.dt (the free-fall carry search)", count=carry,
                   nbytes=carry * _CARRY_BYTES, seconds=carry * _PARABOLAS * _CARRY_S)
    total = float(samples) * delays + float(samples_at_delay_max)
    limits.require("Monte-Carlo samples", count=total,
                   nbytes=max(float(samples), float(samples_at_delay_max)) * _SAMPLE_BYTES,
                   seconds=total * 3 * _SAMPLE_S)
