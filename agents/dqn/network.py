"""DQN's Q-networks: an MLP on feature vectors, or the Nature-DQN CNN on stacked grey frames."""

from __future__ import annotations

from collections.abc import Callable

import torch
from torch import nn
from torch.nn import functional
from torchrl.modules import MLP, ConvNet


def default_device() -> torch.device:
    """CUDA when present, else the CPU."""
    return torch.device("cuda" if torch.cuda.is_available() else "cpu")


def q_network(mode: str, shape: tuple[int, ...], actions: int, hidden: int, history: int) -> nn.Module:
    """Features: an MLP with two hidden layers of ``hidden`` units on the last ``history`` feature
    vectors of ``shape`` = (features,). Pixels: the Nature-DQN CNN (32 8x8/4, 64 4x4/2, 64 3x3/1
    convolutions, then 512 units) on ``history`` stacked 84x84 frames scaled to [0, 1]."""
    if mode == "features":
        mlp = MLP(history * shape[0], actions, num_cells=[hidden, hidden], activation_class=nn.ReLU)
        return nn.Sequential(nn.Flatten(-2), mlp)
    convolutions = ConvNet(
        history, num_cells=[32, 64, 64], kernel_sizes=[8, 4, 3], strides=[4, 2, 1], activation_class=nn.ReLU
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


def plain_forward(network: nn.Module) -> Callable[[torch.Tensor], torch.Tensor]:
    """``network``'s forward as the very tensor ops its modules run, without ``nn.Module``'s call machinery:
    for the features MLP (flatten, then linear layers with ReLUs between them) that machinery costs more
    than the numbers at DQN's sizes, and an update runs the network three times (``tests/test_dqn.py``
    checks outputs and gradients bit for bit). Any other network (the pixels CNN) is called as it is. The
    ops read the network's parameter tensors, which optimiser steps, soft updates and checkpoint loads
    change in place."""
    flatten, mlp = network if isinstance(network, nn.Sequential) and len(network) == 2 else (None, None)
    kinds = [type(layer) for layer in mlp] if isinstance(mlp, MLP) else []
    plain = (
        isinstance(flatten, nn.Flatten) and (flatten.start_dim, flatten.end_dim) == (-2, -1)
        and kinds == [nn.Linear, nn.ReLU] * (len(kinds) // 2) + [nn.Linear]
    )  # fmt: skip
    if not plain:
        return network
    layers = [(layer.weight, layer.bias) for layer in mlp if isinstance(layer, nn.Linear)]
    *hidden, (last_weight, last_bias) = layers

    def forward(inputs: torch.Tensor) -> torch.Tensor:
        values = inputs.flatten(-2)
        for weight, bias in hidden:
            values = torch.relu(functional.linear(values, weight, bias))
        return functional.linear(values, last_weight, last_bias)

    return forward
