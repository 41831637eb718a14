"""The clock of the animations: monospace text stamped from glyph images rendered once.

Rendering a new string with FreeType at every frame is most of the cost of a blitted frame
(the moving lines take a few milliseconds).  :func:`add_clock` renders each character of
a monospace font once, at the figure's resolution, and composes every frame's text from
them with numpy into a :class:`~matplotlib.image.FigureImage`, drawn at a fixed pixel
position in a white box, so the writers draw it like any other animated artist.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import RendererAgg
from matplotlib.figure import Figure
from matplotlib.font_manager import FontProperties, findfont, get_font
from matplotlib.image import FigureImage
from numpy.typing import NDArray

from robustjump.core import checks

__all__ = ["Clock", "add_clock"]

FONT = "DejaVu Sans Mono"


class _Stamp(FigureImage):
    """A :class:`~matplotlib.image.FigureImage` of opaque RGB pixels, copied as they are.

    On a raster canvas at the figure's resolution the pixels are handed to the renderer
    unchanged (what :meth:`~matplotlib.image.FigureImage.make_image` would compute, without
    its resampling pass); elsewhere (vector output, another resolution) it draws as a
    figure image.
    """

    _rgba: NDArray[np.uint8] | None = None

    def set_data(self, A: Any) -> None:
        """Set the pixels (an ``(h, w, 3)`` uint8 array)."""
        super().set_data(A)
        rgb = np.asarray(A)
        rgba = np.dstack([rgb, np.full(rgb.shape[:2], 255, np.uint8)])
        # the rows bottom up, as a figure image of origin "upper" hands them to the renderer
        self._rgba = np.ascontiguousarray(rgba[::-1])

    def draw(self, renderer: Any) -> None:
        """Copy the pixels at their place, or draw as a figure image."""
        fig = self.get_figure(root=True)
        if (not isinstance(renderer, RendererAgg) or fig is None or renderer.dpi != fig.dpi
                or self._rgba is None or self.origin != "upper" or not self.get_visible()
                or self.get_alpha() is not None or self.get_clip_path() is not None):
            super().draw(renderer)
            return
        gc = renderer.new_gc()
        if self.get_clip_on() and self.get_clip_box() is not None:
            gc.set_clip_rectangle(self.get_clip_box())
        renderer.draw_image(gc, self.ox, self.oy, self._rgba)
        gc.restore()
        self.stale = False


class Clock:
    """Lines of monospace text in a white box, composed from glyphs rendered once.

    Parameters
    ----------
    fig : Figure
    xo, yo : int
        Pixel position of the box's lower left corner in the figure.
    columns, lines : int
        Size of the box, in characters.
    fontsize : float
        Points.

    Attributes
    ----------
    image : matplotlib.image.FigureImage
        The animated artist that shows the text (add it to the artists an animation moves).
    """

    def __init__(self, fig: Figure, xo: int, yo: int, *, columns: int, lines: int,
                 fontsize: float = 11.0) -> None:
        checks.instance(fig, "fig", Figure)
        xo, yo = checks.integer(xo, "xo", -10**6, 10**6), checks.integer(yo, "yo", -10**6, 10**6)
        columns = checks.integer(columns, "columns", 1, 10**4)
        lines = checks.integer(lines, "lines", 1, 10**4)
        fontsize = checks.positive(fontsize, "fontsize")
        self.image: FigureImage = _Stamp(fig, offsetx=xo, offsety=yo, origin="upper",
                                         animated=True)
        self._dpi = float(fig.dpi)
        self._prop = FontProperties(family=FONT, size=fontsize)
        font = get_font(findfont(self._prop))
        font.set_size(fontsize, self._dpi)
        self._advance = font.load_char(ord("0")).linearHoriAdvance / 65536.0
        font.set_text("gÉ")
        self._descent = font.get_descent() / 64.0
        self._line = fontsize * 1.25 * self._dpi / 72.0
        self._pad = int(round(0.35 * fontsize * self._dpi / 72.0))
        self._cell = (int(math.ceil(self._line)) + 3, int(math.ceil(self._advance)) + 2)
        self._glyphs: dict[str, NDArray[np.uint8]] = {}
        self._columns, self._lines = int(columns), int(lines)
        self._text = ""
        self.set_text("")

    @property
    def box(self) -> tuple[int, int, int, int]:
        """``(x0, y0, x1, y1)``: the pixels the clock covers (origin lower left)."""
        h, w = np.asarray(self.image.get_array()).shape[:2]
        return (int(self.image.ox), int(self.image.oy), int(self.image.ox) + w,
                int(self.image.oy) + h)

    def _glyph(self, ch: str) -> NDArray[np.uint8]:
        if ch not in self._glyphs:
            h, w = self._cell
            r = RendererAgg(w, h, self._dpi)
            gc = r.new_gc()
            gc.set_foreground((0.0, 0.0, 0.0, 1.0))
            if ch.strip():
                # the baseline, from the top of the cell (Agg draws top-down)
                r.draw_text(gc, 0.0, h - self._descent - 2.0, ch, self._prop, 0.0)
            self._glyphs[ch] = np.asarray(r.buffer_rgba())[..., 3].copy()
        return self._glyphs[ch]

    def get_text(self) -> str:
        """The text shown."""
        return self._text

    def set_text(self, text: str) -> None:
        """Show ``text`` (lines and columns beyond the box's size are cut)."""
        self._text = text
        h, w = self._cell
        width = int(math.ceil(self._columns * self._advance)) + 2 * self._pad + 2
        height = int(math.ceil(self._lines * self._line)) + 2 * self._pad
        ink = np.zeros((height, width), np.uint16)
        for row, line in enumerate(text.split("\n")[: self._lines]):
            y = self._pad + int(round(row * self._line))
            for col, ch in enumerate(line[: self._columns]):
                x = self._pad + int(round(col * self._advance))
                g = self._glyph(ch)
                hh, ww = min(h, height - y), min(w, width - x)
                np.maximum(ink[y:y + hh, x:x + ww], g[:hh, :ww], out=ink[y:y + hh, x:x + ww])
        rgb = np.empty((height, width, 3), np.uint8)
        rgb[...] = (255 - np.minimum(ink, 255)).astype(np.uint8)[..., None]
        rgb[[0, -1], :, :] = 90  # a thin grey frame
        rgb[:, [0, -1], :] = 90
        self.image.set_data(rgb)


def add_clock(ax: Axes, *, columns: int = 20, lines: int = 2, fontsize: float = 11.0,
              inset: float = 0.1) -> Clock:
    """An animated clock at the upper left corner of ``ax``: monospace text in a white box.

    Call it once the figure is laid out (the clock sits at fixed pixels).

    Parameters
    ----------
    ax : Axes
    columns, lines : int
        Size of the box, in characters.
    fontsize : float
        Points.
    inset : float
        Distance from the axes' corner, inches.
    """
    checks.instance(ax, "ax", Axes)
    fig = ax.figure
    assert isinstance(fig, Figure)
    ax.apply_aspect()
    box = ax.get_position()
    width, height = fig.get_size_inches() * fig.dpi
    clock = Clock(fig, 0, 0, columns=columns, lines=lines, fontsize=fontsize)
    x0, y0, x1, y1 = clock.box
    d = inset * fig.dpi
    clock.image.ox = int(round(box.x0 * width + d))
    clock.image.oy = int(round(box.y1 * height - d)) - (y1 - y0)
    # a figure image, drawn at its pixels (``Figure.add_artist`` would give it a transform)
    fig.images.append(clock.image)
    clock.image.set_figure(fig)
    setattr(clock.image, "_remove_method", fig.images.remove)  # noqa: B010 - as figimage
    return clock
