"""What decides the results of each kind of stored run: a round-robin tournament, a pendulum league, a
training run and an experiment. A run is stored under its config and found again by the config's digest,
so rerunning the same command resumes it; how it is executed (workers, backend) changes only the wall time
and is not part of a config."""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, fields
from typing import Any, ClassVar, Self

from agents.entrants import is_cpu
from agents.spec import learner_spec, split_specs
from arena.core.bounds import BOUNDS
from tournaments.play.rules import ConfigError, GameRules, check_fields

SELF = "self"  # in a training pool, a frozen snapshot of the learner; also its checkpoint key


class _Config:
    """A frozen dataclass config: its dict, and the SHA-256 of its canonical JSON. Made, it is checked
    (:class:`~tournaments.play.rules.ConfigError`), whether a command builds it or a results file holds it:
    every field of its annotated type, and each of its ``COUNTS`` (field: the name of its bound in
    :data:`~arena.core.bounds.BOUNDS`) from 1 to its bound; the game's rules, where it has them, are one
    :class:`~tournaments.play.rules.GameRules` field, ``rules``, which checked itself when it was made.

    Its players: ``SPECS`` are the fields that name them in ``WORLD`` (a spec, a comma-separated pool of
    them, or a tuple of them; None: none), ``LEARNERS`` those of them whose players learn from their spec's
    checkpoint or else untrained (:func:`~agents.spec.learner_spec`). A config with players has a
    ``checkpoints`` field: the content digest of each of :attr:`specs`' checkpoint file, in their order
    (``""`` for a player that loads none; None when none loads one), so that a checkpoint that changed is
    another run, not more games of the same players
    (:func:`tournaments.competitions.checkpoints.in_results_file`)."""

    COUNTS: ClassVar[dict[str, str]] = {}
    SPECS: ClassVar[tuple[str, ...]] = ()
    LEARNERS: ClassVar[tuple[str, ...]] = ()
    WORLD: ClassVar[str] = "pong"

    def __post_init__(self) -> None:
        check_fields(self, self.COUNTS)
        checkpoints = getattr(self, "checkpoints", None)
        if checkpoints is not None and len(checkpoints) != len(self.specs):
            raise ConfigError(f"checkpoints must be one per player, got {len(checkpoints)} for "
                              f"{len(self.specs)} players")  # fmt: skip

    def loads(self) -> dict[str, str]:
        """Each player its ``SPECS`` fields name (each once, in their order), and the spec of the player it
        loads: a learner's :func:`~agents.spec.learner_spec`."""
        loaded: dict[str, str] = {}
        for name in self.SPECS:
            value = getattr(self, name)
            for spec in () if value is None else split_specs(value) if isinstance(value, str) else value:
                loaded.setdefault(spec, str(learner_spec(spec)) if name in self.LEARNERS else spec)
        return loaded

    @property
    def specs(self) -> tuple[str, ...]:
        """Its players' specs, the ones ``checkpoints`` is of."""
        return tuple(self.loads())

    @property
    def checkpoint_of(self) -> dict[str, str]:
        """Each player's checkpoint digest (``""``: it loads none)."""
        digests = getattr(self, "checkpoints", None) or ("",) * len(self.specs)
        return dict(zip(self.specs, digests, strict=True))

    def to_dict(self) -> dict[str, Any]:
        """Every field, the rules as their own dict (:meth:`~tournaments.play.rules.GameRules.to_dict`)."""
        return {field.name: _plain(getattr(self, field.name)) for field in fields(self)}  # type: ignore[arg-type]

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Self:
        return cls(**{key: _value(key, value) for key, value in data.items()})

    def canonical(self) -> dict[str, Any]:
        """The dict the digest is taken of: every field, a float canonical (−0.0 is 0.0) however deep in it,
        so that one value is one run however it was written; the checkpoint digests in the order of their
        players' specs."""
        data = _canonical(self.to_dict())
        if data.get("checkpoints") is not None:
            data["checkpoints"] = [digest for _, digest in sorted(self.checkpoint_of.items())]
        return data

    def digest(self) -> str:
        """Equal digests mean the same run."""
        return hashlib.sha256(json.dumps(self.canonical(), sort_keys=True).encode()).hexdigest()


def _plain(value: object) -> object:
    """A field's value as its dict holds it: a tuple as a list, the rules as their dict."""
    if isinstance(value, GameRules):
        return value.to_dict()
    return list(value) if isinstance(value, tuple) else value


def _value(key: str, value: object) -> object:
    """A field's value from its dict: a list as a tuple, the ``rules`` dict as the rules."""
    if key == "rules" and isinstance(value, dict):
        return GameRules.from_dict(value)
    return tuple(value) if isinstance(value, list) else value


def _canonical(value: Any) -> Any:
    """``value`` with every float in it canonical (−0.0 is 0.0), within dicts too."""
    if isinstance(value, dict):
        return {key: _canonical(item) for key, item in value.items()}
    return value + 0.0 if isinstance(value, float) else value


@dataclass(frozen=True)
class TournamentConfig(_Config):
    """A round robin, or with ``gauntlet`` (one of ``players``) a gauntlet: that player against each of the
    others, every game by ``rules``. ``learn`` lets learning players learn within each of their matches.
    ``checkpoints``: its players' checkpoint digests, in the order of ``players``."""

    players: tuple[str, ...]
    games: int
    seed: int
    rules: GameRules
    learn: bool
    gauntlet: str | None = None
    checkpoints: tuple[str, ...] | None = None

    COUNTS: ClassVar[dict[str, str]] = {"games": "games"}
    SPECS: ClassVar[tuple[str, ...]] = ("players", "gauntlet")

    def canonical(self) -> dict[str, Any]:
        """The players' order changes nothing: every match and its seed depend only on the pairing."""
        return super().canonical() | {"players": sorted(self.players)}


@dataclass(frozen=True)
class LeagueConfig(_Config):
    """A pendulum league: every player ``episodes`` episodes in each of ``seeds`` runs. ``actuator`` is the
    env's and every player's (:class:`arena.worlds.pendulum.env.CartPendulum`): ``"speed"``, the speed servo,
    or ``"authors"``, the authors' ±125 N force. ``dynamics`` is the env's alone: ``"inverted"``, the inverted
    dynamics, or ``"authors"``, the equations of the authors' code, whose θ = π hangs. ``checkpoints``: its players'
    checkpoint digests, in the order of ``agents``."""

    agents: tuple[str, ...]
    episodes: int
    seeds: int
    seed: int
    max_steps: int
    actuator: str = "speed"
    dynamics: str = "inverted"
    checkpoints: tuple[str, ...] | None = None

    COUNTS: ClassVar[dict[str, str]] = {"episodes": "episodes", "seeds": "seeds", "max_steps": "max_steps"}
    SPECS: ClassVar[tuple[str, ...]] = ("agents",)
    LEARNERS: ClassVar[tuple[str, ...]] = ("agents",)
    WORLD: ClassVar[str] = "pendulum"


@dataclass(frozen=True)
class TrainingConfig(_Config):
    """A training run: ``learner`` learns against ``opponent`` until ``episodes`` games or ``steps`` env
    steps are played (whichever is given; the games in progress are finished), with a greedy evaluation
    of ``eval_games`` games every ``eval_every`` env steps (0: none; with evaluations ``eval_games`` is at
    least 1), playing ``envs`` games at once (1: one after another).

    ``opponent`` is one spec, or a pool of them joined by commas (``cpu,tracker,mpc,self``: game ``i``
    plays the ``i mod n``-th, see :mod:`tournaments.competitions.training`), every game by ``rules``.
    ``sides`` is where the learner plays: ``"right"``, the right paddle; ``"both"``, the right and the left
    paddle in turn against every opponent but the Atari CPU. ``env_process`` (with ``envs`` > 1): the envs
    step in a worker process while the learner learns, the games in two halves taking turns, which orders
    its updates and acts otherwise than one batch of all games does (other numbers for the same seed); else
    all in this process in one batch. ``sampling``: how a pool's opponent is chosen, ``"cycle"`` in turn,
    ``"pfsp"`` by prioritized fictitious self-play over the pool and a population of the learner's
    snapshots. ``checkpoints``: its players' checkpoint digests, the learner's first, then
    the pool's but ``self`` and the Atari CPU."""

    learner: str
    opponent: str
    episodes: int | None
    steps: int | None
    seed: int
    rules: GameRules
    eval_every: int
    eval_games: int
    envs: int = 1
    sides: str = "right"
    env_process: bool = False
    sampling: str = "cycle"
    checkpoints: tuple[str, ...] | None = None

    COUNTS: ClassVar[dict[str, str]] = {"episodes": "episodes", "steps": "steps", "envs": "envs"}
    SPECS: ClassVar[tuple[str, ...]] = ("learner", "opponent")
    LEARNERS: ClassVar[tuple[str, ...]] = ("learner",)

    def __post_init__(self) -> None:
        super().__post_init__()
        if (self.episodes is None) == (self.steps is None):
            raise ConfigError(f"a training run has one budget, episodes or steps; got {self.episodes}, {self.steps}")
        if self.eval_every < 0:
            raise ConfigError(f"must be 0 (no evaluation) or more, got {self.eval_every}", "eval_every")
        if not 0 <= self.eval_games <= BOUNDS["eval_games"]:
            raise ConfigError(f"must be from 0 (no evaluation) to {BOUNDS['eval_games']}, got {self.eval_games}",
                              "eval_games")  # fmt: skip
        if self.eval_every and not self.eval_games:
            raise ConfigError("must be at least 1 when there are evaluations, got 0", "eval_games")

    @property
    def pool(self) -> tuple[str, ...]:
        """The opponents (one per game in turn, unless ``sampling`` draws them)."""
        return tuple(split_specs(self.opponent))

    def loads(self) -> dict[str, str]:
        """Its players but ``self`` (the learner's snapshot) and the Atari CPU, which load no checkpoint."""
        return {spec: loaded for spec, loaded in super().loads().items() if spec != SELF and not is_cpu(spec)}


@dataclass(frozen=True)
class ExperimentConfig(_Config):
    """An experiment of :mod:`tournaments.competitions.experiments`: each of its variants learning against
    ``opponent`` (a spec, or ``cpu``: the Atari CPU) for ``episodes`` games by ``rules``. Which seeds and
    variants one command plays is not part of it: an output folder holds the runs of any seeds and
    variants of one experiment. ``checkpoints``: its opponent's checkpoint digest."""

    experiment: str
    episodes: int
    rules: GameRules
    opponent: str
    checkpoints: tuple[str, ...] | None = None

    COUNTS: ClassVar[dict[str, str]] = {"episodes": "episodes"}
    SPECS: ClassVar[tuple[str, ...]] = ("opponent",)

    def loads(self) -> dict[str, str]:
        """Its opponent but the Atari CPU, which loads no checkpoint."""
        return {spec: loaded for spec, loaded in super().loads().items() if not is_cpu(spec)}

    def training(self, learner: str, seed: int) -> TrainingConfig:
        """The training run of ``learner`` from ``seed`` in this experiment, its checkpoint paths named as
        this config names them (its results file stores it as
        :func:`~tournaments.competitions.checkpoints.in_results_file` writes it)."""
        return TrainingConfig(
            learner=learner, opponent=self.opponent, episodes=self.episodes, steps=None, seed=seed, rules=self.rules,
            eval_every=0, eval_games=0,
        )  # fmt: skip
