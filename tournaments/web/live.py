"""Live matches on the page: a match between any two players, played in a thread of its own at the game's speed
(:data:`STEPS_PER_S` agent steps a second, or ``speed`` times that), every frame sent to each page that
watches it. A match with a ``human`` waits until a page holds each human's seat (one page a seat), then that
page's keys play it (:mod:`agents.scripted.human`); a page that leaves its seat mid-game ends the game
unfinished, and nothing of it is stored. A match with a human that ends whole is stored in the results file
(:func:`~tournaments.competitions.played.play_and_store`), so that ``arena replay`` plays it again."""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from agents.base import Agent
from agents.entrants import AtariCPU, Entrant, resolve
from agents.scripted.human import HumanPlayer, Keys
from arena.core.errors import UserError
from arena.core.sides import SIDES, Side
from tournaments.competitions.played import play_and_store
from tournaments.play.match import GameResult, MatchHooks, create_agents, play_match
from tournaments.play.rules import GameRules
from tournaments.web.pages import Page

STEPS_PER_S = 15.0  # the agent steps of a second of Pong (60 frames, 4 a step)
KEPT_OVER = 20  # matches that are over, listed still


class MatchDeserted(Exception):
    """The last page left a match that a page started: it stops."""


class LiveError(UserError):
    """A live match that cannot be made or joined: a seat that is taken or no human's, a match not found."""


def png(frame: np.ndarray) -> bytes:
    """An RGB frame as PNG bytes (a Pong frame compresses to about a kilobyte)."""
    ok, encoded = cv2.imencode(".png", cv2.cvtColor(frame, cv2.COLOR_RGB2BGR))
    if not ok:
        raise RuntimeError("cannot encode a frame as PNG")
    return encoded.tobytes()


@dataclass
class LiveMatch:
    """One live match: ``number`` (its id on the page), the players, the rules, and where it is: ``waiting``
    for its humans, ``playing``, ``ended`` whole or ``abandoned``. A match a page started ends when no page
    is left in it (its seats free, no page watching); one the server started with (``kept``) waits and plays
    on for pages to come."""

    number: int
    right: Entrant
    left: Entrant
    rules: GameRules
    games: int
    seed: int
    speed: float
    db: Path | None
    agents: dict[Side, Agent]
    keys: dict[Side, Keys]
    holders: dict[Side, Page] = field(default_factory=dict)
    viewers: list[Page] = field(default_factory=list)
    kept: bool = False
    state: str = "waiting"
    lock: threading.Lock = field(default_factory=threading.Lock)

    @property
    def humans(self) -> list[Side]:
        return [side for side in SIDES if side in self.keys]

    def summary(self) -> dict[str, Any]:
        """What the page lists of it."""
        free = [side for side in self.humans if side not in self.holders]
        return {"match": self.number, "right": self.right.spec, "left": self.left.spec, "state": self.state,
                "points": self.rules.points_to_win, "humans": self.humans, "free_seats": free}  # fmt: skip

    def watch(self, page: Page) -> None:
        """``page`` gets the match's frames from now on; a match without humans starts when first watched."""
        with self.lock:
            if page not in self.viewers:
                self.viewers.append(page)
            starts = not self.keys and self.state == "waiting"
            if starts:
                self.state = "playing"
        page.send({"type": "match", **self.summary()})
        if starts:
            self._launch()

    def take(self, page: Page, side: Side) -> None:
        """``page`` holds the human's seat on ``side``; the match starts once every human seat is held."""
        with self.lock:
            if side not in self.keys:
                raise LiveError(f"the {side} seat of match {self.number} is not a human's ({self.agent_name(side)})")
            if side in self.holders and self.holders[side] is not page:
                raise LiveError(f"the {side} seat of match {self.number} is taken by another page")
            if self.state != "waiting":
                raise LiveError(f"match {self.number} is {self.state}: its seats cannot be taken")
            self.holders[side] = page
            if page not in self.viewers:
                self.viewers.append(page)
            ready = len(self.holders) == len(self.keys)
            if ready:
                self.state = "playing"
        page.send({"type": "seat", "match": self.number, "side": side})
        if ready:
            self._launch()

    def agent_name(self, side: Side) -> str:
        return (self.right if side == "right" else self.left).spec

    def hold(self, page: Page, up: bool, down: bool) -> None:
        """The keys ``page`` holds now, for each seat it holds."""
        for side, holder in self.holders.items():
            if holder is page:
                self.keys[side].hold(up, down)

    def leave(self, page: Page) -> None:
        """``page`` closed: it watches no more, and a seat it held is left (mid-game: the game ends unfinished)."""
        with self.lock:
            if page in self.viewers:
                self.viewers.remove(page)
            for side, holder in list(self.holders.items()):
                if holder is page:
                    if self.state == "waiting":
                        del self.holders[side]
                    else:
                        self.keys[side].leave()
            if self.state == "waiting" and not self.kept and not self.holders and not self.viewers:
                self.state = "abandoned"

    @property
    def deserted(self) -> bool:
        """A match a page started that no page watches any more."""
        return not self.kept and not self.viewers

    def _launch(self) -> None:
        """Play the match in a thread of its own."""
        threading.Thread(target=self._play, name=f"live-match-{self.number}", daemon=True).start()

    def _broadcast(self, item: bytes | dict[str, Any]) -> None:
        with self.lock:
            viewers = list(self.viewers)
        for page in viewers:
            page.send(item)

    def _play(self) -> None:
        period = 1.0 / (STEPS_PER_S * self.speed)
        clock = [time.monotonic()]

        def on_step(_info: dict[str, Any]) -> None:  # the game's speed: one step a period
            if self.deserted:
                raise MatchDeserted("no page watches the match any more")
            clock[0] += period
            wait = clock[0] - time.monotonic()
            if wait > 0:
                time.sleep(wait)
            else:
                clock[0] = time.monotonic()  # a late step does not make the next ones hurry

        def on_game(index: int, result: GameResult) -> None:
            self._broadcast({"type": "game", "match": self.number, "game": index + 1, "points": result.points,
                             "steps": result.steps})  # fmt: skip

        hooks = MatchHooks(on_game, lambda frame: self._broadcast(png(frame)), on_step)
        try:
            stored = None
            if self.keys and self.db is not None:
                tournament, _ = play_and_store(
                    self.db, self.right, self.left, self.games, self.seed, self.rules, self.agents, hooks
                )
                stored = tournament.id
            else:
                play_match(self.right, self.left, self.games, self.seed, self.rules, agents=self.agents, hooks=hooks)
        except Exception as error:  # a person who left, a player that broke the match, a file that cannot be written
            self.state = "abandoned"
            self._broadcast({"type": "abandoned", "match": self.number, "message": _reason(error)})
            return
        self.state = "ended"
        self._broadcast({"type": "ended", "match": self.number, "stored": stored, "file": None if self.db is None
                         else self.db.name})  # fmt: skip


def _reason(error: Exception) -> str:
    """One line on why a match ended unfinished: the player's error, or the error the one it wraps."""
    cause = error.__cause__
    if isinstance(cause, UserError):
        return f"the game ended unfinished and was not stored: {cause}"
    return f"the game ended unfinished and was not stored: {error}"


class LiveMatches:
    """The app's live matches, by number; at most ``limit`` playing at once."""

    def __init__(self, db: Path | None, rules: GameRules, limit: int) -> None:
        self.db, self.rules, self.limit = db, rules, limit
        self.matches: dict[int, LiveMatch] = {}
        self._lock = threading.Lock()

    def create(
        self, right: str, left: str, points: int, games: int, seed: int, speed: float, kept: bool = False
    ) -> LiveMatch:
        """A new match, waiting for its humans' seats to be held (or, without humans, for a page to watch it);
        ``right`` and ``left`` are specs, resolved here (:func:`~agents.entrants.resolve`); ``kept``: the
        server's own (:class:`LiveMatch`)."""
        right_entrant, left_entrant = resolve(right), resolve(left)
        if isinstance(right_entrant, AtariCPU):
            raise LiveError("the Atari CPU plays only the left paddle: put it on the left")
        agents = create_agents(right_entrant, left_entrant, learn=False)
        keys = {side: Keys() for side, agent in agents.items() if isinstance(agent, HumanPlayer)}
        if len(keys) == len(SIDES):
            raise LiveError("a match with a human is stored as two players' tournament: human vs human is not one")
        for side, held in keys.items():
            agents[side].keys = held  # type: ignore[attr-defined]
        with self._lock:
            playing = sum(match.state in ("waiting", "playing") for match in self.matches.values())
            if playing >= self.limit:
                raise LiveError(f"{playing} matches are live already, the most this server plays at once")
            number = max(self.matches, default=0) + 1
            rules = replace(self.rules, points_to_win=points)
            speed = 1.0 if keys else speed
            match = LiveMatch(
                number, right_entrant, left_entrant, rules, games, seed, speed, self.db, agents, keys, kept=kept
            )
            self.matches[number] = match
            over = [n for n, m in self.matches.items() if m.state in ("ended", "abandoned")]
            for old in over[:-KEPT_OVER]:  # the latest matches that are over stay listed
                del self.matches[old]
        return match

    def get(self, number: int) -> LiveMatch:
        found = self.matches.get(number)
        if found is None:
            raise LiveError(f"there is no live match {number}")
        return found
