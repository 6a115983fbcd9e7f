"""The web app of ``arena serve`` (Starlette): the page and its files (``static/``, shipped in the package),
the standings of the results file as ``arena results --json`` gives them, and one WebSocket per page for
replays and live matches.

The results file is the one the server was started with; the browser never names a path. Standings and
replays read it read-only through the store (WAL readers, no lock: a tournament writing it goes on); only a
finished match with a human is written to it. Every message from a page is checked before it is used: at most
:data:`MAX_MESSAGE` bytes of JSON, an object of a known ``type`` with fields of their type and within their
bounds, specs of known players; anything else gets one ``error`` message naming what was wrong. With a
``token`` (a server reachable from other machines), every request must carry it (``?token=``), and a
WebSocket is taken only from a page of this server (its ``Origin``)."""

from __future__ import annotations

import asyncio
import contextlib
import hmac
import json
import threading
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any
from urllib.parse import urlsplit

from starlette.applications import Starlette
from starlette.requests import Request
from starlette.responses import FileResponse, JSONResponse, PlainTextResponse, Response
from starlette.routing import Mount, Route, WebSocketRoute
from starlette.staticfiles import StaticFiles
from starlette.types import ASGIApp, Receive, Scope, Send
from starlette.websockets import WebSocket, WebSocketDisconnect

from agents import registry
from arena.core.bounds import BOUNDS
from arena.core.errors import UserError
from tournaments.competitions.roundrobin import load_report
from tournaments.play.rules import GameRules
from tournaments.reports.tables import report_to_dict
from tournaments.results.store import ResultStore
from tournaments.web.live import LiveMatch, LiveMatches
from tournaments.web.pages import Page
from tournaments.web.replays import start_replay

STATIC = Path(__file__).parent / "static"
MAX_MESSAGE = 1024  # bytes of one message from a page: the longest is a match's two specs
MAX_SPEC = 300  # characters of one spec from a page
MAX_GAMES = 4  # replays and live matches playing at once, over every page
MAX_SPEED = 8.0  # a live match without a human: at most 8 times the game's speed
MAX_LIVE_GAMES = 100  # games of one live match


class BadMessage(UserError):
    """A message from a page that is not one the app takes."""


@dataclass(frozen=True)
class ServeSettings:
    """What the server serves: ``db``, the results file (None: none; it may not exist yet), ``rules`` for
    live matches (the page sets their points), and ``token`` (None: the server is reachable only here)."""

    db: Path | None
    rules: GameRules
    token: str | None = None


def _report(db: Path, tournament: int | None) -> dict[str, Any]:
    """The report ``arena results --json`` writes, and the tournaments the file holds."""
    report = load_report(db, tournament)
    with ResultStore(db, readonly=True) as store:
        held = [{"id": run.id, "players": list(run.config.players), "started_at": run.started_at}
                for run in store.tournaments()]  # fmt: skip
    return {"report": report_to_dict(report), "tournaments": held}


def _signature(db: Path) -> str:
    """What changes whenever a writer commits to ``db``: the file's size and time, and its WAL's (an empty or
    missing WAL, which a reader may leave, is no change)."""
    parts = []
    for path in (db, db.with_name(db.name + "-wal")):
        try:
            stat = path.stat()
        except OSError:
            parts.append("-")
            continue
        parts.append(f"{stat.st_size}.{stat.st_mtime_ns}" if stat.st_size else "-")
    return "/".join(parts)


class StandingsCache:
    """The last report made of each tournament (:func:`_report`, as JSON bytes, with the file's
    :func:`_signature` when it was made as its ETag). A report the file has changed since is still given while
    its successor is made in a thread (a page polls again soon), so that no page waits for a report of a large
    file but the first."""

    def __init__(self, db: Path) -> None:
        self.db = db
        self._made: dict[int | None, tuple[str, bytes]] = {}
        self._making: dict[int | None, threading.Lock] = {}
        self._lock = threading.Lock()

    def get(self, tournament: int | None) -> tuple[str, bytes]:
        """The report's ETag and JSON bytes; a :class:`~arena.core.errors.UserError` if it cannot be made."""
        made = self._made.get(tournament)
        if made is None:
            return self.make(tournament)
        if made[0] != _signature(self.db) and not self._making_lock(tournament).locked():
            threading.Thread(target=self.make_quietly, args=(tournament,), daemon=True).start()
        return made

    def make(self, tournament: int | None) -> tuple[str, bytes]:
        """Make the report now (or wait for the one being made), unless the file is as it was for the last."""
        with self._making_lock(tournament):
            signature = _signature(self.db)
            made = self._made.get(tournament)
            if made is not None and made[0] == signature:
                return made
            made = signature, json.dumps(_report(self.db, tournament), allow_nan=False).encode()
            self._made[tournament] = made
            return made

    def make_quietly(self, tournament: int | None) -> None:
        """:meth:`make` in a thread; a report that cannot be made is forgotten, so that the next page's request
        makes it and says why."""
        try:
            self.make(tournament)
        except UserError:
            self._made.pop(tournament, None)

    def _making_lock(self, tournament: int | None) -> threading.Lock:
        with self._lock:
            return self._making.setdefault(tournament, threading.Lock())


def _integer(message: dict[str, Any], key: str, low: int, high: int, default: int | None = None) -> int:
    value = message.get(key, default)
    if type(value) is not int or not low <= value <= high:
        raise BadMessage(f"{key} must be a whole number from {low} to {high}, got {str(value)[:40]}")
    return value


def _text(message: dict[str, Any], key: str, limit: int) -> str:
    value = message.get(key)
    if not isinstance(value, str) or not 0 < len(value) <= limit:
        raise BadMessage(f"{key} must be text of 1 to {limit} characters")
    return value


def _flag(message: dict[str, Any], key: str) -> bool:
    value = message.get(key)
    if type(value) is not bool:
        raise BadMessage(f"{key} must be true or false")
    return value


def _parsed(text: str) -> dict[str, Any]:
    """A page's message: a JSON object of a known type."""
    if len(text.encode()) > MAX_MESSAGE:
        raise BadMessage(f"a message may be at most {MAX_MESSAGE} bytes, got {len(text.encode())}")
    try:
        message = json.loads(text)
    except ValueError:
        raise BadMessage("a message must be JSON") from None
    if not isinstance(message, dict) or message.get("type") not in HANDLERS:
        raise BadMessage(f"a message must be an object whose type is one of {', '.join(HANDLERS)}")
    return message


class Session:
    """One page's WebSocket: its outbox, the live match it is in, the replay it is watching."""

    def __init__(self, app: ArenaApp, page: Page) -> None:
        self.app, self.page = app, page
        self.match: LiveMatch | None = None
        self.replaying = threading.Semaphore(1)  # one replay at a time on a page

    def replay(self, message: dict[str, Any]) -> None:
        db = self.app.settings.db
        if db is None:
            raise BadMessage("this server has no results file to replay games from")
        label = _text(message, "game", 20)
        tournament = None if message.get("tournament") is None else _integer(message, "tournament", 1, 2**31)
        if not self.replaying.acquire(blocking=False):
            raise BadMessage("a replay is already running on this page")
        if not self.app.games.acquire(blocking=False):
            self.replaying.release()
            raise BadMessage(f"{MAX_GAMES} games are being replayed or played already; try again when one ends")

        def released() -> None:
            self.replaying.release()
            self.app.games.release()

        try:
            start_replay(db, tournament, label, self.page, released)
        except BaseException:
            released()
            raise

    def start(self, message: dict[str, Any]) -> None:
        right = registry.canonical(_text(message, "right", MAX_SPEC))
        left = registry.canonical(_text(message, "left", MAX_SPEC))
        points = _integer(message, "points", 1, BOUNDS["points"], self.app.settings.rules.points_to_win)
        games = _integer(message, "games", 1, MAX_LIVE_GAMES, 1)
        seed = _integer(message, "seed", 0, 2**31, 0)
        speed = message.get("speed", 1)
        if type(speed) not in (int, float) or not 1 <= speed <= MAX_SPEED:
            raise BadMessage(f"speed must be from 1 to {MAX_SPEED:g}")
        self.leave_match()
        match = self.app.matches.create(right, left, points, games, seed, float(speed))
        self.match = match
        match.watch(self.page)
        for side in match.humans:  # the page that starts a match with humans plays them
            match.take(self.page, side)

    def watch(self, message: dict[str, Any]) -> None:
        match = self.app.matches.get(_integer(message, "match", 1, 2**31))
        self.leave_match()
        self.match = match
        match.watch(self.page)

    def seat(self, message: dict[str, Any]) -> None:
        match = self.app.matches.get(_integer(message, "match", 1, 2**31))
        side = message.get("side")
        if side not in ("right", "left"):
            raise BadMessage("side must be right or left")
        if self.match is not match:
            self.leave_match()
            self.match = match
        match.take(self.page, side)

    def keys(self, message: dict[str, Any]) -> None:
        up, down = _flag(message, "up"), _flag(message, "down")
        if self.match is not None:
            self.match.hold(self.page, up, down)

    def matches(self, _message: dict[str, Any]) -> None:
        listed = list(self.app.matches.matches.values())  # another thread may add one meanwhile
        self.page.send({"type": "matches", "matches": [match.summary() for match in listed]})

    def leave_match(self) -> None:
        if self.match is not None:
            self.match.leave(self.page)
            self.match = None


HANDLERS: dict[str, Callable[[Session, dict[str, Any]], None]] = {
    "replay": Session.replay,
    "start": Session.start,
    "watch": Session.watch,
    "seat": Session.seat,
    "keys": Session.keys,
    "matches": Session.matches,
}


class ArenaApp:
    """The app's state (its settings, the live matches, the games playing) and its routes."""

    def __init__(self, settings: ServeSettings) -> None:
        self.settings = settings
        self.matches = LiveMatches(settings.db, settings.rules, MAX_GAMES)
        self.games = threading.Semaphore(MAX_GAMES)
        self.standings = None if settings.db is None else StandingsCache(settings.db)
        if self.standings is not None and settings.db.is_file():  # the first page finds the report made
            threading.Thread(target=self.standings.make_quietly, args=(None,), daemon=True).start()

    async def index(self, _request: Request) -> Response:
        return FileResponse(STATIC / "index.html", headers=_NO_STORE)

    async def report(self, request: Request) -> Response:
        if self.standings is None:
            return JSONResponse({"error": "this server has no results file"}, status_code=404)
        given = request.query_params.get("tournament")
        if given is not None and (not given.isdigit() or len(given) > 9):
            return JSONResponse({"error": f"tournament must be a number, got {given[:20]!r}"}, status_code=400)
        try:
            etag, body = await asyncio.to_thread(self.standings.get, None if given is None else int(given))
        except UserError as error:
            return JSONResponse({"error": str(error)}, status_code=404)
        quoted = f'"{etag}"'
        if request.headers.get("if-none-match") == quoted:
            return Response(status_code=304, headers={"ETag": quoted})
        return Response(body, media_type="application/json", headers={"ETag": quoted, **_NO_STORE})

    async def players(self, _request: Request) -> Response:
        return JSONResponse({"players": registry.names("pong")})

    async def socket(self, websocket: WebSocket) -> None:
        await websocket.accept()
        page = Page(asyncio.get_running_loop())
        session = Session(self, page)
        sender = asyncio.create_task(_send_all(websocket, page))
        try:
            while not page.closed:
                received = await websocket.receive()
                if received["type"] == "websocket.disconnect":
                    break
                text = received.get("text")
                if text is None:
                    page.send({"type": "error", "message": "a message must be JSON text, not binary"})
                    continue
                try:
                    message = _parsed(text)
                    handler = HANDLERS[message["type"]]
                    if handler is Session.keys:  # at every key: no thread between it and the game
                        handler(session, message)
                    else:
                        await asyncio.to_thread(handler, session, message)
                except UserError as error:
                    page.send({"type": "error", "message": str(error)})
        except WebSocketDisconnect:
            pass
        finally:
            session.leave_match()
            page.close()
            await sender

    def asgi(self) -> ASGIApp:
        """The ASGI app: the routes behind the :class:`Guard`."""
        routes = [
            Route("/", self.index),
            Route("/favicon.ico", lambda _request: Response(status_code=204)),
            Route("/api/report", self.report),
            Route("/api/players", self.players),
            WebSocketRoute("/ws", self.socket),
            Mount("/static", StaticFiles(directory=STATIC)),
        ]
        return Guard(Starlette(routes=routes), self.settings.token)


_NO_STORE = {"Cache-Control": "no-store"}


async def _send_all(websocket: WebSocket, page: Page) -> None:
    """Send the page's outbox in order until it is closed."""
    while True:
        item = await page.outbox.get()
        if item is None:
            break
        try:
            if isinstance(item, bytes):
                await websocket.send_bytes(item)
            else:
                await websocket.send_text(item)
        except (WebSocketDisconnect, RuntimeError, OSError):
            page.close()
            break
    if websocket.client_state.name == "CONNECTED":
        with contextlib.suppress(RuntimeError, OSError):
            await websocket.close()


class Guard:
    """Every request needs ``token`` (``?token=``) where one is set, and a WebSocket's ``Origin``, where the
    browser sends one, must be this server's own address (a page of another site cannot drive it)."""

    def __init__(self, app: ASGIApp, token: str | None) -> None:
        self.app, self.token = app, token

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] not in ("http", "websocket"):
            await self.app(scope, receive, send)
            return
        problem = self._problem(scope)
        if problem is None:
            await self.app(scope, receive, send)
        elif scope["type"] == "http":
            await PlainTextResponse(problem, status_code=403)(scope, receive, send)
        else:
            await receive()  # the connect; refusing it closes the socket (HTTP 403 to the browser)
            await send({"type": "websocket.close", "code": 1008, "reason": problem})

    def _problem(self, scope: Scope) -> str | None:
        headers = {key.decode("latin-1"): value.decode("latin-1") for key, value in scope["headers"]}
        if self.token is not None:
            query = dict(part.partition("=")[::2] for part in scope.get("query_string", b"").decode().split("&"))
            if not hmac.compare_digest(query.get("token", ""), self.token):
                return "this server needs its token: open the address it printed when it started"
        origin = headers.get("origin")
        if scope["type"] == "websocket" and origin is not None and urlsplit(origin).netloc != headers.get("host"):
            return "a WebSocket is taken only from this server's own page"
        return None


def page_address(host: str, port: int, token: str | None, query: str = "") -> str:
    """The page's address to print and open."""
    shown = f"[{host}]" if ":" in host else host
    params = "&".join(part for part in (f"token={token}" if token else "", query) if part)
    return f"http://{shown}:{port}/" + (f"?{params}" if params else "")


def is_loopback(host: str) -> bool:
    """Whether ``host`` is reachable only from this machine."""
    return host in ("localhost", "::1") or host.startswith("127.")
