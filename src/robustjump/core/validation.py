r"""Monte-Carlo validation of plans: how often does the transition really succeed?

For every plan, on any :class:`~robustjump.core.maneuver.Maneuver`, :func:`validate_plans`
estimates the success probability (goal margin :math:`\le 0` at the transition state)
under the sweeps of :class:`~robustjump.core.validation_settings.ValidationSettings`, open
loop and with a time-varying LQR along the plan (:mod:`robustjump.core.tvlqr`).  The noisy
motions are simulated by :mod:`robustjump.core.montecarlo`; every probability carries a
confidence interval (:mod:`robustjump.core.stats`).

Models
------
Transition timing
    The transition is commanded at the middle of the plan's window,
    :math:`t_c = (\text{window\_start\_index} + \text{window\_steps}/2)\,dt`; the actual
    instant is :math:`t_c + \Delta`, :math:`\Delta \sim U(-J, J)`.
Digital controller at f Hz
    The controller acts only at its sample instants, whose phase relative to the plan is
    unknown (uniform over one period).  It issues the transition at the sample instant
    nearest :math:`t_c`, so :math:`\Delta \sim U(-\tfrac1{2f}, \tfrac1{2f})` (5 Hz: +-0.1 s).
    Only the transition command is quantised; the input keeps the plan's step ``dt``.
Noise
    Input noise, initial-state error and measurement noise as in
    :mod:`robustjump.core.montecarlo`.
Controllers
    The noisy curve is computed open loop, with the time-varying LQR and (``mpc``) with the
    receding-horizon re-synthesis of :mod:`robustjump.core.mpc`; the three meet the same
    draws.  The report names the plan and controller with the best lower confidence bound
    at ``objective_jitter``
    (:meth:`~robustjump.core.validation_report.ValidationReport.recommendation`).

Random numbers come from ``numpy.random.SeedSequence(seed)``: every plan gets a child
sequence keyed by its label and every sweep point a child of that, so the same seed gives
the same numbers whatever other plans are present.  Within one noisy curve the noise
realisations are shared by all points and by the open and closed loops (common random
numbers: the curves differ only through what they vary).
"""

from __future__ import annotations

import math
import zlib
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from robustjump.core import checks
from robustjump.core.maneuver import Maneuver, input_bounds
from robustjump.core.montecarlo import (
    TIME_SLACK,
    NoiseModel,
    SampleBatch,
    SuccessCheck,
    estimate_success,
    seed_child,
    simulate_batch,
    transition_states,
)
from robustjump.core.mpc import design_mpc
from robustjump.core.plan import Plan
from robustjump.core.stats import SuccessEstimate
from robustjump.core.tvlqr import TimeVaryingLQR, design_tvlqr
from robustjump.core.validation_report import PlanValidation, ValidationReport
from robustjump.core.validation_settings import ValidationSettings
from robustjump.errors import ConfigError

__all__ = [
    "ValidationSettings",
    "PlanValidation",
    "ValidationReport",
    "count_points",
    "validate_plan",
    "validate_plans",
]

FloatArray = np.ndarray
Progress = Callable[[int], None]


def _usable(values: Sequence[float], limit: float) -> tuple[float, ...]:
    """The values a plan can be evaluated at: transition instants may not precede its start."""
    return tuple(v for v in values if v <= limit * (1.0 + TIME_SLACK) + TIME_SLACK)


def _plan_points(plan: Plan, s: ValidationSettings) -> tuple[tuple[float, ...],
                                                                tuple[float, ...]]:
    limit = plan.detach_time
    half = 0.5 * plan.window_duration
    extra: list[float] = []
    for v in (half, s.objective_jitter):
        if v > 0 and not any(abs(j - v) < 1e-12 for j in [*s.jitter, *extra]):
            extra.append(v)
    jit = _usable(sorted([*s.jitter, *extra]), limit)
    rates = tuple(f for f in s.controller_rates if _usable([0.5 / f], limit))
    return jit, rates


def count_points(plans: Sequence[Plan], settings: ValidationSettings) -> int:
    """Number of Monte-Carlo points :func:`validate_plans` evaluates (for a progress bar)."""
    checks.instance(settings, "settings", ValidationSettings)
    total = 0
    for p in plans:
        jit, rates = _plan_points(p, settings)
        total += (3 * len(jit) + len(rates) + 2 * len(settings.torque_noise_levels)
                  + 1 + len(settings.measurement_noise_scales))
        if settings.mpc:
            total += len(jit) * (1 if settings.mpc_samples >= settings.samples else 3)
    return total


def _plan_seed(seed: int, label: str) -> np.random.SeedSequence:
    return np.random.SeedSequence(seed, spawn_key=(zlib.crc32(label.encode("utf-8")),))


def validate_plan(
    system: Maneuver,
    plan: Plan,
    settings: ValidationSettings,
    check: SuccessCheck | None = None,
    progress: Progress | None = None,
) -> PlanValidation:
    """Run every sweep of ``settings`` on one plan.

    Parameters
    ----------
    system : Maneuver
    plan : Plan
        Its ``start`` and ``torque`` are used (its states are re-integrated with the scheme
        of the noisy motions, the last input held); its ``label`` keys the random streams.
    settings : ValidationSettings
    check : callable, optional
        ``check(x) -> bool array`` on transition states of shape (k, n); by default
        ``system.goal_margin(x) <= 0``.
    progress : callable, optional
        Called with the number of points just finished.

    Returns
    -------
    PlanValidation
    """
    checks.maneuver(system, "system")
    checks.instance(plan, "plan", Plan)
    checks.instance(settings, "settings", ValidationSettings)
    checks.callback(check, "check")
    checks.callback(progress, "progress")
    s = settings
    s.check_system(system)
    n = s.samples
    tick = progress if progress is not None else (lambda _k: None)
    t_c = plan.detach_time
    jit, rates = _plan_points(plan, s)
    nj = min(s.noise_jitter, t_c)
    j_max = max([*jit, *(0.5 / f for f in rates), nj])
    dt = plan.dt
    first = max(0, int(math.floor((t_c - j_max) / dt + 1e-9)) - 1)
    last = int(math.ceil((t_c + j_max) / dt - 1e-9)) + 1
    seeds = _plan_seed(s.seed, plan.label).spawn(5)

    def est(states: FloatArray) -> SuccessEstimate:
        return estimate_success(system, states, s.confidence, s.ci_method, check)

    def draws(ss: np.random.SeedSequence, half: float) -> FloatArray:
        rng = np.random.default_rng(ss)
        return t_c + rng.uniform(-half, half, n) if half > 0 else np.full(n, t_c)

    def at(batch: SampleBatch, times: FloatArray) -> FloatArray:
        return transition_states(system, batch, times, s.substeps)

    # ---- noise-free: one nominal motion shared by every sample
    nominal, X, u = SampleBatch.nominal(system, plan, first, last, s.substeps)
    noise_free = []
    for ss, J in zip(seeds[0].spawn(len(jit)), jit, strict=True):
        noise_free.append(est(at(nominal, draws(ss, J))))
        tick(1)
    rate_est = []
    for ss, f in zip(seeds[1].spawn(len(rates)), rates, strict=True):
        rate_est.append(est(at(nominal, draws(ss, 0.5 / f))))
        tick(1)

    # ---- closed loop along the plan (nominal extended by the held input)
    ctrl = design_tvlqr(system, X, u, dt, s.lqr)

    def noisy_pair(ss: np.random.SeedSequence, noise: NoiseModel, halves: Sequence[float],
                   loops: Sequence[bool]) -> tuple[list[list[SuccessEstimate]], list[SampleBatch]]:
        swing_ss, *point_ss = ss.spawn(1 + len(halves))
        results: list[list[SuccessEstimate]] = []
        batches = []
        for closed in loops:
            # without any noise both loops follow the plan exactly: reuse the nominal motion
            batch = nominal if noise.is_zero else simulate_batch(
                system, plan, n, last, noise, swing_ss, ctrl if closed else None, first,
                s.substeps)
            row = []
            for pss, J in zip(point_ss, halves, strict=True):
                row.append(est(at(batch, draws(pss, J))))
                tick(1)
            results.append(row)
            batches.append(batch)
        return results, batches

    (noisy_open, noisy_closed), (b_open, b_closed) = noisy_pair(
        seeds[2], s.noise, jit, (False, True))
    by_controller: dict[str, tuple[SuccessEstimate, ...]] = {}
    mpc_info: dict[str, Any] = {}
    n_cmp = min(n, s.mpc_samples) if s.mpc else 0
    if s.mpc:
        by_controller, mpc_info = _compare(
            system, plan, s, ctrl, seeds[2], jit, (first, last), n_cmp,
            {"open_loop": b_open, "tvlqr": b_closed} if n_cmp == n else {}, est, tick)
    k_c = min(max(int(round(t_c / dt)) - first, 0), b_open.states.shape[0] - 1)
    x_ref = X[first + k_c]
    err_o = b_open.states[k_c] - x_ref
    err_c = b_closed.states[k_c] - x_ref
    lo, hi = input_bounds(system)
    tracking = {
        "step": first + k_c,
        "open_loop_rms": np.sqrt(np.mean(err_o**2, axis=0)).tolist(),
        "closed_loop_rms": np.sqrt(np.mean(err_c**2, axis=0)).tolist(),
        "closed_loop_max_abs_command": b_closed.max_abs_command,
        "closed_loop_saturated_fraction": b_closed.saturated_fraction,
        "input_lower": lo.tolist(),
        "input_upper": hi.tolist(),
    }
    del b_open, b_closed

    torque_open, torque_closed = [], []
    for ss, sig in zip(seeds[3].spawn(len(s.torque_noise_levels)), s.torque_noise_levels,
                       strict=True):
        (o, c), _ = noisy_pair(ss, NoiseModel(torque_noise=sig), [nj], (False, True))
        torque_open.append(o[0])
        torque_closed.append(c[0])

    meas_ss = seeds[4].spawn(1 + len(s.measurement_noise_scales))
    (mo,), _ = noisy_pair(meas_ss[0], NoiseModel(s.torque_noise, s.initial_error),
                          [nj], (False,))
    meas_closed = []
    for ss, scale in zip(meas_ss[1:], s.measurement_noise_scales, strict=True):
        noise = NoiseModel(s.torque_noise, s.initial_error,
                           tuple(scale * v for v in s.measurement_noise))
        (c,), _ = noisy_pair(ss, noise, [nj], (True,))
        meas_closed.append(c[0])

    gain = np.max(np.abs(ctrl.gains), axis=0)  # (m, n)
    return PlanValidation(
        plan=plan,
        jitter_limit=t_c,
        jitter=jit,
        noise_free=tuple(noise_free),
        rates=rates,
        rate_estimates=tuple(rate_est),
        noisy_open=tuple(noisy_open),
        noisy_closed=tuple(noisy_closed),
        torque_levels=s.torque_noise_levels,
        torque_open=tuple(torque_open),
        torque_closed=tuple(torque_closed),
        noise_jitter=nj,
        measurement_scales=s.measurement_noise_scales,
        measurement_open=mo[0],
        measurement_closed=tuple(meas_closed),
        tracking=tracking,
        controller={"riccati_residual": ctrl.riccati_residual,
                    "min_eigenvalue": ctrl.min_eigenvalue,
                    "max_abs_gain": (gain[0] if gain.shape[0] == 1 else gain).tolist(),
                    "steps": ctrl.steps},
        samples=n,
        by_controller=by_controller,
        comparison_samples=n_cmp,
        mpc=mpc_info,
    )


def _compare(
    system: Maneuver, plan: Plan, s: ValidationSettings, lqr: TimeVaryingLQR,
    ss: np.random.SeedSequence, jit: Sequence[float], steps: tuple[int, int], n: int,
    reuse: dict[str, SampleBatch], est: Callable[[FloatArray], SuccessEstimate],
    tick: Progress,
) -> tuple[dict[str, tuple[SuccessEstimate, ...]], dict[str, Any]]:
    """The noisy curve of the open loop, the LQR and the MPC on the same ``n`` samples.

    The draws are those of the noisy curve (children of ``ss``); with ``n`` equal to the
    validation's samples the open and LQR batches of that curve are ``reuse``-d.
    """
    first, last = steps
    swing_ss = seed_child(ss, 0)
    point_ss = [seed_child(ss, 1 + i) for i in range(len(jit))]
    t_c = plan.detach_time
    mpc = design_mpc(system, lqr, plan.window_start_index, plan.window_steps,
                     s.mpc_settings)
    out: dict[str, tuple[SuccessEstimate, ...]] = {}
    for name, ctrl in (("open_loop", None), ("tvlqr", lqr), ("mpc", mpc)):
        batch = reuse.get(name)
        if batch is None:
            batch = simulate_batch(system, plan, n, last, s.noise, swing_ss, ctrl, first,
                                   s.substeps)
        row = []
        for pss, J in zip(point_ss, jit, strict=True):
            rng = np.random.default_rng(pss)
            times = t_c + rng.uniform(-J, J, n) if J > 0 else np.full(n, t_c)
            row.append(est(transition_states(system, batch, times, s.substeps)))
            if name == "mpc" or not reuse:
                tick(1)
        out[name] = tuple(row)
    info = {"first_step": mpc.first, "end_step": mpc.end, **mpc.settings.to_dict(),
            **mpc.counts()}
    return out, info


def validate_plans(
    system: Maneuver,
    plans: Sequence[Plan],
    settings: ValidationSettings,
    progress: Progress | None = None,
    check: SuccessCheck | None = None,
) -> ValidationReport:
    """Validate every plan on ``system`` (see :func:`validate_plan`).

    Parameters
    ----------
    system : Maneuver
    plans : sequence of Plan
        Distinct labels (they key the random streams and the report).
    settings : ValidationSettings
    progress : callable, optional
        Called with the number of points just finished (:func:`count_points` in all).
    check : callable, optional
        See :func:`validate_plan`.
    """
    checks.maneuver(system, "system")
    checks.instance(settings, "settings", ValidationSettings)
    checks.callback(progress, "progress")
    checks.callback(check, "check")
    if not plans:
        raise ConfigError("plans must hold at least one plan")
    labels = [p.label for p in plans]
    if len(set(labels)) != len(labels):
        raise ConfigError(f"plans must have distinct labels, got {labels}")
    settings.check_system(system)
    out = tuple(validate_plan(system, p, settings, check, progress) for p in plans)
    lo, hi = input_bounds(system)
    info = {"state_names": list(system.state_names), "input_names": list(system.input_names),
            "input_lower": lo.tolist(), "input_upper": hi.tolist()}
    return ValidationReport(settings=settings, plans=out, system=info)
