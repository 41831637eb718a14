"""Resource limits: every size that comes from input is checked before any work starts.

A size (a grid resolution, a number of samples, a window, an index) is turned into an
estimate of the memory and time it needs, and refused with
:class:`~robustjump.errors.ResourceLimitError` (naming the key, the estimate and the limit)
when the estimate exceeds the limit in force.  The limits are

* memory, MB: ``ROBUSTJUMP_MAX_MEMORY_MB`` (default 4096);
* time, s: ``ROBUSTJUMP_MAX_SECONDS`` (default 3600), an estimate of the computing time;
* for any one count (states, samples, steps, cells): ``ROBUSTJUMP_MAX_COUNT``
  (default 10**9);
* for one call into compiled code that cannot be interrupted (a dense SLSQP iteration), s:
  ``ROBUSTJUMP_MAX_BLOCKING_SECONDS`` (default 1), so that Ctrl-C is answered in time.

They are read from the environment when checked; :func:`set_limits` (or the CLI's
``--max-memory`` and ``--max-seconds``) overrides them for the process, and
:func:`override` for a ``with`` block.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

from robustjump.errors import ConfigError, ResourceLimitError

__all__ = [
    "Limits",
    "current",
    "set_limits",
    "override",
    "require",
    "require_count",
    "MEMORY_ENV",
    "SECONDS_ENV",
    "COUNT_ENV",
    "BLOCKING_ENV",
]

MEMORY_ENV = "ROBUSTJUMP_MAX_MEMORY_MB"
SECONDS_ENV = "ROBUSTJUMP_MAX_SECONDS"
COUNT_ENV = "ROBUSTJUMP_MAX_COUNT"
BLOCKING_ENV = "ROBUSTJUMP_MAX_BLOCKING_SECONDS"
_DEFAULTS = {MEMORY_ENV: 4096.0, SECONDS_ENV: 3600.0, COUNT_ENV: 1e9, BLOCKING_ENV: 1.0}


@dataclass(frozen=True)
class Limits:
    """The limits in force.

    Attributes
    ----------
    memory_mb : float
        Largest estimated memory of one computation, MB.
    seconds : float
        Largest estimated computing time, s.
    count : float
        Largest number of states, samples, steps or cells of any one input.
    blocking : float
        Longest estimated time of one uninterruptible call into compiled code, s.
    """

    memory_mb: float
    seconds: float
    count: float
    blocking: float = 1.0


_override: dict[str, float] = {}


def _env(name: str) -> float:
    if name in _override:
        return _override[name]
    raw = os.environ.get(name)
    if raw is None or not raw.strip():
        return _DEFAULTS[name]
    try:
        value = float(raw)
    except ValueError:
        raise ConfigError(f"{name} must be a number, got {raw[:40]!r}") from None
    if not value > 0 or math.isnan(value):
        raise ConfigError(f"{name} must be > 0, got {raw[:40]!r}")
    return value


def current() -> Limits:
    """The limits in force (overrides, else the environment, else the defaults)."""
    return Limits(_env(MEMORY_ENV), _env(SECONDS_ENV), _env(COUNT_ENV), _env(BLOCKING_ENV))


def _positive(value: Any, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"{name} must be a number, got {type(value).__name__}")
    out = float(value)
    if not out > 0 or math.isnan(out):
        raise ConfigError(f"{name} must be > 0, got {out}")
    return out


def set_limits(memory_mb: float | None = None, seconds: float | None = None,
               count: float | None = None, blocking: float | None = None) -> Limits:
    """Override limits for the process (``None`` keeps a limit); returns the new limits."""
    for name, value in ((MEMORY_ENV, memory_mb), (SECONDS_ENV, seconds), (COUNT_ENV, count),
                        (BLOCKING_ENV, blocking)):
        if value is not None:
            _override[name] = _positive(value, name)
    return current()


@contextmanager
def override(memory_mb: float | None = None, seconds: float | None = None,
             count: float | None = None, blocking: float | None = None) -> Iterator[Limits]:
    """Limits overridden inside a ``with`` block (restored after it)."""
    saved = dict(_override)
    try:
        yield set_limits(memory_mb, seconds, count, blocking)
    finally:
        _override.clear()
        _override.update(saved)


def _how() -> str:
    return (f"raise the limits with {MEMORY_ENV} / {SECONDS_ENV} / {COUNT_ENV} or "
            "--max-memory / --max-seconds")


def require_count(key: str, count: float) -> None:
    """Refuse a count (states, samples, steps, cells) above the count limit."""
    if isinstance(count, bool) or not isinstance(count, (int, float)) and not (
            hasattr(count, "dtype") and getattr(count, "ndim", 1) == 0
            and count.dtype.kind in "iuf"):
        raise ConfigError(f"{key}: the count must be a number, got {type(count).__name__}")
    lim = current()
    if not count <= lim.count:
        raise ResourceLimitError(
            f"{key}: {count:.3g} items exceed the limit of {lim.count:.3g} ({_how()})",
            key, float(count), lim.count)


def require(key: str, *, nbytes: float = 0.0, seconds: float = 0.0,
            count: float | None = None, blocking: float = 0.0) -> None:
    """Refuse work whose estimated memory or time exceeds the limits.

    Parameters
    ----------
    key : str
        The input at fault, as the user wrote it (``"nonconvex.grid_resolution"``).
    nbytes : float
        Estimated peak memory, bytes.
    seconds : float
        Estimated computing time, s.
    count : float, optional
        The number of items, checked against the count limit.
    blocking : float
        Estimated time of the longest single call into compiled code that Ctrl-C cannot
        interrupt, s.

    Raises
    ------
    ResourceLimitError
        Naming the key, the estimate and the limit.
    """
    if count is not None:
        require_count(key, count)
    lim = current()
    mb = nbytes / 2**20
    if not mb <= lim.memory_mb:
        raise ResourceLimitError(
            f"{key}: needs about {mb:.3g} MB of memory, over the limit of "
            f"{lim.memory_mb:g} MB ({_how()})", key, mb, lim.memory_mb)
    if not seconds <= lim.seconds:
        raise ResourceLimitError(
            f"{key}: needs about {seconds:.3g} s of computing, over the limit of "
            f"{lim.seconds:g} s ({_how()})", key, seconds, lim.seconds)
    if not blocking <= lim.blocking:
        raise ResourceLimitError(
            f"{key}: one uninterruptible step of the solver would run about {blocking:.3g} s, "
            f"over the limit of {lim.blocking:g} s within which Ctrl-C is answered (raise "
            f"{BLOCKING_ENV})", key, blocking, lim.blocking)


