"""The server of ``arena serve`` and ``arena play --serve``: uvicorn on a socket bound before it starts (so that a
port in use is one clear error, and port 0 picks a free one), running until Ctrl-C."""

from __future__ import annotations

import os
import secrets
import socket
import sys
import webbrowser
from collections.abc import Callable
from dataclasses import replace

import uvicorn

from arena.core.errors import UserError
from tournaments.web.app import MAX_MESSAGE, ArenaApp, ServeSettings, is_loopback, page_address

MAX_FRAME = 64 * MAX_MESSAGE  # the WebSocket frame uvicorn reads at most; the app refuses what is over MAX_MESSAGE


class ServeError(UserError):
    """The server cannot listen where it was asked to."""


def bind(host: str, port: int) -> socket.socket:
    """A listening socket on ``host``:``port`` (0: a free port)."""
    try:
        family = socket.AF_INET6 if ":" in host else socket.AF_INET
        listening = socket.socket(family, socket.SOCK_STREAM)
        listening.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        listening.bind((host, port))
        listening.listen(64)
    except OSError as error:
        raise ServeError(f"cannot listen on {host}:{port}: {error.strerror or error}") from None
    return listening


def can_open_browser() -> bool:
    """Whether this machine shows a graphical browser (a desktop session, macOS or Windows)."""
    return sys.platform in ("darwin", "win32") or bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def serve(arena: ArenaApp, listening: socket.socket, open_address: str | None = None) -> None:
    """Serve ``arena`` on ``listening`` (already listening: a page that connects now waits for the server)
    until interrupted, opening ``open_address`` in a browser where one can be shown."""
    config = uvicorn.Config(
        arena.asgi(), log_level="warning", ws_max_size=MAX_FRAME, lifespan="off", ws="websockets-sansio"
    )
    if open_address is not None and can_open_browser():
        webbrowser.open(open_address)
    uvicorn.Server(config).run(sockets=[listening])


def run(
    settings: ServeSettings,
    host: str,
    port: int,
    say: Callable[[str], None],
    match: tuple[str, str, int, int] | None = None,
) -> None:
    """Serve ``settings`` on ``host``:``port`` until interrupted, saying where with ``say``: a host other
    than this machine's loopback gets a token, made here and said once, in the address. ``match`` (right, left,
    games, seed: canonical specs) is a live match the server starts with; the address then leads to it, and to
    each human's seat."""
    if settings.db is not None and settings.db.is_dir():
        raise ServeError(f"{settings.db} is a directory, not a results file")
    token = None if is_loopback(host) else secrets.token_urlsafe(16)
    arena = ArenaApp(replace(settings, token=token))
    queries = [""]
    if match is not None:
        right, left, games, seed = match
        live = arena.matches.create(right, left, settings.rules.points_to_win, games, seed, 1.0, kept=True)
        queries = [f"match={live.number}&seat={side}" for side in live.humans] or [f"match={live.number}"]
    listening = bind(host, port)
    try:
        shown = socket.gethostname() if host in ("0.0.0.0", "::") else host
        addresses = [page_address(shown, listening.getsockname()[1], token, query) for query in queries]
        what = "no results file" if settings.db is None else str(settings.db)
        for address in addresses:
            say(f"arena serve ({what}): {address}")
        if token is not None:
            say("the address holds this server's token, printed only here; anyone with it can use the page")
        say("Ctrl-C stops the server")
        serve(arena, listening, addresses[0])
    finally:
        listening.close()
