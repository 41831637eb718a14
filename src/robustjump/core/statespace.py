"""python-control interop of the affine systems (:mod:`robustjump.core.systems`).

State-space objects are read by duck typing on ``.A .B .C .D .dt`` (python-control's
``StateSpace`` and anything shaped like it; the library is not imported for reading).
Writing one imports python-control, an optional dependency (``pip install control``).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robustjump.core import checks
from robustjump.errors import ConfigError, DependencyError, DimensionError

__all__ = ["matrices", "offset", "is_continuous", "control_module", "to_statespace"]

FloatArray = NDArray[np.float64]


def _float(value: Any, name: str) -> FloatArray:
    try:
        return np.asarray(value, dtype=float)
    except (TypeError, ValueError) as err:
        raise DimensionError(f"{name} must be a numeric array, got {value!r}") from err


def matrices(sys: Any) -> tuple[FloatArray, FloatArray, Any]:
    """``(A, B, dt)`` of a state-space object (duck-typed on ``.A .B .C .D .dt``)."""
    missing = [name for name in ("A", "B", "C", "D") if not hasattr(sys, name)]
    if missing:
        raise ConfigError(
            f"a state-space system needs matrices .A, .B, .C and .D; "
            f"{type(sys).__name__} lacks {', '.join('.' + m for m in missing)}"
        )
    A = _float(sys.A, "A")
    B = _float(sys.B, "B")
    C = _float(sys.C, "C")
    D = _float(sys.D, "D")
    if C.ndim != 2 or A.ndim != 2 or C.shape[1] != A.shape[0]:
        raise DimensionError(f"C must have {A.shape[0]} columns, got shape {C.shape}")
    if D.ndim != 2 or B.ndim != 2 or D.shape != (C.shape[0], B.shape[1]):
        raise DimensionError(f"D must have shape ({C.shape[0]}, {B.shape[1]}), got {D.shape}")
    return A, B, getattr(sys, "dt", None)


def offset(c: ArrayLike | None) -> FloatArray | None:
    """An optional affine term as a float array."""
    return None if c is None else _float(c, "c")


def is_continuous(dt: Any) -> bool:
    """python-control's convention: ``dt`` 0 (or ``None``) is continuous time.

    ``True`` (an unspecified sampling time) is discrete; anything but ``None``, a bool or a
    real number is a ConfigError.
    """
    if dt is None:
        return True
    if isinstance(dt, (bool, np.bool_)):
        return False
    return checks.finite(dt, "dt") == 0.0


def control_module() -> Any:
    """Import python-control, an optional dependency (hence the function-level import)."""
    try:
        import control
    except ImportError as err:
        raise DependencyError(
            "converting to a python-control StateSpace needs the optional package `control`; "
            "install it with `pip install control` (or `pip install robustjump[test]`)"
        ) from err
    return control


def to_statespace(
    A: FloatArray, B: FloatArray, c: FloatArray, dt: Any, affine_input: bool
) -> Any:
    """A python-control ``StateSpace`` of ``x' = A x + B u (+ c)`` with the state as output.

    A nonzero ``c`` is appended as a last input column when ``affine_input`` (else refused).
    """
    A = checks.array(A, "A")
    if A.ndim != 2 or A.shape[0] != A.shape[1]:
        raise DimensionError(f"A must be a square matrix, got shape {A.shape}")
    nx = A.shape[0]
    B = checks.array(B, "B", (nx, None))
    c = checks.array(c, "c", (nx,))
    is_continuous(dt)
    control = control_module()
    if np.any(c != 0.0):
        if not affine_input:
            raise ConfigError(
                "the system has an affine term c, which a StateSpace cannot hold; pass "
                "affine_input=True to append c as a last input column (held at 1)"
            )
        B = np.column_stack([B, c])
    return control.ss(A, B, np.eye(nx), np.zeros((nx, B.shape[1])), dt)
