"""Tabular Q-learning (the paper's Q-L, eq. 2) as a player, generic over a :class:`TabularTask`.

Which transitions learn: every transition that carries a reward. In Pong the reward is the game's
(+1 when the opponent misses, −1 when you miss) and is non-zero only on the step where a point is
scored, so exactly that step's state-action pair Q(s_k, a_k) is updated, bootstrapping from the
state after the point; all other Pong steps leave Q-L's table unchanged (the paper: "the state-action
pair was updated whenever a point was scored"). In the pendulum every step is rewarded (±1), so every
step learns. An episode's last transition does not bootstrap.

Ties of the greedy policy (every state Q-L has never been rewarded in: Q = 0 for every action) go to
the task's "stay" action with ``ties="stay"``, as an argmax over a zero-initialised table whose first
action is "stay" does, and are broken with the seeded rng with ``ties="random"``. Pong defaults to
``stay``: for MPRL the choice matters a lot, because with ``stay`` the paddle rests where MPC handed
over, up to H_y from the intercept, and those off-centre hits return fast, steep balls the Atari CPU
misses (≈ +20 per game from the first episode); random ties jitter the paddle across the hit zone and
lose most points (docs/results.md). The pendulum defaults to random ties.

The table persists across games (the paper's agents learn over 50 episodes); ``save``/``load`` use the
:mod:`agents.qlearning.table` file format with the agent's name in the header.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any, ClassVar, Protocol

import numpy as np

from agents.base import CheckpointError, Task, TaskPlayer, Transition
from agents.parameters import OneOf, Range
from agents.qlearning.table import QTable, State
from agents.tasks.pendulum import PendulumState
from agents.tasks.pong import PongState


class TabularTask(Protocol):
    """How a tabular learner sees a task: its actions 0..n_actions−1, a discrete state per observation and
    the action that keeps things as they are (``ties="stay"``)."""

    n_actions: int
    state_dim: int  # length of the state tuples
    stay: int

    def state(self, observation: Any) -> State:
        """The discrete Q-L state s_k of an observation."""
        ...

    def reset(self) -> None: ...

    def stats(self) -> dict[str, float]: ...


class QLearningPlayer(TaskPlayer):
    """Q-learning alone (eq. 2, α = γ = 0.7, greedy), Q initialised to 0."""

    name: ClassVar[str] = "ql"
    learns: ClassVar[bool] = True
    tasks: ClassVar[dict[str, type[Task]]] = {"pong": PongState, "pendulum": PendulumState}
    reads_pixels = False  # its state is made of the features (MPRL's too), in every world
    world_defaults: ClassVar[dict[str, dict[str, Any]]] = {
        "pong": {"ties": "stay", "pretrained": True},
        "pendulum": {"pretrained": True},
    }

    def __init__(
        self,
        task: TabularTask,
        alpha: Annotated[float, Range(0, 1)] = 0.7,
        gamma: Annotated[float, Range(0, 1)] = 0.7,
        epsilon: Annotated[float, Range(0, 1)] = 0.0,
        ties: Annotated[str, OneOf("stay", "random")] = "random",
        pretrained: bool = False,
    ) -> None:
        """``alpha``, ``gamma``: eq. 2's learning rate and discount; ``epsilon``: the share of random
        actions while learning (a frozen player is greedy); ``ties``: see the module docstring;
        ``pretrained``: start from the world's shipped table (:mod:`agents.shipped`) unless the spec names
        a checkpoint (``@FILE``; ``@fresh``: an empty table)."""
        super().__init__(task)
        self.task: TabularTask = task
        self.pretrained = pretrained
        self.epsilon = epsilon
        self.q = QTable(task.n_actions, alpha, gamma, task.stay if ties == "stay" else None, self.name)
        self.rng = np.random.default_rng()
        self._last: tuple[State, int] | None = None  # (s_k, applied action) of the latest act()

    def reset(self, seed: int | None = None) -> None:
        self.rng = np.random.default_rng(seed)
        self._last = None
        self.task.reset()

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

    def table_stats(self) -> dict[str, float]:
        """The table's size: states visited and memory."""
        return {"q_states": float(len(self.q)), "q_table_mb": self.q.nbytes / 2**20}

    def stats(self) -> dict[str, float]:
        return self.table_stats() | self.task.stats()

    def save(self, path: str | Path) -> None:
        self.q.save(path, self.flagged_states(), agent=self.name)

    def flagged_states(self) -> set[State]:
        """States a subclass keeps a set of beside its table, saved with it (none here)."""
        return set()

    def restore_flagged(self, states: set[State]) -> None:
        """Take back the :meth:`flagged_states` of a loaded checkpoint (nothing to take here)."""

    def load(self, path: str | Path) -> None:
        table, header, flagged = QTable.load(path, agent=self.name, n_actions=self.task.n_actions)
        self.restore_flagged(flagged)
        if len(table) and header["state_dim"] != self.task.state_dim:
            raise CheckpointError(
                f"{path} holds {header['state_dim']}-dimensional states, expected {self.task.state_dim}"
            )
        # the spec's parameters win over the file's
        table.alpha, table.gamma, table.tie_action, table.owner = (
            self.q.alpha,
            self.q.gamma,
            self.q.tie_action,
            self.q.owner,
        )
        self.q = table
