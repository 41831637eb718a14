"""Benchmark of the certified convex subset (``robustjump.core.subset``) on the paper scenario.

Prints, measured in this run:

* the wall time of the whole ``convex_subset`` (median of ``--repeats`` runs) and its split
  (sampling, IRIS, certification, windows), the chosen window and certificate;
* the inscribed-ellipsoid solver on every IRIS polytope of the run: the project's barrier
  method against the same problem written in cvxpy and solved by Clarabel (median time per
  solve, the ratio, and the largest log-det difference);
* the certification of the chosen subset with and without the adaptive target
  (evaluations and time), against a uniform Lipschitz grid at the finest spacing needed.

Usage: ``python benchmarks/bench_region.py [--repeats N] [--figure docs/figures/convex_subset.png]``
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from robustjump.climbing.preimage import nominal_state
from robustjump.climbing.robot import ClimbingRobot
from robustjump.climbing.scenario import Scenario
from robustjump.core import iris, subset
from robustjump.core.certify import certify_polytope
from robustjump.core.ellipsoid import max_volume_inscribed_ellipsoid


def _cvxpy_mvie(F: np.ndarray, g: np.ndarray) -> float:
    import cvxpy as cp

    n = F.shape[1]
    C = cp.Variable((n, n), PSD=True)
    d = cp.Variable(n)
    cons = [cp.norm(C @ F[i]) + F[i] @ d <= g[i] for i in range(g.size)]
    prob = cp.Problem(cp.Maximize(cp.log_det(C)), cons)
    prob.solve(solver="CLARABEL")
    return float(prob.value)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--figure", default=None, help="also write the subset figure here")
    args = ap.parse_args()

    scenario = Scenario.paper()
    nominal = np.asarray(nominal_state(scenario), float)
    robot = ClimbingRobot.from_scenario(scenario)
    dt, max_steps = scenario.synthesis.dt, scenario.synthesis.max_steps

    def convex_subset() -> subset.ConvexSubsetResult:
        return subset.convex_subset(robot, nominal, scenario.region.half_widths,
                                    scenario.region, dt, max_steps)

    # ---------------------------------------------------------------- whole pipeline
    times, res = [], None
    for _ in range(args.repeats):
        t0 = time.perf_counter()
        res = convex_subset()
        times.append(time.perf_counter() - t0)
    assert res is not None
    print(f"convex_subset (paper scenario): median {statistics.median(times):.2f} s over "
          f"{args.repeats} runs; split of the last run: "
          + ", ".join(f"{k} {v:.2f} s" for k, v in res.timings.items()))
    status: dict[str, int] = {}
    for c in res.candidates:
        status[c["status"]] = status.get(c["status"], 0) + 1
    chosen = res.candidates[res.chosen]
    print(f"  candidates: {len(res.candidates)} {status}")
    print(f"  chosen: {chosen['name']}: window {res.window_steps} steps = {res.window_s:.2f} s,"
          f" area {chosen['area']:.4f}, {chosen['facets']} facets, scale {chosen['scale']}")
    largest = max((c for c in res.candidates if c["status"] in ("ok", "dominated")),
                  key=lambda c: c["raw_area"])
    print(f"  largest-area candidate: {largest['name']}: area {largest['raw_area']:.4f}, "
          f"window {largest['window_steps']} steps")
    print(f"  {res.certificate.describe()}")

    # ---------------------------------------------------------------- MVIE solver
    polys = []
    orig = iris.max_volume_inscribed_ellipsoid

    def spy(F, g, **kw):
        polys.append((np.array(F), np.array(g), kw.get("start")))
        return orig(F, g, **kw)

    iris.max_volume_inscribed_ellipsoid = spy
    try:
        convex_subset()
    finally:
        iris.max_volume_inscribed_ellipsoid = orig
    ours, warm, theirs, diff = [], [], [], []
    for F, g, start in polys:
        t0 = time.perf_counter()
        r = max_volume_inscribed_ellipsoid(F, g, gap_tol=1e-8)
        ours.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        max_volume_inscribed_ellipsoid(F, g, start=start, gap_tol=1e-4)
        warm.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        v = _cvxpy_mvie(F, g)
        theirs.append(time.perf_counter() - t0)
        diff.append(abs(r.log_det - v))
    mo, mw, mt = statistics.median(ours), statistics.median(warm), statistics.median(theirs)
    print(f"inscribed ellipsoid on the {len(polys)} IRIS polytopes of a run: barrier method "
          f"median {mo * 1e3:.2f} ms cold (gap 1e-8), {mw * 1e3:.2f} ms warm as IRIS calls it "
          f"(gap 1e-4); cvxpy + Clarabel median {mt * 1e3:.2f} ms; ratios {mt / mo:.1f}x and "
          f"{mt / mw:.1f}x; largest |log det difference| {max(diff):.1e}")

    # ---------------------------------------------------------------- certification
    for frac in (0.5, 0.0):
        t0 = time.perf_counter()
        cert = certify_polytope(robot, res.polytope, target_fraction=frac)
        dt = time.perf_counter() - t0
        print(f"certify chosen subset, target_fraction={frac}: {cert.evaluations} "
              f"evaluations, {dt * 1e3:.0f} ms, certified margin "
              f"{cert.margin_lower_bound:.2e} m")
    fs = np.asarray(cert.finest_spacing)
    V = res.polytope.vertices()
    ext = V.max(axis=0) - V.min(axis=0)
    uniform = int(np.prod(np.ceil(ext / fs)))
    print(f"  a uniform Lipschitz grid over the bounding box at the finest accepted spacing "
          f"would need about {uniform} evaluations ({uniform / cert.evaluations:.0f}x)")

    if args.figure:
        from robustjump.plots.base import new_figure
        from robustjump.plots.region import plot_subset
        from robustjump.views import subset_grid

        _, sol = subset.robust_window(robot, res.polytope, nominal, dt, max_steps)
        fig = new_figure((9.0, 4.6), layout="constrained")
        ax = fig.subplots()
        plot_subset(res, subset_grid(res, robot, 241), ax=ax,
                    window_states=None if sol is None else sol.states)
        ax.set_title("Certified convex subset of the goal preimage (paper scenario)",
                     fontsize=10)
        fig.savefig(args.figure, dpi=90)
        print(f"wrote {args.figure}")


if __name__ == "__main__":
    main()
