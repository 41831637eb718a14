"""robustjump: maneuvers that stay correct when the moment of a discrete transition is uncertain.

The reference system is the climbing robot: a rigid bar that swings on one peg under a
bounded torque, lets go, flies ballistically and must catch a second peg.  robustjump
synthesises swing trajectories that remain inside the goal preimage (the set of good
detach states) for as long as possible.
"""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError, version

from robustjump.errors import (
    CertificationError,
    ConfigError,
    DependencyError,
    DimensionError,
    InfeasibleError,
    PlanningError,
    RegionError,
    RobustJumpError,
    UnreachableError,
)
from robustjump.robot import ClimbingRobot
from robustjump.scenario import Scenario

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
    "UnreachableError",
    "CertificationError",
    "PlanningError",
    "DependencyError",
]
