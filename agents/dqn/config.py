"""DQN's hyper-parameters, one field each, grouped by the component they configure.

Every default is written here once; the ``dqn`` player's spec parameters are these fields (the
registry expands them, with their constraints, see :mod:`agents.parameters`), and a trainer or CLI can
read their names, types, defaults and docstrings with :func:`dataclasses.fields` and
:func:`agents.parameters.field_docs`. What differs between worlds (the pendulum's shorter warm-up and
annealing) is the player's :attr:`~agents.dqn.player.DQNPlayer.world_defaults`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Annotated

from agents.parameters import Range

Probability = Annotated[float, Range(0, 1)]


@dataclass(frozen=True)
class DQNConfig:
    """The hyper-parameters of :class:`~agents.dqn.player.DQNPlayer` (Mnih et al. 2015, with double DQN
    and a soft target update)."""

    # network
    hidden: Annotated[int, Range(1, 4096)] = 128
    """units in each of the MLP's two hidden layers (features mode)"""
    history: Annotated[int, Range(1, 64)] = 2
    """observations stacked as the network's input (features mode; pixels always stack 4 frames); in Pong
    2 give the paddles' velocities, which one feature vector lacks, as stacked frames do"""

    # loss and targets
    gamma: Probability = 0.99
    """discount of the TD(0) target"""
    double_dqn: bool = True
    """double DQN: the online network picks the target's action, the target network values it"""
    target_tau: Annotated[float, Range(0, 1, open_low=True)] = 0.01
    """rate of the target network's soft update towards the online one, per minibatch update"""

    # optimiser
    lr: Annotated[float, Range(0, 1, open_low=True)] = 5e-4
    """Adam learning rate"""

    # replay buffer
    buffer_size: Annotated[int, Range(1, 1_000_000)] = 100_000
    """replay buffer capacity (transitions)"""
    batch_size: Annotated[int, Range(1, 65_536)] = 128
    """minibatch size"""
    learning_starts: Annotated[int, Range(0, 100_000_000)] = 5_000
    """transitions the replay buffer holds before the first update (from scratch, from a checkpoint, or
    resumed: the buffer is not saved)"""
    train_every: Annotated[int, Range(1, 1_000_000)] = 4
    """env steps per minibatch update"""

    # exploration
    eps_start: Probability = 1.0
    """exploration rate at the first step of a training run (from scratch or from a checkpoint)"""
    eps_end: Probability = 0.02
    """exploration rate once annealed"""
    eps_steps: Annotated[int, Range(1, 100_000_000)] = 100_000
    """env steps of a training run over which epsilon anneals linearly from eps_start to eps_end"""
