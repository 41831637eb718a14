r"""Affine systems: discrete-time models, linearisation and exact discretisation.

Shapes are documented once here: ``nx`` states, ``nu`` inputs; state arrays are
``(..., nx)``, input arrays ``(..., nu)``, trajectories time-first ``(steps + 1, nx)`` and
input sequences ``(steps, nu)``.

* :class:`AffineSystem` -- discrete time, :math:`x(t+1) = A x(t) + B u(t) + c`.
* :class:`ContinuousAffineSystem` -- continuous time, :math:`\dot x = A x + B u + c`, with
  :meth:`~ContinuousAffineSystem.discretize` by an exact zero-order hold: the matrix
  exponential of the augmented matrix

  .. math::

     \exp\left(\begin{bmatrix} A & B & c \\ 0 & 0 & 0 \end{bmatrix} \Delta t\right)
     = \begin{bmatrix} A_d & B_d & c_d \\ 0 & I & 0 \\ 0 & 0 & 1 \end{bmatrix}

  (no Euler step; exact whenever the input is held constant over each step).
* :func:`linearize` -- first-order model of a nonlinear :math:`\dot x = f(x, u)` about an
  operating point that need not be an equilibrium, written in *absolute* coordinates:
  :math:`\dot x \approx f(x_{op}, u_{op}) + A (x - x_{op}) + B (u - u_{op})`, hence
  :math:`c = f(x_{op}, u_{op}) - A x_{op} - B u_{op}` (the affine term of eqs. 9-12 of the
  paper, moved to absolute coordinates).
* :func:`as_affine_system` -- accepts any object with ``.A`` and ``.B`` (and optionally
  ``.c``), e.g. a discrete-time python-control ``StateSpace``, without importing its library.
* ``from_statespace`` / ``to_statespace`` on both classes -- to and from python-control's
  ``StateSpace`` (an optional dependency, imported only by ``to_statespace``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from robustjump.core import checks, statespace
from robustjump.core.record import Record
from robustjump.errors import ConfigError, DimensionError

__all__ = [
    "AffineSystem",
    "ContinuousAffineSystem",
    "linearize",
    "as_affine_system",
]

FloatArray = NDArray[np.float64]


# --------------------------------------------------------------------------- validation
def _frozen(a: np.ndarray) -> FloatArray:
    out = np.array(a, dtype=float, copy=True)
    out.flags.writeable = False
    return out


def _as_float(value: ArrayLike, name: str) -> np.ndarray:
    if checks.is_complex(value):
        raise DimensionError(f"{name} must be a real array, got complex entries")
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as err:
        raise DimensionError(f"{name} must be a numeric array, got {value!r}") from err
    return arr


def _check_finite(arr: np.ndarray, name: str) -> None:
    if not np.all(np.isfinite(arr)):
        raise DimensionError(f"{name} must contain only finite numbers")


def _system_matrices(
    A: ArrayLike, B: ArrayLike, c: ArrayLike | None
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Validate ``(A, B, c)``; errors name the offending matrix."""
    A = _as_float(A, "A")
    if A.ndim != 2 or A.shape[0] != A.shape[1] or A.shape[0] == 0:
        raise DimensionError(f"A must be a non-empty square 2-D matrix, got shape {A.shape}")
    nx = A.shape[0]
    B = _as_float(B, "B")
    if B.ndim == 1:
        if B.shape[0] != nx:
            raise DimensionError(
                f"B must have {nx} rows (one per state); a 1-D B is read as one input column "
                f"and needs length {nx}, got shape {B.shape}"
            )
        B = B.reshape(nx, 1)
    if B.ndim != 2:
        raise DimensionError(f"B must be a 2-D matrix of shape ({nx}, nu), got shape {B.shape}")
    if B.shape[0] != nx:
        raise DimensionError(f"B must have {nx} rows (one per state), got {B.shape[0]}")
    if B.shape[1] == 0:
        raise DimensionError("B must have at least one column (input)")
    if c is None:
        c = np.zeros(nx)
    else:
        c = _as_float(c, "c")
        if c.shape in ((nx, 1), (1, nx)):
            c = c.reshape(nx)
        if c.shape != (nx,):
            raise DimensionError(f"c must have shape ({nx},), got shape {c.shape}")
    for name, arr in (("A", A), ("B", B), ("c", c)):
        _check_finite(arr, name)
    return _frozen(A), _frozen(B), _frozen(c)


def _state(x: ArrayLike, nx: int, name: str) -> FloatArray:
    x = _as_float(x, name)
    if x.shape[-1:] != (nx,):
        raise DimensionError(f"{name} must have last dimension {nx}, got shape {x.shape}")
    return x


def _input(u: ArrayLike, nu: int, name: str) -> FloatArray:
    u = _as_float(u, name)
    if u.ndim == 0 and nu == 1:
        return u.reshape(1)
    if u.shape[-1:] != (nu,):
        raise DimensionError(f"{name} must have last dimension {nu}, got shape {u.shape}")
    return u


class _MatrixValue:
    """Equality and hashing by the numerical content of the matrices."""

    _fields: tuple[str, ...] = ()
    c: FloatArray | None

    @property
    def offset(self) -> FloatArray:
        """The affine term ``c`` as an array (zero when it was omitted)."""
        assert self.c is not None  # set by __post_init__
        return self.c

    def __eq__(self, other: object) -> bool:
        if type(other) is not type(self):
            return NotImplemented
        for name in self._fields:
            a, b = getattr(self, name), getattr(other, name)
            if isinstance(a, np.ndarray):
                if a.shape != b.shape or not np.array_equal(a, b):
                    return False
            elif a != b:
                return False
        return True

    __hash__ = None  # type: ignore[assignment]


# --------------------------------------------------------------------------- discrete
@dataclass(frozen=True, eq=False)
class AffineSystem(_MatrixValue, Record):
    """Discrete-time affine system :math:`x(t+1) = A x(t) + B u(t) + c`.

    Parameters
    ----------
    A : array_like, shape (nx, nx)
        State matrix.
    B : array_like, shape (nx, nu)
        Input matrix (a 1-D array of length nx is read as a single input column).
    c : array_like, shape (nx,), optional
        Affine term; zero when omitted.
    dt : float, optional
        Sample time, s (informational: lets results report windows in seconds).

    Raises
    ------
    DimensionError
        If a matrix has the wrong shape or non-finite entries; the message names it.
    """

    A: FloatArray
    B: FloatArray
    c: FloatArray | None = None
    dt: float | None = None

    _fields = ("A", "B", "c", "dt")

    def __post_init__(self) -> None:
        A, B, c = _system_matrices(self.A, self.B, self.c)
        object.__setattr__(self, "A", A)
        object.__setattr__(self, "B", B)
        object.__setattr__(self, "c", c)
        if self.dt is not None:
            object.__setattr__(self, "dt", checks.step_length(self.dt))

    @property
    def nx(self) -> int:
        """Number of states."""
        return self.A.shape[0]

    @property
    def nu(self) -> int:
        """Number of inputs."""
        return self.B.shape[1]

    def step(self, x: ArrayLike, u: ArrayLike) -> FloatArray:
        """One step :math:`A x + B u + c`, broadcasting over leading dimensions.

        Parameters
        ----------
        x : array_like, shape (..., nx)
        u : array_like, shape (..., nu)

        Returns
        -------
        ndarray, shape (..., nx)
        """
        x = _state(x, self.nx, "x")
        u = _input(u, self.nu, "u")
        return x @ self.A.T + u @ self.B.T + self.offset

    def simulate(self, x0: ArrayLike, u: ArrayLike) -> FloatArray:
        r"""States ``x(0..steps)`` from ``x0`` under the input sequence ``u``.

        Parameters
        ----------
        x0 : array_like, shape (nx,)
        u : array_like, shape (steps, nu)
            A 1-D array is accepted when ``nu == 1``.

        Returns
        -------
        ndarray, shape (steps + 1, nx)

        Notes
        -----
        The recursion :math:`x(t+1) = A x(t) + w(t)`, :math:`w(t) = B u(t) + c`, is
        evaluated as a prefix scan: after the pass with shift :math:`k = 1, 2, 4, \dots`
        entry :math:`t` holds :math:`\sum_{j} A^{t-j} s_j` over the last :math:`2k` terms
        (:math:`s_0 = x_0`, :math:`s_j = w(j-1)`), so :math:`\lceil\log_2(steps+1)\rceil`
        batched products replace a Python loop over the steps.  The result equals the
        step-by-step recursion up to rounding.
        """
        x0 = _state(x0, self.nx, "x0")
        if x0.ndim != 1:
            raise DimensionError(f"x0 must have shape ({self.nx},), got shape {x0.shape}")
        u = _as_float(u, "u")
        if u.ndim == 1 and self.nu == 1:
            u = u.reshape(-1, 1)
        if u.ndim != 2 or u.shape[1] != self.nu:
            raise DimensionError(f"u must have shape (steps, {self.nu}), got shape {u.shape}")
        return self._simulate(x0, u)

    def _simulate(self, x0: FloatArray, u: FloatArray) -> FloatArray:
        """:meth:`simulate` without argument checks (x0 (nx,), u (steps, nu) floats)."""
        n = u.shape[0]
        states = np.empty((n + 1, self.nx))
        states[0] = x0
        np.matmul(u, self.B.T, out=states[1:])
        states[1:] += self.c
        shift, Ak_T = 1, self.A.T
        while shift <= n:
            states[shift:] += states[:-shift] @ Ak_T
            shift *= 2
            if shift <= n:
                Ak_T = Ak_T @ Ak_T
        return states

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-serialisable dict."""
        return {
            "A": self.A.tolist(),
            "B": self.B.tolist(),
            "c": self.offset.tolist(),
            "dt": self.dt,
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> AffineSystem:
        """Inverse of :meth:`to_dict`."""
        return cls(data["A"], data["B"], data.get("c"), data.get("dt"))

    @classmethod
    def from_statespace(
        cls, sys: Any, c: ArrayLike | None = None, *, dt: float | None = None
    ) -> AffineSystem:
        """A discrete-time affine system from a state-space object (e.g. ``control.ss``).

        Reads ``.A`` and ``.B`` (``.C`` and ``.D``, the outputs, are checked for shape and
        otherwise not used: the affine systems of robustjump act on the full state).  The
        library of ``sys`` is not imported.

        Parameters
        ----------
        sys : StateSpace-like
            Discrete time (``sys.dt > 0``, or ``True`` for an unspecified sample time), or
            continuous time (``sys.dt == 0``), which is then discretised exactly with the
            sample time ``dt`` (:meth:`ContinuousAffineSystem.discretize`).
        c : array_like, shape (nx,), optional
            Affine term (a StateSpace has none); zero when omitted.
        dt : float, optional
            Sample time for a continuous-time ``sys``.

        Raises
        ------
        ConfigError
            If ``sys`` is continuous-time and no ``dt`` is given, or lacks a matrix.
        """
        A, B, sys_dt = statespace.matrices(sys)
        if statespace.is_continuous(sys_dt):
            if dt is None:
                raise ConfigError(
                    "sys is continuous-time (dt = 0); pass dt= to discretise it, or use "
                    "ContinuousAffineSystem.from_statespace"
                )
            return ContinuousAffineSystem(A, B, statespace.offset(c)).discretize(dt)
        sample = None if isinstance(sys_dt, bool) else float(sys_dt)
        return cls(A, B, statespace.offset(c), dt=sample)

    def to_statespace(self, affine_input: bool = False) -> Any:
        """This system as a discrete-time python-control ``StateSpace`` (outputs: the state).

        The sample time is ``dt`` (``True``, unspecified, when it is ``None``).

        Parameters
        ----------
        affine_input : bool
            Append a nonzero affine term ``c`` as a last input column (to be held at 1);
            without it a nonzero ``c`` is refused.

        Raises
        ------
        DependencyError
            If python-control is not installed.
        ConfigError
            If ``c`` is nonzero and ``affine_input`` is false.
        """
        return statespace.to_statespace(
            self.A, self.B, self.offset, True if self.dt is None else self.dt, affine_input
        )


# --------------------------------------------------------------------------- continuous
@dataclass(frozen=True, eq=False)
class ContinuousAffineSystem(_MatrixValue, Record):
    r"""Continuous-time affine system :math:`\dot x = A x + B u + c`.

    Parameters
    ----------
    A : array_like, shape (nx, nx)
    B : array_like, shape (nx, nu)
    c : array_like, shape (nx,), optional
        Zero when omitted.
    """

    A: FloatArray
    B: FloatArray
    c: FloatArray | None = None

    _fields = ("A", "B", "c")

    def __post_init__(self) -> None:
        A, B, c = _system_matrices(self.A, self.B, self.c)
        object.__setattr__(self, "A", A)
        object.__setattr__(self, "B", B)
        object.__setattr__(self, "c", c)

    @property
    def nx(self) -> int:
        """Number of states."""
        return self.A.shape[0]

    @property
    def nu(self) -> int:
        """Number of inputs."""
        return self.B.shape[1]

    def rhs(self, x: ArrayLike, u: ArrayLike) -> FloatArray:
        r"""Right-hand side :math:`A x + B u + c`, broadcasting, shape (..., nx)."""
        x = _state(x, self.nx, "x")
        u = _input(u, self.nu, "u")
        return x @ self.A.T + u @ self.B.T + self.offset

    def discretize(self, dt: float) -> AffineSystem:
        """Exact zero-order-hold discretisation with sample time ``dt``.

        Parameters
        ----------
        dt : float
            Sample time, s (> 0).

        Returns
        -------
        AffineSystem
            ``A_d = e^{A dt}``, ``B_d = int_0^dt e^{A s} ds B``, ``c_d = int_0^dt e^{A s} ds c``,
            all read from one matrix exponential of the augmented matrix.
        """
        dt_f = checks.step_length(dt)
        nx, nu = self.nx, self.nu
        M = np.zeros((nx + nu + 1, nx + nu + 1))
        M[:nx, :nx] = self.A
        M[:nx, nx : nx + nu] = self.B
        M[:nx, nx + nu] = self.c
        E = scipy.linalg.expm(M * dt_f)
        return AffineSystem(E[:nx, :nx], E[:nx, nx : nx + nu], E[:nx, nx + nu], dt=dt_f)

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-serialisable dict."""
        return {"A": self.A.tolist(), "B": self.B.tolist(), "c": self.offset.tolist()}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> ContinuousAffineSystem:
        """Inverse of :meth:`to_dict`."""
        return cls(data["A"], data["B"], data.get("c"))

    @classmethod
    def from_statespace(cls, sys: Any, c: ArrayLike | None = None) -> ContinuousAffineSystem:
        """A continuous-time affine system from a state-space object with ``dt == 0``.

        See :meth:`AffineSystem.from_statespace`; ``c`` is the affine term.

        Raises
        ------
        ConfigError
            If ``sys`` is discrete-time.
        """
        A, B, sys_dt = statespace.matrices(sys)
        if not statespace.is_continuous(sys_dt):
            raise ConfigError(
                f"sys is discrete-time (dt = {sys_dt}); use AffineSystem.from_statespace"
            )
        return cls(A, B, statespace.offset(c))

    def to_statespace(self, affine_input: bool = False) -> Any:
        """This system as a continuous-time python-control ``StateSpace`` (``dt = 0``).

        See :meth:`AffineSystem.to_statespace`.
        """
        return statespace.to_statespace(self.A, self.B, self.offset, 0, affine_input)


# --------------------------------------------------------------------------- linearisation
def linearize(
    f: Callable[[FloatArray, FloatArray], ArrayLike],
    x_op: ArrayLike,
    u_op: ArrayLike,
    jac: Callable[[FloatArray, FloatArray], tuple[ArrayLike, ArrayLike]] | None = None,
    eps: float = 1e-6,
) -> ContinuousAffineSystem:
    r"""First-order model of :math:`\dot x = f(x, u)` about ``(x_op, u_op)``.

    The operating point need not be an equilibrium.  The model is in absolute coordinates:
    :math:`\dot x \approx A x + B u + c` with :math:`c = f(x_{op}, u_{op}) - A x_{op} -
    B u_{op}`, so it reproduces :math:`f(x_{op}, u_{op})` exactly at the operating point.

    Parameters
    ----------
    f : callable
        ``f(x, u) -> xdot`` with ``x`` of shape (nx,) and ``u`` of shape (nu,).
    x_op : array_like, shape (nx,)
        Operating state.
    u_op : array_like, shape (nu,) or scalar
        Operating input.
    jac : callable, optional
        Analytic Jacobians ``jac(x, u) -> (A, B)`` with shapes (nx, nx) and (nx, nu).
        Without it, central finite differences with step ``eps * max(1, |z_i|)``.
    eps : float
        Relative finite-difference step.

    Returns
    -------
    ContinuousAffineSystem
    """
    x_op = _as_float(x_op, "x_op")
    if x_op.ndim != 1 or x_op.size == 0:
        raise DimensionError(f"x_op must be a non-empty 1-D array, got shape {x_op.shape}")
    u_op = np.atleast_1d(_as_float(u_op, "u_op"))
    if u_op.ndim != 1 or u_op.size == 0:
        raise DimensionError(f"u_op must be a scalar or 1-D array, got shape {u_op.shape}")
    _check_finite(x_op, "x_op")
    _check_finite(u_op, "u_op")
    nx, nu = x_op.size, u_op.size

    def call(x: FloatArray, u: FloatArray) -> FloatArray:
        out = np.asarray(f(x, u), dtype=float).reshape(-1)
        if out.shape != (nx,):
            raise DimensionError(f"f(x, u) must return shape ({nx},), got shape {out.shape}")
        return out

    f0 = call(x_op, u_op)
    if jac is not None:
        A, B = jac(x_op.copy(), u_op.copy())
        A = _as_float(A, "jac(x, u)[0] (A)")
        B = _as_float(B, "jac(x, u)[1] (B)")
        if B.ndim == 1 and nu == 1:
            B = B.reshape(-1, 1)
        if A.shape != (nx, nx):
            raise DimensionError(f"jac must return A of shape ({nx}, {nx}), got {A.shape}")
        if B.shape != (nx, nu):
            raise DimensionError(f"jac must return B of shape ({nx}, {nu}), got {B.shape}")
    else:
        eps = checks.positive(eps, "eps")
        A = np.empty((nx, nx))
        B = np.empty((nx, nu))
        for i in range(nx):
            h = eps * max(1.0, abs(x_op[i]))
            e = np.zeros(nx)
            e[i] = h
            A[:, i] = (call(x_op + e, u_op) - call(x_op - e, u_op)) / (2.0 * h)
        for j in range(nu):
            h = eps * max(1.0, abs(u_op[j]))
            e = np.zeros(nu)
            e[j] = h
            B[:, j] = (call(x_op, u_op + e) - call(x_op, u_op - e)) / (2.0 * h)
    A = np.asarray(A, float)
    B = np.asarray(B, float)
    c = f0 - A @ x_op - B @ u_op
    return ContinuousAffineSystem(A, B, c)


# --------------------------------------------------------------------------- adapters
def as_affine_system(obj: Any) -> AffineSystem:
    """Read a discrete-time affine system from any object carrying ``.A`` and ``.B``.

    Accepts an :class:`AffineSystem` (returned unchanged) or any object with matrix
    attributes ``A`` and ``B`` and optionally ``c`` (e.g. a python-control ``StateSpace``
    with a sample time; its library is not imported).  A sample time ``dt`` is kept when
    it is a positive number.

    Raises
    ------
    ConfigError
        If ``obj`` is continuous-time (a :class:`ContinuousAffineSystem`, or ``dt == 0``)
        or has no ``A``/``B``.
    DimensionError
        If the matrices have inconsistent shapes.
    """
    if isinstance(obj, AffineSystem):
        return obj
    if isinstance(obj, ContinuousAffineSystem):
        raise ConfigError(
            "system is continuous-time; call .discretize(dt) to get a discrete AffineSystem"
        )
    if not (hasattr(obj, "A") and hasattr(obj, "B")):
        raise ConfigError(
            f"system must be an AffineSystem or carry matrices .A and .B, "
            f"got {type(obj).__name__}"
        )
    dt_attr = getattr(obj, "dt", None)
    dt: float | None = None
    if dt_attr is not None and not isinstance(dt_attr, bool):
        try:
            dt_val = float(dt_attr)
        except (TypeError, ValueError):
            dt_val = None
        if dt_val is not None:
            if dt_val == 0.0:
                raise ConfigError(
                    "system has dt = 0 (continuous time); discretise it first "
                    "(e.g. ContinuousAffineSystem(A, B, c).discretize(dt))"
                )
            if np.isfinite(dt_val) and dt_val > 0:
                dt = dt_val
    c = getattr(obj, "c", None)
    return AffineSystem(np.asarray(obj.A), np.asarray(obj.B), c, dt=dt)
