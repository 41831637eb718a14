"""The files of ``robustjump reproduce --system throw``: figures, throw.gif, summary.json,
timings.json, report.md."""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path
from typing import Any

from robustjump.core import checks
from robustjump.core.io import write_json
from robustjump.plots import throw as plots
from robustjump.plots.batch import Job, run_jobs
from robustjump.plots.style import DPI, check_formats, save_figure
from robustjump.throwing.pipeline import ThrowRun
from robustjump.throwing.views import throw_views

__all__ = ["THROW_FIGURES", "write_throw_outputs", "throw_report"]

#: The tube-acceleration result on planar throws of real objects (EPFL), for comparison.
TUBE_ACCELERATION_SUCCESS = 0.97
TUBE_ACCELERATION_WHAT = ("planar throws of real objects, robust to gripper-opening delay, "
                          "computed online")


def throw_report(run: ThrowRun) -> str:
    """``report.md``: the three throws, the windows and the success rates."""
    checks.instance(run, "run", ThrowRun)
    s = run.summary()
    D = run.scenario.release.delay_max
    tr = s["trajectories"]
    lines = [
        "# The throw", "",
        f"Basket at ({run.arm.target[0]}, {run.arm.target[1]}) m, half-width "
        f"{run.arm.half_width} m; gripper delay up to D = {D} s; dt = "
        f"{run.scenario.synthesis.dt} s.", "",
        "| throw | release command at | window (steps) | time in the preimage (s) | "
        f"success, delay uniform in [0, D] ({s['success_at_delay_max']['arbitrary']['samples']}"
        " samples) |",
        "| --- | --- | --- | --- | --- |",
    ]
    for name, t in tr.items():
        e = s["success_at_delay_max"][name]
        lines.append(
            f"| {name} | {t['window_start_index'] * t['dt']:.3f} s | {t['window_steps']} | "
            f"{t['time_in_preimage_nonlinear']:.4f} | {100 * e['success_rate']:.3f} % "
            f"[{100 * e['ci_low']:.3f}, {100 * e['ci_high']:.3f}] |")
    best = s["best"]
    ratio = s["ratio_best_to_arbitrary"]
    lines += [
        "",
        f"The most robust throw is `{best}`: it tolerates every delay up to "
        f"{tr[best]['time_in_preimage_nonlinear']:.3f} s"
        + (f", {ratio:.0f} times the arbitrary throw's time in the preimage." if ratio else "."),
        "",
        "## Against tube acceleration", "",
        f"Tube acceleration reports {100 * TUBE_ACCELERATION_SUCCESS:.0f} % success on "
        f"{TUBE_ACCELERATION_WHAT}. Here the same two quantities, on the model: the delay "
        f"tolerated ({tr[best]['time_in_preimage_nonlinear']:.3f} s for `{best}`, D = {D} s "
        f"asked) and the success rate at delays uniform in [0, D] "
        f"({100 * s['success_at_delay_max'][best]['success_rate']:.3f} %, arbitrary throw "
        f"{100 * s['success_at_delay_max']['arbitrary']['success_rate']:.3f} %). The model has "
        "no tracking error, sensor noise or object slip, which the hardware result includes.",
        "",
        "## Problems 2-5 on the linearisation", "",
        "| problem | steps | objective |", "| --- | --- | --- |",
    ]
    for name, r in s["synthesis"].items():
        if "objective" not in r:
            lines.append(f"| {name} | 0 | {r.get('message', '')} |")
            continue
        lines.append(f"| {name} | {r['steps']} | {r['objective']:.4g} |")
    lines += ["", "The wall times of the stages and of each solve are in `timings.json`.", ""]
    return "\n".join(lines)


#: The figures of a throw run (without suffix), in the order written.
THROW_FIGURES: tuple[str, ...] = (
    "throw_preimage_sections", "throw_strobe_most_robust", "throw_strobe_arbitrary",
    "throw_torques", "throw_success_vs_delay")


def write_throw_outputs(run: ThrowRun, out: Path, gif: bool = True, *,
                        formats: Iterable[str] = ("png",), dpi: float = DPI,
                        workers: int = 2) -> dict[str, Any]:
    """Write every file of the run into ``out``; returns the summary.

    Parameters
    ----------
    run : ThrowRun
    out : Path
        The folder to write into.
    gif : bool
        Also write ``throw.gif`` (and ``throw.mp4`` when ffmpeg is installed).
    formats : iterable of {"png", "pdf", "svg"}
        The formats of each figure.
    dpi : float
        Resolution of PNG figures.
    workers : int
        Processes drawing the figures and the animation at once
        (:func:`robustjump.plots.batch.run_jobs`).
    """
    checks.instance(run, "run", ThrowRun)
    checks.path(out, "out")
    out = Path(out)
    fmts = check_formats(formats)
    views = throw_views(run)
    best = run.best.name
    names = dict(zip(THROW_FIGURES, (
        lambda: plots.figure_throw_sections(views.sections),
        lambda: plots.figure_throw_strobe(views.strobes[best]),
        lambda: plots.figure_throw_strobe(views.strobes["arbitrary"]),
        lambda: plots.figure_throw_torques(views.curves),
        lambda: plots.figure_throw_failure(views.curves)), strict=True))
    jobs: list[Job] = []
    if gif:  # the longest first
        jobs.append(lambda: plots.write_throw_animation(out / "throw.gif", views.frames))

    def figure_job(name: str, draw: Any) -> Job:
        return lambda: save_figure(draw(), out / f"{name}.png", fmts, dpi)

    jobs += [figure_job(name, draw) for name, draw in names.items()]
    run_jobs(jobs, workers)
    summary = run.summary()
    write_json(out / "summary.json", summary)
    write_json(out / "timings.json", run.timing_summary())
    (out / "report.md").write_text(throw_report(run), "utf-8")
    return summary
