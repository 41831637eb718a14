r"""Goal preimage of a jump: grids, the nearest preimage state, reachability, nominal state.

The goal preimage is the set of detach states whose catch distance
(:func:`robustjump.climbing.catch.catch_distance`, exact over the whole flight) is at most
the catch radius :math:`\varepsilon`.  This module samples it on grids, finds the preimage
state nearest to a given one, checks that a window of detach states reaches peg B at all,
and resolves the scenario's nominal detach state.  The centre curve (:math:`\varepsilon =
0`) is in :mod:`robustjump.climbing.centre`.  The names of the catch-distance module
(:func:`~robustjump.climbing.catch.catch_distance`,
:func:`~robustjump.climbing.catch.catch_margin`,
:func:`~robustjump.climbing.catch.in_preimage`,
:func:`~robustjump.climbing.catch.flight_end_time`,
:class:`~robustjump.climbing.catch.CatchDistance`,
:func:`~robustjump.climbing.catch.available_engines`) are available
here too.
"""

from __future__ import annotations

import functools
import math
import zipfile
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import minimize

from robustjump.climbing.catch import (
    CatchDistance,
    available_engines,
    catch_distance,
    catch_margin,
    flight_end_time,
    in_preimage,
)
from robustjump.climbing.centre import (
    CentrePoint,
    auto_thetadot0,
    centre_curve,
    crossings_on_line,
    end_offset,
    solve_centre_point,
)
from robustjump.climbing.flight import end_sign
from robustjump.climbing.robot import ClimbingRobot
from robustjump.climbing.scenario import Scenario
from robustjump.core import checks, limits
from robustjump.core.checks import interval
from robustjump.core.record import Record
from robustjump.errors import ConfigError, DimensionError, UnreachableError, shorten

__all__ = [
    "CatchDistance",
    "available_engines",
    "catch_distance",
    "catch_margin",
    "in_preimage",
    "flight_end_time",
    "PreimageGrid",
    "compute_preimage_grid",
    "CentrePoint",
    "solve_centre_point",
    "auto_thetadot0",
    "centre_curve",
    "nearest_preimage_state",
    "check_reachable",
    "nominal_state",
]

FloatArray = NDArray[np.float64]


# --------------------------------------------------------------------------- grids
@dataclass(frozen=True, eq=False)
class PreimageGrid(Record):
    """Catch distance on a regular grid of detach states.

    Attributes
    ----------
    theta0 : ndarray, shape (n,)
        Detach angles, rad.
    thetadot0 : ndarray, shape (m,)
        Detach rates, rad/s.
    distance : ndarray, shape (n, m)
        Catch distance, m; ``distance[i, j]`` belongs to ``(theta0[i], thetadot0[j])``.
    catch_time : ndarray, shape (n, m)
        Time of the closest approach, s.
    inside : ndarray of bool, shape (n, m)
        ``distance <= catch_radius``.
    catch_radius : float
        The catch radius epsilon used for ``inside``, m.
    """

    theta0: FloatArray
    thetadot0: FloatArray
    distance: FloatArray
    catch_time: FloatArray
    inside: NDArray[np.bool_]
    catch_radius: float

    def __post_init__(self) -> None:
        th = checks.array(self.theta0, "theta0")
        om = checks.array(self.thetadot0, "thetadot0")
        if th.ndim != 1 or om.ndim != 1:
            raise DimensionError("theta0 and thetadot0 must be 1-D arrays")
        shape = (th.size, om.size)
        arrays = {name: checks.array(getattr(self, name), name, shape, finite=False)
                  for name in ("distance", "catch_time", "inside")}
        object.__setattr__(self, "theta0", th)
        object.__setattr__(self, "thetadot0", om)
        object.__setattr__(self, "distance", arrays["distance"])
        object.__setattr__(self, "catch_time", arrays["catch_time"])
        object.__setattr__(self, "inside", arrays["inside"].astype(bool))
        object.__setattr__(self, "catch_radius",
                           checks.non_negative(self.catch_radius, "catch_radius"))

    @property
    def fraction_inside(self) -> float:
        """Fraction of the grid states inside the preimage."""
        return float(self.inside.mean()) if self.inside.size else 0.0

    RECORD_SUFFIXES = (".npz",)

    def to_npz(self, path: str | Path) -> None:
        """Write the arrays (and ``catch_radius``) to a compressed ``.npz`` file.

        :meth:`save` with a ``.npz`` path calls this (atomically).
        """
        with Path(path).open("wb") as fh:
            np.savez_compressed(
                fh,
                theta0=self.theta0,
                thetadot0=self.thetadot0,
                distance=self.distance,
                catch_time=self.catch_time,
                inside=self.inside,
                catch_radius=np.float64(self.catch_radius),
            )

    @classmethod
    def from_npz(cls, path: str | Path) -> PreimageGrid:
        """Read a grid written by :meth:`to_npz` (:meth:`load` of a ``.npz`` path)."""
        path = checks.path(path)
        try:
            with np.load(path) as data:
                return cls(
                    theta0=data["theta0"],
                    thetadot0=data["thetadot0"],
                    distance=data["distance"],
                    catch_time=data["catch_time"],
                    inside=data["inside"],
                    catch_radius=float(data["catch_radius"]),
                )
        except (OSError, KeyError, ValueError, EOFError, zipfile.BadZipFile) as err:
            raise ConfigError(f"cannot read preimage grid {str(path)!r}: {err}") from err

    def to_dict(self) -> dict[str, Any]:
        """Plain (JSON-serialisable) dictionary."""
        return {
            "theta0": self.theta0.tolist(),
            "thetadot0": self.thetadot0.tolist(),
            "distance": self.distance.tolist(),
            "catch_time": self.catch_time.tolist(),
            "inside": self.inside.tolist(),
            "catch_radius": self.catch_radius,
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> PreimageGrid:
        """Inverse of :meth:`to_dict`."""
        return cls(**{k: data[k] for k in (
            "theta0", "thetadot0", "distance", "catch_time", "inside", "catch_radius"
        )})


def compute_preimage_grid(
    robot: ClimbingRobot,
    theta0_range: Sequence[float],
    thetadot0_range: Sequence[float],
    resolution: int | tuple[int, int] = (1000, 1000),
    progress: Callable[[int], Any] | None = None,
    *,
    end: int | None = None,
    workers: int | None = None,
    engine: str = "auto",
) -> PreimageGrid:
    """Catch distance on an ``n x m`` grid spanning the window (end points included).

    Parameters
    ----------
    robot : ClimbingRobot
    theta0_range, thetadot0_range : (float, float)
        Window of detach angles (rad) and rates (rad/s).
    resolution : int or (int, int)
        Grid points along theta0 and thetadot0 (each >= 2).
    progress : callable, optional
        Receives the number of states finished after each chunk.
    end : {1, 2}, optional
        Catching end (default ``robot.catch_end``).
    workers : int, optional
        Threads (default: up to 2).
    engine : {"auto", "numba", "numpy"}
        See :func:`~robustjump.climbing.catch.catch_distance`.
    """
    lo_t, hi_t = interval(theta0_range, "theta0_range")
    lo_w, hi_w = interval(thetadot0_range, "thetadot0_range")
    if isinstance(resolution, (int, np.integer)) and not isinstance(resolution, bool):
        resolution = (int(resolution), int(resolution))
    if isinstance(resolution, (str, bytes)) or not hasattr(resolution, "__len__") \
            or len(resolution) != 2:
        raise ConfigError(f"resolution must be an integer or two integers, got "
                          f"{shorten(repr(resolution))}")
    pair: Any = resolution
    n, m = (checks.integer(r, "resolution", 2) for r in pair)
    limits.require("resolution (preimage grid states)", count=float(n) * m,
                   nbytes=float(n) * m * 64.0)
    th = np.linspace(lo_t, hi_t, n)
    om = np.linspace(lo_w, hi_w, m)
    TH, OM = np.meshgrid(th, om, indexing="ij")
    callback = progress if callable(progress) else None
    cd = catch_distance(robot, TH, OM, end=end, workers=workers, progress=callback,
                        engine=engine)
    return PreimageGrid(
        theta0=th,
        thetadot0=om,
        distance=cd.distance,
        catch_time=cd.time,
        inside=cd.distance <= robot.catch_radius,
        catch_radius=robot.catch_radius,
    )


# --------------------------------------------------------------------------- nearest state
def nearest_preimage_state(
    robot: ClimbingRobot,
    x: ArrayLike,
    theta0_range: Sequence[float],
    thetadot0_range: Sequence[float],
    scale: Sequence[float] = (1.0, 1.0),
    *,
    end: int | None = None,
    resolution: int = 400,
    tol: float = 1e-6,
) -> FloatArray:
    """The preimage state nearest to ``x`` in the window (Euclidean in scaled coordinates).

    The distance is ``sqrt(((th - x0) / scale[0])^2 + ((om - x1) / scale[1])^2)``.  Every
    grid state (``resolution`` per axis over the window, then a finer grid around ``x``
    out to the best distance found) and every centre-curve crossing on the two lines
    through ``x`` is a candidate; the best few are polished by constrained minimisation in
    ``(theta0, thetadot0, t)`` subject to ``|p(t) - peg| <= catch_radius``.  The returned
    state is verified to be in the preimage (catch distance <= catch_radius + 1e-12 m),
    and it is a local minimiser of the distance to ``x`` to within ``tol``; it is the
    global one unless a part of the preimage thinner than the grid spacing lies closer.

    Returns
    -------
    ndarray, shape (2,)
        ``x`` itself when it is already in the preimage.

    Raises
    ------
    UnreachableError
        If the window holds no preimage state at all.
    """
    checks.instance(robot, "robot", ClimbingRobot)
    x = checks.array(x, "x").reshape(-1)
    if x.shape != (2,):
        raise DimensionError(f"x must have shape (2,), got {x.shape}")
    lo_t, hi_t = interval(theta0_range, "theta0_range")
    lo_w, hi_w = interval(thetadot0_range, "thetadot0_range")
    sc = checks.array(scale, "scale").reshape(-1)
    if sc.shape != (2,) or not np.all(sc > 0):
        raise ConfigError(f"scale must be two finite numbers > 0, got {shorten(repr(scale))}")
    checks.integer(resolution, "resolution", 2)
    checks.positive(tol, "tol")
    eps = robot.catch_radius
    if catch_distance(robot, x[0], x[1], end=end).distance <= eps:
        return x.copy()

    def gap(p: FloatArray) -> FloatArray:
        return np.hypot((p[..., 0] - x[0]) / sc[0], (p[..., 1] - x[1]) / sc[1])

    cands: list[tuple[float, float, float]] = []  # (theta0, thetadot0, t) in the preimage

    def add_grid(th_lo, th_hi, w_lo, w_hi, res):
        g = compute_preimage_grid(robot, (th_lo, th_hi), (w_lo, w_hi), (res, res), end=end)
        i, j = np.nonzero(g.inside)
        if i.size:
            pts = np.stack([g.theta0[i], g.thetadot0[j]], axis=1)
            k = np.argsort(gap(pts))[:8]
            cands.extend((pts[q, 0], pts[q, 1], g.catch_time[i[q], j[q]]) for q in k)

    add_grid(lo_t, hi_t, lo_w, hi_w, resolution)
    if lo_t <= x[0] <= hi_t:
        found, *_ = crossings_on_line(robot, float(x[0]), (lo_w, hi_w), end, 2401)
        cands.extend((cp.theta0, cp.thetadot0, cp.time) for cp in found)
    if not cands:
        raise UnreachableError(
            f"the window theta0 = [{lo_t}, {hi_t}], thetadot0 = [{lo_w}, {hi_w}] holds no "
            "state of the goal preimage"
        )
    r0 = min(gap(np.array(c[:2])) for c in cands)
    # finer grid around x, out to the best distance found so far
    add_grid(max(lo_t, x[0] - r0 * sc[0]), min(hi_t, x[0] + r0 * sc[0]),
             max(lo_w, x[1] - r0 * sc[1]), min(hi_w, x[1] + r0 * sc[1]), 200)
    cands.sort(key=lambda c: float(gap(np.array(c[:2]))))
    s = end_sign(robot, end)
    best = np.array(cands[0][:2])
    best_gap = float(gap(best))
    for c in cands[:6]:
        def obj(z):
            return ((z[0] - x[0]) / sc[0]) ** 2 + ((z[1] - x[1]) / sc[1]) ** 2

        def obj_grad(z):
            return np.array([2 * (z[0] - x[0]) / sc[0] ** 2, 2 * (z[1] - x[1]) / sc[1] ** 2, 0.0])

        def con(z):
            fx, fy, *_ = end_offset(robot, s, *z)
            return eps * eps - fx * fx - fy * fy

        def con_grad(z):
            fx, fy, jth, jw, jt = end_offset(robot, s, *z)
            return -2.0 * np.array([fx * jth[0] + fy * jth[1], fx * jw[0] + fy * jw[1],
                                    fx * jt[0] + fy * jt[1]])

        r = minimize(obj, np.array(c, float), jac=obj_grad, method="SLSQP",
                     constraints=[{"type": "ineq", "fun": con, "jac": con_grad}],
                     bounds=[(lo_t, hi_t), (lo_w, hi_w), (0.0, None)],
                     options={"ftol": tol * tol, "maxiter": 200})
        y = np.asarray(r.x[:2], float)
        # verified membership (the whole flight, not just the time found)
        if catch_distance(robot, y[0], y[1], end=end).distance > eps + 1e-12:
            # pull back towards the candidate until inside
            a, b = np.array(c[:2]), y
            for _ in range(60):
                mid = 0.5 * (a + b)
                if catch_distance(robot, mid[0], mid[1], end=end).distance <= eps:
                    a = mid
                else:
                    b = mid
            y = a
        gy = float(gap(y))
        if gy < best_gap:
            best, best_gap = y, gy
    return best


def check_reachable(
    robot: ClimbingRobot,
    theta0_range: Sequence[float],
    thetadot0_range: Sequence[float],
    *,
    end: int | None = None,
    resolution: int = 300,
) -> CentrePoint | FloatArray:
    """Check that some detach state of the window catches peg B.

    Returns a state of the preimage (a :class:`~robustjump.climbing.centre.CentrePoint`
    when one on the centre curve was found from the grid's local minima, else the best grid
    state).

    Raises
    ------
    UnreachableError
        If no state of the window brings the catching end within the catch radius; the
        message gives the closest approach found.
    """
    g = compute_preimage_grid(robot, theta0_range, thetadot0_range, (resolution, resolution),
                              end=end)
    eps = robot.catch_radius
    flat = np.argsort(g.distance, axis=None)[:32]
    for k in flat:
        i, j = np.unravel_index(k, g.distance.shape)
        cp = solve_centre_point(robot, float(g.theta0[i]), float(g.thetadot0[j]),
                                float(g.catch_time[i, j]), end=end)
        if (cp is not None and g.theta0[0] <= cp.theta0 <= g.theta0[-1]
                and g.thetadot0[0] <= cp.thetadot0 <= g.thetadot0[-1]):
            return cp
    i, j = np.unravel_index(int(flat[0]), g.distance.shape)
    if g.distance[i, j] <= eps:
        return np.array([g.theta0[i], g.thetadot0[j]])
    lo_t, hi_t = interval(theta0_range, "theta0_range")
    lo_w, hi_w = interval(thetadot0_range, "thetadot0_range")
    raise UnreachableError(
        f"peg B at {tuple(robot.peg_offset)} m cannot be reached: no detach state with "
        f"theta0 in [{lo_t:.4g}, {hi_t:.4g}] rad and thetadot0 in [{lo_w:.4g}, {hi_w:.4g}] "
        f"rad/s brings end {robot.catch_end if end is None else end} within catch_radius = "
        f"{eps} m (closest approach {g.distance[i, j]:.4g} m at theta0 = {g.theta0[i]:.4f}, "
        f"thetadot0 = {g.thetadot0[j]:.4f})"
    )


# --------------------------------------------------------------------------- scenario glue
@functools.lru_cache(maxsize=64)
def _nominal_cached(
    robot: ClimbingRobot,
    theta0: float,
    thetadot0: float | str,
    hint: float,
    theta0_range: tuple[float, float],
    thetadot0_range: tuple[float, float],
) -> tuple[float, float]:
    if thetadot0 == "auto":
        try:
            rate = auto_thetadot0(robot, theta0, hint, thetadot0_range)
        except UnreachableError as err:
            raise UnreachableError(f"nominal.thetadot0 = \"auto\": {err}") from None
        return theta0, rate
    rate = float(thetadot0)
    d = float(catch_distance(robot, theta0, rate).distance)
    if d > robot.catch_radius:
        try:
            near = nearest_preimage_state(robot, (theta0, rate), theta0_range, thetadot0_range)
        except UnreachableError:
            near = None
        where = (
            f"the nearest preimage state is (theta0, thetadot0) = ({near[0]:.6f}, "
            f"{near[1]:.6f})" if near is not None else "the window holds no preimage state"
        )
        raise UnreachableError(
            f"nominal state (theta0, thetadot0) = ({theta0}, {rate}) is outside the goal "
            f"preimage: its catch distance is {d:.6f} m > catch_radius = "
            f"{robot.catch_radius} m; {where}"
        )
    return theta0, rate


def nominal_state(scenario: Scenario) -> FloatArray:
    """The nominal detach state of a :class:`~robustjump.climbing.scenario.Scenario` (see there)."""
    if not isinstance(scenario, Scenario):
        raise ConfigError(f"scenario must be a Scenario, got {type(scenario).__name__}")
    nom, win = scenario.nominal, scenario.preimage
    if nom.automatic:
        raise ConfigError(
            'nominal.theta0 = "auto" is the middle of the global window, which this function '
            "does not compute: resolve it first with "
            "robustjump.climbing.autonominal.resolve_nominal(scenario) (the pipeline and the "
            "command line do)"
        )
    # theta is an angle: the nominal state is given in [-pi, pi), like the preimage's period
    theta0 = float(nom.theta0)
    if not -math.pi <= theta0 < math.pi:
        theta0 = (theta0 + math.pi) % (2.0 * math.pi) - math.pi
    th, rate = _nominal_cached(
        ClimbingRobot.from_scenario(scenario), theta0, nom.thetadot0,
        float(nom.thetadot0_hint), tuple(win.theta0_range), tuple(win.thetadot0_range),
    )
    return np.array([th, rate])
