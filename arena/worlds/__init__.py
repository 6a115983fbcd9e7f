"""The worlds players play in, one folder each: :mod:`arena.worlds.pong` (Atari Pong on the ALE, two
players or one against the Atari CPU) and :mod:`arena.worlds.pendulum` (the paper's inverted pendulum).

Importing this package registers every Gymnasium id (``arena/PongVsCPU-v0``, ``arena/CartPendulum-v0``);
the envs' modules are imported only when ``gymnasium.make`` builds one.
"""

from __future__ import annotations

import gymnasium as gym

WORLDS = ("pong", "pendulum")
GYMNASIUM_IDS = {
    "arena/PongVsCPU-v0": "arena.worlds.pong.vs_cpu:PongVsCPU",
    "arena/CartPendulum-v0": "arena.worlds.pendulum.env:CartPendulum",
}

for _id, _entry_point in GYMNASIUM_IDS.items():
    if _id not in gym.registry:
        gym.register(id=_id, entry_point=_entry_point)
