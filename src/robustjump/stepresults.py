"""What each step of the pipeline returns: typed, serialisable step results.

:func:`robustjump.pipeline.run_pipeline` fills a
:class:`~robustjump.pipeline.PipelineResult` with these; each has ``to_dict`` / ``from_dict``
(and ``save`` / ``load``), and those that appear in ``summary.json`` say how
(``summary_entry``, and for the global mode ``bound_entry``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from robustjump.climbing import planner
from robustjump.climbing.anywhere import GlobalWindow
from robustjump.climbing.preimage import PreimageGrid
from robustjump.core.planar import RobustEntrySets
from robustjump.core.polytope import Polytope
from robustjump.core.record import Record
from robustjump.core.scp import NonConvexResult
from robustjump.core.subset import ConvexSubsetResult
from robustjump.core.synthesis import SynthesisResult
from robustjump.core.systems import AffineSystem, ContinuousAffineSystem
from robustjump.core.viability import ViabilityResult
from robustjump.measure import rounded
from robustjump.views import JumpFrames, SwingView

__all__ = [
    "ConvexSubsetStep",
    "FigureViews",
    "GlobalStep",
    "NonConvexStep",
    "PreimageStep",
    "RobustWindowStep",
    "StepFailure",
    "TradeoffStep",
]


@dataclass(frozen=True)
class StepFailure(Record):
    """An optional part of a step that failed; the run went on without it.

    Attributes
    ----------
    step : str
        The step (one of :data:`~robustjump.pipeline.STEPS`).
    part : str
        What failed within it.
    error : str
        The exception's class name.
    message : str
        The exception's message.
    """

    step: str
    part: str
    error: str
    message: str

    @classmethod
    def from_error(cls, step: str, part: str, err: BaseException) -> StepFailure:
        """The failure of ``part`` of ``step`` with exception ``err``."""
        return cls(step=step, part=part, error=type(err).__name__, message=str(err))

    def to_dict(self) -> dict[str, str]:
        """JSON-ready dict of every field."""
        return {"step": self.step, "part": self.part, "error": self.error,
                "message": self.message}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> StepFailure:
        """Inverse of :meth:`to_dict`."""
        return cls(str(data["step"]), str(data["part"]), str(data["error"]),
                   str(data["message"]))

    def __str__(self) -> str:
        return f"{self.part} ({self.step}) failed: {self.error}: {self.message}"


@dataclass(frozen=True, eq=False)
class PreimageStep(Record):
    """The goal preimage over the scenario's window (Fig. 3)."""

    grid: PreimageGrid
    resolution: int

    def summary_entry(self) -> dict[str, Any]:
        """The ``preimage`` entry of ``summary.json``."""
        return {"resolution": [self.resolution, self.resolution],
                "fraction_inside": rounded(float(np.mean(self.grid.inside)), 8)}

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict: the grid and the resolution."""
        return {"grid": self.grid.to_dict(), "resolution": self.resolution}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> PreimageStep:
        """Inverse of :meth:`to_dict`."""
        return cls(PreimageGrid.from_dict(data["grid"]), int(data["resolution"]))


@dataclass(frozen=True, eq=False)
class ConvexSubsetStep(Record):
    """The certified convex subset and the linear models about the nominal state."""

    subset: ConvexSubsetResult
    csys: ContinuousAffineSystem
    dsys: AffineSystem

    @property
    def polytope(self) -> Polytope:
        """The subset's polytope."""
        return self.subset.polytope

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict: the subset and both linear models."""
        return {"subset": self.subset.to_dict(), "csys": self.csys.to_dict(),
                "dsys": self.dsys.to_dict()}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> ConvexSubsetStep:
        """Inverse of :meth:`to_dict`."""
        return cls(ConvexSubsetResult.from_dict(data["subset"]),
                   ContinuousAffineSystem.from_dict(data["csys"]),
                   AffineSystem.from_dict(data["dsys"]))

    def summary_entry(self) -> dict[str, Any]:
        """The ``convex_subset`` entry of ``summary.json``."""
        poly = self.subset.polytope
        return {
            "F": np.asarray(poly.F).tolist(),
            "g": np.asarray(poly.g).tolist(),
            "area": rounded(float(poly.area()), 10),
            "certified_margin": rounded(float(self.subset.certificate.margin), 10),
        }


@dataclass(frozen=True, eq=False)
class RobustWindowStep(Record):
    """The most-robust window in the convex subset and its exact planar entry sets.

    Attributes
    ----------
    most_robust : SynthesisResult
    entry_sets : RobustEntrySets or None
        ``None`` when their computation failed (then ``entry_failure`` says why).
    entry_failure : StepFailure or None
    """

    most_robust: SynthesisResult
    entry_sets: RobustEntrySets | None
    entry_failure: StepFailure | None = None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict of the three parts."""
        return {
            "most_robust": self.most_robust.to_dict(),
            "entry_sets": None if self.entry_sets is None else self.entry_sets.to_dict(),
            "entry_failure": None if self.entry_failure is None else self.entry_failure.to_dict(),
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> RobustWindowStep:
        """Inverse of :meth:`to_dict`."""
        sets, failure = data.get("entry_sets"), data.get("entry_failure")
        return cls(SynthesisResult.from_dict(data["most_robust"]),
                   None if sets is None else RobustEntrySets.from_dict(sets),
                   None if failure is None else StepFailure.from_dict(failure))


@dataclass(frozen=True)
class TradeoffStep(Record):
    """Minimum input norm and minimum gamma against the required window (Fig. 9)."""

    window: tuple[float, ...]
    min_input_norm: tuple[float, ...]
    min_gamma: tuple[float, ...]

    def to_dict(self) -> dict[str, list[float]]:
        """The ``tradeoff`` entry of ``summary.json``."""
        return {"window": list(self.window), "min_input_norm": list(self.min_input_norm),
                "min_gamma": list(self.min_gamma)}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> TradeoffStep:
        """Inverse of :meth:`to_dict`."""
        return cls(tuple(map(float, data["window"])), tuple(map(float, data["min_input_norm"])),
                   tuple(map(float, data["min_gamma"])))


@dataclass(frozen=True, eq=False)
class NonConvexStep(Record):
    """The non-convex most-robust window and the grid bound on any window (Fig. 11)."""

    result: NonConvexResult
    viability: ViabilityResult

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict: the synthesis result and the viability bound."""
        return {"result": self.result.to_dict(), "viability": self.viability.to_dict()}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> NonConvexStep:
        """Inverse of :meth:`to_dict`."""
        return cls(NonConvexResult.from_dict(data["result"]),
                   ViabilityResult.from_dict(data["viability"]))

    def summary_entry(self) -> dict[str, Any]:
        """The ``non_convex`` entry of ``summary.json``."""
        nc, vb = self.result, self.viability
        return {
            "window_steps": int(nc.window_steps),
            "viability_bound_steps": int(vb.bound_steps),
            "viability_bound_s": rounded(vb.bound_s, 10),
            "viability_resolution": list(vb.resolution),
            # both windows counted at the control instants and inside the same box
            "achieved_over_bound": rounded(nc.window_steps / vb.bound_steps, 6)
            if vb.bound_steps > 0 else None,
        }


@dataclass(frozen=True, eq=False)
class GlobalStep(Record):
    """The most robust jump anywhere in the periodic preimage, and the swing that reaches it.

    Attributes
    ----------
    window : GlobalWindow
        The global grid bound, the kernel's trajectory and the SCP window
        (:func:`robustjump.climbing.anywhere.global_window`).
    swing : PlanResult
        The planned swing from the start state to the window's first state.
    """

    window: GlobalWindow
    swing: planner.PlanResult

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict: the global window and the swing."""
        return {"window": self.window.to_dict(), "swing": self.swing.to_dict()}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> GlobalStep:
        """Inverse of :meth:`to_dict`."""
        return cls(GlobalWindow.from_dict(data["window"]),
                   planner.PlanResult.from_dict(data["swing"]))

    def bound_entry(self) -> dict[str, Any]:
        """The ``global_bound`` entry of ``summary.json``."""
        b = self.window.bound_summary()
        out = dict(b, steps=int(b["steps"]), seconds=rounded(b["seconds"], 10),
                   where=[rounded(float(v), 6) for v in b["where"]])
        skipped = self.window.skipped_refinement
        if skipped is not None:  # a refinement over the memory limit was not computed
            out["refinement_skipped"] = skipped
        return out

    def summary_entry(self) -> dict[str, Any]:
        """The ``global`` entry of ``summary.json``."""
        res, vb = self.window.window, self.window.bound
        return {
            "window_steps": int(res.window_steps),
            "window_start": [rounded(float(v), 10) for v in res.x0],
            "kernel_verified_steps": int(self.window.path.verified_steps),
            "achieved_over_bound": rounded(res.window_steps / vb.bound_steps, 6)
            if vb.bound_steps > 0 else None,
            "swing_planner_arrival_error": rounded(float(self.swing.arrival_error), 12),
        }


@dataclass(frozen=True, eq=False)
class FigureViews(Record):
    """What the figures and the animation draw beyond the step results.

    Attributes
    ----------
    zoom : PreimageGrid
        The preimage over the neighbourhood box (Figs. 5 and 8).
    swing : SwingView
        The planned swing near the nominal state (Fig. 4).
    scaled_subset : Polytope
        The convex subset scaled by the most-precise gamma about the nominal state (Fig. 8).
    non_convex : PreimageGrid or None
        The preimage over the non-convex synthesis's box (Fig. 11).
    global_zoom : PreimageGrid or None
        The preimage over a box around the global window (Fig. 12).
    jump : JumpFrames
        The animation of the full most-robust plan, detached at the middle of its window.
    global_zoom : PreimageGrid or None
        The preimage over a box around the global window (Fig. 12).
    centre_curve : tuple of ndarray
        The epsilon = 0 centre curve over the ``[preimage]`` window, polylines of shape
        (k, 2) (Fig. 3 and the animation).
    """

    zoom: PreimageGrid
    swing: SwingView
    scaled_subset: Polytope
    non_convex: PreimageGrid | None
    jump: JumpFrames
    global_zoom: PreimageGrid | None = None
    centre_curve: tuple[NDArray[np.float64], ...] = ()

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict of the seven views."""
        return {"zoom": self.zoom.to_dict(), "swing": self.swing.to_dict(),
                "scaled_subset": self.scaled_subset.to_dict(),
                "non_convex": None if self.non_convex is None else self.non_convex.to_dict(),
                "jump": self.jump.to_dict(),
                "global_zoom": None if self.global_zoom is None
                else self.global_zoom.to_dict(),
                "centre_curve": [c.tolist() for c in self.centre_curve]}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> FigureViews:
        """Inverse of :meth:`to_dict`."""
        nc, gz = data.get("non_convex"), data.get("global_zoom")
        return cls(PreimageGrid.from_dict(data["zoom"]), SwingView.from_dict(data["swing"]),
                   Polytope.from_dict(data["scaled_subset"]),
                   None if nc is None else PreimageGrid.from_dict(nc),
                   JumpFrames.from_dict(data["jump"]),
                   None if gz is None else PreimageGrid.from_dict(gz),
                   tuple(np.asarray(c, dtype=float).reshape(-1, 2)
                         for c in data.get("centre_curve", ())))


