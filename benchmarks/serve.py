"""``arena serve`` measured as a person uses it, against real servers (``arena serve`` / ``arena play --serve``
started as processes on free ports) and Debian's headless Chromium driven by Playwright:

* **key latency**: a key pressed on the page (``keydown``, timed in the browser with ``performance.now()``) to
  the first frame drawn on the canvas in which the human's paddle has moved that way, for ``--presses`` presses
  alternating up and down (``arena play human vs tracker``), median and p99;
* **viewers**: ``--viewers`` pages (WebSocket clients in this process) watching one live match at the game's
  speed (``arena play tracker vs random --serve --points P``): the frames each received against the frames
  played, and the server process's CPU time over the match's wall time (1.0: one core);
* **standings load**: a results file of ``--games`` stored games (made through the store, 10 players, one
  round robin), the page opened in Chromium until its standings table is drawn, cold (first request) and
  warm (median of ``--repeats`` reloads), and the report's own time from ``/api/report``.

    .venv/bin/python benchmarks/serve.py [--presses 60] [--viewers 4] [--games 10000]
"""

from __future__ import annotations

import argparse
import json
import os
import random
import statistics
import sys
import tempfile
import threading
import time
import urllib.request
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tests.browser import chromium  # noqa: E402
from tests.serving import receive_until, send, served  # noqa: E402

LATENCY_PROBE = """
() => {
  window.latencies = [];
  let pressed = null;
  document.addEventListener("keydown", (event) => {
    if (event.repeat) return;
    pressed = {at: performance.now(), row: arena.paddleRow("right"), up: event.key === "ArrowUp"};
  }, true);
  document.addEventListener("arena-frame", (event) => {
    if (pressed === null) return;
    const row = arena.paddleRow("right");
    if (row !== null && pressed.row !== null && (pressed.up ? row < pressed.row : row > pressed.row)) {
      window.latencies.push(event.detail.at - pressed.at);
      pressed = null;
    }
  });
}
"""


def percentile(values: list[float], share: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(share * len(ordered)))]


def key_latency(browser, presses: int, folder: Path) -> dict[str, float]:
    with served("play", "human", "vs", "tracker", "--points", "21", "--db", folder / "latency.db") as server:
        page = browser.new_page()
        page.goto(server.address)
        page.wait_for_function("arena.screen.drawn > 30")
        page.evaluate(LATENCY_PROBE)
        for press in range(presses):
            key = "ArrowUp" if press % 2 == 0 else "ArrowDown"
            page.keyboard.down(key)
            page.wait_for_timeout(250)
            page.keyboard.up(key)
            page.wait_for_timeout(150)
        latencies = page.evaluate("window.latencies")
        page.close()
    return {"presses": presses, "measured": len(latencies), "median_ms": statistics.median(latencies),
            "p99_ms": percentile(latencies, 0.99), "max_ms": max(latencies)}  # fmt: skip


def cpu_seconds(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def viewers(count: int, points: int) -> dict[str, float]:
    with served("play", "tracker", "vs", "random", "--serve", "--points", str(points)) as server:
        sockets = [server.socket() for _ in range(count)]
        received = [0] * count
        ended: list[dict] = [{}] * count
        before, started = cpu_seconds(server.process.pid), time.monotonic()

        def watch(index: int) -> None:
            send(sockets[index], type="watch", match=1)
            receive_until(sockets[index], "match")
            games: list[dict] = []
            while True:
                message, frames = receive_until(sockets[index], "game", "ended", timeout=600)
                received[index] += frames
                if message["type"] == "ended":
                    ended[index] = {"games": games}
                    return
                games.append(message)

        threads = [threading.Thread(target=watch, args=(index,)) for index in range(count)]
        for thread in threads:
            thread.start()
        for thread in threads:
            thread.join()
        wall, cpu = time.monotonic() - started, cpu_seconds(server.process.pid) - before
        for socket in sockets:
            socket.close()
    played = sum(game["steps"] + 1 for game in ended[0]["games"])
    return {"viewers": count, "frames_played": played, "frames_received_min": min(received),
            "frames_received_max": max(received), "wall_s": wall, "server_cores": cpu / wall}  # fmt: skip


def results_file(path: Path, games: int) -> None:
    """A round robin of 10 players with ``games`` games in all (random scores), stored through the store."""
    from tournaments.competitions.schedule import schedule
    from tournaments.play.match import GameResult
    from tournaments.play.rules import GameRules
    from tournaments.results.configs import TournamentConfig
    from tournaments.results.records import MatchRecord
    from tournaments.results.store import ResultStore

    players = tuple(f"tracker(deadzone={zone})" for zone in range(1, 11))
    per_match = games // (len(players) * (len(players) - 1))
    config = TournamentConfig(players, per_match, 0, GameRules(), learn=False)
    rng = random.Random(0)
    with ResultStore(path) as store:
        tournament = store.start(config)
        for task in schedule(config):
            played = []
            for _ in range(per_match):
                loser = rng.randrange(21)
                points = {"right": 21, "left": loser} if rng.random() < 0.5 else {"right": loser, "left": 21}
                played.append(GameResult(points, rng.randrange(2000, 9000), False, 1.0, {}, None, f"{rng.random()}"))
            store.record(tournament, MatchRecord(task.right, task.left, task.seed, played, 1.0))


def standings_load(browser, games: int, repeats: int, folder: Path) -> dict[str, float]:
    db = folder / "big.db"
    results_file(db, games)
    with served("serve", db) as server:
        started = time.perf_counter()
        with urllib.request.urlopen(server.url("/api/report")) as response:
            size = len(response.read())
        report_s = time.perf_counter() - started
        page = browser.new_page()
        loads = []
        for _ in range(repeats + 1):
            started = time.perf_counter()
            page.goto(server.address)
            page.wait_for_selector("#standings-table tbody tr:nth-child(10)")
            loads.append(time.perf_counter() - started)
        page.close()
    return {"games": games, "report_bytes": size, "report_cold_s": report_s, "page_first_s": loads[0],
            "page_warm_median_s": statistics.median(loads[1:])}  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--presses", type=int, default=60)
    parser.add_argument("--viewers", type=int, default=4)
    parser.add_argument("--points", type=int, default=21, help="points of the watched match")
    parser.add_argument("--games", type=int, default=10_000)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    from playwright.sync_api import sync_playwright

    with tempfile.TemporaryDirectory() as folder, sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=str(chromium()), args=["--no-sandbox"])
        results = {
            "key_latency": key_latency(browser, args.presses, Path(folder)),
            "viewers": viewers(args.viewers, args.points),
            "standings_load": standings_load(browser, args.games, args.repeats, Path(folder)),
        }
        browser.close()
    print(json.dumps(results, indent=2))


if __name__ == "__main__":
    main()
