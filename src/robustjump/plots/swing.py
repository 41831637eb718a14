"""Figure 4: a planned ("arbitrary") swing through the goal preimage near the nominal state.

Every function takes ``ax=None`` (a new figure is made when omitted) and returns a dict of
the artists it drew.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from robustjump.core.simulate import TimeInSet, simulate_swing  # noqa: E402
from robustjump.plots.region import draw_preimage  # noqa: E402

if TYPE_CHECKING:  # pragma: no cover
    from robustjump.climbing.robot import ClimbingRobot
    from robustjump.core.plan import SwingTrajectory

__all__ = ["plot_arbitrary"]


def _ax(ax):
    if ax is None:
        _, ax = plt.subplots(figsize=(6.4, 4.8))
    return ax


def plot_arbitrary(
    robot: ClimbingRobot,
    traj: SwingTrajectory,
    *,
    time_in_preimage: TimeInSet | float | None = None,
    nominal: Sequence[float] | None = None,
    half_widths: Sequence[float] = (0.3, 1.2),
    ax=None,
    resolution: int = 161,
    title: str | None = None,
) -> dict[str, Any]:
    """Figure 4: the trajectory near its detach state over the shaded goal preimage.

    Parameters
    ----------
    robot : ClimbingRobot
        Model and jump (for the preimage and the continuous trajectory).
    traj : SwingTrajectory
        The swing; the part after the detach instant (last torque held) is dashed.
    time_in_preimage : TimeInSet or float, optional
        Its stay in the goal preimage around the detach instant
        (:func:`robustjump.core.simulate.time_in_preimage`); computed when omitted.  That
        stretch of the continuous trajectory is drawn thick and its length annotated (a
        float is used for the annotation, the stretch is recomputed).
    nominal : (2,) array_like, optional
        Centre of the view, marked; defaults to the detach state.
    half_widths : (2,) array_like
        Half-widths of the view (theta rad, thetadot rad/s).
    ax : matplotlib Axes, optional
    resolution : int
        Grid size of the preimage background.
    title : str, optional
    """
    from robustjump.core.simulate import time_in_preimage as measure

    ax = _ax(ax)
    xd = traj.detach_state
    c = np.asarray(xd if nominal is None else nominal, float)
    h = np.asarray(half_widths, float)
    out: dict[str, Any] = draw_preimage(robot, c, h, ax=ax, resolution=resolution)
    if isinstance(time_in_preimage, TimeInSet):
        stay, duration = time_in_preimage, time_in_preimage.duration
    else:
        stay = measure(robot, traj)
        duration = stay.duration if time_in_preimage is None else float(time_in_preimage)

    # continuous trajectory over the instants whose states come near the view
    near = np.flatnonzero(np.all(np.abs(traj.states - c) <= 1.5 * h, axis=1))
    k0 = int(near.min()) if near.size else traj.detach_index
    k1 = int(near.max()) if near.size else traj.detach_index
    k0 = max(0, min(k0, traj.detach_index) - 1)
    k1 = min(traj.n_steps, max(k1, traj.detach_index) + 1)
    dense = simulate_swing(robot, traj.states[k0], traj.torque[k0:k1], traj.dt, dense=True).dense
    t_det = (traj.detach_index - k0) * traj.dt
    t_end = (k1 - k0) * traj.dt
    t_before = np.linspace(0.0, t_det, max(2, 40 * (traj.detach_index - k0)))
    t_after = np.linspace(t_det, t_end, max(2, 40 * (k1 - traj.detach_index)))
    xb, xa = dense(t_before), dense(t_after)
    (out["swing"],) = ax.plot(xb[:, 0], xb[:, 1], "C0-", lw=1.2, label="planned swing")
    (out["held"],) = ax.plot(
        xa[:, 0], xa[:, 1], "C0--", lw=1.0, label="after the detach instant (torque held)"
    )
    pts = traj.states[k0 : k1 + 1]
    (out["instants"],) = ax.plot(pts[:, 0], pts[:, 1], "C0.", ms=3)
    if stay.duration > 0.0:
        ts = np.clip(t_det + np.linspace(stay.t_enter, stay.t_exit, 200), 0.0, t_end)
        xs = dense(ts)
        (out["inside"],) = ax.plot(
            xs[:, 0], xs[:, 1], "C3-", lw=3.0, alpha=0.8, label="inside the goal preimage"
        )
    note = f"in the goal preimage for {duration:.3f} s"
    if stay.duration > 0.0:
        note += f"\n({stay.t_enter:+.3f} s to {stay.t_exit:+.3f} s about the detach)"
    if stay.truncated:
        note += "\n(cut short by the end of the trajectory)"
    out["annotation"] = ax.annotate(
        note,
        xy=(0.03, 0.04),
        xycoords="axes fraction",
        fontsize=9,
        bbox={"boxstyle": "round", "fc": "white", "alpha": 0.85},
    )
    (out["detach"],) = ax.plot(
        [xd[0]], [xd[1]], "k*", ms=11, label=f"detach state ({xd[0]:.3f}, {xd[1]:.3f})"
    )
    ax.set_xlim(c[0] - h[0], c[0] + h[0])
    ax.set_ylim(c[1] - h[1], c[1] + h[1])
    ax.set_xlabel(r"$\theta_0$ (rad)")
    ax.set_ylabel(r"$\dot\theta_0$ (rad/s)")
    ax.set_title(title or "Arbitrary trajectory through the goal preimage (Fig. 4)")
    out["legend"] = ax.legend(loc="upper right", fontsize=8)
    out["ax"] = ax
    out["time_in_preimage"] = stay
    return out
