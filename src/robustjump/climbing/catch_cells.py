"""Cells of the time axis and the bounds the catch-distance search applies to them.

Helpers of the numpy engine (:mod:`robustjump.climbing.catch_numpy`); see
:mod:`robustjump.climbing.catch` for the search they serve.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from robustjump.core import checks
from robustjump.errors import DimensionError

__all__ = ["Cells", "bin_cap", "update_best", "annulus_lower_bound", "integrated_lower_bound"]

FloatArray = NDArray[np.float64]


@dataclass
class Cells:
    """Time cells [ta, ta + width] of several states."""

    state: NDArray[np.int64]
    ta: FloatArray
    width: FloatArray
    da: FloatArray  # distance at the ends (screening precision)
    db: FloatArray
    g1a: FloatArray  # f'/2 = q.q' at the ends
    g1b: FloatArray
    lb: FloatArray  # lower bound of the distance over the cell
    err: FloatArray  # bound on the error of g1a/g1b
    derr: FloatArray  # bound on the error of da/db
    vq: FloatArray  # max |q'| at the ends (error included)
    g2a: FloatArray  # f''/2 = |q'|^2 + q.q'' at the ends
    g2b: FloatArray
    err2: FloatArray  # bound on the error of g2a/g2b

    def take(self, sel: NDArray[np.int64]) -> Cells:
        """The cells ``sel``."""
        return Cells(*(getattr(self, k)[sel] for k in self.__dataclass_fields__))

    @staticmethod
    def concat(parts: list[Cells]) -> Cells:
        """The cells of several groups, in order."""
        if len(parts) == 1:
            return parts[0]
        return Cells(
            *(np.concatenate([getattr(c, k) for c in parts]) for k in Cells.__dataclass_fields__)
        )


def bin_cap(m: int) -> int:
    """Padded cell count of the group holding states with ``m`` fine cells."""
    m = checks.integer(m, "m", 0, 2**62)
    cap = 4
    while cap < m:
        cap = cap * 3 // 2
    return cap


def update_best(best_d, best_t, state, d, t) -> None:
    """best_d[s] = min(best_d[s], d[i] for state[i] == s), with the matching time."""
    for value, name in ((best_d, "best_d"), (best_t, "best_t"), (state, "state"), (d, "d"),
                        (t, "t")):
        if not isinstance(value, np.ndarray) or value.ndim != 1:
            raise DimensionError(f"{name} must be a 1-D array, got {type(value).__name__}")
    if best_d.shape != best_t.shape or not state.shape == d.shape == t.shape:
        raise DimensionError(f"best_d, best_t ({best_d.shape}) and state, d, t ({state.shape}) "
                             f"must have matching shapes")
    if state.dtype.kind not in "iu" or (state.size and not 0 <= state.min() <= state.max()
                                        < best_d.size):
        raise DimensionError(f"state must hold indices into best_d (0 to {best_d.size - 1})")
    if state.size == 0:
        return
    imp = np.flatnonzero(d < best_d[state])
    if imp.size == 0:
        return
    s, dv, tv = state[imp], d[imp], t[imp]
    np.minimum.at(best_d, s, dv)
    hit = dv == best_d[s]
    best_t[s[hit]] = tv[hit]


@checks.real_arguments
def annulus_lower_bound(Qa, Qb, qpp_max, qpp_min, width, h):
    """Lower bound of ``||c - peg| - h|`` over a cell from ``Q = |c - peg|^2`` at its ends.

    ``qpp_max``/``qpp_min`` bound ``Q''/2`` over the cell; linear interpolation of ``Q`` errs
    by at most ``(width^2/4) * max|Q''/2|``.
    """
    wq = 0.25 * width * width
    q_lo = np.minimum(Qa, Qb) - wq * np.maximum(qpp_max, 0.0)
    q_hi = np.maximum(Qa, Qb) + wq * np.maximum(-qpp_min, 0.0)
    r_lo = np.sqrt(np.maximum(q_lo, 0.0))
    r_hi = np.sqrt(np.maximum(q_hi, 0.0))
    return np.maximum(np.maximum(r_lo - h, h - r_hi), 0.0)


@checks.real_arguments
def integrated_lower_bound(fa, ga, gb, e, width):
    """Lower bound of f over [0, width] given f(0) = fa and f'/2 >= ga + (gb - ga) s/width - e.

    The bound is the minimum over the cell of fa + 2 (integral of the right-hand side).
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        slope = np.true_divide(gb - ga, width)
    c1 = ga - e
    # phi(s) = fa + 2 (c1 s + slope s^2 / 2)
    with np.errstate(divide="ignore", invalid="ignore"):
        sv = np.where(slope > 0.0, -c1 / slope, 0.0)
    sv = np.clip(sv, 0.0, width)
    phi_v = fa + 2.0 * (c1 * sv + 0.5 * slope * sv * sv)
    phi_end = fa + 2.0 * (c1 * width + 0.5 * slope * width * width)
    return np.minimum(np.minimum(phi_v, phi_end), fa)
