"""A training run's config, checked before anything runs: :func:`training_config` puts the players in
canonical spelling and checks what needs the players themselves (the learner learns, every player builds,
a batch of games has a learner that acts on a batch), and :class:`~tournaments.results.configs.TrainingConfig`
checks every value (one budget, the counts and their bounds, the evaluations), its messages naming the
``arena train`` option at fault.

The rules' openings (:mod:`tournaments.play.openings`) start game ``i`` from opening ``i`` of
``derive_seed(seed, "openings")``; by default there are none, the paper's protocol.
"""

from __future__ import annotations

from agents import registry
from agents.entrants import is_cpu, resolve
from agents.spec import learner_spec, parse_spec, split_specs
from arena.core.errors import UserError
from tournaments.play.batch import BatchActing
from tournaments.play.rules import DEFAULT_RULES, ConfigError, GameRules
from tournaments.results.configs import SELF, TrainingConfig

PFSP = "pfsp"
SAMPLINGS = ("cycle", PFSP)  # how a pool's opponent is chosen: in turn, or by prioritized fictitious self-play
SIDES_CHOICES = ("right", "both")  # where the learner plays: the right paddle, or both in turn


class TrainingError(UserError, ValueError):
    """A training run that cannot start: a player that does not learn, a bad budget."""


def _pool(opponent: str) -> list[str]:
    """The opponents of a pool spec, each checked (``self`` stands for the learner's snapshot)."""
    pool = [spec.strip() for spec in split_specs(opponent)]
    if not pool:
        raise TrainingError("give an opponent: a spec, cpu, or a comma-separated pool")
    for spec in pool:
        if spec != SELF:
            resolve(spec)
    return pool


def training_config(
    learner: str,
    opponent: str,
    episodes: int | None,
    steps: int | None,
    seed: int,
    rules: GameRules = DEFAULT_RULES,
    eval_every: int = 0,
    eval_games: int = 3,
    envs: int = 1,
    sides: str = "right",
    env_process: bool = False,
    sampling: str = "cycle",
) -> TrainingConfig:
    """A checked config of games by ``rules``, its players in canonical spelling (:func:`agents.registry.canonical`: two
    spellings of one run are one run): the learner learns, every player builds, the config's values are
    right (:class:`~tournaments.results.configs.TrainingConfig`, a :class:`TrainingError` naming the option
    at fault), and with ``envs`` > 1 the learner acts on a batch against opponents that do not learn, the
    Atari CPU alone or players of the two-player arena; ``env_process`` (envs in a worker) needs ``envs`` >
    1; nothing has run yet."""
    _check_learns(learner)
    if sides not in SIDES_CHOICES:
        raise TrainingError(f"--sides must be one of {', '.join(SIDES_CHOICES)}, got {sides!r}")
    if sampling not in SAMPLINGS:
        raise TrainingError(f"--sampling must be one of {', '.join(SAMPLINGS)}, got {sampling!r}")
    pool = _pool(opponent)
    try:
        config = TrainingConfig(
            registry.canonical(learner), ",".join(spec if spec == SELF else registry.canonical(spec) for spec in pool),
            episodes, steps, seed, rules, eval_every, eval_games, envs,
            sides,
            env_process,
            sampling,
        )  # fmt: skip
    except ConfigError as error:
        if error.field is None:
            raise TrainingError(str(error)) from None
        option = TrainingConfig.COUNTS.get(error.field, error.field).replace("_", "-")
        raise TrainingError(f"--{option} {error.problem}") from None
    _check_pairing(config)
    return config


def _check_learns(learner: str) -> None:
    """Refuse a learner that does not learn (the Atari CPU, a fixed player)."""
    if is_cpu(learner):
        raise TrainingError("the Atari CPU does not learn; give a learning player as AGENT")
    entry = registry.entry(parse_spec(learner).name)
    if not entry.cls.learns:
        raise TrainingError(f"{entry.name!r} does not learn; `arena play` plays it")


def _check_pairing(config: TrainingConfig) -> None:
    """Refuse what the players cannot play: pfsp without a pool to draw from, a worker's envs for one game,
    and a batch of games (``envs`` > 1) but for a learner acting on a batch against opponents that do not
    learn."""
    pool = config.pool
    if config.sampling == PFSP and len(pool) == 1 and pool[0] != SELF:
        raise TrainingError("--sampling pfsp draws from a pool; give two or more opponents, or self")
    if config.env_process and config.envs == 1:
        raise TrainingError("--env-process steps the envs of several games at once; give --envs above 1")
    built = registry.create(learner_spec(config.learner))
    if config.envs == 1:
        return
    if not isinstance(built, BatchActing):
        name = registry.entry(parse_spec(config.learner).name).name
        raise TrainingError(f"{name!r} plays one game at a time; --envs above 1 needs a learner like dqn")
    rival = None if is_cpu(pool[0]) or pool[0] == SELF else registry.create(pool[0])
    if len(pool) == 1 and rival is not None and rival.learns:
        raise TrainingError(f"{rival.name!r} learns; --envs above 1 needs an opponent that does not (cpu, tracker...)")
