"""robustjump: maneuvers that stay correct when the moment of a discrete transition is uncertain.

The reference system is the climbing robot: a rigid bar that swings on one peg under a
bounded torque, lets go, flies ballistically and must catch a second peg.  robustjump
synthesises swing trajectories that remain inside the goal preimage (the set of good
detach states) for as long as possible.
"""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError, version

from robustjump.climbing.robot import ClimbingRobot
from robustjump.climbing.scenario import Scenario
from robustjump.core.planar import RobustEntrySets, robust_entry_sets
from robustjump.core.polytope import Polytope
from robustjump.core.synthesis import (
    SynthesisResult,
    feasible_trajectory,
    min_norm_trajectory,
    most_precise,
    most_robust,
)
from robustjump.core.systems import (
    AffineSystem,
    ContinuousAffineSystem,
    as_affine_system,
    linearize,
)
from robustjump.errors import (
    CertificationError,
    ConfigError,
    DependencyError,
    DimensionError,
    EmptyRegionError,
    InfeasibleError,
    PlanningError,
    RegionError,
    RobustJumpError,
    SolverError,
    UnreachableError,
)

try:
    __version__ = version("robustjump")
except PackageNotFoundError:  # pragma: no cover - running from a source tree
    __version__ = "0.0.0+unknown"

__all__ = [
    "__version__",
    "Scenario",
    "ClimbingRobot",
    "RobustJumpError",
    "ConfigError",
    "DimensionError",
    "RegionError",
    "InfeasibleError",
    "EmptyRegionError",
    "UnreachableError",
    "CertificationError",
    "PlanningError",
    "SolverError",
    "DependencyError",
    "AffineSystem",
    "ContinuousAffineSystem",
    "linearize",
    "as_affine_system",
    "Polytope",
    "SynthesisResult",
    "feasible_trajectory",
    "min_norm_trajectory",
    "most_robust",
    "most_precise",
    "RobustEntrySets",
    "robust_entry_sets",
]
