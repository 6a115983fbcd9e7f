"""One browser page's WebSocket as the app's threads see it: what goes to the page waits in its outbox, which a
task of the server's event loop sends in order. A live match sends each frame without waiting (a page that
falls a whole outbox behind is dropped, the match goes on); a replay waits for room, so that it runs at the
page's pace."""

from __future__ import annotations

import asyncio
import json
from typing import Any

OUTBOX = 512  # messages waiting for one page: half a minute of a live match at the game's speed


class PageGone(Exception):
    """The page closed its socket: the game thread that was sending to it stops."""


class Page:
    """A page's outbox (JSON messages as dicts, frames as PNG bytes) on the event loop ``loop``."""

    def __init__(self, loop: asyncio.AbstractEventLoop) -> None:
        self.loop = loop
        self.outbox: asyncio.Queue[bytes | str | None] = asyncio.Queue(OUTBOX)
        self.closed = False

    def send(self, item: bytes | dict[str, Any]) -> None:
        """From any thread, without waiting: a frame or a JSON message."""
        self.loop.call_soon_threadsafe(self._offer, item if isinstance(item, bytes) else json.dumps(item))

    def wait_to_send(self, item: bytes | dict[str, Any]) -> None:
        """From a thread other than the event loop's, waiting for room in the outbox; :class:`PageGone` once
        the page closed."""
        data = item if isinstance(item, bytes) else json.dumps(item)
        future = asyncio.run_coroutine_threadsafe(self.outbox.put(data), self.loop)
        while True:
            if self.closed:
                future.cancel()
                raise PageGone
            try:
                future.result(timeout=0.25)
                return
            except TimeoutError:
                continue

    def _offer(self, data: bytes | str) -> None:
        if self.closed:
            return
        if self.outbox.full():  # fell a whole outbox behind: the page is told why and dropped
            self.close(reason="this page fell behind the game and was disconnected; reload it")
            return
        self.outbox.put_nowait(data)

    def close(self, reason: str | None = None) -> None:
        """No more messages; the sending task ends after sending ``reason`` (an error) if given."""
        if self.closed:
            return
        self.closed = True
        while not self.outbox.empty():
            self.outbox.get_nowait()
        if reason is not None:
            self.outbox.put_nowait(json.dumps({"type": "error", "message": reason}))
        self.outbox.put_nowait(None)
