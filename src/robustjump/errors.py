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
    "SolverError",
    "DependencyError",
    "ResourceLimitError",
    "OutputError",
    "EXIT_OK",
    "EXIT_INTERNAL",
    "EXIT_BAD_INPUT",
    "EXIT_NO_ANSWER",
    "EXIT_INTERRUPTED",
    "exit_status",
    "shorten",
    "data_error",
]

#: Exit status of a command that succeeded.
EXIT_OK = 0
#: Exit status of an internal error (a bug, or a failure of the environment).
EXIT_INTERNAL = 1
#: Exit status of bad input: arguments, configuration, input files, output folder.
EXIT_BAD_INPUT = 2
#: Exit status of a valid question with no answer (unreachable, infeasible, no plan found).
EXIT_NO_ANSWER = 3
#: Exit status of a run stopped by Ctrl-C (SIGINT).
EXIT_INTERRUPTED = 130

#: Longest quotation of a value in an error message, characters.
QUOTE_LIMIT = 80


def shorten(text: str, limit: int = QUOTE_LIMIT) -> str:
    """``text`` on one line and at most ``limit`` characters (an ellipsis marks a cut)."""
    one = " ".join(str(text).split())
    if len(one) <= limit:
        return one
    keep = max(limit - 1, 1)
    return one[:keep] + "\u2026"


class RobustJumpError(Exception):
    """Root of every error raised by robustjump."""


class ConfigError(RobustJumpError, ValueError):
    """A scenario parameter or configuration file is invalid; the message names the field."""


def data_error(context: str, err: BaseException, limit: int | None = 200) -> ConfigError:
    """The ConfigError ``"{context}: {why}"`` for ``err``, met while reading bad data (a
    ``KeyError`` reads "missing key 'k'"); ``why`` is :func:`shorten` to ``limit``
    characters (``None``: as it is).  Raise it ``from err``."""
    why = f"missing key {err}" if isinstance(err, KeyError) else str(err)
    return ConfigError(f"{context}: {why if limit is None else shorten(why, limit)}")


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


class SolverError(RobustJumpError, RuntimeError):
    """A numerical solver (HiGHS, DAQP, the DOP853 integrator) could not decide a well-posed
    problem.

    The question is valid but got no answer: the solver stopped on a limit or on numerical
    trouble, without a solution and without a proof of infeasibility. It is not an
    :class:`InfeasibleError`, so no caller takes it for a proof that no solution exists.

    Parameters
    ----------
    message : str
        Human-readable reason, naming the problem and the solver's status.
    solver : str
        The solver that failed (``"highs"``, ``"daqp"``, ``"dop853"``).
    status : str
        The solver's own status text.
    """

    def __init__(self, message: str, solver: str = "", status: str = ""):
        super().__init__(message)
        self.solver = solver
        self.status = status


class DependencyError(RobustJumpError, ImportError):
    """An optional or required third-party package is missing or broken."""


class ResourceLimitError(ConfigError):
    """An input asks for more memory or time than the limit allows.

    The message names the key, the estimate and the limit, and how to raise the limit.

    Parameters
    ----------
    message : str
        Human-readable reason.
    key : str
        The input at fault (``"preimage --resolution"``, ``"nonconvex.check_resolution"``).
    estimate : float
        Estimated need, in the unit of ``limit``.
    limit : float
        The limit in force.
    """

    def __init__(self, message: str, key: str = "", estimate: float = 0.0,
                 limit: float = 0.0):
        super().__init__(message)
        self.key = key
        self.estimate = estimate
        self.limit = limit


class OutputError(ConfigError, OSError):
    """An output folder cannot be used (a file, read-only, locked) or could not be written."""


def exit_status(err: BaseException) -> int:
    """The CLI exit status of an exception.

    :data:`EXIT_BAD_INPUT` (2) for bad input (:class:`ConfigError`, :class:`DimensionError`,
    :class:`OutputError`, :class:`ResourceLimitError`); :data:`EXIT_NO_ANSWER` (3) for a
    valid question without an answer (:class:`UnreachableError`,
    :class:`InfeasibleError`, :class:`PlanningError`, :class:`CertificationError`,
    :class:`RegionError`, :class:`SolverError`); :data:`EXIT_INTERRUPTED` (130) for
    :class:`KeyboardInterrupt`; :data:`EXIT_INTERNAL` (1) for anything else.  An error
    that wraps a cause (a failed pipeline step) takes the status of its cause.
    """
    if isinstance(err, KeyboardInterrupt):
        return EXIT_INTERRUPTED
    cause = getattr(err, "cause", None)
    if isinstance(err, RobustJumpError) and isinstance(cause, BaseException) and cause is not err:
        return exit_status(cause)
    if isinstance(err, (UnreachableError, InfeasibleError, PlanningError, CertificationError,
                        RegionError, SolverError)):
        return EXIT_NO_ANSWER
    if isinstance(err, (ConfigError, DimensionError)):
        return EXIT_BAD_INPUT
    return EXIT_INTERNAL
