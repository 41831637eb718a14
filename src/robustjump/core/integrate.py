r"""The one integrator of robustjump: a step map with sensitivities and a dense rollout.

Every nonlinear motion in the package (simulation, planner, viability grid, SCP, TVLQR,
Monte-Carlo validation) is integrated here, on any :class:`~robustjump.core.maneuver.Maneuver`,
with the input held constant over each control interval (zero-order hold).  Arrays are
time-first: a plan of ``N`` steps has inputs of shape ``(N, m)`` and states of shape
``(N + 1, n)``.

* :func:`step` -- one interval of a fixed-step classical Runge-Kutta method (RK4) with
  ``substeps`` steps per interval, vectorised over any leading shape, optionally with the
  exact derivatives of the discrete map (forward-mode differentiation of the RK4 stages,
  from the system's Jacobians).  The local error is of order :math:`(dt/substeps)^5`.
* :func:`rollout` -- :func:`step` applied along a plan; one trajectory or a batch.
* :func:`simulate` -- the reference: an adaptive 8th-order Runge-Kutta method (DOP853)
  restarted at every control instant, so that the input jumps never fall inside a step,
  optionally with a continuous (dense) solution.
* :func:`advance` -- many states by per-state durations (the state between two control
  instants, e.g. at a jittered transition time).
"""

from __future__ import annotations

import warnings
import weakref
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robustjump.core import checks
from robustjump.core.codegen import (
    ScalarAdvance,
    VectorAdvance,
    inlined_rk4_stepper,
    vectorised_rk4_stepper,
)
from robustjump.core.maneuver import Maneuver
from robustjump.errors import ConfigError, DimensionError, SolverError

__all__ = [
    "Simulation",
    "PiecewiseDense",
    "step",
    "rollout",
    "advance",
    "simulate",
    "interval_solution",
    "inputs_array",
    "ode_rhs",
    "rollout_scalar",
    "scalar_stepper",
    "vectorised_stepper",
]

FloatArray = NDArray[np.float64]


def inputs_array(system: Maneuver, u: ArrayLike, name: str = "u") -> FloatArray:
    """Inputs as a finite ``(N, m)`` array (a 1-D array is taken as ``m = 1`` inputs)."""
    checks.maneuver(system)
    arr = checks.array(u, name)
    m = system.input_dim
    if arr.ndim == 1 and m == 1:
        arr = arr[:, None]
    return checks.array(arr, name, (None, m))


def _substeps(substeps: Any) -> int:
    return checks.integer(substeps, "substeps", minimum=1, maximum=10_000)


def _rk4_buffered(
    f: Callable[[FloatArray, FloatArray], FloatArray], x: FloatArray, u: FloatArray, h: float,
    steps: int,
) -> FloatArray:
    """``steps`` RK4 steps of length ``h`` calling ``f`` per stage, in preallocated buffers."""
    x = x.copy()
    h2, h6 = 0.5 * h, h / 6.0
    arg = np.empty_like(x)
    acc = np.empty_like(x)
    for _ in range(steps):
        k1 = f(x, u)
        np.multiply(k1, h2, out=arg)
        arg += x
        k2 = f(arg, u)
        np.multiply(k2, h2, out=arg)
        arg += x
        k3 = f(arg, u)
        np.multiply(k3, h, out=arg)
        arg += x
        k4 = f(arg, u)
        np.multiply(k2, 2.0, out=acc)
        acc += k1
        np.multiply(k3, 2.0, out=arg)
        acc += arg
        acc += k4
        acc *= h6
        x += acc
    return x


#: id(system) -> (weak reference or keeper of the system, its checked generated stepper)
_VECTORISED: dict[int, tuple[Callable[[], Any], VectorAdvance | None]] = {}


def _checked_vectorised_stepper(system: Maneuver) -> VectorAdvance | None:
    generated = vectorised_rk4_stepper(system)
    if generated is None:
        return None
    # the generated arithmetic must be that of the system's own ``dynamics``, bit for bit
    rng = np.random.default_rng(0)
    n, m = system.state_dim, system.input_dim
    x = rng.uniform(-2.0, 2.0, (64, n))
    u = rng.uniform(-2.0, 2.0, (64, m))
    try:
        with np.errstate(all="ignore"):
            got = generated(x, u, 0.01, 2)
            ref = _rk4_buffered(system.dynamics, x, u, 0.01, 2)
            same = got.shape == ref.shape and np.array_equal(got, ref, equal_nan=True)
    except Exception:  # noqa: BLE001 - any failure of the generated code means: not usable
        return None
    return generated if same else None


def vectorised_stepper(system: Maneuver) -> VectorAdvance | None:
    """The generated batch RK4 map of ``system`` (cached per instance), or ``None``.

    :func:`step` with one step length and no sensitivities integrates with it:
    ``advance(x, u, h, steps) -> x_next`` has the expressions of the system's optional
    ``dynamics_scalar`` written into the stages on one contiguous array per coordinate
    (:func:`robustjump.core.codegen.vectorised_rk4_stepper`), and is used only when, on
    probe states, it gives bit for bit the result of RK4 calling ``system.dynamics``
    (else ``None``: the generic loop).
    """
    key = id(system)
    hit = _VECTORISED.get(key)
    if hit is not None and hit[0]() is system:
        return hit[1]
    generated = _checked_vectorised_stepper(system)
    try:
        keeper: Callable[[], Any] = weakref.ref(system, lambda _: _VECTORISED.pop(key, None))
    except TypeError:  # no weak references (e.g. slots): the cache keeps the system alive
        keeper = lambda: system  # noqa: E731
    _VECTORISED[key] = (keeper, generated)
    return generated


def step(
    system: Maneuver,
    x: ArrayLike,
    u: ArrayLike,
    dt: ArrayLike,
    substeps: int = 4,
    sensitivities: bool = False,
) -> FloatArray | tuple[FloatArray, FloatArray, FloatArray]:
    """One control interval of RK4 under a held input, vectorised.

    Parameters
    ----------
    system : Maneuver
    x : array_like, shape (..., n)
        States.
    u : array_like, shape (..., m)
        Input held over the interval (broadcast against ``x``).
    dt : float or array_like broadcastable to ``x.shape[:-1]``
        Interval length(s), s (>= 0).
    substeps : int
        RK4 steps per interval.
    sensitivities : bool
        Also return the derivatives of the discrete map.

    Returns
    -------
    next : ndarray, shape (..., n)
    A : ndarray, shape (..., n, n)
        ``d next / d x`` (only with ``sensitivities=True``).
    B : ndarray, shape (..., n, m)
        ``d next / d u`` (only with ``sensitivities=True``).
    """
    checks.maneuver(system)
    n, m = system.state_dim, system.input_dim
    x = checks.float_array(x, "x")
    u = checks.float_array(u, "u")
    if x.shape[-1:] != (n,):
        raise DimensionError(f"x must have last dimension {n}, got shape {x.shape}")
    if u.shape[-1:] != (m,):
        raise DimensionError(f"u must have last dimension {m}, got shape {u.shape}")
    s = _substeps(substeps)
    sensitivities = checks.flag(sensitivities, "sensitivities")
    dt_arr = checks.float_array(dt, "dt")
    lead = x.shape[:-1]
    if dt_arr.ndim or (u.shape[:-1] != lead and u.ndim > 1):  # (a batch's shapes agree)
        lead = np.broadcast_shapes(lead, u.shape[:-1], dt_arr.shape)
        x = np.broadcast_to(x, lead + (n,))
    # u keeps its own leading shape: the system broadcasts it (a held input is often shared)
    h: float | FloatArray = (  # one step length stays a scalar (cheaper than an array of copies)
        float(dt_arr) / s if dt_arr.ndim == 0 else np.broadcast_to(dt_arr / s, lead)[..., None]
    )
    f = system.dynamics
    if not sensitivities:
        if isinstance(h, float):  # the batches' hot loop
            generated = vectorised_stepper(system)
            if generated is not None:
                return generated(x, u, h, s)
            return _rk4_buffered(f, x, u, h, s)
        x = x.copy()
        for _ in range(s):
            k1 = f(x, u)
            k2 = f(x + 0.5 * h * k1, u)
            k3 = f(x + 0.5 * h * k2, u)
            k4 = f(x + h * k3, u)
            x = x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        return x
    # tangent T = d x / d (x0, u), shape (..., n, n + m), propagated with the stages
    x = x.copy()
    T = np.zeros(lead + (n, n + m))
    T[..., :, :n] = np.eye(n)
    hh = h if isinstance(h, float) else h[..., None]
    jac = system.jacobians

    def stage(xs: FloatArray, Ts: FloatArray) -> tuple[FloatArray, FloatArray]:
        A, B = jac(xs, u)
        dT = A @ Ts
        dT[..., :, n:] += B
        return f(xs, u), dT

    for _ in range(s):
        k1, d1 = stage(x, T)
        k2, d2 = stage(x + 0.5 * h * k1, T + 0.5 * hh * d1)
        k3, d3 = stage(x + 0.5 * h * k2, T + 0.5 * hh * d2)
        k4, d4 = stage(x + h * k3, T + hh * d3)
        x = x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        T = T + (hh / 6.0) * (d1 + 2.0 * d2 + 2.0 * d3 + d4)
    return x, T[..., :, :n], T[..., :, n:]


def rollout(
    system: Maneuver,
    x0: ArrayLike,
    u: ArrayLike,
    dt: float,
    substeps: int = 4,
    sensitivities: bool = False,
) -> FloatArray | tuple[FloatArray, FloatArray, FloatArray]:
    """States of :func:`step` along a plan, for one trajectory or a batch.

    Parameters
    ----------
    system : Maneuver
    x0 : array_like, shape (n,) or (k, n)
        Initial state(s).
    u : array_like, shape (N, m), (k, N, m), or (N,) / (k, N) when ``m = 1``
        Inputs, one row per control interval; ``(N, m)`` (and ``(N,)``) is shared by a
        batch.  With ``m = 1`` and a batch of ``k``, a 2-D ``u`` with ``k`` rows is read
        as ``(k, N)``.
    dt : float
        Control step, s.
    substeps : int
        RK4 steps per interval.
    sensitivities : bool
        Also return the per-step derivatives.

    Returns
    -------
    X : ndarray, shape (N + 1, n) or (k, N + 1, n)
    A : ndarray, shape (N, n, n) or (k, N, n, n)
        ``d x_{j+1} / d x_j`` (only with ``sensitivities=True``).
    B : ndarray, shape (N, n, m) or (k, N, n, m)
        ``d x_{j+1} / d u_j`` (only with ``sensitivities=True``).
    """
    checks.maneuver(system)
    n, m = system.state_dim, system.input_dim
    dt = checks.step_length(dt)
    sensitivities = checks.flag(sensitivities, "sensitivities")
    x = checks.float_array(x0, "x0")
    batch = x.ndim == 2
    if x.ndim not in (1, 2) or x.shape[-1] != n:
        raise DimensionError(f"x0 must have shape ({n},) or (k, {n}), got {x.shape}")
    if not np.all(np.isfinite(x)):
        raise ConfigError("x0 must be finite")
    uu = checks.float_array(u, "u")
    if m == 1 and uu.ndim == 1:  # (N,): one input sequence, shared by a batch
        uu = uu[:, None]
    elif m == 1 and batch and uu.ndim == 2 and uu.shape[0] == x.shape[0]:  # (k, N)
        uu = uu[..., None]
    if batch:
        if uu.ndim == 2:
            uu = np.broadcast_to(uu, (x.shape[0],) + uu.shape)
        if uu.ndim != 3 or uu.shape[0] != x.shape[0] or uu.shape[2] != m:
            raise DimensionError(
                f"u must have shape (N, {m}) or ({x.shape[0]}, N, {m}), got {np.shape(u)}"
            )
        uu = np.moveaxis(uu, 1, 0)  # time first
    elif uu.ndim != 2 or uu.shape[1] != m:
        raise DimensionError(f"u must have shape (N, {m}), got {np.shape(u)}")
    if not np.all(np.isfinite(uu)):
        raise ConfigError("u must be finite")
    N = uu.shape[0]
    X = np.empty((N + 1,) + x.shape)
    X[0] = x
    if sensitivities:
        A = np.empty((N,) + x.shape[:-1] + (n, n))
        B = np.empty((N,) + x.shape[:-1] + (n, m))
    for j in range(N):
        if sensitivities:
            X[j + 1], A[j], B[j] = step(system, X[j], uu[j], dt, substeps, True)
        else:
            X[j + 1] = step(system, X[j], uu[j], dt, substeps)
    if batch:
        X = np.moveaxis(X, 0, 1)
        if sensitivities:
            A, B = np.moveaxis(A, 0, 1), np.moveaxis(B, 0, 1)
    return (X, A, B) if sensitivities else X


def advance(
    system: Maneuver, x: ArrayLike, u: ArrayLike, duration: ArrayLike, substeps: int = 4
) -> FloatArray:
    """Advance states by per-state durations under held inputs (vectorised RK4).

    Parameters
    ----------
    x : array_like, shape (k, n)
    u : array_like, shape (k, m) or (m,)
    duration : array_like, broadcastable to (k,)
        Durations, s (>= 0).
    """
    checks.maneuver(system)
    d = checks.array(duration, "duration")
    if np.any(d < 0):
        raise ConfigError("duration must be finite and >= 0")
    out = step(system, x, u, d, substeps)
    assert isinstance(out, np.ndarray)
    return out


# --------------------------------------------------------------------------- reference
@dataclass(frozen=True, eq=False)
class Simulation:
    """A simulated plan under a piecewise-constant input.

    Attributes
    ----------
    dt : float
        Control step, s.
    u : ndarray, shape (N, m)
        Input held on ``[k dt, (k + 1) dt)``.
    states : ndarray, shape (N + 1, n)
        State at every control instant.
    dense : callable or None
        ``dense(t)`` for ``t`` (scalar or array, ``0 <= t <= N dt``) returns the state(s),
        shape ``t.shape + (n,)``; ``None`` unless requested.
    """

    dt: float
    u: FloatArray
    states: FloatArray
    dense: Callable[[ArrayLike], FloatArray] | None = None

    @property
    def times(self) -> FloatArray:
        """Control instants ``k dt``, shape (N + 1,)."""
        return self.dt * np.arange(self.states.shape[0], dtype=float)


class PiecewiseDense:
    """Dense output glued from one continuous solution per control interval."""

    def __init__(self, dt: float, pieces: list[Any], states: FloatArray) -> None:
        self.dt = dt
        self.pieces = pieces
        self.states = states

    def __call__(self, t: ArrayLike) -> FloatArray:
        t = np.asarray(t, dtype=float)
        n_int = len(self.pieces)
        n = self.states.shape[1]
        flat = t.reshape(-1)
        end = n_int * self.dt
        if flat.size and (flat.min() < -1e-12 or flat.max() > end * (1 + 1e-12) + 1e-12):
            raise ConfigError(f"t must lie in [0, {end}], got [{flat.min()}, {flat.max()}]")
        out = np.empty((flat.size, n))
        if n_int == 0:
            out[:] = self.states[0]
            return out.reshape(t.shape + (n,))
        k = np.clip(np.floor(flat / self.dt).astype(int), 0, n_int - 1)
        for j in np.unique(k):
            sel = k == j
            out[sel] = self.pieces[j](flat[sel] - j * self.dt).T
        return out.reshape(t.shape + (n,))


def ode_rhs(system: Maneuver, u: ArrayLike) -> Callable[[float, FloatArray], FloatArray]:
    """Right-hand side ``fun(t, x)`` for scipy's integrators under the held input ``u``.

    Uses the system's optional ``dynamics_scalar`` (Python floats: much cheaper per call
    for a small system) and falls back to :meth:`~robustjump.core.maneuver.Maneuver.dynamics`.
    """
    checks.maneuver(system)
    uu = checks.array(u, "u")
    if uu.size != system.input_dim:
        raise DimensionError(f"u must hold {system.input_dim} input(s), got shape {uu.shape}")
    uu = uu.reshape(system.input_dim)
    fs = getattr(system, "dynamics_scalar", None)
    if fs is not None:
        ut = tuple(uu.tolist())

        def fun_scalar(_t: float, y: FloatArray) -> FloatArray:
            return np.array(fs(tuple(y.tolist()), ut))

        return fun_scalar

    def fun(_t: float, y: FloatArray) -> FloatArray:
        return np.asarray(system.dynamics(y, uu), dtype=float)

    return fun


def interval_solution(
    system: Maneuver, x: FloatArray, u: FloatArray, dt: float, rtol: float, atol: float
) -> Any:
    """DOP853 solution on ``[0, dt]`` from ``x`` under the held input ``u`` (shape (m,)).

    Returns scipy's ``OdeResult``; ``.sol(s)`` is the continuous solution, ``.y[:, -1]`` the
    state at ``dt``.
    """
    # scipy.integrate takes most of a second to import: loaded by the reference path only
    from scipy.integrate import solve_ivp

    checks.maneuver(system)
    x = checks.state(x, system.state_dim, "x")
    dt = checks.step_length(dt)
    rtol = checks.positive(rtol, "rtol")
    atol = checks.positive(atol, "atol")
    sol = solve_ivp(ode_rhs(system, u), (0.0, dt), x, method="DOP853", rtol=rtol, atol=atol,
                    dense_output=True)
    if not sol.success:  # pragma: no cover - smooth bounded dynamics
        raise SolverError(f"integration failed: DOP853 stopped on [0, {dt:g}] s: "
                          f"{sol.message}", solver="dop853", status=str(sol.message))
    return sol


def simulate(
    system: Maneuver,
    x0: ArrayLike,
    u: ArrayLike,
    dt: float,
    rtol: float = 1e-10,
    atol: float = 1e-12,
    dense: bool = False,
) -> Simulation:
    """Integrate the nonlinear dynamics under a piecewise-constant input (DOP853).

    Parameters
    ----------
    system : Maneuver
    x0 : array_like, shape (n,)
        Initial state.
    u : array_like, shape (N, m) (or (N,) when ``m = 1``)
        Input held over each control interval (not clipped to the bounds).
    dt : float
        Control step, s.
    rtol, atol : float
        Tolerances of the adaptive integrator.
    dense : bool
        Also return a continuous solution (slower).

    Returns
    -------
    Simulation
    """
    checks.maneuver(system)
    n = system.state_dim
    x = checks.state(x0, n)
    uu = inputs_array(system, u)
    dt = checks.step_length(dt)
    rtol, atol = checks.positive(rtol, "rtol"), checks.positive(atol, "atol")
    N = uu.shape[0]
    states = np.empty((N + 1, n))
    states[0] = x
    if checks.flag(dense, "dense"):
        pieces = []
        for k in range(N):
            sol = interval_solution(system, states[k], uu[k], dt, rtol, atol)
            pieces.append(sol.sol)
            states[k + 1] = sol.y[:, -1]
        return Simulation(dt, uu, states, PiecewiseDense(dt, pieces, states))
    fs = getattr(system, "dynamics_scalar", None)
    if fs is not None:  # the held input is passed as a tuple of floats (f_params)

        def fun_scalar(_t: float, y: FloatArray, u: Any) -> FloatArray:
            return np.array(fs(tuple(y.tolist()), u))

        fun: Callable[[float, FloatArray, Any], FloatArray] = fun_scalar
        held: list[Any] = [tuple(row) for row in uu.tolist()]
    else:

        def fun_array(_t: float, y: FloatArray, u: Any) -> FloatArray:
            return np.asarray(system.dynamics(y, u), dtype=float)

        fun = fun_array
        held = list(uu)
    from scipy.integrate import ode  # see interval_solution

    # an exception in the right-hand side (Ctrl-C's KeyboardInterrupt above all) must not
    # cross the Fortran integrator, which would turn it into a ValueError after seconds of
    # stepping on: it is kept, the derivative returned as zero, the next accepted step ends
    # the integration (solout -1) and the exception is raised here as it was
    caught: list[BaseException] = []
    zero = np.zeros(n)
    held_now = [held[0] if held else None]  # the interval's input (f_params and solout clash)

    def guarded(t: float, y: FloatArray) -> FloatArray:
        if caught:
            return zero
        try:
            return fun(t, y, held_now[0])
        except BaseException as err:  # noqa: BLE001 - re-raised below, unchanged
            caught.append(err)
            return zero

    def stop(_t: float, _y: FloatArray) -> int:
        return -1 if caught else 0

    solver = ode(guarded).set_integrator("dop853", rtol=rtol, atol=atol, nsteps=_MAX_STEPS)
    solver.set_solout(stop)
    for k in range(N):
        held_now[0] = held[k]
        solver.set_initial_value(states[k], 0.0)
        with warnings.catch_warnings(action="ignore", category=UserWarning):  # raised below
            states[k + 1] = solver.integrate(dt)
        if caught:
            raise caught[0]
        if not solver.successful():
            code = solver.get_return_code()
            raise SolverError(f"integration failed in control interval {k} of dt = {dt:g} s: "
                              f"DOP853 stopped with status {code} ({_DOP853_STATUS.get(code)})",
                              solver="dop853", status=str(code))
    return Simulation(dt, uu, states, None)


_MAX_STEPS = 100_000  # DOP853's steps within one control interval; its failures, explained:
_DOP853_STATUS = {-1: "inconsistent input", -2: f"more than {_MAX_STEPS} steps in one interval: "
                  "it is too long for the tolerances", -3: "the step size became too small: "
                  "stiff or not finite dynamics", -4: "the problem is probably stiff"}


# --------------------------------------------------------------------------- one trajectory, fast
def scalar_stepper(system: Maneuver) -> ScalarAdvance:
    """A one-state RK4 map in Python floats: ``advance(x, u, duration, steps) -> x_next``.

    ``advance`` takes ``steps`` RK4 steps of length ``duration / steps`` from the state
    ``x`` (a sequence of ``n`` floats) under the held input ``u`` (``m`` floats) and returns
    the state as a tuple.  It evaluates the system's optional ``dynamics_scalar(x, u) ->
    tuple`` (the same arithmetic as :func:`step`, without numpy's per-call overhead) and
    falls back to :func:`step` when the system has none.  It is the inner loop of
    :func:`rollout_scalar` and of sampling-based planners' propagators, which call it for
    one control step at a time, hundreds of thousands of times.

    When ``dynamics_scalar`` is a plain method whose body is one ``return`` of a tuple of
    expressions in ``x[i]``, ``u[j]`` and numeric attributes of the system, the stepper
    is generated with those expressions written into the RK4 stages (no Python call per
    stage; the numeric attributes are read once, here).  The arithmetic, and so every
    bit of the result, is the same as calling ``dynamics_scalar``.
    """
    f = getattr(system, "dynamics_scalar", None)
    if f is None:

        def advance_array(
            x: Sequence[float], u: Sequence[float], duration: float, steps: int
        ) -> tuple[float, ...]:
            out = step(system, np.asarray(x, float), np.asarray(u, float), duration, steps)
            assert isinstance(out, np.ndarray)
            return tuple(out.tolist())

        return advance_array
    inlined = inlined_rk4_stepper(system)
    if inlined is not None:
        return inlined
    if system.state_dim == 2:  # unrolled: the hot loop of planar systems

        def advance2(
            x: Sequence[float], u: Sequence[float], duration: float, steps: int
        ) -> tuple[float, ...]:
            a, b = x
            h = duration / steps
            h2, h6 = 0.5 * h, h / 6.0
            for _ in range(steps):
                p1, q1 = f((a, b), u)
                p2, q2 = f((a + h2 * p1, b + h2 * q1), u)
                p3, q3 = f((a + h2 * p2, b + h2 * q2), u)
                p4, q4 = f((a + h * p3, b + h * q3), u)
                a += h6 * (p1 + 2.0 * p2 + 2.0 * p3 + p4)
                b += h6 * (q1 + 2.0 * q2 + 2.0 * q3 + q4)
            return a, b

        return advance2
    rng = range(system.state_dim)

    def advance(
        x: Sequence[float], u: Sequence[float], duration: float, steps: int
    ) -> tuple[float, ...]:
        h = duration / steps
        h2, h6 = 0.5 * h, h / 6.0
        y = tuple(x)
        for _ in range(steps):
            k1 = f(y, u)
            k2 = f(tuple([y[i] + h2 * k1[i] for i in rng]), u)
            k3 = f(tuple([y[i] + h2 * k2[i] for i in rng]), u)
            k4 = f(tuple([y[i] + h * k3[i] for i in rng]), u)
            y = tuple([y[i] + h6 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]) for i in rng])
        return y

    return advance


def rollout_scalar(
    system: Maneuver, x0: ArrayLike, u: ArrayLike, dt: float, substeps: int = 4
) -> FloatArray:
    """:func:`rollout` of one trajectory in Python floats (same arithmetic, no sensitivities).

    A sequential trajectory of a small system is dominated by numpy's per-call overhead;
    this path steps with :func:`scalar_stepper` (the system's optional ``dynamics_scalar``
    on tuples of floats; :func:`rollout` when the system has none).  It is the path of the
    SCP's rollouts.

    Returns
    -------
    ndarray, shape (N + 1, n)
    """
    checks.maneuver(system)
    uu = inputs_array(system, u)
    if getattr(system, "dynamics_scalar", None) is None:
        out = rollout(system, x0, uu, dt, substeps)
        assert isinstance(out, np.ndarray)
        return out
    n = system.state_dim
    x: tuple[float, ...] = tuple(float(v) for v in checks.state(x0, n))
    s = _substeps(substeps)
    dt = checks.step_length(dt)
    advance = scalar_stepper(system)
    N = uu.shape[0]
    X = np.empty((N + 1, n))
    X[0] = x
    for j in range(N):
        x = advance(x, tuple(uu[j].tolist()), dt, s)
        X[j + 1] = x
    return X
