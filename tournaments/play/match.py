"""Playing games and matches of Pong between any two players (or one player and the Atari CPU).

This is the one loop every command uses: ``arena play``, ``arena train``, the experiments and the
tournaments. A *game* is one episode to ``points_to_win`` (the paper's episode); a *match* is a
series of games between the same two agents, which keep what they learned from game to game when
``learn`` is on.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from agents import registry
from agents.base import Agent, Transition
from agents.spec import parse_spec
from arena.core.seeds import derive_seed
from arena.core.sides import SIDES, Side
from arena.worlds.pong.scoreboard import DEFAULT_MAX_STEPS
from arena.worlds.pong.two_player import PongArena
from arena.worlds.pong.vs_cpu import PongVsCPU

FrameCallback = Callable[[np.ndarray], None]
StepCallback = Callable[[dict[str, Any]], None]  # called with the right player's info after each step


class _SinglePlayerPong:
    """:class:`PongVsCPU` seen as a one-agent parallel env (agent ``"right"``), so one loop plays both."""

    def __init__(self, **kwargs: Any) -> None:
        self.env = PongVsCPU(**kwargs)

    def reset(self, seed: int | None = None):
        observation, info = self.env.reset(seed=seed)
        return {"right": observation}, {"right": info}

    def step(self, actions: dict[Side, int]):
        observation, reward, terminated, truncated, info = self.env.step(actions["right"])
        return ({"right": observation}, {"right": reward}, {"right": terminated}, {"right": truncated}, {"right": info})

    def render(self) -> np.ndarray | None:
        return self.env.render()

    def close(self) -> None:
        self.env.close()


def is_cpu(spec: str) -> bool:
    """Whether a spec names the Atari's built-in opponent."""
    return parse_spec(spec).name == "cpu"


def make_env(right: str, left: str, points_to_win: int = 21, max_steps: int = DEFAULT_MAX_STEPS, render: bool = False):
    """The env for a pairing: the single-player env when one side is ``cpu`` (which must be the left),
    else the two-player arena."""
    if is_cpu(right):
        raise ValueError("the Atari CPU always plays the left paddle")
    kwargs = dict(points_to_win=points_to_win, max_steps=max_steps, render_mode="rgb_array" if render else None)
    return _SinglePlayerPong(**kwargs) if is_cpu(left) else PongArena(**kwargs)


@dataclass
class GameResult:
    """One finished game, from the right player's point of view and the left's."""

    points: dict[str, int]
    steps: int
    truncated: bool
    wall_s: float
    stats: dict[str, dict[str, float]] = field(default_factory=dict)

    def game_reward(self, side: Side) -> int:
        """The paper's metric: own points minus opponent points."""
        other = "left" if side == "right" else "right"
        return self.points[side] - self.points[other]


def play_game(
    env,
    agents: dict[Side, Agent],
    seed: int,
    on_frame: FrameCallback | None = None,
    on_step: StepCallback | None = None,
) -> GameResult:
    """One game. ``agents`` maps the sides the env lets players control to agents; training agents learn
    from every transition. ``on_frame`` gets every rendered frame, ``on_step`` every step's info."""
    started = time.perf_counter()
    observations, infos = env.reset(seed=seed)
    for index, agent in enumerate(agents.values()):
        agent.reset(derive_seed(seed, "agent", index))
    if on_frame is not None:
        on_frame(env.render())
    while True:
        actions = {side: agent.act(observations[side]) for side, agent in agents.items()}
        next_observations, rewards, terminations, truncations, infos = env.step(actions)
        for side, agent in agents.items():
            if agent.training:
                agent.learn(
                    Transition(
                        observations[side],
                        actions[side],
                        float(rewards[side]),
                        next_observations[side],
                        terminations[side],
                        truncations[side],
                    )
                )
        observations = next_observations
        if on_frame is not None:
            on_frame(env.render())
        if on_step is not None:
            on_step(infos["right"])
        if any(terminations.values()) or any(truncations.values()):
            break
    right = infos["right"]
    return GameResult(
        points={"right": right["points"], "left": right["opponent_points"]},
        steps=right["steps"],
        truncated=right["truncated_by_step_cap"],
        wall_s=time.perf_counter() - started,
        stats={side: agent.stats() for side, agent in agents.items()},
    )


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


def create_agents(right: str, left: str, learn: bool) -> dict[Side, Agent]:
    """The agents of a pairing (the CPU is the emulator, so it gets none); ``learn`` sets training."""
    agents: dict[Side, Agent] = {"right": registry.create(right)}
    if not is_cpu(left):
        agents["left"] = registry.create(left)
    for agent in agents.values():
        agent.training = learn and agent.learns
    return agents


def play_match(
    right: str,
    left: str,
    games: int,
    seed: int,
    points_to_win: int = 21,
    max_steps: int = DEFAULT_MAX_STEPS,
    learn: bool = False,
    agents: dict[Side, Agent] | None = None,
    on_game: Callable[[int, GameResult], None] | None = None,
    on_frame: FrameCallback | None = None,
    on_step: StepCallback | None = None,
) -> MatchResult:
    """``games`` games of ``right`` against ``left``; game ``i`` is seeded with ``derive_seed(seed, i)``,
    so the same arguments always give the same result. Pass ``agents`` to reuse built agents."""
    if games < 1:
        raise ValueError("games must be at least 1")
    agents = agents if agents is not None else create_agents(right, left, learn)
    env = make_env(right, left, points_to_win, max_steps, render=on_frame is not None)
    results: list[GameResult] = []
    try:
        for index in range(games):
            result = play_game(env, agents, derive_seed(seed, index), on_frame, on_step)
            results.append(result)
            if on_game is not None:
                on_game(index, result)
    finally:
        env.close()
    return MatchResult(right, left, seed, results)
