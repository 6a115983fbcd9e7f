"""DQN's Q-networks: an MLP on feature vectors, or the Nature-DQN CNN on stacked grey frames."""

from __future__ import annotations

import torch
from torch import nn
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
