"""The command line starts without its heavy libraries: importing the Typer app (what ``arena --help`` and
``arena --version`` run) in a fresh interpreter imports none of them; each command imports what it uses
when it runs (benchmarks/cli_startup.py times the start). ``import arena`` imports no Gymnasium, and its ids
are registered whichever of the two is imported first."""

from __future__ import annotations

import json
import subprocess
import sys

from tests.helpers import arena_environment

# The env, numerical, plotting, emulator, deep-learning, cluster, config-schema and web libraries of the commands.
HEAVY = ("gymnasium", "torch", "torchrl", "tensordict", "scipy", "matplotlib", "ray", "cv2", "pydantic", "pettingzoo",
         "ale_py", "starlette", "uvicorn")  # fmt: skip


def imported_after(statement: str) -> set[str]:
    """The top-level packages in ``sys.modules`` after ``statement`` runs in a fresh interpreter."""
    probe = f"{statement}; import json, sys; print(json.dumps(sorted({{name.split('.')[0] for name in sys.modules}})))"
    done = subprocess.run([sys.executable, "-c", probe], env=arena_environment(), capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    return set(json.loads(done.stdout))


def test_the_app_imports_no_heavy_library():
    imported = imported_after("import arena.cli.app")
    assert "typer" in imported  # the probe sees what the app imports
    heavy = sorted(set(HEAVY) & imported)
    assert not heavy, f"import arena.cli.app imports {', '.join(heavy)}; import them in the commands that use them"


def test_import_arena_imports_no_gymnasium_and_its_ids_are_registered_when_gymnasium_is():
    assert "gymnasium" not in imported_after("import arena")
    ids = "print(sorted(i for i in gymnasium.registry if i.startswith('arena/')))"
    look_up = "import arena, importlib.util; importlib.util.find_spec('gymnasium')"  # TorchRL's check, no import
    for statement in ("import arena, gymnasium", "import gymnasium, arena", "import arena, gymnasium.spaces", look_up):
        probe = f"{statement}; import gymnasium; {ids}"
        done = subprocess.run([sys.executable, "-c", probe], env=arena_environment(), capture_output=True, text=True)
        assert done.returncode == 0, done.stderr
        assert done.stdout.strip() == "['arena/CartPendulum-v0', 'arena/PongVsCPU-v0']", statement
