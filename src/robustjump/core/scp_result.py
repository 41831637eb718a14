"""The result of the non-convex most-robust synthesis (:mod:`robustjump.core.scp`)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from robustjump.core.io import to_jsonable
from robustjump.core.plan import Plan
from robustjump.core.record import Record

__all__ = ["NonConvexResult"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class NonConvexResult(Record):
    """The most-robust window found over the curved preimage on the nonlinear model.

    Attributes
    ----------
    x0 : ndarray, shape (n,)
        First state of the window (absolute coordinates).
    u : ndarray, shape (N, m)
        Inputs, each held for ``dt``.
    states : ndarray, shape (N + 1, n)
        Nonlinear states at the control instants (adaptive DOP853 re-simulation).
    dt : float
        Control step, s.
    window_steps : int
        ``N``: every sampled continuous state of ``[0, N dt]`` is verified inside the goal
        preimage and the box.
    window_s : float
        ``N * dt``, s.
    time_in_preimage : float
        Continuous time from ``x_0`` until the nonlinear state (input held at ``u[-1]``
        after the window) leaves the goal preimage, resolved to ``resolution`` (DOP853,
        :func:`robustjump.core.windowcheck.window_time_in_goal`), s.
    min_margin : float
        Smallest ``-goal_margin`` over the sampled window.
    box : ndarray, shape (2, n)
        Neighbourhood box (rows lower, upper corner).
    init_steps : int
        Length of the initial (convex) plan.
    init_verified_steps : int
        Longest prefix of the initial plan verified on the nonlinear model (-1: none).
    init_time_in_preimage : float
        Continuous time in the preimage of the initial plan (same measure), s.
    iterations : tuple of dict
        One entry per SCP iteration: ``steps``, ``iteration``, ``merit`` (true violation
        before the step), ``candidate_merit``, ``predicted``, ``accepted``, ``trust``,
        ``lp_status``, ``verified`` (None unless checked).
    lengths : tuple of dict
        One entry per window length tried: ``steps``, ``success``, ``iterations``,
        ``warm_start``.
    verification : dict
        Final checks: ``rk4_vs_dop853`` (largest state difference at the control instants),
        ``window_check`` (:class:`~robustjump.core.windowcheck.WindowCheck` as dict),
        ``time_in_set`` (dict), ``rejected_by_final_check``, ``input_range`` (smallest and
        largest input of the window), ``input_bounds``.
    timing : dict
        Seconds: ``total``, ``lp``, ``geometry``, ``verify``.
    settings : dict
        The settings used (:class:`~robustjump.core.scp.ScpSettings` and ``max_steps``).
    resolution : float
        Time resolution of the continuous checks, s.
    """

    x0: FloatArray
    u: FloatArray
    states: FloatArray
    dt: float
    window_steps: int
    window_s: float
    time_in_preimage: float
    min_margin: float
    box: FloatArray
    init_steps: int
    init_verified_steps: int
    init_time_in_preimage: float
    iterations: tuple[dict[str, Any], ...] = ()
    lengths: tuple[dict[str, Any], ...] = ()
    verification: dict[str, Any] = field(default_factory=dict)
    timing: dict[str, float] = field(default_factory=dict)
    settings: dict[str, Any] = field(default_factory=dict)
    resolution: float = 1e-4

    @property
    def ratio_to_init(self) -> float:
        """``time_in_preimage / init_time_in_preimage`` (inf when the latter is 0)."""
        if self.init_time_in_preimage <= 0.0:
            return math.inf
        return self.time_in_preimage / self.init_time_in_preimage

    def to_trajectory(self, label: str = "non_convex") -> Plan:
        """The window as a :class:`~robustjump.core.plan.Plan`.

        It starts at ``x0``; its window is the whole plan, its detach instant the middle.
        """
        return Plan(
            dt=self.dt,
            start=self.x0,
            torque=self.u,
            states=self.states,
            window_start_index=0,
            window_steps=self.window_steps,
            label=label,
            metadata={"method": "non-convex SCP", "window_steps": self.window_steps},
        )

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict of every field."""
        return to_jsonable(
            {
                "x0": self.x0,
                "u": self.u,
                "states": self.states,
                "dt": self.dt,
                "window_steps": self.window_steps,
                "window_s": self.window_s,
                "time_in_preimage": self.time_in_preimage,
                "min_margin": self.min_margin,
                "box": self.box,
                "init_steps": self.init_steps,
                "init_verified_steps": self.init_verified_steps,
                "init_time_in_preimage": self.init_time_in_preimage,
                "ratio_to_init": self.ratio_to_init,
                "iterations": list(self.iterations),
                "lengths": list(self.lengths),
                "verification": self.verification,
                "timing": self.timing,
                "settings": self.settings,
                "resolution": self.resolution,
            }
        )

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> NonConvexResult:
        """Inverse of :meth:`to_dict`."""
        x0 = np.asarray(data["x0"], float)
        u = np.asarray(data["u"], float)
        return cls(
            x0=x0,
            u=u.reshape(u.shape[0], -1) if u.size else u.reshape(0, 1),
            states=np.asarray(data["states"], float).reshape(-1, x0.size),
            dt=float(data["dt"]),
            window_steps=int(data["window_steps"]),
            window_s=float(data["window_s"]),
            time_in_preimage=float(data["time_in_preimage"]),
            min_margin=float(data["min_margin"]),
            box=np.asarray(data["box"], float),
            init_steps=int(data["init_steps"]),
            init_verified_steps=int(data["init_verified_steps"]),
            init_time_in_preimage=float(data["init_time_in_preimage"]),
            iterations=tuple(dict(v) for v in data.get("iterations", [])),
            lengths=tuple(dict(v) for v in data.get("lengths", [])),
            verification=dict(data.get("verification", {})),
            timing={str(k): float(v) for k, v in data.get("timing", {}).items()},
            settings=dict(data.get("settings", {})),
            resolution=float(data.get("resolution", 1e-4)),
        )
