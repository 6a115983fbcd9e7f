"""A stored game played again: the same players (built from their stored specs), the same seeds and the
stored opening give the same game, step for step, e.g. to record it (``arena replay``). A human's side plays
back the actions stored with the game (:func:`~tournaments.results.store.actions_key`)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from agents.entrants import resolve
from agents.scripted.human import HumanPlayer
from arena.core.errors import UserError
from arena.core.seeds import derive_seed
from arena.core.sides import SIDES, Side
from tournaments.competitions.schedule import opening_seed
from tournaments.play.envs import make_pong_env, reads_pixels
from tournaments.play.game import FrameCallback, play_game
from tournaments.play.match import GameResult, create_agents, play_match
from tournaments.results.records import MatchRecord
from tournaments.results.store import ResultStore, StoredTournament, actions_key


class ReplayError(UserError, LookupError):
    """No such game in the results file."""


@dataclass(frozen=True)
class StoredGame:
    """Game ``index`` (0-based) of ``match`` in ``tournament``; ``actions``: what a human played in it, by
    side (:func:`with_human_actions`)."""

    tournament: StoredTournament
    match: MatchRecord
    index: int
    actions: dict[Side, bytes] = field(default_factory=dict)

    @property
    def game(self) -> GameResult:
        return self.match.games[self.index]


def find_game(tournament: StoredTournament, matches: list[MatchRecord], label: str) -> StoredGame:
    """The game labelled ``M/G``: game G (1-based) of the M-th stored match (1-based, as listed)."""
    number, sep, game = label.partition("/")
    if not sep or not number.isdigit() or not game.isdigit():
        raise ReplayError(f"a game is MATCH/GAME (e.g. 3/1, as `arena replay FILE` lists them), got {label!r}")
    m, g = int(number), int(game)
    if not 1 <= m <= len(matches) or not 1 <= g <= len(matches[m - 1].games):
        raise ReplayError(f"tournament {tournament.id} has no game {label}")
    return StoredGame(tournament, matches[m - 1], g - 1)


def with_human_actions(store: ResultStore, stored: StoredGame) -> StoredGame:
    """``stored`` with the actions its human players played, read from ``store`` (the file it is from)."""
    actions = {}
    for side in SIDES:
        data = store.checkpoint(stored.tournament.owner, actions_key(stored.match, stored.index, side))
        if data is not None:
            actions[side] = data
    return StoredGame(stored.tournament, stored.match, stored.index, actions)


def replay(stored: StoredGame, folder: Path, on_frame: FrameCallback | None = None) -> GameResult:
    """Play the stored game again from its opening (after its match's earlier games, when players learned),
    its players' checkpoint paths relative to ``folder`` (the results file's); a checkpoint whose content
    is not the one the tournament was played with is refused."""
    config, match = stored.tournament.config, stored.match
    right, left = resolve(match.right, folder=folder), resolve(match.left, folder=folder)
    if config.checkpoints is not None:
        for spec, found in ((match.right, right), (match.left, left)):
            if found.digest != config.checkpoint_of.get(spec):
                raise ReplayError(f"the checkpoint of {spec} is not the one tournament {stored.tournament.id} "
                                  "was played with: its content changed since")  # fmt: skip
    agents = create_agents(right, left, config.learn)
    for side, agent in agents.items():
        if isinstance(agent, HumanPlayer):
            if side not in stored.actions:
                raise ReplayError(f"the results file holds no actions of the {side} human player of this game")
            agent.play_back(stored.actions[side])
    if config.learn and stored.index:  # what the players learned in the match's earlier games
        seeds = opening_seed(config, match.right, match.left)
        play_match(right, left, stored.index, match.seed, config.rules, agents=agents, opening_seed=seeds)
    env = make_pong_env(
        config.rules, "left" not in agents, render=on_frame is not None, pixels=reads_pixels(agents.values())
    )
    opening = stored.game.opening
    try:
        played = play_game(
            env,
            agents,
            derive_seed(match.seed, stored.index),
            on_frame,
            options=None if opening is None else {"opening": opening},
        )
    finally:
        env.close()
    return GameResult.of(played, opening)
