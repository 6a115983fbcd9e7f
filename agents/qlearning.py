"""Tabular Q-learning (the paper's Q-L, eq. 2) as a player, generic over a :class:`TabularTask`.

Which transitions learn: every transition that carries a reward. In Pong the reward is the game's
(+1 when the opponent misses, −1 when you miss) and is non-zero only on the step where a point is
scored, so exactly that step's state-action pair Q(s_k, a_k) is updated, bootstrapping from the
state after the point; all other Pong steps leave Q-L's table unchanged (the paper: "the state-action
pair was updated whenever a point was scored"). In the pendulum every step is rewarded (±1), so every
step learns. An episode's last transition does not bootstrap.

The table persists across games (the paper's agents learn over 50 episodes); ``save``/``load`` use the
:mod:`agents.qtable` file format with the agent's name in the header.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, ClassVar, Protocol

import numpy as np

from agents.base import Agent, CheckpointError, Transition
from agents.qtable import QTable, State


class TabularTask(Protocol):
    """How a tabular learner sees a task: its actions 0..n_actions−1 and a discrete state per observation."""

    n_actions: int
    state_dim: int  # length of the state tuples

    def state(self, observation: Any) -> State:
        """The discrete Q-L state s_k of an observation."""
        ...


class QLearningAgent(Agent):
    """Greedy tabular Q-learning (ε optional), Q initialised to 0, ties broken with a seeded rng."""

    learns: ClassVar[bool] = True

    def __init__(
        self,
        task: TabularTask,
        alpha: float = 0.7,
        gamma: float = 0.7,
        epsilon: float = 0.0,
        tie_action: int | None = None,
    ) -> None:
        super().__init__()
        if not 0 <= epsilon <= 1:
            raise ValueError("epsilon must be in [0, 1]")
        self.task, self.epsilon = task, epsilon
        self.q = QTable(task.n_actions, alpha, gamma, tie_action)
        self.rng = np.random.default_rng()
        self._last: tuple[State, int] | None = None  # (s_k, applied action) of the latest act()

    def reset(self, seed: int | None = None) -> None:
        self.rng = np.random.default_rng(seed)
        self._last = None

    def act(self, observation: Any) -> int:
        state = self.task.state(observation)
        action = self.q.greedy(state, self.rng, self.epsilon if self.training else 0.0)
        self._last = (state, action)
        return action

    def remember(self, state: State, action: int) -> None:
        """Record the action actually applied in ``state`` (subclasses that override :meth:`act`)."""
        self._last = (state, action)

    def learn(self, transition: Transition) -> None:
        """Eq. 2 on a rewarded transition (see the module docstring for which ones)."""
        if transition.reward == 0 or self._last is None:
            return
        state, action = self._last
        next_state = None if transition.terminated else self.task.state(transition.next_observation)
        self.q.update(state, action, transition.reward, next_state)

    def stats(self) -> dict[str, float]:
        return {"q_states": float(len(self.q)), "q_table_mb": self.q.nbytes / 2**20}

    def save(self, path: str | Path) -> None:
        self.q.save(path, agent=self.name)

    def load(self, path: str | Path) -> None:
        table, header = QTable.load(path, agent=self.name, n_actions=self.task.n_actions)
        if len(table) and header["state_dim"] != self.task.state_dim:
            raise CheckpointError(
                f"{path} holds {header['state_dim']}-dimensional states, expected {self.task.state_dim}"
            )
        # the spec's parameters win over the file's
        table.alpha, table.gamma, table.tie_action = self.q.alpha, self.q.gamma, self.q.tie_action
        self.q = table
