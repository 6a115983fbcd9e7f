"""The sequential probability ratio test of a head-to-head question, as fastchess and cutechess run it:
is player A's Elo advantage over B ``elo1`` (H1) rather than ``elo0`` (H0)?

Games are scored 1 (a win), ½ (a draw: a game cut level by the step cap) or 0. The log-likelihood ratio
is the generalised SPRT's normal approximation for a trinomial (Van den Bergh's formula, fastchess's
"logistic" model): with N games of mean score s and per-game score variance σ²,

    LLR = N · (s₁ − s₀) · (2s − s₀ − s₁) / (2σ²),    sᵢ = 1 / (1 + 10^(−eloᵢ / 400)).

A game series with a single outcome has σ² = 0; the counts then get half a virtual game of each
outcome (a Jeffreys-like prior), so that a player winning every game is decided in a handful of games
instead of never. The test stops at LLR ≥ ln((1 − β) / α) (H1 accepted) or LLR ≤ ln(β / (1 − α)) (H0).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from arena.core.errors import UserError

PRIOR = 0.5  # virtual games of each outcome while an outcome is missing


class SPRTError(UserError, ValueError):
    """An SPRT specification that cannot be tested."""


@dataclass(frozen=True)
class SPRT:
    """H0: Elo difference ``elo0``; H1: ``elo1``; error rates ``alpha`` (false H1) and ``beta`` (false H0)."""

    elo0: float = 0.0
    elo1: float = 50.0
    alpha: float = 0.05
    beta: float = 0.05

    def __post_init__(self) -> None:
        if not all(map(math.isfinite, (self.elo0, self.elo1))) or self.elo1 <= self.elo0:
            raise SPRTError(f"sprt needs finite elo0 < elo1, got elo0={self.elo0}, elo1={self.elo1}")
        if not (0 < self.alpha < 0.5 and 0 < self.beta < 0.5):
            raise SPRTError(f"sprt needs alpha and beta in (0, 0.5), got alpha={self.alpha}, beta={self.beta}")

    @classmethod
    def parse(cls, text: str) -> SPRT:
        """``elo0=0,elo1=50,alpha=0.05,beta=0.05`` (any subset; the rest keep their defaults)."""
        values: dict[str, float] = {}
        for item in filter(None, (part.strip() for part in text.split(","))):
            key, sep, value = item.partition("=")
            if not sep or key.strip() not in ("elo0", "elo1", "alpha", "beta"):
                raise SPRTError(f"--sprt takes elo0=,elo1=,alpha=,beta=; got {item!r}")
            try:
                values[key.strip()] = float(value)
            except ValueError:
                raise SPRTError(f"--sprt {key.strip()} must be a number, got {value.strip()!r}") from None
        return cls(**values)

    @property
    def bounds(self) -> tuple[float, float]:
        """(lower, upper): accept H0 at or below the first, H1 at or above the second."""
        return math.log(self.beta / (1 - self.alpha)), math.log((1 - self.beta) / self.alpha)

    def llr(self, wins: int, draws: int, losses: int) -> float:
        """The log-likelihood ratio of H1 against H0 after these games (0 before any)."""
        if wins + draws + losses == 0:
            return 0.0
        prior = PRIOR if min(wins, draws, losses) == 0 else 0.0
        w, d, loss = wins + prior, draws + prior, losses + prior
        n = w + d + loss
        score = (w + d / 2) / n
        variance = (w * (1 - score) ** 2 + d * (0.5 - score) ** 2 + loss * score**2) / n
        s0, s1 = (1 / (1 + 10 ** (-elo / 400)) for elo in (self.elo0, self.elo1))
        return (wins + draws + losses) * (s1 - s0) * (2 * score - s0 - s1) / (2 * variance)

    def decision(self, wins: int, draws: int, losses: int) -> str | None:
        """``"H1"``, ``"H0"`` or None (go on)."""
        llr, (lower, upper) = self.llr(wins, draws, losses), self.bounds
        return "H1" if llr >= upper else "H0" if llr <= lower else None


def wins_draws_losses(rewards: list[int] | list[float]) -> tuple[int, int, int]:
    """Outcome counts of game rewards (own minus opponent points) from one player's view."""
    return sum(r > 0 for r in rewards), sum(r == 0 for r in rewards), sum(r < 0 for r in rewards)
