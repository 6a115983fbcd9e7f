"""Regenerate every shipped checkpoint (``make checkpoints``): each recipe is an ``arena train`` command
run to its end (a killed run resumes where it stopped: rerun the script), then the greedy evaluation of
the trained player with ``arena play``, :data:`EVAL_GAMES` games from each side against each evaluation opponent; the
checkpoint is copied into ``agents/checkpoints/`` beside a metadata JSON of the same stem: the exact
commands, the training config (seeds, opponents, budget), the wall time, the evaluation scores and the
arena version (:mod:`agents.shipped`).

The pendulum's learners (``pendulum``) come from one ``arena pendulum`` league, each shipped with its
checkpoint after its last episode.

Usage: ``python scripts/make_checkpoints.py [NAME ...] [--runs DIR] [--evaluate] [--table]``, NAME a file stem of
:data:`RECIPES` or ``pendulum`` (all by default). ``--evaluate`` only evaluates the shipped Pong checkpoints
again (the arena's default, fair, timing) and rewrites the evaluation in their metadata; ``--table`` prints
those evaluations as the Markdown table of docs/players.md. Times on the
2-core machine the numbers were measured on are in the README.
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CHECKPOINTS = ROOT / "agents" / "checkpoints"
ARENA = [sys.executable, "-m", "arena.cli.app"]
EVAL_GAMES = 8  # per side and opponent
EVAL_SEED = 101  # the evaluation's match seed, used by no training run


@dataclass(frozen=True)
class Recipe:
    """One training run: the ``arena train`` arguments, which of the run's checkpoints is kept
    (``agent.ckpt``, the last; ``best.ckpt``, the best evaluated), whom it is evaluated against, and
    whether it ships (or is a stage another recipe starts from: ``start_from``, appended to the learner
    spec as ``@<that run's kept checkpoint>``)."""

    stem: str  # agents/checkpoints/<stem><suffix>, and the run's folder under --runs
    suffix: str
    player: str
    train: tuple[str, ...]
    keeps: str
    evaluate: tuple[str, ...]
    start_from: Recipe | None = None
    ships: bool = True


# All but mprl-plus's shipped Pong checkpoints were trained with games capped at 20 000 steps, above the
# arena's default cap (arena/worlds/pong/scoreboard.py says why it is lower); their recipes keep that cap.
CAP = ("--max-steps", "20000")
# The DQN first learns the Atari CPU alone, then a league on the fair arena from both seats: the fixed
# players and a population of its own snapshots, drawn by prioritized fictitious self-play.
DQN_CPU = Recipe(
    "pong_dqn_cpu", ".pt", "dqn",
    ("dqn(eps_steps=50000)", "--vs", "cpu", "--steps", "400000", "--seed", "0", "--eval-every", "50000",
     "--eval-games", "3", *CAP),
    "best.ckpt", ("cpu",), ships=False,
)  # fmt: skip
FIXED = ("mpc", "mprl", "tracker", "cpu")  # the fixed players every league keeps in its pool
LEAGUE = (",".join((*FIXED, "self")), "--sides", "both", "--sampling", "pfsp")
# mprl-plus: 100 league games, then 200 more on another seed.
PLUS_LEAGUE = Recipe(
    "pong_mprl_plus_league", ".ckpt", "mprl-plus",
    ("mprl-plus", "--vs", *LEAGUE, "--episodes", "100", "--seed", "0", "--eval-every", "0"),
    "agent.ckpt", FIXED, ships=False,
)  # fmt: skip
DQN_LEAGUE = Recipe(
    "pong_dqn_league", ".pt", "dqn",
    ("dqn(eps_start=0.3,eps_steps=100000)", "--vs", *LEAGUE, "--steps", "150000", "--seed", "0",
     "--eval-every", "75000", "--eval-games", "8", *CAP),
    "best.ckpt", FIXED, start_from=DQN_CPU, ships=False,
)  # fmt: skip
# Then a long league, 16 games at a time with their envs on the second core: a batch's games are all in the
# two-player arena, so its pool leaves out the Atari CPU, and it holds the champion, mprl-plus.
BATCHED_LEAGUE = "mpc,mprl,mprl-plus,tracker,self"
RECIPES = (
    Recipe(
        "pong_mprl", ".ckpt", "mprl",
        ("mprl", "--vs", "mpc,tracker,cpu", "--sides", "both", "--episodes", "50", "--seed", "0",
         "--eval-every", "0", *CAP),
        "agent.ckpt", ("mpc", "tracker", "cpu"),
    ),
    PLUS_LEAGUE,
    Recipe(
        "pong_mprl_plus", ".ckpt", "mprl-plus",
        ("mprl-plus", "--vs", *LEAGUE, "--episodes", "200", "--seed", "1", "--eval-every", "0"),
        "agent.ckpt", FIXED, start_from=PLUS_LEAGUE,
    ),
    Recipe(
        "pong_ql", ".ckpt", "ql",
        ("ql", "--vs", "cpu", "--episodes", "300", "--seed", "0", "--eval-every", "0", *CAP),
        "agent.ckpt", ("cpu",),
    ),
    DQN_CPU,
    DQN_LEAGUE,
    Recipe(
        "pong_dqn_features", ".pt", "dqn",
        ("dqn(eps_start=0.2,eps_steps=200000)", "--vs", BATCHED_LEAGUE, "--sides", "both", "--sampling", "pfsp",
         "--steps", "1000000", "--seed", "0", "--eval-every", "250000", "--eval-games", "8", "--envs", "16",
         "--env-process"),
        "best.ckpt", FIXED, start_from=DQN_LEAGUE,
    ),
)  # fmt: skip


def arena(*args: str) -> subprocess.CompletedProcess[str]:
    """Run an ``arena`` command, its output shown, failing loudly."""
    print("$ arena " + " ".join(args), flush=True)
    return subprocess.run([*ARENA, *args], cwd=ROOT, check=True, text=True, stdout=subprocess.PIPE)


def mean_reward(player: str, opponent: str, side: str) -> dict[str, float | None]:
    """The mean game reward of ``player`` over ``EVAL_GAMES`` greedy games from ``side``, and the half-width
    of its 95 % interval."""
    from tournaments.results.statistics import mean_ci95

    right, left = (player, opponent) if side == "right" else (opponent, player)
    command = ("play", right, "vs", left, "--games", str(EVAL_GAMES), "--seed", str(EVAL_SEED), "--json", "-")
    games = json.loads(arena(*command).stdout)["match"]["games"]
    mean, half_width = mean_ci95([game["game_reward"][side] for game in games])
    return {"mean": mean, "ci95": half_width}


def evaluation_of(recipe: Recipe, spec: str) -> dict[str, object]:
    """The metadata's evaluation of ``spec``, ``recipe``'s player: against each of its evaluation opponents,
    from both seats (the CPU always plays the left)."""
    scores = {}
    for opponent in recipe.evaluate:
        sides = ("right",) if opponent == "cpu" else ("right", "left")
        scores[opponent] = {side: mean_reward(spec, opponent, side) for side in sides}
    return {
        "games_per_side": EVAL_GAMES,
        "timing": "fair",
        "command": f"arena play {recipe.player} vs OPPONENT --games {EVAL_GAMES} --seed {EVAL_SEED} "
        f"(and OPPONENT vs {recipe.player})",
        "mean_game_reward": scores,
    }


def evaluate_shipped(recipe: Recipe) -> None:
    """Evaluate ``recipe``'s shipped checkpoint (its bare name) again and rewrite its metadata's evaluation."""
    path = (CHECKPOINTS / recipe.stem).with_suffix(".json")
    metadata = json.loads(path.read_text()) | {"evaluation": evaluation_of(recipe, recipe.player)}
    path.write_text(json.dumps(metadata, indent=2, sort_keys=True) + "\n")
    print(f"evaluated {path.relative_to(ROOT)}: {json.dumps(metadata['evaluation']['mean_game_reward'])}", flush=True)


def evaluation_table() -> str:
    """The shipped Pong players' evaluations, from their metadata, as a Markdown table: the mean game
    reward [95 % interval] against each opponent from each seat."""
    opponents = ("cpu", "mpc", "mprl", "tracker")
    header = " | ".join(f"vs `{opponent}`, right / left" for opponent in opponents)
    lines = [f"| player | trained (`scripts/make_checkpoints.py`) | {header} |", "|---|---|" + "---|" * len(opponents)]
    for recipe in RECIPES:
        path = (CHECKPOINTS / recipe.stem).with_suffix(".json")
        if not recipe.ships or not path.is_file():
            continue
        metadata = json.loads(path.read_text())
        scores = metadata["evaluation"]["mean_game_reward"]
        cells = []
        for opponent in opponents:
            seats = scores.get(opponent, {})
            cells.append(" / ".join(_score(seats[side]) for side in ("right", "left") if side in seats) or "—")
        trained = f"{metadata['episodes']} games, {metadata['steps']} steps, {metadata['wall_s'] / 60:.0f} min"
        lines.append(f"| `{recipe.player}` | {trained} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _score(score: dict[str, float | None] | float) -> str:
    """A seat's evaluation: its mean and 95 % half-width, or a bare mean (an evaluation without one)."""
    if isinstance(score, float):
        return f"{score:+.2f}"
    half = score["ci95"]
    return f"{score['mean']:+.2f}" + ("" if half is None else f" ±{half:.2f}")


def make(recipe: Recipe, runs: Path, given: dict[str, Path]) -> None:
    """Train (or resume, or find done) ``recipe``'s run in ``runs``, then evaluate and ship it; a stage
    in ``given`` (by stem) is that file instead of a run."""
    out = runs / recipe.stem
    learner, *options = recipe.train
    if recipe.start_from is not None:
        start = recipe.start_from
        learner += f"@{given.get(start.stem, runs / start.stem / start.keeps)}"
    started = time.perf_counter()
    arena("train", learner, *options, "--out", str(out))
    wall_s = time.perf_counter() - started
    if not recipe.ships:
        return
    kept = out / recipe.keeps
    evaluation = evaluation_of(recipe, f"{recipe.player}@{kept}")
    stages = [recipe]
    while stages[0].start_from is not None:
        stages.insert(0, stages[0].start_from)
    metadata = json.loads((out / "agent.json").read_text())
    metadata |= {
        "regenerate": f"python scripts/make_checkpoints.py {' '.join(stage.stem for stage in stages)}",
        "commands": [_command(stage) for stage in stages if stage.stem not in given],
        "started_from": {stem: _described(path) for stem, path in given.items()},
        "shipped": recipe.keeps,
        "wall_s": round(wall_s, 1),
        "evaluation": evaluation,
    }
    target = CHECKPOINTS / f"{recipe.stem}{recipe.suffix}"
    partial = target.with_name(target.name + ".partial")
    shutil.copyfile(kept, partial)
    partial.replace(target)
    target.with_suffix(".json").write_text(json.dumps(metadata, indent=2, sort_keys=True) + "\n")
    print(f"shipped {target.relative_to(ROOT)}: {json.dumps(evaluation['mean_game_reward'])}", flush=True)


def _described(path: Path) -> dict[str, object]:
    """A given stage's file and what its own metadata says made it."""
    beside = path.with_suffix(".json")
    return {"file": str(path), "metadata": json.loads(beside.read_text()) if beside.is_file() else None}


def _command(recipe: Recipe) -> str:
    """The ``arena train`` command line of a stage, its runs folder written runs/checkpoints."""
    learner, *options = recipe.train
    if recipe.start_from is not None:
        learner += f"@runs/checkpoints/{recipe.start_from.stem}/{recipe.start_from.keeps}"
    return " ".join(["arena", "train", repr(learner) if "(" in learner else learner, *options,
                     "--out", f"runs/checkpoints/{recipe.stem}"])  # fmt: skip


PENDULUM = "pendulum"  # the pendulum's learners ship from one league (arena pendulum), run 1 of it
PENDULUM_LEAGUE = ("pendulum", "--agents", "mprl,ql,dqn", "--episodes", "50", "--seeds", "1", "--seed", "0")
PENDULUM_FILES = {"mprl": "pendulum_mprl.ckpt", "ql": "pendulum_ql.ckpt", "dqn": "pendulum_dqn_features.pt"}
LAST = 10  # the league's last episodes each shipped pendulum player is scored over


def make_pendulum(runs: Path) -> None:
    """The pendulum league (resumed if killed), then each learner's checkpoint after its last episode."""
    from tournaments.results.store import ResultStore, league_key

    out = runs / PENDULUM
    out.mkdir(parents=True, exist_ok=True)
    db = out / "league.sqlite"
    started = time.perf_counter()
    arena(*PENDULUM_LEAGUE, "--db", str(db))
    wall_s = time.perf_counter() - started
    with ResultStore(db, readonly=True) as store:
        league = store.leagues()[-1]
        result = store.league(league.id)
        for player in result.players:
            data = store.checkpoint(league.owner, league_key(player.spec, 0))
            target = CHECKPOINTS / PENDULUM_FILES[player.spec]
            last = player.runs[0][-LAST:]
            metadata = {
                "arena_version": league.arena_version,
                "regenerate": f"python scripts/make_checkpoints.py {PENDULUM}",
                "commands": [
                    " ".join(["arena", *PENDULUM_LEAGUE, "--db", f"runs/checkpoints/{PENDULUM}/league.sqlite"])
                ],
                "league": league.config.to_dict(),
                "episodes": len(player.runs[0]),
                "steps": sum(episode.steps for episode in player.runs[0]),
                "train_s": round(player.wall_s, 1),
                "wall_s": round(wall_s, 1),
                "evaluation": {
                    "what": f"the league's last {LAST} episodes (learning on), run 1",
                    "mean_reward": sum(e.reward for e in last) / len(last),
                    "mean_violations": sum(e.violations for e in last) / len(last),
                    "mean_band_steps": sum(e.band_steps for e in last) / len(last),
                },
            }
            partial = target.with_name(target.name + ".partial")
            partial.write_bytes(data)
            partial.replace(target)
            target.with_suffix(".json").write_text(json.dumps(metadata, indent=2, sort_keys=True) + "\n")
            print(f"shipped {target.relative_to(ROOT)}: {json.dumps(metadata['evaluation'])}", flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("names", nargs="*", help="recipes to run (file stems); all by default")
    parser.add_argument("--runs", type=Path, default=ROOT / "runs" / "checkpoints", help="folder of the runs")
    parser.add_argument(
        "--start-from", action="append", default=[], metavar="STEM=FILE",
        help="use FILE as stage STEM's checkpoint instead of running that stage (recorded in the metadata)",
    )  # fmt: skip
    parser.add_argument("--evaluate", action="store_true", help="only evaluate the shipped Pong checkpoints again")
    parser.add_argument("--table", action="store_true", help="only print the shipped Pong players' evaluations")
    args = parser.parse_args()
    if args.table:
        print(evaluation_table())
        return
    given = {}
    for item in args.start_from:
        stem, _, file = item.partition("=")
        if not file or not Path(file).is_file():
            parser.error(f"--start-from needs STEM=FILE with an existing FILE, got {item!r}")
        given[stem] = Path(file).resolve()
    chosen = [recipe for recipe in RECIPES if not args.names or recipe.stem in args.names]
    unknown = set(args.names) - {recipe.stem for recipe in RECIPES} - {PENDULUM}
    if unknown:
        parser.error(f"unknown recipe(s) {', '.join(sorted(unknown))}; known: {', '.join(r.stem for r in RECIPES)}")
    if args.evaluate:
        for recipe in chosen:
            if recipe.ships:
                evaluate_shipped(recipe)
        return
    for recipe in chosen:
        if recipe.stem not in given:
            make(recipe, args.runs, given)
    if not args.names or PENDULUM in args.names:
        make_pendulum(args.runs)


if __name__ == "__main__":
    main()
