"""Animated GIF of a jump: swing, detach, free flight and catch, drawn with Pillow.

Pillow draws each frame directly (no matplotlib), so a few hundred frames take well under a
second and the bytes are deterministic for the same input.  The positions come from
:func:`robustjump.views.jump_frames`; nothing here computes the motion.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike
from PIL import Image, ImageDraw

from robustjump.views import JumpFrames

__all__ = ["write_jump_gif"]


def write_jump_gif(
    path: str | Path,
    frames: JumpFrames,
    *,
    size: int = 360,
    title: str = "",
) -> int:
    """Write the animation of ``frames`` to ``path`` and return the number of frames.

    The pegs are drawn as circles (peg B with the catch radius), the bar as a line between
    its two end masses; the end that must catch peg B is drawn in red.

    Parameters
    ----------
    path : str or Path
        The GIF to write.
    frames : JumpFrames
        Positions of both ends at each frame.
    size : int
        Width of the image, pixels.
    title : str
        Shown in the caption.
    """
    t, p1, p2, phase = frames.t, frames.p1, frames.p2, frames.phase
    caught = frames.caught
    peg = np.asarray(frames.peg)
    pts = np.concatenate([p1, p2, [[0.0, 0.0]], [peg]])
    lo = pts.min(axis=0) - 0.3
    hi = pts.max(axis=0) + 0.3
    span = float(max(hi - lo))
    scale = (size - 20) / span

    def px(p: ArrayLike) -> tuple[float, float]:
        p = np.asarray(p, float)
        return (10 + (p[0] - lo[0]) * scale, size - 10 - (p[1] - lo[1]) * scale)

    images = []
    r_peg = max(3.0, 0.04 * scale)
    r_catch = frames.catch_radius * scale
    r_mass = max(3.0, 0.05 * scale)
    catching = p2 if frames.catch_end == 2 else p1
    other = p1 if frames.catch_end == 2 else p2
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
        images.append(img)
    path = Path(path)
    images[0].save(
        path, save_all=True, append_images=images[1:], duration=int(frames.frame_dt * 1000),
        loop=0, optimize=False,
    )
    return len(images)
