"""Vectorised interval arithmetic for the arm's certified margin bounds.

An :class:`Interval` holds arrays ``lo <= hi`` of one shape; every operation returns an
interval that contains the image of every point of its arguments (the natural interval
extension).  Rounding is not directed: callers widen their final bounds by a relative hair
(:func:`widen`), far above the few ulps an operation can lose.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robustjump.core import checks

__all__ = ["Interval", "icos", "isin", "isqrt", "isquare", "ipos", "widen"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class Interval:
    """Elementwise intervals ``[lo, hi]`` (arrays of one shape)."""

    lo: FloatArray
    hi: FloatArray

    @classmethod
    def around(cls, centre: ArrayLike, half: ArrayLike) -> Interval:
        """``centre +- half`` (``half >= 0``)."""
        c, h = np.asarray(centre, float), np.asarray(half, float)
        return cls(c - h, c + h)

    @property
    def mid(self) -> FloatArray:
        """Midpoints."""
        return 0.5 * (self.lo + self.hi)

    @property
    def mag(self) -> FloatArray:
        """Largest magnitude ``max(|lo|, |hi|)``."""
        return np.maximum(np.abs(self.lo), np.abs(self.hi))

    def __add__(self, other: Interval | float) -> Interval:
        if isinstance(other, Interval):
            return Interval(self.lo + other.lo, self.hi + other.hi)
        return Interval(self.lo + other, self.hi + other)

    __radd__ = __add__

    def __neg__(self) -> Interval:
        return Interval(-self.hi, -self.lo)

    def __sub__(self, other: Interval | float) -> Interval:
        return self + (-other)

    def __rsub__(self, other: float) -> Interval:
        return (-self) + other

    def __mul__(self, other: Interval | float) -> Interval:
        if isinstance(other, Interval):
            p = np.stack([self.lo * other.lo, self.lo * other.hi,
                          self.hi * other.lo, self.hi * other.hi])
            return Interval(p.min(axis=0), p.max(axis=0))
        k = float(other)
        return Interval(self.lo * k, self.hi * k) if k >= 0 else Interval(self.hi * k,
                                                                           self.lo * k)

    __rmul__ = __mul__

    def intersect(self, other: Interval) -> Interval:
        """Intersection (both must contain the same set; the result is then tighter)."""
        return Interval(np.maximum(self.lo, other.lo), np.minimum(self.hi, other.hi))


def icos(x: Interval) -> Interval:
    """Interval of ``cos`` over ``x``."""
    checks.instance(x, "x", Interval)
    a, b = x.lo, x.hi
    ca, cb = np.cos(a), np.cos(b)
    lo, hi = np.minimum(ca, cb), np.maximum(ca, cb)
    # a maximum (multiple of 2 pi) or minimum (odd multiple of pi) inside [a, b]
    k_max = np.ceil(a / (2 * np.pi))
    has_max = 2 * np.pi * k_max <= b
    k_min = np.ceil((a - np.pi) / (2 * np.pi))
    has_min = np.pi + 2 * np.pi * k_min <= b
    return Interval(np.where(has_min, -1.0, lo), np.where(has_max, 1.0, hi))


def isin(x: Interval) -> Interval:
    """Interval of ``sin`` over ``x``."""
    checks.instance(x, "x", Interval)
    return icos(x - 0.5 * np.pi)


def isquare(x: Interval) -> Interval:
    """Interval of ``x**2`` (tighter than ``x * x``)."""
    checks.instance(x, "x", Interval)
    lo2, hi2 = x.lo**2, x.hi**2
    straddle = (x.lo < 0) & (x.hi > 0)
    return Interval(np.where(straddle, 0.0, np.minimum(lo2, hi2)), np.maximum(lo2, hi2))


def isqrt(x: Interval) -> Interval:
    """Interval of ``sqrt`` over ``x`` clipped at 0."""
    checks.instance(x, "x", Interval)
    return Interval(np.sqrt(np.maximum(x.lo, 0.0)), np.sqrt(np.maximum(x.hi, 0.0)))


def ipos(x: Interval) -> Interval:
    """Interval of ``max(x, 0)``."""
    checks.instance(x, "x", Interval)
    return Interval(np.maximum(x.lo, 0.0), np.maximum(x.hi, 0.0))


def widen(lower: ArrayLike, upper: ArrayLike, scale: ArrayLike = 1.0,
          rel: float = 1e-12) -> tuple[FloatArray, FloatArray]:
    """``(lower, upper)`` pushed apart by ``rel * (|bound| + scale)`` against rounding."""
    lo = checks.array(lower, "lower", finite=False)
    hi = checks.array(upper, "upper", finite=False)
    s = checks.array(scale, "scale", finite=False)
    rel = checks.non_negative(rel, "rel")
    checks.broadcast("lower, upper and scale", lo, hi, s)
    return lo - rel * (np.abs(lo) + s), hi + rel * (np.abs(hi) + s)
