"""Drawing several independent figures at once, in forked worker processes.

Drawing is pure Python and single-threaded, so two figures drawn in two processes take about
the time of one on two free cores.  :func:`run_jobs` runs callables that draw and save (each
returns the paths it wrote) in ``workers`` processes forked from the caller, so that they
see its data without pickling it; the paths come back in the order of the jobs, and the
files are the same bytes whichever process drew them.  Where ``fork`` is not available,
or with one worker, the jobs run in turn in the caller.
"""

from __future__ import annotations

import multiprocessing
import signal
from collections.abc import Callable, Sequence
from pathlib import Path

__all__ = ["Job", "run_jobs"]

#: A job: draws and saves, returns the paths written.
Job = Callable[[], list[Path]]

_JOBS: list[Job] = []


def _quiet() -> None:
    """A worker leaves Ctrl-C to the caller, which stops the workers."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _run(index: int) -> list[str]:
    return [str(p) for p in _JOBS[index]()]


def run_jobs(jobs: Sequence[Job], workers: int = 2) -> list[Path]:
    """Run ``jobs`` in ``workers`` forked processes; the paths they wrote, in job order.

    Parameters
    ----------
    jobs : sequence of callables
        Each draws and saves, and returns the paths it wrote.  Put the longest first.
    workers : int
        Processes (1: run the jobs in turn here).

    Returns
    -------
    list of Path
    """
    global _JOBS
    todo = list(jobs)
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
