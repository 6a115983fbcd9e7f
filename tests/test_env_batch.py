"""The envs of a batch of games in a worker process (:class:`~tournaments.play.env_batch.WorkerEnvs`), on the
real emulator: the games it plays are those of the envs in this process, two groups taking turns learn
bit for bit as they do in this process, and a worker that raises, dies or goes silent is an error here,
not a hang, with no process left behind."""

from __future__ import annotations

import multiprocessing
import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import closing
from functools import partial
from pathlib import Path

import numpy as np
import pytest
import torch

from agents import registry
from arena.core.seeds import derive_seed, seed_torch
from tournaments.play.batch import Seating, play_seated_games
from tournaments.play.env_batch import EnvBatch, EnvWorkerError, LocalEnvs, WorkerEnvs
from tournaments.play.envs import make_pendulum_env, make_pong_env
from tournaments.play.game import EndedGame
from tournaments.play.players import OnePerGame, Seated
from tournaments.play.rules import GameRules

# untrained (seeded) networks; FROZEN: ε = 0 and no update within the run, every game played greedily
FROZEN = "dqn(eps_start=0,eps_end=0,learning_starts=1000000,batch_size=32,buffer_size=5000)@fresh"
SMALL = "dqn(learning_starts=100,batch_size=32,buffer_size=4000,eps_steps=1000)@fresh"


pytestmark = pytest.mark.usefixtures("one_torch_thread")


@pytest.fixture(autouse=True)
def no_worker_left() -> Iterator[None]:
    """Every test ends with its workers ended (and reaped)."""
    yield
    assert multiprocessing.active_children() == []


def _make_env(opponent: str, points: int = 1):
    return partial(make_pong_env, GameRules(points, 20_000), opponent == "cpu", pixels=False)


def _play(envs: EnvBatch, spec: str, opponent: str, steps: int, groups: int, seed: int = 0):
    """Games seeded ``derive_seed(seed, i)`` while fewer than ``steps`` env steps are played, by a learner
    built right after seeding torch with ``seed``; the games by index (game reward, steps) and the learner's
    core."""
    seed_torch(seed)
    learner = registry.create(spec)
    learner.training = True
    games: dict[int, tuple[float, int]] = {}

    def on_game(ended: EndedGame) -> None:
        games[ended.index] = (ended.game.rewards["right"], ended.game.steps)

    rival = None if opponent == "cpu" else OnePerGame([registry.create(opponent) for _ in range(len(envs))])

    def next_seating(started: int, played: int) -> Seating | None:
        return Seating(derive_seed(seed, started), None, "right", rival) if played < steps else None

    with closing(envs):
        sides = ("right",) if rival is None else ("right", "left")
        play_seated_games(envs, sides, learner.batch(len(envs)), next_seating, on_game, groups=groups)
    return games, learner.core


class _Recording:
    """A side of the batch that answers with its tag and keeps what it is handed."""

    def __init__(self, tag: int, training: bool) -> None:
        self.tag, self.training = tag, training
        self.calls: list[tuple[str, list[int]]] = []

    def reset(self, env: int, seed: int | None) -> None:
        self.calls.append(("reset", [env]))

    def act(self, envs, observations):
        self.calls.append(("act", list(envs)))
        return [self.tag * 10 + observation for observation in observations]

    def learn(self, envs, transitions):
        self.calls.append(("learn", list(envs)))

    def stats(self, env: int) -> dict[str, float]:
        return {"tag": float(self.tag)}


def test_a_seated_side_hands_each_player_its_own_slots_in_one_call():
    learner, opponent = _Recording(1, training=True), _Recording(2, training=False)
    side = Seated(4)
    for slot, player in enumerate([learner, opponent, learner, opponent]):
        side.seat(slot, player)
    assert side.act([3, 0, 2], [5, 6, 7]) == [25, 16, 17]  # each answer in its slot's place
    side.learn([0, 1, 2, 3], [None] * 4)
    assert learner.calls == [("act", [0, 2]), ("learn", [0, 2])] and opponent.calls == [("act", [3])]
    assert side.training and side.stats(1) == {"tag": 2.0}
    with pytest.raises(RuntimeError, match="no player is seated in slot 1"):
        Seated(2).reset(1, 0)


@pytest.mark.slow
@pytest.mark.parametrize("opponent", ["cpu", "tracker"])
def test_the_worker_plays_the_games_the_envs_in_this_process_play(opponent):
    """A greedy frozen learner: the same games, seed by seed, whether all games step here in one batch or
    in a worker in two groups taking turns."""
    local, _ = _play(LocalEnvs([_make_env(opponent)() for _ in range(4)]), FROZEN, opponent, 800, groups=1)
    worker, _ = _play(WorkerEnvs(_make_env(opponent), 4), FROZEN, opponent, 800, groups=2)
    assert worker == local and len(local) >= 6


@pytest.mark.slow
def test_two_groups_in_a_worker_learn_bit_for_bit_as_two_groups_in_this_process():
    """A learning DQN (ε-greedy, updates from step 100 on): the same games, and the same network, replay
    buffer and step count to the last bit, as the two groups taking turns with the envs here; where the
    envs step changes nothing but the wall time."""
    local_games, local = _play(LocalEnvs([_make_env("cpu")() for _ in range(5)]), SMALL, "cpu", 700, groups=2)
    worker_games, worker = _play(WorkerEnvs(_make_env("cpu"), 5), SMALL, "cpu", 700, groups=2)
    assert worker_games == local_games
    assert worker.steps == local.steps >= 700 and worker.updates == local.updates > 0
    for a, b in zip(local.network.state_dict().values(), worker.network.state_dict().values(), strict=True):
        assert torch.equal(a, b)
    assert (worker.buffer[:] == local.buffer[:]).all()


@pytest.mark.slow
def test_one_group_is_the_loop_of_one_batch_of_all_games():
    """With one group the steps are those of one batch; with two the learner's acts and updates interleave
    otherwise (other numbers), but each group still learns from every step it plays."""
    one_games, one = _play(LocalEnvs([_make_env("cpu")() for _ in range(4)]), SMALL, "cpu", 700, groups=1)
    two_games, two = _play(LocalEnvs([_make_env("cpu")() for _ in range(4)]), SMALL, "cpu", 700, groups=2)
    assert one.updates == len(range(100, one.steps + 1, 4)) and two.updates == len(range(100, two.steps + 1, 4))
    assert len(one.buffer) == one.steps == sum(steps for _, steps in one_games.values())
    assert len(two.buffer) == two.steps == sum(steps for _, steps in two_games.values())


def test_an_env_that_raises_in_the_worker_raises_here_with_its_traceback():
    with closing(WorkerEnvs(_make_env("cpu"), 2)) as envs:
        envs.reset(0, seed=1)
        envs.step_async([0], [{"left": 1}])  # the single-player env wants the right side's action
        with pytest.raises(EnvWorkerError, match=r"(?s)an env raised in the env worker.*ValueError: a step takes"):
            envs.step_wait()


def test_envs_that_cannot_be_built_raise_from_the_constructor():
    with pytest.raises(EnvWorkerError, match="max_steps must be a whole number of at least 1, got 0"):
        WorkerEnvs(partial(make_pendulum_env, 0), 1)


def test_a_killed_worker_is_an_error_not_a_hang():
    with closing(WorkerEnvs(_make_env("cpu"), 2)) as envs:
        envs.reset(0, seed=1)
        envs.step_async([0], [{"right": 0}])
        assert envs.pid is not None
        os.kill(envs.pid, signal.SIGKILL)
        started = time.perf_counter()
        with pytest.raises(EnvWorkerError, match=r"env worker (died|is gone)"):
            envs.step_wait()
            envs.reset(1, seed=2)  # a step answered before the kill: the next request finds it dead
        assert time.perf_counter() - started < 10


def test_a_silent_worker_is_an_error_after_the_timeout_and_is_killed():
    with closing(WorkerEnvs(_make_env("cpu"), 1, timeout_s=1.0)) as envs:
        envs.reset(0, seed=1)
        assert envs.pid is not None
        os.kill(envs.pid, signal.SIGSTOP)
        envs.step_async([0], [{"right": 0}])
        with pytest.raises(EnvWorkerError, match="sent nothing for 1 s"):
            envs.step_wait()


def test_a_loop_that_raises_ends_its_worker():
    """A callback raising mid-run (a Ctrl-C, a full disk) leaves a step in flight; closing still ends the
    worker (checked by the autouse fixture)."""

    def stop(_: EndedGame) -> None:
        raise KeyboardInterrupt

    seed_torch(0)
    learner = registry.create(FROZEN)
    with pytest.raises(KeyboardInterrupt), closing(WorkerEnvs(_make_env("cpu"), 4)) as envs:
        play_seated_games(
            envs, ("right",), learner.batch(4), lambda started, _: Seating(started, None, "right", None), stop, groups=2
        )


# a main process that starts a worker, says its pid, and waits to be killed
KILLED_MAIN = """
from functools import partial
import time
from tournaments.play.env_batch import WorkerEnvs
from tournaments.play.envs import make_pong_env
from tournaments.play.game import EndedGame
from tournaments.play.players import OnePerGame, Seated
from tournaments.play.rules import DEFAULT_RULES
if __name__ == "__main__":
    envs = WorkerEnvs(partial(make_pong_env, DEFAULT_RULES, True, pixels=False), 1)
    print(envs.pid, flush=True)
    time.sleep(600)
"""


def _running(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(") ", 1)[1][0] != "Z"
    except FileNotFoundError:
        return False


def test_a_worker_whose_main_process_is_killed_ends_on_its_own(tmp_path):
    script = tmp_path / "main.py"
    script.write_text(KILLED_MAIN)
    main = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.PIPE, text=True)
    try:
        assert main.stdout is not None
        worker = int(main.stdout.readline())
        assert _running(worker)
    finally:
        main.kill()
        main.wait()
    deadline = time.monotonic() + 10
    while _running(worker) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not _running(worker)


def test_a_game_starts_from_its_opening_in_a_worker_as_in_this_process():
    opening = {"opening": {"moves": [[1, 2]] * 8}}  # both paddles moved
    local = LocalEnvs([_make_env("tracker")()])
    with closing(WorkerEnvs(_make_env("tracker"), 1)) as worker, closing(local):
        here, there = local.reset(0, 5, opening)[0], worker.reset(0, 5, opening)[0]
        power_on = local.reset(0, 5)[0]
    assert np.array_equal(here["right"]["features"], there["right"]["features"])
    assert not np.array_equal(here["right"]["features"], power_on["right"]["features"])
