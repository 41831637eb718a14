r"""An upper bound on the robust window: grid viability-kernel iteration for a planar system.

The most-robust window of any input-bounded controller is the largest number of control
steps ``K`` for which some initial state ``x_0`` and some inputs ``u_k`` within the bounds
keep the sampled nonlinear states ``x_0, ..., x_K`` inside a target set ``S`` (for
:func:`viability_bound`: the goal preimage within a box).  With the viability kernels

.. math::

   V_0 = S, \qquad V_{k+1} = V_k \cap \operatorname{Pre}(V_k), \qquad
   \operatorname{Pre}(V) = \{x : \exists\, u \in [u_{lo}, u_{hi}],\ \Phi(x, u) \in V\},

(:math:`\Phi` the exact one-step map under an input held for ``dt``), ``V_k`` is the set of
states from which ``k`` more steps can stay in ``S``, and ``K`` is the largest ``k`` with
``V_k`` non-empty.  The grid is two-dimensional: the system must have two states.

Why the grid answer is an upper bound
-------------------------------------
The state box is cut into closed cells and every set is over-approximated by cells:

* ``V_0`` keeps every cell that *may* meet ``S``: a conservative :data:`CellTest`, for the
  goal preimage the system's certified lower bound of the goal margin over the cell
  (:meth:`~robustjump.core.maneuver.Maneuver.margin_lower_bound` ``<= 0``).  Cells that
  cannot pass are excluded first on a coarse grid (the same test, bigger cells).
* ``Pre`` keeps a cell if the over-approximated image of the *whole* cell under *any*
  input in the range touches a cell of ``V_k``.  The image is enclosed in boxes by a
  :class:`StepEnclosure`, which the system certifies: every point of a cell with half
  sizes ``h`` lands within ``growth @ h`` (elementwise) of the image of the cell's centre,
  and every state coordinate of ``Phi`` is monotone in every input, so the image of an
  input sub-box lies in the box spanned by the images of its corners.  (For a Jacobian
  bound ``|df/dx| <= M`` elementwise, the variational equation gives ``growth =
  expm(M dt)``.)  The centre images come from the RK4 step map
  (:func:`robustjump.core.integrate.step`), whose error is covered by the padding ``tol``.

Each over-approximation only adds states, so the grid kernels contain the true ones and
the grid ``K`` is at least the true longest window.  The grid cannot represent a window
that ends between two cells, so the bound converges from above as the cells shrink.  The
bound counts sampled steps; a continuous stay in ``S`` that starts at a control instant
is therefore shorter than ``(K + 1) dt``.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robustjump.core import checks, integrate, limits
from robustjump.core.maneuver import Maneuver, input_bounds
from robustjump.core.viability_result import ViabilityResult
from robustjump.errors import ConfigError, DimensionError

__all__ = [
    "ViabilityResult",
    "CellTest",
    "StepEnclosure",
    "check_box",
    "check_periods",
    "margin_cell_test",
    "box_cell_test",
    "strip_cell_test",
    "viability_kernel",
    "viability_bound",
]

#: Bytes of image ranges per cell of ``V_0`` and per grid column its one-step image spans:
#: the row ranges take ``(cells, columns)`` integers several times over (row_lo, row_hi,
#: f0 and f1 for up to two ranges a column, and temporaries), ten 8-byte integers in all.
IMAGE_RANGE_BYTES = 80.0

FloatArray = NDArray[np.float64]
#: ``test(centres, half) -> bool array``: may the closed cells with these centres (shape
#: (k, 2)) and half sizes (shape (2,)) meet the target set?  Must never answer ``False``
#: for a cell that does meet it.
CellTest = Callable[[FloatArray, FloatArray], NDArray[np.bool_]]


# --------------------------------------------------------------------------- inputs
@dataclass(frozen=True)
class StepEnclosure:
    """A certified enclosure of the one-step image of a cell (see the module notes).

    Attributes
    ----------
    growth : ndarray, shape (n, n)
        Non-negative: ``|Phi(x, u) - Phi(c, u)| <= growth @ |x - c|`` elementwise, for
        every state ``x`` of the box and every input ``u`` in the bounds.
    """

    growth: FloatArray

    def __post_init__(self) -> None:
        g = checks.array(self.growth, "growth")
        if g.ndim != 2 or g.shape[0] != g.shape[1]:
            raise DimensionError(f"growth must be a square matrix, got shape {g.shape}")
        if np.any(g < 0.0):
            raise ConfigError("growth must be non-negative elementwise")
        object.__setattr__(self, "growth", g)


def check_box(box: ArrayLike, n: int = 2, name: str = "box") -> FloatArray:
    """A state box as a float array of shape (2, n): rows lower and upper corner."""
    n = checks.integer(n, "n", 1)
    b = checks.array(box, name, finite=False)
    if b.shape != (2, n):
        raise DimensionError(
            f"{name} must have shape (2, {n}) (rows: lower and upper corner), got {b.shape}"
        )
    if not np.all(np.isfinite(b)):
        raise ConfigError(f"{name} must be finite, got {b.tolist()}")
    if not np.all(b[0] < b[1]):
        raise ConfigError(f"{name} must have lower < upper in every coordinate, got {b.tolist()}")
    return b


def check_periods(periodic: Any, box: FloatArray) -> tuple[float | None, ...]:
    """Periods per state coordinate (``None``: not periodic) for a grid on ``box``.

    Along a periodic coordinate the box must be exactly one period wide (relative
    tolerance ``1e-9``), so that its two faces are the same states.

    Raises
    ------
    ConfigError
        If ``periodic`` does not have one entry per coordinate, a period is not a positive
        finite number or the box width along a periodic coordinate is not its period.
    """
    box = checks.array(box, "box")
    if box.ndim != 2 or box.shape[0] != 2:
        raise DimensionError(f"box must have shape (2, n), got {box.shape}")
    n = box.shape[1]
    if periodic is None:
        return (None,) * n
    if isinstance(periodic, (str, bytes)) or not hasattr(periodic, "__len__") or (
        len(periodic) != n
    ):
        raise ConfigError(
            f"periodic must have one entry per state coordinate ({n}), got {periodic!r}"
        )
    out: list[float | None] = []
    for i, p in enumerate(periodic):
        if p is None:
            out.append(None)
            continue
        period = checks.positive(p, f"periodic[{i}]")
        width = float(box[1, i] - box[0, i])
        if abs(width - period) > 1e-9 * period:
            raise ConfigError(
                f"the box along periodic coordinate {i} must be one period wide: width "
                f"{width:.12g}, period {period:.12g}"
            )
        out.append(period)
    return tuple(out)


# --------------------------------------------------------------------------- cell tests
def margin_cell_test(system: Maneuver) -> CellTest:
    """"May this cell meet the goal preimage?" from the system's certified margin bound.

    A cell is kept unless :meth:`~robustjump.core.maneuver.Maneuver.margin_lower_bound`
    proves the goal margin positive on all of it.
    """

    def test(centres: FloatArray, half: FloatArray) -> NDArray[np.bool_]:
        c = np.asarray(centres, dtype=float)
        h = np.broadcast_to(np.asarray(half, dtype=float), c.shape)
        return np.asarray(system.margin_lower_bound(c, h), dtype=float) <= 0.0

    return test


def box_cell_test(lower: ArrayLike, upper: ArrayLike) -> CellTest:
    """Exact cell test for the box ``{lower <= x <= upper}`` (entries may be infinite).

    A target set with a closed-form longest window, for checking :func:`viability_kernel`.
    """
    lo = checks.array(lower, "lower", finite=False)
    hi = checks.array(upper, "upper", finite=False)
    if np.isnan(lo).any() or np.isnan(hi).any():
        raise ConfigError("lower and upper must not hold NaN")
    checks.broadcast("lower and upper", lo, hi)

    def test(centres: FloatArray, half: FloatArray) -> NDArray[np.bool_]:
        c = np.asarray(centres, dtype=float)
        h = np.asarray(half, dtype=float)
        return np.all((c + h >= lo) & (c - h <= hi), axis=-1)

    return test


def _pair(value: ArrayLike, name: str) -> tuple[float, float]:
    """``[lo, hi]``: two numbers, not NaN (infinite bounds are allowed)."""
    arr = checks.array(value, name, finite=False)
    if arr.shape != (2,) or np.isnan(arr).any():
        raise ConfigError(f"{name} must be two numbers [lo, hi], got shape {arr.shape}")
    return float(arr[0]), float(arr[1])


def strip_cell_test(second_range: ArrayLike, first_range: ArrayLike | None = None) -> CellTest:
    """Exact cell test for the strip ``{lo <= x_2 <= hi}`` (optionally also ``x_1`` bounded).

    :func:`box_cell_test` with infinite bounds on the first coordinate unless given.
    """
    wlo, whi = _pair(second_range, "second_range")
    tlo, thi = (-np.inf, np.inf) if first_range is None else _pair(first_range, "first_range")
    return box_cell_test([tlo, wlo], [thi, whi])


# --------------------------------------------------------------------------- the iteration
def _resolution(resolution: Any) -> tuple[int, int]:
    if isinstance(resolution, (str, bytes)) or not hasattr(resolution, "__len__"):
        raise ConfigError(
            f"resolution must be two integers (cells per coordinate), got {resolution!r}"
        )
    if len(resolution) != 2:
        raise ConfigError(f"resolution must have 2 entries, got {len(resolution)}")
    out = []
    for v in resolution:
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 2:
            raise ConfigError(f"resolution entries must be integers >= 2, got {resolution!r}")
        out.append(int(v))
    return out[0], out[1]


def _initial_kernel(
    test: CellTest, box: FloatArray, n_x: int, n_y: int, coarse: int
) -> NDArray[np.int64]:
    """Grid indices (M, 2) of the cells that may meet the target set, coarse to fine."""
    d_x = (box[1, 0] - box[0, 0]) / n_x
    d_y = (box[1, 1] - box[0, 1]) / n_y
    f = coarse
    c_x, c_y = -(-n_x // f), -(-n_y // f)
    bi, bj = np.meshgrid(np.arange(c_x), np.arange(c_y), indexing="ij")
    # blocks cover f x f fine cells; the last block of a row may be partial (clip to the box)
    lo_x = box[0, 0] + bi * f * d_x
    hi_x = np.minimum(lo_x + f * d_x, box[1, 0])
    lo_y = box[0, 1] + bj * f * d_y
    hi_y = np.minimum(lo_y + f * d_y, box[1, 1])
    # one half size for all blocks (the largest)
    centres = np.stack([0.5 * (lo_x + hi_x).ravel(), 0.5 * (lo_y + hi_y).ravel()], axis=1)
    keep = np.asarray(test(centres, np.array([0.5 * f * d_x, 0.5 * f * d_y])), dtype=bool)
    fine = np.repeat(np.repeat(keep.reshape(c_x, c_y), f, axis=0), f, axis=1)[:n_x, :n_y]
    ii, jj = np.nonzero(fine)
    if ii.size == 0:
        return np.zeros((0, 2), dtype=np.int64)
    cells = np.stack([box[0, 0] + (ii + 0.5) * d_x, box[0, 1] + (jj + 0.5) * d_y], axis=1)
    ok = np.asarray(test(cells, np.array([0.5 * d_x, 0.5 * d_y])), dtype=bool)
    return np.stack([ii[ok], jj[ok]], axis=1).astype(np.int64)


def _image_boxes(
    system: Maneuver, centres: FloatArray, dt: float, segments: int, substeps: int
) -> tuple[FloatArray, FloatArray]:
    """Lower and upper corners of the centre images over every input sub-box, (S, M, 2).

    Each state coordinate of the step map is monotone in each input (the enclosure's
    premise), so over an input sub-box it is extreme at a corner: the minimum and maximum
    over the corners are taken axis by axis.
    """
    lo_u, hi_u = input_bounds(system)
    m = lo_u.size
    axes = [np.linspace(lo_u[i], hi_u[i], segments + 1) for i in range(m)]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, m)
    imgs = np.stack(
        [np.asarray(integrate.step(system, centres, u, dt, substeps)) for u in grid], axis=0
    ).reshape((segments + 1,) * m + centres.shape)
    lo, hi = imgs, imgs
    for ax in range(m):
        first = (slice(None),) * ax + (slice(0, segments),)
        second = (slice(None),) * ax + (slice(1, segments + 1),)
        lo = np.minimum(lo[first], lo[second])
        hi = np.maximum(hi[first], hi[second])
    return lo.reshape((-1,) + centres.shape), hi.reshape((-1,) + centres.shape)


def _wrapped_rows(
    row_lo: NDArray[np.int64], row_hi: NDArray[np.int64], n_y: int
) -> list[tuple[NDArray[np.int64], NDArray[np.int64]]]:
    """Unwrapped row ranges ``[lo, hi]`` as two ranges ``(lo, hi)`` within ``[0, n_y)``.

    A range of ``n_y`` rows or more covers the whole column; otherwise its ends are taken
    modulo ``n_y`` and a range that wraps splits into ``[lo, n_y - 1]`` and ``[0, hi]``.
    Empty ranges (``lo > hi``: no image in the column) stay empty.
    """
    empty = row_hi < row_lo
    full = ~empty & (row_hi - row_lo + 1 >= n_y)
    a = np.mod(np.where(empty, 0, row_lo), n_y)
    b = np.mod(np.where(empty, 0, row_hi), n_y)
    split = ~empty & ~full & (a > b)
    lo1 = np.where(empty, 1, np.where(full, 0, a))
    hi1 = np.where(empty, 0, np.where(full | split, n_y - 1, b))
    lo2 = np.where(split, 0, 1)
    hi2 = np.where(split, b, 0)
    return [(lo1, hi1), (lo2, hi2)]


def _rect_count(
    sat: NDArray[np.int32], i0: NDArray[np.int64], i1: NDArray[np.int64],
    j0: NDArray[np.int64], j1: NDArray[np.int64], wrap_x: bool, wrap_y: bool,
) -> NDArray[np.int64]:
    """Cells of an occupancy grid in the index boxes ``[i0, i1] x [j0, j1]`` (unwrapped).

    ``sat`` is the summed-area table (shape (n_x + 1, n_y + 1)); along a periodic axis a box
    is taken modulo the grid (at most two pieces), along another it is clipped.
    """
    n_x, n_y = sat.shape[0] - 1, sat.shape[1] - 1

    def pieces(a: NDArray[np.int64], b: NDArray[np.int64], n: int, wrap: bool
               ) -> list[tuple[NDArray[np.int64], NDArray[np.int64]]]:
        if not wrap:
            return [(np.clip(a, 0, n), np.clip(b + 1, 0, n))]
        full = b - a + 1 >= n
        am, bm = np.mod(a, n), np.mod(b, n)
        split = ~full & (am > bm)
        first = (np.where(full, 0, am), np.where(full | split, n, bm + 1))
        second = (np.zeros_like(a), np.where(split, bm + 1, 0))
        return [first, second]

    total = np.zeros(np.broadcast(i0, j0).shape, dtype=np.int64)
    for xa, xb in pieces(i0, i1, n_x, wrap_x):
        for ya, yb in pieces(j0, j1, n_y, wrap_y):
            xb_, yb_ = np.maximum(xb, xa), np.maximum(yb, ya)
            total += (sat[xb_, yb_].astype(np.int64) - sat[xa, yb_] - sat[xb_, ya]
                      + sat[xa, ya])
    return total


def viability_kernel(
    system: Maneuver,
    box: ArrayLike,
    dt: float,
    test: CellTest,
    enclosure: StepEnclosure,
    *,
    resolution: tuple[int, int] = (1200, 1500),
    input_segments: int = 4,
    max_steps: int = 200,
    coarse: int = 8,
    substeps: int = 4,
    tol: float = 1e-9,
    periodic: Any = None,
    interior: int = 0,
    size_key: str = "viability grid",
) -> ViabilityResult:
    """Grid viability-kernel iteration in a box (an upper bound; module notes).

    Parameters
    ----------
    system : Maneuver
        A system with two states; its inputs range over their bounds.
    box : array_like, shape (2, 2)
        State box, rows lower and upper corner; states must stay in it.
    dt : float
        Control step, s.
    test : CellTest
        Conservative membership test of the target set (:func:`margin_cell_test`,
        :func:`box_cell_test`, :func:`strip_cell_test`).
    enclosure : StepEnclosure
        The system's certified enclosure of the one-step image of a cell.
    resolution : (int, int)
        Cells along the two coordinates.
    input_segments : int
        Sub-ranges of each input used to enclose the image of a cell (tighter with more).
    max_steps : int
        Stop after this many steps (reported as ``capped``).
    coarse : int
        Block size of the coarse pre-screening of ``V_0``.
    substeps : int
        RK4 steps per ``dt`` for the image centres.
    tol : float
        Padding of every image box, covering the RK4 error.
    periodic : sequence of (float or None), optional
        Period of each state coordinate, ``None`` where it is not periodic (default: none
        is).  Along a periodic coordinate the box must be one period wide; an image that
        leaves it through one face enters through the other (its cell ranges wrap modulo
        the number of cells).
    interior : int
        Instants inside each step (evenly spaced) at which the image of a cell under an
        input sub-box must also meet ``V_0`` (module notes, continuous windows); 0: the
        end of the step only.
    size_key : str
        The input named when the one-step images need more memory than
        :mod:`~robustjump.core.limits` allows (checked before they are stored).

    Returns
    -------
    ViabilityResult

    Raises
    ------
    DimensionError
        If the system does not have two states.
    ConfigError
        If a periodic coordinate's box width is not its period (:func:`check_periods`).
    """
    checks.maneuver(system)
    t_start = time.perf_counter()
    n = int(system.state_dim)
    if n != 2:
        raise DimensionError(
            f"the viability grid is two-dimensional: the system must have 2 states, got {n}"
        )
    box = check_box(box)
    period_x, period_y = check_periods(periodic, box)
    wrap_x, wrap_y = period_x is not None, period_y is not None
    n_x, n_y = _resolution(resolution)
    segments = checks.integer(input_segments, "input_segments", minimum=1)
    max_steps = checks.integer(max_steps, "max_steps", minimum=1)
    limits.require_count("max_steps", max_steps)
    coarse = checks.integer(coarse, "coarse", minimum=1)
    n_interior = checks.integer(interior, "interior", minimum=0)
    dt = checks.step_length(dt)
    growth = enclosure.growth
    if growth.shape != (2, 2):
        raise DimensionError(f"enclosure.growth must have shape (2, 2), got {growth.shape}")
    d_x = (box[1, 0] - box[0, 0]) / n_x
    d_y = (box[1, 1] - box[0, 1]) / n_y
    half = np.array([0.5 * d_x, 0.5 * d_y])

    # ---- V_0
    cells = _initial_kernel(test, box, n_x, n_y, coarse)
    t_v0 = time.perf_counter()
    m = cells.shape[0]
    base_result: dict[str, Any] = dict(
        dt=dt,
        max_steps=max_steps,
        box=box,
        resolution=(n_x, n_y),
        cell_size=(d_x, d_y),
        input_segments=segments,
        periodic=(period_x, period_y),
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
    present = np.zeros(n_x, dtype=bool)
    present[cells[:, 0]] = True
    col_lo = np.full(n_x, np.iinfo(np.int64).max, dtype=np.int64)
    col_hi = np.full(n_x, -1, dtype=np.int64)
    np.minimum.at(col_lo, cells[:, 0], cells[:, 1])
    np.maximum.at(col_hi, cells[:, 0], cells[:, 1])
    col_lo[~present] = 0
    col_hi[~present] = -1
    span = col_hi - col_lo + 1
    col_start = np.concatenate([[0], np.cumsum(span)[:-1]])
    flat_len = int(span.sum())
    flat_of_cell = col_start[cells[:, 0]] + cells[:, 1] - col_lo[cells[:, 0]]

    # ---- image boxes of every cell over every input sub-box
    centres = np.stack(
        [box[0, 0] + (cells[:, 0] + 0.5) * d_x, box[0, 1] + (cells[:, 1] + 0.5) * d_y], axis=1
    )
    lo, hi = _image_boxes(system, centres, dt, segments, substeps)  # (S, M, 2)
    r_x = (growth[0] * half).sum() + tol
    r_y = (growth[1] * half).sum() + tol

    def cell_ranges(lo: FloatArray, hi: FloatArray) -> tuple[NDArray[np.int64], ...]:
        return (
            np.floor((lo[..., 0] - r_x - box[0, 0]) / d_x).astype(np.int64),
            np.floor((hi[..., 0] + r_x - box[0, 0]) / d_x).astype(np.int64),
            np.floor((lo[..., 1] - r_y - box[0, 1]) / d_y).astype(np.int64),
            np.floor((hi[..., 1] + r_y - box[0, 1]) / d_y).astype(np.int64),
        )

    i0, i1, j0, j1 = cell_ranges(lo, hi)
    if n_interior:
        # an input sub-box whose image at an interior instant misses V_0 cannot hold the
        # continuous state in the set: drop it (its end range becomes empty)
        occupied = np.zeros((n_x, n_y), dtype=bool)
        occupied[cells[:, 0], cells[:, 1]] = True
        sat = np.zeros((n_x + 1, n_y + 1), dtype=np.int32)
        sat[1:, 1:] = occupied.cumsum(axis=0, dtype=np.int32).cumsum(axis=1, dtype=np.int32)
        for q in range(1, n_interior + 1):
            lo_q, hi_q = _image_boxes(system, centres, q * dt / (n_interior + 1), segments,
                                      substeps)
            a0, a1, b0, b1 = cell_ranges(lo_q, hi_q)
            meets = _rect_count(sat, a0, a1, b0, b1, wrap_x, wrap_y) > 0
            i1 = np.where(meets, i1, i0 - 1)
    base = i0.min(axis=0)  # (M,)
    n_cols = int((i1.max(axis=0) - base).max()) + 1
    # the row ranges below take (m, n_cols) integers several times over (row_lo, row_hi,
    # f0 and f1 for up to two ranges a column, and the temporaries of _wrapped_rows): a
    # long step or a fine grid makes one image span many columns
    limits.require(f"{size_key} (one step's images span {n_cols} grid columns)",
                   nbytes=float(m) * n_cols * IMAGE_RANGE_BYTES)
    big = np.iinfo(np.int64).max
    row_lo = np.full((m, n_cols), big, dtype=np.int64)
    row_hi = np.full((m, n_cols), -1, dtype=np.int64)
    for s in range(lo.shape[0]):
        for d in range(n_cols):
            col = base + d
            on = (i0[s] <= col) & (col <= i1[s])
            row_lo[:, d] = np.where(on, np.minimum(row_lo[:, d], j0[s]), row_lo[:, d])
            row_hi[:, d] = np.where(on, np.maximum(row_hi[:, d], j1[s]), row_hi[:, d])
    # per column, one row range per cell, or two where a periodic row range wraps
    ranges = _wrapped_rows(row_lo, row_hi, n_y) if wrap_y else [(row_lo, row_hi)]
    n_ranges = len(ranges)
    # clip to the grid and to the column spans of V_0, as flat half-open ranges [f0, f1)
    f0 = np.zeros((m, n_ranges * n_cols), dtype=np.int64)
    f1 = np.zeros((m, n_ranges * n_cols), dtype=np.int64)
    for d in range(n_cols):
        col = base + d
        if wrap_x:
            colc = np.mod(col, n_x)
            inside = np.ones(m, dtype=bool)
        else:
            inside = (col >= 0) & (col < n_x)
            colc = np.clip(col, 0, n_x - 1)
        for r, (r_lo, r_hi) in enumerate(ranges):
            a = np.maximum(r_lo[:, d], col_lo[colc])
            b = np.minimum(r_hi[:, d], col_hi[colc])
            ok = inside & (a <= b) & present[colc]
            q = n_ranges * d + r
            f0[:, q] = np.where(ok, col_start[colc] + a - col_lo[colc], 0)
            f1[:, q] = np.where(ok, col_start[colc] + b - col_lo[colc] + 1, 0)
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
        image_columns=n_cols,
        **base_result,
    )


def viability_bound(
    system: Maneuver,
    box: ArrayLike,
    dt: float,
    enclosure: StepEnclosure,
    *,
    resolution: tuple[int, int] = (1200, 1500),
    input_segments: int = 4,
    max_steps: int = 200,
    tol: float = 1e-9,
    size_key: str = "viability grid",
) -> ViabilityResult:
    """Upper bound on the longest window in the true goal preimage within a box.

    The longest window any controller with inputs in the system's bounds (piecewise
    constant over ``dt``) can keep the nonlinear state in the goal preimage and in the box,
    computed by :func:`viability_kernel` with :func:`margin_cell_test`.  Why the answer is
    an upper bound is explained in the module notes.

    Parameters
    ----------
    system : Maneuver
        A system with two states and a certified
        :meth:`~robustjump.core.maneuver.Maneuver.margin_lower_bound`.
    box : array_like, shape (2, 2)
        State box (rows lower, upper corner).
    dt : float
        Control step, s.
    enclosure : StepEnclosure
        The system's certified one-step enclosure.
    resolution : (int, int)
        Grid cells along the two coordinates.
    input_segments : int
        Sub-ranges of each input per cell image.
    max_steps : int
        Iteration limit.
    tol : float
        Integration padding of the image boxes.
    size_key : str
        As :func:`viability_kernel`.

    Returns
    -------
    ViabilityResult
    """
    return viability_kernel(
        system,
        box,
        dt,
        margin_cell_test(system),
        enclosure,
        resolution=resolution,
        input_segments=input_segments,
        max_steps=max_steps,
        tol=tol,
        size_key=size_key,
    )
