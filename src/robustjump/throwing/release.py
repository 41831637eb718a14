r"""Release states and free-fall carries of the throwing arm.

* :func:`release_candidates` -- release states that land the ball at the basket centre
  with the least tip speed from each tip position (the minimum-speed launch to a point:
  :math:`v^2 = g(\Delta y + \sqrt{\Delta x^2 + \Delta y^2})`), the tip within a fraction of
  the reach and the joint rates within their limits, slowest first.
* :func:`auto_release` -- ``nominal.release = "auto"``: the slowest candidate that a swing
  from the start reaches under the torque limits
  (:func:`robustjump.throwing.swing.smoothest_swing`).
* :func:`freefall_carry` -- the insight behind the robust throw.  If the tip moves along
  the ball's own free-fall path, the ball in the gripper is in free fall (the gripper
  pushes on it with no force), and a release at any instant of that motion puts the ball
  on the same parabola: every state of the carry lies in the release preimage.  The carry
  is the longest stretch of a parabola through the basket centre that the arm can follow
  with its joint rates within their limits and the torques of the inverse dynamics within
  a fraction of their limits.  The parabolas searched launch from points of the circle of
  radius ``reach_fraction`` of the reach towards the basket centre at a grid of angles.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robustjump.core import checks, limits
from robustjump.errors import ConfigError, DimensionError, UnreachableError
from robustjump.throwing.arm import ThrowingArm
from robustjump.throwing.swing import (
    SWING_PATIENCE,
    Swing,
    SwingNotFound,
    pumping_hint,
    search_detail,
    smoothest_swing,
    torque_text,
)

__all__ = ["LONGER_SWINGS", "release_candidates", "auto_release", "Carry", "carry_states",
           "freefall_carries", "freefall_carry"]

FloatArray = NDArray[np.float64]

#: Swing durations tried when the default ones do not arrive, s
#: (:func:`robustjump.throwing.swing.smoothest_swing`, ``longer``).
LONGER_SWINGS = (1.2,)


def _joint_state(arm: ThrowingArm, p: FloatArray, v: FloatArray, elbow: float) -> FloatArray:
    q = arm.inverse_kinematics(p, elbow)
    qd = np.linalg.solve(arm.tip_jacobian(q), v[..., None])[..., 0]
    return np.concatenate([q, qd], axis=-1)


def _rates(arm: ThrowingArm, rate_limits: ArrayLike) -> FloatArray:
    """The checked arm and joint-rate limits: two finite numbers > 0."""
    checks.instance(arm, "arm", ThrowingArm)
    lim = checks.array(rate_limits, "rate_limits", (2,))
    if not np.all(lim > 0):
        raise ConfigError(f"rate_limits must be > 0, got {lim.tolist()}")
    return lim


def _fraction(value: float, name: str) -> float:
    return checks.in_open_interval(value, name, 0.0, 1.0 + 1e-12)


def release_candidates(
    arm: ThrowingArm, rate_limits: ArrayLike, reach_fraction: float = 0.9,
    angles: int = 721, radii: int = 4,
) -> tuple[FloatArray, FloatArray]:
    """Release states landing at the basket centre, slowest tip first.

    Parameters
    ----------
    arm : ThrowingArm
    rate_limits : array_like, shape (2,)
        rad/s.
    reach_fraction : float
        The tip stays within this fraction of the reach.
    angles, radii : int
        Tip positions searched: ``angles`` directions times ``radii`` distances up to the
        bound.

    Returns
    -------
    states : ndarray, shape (k, 4)
    speeds : ndarray, shape (k,)
        Tip speeds, m/s, ascending.
    """
    lim = _rates(arm, rate_limits)
    reach_fraction = _fraction(reach_fraction, "reach_fraction")
    angles = checks.integer(angles, "angles", 1, 10**6)
    radii = checks.integer(radii, "radii", 1, 10**3)
    g = arm.gravity
    xT, yT = arm.target
    phi = np.linspace(-np.pi, np.pi, angles, endpoint=False)
    rs = reach_fraction * arm.reach * np.linspace(1.0, 0.55, radii)
    states, speeds = [], []
    for r in rs:
        p = np.stack([r * np.cos(phi), r * np.sin(phi)], -1)
        dx, dy = xT - p[:, 0], yT - p[:, 1]
        v2 = g * (dy + np.hypot(dx, dy))
        th = np.arctan2(v2, g * dx)
        v = np.sqrt(v2)[:, None] * np.stack([np.cos(th), np.sin(th)], -1)
        for elbow in (1.0, -1.0):
            x = _joint_state(arm, p, v, elbow)
            ok = np.all(np.isfinite(x), axis=1) & np.all(np.abs(x[:, 2:]) <= lim, axis=1)
            ok &= arm.goal_margin(x) <= -0.5 * arm.half_width
            states.append(x[ok])
            speeds.append(np.sqrt(v2)[ok])
    X, S = np.concatenate(states), np.concatenate(speeds)
    order = np.argsort(S, kind="stable")
    return X[order], S[order]


def auto_release(
    arm: ThrowingArm, start: ArrayLike, rate_limits: ArrayLike, dt: float,
    tries: int = 4, *, patience: int = SWING_PATIENCE, pumping: float = 0.0,
) -> tuple[FloatArray, Swing]:
    """The slowest release candidate a swing from ``start`` reaches, and that swing.

    ``patience`` and ``pumping`` are those of
    :func:`~robustjump.throwing.swing.smoothest_swing`.

    Raises
    ------
    UnreachableError
        If no candidate exists (the basket is too far for the rate limits), or every one
        of the ``tries`` slowest distinct ones is out of energy reach of the start (proofs).
    SwingNotFound
        If no swing is found to any of them and at least one is not excluded by a proof
        (a failed search).
    """
    X, S = release_candidates(arm, rate_limits)
    dt = checks.step_length(dt)
    tries = checks.integer(tries, "tries", 1, 10**3)
    if not X.shape[0]:
        rates = [float(v) for v in np.asarray(rate_limits, float)]
        raise UnreachableError(
            f"unreachable: no release with the tip within 90 % of the reach and joint rates "
            f"within {rates} rad/s lands the ball in the basket at {list(arm.target)}"
        )
    tried: list[FloatArray] = []
    failed: list[UnreachableError] = []
    for x in X:
        if any(np.max(np.abs(x - y)) < 0.2 for y in tried):
            continue
        tried.append(x)
        try:
            return x, smoothest_swing(arm, start, x, dt, longer=LONGER_SWINGS,
                                      patience=patience, pumping=pumping)
        except UnreachableError as err:
            failed.append(err)
        if len(tried) >= tries:
            break
    searches = [e for e in failed if isinstance(e, SwingNotFound)]
    if not searches:  # every candidate is out of energy reach: a proof
        raise UnreachableError(
            f"unreachable: none of the {len(tried)} slowest release states is reached from "
            f"the start under the torque limits ({failed[-1]})")
    stalled = sum(e.stalled for e in searches)
    closest = min(e.closest for e in searches)
    durations = ", ".join(f"{T:g}" for T in searches[-1].tried)
    detail = search_detail(closest if np.isfinite(closest) else None, stalled, patience,
                           "collocations")
    raise SwingNotFound(
        f"no swing found to any of the {len(tried)} slowest release states within "
        f"arm.torque_limits = [{torque_text(arm)}] N m, a failed search and not a proof "
        f"that none exists (swings of {durations} s; "
        f"{'; '.join(t for t in (detail, pumping_hint(pumping)) if t)})",
        tried=searches[-1].tried, stalled=stalled, patience=patience, closest=closest)


@dataclass(frozen=True, eq=False)
class Carry:
    """A stretch of the ball's free-fall path that the arm follows.

    Attributes
    ----------
    times : ndarray, shape (K,)
        Instants of the stretch on its parabola's clock, s (0 at the launch point).
    states : ndarray, shape (K, 4)
        Arm states along it (every one a release landing at the basket centre).
    torques : ndarray, shape (K, 2)
        Inverse-dynamics torques along it, N m.
    launch : ndarray, shape (2, 2)
        Position and velocity of the parabola at time 0.
    elbow : float
        Sign of ``q2`` along the carry.
    """

    times: FloatArray
    states: FloatArray
    torques: FloatArray
    launch: FloatArray
    elbow: float

    @property
    def duration(self) -> float:
        """s."""
        return float(self.times[-1] - self.times[0])


def carry_states(arm: ThrowingArm, launch: ArrayLike, t: ArrayLike, elbow: float
                 ) -> tuple[FloatArray, FloatArray]:
    """Arm states and inverse-dynamics torques with the tip on the ball's path at ``t``."""
    checks.instance(arm, "arm", ThrowingArm)
    pv = checks.array(launch, "launch")
    if pv.shape[-2:] != (2, 2):
        raise DimensionError(f"launch must have shape (..., 2, 2) (rows: position and "
                             f"velocity), got {pv.shape}")
    tt = checks.array(t, "t")[..., None]
    elbow = checks.finite(elbow, "elbow")
    gv = np.array([0.0, -arm.gravity])
    p = pv[..., 0, :] + pv[..., 1, :] * tt + 0.5 * gv * tt**2
    v = pv[..., 1, :] + gv * tt
    x = _joint_state(arm, p, v, elbow)
    l1, l2 = arm.link_lengths
    q1, q12 = x[..., 0], x[..., 0] + x[..., 1]
    w1, w12 = x[..., 2], x[..., 2] + x[..., 3]
    jdot = np.stack([-l1 * np.cos(q1) * w1**2 - l2 * np.cos(q12) * w12**2,
                     -l1 * np.sin(q1) * w1**2 - l2 * np.sin(q12) * w12**2], -1)
    qdd = np.linalg.solve(arm.tip_jacobian(x[..., :2]), (gv - jdot)[..., None])[..., 0]
    return x, arm.inverse_dynamics(x, qdd)


def _longest_run(ok: NDArray[np.bool_]) -> tuple[int, int]:
    """``(start, stop)`` of the longest run of True (``stop`` exclusive; the first of the
    longest); (0, 0) if none."""
    edges = np.diff(np.concatenate([[0], np.asarray(ok, np.int8), [0]]))
    starts, stops = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    if not starts.size:
        return 0, 0
    k = int(np.argmax(stops - starts))
    return int(starts[k]), int(stops[k])


def freefall_carries(
    arm: ThrowingArm, rate_limits: ArrayLike, torque_fraction: float = 0.9,
    reach_fraction: float = 0.9, angles: int = 36, launch_angles: int = 16,
    sample: float = 2.5e-3, horizon: float = 1.2, min_duration: float = 0.0,
) -> list[Carry]:
    """The longest free-fall carry on each parabola of the family, longest first.

    Parameters
    ----------
    arm : ThrowingArm
    rate_limits : array_like, shape (2,)
        rad/s.
    torque_fraction : float
        The inverse-dynamics torques stay within this fraction of the limits.
    reach_fraction : float
        Launch points lie on the circle of this fraction of the reach.
    angles, launch_angles : int
        Launch points and launch directions searched.
    sample : float
        Time step of the search along each parabola, s.
    horizon : float
        The stretch is sought within ``horizon`` s before and after the launch point.
    min_duration : float
        Shorter carries are left out, s.

    Returns
    -------
    list of Carry
        One per parabola and elbow sign that can be carried for at least two samples and
        ``min_duration``, by decreasing duration (ties in the order searched).
    """
    lim = _rates(arm, rate_limits)
    torque_fraction = _fraction(torque_fraction, "torque_fraction")
    reach_fraction = _fraction(reach_fraction, "reach_fraction")
    angles = checks.integer(angles, "angles", 1, 10**4)
    launch_angles = checks.integer(launch_angles, "launch_angles", 1, 10**4)
    sample = checks.positive(sample, "sample")
    horizon = checks.positive(horizon, "horizon")
    min_duration = checks.non_negative(min_duration, "min_duration")
    limits.require("sample (carry samples)", count=2.0 * horizon / sample,
                   nbytes=2.0 * horizon / sample * 64.0 * launch_angles)
    tau = torque_fraction * np.asarray(arm.torque_limits, float)
    g = arm.gravity
    xT, yT = arm.target
    r = reach_fraction * arm.reach
    t = np.arange(-horizon, horizon + 0.5 * sample, sample)
    gv = np.array([0.0, -g])
    found: list[Carry] = []
    for phi in np.linspace(-np.pi, np.pi, angles, endpoint=False):
        p0 = r * np.array([np.cos(phi), np.sin(phi)])
        dx, dy = xT - p0[0], yT - p0[1]
        if dx <= 0:
            continue
        # launch angles above the straight line to the basket, each with the speed that
        # lands the ball at its centre: dy = dx tan(th) - g dx^2 / (2 v^2 cos^2 th)
        base = np.arctan2(dy, dx)
        launches = []
        for th in np.linspace(base + 0.05, 0.5 * np.pi - 0.05, launch_angles):
            den = dx * np.tan(th) - dy
            if den <= 0:
                continue
            v = np.sqrt(g * dx**2 / (2 * np.cos(th) ** 2 * den))
            launches.append(np.array([p0, v * np.array([np.cos(th), np.sin(th)])]))
        if not launches:
            continue
        # every parabola of this launch point at once: (parabola, sample)
        L = np.stack(launches)
        # the stretch must end before the ball reaches the basket
        t_land = dx / L[:, 1, 0]
        pos = np.hypot(*np.moveaxis(L[:, None, 0] + L[:, None, 1] * t[:, None]
                                    + 0.5 * gv * t[:, None] ** 2, -1, 0))
        near = (pos <= r + 1e-9) & (t[None, :] < t_land[:, None])
        runs = []
        for elbow in (1.0, -1.0):
            with np.errstate(invalid="ignore"):
                x, tq = carry_states(arm, L[:, None], t, elbow)
            ok = (np.all(np.isfinite(x), axis=-1) & near
                  & np.all(np.abs(x[..., 2:]) <= lim, axis=-1)
                  & np.all(np.abs(tq) <= tau, axis=-1))
            ok &= np.abs(x[..., 1]) >= 0.05  # away from the straight-arm singularity
            runs.append((elbow, x, tq, ok))
        for k in range(L.shape[0]):  # in the order searched: parabola, then elbow
            for elbow, x, tq, ok in runs:
                a, b = _longest_run(ok[k])
                if b - a >= 2 and t[b - 1] - t[a] >= min_duration:
                    xs = x[k, a:b].copy()
                    xs[:, :2] = np.unwrap(xs[:, :2], axis=0)  # a continuous motion
                    found.append(Carry(times=t[a:b], states=xs, torques=tq[k, a:b],
                                       launch=L[k], elbow=elbow))
    order = sorted(range(len(found)), key=lambda k: -found[k].duration)
    return [found[k] for k in order]


def freefall_carry(
    arm: ThrowingArm, rate_limits: ArrayLike, torque_fraction: float = 0.9,
    reach_fraction: float = 0.9, angles: int = 36, launch_angles: int = 16,
    sample: float = 2.5e-3, horizon: float = 1.2,
) -> Carry:
    """The longest free-fall carry over a family of parabolas through the basket centre
    (the first of :func:`freefall_carries`, with the same parameters).

    Raises
    ------
    UnreachableError
        If no parabola through the basket centre can be carried at all.
    """
    found = freefall_carries(arm, rate_limits, torque_fraction, reach_fraction, angles,
                             launch_angles, sample, horizon)
    if not found:
        raise UnreachableError(
            "unreachable: the arm cannot follow any free-fall path through the basket "
            f"at {list(arm.target)} within its rate and torque limits"
        )
    return found[0]
