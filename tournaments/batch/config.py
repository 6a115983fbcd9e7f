"""The batch config: a TOML file that declares an evaluation run, checked in full before anything runs.

Example (``examples/batch.toml`` is a complete one)::

    out = "out/batch"        # output folder; `arena batch --out DIR` overrides it
    workers = 2              # parallel matches in tournaments
    backend = "local"        # or "ray" (with `address` for a running cluster)
    act_timeout = 30         # seconds a player may take in one act() (0: no limit), as --act-timeout
    match_timeout = 0        # seconds one match may take (0: no limit), as --match-timeout

    [[jobs]]
    kind = "tournament"      # every pair of players, both sides
    name = "scripted"
    players = ["tracker", "random", "cpu"]
    games = 2                # per pair and side
    seed = 0

    [[jobs]]
    kind = "play"            # one match, like `arena play RIGHT vs LEFT`
    name = "tracker-vs-cpu"
    players = ["tracker", "cpu"]
    games = 3

    [[jobs]]
    kind = "pendulum"        # the pendulum league, like `arena pendulum`
    name = "league"
    players = ["mprl", "ql", "mpc"]
    episodes = 20
    seeds = 3

Every count has the bounds of the option it stands for (:data:`arena.core.bounds.BOUNDS`: ``games`` 1 to
100 000, ``points`` 1 to 99, ``max_steps`` 1 to 10 000 000, ``episodes`` 1 to 1 000 000, ``seeds`` 1 to
10 000, ``workers`` 1 to 4096), and so has each time limit (0 to a week). Every mistake is reported with
the key it concerns, e.g. ``jobs[1].games: must be ≥ 1, got 0``.
Unknown keys are refused, so a misspelt option cannot be silently ignored.
"""

from __future__ import annotations

import tomllib
from pathlib import Path, PurePosixPath
from typing import Annotated, Any, Literal, Self

from pydantic import (
    AfterValidator,
    BaseModel,
    ConfigDict,
    Field,
    PrivateAttr,
    ValidationError,
    field_validator,
    model_validator,
)

from agents.entrants import is_cpu, resolve
from arena.core.bounds import BOUNDS, MAX_TIMEOUT_S
from arena.core.errors import UserError
from arena.worlds.pendulum.physics import DEFAULT_MAX_STEPS as PENDULUM_MAX_STEPS
from arena.worlds.pong.scoreboard import DEFAULT_MAX_STEPS
from arena.worlds.pong.two_player import TIMINGS
from tournaments.competitions.schedule import canonical_players
from tournaments.play.openings import TOURNAMENT as TOURNAMENT_OPENINGS
from tournaments.play.players import DEFAULT_ACT_TIMEOUT_S
from tournaments.play.rules import ConfigError, GameRules
from tournaments.reports.figures.league import PLOT_NAMES

JOB_KINDS = ("pendulum", "play", "tournament")
JOB_NAME_PATTERN = r"^[A-Za-z0-9][A-Za-z0-9_.-]*$"  # a job's name is also the stem of its JSON file
PLOTS = "plots"  # the output folder's folder of figures
RULE_KEYS = {"points_to_win": "points"}  # a rule whose key in a job's table is not its GameRules field's name


class BatchConfigError(UserError, ValueError):
    """A batch config that cannot be read or does not follow the schema."""


def check_player(spec: str, env: str = "pong") -> str:
    """Resolve the player (:func:`~agents.entrants.resolve`), so a wrong name, parameter or checkpoint is
    refused before any game."""
    try:
        resolve(spec, env)
    except UserError as error:
        raise ValueError(str(error)) from None
    return spec


Player = Annotated[str, AfterValidator(check_player)]
PendulumPlayer = Annotated[str, AfterValidator(lambda spec: check_player(spec, "pendulum"))]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, frozen=True)


class _Named(_Strict):
    name: Annotated[str, Field(pattern=JOB_NAME_PATTERN)]

    @property
    def json_file(self) -> str:
        """Its results in the output folder: ``NAME.json``."""
        return f"{self.name}.json"

    @property
    def plot_files(self) -> dict[str, str]:
        """Its figures in the output folder, by what they show (none here)."""
        return {}

    @property
    def outputs(self) -> list[str]:
        """Every file it writes, relative to the output folder."""
        return [self.json_file, *self.plot_files.values()]


class _Job(_Named):
    """A job of Pong games: its table's ``points``, ``max_steps``, ``openings``, ``sticky`` and ``timing``
    keys (as ``arena tournament``'s options) are its :attr:`rules`, one
    :class:`~tournaments.play.rules.GameRules`."""

    games: Annotated[int, Field(ge=1, le=BOUNDS["games"])] = 1
    seed: int = 0
    points: Annotated[int, Field(ge=1, le=BOUNDS["points"])] = 21
    max_steps: Annotated[int, Field(ge=1, le=BOUNDS["max_steps"])] = DEFAULT_MAX_STEPS
    learn: bool = False
    openings: str = TOURNAMENT_OPENINGS
    sticky: Annotated[float, Field(ge=0, lt=1)] = 0.0
    timing: Literal[TIMINGS] = "fair"  # the two-player arena's (arena.worlds.pong.two_player)
    _rules: GameRules = PrivateAttr()

    @model_validator(mode="after")
    def _game_rules(self) -> Self:
        try:
            self._rules = GameRules(self.points, self.max_steps, self.openings, self.sticky, self.timing)
        except ConfigError as error:
            raise ValueError(f"{RULE_KEYS.get(error.field or '', error.field)} {error.problem}") from None
        return self

    @property
    def rules(self) -> GameRules:
        """How its games are played."""
        return self._rules


class PlayJob(_Job):
    """One match, ``players = [RIGHT, LEFT]``, as ``arena play RIGHT vs LEFT`` plays it."""

    kind: Literal["play"]
    players: Annotated[list[Player], Field(min_length=2, max_length=2)]

    @property
    def plot_files(self) -> dict[str, str]:
        """The game rewards of its games (drawn when it has more than one)."""
        return {"games": f"{PLOTS}/{self.name}-games.png"}

    @field_validator("players")
    @classmethod
    def _cpu_plays_left(cls, players: list[str]) -> list[str]:
        if is_cpu(players[0]):
            raise ValueError("the Atari CPU always plays the left paddle: list it second")
        return players


class TournamentJob(_Job):
    """A round robin: every pair of distinct players meets in ``games`` games on each side."""

    kind: Literal["tournament"]
    players: list[Player]

    @property
    def plot_files(self) -> dict[str, str]:
        """Its ratings and its head-to-head results."""
        return {"ratings": f"{PLOTS}/{self.name}-ratings.png", "head-to-head": f"{PLOTS}/{self.name}-head-to-head.png"}

    @field_validator("players")
    @classmethod
    def _round_robin(cls, players: list[str]) -> list[str]:
        """At least two players, none twice (the tournament's own rule)."""
        try:
            canonical_players(players)
        except UserError as error:
            raise ValueError(str(error)) from None
        return players


class PendulumJob(_Named):
    """The pendulum league (:func:`tournaments.competitions.league.run_league`): every player on the same
    seeded episodes."""

    kind: Literal["pendulum"]
    players: Annotated[list[PendulumPlayer], Field(min_length=1)]
    episodes: Annotated[int, Field(ge=1, le=BOUNDS["episodes"])] = 20
    seeds: Annotated[int, Field(ge=1, le=BOUNDS["seeds"])] = 3
    seed: int = 0
    max_steps: Annotated[int, Field(ge=1, le=BOUNDS["max_steps"])] = PENDULUM_MAX_STEPS

    @property
    def plots_folder(self) -> str:
        """The folder of its figures, relative to the output folder."""
        return f"{PLOTS}/{self.name}"

    @property
    def plot_files(self) -> dict[str, str]:
        """The league's figures (:data:`~tournaments.reports.figures.league.PLOT_NAMES`), in its folder."""
        return {name: f"{self.plots_folder}/{name}" for name in PLOT_NAMES}

    @field_validator("players")
    @classmethod
    def _distinct(cls, players: list[str]) -> list[str]:
        repeated = sorted({spec for spec in players if players.count(spec) > 1})
        if repeated:
            raise ValueError(f"player {', '.join(repeated)} given more than once")
        return players


Job = Annotated[PendulumJob | PlayJob | TournamentJob, Field(discriminator="kind")]


class BatchConfig(_Strict):
    """The whole run: where results go, how matches are executed (in how many workers, where, and within what
    time limits), and the jobs in order."""

    out: str = "out/batch"
    workers: Annotated[int, Field(ge=1, le=BOUNDS["workers"])] = 1
    backend: Literal["local", "ray"] = "local"
    address: str | None = None
    act_timeout: Annotated[float, Field(ge=0, le=MAX_TIMEOUT_S, allow_inf_nan=False)] = DEFAULT_ACT_TIMEOUT_S
    match_timeout: Annotated[float, Field(ge=0, le=MAX_TIMEOUT_S, allow_inf_nan=False)] = 0.0
    jobs: Annotated[list[Job], Field(min_length=1)]

    @property
    def limits(self) -> dict[str, float | None]:
        """The time limits of every match of its play and tournament jobs, as ``--act-timeout`` and
        ``--match-timeout`` give them (0: none, None); like the workers, not part of what a job is."""
        return {"act_timeout": self.act_timeout or None, "match_timeout": self.match_timeout or None}

    @field_validator("jobs")
    @classmethod
    def _unique_names(cls, jobs: list[Job]) -> list[Job]:
        names = [job.name for job in jobs]
        repeated = sorted({name for name in names if names.count(name) > 1})
        if repeated:
            raise ValueError(f"job names must be unique; repeated: {', '.join(repeated)}")
        return jobs

    @model_validator(mode="after")
    def _distinct_outputs(self) -> BatchConfig:
        """Refuse jobs whose outputs collide, before any job runs: two that write one file, or one whose file
        is where another's folder goes (a tournament ``t`` writes ``plots/t-ratings.png``, a pendulum league
        named ``t-ratings.png`` its figures in a folder of that name)."""
        written: dict[str, tuple[str, str]] = {}  # a path in the output folder: the first job to write it, and as what
        for job in self.jobs:
            for output in job.outputs:
                path = PurePosixPath(output)
                for place, kind in [(str(path), "file"), *((str(folder), "folder") for folder in path.parents[:-1])]:
                    earlier = written.setdefault(place, (job.name, kind))
                    if earlier != (job.name, kind) and "file" in (kind, earlier[1]):  # jobs may share a folder
                        raise ValueError(
                            f"jobs {earlier[0]} and {job.name} both write {place} in the output folder; "
                            "rename one of them"
                        )
        return self

    @model_validator(mode="after")
    def _address_needs_ray(self) -> BatchConfig:
        if self.address is not None and self.backend != "ray":
            raise ValueError('address: only used with backend = "ray"')
        return self


def _location(loc: tuple[int | str, ...]) -> str:
    """``("jobs", 1, "play", "games")`` → ``jobs[1].games`` (the union's tag is not a key of the file)."""
    text = ""
    for index, part in enumerate(loc):
        if isinstance(part, int):
            text += f"[{part}]"
        elif not (index == 2 and loc[0] == "jobs" and part in JOB_KINDS):
            text += f".{part}" if text else part
    return text


_BOUNDS = {"greater_than_equal": "≥", "greater_than": ">", "less_than_equal": "≤", "less_than": "<"}


def _message(error: Any) -> str:
    """One pydantic error as ``KEY: what is wrong``."""
    kind, ctx, value = error["type"], error.get("ctx") or {}, error.get("input")
    where = _location(error["loc"])
    kinds = ", ".join(JOB_KINDS)
    if kind == "extra_forbidden":
        problem = "unknown key"
    elif kind == "missing":
        problem = "missing (required)"
    elif kind == "union_tag_not_found":
        where, problem = f"{where}.kind", f"missing (one of {kinds})"
    elif kind == "union_tag_invalid":
        where, problem = f"{where}.kind", f"must be one of {kinds}, got {ctx['tag']!r}"
    elif kind in _BOUNDS:
        problem = f"must be {_BOUNDS[kind]} {next(iter(ctx.values()))}, got {value!r}"
    elif kind == "too_short":
        problem = f"needs at least {ctx['min_length']}, got {ctx['actual_length']}"
    elif kind == "too_long":
        problem = f"takes at most {ctx['max_length']}, got {ctx['actual_length']}"
    elif kind == "string_pattern_mismatch" and where.endswith(".name"):
        problem = f"use letters, digits, '_', '.' and '-' only (it names a file), got {value!r}"
    elif kind == "value_error":
        problem = str(ctx["error"])
    else:
        problem = f"{error['msg'][0].lower()}{error['msg'][1:]}, got {value!r}"
    return f"{where}: {problem}" if where else problem


def parse_config(document: dict[str, Any], source: str = "config") -> BatchConfig:
    """Validate a parsed TOML document; the first error becomes a :class:`BatchConfigError`."""
    try:
        return BatchConfig.model_validate(document)
    except ValidationError as error:
        first = error.errors(include_url=False)[0]
        more = error.error_count() - 1
        suffix = f" (and {more} more problem{'s' if more > 1 else ''})" if more else ""
        raise BatchConfigError(f"{source}: {_message(first)}{suffix}") from None
    except UserError as error:  # a player's own constructor refusing its parameters
        raise BatchConfigError(f"{source}: {error}") from None


MAX_CONFIG_BYTES = 1_000_000  # a batch config is a few lines; more is not one (or is /dev/zero)


def load_config(path: Path) -> tuple[BatchConfig, str]:
    """Read and validate a batch config file, UTF-8 text of at most :data:`MAX_CONFIG_BYTES` (read no further,
    so that a device that never ends is refused too) and not nested deeper than the TOML reader can go;
    returns it with its text (which the report shows)."""
    try:
        with path.open("rb") as file:
            data = file.read(MAX_CONFIG_BYTES + 1)
    except OSError as error:
        raise BatchConfigError(f"cannot read {path}: {error.strerror}") from None
    if len(data) > MAX_CONFIG_BYTES:
        raise BatchConfigError(f"{path} is larger than {MAX_CONFIG_BYTES} bytes: not a batch config")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as error:
        raise BatchConfigError(f"{path} is not UTF-8 text ({error.reason} at byte {error.start})") from None
    try:
        document = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise BatchConfigError(f"{path}: not valid TOML: {error}") from None
    except RecursionError:
        raise BatchConfigError(f"{path}: nested too deep to be a batch config") from None
    return parse_config(document, str(path)), text
