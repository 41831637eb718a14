r"""Can the swing reach a detach state at all?  Decided before the randomized planner runs.

:func:`decide_reachability` answers for a start state, a target state (both
:math:`(\theta, \dot\theta)`, the angle taken modulo :math:`2\pi`), the torque limit, the
planner's rate bound :math:`|\dot\theta| <` ``planner.thetadot_limit`` and the swing
horizon ``planner.max_duration`` = :math:`T`, with one of three outcomes:

``"unreachable"``, with a proof.  With :math:`I = mL^2` and the energy
:math:`E = \tfrac12 I\dot\theta^2 + mgL\sin\theta` (eq. 8 gives
:math:`\dot E = \tau\dot\theta`), any swing of at most :math:`T` under
:math:`|\tau| \le \tau_{max}` satisfies

* :math:`|\dot\theta| < \dot\theta_{lim}` at the target (the planner's own bound),
* :math:`|E_{target} - E_{start}| \le \tau_{max}\,\dot\theta_{lim}\,T`, since
  :math:`|\dot E| \le \tau_{max} |\dot\theta|`,
* :math:`|\sqrt{F_{target}} - \sqrt{F_{start}}| \le \tau_{max} T / (L\sqrt{2m})` with
  :math:`F = E + mgL \ge 0`: :math:`|\dot\theta| \le \sqrt{2F/I}`, hence
  :math:`|\dot F| \le \tau_{max}\sqrt{2F/I}` and
  :math:`|\tfrac{d}{dt}\sqrt F| \le \tau_{max}/\sqrt{2I}` (the sharper bound for weak
  torques).

A target that violates one of them is unreachable; the reason gives the numbers.

``"reachable"``, with a witness.  A deterministic breadth-first search on the cylinder
:math:`(\theta \bmod 2\pi, \dot\theta)`, cut into ``planner.reach_grid`` cells: from each
newly reached cell's representative (a state reached exactly from the start) the torques
:math:`-0.8\,\tau_{max}, 0, 0.8\,\tau_{max}` (the margin leaves the exact-arrival steering
room in both directions) are each held for at least ``planner.reach_hold_steps`` steps of
``dt``, then until the state leaves its cell (RK4, ``planner.substeps`` per step, the rate
bound and the horizon checked at every step); a state that enters a cell not reached
before becomes that cell's representative.  The search first keeps to the unwrapped
angles of :func:`direct_window` and the target's own angle (a witness with no turn), then
searches the whole cylinder.  The first
state within the goal tolerance of any :math:`2\pi`-equivalent of the target ends the
search; its torque sequence, re-simulated with the adaptive integrator of
:func:`robustjump.core.integrate.simulate`, is the witness (it ends within the goal
tolerance of the target plus :math:`2\pi k`, ``k`` = ``Reachability.turns``).

``"undecided"`` otherwise: the search covered the cells it could reach within the horizon
without coming within the tolerance, which proves nothing (the grid keeps one state per
cell).  The closest approach of the search is recorded in every case.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robustjump.climbing.preimage import nominal_state
from robustjump.climbing.robot import ClimbingRobot
from robustjump.climbing.scenario import PlannerParams, Scenario
from robustjump.core import checks, integrate
from robustjump.core.record import Record

__all__ = [
    "STATUSES",
    "Reachability",
    "decide_reachability",
    "direct_window",
    "energy_proof",
    "reachability",
]

FloatArray = NDArray[np.float64]

#: The outcomes of :func:`decide_reachability`.
STATUSES: tuple[str, ...] = ("reachable", "unreachable", "undecided")

TWO_PI = 2.0 * math.pi


def _wrap(angle: Any) -> Any:
    """Angle(s) in ``[-pi, pi)``."""
    return (np.asarray(angle, float) + math.pi) % TWO_PI - math.pi


def _energy(robot: ClimbingRobot, x: FloatArray) -> float:
    """Swing energy ``I thetadot^2 / 2 + m g L sin(theta)``, J."""
    return float(
        0.5 * robot.inertia * x[1] ** 2 + robot.mass * robot.gravity * robot.length * math.sin(x[0])
    )


def energy_proof(
    robot: ClimbingRobot,
    start: ArrayLike,
    target: ArrayLike,
    *,
    horizon: float,
    thetadot_limit: float,
) -> str | None:
    """The reason why no swing of at most ``horizon`` s reaches ``target``, or ``None``.

    Parameters
    ----------
    robot : ClimbingRobot
        Model; ``robot.torque_limit`` bounds the torques.
    start, target : array_like, shape (2,)
        Start and target states ``(theta, thetadot)``.
    horizon : float
        Longest swing considered, s.
    thetadot_limit : float
        Bound on ``|thetadot|`` along the swing, rad/s.

    Returns
    -------
    str or None
        A sentence with the numbers of the violated necessary condition (see the module
        notes), or ``None`` when none is violated (which proves nothing).
    """
    checks.instance(robot, "robot", ClimbingRobot)
    xs = checks.state(start, 2, "start")
    xt = checks.state(target, 2, "target")
    horizon = checks.positive(horizon, "horizon")
    thetadot_limit = checks.positive(thetadot_limit, "thetadot_limit")
    tau = float(robot.torque_limit)
    for name, x in (("target", xt), ("start", xs)):
        if abs(x[1]) >= thetadot_limit:
            return (
                f"the {name} rate |thetadot| = {abs(x[1]):.4g} rad/s is not below "
                f"planner.thetadot_limit = {thetadot_limit:g} rad/s"
            )
    e_s, e_t = _energy(robot, xs), _energy(robot, xt)
    power = tau * thetadot_limit
    if abs(e_t - e_s) > power * horizon:
        return (
            f"the target's energy {e_t:.4g} J differs from the start's {e_s:.4g} J by "
            f"{abs(e_t - e_s):.4g} J, but |dE/dt| = |tau thetadot| <= {tau:g} N m x "
            f"{thetadot_limit:g} rad/s = {power:.4g} W allows at most {power * horizon:.4g} J "
            f"in planner.max_duration = {horizon:g} s"
        )
    floor_e = robot.mass * robot.gravity * robot.length
    root_s, root_t = math.sqrt(max(e_s + floor_e, 0.0)), math.sqrt(max(e_t + floor_e, 0.0))
    rate = tau / math.sqrt(2.0 * robot.inertia)
    if abs(root_t - root_s) > rate * horizon:
        return (
            f"sqrt(E + m g L) is {root_t:.4g} at the target and {root_s:.4g} at the start, "
            f"but |d sqrt(E + m g L)/dt| <= tau_max / sqrt(2 I) = {rate:.4g} per s allows a "
            f"change of at most {rate * horizon:.4g} in planner.max_duration = {horizon:g} s "
            f"(torque limit {tau:g} N m)"
        )
    return None


@dataclass(frozen=True, eq=False)
class Reachability(Record):
    """Whether a detach state can be reached, and why (see the module notes).

    Attributes
    ----------
    status : {"reachable", "unreachable", "undecided"}
        The outcome.
    reason : str
        One sentence with the numbers: the proof, the witness, or what the search covered.
    start, target : ndarray, shape (2,)
        The states asked about.
    horizon, dt, torque_limit, thetadot_limit : float
        The swing horizon (s), control step (s), torque bound (N m) and rate bound (rad/s).
    witness_torque : ndarray, shape (N,)
        A torque per step of ``dt`` reaching the target's tolerance (empty unless
        reachable).
    witness_end : ndarray, shape (2,)
        Where the witness ends, re-simulated (unwrapped angle; NaN without a witness).
    witness_distance : float
        Normalised distance (1 = the goal tolerance) of ``witness_end`` to
        ``target + (2 pi turns, 0)`` (NaN without a witness).
    turns : int
        The witness ends near ``target[0] + 2 pi turns`` (0 without a witness).
    closest_state : ndarray, shape (2,)
        State of the search closest to any 2 pi-equivalent of the target.
    closest_distance : float
        Its normalised distance.
    cells_reached : int
        Grid cells the search reached (0 when it did not run).
    elapsed : float
        Wall time of the decision, s.
    """

    status: str
    reason: str
    start: FloatArray
    target: FloatArray
    horizon: float
    dt: float
    torque_limit: float
    thetadot_limit: float
    witness_torque: FloatArray
    witness_end: FloatArray
    witness_distance: float
    turns: int
    closest_state: FloatArray
    closest_distance: float
    cells_reached: int
    elapsed: float

    @property
    def reachable(self) -> bool:
        """``status == "reachable"``."""
        return self.status == "reachable"

    def summary(self) -> dict[str, Any]:
        """Everything except the witness torques, JSON-ready."""
        return {
            "status": self.status,
            "reason": self.reason,
            "start": self.start.tolist(),
            "target": self.target.tolist(),
            "horizon": self.horizon,
            "dt": self.dt,
            "torque_limit": self.torque_limit,
            "thetadot_limit": self.thetadot_limit,
            "witness_end": self.witness_end.tolist(),
            "witness_distance": self.witness_distance,
            "witness_steps": int(self.witness_torque.size),
            "turns": self.turns,
            "closest_state": self.closest_state.tolist(),
            "closest_distance": self.closest_distance,
            "cells_reached": self.cells_reached,
            "elapsed": self.elapsed,
        }

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict: :meth:`summary` plus the witness torques."""
        out = self.summary()
        del out["witness_steps"]
        out["witness_torque"] = self.witness_torque.tolist()
        return out

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Reachability:
        """Inverse of :meth:`to_dict`."""
        status = checks.choice(data["status"], "status", STATUSES)
        return cls(
            status=status,
            reason=str(data["reason"]),
            start=np.asarray(data["start"], float),
            target=np.asarray(data["target"], float),
            horizon=float(data["horizon"]),
            dt=float(data["dt"]),
            torque_limit=float(data["torque_limit"]),
            thetadot_limit=float(data["thetadot_limit"]),
            witness_torque=np.asarray(data["witness_torque"], float).reshape(-1),
            witness_end=np.asarray(data["witness_end"], float),
            witness_distance=float(data["witness_distance"]),
            turns=int(data["turns"]),
            closest_state=np.asarray(data["closest_state"], float),
            closest_distance=float(data["closest_distance"]),
            cells_reached=int(data["cells_reached"]),
            elapsed=float(data["elapsed"]),
        )


@dataclass(frozen=True)
class _Search:
    torque: FloatArray | None  # witness torques per step, None without a hit
    closest: FloatArray
    closest_distance: float
    cells: int
    total_cells: int
    levels: int
    saturated: bool


#: A torque of the search is held at most this many times ``reach_hold_steps`` while it
#: has not left its cell.
_MAX_HOLDS = 8

#: Fraction of the torque limit the search applies, so that the witness leaves the exact-arrival
#: steering room in both directions.
_WITNESS_TORQUE = 0.8


def _grid_search(
    robot: ClimbingRobot,
    start: FloatArray,
    target: FloatArray,
    dt: float,
    settings: PlannerParams,
    hit_radius: float,
    window: tuple[float, float] | None = None,
) -> _Search:
    """Breadth-first search over the grid (see the module notes).

    ``window=None`` searches the cylinder and accepts every 2 pi-equivalent of the target;
    a window ``(lo, hi)`` searches the unwrapped angles in it (trajectories leaving it are
    dropped) and accepts the target's own angle only.  Each torque is held for at least
    ``reach_hold_steps`` steps and then until the state leaves its cell (at most
    ``_MAX_HOLDS`` times as long), so that slow swings are not lost inside one cell.
    """
    lim = float(robot.torque_limit)
    om_lim = float(settings.thetadot_limit)
    tol = np.asarray(settings.goal_tolerance, float)
    n_turn, n_om = settings.reach_grid
    hold = int(settings.reach_hold_steps)
    max_hold = _MAX_HOLDS * hold
    horizon_steps = int(math.floor(settings.max_duration / dt + 1e-9))
    torques = np.array([-lim, 0.0, lim]) * _WITNESS_TORQUE
    if window is None:
        lo, n_th = -math.pi, n_turn
    else:
        lo = float(window[0])
        n_th = max(1, int(math.ceil(n_turn * (window[1] - window[0]) / TWO_PI)))
    width = TWO_PI * n_th / n_turn

    def cell(x: FloatArray) -> NDArray[np.int_]:
        th = _wrap(x[:, 0]) if window is None else x[:, 0]
        i = np.clip(np.floor((th - lo) / width * n_th).astype(int), 0, n_th - 1)
        j = np.clip(np.floor((x[:, 1] + om_lim) / (2 * om_lim) * n_om).astype(int), 0, n_om - 1)
        return np.asarray(i * n_om + j)

    def distance(x: FloatArray) -> FloatArray:
        dth = x[..., 0] - target[0]
        if window is None:
            dth = _wrap(dth)
        return np.asarray(np.hypot(dth / tol[0], (x[..., 1] - target[1]) / tol[1]))

    def inside(x: FloatArray) -> NDArray[np.bool_]:
        ok = np.abs(x[:, 1]) < om_lim
        if window is not None:
            ok &= (x[:, 0] >= window[0]) & (x[:, 0] <= window[1])
        return np.asarray(ok)

    seen = np.zeros(n_th * n_om, bool)
    seen[cell(start[None])] = True
    parents: list[NDArray[np.int_]] = [np.array([-1])]
    controls: list[NDArray[np.int_]] = [np.array([-1])]
    lengths: list[NDArray[np.int_]] = [np.array([0])]
    frontier = start[None].copy()
    frontier_ids = np.array([0])
    frontier_time = np.array([0])
    n_nodes = 1
    d0 = float(distance(start))
    best, best_d = start.copy(), d0
    hit: tuple[int, int, int] | None = (0, -1, 0) if d0 <= hit_radius else None
    level = 0
    while hit is None and frontier.shape[0]:
        level += 1
        x = np.repeat(frontier, 3, axis=0)
        u = np.tile(torques, frontier.shape[0])[:, None]
        home = np.repeat(cell(frontier), 3)
        t_node = np.repeat(frontier_time, 3)
        alive = np.ones(x.shape[0], bool)
        ends = np.empty_like(x)
        steps = np.zeros(x.shape[0], int)
        for k in range(1, max_hold + 1):
            live = np.flatnonzero(alive)
            xk = integrate.advance(robot, x[live], u[live], dt, substeps=settings.substeps)
            x[live] = xk
            ok = inside(xk) & (t_node[live] + k <= horizon_steps)
            d = np.where(ok, distance(xk), np.inf)
            m = int(np.argmin(d))
            if d[m] < best_d:
                best, best_d = xk[m].copy(), float(d[m])
            if d[m] <= hit_radius:
                hit = (int(frontier_ids[live[m] // 3]), int(live[m] % 3), k)
                break
            alive[live[~ok]] = False
            if k >= hold:
                left = ok & (cell(xk) != home[live])
                done = live[left]
                ends[done] = xk[left]
                steps[done] = k
                alive[done] = False
            if not alive.any():
                break
        if hit is not None:
            break
        idx = np.flatnonzero(steps > 0)
        cells = cell(ends[idx])
        fresh = ~seen[cells]
        idx, cells = idx[fresh], cells[fresh]
        _, first = np.unique(cells, return_index=True)
        idx = idx[np.sort(first)]
        seen[cell(ends[idx])] = True
        parents.append(frontier_ids[idx // 3])
        controls.append(idx % 3)
        lengths.append(steps[idx])
        frontier = ends[idx]
        frontier_ids = np.arange(n_nodes, n_nodes + idx.size)
        frontier_time = t_node[idx] + steps[idx]
        n_nodes += idx.size
    cells_reached = int(np.count_nonzero(seen))
    if hit is None:
        return _Search(None, best, best_d, cells_reached, n_th * n_om, level, True)
    parent = np.concatenate(parents)
    control = np.concatenate(controls)
    length = np.concatenate(lengths)
    node, c_last, k_last = hit
    pieces: list[FloatArray] = []
    if c_last >= 0:
        pieces.append(np.full(k_last, torques[c_last]))
    while node > 0:
        pieces.append(np.full(int(length[node]), torques[int(control[node])]))
        node = int(parent[node])
    torque = np.concatenate(pieces[::-1]) if pieces else np.zeros(0)
    return _Search(torque, best, best_d, cells_reached, n_th * n_om, level, False)


def direct_window(start: ArrayLike, target: ArrayLike) -> tuple[float, float]:
    """Angles ``[min(theta_s, theta_t) - pi, max(theta_s, theta_t) + pi]``, unwrapped.

    The planner's first search space: a swing in it reaches the target's own angle.

    Parameters
    ----------
    start, target : array_like, shape (2,)
        Start and target states.

    Returns
    -------
    tuple of float
    """
    ts = float(checks.state(start, 2, "start")[0])
    tt = float(checks.state(target, 2, "target")[0])
    return min(ts, tt) - math.pi, max(ts, tt) + math.pi


def decide_reachability(
    robot: ClimbingRobot,
    start: ArrayLike,
    target: ArrayLike,
    dt: float,
    settings: PlannerParams,
    *,
    search: bool = True,
    prefer_direct: bool = True,
) -> Reachability:
    """Decide whether ``target`` can be reached from ``start`` (see the module notes).

    Parameters
    ----------
    robot : ClimbingRobot
        Model; ``robot.torque_limit`` bounds the torques.
    start, target : array_like, shape (2,)
        Start and target states ``(theta, thetadot)``; the angles are taken modulo 2 pi.
    dt : float
        Control step, s.
    settings : PlannerParams
        ``max_duration`` (horizon), ``thetadot_limit``, ``goal_tolerance`` (the witness's
        tolerance), ``reach_grid``, ``reach_hold_steps`` and ``substeps``.
    search : bool
        Run the grid search (for the closest approach) also when the energy argument
        already proves the target unreachable.
    prefer_direct : bool
        Search first for a witness that reaches the target's own angle within
        :func:`direct_window` (``turns = 0``, no turn over the top), and search the whole
        cylinder only when there is none.

    Returns
    -------
    Reachability
    """
    t0 = time.perf_counter()
    xs = checks.state(start, 2, "start")
    xt = checks.state(target, 2, "target")
    dt = checks.step_length(dt)
    horizon = float(settings.max_duration)
    om_lim = float(settings.thetadot_limit)
    tol = settings.goal_tolerance
    proof = energy_proof(robot, xs, xt, horizon=horizon, thetadot_limit=om_lim)
    nan2 = np.full(2, np.nan)
    found: _Search | None = None
    status, turns, w_end, w_dist = "undecided", 0, nan2, math.nan
    torque = np.zeros(0)
    if proof is not None:
        status, reason = "unreachable", proof
        if search:
            found = _grid_search(robot, xs, xt, dt, settings, 0.9)
    else:
        windows = [direct_window(xs, xt), None] if prefer_direct else [None]
        for window in windows:
            found = _grid_search(robot, xs, xt, dt, settings, 0.9, window)
            if found.torque is not None:
                break
        assert found is not None
        reason = (
            f"a grid search reached {found.cells} of {found.total_cells} cells "
            f"({'all it could within' if found.saturated else 'in'} planner.max_duration = "
            f"{horizon:g} s) and came no closer than a normalised distance "
            f"{found.closest_distance:.3g} (1 = the goal tolerance {list(tol)}), at "
            f"({found.closest[0]:.4g}, {found.closest[1]:.4g})"
        )
        if found.torque is not None:
            if found.torque.size:
                w_end = integrate.simulate(robot, xs, found.torque, dt).states[-1]
            else:
                w_end = xs.copy()
            turns = int(round((w_end[0] - xt[0]) / TWO_PI))
            w_dist = float(math.hypot((w_end[0] - xt[0] - TWO_PI * turns) / tol[0],
                                      (w_end[1] - xt[1]) / tol[1]))
            if w_dist <= 1.0:
                status, torque = "reachable", found.torque
                reason = (
                    f"a torque sequence of {torque.size} steps ({torque.size * dt:.4g} s, "
                    f"|tau| <= {robot.torque_limit:g} N m) ends at ({w_end[0]:.4g}, "
                    f"{w_end[1]:.4g}), a normalised distance {w_dist:.3g} from the target"
                    + (f" plus {turns:+d} turns" if turns else "")
                )
            else:
                turns = 0
    closest = found.closest if found is not None else nan2
    return Reachability(
        status=status,
        reason=reason,
        start=xs,
        target=xt,
        horizon=horizon,
        dt=dt,
        torque_limit=float(robot.torque_limit),
        thetadot_limit=om_lim,
        witness_torque=torque,
        witness_end=np.asarray(w_end, float),
        witness_distance=w_dist,
        turns=turns,
        closest_state=np.asarray(closest, float),
        closest_distance=found.closest_distance if found is not None else math.nan,
        cells_reached=found.cells if found is not None else 0,
        elapsed=time.perf_counter() - t0,
    )


def reachability(scenario: Scenario, target: ArrayLike | None = None) -> Reachability:
    """:func:`decide_reachability` for a scenario's start state and detach state.

    Parameters
    ----------
    scenario : Scenario
        Robot, ``start.state``, ``synthesis.dt`` and the ``[planner]`` settings.
    target : array_like, shape (2,), optional
        Detach state; defaults to :func:`robustjump.climbing.preimage.nominal_state`.

    Returns
    -------
    Reachability
    """
    return decide_reachability(
        ClimbingRobot.from_scenario(scenario),
        scenario.start.state,
        nominal_state(scenario) if target is None else target,
        scenario.synthesis.dt,
        scenario.planner,
    )
