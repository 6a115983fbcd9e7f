"""The rules of a Pong game, as one value: what every config, match, training run and env of a game is
given, checked once when it is made. The CLI's options and the batch file's keys build it; everything
downstream reads it.

:class:`ConfigError` is what a value of the arena's (these rules, and the stored configs of
:mod:`tournaments.results.configs` that embed them) raises when one of its fields is wrong: ``field`` names
the field, so that a command can name its own option instead.
"""

from __future__ import annotations

import math
import types
from dataclasses import dataclass, field, fields, replace
from typing import Any, Self, Union, get_args, get_origin, get_type_hints

from arena.core.bounds import count_problem
from arena.core.errors import UserError
from arena.worlds.pong.scoreboard import DEFAULT_MAX_STEPS
from arena.worlds.pong.two_player import TIMINGS
from tournaments.play.openings import PAPER, OpeningBook

FAIR = "fair"  # the default timing (arena.worlds.pong.two_player)
COUNTS = {"points_to_win": "points", "max_steps": "max_steps"}  # field: the name of its bound in BOUNDS


class ConfigError(UserError, ValueError):
    """A value whose fields do not describe a game or a run: of the wrong type, a count out of its bounds,
    or a timing, openings or sticky probability that names none. ``field`` is the field at fault (None:
    the fields together) and ``problem`` what is wrong with it (``must be at least 1, got 0``), so that a
    command can name its own option instead."""

    def __init__(self, problem: str, field: str | None = None) -> None:
        super().__init__(problem if field is None else f"{field} {problem}")
        self.problem, self.field = problem, field


def fits(value: object, hint: Any) -> bool:
    """Whether ``value`` is of the type a field is annotated with (a bool is no int, a float is finite)."""
    if get_origin(hint) in (Union, types.UnionType):
        return any(fits(value, arg) for arg in get_args(hint))
    if get_origin(hint) is tuple:
        return isinstance(value, tuple) and all(fits(item, get_args(hint)[0]) for item in value)
    if hint is type(None):
        return value is None
    if hint is float:
        return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)
    if hint is int:
        return isinstance(value, int) and not isinstance(value, bool)
    return isinstance(value, hint)


def check_fields(value: Any, counts: dict[str, str]) -> None:
    """Refuse a dataclass ``value`` (:class:`ConfigError` naming the field) whose init fields are not of
    their annotated types (:func:`fits`), or one of whose ``counts`` (field: the name of its bound in
    :data:`~arena.core.bounds.BOUNDS`; None passes) is out of its bounds."""
    hints = get_type_hints(type(value))
    for item in fields(value):
        if item.init and not fits(field_value := getattr(value, item.name), hint := hints[item.name]):
            named = hint.__name__ if isinstance(hint, type) else str(hint)
            raise ConfigError(f"must be {named}, got {str(field_value)[:80]!r}", item.name)
    for name, bound in counts.items():
        count = getattr(value, name)
        if count is not None and (problem := count_problem(bound, count)) is not None:
            raise ConfigError(problem, name)


@dataclass(frozen=True)
class GameRules:
    """How a game is played: to ``points_to_win`` points, cut at ``max_steps`` env steps (its score so far
    counts), from the openings ``openings`` (an :class:`~tournaments.play.openings.OpeningBook` as it
    prints itself: ``none``, ``noop:30``, ``random:8``) with sticky actions ``sticky`` (ALE's
    ``repeat_action_probability``), the two players timed by ``timing`` (one of :data:`TIMINGS`; a game
    against the Atari CPU has one player and no timing to follow). The defaults are the paper's protocol
    and the CLI's. Made, it is checked (:class:`ConfigError` naming the field), its openings written as the
    book prints them and its sticky probability a float (−0.0 is 0.0), so that equal rules are one value;
    ``book`` is its openings, parsed."""

    points_to_win: int = 21
    max_steps: int = DEFAULT_MAX_STEPS
    openings: str = PAPER
    sticky: float = 0.0
    timing: str = FAIR
    book: OpeningBook = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        check_fields(self, COUNTS)
        if self.timing not in TIMINGS:
            raise ConfigError(f"must be one of {', '.join(TIMINGS)}, got {self.timing!r}", "timing")
        sticky = float(self.sticky) + 0.0
        try:
            book = OpeningBook.parse(self.openings, sticky)
        except ValueError as error:
            option, _, problem = str(error).removeprefix("--").partition(" ")
            raise ConfigError(problem, option) from None
        object.__setattr__(self, "openings", str(book))
        object.__setattr__(self, "sticky", sticky)
        object.__setattr__(self, "book", book)

    def to_dict(self) -> dict[str, Any]:
        return {item.name: getattr(self, item.name) for item in fields(self) if item.init}

    @classmethod
    def from_dict(cls, data: object) -> Self:
        """The rules of a dict :meth:`to_dict` wrote (a stored config's); a :class:`ConfigError` if it is none."""
        names = [item.name for item in fields(cls) if item.init]
        if not isinstance(data, dict) or set(data) != set(names):
            raise ConfigError(f"must be a dict of {', '.join(names)}, got {str(data)[:80]!r}", "rules")
        return cls(**data)

    @property
    def has_openings(self) -> bool:
        """Whether its games start from openings, not all from the power-on position."""
        return self.openings != PAPER

    @property
    def from_power_on(self) -> GameRules:
        """These rules but every game from the power-on position, without sticky actions (the paper's
        protocol): a training run's evaluations and a batch of games are played so."""
        return replace(self, openings=PAPER, sticky=0.0)


DEFAULT_RULES = GameRules()  # 21 points, the step cap, the paper's openings, no sticky actions, the fair timing
