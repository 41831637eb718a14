"""A route configuration: the climbing scenario's sections, a field of pegs, the route settings.

A route file is a climbing scenario file (every section of
:class:`~robustjump.climbing.scenario.Scenario`: the robot, its torque limit, the catch
radius, the start state at rest, the planner's rate bound and swing horizon, ...) with two
more tables:

``[field]``
    ``pegs = [[x, y], ...]`` (m), ``start`` and ``goal`` (peg indices; negative indices
    count from the end), or a ``[field.generate]`` table (``n``, ``width``, ``height``,
    ``min_spacing``, ``seed``, ``lattice``) that draws the pegs reproducibly.
``[route]``
    The jitter model of the route's catch probabilities and the coarse, route-specific
    evaluation settings of each jump (:class:`RouteParams`).

Unknown keys are refused with a :class:`~robustjump.errors.ConfigError` naming
``section.key``.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from robustjump.climbing.scenario import Scenario
from robustjump.config import parse_toml, read_toml, section_from_dict, section_to_dict, set_field
from robustjump.core import checks, limits
from robustjump.core.record import Record
from robustjump.errors import ConfigError

__all__ = ["GenerateParams", "FieldParams", "RouteParams", "Field", "RouteConfig",
           "generate_pegs"]

FloatArray = NDArray[np.float64]
#: Largest peg coordinate, m: 9 decimals of it still fit a float's precision.
MAX_COORDINATE = 1e6
#: Peg coordinates are rounded to this many decimals, so that equal offsets compare equal.
DECIMALS = 9


@dataclass(frozen=True)
class GenerateParams:
    """``[field.generate]``: pegs drawn at random, reproducibly.

    Attributes
    ----------
    n : int
        Number of pegs.
    width, height : float
        The pegs lie in ``[0, width] x [0, height]``, m.
    min_spacing : float
        Least distance between two pegs, m.
    seed : int
        Seed of the draw (same seed, same field).
    lattice : float
        Pitch of a square lattice the pegs are snapped to, m (0: anywhere).  On a lattice
        many pairs of pegs share an offset, and a jump is evaluated once per offset.
    shear : float
        After snapping, each peg is raised by ``shear * x`` (the lattice's rows slant), so
        that few pairs of pegs are level.
    """

    n: int = 60
    width: float = 12.0
    height: float = 4.0
    min_spacing: float = 1.0
    seed: int = 0
    lattice: float = 0.0
    shear: float = 0.0

    def __post_init__(self) -> None:
        put = functools.partial(set_field, self)
        put("n", checks.integer(self.n, "field.generate.n", 2))
        put("width", checks.non_negative(self.width, "field.generate.width"))
        put("height", checks.non_negative(self.height, "field.generate.height"))
        put("min_spacing", checks.positive(self.min_spacing, "field.generate.min_spacing"))
        put("seed", checks.integer(self.seed, "field.generate.seed", 0))
        put("lattice", checks.non_negative(self.lattice, "field.generate.lattice"))
        put("shear", checks.finite(self.shear, "field.generate.shear"))
        for key in ("width", "height", "lattice", "min_spacing"):
            if getattr(self, key) > MAX_COORDINATE:
                raise ConfigError(f"field.generate.{key} must be at most {MAX_COORDINATE:g} m, "
                                  f"got {getattr(self, key):g}")
        if abs(self.shear) > 1e3:
            raise ConfigError(f"field.generate.shear must be within +-1000, got {self.shear:g}")
        # the discs of diameter min_spacing about the pegs are disjoint and lie in the field
        # (grown by the lattice's rounding and sheared: a parallelogram) grown by
        # min_spacing / 2, whose area is the Steiner formula's
        s, w, h = self.min_spacing, self.width + self.lattice, self.height + self.lattice
        room = w * h + s * (w * math.hypot(1.0, self.shear) + h) + math.pi * s * s / 4
        if self.n * math.pi * s * s / 4 > room:
            raise ConfigError(
                f"field.generate.n: cannot place {self.n} pegs {s:g} m apart in a "
                f"{self.width:g} x {self.height:g} m field (at most "
                f"{int(room / (math.pi * s * s / 4))} fit); enlarge the field or lower n")


@dataclass(frozen=True)
class FieldParams:
    """``[field]``: the pegs and where the route starts and ends.

    Attributes
    ----------
    pegs : tuple of (float, float)
        Peg positions, m (empty when ``generate`` is given).
    start, goal : int
        Indices of the start and goal pegs (negative: from the end).  Generated pegs are
        sorted by ``x`` then ``y``, so ``0`` is the leftmost and ``-1`` the rightmost.
    generate : GenerateParams or None
        Draw the pegs instead of listing them.
    """

    pegs: tuple[tuple[float, float], ...] = ()
    start: int = 0
    goal: int = -1
    generate: GenerateParams | None = None

    def __post_init__(self) -> None:
        raw = self.pegs
        if isinstance(raw, (str, bytes)) or not hasattr(raw, "__len__"):
            raise ConfigError(f"field.pegs must be a list of [x, y] pairs, got {raw!r}")
        pegs = tuple(checks.vector(p, f"field.pegs[{i}]", 2) for i, p in enumerate(raw))
        for i, p in enumerate(pegs):
            if max(abs(p[0]), abs(p[1])) > MAX_COORDINATE:
                raise ConfigError(f"field.pegs[{i}] = {list(p)} lies beyond +-{MAX_COORDINATE:g} "
                                  "m (the coordinates are kept to 9 decimals)")
        set_field(self, "pegs", pegs)
        gen = self.generate
        if isinstance(gen, Mapping):
            gen = section_from_dict("field.generate", GenerateParams, gen)
            set_field(self, "generate", gen)
        if gen is not None and not isinstance(gen, GenerateParams):
            raise ConfigError(f"[field.generate] must be a table, got {type(gen).__name__}")
        if gen is not None and pegs:
            raise ConfigError("give either field.pegs or a [field.generate] table, not both")
        if gen is None and len(pegs) < 2:
            raise ConfigError(f"field.pegs must list at least 2 pegs, got {len(pegs)}")
        for key in ("start", "goal"):
            v = getattr(self, key)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)):
                raise ConfigError(f"field.{key} must be an integer, got {v!r}")
            set_field(self, key, int(v))

    def to_dict(self) -> dict[str, Any]:
        """The table as plain data (the ``generate`` sub-table nested)."""
        out: dict[str, Any] = {"pegs": [list(p) for p in self.pegs], "start": self.start,
                               "goal": self.goal}
        if self.generate is not None:
            out["generate"] = section_to_dict(self.generate)
        return out


@dataclass(frozen=True)
class RouteParams:
    """``[route]``: the jitter model and the route-specific evaluation of each jump.

    Attributes
    ----------
    jitter : float
        Half-width J of the detach jitter, s: the detach happens at an instant uniform in
        ``+-J`` about the commanded one.
    controller_rate : float
        When positive, the detach is issued by a controller running at this rate, Hz:
        uniform in ``+-1/(2 f)`` (this replaces ``jitter``).
    samples : int
        Monte-Carlo samples per plan.
    seed : int
        Root seed of every Monte-Carlo draw of the route.
    resolution : tuple of int
        Global viability grid of each jump (replaces ``global_mode.resolution``).
    starts, beam_width, shots : int
        Kernel read-off settings of each jump (replace ``global_mode.*``).
    scp_max_iter : int
        SCP iterations per window length (replaces ``nonconvex.scp_max_iter``).
    check_resolution : float
        Sampling step of the window checks, s (replaces ``nonconvex.check_resolution``).
    pump_torque : float
        Fraction of the torque limit with which the swing from rest pumps energy.
    damping_rate : float
        Natural frequency of the saturated controller that brings the bar to rest after a
        catch, rad/s.
    window_spare : int
        Control steps of window wanted beyond the jitter's ``2 J`` at each end: the window
        search of each jump stops at :meth:`window_steps` (a longer window changes no catch
        probability under the jitter model).
    """

    jitter: float = 0.05
    controller_rate: float = 0.0
    samples: int = 2000
    seed: int = 0
    resolution: tuple[int, int] = (400, 320)
    starts: int = 4
    beam_width: int = 8
    shots: int = 0
    scp_max_iter: int = 6
    check_resolution: float = 1e-3
    pump_torque: float = 0.8
    damping_rate: float = 4.0
    window_spare: int = 2

    def __post_init__(self) -> None:
        put = functools.partial(set_field, self)
        put("jitter", checks.non_negative(self.jitter, "route.jitter"))
        put("controller_rate", checks.non_negative(self.controller_rate, "route.controller_rate"))
        put("samples", checks.integer(self.samples, "route.samples", 1))
        put("seed", checks.integer(self.seed, "route.seed", 0))
        res = self.resolution
        if isinstance(res, (str, bytes)) or not hasattr(res, "__len__") or len(res) != 2:
            raise ConfigError(f"route.resolution must be a list of 2 integers, got {res!r}")
        put("resolution", (checks.integer(res[0], "route.resolution[0]", 2),
                           checks.integer(res[1], "route.resolution[1]", 2)))
        for key in ("starts", "beam_width", "scp_max_iter"):
            put(key, checks.integer(getattr(self, key), f"route.{key}", 1))
        put("shots", checks.integer(self.shots, "route.shots", 0))
        put("check_resolution", checks.positive(self.check_resolution, "route.check_resolution"))
        put("pump_torque", checks.in_open_interval(self.pump_torque, "route.pump_torque", 0.0, 1.0))
        put("damping_rate", checks.positive(self.damping_rate, "route.damping_rate"))
        put("window_spare", checks.integer(self.window_spare, "route.window_spare", 0))

    @property
    def half_width(self) -> float:
        """The jitter half-width J actually used, s."""
        return 0.5 / self.controller_rate if self.controller_rate > 0 else self.jitter

    def window_steps(self, dt: float) -> int:
        """Longest window a jump needs, steps of ``dt``: ``ceil(2 J / dt) + 2 window_spare``.

        Every instant of ``+-J`` about the middle of such a window lies ``window_spare``
        steps or more inside it.
        """
        return int(math.ceil(2.0 * self.half_width / dt - 1e-9)) + 2 * self.window_spare

    def jump_scenario(self, scenario: Scenario, offset: tuple[float, float], end: int) -> Scenario:
        """``scenario`` for one jump: the peg offset, the catching end, the coarse settings.

        ``synthesis.max_window`` is cut to :meth:`window_steps` when that is shorter: the
        window search, and the grid bound's iterations, stop at the length the jitter needs.
        """
        syn = scenario.synthesis
        cap = max(1, self.window_steps(syn.dt))
        return scenario.replace(
            synthesis={"max_window": min(syn.max_window, cap * syn.dt)},
            jump={"peg_offset": [float(offset[0]), float(offset[1])], "catch_end": int(end)},
            # the closing stages of the global mode (direct search, finer bound) cost
            # seconds to minutes on thin bands: off, like the shooting read-off by default
            global_mode={"resolution": list(self.resolution), "starts": self.starts,
                         "beam_width": self.beam_width, "shots": self.shots,
                         "direct_starts": 0, "refine": 0},
            nonconvex={"scp_max_iter": self.scp_max_iter,
                       "check_resolution": self.check_resolution},
        )


def generate_pegs(g: GenerateParams) -> FloatArray:
    """Draw ``g.n`` pegs at least ``g.min_spacing`` apart, sorted by x then y.

    Each draw is uniform in the field, snapped to the lattice and sheared
    (:class:`GenerateParams`), and kept when it is far enough from those already kept.

    Raises
    ------
    ConfigError
        If that many pegs do not fit (after ``300 n`` draws).
    """
    checks.instance(g, "g", GenerateParams)
    rng = np.random.default_rng(g.seed)
    pts: list[FloatArray] = []
    tries = 0
    while len(pts) < g.n:
        tries += 1
        if tries > 300 * g.n:
            raise ConfigError(
                f"cannot place {g.n} pegs {g.min_spacing:g} m apart in a {g.width:g} x "
                f"{g.height:g} m field (placed {len(pts)}); enlarge the field or lower n"
            )
        p = rng.uniform((0.0, 0.0), (g.width, g.height))
        if g.lattice > 0:
            p = np.round(p / g.lattice) * g.lattice
        p = p + np.array([0.0, g.shear * p[0]])
        if pts and float(np.min(np.hypot(*(np.asarray(pts) - p).T))) < g.min_spacing - 1e-12:
            continue
        pts.append(p)
    arr = np.round(np.asarray(pts, float), DECIMALS) + 0.0
    order = np.lexsort((arr[:, 1], arr[:, 0]))
    return np.asarray(arr[order], float)


@dataclass(frozen=True, eq=False)
class Field(Record):
    """A field of pegs with a start and a goal peg.

    Attributes
    ----------
    pegs : ndarray, shape (n, 2)
        Peg positions, m.
    start, goal : int
        Indices (non-negative) of the start and goal pegs.
    """

    pegs: FloatArray
    start: int
    goal: int

    def __post_init__(self) -> None:
        raw = self.pegs
        if isinstance(raw, (str, bytes)) or checks.is_complex(raw):
            raise ConfigError("pegs must be a real array of [x, y] pairs")
        try:
            p = np.asarray(raw, float)
        except (TypeError, ValueError):
            raise ConfigError("pegs must be a real array of [x, y] pairs") from None
        if p.ndim != 2 or p.shape[1] != 2 or p.shape[0] < 2 or not np.all(np.isfinite(p)):
            raise ConfigError(f"a field needs at least 2 finite [x, y] pegs, got shape {p.shape}")
        if float(np.max(np.abs(p))) > MAX_COORDINATE:
            raise ConfigError(f"field.pegs: a peg lies beyond +-{MAX_COORDINATE:g} m")
        p = np.round(p, DECIMALS) + 0.0
        n = p.shape[0]
        limits.require("field.pegs (pairs of pegs)", count=float(n) * n, nbytes=48.0 * n * n)
        for key in ("start", "goal"):
            v = getattr(self, key)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)):
                raise ConfigError(f"field.{key} must be an integer, got {v!r:.80}")
            i = int(v)
            if not -n <= i < n:
                raise ConfigError(f"field.{key} = {i} is not a peg index (the field has {n} pegs)")
            object.__setattr__(self, key, i % n)
        if self.start == self.goal:
            raise ConfigError(f"field.start and field.goal are the same peg ({self.start})")
        d = np.hypot(*(p[:, None, :] - p[None, :, :]).transpose(2, 0, 1))
        np.fill_diagonal(d, np.inf)
        if float(d.min()) <= 0.0:
            raise ConfigError("field.pegs holds two pegs at the same position")
        object.__setattr__(self, "pegs", p)

    @classmethod
    def from_params(cls, params: FieldParams) -> Field:
        """The field of a ``[field]`` table (drawn when it has ``generate``)."""
        pegs = (generate_pegs(params.generate) if params.generate is not None
                else np.asarray(params.pegs, float))
        return cls(pegs, params.start, params.goal)

    @property
    def size(self) -> int:
        """Number of pegs."""
        return int(self.pegs.shape[0])

    def offset(self, i: int, j: int) -> tuple[float, float]:
        """Peg ``j`` relative to peg ``i``, m (rounded like the pegs)."""
        for name, k in (("i", i), ("j", j)):
            if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or not (
                    0 <= k < self.size):
                raise ConfigError(f"{name} must be a peg index in [0, {self.size}), got {k!r:.80}")
        d = np.round(self.pegs[j] - self.pegs[i], DECIMALS) + 0.0
        return (float(d[0]), float(d[1]))

    def to_dict(self) -> dict[str, Any]:
        """``{"pegs", "start", "goal"}``, JSON-ready."""
        return {"pegs": self.pegs.tolist(), "start": self.start, "goal": self.goal}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Field:
        """Inverse of :meth:`to_dict`."""
        return cls(np.asarray(data["pegs"], float), int(data["start"]), int(data["goal"]))


@dataclass(frozen=True)
class RouteConfig:
    """A climbing scenario, a ``[field]`` and a ``[route]`` table (module notes).

    Attributes
    ----------
    scenario : Scenario
    field_params : FieldParams
    route : RouteParams
    """

    scenario: Scenario = field(default_factory=Scenario)
    field_params: FieldParams = field(default_factory=lambda: FieldParams(pegs=((0, 0), (1, 0))))
    route: RouteParams = field(default_factory=RouteParams)

    def build_field(self) -> Field:
        """The field of pegs (drawn when ``[field.generate]`` is given)."""
        return Field.from_params(self.field_params)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> RouteConfig:
        """Build from the TOML structure.

        Raises
        ------
        ConfigError
            Without a ``[field]`` table, on unknown sections or keys (named), or invalid values.
        """
        if not isinstance(data, Mapping):
            raise ConfigError(f"route config must be a table, got {type(data).__name__}")
        rest = dict(data)
        if "field" not in rest:
            raise ConfigError("a route config needs a [field] table (pegs, or [field.generate])")
        fp = section_from_dict("field", FieldParams, rest.pop("field"))
        rp = section_from_dict("route", RouteParams, rest.pop("route", {}))
        return cls(Scenario.from_dict(rest), fp, rp)

    @classmethod
    def from_toml(cls, path: str | Path) -> RouteConfig:
        """Read a route TOML file."""
        return cls.from_dict(read_toml(path))

    @classmethod
    def embedded(cls) -> RouteConfig:
        """The embedded field (``robustjump/data/field.toml``)."""
        text = resources.files("robustjump").joinpath("data/field.toml").read_text("utf-8")
        return cls.from_dict(parse_toml(text, "field.toml"))

    def to_dict(self) -> dict[str, Any]:
        """Plain nested dict of every parameter."""
        return {**self.scenario.to_dict(), "field": self.field_params.to_dict(),
                "route": section_to_dict(self.route)}

