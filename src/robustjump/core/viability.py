r"""An upper bound on the robust window: grid viability-kernel iteration for the planar swing.

The most-robust window of any torque-bounded controller is the largest number of control
steps ``K`` for which some initial state ``x_0`` and some torques ``|u_k| <= tau_max``
keep the sampled nonlinear states ``x_0, ..., x_K`` inside a target set ``S`` (the goal
preimage within the neighbourhood box).  With the viability kernels

.. math::

   V_0 = S, \qquad V_{k+1} = V_k \cap \operatorname{Pre}(V_k), \qquad
   \operatorname{Pre}(V) = \{x : \exists\, |\tau| \le \tau_{max},\ \Phi(x, \tau) \in V\},

(:math:`\Phi` the exact one-step map of the swing under a torque held for ``dt``), ``V_k``
is the set of states from which ``k`` more steps can stay in ``S``, and ``K`` is the largest
``k`` with ``V_k`` non-empty.

Why the grid answer is an upper bound
-------------------------------------
The state box is cut into closed cells and every set is over-approximated by cells:

* ``V_0`` keeps every cell that *may* meet ``S``.  For the goal preimage the test is
  ``d(x_c) <= eps + pad`` at the cell centre ``x_c`` with the exact catch distance ``d``
  and a Lipschitz pad: if some ``y`` in the cell catches the peg at a time ``t*``, then
  ``d(x_c) <= |p(x_c, t*) - peg| <= eps + |p(x_c, t*) - p(y, t*)|`` and, with
  ``|dp/dtheta| <= L/2 (2 + |thetadot| t)`` and ``|dp/dthetadot| <= L t``, the pad is
  ``L/2 (2 + W tbar) h_theta + L tbar h_thetadot`` where ``h`` are the cell half sizes,
  ``W`` the largest ``|thetadot|`` in the cell and ``tbar`` an upper bound (interval
  arithmetic on the centre-of-mass parabola) on the last instant at which the centre of
  mass can still be within ``L/2 + eps`` of the peg, i.e. on any catch time.  The centre's
  distance is minimised over a flight long enough to contain ``t*``: until its centre of
  mass is ``eps + pad`` (not ``eps``) below the catching level, since the centre of mass
  of ``x_c`` is within ``pad`` of that of ``y``.  Cells that cannot pass are excluded
  first on a coarse grid (the same test, bigger cells).
* ``Pre`` keeps a cell if the over-approximated image of the *whole* cell under *any*
  torque in the range touches a cell of ``V_k``.  The image is enclosed in boxes: the
  variational equation ``Y' = A(t) Y`` with ``|A| <= [[0, 1], [g/L, 0]]`` elementwise gives
  ``|DPhi| <= expm([[0, 1], [g/L, 0]] dt)``, so every point of the cell lands within
  ``Z h`` of the image of its centre; and both coordinates of ``Phi(x, tau)`` increase
  with ``tau`` (the torque sensitivity ``z`` obeys ``z_2(t) >= (2t - sinh(sqrt(g/L) t) /
  sqrt(g/L)) / (m L^2) > 0`` while ``sqrt(g/L) t < 2``), so the image of the torque
  sub-range ``[tau_j, tau_{j+1}]`` lies in the box spanned by the images of its ends.
  The centre images come from a fixed-step RK4 whose error (about 1e-13 here) is covered
  by the padding ``tol``.

Each over-approximation only adds states, so the grid kernels contain the true ones and
the grid ``K`` is at least the true longest window.  The grid cannot represent a window
that ends between two cells, so the bound converges from above as the cells shrink.  The
bound counts sampled steps; a continuous stay in ``S`` that starts at a control instant
is therefore shorter than ``(K + 1) dt``.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robustjump.errors import ConfigError, DimensionError

if TYPE_CHECKING:  # pragma: no cover
    from robustjump.climbing.robot import ClimbingRobot
    from robustjump.climbing.scenario import Scenario

__all__ = [
    "ViabilityResult",
    "CellTest",
    "step_map",
    "neighbourhood_box",
    "catch_time_bound",
    "preimage_cell_test",
    "strip_cell_test",
    "viability_kernel",
    "viability_bound",
]

FloatArray = NDArray[np.float64]
#: ``test(theta_c, thetadot_c, h_theta, h_thetadot) -> bool array``: may the closed cell
#: with that centre and those half sizes meet the target set?  Must never answer ``False``
#: for a cell that does meet it.
CellTest = Callable[[FloatArray, FloatArray, float, float], NDArray[np.bool_]]


# --------------------------------------------------------------------------- dynamics
def step_map(
    robot: ClimbingRobot,
    x: ArrayLike,
    tau: ArrayLike,
    dt: float,
    substeps: int = 4,
    jacobian: bool = False,
) -> FloatArray | tuple[FloatArray, FloatArray, FloatArray]:
    r"""One control step of the nonlinear swing (eq. 8) under a held torque, vectorised.

    A fixed-step RK4 with ``substeps`` steps per ``dt`` (local error of order
    ``(dt / substeps)^5``; about 1e-13 for the paper scenario).

    Parameters
    ----------
    robot : ClimbingRobot
        The model.
    x : array_like, shape (..., 2)
        States :math:`(\theta, \dot\theta)`.
    tau : array_like, broadcastable to ``x[..., 0]``
        Torque held over the step, N m.
    dt : float
        Step, s.
    substeps : int
        RK4 steps per ``dt``.
    jacobian : bool
        Also return the exact derivatives of this discrete map (forward-mode
        differentiation of the RK4 stages).

    Returns
    -------
    next : ndarray, shape (..., 2)
    A : ndarray, shape (..., 2, 2)
        ``d next / d x`` (only with ``jacobian=True``).
    B : ndarray, shape (..., 2)
        ``d next / d tau`` (only with ``jacobian=True``).
    """
    x = np.asarray(x, dtype=float)
    if x.shape[-1:] != (2,):
        raise DimensionError(f"x must have last dimension 2, got shape {x.shape}")
    if isinstance(substeps, bool) or int(substeps) != substeps or substeps < 1:
        raise ConfigError(f"substeps must be an integer >= 1, got {substeps!r}")
    dt = float(dt)
    if not math.isfinite(dt) or dt <= 0.0:
        raise ConfigError(f"dt must be a finite number > 0, got {dt}")
    th, om, a = np.broadcast_arrays(x[..., 0], x[..., 1], np.asarray(tau, float) / robot.inertia)
    th = th.astype(float, copy=True)
    om = om.astype(float, copy=True)
    k = robot.gravity / robot.length
    h = dt / int(substeps)
    if not jacobian:
        for _ in range(int(substeps)):
            k1t, k1o = om, a - k * np.cos(th)
            k2t = om + 0.5 * h * k1o
            k2o = a - k * np.cos(th + 0.5 * h * k1t)
            k3t = om + 0.5 * h * k2o
            k3o = a - k * np.cos(th + 0.5 * h * k2t)
            k4t = om + h * k3o
            k4o = a - k * np.cos(th + h * k3t)
            th = th + (h / 6.0) * (k1t + 2.0 * k2t + 2.0 * k3t + k4t)
            om = om + (h / 6.0) * (k1o + 2.0 * k2o + 2.0 * k3o + k4o)
        return np.stack([th, om], axis=-1)

    # tangents along (d theta0, d thetadot0, d tau): trailing axis of size 3
    shape = th.shape + (3,)
    dth = np.zeros(shape)
    dom = np.zeros(shape)
    dth[..., 0] = 1.0
    dom[..., 1] = 1.0
    da = np.zeros(shape)
    da[..., 2] = 1.0 / robot.inertia

    def f(t_, o_, dt_, do_):
        ft = o_
        fo = a - k * np.cos(t_)
        dft = do_
        dfo = da + (k * np.sin(t_))[..., None] * dt_
        return ft, fo, dft, dfo

    for _ in range(int(substeps)):
        k1t, k1o, d1t, d1o = f(th, om, dth, dom)
        k2t, k2o, d2t, d2o = f(
            th + 0.5 * h * k1t, om + 0.5 * h * k1o, dth + 0.5 * h * d1t, dom + 0.5 * h * d1o
        )
        k3t, k3o, d3t, d3o = f(
            th + 0.5 * h * k2t, om + 0.5 * h * k2o, dth + 0.5 * h * d2t, dom + 0.5 * h * d2o
        )
        k4t, k4o, d4t, d4o = f(th + h * k3t, om + h * k3o, dth + h * d3t, dom + h * d3o)
        th = th + (h / 6.0) * (k1t + 2.0 * k2t + 2.0 * k3t + k4t)
        om = om + (h / 6.0) * (k1o + 2.0 * k2o + 2.0 * k3o + k4o)
        dth = dth + (h / 6.0) * (d1t + 2.0 * d2t + 2.0 * d3t + d4t)
        dom = dom + (h / 6.0) * (d1o + 2.0 * d2o + 2.0 * d3o + d4o)
    nxt = np.stack([th, om], axis=-1)
    A = np.stack([dth[..., :2], dom[..., :2]], axis=-2)
    B = np.stack([dth[..., 2], dom[..., 2]], axis=-1)
    return nxt, A, B


# --------------------------------------------------------------------------- boxes
def neighbourhood_box(scenario: Scenario) -> FloatArray:
    """The neighbourhood box of the convex subset: nominal state +- ``region.half_widths``.

    Returns
    -------
    ndarray, shape (2, 2)
        Rows: lower corner, upper corner, each ``(theta, thetadot)``.
    """
    from robustjump.climbing.preimage import nominal_state

    centre = np.asarray(nominal_state(scenario), dtype=float)
    half = np.asarray(scenario.region.half_widths, dtype=float)
    return np.stack([centre - half, centre + half])


def _check_box(box: ArrayLike, name: str = "box") -> FloatArray:
    b = np.asarray(box, dtype=float)
    if b.shape != (2, 2):
        raise DimensionError(
            f"{name} must have shape (2, 2) (rows: lower and upper corner), got {b.shape}"
        )
    if not np.all(np.isfinite(b)):
        raise ConfigError(f"{name} must be finite, got {b.tolist()}")
    if not np.all(b[0] < b[1]):
        raise ConfigError(f"{name} must have lower < upper in both coordinates, got {b.tolist()}")
    return b


# --------------------------------------------------------------------------- cell tests
def _interval_sin_max(lo: FloatArray, hi: FloatArray) -> FloatArray:
    peak = np.floor((hi - 0.5 * np.pi) / (2 * np.pi)) >= np.ceil((lo - 0.5 * np.pi) / (2 * np.pi))
    return np.where(peak, 1.0, np.maximum(np.sin(lo), np.sin(hi)))


def _interval_cos(lo: FloatArray, hi: FloatArray) -> tuple[FloatArray, FloatArray]:
    top = np.floor(hi / (2 * np.pi)) >= np.ceil(lo / (2 * np.pi))
    bottom = np.floor((hi - np.pi) / (2 * np.pi)) >= np.ceil((lo - np.pi) / (2 * np.pi))
    c_lo, c_hi = np.cos(lo), np.cos(hi)
    cmax = np.where(top, 1.0, np.maximum(c_lo, c_hi))
    cmin = np.where(bottom, -1.0, np.minimum(c_lo, c_hi))
    return cmin, cmax


def catch_time_bound(
    robot: ClimbingRobot,
    theta_lo: ArrayLike,
    theta_hi: ArrayLike,
    thetadot_lo: ArrayLike,
    thetadot_hi: ArrayLike,
) -> FloatArray:
    """Upper bound on any catch time of any detach state in a box of states.

    A catch needs the centre of mass within ``L/2 + eps`` of peg B, so its height must be
    at least ``peg_y - L/2 - eps``; the height ``L/2 sin(theta) + L/2 thetadot cos(theta) t
    - g t^2 / 2`` is bounded above by interval arithmetic over the box.

    Returns
    -------
    ndarray
        The bound, s; ``-inf`` where no state of the box can catch at any time.
    """
    tl, th = np.asarray(theta_lo, float), np.asarray(theta_hi, float)
    ol, oh = np.asarray(thetadot_lo, float), np.asarray(thetadot_hi, float)
    half = 0.5 * robot.length
    g = robot.gravity
    a = half * _interval_sin_max(tl, th)
    cmin, cmax = _interval_cos(tl, th)
    b = half * np.maximum.reduce([ol * cmin, ol * cmax, oh * cmin, oh * cmax])
    floor_y = robot.peg_offset[1] - half - robot.catch_radius
    disc = b * b + 2.0 * g * (a - floor_y)
    with np.errstate(invalid="ignore"):
        root = (b + np.sqrt(np.maximum(disc, 0.0))) / g
    return np.where((disc >= 0.0) & (root >= 0.0), root, -np.inf)


def preimage_cell_test(robot: ClimbingRobot, tol: float = 1e-9) -> CellTest:
    """Conservative test "may this cell meet the goal preimage?" (see the module notes).

    Parameters
    ----------
    robot : ClimbingRobot
        The model and the jump.
    tol : float
        Added to the catch radius to cover the error of the catch distance, m.
    """
    from robustjump.climbing.preimage import catch_distance

    L = robot.length

    def test(th: FloatArray, om: FloatArray, h_th: float, h_om: float) -> NDArray[np.bool_]:
        th = np.asarray(th, float)
        om = np.asarray(om, float)
        tbar = catch_time_bound(robot, th - h_th, th + h_th, om - h_om, om + h_om)
        possible = np.isfinite(tbar)
        out = np.zeros(th.shape, dtype=bool)
        if not possible.any():
            return out
        tb = tbar[possible]
        w = np.abs(om[possible]) + h_om
        pad = 0.5 * L * (2.0 + w * tb) * h_th + L * tb * h_om
        # The centre's flight is searched up to the time its centre of mass falls below
        # peg_y - L/2 - (eps + max pad): the centre of mass moves less than the end, so
        # this horizon covers the catch time of every state of the cell.
        wide = dataclasses.replace(robot, catch_radius=robot.catch_radius + float(pad.max()) + tol)
        d = np.asarray(catch_distance(wide, th[possible], om[possible]).distance, float)
        out[possible] = d <= robot.catch_radius + pad + tol
        return out

    return test


def strip_cell_test(thetadot_range: ArrayLike, theta_range: ArrayLike | None = None) -> CellTest:
    """Exact cell test for the strip ``{thetadot_lo <= thetadot <= thetadot_hi}``.

    Optionally also ``theta_lo <= theta <= theta_hi``.  A target set with a closed-form
    longest window, for checking :func:`viability_kernel`.
    """
    wlo, whi = (float(v) for v in thetadot_range)
    tlo, thi = (-np.inf, np.inf) if theta_range is None else (float(v) for v in theta_range)

    def test(th: FloatArray, om: FloatArray, h_th: float, h_om: float) -> NDArray[np.bool_]:
        th = np.asarray(th, float)
        om = np.asarray(om, float)
        return (om + h_om >= wlo) & (om - h_om <= whi) & (th + h_th >= tlo) & (th - h_th <= thi)

    return test


# --------------------------------------------------------------------------- result
@dataclass(frozen=True, eq=False)
class ViabilityResult:
    """The grid upper bound on the longest window.

    Attributes
    ----------
    bound_steps : int
        Largest ``k`` with a non-empty grid kernel ``V_k``: no torque-bounded controller
        keeps more than ``bound_steps + 1`` consecutive sampled states (``bound_steps``
        steps) in the set.  0 when ``V_0`` is empty or no cell survives one step (check
        ``kernel_sizes``).
    bound_s : float
        ``bound_steps * dt``, s.
    dt : float
        Control step, s.
    capped : bool
        The iteration reached ``max_steps`` with a non-empty kernel (then ``bound_steps``
        is ``max_steps`` and not a bound); ``fixed_point`` says whether the kernel had
        stopped shrinking.
    fixed_point : bool
        ``V_{k+1} = V_k`` was reached: the grid admits arbitrarily long windows
        (``bound_steps`` is set to ``max_steps``).
    max_steps : int
        Iteration limit.
    box : ndarray, shape (2, 2)
        The state box (rows lower, upper corner).
    resolution : tuple of int
        Cells along ``theta`` and ``thetadot``.
    cell_size : tuple of float
        Cell widths, rad and rad/s.
    n_torque : int
        Torque sub-ranges per cell image.
    kernel_sizes : tuple of int
        Number of cells in ``V_0, V_1, ...`` (``V_{bound_steps + 1}`` is the first empty one,
        listed unless capped).
    final_cells : ndarray, shape (n, 2)
        Centres of the cells of the last non-empty kernel (where the longest windows start).
    timing : dict
        Seconds spent in each phase (``v0``, ``images``, ``iteration``, ``total``).
    cell_index : ndarray, shape (M, 2), int
        Grid indices of the cells of ``V_0`` (not serialised).
    depth : ndarray, shape (M,), int
        For each cell of ``V_0``, the largest ``k`` with the cell in ``V_k`` (not serialised).
    """

    bound_steps: int
    bound_s: float
    dt: float
    capped: bool
    fixed_point: bool
    max_steps: int
    box: FloatArray
    resolution: tuple[int, int]
    cell_size: tuple[float, float]
    n_torque: int
    kernel_sizes: tuple[int, ...]
    final_cells: FloatArray
    timing: dict[str, float] = field(default_factory=dict)
    cell_index: NDArray[np.int64] | None = None
    depth: NDArray[np.int64] | None = None

    @property
    def continuous_bound_s(self) -> float:
        """Strict upper bound on a continuous stay that starts at a control instant, s."""
        return (self.bound_steps + 1) * self.dt

    def depth_grid(self) -> NDArray[np.int64]:
        """``depth`` on the full grid, shape ``resolution``; -1 outside ``V_0``."""
        if self.cell_index is None or self.depth is None:
            raise ConfigError("depth_grid needs cell_index and depth (not kept by from_dict)")
        out = np.full(self.resolution, -1, dtype=np.int64)
        out[self.cell_index[:, 0], self.cell_index[:, 1]] = self.depth
        return out

    def cell_centres(self) -> tuple[FloatArray, FloatArray]:
        """Centres of the grid cells along ``theta`` and ``thetadot``."""
        n_th, n_om = self.resolution
        d_th, d_om = self.cell_size
        return (
            self.box[0, 0] + (np.arange(n_th) + 0.5) * d_th,
            self.box[0, 1] + (np.arange(n_om) + 0.5) * d_om,
        )

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary (without the per-cell arrays ``cell_index`` and ``depth``)."""
        return {
            "bound_steps": self.bound_steps,
            "bound_s": self.bound_s,
            "continuous_bound_s": self.continuous_bound_s,
            "dt": self.dt,
            "capped": self.capped,
            "fixed_point": self.fixed_point,
            "max_steps": self.max_steps,
            "box": self.box.tolist(),
            "resolution": list(self.resolution),
            "cell_size": list(self.cell_size),
            "n_torque": self.n_torque,
            "kernel_sizes": list(self.kernel_sizes),
            "final_cells": self.final_cells.tolist(),
            "timing": dict(self.timing),
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> ViabilityResult:
        """Inverse of :meth:`to_dict` (per-cell arrays are ``None``)."""
        return cls(
            bound_steps=int(data["bound_steps"]),
            bound_s=float(data["bound_s"]),
            dt=float(data["dt"]),
            capped=bool(data["capped"]),
            fixed_point=bool(data["fixed_point"]),
            max_steps=int(data["max_steps"]),
            box=np.asarray(data["box"], float),
            resolution=(int(data["resolution"][0]), int(data["resolution"][1])),
            cell_size=(float(data["cell_size"][0]), float(data["cell_size"][1])),
            n_torque=int(data["n_torque"]),
            kernel_sizes=tuple(int(v) for v in data["kernel_sizes"]),
            final_cells=np.asarray(data["final_cells"], float).reshape(-1, 2),
            timing={str(k): float(v) for k, v in data.get("timing", {}).items()},
        )


# --------------------------------------------------------------------------- the iteration
def _resolution(resolution: Any) -> tuple[int, int]:
    if isinstance(resolution, (str, bytes)) or not hasattr(resolution, "__len__"):
        raise ConfigError(
            f"resolution must be two integers (n_theta, n_thetadot), got {resolution!r}"
        )
    if len(resolution) != 2:
        raise ConfigError(f"resolution must have 2 entries, got {len(resolution)}")
    out = []
    for v in resolution:
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 2:
            raise ConfigError(f"resolution entries must be integers >= 2, got {resolution!r}")
        out.append(int(v))
    return out[0], out[1]


def _positive_int(value: Any, name: str, minimum: int = 1) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise ConfigError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def _initial_kernel(
    test: CellTest, box: FloatArray, n_th: int, n_om: int, coarse: int
) -> NDArray[np.int64]:
    """Grid indices (M, 2) of the cells that may meet the target set, coarse to fine."""
    d_th = (box[1, 0] - box[0, 0]) / n_th
    d_om = (box[1, 1] - box[0, 1]) / n_om
    f = coarse
    c_th, c_om = -(-n_th // f), -(-n_om // f)
    bi, bj = np.meshgrid(np.arange(c_th), np.arange(c_om), indexing="ij")
    # blocks cover f x f fine cells; the last block of a row may be partial (clip to the box)
    lo_th = box[0, 0] + bi * f * d_th
    hi_th = np.minimum(lo_th + f * d_th, box[1, 0])
    lo_om = box[0, 1] + bj * f * d_om
    hi_om = np.minimum(lo_om + f * d_om, box[1, 1])
    # one half size for all blocks (the largest), so the test sees scalar half sizes
    keep = test(
        0.5 * (lo_th + hi_th).ravel(), 0.5 * (lo_om + hi_om).ravel(), 0.5 * f * d_th, 0.5 * f * d_om
    ).reshape(c_th, c_om)
    fine = np.repeat(np.repeat(keep, f, axis=0), f, axis=1)[:n_th, :n_om]
    ii, jj = np.nonzero(fine)
    if ii.size == 0:
        return np.zeros((0, 2), dtype=np.int64)
    th = box[0, 0] + (ii + 0.5) * d_th
    om = box[0, 1] + (jj + 0.5) * d_om
    ok = np.asarray(test(th, om, 0.5 * d_th, 0.5 * d_om), dtype=bool)
    return np.stack([ii[ok], jj[ok]], axis=1).astype(np.int64)


def viability_kernel(
    robot: ClimbingRobot,
    box: ArrayLike,
    dt: float,
    test: CellTest,
    *,
    resolution: tuple[int, int] = (1200, 1500),
    n_torque: int = 4,
    max_steps: int = 200,
    coarse: int = 8,
    substeps: int = 4,
    tol: float = 1e-9,
) -> ViabilityResult:
    """Grid viability-kernel iteration for the swing in a box (an upper bound; module notes).

    Parameters
    ----------
    robot : ClimbingRobot
        The swing model (eq. 8) and torque limit.
    box : array_like, shape (2, 2)
        State box, rows lower and upper corner ``(theta, thetadot)``; states must stay in it.
    dt : float
        Control step, s.
    test : CellTest
        Conservative membership test of the target set (:func:`preimage_cell_test`,
        :func:`strip_cell_test`).
    resolution : (int, int)
        Cells along ``theta`` and ``thetadot``.
    n_torque : int
        Torque sub-ranges used to enclose the image of a cell (tighter with more).
    max_steps : int
        Stop after this many steps (reported as ``capped``).
    coarse : int
        Block size of the coarse pre-screening of ``V_0``.
    substeps : int
        RK4 steps per ``dt`` for the image centres.
    tol : float
        Padding of every image box, covering the RK4 error.

    Returns
    -------
    ViabilityResult
    """
    t_start = time.perf_counter()
    box = _check_box(box)
    n_th, n_om = _resolution(resolution)
    n_torque = _positive_int(n_torque, "n_torque")
    max_steps = _positive_int(max_steps, "max_steps")
    coarse = _positive_int(coarse, "coarse")
    dt = float(dt)
    if not math.isfinite(dt) or dt <= 0.0:
        raise ConfigError(f"dt must be a finite number > 0, got {dt}")
    k = robot.gravity / robot.length
    rk = math.sqrt(k)
    if rk * dt >= 2.0:
        raise ConfigError(
            f"the torque-monotonicity argument needs sqrt(g/L) * dt < 2, got {rk * dt:.3g}"
        )
    d_th = (box[1, 0] - box[0, 0]) / n_th
    d_om = (box[1, 1] - box[0, 1]) / n_om
    h_th, h_om = 0.5 * d_th, 0.5 * d_om

    # ---- V_0
    cells = _initial_kernel(test, box, n_th, n_om, coarse)
    t_v0 = time.perf_counter()
    m = cells.shape[0]
    base_result = dict(
        dt=dt,
        max_steps=max_steps,
        box=box,
        resolution=(n_th, n_om),
        cell_size=(d_th, d_om),
        n_torque=n_torque,
    )
    if m == 0:
        return ViabilityResult(
            bound_steps=0,
            bound_s=0.0,
            capped=False,
            fixed_point=False,
            kernel_sizes=(0,),
            final_cells=np.zeros((0, 2)),
            timing={"v0": t_v0 - t_start, "images": 0.0, "iteration": 0.0, "total": t_v0 - t_start},
            cell_index=cells,
            depth=np.zeros(0, dtype=np.int64),
            **base_result,
        )

    # ---- column spans of V_0 in a flat array (cells sorted by column, then row)
    order = np.lexsort((cells[:, 1], cells[:, 0]))
    cells = cells[order]
    present = np.zeros(n_th, dtype=bool)
    present[cells[:, 0]] = True
    col_lo = np.full(n_th, np.iinfo(np.int64).max, dtype=np.int64)
    col_hi = np.full(n_th, -1, dtype=np.int64)
    np.minimum.at(col_lo, cells[:, 0], cells[:, 1])
    np.maximum.at(col_hi, cells[:, 0], cells[:, 1])
    col_lo[~present] = 0
    col_hi[~present] = -1
    span = col_hi - col_lo + 1
    col_start = np.concatenate([[0], np.cumsum(span)[:-1]])
    flat_len = int(span.sum())
    flat_of_cell = col_start[cells[:, 0]] + cells[:, 1] - col_lo[cells[:, 0]]

    # ---- image boxes of every cell over every torque sub-range
    centres = np.stack(
        [box[0, 0] + (cells[:, 0] + 0.5) * d_th, box[0, 1] + (cells[:, 1] + 0.5) * d_om], axis=1
    )
    taus = np.linspace(-robot.torque_limit, robot.torque_limit, n_torque + 1)
    imgs = np.stack(
        [step_map(robot, centres, t, dt, substeps=substeps) for t in taus], axis=0
    )  # (n_torque + 1, M, 2)
    c = math.cosh(rk * dt)
    s1 = math.sinh(rk * dt) / rk
    s2 = rk * math.sinh(rk * dt)
    r_th = c * h_th + s1 * h_om + tol
    r_om = s2 * h_th + c * h_om + tol
    lo = np.minimum(imgs[:-1], imgs[1:])  # (n_torque, M, 2)
    hi = np.maximum(imgs[:-1], imgs[1:])
    i0 = np.floor((lo[..., 0] - r_th - box[0, 0]) / d_th).astype(np.int64)
    i1 = np.floor((hi[..., 0] + r_th - box[0, 0]) / d_th).astype(np.int64)
    j0 = np.floor((lo[..., 1] - r_om - box[0, 1]) / d_om).astype(np.int64)
    j1 = np.floor((hi[..., 1] + r_om - box[0, 1]) / d_om).astype(np.int64)
    base = i0.min(axis=0)  # (M,)
    n_cols = int((i1.max(axis=0) - base).max()) + 1
    big = np.iinfo(np.int64).max
    row_lo = np.full((m, n_cols), big, dtype=np.int64)
    row_hi = np.full((m, n_cols), -1, dtype=np.int64)
    for s in range(n_torque):
        for d in range(n_cols):
            col = base + d
            on = (i0[s] <= col) & (col <= i1[s])
            row_lo[:, d] = np.where(on, np.minimum(row_lo[:, d], j0[s]), row_lo[:, d])
            row_hi[:, d] = np.where(on, np.maximum(row_hi[:, d], j1[s]), row_hi[:, d])
    # clip to the grid and to the column spans of V_0, as flat half-open ranges [f0, f1)
    f0 = np.zeros((m, n_cols), dtype=np.int64)
    f1 = np.zeros((m, n_cols), dtype=np.int64)
    for d in range(n_cols):
        col = base + d
        inside = (col >= 0) & (col < n_th)
        colc = np.clip(col, 0, n_th - 1)
        a = np.maximum(row_lo[:, d], col_lo[colc])
        b = np.minimum(row_hi[:, d], col_hi[colc])
        ok = inside & (a <= b) & present[colc]
        f0[:, d] = np.where(ok, col_start[colc] + a - col_lo[colc], 0)
        f1[:, d] = np.where(ok, col_start[colc] + b - col_lo[colc] + 1, 0)
    t_img = time.perf_counter()

    # ---- the iteration V_{k+1} = V_k & Pre(V_k)
    alive = np.zeros(flat_len, dtype=np.int32)
    alive[flat_of_cell] = 1
    depth = np.zeros(m, dtype=np.int64)
    idx = np.arange(m)
    sizes = [m]
    k_steps = 0
    capped = False
    fixed = False
    while True:
        cs = np.concatenate([[0], np.cumsum(alive, dtype=np.int64)])
        keep = ((cs[f1[idx]] - cs[f0[idx]]) > 0).any(axis=1)
        new_idx = idx[keep]
        if new_idx.size == 0:
            sizes.append(0)
            break
        k_steps += 1
        depth[new_idx] = k_steps
        sizes.append(int(new_idx.size))
        if new_idx.size == idx.size:
            # V_{k+1} = V_k: the kernel is invariant and the grid admits any length
            fixed = True
            k_steps = max_steps
            depth[new_idx] = max_steps
        alive[flat_of_cell[idx[~keep]]] = 0
        idx = new_idx
        if fixed or k_steps >= max_steps:
            capped = True
            break
    t_end = time.perf_counter()
    return ViabilityResult(
        bound_steps=k_steps,
        bound_s=k_steps * dt,
        capped=capped,
        fixed_point=fixed,
        kernel_sizes=tuple(sizes),
        final_cells=centres[idx].copy(),
        timing={
            "v0": t_v0 - t_start,
            "images": t_img - t_v0,
            "iteration": t_end - t_img,
            "total": t_end - t_start,
        },
        cell_index=cells,
        depth=depth,
        **base_result,
    )


def viability_bound(
    scenario: Scenario,
    *,
    box: ArrayLike | None = None,
    resolution: tuple[int, int] | None = None,
    n_torque: int | None = None,
    max_steps: int | None = None,
    tol: float = 1e-9,
) -> ViabilityResult:
    """Upper bound on the longest window in the true goal preimage within a box.

    The longest window any controller with ``|tau| <= robot.torque_limit`` (piecewise
    constant over ``synthesis.dt``) can keep the nonlinear state in the goal preimage and in
    the box, computed by :func:`viability_kernel` with :func:`preimage_cell_test`.  Why the
    answer is an upper bound is explained in the module notes.

    Parameters
    ----------
    scenario : Scenario
        Robot, jump and ``synthesis.dt``.
    box : array_like, shape (2, 2), optional
        State box (rows lower, upper corner); default :func:`neighbourhood_box`.
    resolution : (int, int), optional
        Grid cells along ``theta`` and ``thetadot``; default ``nonconvex.grid_resolution``.
    n_torque : int, optional
        Torque sub-ranges per cell image; default ``nonconvex.grid_torque_segments``.
    max_steps : int, optional
        Default ``synthesis.max_steps``.
    tol : float
        Catch-distance and integration padding.

    Returns
    -------
    ViabilityResult
    """
    from robustjump.climbing.robot import ClimbingRobot

    robot = ClimbingRobot.from_scenario(scenario)
    box = neighbourhood_box(scenario) if box is None else _check_box(box)
    nc = scenario.nonconvex
    if resolution is None:
        resolution = tuple(nc.grid_resolution)
    if n_torque is None:
        n_torque = nc.grid_torque_segments
    if max_steps is None:
        max_steps = scenario.synthesis.max_steps
    return viability_kernel(
        robot,
        box,
        scenario.synthesis.dt,
        preimage_cell_test(robot, tol=tol),
        resolution=resolution,
        n_torque=n_torque,
        max_steps=max_steps,
        tol=tol,
    )
