"""DQN acting in several games at once: one forward pass for the actions of all of them, one replay-buffer
``extend`` for their transitions, then the minibatch updates those env steps are due.

Per step of one game the single-game path (:meth:`~agents.dqn.player.DQNPlayer.act` and
:meth:`~agents.dqn.player.DQNPlayer.learn`) spends more time building one-row TensorDicts and running the
TorchRL modules' Python on them than the network spends on its numbers; acting on the games in a batch
pays that once per batch. What each game sees is unchanged: every game has its own frame stack (the last
``history`` encoded observations, the first one repeated at its start), and the learner counts env steps
summed over the games, so ε anneals and updates fall due (one of ``batch_size`` every ``train_every`` env
steps, after ``learning_starts``) as if the same steps had come one after another.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
import torch
from tensordict import TensorDict

from agents.base import Transition

if TYPE_CHECKING:
    from agents.dqn.player import DQNPlayer


class DQNGames:
    """A :class:`~agents.dqn.player.DQNPlayer` in ``envs`` games at once (game slots 0..envs-1): it shares
    the player's networks, exploration, replay buffer and step count; only the frame stacks are its own,
    so a batch of greedy evaluation games can run while a batch of training games is paused."""

    def __init__(self, player: DQNPlayer, envs: int) -> None:
        self.player = player
        self._stacks: torch.Tensor | None = None  # (envs, history, *shape): each game's network input
        self._fresh = [True] * envs  # a game that has not seen an observation yet
        self._current: list[Any] = [None] * envs  # the observation each game's stack ends with

    @property
    def training(self) -> bool:
        return self.player.training

    def reset(self, env: int, seed: int | None = None) -> None:
        """A new game starts in slot ``env`` (the player's own reset takes no seed either)."""
        self._fresh[env], self._current[env] = True, None

    def stats(self, env: int) -> dict[str, float]:
        return self.player.stats()

    def act(self, envs: Sequence[int], observations: Sequence[Any]) -> list[int]:
        """The actions of games ``envs`` on their observations: ε-greedy while training, greedy otherwise."""
        player = self.player
        new = [i for i, (env, observation) in enumerate(zip(envs, observations, strict=True))
               if self._current[env] is not observation]  # fmt: skip
        if new:
            self._push([envs[i] for i in new], [observations[i] for i in new])
        assert self._stacks is not None
        return player.choose(self._stacks[torch.as_tensor(envs)]).tolist()

    def learn(self, envs: Sequence[int], transitions: Sequence[Transition]) -> None:
        """Store the transitions of games ``envs`` (each from the observation the game last acted on) in
        one ``extend``, then run the minibatch updates their env steps are due."""
        player, settings, device = self.player, self.player.settings, self.player.device
        assert self._stacks is not None
        index = torch.as_tensor(envs)
        states = self._stacks[index]
        next_states = self._push(envs, [transition.next_observation for transition in transitions])
        terminated = [player.task.terminal(transition) for transition in transitions]
        done = [end or transition.truncated for end, transition in zip(terminated, transitions, strict=True)]
        rewards = [transition.reward for transition in transitions]
        player.buffer.extend(
            TensorDict(
                {
                    "observation": states,
                    "action": torch.tensor([transition.action for transition in transitions], device=device),
                    "next": {
                        "observation": next_states,
                        "reward": torch.tensor(rewards, dtype=torch.float32, device=device)[:, None],
                        "terminated": torch.tensor(terminated, device=device)[:, None],
                        "done": torch.tensor(done, device=device)[:, None],
                    },
                },
                batch_size=[len(envs)],
                device=device,
            )
        )
        first = player.steps + 1
        player.steps += len(envs)
        player.anneal(len(envs))
        if len(player.buffer) >= settings.batch_size:
            for step in range(max(first, settings.learning_starts), player.steps + 1):
                if step % settings.train_every == 0:
                    player._update()

    def _push(self, envs: Sequence[int], observations: Sequence[Any]) -> torch.Tensor:
        """Push each observation on its game's stack (a fresh game's stack is the observation repeated);
        the new stacks, in the order of ``envs``."""
        player = self.player
        items = torch.as_tensor(np.stack([player.task.encode(o) for o in observations]), device=player.device)
        if self._stacks is None:
            shape = (len(self._fresh), player.history, *items.shape[1:])
            self._stacks = torch.zeros(shape, dtype=items.dtype, device=player.device)
        index = torch.as_tensor(envs)
        stacks = torch.cat([self._stacks[index, 1:], items[:, None]], dim=1)
        fresh = torch.as_tensor([self._fresh[env] for env in envs])
        if fresh.any():
            stacks[fresh] = items[fresh, None].expand(-1, player.history, *items.shape[1:])
        self._stacks[index] = stacks
        for env, observation in zip(envs, observations, strict=True):
            self._fresh[env], self._current[env] = False, observation
        return stacks
