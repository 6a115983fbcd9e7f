"""The page of ``arena serve`` in a real headless Chromium (Debian's, driven by Playwright): the standings it
shows are ``arena results --json``'s ranking, a replay ends on the stored score, the keys move the human's
paddle (read from the frames on the canvas), a human's game stored through the page replays identically with
``arena replay``, and bad input is one clear message on the page with nothing stored."""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path

import pytest

from tests.browser import chromium, missing_browser
from tests.helpers import arena, copy_of, count_rows
from tests.serving import served

pytestmark = [pytest.mark.slow, pytest.mark.skipif(missing_browser() is not None, reason=str(missing_browser()))]

TIMEOUT_MS = 60_000


@pytest.fixture(scope="module")
def browser() -> Iterator[object]:
    from playwright.sync_api import sync_playwright

    with sync_playwright() as playwright:
        launched = playwright.chromium.launch(executable_path=str(chromium()), args=["--no-sandbox"])
        yield launched
        launched.close()


def new_page(browser, address: str):
    page = browser.new_page(viewport={"width": 1280, "height": 900})
    page.set_default_timeout(TIMEOUT_MS)
    errors: list[str] = []
    requested: list[str] = []
    page.on("pageerror", lambda error: errors.append(str(error)))
    page.on("request", lambda request: requested.append(request.url))
    page.on("websocket", lambda socket: requested.append(socket.url))
    page.goto(address)
    page.errors = errors  # what the page's scripts raised, which must stay empty
    page.requested = requested  # every address the page asked for
    return page


def report_of(db: Path) -> dict:
    result = arena("results", db, "--json", "-")
    assert result.exit_code == 0, result.output
    return json.loads(result.stdout)


def wait_for_text(page, element: str, text: str) -> None:
    """Wait until the element with id ``element`` shows ``text``."""
    shows = "([id, text]) => document.getElementById(id).textContent.includes(text)"
    page.wait_for_function(shows, arg=[element, text])


def message_of(page) -> str:
    page.wait_for_selector("#message:not([hidden])")
    return page.inner_text("#message")


def test_the_standings_page_shows_the_ranking_of_arena_results_and_a_replay_ends_on_the_stored_score(
    browser, results_db, tmp_path
):
    db = copy_of(results_db, tmp_path)
    report = report_of(db)
    with served("serve", db) as server:
        page = new_page(browser, server.address)
        page.wait_for_selector("#standings-table tbody tr")
        rows = page.eval_on_selector_all("#standings-table tbody tr", "rows => rows.map(r => r.dataset.player)")
        assert rows == [standing["player"] for standing in report["standings"]]
        first = report["standings"][0]
        assert page.inner_text("#standings-table tbody tr >> nth=0").split("\t")[2] == f"{first['rating']:.0f}"

        game = report["matches"][0]["games"][1]
        page.click("text=Games")
        page.select_option("#replay-speed", "8")
        page.click("#games-table tbody tr:nth-child(2) button")
        wait_for_text(page, "screen-status", "final score")
        right, left, steps = game["points"]["right"], game["points"]["left"], game["steps"]
        assert page.inner_text("#screen-status") == (
            f"final score {right}-{left} in {steps} steps; stored {right}-{left} in {steps}: the same game"
        )
        assert page.inner_text("#step") == f"step {steps} / {steps}"
        page.fill("#scrubber", "0")  # the scrubber steps back to the opening
        assert page.inner_text("#step") == f"step 0 / {steps}"
        assert page.errors == []
        host = server.origin.split("//", 1)[1]
        assert page.requested and all(url.split("//", 1)[1].startswith(host + "/") for url in page.requested), (
            page.requested
        )  # nothing from anywhere else

        page.click("text=Standings")  # a tournament written meanwhile: the open page follows the file
        done = arena("tournament", "--agents", "tracker,random", "--games", "1", "--points", "1", "--workers", "1",
                     "--db", db, "--seed", "7")  # fmt: skip
        assert done.exit_code == 0, done.output
        page.wait_for_function("document.querySelectorAll('#tournament option').length === 2")
        page.wait_for_function("document.querySelectorAll('#standings-table tbody tr').length === 2")
        rows = page.eval_on_selector_all("#standings-table tbody tr", "rows => rows.map(r => r.dataset.player)")
        assert rows == [standing["player"] for standing in report_of(db)["standings"]]


def paddle_row(page) -> float:
    return page.evaluate("arena.paddleRow('right')")


def test_keys_move_the_humans_paddle_and_a_taken_seat_or_a_human_who_leaves_is_one_message(browser, tmp_path):
    db = tmp_path / "left.db"
    with served("play", "human", "vs", "tracker", "--points", "21", "--db", db) as server:
        player = new_page(browser, server.address)
        wait_for_text(player, "screen-status", "you play right")
        player.wait_for_function("arena.screen.drawn > 20")
        start = paddle_row(player)
        player.keyboard.down("ArrowUp")
        player.wait_for_function(f"arena.paddleRow('right') < {start} - 10")
        player.keyboard.up("ArrowUp")
        high = paddle_row(player)
        player.keyboard.down("s")
        player.wait_for_function(f"arena.paddleRow('right') > {high} + 10")
        player.keyboard.up("s")

        other = new_page(browser, server.address)  # the same seat, from a second browser
        assert "the right seat of match 1 is taken by another page" in message_of(other)
        other.evaluate("arena.send({type: 'keys', up: 'x'.repeat(5000), down: false})")
        wait_for_text(other, "message", "at most 1024 bytes")
        other.evaluate("arena.send({type: 'watch', match: 1})")
        other.wait_for_function("arena.screen.drawn > 5")
        player.close()  # mid-game
        wait_for_text(other, "message", "not stored")
        assert "the human player left the game" in message_of(other)
        assert other.errors == []
    assert count_rows(db, "match") == 0 and count_rows(db, "tournament") == 0


def test_a_human_game_played_on_the_page_is_stored_and_replays_identically(browser, tmp_path):
    db = tmp_path / "human.db"
    with served("serve", db) as server:
        page = new_page(browser, server.address)
        page.click("text=Play")
        page.fill("#right-spec", "<img src=x onerror=alert(1)>")
        page.click("#start-button")
        assert message_of(page) == (
            "malformed agent spec '<img src=x onerror=alert(1)>' (expected name(key=value,...)@checkpoint)"
        )
        assert page.locator("#message img").count() == 0  # shown as text, never as HTML
        page.fill("#right-spec", "nobody")
        page.click("#start-button")
        wait_for_text(page, "message", "unknown pong agent 'nobody'")

        page.fill("#right-spec", "tracker")
        page.fill("#left-spec", "human")
        page.fill("#points", "1")
        page.click("#start-button")
        wait_for_text(page, "screen-status", "you play left")
        page.locator("body").click(position={"x": 5, "y": 5})  # the keys go to the page, not to a field
        page.keyboard.down("ArrowDown")
        page.wait_for_timeout(800)
        page.keyboard.up("ArrowDown")
        page.keyboard.down("w")
        wait_for_text(page, "screen-status", "stored as tournament")
        page.keyboard.up("w")
        assert "stored as tournament 1 of human.db" in page.inner_text("#screen-status")
        assert page.errors == []
    again = arena("replay", db, "1/1")
    assert again.exit_code == 0, again.output
    assert "the same game" in again.output and "tracker" in again.output and "human" in again.output
