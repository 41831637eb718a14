"""Torque against time for every plan, the limits drawn and the robust window shaded.

:func:`figure_torques` draws one panel per plan (a :class:`robustjump.core.plan.Plan`: its
piecewise-constant torque over the control steps, its window); it computes nothing.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import StepPatch

from robustjump.core import checks
from robustjump.core.plan import Plan
from robustjump.errors import ConfigError
from robustjump.plots.base import axes_or_new, new_figure
from robustjump.plots.style import (
    HANDLERS,
    TIME,
    TORQUE,
    plan_colour,
    plan_name,
    settle_layout,
    styled,
)

__all__ = ["figure_torques", "plot_torque"]


def plot_torque(
    plan: Plan,
    *,
    lower: float,
    upper: float,
    ax: Axes | None = None,
    colour: str | None = None,
    label: str | None = None,
) -> dict[str, Any]:
    """One plan's torque against time, its limits and its window.

    Parameters
    ----------
    plan : Plan
        The torque (first input) is drawn as held over each control step.
    lower, upper : float
        The torque limits, N m.
    ax : Axes, optional
    colour : str, optional
        Colour of the torque (default the plan's, :func:`robustjump.plots.style.plan_colour`).
    label : str, optional
        Legend label of the torque (default the plan's name,
        :func:`robustjump.plots.style.plan_name`).

    Returns
    -------
    dict
        ``"torque"``, ``"limits"`` (two lines), and ``"window"`` (a shaded span) or
        ``"detach"`` (a line, for a plan without a window).
    """
    checks.instance(plan, "plan", Plan)
    if ax is not None:
        checks.instance(ax, "ax", Axes)
    ax = axes_or_new(ax)
    u = np.asarray(plan.torque, float)[:, 0]
    edges = np.arange(u.size + 1) * plan.dt
    out: dict[str, Any] = {}
    c = colour or plan_colour(plan.label)
    # ``ax.stairs`` without its data-limit pass over every step (the limits are set below)
    out["torque"] = ax.add_artist(StepPatch(u, edges, baseline=0, fill=False, edgecolor=c,
                                            lw=1.3,
                                            label=label or f"torque: {plan_name(plan.label)}"))
    out["limits"] = [
        ax.axhline(upper, color="k", ls="--", lw=0.9, label="torque limits"),
        ax.axhline(lower, color="k", ls="--", lw=0.9, label="_torque limits"),
    ]
    t0 = plan.window_start_index * plan.dt
    if plan.window_steps > 0:
        out["window"] = ax.axvspan(t0, t0 + plan.window_steps * plan.dt, color="tab:orange",
                                   alpha=0.3, lw=0, label="robust window (detach anywhere)")
    else:
        out["detach"] = ax.axvline(t0, color="tab:orange", lw=1.5, label="detach instant")
    span = max(abs(lower), abs(upper))
    ax.set_ylim(-1.15 * span, 1.15 * span)
    ax.set_xlim(edges[0], edges[-1])
    ax.set_xlabel(TIME)
    ax.set_ylabel(TORQUE)
    return out


@styled
def figure_torques(plans: Mapping[str, Plan], *, lower: float, upper: float) -> Figure:
    """Torque against time of each plan, one panel each, with one legend below them.

    Parameters
    ----------
    plans : mapping of str to Plan
        The plans, by name, in the order to draw.
    lower, upper : float
        The torque limits, N m.

    Returns
    -------
    Figure
    """
    if not isinstance(plans, Mapping):
        raise ConfigError(f"plans must be a mapping of names to plans, got {type(plans).__name__}")
    checks.instances(list(plans.values()), "plans", Plan)
    lower, upper = checks.finite(lower, "lower"), checks.finite(upper, "upper")
    names = list(plans)
    n = max(1, len(names))
    ncols = 1 if n == 1 else 2
    nrows = math.ceil(n / ncols)
    fig = new_figure((11.0 if ncols == 2 else 7.0, 1.2 + 2.2 * nrows))
    grid = fig.add_gridspec(nrows, ncols)
    axes = [fig.add_subplot(grid[k // ncols, k % ncols]) for k in range(n)]
    seen: dict[str, Any] = {}
    for ax, name in zip(axes, names, strict=False):
        plan = plans[name]
        drawn = plot_torque(plan, lower=lower, upper=upper, ax=ax,
                            colour=plan_colour(name, names),
                            label=f"torque: {plan_name(name)}")
        window = plan.window_steps * plan.dt
        what = f"window {window:.2f} s" if plan.window_steps else "single detach instant"
        ax.set_title(f"{plan_name(name)}: {plan.n_steps} steps, {what}")
        for artist in (drawn["torque"], drawn["limits"][0], drawn.get("window"),
                       drawn.get("detach")):
            if artist is not None:
                seen.setdefault(artist.get_label(), artist)
    for ax in axes[len(names):]:  # no plan: one empty panel, hidden
        ax.set_visible(False)
    handles = list(seen.values())
    fig.legend(handles, list(seen), loc="outside lower center",
               ncols=min(4, len(handles)), handler_map=HANDLERS)
    fig.suptitle("Torque against time of every plan (held over each control step)")
    settle_layout(fig)
    return fig
