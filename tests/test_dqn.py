"""The TorchRL DQN player: real training on the real emulator, checkpoints, and the CLI."""

from __future__ import annotations

import json
import re

import pytest
import torch
from tensordict import TensorDict
from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer
from torchrl.modules import QValueActor

from agents import registry
from agents.base import CheckpointError
from agents.dqn.learner import DQNLearner
from agents.dqn.network import plain_forward
from agents.dqn.player import DQNPlayer
from agents.entrants import resolve
from agents.shipped import shipped_checkpoint
from agents.tasks.pong import FRAME_SIZE, FRAME_STACK
from arena.cli.app import app
from arena.core.errors import UserError
from tests.dqn_reference import torchrl_dqn
from tests.helpers import runner
from tournaments.competitions.training.config import training_config
from tournaments.competitions.training.loop import TrainingRun, train
from tournaments.play.match import play_match
from tournaments.play.rules import GameRules

SMALL = dict(learning_starts=100, batch_size=32, buffer_size=2_000, train_every=1, eps_steps=1_000)
SMALL_SPEC = "dqn(" + ",".join(f"{key}={value}" for key, value in SMALL.items()) + ")"


pytestmark = [pytest.mark.slow, pytest.mark.usefixtures("one_torch_thread")]


@pytest.fixture(scope="module")
def trained() -> TrainingRun:
    """A few hundred real steps against the Atari CPU (2-point games), evaluated once at the end, through
    the one trainer every learner uses."""
    config = training_config(SMALL_SPEC, "cpu", None, 300, seed=3, rules=GameRules(2), eval_every=10_000, eval_games=1)
    return train(config)


def test_training_keeps_its_transitions_in_a_torchrl_replay_buffer(trained: TrainingRun) -> None:
    core = trained.learner.core
    assert isinstance(core.buffer, TensorDictReplayBuffer)
    assert isinstance(core.buffer.storage, LazyTensorStorage)
    assert len(core.buffer) == core.steps == trained.steps >= 300


def test_a_dqn_started_from_a_checkpoint_refills_its_replay_buffer_before_it_updates() -> None:
    """The buffer is not saved: from a checkpoint (the shipped one, 1.6 million steps) the first update waits
    until it holds learning_starts transitions again, as from scratch, not the first minibatch of them (a
    league's first updates were on a few hundred transitions of its first steps)."""
    torch.manual_seed(0)  # the minibatches' draws, so the game (and its length) is the same each time
    spec = "dqn(learning_starts=100,batch_size=32,buffer_size=2000,train_every=1,eps_start=0,eps_end=0)"
    agent = registry.create(spec)
    agent.training = True
    (game,) = play_match(resolve(spec), resolve("cpu"), 1, seed=0, rules=GameRules(3), agents={"right": agent}).games
    assert agent.core.steps - agent.core.schedule_from == game.steps > 100
    assert agent.core.updates == game.steps - 100 + 1


def test_short_training_changes_the_network_and_anneals_epsilon(trained: TrainingRun) -> None:
    torch.manual_seed(3)  # the trainer seeds torch the same way before building its learner
    untrained = registry.create(SMALL_SPEC.replace("dqn(", "dqn(pretrained=false,"))
    networks = (player.core.network.state_dict().values() for player in (untrained, trained.learner))
    assert all(not torch.equal(before, after) for before, after in zip(*networks, strict=True))
    assert trained.learner.core.updates == trained.steps - SMALL["learning_starts"] + 1
    assert trained.learner.epsilon < 1.0
    kinds = [point.kind for point in trained.curve]
    assert kinds.count("eval") == 1 and kinds.count("train") == trained.episodes
    assert -2 <= trained.evaluations[-1].game_reward <= 2


def test_features_state_is_the_last_two_feature_vectors(trained: TrainingRun) -> None:
    step = trained.learner.core.buffer[10]
    assert step["observation"].shape == (2, 7)
    assert torch.equal(step["next", "observation"][0], step["observation"][1])


def test_checkpoint_round_trip_gives_identical_greedy_actions(trained: TrainingRun, tmp_path) -> None:
    """A loaded checkpoint has the saved network's Q-values and actions; its weights are a TorchRL
    QValueActor's state dict, which loads into one around the network."""
    path = tmp_path / "dqn.pt"
    core = trained.learner.core
    trained.learner.save(path)
    loaded = registry.create(f"dqn@{path}")
    assert isinstance(loaded, DQNPlayer)
    states = core.buffer[:300]["observation"]
    assert torch.equal(loaded.core.greedy_actions(states), core.greedy_actions(states))
    with torch.no_grad():
        assert torch.equal(loaded.core.network(states), core.network(states))
    actor = QValueActor(loaded.core.network, in_keys=["observation"], spec=loaded.core.action_spec)
    actor.load_state_dict(torch.load(path, weights_only=True)["q_network"])
    batch = TensorDict({"observation": states}, batch_size=[len(states)])
    assert torch.equal(actor(batch)["action"], core.greedy_actions(states))


def _loss_and_gradients(core: DQNLearner, loss: torch.Tensor) -> list[torch.Tensor]:
    core.optimizer.zero_grad()
    loss.backward()
    return [loss.detach(), *(parameter.grad.clone() for parameter in core.network.parameters())]


@pytest.mark.parametrize("loaded", [False, True])
def test_the_update_computes_torchrl_dqn_loss_bit_for_bit(trained: TrainingRun, tmp_path, loaded: bool) -> None:
    """The update's double-DQN loss (:mod:`agents.dqn.loss`) is DQNLoss's forward on the same minibatch and
    target parameters: the same loss and gradients to the last bit, with the target soft-updated away from
    the online network by training, and the online one again once a checkpoint is loaded."""
    core = trained.learner.core
    if loaded:
        trained.learner.save(tmp_path / "dqn.pt")
        core = registry.create(f"{SMALL_SPEC}@{tmp_path / 'dqn.pt'}").core
    batch = trained.learner.core.buffer.sample()
    loss = torchrl_dqn(core).loss
    torchrl = _loss_and_gradients(core, loss(batch.clone())["loss"])
    ours = _loss_and_gradients(core, core.loss(batch))
    assert all(torch.equal(a, b) for a, b in zip(torchrl, ours, strict=True))
    online, target = core.network.state_dict().values(), core.target.state_dict().values()
    assert all(torch.equal(a, b) for a, b in zip(online, target, strict=True)) == loaded


def test_the_loss_without_double_dqn_is_torchrl_dqn_loss_bit_for_bit(trained: TrainingRun) -> None:
    """With ``double_dqn=false`` the target network picks the next action too, as in DQNLoss."""
    torch.manual_seed(0)
    core = registry.create(SMALL_SPEC.replace("dqn(", "dqn(pretrained=false,double_dqn=false,")).core
    with torch.no_grad():
        for parameter in core.network.parameters():
            parameter.add_(torch.randn_like(parameter) * 0.1)  # the target stays where the network started
    batch = trained.learner.core.buffer.sample()
    loss = torchrl_dqn(core).loss
    torchrl = _loss_and_gradients(core, loss(batch.clone())["loss"])
    ours = _loss_and_gradients(core, core.loss(batch))
    assert all(torch.equal(a, b) for a, b in zip(torchrl, ours, strict=True))


@pytest.mark.parametrize("training", [True, False])
def test_choosing_actions_on_tensors_is_torchrl_exploration_bit_for_bit(trained: TrainingRun, training: bool) -> None:
    """The actions of :meth:`DQNLearner.choose` are those of TorchRL's ε-greedy actor (QValueActor, then
    EGreedyModule) while training, and of the QValueActor otherwise: the same actions from the same random
    draws, leaving the same generator state, at every ε."""
    core = trained.learner.core
    states = core.buffer[:64]["observation"]
    was, eps = core.training, core.eps.clone()
    explore = torchrl_dqn(core).explore
    core.training = training
    try:
        for epsilon in (1.0, 0.5, 0.05):
            core.eps.fill_(epsilon)
            explore[1].eps.data.fill_(epsilon)
            torch.manual_seed(7)
            module = explore if training else explore[0]
            torchrl = module(TensorDict({"observation": states}, batch_size=[len(states)]))["action"]
            after_torchrl = torch.random.get_rng_state()
            torch.manual_seed(7)
            assert torch.equal(core.choose(states), torchrl)
            assert torch.equal(torch.random.get_rng_state(), after_torchrl)
    finally:
        core.training = was
        core.eps.copy_(eps)


@pytest.mark.parametrize("frames", [1, 7])
def test_annealing_epsilon_is_torchrl_egreedy_step_bit_for_bit(frames: int) -> None:
    """ε after every call, through the anneal and past its end, is what ``EGreedyModule.step`` makes it."""
    ours = registry.create("dqn(pretrained=false,eps_steps=50)").core
    theirs = torchrl_dqn(ours).explore
    for _ in range(70 // frames + 2):
        ours.anneal(frames)
        theirs[1].step(frames)
        assert torch.equal(ours.eps, theirs[1].eps)
    assert ours.epsilon == pytest.approx(0.02)


def test_the_soft_update_is_torchrl_soft_update_bit_for_bit(trained: TrainingRun) -> None:
    """The update's target step (:func:`~agents.dqn.loss.soft_update`) is SoftUpdate's step: the same
    target parameters to the last bit, update after update, with the online network moving between them."""
    torch.manual_seed(0)
    core = registry.create(SMALL_SPEC.replace("dqn(", "dqn(pretrained=false,")).core
    core.buffer.extend(trained.learner.core.buffer[:200])
    torchrl = torchrl_dqn(core)
    loss, updater = torchrl.loss, torchrl.updater
    targets = loss.target_value_network_params
    theirs = [targets.get(key) for key in targets.keys(True, True)]
    for _ in range(5):
        core.update()
        updater.step()
        ours = list(core.target.parameters())
        assert all(torch.equal(a, b) for a, b in zip(theirs, ours, strict=True))
        assert not any(torch.equal(a, b) for a, b in zip(ours, core.network.parameters(), strict=True))


def test_a_minibatch_is_the_replay_buffers_sample_bit_for_bit(trained: TrainingRun) -> None:
    """The update's minibatch (the sampler's indices into the storage) is ``buffer.sample()``: the same rows
    from the same random draws, leaving the same generator state."""
    core = trained.learner.core
    torch.manual_seed(11)
    torchrl = core.buffer.sample()
    after_torchrl = torch.random.get_rng_state()
    torch.manual_seed(11)
    ours = core.sample()
    assert torch.equal(torch.random.get_rng_state(), after_torchrl)
    assert set(ours.keys(True, True)) == set(torchrl.keys(True, True))
    assert all(torch.equal(ours[key], torchrl[key]) for key in torchrl.keys(True, True))
    assert len(torch.unique(torchrl["observation"], dim=0)) > 1  # rows of a real buffer, not one row repeated


def test_the_plain_forward_is_the_networks_bit_for_bit(trained: TrainingRun) -> None:
    """The features MLP's plain forward gives the network's outputs and gradients to the last bit; the pixels
    CNN is called as the module it is."""
    network = trained.learner.core.network
    states = trained.learner.core.buffer[:64]["observation"]
    outputs = []
    for forward in (network, plain_forward(network)):
        network.zero_grad()
        values = forward(states)
        values.square().sum().backward()
        outputs.append([values.detach(), *(parameter.grad.clone() for parameter in network.parameters())])
    network.zero_grad()
    assert plain_forward(network) is not network
    assert all(torch.equal(a, b) for a, b in zip(*outputs, strict=True))
    cnn = registry.create("dqn(mode=pixels,pretrained=false)").core.network
    assert plain_forward(cnn) is cnn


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
def test_bad_checkpoints_raise_checkpoint_error(trained: TrainingRun, tmp_path, spec: str, message: str) -> None:
    names = ("missing", "corrupt", "json_agent", "other_torch", "features")
    paths = {name: tmp_path / f"{name}.pt" for name in names}
    torch.save({"format": "something-else", "weights": torch.zeros(3)}, paths["other_torch"])
    paths["corrupt"].write_bytes(b"\x80\x04 not a checkpoint")
    registry.create("tracker").save(paths["json_agent"])
    trained.learner.save(paths["features"])
    with pytest.raises(CheckpointError, match=re.escape(message)):
        registry.create(spec.format(**paths))


@pytest.mark.parametrize("spec", ["dqn(mode=rgb)", "dqn(batch_size=0)"])
def test_bad_parameters_are_user_errors(spec: str) -> None:
    with pytest.raises(UserError, match="dqn"):
        registry.create(spec)


def test_bad_checkpoint_on_the_command_line_is_one_line_and_exit_2(tmp_path) -> None:
    corrupt = tmp_path / "bad.pt"
    corrupt.write_text("garbage")
    result = runner.invoke(app, ["play", f"dqn@{corrupt}", "vs", "cpu", "--points", "1"])
    assert result.exit_code == 2
    assert "corrupt or not a torch checkpoint" in result.output
    assert "Traceback" not in result.output


def test_shipped_checkpoint_plays_from_the_command_line() -> None:
    shipped = shipped_checkpoint("pong", "dqn", "features")
    assert shipped is not None and shipped.is_file()
    result = runner.invoke(app, ["play", "dqn", "vs", "tracker", "--games", "1", "--points", "2"])
    assert result.exit_code == 0, result.output
    assert "dqn (right) vs tracker (left)" in result.output


def test_dqn_plays_the_left_side_of_the_two_player_arena() -> None:
    match = play_match(resolve("random"), resolve("dqn"), games=1, seed=0, rules=GameRules(1))
    assert match.games[0].points == {"right": 0, "left": 1}


def test_pixels_mode_stacks_four_grey_frames_and_learns() -> None:
    spec = "dqn(mode=pixels, pretrained=false, learning_starts=40, batch_size=4, buffer_size=100, train_every=1)"
    agent = registry.create(spec)
    play_match(resolve(spec), resolve("cpu"), games=1, seed=0, rules=GameRules(1), agents={"right": agent})
    assert agent.core.buffer[0]["observation"].shape == (FRAME_STACK, FRAME_SIZE, FRAME_SIZE)
    assert agent.core.buffer[0]["observation"].dtype == torch.uint8
    assert agent.core.updates == agent.core.steps - 40 + 1 > 0
    with pytest.raises(CheckpointError, match="no shipped dqn checkpoint for pixels in pong"):
        registry.create("dqn(mode=pixels)").reset()


def test_a_restored_checkpoint_goes_on_from_its_step_count_and_epsilon(trained: TrainingRun, tmp_path) -> None:
    path = tmp_path / "dqn.pt"
    trained.learner.save(path)
    restored = registry.create(f"{SMALL_SPEC}@fresh")
    restored.load(path)
    assert restored.core.steps == trained.learner.core.steps
    assert restored.epsilon == pytest.approx(trained.learner.epsilon, abs=1e-4)  # float32 sums vs one product


def test_a_training_run_from_a_checkpoint_anneals_its_own_epsilon_and_a_resumed_one_goes_on(
    trained: TrainingRun, tmp_path
) -> None:
    """A stage from a trained file explores from its own eps_start, not from where the file's steps left ε;
    a stopped stage restored from its stored checkpoint goes on with the stage's ε."""
    first = tmp_path / "first.pt"
    trained.learner.save(first)
    spec = SMALL_SPEC.replace("eps_steps=1000", "eps_start=0.3,eps_steps=1000")
    start = registry.create(f"{spec}@{first}")
    start.training = True
    assert start.epsilon == pytest.approx(0.3)
    stage = train(training_config(f"{spec}@{first}", "cpu", None, 100, seed=4, rules=GameRules(2), eval_every=0,
                                  eval_games=0))  # fmt: skip
    core = stage.learner.core
    assert core.schedule_from == trained.learner.core.steps and core.steps - core.schedule_from >= 100
    assert stage.learner.epsilon == pytest.approx(0.3 - 0.28 * (core.steps - core.schedule_from) / 1000, abs=1e-4)
    stored = tmp_path / "stage.pt"
    stage.learner.save(stored)
    resumed = registry.create(f"{spec}@{first}")
    resumed.training = True
    resumed.load(stored)
    assert resumed.core.steps == core.steps
    assert resumed.epsilon == pytest.approx(stage.learner.epsilon, abs=1e-4)


def test_dqn_trains_with_the_one_train_command_and_train_dqn_is_gone(tmp_path) -> None:
    out = tmp_path / "run"
    result = runner.invoke(app, ["train", SMALL_SPEC, "--steps", "120", "--points", "1", "--out", str(out)])
    assert result.exit_code == 0, result.output
    metadata = json.loads((out / "agent.json").read_text())
    assert metadata["steps"] >= 120 and metadata["training"]["eval_every"] == 25_000  # dqn's default
    registry.create(f"dqn@{out / 'agent.ckpt'}")
    assert runner.invoke(app, ["train-dqn", "--steps", "10"]).exit_code == 2
