"""What clients of the envs rely on, on the real emulator: copies and pickles of both Pong envs are
independent envs at the same state, SuperSuit's vector-env pipeline runs on the arena, the arena's
PettingZoo ``state()`` is the true frame (also through TorchRL's wrapper), and ``import arena`` registers
every Gymnasium id (tests/test_clients.py runs the other clients' wrappers)."""

from __future__ import annotations

import copy
import gc
import hashlib
import pickle
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np
import pytest
import supersuit
import torch
from pettingzoo.test import state_test
from pettingzoo.utils.conversions import parallel_to_aec
from torchrl.envs.libs.pettingzoo import PettingZooWrapper

from arena.worlds.pong.observation import egocentric_frame
from arena.worlds.pong.two_player import TIMINGS, PongArena

pytestmark = pytest.mark.slow  # plays whole games, trains, or runs the CLI in subprocesses

ROOT = Path(__file__).resolve().parents[1]


def arena_actions(step: int) -> dict[str, int]:
    """A fixed sequence of moves of both paddles (stay, up, down, at two different rates)."""
    return {"right": (step // 3) % 3, "left": (step // 7) % 3}


def cpu_action(step: int) -> int:
    return (step // 3) % 3


ENVS: dict[str, tuple[Callable[[float], Any], Callable[[int], Any]]] = {
    "arena": (lambda sticky: PongArena(obs_type="dict", repeat_action_probability=sticky), arena_actions),
    # through gymnasium.make: its wrappers are copied with the env
    "cpu": (lambda sticky: gymnasium.make("arena/PongVsCPU-v0", repeat_action_probability=sticky), cpu_action),
}


def same(a: Any, b: Any) -> bool:
    """Equal step outputs: observations, rewards, flags and infos (arrays compared element by element)."""
    if isinstance(a, tuple):
        return isinstance(b, tuple) and len(a) == len(b) and all(map(same, a, b))
    if isinstance(a, dict):
        return isinstance(b, dict) and a.keys() == b.keys() and all(same(a[key], b[key]) for key in a)
    if isinstance(a, np.ndarray):
        return isinstance(b, np.ndarray) and a.dtype == b.dtype and np.array_equal(a, b)
    return a == b


def points(env: Any) -> dict[str, int]:
    return dict(env.unwrapped.scoreboard.points)


def snapshot(env: Any) -> tuple[bytes, bytes, bytes, dict[str, Any]]:
    """Everything that says where an env stands: the emulator's RAM and screen, the perception, the score."""
    inner = env.unwrapped
    return (
        inner.ale.getRAM().tobytes(),
        inner.ale.getScreenRGB().tobytes(),
        inner.perception.features_array("right").tobytes(),
        inner.scoreboard.info("right"),
    )


def step_together(env: Any, twin: Any, action: Callable[[int], Any], start: int, stop: int) -> int:
    """Step ``env`` and ``twin`` with the same actions from step ``start`` to ``stop`` or the game's end,
    asserting that every output is the same; returns the steps played."""
    for step in range(start, stop):
        ours, theirs = env.step(action(step)), twin.step(action(step))
        assert same(ours, theirs), f"step {step}"
        if any(any(flag.values()) if isinstance(flag, dict) else flag for flag in ours[2:4]):
            return step + 1 - start
    return stop - start


# -- copies and pickles ----------------------------------------------------------------------------------------


@pytest.mark.parametrize("sticky", [0.0, 0.25])
@pytest.mark.parametrize("kind", list(ENVS))
def test_a_deep_copy_mid_game_plays_on_exactly_as_the_original(kind: str, sticky: float) -> None:
    """With sticky actions too: the copy carries the emulator's random generator."""
    make, action = ENVS[kind]
    env = make(sticky)
    env.reset(seed=3)
    for step in range(150):
        env.step(action(step))
    twin = copy.deepcopy(env)
    assert twin.unwrapped.ale is not env.unwrapped.ale and twin.unwrapped.perception is not env.unwrapped.perception
    before = points(env)
    played = step_together(env, twin, action, 150, 550)
    assert played > 50 and points(env) != before  # points fell while the two were compared
    assert points(twin) == points(env)
    assert env.unwrapped.scoreboard.fingerprint == twin.unwrapped.scoreboard.fingerprint
    env.close()
    twin.close()


def digest(outputs: tuple[Any, ...]) -> str:
    """A step's outputs, digested (LazyPixels pickle as the plain dicts they stand for)."""
    return hashlib.sha256(pickle.dumps(outputs)).hexdigest()


@pytest.mark.parametrize("kind", list(ENVS))
def test_copies_with_sticky_actions_repeat_what_the_original_repeats(kind: str) -> None:
    """A frame that sticks repeats the emulator's last move, which the ALE's saved state leaves out
    (:mod:`arena.worlds.pong.copies`). Copies made just before the right paddle's move changes, where a
    wrong last move would show, play on as the original did."""
    make, action = ENVS[kind]
    env = make(0.25)
    env.reset(seed=7)
    copies, record = {}, []
    for step in range(360):
        if step in range(60, 330, 30):
            copies[step] = copy.deepcopy(env)
        record.append(digest(env.step(action(step))))
    assert not env.unwrapped.scoreboard.decided  # the whole record is of a game in play
    for start, twin in copies.items():
        assert [digest(twin.step(action(step))) for step in range(start, start + 30)] == record[start : start + 30]
        twin.close()
    env.close()


@pytest.mark.parametrize("kind", list(ENVS))
def test_stepping_a_copy_leaves_the_original_as_it_was(kind: str) -> None:
    make, action = ENVS[kind]
    env = make(0.0)
    env.reset(seed=1)
    for step in range(100):
        env.step(action(step))
    before = snapshot(env)
    reference, twin = copy.deepcopy(env), copy.deepcopy(env)
    shallow = copy.copy(env.unwrapped)  # the env's shallow copy is a deep one too
    assert shallow.ale is not env.unwrapped.ale and shallow.perception is not env.unwrapped.perception
    for step in range(300):
        twin.step(action(step + 1))  # other moves than the original's
    assert snapshot(twin)[:2] != before[:2]
    assert snapshot(env) == before
    twin.close()
    del twin, shallow
    gc.collect()  # the copies' emulators are their own: freeing them leaves the original's
    assert step_together(env, reference, action, 100, 300) == 200
    env.close()


@pytest.mark.parametrize("kind", list(ENVS))
def test_a_pickled_env_comes_back_at_the_same_state(kind: str) -> None:
    make, action = ENVS[kind]
    env = make(0.25)
    env.reset(seed=5)
    for step in range(120):
        env.step(action(step))
    back = pickle.loads(pickle.dumps(env))
    assert type(back) is type(env)
    assert step_together(env, back, action, 120, 400) > 50


def test_a_pickled_arena_plays_on_the_same_in_another_process() -> None:
    env = PongArena(obs_type="dict", repeat_action_probability=0.25)
    env.reset(seed=2)
    for step in range(80):
        env.step(arena_actions(step))
    script = (
        "import hashlib, pickle, sys\n"
        "env = pickle.load(sys.stdin.buffer)\n"
        "digest = hashlib.sha256()\n"
        "for step in range(80, 280):\n"
        "    observations, *_ = env.step({'right': (step // 3) % 3, 'left': (step // 7) % 3})\n"
        "    for side in ('right', 'left'):\n"
        "        digest.update(observations[side]['pixels'].tobytes() + observations[side]['features'].tobytes())\n"
        "print(digest.hexdigest())\n"
    )
    child = subprocess.run([sys.executable, "-c", script], input=pickle.dumps(env), capture_output=True, cwd=ROOT,
                           timeout=300, check=False)  # fmt: skip
    assert child.returncode == 0, child.stderr.decode()
    digest = hashlib.sha256()
    for step in range(80, 280):
        observations, *_ = env.step(arena_actions(step))
        for side in ("right", "left"):
            digest.update(observations[side]["pixels"].tobytes() + observations[side]["features"].tobytes())
    assert child.stdout.decode().split()[-1] == digest.hexdigest()


# -- SuperSuit's vector envs -------------------------------------------------------------------------------------


def test_supersuit_vector_env_pipeline_runs_independent_arenas() -> None:
    """PettingZoo's tutorial pipeline: each agent of each copy is one vector entry; every copy plays as an
    arena of its own, seeded as SuperSuit seeds it (seed + copy), would, and the env handed in is untouched."""
    env = PongArena(obs_type="dict")
    vector = supersuit.concat_vec_envs_v1(
        supersuit.pettingzoo_env_to_vec_env_v1(env), num_vec_envs=2, num_cpus=0, base_class="gymnasium"
    )
    agents = env.possible_agents
    assert vector.num_envs == 2 * len(agents)
    observations, _ = vector.reset(seed=0)
    assert observations["pixels"].shape == (4, 210, 160, 3) and observations["pixels"].dtype == np.uint8
    assert observations["features"].shape == (4, 7) and observations["features"].dtype == np.float32
    references = [PongArena(obs_type="dict"), PongArena(obs_type="dict")]
    for seed, reference in enumerate(references):
        reference.reset(seed=seed)
    for step in range(120):
        moves = [arena_actions(step), arena_actions(step + 11)]  # the two copies play different moves
        actions = np.array([moves[k][agent] for k in range(2) for agent in agents])
        observations, rewards, terminations, truncations, _ = vector.step(actions)
        assert not terminations.any() and not truncations.any()
        for k, reference in enumerate(references):
            expected, expected_rewards, *_ = reference.step(moves[k])
            for index, agent in enumerate(agents):
                entry = len(agents) * k + index
                assert np.array_equal(observations["pixels"][entry], expected[agent]["pixels"]), (step, entry)
                assert np.array_equal(observations["features"][entry], expected[agent]["features"]), (step, entry)
                assert rewards[entry] == expected_rewards[agent]
    own = agents.index("right")
    assert not np.array_equal(observations["features"][own], observations["features"][len(agents) + own])
    assert env.agents == [] and env.scoreboard.steps == 0  # SuperSuit played copies, never the env itself
    vector.close()


# -- PettingZoo state() -----------------------------------------------------------------------------------------


@pytest.mark.parametrize("timing", TIMINGS)
def test_the_arena_state_is_the_true_unmirrored_frame(timing: str) -> None:
    """After a step, the frame the step ended on (the right player's); under the fair timing the left player
    saw the court a frame on, which a step in turns shows: after the first turn the state is that frame."""
    env = PongArena(obs_type="dict", timing=timing)
    assert env.state_space == gymnasium.spaces.Box(0, 255, (210, 160, 3), np.uint8)
    env.reset(seed=0)
    for step in range(60):
        observations, *_ = env.step(arena_actions(step))
    state = env.state()
    assert state.shape == (210, 160, 3) and state.dtype == np.uint8 and env.state_space.contains(state)
    assert np.array_equal(state, observations["right"]["pixels"])
    assert not np.array_equal(state, observations["left"]["pixels"])
    if timing == "simultaneous":
        assert np.array_equal(state, env.ale.getScreenRGB())  # the emulator's own frame
        assert np.array_equal(egocentric_frame(state, "left"), observations["left"]["pixels"])
    else:
        left = env.first_turn(arena_actions(60)["right"])
        assert np.array_equal(env.state(), env.ale.getScreenRGB())  # the emulator's own frame, mid-step
        assert np.array_equal(egocentric_frame(env.state(), "left"), left["pixels"])
        observations, *_ = env.second_turn(arena_actions(60)["left"])
        assert np.array_equal(env.state(), env.ale.getScreenRGB())
        assert np.array_equal(env.state(), observations["right"]["pixels"])
        state = env.state()
    state[:] = 0  # a copy: the caller's to change
    assert env.state().any()
    state_test(
        parallel_to_aec(PongArena(obs_type="dict", timing=timing)),
        PongArena(obs_type="dict", timing=timing),
        num_cycles=50,
    )


@pytest.mark.filterwarnings("ignore:PettingZoo in TorchRL is tested")
def test_torchrl_returns_the_arena_state() -> None:
    arena = PongArena(obs_type="dict")
    env = PettingZooWrapper(arena, return_state=True, seed=0)
    assert env.observation_spec["state"].shape == (210, 160, 3)
    rollout = env.rollout(10)
    states = rollout["next", "state"]
    assert states.shape == (10, 210, 160, 3) and states.dtype == torch.uint8
    assert torch.equal(states[-1], torch.as_tensor(arena.state()))
    assert torch.equal(states[-1], rollout["next", "right", "observation", "pixels"][-1, 0])
    env.close()


# -- Gymnasium ids -----------------------------------------------------------------------------------------------


def test_import_arena_registers_every_env_and_imports_no_world() -> None:
    script = (
        "import sys, arena, gymnasium\n"
        "assert 'arena.worlds' not in sys.modules, 'import arena imported the worlds'\n"
        "for env_id in ('arena/CartPendulum-v0', 'arena/PongVsCPU-v0'):\n"
        "    env = gymnasium.make(env_id)\n"
        "    env.reset(seed=0)\n"
        "    env.step(env.action_space.sample())\n"
        "    env.close()\n"
        "print(sorted(env_id for env_id in gymnasium.registry if env_id.startswith('arena/')))\n"
    )
    child = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, cwd=ROOT, timeout=300,
                           check=False)  # fmt: skip
    assert child.returncode == 0, child.stderr
    assert child.stdout.splitlines()[-1] == "['arena/CartPendulum-v0', 'arena/PongVsCPU-v0']"
