"""The arena's observations are exactly those of the original per-step path, however they are built.

A real game (fixed seed, actions fixed by a seeded generator and by a tracker on the *reference*
features, so they do not depend on the code under test) is replayed through :class:`PongArena` while a
reference built here from the emulator's full RGB frame of every step (the original perception and the
whole-frame mirror and colour swap) runs beside it: features and pixels of both sides, rewards, infos
and episode ends must be equal step by step. Pixels are read at different times — at once, one step
later, or never — because a lazily built frame must be the frame of its own step whenever it is read.
``tests/data/observation_digests.json`` holds digests of the same replay recorded with the original
code, so the reference itself is pinned too.

The arena's perception reads the emulator's palette-index screen, not the RGB frame the reference reads,
and an arena made with ``pixels=False`` never grabs that frame: the same replay on it gives the same
features and outcomes (and the same digests of them), every pixel read there is refused with
:class:`PixelsOffError`, and ``state()`` is still the true frame. On longer games of other players the
palette court marks exactly the pixels the red-channel court marks, for the ball and both paddles.
"""

from __future__ import annotations

import copy
import hashlib
import json
import pickle
from pathlib import Path

import numpy as np
import pytest

from agents.entrants import resolve
from arena.core.sides import SIDES, Side, other_side
from arena.worlds.pong import observation as observation_module
from arena.worlds.pong.actions import DOWN, STAY, UP
from arena.worlds.pong.observation import FRAME_SHAPE, PADDLE_RGB, LazyPixels, PixelsOffError, observation_space
from arena.worlds.pong.perception import BALL_INDICES, BALL_VALUE, PADDLE_INDICES, PADDLE_VALUE, PongPerception
from arena.worlds.pong.two_player import PongArena
from tournaments.play.envs import make_pong_env, reads_pixels
from tournaments.play.game import agent_seeds
from tournaments.play.match import create_agents
from tournaments.play.rules import GameRules

pytestmark = pytest.mark.slow  # plays whole games, trains, or runs the CLI in subprocesses

DIGESTS = Path(__file__).parent / "data" / "observation_digests.json"
SEED, STEPS = 11, 2500
PINNED_INFO = ("points", "opponent_points", "steps", "truncated_by_step_cap")
GRID, BALL, PADDLE = 80, 236, {"right": 92, "left": 213}


class ReferencePerception:
    """The original perception (numpy scans of the red-channel court of the RGB frame), kept verbatim."""

    def __init__(self, seed: int) -> None:
        self.rng = np.random.default_rng(seed)
        self.history: list[tuple[float, float]] = []
        self.last_column: float | None = None
        self.paddle_row = {"right": GRID / 2, "left": GRID / 2}
        self.velocity = (0.0, 0.0)

    def update(self, frame: np.ndarray) -> None:
        red = frame[35:195:2, ::2, 0]
        ball = self._find_ball(red)
        if ball is None:
            self.history.clear()
            self.velocity = (0.0, 0.0)
        else:
            self.history = [*self.history[-2:], ball]
            self.last_column = ball[0]
            self.velocity = self._estimate_velocity()
        for side, value in PADDLE.items():
            rows = np.flatnonzero(red[:, {"right": 70, "left": 8}[side]] == value)
            if rows.size:
                self.paddle_row[side] = (rows[0] + rows[-1]) / 2

    def _find_ball(self, red: np.ndarray) -> tuple[float, float] | None:
        if self.last_column is not None:
            left = max(0, int(self.last_column) - 6)
            rows, cols = np.nonzero(red[:, left : left + 12] == BALL)
            if rows.size:
                return cols.sum() / cols.size + left, rows.sum() / rows.size
        rows, cols = np.nonzero(red == BALL)
        if not rows.size:
            self.last_column = None
            return None
        return cols.sum() / cols.size, rows.sum() / rows.size

    def _estimate_velocity(self) -> tuple[float, float]:
        history = self.history
        if len(history) < 2:
            return 0.0, 0.0
        (x0, y0), (x1, y1) = history[-2], history[-1]
        if len(history) < 3:
            return x1 - x0, y1 - y0
        xp, yp = history[-3]
        noise_x, noise_y = self.rng.standard_normal(2)
        return _axis(x1 - x0, x0 - xp, noise_x), _axis(y1 - y0, y0 - yp, noise_y)

    def features(self, side: Side) -> np.ndarray:
        visible = bool(self.history)
        column, row = self.history[-1] if visible else (GRID / 2, GRID / 2)
        d_column, d_row = self.velocity
        clamp = lambda speed: max(-80.0, min(80.0, speed))  # noqa: E731
        return np.array(
            [
                GRID - 1 - column if side == "right" else column,
                GRID - 1 - row,
                clamp(-d_column if side == "right" else d_column),
                clamp(-d_row),
                visible,
                GRID - 1 - self.paddle_row[side],
                GRID - 1 - self.paddle_row[other_side(side)],
            ],
            dtype=np.float32,
        )


def _axis(latest: float, previous: float, noise: float) -> float:
    if latest * previous < 0:
        return latest
    return 0.5 * (latest + previous) + noise * 0.5 * abs(latest - previous)


def reference_pixels(frame: np.ndarray, side: Side) -> np.ndarray:
    """The frame as ``side`` sees it, by definition: the left player's whole frame mirrored, paddle colours
    swapped."""
    if side == "right":
        return frame
    mirrored = frame[:, ::-1].copy()
    red = mirrored[..., 0]
    own, other = red == PADDLE["left"], red == PADDLE["right"]
    mirrored[own], mirrored[other] = PADDLE_RGB["right"], PADDLE_RGB["left"]
    return mirrored


def tracker_action(features: np.ndarray, deadzone: float) -> int:
    gap = (features[1] if features[4] >= 0.5 else GRID / 2) - features[5]
    return UP if gap > deadzone else DOWN if gap < -deadzone else STAY


class Digests:
    """sha256 of everything observed, in order, to pin the replay's outputs across code changes."""

    def __init__(self) -> None:
        self.features, self.pixels, self.outcomes = hashlib.sha256(), hashlib.sha256(), hashlib.sha256()

    def hexdigests(self) -> dict[str, str]:
        return {name: getattr(self, name).hexdigest() for name in ("features", "pixels", "outcomes")}


def pinned(infos: dict[Side, dict]) -> dict[Side, dict]:
    """The infos' entries the recorded digests cover (entries added since are not the perception's), as the
    Python numbers they were recorded as (the infos hold numpy scalars, whose repr differs)."""
    return {side: {key: info[key].item() for key in PINNED_INFO} for side, info in infos.items()}


def replay(pixels: bool = True) -> dict[str, str]:
    """Replay the game, asserting each observation read equals the reference; the digests of what was read.
    Without ``pixels``, asserting that every pixel read is refused instead (the same reads are tried)."""
    rng = np.random.default_rng(SEED)
    env = PongArena(obs_type="dict", pixels=pixels, timing="simultaneous")  # the recorded game's timing
    digests = Digests()
    checked = dict.fromkeys(["late", "now", "features", "state"] if pixels else ["refused", "features", "state"], 0)
    pending: list[tuple[dict, dict[Side, np.ndarray]]] = []  # observations whose pixels are read a step late
    seed = SEED
    observations, infos = env.reset(seed=seed)
    reference = ReferencePerception(seed)
    reference.update(env.ale.getScreenRGB())
    frame = env.ale.getScreenRGB()
    for _ in range(STEPS):
        for side in SIDES:
            expected = reference.features(side)
            assert np.array_equal(observations[side]["features"], expected), (side, checked)
            assert observations[side]["features"].dtype == np.float32
            digests.features.update(expected.tobytes())
            checked["features"] += 1
        for late, frames in pending:
            for side in SIDES:
                assert np.array_equal(late[side]["pixels"], frames[side])
                digests.pixels.update(frames[side].tobytes())
                checked["late"] += 1
        pending.clear()
        when = rng.integers(3)  # 0: read the pixels now, 1: next step, 2: never
        expected_frames = {side: reference_pixels(frame, side) for side in SIDES}
        if not pixels and when < 2:
            for side in SIDES:
                with pytest.raises(PixelsOffError, match="pixels=False"):
                    observations[side]["pixels"]
                checked["refused"] += 1
        elif when == 0:
            for side in SIDES:
                assert np.array_equal(observations[side]["pixels"], expected_frames[side])
                digests.pixels.update(expected_frames[side].tobytes())
                checked["now"] += 1
        elif when == 1:
            pending.append((observations, expected_frames))
        if when == 2:  # PettingZoo's global state is the true frame, grabbed or not
            assert np.array_equal(env.state(), frame)
            checked["state"] += 1
        actions = {
            "right": tracker_action(reference.features("right"), 2.0) if rng.random() < 0.9 else int(rng.integers(3)),
            "left": tracker_action(reference.features("left"), 3.0) if rng.random() < 0.5 else int(rng.integers(3)),
        }
        observations, rewards, terminations, truncations, infos = env.step(actions)
        frame = env.ale.getScreenRGB()
        reference.update(frame)
        digests.outcomes.update(repr((rewards, terminations, truncations, pinned(infos))).encode())
        if any(terminations.values()) or any(truncations.values()):
            seed += 1
            observations, infos = env.reset(seed=seed)
            reference = ReferencePerception(seed)
            frame = env.ale.getScreenRGB()
            reference.update(frame)
            digests.outcomes.update(repr(pinned(infos)).encode())
    env.close()
    state = checked.pop("state")  # one per step where no pixels are read, a third of them
    assert min(checked.values()) > 1000 and state > 700, (checked, state)
    return digests.hexdigests()


def test_observations_equal_the_original_path_and_the_recorded_replay():
    assert replay() == json.loads(DIGESTS.read_text())


def test_an_arena_without_pixels_has_the_same_features_and_outcomes_and_refuses_every_pixel_read():
    recorded = json.loads(DIGESTS.read_text())
    digests = replay(pixels=False)
    assert digests["features"] == recorded["features"] and digests["outcomes"] == recorded["outcomes"]
    assert digests["pixels"] == hashlib.sha256().hexdigest()  # nothing read


@pytest.mark.parametrize(("right", "left"), [("tracker", "random"), ("mpc", "cpu")])
def test_palette_detection_marks_the_red_channels_pixels_and_gives_its_features_on_long_games(right, left):
    """The env the game loop makes for these players (no pixels: its perception reads only the palette
    screen) against the perception on the RGB frame, fed the same frames with the same seed: every pixel
    of the ball's and each paddle's palette indices is one of the red channel's value and back, on the
    whole screen, and the features (velocity noise included) and the full scans are the same."""
    agents = create_agents(resolve(right), resolve(left), learn=False)
    # both sides see one frame (the fair timing's left player sees another: tests/test_fair_seats.py)
    env = make_pong_env(GameRules(timing="simultaneous"), left == "cpu", pixels=reads_pixels(agents.values()))
    inner = getattr(env, "env", env)  # the CPU's env is behind the game loop's single-player adapter
    assert not inner.pixels
    marks = [(BALL_INDICES, BALL_VALUE)] + [(PADDLE_INDICES[side], PADDLE_VALUE[side]) for side in SIDES]
    seed, steps, seen = 5, 0, dict.fromkeys(range(len(marks)), 0)
    while steps < 4000:
        observations, _ = env.reset(seed=seed)
        for side, agent_seed in agent_seeds(seed, agents).items():
            agents[side].reset(agent_seed)
        reference = PongPerception(seed)
        while True:
            screen, frame = inner.ale.getScreen(), inner.ale.getScreenRGB()
            for index, (indices, value) in enumerate(marks):
                assert np.array_equal(np.isin(screen.reshape(FRAME_SHAPE[:2]), indices), frame[..., 0] == value)
                seen[index] += np.any(frame[..., 0] == value)
            reference.update(frame)
            for side in observations:
                assert np.array_equal(observations[side]["features"], reference.features_array(side)), steps
            if steps == 4000:
                break
            observations, _, terminations, truncations, _ = env.step(
                {side: agent.act(observations[side]) for side, agent in agents.items()}
            )
            steps += 1
            if any(terminations.values()) or any(truncations.values()):
                break
        assert reference.full_scans == inner.perception.full_scans
        seed += 1
    env.close()
    assert min(seen.values()) > 1000, seen  # the ball and both paddles were on screen


def test_lazy_pixels_are_built_once_on_first_read_and_read_like_a_plain_dict(monkeypatch):
    features = np.array([1, 2, 0.5, -0.5, 1, 30, 40], np.float32)
    source, frame = np.zeros(FRAME_SHAPE, np.uint8), np.full(FRAME_SHAPE, 7, np.uint8)
    builds: list[Side] = []

    def build(built_from: np.ndarray, side: Side) -> np.ndarray:  # counts the mirrors built
        assert built_from is source
        builds.append(side)
        return frame

    monkeypatch.setattr(observation_module, "egocentric_frame", build)

    def lazy() -> LazyPixels:
        return LazyPixels(features, source, "left")

    plain = {"pixels": frame, "features": features}
    observation = lazy()
    assert isinstance(observation, dict) and list(observation) == ["pixels", "features"] and len(observation) == 2
    assert "pixels" in observation and observation["features"] is features and not builds
    assert observation["pixels"] is frame and observation["pixels"] is frame and builds == ["left"]
    space = observation_space("dict")
    readers = {
        "get": lambda o: o.get("pixels"),
        "values": lambda o: next(iter(o.values())),
        "items": lambda o: dict(o.items())["pixels"],
        "copy": lambda o: o.copy()["pixels"],
        "dict()": lambda o: dict(o)["pixels"],
        "**": lambda o: {**o}["pixels"],
        "kwargs": lambda o: (lambda **kw: kw)(**o)["pixels"],
        "update": lambda o: {}.__or__(o)["pixels"],
        "|": lambda o: (o | {})["pixels"],
        "pop": lambda o: o.pop("pixels"),
        "setdefault": lambda o: o.setdefault("pixels"),
        "copy.copy": lambda o: copy.copy(o)["pixels"],
        "deepcopy": lambda o: copy.deepcopy(o)["pixels"],
        "pickle": lambda o: pickle.loads(pickle.dumps(o))["pixels"],
    }
    for name, read in readers.items():
        builds.clear()
        assert np.array_equal(read(lazy()), frame), name
        assert len(builds) <= 1, name
    assert lazy().values().__class__ is plain.values().__class__
    assert repr(lazy()) == repr(plain)
    assert space.contains(lazy()) and space.contains(plain)
    assert lazy() == plain and plain == lazy()  # identical values compare equal
    assert not lazy() != plain  # noqa: SIM202 (dict's own __ne__ would read the placeholder)
    assert lazy() == lazy()  # and two unbuilt observations compare by their built pixels


def test_the_frame_a_lazy_mirror_is_built_from_cannot_be_written_to():
    env = PongArena(obs_type="dict")
    observations, _ = env.reset(seed=0)
    for _ in range(2):
        with pytest.raises(ValueError, match="read-only"):
            observations["right"]["pixels"][0, 0] = 0
        observations, *_ = env.step({"right": UP, "left": DOWN})
    env.close()
