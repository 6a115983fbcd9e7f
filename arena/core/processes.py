"""What a command's own code may leave behind when its work ends, for the command to end with it: forks of
this process still running (a player's ``os.fork()`` in ``act()``) and threads that are not daemons (a
player's), which the interpreter would wait for at exit."""

from __future__ import annotations

import os
import signal
import threading
from contextlib import suppress
from pathlib import Path

PROC = Path("/proc")  # where Linux lists processes; elsewhere no fork is found


def forks_left() -> list[int]:
    """The ids of this process's children that are forks of it still running its program (their command
    line is this process's), not the helpers it started with a program of their own (multiprocessing's
    resource tracker and fork server, a video encoder)."""
    try:
        ours = (PROC / "self" / "cmdline").read_bytes()
        tasks = list((PROC / "self" / "task").iterdir())
    except OSError:
        return []
    children: list[str] = []
    for task in tasks:
        with suppress(OSError):
            children += (task / "children").read_text().split()
    found = []
    for child in children:
        with suppress(OSError):
            if (PROC / child / "cmdline").read_bytes() == ours:
                found.append(int(child))
    return found


def end_forks() -> None:
    """Kill the forks of this process still running (:func:`forks_left`) and reap them."""
    for child in forks_left():
        with suppress(OSError):
            os.kill(child, signal.SIGKILL)
            os.waitpid(child, 0)


def threads_left() -> list[threading.Thread]:
    """The threads still running that the interpreter would wait for at exit (not daemons)."""
    main = threading.main_thread()
    return [thread for thread in threading.enumerate() if thread is not main and not thread.daemon]
