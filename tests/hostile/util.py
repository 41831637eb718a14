"""Running hostile cases: in-process (exit status, stderr lines, time, traced memory) or as a
subprocess under an address-space limit (exit status, stderr lines, time, peak RSS)."""

from __future__ import annotations

import contextlib
import io
import os
import resource
import subprocess
import sys
import threading
import time
import tracemalloc
from dataclasses import dataclass
from pathlib import Path

SRC = Path(__file__).resolve().parents[2] / "src"
#: Per-case budgets of the hardening targets.
MAX_SECONDS = 10.0
MAX_BYTES = 1 << 30


@dataclass
class Outcome:
    status: int
    stdout: str
    stderr: str
    seconds: float
    peak_bytes: int

    def lines(self) -> list[str]:
        return [ln for ln in self.stderr.splitlines() if ln.strip()]


def run_inprocess(argv: list[str]) -> Outcome:
    """``robustjump.cli.main(argv)`` with stdout/stderr captured and memory traced."""
    from robustjump.cli import main

    out, err = io.StringIO(), io.StringIO()
    tracemalloc.start()
    t0 = time.perf_counter()
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                status = main(argv)
            except SystemExit as exc:  # argparse refusals
                status = int(exc.code or 0)
        seconds = time.perf_counter() - t0
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    return Outcome(status, out.getvalue(), err.getvalue(), seconds, peak)


def _limit_memory() -> None:  # pragma: no cover - runs in the child
    # address space: numpy, numba and the thread stacks reserve far more than they use
    resource.setrlimit(resource.RLIMIT_AS, (6 << 30, 6 << 30))


def run_subprocess(argv: list[str], *, env: dict[str, str] | None = None,
                   timeout: float = 60.0, stdin: int | None = subprocess.DEVNULL,
                   cwd: str | Path | None = None) -> Outcome:
    """``python -m robustjump argv`` with its peak RSS (``wait4``) and wall time."""
    full = {**os.environ, "PYTHONPATH": str(SRC), "PYTHONHASHSEED": "0", **(env or {})}
    full.pop("ROBUSTJUMP_DEBUG", None)
    t0 = time.perf_counter()
    proc = subprocess.Popen([sys.executable, "-m", "robustjump", *argv], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, stdin=stdin, env=full, cwd=cwd,
                            preexec_fn=_limit_memory)
    chunks: dict[str, bytes] = {}
    readers = [threading.Thread(target=lambda k=k, f=f: chunks.__setitem__(k, f.read()))
               for k, f in (("out", proc.stdout), ("err", proc.stderr))]
    for r in readers:
        r.start()
    deadline = t0 + timeout
    while True:
        pid, st, usage = os.wait4(proc.pid, os.WNOHANG)
        if pid:
            break
        if time.perf_counter() > deadline:
            proc.kill()
            os.wait4(proc.pid, 0)
            proc.returncode = -9
            for r in readers:
                r.join()
            for f in (proc.stdout, proc.stderr):
                if f is not None:
                    f.close()
            raise AssertionError(f"{argv} did not finish in {timeout} s")
        time.sleep(0.01)
    seconds = time.perf_counter() - t0
    proc.returncode = os.waitstatus_to_exitcode(st)
    for r in readers:
        r.join()
    for f in (proc.stdout, proc.stderr):
        if f is not None:
            f.close()
    return Outcome(proc.returncode, chunks.get("out", b"").decode("utf-8", "replace"),
                   chunks.get("err", b"").decode("utf-8", "replace"), seconds,
                   usage.ru_maxrss * 1024)


#: The child of :func:`run_batch`: each command line through the real ``main`` in turn, one
#: JSON line per case on stdout (status, stderr, seconds, peak RSS so far).
_BATCH_CHILD = """
import contextlib, io, json, resource, sys, time
from robustjump.cli import main
for line in sys.stdin:
    argv = json.loads(line)
    err = io.StringIO()
    t0 = time.perf_counter()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        try:
            status = main(argv)
        except SystemExit as exc:
            status = int(exc.code or 0)
    seconds = time.perf_counter() - t0
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    print(json.dumps([status, err.getvalue(), seconds, peak]), flush=True)
"""


def run_batch(argvs: list[list[str]], *, timeout: float = 120.0) -> list[Outcome]:
    """Several command lines through the real CLI in one child interpreter under the
    address-space limit of :func:`run_subprocess` (one interpreter start for all).

    The peak memory of each outcome is the child's peak RSS up to the end of that case, so
    it bounds the case's own peak from above.
    """
    import json

    full = {**os.environ, "PYTHONPATH": str(SRC), "PYTHONHASHSEED": "0"}
    full.pop("ROBUSTJUMP_DEBUG", None)
    proc = subprocess.run(
        [sys.executable, "-c", _BATCH_CHILD], input="".join(json.dumps(a) + "\n" for a in argvs),
        capture_output=True, text=True, env=full, timeout=timeout, preexec_fn=_limit_memory)
    rows = [json.loads(ln) for ln in proc.stdout.splitlines() if ln.startswith("[")]
    assert len(rows) == len(argvs), (proc.returncode, proc.stderr[-2000:])
    return [Outcome(int(st), "", err, float(sec), int(peak)) for st, err, sec, peak in rows]


def assert_refused(res: Outcome, status: int | tuple[int, ...], match: str | tuple[str, ...] = "",
                   *, seconds: float = MAX_SECONDS) -> None:
    """One stderr line naming ``match``, the exit status, no traceback, within the budgets."""
    statuses = (status,) if isinstance(status, int) else status
    lines = res.lines()
    assert res.status in statuses, (res.status, res.stderr[-800:])
    assert len(lines) == 1, res.stderr[-2000:]
    assert "Traceback" not in res.stderr
    assert len(lines[0]) <= 420, len(lines[0])
    for m in (match,) if isinstance(match, str) else match:
        assert m in lines[0], lines[0]
    assert res.seconds <= seconds, res.seconds
    assert res.peak_bytes <= MAX_BYTES, res.peak_bytes


def warm() -> None:
    """Import (and compile) what the commands load on first use, outside the measurements."""
    import matplotlib

    matplotlib.use("Agg")
    import robustjump.climbing.planner  # noqa: F401
    import robustjump.core.validation  # noqa: F401
    import robustjump.pipeline  # noqa: F401
    import robustjump.plots.preimage  # noqa: F401
    import robustjump.plots.swing  # noqa: F401
    import robustjump.plots.validation  # noqa: F401
    import robustjump.report  # noqa: F401
    from robustjump import ClimbingRobot, Scenario
    from robustjump.climbing.catch import catch_distance

    catch_distance(ClimbingRobot.from_scenario(Scenario.paper()), 1.3, -3.0)
