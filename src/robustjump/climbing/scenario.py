"""The climbing robot's scenario: its TOML sections and the embedded paper preset.

A :class:`Scenario` is a frozen value object grouping one frozen dataclass per TOML
section.  Every field is checked when the object is built (with the validators of
:mod:`robustjump.core.checks`), and every error names the field as ``section.key``.  Keys
missing from a user file take the paper preset's value; unknown keys are rejected.  The
TOML machinery itself is :mod:`robustjump.config`.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field, fields
from importlib import resources
from typing import Any, ClassVar

import numpy as np

from robustjump.config import SectionedConfig, parse_toml, set_field
from robustjump.core import checks
from robustjump.core.polytope import Polytope
from robustjump.core.robustness import RobustnessSettings
from robustjump.core.validation import ValidationSettings
from robustjump.errors import ConfigError

__all__ = [
    "ARRIVAL_TOLERANCE",
    "RobotParams",
    "JumpParams",
    "NominalParams",
    "StartParams",
    "SynthesisParams",
    "PreimageParams",
    "ValidateParams",
    "PlannerParams",
    "RegionParams",
    "NonConvexParams",
    "GlobalParams",
    "RobustnessParams",
    "Scenario",
]


#: Smallest half-width of the convex subset's box (rad, rad/s): the geometric tolerances of
#: IRIS and of the polytope operations are about 1e-9.
MIN_HALF_WIDTH = 1e-6
#: Arrival tolerance of the swing planner's exact-arrival steering (rad, rad/s), and so the
#: smallest ``planner.goal_tolerance``.
ARRIVAL_TOLERANCE = 1e-6
#: Largest aspect ratio of the seed ellipsoids (their squared axes must stay resolvable).
MAX_STRETCH = 1e4


# --------------------------------------------------------------------------- checks
def _bounded_vector(
    value: Any, name: str, size: int, *, lower: float, strict: bool
) -> tuple[float, ...]:
    """``size`` finite numbers, each ``> lower`` (``strict``) or ``>= lower``."""
    out = checks.vector(value, name, size)
    if any((v <= lower) if strict else (v < lower) for v in out):
        raise ConfigError(f"{name} must be {'>' if strict else '>='} {lower:g}, got {list(out)}")
    return out


def _integer_pair(value: Any, name: str, minimum: int) -> tuple[int, int]:
    """A list of two integers, each ``>= minimum``."""
    if isinstance(value, (str, bytes)) or not hasattr(value, "__len__") or len(value) != 2:
        raise ConfigError(f"{name} must be a list of 2 integers, got {value!r}")
    lo = checks.integer(value[0], f"{name}[0]", minimum)
    hi = checks.integer(value[1], f"{name}[1]", minimum)
    return lo, hi


def _non_empty(value: Any, name: str) -> Any:
    """A non-empty list (not a string)."""
    if isinstance(value, (str, bytes)) or not hasattr(value, "__len__") or len(value) < 1:
        raise ConfigError(f"{name} must be a non-empty list, got {value!r}")
    return value


# --------------------------------------------------------------------------- sections
@dataclass(frozen=True)
class RobotParams:
    """The climbing robot: a massless link of ``length`` between two equal ``mass`` es.

    Attributes
    ----------
    length : float
        Distance between the two end masses, m.
    mass : float
        Mass of each end, kg.
    gravity : float
        Gravitational acceleration, m/s^2.
    torque_limit : float
        Bound on the torque magnitude while attached, N m.
    """

    length: float = 1.0
    mass: float = 1.0
    gravity: float = 1.62
    torque_limit: float = 5.0

    def __post_init__(self) -> None:
        for f in fields(self):
            set_field(self, f.name, checks.positive(getattr(self, f.name), f"robot.{f.name}"))


@dataclass(frozen=True)
class JumpParams:
    """The jump: where peg B is, how close the catching end must come, which end catches.

    Attributes
    ----------
    peg_offset : tuple of float
        Peg B relative to peg A, m.
    catch_radius : float
        The paper's epsilon, m.
    catch_end : int
        2 for the free end, 1 for the end that lets go of peg A.
    """

    peg_offset: tuple[float, float] = (2.0, -2.0)
    catch_radius: float = 0.1
    catch_end: int = 2

    def __post_init__(self) -> None:
        set_field(self, "peg_offset", checks.vector(self.peg_offset, "jump.peg_offset", 2))
        set_field(self, "catch_radius", checks.positive(self.catch_radius, "jump.catch_radius"))
        if math.hypot(*self.peg_offset) <= self.catch_radius:
            raise ConfigError(
                f"jump.peg_offset = {list(self.peg_offset)} puts peg B within "
                f"jump.catch_radius = {self.catch_radius:g} m of peg A: there is no jump"
            )
        try:
            ce = checks.integer(self.catch_end, "jump.catch_end", 1, 2)
        except ConfigError:
            raise ConfigError(f"jump.catch_end must be 1 or 2, got {self.catch_end!r}") from None
        set_field(self, "catch_end", ce)


@dataclass(frozen=True)
class NominalParams:
    """The nominal detach state.

    Attributes
    ----------
    theta0 : float or "auto"
        Detach angle, rad; ``"auto"`` puts the detach command in the middle of the global
        window, the most robust jump anywhere in the preimage (then ``thetadot0`` must be
        ``"auto"`` too; see :func:`robustjump.climbing.autonominal.resolve_nominal`).
    thetadot0 : float or "auto"
        Detach rate, rad/s; ``"auto"`` takes the rate on the epsilon = 0 centre curve
        nearest ``thetadot0_hint`` (see :func:`robustjump.climbing.preimage.nominal_state`).
    thetadot0_hint : float
        Starting guess for ``"auto"``, rad/s.
    """

    theta0: float | str = 1.3
    thetadot0: float | str = "auto"
    thetadot0_hint: float = -3.2

    def __post_init__(self) -> None:
        if isinstance(self.theta0, str):
            if self.theta0 != "auto":
                raise ConfigError(
                    f'nominal.theta0 must be a number or "auto", got {self.theta0!r}'
                )
            if self.thetadot0 != "auto":
                raise ConfigError(
                    'nominal.theta0 = "auto" takes both coordinates from the global window: '
                    f'nominal.thetadot0 must be "auto" too, got {self.thetadot0!r}'
                )
        else:
            set_field(self, "theta0", checks.finite(self.theta0, "nominal.theta0"))
        if isinstance(self.thetadot0, str):
            if self.thetadot0 != "auto":
                raise ConfigError(
                    f'nominal.thetadot0 must be a number or "auto", got {self.thetadot0!r}'
                )
        else:
            set_field(self, "thetadot0", checks.finite(self.thetadot0, "nominal.thetadot0"))
        set_field(
            self, "thetadot0_hint", checks.finite(self.thetadot0_hint, "nominal.thetadot0_hint")
        )

    @property
    def automatic(self) -> bool:
        """Whether the nominal state is the middle of the global window (``theta0 = "auto"``)."""
        return self.theta0 == "auto"


@dataclass(frozen=True)
class StartParams:
    """Start state of the swing, ``(theta, thetadot)``, rad and rad/s."""

    state: tuple[float, float] = (-math.pi / 2, 0.0)

    def __post_init__(self) -> None:
        set_field(self, "state", checks.vector(self.state, "start.state", 2))


@dataclass(frozen=True)
class SynthesisParams:
    """Discretisation of the synthesis.

    Attributes
    ----------
    dt : float
        Control and discretisation step, s.
    max_window : float
        Longest window any synthesis may search, s.
    headroom : float
        Torque headroom h, N m: every plan of ``robustjump reproduce`` (the arbitrary swing,
        the convex, non-convex and global syntheses, the swings to their windows) uses
        ``|u| <= robot.torque_limit - headroom``, so that feedback keeps h.
    margin : float
        State margin mu, m: every window stays where the catch distance is at most
        ``jump.catch_radius - margin`` (a tightened goal preimage).  The plans are then
        measured and validated against the true limit and radius.
    """

    dt: float = 0.01
    max_window: float = 2.0
    headroom: float = 0.0
    margin: float = 0.0

    def __post_init__(self) -> None:
        set_field(self, "dt", checks.positive(self.dt, "synthesis.dt"))
        set_field(self, "max_window", checks.positive(self.max_window, "synthesis.max_window"))
        set_field(self, "headroom", checks.non_negative(self.headroom, "synthesis.headroom"))
        set_field(self, "margin", checks.non_negative(self.margin, "synthesis.margin"))
        if self.max_window < self.dt:
            raise ConfigError(
                f"synthesis.max_window must be at least synthesis.dt = {self.dt}, "
                f"got {self.max_window}"
            )

    @property
    def max_steps(self) -> int:
        """Largest number of steps of length ``dt`` that fits in ``max_window``."""
        return int(math.floor(self.max_window / self.dt + 1e-9))


@dataclass(frozen=True)
class PreimageParams:
    """The window of detach states in which the goal preimage is drawn and searched."""

    theta0_range: tuple[float, float] = (-math.pi, math.pi)
    thetadot0_range: tuple[float, float] = (-12.0, 12.0)

    def __post_init__(self) -> None:
        set_field(self, "theta0_range",
                  checks.interval(self.theta0_range, "preimage.theta0_range"))
        set_field(self, "thetadot0_range",
                  checks.interval(self.thetadot0_range, "preimage.thetadot0_range"))


@dataclass(frozen=True)
class ValidateParams(ValidationSettings):
    """Monte-Carlo validation and closed-loop execution (``robustjump validate``).

    The fields and their checks are those of
    :class:`robustjump.core.validation_settings.ValidationSettings`; the per-state vectors
    (``initial_error``, ``measurement_noise``, ``lqr_q``, ``lqr_qf``) have the climber's two
    entries (theta rad, thetadot rad/s); ``mpc_margin`` is in metres of catch distance.
    """

    state_dim: ClassVar[int | None] = 2


@dataclass(frozen=True)
class PlannerParams:
    """The randomized swing planner (``robustjump plan``, :mod:`robustjump.climbing.planner`).

    Attributes
    ----------
    algorithm : str
        OMPL control planner: ``"RRT"``, ``"KPIECE1"`` or ``"SST"`` (SST only where the
        installed ompl bindings can construct it).
    time_limit : float
        Wall-time budget of the randomized search, s.
    goal_tolerance : tuple of float
        Semi-axes (theta rad, thetadot rad/s) of the goal ellipse around the nominal state
        that ends the search; an exact-arrival steering step then removes the remainder.
        Each is at least :data:`ARRIVAL_TOLERANCE`, the steering's arrival tolerance.
    seed : int
        Seed of OMPL's random generator (same seed, same trajectory).
    thetadot_limit : float
        Bound on ``|thetadot|`` of the planner's state space, rad/s.
    control_steps : tuple of int
        Fewest and most control steps of length ``synthesis.dt`` one sampled torque is held.
    substeps : int
        RK4 steps per ``synthesis.dt`` in the planner's propagator.
    steer_steps : int
        Trailing torques the exact-arrival steering changes first (doubled when needed).
    max_duration : float
        Swing horizon, s: the longest swing considered.  A detach state that no swing of at
        most this long can reach is refused as unreachable (:mod:`robustjump.climbing.reach`),
        and a searched swing longer than this is not used.
    reach_grid : tuple of int
        Cells along theta (one turn) and thetadot (the rate bound's range) of the
        reachability search.
    reach_hold_steps : int
        Steps of ``synthesis.dt`` each torque of the reachability search is held.
    """

    algorithm: str = "RRT"
    time_limit: float = 5.0
    goal_tolerance: tuple[float, float] = (0.05, 0.2)
    seed: int = 0
    thetadot_limit: float = 10.0
    control_steps: tuple[int, int] = (1, 20)
    substeps: int = 2
    steer_steps: int = 40
    max_duration: float = 20.0
    reach_grid: tuple[int, int] = (180, 200)
    reach_hold_steps: int = 5

    def __post_init__(self) -> None:
        put = functools.partial(set_field, self)
        checks.choice(self.algorithm, "planner.algorithm", ("RRT", "KPIECE1", "SST"))
        put("time_limit", checks.positive(self.time_limit, "planner.time_limit"))
        tol = _bounded_vector(self.goal_tolerance, "planner.goal_tolerance", 2, lower=0.0,
                              strict=True)
        if min(tol) < ARRIVAL_TOLERANCE:
            raise ConfigError(
                f"planner.goal_tolerance must be at least {ARRIVAL_TOLERANCE:g} (rad, rad/s), "
                f"the arrival tolerance of the steering that takes over inside the goal "
                f"ellipse: a smaller ellipse asks the random search to land more precisely "
                f"than the answer is verified, got {list(tol)}")
        put("goal_tolerance", tol)
        put("seed", checks.integer(self.seed, "planner.seed", 0, 2**32 - 2))
        put("thetadot_limit", checks.positive(self.thetadot_limit, "planner.thetadot_limit"))
        lo, hi = _integer_pair(self.control_steps, "planner.control_steps", 1)
        if hi < lo:
            raise ConfigError(f"planner.control_steps must have minimum <= maximum, got {[lo, hi]}")
        put("control_steps", (lo, hi))
        put("substeps", checks.integer(self.substeps, "planner.substeps", 1))
        put("steer_steps", checks.integer(self.steer_steps, "planner.steer_steps", 1))
        put("max_duration", checks.positive(self.max_duration, "planner.max_duration"))
        put("reach_grid", _integer_pair(self.reach_grid, "planner.reach_grid", 4))
        put("reach_hold_steps",
            checks.integer(self.reach_hold_steps, "planner.reach_hold_steps", 1))

#: Seed-ellipsoid axes of the convex-subset candidates (see :class:`RegionParams`).
REGION_AXES: tuple[str, ...] = ("preimage", "flow-", "flow0", "flow+")


@dataclass(frozen=True)
class RegionParams:
    """The convex subset of the goal preimage (:mod:`robustjump.core.subset`).

    Attributes
    ----------
    half_widths : tuple of float
        Half-widths (rad, rad/s) of the neighbourhood box about the nominal state in which
        the subset is sought.
    F, g : tuple
        A user's subset ``F x <= g`` in absolute coordinates ``x = (theta0, thetadot0)``
        (rows of two numbers, one ``g`` entry per row); both empty (the default) builds
        the subset automatically.
    grid : tuple of int
        Grid points per axis sampling the preimage's complement in the box.
    obstacle_margin : float
        States whose catch margin is below this (m) are obstacles for IRIS.
    metric_axes : tuple of str
        Long axes of the seed ellipsoids: ``"preimage"`` (principal axis of the preimage
        inside the box), ``"flow-"``, ``"flow0"``, ``"flow+"`` (the swing vector field at
        the nominal state under torque ``-torque_limit``, 0, ``+torque_limit``).
    stretches : tuple of float
        Aspect ratios (>= 1) of the seed ellipsoids along their axis.
    seed_shifts : tuple of float
        Seed centres, as offsets along the preimage's principal axis in units of the box
        half-widths (each in (-1, 1)).
    max_iterations : tuple of int
        IRIS iteration caps tried.
    shrink : float
        Factor (in (0, 1)) by which a candidate that fails certification is scaled about
        the nominal state before it is tried again.
    max_shrinks : int
        Most shrink steps before a candidate is dropped.
    """

    half_widths: tuple[float, float] = (0.6, 1.5)
    F: tuple[tuple[float, float], ...] = ()
    g: tuple[float, ...] = ()
    grid: tuple[int, int] = (121, 151)
    obstacle_margin: float = 0.002
    metric_axes: tuple[str, ...] = REGION_AXES
    stretches: tuple[float, ...] = (3.0, 10.0)
    seed_shifts: tuple[float, ...] = (-0.2, -0.1, 0.0, 0.1, 0.2)
    max_iterations: tuple[int, ...] = (20,)
    shrink: float = 0.95
    max_shrinks: int = 40

    def __post_init__(self) -> None:
        put = functools.partial(set_field, self)
        put("half_widths", _bounded_vector(self.half_widths, "region.half_widths", 2,
                                           lower=0.0, strict=True))
        if min(self.half_widths) < MIN_HALF_WIDTH:
            raise ConfigError(
                f"region.half_widths must be at least {MIN_HALF_WIDTH:g} (rad, rad/s): a "
                f"narrower box is below the geometric tolerances, got {list(self.half_widths)}")
        F, g = self.F, self.g
        for key, val in (("F", F), ("g", g)):
            if isinstance(val, (str, bytes)) or not hasattr(val, "__len__"):
                raise ConfigError(f"region.{key} must be a list, got {val!r}")
        rows = tuple(checks.vector(row, f"region.F[{i}]", 2) for i, row in enumerate(F))
        gv = tuple(checks.finite(v, f"region.g[{i}]") for i, v in enumerate(g))
        if len(rows) != len(gv):
            raise ConfigError(
                f"region.F has {len(rows)} rows but region.g has {len(gv)} entries; give both "
                "(one g entry per row of F) or neither"
            )
        if rows:
            poly = Polytope(np.array(rows, float), np.array(gv, float))
            if poly.is_empty():
                raise ConfigError(f"region.F x <= region.g is empty: no state satisfies all "
                                  f"{len(rows)} rows")
            if not poly.is_bounded():
                raise ConfigError("region.F x <= region.g is unbounded: the subset must be a "
                                  "bounded polygon")
        put("F", rows)
        put("g", gv)
        put("grid", _integer_pair(self.grid, "region.grid", 3))
        put("obstacle_margin", checks.non_negative(self.obstacle_margin, "region.obstacle_margin"))
        axes = _non_empty(self.metric_axes, "region.metric_axes")
        put("metric_axes", tuple(checks.choice(a, "region.metric_axes entries", REGION_AXES)
                                 for a in axes))
        put("stretches", checks.number_list(self.stretches, "region.stretches", lower=1.0))
        if max(self.stretches) > MAX_STRETCH:
            raise ConfigError(
                f"region.stretches must hold numbers <= {MAX_STRETCH:g}: a longer seed "
                f"ellipsoid is below double precision, got {max(self.stretches):g}")
        shifts = checks.number_list(self.seed_shifts, "region.seed_shifts")
        if max(abs(v) for v in shifts) >= 1:
            raise ConfigError(f"region.seed_shifts must lie in (-1, 1), got {list(shifts)}")
        put("seed_shifts", shifts)
        it = _non_empty(self.max_iterations, "region.max_iterations")
        put("max_iterations",
            tuple(checks.integer(v, f"region.max_iterations[{i}]", 1) for i, v in enumerate(it)))
        put("shrink", checks.in_open_interval(self.shrink, "region.shrink", 0.0, 1.0))
        put("max_shrinks", checks.integer(self.max_shrinks, "region.max_shrinks", 0))

@dataclass(frozen=True)
class NonConvexParams:
    """Synthesis over the curved preimage and its grid upper bound (:mod:`robustjump.core.scp`,
    :mod:`robustjump.core.viability`).

    Attributes
    ----------
    scp_max_iter : int
        Sequential-convex-programming iterations per window length.
    margin : float
        Catch-distance tightening (m) of the preimage in the convex subproblems.
    trust_region : float
        Initial trust radius: the fraction of the torque range by which a torque, and of
        10 % of the box half-widths by which a state, may move in one iteration.
    check_resolution : float
        Sampling step (s) of the continuous-time checks of a window.
    grid_resolution : tuple of int
        Cells of the viability grid along theta and thetadot.
    grid_torque_segments : int
        Torque sub-ranges that enclose the one-step image of a grid cell.
    """

    scp_max_iter: int = 30
    margin: float = 0.002
    trust_region: float = 0.25
    check_resolution: float = 1e-4
    grid_resolution: tuple[int, int] = (1200, 1500)
    grid_torque_segments: int = 4

    def __post_init__(self) -> None:
        put = functools.partial(set_field, self)
        put("scp_max_iter", checks.integer(self.scp_max_iter, "nonconvex.scp_max_iter", 1))
        put("margin", checks.non_negative(self.margin, "nonconvex.margin"))
        put("trust_region", checks.positive(self.trust_region, "nonconvex.trust_region"))
        put("check_resolution",
            checks.positive(self.check_resolution, "nonconvex.check_resolution"))
        put("grid_resolution", _integer_pair(self.grid_resolution, "nonconvex.grid_resolution", 2))
        put("grid_torque_segments",
            checks.integer(self.grid_torque_segments, "nonconvex.grid_torque_segments", 1))

@dataclass(frozen=True)
class GlobalParams:
    """The most robust window anywhere in the periodic goal preimage
    (:mod:`robustjump.climbing.anywhere`).

    The grid covers one period of theta and ``|thetadot| <= planner.thetadot_limit``.

    Attributes
    ----------
    resolution : tuple of int
        Cells of the global viability grid along theta (one period) and thetadot.
    torque_segments : int
        Torque sub-ranges that enclose the one-step image of a grid cell.
    starts : int
        Deepest kernel cells from which a trajectory is read off the kernel.
    torque_levels : int
        Candidate torques (evenly spaced over the limits) of the trajectory read-off.
    beam_width : int
        Landing states the read-off keeps per step (1: one greedy path per start cell).
    interior : int
        Instants inside each step at which the grid also requires the image to meet the
        band (0: the control instants only).  The windows are continuous stays, so the
        bound that counts them is the one with interior instants; it is tighter where the
        sampled states could hop over a gap of the band.
    shots : int
        Start states of the shooting read-off (held torques from many states of the deep
        cells), run when the kernel read-off verifies less than 90 % of the bound (0: never).
    direct_starts : int
        Deepest cells from which the window of the bound's length is sought directly when
        the window falls short of 90 % of a bound of at most 20 steps (0: never).
    refine : int
        Times the grid cells are halved to tighten a bound of at most 20 steps when the
        window still falls short of 90 % of it (0: never).
    """

    resolution: tuple[int, int] = (5026, 4000)
    torque_segments: int = 4
    starts: int = 16
    torque_levels: int = 11
    beam_width: int = 64
    interior: int = 1
    shots: int = 2000
    direct_starts: int = 8
    refine: int = 1

    def __post_init__(self) -> None:
        put = functools.partial(set_field, self)
        put("resolution", _integer_pair(self.resolution, "global_mode.resolution", 2))
        put("torque_segments",
            checks.integer(self.torque_segments, "global_mode.torque_segments", 1))
        put("starts", checks.integer(self.starts, "global_mode.starts", 1))
        put("torque_levels", checks.integer(self.torque_levels, "global_mode.torque_levels", 2))
        put("beam_width", checks.integer(self.beam_width, "global_mode.beam_width", 1))
        put("interior", checks.integer(self.interior, "global_mode.interior", 0))
        put("shots", checks.integer(self.shots, "global_mode.shots", 0))
        put("direct_starts", checks.integer(self.direct_starts, "global_mode.direct_starts", 0))
        put("refine", checks.integer(self.refine, "global_mode.refine", 0, 3))


@dataclass(frozen=True)
class RobustnessParams(RobustnessSettings):
    """The choice of torque headroom and catch margin (``robustjump validate --robust``).

    The fields and their checks are those of
    :class:`robustjump.core.robustness.RobustnessSettings`: ``headroom`` in N m (the plan's
    torque stays within ``torque_limit - h``), ``margin`` in m (its window stays where the
    catch distance is at most ``catch_radius - mu``).
    """


_SECTIONS: dict[str, type] = {
    "robot": RobotParams,
    "jump": JumpParams,
    "nominal": NominalParams,
    "start": StartParams,
    "synthesis": SynthesisParams,
    "preimage": PreimageParams,
    "validate": ValidateParams,
    "planner": PlannerParams,
    "region": RegionParams,
    "nonconvex": NonConvexParams,
    "global_mode": GlobalParams,
    "robustness": RobustnessParams,
}


# --------------------------------------------------------------------------- scenario
@dataclass(frozen=True)
class Scenario(SectionedConfig):
    """A complete, validated problem description of the climbing robot's jump.

    Build one with :meth:`paper`, :meth:`~robustjump.config.SectionedConfig.from_toml`,
    :meth:`~robustjump.config.SectionedConfig.from_dict`, or directly from its sections.
    Instances are immutable; use :meth:`~robustjump.config.SectionedConfig.replace` to
    derive variants.  The robot model is
    :meth:`robustjump.climbing.robot.ClimbingRobot.from_scenario`, the nominal detach state
    :func:`robustjump.climbing.preimage.nominal_state`.

    Examples
    --------
    >>> Scenario.paper().replace(robot={"gravity": 1.7}).robot.gravity
    1.7
    """

    SECTIONS: ClassVar[dict[str, type]] = _SECTIONS
    SYSTEM: ClassVar[str | None] = "climbing"

    robot: RobotParams = field(default_factory=RobotParams)
    jump: JumpParams = field(default_factory=JumpParams)
    nominal: NominalParams = field(default_factory=NominalParams)
    start: StartParams = field(default_factory=StartParams)
    synthesis: SynthesisParams = field(default_factory=SynthesisParams)
    preimage: PreimageParams = field(default_factory=PreimageParams)
    validate: ValidateParams = field(default_factory=ValidateParams)
    planner: PlannerParams = field(default_factory=PlannerParams)
    region: RegionParams = field(default_factory=RegionParams)
    nonconvex: NonConvexParams = field(default_factory=NonConvexParams)
    global_mode: GlobalParams = field(default_factory=GlobalParams)
    robustness: RobustnessParams = field(default_factory=RobustnessParams)

    def __post_init__(self) -> None:
        self.check_sections()
        eps = self.jump.catch_radius
        if self.nonconvex.margin >= eps:
            raise ConfigError(
                f"nonconvex.margin = {self.nonconvex.margin:g} m must be smaller than "
                f"jump.catch_radius = {eps:g} m (the margin is kept inside the catch radius)"
            )
        syn, tau = self.synthesis, self.robot.torque_limit
        if syn.headroom >= tau:
            raise ConfigError(
                f"synthesis.headroom = {syn.headroom:g} N m must be smaller than "
                f"robot.torque_limit = {tau:g} N m (the plans keep |u| <= limit - headroom)"
            )
        if syn.margin + self.nonconvex.margin >= eps:
            raise ConfigError(
                f"synthesis.margin + nonconvex.margin = {syn.margin + self.nonconvex.margin:g} m "
                f"must be smaller than jump.catch_radius = {eps:g} m (both are kept inside "
                "the catch radius)"
            )
        if self.region.obstacle_margin >= eps:
            raise ConfigError(
                f"region.obstacle_margin = {self.region.obstacle_margin:g} m must be smaller "
                f"than jump.catch_radius = {eps:g} m (no state has a catch margin above the "
                "catch radius)"
            )

    @classmethod
    def paper(cls) -> Scenario:
        """The embedded scenario of the paper (``robustjump/data/paper.toml``)."""
        text = resources.files("robustjump").joinpath("data/paper.toml").read_text("utf-8")
        return cls.from_dict(parse_toml(text, "paper.toml"))
