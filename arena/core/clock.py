"""The running clock: monotonic seconds that leave out the time this process was stopped (SIGSTOP, or Ctrl-Z
until ``fg``), so that a time limit measures only time the process could run, and a stop longer than a limit
is never taken for a player (or a job) over it.

A stopped process does not see its stop begin (SIGSTOP cannot be caught); it sees it end, by SIGCONT. The clock
takes a stop to have begun when the clock was last read: on SIGCONT (handled while :func:`stop_aware` is in
force) the time since then is left out. Whoever times something reads the clock where the timing starts, so
at most the time from there to the stop is given back with the stop.
"""

from __future__ import annotations

import signal
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from types import FrameType

_left_out = 0.0  # the seconds of the stops seen so far
_last_read = time.monotonic()


def running() -> float:
    """The running clock's time, in seconds (monotonic, less the stops)."""
    global _last_read
    _last_read = time.monotonic()
    return _last_read - _left_out


def _continued() -> None:
    global _left_out, _last_read
    now = time.monotonic()
    _left_out += now - _last_read
    _last_read = now


@contextmanager
def stop_aware(on_continue: Callable[[], None] | None = None) -> Iterator[None]:
    """While the block runs, a SIGCONT leaves the stop it ends out of :func:`running`, then calls
    ``on_continue`` (to re-arm a timer set by wall time) and the handler it replaced. Only the main thread
    handles signals: elsewhere a no-op."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.getsignal(signal.SIGCONT)

    def handle(signum: int, frame: FrameType | None) -> None:
        _continued()
        if on_continue is not None:
            on_continue()
        if callable(previous):
            previous(signum, frame)

    signal.signal(signal.SIGCONT, handle)
    try:
        yield
    finally:
        signal.signal(signal.SIGCONT, previous)
