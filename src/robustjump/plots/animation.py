"""Animated GIF of a jump: swing, detach, free flight and catch, drawn with Pillow.

Pillow draws each frame directly (no matplotlib), so a few hundred frames take well under a
second and the bytes are deterministic for the same input.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from robustjump.climbing.robot import ClimbingRobot

__all__ = ["jump_frames", "write_jump_gif"]


def jump_frames(
    robot: ClimbingRobot,
    swing_states: ArrayLike,
    dt: float,
    detach_index: int,
    flight_time: float,
    *,
    frame_dt: float = 0.04,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[str]]:
    """Positions of both ends at each frame.

    Parameters
    ----------
    robot : ClimbingRobot
    swing_states : array_like, shape (N + 1, 2)
        Swing states at the control instants, from the start to at least ``detach_index``.
    dt : float
        Control step of ``swing_states``, s.
    detach_index : int
        Index of the detach state in ``swing_states``.
    flight_time : float
        Time from detach to the catch (or to the end of the animation), s.
    frame_dt : float, optional
        Time between frames, s.

    Returns
    -------
    t : ndarray, shape (k,)
        Frame times, s, from the start of the swing.
    p1, p2 : ndarray, shape (k, 2)
        Positions of end 1 and end 2 relative to peg A.
    phase : list of str
        ``"swing"``, ``"flight"`` or ``"caught"`` per frame.
    """
    x = np.asarray(swing_states, float)
    t_detach = detach_index * dt
    t_swing = np.arange(0.0, t_detach, frame_dt)
    grid = np.arange(x.shape[0]) * dt
    theta = np.interp(t_swing, grid, np.unwrap(x[:, 0]))
    p1s, p2s = robot.end_positions_attached(theta)
    th0, om0 = x[detach_index]
    tf = np.append(np.arange(0.0, flight_time, frame_dt), flight_time)
    p1f = robot.flight_end(th0, om0, tf, end=1)
    p2f = robot.flight_end(th0, om0, tf, end=2)
    hold = 12
    t = np.concatenate([t_swing, t_detach + tf, np.full(hold, t_detach + flight_time)])
    p1 = np.concatenate([p1s, p1f, np.repeat(p1f[-1:], hold, axis=0)])
    p2 = np.concatenate([p2s, p2f, np.repeat(p2f[-1:], hold, axis=0)])
    phase = ["swing"] * len(t_swing) + ["flight"] * len(tf) + ["caught"] * hold
    return t, p1, p2, phase


def write_jump_gif(
    path: str | Path,
    robot: ClimbingRobot,
    swing_states: ArrayLike,
    dt: float,
    detach_index: int,
    flight_time: float,
    *,
    caught: bool = True,
    size: int = 360,
    frame_dt: float = 0.04,
    title: str = "",
) -> int:
    """Write the animation to ``path`` and return the number of frames.

    The pegs are drawn as circles (peg B with the catch radius), the bar as a line between
    its two end masses; the end that must catch peg B is drawn in red.
    """
    from PIL import Image, ImageDraw

    t, p1, p2, phase = jump_frames(
        robot, swing_states, dt, detach_index, flight_time, frame_dt=frame_dt
    )
    peg = np.asarray(robot.peg_offset)
    pts = np.concatenate([p1, p2, [[0.0, 0.0]], [peg]])
    lo = pts.min(axis=0) - 0.3
    hi = pts.max(axis=0) + 0.3
    span = float(max(hi - lo))
    scale = (size - 20) / span

    def px(p: Sequence[float]) -> tuple[float, float]:
        return (10 + (p[0] - lo[0]) * scale, size - 10 - (p[1] - lo[1]) * scale)

    frames = []
    r_peg = max(3.0, 0.04 * scale)
    r_catch = robot.catch_radius * scale
    r_mass = max(3.0, 0.05 * scale)
    catching = p2 if robot.catch_end == 2 else p1
    other = p1 if robot.catch_end == 2 else p2
    for k in range(len(t)):
        img = Image.new("P", (size, size + 22), 0)
        img.putpalette(
            [255, 255, 255, 30, 30, 30, 200, 40, 40, 40, 90, 200, 150, 150, 150] + [0] * 741
        )
        d = ImageDraw.Draw(img)
        for c, r, col in ((np.zeros(2), r_peg, 1), (peg, r_peg, 1)):
            x, y = px(c)
            d.ellipse([x - r, y - r, x + r, y + r], fill=col)
        x, y = px(peg)
        d.ellipse([x - r_catch, y - r_catch, x + r_catch, y + r_catch], outline=4)
        # trace of the catching end
        for j in range(max(0, k - 25), k):
            a, b = px(catching[j]), px(catching[j + 1])
            d.line([a, b], fill=4, width=1)
        d.line([px(p1[k]), px(p2[k])], fill=1, width=3)
        for p, col in ((other[k], 3), (catching[k], 2)):
            x, y = px(p)
            d.ellipse([x - r_mass, y - r_mass, x + r_mass, y + r_mass], fill=col)
        label = {"swing": "swing", "flight": "free flight", "caught": "caught" if caught else
                 "missed"}[phase[k]]
        d.text((8, size + 4), f"t = {t[k]:5.2f} s   {label}   {title}", fill=1)
        frames.append(img)
    path = Path(path)
    frames[0].save(
        path, save_all=True, append_images=frames[1:], duration=int(frame_dt * 1000), loop=0,
        optimize=False,
    )
    return len(frames)
