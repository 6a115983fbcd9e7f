"""A round-robin tournament: run it (resuming whatever a results file already holds) and tally it.

:func:`run_tournament` is the one entry point (``arena tournament`` and batch runs call it): it
schedules every match (:mod:`tournaments.competitions.schedule`), skips those the results file already
has, plays the rest (longest first) on an executor (:mod:`tournaments.competitions.executors`) and commits
each as it finishes (:mod:`tournaments.results.store`). :func:`load_report` tallies the stored matches
into standings and a head-to-head table (:mod:`tournaments.results.standings`).

Learning (``config.learn``): by default players are frozen (loaded from their spec's checkpoint, or
with their defaults), so every match result is independent of the schedule. With ``learn`` every
learning player learns from every transition of its own match, starting afresh from its checkpoint
in each match; what it learned is not saved and never carried into another match.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

from tournaments.competitions.checkpoints import in_results_file, warn_of_changed_checkpoints
from tournaments.competitions.executors import Executor
from tournaments.competitions.schedule import schedule
from tournaments.play.players import DEFAULT_ACT_TIMEOUT_S
from tournaments.results.configs import TournamentConfig
from tournaments.results.database import StoreError
from tournaments.results.records import MatchRecord
from tournaments.results.standings import Report, tally
from tournaments.results.store import ResultStore, StoredTournament

StartCallback = Callable[[StoredTournament, int, int], None]  # (tournament, matches already done, total)
MatchCallback = Callable[[MatchRecord], None]


def run_tournament(
    db: str | Path,
    config: TournamentConfig,
    executor: Executor,
    new: bool = False,
    on_start: StartCallback | None = None,
    on_match: MatchCallback | None = None,
    act_timeout: float | None = DEFAULT_ACT_TIMEOUT_S,
    match_timeout: float | None = None,
) -> StoredTournament:
    """Play (or finish) ``config``'s tournament and store it in ``db``; ``new`` starts another
    tournament in the file instead of resuming the latest one with the same config. A match stored as an
    infrastructure failure (its worker died) is played again. ``act_timeout`` and ``match_timeout`` limit each
    call of a player's ``act()`` and each match, in seconds (None: no limit); they are not part of the config.
    ``config``'s checkpoint paths are named from the working folder; ``db`` stores it as
    :func:`~tournaments.competitions.checkpoints.in_results_file` writes it."""
    config = in_results_file(config, Path(db))

    with ResultStore(db) as store:
        if not new:
            warn_of_changed_checkpoints(store.tournaments(), config)
        tournament = store.start(config, new)
        limits = {"act_timeout": act_timeout, "match_timeout": match_timeout}
        tasks = [replace(task, **limits, folder=Path(db).absolute().parent) for task in schedule(tournament.config)]
        finished = {match.key for match in store.matches(tournament.id) if not match.infrastructure}
        if on_start is not None:
            on_start(tournament, len(finished), len(tasks))
        todo = sorted((task for task in tasks if task.key not in finished), key=lambda task: -task.games)
        for record in executor.run(todo):  # longest matches first: no worker idles at the end behind one
            store.record(tournament, record)
            if on_match is not None:
                on_match(record)
    return tournament


def load_report(db: str | Path, tournament_id: int | None = None) -> Report:
    """The report of a stored tournament (the latest in the file by default), read without writing; a
    match of a player the tournament does not have (a damaged or edited file) is a :class:`StoreError`."""
    with ResultStore(db, readonly=True) as store:
        tournament = store.tournament(tournament_id)
        matches = store.matches(tournament.id)
    players = set(tournament.config.players)
    strangers = [match for match in matches if not {match.right, match.left} <= players]
    if strangers:
        match = strangers[0]
        spec = match.right if match.right not in players else match.left
        raise StoreError(
            f"{db} is corrupt: tournament {tournament.id} has a match of {match.right} vs {match.left}, "
            f"but {spec} is not one of its players"
        )
    return tally(tournament, matches, len(schedule(tournament.config)))
