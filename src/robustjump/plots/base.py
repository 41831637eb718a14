"""Figures and axes made without pyplot, so that drawing needs no backend."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure, SubFigure
from numpy.typing import ArrayLike

from robustjump.errors import DimensionError

__all__ = ["axes_or_new", "axes_pair", "new_figure", "point"]


def new_figure(figsize: tuple[float, float] = (6.4, 4.8), **kwargs: Any) -> Figure:
    """A :class:`~matplotlib.figure.Figure` not registered with pyplot.

    It can be saved with ``fig.savefig`` and shown in a notebook; nothing has to close it.
    """
    return Figure(figsize=figsize, **kwargs)


def axes_or_new(ax: Axes | None, figsize: tuple[float, float] = (6.4, 4.8),
                **kwargs: Any) -> Axes:
    """``ax``, or the axes of a new figure (see :func:`new_figure`) when it is ``None``."""
    if ax is not None:
        return ax
    out: Axes = new_figure(figsize, **kwargs).subplots()
    return out


def axes_pair(
    axes: Sequence[Axes] | None, figsize: tuple[float, float] = (12.0, 4.8), **kwargs: Any
) -> tuple[Figure | SubFigure, Axes, Axes]:
    """The figure and the two axes of a two-panel plot: ``axes``, or a new 1 x 2 figure.

    ``kwargs`` go to ``subplots`` of the new figure (e.g. ``sharex=True``).

    Raises
    ------
    ValueError
        If ``axes`` does not hold exactly two axes.
    """
    if axes is None:
        left, right = new_figure(figsize).subplots(1, 2, **kwargs)
    else:
        pair = list(axes)
        if len(pair) != 2:
            raise ValueError(f"axes must hold 2 Axes, got {len(pair)}")
        left, right = pair
    fig = left.figure
    assert fig is not None
    return fig, left, right


def point(p: ArrayLike, name: str = "point") -> tuple[float, float]:
    """A 2-D point as two floats (for ``ax.plot(*point(p), ...)``)."""
    x = np.asarray(p, float).reshape(-1)
    if x.shape != (2,):
        raise DimensionError(f"{name} must have shape (2,), got {x.shape}")
    return float(x[0]), float(x[1])
