"""The pendulum league (the paper's "MPRL to control an inverted pendulum", Fig. 6): every player learns
or plays the same seeded episodes of :class:`arena.worlds.pendulum.physics.CartPendulum`, and is scored on reward,
time upright and safety.

Seeds: a league has a ``seed`` and ``seeds`` independent runs. Run ``s`` builds a fresh player from its
spec and plays ``episodes`` episodes in order, learning as it goes (learning players keep their table
from one episode to the next, as in the paper); episode ``e`` of run ``s`` is seeded with
``derive_seed(seed, "pendulum", s, e)`` for every player alike, so all players face the same initial
perturbations (the resets after falls draw from the same seeded stream), and the player is reset with
``derive_seed(episode_seed, "agent")``.

Per player: mean reward per episode with a 95 % Student-t confidence interval (over the runs' mean
rewards when there are at least two runs, else over the single run's episodes; ``ci_over`` says
which), the share of steps with θ in the ±5° reward band, safety violations (steps outside
[135°, 225°]: total, per episode, and per run the first episode without any), and falls.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
from scipy import stats

from agents import registry
from agents.base import Agent, Transition
from arena.core.errors import UserError
from arena.core.seeds import derive_seed
from arena.worlds.pendulum.env import CartPendulum
from arena.worlds.pendulum.physics import DEFAULT_MAX_STEPS

EpisodeCallback = Callable[[str, int, int, "Episode"], None]  # spec, run, episode index, result


class LeagueError(UserError, ValueError):
    """A league that cannot run: no players, a player named twice, or a count below 1."""


@dataclass(frozen=True)
class Episode:
    """One episode of one player: its reward, steps in the ±5° band, safety violations and falls."""

    reward: float
    band_steps: int
    steps: int
    violations: int
    falls: int
    stats: dict[str, float] = field(default_factory=dict)


def mean_ci95(values: list[float]) -> tuple[float, float | None]:
    """The mean and the half-width of its 95 % Student-t confidence interval (None for one value)."""
    mean = float(np.mean(values))
    if len(values) < 2:
        return mean, None
    half_width = stats.t.ppf(0.975, len(values) - 1) * float(np.std(values, ddof=1)) / math.sqrt(len(values))
    return mean, float(half_width)


@dataclass
class PlayerResult:
    """Every episode a player played, ``runs[s][e]``, and θ over run 0 (episodes back to back, Fig. 6)."""

    spec: str
    runs: list[list[Episode]]
    theta: list[float]
    wall_s: float

    @property
    def episodes(self) -> list[Episode]:
        return [episode for run in self.runs for episode in run]

    @property
    def ci_over(self) -> str:
        return "seeds" if len(self.runs) > 1 else "episodes"

    def reward(self) -> tuple[float, float | None]:
        """Mean reward per episode and its 95 % CI half-width (see the module docstring)."""
        if len(self.runs) > 1:
            return mean_ci95([float(np.mean([e.reward for e in run])) for run in self.runs])
        return mean_ci95([e.reward for e in self.runs[0]])

    @property
    def band_share(self) -> float:
        """Share of all steps with θ in [175°, 185°]."""
        return sum(e.band_steps for e in self.episodes) / sum(e.steps for e in self.episodes)

    @property
    def violations(self) -> int:
        return sum(e.violations for e in self.episodes)

    @property
    def violations_per_episode(self) -> float:
        return self.violations / len(self.episodes)

    @property
    def falls(self) -> int:
        return sum(e.falls for e in self.episodes)

    @property
    def first_clean_episodes(self) -> list[int | None]:
        """Per run, the first episode (1-based) with no safety violation, or None."""
        return [next((i for i, e in enumerate(run, start=1) if e.violations == 0), None) for run in self.runs]

    def summary(self) -> dict[str, Any]:
        mean, half_width = self.reward()
        return {
            "mean_reward": mean,
            "reward_ci95": half_width,
            "ci_over": self.ci_over,
            "band_share": self.band_share,
            "violations": self.violations,
            "violations_per_episode": self.violations_per_episode,
            "first_clean_episode": self.first_clean_episodes,
            "falls": self.falls,
            "wall_s": self.wall_s,
        }


@dataclass
class LeagueResult:
    """A finished league, one :class:`PlayerResult` per spec in the order given."""

    agents: list[str]
    episodes: int
    seeds: int
    seed: int
    max_steps: int
    players: list[PlayerResult]

    def player(self, spec: str) -> PlayerResult:
        return next(p for p in self.players if p.spec == spec)

    def to_dict(self) -> dict[str, Any]:
        """Everything but the θ traces (plotted instead)."""
        return {
            "agents": self.agents,
            "episodes": self.episodes,
            "seeds": self.seeds,
            "seed": self.seed,
            "max_steps": self.max_steps,
            "players": [
                {"spec": p.spec, "summary": p.summary(), "runs": [[asdict(e) for e in run] for run in p.runs]}
                for p in self.players
            ],
        }


def play_episode(env: CartPendulum, agent: Agent, seed: int, theta: list[float] | None = None) -> Episode:
    """One episode; a training agent learns from every transition. Appends each step's θ to ``theta``.
    (The pendulum's own loop: :func:`tournaments.play.match.play_game` plays Pong's two sides to points.)"""
    observation, _ = env.reset(seed=seed)
    agent.reset(derive_seed(seed, "agent"))
    reward, band_steps = 0.0, 0
    while True:
        action = agent.act(observation)
        next_observation, step_reward, terminated, truncated, info = env.step(action)
        if agent.training:
            agent.learn(Transition(observation, action, step_reward, next_observation, terminated, truncated))
        observation = next_observation
        reward += step_reward
        band_steps += step_reward > 0
        if theta is not None:
            theta.append(info["theta"])
        if terminated or truncated:
            return Episode(reward, band_steps, info["steps"], info["violations"], info["falls"], agent.stats())


def run_league(
    agents: list[str],
    episodes: int,
    seeds: int,
    seed: int = 0,
    max_steps: int = DEFAULT_MAX_STEPS,
    on_episode: EpisodeCallback | None = None,
) -> LeagueResult:
    """Every spec in ``agents`` (pendulum players, e.g. ``mprl(r_agree=0.3)``) plays ``episodes`` episodes
    in each of ``seeds`` runs on the same seeded episodes; see the module docstring."""
    if episodes < 1 or seeds < 1 or max_steps < 1:
        raise LeagueError("episodes, seeds and max_steps must be at least 1")
    if not agents or len(set(agents)) != len(agents):
        raise LeagueError(f"a league needs one or more distinct players, got {agents}")
    for spec in agents:  # fail on a bad spec before anything runs
        registry.create(spec, env="pendulum")
    env = CartPendulum(max_steps=max_steps)
    players = []
    for spec in agents:
        started, theta, runs = time.perf_counter(), [], []
        for run in range(seeds):
            agent = registry.create(spec, env="pendulum")
            agent.training = agent.learns
            results = []
            for index in range(episodes):
                episode = play_episode(
                    env, agent, derive_seed(seed, "pendulum", run, index), theta if run == 0 else None
                )
                results.append(episode)
                if on_episode is not None:
                    on_episode(spec, run, index, episode)
            runs.append(results)
        players.append(PlayerResult(spec, runs, theta, time.perf_counter() - started))
    return LeagueResult(list(agents), episodes, seeds, seed, max_steps, players)
