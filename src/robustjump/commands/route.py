"""``robustjump route``: the most robust route across a field of pegs, jumps evaluated on Dask."""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from robustjump.commands.common import config_path, output_folder, show_progress
from robustjump.commands.figopts import add_figure_args, figure_options
from robustjump.core import checks, limits
from robustjump.core.io import staged_output, write_json
from robustjump.errors import ConfigError


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``route`` sub-command."""
    p = subparsers.add_parser(
        "route",
        help="most robust route across a field of pegs (jumps evaluated on Dask)",
        description="Evaluate every candidate jump of a field of pegs in parallel on Dask "
        "(cached on disk), find the route that maximises the product of the catch "
        "probabilities, compare it with the fewest-jumps route and the arbitrary-plan route, "
        "and write DIR/route.json, DIR/fig_route.png, DIR/fig_route_jumps.png, DIR/route.gif, "
        "DIR/report.md and DIR/run.json.",
    )
    p.add_argument("--config", metavar="FILE", default=None,
                   help="route TOML file: scenario sections, [field], [route] "
                   "(default: the embedded field)")
    p.add_argument("--out", default="results-route", metavar="DIR",
                   help="output folder (default: results-route)")
    p.add_argument("--scheduler", metavar="ADDRESS", default=None,
                   help="address of a running Dask scheduler (default: a local cluster)")
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="worker processes of the local cluster (default: one per core)")
    p.add_argument("--cache", metavar="DIR", default=None,
                   help="folder of the jump cache (default: DIR/cache)")
    add_figure_args(p)
    p.set_defaults(func=run)


#: Memory of one local Dask worker process, bytes.
_WORKER_BYTES = 150 * 2**20


def _check_address(address: str) -> None:
    """Refuse a ``--scheduler`` that is not a Dask address (``[scheme://]host:port``)."""
    from distributed.comm.addressing import parse_address, parse_host_port

    try:
        scheme, loc = parse_address(address)
        if scheme in ("tcp", "tls"):
            parse_host_port(loc)
    except (ValueError, TypeError) as err:
        raise ConfigError(f"--scheduler {address!r:.80} is not a scheduler address "
                          f"([tcp://]host:port): {err}") from None


def run(args: argparse.Namespace) -> int:
    """Evaluate, search, write the files and print a summary."""
    from tqdm import tqdm

    from robustjump.routes.budget import check_field, check_jumps
    from robustjump.routes.config import RouteConfig
    from robustjump.routes.distributed import evaluate_field
    from robustjump.routes.output import route_document, route_report, three_routes

    if args.workers is not None:
        checks.integer(args.workers, "--workers", 1)
        # each worker is a process with its own interpreter and copy of the libraries
        limits.require("--workers", count=float(args.workers),
                       nbytes=float(args.workers) * _WORKER_BYTES)
    if args.scheduler is not None:
        _check_address(args.scheduler)
    formats, dpi = figure_options(args)
    out = output_folder(args.out)
    path = config_path(args, "the embedded field")
    cfg = RouteConfig.from_toml(path) if path is not None else RouteConfig.embedded()
    check_field(cfg)
    field = cfg.build_field()
    check_jumps(cfg, field)
    cache = Path(args.cache) if args.cache else out / "cache"
    bar = tqdm(total=0, unit="jump", desc="jumps", leave=False) if show_progress(args) else None

    def progress(done: int, total: int) -> None:
        if bar is not None:
            bar.total = total
            bar.n = done
            bar.refresh()

    try:
        ev = evaluate_field(field, cfg.scenario, cfg.route, workers=args.workers,
                            scheduler=args.scheduler, cache=cache, progress=progress)
    finally:
        if bar is not None:
            bar.close()
    t_eval = time.perf_counter()
    routes = three_routes(field, ev, cfg)
    doc = route_document(cfg, field, ev, routes)
    from robustjump.plots.route import figure_route_field, figure_route_jumps, write_route_animation
    from robustjump.plots.style import save_figure
    from robustjump.routes.frames import traverse_frames

    by_key = {r.key: r for r in ev.results}
    best = routes[0]
    with staged_output(out, owner="route") as stage:
        (stage / "route.json").write_text(json.dumps(doc, indent=2, sort_keys=True) + "\n",
                                          "utf-8")
        save_figure(figure_route_field(field, ev.results, routes), stage / "fig_route.png",
                    formats, dpi)
        save_figure(figure_route_jumps(routes, ev.results), stage / "fig_route_jumps.png",
                    formats, dpi)
        frames = traverse_frames(field, best, by_key, cfg.scenario, frame_dt=0.2)
        write_route_animation(stage / "route.gif", field, frames, best)
        (stage / "report.md").write_text(route_report(cfg, field, ev, routes), "utf-8")
        write_json(stage / "run.json", {
            "cache_hits": ev.cache_hits, "computed": ev.computed, "jumps": len(ev.results),
            "evaluation_seconds": ev.seconds, "output_seconds": time.perf_counter() - t_eval,
            "cache": str(cache)})
    print(
        f"Evaluated {len(ev.results)} jumps ({ev.computed} computed, cache hits: "
        f"{ev.cache_hits}) of {ev.pairs} peg pairs ({ev.screened} proven out of reach) in "
        f"{ev.seconds:.1f} s.  Most robust route: {best.jumps} jumps, P = "
        f"{best.probability:.4f} [{best.ci_low:.4f}, {best.ci_high:.4f}]; fewest jumps: "
        f"{routes[1].jumps} jumps, P = {routes[1].probability:.4f}; arbitrary plans: "
        f"{routes[2].jumps} jumps, P = {routes[2].probability:.4f}.  Wrote route.json, "
        f"fig_route.png, fig_route_jumps.png, route.gif, report.md and run.json to {args.out}."
    )
    return 0
