"""What a pipeline run writes: ``report.md``, the figures, the animation and the JSON files.

Everything here draws or formats a :class:`robustjump.pipeline.PipelineResult`; nothing is
computed (the figures' backgrounds, the continuous swing of Fig. 4 and the animation's
frames are the result's :class:`~robustjump.stepresults.FigureViews`).  The figures are made
with matplotlib's object-oriented API, so no backend is selected here.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from robustjump.climbing.scenario import Scenario
from robustjump.core import checks
from robustjump.core.io import write_json
from robustjump.core.plan import Plan
from robustjump.errors import ConfigError
from robustjump.pipeline import PipelineResult
from robustjump.plots import globaljump as pglobal
from robustjump.plots import nonconvex as pnc
from robustjump.plots import preimage as ppre
from robustjump.plots import swing as pswing
from robustjump.plots import synthesis as psyn
from robustjump.plots import torque as ptorque
from robustjump.plots.animation import write_jump_animation
from robustjump.plots.batch import Job, run_jobs
from robustjump.plots.style import DPI, check_formats, save_figure

__all__ = ["FIGURES", "PAPER_SECTIONS", "TORQUE_PLANS", "is_paper_scenario", "render_report",
           "torque_plans", "write_outputs"]

#: The figures :func:`write_outputs` writes, in order.
FIGURES: tuple[str, ...] = (
    "fig3_preimage.png",
    "fig4_arbitrary.png",
    "fig5_most_robust.png",
    "fig6_linear_vs_nonlinear.png",
    "fig7_full_trajectories.png",
    "fig8_most_precise.png",
    "fig9_tradeoff.png",
    "fig11_non_convex.png",
    "fig12_global.png",
    "fig13_torque.png",
)


# --------------------------------------------------------------------------- report.md
def _fmt(x: float | None, nd: int = 3) -> str:
    return "n/a" if x is None else f"{x:.{nd}f}"


#: The sections that make a scenario the paper's (the rest are numerical settings).
PAPER_SECTIONS: tuple[str, ...] = ("robot", "jump", "nominal", "start", "synthesis")


def is_paper_scenario(scenario: Scenario) -> bool:
    """Whether ``scenario`` is the paper's jump (the embedded scenario's physical sections).

    Only then do the report and the console compare with the paper's numbers and make
    remarks about its nominal state; the numerical settings (grids, planner, seeds) may
    differ.
    """
    checks.instance(scenario, "scenario", Scenario)
    paper = Scenario.paper()
    return all(getattr(scenario, k) == getattr(paper, k) for k in PAPER_SECTIONS)



def _tightening(syn: Mapping[str, float]) -> str:
    """The sentence on ``synthesis.headroom`` / ``margin`` (empty when both are zero)."""
    h, mu = float(syn.get("headroom", 0.0)), float(syn.get("margin", 0.0))
    if h == 0.0 and mu == 0.0:
        return ""
    return (f" Every plan keeps a torque headroom h = {h:g} N·m (|τ| ≤ limit − h) and every "
            f"window a catch margin μ = {mu:g} m (catch distance ≤ ε − μ); the times below "
            "are measured on the true robot and ε.")

def render_report(result: PipelineResult) -> str:
    """``report.md``: the run's numbers (beside the paper's on its scenario) and the figures.

    On the paper's scenario (:func:`is_paper_scenario`) the table has a column with the
    paper's numbers and a section explains where and why they differ; on any other
    scenario the text describes that scenario only.  Optional parts of the run that failed
    are listed under their own heading.
    """
    checks.instance(result, "result", PipelineResult)
    s = result.to_dict()
    paper = is_paper_scenario(result.scenario)
    tr = s["trajectories"]
    arb, mr = tr["arbitrary"], tr["most_robust"]
    mrf, mp = tr["most_robust_full"], tr["most_precise"]
    t_arb = arb["time_in_preimage_nonlinear"]
    t_mr = mrf["time_in_preimage_nonlinear"]
    ratio = t_mr / t_arb if t_arb > 0 else float("inf")
    sc = s["scenario"]
    nom = s["nominal"]
    auto = " (automatic: the middle of the global window)" if nom.get("auto") else ""

    def row(quantity: str, theirs: str, ours: str) -> str:
        return f"| {quantity} | {theirs} | {ours} |" if paper else f"| {quantity} | {ours} |"

    lines = [
        "# robustjump reproduction report" if paper else "# robustjump report",
        "",
        f"robustjump {s['robustjump_version']}. Scenario"
        f"{' (the paper' + chr(8217) + 's)' if paper else ''}: L = {sc['robot']['length']} m, "
        f"m = {sc['robot']['mass']} kg, g = {sc['robot']['gravity']} m/s², "
        f"|τ| ≤ {sc['robot']['torque_limit']} N·m, peg B at {sc['jump']['peg_offset']} m, "
        f"ε = {sc['jump']['catch_radius']} m, catching end {sc['jump']['catch_end']}, "
        f"start state {sc['start']['state']}, dt = {sc['synthesis']['dt']} s. Nominal detach "
        f"state (θ0, θ̇0) = ({nom['theta0']:.4f}, {nom['thetadot0']:.4f}){auto}."
        + _tightening(sc["synthesis"]),
        "",
        "## Paper vs robustjump" if paper else "## Results",
        "",
        "| quantity | paper | robustjump |" if paper else "| quantity | robustjump |",
        "|---|---|---|" if paper else "|---|---|",
        row("arbitrary (planner) trajectory: time in the goal preimage", "0.1 s",
            f"{_fmt(t_arb)} s"),
        row("most-robust window in the convex subset (linear synthesis, at the control "
            "instants)", "0.26 s", f"{mr['window_steps'] * mr['dt']:.2f} s "
            f"({mr['window_steps']} steps)"),
        row("most-robust trajectory: time in the convex subset (continuous linear model)",
            "—", f"{_fmt(mr['time_in_subset_linear'])} s"),
        row("most-robust trajectory: time in the convex subset (nonlinear model)", "—",
            f"{_fmt(mrf['time_in_subset_nonlinear'])} s"),
        row("most-robust trajectory: time in the goal preimage (nonlinear model)", "—",
            f"{_fmt(t_mr)} s"),
        row("robustness gain (most robust / arbitrary, goal preimage)", "> 2 (0.26 / 0.1)",
            _fmt(ratio, 2)),
        row(f"most precise, T = {_fmt(mp.get('required_window', 0.1), 2)} s: minimum γ",
            "not given", _fmt(mp.get("gamma"), 4)),
        row("largest linear-vs-nonlinear deviation over the most-robust window",
            '"very close"', f"{mr['max_linear_deviation']:.2e}"),
    ]
    nc = s.get("non_convex")
    if nc is not None and "non_convex" in tr:
        t_nc = tr["non_convex"]["time_in_preimage_nonlinear"]
        lines += [
            row("non-convex synthesis in the box: time in the goal preimage (nonlinear)",
                "future work", f"{_fmt(t_nc)} s ({_fmt(t_nc / t_mr if t_mr > 0 else None, 2)}"
                "× the convex most-robust)"),
            row("grid upper bound on any torque-bounded controller's window in the box", "—",
                f"{nc['viability_bound_steps']} steps = {_fmt(nc['viability_bound_s'])} s "
                f"(grid {nc['viability_resolution']}); non-convex window "
                f"{nc['window_steps']} steps, achieved / bound = "
                f"{_fmt(nc['achieved_over_bound'], 3)}"),
        ]
    gb = s.get("global_bound")
    if gb is not None and "global_full" in tr:
        g_full = tr["global_full"]
        t_g = g_full["time_in_preimage_nonlinear"]
        where = gb["where"]
        lines += [
            row("most robust jump anywhere in the preimage (global mode): full swing from the "
                "start state, time in the goal preimage (nonlinear)", "—",
                f"{_fmt(t_g)} s ({tr['global']['window_steps']} steps; "
                f"{_fmt(t_g / t_arb if t_arb > 0 else None, 1)}× the arbitrary plan, "
                f"{_fmt(t_g / t_mr if t_mr > 0 else None, 2)}× the convex most-robust)"),
            row("grid upper bound on any torque-bounded controller's window anywhere in the "
                "band", "—", f"{gb['steps']} steps = {_fmt(gb['seconds'])} s (grid "
                f"{gb['resolution']}, deepest cells near (θ0, θ̇0) = ({where[0]:.3f}, "
                f"{where[1]:.3f})); achieved / bound = "
                f"{_fmt(s['global']['achieved_over_bound'], 3)}"
                + (f"; not refined: {gb['refinement_skipped']}"
                   if gb.get("refinement_skipped") else "")),
        ]
    lines += ["", "## Nonlinear validation", ""]
    lin, non = mrf["time_in_subset_linear"], mrf["time_in_subset_nonlinear"]
    if non + 1e-9 < lin:
        lines.append(
            f"**The nonlinear window falls short of the linear one**: under the same torque "
            f"the nonlinear model stays {non:.4f} s in the convex subset against {lin:.4f} s "
            "for the linear model."
        )
    else:
        lines.append(
            f"Under the same torque the nonlinear model stays {non:.4f} s in the convex subset "
            f"(linear model: {lin:.4f} s); the largest deviation between the two over the "
            f"window is {mr['max_linear_deviation']:.2e} (rad, rad/s)."
        )
    if result.failures:
        lines += ["", "## Parts that failed", ""]
        lines += [f"* **{f.part}** ({f.step}): {f.error}: {f.message}. The run went on "
                  "without it." for f in result.failures]
    figure_rows = [
        "| ![Fig. 3](fig3_preimage.png) | ![Fig. 4](fig4_arbitrary.png) |",
        "| ![Fig. 5](fig5_most_robust.png) | ![Fig. 6](fig6_linear_vs_nonlinear.png) |",
        "| ![Fig. 7](fig7_full_trajectories.png) | ![Fig. 8](fig8_most_precise.png) |",
        "| ![Fig. 9](fig9_tradeoff.png) | ![Fig. 11](fig11_non_convex.png) |",
    ]
    figure_rows.append("| ![Fig. 12](fig12_global.png) | ![Fig. 13](fig13_torque.png) |"
                       if gb is not None else "| ![Fig. 13](fig13_torque.png) | |")
    lines += ["", "## Figures", "", "| | |", "|---|---|", *figure_rows, "",
              "![jump](jump.gif)", "",
              "## Where and why the numbers differ" if paper else "## Notes", ""]
    if paper:
        lines += [
            "* The paper leaves gravity, the torque limit, ε and the time step open; this run "
            "uses the values above. With L = 1 m and peg B at (2, −2) m the nominal detach "
            "state (1.3, −3.2) lands the free end on peg B only at a low gravity, hence the "
            "lunar default.",
            "* The paper's eq. 2 has a sign error (the term −θ̇0 t cos θ0 must be "
            "+θ̇0 t cos θ0); with the corrected flight model (1.3, −3.2) lies just outside the "
            "ε = 0.1 m preimage, so the nominal rate is taken on the ε = 0 centre curve: "
            f"θ̇0 = {nom['thetadot0']:.4f}.",
            "* The paper does not say how its convex subset was built; the window it allows "
            "depends on its shape. robustjump builds it with IRIS, certifies it against the "
            "exact catch distance and picks the candidate with the longest most-robust "
            "window.",
        ]
    else:
        lines += [
            "* The convex subset is built with IRIS about the nominal state, certified against "
            "the exact catch distance, and chosen for the longest most-robust window.",
        ]
    lines += [
        "* The flight model is derived from the rigid bar's ballistic motion and checked "
        "against a direct integration of two point masses on a rigid massless link.",
        "* The arbitrary trajectory comes from a randomized planner: its time in the preimage "
        "depends on the seed and on where the planner happens to cross the thin band.",
        "* Times in the preimage are measured on the continuous nonlinear trajectory (resolved "
        "to 1e-4 s), the linear times on the continuous linear model; the window of the "
        "synthesis itself is a whole number of steps of dt and constrains the states at the "
        "control instants only, so the continuous trajectory can cut a corner of the subset "
        "between two instants: that is why the continuous times in the subset are shorter than "
        "the synthesised window. The time in the true preimage is longer, because the subset "
        "is only part of the preimage.",
        "* The box-local method (convex subset, Problems 2–5, non-convex synthesis in the box) "
        "works near the nominal state; the global mode searches the whole periodic band and "
        "may find a longer window elsewhere.",
        "",
    ]
    return "\n".join(lines)


# --------------------------------------------------------------------------- figures
def write_outputs(
    result: PipelineResult,
    out_dir: str | Path,
    *,
    formats: Iterable[str] = ("png",),
    dpi: float = DPI,
    workers: int = 2,
) -> list[Path]:
    """Write every figure, ``summary.json``, ``timings.json``, ``report.md`` and ``jump.gif``.

    ``out_dir`` must exist (use :func:`robustjump.core.io.staged_output` around this call so a
    failure leaves the final folder untouched).

    Parameters
    ----------
    result : PipelineResult
        A run with its figure views (``result.views``).
    out_dir : str or Path
        The folder to write into.
    formats : iterable of {"png", "pdf", "svg"}
        The formats of each figure (:func:`robustjump.plots.style.save_figure`).
    dpi : float
        Resolution of PNG figures.
    workers : int
        Processes that draw the figures and the animation at once
        (:func:`robustjump.plots.batch.run_jobs`; 1: in turn, in this process).

    Returns
    -------
    list of Path
        The paths written.
    """
    checks.instance(result, "result", PipelineResult)
    checks.path(out_dir, "out_dir")
    views = result.views
    if views is None:
        raise ValueError("the result has no figure views; run the pipeline's last step")
    out = Path(out_dir)
    fmts = check_formats(formats)
    scenario = result.scenario
    robot = result.robot
    nominal = result.nominal
    poly = result.subset.polytope
    metrics, plans, curves = result.metrics, result.plan_objects, result.curves
    dt = scenario.synthesis.dt
    written: list[Path] = []
    jobs: list[Job] = []

    def save(draw: Callable[[], Figure], name: str) -> None:
        jobs.append(lambda: save_figure(draw(), out / name, fmts, dpi))

    # the animation first: the longest job, drawn beside the figures
    jobs.append(lambda: write_jump_animation(out / "jump.gif", views.jump,
                                             result.preimage.grid,
                                             curves=list(views.centre_curve),
                                             title="most-robust plan"))
    save(lambda: ppre.figure_preimage(result.preimage.grid, nominal=nominal,
                                      curves=list(views.centre_curve), peg=robot.peg_offset,
                                      catch_end=robot.catch_end), "fig3_preimage.png")
    save(lambda: pswing.figure_arbitrary(
        views.swing, duration=metrics["arbitrary"].time_in_preimage_nonlinear),
        "fig4_arbitrary.png")

    mr = result.robust.most_robust
    entry = result.robust.entry_sets
    pairs = []
    if entry is not None:
        ks = sorted({max(1, mr.steps * q // 4) for q in (1, 2, 3)} | {mr.steps})
        pairs = [(k, entry.sets[k]) for k in ks if k < len(entry.sets)]
    save(lambda: psyn.figure_most_robust(views.zoom, poly, mr.states, entry_sets=pairs,
                                         nominal=nominal, dt=dt), "fig5_most_robust.png")

    t_ctrl = np.arange(mr.steps + 1) * dt
    non = curves["most_robust"].nonlinear[: mr.steps + 1]
    save(lambda: psyn.figure_linear_vs_nonlinear(t_ctrl, mr.states, t_ctrl, non,
                                                 subset=poly),
         "fig6_linear_vs_nonlinear.png")

    arb_states = curves["arbitrary"].nonlinear[: plans["arbitrary"].window_start_index + 1]
    full = curves["most_robust_full"].nonlinear
    rf = plans["most_robust_full"]
    ws, we = rf.window_start_index, rf.window_end_index
    save(lambda: psyn.figure_full_trajectories(arb_states, full[: we + 1], nominal=nominal,
                                               x0=mr.x0, window=full[ws : we + 1]),
         "fig7_full_trajectories.png")

    mp = result.most_precise
    gamma = mp.gamma
    if gamma is None:
        raise ValueError("the most-precise result has no gamma")
    save(lambda: psyn.figure_most_precise(views.zoom, poly, views.scaled_subset, mp.states,
                                          nominal=nominal, gamma=gamma, dt=dt),
         "fig8_most_precise.png")

    t = result.tradeoff
    save(lambda: psyn.figure_tradeoff(t.window, t.min_input_norm, t.min_gamma),
         "fig9_tradeoff.png")

    nc, nc_view = result.non_convex, views.non_convex
    if nc is not None and nc_view is not None:
        save(lambda: pnc.figure_non_convex(
            nc_view, nc.result,
            convex_states=curves["most_robust"].nonlinear[: mr.steps + 1],
            polytope=poly, viability=nc.viability,
        ), "fig11_non_convex.png")

    g = result.global_jump
    if g is not None:
        local = result.plans.get("non_convex", result.plans["most_robust"])
        save(lambda: pglobal.figure_global(
            result.preimage.grid, g.window.window.states,
            time_in_preimage=metrics["global"].time_in_preimage_nonlinear, dt=dt,
            zoom=views.global_zoom, bound=g.window.bound,
            local_states=local.curves.nonlinear[: local.plan.window_steps + 1],
            local_box=None if nc is None else nc.result.box,
            nominal=nominal,
        ), "fig12_global.png")

    save(lambda: ptorque.figure_torques(torque_plans(plans), lower=-robot.torque_limit,
                                        upper=robot.torque_limit), "fig13_torque.png")

    # independent figures, drawn in ``workers`` processes at once
    written += run_jobs(jobs, workers)

    result.save(out / "summary.json")
    write_json(out / "timings.json", result.timings)
    (out / "report.md").write_text(render_report(result), "utf-8")
    written += [out / "summary.json", out / "timings.json", out / "report.md"]
    return written


#: The plans of the torque figure, in order.
TORQUE_PLANS: tuple[str, ...] = ("arbitrary", "most_robust", "most_robust_full",
                                 "most_precise", "non_convex", "global", "global_full")


def torque_plans(plans: Mapping[str, Plan]) -> dict[str, Plan]:
    """The plans of Fig. 13, in the order of :data:`TORQUE_PLANS` (then any others)."""
    if not isinstance(plans, Mapping):
        raise ConfigError(f"plans must be a mapping of names to plans, got "
                          f"{type(plans).__name__}")
    checks.instances(list(plans.values()), "plans", Plan)
    names = [n for n in TORQUE_PLANS if n in plans] + [n for n in plans
                                                       if n not in TORQUE_PLANS]
    return {n: plans[n] for n in names}
