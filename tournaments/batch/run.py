"""Running a batch config (:mod:`tournaments.batch.config`): every job in order, one output folder, one report.

The output folder::

    OUT/.arena-run        the marker that claims the folder for these jobs (arena.core.folders): a batch
                          writes only into a new or empty folder, or one with its own marker
    OUT/batch.toml        the config that filled the folder; a rerun with other jobs is refused
    OUT/results.sqlite    the results store (tournaments.results.store): every tournament job's matches, every league
    OUT/JOB.json          each job's results: a tournament's report, a play job's match, a league
    OUT/plots/JOB-*.png   the figures, also embedded in the report (a league's in OUT/plots/JOB/)
    OUT/report.html       the self-contained report (tournaments.reports.html)

Rerunning the same config resumes: a tournament job skips the matches the store already has
(:func:`tournaments.competitions.roundrobin.run_tournament`), a pendulum league goes on from its last stored
episode (leagues are stored episode by episode, θ of their first run included) and a play job whose JSON
exists is read back. The JSON files, plots and report are views of the results and are written again on
every run.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable
from datetime import UTC, datetime
from pathlib import Path

from pydantic import BaseModel, ConfigDict, NonNegativeFloat, NonNegativeInt, ValidationError

from agents.entrants import resolve
from arena.core.errors import UserError, shortened
from arena.core.files import parse_json, remove_partials, write_bytes, write_json, write_text
from arena.core.folders import claim_folder
from tournaments.batch.config import PLOTS, BatchConfig, PendulumJob, PlayJob, TournamentJob
from tournaments.competitions.executors import Executor, make_executor
from tournaments.competitions.league import league_config, run_league
from tournaments.competitions.roundrobin import load_report, run_tournament
from tournaments.competitions.schedule import MatchTask, canonical_players
from tournaments.play.match import GameResult, MatchResult
from tournaments.reports.figures.league import write_plots
from tournaments.reports.figures.tournament import game_rewards_figure, head_to_head_figure, ratings_figure
from tournaments.reports.html import Plot, Section, write_report
from tournaments.reports.tables import (
    head_to_head_table,
    league_table,
    report_to_dict,
    results_table,
    standings_table,
    stats_table,
)
from tournaments.results.configs import TournamentConfig
from tournaments.results.records import MatchRecord
from tournaments.results.store import ResultStore, StoredTournament

CONFIG_COPY = "batch.toml"
STORE = "results.sqlite"
REPORT = "report.html"

LEAGUE_CAPTIONS = {
    "theta.png": "θ over the first run's episodes (the paper's Fig. 6)",
    "violations.png": "safety violations per episode",
}

Say = Callable[[str], None]


class BatchOutputError(UserError):
    """An output folder that cannot take this batch's results."""


def jobs_digest(config: BatchConfig) -> str:
    """What a batch's results depend on: its jobs (not where or how many at once they run)."""
    jobs = json.dumps([job.model_dump() for job in config.jobs], sort_keys=True, default=str)
    return hashlib.sha256(jobs.encode()).hexdigest()


def prepare_output(out: Path, config: BatchConfig, config_text: str) -> None:
    """Claim ``out`` for this batch's jobs (:func:`arena.core.folders.claim_folder`), or check that it holds
    their results, and keep a copy of the config. Temporary files that a killed run left
    (:func:`arena.core.files.remove_partials`) are cleared."""

    def explain(folder: Path) -> str:
        copy = folder / CONFIG_COPY
        return f"{folder} holds the results of other jobs (see {copy}); use another --out, or rerun that config"

    claim_folder(out, "batch", jobs_digest(config), explain=explain)
    try:
        remove_partials(out)
        (out / PLOTS).mkdir(exist_ok=True)
        if not (out / CONFIG_COPY).is_file():
            write_text(out / CONFIG_COPY, config_text)
    except OSError as error:
        raise BatchOutputError(f"cannot write to {out}: {error.strerror}") from None


def _write_plot(out: Path, path: str, plot: Plot) -> Plot:
    """``plot`` written to ``path`` (a job's :attr:`~tournaments.batch.config.PlayJob.plot_files`) in ``out``."""
    write_bytes(out / path, plot.png)
    return plot


def _match_line(record: MatchRecord) -> str:
    if record.error is not None:
        return f"{record.right} vs {record.left}: failed: {record.error.strip().splitlines()[-1]}"
    points = {side: sum(game.points[side] for game in record.games) for side in ("right", "left")}
    return f"{record.right} vs {record.left}: {points['right']}-{points['left']} in {len(record.games)} games"


def _failure(record: MatchRecord) -> str:
    return f"{record.right} vs {record.left} failed:\n{record.error}"


def run_tournament_job(
    job: TournamentJob, out: Path, executor: Executor, say: Say, limits: dict[str, float | None]
) -> tuple[Section, int]:
    """A round robin in the batch's store: resumed if the store has this tournament, started if not; its
    matches within ``limits`` (:attr:`~tournaments.batch.config.BatchConfig.limits`)."""
    db = out / STORE
    config = TournamentConfig(canonical_players(job.players), job.games, job.seed, job.rules, job.learn)

    def started(tournament: StoredTournament, done: int, total: int) -> None:
        state = f"resumed: {done} of {total} matches already in {STORE}" if done else f"{total} matches"
        say(f"{job.name}: tournament {tournament.id}, {state}")

    # several tournaments share the file: this one is resumed if the file has it, started if not
    tournament = run_tournament(
        db, config, executor, on_start=started, on_match=lambda r: say(f"{job.name}: {_match_line(r)}"), **limits
    )
    report = load_report(db, tournament.id)
    write_json(out / job.json_file, {"job": job.model_dump()} | report_to_dict(report))
    files = job.plot_files
    plots = [
        _write_plot(out, files["ratings"], Plot("ratings with 95 % intervals", ratings_figure(report))),
        _write_plot(out, files["head-to-head"], Plot("head to head", head_to_head_figure(report))),
    ]
    errors = [_failure(match) for match in report.failed]
    per_game = stats_table(report)
    tables = [standings_table(report), *([per_game] if per_game is not None else []), head_to_head_table(report)]
    notes = [f"results: {STORE}, tournament {tournament.id}; {job.json_file}"]
    return Section(f"{job.name}: tournament", tables, plots, notes, errors), len(errors)


class _StoredPoints(BaseModel):
    """A game's points in a play job's JSON."""

    model_config = ConfigDict(strict=True, extra="forbid")
    right: NonNegativeInt
    left: NonNegativeInt


class _StoredGame(BaseModel):
    """A game in a play job's JSON: what :class:`~tournaments.play.match.GameResult` is read back from (its
    other fields, the opening and the fingerprint, are not)."""

    model_config = ConfigDict(strict=True)
    points: _StoredPoints
    steps: NonNegativeInt
    truncated: bool
    wall_s: NonNegativeFloat
    stats: dict[str, dict[str, float]]


class _StoredMatch(BaseModel):
    """The match of a play job's JSON (``{"job": ..., "match": ...}``)."""

    model_config = ConfigDict(strict=True)
    right: str
    left: str
    seed: int
    games: list[_StoredGame]


class _StoredPlayJob(BaseModel):
    model_config = ConfigDict(strict=True)
    match: _StoredMatch


def _read_match(path: Path) -> MatchResult:
    """A play job's match as an earlier run wrote it, every field of the type it was written with; one line
    naming the file and the first field that is not if it cannot be read."""
    try:
        match = _StoredPlayJob.model_validate(parse_json(path.read_text())).match
    except ValidationError as error:
        first = error.errors()[0]
        where = ".".join(map(str, first["loc"])) or "the document"
        problem = f"{where}: {first['msg']}"
    except (OSError, ValueError) as error:  # ValueError: not UTF-8, not JSON, or nested too deeply
        problem = str(error)
    else:
        games = [
            GameResult(game.points.model_dump(), game.steps, game.truncated, game.wall_s, game.stats)
            for game in match.games
        ]
        return MatchResult(match.right, match.left, match.seed, games)
    raise BatchOutputError(f"cannot read {path} ({shortened(problem, 120)}); remove it to play that job again")


def _played_with(path: Path) -> dict[str, str] | None:
    """The checkpoint digests of the players a play job's JSON was played with (None: it names none); one line
    naming the file if it cannot be read."""
    try:
        document = parse_json(path.read_text())
    except (OSError, ValueError) as error:  # ValueError: not UTF-8, not JSON, or nested too deeply
        problem = shortened(str(error), 120)
        raise BatchOutputError(f"cannot read {path} ({problem}); remove it to play that job again") from None
    checkpoints = document.get("checkpoints") if isinstance(document, dict) else None
    return checkpoints if isinstance(checkpoints, dict) else None


def run_play_job(
    job: PlayJob, out: Path, executor: Executor, say: Say, limits: dict[str, float | None]
) -> tuple[Section, int]:
    """One match, ``players[0]`` on the right, within ``limits``; read back from its JSON if an earlier run
    played it with the same checkpoints (their digests are in it: a retrained player plays the job again)."""
    path = out / job.json_file
    entrants = [resolve(player) for player in job.players]
    right, left = (entrant.spec for entrant in entrants)
    checkpoints = {entrant.spec: entrant.digest for entrant in entrants}
    section = Section(f"{job.name}: {right} vs {left}", notes=[f"results: {path.name}"])
    played = path.is_file() and _played_with(path) == checkpoints
    if path.is_file() and not played:
        say(f"{job.name}: the players' checkpoints are not those {path.name} was played with: playing it again")
    if played:
        match = _read_match(path)
        say(f"{job.name}: resumed: already played ({path})")
    else:
        task = MatchTask(right, left, job.games, job.seed, job.rules, job.learn, **limits)
        (record,) = executor.run([task])
        say(f"{job.name}: {_match_line(record)}")
        if record.error is not None:
            section.errors = [_failure(record)]
            return section, 1
        match = MatchResult(right, left, job.seed, record.games)
        document = {"job": job.model_dump(), "checkpoints": checkpoints, "match": match.to_dict()}
        write_json(path, document | {"match": match.to_dict() | {"wall_s": record.wall_s}})
    section.tables = [results_table(match)]
    if len(match.games) > 1:
        plot = Plot("learning curve" if job.learn else "game reward per game", game_rewards_figure(match, job.learn))
        section.plots = [_write_plot(out, job.plot_files["games"], plot)]
    return section, 0


def run_pendulum_job(job: PendulumJob, out: Path, say: Say) -> tuple[Section, int]:
    """A pendulum league, played in this process and stored in the batch's results file episode by
    episode: resumed from the last stored episode, or read back when the file holds all of it."""
    config = league_config(job.players, job.episodes, job.seeds, job.seed, job.max_steps)
    plots = out / job.plots_folder

    def started(done: int, total: int) -> None:
        if done == total:
            say(f"{job.name}: resumed: the league is already in {STORE}")
        elif done:
            say(f"{job.name}: resumed: {done} of {total} episodes already in {STORE}")
        else:
            size = f"{len(job.players)} players × {job.seeds} seeds × {job.episodes} episodes"
            say(f"{job.name}: pendulum league, {size}")

    with ResultStore(out / STORE) as store:
        result = run_league(config, store, on_start=started)
        league_id = store.start(result.config).id
    plots.mkdir(exist_ok=True)
    figures = [
        Plot(LEAGUE_CAPTIONS.get(path.name, path.name), path.read_bytes()) for path in write_plots(result, plots)
    ]
    write_json(out / job.json_file, {"job": job.model_dump(), "league": result.to_dict()})
    notes = [f"results: {STORE}, league {league_id}; {job.json_file}"]
    return Section(f"{job.name}: pendulum league", [league_table(result)], figures, notes), 0


def run_batch(
    config: BatchConfig,
    config_text: str,
    out: Path,
    title: str,
    say: Say = print,
    on_job: Callable[[], None] | None = None,
) -> int:
    """Run (or resume) every job, write the report, and return how many matches failed; ``on_job`` is called
    as each job's results are stored."""
    prepare_output(out, config, config_text)
    executor = make_executor(config.backend, config.workers, config.address)
    sections, failed = [], 0
    for job in config.jobs:
        if isinstance(job, TournamentJob):
            section, job_failed = run_tournament_job(job, out, executor, say, config.limits)
        elif isinstance(job, PendulumJob):
            section, job_failed = run_pendulum_job(job, out, say)
        else:
            section, job_failed = run_play_job(job, out, executor, say, config.limits)
        sections.append(section)
        failed += job_failed
        if on_job is not None:
            on_job()
    write_report(out / REPORT, title, sections, config_text, datetime.now(UTC).isoformat(timespec="seconds"))
    say(f"report: {out / REPORT}")
    return failed
