"""TorchRL's DQN modules on a :class:`~agents.dqn.learner.DQNLearner`'s networks and settings: the parts its
plain-tensor acting, annealing, loss and target update compute the numbers of. ``tests/test_dqn.py`` pins
the learner to them bit for bit, and ``benchmarks/dqn_update.py`` times the learner against them; neither
ships in the package."""

from __future__ import annotations

from dataclasses import dataclass

from tensordict.nn import TensorDictSequential
from torchrl.modules import EGreedyModule, QValueActor
from torchrl.objectives import DQNLoss, SoftUpdate, ValueEstimators

from agents.dqn.learner import DQNLearner


@dataclass(frozen=True)
class TorchRLDQN:
    """The ε-greedy actor (``explore[0]`` is the greedy QValueActor), the loss and its target updater."""

    explore: TensorDictSequential
    loss: DQNLoss
    updater: SoftUpdate


def torchrl_dqn(core: DQNLearner) -> TorchRLDQN:
    """TorchRL's modules on ``core``'s network (shared: the loss's online parameters are the network's),
    with ``core``'s ε, and the loss's target parameters holding the values of ``core``'s target network."""
    settings = core.settings
    actor = QValueActor(core.network, in_keys=["observation"], spec=core.action_spec)
    egreedy = EGreedyModule(
        core.action_spec, settings.eps_start, settings.eps_end, settings.eps_steps, device=core.device
    )
    egreedy.eps.data.copy_(core.eps)
    loss = DQNLoss(actor, loss_function="smooth_l1", delay_value=True, double_dqn=settings.double_dqn)
    loss.make_value_estimator(ValueEstimators.TD0, gamma=settings.gamma)
    updater = SoftUpdate(loss, tau=settings.target_tau)  # made first: making it copies the online into the targets
    targets = loss.target_value_network_params
    for key, ours in zip(targets.keys(True, True), core.target.parameters(), strict=True):
        targets.get(key).data.copy_(ours.data)
    return TorchRLDQN(TensorDictSequential(actor, egreedy), loss, updater)
