"""What the tests of ``arena serve`` share: the server run as a user runs it (``arena serve`` or ``arena play
--serve`` in another process, on a free port), and a page's WebSocket driven by the ``websockets`` client."""

from __future__ import annotations

import json
import signal
import subprocess
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any
from urllib.parse import urlsplit

from websockets.sync.client import ClientConnection, connect

from tests.helpers import ARENA, arena_environment

START_TIMEOUT_S = 60


@dataclass
class Server:
    """A running server: the addresses it printed (one per human seat of its match, else one) and its output."""

    addresses: list[str]
    lines: list[str]
    process: subprocess.Popen

    @property
    def address(self) -> str:
        return self.addresses[0]

    @property
    def origin(self) -> str:
        parts = urlsplit(self.address)
        return f"{parts.scheme}://{parts.netloc}"

    def url(self, path: str) -> str:
        query = urlsplit(self.address).query
        token = [part for part in query.split("&") if part.startswith("token=")]
        return self.origin + path + (f"?{token[0]}" if token else "")

    def socket(self, **kwargs: Any) -> ClientConnection:
        return connect(self.url("/ws").replace("http://", "ws://"), max_size=2**22, **kwargs)


@contextmanager
def served(*args: object, cwd: Path | None = None) -> Iterator[Server]:
    """``arena ARGS --port 0`` running until the block ends (then Ctrl-C, as a user stops it)."""
    command = [*ARENA, *map(str, args), "--port", "0"]
    process = subprocess.Popen(
        command, cwd=cwd, env=arena_environment(), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
    )
    lines: list[str] = []
    try:
        assert process.stdout is not None
        deadline = time.monotonic() + START_TIMEOUT_S
        while time.monotonic() < deadline:
            line = process.stdout.readline()
            if not line:
                raise AssertionError(f"the server ended: {''.join(lines)}")
            lines.append(line)
            if line.startswith("Ctrl-C stops"):
                break
        addresses = [line.split(": ", 1)[1].strip() for line in lines if line.startswith("arena serve (")]
        assert addresses, "".join(lines)
        yield Server(addresses, lines, process)
    finally:
        process.send_signal(signal.SIGINT)
        try:
            process.wait(timeout=20)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()


def receive_until(socket: ClientConnection, *types: str, timeout: float = 60) -> tuple[dict[str, Any], int]:
    """The first JSON message of one of ``types`` and the frames (binary messages) before it; an ``error``
    message before it fails the test."""
    frames = 0
    deadline = time.monotonic() + timeout
    while True:
        item = socket.recv(timeout=max(0.01, deadline - time.monotonic()))
        if isinstance(item, bytes):
            frames += 1
            continue
        message = json.loads(item)
        if message["type"] in types:
            return message, frames
        assert message["type"] != "error", message


def send(socket: ClientConnection, **message: Any) -> None:
    socket.send(json.dumps(message))
