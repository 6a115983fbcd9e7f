"""The paper's learning Pong players: pure tabular Q-learning (``ql``) and MPRL (``mprl``).

Ties of the greedy policy (every state Q-L has never been rewarded in: Q = 0 for all three actions)
go to ``stay`` by default (``ties="stay"``), as an argmax over a zero-initialised table whose first
action is "stay" does; ``ties="random"`` breaks them with the seeded rng instead. For MPRL this choice
matters a lot: with ``stay`` the paddle rests where MPC handed over, up to H_y from the intercept,
and those off-centre hits return fast, steep balls the Atari CPU misses (≈ +20 per game from the first
episode); random ties jitter the paddle across the hit zone and lose most points (docs/results.md).

MPRL explores with ε = 0.01 by default while it learns (``ql`` keeps the paper's greedy ε = 0). The
emulator is deterministic, and so is a greedy policy between points, so a rally can repeat itself
exactly and never end: with the paper's ε = 0 about one MPRL game in seven reached the 20 000-step cap
while MPRL led, and seed 0 averaged +17.5 over episodes 26-50; one random Q-L move in a hundred
breaks those loops (docs/results.md). ``mprl(epsilon=0)`` is the paper's greedy MPRL.
"""

from __future__ import annotations

from typing import ClassVar

from agents.mpc import PaddleMPC
from agents.mprl import MPRLAgent
from agents.pong_task import PongDefence, PongState
from agents.qlearning import QLearningAgent
from agents.spec import SpecError
from arena.worlds.pong.actions import STAY

TIES: dict[str, int | None] = {"stay": STAY, "random": None}


def tie_action(ties: str) -> int | None:
    """The tie-breaking action of a ``ties`` parameter value."""
    if ties not in TIES:
        raise SpecError(f"ties must be one of {', '.join(TIES)}, got {ties!r}")
    return TIES[ties]


class PongQL(QLearningAgent):
    """Pure Q-L on the paper's 5-D Pong state, learning from the points (eq. 2, α = γ = 0.7, greedy)."""

    name: ClassVar[str] = "ql"
    envs: ClassVar[tuple[str, ...]] = ("pong",)

    def __init__(self, alpha: float = 0.7, gamma: float = 0.7, epsilon: float = 0.0, ties: str = "stay") -> None:
        super().__init__(PongState(), alpha, gamma, epsilon, tie_action(ties))


class PongMPRL(MPRLAgent):
    """MPRL (Algorithm 1): MPC defends when the ball comes at you and is more than h_y away, Q-L otherwise."""

    name: ClassVar[str] = "mprl"
    envs: ClassVar[tuple[str, ...]] = ("pong",)

    def __init__(
        self,
        h_y: float = 5.0,
        r_agree: float = 0.1,
        r_disagree: float = 0.0,
        alpha: float = 0.7,
        gamma: float = 0.7,
        epsilon: float = 0.01,
        ties: str = "stay",
        horizon: int = 16,
    ) -> None:
        self.defence = PongDefence(h_y, PaddleMPC(horizon=horizon))
        super().__init__(self.defence, r_agree, r_disagree, alpha, gamma, epsilon, tie_action(ties))

    def reset(self, seed: int | None = None) -> None:
        super().reset(seed)
        self.defence.reset()

    def stats(self) -> dict[str, float]:
        return super().stats() | self.defence.controller.stats()
