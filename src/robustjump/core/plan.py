"""The plan: a piecewise-constant input, the states it produces, and a transition window.

A :class:`Plan` of ``N`` control steps, for a system of ``n`` states and ``m`` inputs, holds
the input ``torque[k]`` (shape ``(N, m)``) applied on ``[k dt, (k + 1) dt)`` and the states
``states[k]`` at the control instants ``k dt`` (shape ``(N + 1, n)``, time-first).  The
transition (for the climber: the detach) should happen within the window of control
instants ``window_start_index .. window_start_index + window_steps``; a plan with a single
transition instant has ``window_steps = 0``.  It is commanded at the middle of the window
(:attr:`Plan.detach_time`).  Steps after the window describe what happens if the transition
comes late: the input does not change until the transition actually happens, so
:meth:`Plan.extended` continues the plan with its last input held.

The same object travels from the planner through synthesis and validation to the report.

Files
-----
:meth:`~Plan.save` and :meth:`~Plan.load` choose the file format by the suffix
(:mod:`robustjump.core.record`).

JSON (``.json``): one object with ``format`` (``"robustjump.plan"``), ``label``,
``dt``, ``window_start_index``, ``window_steps``, ``state_names``, ``input_names``,
``start``, ``torque`` (one row of ``m`` numbers per step), ``states`` and free-form
``metadata``.

CSV (``.csv``, :meth:`~Plan.to_csv`): a comment line
``# robustjump plan: dt=..., window_start_index=..., window_steps=..., label=...`` then the
header ``t``, one column per state, one per input, and one row per control instant; the
input columns of the last row are empty (no input is applied after the last instant).

Both readers also accept the files of earlier versions (format
``"robustjump.swing_trajectory"``, CSV comment ``# robustjump swing trajectory: dt=...,
detach_index=..., label=...``): their detach instant becomes a window of 0 steps.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robustjump.core import checks, integrate, limits
from robustjump.core.io import read_text_file, to_jsonable
from robustjump.core.maneuver import Maneuver
from robustjump.core.record import Record
from robustjump.errors import ConfigError, DimensionError, shorten

__all__ = ["Plan"]

FloatArray = NDArray[np.float64]

FORMAT = "robustjump.plan"
#: Format name of the files written before the plan type was shared by every system.
LEGACY_FORMAT = "robustjump.swing_trajectory"
CSV_TAG = "# robustjump plan:"
LEGACY_CSV_TAG = "# robustjump swing trajectory:"


def _names(values: Any, name: str, size: int) -> tuple[str, ...]:
    out = tuple(values)
    if out and (len(out) != size or not all(isinstance(v, str) and v for v in out)):
        raise ConfigError(f"{name} must be {size} non-empty strings, got {list(out)!r}")
    return out


@dataclass(frozen=True, eq=False)
class Plan(Record):
    """A planned motion under a piecewise-constant input, with its transition window.

    Parameters
    ----------
    dt : float
        Control step, s.
    start : array_like, shape (n,)
        State at instant 0; must equal ``states[0]``.
    torque : array_like, shape (N, m)
        Input held on each control interval (``(N,)`` is read as ``m = 1``).
    states : array_like, shape (N + 1, n)
        States at the control instants.
    window_start_index : int
        First control instant of the transition window.
    window_steps : int
        Length of the window in steps (0: a single transition instant);
        ``window_start_index + window_steps <= N``.
    label : str
        Short name (e.g. ``"arbitrary"``).
    metadata : dict
        Free-form JSON-serialisable information (how the plan was made).
    state_names, input_names : tuple of str
        Column names of the files (the system's names); empty: ``x0..``, ``u0..``.

    Notes
    -----
    Equality compares ``dt``, the window, ``label`` and the arrays; names and metadata
    describe the plan and are not compared.
    """

    dt: float
    start: FloatArray
    torque: FloatArray
    states: FloatArray
    window_start_index: int
    window_steps: int = 0
    label: str = ""
    metadata: dict[str, Any] = field(default_factory=dict)
    state_names: tuple[str, ...] = ()
    input_names: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        dt = checks.step_length(self.dt)
        states = checks.array(self.states, "states")
        if states.ndim != 2 or states.shape[1] < 1:
            raise DimensionError(f"states must have shape (N + 1, n), got {states.shape}")
        n = states.shape[1]
        start = checks.array(self.start, "start", (n,))
        torque = checks.array(self.torque, "torque")
        if torque.ndim == 1:
            torque = torque[:, None]
        if torque.ndim != 2 or torque.shape[0] < 1 or torque.shape[1] < 1:
            raise DimensionError(
                f"torque must be an (N, m) array with N >= 1, got shape {np.shape(self.torque)}"
            )
        steps = torque.shape[0]
        if states.shape[0] != steps + 1:
            raise DimensionError(
                f"states must have shape ({steps + 1}, {n}) for {steps} input steps, "
                f"got {states.shape}"
            )
        if not np.allclose(start, states[0], rtol=0.0, atol=1e-9):
            raise ConfigError(f"start {start} must equal states[0] {states[0]}")
        w0 = checks.integer(self.window_start_index, "window_start_index", 0, steps)
        w = checks.integer(self.window_steps, "window_steps", 0, steps - w0)
        if not isinstance(self.label, str):
            raise ConfigError(f"label must be a string, got {type(self.label).__name__}")
        if not isinstance(self.metadata, dict):
            raise ConfigError(f"metadata must be a dict, got {type(self.metadata).__name__}")
        for arr in (start, torque, states):
            arr.setflags(write=False)
        object.__setattr__(self, "dt", dt)
        object.__setattr__(self, "start", start)
        object.__setattr__(self, "torque", torque)
        object.__setattr__(self, "states", states)
        object.__setattr__(self, "window_start_index", w0)
        object.__setattr__(self, "window_steps", w)
        object.__setattr__(self, "state_names", _names(self.state_names, "state_names", n))
        object.__setattr__(
            self, "input_names", _names(self.input_names, "input_names", torque.shape[1])
        )

    # ------------------------------------------------------------------ values
    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Plan):
            return NotImplemented
        return (
            self.dt == other.dt
            and self.window_start_index == other.window_start_index
            and self.window_steps == other.window_steps
            and self.label == other.label
            and np.array_equal(self.start, other.start)
            and np.array_equal(self.torque, other.torque)
            and np.array_equal(self.states, other.states)
        )

    __hash__ = None  # type: ignore[assignment]

    @property
    def state_dim(self) -> int:
        """Number of states ``n``."""
        return int(self.states.shape[1])

    @property
    def input_dim(self) -> int:
        """Number of inputs ``m``."""
        return int(self.torque.shape[1])

    @property
    def n_steps(self) -> int:
        """Number of control steps ``N``."""
        return int(self.torque.shape[0])

    @property
    def times(self) -> FloatArray:
        """Control instants ``k dt``, shape (N + 1,)."""
        return self.dt * np.arange(self.n_steps + 1, dtype=float)

    @property
    def duration(self) -> float:
        """Total duration ``N dt``, s."""
        return self.n_steps * self.dt

    @property
    def window_end_index(self) -> int:
        """Last control instant of the window, ``window_start_index + window_steps``."""
        return self.window_start_index + self.window_steps

    @property
    def window_duration(self) -> float:
        """Length of the window, s."""
        return self.window_steps * self.dt

    @property
    def detach_index(self) -> int:
        """Control instant at the middle of the window (rounded down)."""
        return self.window_start_index + self.window_steps // 2

    @property
    def detach_time(self) -> float:
        """Commanded transition instant: the middle of the window, s after ``start``."""
        return (self.window_start_index + 0.5 * self.window_steps) * self.dt

    @property
    def detach_state(self) -> FloatArray:
        """``states[detach_index]``."""
        return self.states[self.detach_index]

    def max_abs_torque(self) -> float:
        """Largest input magnitude over every step and coordinate."""
        return float(np.max(np.abs(self.torque)))

    def torque_sequence(self, steps: int) -> FloatArray:
        """The input of the first ``steps`` steps, shape (steps, m), the last one held."""
        if steps <= self.n_steps:
            return np.array(self.torque[:steps])
        tail = np.repeat(self.torque[-1:], steps - self.n_steps, axis=0)
        return np.concatenate([self.torque, tail])

    def _replace(self, torque: FloatArray, states: FloatArray, system: Maneuver | None = None
                 ) -> Plan:
        names = self.state_names or (tuple(system.state_names) if system is not None else ())
        inputs = self.input_names or (tuple(system.input_names) if system is not None else ())
        return Plan(self.dt, states[0], torque, states, self.window_start_index,
                    self.window_steps, self.label, dict(self.metadata), names, inputs)

    # ------------------------------------------------------------------ derived plans
    def extended(self, system: Maneuver, max_window: float) -> Plan:
        """Continue past the transition instant with the last input held.

        Until the transition actually happens the input does not change, so a late
        transition is evaluated on this continuation.  Steps are appended, each with the
        input ``torque[-1]``, until the plan reaches ``max_window`` seconds after
        :attr:`detach_index`; the appended states are integrated with the nonlinear model
        (:func:`robustjump.core.integrate.simulate`) from ``states[-1]``.  A plan already
        that long is returned unchanged.

        Parameters
        ----------
        system : Maneuver
            The model of the appended states.
        max_window : float
            Time after the transition instant the plan must cover, s.
        """
        max_window = checks.non_negative(max_window, "max_window")
        wanted = self.detach_index + int(math.floor(max_window / self.dt + 1e-9))
        extra = wanted - self.n_steps
        if extra <= 0:
            return self
        limits.require("max_window (steps of the held continuation)", count=extra,
                       nbytes=extra * 64.0 * (self.state_dim + self.input_dim),
                       seconds=extra * 2e-4)
        tail_u = np.repeat(self.torque[-1:], extra, axis=0)
        tail = integrate.simulate(system, self.states[-1], tail_u, self.dt).states
        return self._replace(
            np.concatenate([self.torque, tail_u]), np.concatenate([self.states, tail[1:]]),
            system,
        )

    def resimulated(self, system: Maneuver) -> Plan:
        """The same start and inputs with every state re-integrated by the nonlinear model."""
        states = integrate.simulate(system, self.start, self.torque, self.dt).states
        return self._replace(np.array(self.torque), states, system)

    def truncated(self, n_steps: int) -> Plan:
        """The first ``n_steps`` steps (``window_end_index <= n_steps <= N``)."""
        if isinstance(n_steps, bool) or not self.window_end_index <= n_steps <= self.n_steps:
            raise ConfigError(
                f"n_steps must be in [{self.window_end_index}, {self.n_steps}], got {n_steps}"
            )
        return self._replace(self.torque[:n_steps], self.states[: n_steps + 1])

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_inputs(
        cls,
        system: Maneuver,
        start: ArrayLike,
        torque: ArrayLike,
        dt: float,
        window_start_index: int | None = None,
        window_steps: int = 0,
        label: str = "",
        metadata: dict[str, Any] | None = None,
    ) -> Plan:
        """Integrate the nonlinear model under ``torque`` from ``start``.

        Parameters
        ----------
        system : Maneuver
        start : array_like, shape (n,)
        torque : array_like, shape (N, m) (or (N,) when ``m = 1``)
        dt : float
        window_start_index : int, optional
            Defaults to ``N - window_steps`` (the window ends at the last instant).
        window_steps : int
        label : str
        metadata : dict, optional
        """
        u = integrate.inputs_array(system, torque, "torque")
        sim = integrate.simulate(system, start, u, dt)
        w = checks.integer(window_steps, "window_steps")
        w0 = u.shape[0] - w if window_start_index is None else window_start_index
        return cls(dt, sim.states[0], sim.u, sim.states, w0, w, label, dict(metadata or {}),
                   tuple(system.state_names), tuple(system.input_names))

    # ------------------------------------------------------------------ dicts
    def compact_dict(self) -> dict[str, Any]:
        """The plan without its states: ``dt``, ``start``, ``torque``, the window.

        This is what ``summary.json`` stores per plan; ``torque`` is a flat list when
        ``m = 1``.  :meth:`from_compact` reads it back.
        """
        torque = self.torque[:, 0] if self.input_dim == 1 else self.torque
        return {
            "dt": self.dt,
            "start": [float(v) for v in self.start],
            "torque": torque.tolist(),
            "window_start_index": self.window_start_index,
            "window_steps": self.window_steps,
        }

    @classmethod
    def from_compact(
        cls, system: Maneuver, data: dict[str, Any], label: str = "", where: str = ""
    ) -> Plan:
        """A plan from :meth:`compact_dict` (e.g. a ``summary.json`` entry), states integrated.

        Parameters
        ----------
        system : Maneuver
        data : dict
        label : str
        where : str
            How error messages name the entry (default ``plan '<label>'``).

        Raises
        ------
        ConfigError
            If a key is missing or a value is invalid; the message names the entry.
        """
        where = where or f"plan {label!r}"
        if not isinstance(data, dict):
            raise ConfigError(f"{where} must be a table, got {type(data).__name__}")
        keys = ("dt", "start", "torque", "window_start_index", "window_steps")
        missing = [k for k in keys if data.get(k) is None]
        if missing:
            raise ConfigError(f"{where} lacks {', '.join(missing)} (or they are null)")
        dt = checks.step_length(data["dt"], f"{where}.dt")
        start = checks.state(data["start"], system.state_dim, f"{where}.start")
        torque = checks.array(data["torque"], f"{where}.torque")
        if torque.ndim not in (1, 2) or torque.shape[0] < 1:
            raise ConfigError(f"{where}.torque must be a non-empty list of inputs (N or "
                              f"N x m), got shape {torque.shape}")
        w0 = checks.integer(data["window_start_index"], f"{where}.window_start_index", 0,
                            max(torque.shape[0], 0))
        w = checks.integer(data["window_steps"], f"{where}.window_steps", 0,
                           max(torque.shape[0] - w0, 0))
        try:
            return cls.from_inputs(system, start, torque, dt, w0, w, label)
        except (ConfigError, DimensionError, TypeError, ValueError) as err:
            raise ConfigError(f"{where}: {shorten(str(err), 200)}") from err

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (see the module docstring for the layout)."""
        return {
            "format": FORMAT,
            "label": self.label,
            "dt": self.dt,
            "window_start_index": self.window_start_index,
            "window_steps": self.window_steps,
            "state_names": list(self.state_names),
            "input_names": list(self.input_names),
            "start": self.start.tolist(),
            "torque": self.torque.tolist(),
            "states": self.states.tolist(),
            "metadata": to_jsonable(self.metadata),
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Plan:
        """Inverse of :meth:`to_dict` (also reads the earlier swing-trajectory layout)."""
        if not isinstance(data, dict):
            raise ConfigError(f"plan must be a JSON object, got {type(data).__name__}")
        fmt = data.get("format", FORMAT)
        if fmt not in (FORMAT, LEGACY_FORMAT):
            raise ConfigError(f"format must be {FORMAT!r}, got {fmt!r}")
        window = ("detach_index",) if fmt == LEGACY_FORMAT else ("window_start_index",)
        missing = [k for k in ("dt", "start", "torque", "states", *window) if k not in data]
        if missing:
            raise ConfigError(f"plan is missing the key {missing[0]!r}")
        states = np.asarray(data["states"], dtype=float)
        start = np.asarray(data["start"], dtype=float)
        if states.ndim == 1:
            states = states.reshape(-1, start.size or 1)
        if fmt == LEGACY_FORMAT:
            w0, w = data["detach_index"], 0
        else:
            w0, w = data["window_start_index"], data.get("window_steps", 0)
        return cls(
            dt=data["dt"],
            start=start,
            torque=np.asarray(data["torque"], dtype=float),
            states=states,
            window_start_index=w0,
            window_steps=w,
            label=data.get("label", ""),
            metadata=dict(data.get("metadata") or {}),
            state_names=tuple(data.get("state_names") or ()),
            input_names=tuple(data.get("input_names") or ()),
        )

    # ------------------------------------------------------------------ files
    RECORD_FORMAT = FORMAT
    RECORD_LEGACY_FORMATS = (LEGACY_FORMAT,)
    RECORD_SUFFIXES = (".csv",)

    def column_names(self) -> tuple[list[str], list[str]]:
        """State and input column names of the CSV file."""
        states = list(self.state_names) or [f"x{i}" for i in range(self.state_dim)]
        inputs = list(self.input_names) or [f"u{i}" for i in range(self.input_dim)]
        return states, inputs

    def to_csv(self, path: str | Path) -> None:
        """Write one row per control instant: ``t``, the states, the inputs."""
        label = self.label.replace("\n", " ")
        names, inputs = self.column_names()
        with Path(path).open("w", newline="", encoding="utf-8") as fh:
            fh.write(
                f"{CSV_TAG} dt={self.dt!r}, window_start_index={self.window_start_index}, "
                f"window_steps={self.window_steps}, label={label}\n"
            )
            w = csv.writer(fh)
            w.writerow(["t", *names, *inputs])
            for k in range(self.n_steps + 1):
                u = ([repr(float(v)) for v in self.torque[k]] if k < self.n_steps
                     else [""] * self.input_dim)
                w.writerow([repr(k * self.dt), *(repr(float(v)) for v in self.states[k]), *u])

    @classmethod
    def from_csv(cls, path: str | Path) -> Plan:
        """Read a file written by :meth:`to_csv`.

        The input columns are those left empty in the last row.  Without the leading
        comment line, ``dt`` is taken from the time column and the window is the last
        instant.
        """
        path = Path(path)
        where = repr(shorten(str(path)))
        text = read_text_file(path, f"plan file {where}")
        lines = text.splitlines()
        meta: dict[str, str] = {}
        for tag, parts in ((CSV_TAG, 3), (LEGACY_CSV_TAG, 2)):
            if lines and lines[0].startswith(tag):
                for part in lines.pop(0)[len(tag):].split(",", parts):
                    key, _, val = part.strip().partition("=")
                    meta[key] = val
                break
        rows = [r for r in csv.reader(lines) if r]
        if len(rows) < 3 or [c.strip() for c in rows[0][:1]] != ["t"]:
            raise ConfigError(
                f"{where}: expected the header t,<states>,<inputs> and at least two rows"
            )
        header = [c.strip() for c in rows[0]]
        body = rows[1:]
        m = 0
        while m < len(header) and body[-1][len(header) - 1 - m].strip() == "":
            m += 1
        n = len(header) - 1 - m
        if m < 1 or n < 1 or any(len(r) != len(header) for r in body):
            raise ConfigError(
                f"{where}: expected the header t,<states>,<inputs>, every row as long, and "
                "the input columns of the last row empty"
            )
        try:
            t = np.array([float(r[0]) for r in body])
            states = np.array([[float(v) for v in r[1 : 1 + n]] for r in body])
            torque = np.array([[float(v) for v in r[1 + n :]] for r in body[:-1]])
        except ValueError as err:
            raise ConfigError(f"{where}: malformed row: {err}") from err
        try:
            dt = float(meta["dt"]) if "dt" in meta else None
            if "detach_index" in meta:
                w0, w = int(meta["detach_index"]), 0
            else:
                w = int(meta.get("window_steps", 0))
                w0 = int(meta["window_start_index"]) if "window_start_index" in meta \
                    else torque.shape[0] - w
        except ValueError as err:
            raise ConfigError(f"{where}: malformed comment line: {err}") from err
        if dt is None:
            dt = float(t[1] - t[0])
        if not np.allclose(t, dt * np.arange(t.size), rtol=0.0, atol=1e-9 * max(1.0, t[-1])):
            raise ConfigError(f"{where}: the t column is not evenly spaced by dt = {dt}")
        return cls(dt, states[0], torque, states, w0, w, meta.get("label", ""),
                   state_names=tuple(header[1 : 1 + n]), input_names=tuple(header[1 + n :]))
