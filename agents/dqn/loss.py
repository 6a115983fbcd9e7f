"""DQN's update on plain tensors: the TD(0) loss of a minibatch and the target network's soft update.

They compute what TorchRL's :class:`~torchrl.objectives.DQNLoss` (categorical actions, TD(0) targets, the
smooth-L1 distance, mean reduction, a delayed target network, double DQN or not) and
:class:`~torchrl.objectives.SoftUpdate` compute, with the same tensor operations in the same order, so the
same numbers to the last bit; ``tests/test_dqn.py`` builds those TorchRL modules on a learner's networks
and checks loss, gradients and target parameters against them. They are written out because on DQN's
small networks the modules' TensorDict plumbing (swapping parameters into the actor, ``step_mdp``, the
value estimator's TensorDicts, the updater's TensorDict views) costs several times the numbers;
``docs/dqn_plain_tensors.md`` gives how much, with its command.
"""

from __future__ import annotations

from collections.abc import Callable

import torch
from tensordict import TensorDictBase
from torchrl.objectives.utils import distance_loss
from torchrl.objectives.value.functional import td0_return_estimate

Forward = Callable[[torch.Tensor], torch.Tensor]  # network inputs to Q-values


def td_loss(online: Forward, target: Forward, batch: TensorDictBase, gamma: float, double_dqn: bool) -> torch.Tensor:
    """The mean smooth-L1 distance between the online Q-values of a replay minibatch's actions and their
    TD(0) targets: the reward plus ``gamma`` times the target network's value of the next observation's
    greedy action (double DQN: the online network's greedy action), zero past a terminal step. Its graph
    leads to the online network's parameters only."""
    q_values = online(batch["observation"])
    action = batch["action"]
    if action.ndim != q_values.ndim:
        action = action.unsqueeze(-1)
    chosen = torch.gather(q_values, -1, index=action).squeeze(-1)
    next_observation = batch["next", "observation"]
    with torch.no_grad():
        next_values = target(next_observation)
        chooser = online(next_observation) if double_dqn else next_values
        next_action = torch.argmax(chooser, dim=-1).unsqueeze(-1)
        next_value = torch.gather(next_values, -1, index=next_action)
        targets = td0_return_estimate(
            gamma=gamma, next_state_value=next_value, reward=batch["next", "reward"],
            terminated=batch["next", "terminated"],
        ).squeeze(-1)  # fmt: skip
    return distance_loss(chosen, targets, "smooth_l1").mean()


def soft_update(target: list[torch.Tensor], online: list[torch.Tensor], tau: float) -> None:
    """Move the target network's parameters toward the online one's by ``tau``, in place: SoftUpdate's
    ``lerp_`` by ``1 - eps`` with its ``eps = 1 - tau``, in one foreach call."""
    torch._foreach_lerp_(target, online, 1 - (1 - tau))
