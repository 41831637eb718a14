"""Speed of the exact goal preimage (Figure 3 grid) against the naive fixed-time-grid method.

Run:  python benchmarks/bench_preimage.py [--resolution N] [--naive-states K]

Prints states per second of robustjump's exact catch distance on the N x N Figure 3 grid
(compiled kernel with 1 and 2 threads, and the pure-numpy engine), of the naive method
(distance on a fixed grid of 6000 flight times per state, numpy, batched) measured on a
K-state subsample of the same grid in the same run, their ratio, and the naive method's
largest error against the exact distance on that subsample.  The load average is printed
too: other jobs on the machine slow both methods.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from robustjump import Scenario
from robustjump.climbing.preimage import (
    available_engines,
    catch_distance,
    compute_preimage_grid,
    flight_end_time,
)
from robustjump.climbing.robot import ClimbingRobot

NAIVE_TIMES = 6000


def naive_distance(robot, theta0, thetadot0, samples=NAIVE_TIMES, batch=64):
    """Minimum over ``samples`` equally spaced flight times of |end - peg| (numpy)."""
    h, g = 0.5 * robot.length, robot.gravity
    px, py = robot.peg_offset
    s = 1.0 if robot.catch_end == 2 else -1.0
    te = flight_end_time(robot, theta0, thetadot0)
    frac = np.linspace(0.0, 1.0, samples)
    out = np.empty(theta0.size)
    for i in range(0, theta0.size, batch):
        sl = slice(i, i + batch)
        t = te[sl, None] * frac[None, :]
        th, om = theta0[sl, None], thetadot0[sl, None]
        phi = th + om * t
        x = h * np.cos(th) - h * om * t * np.sin(th) + s * h * np.cos(phi) - px
        y = h * np.sin(th) + h * om * t * np.cos(th) - 0.5 * g * t * t + s * h * np.sin(phi) - py
        out[sl] = np.sqrt(x * x + y * y).min(axis=1)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--resolution", type=int, default=1000)
    ap.add_argument("--naive-states", type=int, default=2000)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()

    scenario = Scenario.paper()
    robot = ClimbingRobot.from_scenario(scenario)
    win = scenario.preimage
    n = args.resolution
    print(f"machine: {os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f} "
          f"(other jobs slow both methods)")
    compute_preimage_grid(robot, win.theta0_range, win.thetadot0_range, (50, 50))  # warm-up

    rates = {}
    grid = None
    engine = available_engines()[0]
    for workers in (1, 2):
        t0 = time.perf_counter()
        c0 = time.process_time()
        grid = compute_preimage_grid(robot, win.theta0_range, win.thetadot0_range, (n, n),
                                     workers=workers, engine=engine)
        dt = time.perf_counter() - t0
        cpu = time.process_time() - c0
        rates[workers] = n * n / dt
        print(f"robustjump exact ({engine}), {workers} thread(s): {n}x{n} grid in {dt:.2f} s "
              f"= {rates[workers]:,.0f} states/s (CPU {cpu:.2f} s)")
    if engine != "numpy":
        t0 = time.perf_counter()
        g_np = compute_preimage_grid(robot, win.theta0_range, win.thetadot0_range, (n, n),
                                     workers=2, engine="numpy")
        dt = time.perf_counter() - t0
        diff = np.max(np.abs(g_np.distance - grid.distance))
        print(f"robustjump exact (numpy engine), 2 thread(s): {n * n / dt:,.0f} states/s; "
              f"largest difference to the kernel {diff:.1e} m")
    best = max(rates.values())

    rng = np.random.default_rng(args.seed)
    k = min(args.naive_states, n * n)
    pick = rng.choice(n * n, size=k, replace=False)
    i, j = np.unravel_index(pick, (n, n))
    th, om = grid.theta0[i], grid.thetadot0[j]
    t0 = time.perf_counter()
    d_naive = naive_distance(robot, th, om)
    dt = time.perf_counter() - t0
    naive_rate = k / dt
    d_exact = grid.distance[i, j]
    assert np.allclose(d_exact, catch_distance(robot, th, om).distance, rtol=0, atol=0)
    err = d_naive - d_exact
    print(f"naive, {NAIVE_TIMES} flight times per state (numpy, 1 thread): {k} states in "
          f"{dt:.2f} s = {naive_rate:,.0f} states/s")
    print(f"speed-up of robustjump over naive: {best / naive_rate:,.0f}x "
          f"(1 thread: {rates[1] / naive_rate:,.0f}x)")
    print(f"naive error vs exact on the subsample: max {err.max():.3e} m, "
          f"mean {err.mean():.3e} m; exact never above naive: {bool(np.all(err >= -1e-12))}")
    wrong = np.sum((d_naive <= robot.catch_radius) != (d_exact <= robot.catch_radius))
    print(f"states the naive method misclassifies (inside/outside): {wrong} of {k}")
    print(f"preimage fraction of the window: {100 * grid.fraction_inside:.3f} %")


if __name__ == "__main__":
    main()
