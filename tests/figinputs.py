"""Small fixed inputs of the figure functions: synthetic results, nothing solved."""

from __future__ import annotations

from types import SimpleNamespace
from typing import Any

import numpy as np

from robustjump.climbing.preimage import PreimageGrid
from robustjump.core.plan import Plan
from robustjump.core.polytope import Polytope
from robustjump.core.scp_result import NonConvexResult
from robustjump.core.timing import TimeInSet
from robustjump.views import JumpFrames, SwingView


def band_grid(lo=(-1.0, -3.0), hi=(1.0, 3.0), n=(60, 50), radius=0.1) -> PreimageGrid:
    """A preimage band around the line thetadot0 = 2 theta0 (distance in m, made up)."""
    th = np.linspace(lo[0], hi[0], n[0])
    om = np.linspace(lo[1], hi[1], n[1])
    th_grid, om_grid = np.meshgrid(th, om, indexing="ij")
    d = 0.2 * np.abs(om_grid - 2.0 * th_grid)
    return PreimageGrid(th, om, d, np.ones_like(d), d <= radius, radius)


def window(n=8, start=(-0.2, -0.35), step=(0.05, 0.1)) -> np.ndarray:
    """States along the band, n + 1 of them."""
    k = np.arange(n + 1)[:, None]
    return np.asarray(start) + k * np.asarray(step)


SUBSET = Polytope.from_vertices(np.array([[-0.3, -0.7], [0.3, 0.5], [0.35, 0.75],
                                          [-0.25, -0.45]]))
NOMINAL = np.array([0.0, 0.05])


def swing_view() -> SwingView:
    s = np.column_stack([np.linspace(-0.5, 0.0, 40), np.linspace(-1.1, 0.0, 40)])
    h = np.column_stack([np.linspace(0.0, 0.3, 20), np.linspace(0.0, 0.5, 20)])
    stay = TimeInSet(duration=0.08, t_enter=-0.05, t_exit=0.03, index=4,
                     contains_index=True, truncated_start=False, truncated_end=False,
                     resolution=1e-4)
    return SwingView(grid=band_grid(), center=np.zeros(2), half_widths=np.array([0.8, 2.5]),
                     swing=s, held=h, instants=s[::8], inside=s[30:], stay=stay,
                     detach=np.zeros(2))


def non_convex() -> NonConvexResult:
    st = window(10)
    return NonConvexResult(x0=st[0], u=np.zeros((10, 1)), states=st, dt=0.01, window_steps=10,
                           window_s=0.1, time_in_preimage=0.12, min_margin=-0.01,
                           box=np.array([[-0.6, -1.5], [0.6, 1.5]]), init_steps=6,
                           init_verified_steps=6, init_time_in_preimage=0.07)


def bound(cells=((0.0, 0.0), (0.05, 0.1))) -> Any:
    return SimpleNamespace(final_cells=np.asarray(cells, float), bound_steps=14)


def plan(label: str, n=60, start=40, steps=0, dt=0.01, seed=0) -> Plan:
    rng = np.random.default_rng(seed)
    u = np.clip(np.cumsum(rng.normal(0, 1.0, n)), -5, 5)
    st = np.column_stack([np.linspace(-1, 1, n + 1), np.linspace(0, 2, n + 1)])
    return Plan(dt=dt, start=st[0], torque=u, states=st, window_start_index=start,
                window_steps=steps, label=label)


def _curve(fail: list[float], n: int) -> dict[str, list[Any]]:
    rate = [1.0 - f for f in fail]
    half = [min(0.5, 2.0 / n + 1.96 * np.sqrt(f * (1 - f) / n)) for f in fail]
    low = [max(0.0, r - h) for r, h in zip(rate, half, strict=True)]
    high = [min(1.0, r + h) if f > 0 else 1.0 for r, h, f in zip(rate, half, fail, strict=True)]
    return {"success_rate": rate, "ci_low": low, "ci_high": high,
            "successes": [round(r * n) for r in rate]}


def validation(samples: int = 10_000, mpc: bool = True) -> dict[str, Any]:
    """A validation.json with four plans and a third controller (made-up numbers)."""
    jit = [0.0, 0.05, 0.1, 0.15]
    plans = {}
    for i, (name, win) in enumerate((("arbitrary", 0.0), ("most_robust", 0.21),
                                     ("most_robust_full", 0.21), ("non_convex", 0.32))):
        f = [min(1.0, max(0.0, (j - win / 2) * 4)) for j in jit]
        f = [x if x > 0 else (0.0 if i else 2e-4) for x in f]
        noisy = {"jitter": jit, "open_loop": _curve([min(1, x + 0.1) for x in f], samples),
                 "closed_loop": _curve([min(1, x + 0.01) for x in f], samples)}
        if mpc:
            noisy["mpc"] = _curve([min(1, x + 0.001) for x in f], samples)
        tn = {"jitter": 0.04, "sigma_tau": [0.0, 0.1, 0.2, 0.4],
              "open_loop": _curve([0.0, 0.05, 0.2, 0.5], samples),
              "closed_loop": _curve([0.0, 0.0, 0.001, 0.02], samples)}
        mn = {"jitter": 0.04, "scale": [0.0, 0.5, 1.0, 2.0],
              "open_loop": {"success_rate": 0.7, "ci_low": 0.69, "ci_high": 0.71,
                            "successes": 7000, "samples": samples},
              "closed_loop": _curve([0.0, 1e-3, 5e-3, 0.05], samples)}
        rates = [5.0, 10.0, 20.0]
        plans[name] = {
            "window_steps": int(round(win / 0.01)), "window_duration": win,
            "half_window": win / 2, "samples": samples, "jitter": jit, **_curve(f, samples),
            "controller_rate": {"rate_hz": rates, "jitter": [0.5 / r for r in rates],
                                **_curve([min(1, max(0, (0.5 / r - win / 2) * 4))
                                          for r in rates], samples)},
            "noisy_jitter": noisy, "torque_noise": tn, "measurement_noise": mn,
        }
    return {"settings": {"samples": samples,
                         "noise": {"torque_noise": 0.2, "initial_error": [0.005, 0.02],
                                   "measurement_noise": [0.002, 0.01]}},
            "plans": plans}


def jump_frames(k: int = 24) -> JumpFrames:
    """A bar swinging on peg A, letting go and flying to peg B (made-up, not a simulation)."""
    ks = k // 2
    th = np.linspace(-0.5, 1.3, ks)
    p1s = np.zeros((ks, 2))
    p2s = np.column_stack([np.sin(th), -np.cos(th)])
    s = np.linspace(0.0, 1.0, k - ks)[:, None]
    p1f = s * np.array([1.2, -1.4]) + np.array([0.0, 0.0])
    p2f = p2s[-1] + s * (np.array([2.0, -2.0]) - p2s[-1])
    states = np.column_stack([th, np.linspace(-1.0, -0.2, ks)])
    states = np.concatenate([states, np.repeat(states[-1:], k - ks, axis=0)])
    return JumpFrames(t=np.arange(k) * 0.05, p1=np.concatenate([p1s, p1f]),
                      p2=np.concatenate([p2s, p2f]),
                      phase=("swing",) * ks + ("flight",) * (k - ks - 2) + ("caught",) * 2,
                      peg=np.array([2.0, -2.0]), catch_radius=0.1, catch_end=2, caught=True,
                      frame_dt=0.05, states=states)
