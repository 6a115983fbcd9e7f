"""The tables of a results file (``sqlite3 FILE .schema`` shows them), at schema version
:data:`SCHEMA_VERSION` (the file's ``PRAGMA user_version``, see :mod:`tournaments.results.database`).

Every kind of run has a table of the same shape (:data:`RUN_TABLES`): one row per run, its config as JSON,
the config's SHA-256 (:meth:`~tournaments.results.configs.TournamentConfig.digest`: the run's key), the
start time (ISO 8601, UTC), the ``arena`` version that started it, and its generation: the n-th run of one
config (a config played again as a new run) has generation n, unique with the digest, so that two starters
of one config make one run. Their units of work:

* ``match``: one row per *finished* match of a ``tournament``: both players as full specs with their sides
  (``right_spec`` plays the green paddle), the match seed, the wall time, when it finished, the traceback
  if the match failed (a failed match has no games) and whether that failure was the infrastructure's
  (``infrastructure``: its worker died); ``UNIQUE (tournament_id, right_spec, left_spec)``;
* ``game``: the games of each match: points per side, ``game_reward`` (the paper's metric, own minus
  opponent points, from the right player's view), steps, whether the step cap truncated it, wall
  time, each player's statistics as JSON (``{"right": {...}, "left": {...}}``), the opening it started
  from (JSON, NULL for the power-on position) and its fingerprint (replays of one game share it);
* ``league_episode``: every episode of every player of a ``league``: run (seed index) and episode
  (0-based), reward, steps in the ±5° band, steps, safety violations, falls, the player's statistics as
  JSON, the wall time and, for run 0, θ at every step (float32 bytes; the paper's Fig. 6);
* ``curve_point``: the learning curve of a ``training`` run, a row per training game or evaluation
  (:class:`~tournaments.results.records.CurvePoint`);
* ``checkpoint``: the latest checkpoint of each learner of a league or a training run (the bytes of its
  checkpoint file), by owner (``league/3``) and key.
"""

from __future__ import annotations

from tournaments.results.configs import LeagueConfig, TournamentConfig, TrainingConfig

SCHEMA_VERSION = 3
RUN_TABLES: dict[type, str] = {TournamentConfig: "tournament", LeagueConfig: "league", TrainingConfig: "training"}
_RUN = """
CREATE TABLE {table} (
    id INTEGER PRIMARY KEY,
    config TEXT NOT NULL,
    config_hash TEXT NOT NULL,
    started_at TEXT NOT NULL,
    arena_version TEXT NOT NULL,
    generation INTEGER NOT NULL,
    UNIQUE (config_hash, generation)
);"""
SCHEMA = (
    "".join(_RUN.format(table=table) for table in RUN_TABLES.values())
    + """
CREATE TABLE match (
    id INTEGER PRIMARY KEY,
    tournament_id INTEGER NOT NULL REFERENCES tournament (id),
    right_spec TEXT NOT NULL,
    left_spec TEXT NOT NULL,
    seed INTEGER NOT NULL,
    wall_s REAL NOT NULL,
    finished_at TEXT NOT NULL,
    error TEXT,
    infrastructure INTEGER NOT NULL,
    UNIQUE (tournament_id, right_spec, left_spec)
);
CREATE TABLE game (
    match_id INTEGER NOT NULL REFERENCES match (id),
    game_index INTEGER NOT NULL,
    right_points INTEGER NOT NULL,
    left_points INTEGER NOT NULL,
    game_reward INTEGER GENERATED ALWAYS AS (right_points - left_points) VIRTUAL,
    steps INTEGER NOT NULL,
    truncated INTEGER NOT NULL,
    wall_s REAL NOT NULL,
    stats TEXT NOT NULL,
    opening TEXT,
    fingerprint TEXT,
    PRIMARY KEY (match_id, game_index)
);
CREATE TABLE league_episode (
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
    wall_s REAL NOT NULL,
    theta BLOB,
    PRIMARY KEY (league_id, spec, run, episode)
);
CREATE TABLE curve_point (
    training_id INTEGER NOT NULL REFERENCES training (id),
    point INTEGER NOT NULL,
    kind TEXT NOT NULL,
    episode INTEGER NOT NULL,
    step INTEGER NOT NULL,
    game_reward REAL NOT NULL,
    points REAL NOT NULL,
    opponent_points REAL NOT NULL,
    steps INTEGER NOT NULL,
    truncated INTEGER NOT NULL,
    wall_s REAL NOT NULL,
    stats TEXT NOT NULL,
    opponent TEXT NOT NULL,
    side TEXT NOT NULL,
    PRIMARY KEY (training_id, point)
);
CREATE TABLE checkpoint (
    owner TEXT NOT NULL,
    key TEXT NOT NULL,
    data BLOB NOT NULL,
    PRIMARY KEY (owner, key)
);
"""
)
