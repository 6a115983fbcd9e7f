"""One signal policy for every command: SIGINT (Ctrl-C), SIGTERM and SIGHUP (the terminal closed) all raise
:class:`Interrupted` in the main thread, so that the command stops scheduling, its ``finally`` blocks run
(workers are stopped, temporary files removed, finished work is already stored) and it exits with 128 + the
signal's number (130, 143, 129).

:class:`Interrupted` is not a :class:`KeyboardInterrupt`: a ``KeyboardInterrupt`` or ``SystemExit`` that a
player raises is that player's failure (:mod:`tournaments.play.players`), never taken for the user's Ctrl-C.
"""

from __future__ import annotations

import signal
import threading
from types import FrameType

SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


class Interrupted(BaseException):
    """The user (SIGINT), the system (SIGTERM) or a closed terminal (SIGHUP) asked the command to stop."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum

    @property
    def exit_code(self) -> int:
        """The shell's code for a process ended by this signal: 130 for SIGINT, 143 for SIGTERM, 129 for SIGHUP."""
        return 128 + self.signum


def _interrupt(signum: int, _frame: FrameType | None) -> None:
    for other in SIGNALS:  # the first signal stops the command; more while it cleans up are ignored
        signal.signal(other, signal.SIG_IGN)
    raise Interrupted(signum)


def raise_on_signals() -> None:
    """After this call, SIGINT, SIGTERM and SIGHUP raise :class:`Interrupted` in this process (a no-op outside
    the main thread, where Python cannot handle signals)."""
    if threading.current_thread() is threading.main_thread():
        for signum in SIGNALS:
            signal.signal(signum, _interrupt)
