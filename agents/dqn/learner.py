"""DQN's learner (Mnih et al. 2015, with double DQN and a soft target update): the Q-network and its
target network, ε-greedy exploration, the replay buffer, the minibatch update and the checkpoint file.

One game (:class:`~agents.dqn.player.DQNPlayer`) and many games at once
(:class:`~agents.dqn.batch.DQNGames`) act and learn through it: they keep each game's frame stack and
hand it the network inputs to act on and the transitions to store. It counts env steps summed over the
games, so ε anneals and updates fall due (one minibatch of ``batch_size`` every ``train_every`` env steps,
once the replay buffer holds ``learning_starts`` transitions) as if the same steps had come one after
another. The replay buffer is not saved with a checkpoint: a run started from one, or resumed, refills it
to ``learning_starts`` before it updates, as a run from scratch does.

ε's schedule belongs to a training run: it anneals from ``eps_start`` over the env steps taken since
``schedule_from``, the step count the run started at. A learner started from a checkpoint
(:meth:`DQNLearner.start_from`: ``dqn(eps_start=0.3)@FILE``) starts a schedule at that file's steps; one
restored from a checkpoint (:meth:`DQNLearner.load`: a stopped run resumed) goes on with the file's.

The network and the replay buffer are TorchRL's (:mod:`agents.dqn.network`,
:class:`~torchrl.data.TensorDictReplayBuffer` on a :class:`~torchrl.data.LazyTensorStorage`); acting,
annealing, the loss and the target's update are plain tensor operations with the numbers and random
draws of TorchRL's :class:`~torchrl.modules.QValueActor`, :class:`~torchrl.modules.EGreedyModule`,
:class:`~torchrl.objectives.DQNLoss` and :class:`~torchrl.objectives.SoftUpdate` (:mod:`agents.dqn.loss`
says why, ``tests/test_dqn.py`` pins them to those modules).
"""

from __future__ import annotations

import copy
from collections.abc import Sequence
from pathlib import Path
from typing import Any, Protocol

import numpy as np
import torch
from tensordict import TensorDict, TensorDictBase
from torch import nn
from torchrl.data import Categorical, LazyTensorStorage, TensorDictReplayBuffer

from agents.base import CheckpointError, DivergenceError, Transition
from agents.dqn.checkpoint import describe, read_checkpoint, save_checkpoint
from agents.dqn.config import DQNConfig
from agents.dqn.loss import soft_update, td_loss
from agents.dqn.network import default_device, plain_forward, q_network


class DQNInput(Protocol):
    """A world as DQN's network sees it."""

    world: str
    mode: str  # "features" (an MLP) or "pixels" (the Nature CNN)
    n_actions: int
    shape: tuple[int, ...]  # of one encoded observation
    stack: int | None  # observations the network always stacks (pixels: 4), None: the config's history

    def encode(self, observation: Any) -> np.ndarray:
        """One observation as the network's input."""
        ...

    def terminal(self, transition: Transition) -> bool:
        """Whether the TD target stops at this transition."""
        ...


class DQNLearner:
    """The networks, exploration, replay buffer and update of a DQN on ``task``'s input, configured by
    ``config``; ``training`` switches acting between ε-greedy and greedy."""

    def __init__(self, task: DQNInput, config: DQNConfig) -> None:
        self.task, self.settings = task, config
        self.history = task.stack or config.history
        self.device = default_device()
        self.training = False
        self.action_spec = Categorical(task.n_actions, device=self.device)
        network = q_network(task.mode, task.shape, task.n_actions, config.hidden, self.history)
        self.network = network.to(self.device)
        self.target = copy.deepcopy(self.network).requires_grad_(False)
        # both forwards as plain tensor ops on their parameters, which updates and loads change in place
        self._online, self._target = plain_forward(self.network), plain_forward(self.target)
        self._parameters = list(self.network.parameters())
        self._online_data = [parameter.data for parameter in self._parameters]
        self._target_data = [parameter.data for parameter in self.target.parameters()]
        # foreach: one call per update for all the tensors, the same numbers as the per-tensor loop
        self.optimizer = torch.optim.Adam(self._parameters, lr=config.lr, foreach=True)
        self.buffer = TensorDictReplayBuffer(
            storage=LazyTensorStorage(config.buffer_size, device=self.device), batch_size=config.batch_size
        )
        # ε and its bounds as EGreedyModule holds them, and what its step takes off ε, computed as it does
        self._eps_start = torch.as_tensor(config.eps_start, device=self.device)
        self._eps_end = torch.as_tensor(config.eps_end, device=self.device)
        self.eps = torch.as_tensor(config.eps_start, dtype=torch.float32, device=self.device)
        self._eps_decrement = (self._eps_start - self._eps_end) / config.eps_steps
        self.steps = self.updates = self.schedule_from = 0
        self._last_loss: torch.Tensor | None = None

    # -- acting --------------------------------------------------------------------------------------

    @property
    def epsilon(self) -> float:
        return float(self.eps)

    def greedy_actions(self, states: torch.Tensor) -> torch.Tensor:
        """Argmax-Q actions for a batch of network inputs (QValueActor's categorical actions)."""
        with torch.no_grad():
            return torch.argmax(self._online(states.to(self.device)), dim=-1)

    def choose(self, states: torch.Tensor) -> torch.Tensor:
        """The actions for a batch of network inputs: ε-greedy while training (EGreedyModule's random
        draws: one uniform per row, then a random action for every row), greedy otherwise."""
        action = self.greedy_actions(states)
        if not self.training:
            return action
        explore = torch.rand(action.shape, device=self.device) < self.eps
        return torch.where(explore, self.action_spec.rand(action.shape), action)

    def anneal(self, frames: int) -> None:
        """ε's linear annealing over ``frames`` env steps: EGreedyModule's ``step(frames)`` (each frame
        one float32 step down, floored at ``eps_end``), in two in-place tensor ops a frame, and none once
        ε is at the floor, where a step changes nothing."""
        if self.eps <= self._eps_end:
            return
        for _ in range(frames):
            self.eps.sub_(self._eps_decrement)
            torch.maximum(self.eps, self._eps_end, out=self.eps)

    # -- learning ------------------------------------------------------------------------------------

    def record(
        self,
        states: torch.Tensor,
        actions: Sequence[int],
        next_states: torch.Tensor,
        rewards: Sequence[float],
        terminated: Sequence[bool],
        done: Sequence[bool],
    ) -> None:
        """Store one transition per row in one ``extend``, count their env steps (annealing ε over them),
        then run the minibatch updates those steps are due: every ``train_every``-th, once the buffer held
        ``learning_starts`` transitions (and a minibatch) at it."""
        device, settings = self.device, self.settings
        held = len(self.buffer)
        self.buffer.extend(
            TensorDict(
                {
                    "observation": states,
                    "action": torch.tensor(actions, device=device),
                    "next": {
                        "observation": next_states,
                        "reward": torch.tensor(rewards, dtype=torch.float32, device=device)[:, None],
                        "terminated": torch.tensor(terminated, device=device)[:, None],
                        "done": torch.tensor(done, device=device)[:, None],
                    },
                },
                batch_size=[len(actions)],
                device=device,
            )
        )
        first = self.steps + 1
        self.steps += len(actions)
        self.anneal(len(actions))
        warm = max(settings.learning_starts, settings.batch_size)  # transitions held before the first update
        for step in range(first, self.steps + 1):
            held_then = min(held + step - first + 1, settings.buffer_size)
            if step % settings.train_every == 0 and held_then >= warm:
                self.update()

    def sample(self) -> TensorDictBase:
        """A minibatch: the rows of the buffer's storage at its sampler's indices, which is what
        ``buffer.sample()`` returns (the same random draws and rows) without its locks and bookkeeping."""
        index, _ = self.buffer.sampler.sample(self.buffer.storage, self.settings.batch_size)
        return self.buffer.storage.get(index)

    def loss(self, batch: TensorDictBase) -> torch.Tensor:
        """The TD loss of a minibatch (:func:`~agents.dqn.loss.td_loss`), with its graph to the network."""
        return td_loss(self._online, self._target, batch, self.settings.gamma, self.settings.double_dqn)

    def update(self) -> None:
        """One minibatch update: the loss of a sample, an Adam step on its gradients clipped to norm 10,
        then the target's soft update. Gradients that are NaN or infinite raise
        :class:`~agents.base.DivergenceError` naming the update and the weights they are of, before the
        step writes them into the network (an Adam step on finite gradients moves a weight by about ``lr``
        at most, so the weights stay finite)."""
        loss = self.loss(self.sample())
        self.optimizer.zero_grad()
        loss.backward()
        norm = nn.utils.clip_grad_norm_(self._parameters, 10.0, foreach=True)
        if not bool(torch.isfinite(norm)):
            self._refuse_gradients(float(loss.detach()))
        self.optimizer.step()
        soft_update(self._target_data, self._online_data, self.settings.target_tau)
        self.updates += 1
        self._last_loss = loss.detach()

    def _refuse_gradients(self, loss: float) -> None:
        """:class:`~agents.base.DivergenceError` for the update whose gradients are not all finite."""
        named = self.network.named_parameters()
        broken = [name for name, parameter in named if not bool(torch.isfinite(parameter.grad).all())]
        where = ", ".join(broken) if broken else "the whole network (their norm overflows)"
        raise DivergenceError(
            f"dqn: update {self.updates + 1} (env step {self.steps}) has NaN or infinite gradients of {where} "
            f"(loss {loss:g}); learned values must stay finite"
        )

    def stats(self) -> dict[str, float]:
        """Epsilon, the steps so far and the loss of the last minibatch update (none before the first): read
        when stats are, not after every update (on a GPU that would wait for the update to finish)."""
        loss = {} if self._last_loss is None else {"loss": float(self._last_loss)}
        return {"epsilon": self.epsilon, **loss, "steps": float(self.steps)}

    # -- checkpoints ---------------------------------------------------------------------------------

    @property
    def network_config(self) -> dict[str, Any]:
        """The network a checkpoint's weights must fit."""
        return {"mode": self.task.mode, "hidden": self.settings.hidden, "history": self.history}

    @property
    def config(self) -> dict[str, Any]:
        """What a checkpoint must match to be loaded into this learner: the network and the world."""
        return self.network_config | {"world": self.task.world}

    def save(self, path: str | Path) -> None:
        """A checkpoint file (:mod:`agents.dqn.checkpoint`) of the Q-network's weights and the step count."""
        save_checkpoint(path, self.config, self.network.state_dict(), self.steps, self.schedule_from)

    def load(self, path: str | Path) -> None:
        """Load a checkpoint written by :meth:`save` into both networks and go on from its step count;
        :class:`CheckpointError` if it is missing, corrupt or made for another world, mode or network
        size."""
        payload = read_checkpoint(path)
        network = dict(payload["config"])
        world = network.pop("world")
        if world != self.task.world:
            raise CheckpointError(f"{path} holds a dqn trained for {world}, not for {self.task.world}")
        if network != self.network_config:
            raise CheckpointError(
                f"{path} holds a dqn({describe(network)}), not a dqn({describe(self.network_config)})"
            )
        try:
            self.network.load_state_dict(payload["q_network"])
        except (KeyError, RuntimeError) as error:
            raise CheckpointError(f"{path}: its weights do not fit dqn({describe(self.network_config)})") from error
        torch._foreach_copy_(self._target_data, self._online_data)  # the target starts as the loaded network
        self._continue_from(payload["steps"], payload["schedule_from"])

    def start_from(self, path: str | Path) -> None:
        """Load a checkpoint as :meth:`load` does, as the start of a training run: ε's schedule starts at
        ``eps_start`` from its step count."""
        self.load(path)
        self._continue_from(self.steps, self.steps)

    def _continue_from(self, steps: int, schedule_from: int) -> None:
        """Go on learning from ``steps`` env steps (a replay buffer is not saved: updates wait until it
        holds ``learning_starts`` transitions again), ε where annealing since ``schedule_from`` left it."""
        fraction = (steps - schedule_from) / self.settings.eps_steps
        annealed = self._eps_start - (self._eps_start - self._eps_end) * fraction
        self.eps.copy_(torch.maximum(self._eps_end, torch.as_tensor(annealed, dtype=self.eps.dtype)))
        self.steps, self.schedule_from = steps, schedule_from
