"""Figure 10: Monte-Carlo success rates against detach jitter, open and closed loop.

Every function takes the content of ``validation.json`` (the mapping returned by
:meth:`robustjump.core.validation.ValidationReport.to_dict`) and an optional ``ax`` (a new figure
when omitted), and returns a dict of the artists it drew, keyed ``"<plan>/<what>"``.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
from matplotlib.axes import Axes

__all__ = [
    "plot_success_vs_jitter",
    "plot_open_vs_closed",
    "plot_torque_noise_sweep",
    "plot_measurement_noise_sweep",
    "save_validation_figure",
]

_ORDER = ("arbitrary", "most_robust", "most_robust_full", "most_precise", "non_convex")


def _axes(ax: Axes | None) -> Axes:
    return plt.subplots()[1] if ax is None else ax


def _colours(data: Mapping[str, Any]) -> dict[str, Any]:
    names = sorted(data["plans"], key=lambda n: (_ORDER.index(n) if n in _ORDER else 99, n))
    cycle = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    return {n: cycle[i % len(cycle)] for i, n in enumerate(names)}


def _percent(curve: Mapping[str, Any], key: str) -> list[float]:
    return [100.0 * v for v in curve[key]]


def _band(ax: Axes, x, curve: Mapping[str, Any], colour, alpha: float = 0.18) -> Any:
    return ax.fill_between(x, _percent(curve, "ci_low"), _percent(curve, "ci_high"),
                           color=colour, alpha=alpha, linewidth=0)


def plot_success_vs_jitter(data: Mapping[str, Any], ax: Axes | None = None) -> dict[str, Any]:
    """Noise-free success rate against the detach jitter J, 95 % bands, per plan.

    A dashed vertical line marks half of each plan's window; crosses mark the detach
    commanded by a digital controller at each rate f (at J = 1/(2f)).
    """
    ax = _axes(ax)
    colours = _colours(data)
    drawn: dict[str, Any] = {}
    for name, c in colours.items():
        p = data["plans"][name]
        if not p["jitter"]:
            continue
        (line,) = ax.plot(p["jitter"], _percent(p, "success_rate"), "-o", ms=3, color=c,
                          label=f"{name} (window {p['window_duration']:.2f} s)")
        drawn[f"{name}/line"] = line
        drawn[f"{name}/band"] = _band(ax, p["jitter"], p, c)
        if p["window_steps"] > 0:
            drawn[f"{name}/half_window"] = ax.axvline(p["half_window"], color=c, ls="--", lw=0.9)
        r = p["controller_rate"]
        if r["rate_hz"]:
            drawn[f"{name}/controller_rate"] = ax.scatter(
                r["jitter"], _percent(r, "success_rate"), marker="x", color=c, s=36, zorder=3)
    drawn["level_99"] = ax.axhline(99.0, color="0.4", ls=":", lw=0.9)
    ax.set_xlabel("detach jitter J (s): detach uniform in ±J about the window's middle")
    ax.set_ylabel("success rate (%)")
    ax.set_title(f"noise-free, {_samples(data)} samples per point (x: controller at f Hz)")
    ax.set_ylim(-2, 102)
    ax.legend(fontsize=7, loc="best")
    return drawn


def _samples(data: Mapping[str, Any]) -> int:
    return int(data["settings"]["samples"])


def plot_open_vs_closed(data: Mapping[str, Any], ax: Axes | None = None) -> dict[str, Any]:
    """Success rate against J under the configured noise: open loop dashed, closed solid."""
    ax = _axes(ax)
    colours = _colours(data)
    drawn: dict[str, Any] = {}
    for name, c in colours.items():
        p = data["plans"][name]
        nj = p["noisy_jitter"]
        if not nj["jitter"]:
            continue
        (lo,) = ax.plot(nj["jitter"], _percent(nj["open_loop"], "success_rate"), "--",
                        color=c, label=f"{name} open loop")
        (lc,) = ax.plot(nj["jitter"], _percent(nj["closed_loop"], "success_rate"), "-",
                        color=c, label=f"{name} TVLQR")
        drawn[f"{name}/open_loop"] = lo
        drawn[f"{name}/closed_loop"] = lc
        drawn[f"{name}/closed_loop_band"] = _band(ax, nj["jitter"], nj["closed_loop"], c, 0.12)
    noise = data["settings"]["noise"]
    ax.set_title(
        f"σ_τ = {noise['torque_noise']:g} N·m, initial error {noise['initial_error']}, "
        f"measurement {noise['measurement_noise']}", fontsize=9)
    ax.set_xlabel("detach jitter J (s)")
    ax.set_ylabel("success rate (%)")
    ax.set_ylim(-2, 102)
    ax.legend(fontsize=7, loc="best", ncol=2)
    return drawn


def plot_torque_noise_sweep(data: Mapping[str, Any], ax: Axes | None = None) -> dict[str, Any]:
    """Success rate against the torque-noise level, open loop dashed, closed loop solid."""
    ax = _axes(ax)
    drawn: dict[str, Any] = {}
    for name, c in _colours(data).items():
        t = data["plans"][name]["torque_noise"]
        x = t["sigma_tau"]
        (lo,) = ax.plot(x, _percent(t["open_loop"], "success_rate"), "--o", ms=3, color=c,
                        label=f"{name} open (J = {t['jitter']:g} s)")
        (lc,) = ax.plot(x, _percent(t["closed_loop"], "success_rate"), "-o", ms=3, color=c,
                        label=f"{name} TVLQR")
        drawn[f"{name}/open_loop"] = lo
        drawn[f"{name}/closed_loop"] = lc
    ax.set_xlabel("torque noise σ_τ per control step (N·m)")
    ax.set_ylabel("success rate (%)")
    ax.set_title("torque noise only (no initial or measurement error)", fontsize=9)
    ax.set_ylim(-2, 102)
    ax.legend(fontsize=7, loc="best", ncol=2)
    return drawn


def plot_measurement_noise_sweep(data: Mapping[str, Any], ax: Axes | None = None
                                 ) -> dict[str, Any]:
    """Closed-loop success rate against the measurement-noise scale; open loop as a level."""
    ax = _axes(ax)
    drawn: dict[str, Any] = {}
    for name, c in _colours(data).items():
        m = data["plans"][name]["measurement_noise"]
        (lc,) = ax.plot(m["scale"], _percent(m["closed_loop"], "success_rate"), "-o", ms=3,
                        color=c, label=f"{name} TVLQR")
        drawn[f"{name}/closed_loop"] = lc
        drawn[f"{name}/open_loop"] = ax.axhline(100.0 * m["open_loop"]["success_rate"],
                                                color=c, ls="--", lw=0.9)
    sig = data["settings"]["noise"]["measurement_noise"]
    ax.set_xlabel(f"measurement noise scale (1 = std {sig[0]:g} rad, {sig[1]:g} rad/s)")
    ax.set_ylabel("success rate (%)")
    ax.set_title("closed loop vs measurement noise (dashed: open loop)", fontsize=9)
    ax.set_ylim(-2, 102)
    ax.legend(fontsize=7, loc="best")
    return drawn


def save_validation_figure(data: Mapping[str, Any], path: str | Path) -> Path:
    """Draw the four panels of Figure 10 and save them to ``path`` (PNG)."""
    fig, axes = plt.subplots(2, 2, figsize=(14, 9.5))
    try:
        plot_success_vs_jitter(data, axes[0, 0])
        plot_open_vs_closed(data, axes[0, 1])
        plot_torque_noise_sweep(data, axes[1, 0])
        plot_measurement_noise_sweep(data, axes[1, 1])
        for ax in axes.ravel():
            ax.grid(True, alpha=0.3)
        fig.suptitle("Fig. 10 - probability of catching peg B (Monte Carlo, 95 % intervals)")
        fig.tight_layout()
        path = Path(path)
        fig.savefig(path, dpi=110, metadata={"Software": None})
    finally:
        plt.close(fig)
    return path
