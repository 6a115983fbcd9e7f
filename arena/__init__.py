"""MPRL Arena: worlds (Pong, the inverted pendulum), the paper's perception, and the ``arena`` CLI.

Importing ``arena`` registers every Gymnasium id of its worlds (:data:`GYMNASIUM_IDS`) by name only: an
env's module is imported when ``gymnasium.make`` first builds one, so this package stays light (Gymnasium
itself is the one import it adds, and every world needs it).
"""

from importlib.metadata import PackageNotFoundError, version

import gymnasium

try:
    __version__ = version("mprl-arena")
except PackageNotFoundError:  # running from a source tree that was never installed
    __version__ = "0.0.0+source"

GYMNASIUM_IDS = {
    "arena/PongVsCPU-v0": "arena.worlds.pong.vs_cpu:PongVsCPU",
    "arena/CartPendulum-v0": "arena.worlds.pendulum.env:CartPendulum",
}

for _id, _entry_point in GYMNASIUM_IDS.items():
    if _id not in gymnasium.registry:
        gymnasium.register(id=_id, entry_point=_entry_point)
