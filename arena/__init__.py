"""MPRL Arena: worlds (Pong, the inverted pendulum), the paper's perception, and the ``arena`` CLI.

Importing ``arena`` registers every Gymnasium id of its worlds (:data:`GYMNASIUM_IDS`) by name only: an
env's module is imported when ``gymnasium.make`` first builds one, so this package stays light (Gymnasium
itself is the one import it adds, and every world needs it). :mod:`arena.pong_v0` makes the two-player
arena in PettingZoo's style.
"""

from importlib.metadata import PackageNotFoundError, version

import gymnasium

try:
    __version__ = version("mprl-arena")
except PackageNotFoundError:  # running from a source tree that was never installed
    __version__ = "0.0.0+source"

# Each id's entry point and its spec's max_episode_steps: the env's own step cap with its defaults (Pong's
# Scoreboard DEFAULT_MAX_STEPS, the pendulum's DEFAULT_MAX_STEPS of its default speed servo; neither imported
# here: that would import the worlds), so TimeLimit truncates on the step the env does.
GYMNASIUM_IDS: dict[str, tuple[str, int]] = {
    "arena/PongVsCPU-v0": ("arena.worlds.pong.vs_cpu:PongVsCPU", 16_000),
    "arena/CartPendulum-v0": ("arena.worlds.pendulum.env:CartPendulum", 1000),
}

for _id, (_entry_point, _max_episode_steps) in GYMNASIUM_IDS.items():
    if _id not in gymnasium.registry:
        gymnasium.register(id=_id, entry_point=_entry_point, max_episode_steps=_max_episode_steps)
