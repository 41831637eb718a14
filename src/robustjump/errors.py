"""Exception hierarchy of robustjump.

Every error raised on purpose by the package derives from :class:`RobustJumpError`
and from the builtin exception that matches its meaning, so callers can catch either.
"""

from __future__ import annotations

from typing import Any

__all__ = [
    "RobustJumpError",
    "ConfigError",
    "DimensionError",
    "RegionError",
    "InfeasibleError",
    "EmptyRegionError",
    "UnreachableError",
    "EmptyBandError",
    "CertificationError",
    "PlanningError",
    "UnreachableStateError",
    "DependencyError",
]


class RobustJumpError(Exception):
    """Root of every error raised by robustjump."""


class ConfigError(RobustJumpError, ValueError):
    """A scenario parameter or configuration file is invalid; the message names the field."""


class DimensionError(RobustJumpError, ValueError):
    """An array has the wrong shape; the message names the argument."""


class RegionError(RobustJumpError, ValueError):
    """A polytope is empty, unbounded or otherwise unusable for the requested operation."""


class InfeasibleError(RobustJumpError, RuntimeError):
    """A synthesis problem has no solution.

    Parameters
    ----------
    message : str
        Human-readable reason.
    reason : str
        Short machine-readable reason, e.g. ``"empty_region"``, ``"no_one_step"``,
        ``"input_bounds"``.
    longest_feasible : int or None
        Longest number of steps found feasible (``None`` when not applicable).
    """

    def __init__(
        self, message: str, reason: str = "infeasible", longest_feasible: int | None = None
    ):
        super().__init__(message)
        self.reason = reason
        self.longest_feasible = longest_feasible


class EmptyRegionError(RegionError, InfeasibleError):
    """The synthesis region is empty: both a RegionError and an InfeasibleError.

    ``reason`` is ``"empty_region"`` and ``longest_feasible`` is ``None``.
    """

    def __init__(self, message: str):
        InfeasibleError.__init__(self, message, reason="empty_region", longest_feasible=None)


class UnreachableError(RobustJumpError, ValueError):
    """A target (peg, nominal state) cannot be reached; the message says what is closest."""


class EmptyBandError(UnreachableError, InfeasibleError):
    """No detach state within the rate limit leads to a catch: the peg is out of reach.

    Both an :class:`UnreachableError` (the message starts ``"unreachable: "``) and an
    :class:`InfeasibleError` with ``reason = "empty_band"``.
    """

    def __init__(self, message: str):
        InfeasibleError.__init__(self, message, reason="empty_band", longest_feasible=None)


class CertificationError(RobustJumpError, ValueError):
    """A region could not be certified to lie inside the goal preimage."""


class PlanningError(RobustJumpError, RuntimeError):
    """A planner failed; carries the closest approach it found when available.

    Parameters
    ----------
    message : str
        Human-readable reason.
    closest_state : array_like, optional
        The state closest to the target that the planner reached.
    closest_distance : float, optional
        Its distance to the target.
    """

    def __init__(
        self, message: str, closest_state: Any = None, closest_distance: float | None = None
    ):
        super().__init__(message)
        self.closest_state = closest_state
        self.closest_distance = closest_distance


class UnreachableStateError(UnreachableError, PlanningError):
    """A planner's target state is proven unreachable from its start state.

    Both an :class:`UnreachableError` (the message starts ``"unreachable: "`` and gives the
    proof) and a :class:`PlanningError` (it carries the closest approach found).
    """


class DependencyError(RobustJumpError, ImportError):
    """An optional or required third-party package is missing or broken."""
