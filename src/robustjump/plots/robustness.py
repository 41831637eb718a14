"""Robustness to every error: the (headroom, margin) trade-off and the controllers compared.

:func:`plot_window_tradeoff` and :func:`plot_catch_tradeoff` take the content of
``robustness.json`` (:meth:`robustjump.core.robustness.RobustnessChoice.to_dict`);
:func:`plot_controllers` takes that of ``validation.json``.  Each takes an optional ``ax``
(a new figure when omitted) and returns a dict of the artists it drew.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from robustjump.core import checks
from robustjump.errors import ConfigError
from robustjump.plots.base import axes_or_new, data_keys, new_figure, reads_table
from robustjump.plots.style import (
    DPI,
    add_legend,
    axis_label,
    plan_name,
    save_figure,
    settle_layout,
    styled,
)

__all__ = [
    "plot_window_tradeoff",
    "plot_catch_tradeoff",
    "plot_controllers",
    "figure_robustness",
    "save_robustness_figure",
]

_CONTROLLER_LABELS = {"open_loop": "open loop", "tvlqr": "TVLQR", "mpc": "MPC"}


def _choice(data: Any) -> None:
    """Refuse ``data`` unless it is a robustness file's content (candidates, chosen point)."""
    data_keys(data, "data", "candidates", "chosen_point", "settings.controller")
    cands = data["candidates"]
    if not isinstance(cands, (list, tuple)) or not all(
            isinstance(c, Mapping) and "headroom" in c and "margin" in c for c in cands):
        raise ConfigError("data: candidates must be a list of tables with headroom and margin")


def _by_headroom(data: Mapping[str, Any]) -> dict[float, list[dict[str, Any]]]:
    out: dict[float, list[dict[str, Any]]] = {}
    for c in data["candidates"]:
        out.setdefault(float(c["headroom"]), []).append(c)
    return {h: sorted(v, key=lambda c: c["margin"]) for h, v in sorted(out.items())}


@reads_table("robustness.json")
def plot_window_tradeoff(data: Mapping[str, Any], ax: Axes | None = None) -> dict[str, Any]:
    """Window length against the margin mu, one line per headroom h; the chosen point ringed."""
    _choice(data)
    if ax is not None:
        checks.instance(ax, "ax", Axes)
    ax = axes_or_new(ax)
    drawn: dict[str, Any] = {}
    for h, rows in _by_headroom(data).items():
        ok = [c for c in rows if c["window_steps"] > 0]
        (line,) = ax.plot([1000.0 * c["margin"] for c in ok], [c["window_duration"] for c in ok],
                          "-o", ms=4, label=f"torque headroom h = {h:g} N m")
        drawn[f"h={h:g}"] = line
    best = data["chosen_point"]
    drawn["chosen"] = ax.scatter([1000.0 * best["margin"]], [best["window_duration"]], s=160,
                                 facecolors="none", edgecolors="k", linewidths=1.5, zorder=4,
                                 label="chosen (headroom, margin)")
    ax.set_xlabel(axis_label("catch margin μ: window where distance ≤ ε − μ", "mm"))
    ax.set_ylabel(axis_label("window in the goal preimage", "s"))
    ax.set_title("what margin and headroom cost in window", fontsize=9)
    add_legend(ax, where="below", ncols=2)
    return drawn


@reads_table("robustness.json")
def plot_catch_tradeoff(data: Mapping[str, Any], ax: Axes | None = None) -> dict[str, Any]:
    """Closed-loop catch probability against mu, one line per h, 95 % intervals as bars."""
    _choice(data)
    if ax is not None:
        checks.instance(ax, "ax", Axes)
    ax = axes_or_new(ax)
    drawn: dict[str, Any] = {}
    for h, rows in _by_headroom(data).items():
        ok = [c for c in rows if c["estimate"] is not None]
        if not ok:
            continue
        x = np.array([1000.0 * c["margin"] for c in ok])
        y = np.array([100.0 * c["estimate"]["success_rate"] for c in ok])
        lo = np.array([100.0 * c["estimate"]["ci_low"] for c in ok])
        hi = np.array([100.0 * c["estimate"]["ci_high"] for c in ok])
        drawn[f"h={h:g}"] = ax.errorbar(x, y, yerr=[y - lo, hi - y], fmt="-o", ms=4, capsize=3,
                                        label=f"torque headroom h = {h:g} N m")
    best = data["chosen_point"]
    if best["estimate"] is not None:
        drawn["chosen"] = ax.scatter([1000.0 * best["margin"]],
                                     [100.0 * best["estimate"]["success_rate"]], s=160,
                                     facecolors="none", edgecolors="k", linewidths=1.5,
                                     zorder=4, label="chosen (headroom, margin)")
    ctrl = _CONTROLLER_LABELS.get(data["settings"]["controller"], data["settings"]["controller"])
    ax.set_xlabel(axis_label("catch margin μ", "mm"))
    ax.set_ylabel(axis_label("catch probability", "%"))
    ax.set_title(f"{ctrl}, all noise, J = {data['jitter']:g} s, "
                 f"{data['settings']['samples']} common samples", fontsize=9)
    add_legend(ax, where="below", ncols=2)
    return drawn


@reads_table("validation.json")
def plot_controllers(validation: Mapping[str, Any], ax: Axes | None = None) -> dict[str, Any]:
    """Noisy catch probability at the objective jitter, per plan and controller (95 % bars)."""
    data_keys(validation, "validation", "settings")
    if ax is not None:
        checks.instance(ax, "ax", Axes)
    ax = axes_or_new(ax)
    drawn: dict[str, Any] = {}
    rec = validation.get("recommendation") or {}
    rows = rec.get("candidates", [])
    plans = list(dict.fromkeys(r["plan"] for r in rows))
    ctrls = list(dict.fromkeys(r["controller"] for r in rows))
    width = 0.8 / max(1, len(ctrls))
    for j, c in enumerate(ctrls):
        mine = {r["plan"]: r for r in rows if r["controller"] == c}
        x = np.array([i + (j - 0.5 * (len(ctrls) - 1)) * width for i, p in enumerate(plans)
                      if p in mine])
        r = [mine[p] for p in plans if p in mine]
        y = np.array([100.0 * e["success_rate"] for e in r])
        err = [y - [100.0 * e["ci_low"] for e in r], [100.0 * e["ci_high"] for e in r] - y]
        drawn[c] = ax.barh(x, y, width, xerr=err, capsize=2,
                           label=_CONTROLLER_LABELS.get(c, c))
    ax.set_yticks(range(len(plans)), [plan_name(p) for p in plans])
    ax.invert_yaxis()
    ax.set_xlabel(axis_label("catch probability", "%"))
    ax.set_ylabel(axis_label("plan", None))
    J = rec.get("jitter", validation["settings"].get("objective_jitter", 0.0))
    title = f"all noise, J = {J:g} s"
    if rec:
        title += f"; fly {rec['plan']} with {_CONTROLLER_LABELS.get(rec['controller'])}"
    ax.set_title(title, fontsize=9)
    ax.set_xlim(0, 102)
    add_legend(ax, where="below", ncols=3)
    return drawn


@styled
@reads_table("robustness.json / validation.json")
def figure_robustness(choice: Mapping[str, Any] | None,
                      validation: Mapping[str, Any]) -> Figure:
    """Fig. 14: the (headroom, margin) trade-off (when ``choice`` is given), the controllers.

    Parameters
    ----------
    choice : mapping or None
        The content of ``robustness.json``.
    validation : mapping
        The content of ``validation.json``.

    Returns
    -------
    Figure
    """
    if choice is not None:
        _choice(choice)
    data_keys(validation, "validation", "settings")
    panels = 3 if choice is not None else 1
    fig = new_figure((5.2 * panels, 5.2))
    axes = np.atleast_1d(fig.subplots(1, panels))
    if choice is not None:
        plot_window_tradeoff(choice, axes[0])
        plot_catch_tradeoff(choice, axes[1])
    plot_controllers(validation, axes[-1])
    fig.suptitle("Robust to timing, torque and state errors together (Monte Carlo, 95 % "
                 "intervals)")
    settle_layout(fig)
    return fig


def save_robustness_figure(choice: Mapping[str, Any] | None, validation: Mapping[str, Any],
                           path: str | Path, formats: Any = ("png",),
                           dpi: float = DPI) -> Path:
    """:func:`figure_robustness` saved as ``path`` in each of ``formats``; the first file."""
    checks.path(path, "path")
    return save_figure(figure_robustness(choice, validation), path, formats, dpi)[0]
