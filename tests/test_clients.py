"""Every client as it is, with its own code and no adapter of ours, on the real emulator: Gymnasium's image
wrappers, Atari preprocessing and ``utils.play``, SB3's ``AtariWrapper`` and PPO, PettingZoo's API test of
:mod:`arena.pong_v0`, SuperSuit's image wrappers and frame skip, and TorchRL's wrappers and collector. Each line
of the README's "use it from" section is one of these tests' envs, written as the README writes it."""

from __future__ import annotations

import cv2
import gymnasium
import numpy as np
import pytest
import torch
from gymnasium.utils.env_checker import check_env
from gymnasium.wrappers import AtariPreprocessing, FrameStackObservation, GrayscaleObservation, ResizeObservation
from pettingzoo.test import api_test, parallel_api_test
from stable_baselines3 import PPO
from stable_baselines3.common.atari_wrappers import AtariWrapper
from supersuit import color_reduction_v0, frame_skip_v0, frame_stack_v1, resize_v1
from torchrl.collectors import Collector
from torchrl.envs import GymEnv, ParallelEnv, check_env_specs
from torchrl.envs.libs.pettingzoo import PettingZooWrapper

import arena  # noqa: F401  (registers arena/PongVsCPU-v0)
from arena import pong_v0
from arena.worlds.pong.observation import OBS_TYPES, egocentric_frame
from arena.worlds.pong.scoreboard import DEFAULT_MAX_STEPS
from arena.worlds.pong.two_player import PongArena
from arena.worlds.pong.vs_cpu import PongVsCPU

pytestmark = [
    pytest.mark.slow,
    pytest.mark.usefixtures("one_torch_thread"),
    pytest.mark.filterwarnings("ignore:PettingZoo in TorchRL is tested"),
    # PettingZoo's recommendation of numbered agent names: the arena's are its seats, "right" and "left"
    pytest.mark.filterwarnings("ignore:We recommend agents to be named"),
]
STEPS = 300


def cpu_action(step: int) -> int:
    """Stay, up, down, each held three steps: the CPU scores within a few hundred steps."""
    return (step // 3) % 3


def play(env: gymnasium.Env, steps: int = STEPS) -> tuple[list, list[float]]:
    """``steps`` steps of a Gymnasium env from seed 0 (a new game after each end); its observations and
    rewards."""
    observation, _ = env.reset(seed=0)
    observations, rewards = [observation], []
    for step in range(steps):
        observation, reward, terminated, truncated, _ = env.step(cpu_action(step))
        observations.append(observation)
        rewards.append(float(reward))
        if terminated or truncated:
            observations.append(env.reset()[0])
    return observations, rewards


def play_parallel(env, steps: int = STEPS) -> list[dict]:
    """``steps`` steps of a PettingZoo parallel env from seed 0, both paddles moving; its observations."""
    observations, _ = env.reset(seed=0)
    seen = [observations]
    for step in range(steps):
        observations, _, terminations, truncations, _ = env.step({"right": cpu_action(step), "left": (step // 7) % 3})
        seen.append(observations)
        assert not any(terminations.values()) and not any(truncations.values())
    return seen


# -- the observation types ----------------------------------------------------------------------------------------


@pytest.mark.parametrize("obs_type", OBS_TYPES)
def test_the_registered_id_takes_every_obs_type_and_passes_the_env_checker(obs_type: str) -> None:
    env = gymnasium.make("arena/PongVsCPU-v0", obs_type=obs_type)
    assert env.observation_space == PongVsCPU(obs_type=obs_type).observation_space
    check_env(env.unwrapped, skip_render_check=True)
    env.close()


def test_the_default_observation_is_the_rgb_frame_and_the_grayscale_one_the_ales() -> None:
    """The right player's frame is the emulator's own, in colour and in the ALE's grayscale; the left
    player's is the egocentric mirror of the same court."""
    assert gymnasium.make("arena/PongVsCPU-v0").observation_space == gymnasium.spaces.Box(
        0, 255, (210, 160, 3), np.uint8
    )
    cpu = PongVsCPU(obs_type="grayscale")
    assert cpu.observation_space == gymnasium.spaces.Box(0, 255, (210, 160), np.uint8)
    observation = play(cpu, 60)[0][-1]
    assert np.array_equal(observation, cpu.ale.getScreenGrayscale())
    for obs_type in ("rgb", "grayscale"):
        env = PongArena(obs_type=obs_type, timing="simultaneous")  # both players see the court the step ends on
        observations = play_parallel(env, 60)[-1]
        frame, left = env.ale.getScreenRGB(), egocentric_frame(env.ale.getScreenRGB(), "left")
        if obs_type == "grayscale":
            frame, left = env.ale.getScreenGrayscale()[..., 0], cv2.cvtColor(left, cv2.COLOR_RGB2GRAY)
        assert np.array_equal(observations["right"], frame) and np.array_equal(observations["left"], left)
        assert not np.array_equal(observations["right"], observations["left"])


def test_a_frame_type_without_pixels_and_an_unknown_type_are_refused() -> None:
    with pytest.raises(ValueError, match="pixels=False only goes with 'dict'"):
        PongArena(obs_type="rgb", pixels=False)
    with pytest.raises(ValueError, match="obs_type must be one of"):
        PongVsCPU(obs_type="ram")


# -- ALE's conventions ------------------------------------------------------------------------------------------


def test_the_spec_caps_an_episode_where_the_env_does() -> None:
    """The registered cap is the env's own, and TimeLimit counts the steps as the env does: with a cap of
    40 both truncate on the 40th step, which the info says is the step cap's."""
    assert gymnasium.make("arena/PongVsCPU-v0").spec.max_episode_steps == DEFAULT_MAX_STEPS
    assert PongVsCPU().scoreboard.max_steps == DEFAULT_MAX_STEPS
    env = gymnasium.make("arena/PongVsCPU-v0", obs_type="features", max_steps=40, max_episode_steps=40)
    env.reset(seed=0)
    for step in range(40):
        _, _, terminated, truncated, info = env.step(cpu_action(step))
        assert truncated == (step == 39) and not terminated
    assert info["truncated_by_step_cap"] and info["steps"] == 40
    assert PongArena(max_cycles=40).scoreboard.max_steps == 40


def test_atari_preprocessing_runs_with_the_envs_own_frame_skip() -> None:
    """Gymnasium's Atari preprocessing (no-op starts, 84×84 grayscale) reads the ALE's screen: the frame the
    player sees, every fourth emulator frame."""
    env = AtariPreprocessing(gymnasium.make("arena/PongVsCPU-v0"), frame_skip=1)
    assert env.unwrapped.get_action_meanings() == ["NOOP", "UP", "DOWN"]
    observations, rewards = play(env)
    assert observations[-1].shape == (84, 84) and env.observation_space.contains(observations[-1])
    inner = env.unwrapped
    resized = cv2.resize(inner.ale.getScreenGrayscale(), (84, 84), interpolation=cv2.INTER_AREA)
    assert np.array_equal(observations[-1], resized)
    assert -1.0 in rewards  # the CPU scored: the game was played through the wrapper


def test_atari_preprocessing_skips_the_frames_of_an_env_of_one_frame_a_step() -> None:
    """Gymnasium's recipe for an ALE env, ``frame_skip=1`` in the env and 4 in the wrapper (which reads
    ``unwrapped._frameskip`` and max-pools the last two frames): the env's step is one emulator frame, as
    ALE's ``frameskip=1`` is, and each of the wrapper's steps is four of them."""
    one = PongVsCPU(obs_type="features", frame_skip=1)
    one.reset(seed=0)
    frame = one.ale.getEpisodeFrameNumber()
    one.step(0)
    assert one.ale.getEpisodeFrameNumber() == frame + 1
    env = AtariPreprocessing(gymnasium.make("arena/PongVsCPU-v0", frame_skip=1), frame_skip=4, noop_max=0)
    observations, rewards = play(env)
    assert observations[-1].shape == (84, 84) and env.observation_space.contains(observations[-1])
    assert env.unwrapped.scoreboard.steps == 4 * STEPS  # no game ends in 1200 frames
    assert -1.0 in rewards


def test_pong_vs_cpu_clones_and_restores_its_state_as_the_arena_does() -> None:
    """A search client's use: save the game, play on, go back and play the same moves again, in the same env
    or another: the same observations and rewards (the emulator, its last move and the score come back)."""
    env = gymnasium.make("arena/PongVsCPU-v0", obs_type="features").unwrapped
    env.reset(seed=0)
    for step in range(100):
        env.step(cpu_action(step))
    saved = env.clone_state()
    ahead = [env.step(cpu_action(step))[:2] for step in range(200)]
    other = PongVsCPU(obs_type="features")
    other.reset(seed=1)
    for again in (env, other):
        again.restore_state(saved)
        replayed = [again.step(cpu_action(step))[:2] for step in range(200)]
        assert all(np.array_equal(a[0], b[0]) and a[1] == b[1] for a, b in zip(ahead, replayed, strict=True))
    assert -1.0 in [reward for _, reward in ahead]


def test_every_pong_env_names_its_actions_and_gymnasiums_play_reads_their_keys(monkeypatch) -> None:
    """``get_action_meanings`` and ``get_keys_to_action`` on each Pong env; ``gymnasium.utils.play`` (on
    SDL's dummy video driver) plays stay until ``w`` is held, then up, then stay again."""
    for env in (gymnasium.make("arena/PongVsCPU-v0"), PongArena(), pong_v0.env(), pong_v0.raw_env()):
        assert env.unwrapped.get_action_meanings() == ["NOOP", "UP", "DOWN"]
        assert env.unwrapped.get_keys_to_action() == {("e",): 0, ("w",): 1, ("s",): 2}
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    import pygame
    from gymnasium.utils.play import play as play_by_hand

    actions: list[int] = []
    events = {
        5: pygame.event.Event(pygame.KEYDOWN, key=pygame.K_w),
        10: pygame.event.Event(pygame.KEYUP, key=pygame.K_w),
        15: pygame.event.Event(pygame.QUIT),
    }

    def press(_obs: object, _next: object, action: int, *_step: object) -> None:
        """After the 5th step ``w`` is pressed, after the 10th released, and the 15th quits."""
        actions.append(action)
        if len(actions) in events:
            pygame.event.post(events[len(actions)])

    play_by_hand(gymnasium.make("arena/PongVsCPU-v0", render_mode="rgb_array"), fps=1000, callback=press, seed=0)
    assert actions == [0] * 5 + [1] * 5 + [0] * 5


def test_sb3s_atari_wrapper_runs_with_the_envs_own_frame_skip() -> None:
    env = AtariWrapper(gymnasium.make("arena/PongVsCPU-v0"), frame_skip=1)
    observations, rewards = play(env)
    assert observations[-1].shape == (84, 84, 1) and env.observation_space.contains(observations[-1])
    assert set(rewards) <= {-1.0, 0.0, 1.0} and -1.0 in rewards


def test_sb3_ppo_learns_on_the_features() -> None:
    model = PPO("MlpPolicy", gymnasium.make("arena/PongVsCPU-v0", obs_type="features"), n_steps=128, batch_size=64,
                n_epochs=1, seed=0, device="cpu")  # fmt: skip
    before = [parameter.detach().clone() for parameter in model.policy.parameters()]
    model.learn(256)
    assert model.num_timesteps == 256
    assert any(not torch.equal(a, b) for a, b in zip(before, model.policy.parameters(), strict=True))


# -- Gymnasium's image wrappers -----------------------------------------------------------------------------------


def test_gymnasiums_image_wrappers_chain_on_the_frame() -> None:
    env = FrameStackObservation(
        ResizeObservation(GrayscaleObservation(gymnasium.make("arena/PongVsCPU-v0")), (84, 84)), stack_size=4
    )
    observations, rewards = play(env)
    assert observations[-1].shape == (4, 84, 84) and env.observation_space.contains(observations[-1])
    assert not np.array_equal(observations[-1][0], observations[-1][-1])  # the court moves from frame to frame
    assert -1.0 in rewards


# -- PettingZoo and SuperSuit ---------------------------------------------------------------------------------


def test_pong_v0_makes_the_arena_as_pettingzoo_makes_its_envs() -> None:
    api_test(pong_v0.env(), num_cycles=200)
    parallel_api_test(pong_v0.parallel_env(obs_type="features"), num_cycles=200)
    assert isinstance(pong_v0.raw_env().arena, PongArena) and pong_v0.env().unwrapped.arena.obs_type == "rgb"


def test_supersuits_image_wrappers_chain_on_the_frames() -> None:
    env = frame_stack_v1(resize_v1(color_reduction_v0(pong_v0.parallel_env(), "full"), 84, 84), 4)
    seen = play_parallel(env)
    for side in ("right", "left"):
        assert seen[-1][side].shape == (84, 84, 4) and env.observation_space(side).contains(seen[-1][side])
    assert not np.array_equal(seen[-1]["right"], seen[-1]["left"])  # each player's own, egocentric frame


def test_supersuits_frame_skip_draws_its_skips_from_the_arenas_generator() -> None:
    """``frame_skip_v0`` repeats each step 2 to 4 times, drawn from the env's ``np_random``, which a seeded
    reset seeds: two arenas from one seed skip alike."""

    def steps() -> list[int]:
        env = frame_skip_v0(pong_v0.parallel_env(obs_type="features"), (2, 4))
        env.reset(seed=0)
        return [int(env.step({"right": cpu_action(step), "left": 0})[4]["right"]["steps"]) for step in range(60)]

    counted = steps()
    skips = np.diff([0, *counted])
    assert set(skips) == {2, 3, 4} and counted == steps()


# -- TorchRL -------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("return_state", [False, True])
def test_torchrl_wraps_the_parallel_arena(return_state: bool) -> None:
    """Its infos become tensors (the points, steps and the step cap's flag), every step's."""
    arena_env = pong_v0.parallel_env()
    env = PettingZooWrapper(arena_env, return_state=return_state, seed=0)
    check_env_specs(env)
    rollout = env.rollout(STEPS)
    assert rollout["next", "right", "observation"].shape == (STEPS, 1, 210, 160, 3)
    info = rollout["next", "left", "info"]
    assert torch.equal(info["steps"][:, 0], torch.arange(1, STEPS + 1, dtype=torch.float32))
    assert info["opponent_points"][-1, 0] == arena_env.scoreboard.points["right"]
    assert info["points"][-1, 0] == arena_env.scoreboard.points["left"]
    if return_state:
        assert torch.equal(rollout["next", "state"][-1], torch.as_tensor(arena_env.state()))
    env.close()


def test_torchrl_wraps_the_arena_in_turns_with_a_mask() -> None:
    env = PettingZooWrapper(pong_v0.env(obs_type="features"), use_mask=True, seed=0)
    check_env_specs(env)
    rollout = env.rollout(2 * STEPS)
    masks = rollout["right", "mask"][:, 0], rollout["left", "mask"][:, 0]
    assert masks[0].sum() == masks[1].sum() == STEPS and not (masks[0] & masks[1]).any()  # one player a turn
    assert rollout["next", "right", "observation"].shape == (2 * STEPS, 1, 7)
    env.close()


def test_torchrl_collects_from_two_arenas_in_worker_processes() -> None:
    env = ParallelEnv(2, lambda: PettingZooWrapper(pong_v0.parallel_env(obs_type="features")))
    collector = Collector(env, None, frames_per_batch=2 * 100, total_frames=2 * STEPS)
    batches = list(collector)
    collector.shutdown()
    assert len(batches) == 3 and batches[-1]["next", "right", "observation"].shape == (2, 100, 1, 7)


def test_torchrl_collects_from_the_gym_env_with_its_infos() -> None:
    env = GymEnv("arena/PongVsCPU-v0", obs_type="features").auto_register_info_dict()
    check_env_specs(env)
    collector = Collector(env, None, frames_per_batch=100, total_frames=STEPS)
    batches = list(collector)
    collector.shutdown()
    assert len(batches) == 3 and batches[-1]["next", "observation"].shape == (100, 7)
    steps = torch.cat([batch["next", "steps"] for batch in batches])  # one game: the CPU needs longer to win
    assert steps.dtype == torch.int64 and torch.equal(steps.flatten(), torch.arange(1, STEPS + 1))
