"""The pendulum league (the paper's "MPRL to control an inverted pendulum", Fig. 6): every player learns
or plays the same seeded episodes of :class:`arena.worlds.pendulum.env.CartPendulum`, and is scored on
reward, time upright and safety (:mod:`tournaments.results.league`).

Seeds: a league has a ``seed`` and ``seeds`` independent runs. Run ``s`` builds a fresh player from its
spec (untrained, ``NAME@fresh``, unless the spec names a checkpoint: a league measures learning, so a
bare name does not start from the shipped checkpoint) and plays ``episodes`` episodes in order, learning
as it goes (learning players keep their table from one episode to the next, as in the paper); episode
``e`` of run ``s`` is seeded with ``derive_seed(seed, "pendulum", s, e)`` for every player alike, so all
players face the same initial
perturbations (the resets after falls draw from the same seeded stream), and the player is reset with
``derive_seed(episode_seed, "agent")``; a player built on torch gets torch seeded with
``derive_seed(seed, "pendulum", s)`` before it is built.

The actuator: a league plays one env, the speed servo (the default) or with ``actuator="authors"`` the
force actuator of the authors' published code (:class:`arena.worlds.pendulum.env.CartPendulum`), and
every player is built for it: the league adds ``actuator=`` to each spec as it builds the player
(:func:`on_actuator`), so ``mprl`` stays the player's name in the results, and the actuator is a field
of the config (None for the speed servo, the default of every pendulum player).

The dynamics: with ``dynamics="authors"`` the env integrates the equations of the authors' code, whose
θ = π is the hanging pole, instead of the inverted dynamics. They are the plant's alone: the players are
not told, and stay the players built for the upright pole (the MPC plans with the inverted dynamics'
model), so that a league on them plays the same players on another plant. The config stores them as it
stores the actuator (None for the inverted dynamics).

Episodes are played by the one game loop (:func:`tournaments.play.game.play_game`) and stored one at a
time (:meth:`tournaments.results.store.ResultStore.record_episode`), each with the learner's checkpoint
after it: a killed league rerun with the same config and store goes on from its last stored episode and
ends with the results an uninterrupted league has.
"""

from __future__ import annotations

import tempfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

from agents import registry
from agents.spec import AgentSpec, checkpoint_from, learner_spec, parse_spec
from arena.core.errors import UserError
from arena.core.seeds import derive_seed, seed_torch
from arena.worlds.pendulum.env import ACTUATORS
from arena.worlds.pendulum.physics import DYNAMICS
from tournaments.competitions.checkpoints import (
    checkpoint_bytes,
    in_results_file,
    restore_checkpoint,
    warn_of_changed_checkpoints,
)
from tournaments.play.envs import make_pendulum_env
from tournaments.play.game import PlayedGame, play_game
from tournaments.play.players import PlayerError
from tournaments.results.configs import LeagueConfig
from tournaments.results.league import LeagueResult
from tournaments.results.records import Episode
from tournaments.results.store import ResultStore, StoredLeague, league_key

EpisodeCallback = Callable[[str, int, int, Episode], None]  # spec, run, episode index, result
StartCallback = Callable[[int, int], None]  # (episodes already stored, episodes in all)


class LeagueError(UserError, ValueError):
    """A league that cannot run: no players, a player named twice, a count below 1, or a player that broke
    an episode (an exception in its ``act()``, a learned value that diverged)."""


def pendulum_episode(game: PlayedGame) -> Episode:
    """A league episode of a game the loop played. Every step is rewarded +1 in the ±5° band and −1 outside
    it, so the band's steps are (reward + steps) / 2."""
    info = game.infos["right"]
    reward = game.rewards["right"]
    band_steps = round((reward + game.steps) / 2)
    return Episode(reward, band_steps, game.steps, info["violations"], info["falls"], game.stats["right"], game.wall_s)


def league_config(
    agents: list[str],
    episodes: int,
    seeds: int,
    seed: int,
    max_steps: int,
    actuator: str = "speed",
    dynamics: str = "inverted",
) -> LeagueConfig:
    """A checked league config, its players in canonical spelling (:func:`agents.registry.canonical`, so
    that two spellings of one player are refused as one given twice): every player is built once, for
    ``actuator``, so a bad spec fails before anything runs. The actuator is the league's, not a spec's: a
    spec that names one is refused. ``dynamics`` is the env's (see the module docstring)."""
    if episodes < 1 or seeds < 1 or max_steps < 1:
        raise LeagueError("episodes, seeds and max_steps must be at least 1")
    if actuator not in ACTUATORS:
        raise LeagueError(f"the actuator is one of {', '.join(ACTUATORS)}, not {actuator!r}")
    if dynamics not in DYNAMICS:
        raise LeagueError(f"the dynamics are one of {', '.join(DYNAMICS)}, not {dynamics!r}")
    players = [registry.canonical(spec, world="pendulum") for spec in agents]
    if not players or len(set(players)) != len(players):
        raise LeagueError(f"a league needs one or more distinct players, got {', '.join(agents) or 'none'}")
    for spec in players:
        parsed = parse_spec(spec)
        if "actuator" in parsed.params:
            raise LeagueError(f"{spec}: the actuator is the league's (--actuator), for every player, not a spec's")
        registry.create(on_actuator(learner_spec(spec), actuator), world="pendulum")
    return LeagueConfig(tuple(players), episodes, seeds, seed, max_steps, actuator, dynamics)


def on_actuator(spec: AgentSpec, actuator: str) -> AgentSpec:
    """The player of ``spec`` built for a league's ``actuator``: ``actuator=`` added to its parameters
    (the speed servo leaves the spec as it is: the default of every pendulum task)."""
    if actuator == "speed":
        return spec
    if "actuator" not in {parameter.name for parameter in registry.entry(spec.name, "pendulum").parameters}:
        raise LeagueError(f"{spec.name} takes no actuator, so it cannot play the {actuator!r} actuator")
    return AgentSpec(spec.name, {**spec.params, "actuator": actuator}, spec.checkpoint)


@contextmanager
def league_store(db: Path | None) -> Iterator[ResultStore]:
    """The results file a league is stored in as it goes: ``db``, or a temporary one (kept nowhere)."""
    if db is not None:
        with ResultStore(db) as store:
            yield store
        return
    with tempfile.TemporaryDirectory(prefix="arena-league-") as folder, ResultStore(Path(folder) / "l.db") as store:
        yield store


def run_league(
    config: LeagueConfig,
    store: ResultStore,
    on_start: StartCallback | None = None,
    on_episode: EpisodeCallback | None = None,
) -> LeagueResult:
    """Play (or finish) ``config``'s league, every episode stored in ``store`` as it ends; returns the league
    as stored. See the module docstring for the seeds and the resume. ``config``'s checkpoint paths are
    named from the working folder; ``store`` keeps it as
    :func:`~tournaments.competitions.checkpoints.in_results_file` writes it, with one warning where it holds
    the league but for its players' checkpoint contents."""
    config = in_results_file(config, store.path)
    warn_of_changed_checkpoints(store.leagues(), config)
    league = store.start(config)
    done = store.league(league.id)
    if on_start is not None:
        stored = sum(len(run) for player in done.players for run in player.runs)
        on_start(stored, len(config.agents) * config.seeds * config.episodes)
    env = make_pendulum_env(config.max_steps, config.actuator, config.dynamics)
    try:
        for spec, player in zip(config.agents, done.players, strict=True):
            for run, played in enumerate(player.runs):
                if len(played) < config.episodes:
                    _play_run(config, store, league, spec, run, len(played), env, on_episode)
    finally:
        env.close()
    return store.league(league.id)


def _play_run(
    config: LeagueConfig,
    store: ResultStore,
    league: StoredLeague,
    spec: str,
    run: int,
    first: int,
    env: object,
    on_episode: EpisodeCallback | None,
) -> None:
    """Episodes ``first`` .. of one run of one player, from its checkpoint after episode ``first - 1``."""
    seed_torch(derive_seed(config.seed, "pendulum", run))  # the players are built: torch is imported if used
    loaded = checkpoint_from(spec, store.path.absolute().parent)
    learner = on_actuator(learner_spec(loaded), config.actuator)  # learns from scratch, as in arena train
    agent = registry.create(learner, world="pendulum")
    agent.training = agent.learns
    if first and agent.learns:
        data = store.checkpoint(league.owner, league_key(spec, run))
        if data is None:
            raise LeagueError(f"league {league.id} of {store.path} has no checkpoint of {spec} in run {run + 1}")
        restore_checkpoint(
            agent, data, f"the checkpoint of {spec} in run {run + 1} of league {league.id} of {store.path}"
        )
    for index in range(first, config.episodes):
        theta: list[float] = []
        seed = derive_seed(config.seed, "pendulum", run, index)
        on_step = (lambda info, trace=theta: trace.append(info["theta"])) if run == 0 else None
        try:
            game = play_game(env, {"right": agent}, seed, on_step=on_step, seeds={"right": derive_seed(seed, "agent")})
        except PlayerError as error:  # nothing of the episode is stored: a rerun resumes from the one before
            raise LeagueError(f"{spec}, run {run + 1}, episode {index + 1}: {error}") from error
        episode = pendulum_episode(game)
        checkpoint = checkpoint_bytes(agent) if agent.learns else None
        store.record_episode(league, spec, run, index, episode, theta if run == 0 else None, checkpoint)
        if on_episode is not None:
            on_episode(spec, run, index, episode)
