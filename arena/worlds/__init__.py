"""The worlds players play in, one folder each: :mod:`arena.worlds.pong` (Atari Pong on the ALE, two
players or one against the Atari CPU) and :mod:`arena.worlds.pendulum` (the paper's inverted pendulum).

Their Gymnasium ids (``arena/PongVsCPU-v0``, ``arena/CartPendulum-v0``) are registered by ``import arena``
(:data:`arena.GYMNASIUM_IDS`, once Gymnasium is imported too), which importing this package implies.
"""

WORLDS = ("pong", "pendulum")
