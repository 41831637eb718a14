"""The jump animated: swing, detach, free flight and catch, beside the state on the preimage.

Drawn with :mod:`matplotlib.animation`: a :class:`~matplotlib.animation.FuncAnimation` moves
the bar, its ends, the clock and the state on the goal preimage; the GIF is written by a
Pillow writer, and an MP4 by ffmpeg when it is installed.  The writers draw the still parts
once and each frame only the moving ones (blitting), so a frame costs a small part of a
full drawing.  The positions and states come from :func:`robustjump.views.jump_frames`; nothing
here computes the motion.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib import animation
from matplotlib.artist import Artist
from matplotlib.axis import Axis
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.image import FigureImage
from matplotlib.lines import Line2D
from matplotlib.patches import Circle
from PIL import Image

from robustjump.climbing.preimage import PreimageGrid
from robustjump.core import checks
from robustjump.plots.base import new_figure
from robustjump.plots.clock import add_clock
from robustjump.plots.preimage import plot_preimage
from robustjump.plots.style import (
    HANDLERS,
    THETA,
    THETADOT,
    Canvas,
    axis_label,
    labelled_artists,
    settle_layout,
    style_context,
)
from robustjump.views import JumpFrames

__all__ = ["BlitFFMpegWriter", "BlitPillowWriter", "animate_jump", "frame_canvas",
           "write_jump_animation", "write_jump_gif"]

_PHASES = {"swing": "swing on peg A", "flight": "free flight"}


class _FrameCanvas(Canvas):
    """An Agg canvas that renders only when a writer grabs a frame (no window to refresh)."""

    def draw_idle(self, *args: Any, **kwargs: Any) -> None:
        """Nothing: the writers render each frame themselves."""


def frame_canvas(fig: Figure) -> FigureCanvasAgg:
    """Attach to ``fig`` an Agg canvas that renders only when a writer grabs a frame."""
    checks.instance(fig, "fig", Figure)
    return _FrameCanvas(fig)


def _animated(artist: Artist) -> list[Artist]:
    """The animated artists under ``artist``, in drawing order (as ``findobj`` lists them),
    without looking into the axes' axis objects (their ticks never move)."""
    out: list[Artist] = []
    for child in artist.get_children():
        if not isinstance(child, Axis):
            out += _animated(child)
            if child.get_animated():
                out.append(child)
    return out


class _Blitter:
    """Renders the still artists of a figure once, then only the animated ones per frame.

    After each frame, :attr:`dirty` holds the pixel boxes ``(x0, y0, x1, y1)`` (origin at
    the top left) that may differ from the previous frame: where the moving artists are
    now and where they were.
    """

    def __init__(self, fig: Figure) -> None:
        self.fig = fig
        self.moving: list[Artist] = _animated(fig)
        self.background: Any = None
        self._last: list[tuple[int, int, int, int]] = []
        self.dirty: list[tuple[int, int, int, int]] = []

    def _boxes(self) -> list[tuple[int, int, int, int]]:
        canvas = self.fig.canvas
        assert isinstance(canvas, FigureCanvasAgg)
        renderer = canvas.get_renderer()
        w, h = canvas.get_width_height()
        out = []
        for a in self.moving:
            if isinstance(a, FigureImage):  # the clock: an image at fixed pixels
                ih, iw = np.asarray(a.get_array()).shape[:2]
                x0, y0, x1, y1 = float(a.ox), float(a.oy), float(a.ox + iw), float(a.oy + ih)
            else:
                if isinstance(a, Line2D):  # its points and markers (Line2D.get_window_extent)
                    xy = a.get_transform().transform(a.get_xydata())
                    xy = xy[np.isfinite(xy).all(axis=1)]
                    if not len(xy):
                        continue
                    ms = 0.5 * a.get_markersize() / 72.0 * self.fig.dpi
                    (x0, y0), (x1, y1) = xy.min(axis=0) - ms, xy.max(axis=0) + ms
                else:
                    bb = a.get_window_extent(renderer)
                    x0, y0, x1, y1 = bb.x0, bb.y0, bb.x1, bb.y1
                if not np.all(np.isfinite([x0, y0, x1, y1])) or x1 < x0 or y1 < y0:
                    continue
                pad = 4.0 + self.fig.dpi / 72.0 * (getattr(a, "get_linewidth", lambda: 1.0)()
                                                   + 4.0)
                x0, y0, x1, y1 = x0 - pad, y0 - pad, x1 + pad, y1 + pad
            box = (max(0, int(np.floor(x0))), max(0, int(np.floor(h - y1))),
                   min(w, int(np.ceil(x1)) + 1), min(h, int(np.ceil(h - y0)) + 1))
            if box[2] > box[0] and box[3] > box[1]:
                out.append(box)
        return out

    def render(self) -> memoryview:
        canvas = self.fig.canvas
        assert isinstance(canvas, FigureCanvasAgg)
        if self.background is None:
            shown = [a.get_visible() for a in self.moving]
            for a in self.moving:
                a.set_visible(False)
            canvas.draw()
            self.background = canvas.copy_from_bbox(self.fig.bbox)
            for a, v in zip(self.moving, shown, strict=True):
                a.set_visible(v)
        else:
            canvas.restore_region(self.background)
        for a in self.moving:
            self.fig.draw_artist(a)
        now = self._boxes()
        self.dirty = self._last + now
        self._last = now
        return canvas.buffer_rgba()


Box = tuple[int, int, int, int]


def _merge(boxes: Sequence[Box]) -> list[Box]:
    """Fewer boxes covering ``boxes``: two are joined while their union is no larger than
    the two together (a moving artist's box now and a frame ago, mostly)."""
    out = list(dict.fromkeys(boxes))
    joined = True
    while joined:
        joined = False
        for i in range(len(out)):
            for j in range(i + 1, len(out)):
                a, b = out[i], out[j]
                u = (min(a[0], b[0]), min(a[1], b[1]), max(a[2], b[2]), max(a[3], b[3]))
                if _area(u) <= _area(a) + _area(b):
                    out[i] = u
                    del out[j]
                    joined = True
                    break
            if joined:
                break
    return out


def _area(box: Box) -> int:
    return (box[2] - box[0]) * (box[3] - box[1])


class _PaletteMap:
    """Each RGB colour to its index in a fixed palette, as Pillow maps it, remembered.

    A colour met for the first time is mapped by Pillow (nearest palette colour, no
    dithering: each pixel on its own); later it is looked up, so a frame costs a few array
    operations.
    """

    def __init__(self, palette: Image.Image) -> None:
        self.palette = palette
        self._index = np.zeros(1 << 24, np.uint8)  # by 0xBBGGRR; pages filled as used
        self._known = np.zeros(1 << 24, bool)

    def __call__(self, pixels: np.ndarray) -> np.ndarray:
        """The palette indices of RGBA pixels read as little-endian uint32 (alpha ignored)."""
        key = pixels & 0xFFFFFF  # 0xBBGGRR
        new = np.unique(key[~self._known[key]])
        if new.size:
            colours = np.stack([new & 255, (new >> 8) & 255, new >> 16], axis=-1)
            strip = Image.fromarray(colours.astype(np.uint8)[None])
            self._index[new] = np.asarray(strip.quantize(palette=self.palette,
                                                         dither=Image.Dither.NONE))[0]
            self._known[new] = True
        out: np.ndarray = self._index[key]
        return out


class BlitPillowWriter(animation.PillowWriter):
    """:class:`~matplotlib.animation.PillowWriter` that blits, on one fixed palette.

    The palette is taken from the first frame, so every frame maps to the same colours
    (deterministic bytes, no flicker) and the GIF is written without re-quantising.
    """

    def setup(self, fig: Figure, outfile: Any, dpi: float | None = None) -> None:
        """Prepare the writer (see :meth:`matplotlib.animation.AbstractMovieWriter.setup`)."""
        super().setup(fig, outfile, dpi)
        self._blit = _Blitter(fig)
        self._first: Image.Image | None = None
        self._map: _PaletteMap | None = None
        self._frames: list[np.ndarray] = []

    def grab_frame(self, **savefig_kwargs: Any) -> None:
        """Render the moving artists over the still background and keep the frame.

        Only the pixels that may have changed (where the moving artists are and were) are
        mapped to the palette again; the rest is the previous frame's.
        """
        w, h = self.fig.canvas.get_width_height()
        rgba = np.asarray(self._blit.render()).reshape(h, w, 4)
        if self._map is None:
            rgb = Image.fromarray(np.ascontiguousarray(rgba[..., :3]))
            palette = rgb.quantize(255, method=Image.Quantize.MEDIANCUT,
                                   dither=Image.Dither.NONE)
            self._first = rgb.quantize(palette=palette, dither=Image.Dither.NONE)
            self._map = _PaletteMap(palette)
            self._frames.append(np.asarray(self._first))
            return
        frame = self._frames[-1].copy()
        pixels = rgba.view("<u4")[..., 0]
        for x0, y0, x1, y1 in _merge(self._blit.dirty):
            frame[y0:y1, x0:x1] = self._map(pixels[y0:y1, x0:x1])
        self._frames.append(frame)

    def finish(self) -> None:
        """Write the GIF."""
        first = self._first
        assert first is not None
        palette = first.getpalette()
        assert palette is not None
        images = [first]
        for frame in self._frames[1:]:  # the frame's indices (not copied), the first's palette
            image = Image.frombuffer("P", first.size, frame, "raw", "P", 0, 1)
            image.putpalette(palette)
            images.append(image)
        images[0].save(self.outfile, save_all=True, append_images=images[1:],
                       duration=int(round(1000.0 / self.fps)), loop=0, optimize=False)


class BlitFFMpegWriter(animation.FFMpegWriter):
    """:class:`~matplotlib.animation.FFMpegWriter` that blits (ffmpeg must be installed)."""

    def setup(self, fig: Figure, outfile: Any, dpi: float | None = None) -> None:
        """Prepare the writer and start ffmpeg."""
        super().setup(fig, outfile, dpi)
        self._blit = _Blitter(fig)

    def grab_frame(self, **savefig_kwargs: Any) -> None:
        """Render the moving artists over the still background and pipe the frame."""
        proc: Any = getattr(self, "_proc")  # noqa: B009 - the ffmpeg process of the base class
        proc.stdin.write(bytes(self._blit.render()))


def save_animation(make: Callable[[], animation.FuncAnimation], gif: Path, fps: int,
                   dpi: float, mp4: bool) -> list[Path]:
    """Save the animation that ``make()`` builds as ``gif`` (:class:`BlitPillowWriter`) and,
    with ``mp4`` and ffmpeg installed, built afresh as an MP4 beside it
    (:class:`BlitFFMpegWriter`), in the common style.  Returns the files written."""
    written = []
    with style_context():
        make().save(gif, writer=BlitPillowWriter(fps=fps), dpi=dpi)
        written.append(gif)
        if mp4 and animation.writers.is_available("ffmpeg"):
            out = gif.with_suffix(".mp4")
            make().save(out, writer=BlitFFMpegWriter(fps=fps, codec="h264"), dpi=dpi)
            written.append(out)
    return written


def _scene_limits(frames: JumpFrames, pad: float = 0.35) -> tuple[np.ndarray, np.ndarray]:
    pts = np.concatenate([frames.p1, frames.p2, [[0.0, 0.0]], [frames.peg]])
    lo, hi = pts.min(axis=0) - pad, pts.max(axis=0) + pad
    centre, half = 0.5 * (lo + hi), 0.5 * float(max(hi - lo))
    return centre - half, centre + half


def animate_jump(
    frames: JumpFrames,
    background: PreimageGrid | None = None,
    *,
    curves: Sequence[np.ndarray] | None = None,
    title: str = "",
    size: tuple[float, float] = (10.0, 7.2),
    dpi: float = 100.0,
) -> tuple[Figure, animation.FuncAnimation]:
    """The figure and the animation of a jump (:func:`write_jump_animation` saves it).

    Parameters
    ----------
    frames : JumpFrames
        Positions of both ends, and the state, at each frame.
    background : PreimageGrid, optional
        The goal preimage behind the state panel (no state panel when ``None`` or when
        ``frames`` holds no states).
    curves : list of (k, 2) arrays, optional
        The centre curve of the preimage (keeps thin bands visible).
    title : str
        Names the plan in the title.
    size : (float, float)
        Figure size, inches (``size * dpi`` pixels).
    dpi : float

    Returns
    -------
    (Figure, FuncAnimation)
    """
    checks.instance(frames, "frames", JumpFrames)
    if background is not None:
        checks.instance(background, "background", PreimageGrid)
    with style_context():
        return _animate(frames, background, curves, title, size, dpi)


def _animate(frames: JumpFrames, background: PreimageGrid | None,
             curves: Sequence[np.ndarray] | None, title: str, size: tuple[float, float],
             dpi: float) -> tuple[Figure, animation.FuncAnimation]:
    fig = new_figure(size, dpi=dpi)
    _FrameCanvas(fig)
    panel = background is not None and frames.states is not None
    if panel:
        scene, state_ax = fig.subplots(1, 2, width_ratios=[1.25, 1.0])
    else:
        scene, state_ax = fig.subplots(), None
    lo, hi = _scene_limits(frames)
    scene.set_aspect("equal")
    scene.set_xlim(lo[0], hi[0])
    scene.set_ylim(lo[1], hi[1])
    scene.set_xlabel(axis_label("x", "m"))
    scene.set_ylabel(axis_label("y", "m"))
    peg = np.asarray(frames.peg, float)
    scene.plot([0.0], [0.0], "ks", ms=7, label="peg A (the pivot)")
    scene.plot([peg[0]], [peg[1]], "k^", ms=8, label="peg B (to catch)")
    scene.add_patch(Circle((float(peg[0]), float(peg[1])), frames.catch_radius, fill=False,
                           ec="tab:blue", lw=1.0, ls="--",
                           label=f"catch radius ε = {frames.catch_radius:g} m"))
    scene.annotate("peg A", (0.0, 0.0), xytext=(8, 6), textcoords="offset points")
    scene.annotate("peg B", (float(peg[0]), float(peg[1])), xytext=(8, 6),
                   textcoords="offset points")
    catching = frames.p2 if frames.catch_end == 2 else frames.p1
    other = frames.p1 if frames.catch_end == 2 else frames.p2
    (bar,) = scene.plot([], [], "-", color="0.25", lw=4, solid_capstyle="round",
                        animated=True, label="bar")
    (trace,) = scene.plot([], [], "-", color="tab:red", lw=1.0, alpha=0.6, animated=True,
                          label="path of the catching end (last 0.5 s)")
    (end_c,) = scene.plot([], [], "o", color="tab:red", ms=8, animated=True,
                          label=f"catching end (end {frames.catch_end})")
    (end_o,) = scene.plot([], [], "o", color="tab:blue", ms=7, animated=True,
                          label="other end")
    scene.set_title("the robot in the plane of the pegs")
    moving: list[Artist] = [bar, trace, end_c, end_o]
    k_detach = next((k for k, ph in enumerate(frames.phase) if ph != "swing"),
                    len(frames.t) - 1)
    t_detach = float(frames.t[k_detach])
    state_pt = state_trace = None
    wrap_lo = 0.0
    if panel and state_ax is not None and background is not None and frames.states is not None:
        plot_preimage(background, ax=state_ax, curves=curves)
        wrap_lo = float(background.theta0[0])
        (state_trace,) = state_ax.plot([], [], "-", color="tab:red", lw=1.0, animated=True,
                                       label="state along the swing")
        (state_pt,) = state_ax.plot([], [], "o", color="tab:red", mec="k", ms=8,
                                    animated=True, label="state now (detach state in flight)")
        xd = frames.states[k_detach]
        state_ax.plot([wrap_lo + (xd[0] - wrap_lo) % (2 * math.pi)], [xd[1]], "k*", ms=11,
                      label="detach state")
        state_ax.set_xlabel(THETA)
        state_ax.set_ylabel(THETADOT)
        state_ax.set_title("the state on the goal preimage")
        moving += [state_trace, state_pt]
    handles = [h for a in fig.get_axes() for h in labelled_artists(a)]
    fig.legend(handles, [h.get_label() for h in handles], loc="outside lower center",
               ncols=4, handler_map=HANDLERS)
    fig.suptitle(f"{title + ': ' if title else ''}swing, detach at t = {t_detach:.2f} s, "
                 "free flight and catch")
    settle_layout(fig)
    clock = add_clock(scene, columns=16)
    moving.append(clock.image)
    trail = max(1, int(round(0.5 / frames.frame_dt)))
    states = None if frames.states is None else np.asarray(frames.states, float).copy()
    if states is not None:
        states[:, 0] = wrap_lo + np.mod(states[:, 0] - wrap_lo, 2 * math.pi)

    def update(k: int) -> list[Artist]:
        bar.set_data([frames.p1[k, 0], frames.p2[k, 0]], [frames.p1[k, 1], frames.p2[k, 1]])
        j = max(0, k - trail)
        trace.set_data(catching[j : k + 1, 0], catching[j : k + 1, 1])
        end_c.set_data([catching[k, 0]], [catching[k, 1]])
        end_o.set_data([other[k, 0]], [other[k, 1]])
        ph = frames.phase[k]
        what = _PHASES.get(ph, "caught" if frames.caught else "missed")
        clock.set_text(f"t = {frames.t[k]:5.2f} s\n{what}")
        if states is not None and state_pt is not None and state_trace is not None:
            upto = min(k, k_detach)
            s = states[max(0, upto - trail) : upto + 1].copy()
            jumps = np.nonzero(np.abs(np.diff(s[:, 0])) > math.pi)[0]
            s = np.insert(s, jumps + 1, np.nan, axis=0)
            state_trace.set_data(s[:, 0], s[:, 1])
            state_pt.set_data([states[k, 0]], [states[k, 1]])
        return moving

    anim = animation.FuncAnimation(fig, update, frames=len(frames.t), blit=False,
                                   interval=1000.0 * frames.frame_dt, repeat=False)
    return fig, anim


def write_jump_animation(
    path: str | Path,
    frames: JumpFrames,
    background: PreimageGrid | None = None,
    *,
    curves: Sequence[np.ndarray] | None = None,
    title: str = "",
    mp4: bool = True,
    dpi: float = 100.0,
) -> list[Path]:
    """Write the animation of a jump as ``path`` (GIF) and, with ffmpeg, beside it as MP4.

    Parameters
    ----------
    path : str or Path
        The GIF to write; the MP4 gets the same name with the suffix ``.mp4``.
    frames, background, curves, title
        See :func:`animate_jump`.
    mp4 : bool
        Also write the MP4 when ffmpeg is installed.
    dpi : float
        Pixels per inch (the figure is 10 x 7.2 inches: 1000 x 720 pixels at 100).

    Returns
    -------
    list of Path
        The files written.
    """
    checks.path(path, "path")
    checks.instance(frames, "frames", JumpFrames)
    if background is not None:
        checks.instance(background, "background", PreimageGrid)
    fps = max(1, int(round(1.0 / frames.frame_dt)))
    return save_animation(
        lambda: _animate(frames, background, curves, title, (10.0, 7.2), dpi)[1],
        Path(path), fps, dpi, mp4)


def write_jump_gif(path: str | Path, frames: JumpFrames, *, title: str = "",
                   background: PreimageGrid | None = None) -> int:
    """Write the GIF of ``frames`` (:func:`write_jump_animation` without MP4).

    Returns
    -------
    int
        The number of frames.
    """
    checks.path(path, "path")
    checks.instance(frames, "frames", JumpFrames)
    if background is not None:
        checks.instance(background, "background", PreimageGrid)
    write_jump_animation(path, frames, background, title=title, mp4=False)
    return len(frames.t)
