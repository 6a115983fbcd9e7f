"""A person playing Pong from a keyboard: the page of ``arena serve`` sends the keys held (↑/W up, ↓/S down),
and each agent step (15 a second at the game's speed) plays what they say at the moment it acts.

What a step plays (:meth:`Keys.action`): up while only up is held, down while only down is held, and stay
while neither or both are; a key that was pressed and let go again between two steps (a tap shorter than
a step) plays its direction for the next step. Keys that arrive late (after the step that they were meant
for has acted) count from the next step on: the last state the page sent is held until it sends another.
What the person played is kept (:attr:`HumanPlayer.played`), so that the game can be stored and played
again, step for step, from those actions (:meth:`HumanPlayer.play_back`).
"""

from __future__ import annotations

import threading
from collections.abc import Sequence
from typing import ClassVar

from agents.base import Agent
from arena.core.errors import UserError
from arena.worlds.pong.actions import DOWN, STAY, UP


class HumanAbsentError(UserError):
    """A human player with no one at the keys: its page left the game, or it plays outside the page."""


class Keys:
    """The keys a person holds, set by the page (another thread) and read by the game at every step."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._up = self._down = False
        self._tapped = STAY  # a direction pressed since the last step, played once even if let go already
        self._gone = False

    def hold(self, up: bool, down: bool) -> None:
        """The page's key state: whether up and down are held now."""
        with self._lock:
            if up and not self._up and not down:
                self._tapped = UP
            elif down and not self._down and not up:
                self._tapped = DOWN
            self._up, self._down = up, down

    def leave(self) -> None:
        """The person left (the page closed): the next step ends the game."""
        with self._lock:
            self._gone = True

    def action(self) -> int:
        """What the step plays now (the module's rules); :class:`HumanAbsentError` once the person left."""
        with self._lock:
            if self._gone:
                raise HumanAbsentError("the human player left the game")
            tapped, self._tapped = self._tapped, STAY
            if self._up != self._down:
                return UP if self._up else DOWN
            return tapped if not (self._up and self._down) else STAY


class HumanPlayer(Agent):
    """A person at the keys of the page of ``arena serve`` (:attr:`keys`, given by the page's match), or, for
    a stored game, that person's actions played back (:meth:`play_back`)."""

    name: ClassVar[str] = "human"
    worlds: ClassVar[tuple[str, ...]] = ("pong",)
    reads_pixels = False

    def __init__(self) -> None:
        super().__init__()
        self.keys: Keys | None = None
        self.played: list[int] = []  # this game's actions so far
        self._recorded: Sequence[int] | None = None

    def play_back(self, actions: Sequence[int]) -> None:
        """Play ``actions`` (a stored game's) instead of the keys, one a step from the next game's start."""
        self._recorded = actions

    def reset(self, seed: int | None = None) -> None:
        self.played = []

    def act(self, observation: dict) -> int:
        step = len(self.played)
        if self._recorded is not None:
            if step >= len(self._recorded):
                raise HumanAbsentError(f"the stored game of the human player ends after {len(self._recorded)} steps")
            action = int(self._recorded[step])
        elif self.keys is not None:
            action = self.keys.action()
        else:
            raise HumanAbsentError("the human player plays only on the page: arena play human vs PLAYER")
        self.played.append(action)
        return action
