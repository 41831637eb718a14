"""The swing trajectory: a piecewise-constant torque, the states it produces, the detach instant.

A :class:`SwingTrajectory` of ``N`` control steps holds the torque ``torque[k]`` applied on
``[k dt, (k + 1) dt)`` and the states ``states[k]`` at the control instants ``k dt``
(shape ``(N + 1, 2)``, time-first).  ``states[detach_index]`` is the nominal detach state.
Steps after the detach instant describe what happens if the detach comes late: the paper
assumes the torque input does not change until the detach actually happens, so
:meth:`SwingTrajectory.extended` continues the trajectory with its last torque held.

Files
-----
JSON (:meth:`~SwingTrajectory.to_json`): one object with ``format``, ``label``, ``dt``,
``detach_index``, ``start``, ``torque``, ``states`` and free-form ``metadata``.

CSV (:meth:`~SwingTrajectory.to_csv`): a comment line
``# robustjump swing trajectory: dt=..., detach_index=..., label=...`` then the header
``t,theta,thetadot,torque`` and one row per control instant; the torque column of the last
row is empty (no torque is applied after the last instant).
"""

from __future__ import annotations

import csv
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robustjump.core.integrate import simulate
from robustjump.core.io import to_jsonable
from robustjump.errors import ConfigError, DimensionError

if TYPE_CHECKING:  # pragma: no cover
    from robustjump.climbing.robot import ClimbingRobot

__all__ = ["SwingTrajectory"]

FloatArray = NDArray[np.float64]

_FORMAT = "robustjump.swing_trajectory"
_CSV_TAG = "# robustjump swing trajectory:"


@dataclass(frozen=True, eq=False)
class SwingTrajectory:
    """A swing under piecewise-constant torque, with its detach instant.

    Parameters
    ----------
    dt : float
        Control step, s.
    start : array_like, shape (2,)
        State at instant 0; must equal ``states[0]``.
    torque : array_like, shape (N,)
        Torque held on each control interval, N m.
    states : array_like, shape (N + 1, 2)
        States at the control instants.
    detach_index : int
        Index of the nominal detach instant, ``0 <= detach_index <= N``.
    label : str
        Short name (e.g. ``"arbitrary"``).
    metadata : dict
        Free-form JSON-serialisable information (how the trajectory was made); not part
        of equality.
    """

    dt: float
    start: FloatArray
    torque: FloatArray
    states: FloatArray
    detach_index: int
    label: str = ""
    metadata: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        dt = float(self.dt)
        if not math.isfinite(dt) or dt <= 0.0:
            raise ConfigError(f"dt must be a finite number > 0, got {self.dt!r}")
        start = np.array(self.start, dtype=float)
        if start.shape != (2,):
            raise DimensionError(f"start must have shape (2,), got {start.shape}")
        torque = np.array(self.torque, dtype=float)
        if torque.ndim != 1:
            raise DimensionError(f"torque must have shape (N,), got {torque.shape}")
        n = torque.size
        states = np.array(self.states, dtype=float)
        if states.shape != (n + 1, 2):
            raise DimensionError(
                f"states must have shape ({n + 1}, 2) for {n} torques, got {states.shape}"
            )
        for name, arr in (("start", start), ("torque", torque), ("states", states)):
            if not np.all(np.isfinite(arr)):
                raise ConfigError(f"{name} must be finite")
        if not np.allclose(start, states[0], rtol=0.0, atol=1e-9):
            raise ConfigError(f"start {start} must equal states[0] {states[0]}")
        di = self.detach_index
        if isinstance(di, bool) or not isinstance(di, (int, np.integer)) or not 0 <= di <= n:
            raise ConfigError(f"detach_index must be an integer in [0, {n}], got {di!r}")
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
        object.__setattr__(self, "detach_index", int(di))

    # ------------------------------------------------------------------ values
    def __eq__(self, other: object) -> bool:
        if not isinstance(other, SwingTrajectory):
            return NotImplemented
        return (
            self.dt == other.dt
            and self.detach_index == other.detach_index
            and self.label == other.label
            and np.array_equal(self.start, other.start)
            and np.array_equal(self.torque, other.torque)
            and np.array_equal(self.states, other.states)
        )

    __hash__ = None  # type: ignore[assignment]

    @property
    def n_steps(self) -> int:
        """Number of control steps ``N``."""
        return int(self.torque.size)

    @property
    def times(self) -> FloatArray:
        """Control instants ``k dt``, shape (N + 1,)."""
        return self.dt * np.arange(self.n_steps + 1)

    @property
    def detach_time(self) -> float:
        """Time of the nominal detach instant, s."""
        return self.detach_index * self.dt

    @property
    def detach_state(self) -> FloatArray:
        """``states[detach_index]``."""
        return self.states[self.detach_index]

    @property
    def duration(self) -> float:
        """Total duration ``N dt``, s."""
        return self.n_steps * self.dt

    def max_abs_torque(self) -> float:
        """Largest torque magnitude, N m (0 for an empty trajectory)."""
        return float(np.max(np.abs(self.torque))) if self.n_steps else 0.0

    # ------------------------------------------------------------------ derived trajectories
    def extended(self, robot: ClimbingRobot, max_window: float) -> SwingTrajectory:
        """Continue past the detach instant with the last torque held.

        Until the detach actually happens the torque input does not change (the paper's
        assumption), so a late detach is evaluated on this continuation.  Steps are
        appended, each with the torque ``torque[-1]``, until the trajectory reaches
        ``max_window`` seconds after the detach instant; the appended states are
        integrated with the nonlinear model from ``states[-1]``.  A trajectory already
        that long is returned unchanged.

        Parameters
        ----------
        robot : ClimbingRobot
            The model used for the appended states.
        max_window : float
            Time after the detach instant the trajectory must cover, s (e.g.
            ``scenario.synthesis.max_window``).
        """
        max_window = float(max_window)
        if not math.isfinite(max_window) or max_window < 0.0:
            raise ConfigError(f"max_window must be a finite number >= 0, got {max_window}")
        if self.n_steps == 0:
            raise ConfigError("cannot extend a trajectory without torques: no last torque")
        wanted = self.detach_index + int(math.floor(max_window / self.dt + 1e-9))
        extra = wanted - self.n_steps
        if extra <= 0:
            return self
        tail_u = np.full(extra, self.torque[-1])
        tail = simulate(robot, self.states[-1], tail_u, self.dt).states
        return SwingTrajectory(
            dt=self.dt,
            start=self.start,
            torque=np.concatenate([self.torque, tail_u]),
            states=np.concatenate([self.states, tail[1:]]),
            detach_index=self.detach_index,
            label=self.label,
            metadata=dict(self.metadata),
        )

    def resimulated(self, robot: ClimbingRobot) -> SwingTrajectory:
        """The same start and torques with every state re-integrated by the nonlinear model."""
        states = simulate(robot, self.start, self.torque, self.dt).states
        return SwingTrajectory(
            self.dt,
            self.start,
            self.torque,
            states,
            self.detach_index,
            self.label,
            dict(self.metadata),
        )

    def truncated(self, n_steps: int) -> SwingTrajectory:
        """The first ``n_steps`` steps (``detach_index <= n_steps <= N``)."""
        if not self.detach_index <= n_steps <= self.n_steps:
            raise ConfigError(
                f"n_steps must be in [{self.detach_index}, {self.n_steps}], got {n_steps}"
            )
        return SwingTrajectory(
            self.dt,
            self.start,
            self.torque[:n_steps],
            self.states[: n_steps + 1],
            self.detach_index,
            self.label,
            dict(self.metadata),
        )

    # ------------------------------------------------------------------ JSON
    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (see the module docstring for the layout)."""
        return {
            "format": _FORMAT,
            "label": self.label,
            "dt": self.dt,
            "detach_index": self.detach_index,
            "start": self.start.tolist(),
            "torque": self.torque.tolist(),
            "states": self.states.tolist(),
            "metadata": to_jsonable(self.metadata),
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> SwingTrajectory:
        """Inverse of :meth:`to_dict`."""
        if not isinstance(data, dict):
            raise ConfigError(f"trajectory must be a JSON object, got {type(data).__name__}")
        fmt = data.get("format", _FORMAT)
        if fmt != _FORMAT:
            raise ConfigError(f"format must be {_FORMAT!r}, got {fmt!r}")
        missing = [k for k in ("dt", "detach_index", "start", "torque", "states") if k not in data]
        if missing:
            raise ConfigError(f"trajectory is missing the key {missing[0]!r}")
        torque = np.asarray(data["torque"], dtype=float).reshape(-1)
        states = np.asarray(data["states"], dtype=float).reshape(-1, 2)
        return cls(
            dt=data["dt"],
            start=data["start"],
            torque=torque,
            states=states,
            detach_index=data["detach_index"],
            label=data.get("label", ""),
            metadata=dict(data.get("metadata") or {}),
        )

    def to_json(self, path: str | Path) -> None:
        """Write :meth:`to_dict` as indented JSON (floats round-trip exactly)."""
        Path(path).write_text(json.dumps(self.to_dict(), indent=2) + "\n", "utf-8")

    @classmethod
    def from_json(cls, path: str | Path) -> SwingTrajectory:
        """Read a file written by :meth:`to_json`."""
        path = Path(path)
        try:
            data = json.loads(path.read_text("utf-8"))
        except OSError as err:
            raise ConfigError(f"cannot read trajectory file {str(path)!r}: {err.strerror}") from err
        except json.JSONDecodeError as err:
            raise ConfigError(f"trajectory file {str(path)!r} is not valid JSON: {err}") from err
        return cls.from_dict(data)

    # ------------------------------------------------------------------ CSV
    def to_csv(self, path: str | Path) -> None:
        """Write one row per control instant: ``t, theta, thetadot, torque``."""
        label = self.label.replace("\n", " ")
        with Path(path).open("w", newline="", encoding="utf-8") as fh:
            fh.write(
                f"{_CSV_TAG} dt={self.dt!r}, detach_index={self.detach_index}, label={label}\n"
            )
            w = csv.writer(fh)
            w.writerow(["t", "theta", "thetadot", "torque"])
            for k in range(self.n_steps + 1):
                tau = repr(float(self.torque[k])) if k < self.n_steps else ""
                th, om = self.states[k]
                w.writerow([repr(k * self.dt), repr(float(th)), repr(float(om)), tau])

    @classmethod
    def from_csv(cls, path: str | Path) -> SwingTrajectory:
        """Read a file written by :meth:`to_csv`.

        Without the leading comment line, ``dt`` is taken from the time column and the
        detach instant is the last row.
        """
        path = Path(path)
        try:
            text = path.read_text("utf-8")
        except OSError as err:
            raise ConfigError(f"cannot read trajectory file {str(path)!r}: {err.strerror}") from err
        lines = text.splitlines()
        meta: dict[str, str] = {}
        if lines and lines[0].startswith(_CSV_TAG):
            for part in lines.pop(0)[len(_CSV_TAG) :].split(",", 2):
                key, _, val = part.strip().partition("=")
                meta[key] = val
        rows = list(csv.reader(lines))
        if not rows or [c.strip() for c in rows[0]] != ["t", "theta", "thetadot", "torque"]:
            raise ConfigError(f"{str(path)!r}: expected the header t,theta,thetadot,torque")
        body = [r for r in rows[1:] if r]
        if not body:
            raise ConfigError(f"{str(path)!r}: no data rows")
        try:
            t = np.array([float(r[0]) for r in body])
            states = np.array([[float(r[1]), float(r[2])] for r in body])
            torque = np.array([float(r[3]) for r in body[:-1]])
        except (ValueError, IndexError) as err:
            raise ConfigError(f"{str(path)!r}: malformed row: {err}") from err
        try:
            dt = float(meta["dt"]) if "dt" in meta else None
            di = int(meta["detach_index"]) if "detach_index" in meta else torque.size
        except ValueError as err:
            raise ConfigError(f"{str(path)!r}: malformed comment line: {err}") from err
        if dt is None:
            if t.size < 2:
                raise ConfigError(f"{str(path)!r}: cannot infer dt from a single row")
            dt = float(t[1] - t[0])
        if not np.allclose(t, dt * np.arange(t.size), rtol=0.0, atol=1e-9 * max(1.0, t[-1])):
            raise ConfigError(f"{str(path)!r}: the t column is not evenly spaced by dt = {dt}")
        return cls(dt, states[0], torque, states, di, meta.get("label", ""))

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_torque(
        cls,
        robot: ClimbingRobot,
        start: ArrayLike,
        torque: ArrayLike,
        dt: float,
        detach_index: int | None = None,
        label: str = "",
        metadata: dict[str, Any] | None = None,
    ) -> SwingTrajectory:
        """Integrate the nonlinear model under ``torque`` from ``start``.

        ``detach_index`` defaults to the last instant.
        """
        sim = simulate(robot, start, torque, dt)
        u = sim.u[:, 0]
        n = u.size
        return cls(
            dt,
            sim.states[0],
            u,
            sim.states,
            n if detach_index is None else detach_index,
            label,
            dict(metadata or {}),
        )
