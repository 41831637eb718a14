"""The files of ``robustjump reproduce --system throw``: figures, throw.gif, summary.json,
report.md."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from robustjump.core.io import write_json
from robustjump.plots import throw as plots
from robustjump.throwing.pipeline import ThrowRun, release_states, throw_states

__all__ = ["write_throw_outputs", "throw_report"]

#: The tube-acceleration result on planar throws of real objects (EPFL), for comparison.
TUBE_ACCELERATION_SUCCESS = 0.97
TUBE_ACCELERATION_WHAT = ("planar throws of real objects, robust to gripper-opening delay, "
                          "computed online")


def throw_report(run: ThrowRun) -> str:
    """``report.md``: the three throws, the windows and the success rates."""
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
        "| problem | steps | objective | solve time (ms) |", "| --- | --- | --- | --- |",
    ]
    for name, r in s["synthesis"].items():
        if "objective" not in r:
            lines.append(f"| {name} | 0 | {r.get('message', '')} | |")
            continue
        lines.append(f"| {name} | {r['steps']} | {r['objective']:.4g} | "
                     f"{1e3 * r['solve_time']:.2f} |")
    lines += ["", f"Run time {s['timings']['total']:.1f} s.", ""]
    return "\n".join(lines)


def write_throw_outputs(run: ThrowRun, out: Path, gif: bool = True) -> dict[str, Any]:
    """Write every file of the run into ``out``; returns the summary."""
    out = Path(out)
    states = {name: throw_states(run.arm, t) for name, t in run.throws.items()}
    delays = (0.0, 0.02, 0.04, 0.08)
    best = run.best.name

    def strobe(name: str) -> Any:
        rel = release_states(run.arm, run.throws[name], delays)
        return plots.strobe(run, name, states[name], delays, rel)

    figs = {
        "throw_preimage_sections.png": plots.preimage_sections(run, states),
        "throw_strobe_most_robust.png": strobe(best),
        "throw_strobe_arbitrary.png": strobe("arbitrary"),
        "throw_torques.png": plots.torques(run),
        "throw_success_vs_delay.png": plots.success_curves(run),
    }
    for name, fig in figs.items():
        fig.savefig(out / name, dpi=110)
    if gif:
        plots.throw_animation(run, out / "throw.gif", best, states[best])
    summary = run.summary()
    write_json(out / "summary.json", summary)
    (out / "report.md").write_text(throw_report(run), "utf-8")
    return summary
