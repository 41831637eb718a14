"""Figure 4: a planned ("arbitrary") swing through the goal preimage near the nominal state.

The function draws a :class:`robustjump.views.SwingView` (computed by
:func:`robustjump.views.swing_view`); it takes ``ax=None`` (a new figure is made when
omitted) and returns a dict of the artists it drew; :func:`figure_arbitrary` is Figure 4 as
every command writes it.
"""

from __future__ import annotations

from typing import Any

from matplotlib.axes import Axes
from matplotlib.figure import Figure

from robustjump.core import checks
from robustjump.plots.base import axes_or_new, new_figure
from robustjump.plots.region import draw_preimage
from robustjump.plots.style import THETA0, THETADOT0, add_legend, settle_layout, styled
from robustjump.views import SwingView

__all__ = ["figure_arbitrary", "plot_arbitrary"]


def plot_arbitrary(
    view: SwingView,
    *,
    duration: float | None = None,
    ax: Axes | None = None,
    title: str | None = None,
) -> dict[str, Any]:
    """Figure 4: the trajectory near its detach state over the shaded goal preimage.

    Parameters
    ----------
    view : SwingView
        The swing near its detach state; the part after the detach instant (last torque
        held) is dashed, the stretch inside the goal preimage drawn thick.
    duration : float, optional
        Time in the goal preimage to annotate, s (default ``view.stay.duration``).
    ax : matplotlib Axes, optional
    title : str, optional

    Returns
    -------
    dict
        ``"preimage"``, ``"swing"``, ``"held"``, ``"instants"``, ``"inside"`` (when the
        stay is not empty), ``"annotation"`` (the legend's title), ``"detach"``,
        ``"legend"``, ``"ax"`` and ``"time_in_preimage"`` (the stay).
    """
    checks.instance(view, "view", SwingView)
    if ax is not None:
        checks.instance(ax, "ax", Axes)
    ax = axes_or_new(ax)
    out: dict[str, Any] = draw_preimage(view.grid, ax=ax)
    stay = view.stay
    shown = stay.duration if duration is None else float(duration)
    (out["swing"],) = ax.plot(view.swing[:, 0], view.swing[:, 1], "C0-", lw=1.2,
                              label="planned swing")
    (out["held"],) = ax.plot(
        view.held[:, 0], view.held[:, 1], "C0--", lw=1.0,
        label="after the detach instant (torque held)",
    )
    (out["instants"],) = ax.plot(view.instants[:, 0], view.instants[:, 1], "C0.", ms=3,
                                 label="states at the control instants")
    if view.inside is not None:
        (out["inside"],) = ax.plot(
            view.inside[:, 0], view.inside[:, 1], "C3-", lw=3.0, alpha=0.8,
            label="inside the goal preimage",
        )
    note = f"in the goal preimage for {shown:.3f} s"
    if stay.duration > 0.0:
        note += f"\n({stay.t_enter:+.3f} s to {stay.t_exit:+.3f} s about the detach)"
    if stay.truncated:
        note += "\n(cut short by the end of the trajectory)"
    xd = view.detach
    (out["detach"],) = ax.plot(
        [xd[0]], [xd[1]], "k*", ms=11, label=f"detach state ({xd[0]:.3f}, {xd[1]:.3f})"
    )
    c, h = view.center, view.half_widths
    ax.set_xlim(c[0] - h[0], c[0] + h[0])
    ax.set_ylim(c[1] - h[1], c[1] + h[1])
    ax.set_xlabel(THETA0)
    ax.set_ylabel(THETADOT0)
    ax.set_title(title or "Arbitrary (planner) swing through the goal preimage near its "
                 "detach state")
    legend = add_legend(ax, where="right", title=note)
    assert legend is not None  # the swing is always drawn
    out["legend"] = legend
    out["annotation"] = legend.get_title()
    out["ax"] = ax
    out["time_in_preimage"] = stay
    return out


@styled
def figure_arbitrary(view: SwingView, *, duration: float | None = None) -> Figure:
    """Figure 4: :func:`plot_arbitrary` on a figure of its own, the legend beside it.

    Parameters
    ----------
    view : SwingView
    duration : float, optional
        Time in the goal preimage to annotate, s (default ``view.stay.duration``).

    Returns
    -------
    Figure
    """
    checks.instance(view, "view", SwingView)
    fig = new_figure((9.0, 5.0))
    plot_arbitrary(view, duration=duration, ax=fig.subplots())
    settle_layout(fig)
    return fig
