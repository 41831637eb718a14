"""Figure 10: Monte-Carlo probabilities of missing peg B, one figure per question.

Each figure function takes the content of ``validation.json`` (the mapping returned by
:meth:`robustjump.core.validation_report.ValidationReport.summary`) and draws the failure
probability ``1 - P(catch)`` on a log axis, so that 99 %, 99.9 % and 100 % are told apart:
the confidence intervals as bands, a line at the resolution the sample count allows (one
failure in n samples), and the points without a single failure on a floor below it.

* :func:`figure_jitter` -- against the detach jitter J, noise-free and under the noise model;
* :func:`figure_controller_rate` -- against the rate of a digital controller that commands
  the detach;
* :func:`figure_torque_noise` -- against the torque-noise level;
* :func:`figure_measurement_noise` -- against the measurement-noise scale.

Each shows only the plans that matter for its question (:data:`QUESTION_PLANS`; plans of
other names, e.g. plan files, are always shown); the full table stays in
``validation.json``.  Every controller the file holds for a curve (``open_loop``,
``closed_loop`` and any other) is drawn, each with its own line style.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

from robustjump.core import checks
from robustjump.errors import ConfigError
from robustjump.plots.base import axes_or_new, data_keys, new_figure, reads_table
from robustjump.plots.style import (
    DPI,
    PLAN_NAMES,
    add_legend,
    axis_label,
    plan_colour,
    plan_name,
    save_figure,
    settle_layout,
    styled,
)

__all__ = [
    "QUESTION_PLANS",
    "VALIDATION_FIGURES",
    "controllers",
    "failure_axis",
    "failure_floor",
    "figure_controller_rate",
    "figure_jitter",
    "figure_measurement_noise",
    "figure_torque_noise",
    "plot_failure",
    "save_validation_figures",
    "shown_plans",
]

#: The plans each question shows, when present: the windows for the noise-free questions
#: (a full swing follows its window there), the plans a robot flies under noise.
QUESTION_PLANS: dict[str, tuple[str, ...]] = {
    "jitter": ("arbitrary", "most_robust", "most_precise", "non_convex", "global"),
    "noise": ("most_robust", "most_robust_full", "most_precise", "non_convex", "global_full"),
}

#: The files :func:`save_validation_figures` writes (without suffix), by question.
VALIDATION_FIGURES: dict[str, str] = {
    "jitter": "fig10_success_vs_jitter",
    "controller_rate": "fig10b_controller_rate",
    "torque_noise": "fig10c_torque_noise",
    "measurement_noise": "fig10d_measurement_noise",
}

_CONTROLLER_NAMES = {"open_loop": "open loop", "closed_loop": "TVLQR", "mpc": "MPC"}
_STYLES = {"open_loop": "--", "closed_loop": "-", "mpc": "-."}
_MORE_STYLES = (":", (0, (5, 1, 1, 1)), (0, (1, 2)))


def _plans(data: Any, *paths: str) -> None:
    """Refuse ``data`` unless it is a validation file's content: ``plans`` a table of
    tables, and every dotted key of ``paths`` present."""
    data_keys(data, "data", "plans", *paths)
    plans = data["plans"]
    if not isinstance(plans, Mapping) or not all(isinstance(v, Mapping)
                                                 for v in plans.values()):
        raise ConfigError("data: plans must be a table of plan entries")


def shown_plans(data: Mapping[str, Any], question: str) -> list[str]:
    """The plans of ``data`` a question shows (all of them when none of its own is there).

    Parameters
    ----------
    data : mapping
        The content of ``validation.json``.
    question : {"jitter", "noise"}
    """
    _plans(data)
    checks.choice(question, "question", tuple(QUESTION_PLANS))
    names = list(data["plans"])
    wanted = QUESTION_PLANS[question]
    own = [n for n in wanted if n in names]
    other = [n for n in names if n not in PLAN_NAMES]
    return own + other if own or other else names


def controllers(block: Mapping[str, Any]) -> list[str]:
    """The controllers of one block of a plan's entry: the keys holding success rates."""
    if not isinstance(block, Mapping):
        raise ConfigError(f"block must be a mapping, got {type(block).__name__}")
    return [k for k, v in block.items() if isinstance(v, Mapping) and "success_rate" in v]


def _controller_name(key: str) -> str:
    return _CONTROLLER_NAMES.get(key, key.replace("_", " "))


def _controller_style(key: str, keys: Sequence[str]) -> Any:
    if key in _STYLES:
        return _STYLES[key]
    extra = [k for k in keys if k not in _STYLES]
    return _MORE_STYLES[extra.index(key) % len(_MORE_STYLES)]


def _samples(data: Mapping[str, Any]) -> int:
    return int(data["settings"]["samples"])


def failure_floor(samples: int) -> float:
    """Where points without a failure in ``samples`` are drawn (below the resolution)."""
    samples = checks.integer(samples, "samples", 1)
    return 0.3 / samples


def failure_axis(ax: Axes, samples: int, lowest: int | None = None) -> Line2D:
    """Log axis of the failure probability; the resolution line at one failure in n.

    Parameters
    ----------
    ax : Axes
    samples : int
        Samples per point: the resolution line is at ``1 / samples``.
    lowest : int, optional
        The largest sample count of any point drawn (the axis reaches below its floor).

    Returns
    -------
    Line2D
        The resolution line.
    """
    checks.instance(ax, "ax", Axes)
    ax.set_yscale("log")
    ax.set_ylim(0.15 / max(samples, lowest or 0), 1.5)
    ax.yaxis.set_major_locator(LogLocator(base=10.0))
    ax.yaxis.set_minor_formatter(NullFormatter())
    ax.yaxis.set_major_formatter(FuncFormatter(
        lambda v, _pos: f"{100.0 * v:.10g} %" if v <= 1.0 + 1e-12 else ""))
    ax.set_ylabel(axis_label("failure probability 1 − P(catch)", "%"))
    return ax.axhline(1.0 / samples, color="0.3", lw=0.9, ls=(0, (1, 1.5)),
                      label=f"resolution: 1 failure in {samples} samples")


@reads_table("validation.json (a success-rate curve)")
def plot_failure(
    ax: Axes,
    x: Sequence[float],
    curve: Mapping[str, Any],
    samples: int,
    *,
    colour: str,
    ls: Any = "-",
    label: str | None = None,
    band: bool = True,
) -> dict[str, Any]:
    """One curve of failure probability: the line, its interval as a band, zero-failure marks.

    Points without a failure lie on a floor below the resolution line, drawn as open
    down-pointing triangles; the band reaches from the interval's lower end (at least the
    floor) to its upper end.

    Returns
    -------
    dict
        ``"line"``, ``"band"`` (when drawn) and ``"zero"`` (when a point has no failure).
    """
    checks.instance(ax, "ax", Axes)
    xs = np.asarray(x, float)
    fail = 1.0 - np.asarray(curve["success_rate"], float)
    floor = failure_floor(samples)
    y = np.maximum(fail, floor)
    out: dict[str, Any] = {}
    (out["line"],) = ax.plot(xs, y, ls=ls, color=colour, marker="o", ms=3, label=label)
    if band and xs.size:
        lo = np.maximum(1.0 - np.asarray(curve["ci_high"], float), floor)
        hi = np.maximum(1.0 - np.asarray(curve["ci_low"], float), floor)
        out["band"] = ax.fill_between(xs, lo, hi, color=colour, alpha=0.15, lw=0,
                                      label="_interval")
    zero = fail <= 0.0
    if np.any(zero):
        out["zero"] = ax.plot(xs[zero], np.full(int(zero.sum()), floor), "v", ms=6,
                              mfc="white", mec=colour, label="_no failure")[0]
    return out


def _proxies(plans: Iterable[str], all_plans: Sequence[str],
             ctrl: Sequence[str] = ()) -> list[Line2D]:
    """Legend entries: one per plan (its colour), one per controller (its line style)."""
    out = [Line2D([], [], color=plan_colour(n, all_plans), lw=2, label=plan_name(n))
           for n in plans]
    out += [Line2D([], [], color="k", ls=_controller_style(k, ctrl), lw=1.3,
                   label=_controller_name(k)) for k in ctrl]
    return out


def _common_entries(resolution: Line2D, samples: int) -> list[Any]:
    zero = Line2D([], [], ls="none", marker="v", ms=6, mfc="white", mec="k",
                  label=f"no failure in {samples} samples (on the floor)")
    band = Line2D([], [], color="0.6", lw=6, alpha=0.4, label="95 % confidence interval")
    return [resolution, zero, band]


def _jitter_panel(ax: Axes, data: Mapping[str, Any]) -> list[Any]:
    n = _samples(data)
    names = shown_plans(data, "jitter")
    res = failure_axis(ax, n)
    for name in names:
        p = data["plans"][name]
        if not p["jitter"]:
            continue
        c = plan_colour(name, names)
        plot_failure(ax, p["jitter"], p, n, colour=c, label="_" + name)
        if p["window_steps"] > 0:
            ax.axvline(p["half_window"], color=c, ls=":", lw=1.0, label="_half window")
    ax.set_xlabel(axis_label("detach jitter J: the detach uniform in ±J about the window's "
                             "middle", "s"))
    ax.set_title("noise-free")
    half = Line2D([], [], color="k", ls=":", lw=1.0, label="half of the plan's window")
    return [*_proxies(names, names), half, *_common_entries(res, n)]


def _noisy_panel(ax: Axes, data: Mapping[str, Any], key: str, xkey: str) -> tuple[
        list[Any], list[str]]:
    n = _samples(data)
    names = shown_plans(data, "noise")
    res = failure_axis(ax, n)
    keys: list[str] = []
    for name in names:
        block = data["plans"][name][key]
        for k in controllers(block):
            if k not in keys:
                keys.append(k)
    for name in names:
        block = data["plans"][name][key]
        c = plan_colour(name, names)
        x = block[xkey]
        for k in controllers(block):
            curve = block[k]
            ls = _controller_style(k, keys)
            if isinstance(curve["success_rate"], list):
                if len(x):
                    plot_failure(ax, x, curve, n, colour=c, ls=ls, label=f"_{name} {k}",
                                 band=k != "open_loop")
            else:  # one estimate that does not depend on x: a level
                f = max(1.0 - float(curve["success_rate"]), failure_floor(n))
                ax.axhline(f, color=c, ls=ls, lw=0.9, label=f"_{name} {k}")
    return [*_proxies(names, names, keys), *_common_entries(res, n)], keys


def _noise_text(data: Mapping[str, Any]) -> str:
    noise = data["settings"]["noise"]
    ie, mn = noise["initial_error"], noise["measurement_noise"]
    return (f"σ_τ = {noise['torque_noise']:g} N m per step, initial error std "
            f"({ie[0]:g} rad, {ie[1]:g} rad/s),\nmeasurement std ({mn[0]:g} rad, "
            f"{mn[1]:g} rad/s)")


@styled
@reads_table("validation.json")
def figure_jitter(data: Mapping[str, Any]) -> Figure:
    """Failure against the detach jitter: noise-free (left) and under the noise model (right).

    Returns
    -------
    Figure
    """
    _plans(data, "settings.samples", "settings.noise")
    fig = new_figure((13.0, 5.6))
    left, right = fig.subplots(1, 2, sharey=True)
    add_legend(left, where="below", ncols=3, handles=_jitter_panel(left, data))
    handles, _ = _noisy_panel(right, data, "noisy_jitter", "jitter")
    right.set_xlabel(axis_label("detach jitter J", "s"))
    right.set_title("under the noise model:\n" + _noise_text(data), fontsize=8)
    add_legend(right, where="below", ncols=3, handles=handles)
    fig.suptitle(f"Probability of missing peg B against the detach jitter "
                 f"(Monte Carlo, {_samples(data)} samples per point)")
    settle_layout(fig)
    return fig


@styled
@reads_table("validation.json")
def figure_controller_rate(data: Mapping[str, Any], ax: Axes | None = None) -> Figure:
    """Failure, noise-free, when a controller at f Hz commands the detach (``±1/(2f)``).

    Returns
    -------
    Figure
    """
    _plans(data, "settings.samples")
    if ax is not None:
        checks.instance(ax, "ax", Axes)
    own = ax is None
    ax = axes_or_new(ax, (9.0, 5.0))
    n = _samples(data)
    names = shown_plans(data, "jitter")
    res = failure_axis(ax, n)
    for name in names:
        r = data["plans"][name]["controller_rate"]
        if r["rate_hz"]:
            plot_failure(ax, r["rate_hz"], r, n, colour=plan_colour(name, names),
                         label="_" + name)
    ax.set_xscale("log")
    ax.set_xlabel(axis_label("controller rate f: detach at the sample nearest the command, "
                             "±1/(2f)", "Hz"))
    ax.set_title(f"Probability of missing peg B when a digital controller commands the detach "
                 f"(noise-free, {n} samples per point)")
    add_legend(ax, where="right", handles=[*_proxies(names, names), *_common_entries(res, n)])
    fig = ax.figure
    assert isinstance(fig, Figure)
    if own:
        settle_layout(fig)
    return fig


@styled
@reads_table("validation.json")
def figure_torque_noise(data: Mapping[str, Any], ax: Axes | None = None) -> Figure:
    """Failure against the torque-noise level, for every controller of the file.

    Returns
    -------
    Figure
    """
    _plans(data, "settings.samples")
    if ax is not None:
        checks.instance(ax, "ax", Axes)
    own = ax is None
    ax = axes_or_new(ax, (9.0, 5.0))
    handles, _ = _noisy_panel(ax, data, "torque_noise", "sigma_tau")
    j = next((p["torque_noise"]["jitter"] for p in data["plans"].values()), 0.0)
    ax.set_xlabel(axis_label(r"torque noise $\sigma_\tau$ per control step", "N m"))
    ax.set_title(f"Probability of missing peg B under torque noise only (J = {j:g} s, "
                 f"{_samples(data)} samples per point)")
    add_legend(ax, where="right", handles=handles)
    fig = ax.figure
    assert isinstance(fig, Figure)
    if own:
        settle_layout(fig)
    return fig


@styled
@reads_table("validation.json")
def figure_measurement_noise(data: Mapping[str, Any], ax: Axes | None = None) -> Figure:
    """Failure against the measurement-noise scale; open loop (which measures nothing) level.

    Returns
    -------
    Figure
    """
    _plans(data, "settings.samples", "settings.noise.measurement_noise")
    if ax is not None:
        checks.instance(ax, "ax", Axes)
    own = ax is None
    ax = axes_or_new(ax, (9.0, 5.0))
    handles, _ = _noisy_panel(ax, data, "measurement_noise", "scale")
    sig = data["settings"]["noise"]["measurement_noise"]
    ax.set_xlabel(axis_label(f"measurement noise scale (1 = std {sig[0]:g} rad, "
                             f"{sig[1]:g} rad/s)", None))
    ax.set_title(f"Probability of missing peg B against the measurement noise "
                 f"({_samples(data)} samples per point)")
    add_legend(ax, where="right", handles=handles)
    fig = ax.figure
    assert isinstance(fig, Figure)
    if own:
        settle_layout(fig)
    return fig


def save_validation_figures(
    data: Mapping[str, Any],
    out_dir: str | Path,
    formats: Iterable[str] = ("png",),
    dpi: float = DPI,
) -> list[Path]:
    """Draw the four figures of :data:`VALIDATION_FIGURES` and save them into ``out_dir``.

    Returns
    -------
    list of Path
        The files written.
    """
    _plans(data, "settings.samples", "settings.noise.measurement_noise")
    checks.path(out_dir, "out_dir")
    out = Path(out_dir)
    fmts = list(formats)
    written: list[Path] = []
    for question, draw in (("jitter", figure_jitter), ("controller_rate",
                           figure_controller_rate), ("torque_noise", figure_torque_noise),
                           ("measurement_noise", figure_measurement_noise)):
        fig = draw(data)
        written += save_figure(fig, out / f"{VALIDATION_FIGURES[question]}.png", fmts, dpi)
    return written
