"""What the figures draw, computed: preimage backgrounds, continuous swings, jump frames.

The plotting modules (:mod:`robustjump.plots`) compute nothing; everything they show that
needs the model (an exact preimage grid behind a zoomed view, the continuous trajectory
between control instants, the stay in the goal preimage, the positions of both ends during
the flight) is computed here, from results, into plain arrays.

* :func:`box_grid` -- the exact catch distance on a grid over a box (a figure background).
* :func:`subset_grid` -- the same over the default view of a convex subset.
* :func:`swing_view` -- a planned swing near its detach state (Figure 4).
* :func:`jump_frames` -- both ends at each frame of the jump animation.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robustjump.climbing.preimage import PreimageGrid, catch_distance, compute_preimage_grid
from robustjump.climbing.robot import ClimbingRobot
from robustjump.core import checks
from robustjump.core.integrate import simulate
from robustjump.core.plan import Plan
from robustjump.core.polytope import Polytope
from robustjump.core.record import Record
from robustjump.core.subset import ConvexSubsetResult
from robustjump.core.timing import TimeInSet, time_in_goal
from robustjump.errors import DimensionError

__all__ = [
    "JumpFrames",
    "SwingView",
    "box_grid",
    "centred_box",
    "jump_frames",
    "subset_grid",
    "swing_view",
]

FloatArray = NDArray[np.float64]


# --------------------------------------------------------------------------- backgrounds
def centred_box(center: ArrayLike, half_widths: ArrayLike) -> FloatArray:
    """The box ``center +- half_widths`` as rows ``(lower, upper)``, shape (2, 2).

    Raises
    ------
    DimensionError
        Unless both have shape (2,).
    ConfigError
        Unless both are finite and the half-widths > 0.
    """
    c = checks.array(checks.array(center, "center").reshape(-1), "center", (2,))
    h = checks.array(checks.array(half_widths, "half_widths").reshape(-1), "half_widths", (2,))
    checks.number_list(h, "half_widths", lower=0.0, strict=True)
    return np.stack([c - h, c + h])


def box_grid(robot: ClimbingRobot, box: ArrayLike, resolution: int = 161, *,
             end: int | None = None) -> PreimageGrid:
    """Exact catch distance on a ``resolution x resolution`` grid spanning ``box``.

    Parameters
    ----------
    robot : ClimbingRobot
        Robot and jump.
    box : array_like, shape (2, 2)
        Rows: lower corner, upper corner ``(theta0, thetadot0)``.
    resolution : int
        Grid points per axis.
    end : {1, 2}, optional
        Catching end (default the robot's).
    """
    b = checks.array(box, "box", (2, 2))
    n = checks.integer(resolution, "resolution", 2)
    return compute_preimage_grid(robot, (b[0, 0], b[1, 0]), (b[0, 1], b[1, 1]), (n, n),
                                 end=end)


def subset_grid(
    subset: ConvexSubsetResult | Polytope,
    robot: ClimbingRobot,
    resolution: int = 161,
    *,
    center: Sequence[float] | None = None,
    half_widths: Sequence[float] | None = None,
) -> PreimageGrid:
    """The preimage grid behind :func:`robustjump.plots.region.plot_subset`.

    The view is ``center +- half_widths``; by default the neighbourhood box of a
    :class:`~robustjump.core.subset.ConvexSubsetResult`, or 1.5 times the bounding box of a
    bare polytope about its centre.
    """
    checks.instance(robot, "robot", ClimbingRobot)
    if isinstance(subset, ConvexSubsetResult):
        lo, hi = np.asarray(subset.box[0], float), np.asarray(subset.box[1], float)
        c0, h0 = np.asarray(subset.nominal, float), 0.5 * (hi - lo)
    else:
        V = np.asarray(subset.vertices(), float)
        lo, hi = V.min(axis=0), V.max(axis=0)
        c0, h0 = 0.5 * (lo + hi), 0.75 * (hi - lo)
    c = c0 if center is None else np.asarray(center, float)
    h = h0 if half_widths is None else np.asarray(half_widths, float)
    return box_grid(robot, centred_box(c, h), resolution)


# --------------------------------------------------------------------------- Figure 4
@dataclass(frozen=True, eq=False)
class SwingView(Record):
    """A planned swing near its detach state, ready to draw (Figure 4).

    Attributes
    ----------
    grid : PreimageGrid
        The goal preimage over the view.
    center, half_widths : ndarray, shape (2,)
        The view.
    swing : ndarray, shape (k, 2)
        The continuous swing up to the detach instant.
    held : ndarray, shape (k', 2)
        The continuous swing after the detach instant (last torque held).
    instants : ndarray, shape (j, 2)
        The states at the control instants shown.
    inside : ndarray, shape (200, 2) or None
        The stretch of the continuous swing inside the goal preimage.
    stay : TimeInSet
        That stay, relative to the detach instant.
    detach : ndarray, shape (2,)
        The detach state.
    """

    grid: PreimageGrid
    center: FloatArray
    half_widths: FloatArray
    swing: FloatArray
    held: FloatArray
    instants: FloatArray
    inside: FloatArray | None
    stay: TimeInSet
    detach: FloatArray

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict of every array (the grid as its own ``to_dict``)."""
        return {
            "grid": self.grid.to_dict(), "center": self.center.tolist(),
            "half_widths": self.half_widths.tolist(), "swing": self.swing.tolist(),
            "held": self.held.tolist(), "instants": self.instants.tolist(),
            "inside": None if self.inside is None else self.inside.tolist(),
            "stay": self.stay.to_dict(), "detach": self.detach.tolist(),
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> SwingView:
        """Inverse of :meth:`to_dict`."""
        def arr(key: str) -> FloatArray:
            return np.asarray(data[key], dtype=float)

        inside = data.get("inside")
        return cls(PreimageGrid.from_dict(data["grid"]), arr("center"), arr("half_widths"),
                   arr("swing"), arr("held"), arr("instants"),
                   None if inside is None else np.asarray(inside, dtype=float),
                   TimeInSet.from_dict(data["stay"]), arr("detach"))


def swing_view(
    robot: ClimbingRobot,
    traj: Plan,
    *,
    stay: TimeInSet | None = None,
    center: ArrayLike | None = None,
    half_widths: ArrayLike = (0.3, 1.2),
    resolution: int = 161,
) -> SwingView:
    """Compute what Figure 4 draws of ``traj``.

    Parameters
    ----------
    robot : ClimbingRobot
        Model and jump.
    traj : Plan
        The swing.
    stay : TimeInSet, optional
        Its stay in the goal preimage about the detach instant
        (:func:`robustjump.core.timing.time_in_goal`); computed when omitted.
    center : array_like, shape (2,), optional
        Centre of the view; defaults to the detach state.
    half_widths : array_like, shape (2,)
        Half-widths of the view (theta rad, thetadot rad/s).
    resolution : int
        Grid size of the preimage background.
    """
    checks.instance(robot, "robot", ClimbingRobot)
    checks.instance(traj, "traj", Plan)
    if stay is not None:
        checks.instance(stay, "stay", TimeInSet)
    xd = np.asarray(traj.detach_state, float)
    c = xd if center is None else np.asarray(center, float)
    box = centred_box(c, half_widths)
    h = 0.5 * (box[1] - box[0])
    grid = box_grid(robot, box, resolution)
    if stay is None:
        stay = time_in_goal(robot, traj)
    # continuous trajectory over the instants whose states come near the view
    near = np.flatnonzero(np.all(np.abs(traj.states - c) <= 1.5 * h, axis=1))
    k0 = int(near.min()) if near.size else traj.detach_index
    k1 = int(near.max()) if near.size else traj.detach_index
    k0 = max(0, min(k0, traj.detach_index) - 1)
    k1 = min(traj.n_steps, max(k1, traj.detach_index) + 1)
    dense = simulate(robot, traj.states[k0], traj.torque[k0:k1], traj.dt, dense=True).dense
    if dense is None:  # pragma: no cover - dense=True always returns one
        raise DimensionError("simulate returned no dense output")
    t_det = (traj.detach_index - k0) * traj.dt
    t_end = (k1 - k0) * traj.dt
    t_before = np.linspace(0.0, t_det, max(2, 40 * (traj.detach_index - k0)))
    t_after = np.linspace(t_det, t_end, max(2, 40 * (k1 - traj.detach_index)))
    inside = None
    if stay.duration > 0.0:
        inside = dense(np.clip(t_det + np.linspace(stay.t_enter, stay.t_exit, 200), 0.0, t_end))
    return SwingView(
        grid=grid, center=c, half_widths=h, swing=dense(t_before), held=dense(t_after),
        instants=np.asarray(traj.states[k0 : k1 + 1], float), inside=inside, stay=stay,
        detach=xd,
    )


# --------------------------------------------------------------------------- animation
@dataclass(frozen=True, eq=False)
class JumpFrames(Record):
    """Positions of both ends at each frame of the jump animation.

    Attributes
    ----------
    t : ndarray, shape (k,)
        Frame times, s, from the start of the swing.
    p1, p2 : ndarray, shape (k, 2)
        Positions of end 1 and end 2 relative to peg A, m.
    phase : tuple of str
        ``"swing"``, ``"flight"`` or ``"caught"`` per frame.
    peg : ndarray, shape (2,)
        Peg B relative to peg A, m.
    catch_radius : float
        The catch radius, m.
    catch_end : int
        The end that must catch peg B.
    caught : bool
        Whether the catching end comes within the catch radius.
    frame_dt : float
        Time between frames, s.
    states : ndarray, shape (k, 2) or None
        The state ``(theta, thetadot)`` at each frame: on the swing until the detach, the
        detach state during the flight (the state on the preimage the animation shows).
    """

    t: FloatArray
    p1: FloatArray
    p2: FloatArray
    phase: tuple[str, ...]
    peg: FloatArray
    catch_radius: float
    catch_end: int
    caught: bool
    frame_dt: float
    states: FloatArray | None = None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict of every field."""
        return {"t": self.t.tolist(), "p1": self.p1.tolist(), "p2": self.p2.tolist(),
                "phase": list(self.phase), "peg": self.peg.tolist(),
                "catch_radius": self.catch_radius, "catch_end": self.catch_end,
                "caught": self.caught, "frame_dt": self.frame_dt,
                "states": None if self.states is None else self.states.tolist()}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> JumpFrames:
        """Inverse of :meth:`to_dict`."""
        return cls(np.asarray(data["t"], dtype=float), np.asarray(data["p1"], dtype=float),
                   np.asarray(data["p2"], dtype=float), tuple(map(str, data["phase"])),
                   np.asarray(data["peg"], dtype=float), float(data["catch_radius"]),
                   int(data["catch_end"]), bool(data["caught"]), float(data["frame_dt"]),
                   None if data.get("states") is None
                   else np.asarray(data["states"], dtype=float).reshape(-1, 2))


def jump_frames(
    robot: ClimbingRobot,
    swing_states: ArrayLike,
    dt: float,
    detach_index: int,
    *,
    flight_time: float | None = None,
    frame_dt: float = 0.04,
    hold: int = 12,
) -> JumpFrames:
    """Both ends at each frame: the swing, the detach, the free flight and the catch.

    Parameters
    ----------
    robot : ClimbingRobot
        Model and jump.
    swing_states : array_like, shape (N + 1, 2)
        Swing states at the control instants, from the start to at least ``detach_index``.
    dt : float
        Control step of ``swing_states``, s.
    detach_index : int
        Index of the detach state in ``swing_states``.
    flight_time : float, optional
        Time from detach to the end of the flight, s; default the time of the closest
        approach of the catching end to peg B.
    frame_dt : float
        Time between frames, s.
    hold : int
        Frames the last position is held.
    """
    checks.instance(robot, "robot", ClimbingRobot)
    x = np.asarray(swing_states, float)
    th0, om0 = x[detach_index]
    cd = catch_distance(robot, th0, om0)
    caught = bool(cd.distance <= robot.catch_radius)
    t_flight = float(cd.time) if flight_time is None else float(flight_time)
    t_detach = detach_index * dt
    t_swing = np.arange(0.0, t_detach, frame_dt)
    grid = np.arange(x.shape[0]) * dt
    theta = np.interp(t_swing, grid, np.unwrap(x[:, 0]))
    rate = np.interp(t_swing, grid, x[:, 1])
    p1s, p2s = robot.end_positions_attached(theta)
    tf = np.append(np.arange(0.0, t_flight, frame_dt), t_flight)
    p1f = robot.flight_end(th0, om0, tf, end=1)
    p2f = robot.flight_end(th0, om0, tf, end=2)
    t = np.concatenate([t_swing, t_detach + tf, np.full(hold, t_detach + t_flight)])
    p1 = np.concatenate([p1s, p1f, np.repeat(p1f[-1:], hold, axis=0)])
    p2 = np.concatenate([p2s, p2f, np.repeat(p2f[-1:], hold, axis=0)])
    phase = ("swing",) * len(t_swing) + ("flight",) * len(tf) + ("caught",) * hold
    detached = np.repeat([[th0, om0]], len(tf) + hold, axis=0)
    states = np.concatenate([np.column_stack([theta, rate]), detached])
    return JumpFrames(t=t, p1=p1, p2=p2, phase=phase,
                      peg=np.asarray(robot.peg_offset, float),
                      catch_radius=float(robot.catch_radius), catch_end=int(robot.catch_end),
                      caught=caught, frame_dt=float(frame_dt), states=states)
