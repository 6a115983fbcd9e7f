"""``arena serve`` as a server (a real uvicorn in another process, driven over HTTP and WebSockets by their
clients): the standings are ``arena results --json``'s, a replay ends on the stored score, a human's game is
stored and replays identically with ``arena replay``, a human who leaves stores nothing, and every bad input is
one clear message. tests/test_serve_browser.py drives the same page in a real Chromium."""

from __future__ import annotations

import json
import sqlite3
import time
import urllib.error
import urllib.request
from pathlib import Path

import cv2
import numpy as np
import pytest
from websockets.exceptions import InvalidStatus

from agents.scripted.human import HumanAbsentError, HumanPlayer, Keys
from arena.worlds.pong.actions import DOWN, STAY, UP
from tests.helpers import arena, copy_of, count_rows, refused
from tests.serving import receive_until, send, served
from tournaments.competitions.replay import find_game, replay, with_human_actions
from tournaments.results.store import ResultStore
from tournaments.web.app import MAX_GAMES

pytestmark = pytest.mark.slow  # plays whole games, trains, or runs the CLI in subprocesses


def fetch(url: str, headers: dict[str, str] | None = None) -> tuple[int, bytes, dict[str, str]]:
    request = urllib.request.Request(url, headers=headers or {})
    try:
        with urllib.request.urlopen(request, timeout=30) as response:
            return response.status, response.read(), dict(response.headers)
    except urllib.error.HTTPError as error:
        return error.code, error.read(), dict(error.headers)


def results_json(db: Path, *args: str) -> dict:
    """The report of ``arena results DB ARGS --json -``, without the command line and version it is written with."""
    result = arena("results", db, *args, "--json", "-")
    assert result.exit_code == 0, result.output
    document = json.loads(result.stdout)
    return {key: value for key, value in document.items() if key not in ("arena_version", "command")}


def test_keys_hold_the_last_state_sent_and_a_tap_plays_one_step():
    keys = Keys()
    assert keys.action() == STAY
    keys.hold(up=True, down=False)
    assert [keys.action(), keys.action()] == [UP, UP]  # held: every step until it is let go
    keys.hold(up=False, down=False)
    assert keys.action() == STAY
    keys.hold(up=False, down=True)
    keys.hold(up=False, down=False)  # pressed and let go between two steps
    assert [keys.action(), keys.action()] == [DOWN, STAY]
    keys.hold(up=True, down=True)
    assert keys.action() == STAY
    keys.leave()
    with pytest.raises(HumanAbsentError, match="left"):
        keys.action()


def test_a_human_plays_only_on_the_page_or_from_stored_actions(tmp_path):
    player = HumanPlayer()
    with pytest.raises(HumanAbsentError, match="only on the page"):
        player.act({})
    player.play_back(bytes([UP, DOWN]))
    assert [player.act({}), player.act({})] == [UP, DOWN]
    with pytest.raises(HumanAbsentError, match="ends after 2 steps"):
        player.act({})


def test_the_standings_are_those_of_arena_results_json_and_follow_the_file(results_db, tmp_path):
    db = copy_of(results_db, tmp_path)
    with served("serve", db) as server:
        status, body, headers = fetch(server.url("/api/report"))
        assert status == 200
        assert json.loads(body)["report"] == results_json(db)
        status, _, _ = fetch(server.url("/api/report"), {"If-None-Match": headers["etag"]})
        assert status == 304  # unchanged file: nothing made again
        # a second tournament written while the page polls: the report follows it
        done = arena("tournament", "--agents", "tracker,random", "--games", "1", "--points", "1", "--workers", "1",
                     "--db", db, "--seed", "7")  # fmt: skip
        assert done.exit_code == 0, done.output
        deadline = time.monotonic() + 60
        while (status := fetch(server.url("/api/report"), {"If-None-Match": headers["etag"]}))[0] == 304:
            assert time.monotonic() < deadline  # the report of the file as it is now comes within a poll or two
            time.sleep(0.2)
        served_report = json.loads(status[1])
        assert served_report["report"] == results_json(db)
        assert [held["id"] for held in served_report["tournaments"]] == [1, 2]
        status, body, _ = fetch(server.url("/api/report?tournament=1"))
        assert json.loads(body)["report"] == results_json(db, "--tournament", "1")
        status, body, _ = fetch(server.url("/api/report?tournament=9"))
        assert status == 404 and "holds no tournament 9" in json.loads(body)["error"]
        status, body, _ = fetch(server.url("/api/report?tournament=../etc"))
        assert status == 400


def test_a_replay_streams_every_frame_and_ends_on_the_stored_score(results_db):
    stored = results_json(results_db)["matches"]
    with served("serve", results_db) as server, server.socket() as socket:
        send(socket, type="replay", game="1/2")
        header, _ = receive_until(socket, "replay")
        ended, frames = receive_until(socket, "replayed")
    game = stored[0]["games"][1]
    assert header["stored"] == {"points": game["points"], "steps": game["steps"]}
    assert ended["points"] == game["points"] and ended["steps"] == game["steps"] and ended["same"]
    assert frames == game["steps"] + 1  # the opening's frame, then one a step


def test_bad_messages_get_one_clear_message_each_and_the_socket_goes_on(results_db):
    with served("serve", results_db) as server, server.socket() as socket:
        for message, words in [
            ("x" * 5000, "at most 1024 bytes"),
            ("{not json", "must be JSON"),
            ("[1, 2]", "must be an object"),
            ('{"type": "delete"}', "type is one of"),
            ('{"type": "replay", "game": "99/1"}', "has no game 99/1"),
            ('{"type": "replay", "game": "1/1", "tournament": "../x"}', "tournament must be a whole number"),
            ('{"type": "start", "right": "nobody", "left": "tracker"}', "unknown pong agent"),
            ('{"type": "start", "right": "<img src=x>", "left": "tracker"}', "malformed agent spec '<img src=x>'"),
            ('{"type": "start", "right": "tracker", "left": "cpu", "points": 100000}', "points must be a whole number"),
            ('{"type": "start", "right": "cpu", "left": "tracker"}', "only the left paddle"),
            ('{"type": "keys", "up": "yes", "down": false}', "up must be true or false"),
            ('{"type": "watch", "match": 7}', "no live match 7"),
            ('{"type": "start", "right": "human", "left": "human"}', "human vs human is not one"),
        ]:
            socket.send(message)
            error, frames = receive_until(socket, "error")
            assert words in error["message"] and frames == 0, (message, error)
        socket.send(b"\x00binary")
        error, _ = receive_until(socket, "error")
        assert "not binary" in error["message"]
        send(socket, type="replay", game="1/1")  # after all that, the socket still works
        assert receive_until(socket, "replayed")[0]["same"]


def replayed_frames(db: Path, label: str) -> list[np.ndarray]:
    """The frames of game ``label`` of the latest tournament in ``db``, replayed."""
    frames: list[np.ndarray] = []
    with ResultStore(db, readonly=True) as store:
        tournament = store.tournament()
        stored = with_human_actions(store, find_game(tournament, store.matches(tournament.id), label))
    replay(stored, db.parent, frames.append)
    return frames


def test_a_human_game_through_the_page_is_stored_and_replays_identically(tmp_path):
    db = tmp_path / "human.db"
    live: list[np.ndarray] = []
    with served("serve", db) as server, server.socket() as socket:
        send(socket, type="start", right="tracker", left="human", points=1, seed=3)
        receive_until(socket, "seat")
        held = {1: {"up": True, "down": False}, 20: {"up": False, "down": True}, 35: {"up": False, "down": False}}
        while True:
            item = socket.recv(timeout=60)
            if isinstance(item, bytes):
                live.append(
                    cv2.cvtColor(cv2.imdecode(np.frombuffer(item, np.uint8), cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB)
                )
                if len(live) in held:
                    send(socket, type="keys", **held[len(live)])
                continue
            message = json.loads(item)
            assert message["type"] != "abandoned", message
            if message["type"] == "ended":
                break
    assert message["stored"] == 1
    listed = arena("replay", db)
    assert listed.exit_code == 0 and "tracker" in listed.output and "human" in listed.output, listed.output
    again = arena("replay", db, "1/1")
    assert again.exit_code == 0, again.output
    assert "the same game" in again.output
    replayed = replayed_frames(db, "1/1")
    assert len(replayed) == len(live) and all(np.array_equal(a, b) for a, b in zip(replayed, live, strict=True))
    with sqlite3.connect(f"file:{db}?mode=ro", uri=True) as connection:
        (actions,) = connection.execute("SELECT data FROM checkpoint WHERE key LIKE 'actions/%/0/left'").fetchone()
    assert {UP, DOWN} <= set(actions) and len(actions) == len(live) - 1  # the keys sent, one action a step
    # the stored actions are what the replay plays: others make another game
    with sqlite3.connect(db) as connection:
        connection.execute("UPDATE checkpoint SET data = ? WHERE key LIKE 'actions/%'", (bytes(len(actions)),))
    still = replayed_frames(db, "1/1")
    assert not all(np.array_equal(a, b) for a, b in zip(still, live, strict=False))


def test_a_human_who_leaves_mid_game_stores_nothing_and_a_taken_seat_is_refused(tmp_path):
    db = tmp_path / "left.db"
    with served("play", "human", "vs", "tracker", "--points", "21", "--db", db) as server:
        assert server.address.endswith("?match=1&seat=right")
        with server.socket() as player:
            send(player, type="seat", match=1, side="right")
            receive_until(player, "seat")
            with server.socket() as other:
                send(other, type="seat", match=1, side="right")
                error, _ = receive_until(other, "error")
                assert "the right seat of match 1 is taken" in error["message"]
                send(other, type="seat", match=1, side="left")
                error, _ = receive_until(other, "error")
                assert "not a human's (tracker)" in error["message"]
                send(other, type="watch", match=1)
                receive_until(other, "match")
                frames, deadline = 0, time.monotonic() + 30
                while frames < 10 and time.monotonic() < deadline:
                    frames += isinstance(other.recv(timeout=30), bytes)
                player.close()  # mid-game
                abandoned, _ = receive_until(other, "abandoned")
        assert "left the game" in abandoned["message"] and "not stored" in abandoned["message"]
    assert count_rows(db, "match") == 0 and count_rows(db, "tournament") == 0


def test_a_server_off_this_machine_needs_its_token_and_pages_of_other_sites_get_no_socket(results_db):
    with served("serve", results_db, "--host", "0.0.0.0") as server:
        assert "token=" in server.address
        assert any("printed only here" in line for line in server.lines)
        plain = server.origin.replace(server.origin.split("//")[1].split(":")[0], "127.0.0.1")
        status, body, _ = fetch(plain + "/api/report")
        assert status == 403 and b"needs its token" in body
        status, body, _ = fetch(plain + "/api/report?token=wrong")
        assert status == 403
        status, _, _ = fetch(server.url("/api/report").replace(server.origin, plain))
        assert status == 200
    with served("serve", results_db) as server:
        with pytest.raises(InvalidStatus), server.socket(origin="http://evil.example"):
            pass
        with server.socket(origin=server.origin) as socket:
            send(socket, type="matches")
            assert receive_until(socket, "matches")[0]["matches"] == []


def test_bad_command_lines_are_refused_with_one_line(tmp_path):
    refused(arena("serve", tmp_path, "--port", "0"), "a directory")
    refused(arena("play", "human", "vs", "nobody"), "unknown pong agent")
    refused(arena("play", "human", "vs", "human", "--port", "0"), "human vs human is not one")
    refused(arena("play", "human", "vs", "tracker", "--video", tmp_path / "v.mp4"), "takes no --video")
    refused(arena("serve", "--host", "no-such-host.invalid", "--port", "0"), "cannot listen on no-such-host.invalid")


def test_a_match_whose_pages_all_left_stops_and_frees_its_place(results_db):
    with served("serve", results_db) as server:
        for _ in range(MAX_GAMES + 1):  # more matches than play at once, each left by its page
            with server.socket() as socket:
                send(socket, type="start", right="tracker", left="tracker", points=99, speed=8)
                receive_until(socket, "match")
            deadline = time.monotonic() + 60
            while (states := listed_states(server)) and states[-1] != "abandoned":  # stopped at its next step
                assert time.monotonic() < deadline, states
                time.sleep(0.2)
        assert listed_states(server) == ["abandoned"] * (MAX_GAMES + 1)


def listed_states(server) -> list[str]:
    """The states of the server's live matches, as a page lists them."""
    with server.socket() as socket:
        send(socket, type="matches")
        return [match["state"] for match in receive_until(socket, "matches")[0]["matches"]]


def test_a_match_of_arena_play_serve_waits_for_its_first_page_and_shows_it_every_frame():
    with served("play", "tracker", "vs", "random", "--serve", "--points", "1", "--games", "2") as server:
        assert server.address.endswith("/?match=1")
        time.sleep(1)  # nothing is played before a page watches
        with server.socket() as socket:
            send(socket, type="watch", match=1)
            assert receive_until(socket, "match")[0]["state"] == "playing"
            played = []
            while (message := receive_until(socket, "game", "ended"))[0]["type"] == "game":
                played.append(message)
    assert [game["game"] for game, _ in played] == [1, 2]
    first_frames = played[0][1]
    assert first_frames == played[0][0]["steps"] + 1 and played[1][1] == played[1][0]["steps"] + 1
    assert message[0]["stored"] is None  # a match without a human is not stored
