"""TorchRL's double-DQN loss on plain tensors: the same numbers as :class:`~torchrl.objectives.DQNLoss`'s
``forward``, bit for bit, at a third of its cost.

On DQN's small networks a :class:`~torchrl.objectives.DQNLoss` call spends most of its time outside the
network: it swaps the online and the target parameters into the :class:`~torchrl.modules.QValueActor`
three times (``to_module``), and runs the actor's TensorDict modules, ``step_mdp`` and the value
estimator's TensorDict plumbing on every minibatch: with one update every 4 env steps, that was nearly
half of an update and a quarter of training's time (``benchmarks/dqn_throughput.py``).
:class:`TensorDQNLoss` runs the very operations the loss's ``forward`` runs on its tensors (the online
Q-values of the taken actions, the online network's greedy next actions, the target network's values of
them, TorchRL's :func:`~torchrl.objectives.value.functional.td0_return_estimate` and
:func:`~torchrl.objectives.utils.distance_loss`, the mean), on the loss's own parameters: the online ones
are the Q-network's (which the optimiser steps), the target ones are the loss's, which
:class:`~torchrl.objectives.SoftUpdate` moves in place. So the loss module, its target parameters and
the target updater stay TorchRL's; only the forward's plumbing is skipped. ``tests/test_dqn.py`` checks
that loss and gradients equal :class:`~torchrl.objectives.DQNLoss`'s.

:class:`TensorSoftUpdate` does the same for the target's soft update: :class:`~torchrl.objectives.SoftUpdate`'s
``step`` is one ``lerp_`` of the target parameters toward the online ones, but reached through TensorDict
views of both (built anew each step) that cost about 0.3 ms, as much as the rest of an update's optimiser
step; the very ``torch._foreach_lerp_`` on the same tensors costs a twentieth of it.
"""

from __future__ import annotations

import copy

import torch
from tensordict import TensorDictBase
from torch import nn
from torchrl.objectives import DQNLoss, SoftUpdate
from torchrl.objectives.utils import distance_loss
from torchrl.objectives.value import TD0Estimator
from torchrl.objectives.value.functional import td0_return_estimate

from agents.dqn.network import plain_forward

NETWORK = ("module", "0", "module")  # where a QValueActor's network sits in the loss's parameters


class TensorDQNLoss:
    """``loss(batch)["loss"]`` of a double-DQN :class:`~torchrl.objectives.DQNLoss` (categorical actions,
    TD(0) targets, mean reduction, no priority weights or masks) on ``network``, the Q-network inside the
    loss's :class:`~torchrl.modules.QValueActor`; any other configuration of the loss is refused."""

    def __init__(self, loss: DQNLoss, network: nn.Module) -> None:
        estimator = loss.value_estimator
        supported = (
            loss.delay_value and loss.double_dqn and loss.action_space == "categorical" and loss.reduction == "mean"
            and isinstance(estimator, TD0Estimator) and not estimator.average_rewards
        )  # fmt: skip
        if not supported:
            raise ValueError("TensorDQNLoss reproduces double DQN with TD(0) targets on categorical actions only")
        online = loss.value_network_params[NETWORK]
        if any(a is not b for a, b in zip(online.values(True, True), network.parameters(), strict=True)):
            raise ValueError("network's parameters are not the loss's online parameters")
        self.loss = loss
        # The target network: the network's structure on the memory of the loss's target tensors (no copy),
        # so every SoftUpdate step and target init_ (both in place) is what it computes with.
        self.target = copy.deepcopy(network).requires_grad_(False)
        targets = loss.target_value_network_params[NETWORK]
        targets.to_module(self.target)
        pairs = zip(targets.values(True, True), self.target.parameters(), strict=True)
        if any(a.data_ptr() != b.data_ptr() for a, b in pairs):
            raise ValueError("the target network does not share the loss's target parameters")
        # both networks' forwards as plain tensor ops on those parameters (agents.dqn.network)
        self._online, self._target = plain_forward(network), plain_forward(self.target)

    def __call__(self, batch: TensorDictBase) -> torch.Tensor:
        """The loss of a minibatch from the replay buffer, with its graph to the online parameters."""
        q_values = self._online(batch["observation"])
        action = batch["action"]
        if action.ndim != q_values.ndim:
            action = action.unsqueeze(-1)
        chosen = torch.gather(q_values, -1, index=action).squeeze(-1)
        next_observation = batch["next", "observation"]
        with torch.no_grad():
            next_action = torch.argmax(self._online(next_observation), dim=-1).unsqueeze(-1)
            next_value = torch.gather(self._target(next_observation), -1, index=next_action)
            target = td0_return_estimate(
                gamma=self.loss.value_estimator.gamma,
                next_state_value=next_value,
                reward=batch["next", "reward"],
                terminated=batch["next", "terminated"],
            ).squeeze(-1)
        return distance_loss(chosen, target, self.loss.loss_function).mean()


class TensorSoftUpdate:
    """``updater.step()`` of a :class:`~torchrl.objectives.SoftUpdate` on ``loss``: the loss's target
    parameters moved in place toward its online ones by ``1 - updater.eps`` (its ``tau``), in one
    ``torch._foreach_lerp_`` on the tensors themselves, the same numbers bit for bit
    (``tests/test_dqn.py``). The updater stays the one to initialise the target (``init_``, in place too)."""

    def __init__(self, loss: DQNLoss, updater: SoftUpdate) -> None:
        online, target = loss.value_network_params, loss.target_value_network_params
        keys = list(online.keys(True, True))
        self.online = [online.get(key).data for key in keys]
        self.target = [target.get(key).data for key in keys]
        self.weight = 1 - updater.eps  # what SoftUpdate lerps by, computed as it does

    def step(self) -> None:
        torch._foreach_lerp_(self.target, self.online, self.weight)
