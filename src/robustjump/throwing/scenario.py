"""The throw's scenario: its TOML sections and the embedded defaults.

A :class:`ThrowScenario` has the top-level key ``system = "throw"`` and the sections
``[arm]``, ``[target]``, ``[release]``, ``[start]``, ``[synthesis]`` and ``[nominal]``.
Every field is checked when the object is built (with the validators of
:mod:`robustjump.core.checks`) and every error names the field ``section.key``; keys
missing from a file take the embedded values (``robustjump/data/throw.toml``), unknown
keys are refused.  The TOML machinery is :mod:`robustjump.config`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from importlib import resources
from typing import Any, ClassVar

from robustjump.config import SectionedConfig, dump_toml, parse_toml, set_field
from robustjump.core import checks
from robustjump.errors import ConfigError

__all__ = [
    "ARM_RANGES",
    "check_arm_ranges",
    "ArmParams",
    "TargetParams",
    "ReleaseParams",
    "ThrowStartParams",
    "ThrowSynthesisParams",
    "ThrowNominalParams",
    "ThrowScenario",
    "MAX_PUMPING",
]

#: Longest ``synthesis.swing_pumping``, s.
MAX_PUMPING = 10.0


def _positive_pair(value: Any, name: str) -> tuple[float, float]:
    out = checks.vector(value, name, 2)
    if min(out) <= 0:
        raise ConfigError(f"{name} must be > 0, got {list(out)}")
    return out[0], out[1]


#: Ranges of the arm's sizes and torques in which its dynamics stay finite in floating
#: point: beyond them the mass matrix's determinant, or the energy bounds' squared torques,
#: under- or overflow.
ARM_RANGES = {"link_lengths": (1e-3, 1e3, "m"), "link_masses": (1e-6, 1e6, "kg"),
              "ball_mass": (0.0, 1e6, "kg"), "torque_limits": (0.0, 1e12, "N m")}


def check_arm_ranges(arm: Any, prefix: str) -> None:
    """Refuse an arm (any object with the attributes of :data:`ARM_RANGES`) whose values
    leave those ranges, naming the key as ``prefix + key``."""
    checks.protocol(arm, "arm", "an arm (ArmParams or ThrowingArm)", tuple(ARM_RANGES))
    checks.instance(prefix, "prefix", str)
    for key, (lo, hi, unit) in ARM_RANGES.items():
        values = getattr(arm, key)
        for v in values if isinstance(values, tuple) else (values,):
            if not lo <= checks.finite(v, prefix + key) <= hi:
                raise ConfigError(f"{prefix}{key} must be within [{lo:g}, {hi:g}] {unit}, "
                                  f"got {v:g}")


@dataclass(frozen=True)
class ArmParams:
    """The arm: two uniform rods and a ball at the tip.

    Attributes
    ----------
    link_lengths, link_masses : tuple of float
        m and kg, shoulder-elbow first.
    ball_mass : float
        kg.
    torque_limits : tuple of float
        N m, ``|tau_i| <= torque_limits[i]``.
    joint_rate_limits : tuple of float
        rad/s, ``|qdot_i| <= joint_rate_limits[i]`` (the release states and the windows
        respect them).
    gravity : float
        m/s^2.
    """

    link_lengths: tuple[float, float] = (0.5, 0.5)
    link_masses: tuple[float, float] = (2.0, 1.0)
    ball_mass: float = 0.1
    torque_limits: tuple[float, float] = (40.0, 20.0)
    joint_rate_limits: tuple[float, float] = (30.0, 30.0)
    gravity: float = 9.81

    def __post_init__(self) -> None:
        for key in ("link_lengths", "link_masses", "torque_limits", "joint_rate_limits"):
            set_field(self, key, _positive_pair(getattr(self, key), f"arm.{key}"))
        set_field(self, "ball_mass", checks.non_negative(self.ball_mass, "arm.ball_mass"))
        set_field(self, "gravity", checks.positive(self.gravity, "arm.gravity"))
        check_arm_ranges(self, "arm.")


@dataclass(frozen=True)
class TargetParams:
    """The basket: centre ``x`` on the plane ``y = y`` and half-width, m."""

    x: float = 2.5
    y: float = 0.0
    half_width: float = 0.05

    def __post_init__(self) -> None:
        set_field(self, "x", checks.finite(self.x, "target.x"))
        set_field(self, "y", checks.finite(self.y, "target.y"))
        set_field(self, "half_width", checks.positive(self.half_width, "target.half_width"))


@dataclass(frozen=True)
class ReleaseParams:
    """The gripper: it opens up to ``delay_max`` s (D) after the release command."""

    delay_max: float = 0.04

    def __post_init__(self) -> None:
        set_field(self, "delay_max", checks.positive(self.delay_max, "release.delay_max"))


@dataclass(frozen=True)
class ThrowStartParams:
    """Start state ``(q1, q2, q1dot, q2dot)`` of the throw, rad and rad/s."""

    state: tuple[float, float, float, float] = (-math.pi / 2, 0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        set_field(self, "state", checks.vector(self.state, "start.state", 4))


@dataclass(frozen=True)
class ThrowSynthesisParams:
    """Discretisation: control step ``dt`` and longest window ``max_window``, s; and
    ``swing_patience``, the SLSQP iterations a swing's collocation is given to satisfy the
    arm's dynamics before it is abandoned (0: never;
    :func:`robustjump.throwing.swing.smoothest_swing`); ``swing_pumping``, the longest swing
    started from an energy-pumping guess when no other swing arrives, s (0: none;
    :mod:`robustjump.throwing.pumping`)."""

    dt: float = 0.005
    max_window: float = 0.5
    swing_patience: int = 15
    swing_pumping: float = 0.0

    def __post_init__(self) -> None:
        set_field(self, "dt", checks.positive(self.dt, "synthesis.dt"))
        set_field(self, "max_window", checks.positive(self.max_window, "synthesis.max_window"))
        set_field(self, "swing_patience", checks.integer(self.swing_patience,
                                                         "synthesis.swing_patience",
                                                         maximum=300))
        pumping = checks.non_negative(self.swing_pumping, "synthesis.swing_pumping")
        if pumping > MAX_PUMPING:
            raise ConfigError(f"synthesis.swing_pumping must be <= {MAX_PUMPING:g} s, got "
                              f"{pumping}")
        set_field(self, "swing_pumping", pumping)
        if self.max_window < self.dt:
            raise ConfigError(f"synthesis.max_window must be at least synthesis.dt = "
                              f"{self.dt}, got {self.max_window}")

    @property
    def max_steps(self) -> int:
        """Largest number of steps of ``dt`` that fits in ``max_window``."""
        return int(math.floor(self.max_window / self.dt + 1e-9))


@dataclass(frozen=True)
class ThrowNominalParams:
    """The nominal release state: ``"auto"`` or ``(q1, q2, q1dot, q2dot)``.

    ``"auto"`` is the lowest tip speed that lands the ball at the basket centre with the
    tip within 90 % of the reach, the joint rates within their limits, and a swing from
    the start that reaches it under the torque limits
    (:func:`robustjump.throwing.release.auto_release`).
    """

    release: str | tuple[float, float, float, float] = "auto"

    def __post_init__(self) -> None:
        if isinstance(self.release, str):
            if self.release != "auto":
                raise ConfigError(f'nominal.release must be "auto" or a list of 4 numbers, '
                                  f"got {self.release!r}")
        else:
            set_field(self, "release", checks.vector(self.release, "nominal.release", 4))

    @property
    def automatic(self) -> bool:
        """Whether the release state is chosen automatically."""
        return self.release == "auto"


_SECTIONS: dict[str, type] = {
    "arm": ArmParams,
    "target": TargetParams,
    "release": ReleaseParams,
    "start": ThrowStartParams,
    "synthesis": ThrowSynthesisParams,
    "nominal": ThrowNominalParams,
}


@dataclass(frozen=True)
class ThrowScenario(SectionedConfig):
    """A complete, validated throw (``system = "throw"``).

    Build one with :meth:`embedded`, :meth:`~robustjump.config.SectionedConfig.from_toml`
    or :meth:`~robustjump.config.SectionedConfig.from_dict`; missing keys take the embedded
    values.  The arm is :meth:`robustjump.throwing.arm.ThrowingArm.from_scenario`.

    Examples
    --------
    >>> ThrowScenario.embedded().replace(target={"x": 2.0}).target.x
    2.0
    """

    SECTIONS: ClassVar[dict[str, type]] = _SECTIONS
    SYSTEM: ClassVar[str | None] = "throw"

    arm: ArmParams = field(default_factory=ArmParams)
    target: TargetParams = field(default_factory=TargetParams)
    release: ReleaseParams = field(default_factory=ReleaseParams)
    start: ThrowStartParams = field(default_factory=ThrowStartParams)
    synthesis: ThrowSynthesisParams = field(default_factory=ThrowSynthesisParams)
    nominal: ThrowNominalParams = field(default_factory=ThrowNominalParams)

    def __post_init__(self) -> None:
        self.check_sections()
        lim = self.arm.joint_rate_limits
        rates = self.start.state[2:]
        if any(abs(r) > w for r, w in zip(rates, lim, strict=True)):
            raise ConfigError(f"start.state has joint rates {list(rates)} beyond "
                              f"arm.joint_rate_limits = {list(lim)}")
        if self.release.delay_max > self.synthesis.max_window:
            raise ConfigError(
                f"release.delay_max = {self.release.delay_max} exceeds synthesis.max_window = "
                f"{self.synthesis.max_window}: no window could cover the delay"
            )
        reach = sum(self.arm.link_lengths)
        if math.hypot(self.target.x, self.target.y) > 1e3 * reach:
            raise ConfigError(
                f"the basket ({self.target.x:g}, {self.target.y:g}) lies more than 1000 times "
                f"the arm's reach {reach:g} m away: target.x and target.y are in m")
        if math.hypot(self.target.x, self.target.y) <= reach:
            raise ConfigError(
                f"the basket ({self.target.x}, {self.target.y}) lies within the arm's reach "
                f"{reach} m: place it beyond, this is a throw"
            )
        if not isinstance(self.nominal.release, str):
            r = self.nominal.release[2:]
            if any(abs(v) > w for v, w in zip(r, lim, strict=True)):
                raise ConfigError(f"nominal.release has joint rates {list(r)} beyond "
                                  f"arm.joint_rate_limits = {list(lim)}")

    @classmethod
    def embedded(cls) -> ThrowScenario:
        """The embedded throw (``robustjump/data/throw.toml``)."""
        text = resources.files("robustjump").joinpath("data/throw.toml").read_text("utf-8")
        return cls.from_dict(parse_toml(text, "throw.toml"))

    def resolved_dict(self) -> dict[str, Any]:
        """``{"system": "throw", section: {key: value}}``: every parameter, JSON and TOML
        ready (the ``scenario`` entry of a run's ``summary.json``)."""
        return {"system": "throw", **self.to_dict()}

    def to_toml(self) -> str:
        """TOML text, with ``system = "throw"``, that
        :meth:`~robustjump.config.SectionedConfig.from_toml` reads back identically."""
        return 'system = "throw"\n\n' + dump_toml(self.to_dict())

    def section_keys(self) -> dict[str, tuple[str, ...]]:
        """The keys of every section, in order."""
        return {name: tuple(f.name for f in fields(cls)) for name, cls in self.SECTIONS.items()}
