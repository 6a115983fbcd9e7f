"""A DQN player for Pong, assembled from TorchRL's parts (Mnih et al. 2015, the paper's deep-RL baseline).

* the Q-network (an MLP on the perception features, or the Nature-DQN CNN on 4 stacked 84x84 grey
  frames) is wrapped as a TorchRL :class:`~torchrl.modules.QValueActor` (greedy action = argmax Q);
* exploration is TorchRL's :class:`~torchrl.modules.EGreedyModule`, annealed linearly per env step;
* transitions go to a :class:`~torchrl.data.TensorDictReplayBuffer` on a
  :class:`~torchrl.data.LazyTensorStorage`; minibatches train TorchRL's
  :class:`~torchrl.objectives.DQNLoss` (a delayed target network, optionally double DQN) and the target
  follows the online network through :class:`~torchrl.objectives.SoftUpdate`.

The agent learns inside the arena's one game loop (:func:`tournaments.play.match.play_game` calls
:meth:`DQNAgent.act` and :meth:`DQNAgent.learn` every step), so it trains and plays against anything —
the Atari CPU, the tracker, another learner, either side of the two-player arena — with the egocentric
observation every player gets. A TorchRL collector and env wrapper are not used for that reason: the
collector would own the env loop, which here belongs to the arena (two players sharing one emulator
step), and our players see a dict observation whose features come from the paper's stateful perception.

The reward is the game reward: +1 when the opponent misses, -1 when you miss. With
``point_ends_episode`` (default) a point is a terminal state for the TD target, the usual Atari
"episodic life" treatment: after a point the ball is served afresh, so the next rally does not depend
on how this one was played.
"""

from __future__ import annotations

import warnings
from importlib import resources
from pathlib import Path
from typing import Any, ClassVar

import cv2
import numpy as np
import torch
from tensordict import TensorDict
from tensordict.nn import TensorDictSequential
from torch import nn
from torchrl.data import Categorical, LazyTensorStorage, TensorDictReplayBuffer
from torchrl.modules import MLP, ConvNet, EGreedyModule, QValueActor
from torchrl.objectives import DQNLoss, SoftUpdate, ValueEstimators

from agents.base import Agent, CheckpointError, Transition
from arena import __version__
from arena.core.errors import UserError
from arena.worlds.pong.actions import ACTION_NAMES
from arena.worlds.pong.perception import FEATURE_NAMES, GRID

MODES = ("features", "pixels")
CHECKPOINT_FORMAT = "mprl-arena-dqn"
CHECKPOINT_VERSION = 1
FRAME_SIZE = 84
FRAME_STACK = 4
# Features scaled to about [-1, 1]: positions by the grid, velocities by a fast ball's speed per step.
_FEATURE_CENTRE = np.array([GRID / 2, GRID / 2, 0, 0, 0.5, GRID / 2, GRID / 2], np.float32)
_FEATURE_SCALE = np.array([GRID / 2, GRID / 2, 4, 4, 0.5, GRID / 2, GRID / 2], np.float32)


def shipped_checkpoint(mode: str) -> Path:
    """The checkpoint that ships with the package for ``mode`` (only ``features`` has one)."""
    return Path(str(resources.files("agents") / "checkpoints" / f"dqn_{mode}.pt"))


def default_device() -> torch.device:
    """CUDA when present, else the CPU."""
    return torch.device("cuda" if torch.cuda.is_available() else "cpu")


def q_network(mode: str, hidden: int, history: int) -> nn.Module:
    """Features: an MLP with two hidden layers of ``hidden`` units on the last ``history`` feature
    vectors. Pixels: the Nature-DQN CNN (32 8x8/4, 64 4x4/2, 64 3x3/1 convolutions, then 512 units)
    on 4 stacked frames scaled to [0, 1]."""
    actions = len(ACTION_NAMES)
    if mode == "features":
        mlp = MLP(history * len(FEATURE_NAMES), actions, num_cells=[hidden, hidden], activation_class=nn.ReLU)
        return nn.Sequential(nn.Flatten(-2), mlp)
    convolutions = ConvNet(
        FRAME_STACK, num_cells=[32, 64, 64], kernel_sizes=[8, 4, 3], strides=[4, 2, 1], activation_class=nn.ReLU
    )
    head = MLP(64 * 7 * 7, actions, num_cells=[512], activation_class=nn.ReLU)
    return nn.Sequential(_Scale(1 / 255), convolutions, head)


class _Scale(nn.Module):
    """uint8 frames to floats in [0, 1]."""

    def __init__(self, factor: float) -> None:
        super().__init__()
        self.factor = factor

    def forward(self, frames: torch.Tensor) -> torch.Tensor:
        return frames.float() * self.factor


class DQNConfigError(UserError, ValueError):
    """A dqn parameter out of range."""


def grey_frame(frame: np.ndarray) -> np.ndarray:
    """A 210x160x3 frame as the Nature DQN sees it: 84x84 grey, uint8."""
    grey = cv2.cvtColor(frame, cv2.COLOR_RGB2GRAY)
    return cv2.resize(grey, (FRAME_SIZE, FRAME_SIZE), interpolation=cv2.INTER_AREA)


def _describe(config: object) -> str:
    if not isinstance(config, dict):
        return "?"
    return ", ".join(f"{key}={value}" for key, value in config.items())


def save_checkpoint(path: str | Path, config: dict[str, Any], q_network: dict[str, Any], steps: int) -> None:
    """Write Q-network weights (a :class:`QValueActor` state dict) with their config and the version."""
    torch.save(
        {
            "format": CHECKPOINT_FORMAT,
            "version": CHECKPOINT_VERSION,
            "arena_version": __version__,
            "config": config,
            "steps": steps,
            "q_network": {key: value.detach().cpu() for key, value in q_network.items()},
        },
        path,
    )


class DQNAgent(Agent):
    """Deep Q-network (TorchRL): an MLP on the perception features or the Nature CNN on pixels."""

    name: ClassVar[str] = "dqn"
    envs: ClassVar[tuple[str, ...]] = ("pong",)
    learns: ClassVar[bool] = True

    def __init__(
        self,
        mode: str = "features",
        pretrained: bool = True,
        hidden: int = 128,
        history: int = 2,
        double_dqn: bool = True,
        lr: float = 5e-4,
        gamma: float = 0.99,
        batch_size: int = 128,
        buffer_size: int = 100_000,
        learning_starts: int = 5_000,
        train_every: int = 4,
        target_tau: float = 0.01,
        eps_start: float = 1.0,
        eps_end: float = 0.02,
        eps_steps: int = 100_000,
        point_ends_episode: bool = True,
    ) -> None:
        """``pretrained``: start from the shipped checkpoint (features mode) unless one is given with
        ``dqn@FILE``; the training command starts from scratch. ``history``: feature vectors stacked
        (features mode; 2 give the paddles' velocities, which one vector lacks, as stacked frames do).
        ``train_every``: env steps per minibatch
        update; ``target_tau``: the target network's soft-update rate per update; ``eps_*``: epsilon is
        annealed linearly from ``eps_start`` to ``eps_end`` over ``eps_steps`` env steps."""
        super().__init__()
        if mode not in MODES:
            raise DQNConfigError(f"dqn mode must be one of {', '.join(MODES)}, got {mode!r}")
        for key, value in dict(
            hidden=hidden,
            history=history,
            batch_size=batch_size,
            buffer_size=buffer_size,
            eps_steps=eps_steps,
            train_every=train_every,
        ).items():
            if value < 1:
                raise DQNConfigError(f"dqn parameter {key} must be at least 1, got {value}")
        self.mode, self.pretrained, self.hidden = mode, pretrained, hidden
        self.history = history if mode == "features" else FRAME_STACK
        self.batch_size, self.learning_starts, self.train_every = batch_size, learning_starts, train_every
        self.point_ends_episode = point_ends_episode
        self.device = default_device()
        spec = Categorical(len(ACTION_NAMES), device=self.device)
        self.actor = QValueActor(
            q_network(mode, hidden, self.history).to(self.device), in_keys=["observation"], spec=spec
        )
        self.explore = TensorDictSequential(
            self.actor, EGreedyModule(spec, eps_start, eps_end, eps_steps, device=self.device)
        )
        self.loss = DQNLoss(self.actor, loss_function="smooth_l1", delay_value=True, double_dqn=double_dqn)
        self.loss.make_value_estimator(ValueEstimators.TD0, gamma=gamma)
        self.target_updater = SoftUpdate(self.loss, tau=target_tau)
        self.optimizer = torch.optim.Adam(self.actor.parameters(), lr=lr)  # shared with the loss's online params
        self.buffer = TensorDictReplayBuffer(
            storage=LazyTensorStorage(buffer_size, device=self.device), batch_size=batch_size
        )
        self.steps = self.updates = 0
        self.last_loss = float("nan")
        self._weights_from: str | None = None
        self._stack: torch.Tensor | None = None  # the last `history` feature vectors or frames
        self._last: tuple[Any, torch.Tensor] | None = None  # (observation, its state) of the last act()
        self._next: tuple[Any, torch.Tensor] | None = None  # (next observation, its state) from learn()

    # -- observations --------------------------------------------------------------------------------

    def _encode(self, observation: dict[str, np.ndarray]) -> torch.Tensor:
        """The network's input for a new observation: the stack with the observation pushed on it (at the
        start of a game, the first observation repeated)."""
        if self.mode == "features":
            scaled = (observation["features"] - _FEATURE_CENTRE) / _FEATURE_SCALE
            item = torch.as_tensor(scaled, dtype=torch.float32, device=self.device)
        else:
            item = torch.as_tensor(grey_frame(observation["pixels"]), device=self.device)
        if self._stack is None:
            return item.expand(self.history, *item.shape).clone()
        return torch.cat([self._stack[1:], item[None]])

    def _state(self, observation: dict[str, np.ndarray]) -> torch.Tensor:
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
        self._ensure_weights()
        self._stack = self._last = self._next = None

    def act(self, observation: dict[str, np.ndarray]) -> int:
        """Epsilon-greedy while training, greedy otherwise."""
        self._ensure_weights()
        state = self._state(observation)
        self._last = (observation, state)
        with torch.no_grad():
            step = TensorDict({"observation": state[None]}, batch_size=[1], device=self.device)
            return int((self.explore if self.training else self.actor)(step)["action"][0])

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
        terminated = transition.terminated or (self.point_ends_episode and transition.reward != 0)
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
        self.explore[1].step()
        if self.steps >= self.learning_starts and self.steps % self.train_every == 0:
            self._update()

    def _update(self) -> None:
        batch = self.buffer.sample()
        loss = self.loss(batch)["loss"]
        self.optimizer.zero_grad()
        loss.backward()
        nn.utils.clip_grad_norm_(self.actor.parameters(), 10.0)
        self.optimizer.step()
        self.target_updater.step()
        self.updates += 1
        self.last_loss = float(loss.detach())

    def stats(self) -> dict[str, float]:
        return {"epsilon": self.epsilon, "loss": self.last_loss, "steps": float(self.steps)}

    # -- checkpoints ---------------------------------------------------------------------------------

    @property
    def config(self) -> dict[str, Any]:
        """What a checkpoint must match to be loaded into this agent."""
        return {"mode": self.mode, "hidden": self.hidden, "history": self.history}

    def _ensure_weights(self) -> None:
        """Load the shipped checkpoint on first use when ``pretrained`` and no other was loaded."""
        if self.pretrained and self._weights_from is None:
            path = shipped_checkpoint(self.mode)
            if not path.is_file():
                raise CheckpointError(
                    f"no shipped dqn checkpoint for mode {self.mode!r}; train one (arena train-dqn --mode "
                    f"{self.mode}) and play it as dqn(mode={self.mode})@FILE"
                )
            self.load(path)

    def save(self, path: str | Path) -> None:
        """A ``.pt`` file: the Q-network's weights, the config they fit and the project version."""
        save_checkpoint(path, self.config, self.actor.state_dict(), self.steps)

    def load(self, path: str | Path) -> None:
        """Load a checkpoint written by :meth:`save`; :class:`CheckpointError` if it is missing, corrupt
        or made for another mode or network size."""
        try:
            payload = torch.load(path, map_location=self.device, weights_only=True)
        except FileNotFoundError as error:
            raise CheckpointError(f"dqn checkpoint {path} does not exist") from error
        except Exception as error:  # torch raises many kinds (pickle, zip, runtime) for a bad file
            raise CheckpointError(f"cannot read dqn checkpoint {path}: corrupt or not a torch checkpoint") from error
        if not isinstance(payload, dict) or payload.get("format") != CHECKPOINT_FORMAT:
            raise CheckpointError(f"{path} is not a dqn checkpoint")
        if payload.get("version") != CHECKPOINT_VERSION:
            raise CheckpointError(f"{path} has dqn checkpoint version {payload.get('version')}, expected 1")
        config = payload.get("config")
        if config != self.config:
            raise CheckpointError(f"{path} holds a dqn({_describe(config)}), not a dqn({_describe(self.config)})")
        try:
            self.actor.load_state_dict(payload["q_network"])
        except (KeyError, RuntimeError) as error:
            raise CheckpointError(f"{path}: its weights do not fit dqn({_describe(self.config)})") from error
        with warnings.catch_warnings():  # init_ warns when called again; re-initialising is the point here
            warnings.simplefilter("ignore")
            self.target_updater.init_()  # the target network starts as the loaded one
        self._weights_from = str(path)
