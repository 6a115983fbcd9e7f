"""A match played outside a tournament's schedule (a person's match on the page of ``arena serve``) kept in a
results file as a tournament of its own: the two players, the match's games and the actions each human
played, stored in one transaction once the match has ended whole. A match that did not end (a person who
left, a player that broke it) stores nothing."""

from __future__ import annotations

from pathlib import Path

from agents.base import Agent
from agents.entrants import Entrant
from agents.scripted.human import HumanPlayer
from arena.core.sides import Side
from tournaments.competitions.checkpoints import in_results_file
from tournaments.play.match import GameResult, MatchHooks, play_match
from tournaments.play.rules import GameRules
from tournaments.results.configs import TournamentConfig
from tournaments.results.records import MatchRecord
from tournaments.results.store import ResultStore, StoredTournament, actions_key


def play_and_store(
    db: Path,
    right: Entrant,
    left: Entrant,
    games: int,
    seed: int,
    rules: GameRules,
    agents: dict[Side, Agent],
    hooks: MatchHooks,
) -> tuple[StoredTournament, MatchRecord]:
    """Play ``games`` games of ``agents`` (built for ``right`` and ``left``; a human's keys given to it) by
    ``rules``, then store them in ``db`` as a new tournament of the two players, with each human's actions
    (:func:`~tournaments.results.store.actions_key`) so that ``arena replay`` plays the games again. Whatever
    the match raises propagates, and nothing is stored."""
    config = in_results_file(TournamentConfig((right.spec, left.spec), games, seed, rules, learn=False), db)
    actions: dict[str, bytes] = {}
    stored_right, stored_left = config.players
    record = MatchRecord(stored_right, stored_left, seed, [], 0.0)

    def keep_actions(index: int, result: GameResult) -> None:
        for side, agent in agents.items():
            if isinstance(agent, HumanPlayer):
                actions[actions_key(record, index, side)] = bytes(agent.played)
        if hooks.on_game is not None:
            hooks.on_game(index, result)

    watched = MatchHooks(keep_actions, hooks.on_frame, hooks.on_step, hooks.stop)
    played = play_match(right, left, games, seed, rules, agents=agents, hooks=watched)
    record.games = played.games
    record.wall_s = sum(game.wall_s for game in played.games)
    with ResultStore(db) as store:
        tournament = store.start(config, new=True)
        store.record(tournament, record, actions)
    return tournament, record
