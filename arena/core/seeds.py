"""Derived seeds: every seed of a run (a game, a match, an agent's reset) is a stable hash of its parts."""

from __future__ import annotations

import hashlib
import sys


def derive_seed(*parts: object) -> int:
    """A stable 31-bit seed from any parts (tournament seed, pairing, game index...)."""
    digest = hashlib.sha256("/".join(map(str, parts)).encode()).digest()
    return int.from_bytes(digest[:4], "little") & 0x7FFFFFFF


def seed_torch(seed: int) -> None:
    """Seed torch's global generator, which a network's initial weights, exploration and replay sampling
    draw from, when a player uses torch (it is never imported for this)."""
    torch = sys.modules.get("torch")
    if torch is not None:
        torch.manual_seed(seed)
