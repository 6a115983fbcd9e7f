"""Pong's three player actions, how they reach the emulator and the keys a person plays them with.

Every player has ``Discrete(3)``: 0 = stay, 1 = up, 2 = down, sent to the emulator as NOOP, RIGHT and
LEFT (Pong's minimal action set, the same in pong_v3 and ALE/Pong-v5, where RIGHT moves either paddle up
and LEFT down). While no ball is in play they are sent as FIRE, RIGHTFIRE and LEFTFIRE instead, so every
player serves automatically and nobody has to learn FIRE (an unserved ball costs a point after ~2 s).
FIRE is never pressed during a rally: pressed at a paddle hit it changes the ball's flight, so rallies
keep the plain actions' physics (``serve=False`` turns serving off; tests/test_pong.py replays a rally
both ways and compares frames and RAM). An action that is not one of the three is a ``ValueError``
(:func:`~arena.worlds.env_input.discrete_action`).

A person plays with the keys of :data:`ACTION_KEYS`, ALE's (``w`` up, ``s`` down, ``e`` stay, as no key
held is): every Pong env's ``get_keys_to_action`` (:class:`PongControls`), which ``gymnasium.utils.play``
reads, and any other player a person drives read this one table.
"""

from __future__ import annotations

from arena.worlds.env_input import discrete_action

ACTION_NAMES = ("stay", "up", "down")
# The same actions by the ALE's names of actions (``get_action_meanings``): its NOOP, and its joystick's UP and
# DOWN for where the paddle goes (the emulator's own action set calls them RIGHT and LEFT).
ACTION_MEANINGS = ("NOOP", "UP", "DOWN")
STAY, UP, DOWN = 0, 1, 2
ACTION_KEYS: dict[int, tuple[str, ...]] = {STAY: ("e",), UP: ("w",), DOWN: ("s",)}  # the keys held for each action
# Indices into Pong's minimal action set [NOOP, FIRE, RIGHT, LEFT, RIGHTFIRE, LEFTFIRE] (tuples of ints:
# this is looked up for every player every step).
SERVING_ACTIONS = (1, 4, 5)
PLAIN_ACTIONS = (0, 2, 3)


def emulator_action(action: object, serve: bool, ball_in_play: bool) -> int:
    """The index in Pong's minimal action set for stay/up/down: the FIRE variants while a ball is to be
    served (and ``serve`` is on), the plain moves otherwise."""
    return (SERVING_ACTIONS if serve and not ball_in_play else PLAIN_ACTIONS)[discrete_action(action, 3)]


class PongControls:
    """Mixin for a Pong env: its actions by the ALE's names, and the keys a person plays them with."""

    def get_action_meanings(self) -> list[str]:
        """The ALE's names of the actions (:data:`ACTION_MEANINGS`), which Atari wrappers read:
        ``AtariPreprocessing`` and SB3's ``AtariWrapper`` need ``NOOP`` first."""
        return list(ACTION_MEANINGS)

    def get_keys_to_action(self) -> dict[tuple[str, ...], int]:
        """The action of each set of keys held (:data:`ACTION_KEYS`), as ALE's ``AtariEnv`` gives them to
        ``gymnasium.utils.play``: one player's action, whatever its seat."""
        return {keys: action for action, keys in ACTION_KEYS.items()}
