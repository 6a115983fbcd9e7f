"""A DQN player assembled from TorchRL's parts (Mnih et al. 2015, the paper's deep-RL baseline).

* the Q-network (:mod:`agents.dqn.network`: an MLP on feature vectors, or the Nature-DQN CNN on 4
  stacked 84x84 grey frames) is wrapped as a TorchRL :class:`~torchrl.modules.QValueActor` (greedy
  action = argmax Q);
* exploration is TorchRL's :class:`~torchrl.modules.EGreedyModule`, annealed linearly per env step;
* transitions go to a :class:`~torchrl.data.TensorDictReplayBuffer` on a
  :class:`~torchrl.data.LazyTensorStorage`; minibatches train TorchRL's
  :class:`~torchrl.objectives.DQNLoss` (a delayed target network, optionally double DQN; with double DQN
  its forward runs on plain tensors, :mod:`agents.dqn.loss`: the same numbers, without the TensorDict
  plumbing that was nearly half of an update) and the target follows the online network through
  :class:`~torchrl.objectives.SoftUpdate` (its step, too, on plain tensors: ``TensorSoftUpdate``).

What the network sees is the world's :class:`DQNInput` (Pong: :class:`~agents.tasks.pong.PongInput`,
features or pixels; the pendulum: :class:`~agents.tasks.pendulum.PendulumInput`, its 4-dim observation
over the 5 speed levels); the hyper-parameters are one :class:`~agents.dqn.config.DQNConfig`.

The agent learns inside the arena's own game loops (Pong's match loop and the pendulum league call
:meth:`DQNPlayer.act` and :meth:`DQNPlayer.learn` every step; the trainer's batched loop plays many games
at once through :meth:`DQNPlayer.batch`), so it trains and plays against anything —
the Atari CPU, the tracker, another learner, either side of the two-player arena — with the egocentric
observation every player gets. A TorchRL collector and env wrapper are not used for that reason: the
collector would own the env loop, which here belongs to the arena (two players sharing one emulator
step), and our players see a dict observation whose features come from the paper's stateful perception.

The reward is the world's: in Pong +1 when the opponent misses, -1 when you miss (with
``point_ends_episode`` a point is a terminal state for the TD target), in the pendulum ±1 every step.
"""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import Any, ClassVar, Protocol

import numpy as np
import torch
from tensordict import TensorDict, TensorDictBase
from tensordict.nn import TensorDictSequential
from torch import nn
from torchrl.data import Categorical, LazyTensorStorage, TensorDictReplayBuffer
from torchrl.modules import EGreedyModule, QValueActor
from torchrl.objectives import DQNLoss, SoftUpdate, ValueEstimators

from agents.base import CheckpointError, Task, TaskPlayer, Transition
from agents.dqn.batch import DQNGames
from agents.dqn.checkpoint import describe, read_checkpoint, save_checkpoint
from agents.dqn.config import DQNConfig
from agents.dqn.loss import TensorDQNLoss, TensorSoftUpdate
from agents.dqn.network import default_device, plain_forward, q_network
from agents.tasks.pendulum import PendulumInput
from agents.tasks.pong import PongInput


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


class DQNPlayer(TaskPlayer):
    """Deep Q-network (TorchRL), learning from every step's reward."""

    name: ClassVar[str] = "dqn"
    learns: ClassVar[bool] = True
    tasks: ClassVar[dict[str, type[Task]]] = {"pong": PongInput, "pendulum": PendulumInput}
    # The pendulum has a Markov observation and 1000-step episodes: DQN warms up and anneals within a few
    # episodes of a league (a league's players learn from scratch; the bare name plays the shipped one).
    world_defaults: ClassVar[dict[str, dict[str, Any]]] = {
        "pendulum": {"history": 1, "learning_starts": 1_000, "eps_steps": 20_000}
    }
    training_defaults: ClassVar[dict[str, int]] = {"steps": 500_000, "eval_every": 25_000}

    def __init__(self, task: DQNInput, config: DQNConfig, pretrained: bool = True) -> None:
        """``pretrained``: start from the shipped checkpoint (Pong's features mode, :mod:`agents.shipped`)
        unless one is given with ``dqn@FILE``; a trainer starts from scratch."""
        super().__init__(task)
        self.task: DQNInput = task
        self.settings, self.pretrained = config, pretrained
        self.history = task.stack or config.history
        self.device = default_device()
        self.action_spec = spec = Categorical(task.n_actions, device=self.device)
        self.network = network = q_network(task.mode, task.shape, task.n_actions, config.hidden, self.history)
        self.actor = QValueActor(network.to(self.device), in_keys=["observation"], spec=spec)
        self._forward = plain_forward(network)  # the network's numbers without its modules' call machinery
        exploration = EGreedyModule(spec, config.eps_start, config.eps_end, config.eps_steps, device=self.device)
        self.explore = TensorDictSequential(self.actor, exploration)
        # what EGreedyModule.step takes off ε each env step, computed as it computes it
        self._eps_decrement = (exploration.eps_init - exploration.eps_end) / exploration.annealing_num_steps
        self.loss = DQNLoss(self.actor, loss_function="smooth_l1", delay_value=True, double_dqn=config.double_dqn)
        self.loss.make_value_estimator(ValueEstimators.TD0, gamma=config.gamma)
        self.target_updater = SoftUpdate(self.loss, tau=config.target_tau)
        self.soft_update = TensorSoftUpdate(self.loss, self.target_updater)  # its step, the same numbers
        # the loss's forward without its TensorDict plumbing, the same numbers (agents.dqn.loss); without
        # double DQN the loss's own forward
        self.tensor_loss = TensorDQNLoss(self.loss, network) if config.double_dqn else None
        self._parameters = list(self.actor.parameters())  # shared with the loss's online params
        # foreach: one call per update for all the tensors, the same numbers as the per-tensor loop
        self.optimizer = torch.optim.Adam(self._parameters, lr=config.lr, foreach=True)
        self.buffer = TensorDictReplayBuffer(
            storage=LazyTensorStorage(config.buffer_size, device=self.device), batch_size=config.batch_size
        )
        self.steps = self.updates = 0
        self._last_loss: torch.Tensor | None = None
        self._weights_from: str | None = None
        self._stack: torch.Tensor | None = None  # the last `history` encoded observations
        self._last: tuple[Any, torch.Tensor] | None = None  # (observation, its state) of the last act()
        self._next: tuple[Any, torch.Tensor] | None = None  # (next observation, its state) from learn()

    # -- observations --------------------------------------------------------------------------------

    @property
    def reads_pixels(self) -> bool:
        """Only the Nature CNN of Pong's pixels mode reads them."""
        return self.task.mode == "pixels"

    def _encode(self, observation: Any) -> torch.Tensor:
        """The network's input for a new observation: the stack with the observation pushed on it (at the
        start of a game, the first observation repeated)."""
        item = torch.as_tensor(self.task.encode(observation), device=self.device)
        if self._stack is None:
            return item.expand(self.history, *item.shape).clone()
        return torch.cat([self._stack[1:], item[None]])

    def _state(self, observation: Any) -> torch.Tensor:
        encoded = self._next is not None and self._next[0] is observation  # by learn(), from the last step
        state = self._next[1] if encoded else self._encode(observation)
        self._next = None
        self._stack = state
        return state

    # -- playing -------------------------------------------------------------------------------------

    @property
    def epsilon(self) -> float:
        return float(self.explore[1].eps)

    def reset(self, seed: int | None = None) -> None:
        self._stack = self._last = self._next = None

    def act(self, observation: Any) -> int:
        """Epsilon-greedy while training, greedy otherwise."""
        state = self._state(observation)
        self._last = (observation, state)
        with torch.no_grad():
            step = TensorDict({"observation": state[None]}, batch_size=[1], device=self.device)
            return int((self.explore if self.training else self.actor)(step)["action"][0])

    def batch(self, envs: int) -> DQNGames:
        """This player in ``envs`` games at once: one forward pass acts in all of them (see
        :mod:`agents.dqn.batch`)."""
        return DQNGames(self, envs)

    def choose(self, states: torch.Tensor) -> torch.Tensor:
        """The actions for a batch of network inputs, ε-greedy while training, greedy otherwise: the very
        numbers and random draws of ``explore`` (the actor, then TorchRL's
        :class:`~torchrl.modules.EGreedyModule`) or ``actor``, on plain tensors. On a few rows the
        modules' TensorDict plumbing costs several times the network's forward; the batched games act
        through this (``tests/test_dqn.py`` checks it against the modules)."""
        with torch.no_grad():
            action = torch.argmax(self._forward(states), dim=-1)  # QValueModule's categorical action
            if not self.training:
                return action
            explore = torch.rand(action.shape, device=self.device) < self.explore[1].eps
            return torch.where(explore, self.action_spec.rand(action.shape), action)

    def greedy_actions(self, states: torch.Tensor) -> torch.Tensor:
        """Argmax-Q actions for a batch of network inputs."""
        with torch.no_grad():
            batch = TensorDict({"observation": states.to(self.device)}, batch_size=[len(states)])
            return self.actor(batch)["action"]

    # -- learning ------------------------------------------------------------------------------------

    def learn(self, transition: Transition) -> None:
        """Store the transition; every ``train_every`` steps (after ``learning_starts``) one minibatch
        update of the DQN loss, then a soft target update."""
        if self._last is not None and self._last[0] is transition.observation:
            state = self._last[1]
        else:
            state = self._encode(transition.observation)
        next_state = self._encode(transition.next_observation)
        self._next = (transition.next_observation, next_state)
        terminated = self.task.terminal(transition)
        done = terminated or transition.truncated
        self.buffer.add(
            TensorDict(
                {
                    "observation": state,
                    "action": torch.tensor(transition.action, device=self.device),
                    "next": {
                        "observation": next_state,
                        "reward": torch.tensor([transition.reward], dtype=torch.float32, device=self.device),
                        "terminated": torch.tensor([terminated], device=self.device),
                        "done": torch.tensor([done], device=self.device),
                    },
                },
                batch_size=[],
                device=self.device,
            )
        )
        self.steps += 1
        self.anneal(1)
        warm = self.steps >= self.settings.learning_starts and len(self.buffer) >= self.settings.batch_size
        if warm and self.steps % self.settings.train_every == 0:
            self._update()

    def anneal(self, frames: int) -> None:
        """ε's linear annealing over ``frames`` env steps: ``EGreedyModule.step(frames)``'s numbers bit for
        bit (each frame one float32 step down, floored at ``eps_end``), in two in-place tensor ops a frame
        instead of its five, and none once ε is at the floor, where a step changes nothing."""
        module = self.explore[1]
        eps = module.eps.data
        if eps <= module.eps_end:
            return
        for _ in range(frames):
            eps.sub_(self._eps_decrement)
            torch.maximum(eps, module.eps_end, out=eps)

    def _sample(self) -> TensorDictBase:
        """A minibatch: the rows of the buffer's storage at its sampler's indices, which is what
        ``buffer.sample()`` returns without its locks and bookkeeping (the same random draws and rows,
        ``tests/test_dqn.py``; half of its time)."""
        index, _ = self.buffer.sampler.sample(self.buffer.storage, self.settings.batch_size)
        return self.buffer.storage.get(index)

    def _update(self) -> None:
        batch = self._sample()
        loss = self.loss(batch)["loss"] if self.tensor_loss is None else self.tensor_loss(batch)
        self.optimizer.zero_grad()
        loss.backward()
        nn.utils.clip_grad_norm_(self._parameters, 10.0, foreach=True)
        self.optimizer.step()
        self.soft_update.step()
        self.updates += 1
        self._last_loss = loss.detach()

    @property
    def last_loss(self) -> float:
        """The loss of the last minibatch update (NaN before the first): read when stats are, not after
        every update (on a GPU that would wait for the update to finish)."""
        return float("nan") if self._last_loss is None else float(self._last_loss)

    def stats(self) -> dict[str, float]:
        return {"epsilon": self.epsilon, "loss": self.last_loss, "steps": float(self.steps)}

    # -- checkpoints ---------------------------------------------------------------------------------

    @property
    def network_config(self) -> dict[str, Any]:
        """The network a checkpoint's weights must fit."""
        return {"mode": self.task.mode, "hidden": self.settings.hidden, "history": self.history}

    @property
    def checkpoint_variant(self) -> str:
        """What a shipped checkpoint must fit beyond the name (:mod:`agents.shipped`): the input mode (and
        the task's variant, if any)."""
        return "-".join(part for part in (self.task.mode, super().checkpoint_variant) if part)

    @property
    def config(self) -> dict[str, Any]:
        """What a checkpoint must match to be loaded into this agent: the network and the world."""
        return self.network_config | {"world": self.task.world}

    def save(self, path: str | Path) -> None:
        """A ``.pt`` file: the Q-network's weights, the config they fit and the project version."""
        save_checkpoint(path, self.config, self.actor.state_dict(), self.steps)

    def load(self, path: str | Path) -> None:
        """Load a checkpoint written by :meth:`save`; :class:`CheckpointError` if it is missing, corrupt
        or made for another world, mode or network size."""
        payload = read_checkpoint(path, self.device)
        network = dict(payload["config"])
        world = network.pop("world")
        if world != self.task.world:
            raise CheckpointError(f"{path} holds a dqn trained for {world}, not for {self.task.world}")
        if network != self.network_config:
            raise CheckpointError(
                f"{path} holds a dqn({describe(network)}), not a dqn({describe(self.network_config)})"
            )
        try:
            self.actor.load_state_dict(payload["q_network"])
        except (KeyError, RuntimeError) as error:
            raise CheckpointError(f"{path}: its weights do not fit dqn({describe(self.network_config)})") from error
        with warnings.catch_warnings():  # init_ warns when called again; re-initialising is the point here
            warnings.simplefilter("ignore")
            self.target_updater.init_()  # the target network starts as the loaded one
        self._continue_from(int(payload.get("steps", 0)))
        self._weights_from = str(path)

    def _continue_from(self, steps: int) -> None:
        """Go on learning from ``steps`` env steps (a loaded checkpoint's): ε where that many steps of
        annealing left it (a replay buffer is not saved: updates wait until it holds a minibatch again)."""
        module = self.explore[1]
        annealed = module.eps_init - (module.eps_init - module.eps_end) * steps / module.annealing_num_steps
        module.eps.data.copy_(torch.maximum(module.eps_end, torch.as_tensor(annealed, dtype=module.eps.dtype)))
        self.steps = steps
