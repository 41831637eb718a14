"""Drawing several independent figures at once, in forked worker processes.

Drawing is pure Python and single-threaded, so two figures drawn in two processes take about
the time of one on two free cores.  :func:`run_jobs` runs callables that draw and save (each
returns the paths it wrote) in ``workers`` processes forked from the caller, so that they
see its data without pickling it; the paths come back in the order of the jobs, and the
files are the same bytes whichever process drew them.  Where ``fork`` is not available,
or with one worker, the jobs run in turn in the caller.  Only the cores that other work
leaves free are used (:func:`free_cores`): a forked drawing process reloads its fonts and
parses its labels again, which costs more than it saves when it has no core of its own.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
from collections.abc import Callable, Sequence
from pathlib import Path

from robustjump.core import checks
from robustjump.errors import ConfigError

__all__ = ["Job", "free_cores", "run_jobs"]

#: A job: draws and saves, returns the paths written.
Job = Callable[[], list[Path]]

_JOBS: list[Job] = []


def _quiet() -> None:
    """A worker leaves Ctrl-C to the caller, which stops the workers."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _run(index: int) -> list[str]:
    return [str(p) for p in _JOBS[index]()]


def free_cores() -> int:
    """Cores this process can have to itself: the cores it may run on, less the load of
    other work (the 1-minute load average less this process's own 1); at least 1."""
    try:
        cores = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        cores = os.cpu_count() or 1
    try:
        busy = max(0.0, os.getloadavg()[0] - 1.0)
    except OSError:
        busy = 0.0
    return max(1, int(cores - busy + 0.5))


def run_jobs(jobs: Sequence[Job], workers: int = 2) -> list[Path]:
    """Run ``jobs`` in ``workers`` forked processes; the paths they wrote, in job order.

    Parameters
    ----------
    jobs : sequence of callables
        Each draws and saves, and returns the paths it wrote.  Put the longest first.
    workers : int
        Processes at most (1: run the jobs in turn here); no more than
        :func:`free_cores` are used.

    Returns
    -------
    list of Path
    """
    global _JOBS
    if isinstance(jobs, (str, bytes)) or not hasattr(jobs, "__iter__"):
        raise ConfigError(f"jobs must be a list of callables, got {type(jobs).__name__}")
    todo = list(jobs)
    for i, job in enumerate(todo):
        checks.callback(job, f"jobs[{i}]", optional=False)
    workers = checks.integer(workers, "workers", 1, 1024)
    if workers > 1:
        workers = min(workers, free_cores())
    if workers <= 1 or len(todo) < 2 or "fork" not in multiprocessing.get_all_start_methods():
        return [p for job in todo for p in job()]
    _JOBS = todo
    try:
        with multiprocessing.get_context("fork").Pool(min(workers, len(todo)),
                                                      initializer=_quiet) as pool:
            done = pool.map(_run, range(len(todo)), chunksize=1)
    finally:
        _JOBS = []
    return [Path(p) for paths in done for p in paths]
