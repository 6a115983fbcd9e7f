"""The greedy evaluations of a training run, and the evidence that picks its best learner.

With ``eval_every`` > 0, once the learner has played that many more env steps, at the end of the game that
crosses the mark (and at the end of training), everyone plays ``eval_games`` greedy games with learning off
(seeded ``derive_seed(seed, "eval", step)``) against each opponent but ``self`` (alternating sides with
``sides="both"``): a curve point of kind ``eval`` each (its ``stats`` hold ``game_reward_sd``, the games'
standard deviation). The best learner is the one chosen on evidence: the evaluation whose mean game reward
over all its games has the highest lower 95 % confidence bound (:func:`evaluation_evidence`); it is kept as
well as the last.
"""

from __future__ import annotations

from contextlib import closing
from dataclasses import replace

import numpy as np

from agents.entrants import Player
from arena.core.seeds import derive_seed
from arena.core.sides import Side, other_side
from tournaments.competitions.training.pool import LEARNER, TrainingPlayers
from tournaments.play.batch import Seating, batch_of, play_seated_games
from tournaments.play.env_batch import LocalEnvs
from tournaments.play.envs import make_pong_env, reads_pixels
from tournaments.play.game import EndedGame
from tournaments.play.match import GameResult, play_match
from tournaments.play.players import OnePerGame
from tournaments.results.configs import SELF, TrainingConfig
from tournaments.results.records import CurvePoint
from tournaments.results.statistics import t_half_width


def mean_point(kind: str, episode: int, step: int, games: list[GameResult], side: Side, opponent: str,
               stats: dict[str, float]) -> CurvePoint:  # fmt: skip
    """A curve point of the means over ``games``, seen from ``side``."""
    n = len(games)
    return CurvePoint(
        kind,
        episode,
        step,
        sum(game.game_reward(side) for game in games) / n,
        sum(game.points[side] for game in games) / n,
        sum(game.points[other_side(side)] for game in games) / n,
        round(sum(game.steps for game in games) / n),
        any(game.truncated for game in games),
        sum(game.wall_s for game in games),
        stats,
        opponent,
        side,
    )


def next_evaluation(config: TrainingConfig, step: int) -> int:
    """The first mark of the grid ``eval_every``, ``2·eval_every``... after ``step`` (0: no evaluations)."""
    return (step // config.eval_every + 1) * config.eval_every if config.eval_every else 0


def evaluate(players: TrainingPlayers, config: TrainingConfig, step: int, episode: int) -> list[CurvePoint]:
    """The greedy evaluation after ``step`` env steps: ``eval_games`` games with learning off against each
    opponent but ``self`` (up to ``envs`` at a time), a curve point each of their means."""
    learning = {agent: agent.training for agent in (players.learner, *players.opponents.values())}
    for agent in learning:
        agent.training = False
    seed = derive_seed(config.seed, "eval", step)
    try:
        return [_evaluation_point(players, config, opponent, seed, step, episode)
                for opponent in dict.fromkeys(config.pool) if opponent != SELF]  # fmt: skip
    finally:
        for agent, training in learning.items():
            agent.training = training


def _evaluation_point(players: TrainingPlayers, config: TrainingConfig, opponent: str, seed: int, step: int,
                      episode: int) -> CurvePoint:  # fmt: skip
    """The curve point of the evaluation games against ``opponent``, seen from the learner (``side``
    ``"both"`` where it played both sides)."""
    both = config.sides == "both" and isinstance(players.entrants[opponent], Player)
    games = _evaluation_games(players, config, opponent, seed, both)
    stats = games[-1].stats.get("right", {}) | _spread(games)
    point = mean_point("eval", episode, step, games, "right", opponent, stats)
    return replace(point, side="both") if both else point


def _evaluation_games(players: TrainingPlayers, config: TrainingConfig, opponent: str, seed: int,
                      both: bool) -> list[GameResult]:  # fmt: skip
    """The ``eval_games`` games against ``opponent`` by the run's rules from the power-on position without
    sticky actions (:attr:`~tournaments.play.rules.GameRules.from_power_on`), the learner's side called
    right: a match from the right, or with ``both`` game ``j`` from the left when ``j`` is odd; ``envs`` at a
    time with ``envs`` > 1, the same games."""
    if config.envs > 1:
        return _batched_games(players, config, opponent, seed, both)
    if both:
        return [_evaluation_game(players, config, opponent, seed, j) for j in range(config.eval_games)]
    rival = players.entrants[opponent]
    agents = {"right": players.learner, **({"left": players.opponents[opponent]} if isinstance(rival, Player) else {})}
    learner = players.entrants[LEARNER]
    return play_match(learner, rival, config.eval_games, seed, config.rules.from_power_on, agents=agents).games


def _evaluation_game(players: TrainingPlayers, config: TrainingConfig, opponent: str, seed: int,
                     j: int) -> GameResult:  # fmt: skip
    """Evaluation game ``j`` against a player (not the CPU), from the left when ``j`` is odd, mirrored so
    that the learner's side is called right."""
    side: Side = "left" if j % 2 == 1 else "right"
    agents = {side: players.learner, other_side(side): players.opponents[opponent]}
    learner, rival = players.entrants[LEARNER], players.entrants[opponent]
    right, left = (learner, rival) if side == "right" else (rival, learner)
    game = play_match(right, left, 1, seed, config.rules.from_power_on, agents=agents, first_game=j).games[0]
    return _seen_from_right(game, side)


def _batched_games(players: TrainingPlayers, config: TrainingConfig, opponent: str, seed: int,
                   both: bool) -> list[GameResult]:  # fmt: skip
    """:func:`_evaluation_games` played ``envs`` at a time (:func:`~tournaments.play.batch.play_seated_games`),
    each seeded and its sides reset as the match's game ``j`` is, against instances of ``opponent`` of
    their own (the training games in progress keep theirs)."""
    count, rules = min(config.envs, config.eval_games), config.rules.from_power_on
    learner = players.learner
    entrant = players.entrants[opponent]
    rivals = [entrant.create() for _ in range(count)] if isinstance(entrant, Player) else []
    rival = OnePerGame(rivals) if rivals else None
    envs = LocalEnvs([make_pong_env(rules, rival is None, pixels=reads_pixels([learner, *rivals]))
                      for _ in range(count)])  # fmt: skip
    side_of: dict[int, Side] = {j: "left" if both and j % 2 == 1 else "right" for j in range(config.eval_games)}
    games: dict[int, GameResult] = {}

    def next_seating(j: int, _: int) -> Seating | None:
        return Seating(derive_seed(seed, j), None, side_of[j], rival) if j < config.eval_games else None

    def on_game(ended: EndedGame) -> None:
        games[ended.index] = _seen_from_right(GameResult.of(ended.game), side_of[ended.index])

    with closing(envs):
        play_seated_games(envs, ("right",) if rival is None else ("right", "left"), batch_of(learner, count),
                          next_seating, on_game)  # fmt: skip
    return [games[j] for j in range(config.eval_games)]


def _seen_from_right(game: GameResult, side: Side) -> GameResult:
    """``game`` with the learner's side called right (a left-side game mirrored)."""
    if side == "right":
        return game
    swap = {"right": "left", "left": "right"}
    return replace(
        game,
        points={swap[key]: value for key, value in game.points.items()},
        stats={swap[key]: value for key, value in game.stats.items()},
    )


def _spread(games: list[GameResult]) -> dict[str, float]:
    """``game_reward_sd``: the standard deviation of the learner's game rewards over ``games`` (0 for one)."""
    rewards = [game.game_reward("right") for game in games]
    return {"game_reward_sd": float(np.std(rewards, ddof=1)) if len(rewards) > 1 else 0.0}


def evaluation_evidence(curve: list[CurvePoint], games: int) -> float | None:
    """How good one evaluation (its curve points, ``games`` games each) shows the learner to be: the lower
    95 % Student-t bound of its mean game reward over all its games (None without points)."""
    if not curve:
        return None
    means = np.array([point.game_reward for point in curve])
    sds = np.array([point.stats["game_reward_sd"] for point in curve])
    n = games * len(curve)
    mean = float(means.mean())
    if n < 2:
        return mean
    variance = (float(((games - 1) * sds**2).sum()) + games * float(((means - mean) ** 2).sum())) / (n - 1)
    return mean - t_half_width(variance, n)


def best_evaluation(evaluations: list[CurvePoint], games: int) -> tuple[int, float] | None:
    """The step of the evaluation with the best evidence, and that evidence (the later of equals, the one
    the trainer keeps); None without evaluations. An evaluation is the points of one step."""
    by_step: dict[int, list[CurvePoint]] = {}
    for point in evaluations:
        by_step.setdefault(point.step, []).append(point)
    scored = [(evaluation_evidence(points, games), step) for step, points in by_step.items()]
    return max(((step, evidence) for evidence, step in scored if evidence is not None),
               key=lambda item: (item[1], item[0]), default=None)  # fmt: skip
