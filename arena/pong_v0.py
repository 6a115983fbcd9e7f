"""The two-player Pong arena made as PettingZoo makes its envs (``pettingzoo.atari.pong_v3``):
``pong_v0.env()`` in turns (AEC) with PettingZoo's order checks, ``pong_v0.raw_env()`` without them, and
``pong_v0.parallel_env()``. Keyword arguments are the arena's
(:class:`~arena.worlds.pong.two_player.PongArena`: ``obs_type``, ``max_cycles``, ``timing``, ...)."""

from __future__ import annotations

from typing import Any

from pettingzoo import AECEnv
from pettingzoo.utils.wrappers import OrderEnforcingWrapper

from arena.worlds.pong.turns import PongArenaAEC
from arena.worlds.pong.two_player import PongArena


def env(**arena: Any) -> AECEnv:
    """The arena in turns (:class:`~arena.worlds.pong.turns.PongArenaAEC`), stepped only once reset."""
    return OrderEnforcingWrapper(raw_env(**arena))


def raw_env(**arena: Any) -> PongArenaAEC:
    return PongArenaAEC(**arena)


def parallel_env(**arena: Any) -> PongArena:
    return PongArena(**arena)
