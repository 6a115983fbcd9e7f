"""A pendulum league's results: per player every episode of every run, and what the league table shows.

Per player: mean reward per episode with a 95 % Student-t confidence interval (over the runs' mean rewards
when there are at least two runs, else over the single run's episodes; ``ci_over`` says which), the share
of steps with θ in the ±5° reward band, safety violations (steps outside [135°, 225°]: total, per episode,
and per run the first episode without any), and falls.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from tournaments.results.configs import LeagueConfig
from tournaments.results.records import Episode
from tournaments.results.statistics import mean_ci95


@dataclass
class PlayerResult:
    """Every episode a player played, ``runs[s][e]``, θ over run 0 (episodes back to back, Fig. 6) and the
    wall time of all its episodes."""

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

    config: LeagueConfig
    players: list[PlayerResult]

    @property
    def agents(self) -> tuple[str, ...]:
        return self.config.agents

    @property
    def episodes(self) -> int:
        return self.config.episodes

    @property
    def seeds(self) -> int:
        return self.config.seeds

    @property
    def seed(self) -> int:
        return self.config.seed

    @property
    def max_steps(self) -> int:
        return self.config.max_steps

    def player(self, spec: str) -> PlayerResult:
        return next(p for p in self.players if p.spec == spec)

    def to_dict(self) -> dict[str, Any]:
        """Everything but the θ traces (plotted instead)."""
        return self.config.to_dict() | {
            "players": [
                {"spec": p.spec, "summary": p.summary(), "runs": [[asdict(e) for e in run] for run in p.runs]}
                for p in self.players
            ]
        }
