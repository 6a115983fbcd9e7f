"""A DQN player (Mnih et al. 2015, the paper's deep-RL baseline), one game at a time: its learner core
(``core``, a :class:`~agents.dqn.learner.DQNLearner`: the Q-network, exploration, replay buffer, update
and checkpoints) with one slot of :class:`~agents.dqn.batch.DQNGames` (its frame stack), the code that plays
many games at once for :meth:`DQNPlayer.batch`.

* the Q-network (:mod:`agents.dqn.network`): an MLP on feature vectors, or the Nature-DQN CNN on 4
  stacked 84x84 grey frames; the greedy action is argmax Q;
* exploration is ε-greedy, ε annealed linearly per env step;
* transitions go to a TorchRL replay buffer; minibatches train the TD(0) loss against a delayed target
  network (optionally double DQN), which follows the online network by a soft update.

What the network sees is the world's :class:`~agents.dqn.learner.DQNInput` (Pong:
:class:`~agents.tasks.pong.PongInput`, features or pixels; the pendulum:
:class:`~agents.tasks.pendulum.PendulumInput`, its 4-dim observation over the 5 speed levels); the
hyper-parameters are one :class:`~agents.dqn.config.DQNConfig`.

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

from pathlib import Path
from typing import Any, ClassVar

from agents.base import Task, TaskPlayer, Transition
from agents.dqn.batch import DQNGames
from agents.dqn.config import DQNConfig
from agents.dqn.learner import DQNInput, DQNLearner
from agents.tasks.pendulum import PendulumInput
from agents.tasks.pong import PongInput


class DQNPlayer(TaskPlayer):
    """Deep Q-network, learning from every step's reward."""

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
        self.core = DQNLearner(task, config)  # before the base sets `training`, which is the core's
        super().__init__(task)
        self.task: DQNInput = task
        self.settings, self.pretrained = config, pretrained
        self._game = DQNGames(self.core, 1)
        self._weights_from: str | None = None

    @property
    def training(self) -> bool:
        """ε-greedy and learning while true, greedy otherwise: the learner's switch."""
        return self.core.training

    @training.setter
    def training(self, training: bool) -> None:
        self.core.training = training

    @property
    def reads_pixels(self) -> bool:
        """Only the Nature CNN of Pong's pixels mode reads them."""
        return self.task.mode == "pixels"

    @property
    def epsilon(self) -> float:
        return self.core.epsilon

    # -- playing and learning, one game at a time ----------------------------------------------------

    def reset(self, seed: int | None = None) -> None:
        self._game.reset(0)

    def act(self, observation: Any) -> int:
        """Epsilon-greedy while training, greedy otherwise."""
        return self._game.act([0], [observation])[0]

    def learn(self, transition: Transition) -> None:
        """Store the transition; every ``train_every`` steps (after ``learning_starts``) one minibatch
        update of the DQN loss, then a soft target update."""
        self._game.learn([0], [transition])

    def batch(self, envs: int) -> DQNGames:
        """This player in ``envs`` games at once: one forward pass acts in all of them (see
        :mod:`agents.dqn.batch`)."""
        return DQNGames(self.core, envs)

    def stats(self) -> dict[str, float]:
        return self.core.stats()

    # -- checkpoints ---------------------------------------------------------------------------------

    @property
    def checkpoint_variant(self) -> str:
        """What a shipped checkpoint must fit beyond the name (:mod:`agents.shipped`): the input mode (and
        the task's variant, if any)."""
        return "-".join(part for part in (self.task.mode, super().checkpoint_variant) if part)

    @property
    def config(self) -> dict[str, Any]:
        """What a checkpoint must match to be loaded into this agent: the network and the world."""
        return self.core.config

    def save(self, path: str | Path) -> None:
        """A ``.pt`` file: the Q-network's weights, the config they fit and the project version."""
        self.core.save(path)

    def load(self, path: str | Path) -> None:
        """Load a checkpoint written by :meth:`save`; :class:`~agents.base.CheckpointError` if it is
        missing, corrupt or made for another world, mode or network size."""
        self.core.load(path)
        self._weights_from = str(path)

    def start_from(self, path: str | Path) -> None:
        """Load a checkpoint as the start of this player's learning: its ε schedule starts again at
        ``eps_start`` (:meth:`~agents.dqn.learner.DQNLearner.start_from`)."""
        self.core.start_from(path)
        self._weights_from = str(path)
