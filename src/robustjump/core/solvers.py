"""Solver adapters: a silent HiGHS instance and a dense/sparse LP front end.

Every module that solves a linear program goes through :func:`solve_lp` (or builds its own
model on :func:`new_highs`), so HiGHS' options and its status wording are handled once.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import highspy
import numpy as np
import scipy.sparse
from numpy.typing import ArrayLike, NDArray

from robustjump.core import checks
from robustjump.errors import DimensionError

__all__ = ["LP_TOL", "LPResult", "new_highs", "solve_lp"]

FloatArray = NDArray[np.float64]

# HiGHS does not accept feasibility tolerances below 1e-10.
LP_TOL = 1e-10


def new_highs() -> Any:
    """A silent HiGHS instance.

    The core object is used when available: the Python wrapper ``highspy.Highs`` prints a
    banner from its constructor, before any option can switch the output off.
    """
    try:
        from highspy._core import _Highs
    except ImportError:  # pragma: no cover - other highspy layouts
        h: Any = highspy.Highs()
    else:
        h = _Highs()
    h.setOptionValue("output_flag", False)
    return h


@dataclass(frozen=True)
class LPResult:
    """Outcome of :func:`solve_lp`.

    Attributes
    ----------
    status : str
        ``"optimal"``, ``"infeasible"``, ``"unbounded"`` or HiGHS' own wording.
    x : ndarray or None
        The solution (``None`` unless optimal).
    objective : float
        Optimal cost (``inf`` if infeasible, ``-inf`` if unbounded, ``nan`` otherwise).
    """

    status: str
    x: FloatArray | None
    objective: float


def solve_lp(
    cost: ArrayLike,
    A: ArrayLike | scipy.sparse.spmatrix | None,
    row_lower: ArrayLike | None,
    row_upper: ArrayLike | None,
    col_lower: ArrayLike,
    col_upper: ArrayLike,
    tol: float = LP_TOL,
) -> LPResult:
    """Minimise ``cost @ x`` subject to ``row_lower <= A x <= row_upper`` and column bounds.

    Infinite bounds are ``+-inf``.  An "unbounded or infeasible" answer of the presolver is
    resolved by a second run without presolve.
    """
    cost = checks.array(cost, "cost", (None,))
    n = cost.size
    col_lower = checks.array(col_lower, "col_lower", (n,), finite=False)
    col_upper = checks.array(col_upper, "col_upper", (n,), finite=False)
    if A is not None:
        given: Any = A
        shape: tuple[int, ...] = given.shape if scipy.sparse.issparse(given) else checks.array(
            given, "A", (None, n)).shape
        if len(shape) != 2 or shape[1] != n:
            raise DimensionError(f"A must have {n} columns, got shape {shape}")
        bounds: tuple[Any, Any] = (row_lower, row_upper)
        row_lower = checks.array(bounds[0], "row_lower", (shape[0],), finite=False)
        row_upper = checks.array(bounds[1], "row_upper", (shape[0],), finite=False)
    tol = checks.positive(tol, "tol")
    h = new_highs()
    h.setOptionValue("primal_feasibility_tolerance", tol)
    h.setOptionValue("dual_feasibility_tolerance", tol)
    lp = highspy.HighsLp()
    lp.num_col_ = n
    lp.col_cost_ = cost
    lp.col_lower_ = np.asarray(col_lower, float)
    lp.col_upper_ = np.asarray(col_upper, float)
    if A is None:
        M = scipy.sparse.csc_matrix((0, n))
        lo = up = np.zeros(0)
    else:
        M = scipy.sparse.csc_matrix(A)
        lo = np.asarray(row_lower, float)
        up = np.asarray(row_upper, float)
    lp.num_row_ = M.shape[0]
    lp.row_lower_ = lo
    lp.row_upper_ = up
    lp.a_matrix_.format_ = highspy.MatrixFormat.kColwise
    lp.a_matrix_.start_ = M.indptr.astype(np.int32)
    lp.a_matrix_.index_ = M.indices.astype(np.int32)
    lp.a_matrix_.value_ = M.data.astype(float)
    h.passModel(lp)
    h.run()
    status = h.getModelStatus()
    if status == highspy.HighsModelStatus.kUnboundedOrInfeasible:
        h.setOptionValue("presolve", "off")
        h.run()
        status = h.getModelStatus()
    if status == highspy.HighsModelStatus.kOptimal:
        x = np.array(h.getSolution().col_value, dtype=float)
        return LPResult("optimal", x, float(h.getInfo().objective_function_value))
    if status == highspy.HighsModelStatus.kInfeasible:
        return LPResult("infeasible", None, np.inf)
    if status == highspy.HighsModelStatus.kUnbounded:
        return LPResult("unbounded", None, -np.inf)
    return LPResult(h.modelStatusToString(status), None, np.nan)
