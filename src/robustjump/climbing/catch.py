r"""Exact catch distance of a jump: a certified branch-and-bound over the flight.

The *catch distance* of a detach state :math:`(\theta_0, \dot\theta_0)` is the minimum,
over the whole flight, of the distance between the catching end and peg B, together with
the time at which it occurs.  The goal preimage is the set of detach states whose catch
distance is at most the catch radius :math:`\varepsilon`.

Whole flight
------------
The centre of mass follows :math:`c(t) = \tfrac L2 u(\theta_0) + \tfrac L2\dot\theta_0 t\,
u^\perp(\theta_0) - \tfrac12 g t^2 e_y`.  Either end stays within :math:`L/2` of it, so once
:math:`c_y(t) < y_B - (L/2 + \varepsilon)` on the descending branch of the parabola, no end
can come within :math:`\varepsilon` of peg B again.  The flight is therefore
:math:`t \in [0, t_\mathrm{end}]` with :math:`t_\mathrm{end}` the descending root of
:math:`c_y(t) = y_B - (L/2 + \varepsilon)` (closed form), or 0 if the centre of mass starts
below that level and never rises to it.

Exact minimum
-------------
With :math:`q(t) = p(t) - p_B` and :math:`f(t) = |q(t)|^2`, the minimum is found by a
rigorous branch-and-bound over time cells:

1. A cheap upper bound :math:`U` is the distance at two times: the coarse sample where
   the centre of mass is closest to the circle of radius :math:`L/2` around the peg, and the
   nearby time at which the end points at the peg.
2. :math:`|q(t)| \ge \bigl||c(t) - p_B| - L/2\bigr|`.  This lower bound needs no
   trigonometry; over a cell it is bounded from the samples of the quartic
   :math:`|c - p_B|^2` and a closed-form bound on its second derivative.  Cells whose lower
   bound exceeds :math:`U` are discarded, first on a coarse grid, then on a fine one.
3. Surviving fine cells have a width adapted to the spin rate (phase step) and to the speed
   of the end.  :math:`g_1 = f'/2` and :math:`g_2 = f''/2` are evaluated at their ends.
   With :math:`M_3 \ge |f'''|/2` and :math:`M_4 \ge |f''''|/2` over the cell (closed form
   from the speed, the spin rate and :math:`|q|`), a cell whose ends have the same sign of
   :math:`g_1` with :math:`\min|g_1| > M_3\Delta^2/8`, or on which :math:`f''` keeps one
   sign (:math:`g_2` at both ends beyond :math:`M_4\Delta^2/8`), holds no critical point
   or only a maximum; a cell where :math:`g_1` goes from negative to positive and
   :math:`f'' > 0` throughout (:math:`g_{1b} - g_{1a} > M_3\Delta^2/2`, or the :math:`g_2`
   test) holds exactly one minimum, refined by a safeguarded Halley iteration on
   :math:`f'` unless a tangent lower bound already exceeds the best distance.  Any other
   cell is discarded when a lower bound of :math:`f` integrated from the end values is
   above the best distance found, else split in four and examined again.  So no local
   minimum can hide in a cell; both flight ends are included, and the result is the exact
   global minimum to the refinement tolerance (1e-12 m predicted decrease).

Two engines run this search.  The compiled kernel (:mod:`robustjump.climbing.catch_kernel`,
numba) walks each state's cells in double precision, advancing the link's unit vector by an
exact rotation and carrying its bounded drift as a margin.  The numpy engine
(:mod:`robustjump.climbing.catch_numpy`) vectorises over states with flat ragged arrays and
time-first grids binned by cell count; it screens in single precision with per-state
rounding bounds folded into every comparison, and evaluates in double precision wherever
it refines or splits.
"""

from __future__ import annotations

import functools
import os
from collections.abc import Callable
from types import ModuleType
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robustjump.climbing.catch_numpy import COARSE_CELLS, PATH_STEP, PHASE_STEP, NumpyEngine
from robustjump.climbing.flight import JumpModel
from robustjump.core import checks, limits
from robustjump.core.parallel import interruptible_map
from robustjump.errors import ConfigError, DependencyError, ResourceLimitError

__all__ = [
    "CatchDistance",
    "available_engines",
    "catch_distance",
    "catch_margin",
    "in_preimage",
    "flight_end_time",
    "catch_work",
    "STATE_EVALS",
    "EVAL_SECONDS",
]

FloatArray = NDArray[np.float64]

#: States handed to one worker at a time (numpy engine, compiled kernel).
_CHUNK = 32768
_KERNEL_CHUNK = 16384
#: Estimated fine evaluations handed to one worker at a time (about 0.1 s: Ctrl-C is
#: honoured between chunks).
_CHUNK_EVALS = 1e6
#: Fine evaluations one detach state may need; a state estimated to need more is refused,
#: and the compiled search gives up (and the call is refused) past ``_STATE_EVALS_HARD``.
STATE_EVALS = 5e7
_STATE_EVALS_HARD = 2e8
#: Seconds per fine evaluation (the estimate checked against the time limit).
EVAL_SECONDS = 2e-8


class CatchDistance(NamedTuple):
    """Minimum distance between the catching end and peg B over the flight.

    Attributes
    ----------
    distance : ndarray
        Minimum distance, m (shape of the broadcast inputs).
    time : ndarray
        Time after detach at which it occurs, s.
    """

    distance: FloatArray
    time: FloatArray




def _states(theta0: ArrayLike, thetadot0: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Finite detach states as float arrays broadcast together."""
    th0 = checks.array(theta0, "theta0")
    w0 = checks.array(thetadot0, "thetadot0")
    th, w = checks.broadcast("theta0 and thetadot0", th0, w0)
    return th, w


def _workers(workers: int | None) -> int:
    if workers is None:
        return max(1, min(2, os.cpu_count() or 1))
    return checks.integer(workers, "workers", 1, 1024)


@functools.lru_cache(maxsize=1)
def _compiled_kernel() -> ModuleType | None:
    """The numba kernel module, or ``None`` when numba cannot be imported."""
    try:  # numba is an optional dependency: imported only here, on first use
        from robustjump.climbing import catch_kernel
    except ImportError:
        return None
    return catch_kernel


def available_engines() -> tuple[str, ...]:
    """Engines of :func:`catch_distance` usable here (``"numba"`` needs numba)."""
    return ("numba", "numpy") if _compiled_kernel() is not None else ("numpy",)


def catch_distance(
    model: JumpModel,
    theta0: ArrayLike,
    thetadot0: ArrayLike,
    end: int | None = None,
    *,
    workers: int | None = None,
    progress: Callable[[int], Any] | None = None,
    engine: str = "auto",
) -> CatchDistance:
    """Minimum distance between the catching end and peg B over the whole flight.

    Parameters
    ----------
    model : JumpModel
        Robot and jump (peg B, catch radius, default catching end), e.g. a
        :class:`~robustjump.climbing.robot.ClimbingRobot`.
    theta0, thetadot0 : array_like
        Detach states (broadcast together), rad and rad/s.
    end : {1, 2}, optional
        Catching end; defaults to ``model.catch_end``.
    workers : int, optional
        Threads (default: up to 2).
    progress : callable, optional
        Called with the number of states finished after each chunk.
    engine : {"auto", "numba", "numpy"}
        ``"numba"``: the compiled per-state kernel (:mod:`robustjump.climbing.catch_kernel`);
        ``"numpy"``: the vectorised engine (:mod:`robustjump.climbing.catch_numpy`);
        ``"auto"``: numba when it can be imported.  Both implement the same certified search.

    Returns
    -------
    CatchDistance
        ``distance`` (m) and ``time`` (s after detach), arrays of the broadcast shape.
        The distance is the exact minimum over ``[0, flight_end_time]`` (see the module
        notes), to 1e-11 m or better.

    Raises
    ------
    ConfigError
        Non-finite states, a bad ``end``, ``workers`` or ``engine``.
    DependencyError
        ``engine="numba"`` without numba.
    """
    if not isinstance(engine, str) or engine not in ("auto", "numba", "numpy"):
        raise ConfigError(f'engine must be "auto", "numba" or "numpy", got {engine!r:.40}')
    th, w = _states(theta0, thetadot0)
    shape = th.shape
    th = np.ascontiguousarray(th).ravel()
    w = np.ascontiguousarray(w).ravel()
    checks.callback(progress)
    flight = NumpyEngine(model, end)
    kernel = None if engine == "numpy" else _compiled_kernel()
    if engine == "numba" and kernel is None:
        raise DependencyError('engine="numba" needs the numba package (pip install numba)')
    n = th.size
    limits.require("theta0/thetadot0 (detach states)", count=n, nbytes=n * 96.0)
    work = _state_work(flight, th, w)
    _check_work(work, th, w, flight)
    limits.require("theta0/thetadot0 (catch test)", seconds=float(work.sum()) * EVAL_SECONDS)
    d = np.empty(n)
    t = np.empty(n)
    chunk = _CHUNK if kernel is None else _KERNEL_CHUNK
    bounds = _chunks(work, chunk)

    def run(b: tuple[int, int]) -> int:
        i, k = b
        if kernel is None:
            d[i:k], t[i:k] = flight.solve(th[i:k], w[i:k])
        else:
            kernel.catch_many(th[i:k], w[i:k], flight.h, flight.g, flight.eps, flight.px,
                              flight.py, flight.s, COARSE_CELLS, PHASE_STEP, PATH_STEP,
                              int(_STATE_EVALS_HARD), d[i:k], t[i:k])
        return k - i

    # chunks of about 0.02 s on daemon threads: Ctrl-C stops the call between chunks
    for done in interruptible_map(run, bounds, min(_workers(workers), len(bounds))):
        if progress is not None:
            progress(done)
    bad = np.flatnonzero(np.isnan(d))
    if bad.size:
        i = int(bad[0])
        raise ResourceLimitError(
            f"thetadot0 = {w[i]:.4g} rad/s (theta0 = {th[i]:.4g} rad): the catch test of "
            f"this detach state did not finish within {_STATE_EVALS_HARD:.3g} evaluations",
            "thetadot0", _STATE_EVALS_HARD, _STATE_EVALS_HARD)
    return CatchDistance(d.reshape(shape), t.reshape(shape))


def _check_work(work: FloatArray, th: FloatArray, w: FloatArray, flight: NumpyEngine) -> None:
    if not work.size:
        return
    worst = int(np.argmax(work))
    if not work[worst] <= STATE_EVALS:
        with np.errstate(all="ignore"):
            te = flight.state_constants(th[worst:worst + 1], w[worst:worst + 1])[6][0]
        raise ResourceLimitError(
            f"thetadot0 = {w[worst]:.4g} rad/s (theta0 = {th[worst]:.4g} rad) with gravity "
            f"{flight.g:.4g} m/s^2: the catch test of this detach state needs about "
            f"{work[worst]:.3g} evaluations (a flight of {te:.3g} s), over the limit of "
            f"{STATE_EVALS:.3g} per state; smaller rates or a stronger gravity shorten it",
            "thetadot0", float(work[worst]), STATE_EVALS)


def catch_work(model: JumpModel, theta0: ArrayLike, thetadot0: ArrayLike,
               end: int | None = None) -> FloatArray:
    """Estimated fine evaluations of the catch test of each detach state (a generous bound).

    :func:`catch_distance` refuses a state estimated above :data:`STATE_EVALS` and a call
    whose total estimate, at about :data:`EVAL_SECONDS` each, exceeds the time limit of
    :mod:`robustjump.core.limits`.
    """
    th, w = _states(theta0, thetadot0)
    out = _state_work(NumpyEngine(model, end), np.ascontiguousarray(th).ravel(),
                      np.ascontiguousarray(w).ravel())
    return out.reshape(th.shape)


def _state_work(flight: NumpyEngine, th: FloatArray, w: FloatArray) -> FloatArray:
    """Estimated fine evaluations of the catch test of each state (a generous bound)."""
    if th.size == 0:
        return np.zeros(0)
    with np.errstate(all="ignore"):
        te = np.zeros(th.size)
        for i in range(0, th.size, _CHUNK):
            te[i:i + _CHUNK] = flight.state_constants(th[i:i + _CHUNK], w[i:i + _CHUNK])[6]
        aw = np.abs(w)
        h = max(flight.h, 1e-300)
        vmax = 2.0 * h * aw + flight.g * te
        rate = np.maximum(aw / PHASE_STEP, vmax / (2.0 * PATH_STEP * h))
        work = 4.0 * COARSE_CELLS + 2.0 * te * rate
    return np.where(np.isfinite(work), work, np.inf)


def _chunks(work: FloatArray, most: int) -> list[tuple[int, int]]:
    """Index ranges of at most ``most`` states and about ``_CHUNK_EVALS`` evaluations."""
    n = work.size
    out: list[tuple[int, int]] = []
    csum = np.cumsum(work)
    i = 0
    while i < n:
        base = csum[i - 1] if i else 0.0
        k = int(np.searchsorted(csum, base + _CHUNK_EVALS, side="right"))
        k = min(max(k, i + 1), i + most, n)
        out.append((i, k))
        i = k
    return out


def flight_end_time(model: JumpModel, theta0: ArrayLike, thetadot0: ArrayLike) -> FloatArray:
    """End of the flight: after it the centre of mass stays farther than L/2 + eps from peg B."""
    th, w = _states(theta0, thetadot0)
    par = NumpyEngine(model, None).state_constants(th.ravel(), w.ravel())
    return par[6].reshape(th.shape)


def catch_margin(model: JumpModel, theta0: ArrayLike, thetadot0: ArrayLike) -> FloatArray:
    """``catch_radius - distance``: positive inside the goal preimage, m."""
    distance = catch_distance(model, theta0, thetadot0).distance
    return model.catch_radius - distance


def in_preimage(model: JumpModel, theta0: ArrayLike, thetadot0: ArrayLike) -> NDArray[np.bool_]:
    """Whether each detach state lies in the goal preimage (distance <= catch radius)."""
    distance = catch_distance(model, theta0, thetadot0).distance
    return distance <= model.catch_radius
