r"""Dense QPs with many inequality rows: DAQP on a growing subset of the rows.

:func:`solve_rows` solves

.. math::  \min_z \tfrac12 z^\top H z + f^\top z \quad \text{s.t.} \quad
           z_{lo} \le z \le z_{hi}, \qquad b_{lo} \le M z \le b

with DAQP (a dual active-set solver).  Given a guess of the rows that matter (for example
the rows active at the answer of a neighbouring problem) it solves the problem on those rows
only, checks every row at the answer, adds the violated ones and solves again, warm-started,
until no row is violated.  The answer is exact for the whole problem: a point that solves
the problem on a subset of the rows and satisfies all of them solves the problem on all of
them, and a subset without a solution proves that there is none.  DAQP's set-up cost grows
with the number of rows it is given, so a good guess saves most of the work on problems
whose rows far outnumber their active ones.
"""

from __future__ import annotations

from typing import Any

import daqp
import numpy as np
from numpy.typing import NDArray

from robustjump.core import checks
from robustjump.errors import ConfigError, DimensionError

__all__ = ["solve_rows"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]

#: Rounds of row generation before the whole problem is handed to DAQP at once.
MAX_ROUNDS = 25
#: Problems with at most this many rows are handed to DAQP at once: on them, the checks of
#: row generation cost more than they save.
MIN_ROWS = 200


def solve_rows(
    H: FloatArray, f: FloatArray, M: FloatArray, upper: FloatArray, lower: FloatArray,
    tol: float, settings: dict[str, Any], rows: IntArray | None = None,
    start: FloatArray | None = None,
) -> tuple[int, FloatArray | None, IntArray]:
    """Solve the QP above with DAQP, on a subset of the rows grown as needed.

    Parameters
    ----------
    H, f : ndarray
        Cost (``H`` positive semidefinite; see DAQP's proximal settings).
    M : ndarray, shape (k, nz)
        Inequality rows.
    upper, lower : ndarray, shape (nz + k,)
        Bounds in DAQP's layout: the first ``nz`` bound ``z``, the others ``M z``
        (``+-1e30`` for none).
    tol : float
        DAQP's primal tolerance; every row outside the subset must hold to the same
        tolerance at the answer.
    settings : dict
        Further DAQP settings (``eps_prox``, ...).
    rows : ndarray of int, optional
        Rows to start with.  None, or a problem of at most :data:`MIN_ROWS` rows, is solved
        with all rows at once.
    start : ndarray, shape (nz,), optional
        A primal starting point (warm start); the rows it violates are added to ``rows``.

    Returns
    -------
    tuple
        ``(flag, z, active)``: DAQP's exit flag (1 or 2 optimal, -1 infeasible, other
        values failed), the answer (None unless optimal) and the indices of the rows with a
        non-zero multiplier at it.
    """
    f = checks.array(f, "f", (None,))
    nz = f.size
    H = checks.array(H, "H", (nz, nz))
    M = checks.array(M, "M", (None, nz))
    upper = checks.array(upper, "upper", (nz + M.shape[0],), finite=False)
    lower = checks.array(lower, "lower", (nz + M.shape[0],), finite=False)
    tol = checks.positive(tol, "tol")
    if not isinstance(settings, dict):
        raise ConfigError(f"settings must be a dict, got {type(settings).__name__}")
    if rows is not None:
        rows = np.asarray(rows)
        if rows.ndim != 1 or rows.dtype.kind not in "iu" or (
                rows.size and not 0 <= rows.min() <= rows.max() < M.shape[0]):
            raise DimensionError(f"rows must be indices of rows of M (0 to {M.shape[0] - 1})")
    if start is not None:
        start = checks.array(start, "start", (nz,))
    if rows is None or M.shape[0] <= MIN_ROWS:
        return _solve(H, f, M, upper, lower, tol, settings, None, start)
    up, low = upper[nz:], lower[nz:]

    def violated(z: FloatArray) -> NDArray[np.bool_]:
        v = M @ z
        return (v - up > tol) | (low - v > tol)

    keep = np.zeros(up.size, dtype=bool)
    idx = np.asarray(rows, dtype=np.intp)
    keep[idx[idx < up.size]] = True
    if start is not None:
        keep |= violated(start)
    for _ in range(MAX_ROUNDS):
        sub = np.flatnonzero(keep)
        flag, z, active = _solve(H, f, M, upper, lower, tol, settings, sub, start)
        if z is None:
            if flag == -1:
                return flag, None, active
            break  # failed on the subset: the whole problem decides
        bad = violated(z)
        if not bad.any():
            return flag, z, active
        keep |= bad
        if keep.all():
            break
        start = z
    return _solve(H, f, M, upper, lower, tol, settings, None, start)


def _solve(H: FloatArray, f: FloatArray, M: FloatArray, upper: FloatArray, lower: FloatArray,
           tol: float, settings: dict[str, Any], sub: IntArray | None,
           start: FloatArray | None) -> tuple[int, FloatArray | None, IntArray]:
    """One DAQP call on the rows ``sub`` (all when None)."""
    nz = f.size
    if sub is not None:
        M = M[sub]
        upper = np.concatenate([upper[:nz], upper[nz:][sub]])
        lower = np.concatenate([lower[:nz], lower[nz:][sub]])
    if start is None:
        z, _, flag, info = daqp.solve(H, f, M, upper, lower, primal_tol=tol, **settings)
    else:
        z, _, flag, info = daqp.solve(H, f, M, upper, lower, primal_tol=tol,
                                      primal_start=start, **settings)
    if flag not in (1, 2):
        return int(flag), None, np.zeros(0, dtype=np.intp)
    active = np.flatnonzero(info["lam"][nz:])
    if sub is not None:
        active = sub[active]
    return int(flag), np.asarray(z, float), active
