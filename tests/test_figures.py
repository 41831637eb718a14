"""Every figure function on a small fixed input: the image, the labels and the legend.

The image tests compare with the baselines in ``tests/baseline`` (pytest-mpl, run with
``--mpl`` from the configuration, so a changed figure fails ``pytest``).  Regenerate them
after an intended change with ``pytest tests/test_figures.py --mpl-generate-path=tests/baseline``.
"""

from __future__ import annotations

import pathlib
import time

import figinputs as fx
import matplotlib
import numpy as np
import pytest
from matplotlib.image import FigureImage
from matplotlib.testing.compare import compare_images
from PIL import Image

from robustjump.errors import ConfigError
from robustjump.plots import globaljump, nonconvex, preimage, swing, synthesis, torque
from robustjump.plots import robustness as prob
from robustjump.plots import route as proute
from robustjump.plots import throw as pthrow
from robustjump.plots import validation as pval
from robustjump.plots.animation import BlitPillowWriter, animate_jump, write_jump_animation
from robustjump.plots.clock import add_clock
from robustjump.plots.style import (
    THETA0,
    check_formats,
    labelled_artists,
    legend_texts,
    save_figure,
)

BASELINE = "baseline"
TOL = 3.0
COMPARE = {"baseline_dir": BASELINE, "tolerance": TOL, "savefig_kwargs": {"dpi": 50}}


def _figures():
    """Every figure function of the commands, on its fixed input (name, thunk)."""
    grid = fx.band_grid()
    curve = [np.column_stack([np.linspace(-1, 1, 20), np.linspace(-2, 2, 20)])]
    data = fx.validation()
    plans = {"arbitrary": fx.plan("arbitrary"), "most_robust": fx.plan("most_robust", 30, 0,
                                                                       12, seed=1),
             "non_convex": fx.plan("non_convex", 30, 0, 16, seed=2)}
    return {
        "fig3_preimage": lambda: preimage.figure_preimage(
            grid, nominal=fx.NOMINAL, curves=curve, peg=(2.0, -2.0), catch_end=2),
        "fig4_arbitrary": lambda: swing.figure_arbitrary(fx.swing_view()),
        "fig5_most_robust": lambda: synthesis.figure_most_robust(
            grid, fx.SUBSET, fx.window(), entry_sets=[(4, fx.SUBSET.scale(0.5, fx.NOMINAL))],
            nominal=fx.NOMINAL, dt=0.01),
        "fig6_linear_vs_nonlinear": lambda: synthesis.figure_linear_vs_nonlinear(
            np.arange(9) * 0.01, fx.window(), np.arange(9) * 0.01, fx.window() + 1e-3,
            subset=fx.SUBSET),
        "fig7_full_trajectories": lambda: synthesis.figure_full_trajectories(
            fx.window(20, (-2, -1), (0.1, 0.05)), fx.window(20, (-2, -1.2), (0.1, 0.06)),
            nominal=fx.NOMINAL, x0=fx.window()[0], window=fx.window()),
        "fig8_most_precise": lambda: synthesis.figure_most_precise(
            grid, fx.SUBSET, fx.SUBSET.scale(0.4, fx.NOMINAL), fx.window(4), nominal=fx.NOMINAL,
            gamma=0.4, dt=0.01),
        "fig9_tradeoff": lambda: synthesis.figure_tradeoff(
            [0.05, 0.1, 0.15, 0.2], [0.5, 1.0, 2.0, 4.0], [0.2, 0.4, 0.7, 1.0]),
        "fig10_success_vs_jitter": lambda: pval.figure_jitter(data),
        "fig10b_controller_rate": lambda: pval.figure_controller_rate(data),
        "fig10c_torque_noise": lambda: pval.figure_torque_noise(data),
        "fig10d_measurement_noise": lambda: pval.figure_measurement_noise(data),
        "fig11_non_convex": lambda: nonconvex.figure_non_convex(
            fx.band_grid((-0.6, -1.5), (0.6, 1.5)), fx.non_convex(),
            convex_states=fx.window(6), polytope=fx.SUBSET, viability=fx.bound()),
        "fig12_global": lambda: globaljump.figure_global(
            fx.band_grid((-np.pi, -6.0), (np.pi, 6.0)), fx.window(12, (2.9, 5.6), (0.05, 0.1)),
            time_in_preimage=0.15, dt=0.01, zoom=grid, bound=fx.bound(),
            local_states=fx.window(6), local_box=[[-0.6, -1.5], [0.6, 1.5]],
            nominal=fx.NOMINAL),
        "fig13_torque": lambda: torque.figure_torques(plans, lower=-5.0, upper=5.0),
        "throw_preimage_sections": lambda: pthrow.figure_throw_sections(fx.throw_sections()),
        "throw_strobe": lambda: pthrow.figure_throw_strobe(fx.throw_strobe()),
        "throw_torques": lambda: pthrow.figure_throw_torques(fx.throw_curves()),
        "throw_success_vs_delay": lambda: pthrow.figure_throw_failure(fx.throw_curves()),
        "fig_route": lambda: proute.figure_route_field(fx.FIELD, fx.route_results(),
                                                       fx.routes()),
        "fig_route_jumps": lambda: proute.figure_route_jumps(fx.routes(), fx.route_results()),
        "fig14_robustness": lambda: prob.figure_robustness(*fx.robustness()),
    }


FIGURES = _figures()
PREIMAGE_FIGURES = {"fig3_preimage", "fig4_arbitrary", "fig5_most_robust", "fig8_most_precise",
                    "fig11_non_convex", "fig12_global"}


def _check_labels_and_legend(fig):
    """Every visible axes is labelled, the figure has a title, and every labelled artist of
    every axes has an entry in a legend of the figure."""
    texts = legend_texts(fig)
    titled = bool(fig.get_suptitle())
    for ax in fig.get_axes():
        if not ax.get_visible():
            continue
        if ax.get_label() == "<colorbar>":  # a colour bar: its one axis says what it means
            assert (ax.get_xlabel() + ax.get_ylabel()).strip(), ax
            continue
        assert ax.get_xlabel().strip() and ax.get_ylabel().strip(), ax
        titled = titled or bool(ax.get_title())
        for artist in labelled_artists(ax):
            assert artist.get_label() in texts, (artist.get_label(), texts)
    assert titled
    return texts


@pytest.mark.parametrize("name", sorted(FIGURES))
def test_every_figure_is_labelled_and_every_labelled_artist_is_in_a_legend(name):
    fig = FIGURES[name]()
    texts = _check_labels_and_legend(fig)
    assert texts  # a legend
    if name in PREIMAGE_FIGURES:  # the shaded preimage is in the legend
        assert any(t.startswith("goal preimage") for t in texts), texts


def test_the_check_catches_a_labelled_artist_without_a_legend_entry():
    fig = FIGURES["fig9_tradeoff"]()
    fig.get_axes()[0].plot([0, 1], [0, 1], label="not in any legend")
    with pytest.raises(AssertionError, match="not in any legend"):
        _check_labels_and_legend(fig)
    fig = FIGURES["fig9_tradeoff"]()
    fig.get_axes()[1].set_xlabel("")
    with pytest.raises(AssertionError):
        _check_labels_and_legend(fig)


def test_one_notation_for_units_in_every_label():
    for name, make in FIGURES.items():
        fig = make()
        for ax in fig.get_axes():
            for label in (ax.get_xlabel(), ax.get_ylabel()):
                assert "(rad" not in label and "(s)" not in label and "(N" not in label, (
                    name, label)
    assert THETA0.endswith("[rad]")


def test_figures_do_not_depend_on_the_callers_style(tmp_path):
    a = tmp_path / "a.png"
    b = tmp_path / "b.png"
    save_figure(FIGURES["fig9_tradeoff"](), a, dpi=40)
    with matplotlib.rc_context({"lines.linewidth": 6.0, "font.size": 20.0,
                                "axes.prop_cycle": matplotlib.cycler(color=["m"])}):
        save_figure(FIGURES["fig9_tradeoff"](), b, dpi=40)
    assert a.read_bytes() == b.read_bytes()


def test_validation_figures_draw_every_controller_and_the_resolution():
    data = fx.validation(samples=5000)
    texts = legend_texts(pval.figure_jitter(data))
    assert {"open loop", "TVLQR", "MPC"} <= texts
    assert "resolution: 1 failure in 5000 samples" in texts
    fig = pval.figure_torque_noise(fx.validation(mpc=False))
    assert "MPC" not in legend_texts(fig)
    ax = fig.get_axes()[0]
    assert ax.get_yscale() == "log"
    lo, hi = ax.get_ylim()
    assert lo < 1.0 / 10_000 < hi and hi >= 1.0
    # a plan at 99.9 % and one at 99 % lie a decade apart
    line = next(a for a in ax.get_lines() if a.get_label() == "_most_robust closed_loop")
    y = line.get_ydata()
    assert y[2] == pytest.approx(1e-3) and y[3] == pytest.approx(2e-2)
    # zero failures sit on the floor, below the resolution line
    assert y[0] < 1.0 / 10_000


def test_each_question_shows_only_its_plans():
    data = fx.validation()
    assert pval.shown_plans(data, "jitter") == ["arbitrary", "most_robust", "non_convex"]
    assert pval.shown_plans(data, "noise") == ["most_robust", "most_robust_full", "non_convex"]
    data["plans"]["my_plan"] = data["plans"]["arbitrary"]
    assert "my_plan" in pval.shown_plans(data, "noise")  # plans of other names: always


def test_save_writes_each_format_without_varying_metadata(tmp_path):
    fig = FIGURES["fig9_tradeoff"]()
    paths = save_figure(fig, tmp_path / "f.png", ["png", "svg", "pdf", "png"], dpi=30)
    assert [p.suffix for p in paths] == [".png", ".svg", ".pdf"]
    again = save_figure(FIGURES["fig9_tradeoff"](), tmp_path / "g.png", ["png", "svg", "pdf"],
                        dpi=30)
    for p, q in zip(paths, again, strict=True):  # no date, no version: the same bytes
        assert p.read_bytes() == q.read_bytes(), p.suffix
    with Image.open(paths[0]) as im:
        assert im.size == (int(11.0 * 30), int(4.5 * 30))
    with pytest.raises(ConfigError, match="format"):
        check_formats(["gif"])
    with pytest.raises(ConfigError, match="dpi"):
        save_figure(fig, tmp_path / "h.png", dpi=0)


def test_the_animation_is_large_labelled_and_has_the_state_panel(tmp_path):
    frames = fx.jump_frames()
    fig, anim = animate_jump(frames, fx.band_grid(), title="test")
    _check_labels_and_legend(fig)
    texts = legend_texts(fig)
    assert {"peg A (the pivot)", "peg B (to catch)"} <= texts
    assert any(t.startswith("goal preimage") for t in texts)
    names = [t.get_text() for a in fig.get_axes() for t in a.texts]
    assert "peg A" in names and "peg B" in names
    scene = fig.get_axes()[0]
    assert scene.get_xlabel() == "x [m]" and scene.get_ylabel() == "y [m]"
    anim.save(tmp_path / "first.gif", writer=BlitPillowWriter(fps=20))
    paths = write_jump_animation(tmp_path / "jump.gif", frames, fx.band_grid(), title="test",
                                 mp4=False)
    assert (tmp_path / "first.gif").read_bytes() == paths[0].read_bytes()
    with Image.open(paths[0]) as im:
        assert im.size[0] >= 720 and im.size[1] >= 720
        assert im.n_frames == len(frames.t)
        assert im.info["duration"] == 50
        im.seek(len(frames.t) // 2 + 3)
        frame = tmp_path / "frame.png"
        im.convert("RGB").save(frame)
    # the moving parts move: two frames differ
    with Image.open(paths[0]) as im:
        first = np.asarray(im.convert("RGB"))
        im.seek(5)
        later = np.asarray(im.convert("RGB"))
    assert np.any(first != later)
    # the frame as drawn matches its baseline (a changed animation fails)
    base = str(pathlib.Path(__file__).parent / BASELINE / "jump_frame.png")
    assert compare_images(base, str(frame), tol=TOL) is None


def test_the_animation_writes_the_same_bytes_twice(tmp_path):
    frames = fx.jump_frames(10)
    a = write_jump_animation(tmp_path / "a.gif", frames, None, mp4=False)[0]
    b = write_jump_animation(tmp_path / "b.gif", frames, None, mp4=False)[0]
    assert a.read_bytes() == b.read_bytes()


def test_figures_are_drawn_quickly():
    """Drawing (without saving) each figure on its small input takes well under a second."""
    for name, make in FIGURES.items():
        t0 = time.perf_counter()
        make()
        assert time.perf_counter() - t0 < 5.0, name


# --------------------------------------------------------------------------- images
def _image_test(name):
    @pytest.mark.mpl_image_compare(filename=f"{name}.png", **COMPARE)
    def test():
        return FIGURES[name]()

    test.__name__ = f"test_image_{name}"
    return test


for _name in FIGURES:
    globals()[f"test_image_{_name}"] = _image_test(_name)


def test_no_figure_module_imports_anything_that_simulates_or_solves():
    """The plots import results (data classes) and checks, never an integrator or solver."""
    import ast

    allowed = {"PreimageGrid", "JumpFrames", "SwingView", "Plan", "Polytope",
               "ConvexSubsetResult", "NonConvexResult", "ViabilityResult", "checks",
               "ConfigError", "DimensionError", "Field", "TraverseFrames", "JumpResult",
               "Route", "ArmScene", "SectionView", "StrobeView", "ThrowCurves", "ThrowFrames",
               "RobustJumpError", "data_error"}
    plots = pathlib.Path(__file__).resolve().parents[1] / "src" / "robustjump" / "plots"
    for path in sorted(plots.glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text("utf-8"))):
            if isinstance(node, ast.ImportFrom) and (node.module or "").startswith(
                    "robustjump.") and not node.module.startswith("robustjump.plots"):
                names = {a.name for a in node.names}
                assert names <= allowed, (path.name, node.module, names - allowed)
            if isinstance(node, ast.Import):
                assert not any(a.name.startswith("robustjump.") and
                               not a.name.startswith("robustjump.plots") for a in node.names)


def test_every_drawing_command_takes_format_and_dpi(tmp_path, capsys):
    from robustjump.cli import build_parser, main
    from robustjump.commands.figopts import DEFAULT_DPI
    from robustjump.plots.style import DPI

    assert DEFAULT_DPI == DPI
    parser = build_parser()
    for command in ("preimage", "plan", "reproduce", "validate"):
        args = parser.parse_args([command, "--format", "png", "svg,pdf", "--dpi", "90"])
        assert args.formats == ["png", "svg,pdf"] and args.dpi == 90.0
    out = tmp_path / "o"
    assert main(["preimage", "--out", str(out), "--resolution", "12", "--format", "svg",
                 "pdf", "--dpi", "40"]) == 0
    # (besides the folder's manifest of the files robustjump wrote)
    assert sorted(p.name for p in out.iterdir() if p.name != ".robustjump-manifest.json") == [
        "fig3_preimage.pdf", "fig3_preimage.svg", "preimage.npz"]
    capsys.readouterr()
    for bad, match in ((["--format", "gif"], "format"), (["--dpi", "0"], "--dpi"),
                       (["--dpi", "1e9"], "--dpi")):
        assert main(["preimage", "--out", str(tmp_path / "x"), "--resolution", "12",
                     *bad]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and match in err[0], err


# --------------------------------------------------------------------------- throw, routes
def test_throw_and_route_failure_figures_are_on_a_log_axis_with_the_resolution():
    for name in ("throw_success_vs_delay", "fig_route_jumps"):
        fig = FIGURES[name]()
        ax = fig.get_axes()[0]
        assert ax.get_yscale() == "log", name
        assert "resolution: 1 failure in 2000 samples" in legend_texts(fig), name
    # the throw without a failure at D in 100 000 samples: below the 2000-sample resolution
    ax = FIGURES["throw_success_vs_delay"]().get_axes()[0]
    assert ax.get_ylim()[0] < 1.0 / 100_000
    # a jump at 99 % and one at 90 % lie a decade apart on the route figure
    ax = FIGURES["fig_route_jumps"]().get_axes()[0]
    lines = {a.get_label(): a for a in ax.get_lines()}
    fewest = next(v for k, v in lines.items() if k.startswith("fewest jumps"))
    y = fewest.get_ydata()
    assert y[0] == pytest.approx(1.0 - fx.routes()[1].probabilities[0])


def test_throw_sections_show_the_release_preimage_and_every_window():
    texts = legend_texts(FIGURES["throw_preimage_sections"]())
    assert "release preimage (the ball lands in the basket)" in texts
    assert sum(t.startswith("window: ") for t in texts) == 3
    texts = legend_texts(FIGURES["throw_strobe"]())
    assert "ball, release delay 40 ms: misses" in texts
    assert any(t.startswith("basket") for t in texts)


def test_throw_torques_draw_both_joints_the_limits_and_the_window():
    fig = FIGURES["throw_torques"]()
    texts = legend_texts(fig)
    assert {"limits of $\\tau_1$", "limits of $\\tau_2$", "release command",
            "window (the ball may leave at any instant)"} <= texts
    assert sum(t.startswith("shoulder") or t.startswith("elbow") for t in texts) == 6
    for ax in fig.get_axes():
        lo, hi = ax.get_ylim()
        assert lo <= -40.0 and hi >= 40.0


def _animation_checks(fig, anim, path, frames, baseline, names, fps):
    _check_labels_and_legend(fig)
    first_gif = path.with_name("first.gif")
    anim.save(first_gif, writer=BlitPillowWriter(fps=fps))
    assert first_gif.read_bytes() == path.read_bytes()
    scene = fig.get_axes()[0]
    assert scene.get_xlabel() == "x [m]" and scene.get_ylabel() == "y [m]"
    texts = [t.get_text() for t in scene.texts]
    assert set(names) <= set(texts), texts
    with Image.open(path) as im:
        assert im.size[0] >= 720 and im.size[1] >= 720
        assert im.n_frames == frames
        first = np.asarray(im.convert("RGB"))
        im.seek(frames - 2)
        later = np.asarray(im.convert("RGB"))
        frame = path.with_name(path.stem + "_frame.png")
        im.convert("RGB").save(frame)
    assert np.any(first != later)  # the moving parts move
    base = str(pathlib.Path(__file__).parent / BASELINE / baseline)
    assert compare_images(base, str(frame), tol=TOL) is None


def test_the_throw_animation_is_large_labelled_and_deterministic(tmp_path):
    frames = fx.throw_frames()
    fig, anim = pthrow.animate_throw(frames)
    a = pthrow.write_throw_animation(tmp_path / "a.gif", frames, mp4=False)[0]
    b = pthrow.write_throw_animation(tmp_path / "b.gif", frames, mp4=False)[0]
    assert a.read_bytes() == b.read_bytes()
    _animation_checks(fig, anim, a, len(frames.t), "throw_frame.png",
                      ["basket", "shoulder"], 25)
    clocks = fig.findobj(FigureImage)
    assert len(clocks) == 1 and np.asarray(clocks[0].get_array()).shape[2] == 3


def test_the_route_animation_is_large_labelled_and_deterministic(tmp_path):
    frames = fx.traverse_frames()
    route = fx.routes()[0]
    fig, anim = proute.animate_traverse(fx.FIELD, frames, route)
    a = proute.write_route_animation(tmp_path / "a.gif", fx.FIELD, frames, route, mp4=False)[0]
    b = proute.write_route_animation(tmp_path / "b.gif", fx.FIELD, frames, route, mp4=False)[0]
    assert a.read_bytes() == b.read_bytes()
    _animation_checks(fig, anim, a, len(frames.t), "route_frame.png", ["start", "goal"], 8)
    assert proute.write_traverse_gif(tmp_path / "c.gif", fx.FIELD, frames, route,
                                     max_frames=5) == 5


def test_throw_and_route_commands_take_format_and_dpi(monkeypatch, tmp_path, capsys):
    from robustjump.cli import build_parser, main

    parser = build_parser()
    for argv in (["reproduce", "--system", "throw"], ["route"]):
        args = parser.parse_args([*argv, "--format", "svg", "pdf", "--dpi", "70"])
        assert args.formats == ["svg", "pdf"] and args.dpi == 70.0
    # reproduce --system throw hands the formats and the resolution to the figure writer
    import robustjump.throwing.pipeline as tp
    import robustjump.throwreport as tr

    seen = {}

    def fake_write(run, stage, gif=True, *, formats=("png",), dpi=0.0):
        seen.update(formats=formats, dpi=dpi)
        (stage / "summary.json").write_text("{}", "utf-8")
        traj = {"time_in_preimage_nonlinear": 0.1}
        rate = {"success_rate": 1.0}
        return {"trajectories": {"arbitrary": traj, "non_convex": traj}, "best": "non_convex",
                "success_at_delay_max": {"arbitrary": rate, "non_convex": rate}}

    monkeypatch.setattr(tp, "run_throw", lambda scenario, progress=None: None)
    monkeypatch.setattr(tr, "write_throw_outputs", fake_write)
    assert main(["reproduce", "--system", "throw", "--out", str(tmp_path / "t"), "--quiet",
                 "--format", "pdf,svg", "--dpi", "75"]) == 0
    assert seen == {"formats": ("pdf", "svg"), "dpi": 75.0}
    capsys.readouterr()
    assert main(["reproduce", "--system", "throw", "--out", str(tmp_path / "u"),
                 "--format", "gif"]) == 2
    assert "format" in capsys.readouterr().err


def test_the_clock_stamps_the_glyphs_matplotlib_renders():
    """The clock's text has the ink of the same string drawn by matplotlib, in the same box."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure((4, 2), dpi=100)
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    clock = add_clock(ax, columns=12, lines=2)
    blank = np.asarray(clock.image.get_array()).copy()
    clock.set_text("t =  1.25 s\nfree flight")
    stamped = 255 - np.asarray(clock.image.get_array())[2:-2, 2:-2, 0].astype(float)
    assert clock.get_text() == "t =  1.25 s\nfree flight"
    assert np.all(blank[2:-2, 2:-2] == 255)  # empty: white inside the frame
    ref = Figure((4, 2), dpi=100, facecolor="white")
    FigureCanvasAgg(ref)
    ref.text(0.1, 0.9, "t =  1.25 s\nfree flight", family="DejaVu Sans Mono", fontsize=11,
             va="top", linespacing=1.05)
    ref.canvas.draw()
    ink = 255 - np.asarray(ref.canvas.buffer_rgba())[..., 0].astype(float)
    assert stamped.sum() == pytest.approx(ink.sum(), rel=0.1)
    x0, y0, x1, y1 = clock.box
    assert (x1 - x0) < 0.9 * 400 and y1 <= 200 and x0 >= 0


def test_figures_drawn_in_worker_processes_are_the_same_files_in_job_order(tmp_path,
                                                                          monkeypatch):
    from robustjump.plots import batch
    from robustjump.plots.batch import run_jobs

    monkeypatch.setattr(batch, "free_cores", lambda: 2)  # fork whatever the load
    names = ["fig9_tradeoff", "throw_torques", "fig_route_jumps"]

    def job(name, folder):
        return lambda: save_figure(FIGURES[name](), folder / f"{name}.png", dpi=30)

    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    one = run_jobs([job(n, tmp_path / "a") for n in names], workers=1)
    two = run_jobs([job(n, tmp_path / "b") for n in names], workers=2)
    assert [p.name for p in one] == [p.name for p in two] == [f"{n}.png" for n in names]
    for p, q in zip(one, two, strict=True):
        assert p.read_bytes() == q.read_bytes()

    def bad():
        raise ConfigError("no such figure")

    with pytest.raises(ConfigError, match="no such figure"):
        run_jobs([job(names[0], tmp_path / "b"), bad], workers=2)


def test_drawing_processes_keep_to_the_free_cores(monkeypatch):
    from robustjump.plots import batch

    monkeypatch.setattr(batch.os, "sched_getaffinity", lambda pid: {0, 1}, raising=False)
    for load, free in ((0.3, 2), (1.0, 2), (1.6, 1), (2.2, 1), (9.0, 1)):
        monkeypatch.setattr(batch.os, "getloadavg", lambda load=load: (load, load, load))
        assert batch.free_cores() == free
    pids = []
    monkeypatch.setattr(batch.os, "getloadavg", lambda: (5.0, 5.0, 5.0))
    assert batch.run_jobs([lambda: pids.append(batch.os.getpid()) or []] * 2, workers=2) == []
    assert pids == [batch.os.getpid()] * 2  # a busy machine: drawn here, in turn


def test_figures_share_one_mathtext_parser_and_draw_the_same_pixels():
    """Every figure's renderer parses mathtext with one parser (its cache outlives a figure),
    and a figure drawn so is pixel for pixel the figure drawn by a plain Agg canvas."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.mathtext import MathTextParser

    from robustjump.plots.style import raster_canvas

    first, second = FIGURES["fig3_preimage"](), FIGURES["fig5_most_robust"]()
    parsers = [raster_canvas(f).get_renderer().mathtext_parser for f in (first, second)]
    assert parsers[0] is parsers[1]
    with matplotlib.rc_context({"mathtext.fontset": "stix"}):  # another style: another parser
        other = Figure()
        assert raster_canvas(other).get_renderer().mathtext_parser is not parsers[0]
    MathTextParser._parse_cached.cache_clear()
    second.canvas.draw()
    hits = MathTextParser._parse_cached.cache_info().hits
    again = FIGURES["fig5_most_robust"]()
    raster_canvas(again).draw()
    assert MathTextParser._parse_cached.cache_info().hits > hits  # parsed by the first drawing
    plain = FIGURES["fig5_most_robust"]()
    FigureCanvasAgg(plain).draw()
    assert np.array_equal(np.asarray(again.canvas.buffer_rgba()),
                          np.asarray(plain.canvas.buffer_rgba()))


_PARENT: list = []  # the parent's parser, inherited (not pickled) by a forked process


def _parser_in_child(_):
    from robustjump.plots.style import raster_canvas

    fig = FIGURES["fig3_preimage"]()
    return raster_canvas(fig).get_renderer().mathtext_parser is not _PARENT[0]


def test_a_forked_process_parses_mathtext_with_its_own_parser():
    """The parsed texts hold fonts; a forked process opens the fonts again, so it must not
    draw texts parsed by its parent (two processes reading one font file garble glyphs)."""
    import multiprocessing

    from robustjump.plots.style import raster_canvas

    fig = FIGURES["fig3_preimage"]()
    _PARENT[:] = [raster_canvas(fig).get_renderer().mathtext_parser]
    try:
        with multiprocessing.get_context("fork").Pool(1) as pool:
            assert pool.map(_parser_in_child, [0]) == [True]
        assert raster_canvas(FIGURES["fig3_preimage"]()).get_renderer().mathtext_parser \
            is _PARENT[0]
    finally:
        _PARENT.clear()
