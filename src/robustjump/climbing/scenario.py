"""Validated scenario parameters, the embedded paper preset and TOML input/output.

A :class:`Scenario` is a frozen value object grouping one frozen dataclass per TOML
section.  Every field is checked when the object is built, and every error names the
field as ``section.key``.  Keys missing from a user file take the paper preset's value;
unknown keys are rejected.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from dataclasses import dataclass, field, fields
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from robustjump.errors import ConfigError

__all__ = [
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
    "Scenario",
]


# --------------------------------------------------------------------------- checks
def _finite_float(value: Any, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise ConfigError(f"{name} must be a number, got {type(value).__name__} {value!r}")
    out = float(value)
    if not math.isfinite(out):
        raise ConfigError(f"{name} must be finite, got {out}")
    return out


def _positive(value: Any, name: str) -> float:
    out = _finite_float(value, name)
    if out <= 0.0:
        raise ConfigError(f"{name} must be > 0, got {out}")
    return out


def _vector(value: Any, name: str, size: int) -> tuple[float, ...]:
    if isinstance(value, (str, bytes)) or not hasattr(value, "__len__"):
        raise ConfigError(f"{name} must be a list of {size} numbers, got {value!r}")
    if len(value) != size:
        raise ConfigError(f"{name} must have {size} entries, got {len(value)}")
    return tuple(_finite_float(v, f"{name}[{i}]") for i, v in enumerate(value))


def _range(value: Any, name: str) -> tuple[float, float]:
    lo, hi = _vector(value, name, 2)
    if not lo < hi:
        raise ConfigError(f"{name} must have minimum < maximum, got [{lo}, {hi}]")
    return lo, hi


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
            object.__setattr__(self, f.name, _positive(getattr(self, f.name), f"robot.{f.name}"))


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
        object.__setattr__(self, "peg_offset", _vector(self.peg_offset, "jump.peg_offset", 2))
        object.__setattr__(
            self, "catch_radius", _positive(self.catch_radius, "jump.catch_radius")
        )
        ce = self.catch_end
        if isinstance(ce, bool) or not isinstance(ce, (int, np.integer)) or ce not in (1, 2):
            raise ConfigError(f"jump.catch_end must be 1 or 2, got {ce!r}")
        object.__setattr__(self, "catch_end", int(ce))


@dataclass(frozen=True)
class NominalParams:
    """The nominal detach state.

    Attributes
    ----------
    theta0 : float
        Detach angle, rad.
    thetadot0 : float or "auto"
        Detach rate, rad/s; ``"auto"`` takes the rate on the epsilon = 0 centre curve
        nearest ``thetadot0_hint`` (see :meth:`Scenario.nominal_state`).
    thetadot0_hint : float
        Starting guess for ``"auto"``, rad/s.
    """

    theta0: float = 1.3
    thetadot0: float | str = "auto"
    thetadot0_hint: float = -3.2

    def __post_init__(self) -> None:
        object.__setattr__(self, "theta0", _finite_float(self.theta0, "nominal.theta0"))
        if isinstance(self.thetadot0, str):
            if self.thetadot0 != "auto":
                raise ConfigError(
                    f'nominal.thetadot0 must be a number or "auto", got {self.thetadot0!r}'
                )
        else:
            object.__setattr__(
                self, "thetadot0", _finite_float(self.thetadot0, "nominal.thetadot0")
            )
        object.__setattr__(
            self, "thetadot0_hint", _finite_float(self.thetadot0_hint, "nominal.thetadot0_hint")
        )


@dataclass(frozen=True)
class StartParams:
    """Start state of the swing, ``(theta, thetadot)``, rad and rad/s."""

    state: tuple[float, float] = (-math.pi / 2, 0.0)

    def __post_init__(self) -> None:
        object.__setattr__(self, "state", _vector(self.state, "start.state", 2))


@dataclass(frozen=True)
class SynthesisParams:
    """Discretisation of the synthesis.

    Attributes
    ----------
    dt : float
        Control and discretisation step, s.
    max_window : float
        Longest window any synthesis may search, s.
    """

    dt: float = 0.01
    max_window: float = 2.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "dt", _positive(self.dt, "synthesis.dt"))
        object.__setattr__(self, "max_window", _positive(self.max_window, "synthesis.max_window"))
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
        object.__setattr__(self, "theta0_range", _range(self.theta0_range, "preimage.theta0_range"))
        object.__setattr__(
            self, "thetadot0_range", _range(self.thetadot0_range, "preimage.thetadot0_range")
        )


def _count(value: Any, name: str, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise ConfigError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def _list(value: Any, name: str, positive: bool) -> tuple[float, ...]:
    if isinstance(value, (str, bytes)) or not hasattr(value, "__len__") or len(value) < 1:
        raise ConfigError(f"{name} must be a non-empty list of numbers, got {value!r}")
    out = tuple(_finite_float(v, f"{name}[{i}]") for i, v in enumerate(value))
    bad = [v for v in out if (v <= 0 if positive else v < 0)]
    if bad:
        raise ConfigError(f"{name} must hold numbers {'> 0' if positive else '>= 0'}, got {bad[0]}")
    return out


@dataclass(frozen=True)
class ValidateParams:
    """Monte-Carlo validation and closed-loop execution (``robustjump validate``).

    Attributes
    ----------
    samples, seed : int
        Monte-Carlo samples per point; root seed.
    jitter : tuple of float
        Half-widths J, s, of the uniform detach-time error about the window's middle.
    controller_rates : tuple of float
        Rates f, Hz, of a digital controller that commands the detach (+-1/(2f)).
    torque_noise : float
        Std of the white torque noise per control step, N m (noisy curves).
    torque_noise_levels : tuple of float
        Torque-noise stds of the torque-noise sweep, N m.
    initial_error, measurement_noise : tuple of float
        Stds (theta rad, thetadot rad/s) of the start-state error and of the state the
        closed-loop controller measures at each step.
    measurement_noise_scales : tuple of float
        Multipliers of ``measurement_noise`` in the measurement-noise sweep.
    noise_jitter : float
        Detach jitter J of the two noise sweeps, s.
    lqr_q, lqr_r, lqr_qf : float
        Time-varying LQR weights: state (theta, thetadot), torque, terminal state.
    substeps : int
        Runge-Kutta steps per control step.
    confidence : float
        Level of the confidence intervals.
    ci_method : str
        ``"wilson"`` or ``"clopper-pearson"``.
    """

    samples: int = 10000
    seed: int = 0
    jitter: tuple[float, ...] = (*(round(0.0025 * i, 10) for i in range(8)),
                                 *(round(0.01 * i, 10) for i in range(2, 21)))
    controller_rates: tuple[float, ...] = (5.0, 10.0, 20.0, 50.0)
    torque_noise: float = 0.2
    torque_noise_levels: tuple[float, ...] = (0.0, 0.1, 0.2, 0.5, 1.0)
    initial_error: tuple[float, float] = (0.005, 0.02)
    measurement_noise: tuple[float, float] = (0.002, 0.01)
    measurement_noise_scales: tuple[float, ...] = (0.0, 1.0, 2.0, 5.0, 10.0)
    noise_jitter: float = 0.05
    lqr_q: tuple[float, float] = (2500.0, 100.0)
    lqr_r: float = 1.0
    lqr_qf: tuple[float, float] = (2500.0, 100.0)
    substeps: int = 1
    confidence: float = 0.95
    ci_method: str = "wilson"

    def __post_init__(self) -> None:
        def put(key: str, value: Any) -> None:
            object.__setattr__(self, key, value)

        put("samples", _count(self.samples, "validate.samples", 1))
        put("seed", _count(self.seed, "validate.seed", 0))
        put("substeps", _count(self.substeps, "validate.substeps", 1))
        for key in ("jitter", "torque_noise_levels", "measurement_noise_scales"):
            put(key, _list(getattr(self, key), f"validate.{key}", positive=False))
        put("controller_rates", _list(self.controller_rates, "validate.controller_rates", True))
        for key in ("initial_error", "measurement_noise", "lqr_q", "lqr_qf"):
            vals = _vector(getattr(self, key), f"validate.{key}", 2)
            if min(vals) < 0:
                raise ConfigError(f"validate.{key} must be >= 0, got {list(vals)}")
            put(key, vals)
        for key in ("torque_noise", "noise_jitter"):
            v = _finite_float(getattr(self, key), f"validate.{key}")
            if v < 0:
                raise ConfigError(f"validate.{key} must be >= 0, got {v}")
            put(key, v)
        put("lqr_r", _positive(self.lqr_r, "validate.lqr_r"))
        c = _finite_float(self.confidence, "validate.confidence")
        if not 0.0 < c < 1.0:
            raise ConfigError(f"validate.confidence must be in (0, 1), got {c}")
        put("confidence", c)
        if self.ci_method not in ("wilson", "clopper-pearson"):
            raise ConfigError(
                f'validate.ci_method must be "wilson" or "clopper-pearson", got {self.ci_method!r}'
            )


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
    """

    algorithm: str = "RRT"
    time_limit: float = 5.0
    goal_tolerance: tuple[float, float] = (0.05, 0.2)
    seed: int = 0
    thetadot_limit: float = 10.0
    control_steps: tuple[int, int] = (1, 20)
    substeps: int = 2
    steer_steps: int = 40

    def __post_init__(self) -> None:
        def put(key: str, value: Any) -> None:
            object.__setattr__(self, key, value)

        if self.algorithm not in ("RRT", "KPIECE1", "SST"):
            raise ConfigError(
                f'planner.algorithm must be "RRT", "KPIECE1" or "SST", got {self.algorithm!r}'
            )
        put("time_limit", _positive(self.time_limit, "planner.time_limit"))
        tol = _vector(self.goal_tolerance, "planner.goal_tolerance", 2)
        if min(tol) <= 0:
            raise ConfigError(f"planner.goal_tolerance must be > 0, got {list(tol)}")
        put("goal_tolerance", tol)
        seed = _count(self.seed, "planner.seed", 0)
        if seed >= 2**32 - 1:
            raise ConfigError(f"planner.seed must be < 2**32 - 1, got {seed}")
        put("seed", seed)
        put("thetadot_limit", _positive(self.thetadot_limit, "planner.thetadot_limit"))
        cs = self.control_steps
        if isinstance(cs, (str, bytes)) or not hasattr(cs, "__len__") or len(cs) != 2:
            raise ConfigError(f"planner.control_steps must be a list of 2 integers, got {cs!r}")
        lo = _count(cs[0], "planner.control_steps[0]", 1)
        hi = _count(cs[1], "planner.control_steps[1]", 1)
        if hi < lo:
            raise ConfigError(f"planner.control_steps must have minimum <= maximum, got {[lo, hi]}")
        put("control_steps", (lo, hi))
        put("substeps", _count(self.substeps, "planner.substeps", 1))
        put("steer_steps", _count(self.steer_steps, "planner.steer_steps", 1))


#: Seed-ellipsoid axes of the convex-subset candidates (see :class:`RegionParams`).
REGION_AXES: tuple[str, ...] = ("preimage", "flow-", "flow0", "flow+")


@dataclass(frozen=True)
class RegionParams:
    """The convex subset of the goal preimage (:mod:`robustjump.core.region`).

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
        def put(key: str, value: Any) -> None:
            object.__setattr__(self, key, value)

        hw = _vector(self.half_widths, "region.half_widths", 2)
        if min(hw) <= 0:
            raise ConfigError(f"region.half_widths must be > 0, got {list(hw)}")
        put("half_widths", hw)
        F, g = self.F, self.g
        for key, val in (("F", F), ("g", g)):
            if isinstance(val, (str, bytes)) or not hasattr(val, "__len__"):
                raise ConfigError(f"region.{key} must be a list, got {val!r}")
        rows = tuple(_vector(row, f"region.F[{i}]", 2) for i, row in enumerate(F))
        gv = tuple(_finite_float(v, f"region.g[{i}]") for i, v in enumerate(g))
        if len(rows) != len(gv):
            raise ConfigError(
                f"region.F has {len(rows)} rows but region.g has {len(gv)} entries; give both "
                "(one g entry per row of F) or neither"
            )
        put("F", rows)
        put("g", gv)
        grid = self.grid
        if isinstance(grid, (str, bytes)) or not hasattr(grid, "__len__") or len(grid) != 2:
            raise ConfigError(f"region.grid must be a list of 2 integers, got {grid!r}")
        put("grid", tuple(_count(v, f"region.grid[{i}]", 3) for i, v in enumerate(grid)))
        om = _finite_float(self.obstacle_margin, "region.obstacle_margin")
        if om < 0:
            raise ConfigError(f"region.obstacle_margin must be >= 0, got {om}")
        put("obstacle_margin", om)
        axes = self.metric_axes
        if isinstance(axes, (str, bytes)) or not hasattr(axes, "__len__") or len(axes) < 1:
            raise ConfigError(f"region.metric_axes must be a non-empty list, got {axes!r}")
        for a in axes:
            if a not in REGION_AXES:
                raise ConfigError(
                    f"region.metric_axes entries must be one of {list(REGION_AXES)}, got {a!r}"
                )
        put("metric_axes", tuple(axes))
        st = _list(self.stretches, "region.stretches", positive=True)
        if min(st) < 1:
            raise ConfigError(f"region.stretches must be >= 1, got {min(st)}")
        put("stretches", st)
        sh = self.seed_shifts
        if isinstance(sh, (str, bytes)) or not hasattr(sh, "__len__") or len(sh) < 1:
            raise ConfigError(f"region.seed_shifts must be a non-empty list, got {sh!r}")
        shv = tuple(_finite_float(v, f"region.seed_shifts[{i}]") for i, v in enumerate(sh))
        if max(abs(v) for v in shv) >= 1:
            raise ConfigError(f"region.seed_shifts must lie in (-1, 1), got {list(shv)}")
        put("seed_shifts", shv)
        it = self.max_iterations
        if isinstance(it, (str, bytes)) or not hasattr(it, "__len__") or len(it) < 1:
            raise ConfigError(f"region.max_iterations must be a non-empty list, got {it!r}")
        put("max_iterations",
            tuple(_count(v, f"region.max_iterations[{i}]", 1) for i, v in enumerate(it)))
        sk = _finite_float(self.shrink, "region.shrink")
        if not 0 < sk < 1:
            raise ConfigError(f"region.shrink must be in (0, 1), got {sk}")
        put("shrink", sk)
        put("max_shrinks", _count(self.max_shrinks, "region.max_shrinks", 0))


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
        def put(key: str, value: Any) -> None:
            object.__setattr__(self, key, value)

        put("scp_max_iter", _count(self.scp_max_iter, "nonconvex.scp_max_iter", 1))
        m = _finite_float(self.margin, "nonconvex.margin")
        if m < 0:
            raise ConfigError(f"nonconvex.margin must be >= 0, got {m}")
        put("margin", m)
        put("trust_region", _positive(self.trust_region, "nonconvex.trust_region"))
        put("check_resolution", _positive(self.check_resolution, "nonconvex.check_resolution"))
        res = self.grid_resolution
        if isinstance(res, (str, bytes)) or not hasattr(res, "__len__") or len(res) != 2:
            raise ConfigError(
                f"nonconvex.grid_resolution must be a list of 2 integers, got {res!r}"
            )
        put("grid_resolution",
            tuple(_count(v, f"nonconvex.grid_resolution[{i}]", 2) for i, v in enumerate(res)))
        put("grid_torque_segments",
            _count(self.grid_torque_segments, "nonconvex.grid_torque_segments", 1))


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
}


def _to_plain(value: Any) -> Any:
    if isinstance(value, tuple):
        return [_to_plain(v) for v in value]
    return value


# --------------------------------------------------------------------------- scenario
@dataclass(frozen=True)
class Scenario:
    """A complete, validated problem description.

    Build one with :meth:`paper`, :meth:`from_toml`, :meth:`from_dict`, or directly from
    its sections.  Instances are immutable; use :meth:`replace` to derive variants.
    """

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

    def __post_init__(self) -> None:
        for name, cls in _SECTIONS.items():
            if not isinstance(getattr(self, name), cls):
                raise ConfigError(f"{name} must be a {cls.__name__}")

    # ------------------------------------------------------------------ constructors
    @classmethod
    def paper(cls) -> Scenario:
        """The embedded scenario of the paper (``robustjump/data/paper.toml``)."""
        text = resources.files("robustjump").joinpath("data/paper.toml").read_text("utf-8")
        return cls.from_dict(tomllib.loads(text))

    @classmethod
    def from_toml(cls, path: str | Path) -> Scenario:
        """Read a scenario from a TOML file; missing keys take the paper preset's values.

        Raises
        ------
        ConfigError
            If the file cannot be read or parsed, or any value is invalid.
        """
        path = Path(path)
        try:
            text = path.read_text("utf-8")
        except OSError as err:
            raise ConfigError(f"cannot read config file {str(path)!r}: {err.strerror}") from err
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as err:
            raise ConfigError(f"config file {str(path)!r} is not valid TOML: {err}") from err
        return cls.from_dict(data)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Scenario:
        """Build a scenario from nested mappings (the TOML structure)."""
        if not isinstance(data, dict):
            raise ConfigError(f"scenario must be a table, got {type(data).__name__}")
        unknown = sorted(set(data) - set(_SECTIONS))
        if unknown:
            raise ConfigError(
                f"unknown section [{unknown[0]}]; expected one of {sorted(_SECTIONS)}"
            )
        sections: dict[str, Any] = {}
        for name, sec_cls in _SECTIONS.items():
            raw = data.get(name, {})
            if not isinstance(raw, dict):
                raise ConfigError(f"[{name}] must be a table, got {type(raw).__name__}")
            known = {f.name for f in fields(sec_cls)}
            bad = sorted(set(raw) - known)
            if bad:
                raise ConfigError(
                    f"unknown key {name}.{bad[0]}; expected one of {sorted(known)}"
                )
            try:
                sections[name] = sec_cls(**raw)
            except ConfigError:
                raise
            except (TypeError, ValueError) as err:  # pragma: no cover - defensive
                raise ConfigError(f"[{name}]: {err}") from err
        return cls(**sections)

    def replace(self, **changes: Any) -> Scenario:
        """Return a copy with ``section={...}`` changes merged into the named sections.

        Examples
        --------
        >>> Scenario.paper().replace(robot={"gravity": 1.7}).robot.gravity
        1.7
        """
        data = self.to_dict()
        for name, upd in changes.items():
            if name not in _SECTIONS:
                raise ConfigError(f"unknown section [{name}]")
            data[name].update(upd)
        return Scenario.from_dict(data)

    # ------------------------------------------------------------------ output
    def to_dict(self) -> dict[str, dict[str, Any]]:
        """Plain nested dict (JSON and TOML serialisable) of every parameter."""
        return {
            name: {f.name: _to_plain(getattr(getattr(self, name), f.name)) for f in fields(sec)}
            for name, sec in _SECTIONS.items()
        }

    def to_toml(self) -> str:
        """The scenario as TOML text that :meth:`from_toml` reads back identically."""
        lines: list[str] = []
        for name, values in self.to_dict().items():
            lines.append(f"[{name}]")
            for key, val in values.items():
                lines.append(f"{key} = {_toml_value(val)}")
            lines.append("")
        return "\n".join(lines)

    # ------------------------------------------------------------------ conveniences
    @property
    def robot_model(self):
        """The :class:`robustjump.climbing.robot.ClimbingRobot` of this scenario."""
        from robustjump.climbing.robot import ClimbingRobot

        return ClimbingRobot.from_scenario(self)

    def with_sections(self, **sections: Any) -> Scenario:
        """Return a copy with whole section objects replaced."""
        return dataclasses.replace(self, **sections)

    def catch_distance(self, theta0: Any, thetadot0: Any):
        """Exact minimum distance between the catching end and peg B over the flight.

        See :func:`robustjump.climbing.preimage.catch_distance`; returns its ``CatchDistance``
        (``distance``, ``time``), broadcasting over numpy arrays.
        """
        from robustjump.climbing.preimage import catch_distance

        return catch_distance(self.robot_model, theta0, thetadot0)

    def nominal_state(self) -> np.ndarray:
        """The nominal detach state ``(theta0, thetadot0)``, with ``"auto"`` resolved.

        Raises
        ------
        UnreachableError
            If the state is outside the goal preimage (the message names the nearest
            preimage state) or no rate in the window reaches peg B.
        """
        from robustjump.climbing.preimage import nominal_state

        return nominal_state(self)


def _toml_value(val: Any) -> str:
    if isinstance(val, str):
        return f'"{val}"'
    if isinstance(val, bool):
        return "true" if val else "false"
    if isinstance(val, list):
        return "[" + ", ".join(_toml_value(v) for v in val) + "]"
    if isinstance(val, float):
        return repr(val)
    return str(val)
