"""Pendulum leagues in the tournaments' SQLite results file (:class:`tournaments.results.store.ResultStore`).

Two tables beside the tournament ones (``sqlite3 FILE .schema`` shows them):

* ``league``: one row per league run: its config as JSON (players, episodes, seeds, seed, max_steps,
  and each player's wall time), when it was stored (ISO 8601, UTC) and the ``arena`` version;
* ``league_episode``: every episode of every player: run (seed index) and episode (0-based), reward,
  steps in the ±5° band, steps, safety violations, falls and the player's statistics as JSON.

A league is written in one transaction once it has finished (a killed league leaves nothing behind,
and a league takes minutes, not hours); every league gets a new row, nothing is ever replaced.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from arena import __version__
from tournaments.competitions.league import Episode, LeagueResult, PlayerResult
from tournaments.results.store import ResultStore, StoreError

LEAGUE_SCHEMA = """
CREATE TABLE IF NOT EXISTS league (
    id INTEGER PRIMARY KEY,
    config TEXT NOT NULL,
    stored_at TEXT NOT NULL,
    arena_version TEXT NOT NULL
);
CREATE TABLE IF NOT EXISTS league_episode (
    league_id INTEGER NOT NULL REFERENCES league (id),
    spec TEXT NOT NULL,
    run INTEGER NOT NULL,
    episode INTEGER NOT NULL,
    reward REAL NOT NULL,
    band_steps INTEGER NOT NULL,
    steps INTEGER NOT NULL,
    violations INTEGER NOT NULL,
    falls INTEGER NOT NULL,
    stats TEXT NOT NULL,
    PRIMARY KEY (league_id, spec, run, episode)
);
"""


@dataclass(frozen=True)
class StoredLeague:
    """A league row: its id, config and when it was stored."""

    id: int
    config: dict[str, Any]
    stored_at: str
    arena_version: str


class LeagueStore(ResultStore):
    """A results file that also holds pendulum leagues."""

    def __init__(self, path: str | Path, readonly: bool = False) -> None:
        super().__init__(path, readonly)
        if not readonly:
            self._db.executescript(f"BEGIN; {LEAGUE_SCHEMA} COMMIT;")

    def record_league(self, result: LeagueResult) -> int:
        """Store a finished league and all its episodes in one transaction; returns the league's id."""
        config = {key: value for key, value in result.to_dict().items() if key != "players"}
        config["wall_s"] = {player.spec: player.wall_s for player in result.players}
        with self._db:
            cursor = self._db.execute(
                "INSERT INTO league (config, stored_at, arena_version) VALUES (?, ?, ?)",
                (json.dumps(config, sort_keys=True), datetime.now(UTC).isoformat(timespec="seconds"), __version__),
            )
            league_id = int(cursor.lastrowid)
            self._db.executemany(
                "INSERT INTO league_episode (league_id, spec, run, episode, reward, band_steps, steps, violations,"
                " falls, stats) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                [
                    (
                        league_id,
                        player.spec,
                        run,
                        index,
                        e.reward,
                        e.band_steps,
                        e.steps,
                        e.violations,
                        e.falls,
                        json.dumps(e.stats, sort_keys=True, default=float),
                    )
                    for player in result.players
                    for run, episodes in enumerate(player.runs)
                    for index, e in enumerate(episodes)
                ],
            )
        return league_id

    def leagues(self) -> list[StoredLeague]:
        """Every league in the file, oldest first (none in a file from before leagues were stored)."""
        if not self._has_league_tables():
            return []
        rows = self._db.execute("SELECT id, config, stored_at, arena_version FROM league ORDER BY id").fetchall()
        return [StoredLeague(id_, json.loads(config), stored, version) for id_, config, stored, version in rows]

    def league(self, league_id: int) -> LeagueResult:
        """A stored league as a :class:`LeagueResult` (without θ traces, which are not stored)."""
        found = [league for league in self.leagues() if league.id == league_id]
        if not found:
            raise StoreError(f"{self.path} holds no league {league_id}")
        config = found[0].config
        players = []
        for spec in config["agents"]:
            runs: list[list[Episode]] = [[] for _ in range(config["seeds"])]
            for run, reward, band, steps, violations, falls, stats in self._db.execute(
                "SELECT run, reward, band_steps, steps, violations, falls, stats FROM league_episode"
                " WHERE league_id = ? AND spec = ? ORDER BY run, episode",
                (league_id, spec),
            ):
                runs[run].append(Episode(reward, band, steps, violations, falls, json.loads(stats)))
            players.append(PlayerResult(spec, runs, theta=[], wall_s=config["wall_s"][spec]))
        return LeagueResult(
            list(config["agents"]), config["episodes"], config["seeds"], config["seed"], config["max_steps"], players
        )

    def _has_league_tables(self) -> bool:
        query = "SELECT count(*) FROM sqlite_master WHERE type = 'table' AND name = 'league'"
        return self._db.execute(query).fetchone()[0] == 1
