"""Number and array validators shared by every module.

Each validator takes the value and the name the error message should use, and returns the
value in canonical form (a Python ``float``/``int``/``tuple`` or a float array).  Every
failure raises :class:`~robustjump.errors.ConfigError` (bad value) or
:class:`~robustjump.errors.DimensionError` (bad shape) with a message that names the value.
"""

from __future__ import annotations

import functools
import inspect
import math
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar, cast

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robustjump.errors import ConfigError, DimensionError, shorten

__all__ = [
    "is_complex",
    "maneuver",
    "protocol",
    "instance",
    "instances",
    "real",
    "real_arguments",
    "callback",
    "path",
    "finite",
    "positive",
    "non_negative",
    "in_open_interval",
    "integer",
    "vector",
    "interval",
    "number_list",
    "choice",
    "array",
    "state",
    "step_length",
    "seed",
    "real_arrays",
    "broadcast",
    "float_array",
    "flag",
]

FloatArray = NDArray[np.float64]
F = TypeVar("F", bound=Callable[..., Any])
_NUMBER = (int, float, np.floating, np.integer)
#: Longest quotation of a value in a message, characters.
_QUOTE = 80


def _show(value: Any) -> str:
    """``repr(value)`` cut to at most ``_QUOTE`` characters."""
    try:
        text = repr(value)
    except Exception:  # noqa: BLE001 - a broken __repr__ must not hide the real error
        text = f"<{type(value).__name__}>"
    return shorten(text, _QUOTE)


def _cut(err: BaseException) -> str:
    return shorten(str(err), 2 * _QUOTE)


def seed(value: Any, name: str, maximum: int = 2**64 - 1) -> int:
    """A random seed: an ``int`` in ``[0, maximum]`` (default below 2**64)."""
    return integer(value, name, 0, maximum)


def is_complex(value: Any) -> bool:
    """Whether ``value`` holds complex numbers; False for what numpy cannot read as an
    array (a ragged list, say), which the conversion that follows then refuses."""
    try:
        return bool(np.iscomplexobj(value))
    except (TypeError, ValueError, OverflowError):
        return False


#: What :func:`maneuver` asks of a system (the start of the Maneuver protocol).
_MANEUVER_ATTRS = ("state_dim", "input_dim", "dynamics")


def protocol(value: Any, name: str, what: str, attrs: tuple[str, ...]) -> Any:
    """``value`` if it has every attribute of ``attrs``, else a ConfigError naming ``name``,
    ``what`` it must be and the attributes it lacks."""
    if not isinstance(attrs, (tuple, list)) or not all(isinstance(a, str) for a in attrs):
        raise ConfigError(f"attrs must be a tuple of attribute names, got {_show(attrs)}")
    missing = [a for a in attrs if not hasattr(value, a)]
    if missing:
        raise ConfigError(f"{name} must be {what}, got {type(value).__name__} without "
                          f"{', '.join(missing)}")
    return value


def maneuver(value: Any, name: str = "system") -> Any:
    """``value`` if it looks like a :class:`~robustjump.core.maneuver.Maneuver`, else a
    ConfigError naming ``name`` and what is missing."""
    return protocol(value, name, "a Maneuver (robustjump.core.maneuver)", _MANEUVER_ATTRS)


def instance(value: Any, name: str, cls: type | tuple[type, ...], what: str = "") -> Any:
    """``value`` if it is an instance of ``cls``, else a ConfigError naming ``name``."""
    try:
        ok = isinstance(value, cls)
    except TypeError:
        raise ConfigError(f"cls must be a class or a tuple of classes, got {_show(cls)}") from None
    if not ok:
        if not what:
            kinds = cls if isinstance(cls, tuple) else (cls,)
            what = " or ".join(f"a {k.__name__}" for k in kinds)
        raise ConfigError(f"{name} must be {what}, got {type(value).__name__} {_show(value)}")
    return value


def instances(value: Any, name: str, cls: type | tuple[type, ...]) -> list[Any]:
    """``value`` (a list or tuple of instances of ``cls``) as a list, else a ConfigError
    naming ``name`` (and the index of the first wrong entry)."""
    if isinstance(value, (str, bytes, dict)) or not hasattr(value, "__iter__") \
            or not hasattr(value, "__len__"):
        raise ConfigError(f"{name} must be a list, got {type(value).__name__} {_show(value)}")
    out = list(value)
    for i, v in enumerate(out):
        instance(v, f"{name}[{i}]", cls)
    return out


def real(value: Any, name: str) -> Any:
    """``value`` unchanged if it is a real number or a real numeric ndarray, else a
    ConfigError naming ``name``.

    For closed forms that run on floats and arrays alike: nothing is copied or converted,
    and non-finite entries pass (they propagate as numbers do).
    """
    if isinstance(value, np.ndarray):
        if value.dtype.kind in "fiub":
            return value
    elif isinstance(value, (float, np.floating, np.integer, np.bool_)):
        return value
    elif isinstance(value, int):
        if abs(value) < 2**63:
            return value
        raise ConfigError(f"{name} must be a real number of float range, got {_show(value)}")
    if is_complex(value):
        raise ConfigError(f"{name} must be real, got complex entries")
    raise ConfigError(f"{name} must be a real number or a numeric array, got "
                      f"{type(value).__name__} {_show(value)}")


def real_arguments(fn: F) -> F:
    """``fn`` with each positional argument checked by :func:`real` (named after its
    parameter): for closed forms on floats and arrays, whose compiled copies take the
    unchecked function back with ``inspect.unwrap``."""
    if not callable(fn):
        raise ConfigError(f"fn must be callable, got {type(fn).__name__}")
    names = tuple(inspect.signature(fn).parameters)

    @functools.wraps(fn)
    def checked(*args: Any) -> Any:
        for value, name in zip(args, names, strict=False):
            kind = type(value)
            if kind is float or kind is np.float64 or (
                    kind is np.ndarray and value.dtype.kind == "f"):
                continue  # the common cases, at once
            real(value, name)
        return fn(*args)

    return cast(F, checked)


def callback(value: Any, name: str = "progress", *, optional: bool = True) -> Any:
    """``value`` if it is callable (or ``None`` when ``optional``), else a ConfigError naming
    ``name``."""
    if (value is not None or not optional) and not callable(value):
        what = "callable or None" if optional else "callable"
        raise ConfigError(f"{name} must be {what}, got {type(value).__name__} {_show(value)}")
    return value


def path(value: Any, name: str = "path") -> Path:
    """``value`` (a str, bytes or os.PathLike naming something) as a Path, else a
    ConfigError naming ``name``."""
    if isinstance(value, bytes):
        try:
            value = os.fsdecode(value)
        except (UnicodeDecodeError, ValueError) as err:
            raise ConfigError(f"{name}: not a decodable path: {_cut(err)}") from err
    if not isinstance(value, (str, os.PathLike)):
        raise ConfigError(f"{name} must be a str or an os.PathLike, got "
                          f"{type(value).__name__}")
    text = os.fspath(value)
    if not isinstance(text, str) or not text.strip() or "\0" in text:
        raise ConfigError(f"{name}: empty or unusable path {_show(text)}")
    return Path(text)


def real_arrays(name: str, *values: Any) -> None:
    """Refuse complex arrays (``name`` names them in the message)."""
    for v in values:
        if is_complex(v):
            raise ConfigError(f"{name} must be real, got complex entries")


def finite(value: Any, name: str) -> float:
    """``value`` as a finite float (bools and non-numbers are refused)."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, _NUMBER):
        raise ConfigError(f"{name} must be a number, got {type(value).__name__} {_show(value)}")
    out = float(value)
    if not math.isfinite(out):
        raise ConfigError(f"{name} must be finite, got {out}")
    return out


def positive(value: Any, name: str) -> float:
    """``value`` as a finite float > 0."""
    out = finite(value, name)
    if out <= 0.0:
        raise ConfigError(f"{name} must be > 0, got {out}")
    return out


def non_negative(value: Any, name: str) -> float:
    """``value`` as a finite float >= 0."""
    out = finite(value, name)
    if out < 0.0:
        raise ConfigError(f"{name} must be >= 0, got {out}")
    return out


def in_open_interval(value: Any, name: str, lo: float, hi: float) -> float:
    """``value`` as a finite float in ``(lo, hi)``."""
    out = finite(value, name)
    if not lo < out < hi:
        raise ConfigError(f"{name} must be in ({lo:g}, {hi:g}), got {out}")
    return out


def integer(value: Any, name: str, minimum: int = 0, maximum: int | None = None) -> int:
    """``value`` as an ``int`` in ``[minimum, maximum]`` (integral floats are refused)."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        hi = "" if maximum is None else f" and <= {maximum}"
        raise ConfigError(f"{name} must be an integer >= {minimum}{hi}, got {_show(value)}")
    out = int(value)
    if out < minimum or (maximum is not None and out > maximum):
        hi = "" if maximum is None else f" and <= {maximum}"
        raise ConfigError(f"{name} must be an integer >= {minimum}{hi}, got {out}")
    return out


def _sequence(value: Any, name: str, what: str) -> Any:
    if isinstance(value, (str, bytes)) or not hasattr(value, "__len__"):
        raise ConfigError(f"{name} must be a list of {what}, got {_show(value)}")
    return value


def vector(value: Any, name: str, size: int) -> tuple[float, ...]:
    """A list of exactly ``size`` finite numbers, as a tuple of floats."""
    size = integer(size, "size")
    seq = _sequence(value, name, f"{size} numbers")
    if len(seq) != size:
        raise ConfigError(f"{name} must have {size} entries, got {len(seq)}")
    return tuple(finite(v, f"{name}[{i}]") for i, v in enumerate(seq))


def interval(value: Any, name: str) -> tuple[float, float]:
    """A ``[lo, hi]`` pair of finite numbers with ``lo < hi``."""
    lo, hi = vector(value, name, 2)
    if not lo < hi:
        raise ConfigError(f"{name} must have minimum < maximum, got [{lo}, {hi}]")
    return lo, hi


def number_list(
    value: Any, name: str, *, lower: float | None = None, strict: bool = False,
    min_length: int = 1,
) -> tuple[float, ...]:
    """A list of finite numbers, each ``> lower`` (``strict``) or ``>= lower``."""
    seq = _sequence(value, name, "numbers")
    if len(seq) < min_length:
        raise ConfigError(f"{name} must hold at least {min_length} number(s), got {len(seq)}")
    out = tuple(finite(v, f"{name}[{i}]") for i, v in enumerate(seq))
    if lower is not None:
        bad = [v for v in out if (v <= lower if strict else v < lower)]
        if bad:
            op = ">" if strict else ">="
            raise ConfigError(f"{name} must hold numbers {op} {lower:g}, got {bad[0]}")
    return out


def choice(value: Any, name: str, options: tuple[str, ...]) -> str:
    """One of the strings ``options``."""
    if not isinstance(options, (tuple, list)) or not all(isinstance(o, str) for o in options):
        raise ConfigError(f"options must be a tuple of strings, got {_show(options)}")
    if not isinstance(value, str) or value not in options:
        listed = ", ".join(repr(o) for o in options)
        raise ConfigError(f"{name} must be one of {listed}, got {_show(value)}")
    return value


def array(
    value: ArrayLike, name: str, shape: tuple[int | None, ...] | None = None,
    *, finite: bool = True,
) -> FloatArray:
    """A float array, optionally of a given shape (``None`` entries match any size), and
    finite unless ``finite`` is False."""
    if isinstance(value, (str, bytes)):
        raise ConfigError(f"{name} must be an array of numbers, got {_show(value)}")
    if is_complex(value):
        raise ConfigError(f"{name} must be real, got complex entries")
    try:
        out = np.asarray(value, dtype=float)
    except (TypeError, ValueError, OverflowError) as err:
        raise ConfigError(f"{name} must be an array of numbers: {_cut(err)}") from err
    if shape is not None:
        if not isinstance(shape, tuple) or not all(
                s is None or (isinstance(s, (int, np.integer)) and not isinstance(s, bool))
                for s in shape):
            raise ConfigError(f"shape must be a tuple of sizes or None, got {_show(shape)}")
        ok = out.ndim == len(shape) and all(
            want is None or have == want for have, want in zip(out.shape, shape, strict=True)
        )
        if not ok:
            want_s = "(" + ", ".join("*" if s is None else str(s) for s in shape) + ")"
            raise DimensionError(f"{name} must have shape {want_s}, got {out.shape}")
    if finite and not np.all(np.isfinite(out)):
        raise ConfigError(f"{name} must be finite")
    return out


def float_array(value: ArrayLike, name: str) -> FloatArray:
    """``value`` as a float array (not checked for finiteness or shape): a float64 ndarray
    is returned as it is at once, anything else goes through :func:`array`."""
    kind = type(value)
    if kind is np.ndarray and cast(FloatArray, value).dtype == np.float64:
        return cast(FloatArray, value)
    if kind is float:
        return np.asarray(value)
    return array(value, name, finite=False)


def flag(value: Any, name: str) -> bool:
    """``value`` as a bool: a bool, a numpy bool or the integers 0 and 1."""
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)) and value in (0, 1):
        return bool(value)
    raise ConfigError(f"{name} must be True or False, got {type(value).__name__} "
                      f"{_show(value)}")


def broadcast(names: str, *values: FloatArray) -> list[FloatArray]:
    """``values`` broadcast together, else a DimensionError naming ``names`` and the shapes."""
    try:
        return list(np.broadcast_arrays(*values))
    except ValueError:
        shapes = ", ".join(str(np.shape(v)) for v in values)
        raise DimensionError(f"{names} must broadcast together, got shapes {shapes}") from None


def state(value: ArrayLike, n: int, name: str = "x0") -> FloatArray:
    """A finite state vector of length ``n``."""
    return array(value, name, (n,))


def step_length(value: Any, name: str = "dt") -> float:
    """A control step: a finite number > 0."""
    try:
        return positive(value, name)
    except ConfigError:
        if isinstance(value, (np.ndarray,)) and value.shape == ():
            return positive(float(value), name)
        raise
