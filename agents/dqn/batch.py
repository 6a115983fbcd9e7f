"""DQN acting in several games at once: one forward pass for the actions of all of them, one replay-buffer
``extend`` for their transitions, then the minibatch updates those env steps are due.

Acting on the games in a batch pays the per-call cost of acting and storing (building tensors and
TensorDicts, the network's call) once per batch instead of once per game. What each game sees is unchanged:
every game has its own frame stack (the last ``history`` encoded observations, the first one repeated at
its start), and the learner (:class:`~agents.dqn.learner.DQNLearner`) counts env steps summed over the
games. :class:`~agents.dqn.player.DQNPlayer` plays one game as one slot of it.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import torch

from agents.base import Transition
from agents.dqn.learner import DQNLearner


class DQNGames:
    """A :class:`~agents.dqn.learner.DQNLearner` in ``envs`` games at once (game slots 0..envs-1): it
    shares the learner's networks, exploration, replay buffer and step count; only the frame stacks are its
    own, so a batch of greedy evaluation games can run while a batch of training games is paused."""

    def __init__(self, learner: DQNLearner, envs: int) -> None:
        self.learner = learner
        self._stacks: torch.Tensor | None = None  # (envs, history, *shape): each game's network input
        self._fresh = [True] * envs  # a game that has not seen an observation yet
        self._current: list[Any] = [None] * envs  # the observation each game's stack ends with

    @property
    def training(self) -> bool:
        return self.learner.training

    def reset(self, env: int, seed: int | None = None) -> None:
        """A new game starts in slot ``env`` (the learner's random draws are torch's, so no seed)."""
        self._fresh[env], self._current[env] = True, None

    def stats(self, env: int) -> dict[str, float]:
        return self.learner.stats()

    def act(self, envs: Sequence[int], observations: Sequence[Any]) -> list[int]:
        """The actions of games ``envs`` on their observations: ε-greedy while training, greedy otherwise."""
        new = [i for i, (env, observation) in enumerate(zip(envs, observations, strict=True))
               if self._current[env] is not observation]  # fmt: skip
        if new:
            self._push([envs[i] for i in new], [observations[i] for i in new])
        assert self._stacks is not None
        return self.learner.choose(self._stacks[torch.as_tensor(envs)]).tolist()

    def learn(self, envs: Sequence[int], transitions: Sequence[Transition]) -> None:
        """Hand the learner the transitions of games ``envs`` (each from the observation the game last acted
        on), to store and learn from."""
        assert self._stacks is not None
        states = self._stacks[torch.as_tensor(envs)]
        next_states = self._push(envs, [transition.next_observation for transition in transitions])
        terminated = [self.learner.task.terminal(transition) for transition in transitions]
        self.learner.record(
            states,
            [transition.action for transition in transitions],
            next_states,
            [transition.reward for transition in transitions],
            terminated,
            [end or transition.truncated for end, transition in zip(terminated, transitions, strict=True)],
        )

    def _push(self, envs: Sequence[int], observations: Sequence[Any]) -> torch.Tensor:
        """Push each observation on its game's stack (a fresh game's stack is the observation repeated);
        the new stacks, in the order of ``envs``."""
        learner = self.learner
        items = torch.as_tensor(np.stack([learner.task.encode(o) for o in observations]), device=learner.device)
        if self._stacks is None:
            shape = (len(self._fresh), learner.history, *items.shape[1:])
            self._stacks = torch.zeros(shape, dtype=items.dtype, device=learner.device)
        index = torch.as_tensor(envs)
        stacks = torch.cat([self._stacks[index, 1:], items[:, None]], dim=1)
        fresh = torch.as_tensor([self._fresh[env] for env in envs])
        if fresh.any():
            stacks[fresh] = items[fresh, None].expand(-1, learner.history, *items.shape[1:])
        self._stacks[index] = stacks
        for env, observation in zip(envs, observations, strict=True):
            self._fresh[env], self._current[env] = False, observation
        return stacks
