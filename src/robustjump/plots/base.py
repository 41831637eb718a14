"""Figures and axes made without pyplot, so that drawing needs no backend."""

from __future__ import annotations

import functools
from collections.abc import Callable, Mapping, Sequence
from typing import Any, TypeVar

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure, SubFigure
from numpy.typing import ArrayLike

from robustjump.core import checks
from robustjump.errors import ConfigError, DimensionError, RobustJumpError, data_error

__all__ = ["axes_or_new", "axes_pair", "new_figure", "point", "planar_states", "polygon",
           "data_keys", "reads_table"]

F = TypeVar("F", bound=Callable[..., Any])


def new_figure(figsize: tuple[float, float] = (6.4, 4.8), **kwargs: Any) -> Figure:
    """A :class:`~matplotlib.figure.Figure` not registered with pyplot.

    It can be saved with ``fig.savefig`` and shown in a notebook; nothing has to close it.
    """
    w, h = checks.vector(figsize, "figsize", 2)
    if not (w > 0 and h > 0):
        raise ConfigError(f"figsize must be two sizes > 0, in inches, got ({w}, {h})")
    return Figure(figsize=(w, h), **kwargs)


def axes_or_new(ax: Axes | None, figsize: tuple[float, float] = (6.4, 4.8),
                **kwargs: Any) -> Axes:
    """``ax``, or the axes of a new figure (see :func:`new_figure`) when it is ``None``."""
    if ax is not None:
        return checks.instance(ax, "ax", Axes)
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
        pair = checks.instances(axes, "axes", Axes)
        if len(pair) != 2:
            raise DimensionError(f"axes must hold 2 Axes, got {len(pair)}")
        left, right = pair
    fig = left.figure
    assert fig is not None
    return fig, left, right


def point(p: ArrayLike, name: str = "point") -> tuple[float, float]:
    """A 2-D point as two floats (for ``ax.plot(*point(p), ...)``)."""
    x = checks.array(p, name, finite=False).reshape(-1)
    if x.shape != (2,):
        raise DimensionError(f"{name} must have shape (2,), got {x.shape}")
    return float(x[0]), float(x[1])


def planar_states(value: ArrayLike, name: str = "states", *, flat: bool = False) -> np.ndarray:
    """States of a phase plane as a float array of shape (k, 2) (NaN allowed: a gap); with
    ``flat``, any array of ``2 k`` numbers is taken row by row."""
    arr = checks.array(value, name, finite=False)
    if flat and arr.size % 2 == 0:
        arr = arr.reshape(-1, 2)
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise DimensionError(f"{name} must have shape (k, 2), got {arr.shape}")
    return arr


def polygon(value: Any, name: str = "poly") -> np.ndarray:
    """The vertices, shape (k, 2), of a 2-D polytope (anything with ``vertices()``)."""
    checks.protocol(value, name, "a 2-D polytope (with vertices())", ("vertices",))
    V = np.asarray(value.vertices(), dtype=float)
    if V.ndim != 2 or V.shape[1] != 2:
        raise DimensionError(f"{name} must be a 2-D polytope, got vertices of shape {V.shape}")
    return V


def data_keys(data: Any, name: str, *paths: str) -> Any:
    """``data`` if it is a mapping holding every dotted key of ``paths`` (``"settings.noise"``
    needs ``data["settings"]["noise"]``), else a ConfigError naming the first missing one."""
    if not isinstance(data, Mapping):
        raise ConfigError(f"{name} must be a mapping, got {type(data).__name__}")
    for path in paths:
        node: Any = data
        done: list[str] = []
        for key in path.split("."):
            if not isinstance(node, Mapping) or key not in node:
                where = ".".join(done) or "the top level"
                raise ConfigError(f"{name}: missing key {key!r} at {where}")
            node = node[key]
            done.append(key)
    return data


def reads_table(what: str) -> Callable[[F], F]:
    """Decorate a figure function that draws from a JSON table (``what``, as the user knows
    it, e.g. ``"validation.json"``): an entry of the wrong kind, or missing, deep in the
    table raises :class:`~robustjump.errors.ConfigError` naming the function, the table
    and the entry, in place of the ``KeyError``, ``TypeError`` or ``ValueError`` it meets
    while drawing.  The original error is chained (``__cause__``).
    """
    def decorate(func: F) -> F:
        @functools.wraps(func)
        def wrapper(*args: Any, **kwargs: Any) -> Any:
            try:
                return func(*args, **kwargs)
            except RobustJumpError:
                raise
            except (KeyError, TypeError, ValueError, IndexError, AttributeError) as err:
                raise data_error(f"{func.__name__}: not the content of {what}", err) from err

        return wrapper  # type: ignore[return-value]

    return decorate
