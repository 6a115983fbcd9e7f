"""Pong games and matches between any two players (or one player and the Atari CPU), over the one game
loop (:func:`tournaments.play.game.play_game`).

A *game* is one episode to the points of its rules (:class:`~tournaments.play.rules.GameRules`; the paper's
episode); a *match* is a series of games between the same two agents, which keep what they learned from
game to game when ``learn`` is on.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from typing import Any

from agents.base import Agent
from agents.entrants import Entrant, Player
from arena.core import clock
from arena.core.seeds import derive_seed
from arena.core.sides import SIDES, Side, other_side
from tournaments.play.envs import make_pong_env, reads_pixels
from tournaments.play.game import FrameCallback, PlayedGame, StepCallback, play_game
from tournaments.play.openings import Opening
from tournaments.play.players import Limits
from tournaments.play.rules import DEFAULT_RULES, GameRules


@dataclass
class GameResult:
    """One finished Pong game, from the right player's point of view and the left's: the points, the
    opening it started from (None: the power-on position) and its fingerprint (the scoreboard's digest of
    where the game started, when each point fell and where a capped game stood: two games with the same
    fingerprint are replays of one game)."""

    points: dict[str, int]
    steps: int
    truncated: bool
    wall_s: float
    stats: dict[str, dict[str, float]] = field(default_factory=dict)
    opening: Opening | None = None
    fingerprint: str | None = None

    @classmethod
    def of(cls, game: PlayedGame, opening: Opening | None = None) -> GameResult:
        """The Pong result of a game the loop played (the scoreboard's points are in the right side's info, as
        numpy scalars: here Python's numbers, for JSON and the store)."""
        right = game.infos["right"]
        return cls(
            points={"right": int(right["points"]), "left": int(right["opponent_points"])},
            steps=int(right["steps"]),
            truncated=bool(right["truncated_by_step_cap"]),
            wall_s=game.wall_s,
            stats=dict(game.stats),
            opening=opening,
            fingerprint=right.get("fingerprint"),
        )

    def game_reward(self, side: Side) -> int:
        """The paper's metric: own points minus opponent points."""
        return self.points[side] - self.points[other_side(side)]


@dataclass
class MatchResult:
    """Games between two specs: ``right`` plays the green paddle, ``left`` the orange one."""

    right: str
    left: str
    seed: int
    games: list[GameResult]

    def to_dict(self) -> dict[str, Any]:
        return {
            "right": self.right,
            "left": self.left,
            "seed": self.seed,
            "games": [asdict(game) | {"game_reward": {s: game.game_reward(s) for s in SIDES}} for game in self.games],
        }


def create_agents(right: Entrant, left: Entrant, learn: bool) -> dict[Side, Agent]:
    """The agents of a pairing (the Atari CPU is the emulator's, so it gets none); ``learn`` sets training."""
    if not isinstance(right, Player):
        raise ValueError("the Atari CPU always plays the left paddle")
    agents: dict[Side, Agent] = {"right": right.create()}
    if isinstance(left, Player):
        agents["left"] = left.create()
    for agent in agents.values():
        agent.training = learn and agent.learns
    return agents


@dataclass(frozen=True)
class MatchHooks:
    """What a caller is shown of a match as it is played, and how it may end it early: ``on_game`` gets each
    game's index and result as it ends, ``on_frame`` every rendered frame (the env renders only for it),
    ``on_step`` the right player's info after each step, and ``stop`` ends the match once it returns true
    for the games so far (a sequential test)."""

    on_game: Callable[[int, GameResult], None] | None = None
    on_frame: FrameCallback | None = None
    on_step: StepCallback | None = None
    stop: Callable[[list[GameResult]], bool] | None = None


NO_HOOKS = MatchHooks()


def play_match(
    right: Entrant,
    left: Entrant,
    games: int,
    seed: int,
    rules: GameRules = DEFAULT_RULES,
    learn: bool = False,
    agents: dict[Side, Agent] | None = None,
    hooks: MatchHooks = NO_HOOKS,
    first_game: int = 0,
    opening_seed: int | None = None,
    act_timeout: float | None = None,
    match_timeout: float | None = None,
) -> MatchResult:
    """``games`` games of ``right`` against ``left`` (entrants, :func:`~agents.entrants.resolve`) by ``rules``;
    game ``i`` is seeded with ``derive_seed(seed, i)`` and starts from the rules' opening ``i`` of
    ``opening_seed`` (by default ``seed``; a tournament gives both sides of a pairing the same one, so that each
    opening is a game pair), so the same arguments always give the same result. Pass ``agents`` to reuse built
    agents (by side: the Atari CPU has none), ``hooks`` to watch the match or end it early, and ``first_game``
    to go on with a match from its game of that index. ``act_timeout`` limits each call of a player's ``act()``
    and ``match_timeout`` the whole match, in seconds (None: no limit); a player over one raises
    :class:`~tournaments.play.players.PlayerError`."""
    if games < 1:
        raise ValueError("games must be at least 1")
    agents = agents if agents is not None else create_agents(right, left, learn)
    env = make_pong_env(
        rules, not isinstance(left, Player), render=hooks.on_frame is not None, pixels=reads_pixels(agents.values())
    )
    openings_from = derive_seed(seed if opening_seed is None else opening_seed, "openings")
    deadline = None if match_timeout is None else clock.running() + match_timeout
    limits = Limits(act_timeout, deadline, match_timeout)
    results: list[GameResult] = []
    try:
        for index in range(first_game, first_game + games):
            opening = rules.book.opening(openings_from, index)
            options = None if opening is None else {"opening": opening}
            game = play_game(
                env, agents, derive_seed(seed, index), hooks.on_frame, hooks.on_step, options=options, limits=limits
            )
            result = GameResult.of(game, opening)
            results.append(result)
            if hooks.on_game is not None:
                hooks.on_game(index, result)
            if hooks.stop is not None and hooks.stop(results):
                break
    finally:
        env.close()
    return MatchResult(right.spec, left.spec, seed, results)
