"""A stored game replayed for a page: the emulator plays it again from its opening in a thread
(:func:`~tournaments.competitions.replay.replay`, as ``arena replay`` does) and each frame goes to the page as
it is made, as fast as the page takes them; the page keeps them and plays them at the speed it is set to.
The last message says the replay's score and steps beside the stored ones."""

from __future__ import annotations

import threading
from collections.abc import Callable
from pathlib import Path

from tournaments.competitions.replay import find_game, replay, with_human_actions
from tournaments.results.store import ResultStore
from tournaments.web.live import png
from tournaments.web.pages import Page, PageGone


def start_replay(db: Path, tournament: int | None, label: str, page: Page, done: Callable[[], None]) -> None:
    """Find game ``label`` (``M/G``) of ``tournament`` (None: the latest) in ``db`` (read only), tell the page
    what it is, and replay it to the page in a thread, which calls ``done`` when it ends; a game that is
    not there raises here (a :class:`~arena.core.errors.UserError`)."""
    with ResultStore(db, readonly=True) as store:
        stored_tournament = store.tournament(tournament)
        stored = with_human_actions(store, find_game(stored_tournament, store.matches(stored_tournament.id), label))
    game = stored.game
    page.send({"type": "replay", "tournament": stored_tournament.id, "game": label, "right": stored.match.right,
               "left": stored.match.left, "stored": {"points": game.points, "steps": game.steps}})  # fmt: skip

    def run() -> None:
        try:
            again = replay(stored, db.parent, lambda frame: page.wait_to_send(png(frame)))
            same = (again.points, again.steps) == (game.points, game.steps)
            page.wait_to_send({"type": "replayed", "game": label, "points": again.points, "steps": again.steps,
                               "stored": {"points": game.points, "steps": game.steps}, "same": same})  # fmt: skip
        except PageGone:
            pass
        except Exception as error:  # a checkpoint that changed, a player that breaks: the page is told
            if not page.closed:
                page.send({"type": "error", "message": f"the replay of game {label} failed: {error}"})
        finally:
            done()

    threading.Thread(target=run, name=f"replay-{label}", daemon=True).start()
