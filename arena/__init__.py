"""MPRL Arena: worlds (Pong, the inverted pendulum), the paper's perception, and the ``arena`` CLI.

Importing ``arena`` registers every Gymnasium id of its worlds (:data:`GYMNASIUM_IDS`) by name only, and
imports neither Gymnasium nor a world: if Gymnasium is imported already, the ids are registered at once, and
otherwise as soon as Gymnasium's own import ends (:class:`_RegisterWithGymnasium`), so ``gymnasium.make``
finds them whichever of the two is imported first. An env's module is imported when ``gymnasium.make``
first builds one. :mod:`arena.pong_v0` makes the two-player arena in PettingZoo's style.
"""

import sys
from importlib.abc import Loader, MetaPathFinder
from importlib.machinery import ModuleSpec
from importlib.metadata import PackageNotFoundError, version
from importlib.util import find_spec
from types import ModuleType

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


def _register(gymnasium: ModuleType) -> None:
    for env_id, (entry_point, max_episode_steps) in GYMNASIUM_IDS.items():
        if env_id not in gymnasium.registry:
            gymnasium.register(id=env_id, entry_point=entry_point, max_episode_steps=max_episode_steps)


class _RegisterWithGymnasium(MetaPathFinder):
    """An import hook that registers :data:`GYMNASIUM_IDS` once Gymnasium is imported: it finds Gymnasium's
    spec as the other finders do and gives it a loader that runs Gymnasium's own, then registers. A look-up
    that imports nothing (``importlib.util.find_spec("gymnasium")``, as TorchRL makes) leaves it in place."""

    def __init__(self) -> None:
        self._finding = False

    def find_spec(self, name: str, path: object = None, target: object = None) -> ModuleSpec | None:
        if name != "gymnasium" or self._finding:
            return None
        self._finding = True
        try:
            spec = find_spec(name)
        finally:
            self._finding = False
        if spec is not None and spec.loader is not None:
            spec.loader = _Registering(spec.loader, self)
        return spec


class _Registering(Loader):
    """Gymnasium's own ``loader``, then the registration; the ``hook`` leaves ``sys.meta_path``."""

    def __init__(self, loader: Loader, hook: _RegisterWithGymnasium) -> None:
        self.loader, self.hook = loader, hook

    def create_module(self, spec: ModuleSpec) -> ModuleType | None:
        return self.loader.create_module(spec)

    def exec_module(self, module: ModuleType) -> None:
        module.__spec__.loader = module.__loader__ = self.loader  # Gymnasium's own, from now on
        self.loader.exec_module(module)
        if self.hook in sys.meta_path:
            sys.meta_path.remove(self.hook)
        _register(module)


if "gymnasium" in sys.modules:
    _register(sys.modules["gymnasium"])
elif not any(isinstance(finder, _RegisterWithGymnasium) for finder in sys.meta_path):
    sys.meta_path.insert(0, _RegisterWithGymnasium())
