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
from robustjump.routes.config import Field
from robustjump.routes.frames import TraverseFrames
from robustjump.routes.jump import JumpResult, PlanOutcome
from robustjump.routes.search import Route
from robustjump.throwing.views import ArmScene, SectionView, StrobeView, ThrowCurves, ThrowFrames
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


# --------------------------------------------------------------------------- the throw
SCENE = ArmScene(np.array([2.0, 0.0]), 0.05, 1.0)
THROWS = ("arbitrary", "most_robust", "non_convex")


def throw_sections() -> list[SectionView]:
    """Two sections of a made-up release preimage (a ring), with three short windows."""
    out = []
    for axes, names, units, r in (((0, 1), ("q1", "q2"), ("rad", "rad"), 1.0),
                                  ((2, 3), ("q1dot", "q2dot"), ("rad/s", "rad/s"), 8.0)):
        a = np.linspace(-r, r, 40)
        b = np.linspace(-r, r, 36)
        A, B = np.meshgrid(a, b)
        margin = np.abs(np.hypot(A, B) - 0.6 * r) - 0.08 * r
        t = np.linspace(0.0, 0.6, 7)[:, None]
        windows = {n: 0.6 * r * np.column_stack([np.cos(t[:, 0] * (k + 1)),
                                                 np.sin(t[:, 0] * (k + 1))])[: 2 + 2 * k]
                   for k, n in enumerate(THROWS)}
        out.append(SectionView(axes, names, units, a, b, margin, np.array([0.6 * r, 0.0]),
                               windows, {"arbitrary": 0.002, "most_robust": 0.01,
                                         "non_convex": 0.3}))
    return out


def _arm(q1: np.ndarray, q2: np.ndarray) -> np.ndarray:
    e = 0.5 * np.column_stack([np.cos(q1), np.sin(q1)])
    tip = e + 0.5 * np.column_stack([np.cos(q1 + q2), np.sin(q1 + q2)])
    return np.stack([np.zeros_like(e), e, tip], axis=1)


def throw_strobe() -> StrobeView:
    """An arm swinging up and three ball arcs, two landing (made up)."""
    arms = _arm(np.linspace(-2.5, 0.2, 10), np.linspace(0.2, 0.9, 10))
    tip = arms[-1, 2]
    arcs = []
    for vx in (2.2, 2.35, 2.6):
        t = np.linspace(0.0, 1.1, 40)[:, None]
        arcs.append(tip + t * np.array([vx, 2.5]) - 0.5 * 9.81 * t**2 * np.array([0.0, 1.0]))
    return StrobeView("non_convex", arms, np.linspace(0.0, 0.45, 10),
                      np.array([0.0, 0.02, 0.04]), arcs, np.array([True, True, False]), 0.3,
                      SCENE)


def throw_curves() -> ThrowCurves:
    """Torques, windows and success curves of three made-up throws."""
    rng = np.random.default_rng(3)
    torques = {n: np.clip(np.cumsum(rng.normal(0, 3.0, (40 + 10 * k, 2)), axis=0),
                          [-40.0, -20.0], [40.0, 20.0]) for k, n in enumerate(THROWS)}
    d = np.array([0.0, 0.01, 0.02, 0.04, 0.08])
    fail = {"arbitrary": [0.0, 0.5, 0.8, 0.9, 0.95], "most_robust": [0.0, 0.01, 0.2, 0.6, 0.8],
            "non_convex": [0.0, 0.0, 0.0, 0.0, 0.004]}
    succ = {n: 1.0 - np.array(f) for n, f in fail.items()}
    half = {n: np.minimum(0.5, 2e-3 + 1.96 * np.sqrt(np.array(f) * (1 - np.array(f)) / 2000))
            for n, f in fail.items()}
    return ThrowCurves(
        torques=torques, dt=dict.fromkeys(THROWS, 0.005),
        release={"arbitrary": 40, "most_robust": 40, "non_convex": 30},
        window_steps={"arbitrary": 0, "most_robust": 2, "non_convex": 20},
        limits=np.array([40.0, 20.0]), delay_max=d, success=succ,
        ci_low={n: np.maximum(0.0, succ[n] - half[n]) for n in THROWS},
        ci_high={n: np.minimum(1.0, succ[n] + half[n]) for n in THROWS}, samples=2000,
        delay_design=0.04,
        at_design={"arbitrary": (0.1, 0.098, 0.102, 100_000),
                   "most_robust": (0.4, 0.397, 0.403, 100_000),
                   "non_convex": (1.0, 0.99996, 1.0, 100_000)})


def throw_frames(k: int = 16) -> ThrowFrames:
    """An arm swinging up, then the ball in flight towards the basket (made up)."""
    ks = k // 2
    arms = _arm(np.linspace(-2.5, 0.2, ks), np.linspace(0.2, 0.9, ks))
    tip = arms[-1, 2]
    t = np.linspace(0.0, 0.9, k - ks)[:, None]
    fly = tip + t * np.array([2.0, 2.5]) - 0.5 * 9.81 * t**2 * np.array([0.0, 1.0])
    return ThrowFrames(t=np.arange(k) * 0.04,
                       arms=np.concatenate([arms, np.repeat(arms[-1:], k - ks, axis=0)]),
                       ball=np.concatenate([arms[:, 2], fly]),
                       released=np.arange(k) >= ks, t_release=ks * 0.04, caught=True,
                       frame_dt=0.04, name="non_convex", scene=SCENE)


# --------------------------------------------------------------------------- routes
FIELD = Field(np.array([[0.0, 0.0], [1.0, 0.3], [2.0, 0.6], [1.0, -0.7], [2.0, -0.4],
                        [3.0, 0.9], [3.0, -0.1]]), 0, 5)


def _outcome(p: float, n: int = 2000) -> PlanOutcome:
    k = int(round(p * n))
    half = 0.0 if k == n else 1.96 * np.sqrt(p * (1 - p) / n) + 1e-3
    return PlanOutcome(probability=p, ci_low=max(0.0, p - half - (1.8e-3 if k == n else 0)),
                       ci_high=min(1.0, p + half), successes=k, samples=n, method="sampled",
                       swing_time=1.0, start=(0.0, 0.0), torque=(0.0,), dt=0.01,
                       window_start_index=0, window_steps=5, arrival_error=0.0)


def route_results() -> list[JumpResult]:
    """A catch probability for every ordered pair of pegs of :data:`FIELD` (made up)."""
    out = []
    seen = set()
    for i in range(FIELD.size):
        for j in range(FIELD.size):
            if i == j:
                continue
            dx, dy = FIELD.offset(i, j)
            dist = float(np.hypot(dx, dy))
            if dist > 2.5 or (dx, dy) in seen:
                continue
            seen.add((dx, dy))
            p_rob = 1.0 if dist < 1.2 else max(0.2, 1.2 - 0.4 * dist)
            p_arb = max(0.05, p_rob - 0.3)
            for end in (1, 2):
                out.append(JumpResult(offset=(dx, dy), end=end, status="ok", reason="",
                                      key=f"{dx:g},{dy:g},{end}",
                                      robust=_outcome(p_rob if end == 2 else 0.9 * p_rob),
                                      arbitrary=_outcome(p_arb)))
    return out


def routes() -> list[Route]:
    """The three routes over :data:`FIELD` (hand-made, consistent with route_results)."""
    by = {(r.offset, r.end): r for r in route_results()}

    def make(name: str, kind: str, pegs: tuple[int, ...]) -> Route:
        keys, probs = [], []
        for a, b in zip(pegs, pegs[1:], strict=False):
            r = by[(FIELD.offset(a, b), 2)]
            keys.append(r.key)
            probs.append(r.probability(kind))
        p = float(np.prod(probs))
        return Route(name=name, kind=kind, pegs=pegs, ends=(2,) * len(keys), keys=tuple(keys),
                     probabilities=tuple(probs), probability=p, ci_low=max(0.0, p - 0.02),
                     ci_high=min(1.0, p + 0.01), total_time=3.0 * len(keys))

    return [make("most_robust", "robust", (0, 1, 2, 5)),
            make("fewest_jumps", "robust", (0, 2, 5)),
            make("arbitrary_plans", "arbitrary", (0, 1, 4, 5))]


def traverse_frames(k: int = 18) -> TraverseFrames:
    """The bar along the first two pegs of the most robust route (made up)."""
    t = np.arange(k) * 0.2
    th = np.linspace(-1.2, 0.6, k)
    p1 = np.zeros((k, 2))
    p2 = np.column_stack([np.cos(th), np.sin(th)])
    half = k // 2
    p1[half:] = np.linspace([0.0, 0.0], [1.0, 0.3], k - half)
    p2[half:] = p1[half:] + [0.9, -0.4]
    return TraverseFrames(t, p1, p2, np.array(["swing"] * half + ["flight"] * (k - half)),
                          np.zeros(k, dtype=int))


# --------------------------------------------------------------------------- robustness
def robustness() -> tuple[dict[str, Any], dict[str, Any]]:
    """A made-up robustness.json (2 headrooms x 3 margins) and a validation recommendation."""
    cands = []
    for h in (0.0, 1.0):
        for k, mu in enumerate((0.0, 0.01, 0.02)):
            p = 0.9 + 0.03 * k + 0.02 * h
            cands.append({"headroom": h, "margin": mu, "window_steps": 30 - 5 * k - 3 * int(h),
                          "window_duration": 0.3 - 0.05 * k - 0.03 * h,
                          "estimate": {"success_rate": p, "ci_low": p - 0.02,
                                       "ci_high": min(1.0, p + 0.02)}})
    choice = {"candidates": cands, "chosen_point": cands[-1], "jitter": 0.05,
              "settings": {"controller": "tvlqr", "samples": 500}}
    rows = [{"plan": plan, "controller": c, "success_rate": p, "ci_low": p - 0.03,
             "ci_high": min(1.0, p + 0.02)}
            for plan, base in (("most_robust", 0.8), ("non_convex", 0.9), ("robust", 0.95))
            for c, p in (("open_loop", base - 0.2), ("tvlqr", base))]
    validation = {"settings": {"objective_jitter": 0.05},
                  "recommendation": {"candidates": rows, "jitter": 0.05, "plan": "robust",
                                     "controller": "tvlqr"}}
    return choice, validation
