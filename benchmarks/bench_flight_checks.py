"""Flight checks per second: the vectorised closed form against a per-sample ODE baseline.

A flight check answers: from this detach state, does the catching end come within epsilon
of peg B during the free flight?  Three ways, measured in the same run on the same states:

* ``goal_margin <= 0`` (the robot's goal margin, the success test of
  robustjump.core.montecarlo): the exact closed-form catch distance of
  ``robustjump.climbing.preimage`` (compiled engine) minus epsilon;
* the same with the pure-numpy engine of ``catch_distance`` (``engine="numpy"``);
* baseline: per sample, ``scipy.integrate.solve_ivp`` (DOP853, rtol = atol = 1e-10, steps
  of at most 0.02 s) of the flight written as centre of mass + link angle (c'' = -g e_y,
  phi' = thetadot0), with an event on d|q|^2/dt = 0 (every local minimum of the distance)
  and the distance checked at the events and at both ends of the flight.

Two sets of detach states: uniform over the scenario's preimage window (most far from the
preimage) and uniform in a box around the nominal detach state (what a Monte-Carlo
validation meets: most near or inside the preimage).

Run:  python benchmarks/bench_flight_checks.py [--states N] [--baseline M] [--repeat R]
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np
from scipy.integrate import solve_ivp

from robustjump import Scenario
from robustjump.climbing.preimage import catch_distance, nominal_state
from robustjump.climbing.robot import ClimbingRobot


def baseline_check(robot, theta0: float, thetadot0: float, t_end: float) -> bool:
    """One flight integrated with solve_ivp; True when the end comes within epsilon."""
    h, g, eps = 0.5 * robot.length, robot.gravity, robot.catch_radius
    px, py = robot.peg_offset
    s = 1.0 if robot.catch_end == 2 else -1.0
    u0 = np.array([np.cos(theta0), np.sin(theta0)])
    up = np.array([-u0[1], u0[0]])
    y0 = np.concatenate([h * u0, h * thetadot0 * up, [theta0, thetadot0]])

    def rhs(_t, y):
        return np.array([y[2], y[3], 0.0, -g, y[5], 0.0])

    def q_and_dq(y):
        e = s * h * np.array([np.cos(y[4]), np.sin(y[4])])
        de = s * h * y[5] * np.array([-np.sin(y[4]), np.cos(y[4])])
        q = y[:2] + e - (px, py)
        return q, y[2:4] + de

    def closest(_t, y):
        q, dq = q_and_dq(y)
        return q @ dq

    closest.direction = 1.0  # from approaching to receding: a local minimum
    if t_end <= 0.0:
        return bool(np.linalg.norm(q_and_dq(y0)[0]) <= eps)
    sol = solve_ivp(rhs, (0.0, t_end), y0, method="DOP853", rtol=1e-10, atol=1e-10,
                    events=closest, max_step=0.02)  # short steps: no minimum is skipped
    ys = [y0, sol.y[:, -1], *sol.y_events[0]]
    return bool(min(np.linalg.norm(q_and_dq(y)[0]) for y in ys) <= eps)


def flight_end(robot, th, om):
    """Time after which the centre of mass stays more than L/2 + eps below peg B."""
    h, g, eps = 0.5 * robot.length, robot.gravity, robot.catch_radius
    v0y = h * om * np.cos(th)
    disc = v0y**2 + 2 * g * (h * np.sin(th) - robot.peg_offset[1] + h + eps)
    return np.where(disc > 0, (v0y + np.sqrt(np.maximum(disc, 0))) / g, 0.0)


def rate(fn, n: int, repeat: int) -> tuple[float, object]:
    best, out = np.inf, None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return n / best, out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--states", type=int, default=1_000_000, help="states per set")
    ap.add_argument("--baseline", type=int, default=300, help="states for solve_ivp")
    ap.add_argument("--repeat", type=int, default=3, help="best of R timings")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()

    sc = Scenario.paper()
    robot = ClimbingRobot.from_scenario(sc)
    nominal = nominal_state(sc)
    rng = np.random.default_rng(args.seed)
    n = args.states
    sets = {
        "preimage window": (rng.uniform(*sc.preimage.theta0_range, n),
                            rng.uniform(*sc.preimage.thetadot0_range, n)),
        "near nominal (+-0.3 rad, +-0.5 rad/s)": (nominal[0] + rng.uniform(-0.3, 0.3, n),
                                                  nominal[1] + rng.uniform(-0.5, 0.5, n)),
    }
    print(f"machine: {os.cpu_count()} cores; {n} states per set; nominal detach state "
          f"({nominal[0]:.4f}, {nominal[1]:.4f})")
    for name, (th, om) in sets.items():
        x = np.stack([th, om], axis=-1)
        fast, ok = rate(lambda x=x: robot.goal_margin(x) <= 0.0, n, args.repeat)
        k = min(n, 200_000)  # the numpy engine is slower: fewer states
        thk, omk = th[:k], om[:k]
        numpy_rate, d = rate(
            lambda thk=thk, omk=omk: catch_distance(robot, thk, omk, engine="numpy").distance,
            k, args.repeat)
        same = np.array_equal(ok[:k], d <= robot.catch_radius)
        m = args.baseline
        te = flight_end(robot, th[:m], om[:m])
        t0 = time.perf_counter()
        base = np.array([baseline_check(robot, th[i], om[i], te[i]) for i in range(m)])
        base_rate = m / (time.perf_counter() - t0)
        agree = np.mean(base == ok[:m])
        print(f"\n[{name}]  in preimage: {100 * ok.mean():.2f}%")
        print(f"  goal_margin (compiled closed form):  {fast:12,.0f} checks/s")
        print(f"  numpy engine of catch_distance:      {numpy_rate:12,.0f} checks/s"
              f"   (same answers: {same})")
        print(f"  solve_ivp per sample (baseline):     {base_rate:12,.0f} checks/s"
              f"   (agrees on {100 * agree:.1f}% of {m})")
        print(f"  ratio goal_margin / baseline: {fast / base_rate:,.0f}x;"
              f"  numpy engine / baseline: {numpy_rate / base_rate:,.0f}x")


if __name__ == "__main__":
    main()
