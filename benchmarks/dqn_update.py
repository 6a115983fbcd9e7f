"""DQN's plain-tensor parts against the TorchRL modules they compute the numbers of: the time of one
minibatch update (sample, loss, backward, clipped Adam step, soft target update) and of acting on a batch
of network inputs (ε-greedy) and annealing ε, for :class:`~agents.dqn.learner.DQNLearner` and for
TorchRL's :class:`~torchrl.objectives.DQNLoss`, :class:`~torchrl.objectives.SoftUpdate`,
:class:`~torchrl.modules.QValueActor` and :class:`~torchrl.modules.EGreedyModule` on the same networks
(:func:`tests.dqn_reference.torchrl_dqn`), one torch thread, the default dqn on Pong's features.

Each path runs ``--calls`` times per round, the rounds interleaved; the summary gives each path's median
time per call over the rounds, and the ratio TorchRL's time / the plain path's.

    .venv/bin/python -m benchmarks.dqn_update [--calls 500] [--rounds 5]

Run from the repository root: the TorchRL reference is ``tests/dqn_reference.py``, which the tests pin the learner to.
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable

import torch
from tensordict import TensorDict
from torch import nn

from agents import registry
from agents.dqn.learner import DQNLearner
from tests.dqn_reference import TorchRLDQN, torchrl_dqn


def filled_core() -> DQNLearner:
    """A default Pong dqn's core, its buffer holding 10,000 random transitions of features."""
    core = registry.create("dqn@fresh").core
    core.training = True
    rows = 10_000
    states = torch.randn(rows, core.history, *core.task.shape)
    core.buffer.extend(
        TensorDict(
            {
                "observation": states,
                "action": torch.randint(core.task.n_actions, (rows,)),
                "next": {
                    "observation": torch.randn_like(states),
                    "reward": torch.randint(-1, 2, (rows, 1)).float(),
                    "terminated": torch.rand(rows, 1) < 0.01,
                    "done": torch.rand(rows, 1) < 0.01,
                },
            },
            batch_size=[rows],
        )
    )
    return core


def torchrl_update(core: DQNLearner, torchrl: TorchRLDQN) -> None:
    """The update as TorchRL's modules make it: ``buffer.sample()``, the loss's forward, the updater's step."""
    loss = torchrl.loss(core.buffer.sample())["loss"]
    core.optimizer.zero_grad()
    loss.backward()
    nn.utils.clip_grad_norm_(list(core.network.parameters()), 10.0, foreach=True)
    core.optimizer.step()
    torchrl.updater.step()


def per_call_us(call: Callable[[], object], calls: int) -> float:
    start = time.perf_counter()
    for _ in range(calls):
        call()
    return (time.perf_counter() - start) / calls * 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--calls", type=int, default=500, help="calls per path and round")
    parser.add_argument("--rounds", type=int, default=5)
    args = parser.parse_args()
    torch.set_num_threads(1)
    torch.manual_seed(0)
    core = filled_core()
    torchrl = torchrl_dqn(core)
    one = core.buffer[:1]["observation"]
    eight = core.buffer[:8]["observation"]

    def modules_act(states: torch.Tensor) -> Callable[[], object]:
        def act() -> object:
            with torch.no_grad():
                return torchrl.explore(TensorDict({"observation": states}, batch_size=[len(states)]))["action"]

        return act

    paths: dict[str, tuple[Callable[[], object], Callable[[], object]]] = {  # (plain, TorchRL's)
        "update": (core.update, lambda: torchrl_update(core, torchrl)),
        "act, 1 game": (lambda: core.choose(one), modules_act(one)),
        "act, 8 games": (lambda: core.choose(eight), modules_act(eight)),
        "anneal ε, 1 step": (lambda: core.anneal(1), lambda: torchrl.explore[1].step(1)),
    }
    times: dict[str, tuple[list[float], list[float]]] = {name: ([], []) for name in paths}
    for _ in range(args.rounds):
        for name, (plain, modules) in paths.items():
            core.eps.fill_(0.5)
            torchrl.explore[1].eps.data.fill_(0.5)
            times[name][0].append(per_call_us(plain, args.calls))
            times[name][1].append(per_call_us(modules, args.calls))
    print(f"median µs per call over {args.rounds} rounds of {args.calls} calls, one torch thread")
    print(f"{'':<18} {'plain':>9} {'TorchRL':>9} {'ratio':>6}")
    for name, (plain, modules) in times.items():
        ours, theirs = statistics.median(plain), statistics.median(modules)
        print(f"{name:<18} {ours:9.1f} {theirs:9.1f} {theirs / ours:6.2f}")


if __name__ == "__main__":
    main()
