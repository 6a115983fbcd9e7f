"""Training a :class:`~agents.dqn.DQNAgent` against an opponent, with periodic greedy evaluation.

Training is the arena's own game loop (:func:`tournaments.play.match.play_game`) with the agent learning
from every step, game after game, until ``steps`` env steps have been learned from (the game in
progress is finished, so the count is at least ``steps``). Every ``eval_every`` steps, at the end of
the game that crosses the mark, the greedy policy plays ``eval_games`` games against the same
opponent; the best-scoring weights are kept as well as the final ones.
"""

from __future__ import annotations

import copy
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import torch

from agents import registry
from agents.base import Agent
from agents.dqn import DQNAgent
from arena.core.seeds import derive_seed
from arena.core.sides import Side
from tournaments.play.match import is_cpu, make_env, play_game, play_match


@dataclass(frozen=True)
class TrainProgress:
    """What the progress bar shows, sent every few hundred steps and after every evaluation."""

    steps: int
    total_steps: int
    steps_per_s: float
    loss: float
    epsilon: float
    eval_reward: float | None
    games: int


@dataclass(frozen=True)
class CurvePoint:
    """One point of the learning curve: a training game (epsilon-greedy) or an evaluation (greedy mean)."""

    kind: str  # "train" or "eval"
    step: int
    wall_s: float
    game_reward: float
    epsilon: float
    loss: float


@dataclass
class TrainResult:
    """The trained agent, its best evaluated weights and the learning curve."""

    agent: DQNAgent
    steps: int
    games: int
    wall_s: float
    curve: list[CurvePoint] = field(default_factory=list)
    best_eval_reward: float | None = None
    best_eval_step: int | None = None
    best_state: dict[str, Any] | None = None
    eval_s: float = 0.0  # of wall_s, the time spent in evaluation games

    @property
    def final_eval_reward(self) -> float | None:
        evals = [p.game_reward for p in self.curve if p.kind == "eval"]
        return evals[-1] if evals else None

    @property
    def steps_per_s(self) -> float:
        """Training throughput: env steps per second including updates, evaluation time excluded."""
        training_s = self.wall_s - self.eval_s
        return self.steps / training_s if training_s > 0 else 0.0


def pairing(agent: Agent, opponent: str) -> dict[Side, Agent]:
    """``agent`` on the right paddle and ``opponent`` (a spec) on the left; the Atari CPU needs no agent."""
    agents: dict[Side, Agent] = {"right": agent}
    if not is_cpu(opponent):
        agents["left"] = registry.create(opponent)
    return agents


def evaluate(agents: dict[Side, Agent], opponent: str, games: int, seed: int, points_to_win: int = 21) -> float:
    """Mean game reward of the right player over ``games`` games against ``opponent``, every agent greedy
    (not training) meanwhile."""
    training = {side: agent.training for side, agent in agents.items()}
    for agent in agents.values():
        agent.training = False
    try:
        match = play_match("dqn", opponent, games, seed, points_to_win=points_to_win, agents=agents)
    finally:
        for side, agent in agents.items():
            agent.training = training[side]
    return sum(game.game_reward("right") for game in match.games) / games


def train_dqn(
    steps: int,
    seed: int = 0,
    opponent: str = "cpu",
    mode: str = "features",
    eval_every: int = 25_000,
    eval_games: int = 3,
    points_to_win: int = 21,
    agent_params: dict[str, Any] | None = None,
    on_progress: Callable[[TrainProgress], None] | None = None,
    progress_every: int = 250,
    on_evaluation: Callable[[TrainResult], None] | None = None,
) -> TrainResult:
    """Train a fresh DQN (right paddle) for at least ``steps`` env steps against ``opponent``.

    ``agent_params`` are :class:`~agents.dqn.DQNAgent` keyword arguments (lr, batch_size, ...).
    ``on_progress`` is called every ``progress_every`` steps and after each evaluation, ``on_evaluation``
    after each evaluation with the result so far (to save the best weights while training runs).
    """
    if steps < 1 or eval_every < 1 or eval_games < 1:
        raise ValueError("steps, eval_every and eval_games must be positive")
    torch.manual_seed(seed)
    agent = DQNAgent(mode=mode, pretrained=False, **(agent_params or {}))
    agents = pairing(agent, opponent)
    for player in agents.values():
        player.training = player.learns
    env = make_env("dqn", opponent, points_to_win=points_to_win)
    result = TrainResult(agent, 0, 0, 0.0)
    started = time.perf_counter()
    eval_reward: float | None = None
    next_eval = eval_every

    def report() -> None:
        if on_progress is not None:
            training_s = time.perf_counter() - started - result.eval_s
            on_progress(
                TrainProgress(
                    agent.steps,
                    steps,
                    agent.steps / training_s if training_s > 0 else 0.0,
                    agent.last_loss,
                    agent.epsilon,
                    eval_reward,
                    result.games,
                )
            )

    def on_step(_info: dict[str, Any]) -> None:
        if agent.steps % progress_every == 0:
            report()

    try:
        while agent.steps < steps:
            game = play_game(env, agents, derive_seed(seed, "train", result.games), on_step=on_step)
            result.games += 1
            wall = time.perf_counter() - started
            result.curve.append(
                CurvePoint("train", agent.steps, wall, game.game_reward("right"), agent.epsilon, agent.last_loss)
            )
            if agent.steps >= next_eval or agent.steps >= steps:
                next_eval += eval_every
                eval_started = time.perf_counter()
                eval_reward = evaluate(
                    agents, opponent, eval_games, derive_seed(seed, "eval", agent.steps), points_to_win
                )
                result.eval_s += time.perf_counter() - eval_started
                wall = time.perf_counter() - started
                result.curve.append(CurvePoint("eval", agent.steps, wall, eval_reward, agent.epsilon, agent.last_loss))
                if result.best_eval_reward is None or eval_reward >= result.best_eval_reward:
                    result.best_eval_reward, result.best_eval_step = eval_reward, agent.steps
                    result.best_state = copy.deepcopy(agent.actor.state_dict())
                result.steps, result.wall_s = agent.steps, time.perf_counter() - started
                if on_evaluation is not None:
                    on_evaluation(result)
                report()
    finally:
        env.close()
    result.steps, result.wall_s = agent.steps, time.perf_counter() - started
    return result
