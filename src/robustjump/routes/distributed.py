"""Every candidate jump of a field, evaluated on Dask, cached on disk.

:func:`candidates` lists the distinct ``(offset, catching end)`` of a field's ordered peg
pairs that are not proven out of reach (:mod:`robustjump.routes.screen`).
:func:`evaluate_field` evaluates them on any ``dask.distributed.Client`` (a
``dask.distributed.LocalCluster`` of one single-threaded worker process per core when
none is given): each jump is one task, ``client.submit(evaluate_task, ..., key=..., pure=True,
retries=...)``, keyed by the content hash of its inputs (:func:`robustjump.routes.jump.inputs_key`).
The task writes its :class:`~robustjump.routes.jump.JumpResult` to ``<cache>/<key>.json``
(temporary file, then :func:`os.replace`) before it returns, so a run that is interrupted or
killed keeps every finished jump, and a rerun loads them instead of submitting them.  A worker
that dies takes only its running task with it; the scheduler reruns it elsewhere.  Results
are returned in the order of :func:`candidates`, whatever order they finish in.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import os
import signal
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from robustjump.climbing.scenario import Scenario
from robustjump.config import section_from_dict, section_to_dict
from robustjump.core.record import Record
from robustjump.errors import ConfigError
from robustjump.routes.config import Field, RouteParams
from robustjump.routes.jump import JumpResult, evaluate_jump, inputs_key, jump_inputs
from robustjump.routes.screen import ReachBound, out_of_reach, reach_bound

__all__ = ["Candidates", "FieldEvaluation", "candidates", "evaluate_task", "evaluate_field",
           "local_client", "RETRIES", "STOP_SECONDS"]

#: Times a task that raised is retried by Dask.
RETRIES = 2
Task = Callable[[dict[str, Any], tuple[float, float], int, dict[str, Any], str | None],
                dict[str, Any]]


@dataclass(frozen=True)
class Candidates:
    """The jumps of a field worth evaluating.

    Attributes
    ----------
    jumps : tuple of ((float, float), int)
        Distinct ``(offset, end)``, sorted.
    pairs : int
        Ordered peg pairs of the field.
    screened : int
        Pairs proven out of reach.
    bound : ReachBound
        The bound that screened them.
    """

    jumps: tuple[tuple[tuple[float, float], int], ...]
    pairs: int
    screened: int
    bound: ReachBound


def candidates(field: Field, scenario: Scenario) -> Candidates:
    """Distinct ``(offset, end)`` of the pairs of ``field`` not proven out of reach."""
    bound = reach_bound(scenario)
    offsets: set[tuple[float, float]] = set()
    screened = 0
    verdict: dict[tuple[float, float], bool] = {}
    for i in range(field.size):
        for j in range(field.size):
            if i == j:
                continue
            off = field.offset(i, j)
            if off not in verdict:
                verdict[off] = out_of_reach(bound, off)
            if verdict[off]:
                screened += 1
            else:
                offsets.add(off)
    jumps = tuple((off, end) for off in sorted(offsets) for end in (1, 2))
    return Candidates(jumps, field.size * (field.size - 1), screened, bound)


def evaluate_task(scenario: dict[str, Any], offset: tuple[float, float], end: int,
                  route: dict[str, Any], cache: str | None) -> dict[str, Any]:
    """One Dask task: evaluate a jump from plain inputs, write it to the cache, return its dict.

    Parameters
    ----------
    scenario : dict
        ``Scenario.to_dict()``.
    offset, end
        The jump.
    route : dict
        The ``[route]`` table.
    cache : str or None
        Folder of the cache (the file is ``<key>.json``).
    """
    sc = Scenario.from_dict(scenario)
    rp = section_from_dict("route", RouteParams, route)
    result = evaluate_jump(sc, (float(offset[0]), float(offset[1])), int(end), rp)
    if cache is not None:
        result.save(Path(cache) / f"{result.key}.json")
    return result.to_dict()


@dataclass(frozen=True)
class FieldEvaluation(Record):
    """Every candidate jump of a field, evaluated.

    Attributes
    ----------
    results : tuple of JumpResult
        In the order of :func:`candidates`.
    pairs, screened : int
        Ordered peg pairs, and those proven out of reach.
    bound : ReachBound
    cache_hits, computed : int
        Jumps loaded from the cache, and evaluated by this run.
    seconds : float
        Wall time of the evaluation.
    """

    results: tuple[JumpResult, ...]
    pairs: int
    screened: int
    bound: ReachBound
    cache_hits: int = 0
    computed: int = 0
    seconds: float = 0.0
    timing: dict[str, float] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict of the fields."""
        return {"results": [r.to_dict() for r in self.results], "pairs": self.pairs,
                "screened": self.screened, "bound": self.bound.to_dict(),
                "cache_hits": self.cache_hits, "computed": self.computed,
                "seconds": self.seconds, "timing": dict(self.timing)}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> FieldEvaluation:
        """Inverse of :meth:`to_dict`."""
        return cls(tuple(JumpResult.from_dict(r) for r in data["results"]), int(data["pairs"]),
                   int(data["screened"]), ReachBound.from_dict(data["bound"]),
                   int(data["cache_hits"]), int(data["computed"]), float(data["seconds"]),
                   {str(k): float(v) for k, v in data.get("timing", {}).items()})


@contextlib.contextmanager
def local_client(workers: int | None = None, scheduler: str | None = None) -> Iterator[Any]:
    """A Dask client: of ``scheduler`` when given, else of a new local cluster.

    The local cluster has ``workers`` worker processes (default: one per core), one thread
    each, and no dashboard; both are closed when the block ends.  When the block ends by an
    exception (Ctrl-C: ``KeyboardInterrupt``), the worker processes of the local cluster are
    killed at once instead of being waited for while they finish the tasks in hand; a
    cluster reached through ``scheduler`` is never stopped, only this client is closed.
    """
    from dask.distributed import Client, LocalCluster

    if scheduler is not None:
        with Client(scheduler) as client:
            yield client
        return
    n = (os.cpu_count() or 1) if workers is None else int(workers)
    if n < 1:
        raise ConfigError(f"--workers must be at least 1, got {n}")
    # the scheduler's HTTP server (health checks) on a free port: 8787 may be taken
    cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                           dashboard_address=None, scheduler_kwargs={"dashboard_address": ":0"})
    client = None
    try:
        client = Client(cluster)
        yield client
    except BaseException:
        _stop_now(cluster, client)
        raise
    client.close()
    cluster.close()


#: Seconds an interrupted local cluster gets to close once its worker processes are killed.
STOP_SECONDS = 2.0


def _stop_now(cluster: Any, client: Any) -> None:
    """Kill the worker processes of ``cluster`` now, then close ``client`` and ``cluster``.

    Every worker process is killed (SIGKILL), and its nanny closed in the same step of the
    event loop, so that it does not start the worker again: a worker busy in a task neither
    holds the close up nor logs the tasks it drops.  Logging is off meanwhile: Dask's lines
    about the tasks and workers lost on the way would only bury the interruption.
    """
    nannies = list(getattr(cluster, "workers", {}).values())
    previous = logging.root.manager.disable
    logging.disable(logging.CRITICAL)
    try:
        _close_all(cluster, client, nannies)
    finally:
        logging.disable(previous)


def _close_all(cluster: Any, client: Any, nannies: list[Any]) -> None:
    kill = getattr(signal, "SIGKILL", signal.SIGTERM)

    async def close_nannies() -> None:
        # kill first: a worker asked to stop would cancel its task and log it; the closes
        # start in this same step of the loop, before the nannies can see their workers
        # exit, so that none starts its worker again
        for nanny in nannies:
            pid = getattr(nanny, "pid", None)
            if pid is not None:
                with contextlib.suppress(OSError):
                    os.kill(pid, kill)
        await asyncio.gather(*(nanny.close(timeout=STOP_SECONDS, reason="interrupted")
                               for nanny in nannies), return_exceptions=True)

    with contextlib.suppress(Exception):
        cluster.sync(close_nannies, callback_timeout=STOP_SECONDS)
    if client is not None:
        with contextlib.suppress(Exception):
            client.close(timeout=STOP_SECONDS)
    with contextlib.suppress(Exception):
        cluster.close(timeout=STOP_SECONDS)


def _load_cached(cache: Path | None, key: str) -> JumpResult | None:
    if cache is None:
        return None
    path = cache / f"{key}.json"
    if not path.is_file():
        return None
    try:
        return JumpResult.load(path)
    except (ConfigError, OSError, ValueError):
        return None  # a damaged file is recomputed (and rewritten)


def evaluate_field(
    field: Field,
    scenario: Scenario,
    route: RouteParams | None = None,
    *,
    client: Any = None,
    workers: int | None = None,
    scheduler: str | None = None,
    cache: str | Path | None = None,
    progress: Callable[[int, int], None] | None = None,
    retries: int = RETRIES,
    task: Task | None = None,
) -> FieldEvaluation:
    """Evaluate every candidate jump of ``field`` on Dask (module notes).

    Parameters
    ----------
    field : Field
    scenario : Scenario
    route : RouteParams, optional
    client : dask.distributed.Client, optional
        Any client; default: a client of ``scheduler``, or of a local cluster of ``workers``
        processes, made only when a jump is not cached and closed afterwards.
    workers : int, optional
        Worker processes of the default local cluster (default: one per core).
    scheduler : str, optional
        Address of a running scheduler to connect to instead of a local cluster.
    cache : str or Path, optional
        Folder of the on-disk cache (created); without it nothing is cached.
    progress : callable, optional
        ``progress(done, total)`` after each jump (cached ones count as done at once).
    retries : int
        Retries of a task that raised.
    task : callable, optional
        The task function (default :func:`evaluate_task`; same signature).

    Returns
    -------
    FieldEvaluation
    """
    t0 = time.perf_counter()
    rp = RouteParams() if route is None else route
    cand = candidates(field, scenario)
    folder = None if cache is None else Path(cache)
    if folder is not None:
        folder.mkdir(parents=True, exist_ok=True)
    keys = [inputs_key(jump_inputs(scenario, off, end, rp)) for off, end in cand.jumps]
    found: dict[str, JumpResult] = {}
    for k in keys:
        hit = _load_cached(folder, k)
        if hit is not None:
            found[k] = hit
    hits = len(found)
    total = len(keys)
    tick = progress if progress is not None else (lambda _d, _t: None)
    tick(hits, total)
    todo = [(k, job) for k, job in zip(keys, cand.jumps, strict=True) if k not in found]
    if todo:
        fn = evaluate_task if task is None else task
        sc, rd = scenario.to_dict(), section_to_dict(rp)
        where = None if folder is None else str(folder)

        # this run's own local cluster is killed on an interrupt; another is only told to
        # drop this run's queued jumps
        own = client is None and scheduler is None

        def run(c: Any) -> None:
            from dask.distributed import as_completed

            futures = [c.submit(fn, sc, list(off), end, rd, where, key=f"jump-{k}", pure=True,
                                retries=retries) for k, (off, end) in todo]
            done = hits
            try:
                # with_results: fetched in Dask's thread, so that Ctrl-C lands here, in a
                # plain wait, not inside one of Dask's blocking calls
                for _fut, data in as_completed(futures, with_results=True):
                    r = JumpResult.from_dict(data)
                    found[r.key] = r
                    done += 1
                    tick(done, total)
            except BaseException:
                # interrupted, or a task failed: nothing of this run is queued any longer
                # (a task already running finishes on its worker and fills the cache)
                if not own:
                    with contextlib.suppress(Exception):
                        c.cancel(futures)
                raise

        if client is None:
            with local_client(workers, scheduler) as c:
                run(c)
        else:
            run(client)
    results = tuple(found[k] for k in keys)
    return FieldEvaluation(results, cand.pairs, cand.screened, cand.bound, hits, len(todo),
                           time.perf_counter() - t0)
