"""The game loop: every game of every world, every competition, trainer and benchmark runs here
(:func:`game_loop`), in game slots that each play one game after the other. Its two callers are
:func:`play_game`, one game in one slot, and :func:`~tournaments.play.batch.play_seated_games`, several games
at once for a learner that acts on a batch.

A *game* is one episode of a parallel env (PettingZoo's ``ParallelEnv`` API: dicts keyed by side): Pong
to ``points_to_win`` between two players (:class:`~arena.worlds.pong.two_player.PongArena`), Pong against
the Atari CPU and the pendulum, both single-player Gymnasium envs seen through
:class:`~tournaments.play.envs.SinglePlayer`. Each step every side acts on its own observation in each game
(one call for all of a batch's games), the envs step once, and every side that is training learns from its
own transitions (``Agent.learn``). The two-player arena's players decide in turn under its fair timing, and
the loop plays that turn order.
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, NamedTuple

from agents.base import Agent, Transition
from arena.core.seeds import derive_seed
from arena.core.sides import Side
from tournaments.play.env_batch import EnvBatch, FrameCallback, LocalEnvs, Step
from tournaments.play.players import NO_LIMITS, CheckedPlayer, GameBatch, Limits, action_space, alarm_armed

StepCallback = Callable[[dict[str, Any]], None]  # called with the right player's info after each step


@dataclass(frozen=True)
class PlayedGame:
    """What one game leaves behind, per side: the summed reward, the last step's info (a world's scores
    live there: Pong's points, the pendulum's violations; with the game's fingerprint where the env keeps
    one: :func:`~tournaments.play.env_batch.final_infos`) and the agent's statistics."""

    steps: int
    rewards: dict[Side, float]
    infos: dict[Side, dict[str, Any]]
    stats: dict[Side, dict[str, float]]
    wall_s: float


@dataclass(frozen=True)
class EndedGame:
    """A game that ended in the game loop."""

    index: int  # the games started before it
    game: PlayedGame
    steps: int  # the env steps of all games so far
    last: bool  # no game is in progress and none starts after it


GameCallback = Callable[[EndedGame], None]


class GameStart(NamedTuple):
    """How a game starts: the env's reset with ``seed`` and ``options`` (an opening,
    :mod:`tournaments.play.openings`), and each side's player reset with its seed in ``agent_seeds``."""

    seed: int
    options: dict[str, Any] | None
    agent_seeds: Mapping[Side, int]


# (the slot it starts in, games started so far, env steps of all games so far) -> how the next game starts,
# None: start no more
NextGame = Callable[[int, int, int], GameStart | None]


class Waiting(NamedTuple):
    """A side's step until its next observation is known (in turns, the second side's until the next first
    turn shows it the court)."""

    observation: Any
    action: int
    reward: float
    terminated: bool
    truncated: bool

    def seen(self, next_observation: Any) -> Transition:
        """The step's transition, now that ``next_observation`` is known."""
        return Transition(self.observation, self.action, self.reward, next_observation, self.terminated, self.truncated)


def agent_seeds(seed: int, agents: Mapping[Side, Any]) -> dict[Side, int]:
    """The seed each agent is reset with at the start of a game seeded ``seed``: the i-th agent's is
    ``derive_seed(seed, "agent", i)``."""
    return {side: derive_seed(seed, "agent", index) for index, side in enumerate(agents)}


def play_game(
    env: Any,
    agents: Mapping[Side, Agent],
    seed: int,
    on_frame: FrameCallback | None = None,
    on_step: StepCallback | None = None,
    seeds: Mapping[Side, int] | None = None,
    options: dict[str, Any] | None = None,
    limits: Limits = NO_LIMITS,
) -> PlayedGame:
    """One game, the game loop's one slot. ``agents`` maps the sides the env lets players control to agents;
    each is reset with ``seeds[side]`` (by default :func:`agent_seeds`). ``options`` go to the env's reset (an
    opening, :mod:`tournaments.play.openings`). ``on_frame`` gets every rendered frame (the env must render),
    ``on_step`` every step's info of the right-hand side. The env stays open.

    Every action is checked (:class:`~tournaments.play.players.CheckedPlayer`): a player that breaks the game
    raises :class:`~tournaments.play.players.PlayerError`, and so does one over ``limits``."""
    start = GameStart(seed, options, agent_seeds(seed, agents) if seeds is None else seeds)
    ended: list[EndedGame] = []
    with alarm_armed(limits) as alarm:
        players = {
            side: CheckedPlayer(side, agent, action_space(env, side), limits, alarm) for side, agent in agents.items()
        }
        first_only: NextGame = lambda _, begun, __: None if begun else start  # noqa: E731
        game_loop(LocalEnvs([env], on_frame), players, first_only, ended.append, on_step)
    return ended[0].game


@dataclass
class _Game:
    """A game in progress in one slot; ``waiting``: the second side's last step, in turns, until it sees on."""

    index: int
    observations: dict[Side, Any]
    infos: dict[Side, dict[str, Any]]
    returns: dict[Side, float]
    wall_s: float
    steps: int = 0
    stats: dict[Side, dict[str, float]] = field(default_factory=dict)
    waiting: Waiting | None = None


class _Sent(NamedTuple):
    """A group's env step in flight: its games' slots, each side's actions in them, and the time acting took."""

    group: int
    slots: list[int]
    actions: dict[Side, list[int]]
    act_s: float


def _transition(side: Side, game: _Game, action: int, step: Step) -> Transition:
    """``side``'s transition in ``game`` from the parallel env's return of its step."""
    observations, rewards, terminations, truncations, _ = step
    return Transition(
        game.observations[side], action, float(rewards[side]), observations[side], terminations[side], truncations[side]
    )


def _wait_to_see_on(player: GameBatch, side: Side, moves: list[tuple[_Game, int, int, Step, bool]]) -> None:
    """The second side's step in each game (its game, slot, action, the step's results and whether it ended
    the game), in turns: it waits for the next first turn to show the side on, but for a game's last step,
    learned from now."""
    learned = []
    for game, slot, action, step, ended in moves:
        observations, rewards, terminations, truncations, _ = step
        game.waiting = Waiting(
            game.observations[side], action, float(rewards[side]), terminations[side], truncations[side]
        )
        if ended:
            learned.append((slot, _seen_on(game, observations[side])))
    if learned:
        player.learn([slot for slot, _ in learned], [transition for _, transition in learned])


def _seen_on(game: _Game, observation: Any) -> Transition:
    """The second side's waiting step, now that it sees ``observation``."""
    assert game.waiting is not None
    transition, game.waiting = game.waiting.seen(observation), None
    return transition


def game_loop(
    envs: EnvBatch,
    players: Mapping[Side, GameBatch],
    next_game: NextGame,
    on_game: GameCallback,
    on_step: StepCallback | None = None,
    groups: int = 1,
) -> int:
    """Play games in all slots of ``envs`` at once until ``next_game`` starts no more and every game has
    ended; the env steps played. Each slot starts a game, and the next as soon as that one ends, before
    ``on_game`` has it (games ending in the same step come in slot order), so that ``on_game`` knows which
    is the last; ``next_game`` is asked for each start, with its slot. ``on_step`` gets every step's info of the
    right-hand side.

    Slot ``k``'s game starts with its env's reset and each side's reset for the slot, and ends at its own
    termination or truncation. In turns (:func:`~tournaments.play.env_batch.in_turns`) the first side acts
    for the group's games, their first turns are played, the second side acts on what they show it, and the
    step is sent. A side that is training learns from each step when its results come back, but the second
    side in turns, which learns from a step when the next step's first turn shows it on (or when the game
    ends).

    The slots are split into ``groups`` groups, consecutive slots each, that take turns; each turn, the
    players learn from a group's step, its ended games are replaced, and the players act for its games,
    whose step is sent. With one group every step is one batch of all games; with two and envs in a worker
    (:class:`~tournaments.play.env_batch.WorkerEnvs`), one group's envs step while the players learn from
    and act for the other's, and each group's games are still played one step after the other, acting on
    what the players learned from every step taken before.

    A game's ``wall_s`` is its reset's time and its share of the loop's time (each batch step's time, from
    acting to learning from its results, split evenly among the games in it)."""
    if groups < 1:
        raise ValueError(f"groups must be at least 1, got {groups}")
    return _Loop(envs, players, next_game, on_game, on_step, groups).run()


class _Loop:
    """:func:`game_loop`'s state: the games in progress by slot, the steps sent and not yet back, and the
    counts of games begun and env steps played."""

    def __init__(
        self,
        envs: EnvBatch,
        players: Mapping[Side, GameBatch],
        next_game: NextGame,
        on_game: GameCallback,
        on_step: StepCallback | None,
        groups: int,
    ) -> None:
        self.envs, self.players, self.next_game, self.on_game, self.on_step = envs, players, next_game, on_game, on_step
        self.turns = envs.turn_order
        size = len(envs)
        self.members = [range(group * size // groups, (group + 1) * size // groups) for group in range(groups)]
        self.games: dict[int, _Game] = {}
        self.in_flight: deque[_Sent] = deque()
        self.total = self.begun = 0

    def run(self) -> int:
        for slot in range(len(self.envs)):
            self.start(slot)
        for group in range(len(self.members)):
            self.send(group)
        while self.in_flight:
            self.receive(self.in_flight.popleft())
        return self.total

    def start(self, slot: int) -> None:
        """The next game, if any, starts in ``slot``."""
        started = time.perf_counter()
        game = self.next_game(slot, self.begun, self.total)
        if game is None:
            return
        observations, infos = self.envs.reset(slot, game.seed, game.options)
        for side, agent_seed in game.agent_seeds.items():
            self.players[side].reset(slot, agent_seed)
        returns = dict.fromkeys(self.players, 0.0)
        self.games[slot] = _Game(self.begun, observations, infos, returns, time.perf_counter() - started)
        self.begun += 1

    def act(self, side: Side, slots: list[int]) -> list[int]:
        return self.players[side].act(slots, [self.games[slot].observations[side] for slot in slots])

    def send(self, group: int) -> None:
        """The players act for the group's games in progress (in turns: the first side, whose turns are
        played, then the second), and their env step is sent (none: nothing)."""
        started = time.perf_counter()
        games, players = self.games, self.players
        slots = [slot for slot in self.members[group] if slot in games]
        if not slots:
            return
        if self.turns is None:
            actions = {side: self.act(side, slots) for side in players}
        else:
            first, second = self.turns
            actions = {first: self.act(first, slots)}
            for slot, observation in zip(slots, self.envs.first_turn(slots, actions[first]), strict=True):
                games[slot].observations[second] = observation
            seen = [slot for slot in slots if games[slot].waiting is not None]
            if seen:
                players[second].learn(seen, [_seen_on(games[slot], games[slot].observations[second]) for slot in seen])
            actions[second] = self.act(second, slots)
        self.envs.step_async(slots, [{side: actions[side][k] for side in players} for k in range(len(slots))])
        self.in_flight.append(_Sent(group, slots, actions, time.perf_counter() - started))

    def receive(self, sent: _Sent) -> None:
        """A group's step comes back: the players learn from it, its games count it, the ended ones are
        replaced and handed on, and the group's next step is sent."""
        group, slots, actions, act_s = sent
        started = time.perf_counter()
        stepped = self.envs.step_wait()
        self.total += len(slots)
        over = [any(terminated.values()) or any(truncated.values()) for _, _, terminated, truncated, _ in stepped]
        self.learn(slots, actions, stepped, over)
        share = (act_s + time.perf_counter() - started) / len(slots)
        ended = []
        for slot, (observations, rewards, _, _, infos), game_over in zip(slots, stepped, over, strict=True):
            game = self.games[slot]
            game.observations, game.infos = observations, infos
            game.steps += 1
            game.wall_s += share
            for side in self.players:
                game.returns[side] += float(rewards[side])
            if self.on_step is not None:
                self.on_step(infos["right"])
            if game_over:
                game.stats = {side: player.stats(slot) for side, player in self.players.items()}
                ended.append(slot)
        for slot in ended:
            game = self.games.pop(slot)
            self.start(slot)
            infos = {side: game.infos[side] for side in self.players}
            played = PlayedGame(game.steps, game.returns, infos, game.stats, game.wall_s)
            self.on_game(EndedGame(game.index, played, self.total, last=not self.games))
        self.send(group)

    def learn(self, slots: list[int], actions: dict[Side, list[int]], stepped: list[Step], over: list[bool]) -> None:
        """Every side that is training learns from the step (the second side in turns once it sees on)."""
        for side, player in self.players.items():
            if not player.training:
                continue
            if self.turns is not None and side == self.turns[1]:
                seen = zip(slots, actions[side], stepped, over, strict=True)
                _wait_to_see_on(player, side, [(self.games[slot], slot, a, step, end) for slot, a, step, end in seen])
                continue
            moves = zip(slots, actions[side], stepped, strict=True)
            player.learn(slots, [_transition(side, self.games[slot], action, step) for slot, action, step in moves])
