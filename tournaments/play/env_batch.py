"""The envs of a batch of games (:func:`~tournaments.play.batch.play_seated_games`), slot by slot: in this process
(:class:`LocalEnvs`), or in a worker process (:class:`WorkerEnvs`), where they step on another core while
this process acts and learns.

A step is sent (:meth:`EnvBatch.step_async`) apart from taking its results (:meth:`EnvBatch.step_wait`), the
oldest first, so that the games can be split into groups that take turns: while one group's envs step in
the worker, the learner learns from another group's last step and acts for it. A reset answers at once
(the game's first observation is needed to act on). Envs in this process can show what they render
(:class:`LocalEnvs`' ``on_frame``: one game's video). What every game sees does not depend on where its
env runs: the worker builds each env with the same factory, an env is deterministic in its seed and its
actions, and the observations, rewards and infos come back as they left the env (pickled and unpickled).
"""

from __future__ import annotations

import signal
import traceback
from collections import deque
from collections.abc import Callable, Sequence
from contextlib import suppress
from multiprocessing import get_context
from multiprocessing.connection import Connection, wait
from typing import Any, Protocol

import numpy as np

from arena.core.sides import Side

Actions = dict[Side, int]  # one env step's actions, by side
Reset = tuple[dict[Side, Any], dict[Side, dict[str, Any]]]  # a parallel env's reset: observations, infos
# a parallel env's step: observations, rewards, terminations, truncations, infos
Step = tuple[dict[Side, Any], dict[Side, float], dict[Side, bool], dict[Side, bool], dict[Side, dict[str, Any]]]
REPLY_TIMEOUT_S = 60.0  # an env step takes milliseconds; a worker silent this long is stuck, not busy
FrameCallback = Callable[[np.ndarray], None]
START_TIMEOUT_S = 300.0  # a fresh interpreter importing the main module and the envs' code, on a busy machine
CLOSE_TIMEOUT_S = 5.0  # how long a worker told to close may take to finish its step and exit


class EnvBatch(Protocol):
    """The envs of game slots ``0..len-1``, all of one kind. Envs whose players decide in turn (:func:`in_turns`)
    are played in their turn order: :meth:`reset` starts a game with the first side's observation,
    :meth:`first_turn` plays the first side's actions, and a step sent plays the second side's."""

    @property
    def turn_order(self) -> tuple[Side, Side] | None:
        """Who decides first and second in each step (None: every side on the same observation)."""
        ...

    def __len__(self) -> int: ...

    def reset(self, slot: int, seed: int, options: dict[str, Any] | None = None) -> Reset:
        """Start a new game in ``slot``: the env's ``reset(seed=seed, options=options)`` (``start``, in turns;
        ``options``: an opening, :mod:`tournaments.play.openings`)."""
        ...

    def first_turn(self, slots: Sequence[int], actions: Sequence[int]) -> list[Any]:
        """In turns: the first side's action in each env of ``slots``; the second side's observations."""
        ...

    def step_async(self, slots: Sequence[int], actions: Sequence[Actions]) -> None:
        """Send one step to each env of ``slots``, with its actions (in turns, the second side's is played)."""
        ...

    def step_wait(self) -> list[Step]:
        """The results of the oldest step sent and not yet taken, in the order of its slots."""
        ...

    def close(self) -> None: ...


class LocalEnvs:
    """Envs in this process: a step sent is stepped when its results are asked for. ``on_frame`` gets the
    frame an env renders (it must render) after each reset and each step."""

    def __init__(self, envs: Sequence[Any], on_frame: FrameCallback | None = None) -> None:
        self.envs = list(envs)
        self.turn_order = _turn_order(self.envs)
        self.on_frame = on_frame
        self._sent: deque[tuple[Sequence[int], Sequence[Actions]]] = deque()

    def __len__(self) -> int:
        return len(self.envs)

    def reset(self, slot: int, seed: int, options: dict[str, Any] | None = None) -> Reset:
        begun = _begin(self.envs[slot], seed, options)
        if self.on_frame is not None:
            self.on_frame(self.envs[slot].render())
        return begun

    def first_turn(self, slots: Sequence[int], actions: Sequence[int]) -> list[Any]:
        return [self.envs[slot].first_turn(action) for slot, action in zip(slots, actions, strict=True)]

    def step_async(self, slots: Sequence[int], actions: Sequence[Actions]) -> None:
        self._sent.append((slots, actions))

    def step_wait(self) -> list[Step]:
        slots, actions = self._sent.popleft()
        second = None if self.turn_order is None else self.turn_order[1]
        stepped = [_step(self.envs[slot], action, second) for slot, action in zip(slots, actions, strict=True)]
        if self.on_frame is not None:
            for slot in slots:
                self.on_frame(self.envs[slot].render())
        return stepped

    def close(self) -> None:
        for env in self.envs:
            env.close()


class EnvWorkerError(RuntimeError):
    """The env worker process failed: an env raised (its traceback is in the message), it died, or it
    stopped answering."""


class WorkerEnvs:
    """``count`` envs built by ``make_env`` (picklable: a module-level function or a ``partial`` of one) in
    a worker process of their own, answering requests in the order sent; the constructor returns once
    they are built. A worker that raises, dies, or is silent for ``timeout_s`` (:data:`START_TIMEOUT_S`
    while it starts) raises :class:`EnvWorkerError` here instead of hanging the game loop; the
    worker ends when :meth:`close` tells it to (or kills it, if it failed or does not end), and on its own
    when this process is gone. The worker is spawned (a fresh interpreter: no torch threads or state of
    this process reach it) and ignores Ctrl-C, which is this process's to handle; as any spawned process, it
    imports the main module first, so a script that starts one must keep its own work under
    ``if __name__ == "__main__":``."""

    def __init__(self, make_env: Callable[[], Any], count: int, timeout_s: float = REPLY_TIMEOUT_S) -> None:
        context = get_context("spawn")
        self._connection, worker_end = context.Pipe()
        self._process = context.Process(target=_serve, args=(worker_end, make_env, count), name="env-worker")
        self._process.start()
        worker_end.close()  # the worker holds the only other end: its death reads as the pipe's end here
        self._count, self.timeout_s = count, timeout_s
        self._unanswered = 0  # steps sent whose results have not been read off the pipe
        self._answered: deque[list[Step]] = deque()  # results read off it (before a reset's), not yet taken
        self._failed = False
        try:
            self.turn_order: tuple[Side, Side] | None = self._receive(START_TIMEOUT_S)  # the envs are built
        except BaseException:
            self.close()
            raise

    @property
    def pid(self) -> int | None:
        """The worker's process id."""
        return self._process.pid

    def __len__(self) -> int:
        return self._count

    def reset(self, slot: int, seed: int, options: dict[str, Any] | None = None) -> Reset:
        return self._ask(("reset", slot, seed, options))

    def first_turn(self, slots: Sequence[int], actions: Sequence[int]) -> list[Any]:
        return self._ask(("first_turn", list(slots), list(actions)))

    def _ask(self, request: tuple[Any, ...]) -> Any:
        """A request answered at once (the steps sent before it are answered first)."""
        self._send(request)
        while self._unanswered:
            self._answered.append(self._receive(self.timeout_s))
            self._unanswered -= 1
        return self._receive(self.timeout_s)

    def step_async(self, slots: Sequence[int], actions: Sequence[Actions]) -> None:
        self._send(("step", list(slots), list(actions)))
        self._unanswered += 1

    def step_wait(self) -> list[Step]:
        if self._answered:
            return self._answered.popleft()
        self._unanswered -= 1
        return self._receive(self.timeout_s)

    def close(self) -> None:
        """End the worker: ask it to (it finishes a step in flight first), or kill it if it failed or does
        not end in :data:`CLOSE_TIMEOUT_S`."""
        if not self._failed and self._process.is_alive():
            with suppress(OSError):  # a pipe that is gone: the worker is ending already
                self._connection.send(("close",))
                self._process.join(CLOSE_TIMEOUT_S)
        if self._process.is_alive():
            self._process.kill()
        self._process.join()
        self._connection.close()

    def _send(self, request: tuple[Any, ...]) -> None:
        try:
            self._connection.send(request)
        except OSError as error:
            self._fail()
            raise EnvWorkerError(f"the env worker is gone (exit code {self._process.exitcode})") from error

    def _receive(self, timeout_s: float) -> Any:
        """The next reply: its payload, or :class:`EnvWorkerError` for an env's exception (with the
        worker's traceback), a dead worker and one silent for ``timeout_s``."""
        ready = wait([self._connection, self._process.sentinel], timeout_s)
        if self._connection not in ready:  # a reply left before a death is still read
            self._fail()
            if not ready:
                raise EnvWorkerError(f"the env worker sent nothing for {timeout_s:g} s")
            raise EnvWorkerError(f"the env worker died (exit code {self._process.exitcode})")
        try:
            status, payload = self._connection.recv()
        except (EOFError, OSError):  # the pipe's end, or reset by the worker's death
            self._fail()
            raise EnvWorkerError(f"the env worker died (exit code {self._process.exitcode})") from None
        if status == "error":
            self._fail()
            raise EnvWorkerError(f"an env raised in the env worker:\n{payload}")
        return payload

    def _fail(self) -> None:
        """The worker is no use any more: :meth:`close` kills it rather than asking."""
        self._failed = True
        self._process.join(0.1)  # a dying worker's exit code, when it has one by then


def _serve(connection: Connection, make_env: Callable[[], Any], count: int) -> None:
    """The worker: build the envs, then answer each request in turn until told to close, or until the
    other process is gone (its end of the pipe closed). An exception (building or stepping an env) goes
    back as its traceback, and ends the worker."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    envs: list[Any] = []
    try:
        envs = [make_env() for _ in range(count)]
        connection.send(("ok", _turn_order(envs)))
        while (request := connection.recv())[0] != "close":
            connection.send(("ok", _answer(envs, request)))
    except (EOFError, BrokenPipeError, ConnectionResetError):  # the other process is gone: nobody to answer
        return
    except Exception:
        with suppress(OSError):
            connection.send(("error", traceback.format_exc()))
    finally:
        for env in envs:
            env.close()


def _answer(envs: list[Any], request: tuple[Any, ...]) -> Reset | list[Any] | list[Step]:
    kind, *args = request
    if kind == "reset":
        slot, seed, options = args
        return _begin(envs[slot], seed, options)
    slots, actions = args
    if kind == "first_turn":
        return [envs[slot].first_turn(action) for slot, action in zip(slots, actions, strict=True)]
    turn_order = _turn_order(envs)
    second = None if turn_order is None else turn_order[1]
    return [_step(envs[slot], action, second) for slot, action in zip(slots, actions, strict=True)]


def in_turns(env: Any) -> bool:
    """Whether ``env``'s players decide in turn within a step (the two-player arena's fair timing:
    :mod:`arena.worlds.pong.two_player`): it then offers ``start``, ``first_turn``, ``second_turn`` and
    ``turn_order`` beside the parallel API."""
    return bool(getattr(env, "staggered", False))


def final_infos(env: Any, infos: dict[Side, dict[str, Any]]) -> dict[Side, dict[str, Any]]:
    """A game's last infos with the game's ``fingerprint`` in each, where the env keeps one (Pong's
    ``env.fingerprint``: a text, which the env keeps out of its infos for clients that make tensors of them)."""
    fingerprint = getattr(env, "fingerprint", None)
    if fingerprint is None:
        return infos
    return {side: {**info, "fingerprint": fingerprint} for side, info in infos.items()}


def _turn_order(envs: Sequence[Any]) -> tuple[Side, Side] | None:
    return envs[0].turn_order if envs and in_turns(envs[0]) else None


def _begin(env: Any, seed: int, options: dict[str, Any] | None) -> Reset:
    """A new game's first observations: the first side's, in turns."""
    return (env.start if in_turns(env) else env.reset)(seed=seed, options=options)


def _step(env: Any, actions: Actions, second: Side | None) -> Step:
    """The step: in turns (``second``: the side that decides second), the second side's turn; a game's last
    step has its :func:`final_infos`."""
    observations, rewards, terminations, truncations, infos = (
        env.step(actions) if second is None else env.second_turn(actions[second])
    )
    if any(terminations.values()) or any(truncations.values()):
        infos = final_infos(env, infos)
    return observations, rewards, terminations, truncations, infos
