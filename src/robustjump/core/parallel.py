"""Work spread over threads that Ctrl-C stops at once.

:func:`interruptible_map` runs ``fn`` over items on daemon threads (numpy and the compiled
kernels release the GIL, so they run in parallel) and yields the results in order.  The
calling thread waits with a short timeout, so a ``KeyboardInterrupt`` reaches it within a
fraction of a second; the workers then take no new item, and being daemon threads they do
not hold up the interpreter's exit while they finish the item in hand.

:func:`deferred_interrupt` serves compiled loops that call back into Python (the OMPL
planner): inside it Ctrl-C only sets a flag, which the loop polls through a termination
condition, so no exception has to cross the compiled code; ``KeyboardInterrupt`` is raised
when the block ends.
"""

from __future__ import annotations

import queue
import signal
import threading
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from typing import Any, TypeVar

__all__ = ["interruptible_map", "deferred_interrupt"]

T = TypeVar("T")
R = TypeVar("R")


def interruptible_map(fn: Callable[[T], R], items: Sequence[T], workers: int) -> Iterator[R]:
    """``map(fn, items)`` on ``workers`` daemon threads, results in the order of ``items``.

    Parameters
    ----------
    fn : callable
        Applied to each item.
    items : sequence
        The work.
    workers : int
        Threads (1 runs in the calling thread).

    Yields
    ------
    object
        ``fn(item)`` for each item, in order.  An exception of ``fn`` is raised in the
        caller (the other workers stop taking items).
    """
    if workers <= 1 or len(items) <= 1:
        for item in items:
            yield fn(item)
        return
    todo: queue.SimpleQueue[int] = queue.SimpleQueue()
    for i in range(len(items)):
        todo.put(i)
    done: dict[int, tuple[bool, Any]] = {}
    cond = threading.Condition()
    stop = threading.Event()

    def work() -> None:
        while not stop.is_set():
            try:
                i = todo.get_nowait()
            except queue.Empty:
                return
            try:
                result: tuple[bool, Any] = (True, fn(items[i]))
            except BaseException as err:  # noqa: BLE001 - handed to the caller
                result = (False, err)
                stop.set()
            with cond:
                done[i] = result
                cond.notify_all()

    threads = [threading.Thread(target=work, daemon=True, name=f"robustjump-worker-{k}")
               for k in range(min(workers, len(items)))]
    for t in threads:
        t.start()
    try:
        for i in range(len(items)):
            with cond:
                while i not in done:
                    cond.wait(0.05)
                ok, value = done.pop(i)
            if not ok:
                raise value
            yield value
    finally:
        stop.set()


@contextmanager
def deferred_interrupt() -> Iterator[Callable[[], bool]]:
    """A block in which Ctrl-C sets a flag instead of raising; raised when the block ends.

    Yields
    ------
    callable
        ``interrupted()``: whether Ctrl-C was pressed since the block began (to poll from a
        termination condition of compiled work).

    Raises
    ------
    KeyboardInterrupt
        When the block ends after Ctrl-C (in place of any exception of the block).

    Notes
    -----
    Only the main thread with Python's default SIGINT handler in place defers the
    interrupt; anywhere else the block runs unchanged and ``interrupted()`` stays false.
    """
    pressed = threading.Event()
    if (threading.current_thread() is not threading.main_thread()
            or signal.getsignal(signal.SIGINT) is not signal.default_int_handler):
        yield pressed.is_set
        return
    previous = signal.signal(signal.SIGINT, lambda _signum, _frame: pressed.set())
    try:
        yield pressed.is_set
    finally:
        signal.signal(signal.SIGINT, previous)
        if pressed.is_set():
            raise KeyboardInterrupt
