"""Ctrl-C ends a run within 2 s with exit status 130 and one stderr line, wherever it lands:
inside an OMPL search (compiled code calling back into Python), inside the throw's SLSQP
solves.  Each test starts the real program, waits until it is in the stage, sends SIGINT
and measures the time to the exit."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest
from hostile.util import SRC

from robustjump.core.parallel import deferred_interrupt

#: The child: robustjump's console entry point, with the stage of interest announcing itself
#: on stdout (``stage``) as it starts.
CHILD = textwrap.dedent("""
    import contextlib, sys
    from robustjump.climbing import planner
    from robustjump.throwing import pipeline

    real = planner.deferred_interrupt

    @contextlib.contextmanager
    def announced():
        with real() as flag:
            print("stage", flush=True)
            yield flag

    planner.deferred_interrupt = announced
    say = pipeline.auto_release

    def auto_release(*a, **k):
        print("stage", flush=True)
        return say(*a, **k)

    pipeline.auto_release = auto_release
    from robustjump.cli import console
    sys.argv = ["robustjump", *sys.argv[1:]]
    console()
""")


def _interrupt_in_stage(tmp_path, argv: list[str], after: float) -> tuple[int, float, str]:
    env = {**os.environ, "PYTHONPATH": str(SRC), "OPENBLAS_NUM_THREADS": "1"}
    proc = subprocess.Popen(
        [sys.executable, "-c", CHILD, *argv, "--out", str(tmp_path / "o")],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env,
        # SIGINT back to its default: a test run started in the background inherits it ignored
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        assert proc.stdout is not None
        line = proc.stdout.readline()
        assert line.strip() == b"stage", (line, proc.stderr.read() if proc.stderr else b"")
        time.sleep(after)  # well inside the stage
        assert proc.poll() is None
        t0 = time.perf_counter()
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
        waited = time.perf_counter() - t0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    return proc.returncode, waited, err.decode()


def test_ctrl_c_ends_an_ompl_search_within_2_s(tmp_path):
    cfg = tmp_path / "c.toml"
    # a goal no search reaches within its 30 s: the solve runs until interrupted
    cfg.write_text("[planner]\ngoal_tolerance = [1e-5, 4e-5]\ntime_limit = 30.0\n"
                   )
    status, waited, err = _interrupt_in_stage(tmp_path, ["plan", "--config", str(cfg)], 1.0)
    assert status == 130, err
    assert waited <= 2.0, waited
    assert err.strip().count("\n") == 0 and "interrupted" in err
    assert not (tmp_path / "o").exists()


def test_ctrl_c_ends_the_throw_within_2_s(tmp_path):
    status, waited, err = _interrupt_in_stage(tmp_path, ["reproduce", "--system", "throw"], 2.0)
    assert status == 130, err
    assert waited <= 2.0, waited
    assert err.strip().count("\n") == 0 and "interrupted" in err
    assert not (tmp_path / "o").exists()


def test_deferred_interrupt_sets_a_flag_and_raises_at_the_end():
    """Inside the block SIGINT only sets the flag (the compiled loop polls it); the block
    then raises KeyboardInterrupt in place of its own outcome."""
    if signal.getsignal(signal.SIGINT) is not signal.default_int_handler:
        pytest.skip("SIGINT is not Python's default handler in this run")
    seen = []
    with pytest.raises(KeyboardInterrupt):
        with deferred_interrupt() as interrupted:
            assert not interrupted()
            signal.raise_signal(signal.SIGINT)
            for _ in range(100):  # the handler runs between bytecodes
                if interrupted():
                    break
            seen.append(interrupted())
    assert seen == [True]
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    with deferred_interrupt() as interrupted:  # no Ctrl-C: nothing raised
        pass
    assert not interrupted()
