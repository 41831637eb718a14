"""The result of the grid viability-kernel iteration (:mod:`robustjump.core.viability`)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from robustjump.core.record import Record
from robustjump.errors import ConfigError

__all__ = ["ViabilityResult"]

FloatArray = NDArray[np.float64]


# --------------------------------------------------------------------------- result
@dataclass(frozen=True, eq=False)
class ViabilityResult(Record):
    """The grid upper bound on the longest window.

    Attributes
    ----------
    bound_steps : int
        Largest ``k`` with a non-empty grid kernel ``V_k``: no input-bounded controller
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
        Cells along the two state coordinates.
    cell_size : tuple of float
        Cell widths, in the units of the state coordinates.
    input_segments : int
        Sub-ranges of each input per cell image.
    kernel_sizes : tuple of int
        Number of cells in ``V_0, V_1, ...`` (``V_{bound_steps + 1}`` is the first empty one,
        listed unless capped).
    final_cells : ndarray, shape (n, 2)
        Centres of the cells of the last non-empty kernel (where the longest windows start).
    timing : dict
        Seconds spent in each phase (``v0``, ``images``, ``iteration``, ``total``).
    periodic : tuple of (float or None)
        Period of each state coordinate on the grid (``None``: not periodic).
    cell_index : ndarray, shape (M, 2), int
        Grid indices of the cells of ``V_0`` (not serialised).
    depth : ndarray, shape (M,), int
        For each cell of ``V_0``, the largest ``k`` with the cell in ``V_k`` (not serialised).
    image_columns : int
        Most grid columns one cell's one-step image spans (it sets the memory of the image
        ranges, ``M x image_columns``); 0 when ``V_0`` is empty (not serialised).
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
    input_segments: int
    kernel_sizes: tuple[int, ...]
    final_cells: FloatArray
    timing: dict[str, float] = field(default_factory=dict)
    periodic: tuple[float | None, float | None] = (None, None)
    cell_index: NDArray[np.int64] | None = None
    depth: NDArray[np.int64] | None = None
    image_columns: int = 0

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
        """Centres of the grid cells along the two state coordinates."""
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
            "input_segments": self.input_segments,
            "kernel_sizes": list(self.kernel_sizes),
            "final_cells": self.final_cells.tolist(),
            "timing": dict(self.timing),
            "periodic": list(self.periodic),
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
            input_segments=int(data["input_segments"]),
            kernel_sizes=tuple(int(v) for v in data["kernel_sizes"]),
            final_cells=np.asarray(data["final_cells"], float).reshape(-1, 2),
            timing={str(k): float(v) for k, v in data.get("timing", {}).items()},
            periodic=_periods_from(data.get("periodic")),
        )


def _periods_from(data: Any) -> tuple[float | None, float | None]:
    if data is None:
        return (None, None)
    a, b = (None if v is None else float(v) for v in data)
    return a, b
