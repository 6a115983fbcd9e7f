"""The TorchRL DQN player: real training on the real emulator, checkpoints, and the CLI."""

from __future__ import annotations

import json
import re
from collections.abc import Iterator

import pytest
import torch
from tensordict import TensorDict
from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer
from torchrl.modules import EGreedyModule, QValueActor
from torchrl.objectives import DQNLoss, SoftUpdate
from typer.testing import CliRunner

from agents import registry
from agents.base import CheckpointError
from agents.dqn import FRAME_SIZE, FRAME_STACK, DQNAgent, shipped_checkpoint
from arena.cli.app import app
from arena.core.errors import UserError
from tournaments.competitions.dqn_training import TrainResult, train_dqn
from tournaments.play.match import play_match

SMALL = dict(learning_starts=100, batch_size=32, buffer_size=2_000, train_every=1, eps_steps=1_000)


@pytest.fixture(scope="module", autouse=True)
def one_torch_thread() -> Iterator[None]:
    """One intra-op thread, as the training command uses: small networks on a shared CPU run fastest."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


@pytest.fixture(scope="module")
def trained() -> TrainResult:
    """A few hundred real steps against the Atari CPU (2-point games), evaluated once at the end."""
    return train_dqn(300, seed=3, eval_every=10_000, eval_games=1, points_to_win=2, agent_params=SMALL)


def test_training_is_built_from_torchrl_parts(trained: TrainResult) -> None:
    agent = trained.agent
    assert isinstance(agent.actor, QValueActor)
    assert isinstance(agent.explore[1], EGreedyModule)
    assert isinstance(agent.loss, DQNLoss) and agent.loss.delay_value and agent.loss.double_dqn
    assert isinstance(agent.buffer, TensorDictReplayBuffer)
    assert isinstance(agent.buffer._storage, LazyTensorStorage)
    assert isinstance(agent.target_updater, SoftUpdate)
    assert len(agent.buffer) == agent.steps == trained.steps >= 300


def test_short_training_changes_the_network_and_anneals_epsilon(trained: TrainResult) -> None:
    torch.manual_seed(3)  # train_dqn seeds torch the same way before building its agent
    untrained = DQNAgent(pretrained=False, **SMALL)
    changed = [
        not torch.equal(before, after)
        for before, after in zip(
            untrained.actor.state_dict().values(), trained.agent.actor.state_dict().values(), strict=True
        )
    ]
    assert all(changed)
    assert trained.agent.updates == trained.steps - SMALL["learning_starts"] + 1
    assert trained.agent.epsilon < 1.0
    kinds = [point.kind for point in trained.curve]
    assert kinds.count("eval") == 1 and kinds.count("train") == trained.games
    assert trained.final_eval_reward is not None and -2 <= trained.final_eval_reward <= 2


def test_features_state_is_the_last_two_feature_vectors(trained: TrainResult) -> None:
    step = trained.agent.buffer[10]
    assert step["observation"].shape == (2, 7)
    assert torch.equal(step["next", "observation"][0], step["observation"][1])


def test_checkpoint_round_trip_gives_identical_greedy_actions(trained: TrainResult, tmp_path) -> None:
    path = tmp_path / "dqn.pt"
    trained.agent.save(path)
    loaded = registry.create(f"dqn@{path}")
    assert isinstance(loaded, DQNAgent)
    states = trained.agent.buffer[:300]["observation"]
    assert torch.equal(loaded.greedy_actions(states), trained.agent.greedy_actions(states))
    batch = TensorDict({"observation": states}, batch_size=[len(states)])
    assert torch.equal(loaded.actor(batch.clone())["action_value"], trained.agent.actor(batch.clone())["action_value"])


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        ("dqn@{missing}", "does not exist"),
        ("dqn@{corrupt}", "corrupt or not a torch checkpoint"),
        ("dqn@{json_agent}", "corrupt or not a torch checkpoint"),
        ("dqn@{other_torch}", "not a dqn checkpoint"),
        ("dqn(mode=pixels)@{features}", "not a dqn(mode=pixels"),
        ("dqn(hidden=64)@{features}", "not a dqn(mode=features, hidden=64, history=2)"),
        ("dqn(history=1)@{features}", "not a dqn(mode=features, hidden=128, history=1)"),
    ],
)
def test_bad_checkpoints_raise_checkpoint_error(trained: TrainResult, tmp_path, spec: str, message: str) -> None:
    names = ("missing", "corrupt", "json_agent", "other_torch", "features")
    paths = {name: tmp_path / f"{name}.pt" for name in names}
    torch.save({"format": "something-else", "weights": torch.zeros(3)}, paths["other_torch"])
    paths["corrupt"].write_bytes(b"\x80\x04 not a checkpoint")
    registry.create("tracker").save(paths["json_agent"])
    trained.agent.save(paths["features"])
    with pytest.raises(CheckpointError, match=re.escape(message)):
        registry.create(spec.format(**paths))


@pytest.mark.parametrize("spec", ["dqn(mode=rgb)", "dqn(batch_size=0)"])
def test_bad_parameters_are_user_errors(spec: str) -> None:
    with pytest.raises(UserError, match="dqn"):
        registry.create(spec)


def test_bad_checkpoint_on_the_command_line_is_one_line_and_exit_2(tmp_path) -> None:
    corrupt = tmp_path / "bad.pt"
    corrupt.write_text("garbage")
    result = CliRunner().invoke(app, ["play", f"dqn@{corrupt}", "vs", "cpu", "--points", "1"])
    assert result.exit_code == 2
    assert "corrupt or not a torch checkpoint" in result.output
    assert "Traceback" not in result.output


def test_shipped_checkpoint_plays_from_the_command_line() -> None:
    assert shipped_checkpoint("features").is_file()
    result = CliRunner().invoke(app, ["play", "dqn", "vs", "tracker", "--games", "1", "--points", "2"])
    assert result.exit_code == 0, result.output
    assert "dqn (right) vs tracker (left)" in result.output


def test_dqn_plays_the_left_side_of_the_two_player_arena() -> None:
    match = play_match("tracker", "dqn", games=1, seed=0, points_to_win=1)
    assert max(match.games[0].points.values()) == 1


def test_pixels_mode_stacks_four_grey_frames_and_learns() -> None:
    agent = DQNAgent(mode="pixels", pretrained=False, learning_starts=40, batch_size=4, buffer_size=100, train_every=1)
    play_match("dqn(mode=pixels)", "cpu", games=1, seed=0, points_to_win=1, agents={"right": agent})
    assert agent.buffer[0]["observation"].shape == (FRAME_STACK, FRAME_SIZE, FRAME_SIZE)
    assert agent.buffer[0]["observation"].dtype == torch.uint8
    assert agent.updates == agent.steps - 40 + 1 > 0
    with pytest.raises(CheckpointError, match="no shipped dqn checkpoint for mode 'pixels'"):
        DQNAgent(mode="pixels").reset()


def test_train_command_writes_checkpoints_curve_and_metadata(tmp_path) -> None:
    out = tmp_path / "run"
    args = ["train-dqn", "--steps", "150", "--seed", "1", "--out", str(out), "--points", "1", "--eval-games", "1"]
    result = CliRunner().invoke(app, [*args, "--learning-starts", "50", "--batch-size", "16"])
    assert result.exit_code == 0, result.output
    for name in ("dqn_final.pt", "dqn_final.json", "dqn_best.pt", "dqn_best.json", "learning_curve.csv"):
        assert (out / name).is_file(), name
    assert (out / "learning_curve.png").read_bytes()[:4] == b"\x89PNG"
    metadata = json.loads((out / "dqn_best.json").read_text())
    assert metadata["seed"] == 1 and metadata["steps"] >= 150 and metadata["mode"] == "features"
    assert metadata["command"] and metadata["arena_version"]
    assert -1 <= metadata["eval_reward"] <= 1
    registry.create(f"dqn@{out / 'dqn_best.pt'}")
    again = CliRunner().invoke(app, args)
    assert again.exit_code == 2 and "already exists" in again.output


def test_arena_train_dqn_takes_steps_and_writes_the_same_outputs(tmp_path) -> None:
    out = tmp_path / "run"
    result = CliRunner().invoke(
        app, ["train", "dqn", "--vs", "cpu", "--steps", "100", "--points", "1", "--out", str(out)]
    )
    assert result.exit_code == 0, result.output
    assert (out / "dqn_final.pt").is_file() and (out / "learning_curve.csv").is_file()
    refused = CliRunner().invoke(app, ["train", "mprl", "--steps", "100", "--out", str(tmp_path / "other")])
    assert refused.exit_code == 2 and "--steps is for dqn" in refused.output
