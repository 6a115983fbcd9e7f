"""The game loop: every game of every world, every competition, trainer and benchmark runs here, one game at
a time (a learner that acts on a batch plays several at once through :mod:`tournaments.play.batch`, which
shows each game what this loop would).

A *game* is one episode of a parallel env (PettingZoo's ``ParallelEnv`` API: dicts keyed by side): Pong
to ``points_to_win`` between two players (:class:`~arena.worlds.pong.two_player.PongArena`), Pong against
the Atari CPU and the pendulum, both single-player Gymnasium envs seen through
:class:`~tournaments.play.envs.SinglePlayer`. Each step every agent acts on its own observation, the env
steps once, and every agent that is training learns from its own transition (``Agent.learn``). The
two-player arena's players decide in turn under its fair timing, and the loop plays that turn order
(:func:`play_game`).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from agents.base import Agent, Transition
from arena.core.seeds import derive_seed
from arena.core.sides import Side

FrameCallback = Callable[[np.ndarray], None]
StepCallback = Callable[[dict[str, Any]], None]  # called with the right player's info after each step


@dataclass(frozen=True)
class PlayedGame:
    """What one game leaves behind, per side: the summed reward, the last step's info (a world's scores
    live there: Pong's points, the pendulum's violations; with the game's fingerprint where the env keeps
    one: :func:`final_infos`) and the agent's statistics."""

    steps: int
    rewards: dict[Side, float]
    infos: dict[Side, dict[str, Any]]
    stats: dict[Side, dict[str, float]]
    wall_s: float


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
        return Transition(
            self.observation, self.action, self.reward, next_observation, self.terminated, self.truncated
        )


def agent_seeds(seed: int, agents: Mapping[Side, Agent]) -> dict[Side, int]:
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
) -> PlayedGame:
    """One game. ``agents`` maps the sides the env lets players control to agents; each is reset with
    ``seeds[side]`` (by default :func:`agent_seeds`). ``options`` go to the env's reset (an opening,
    :mod:`tournaments.play.openings`). ``on_frame`` gets every rendered frame (the env must render),
    ``on_step`` every step's info of the right-hand side.

    An env whose players decide in turn (:func:`in_turns`) is played in its turn order: the first side acts,
    the env shows the second side the court after its first frame, the second side acts, and the step
    ends. A side learns from each step once its next observation is known: at the end of the step, or for
    the second side of a step in turns, when the next step's first turn shows it."""
    started = time.perf_counter()
    turns = in_turns(env)
    observations, infos = (env.start if turns else env.reset)(seed=seed, options=options)
    for side, agent_seed in (seeds if seeds is not None else agent_seeds(seed, agents)).items():
        agents[side].reset(agent_seed)
    if on_frame is not None:
        on_frame(env.render())
    returns = dict.fromkeys(agents, 0.0)
    learning = [side for side, agent in agents.items() if agent.training]
    waiting: dict[Side, Waiting] = {}
    first, second = env.turn_order if turns else (None, None)
    steps = 0
    while True:
        if turns:
            actions = {first: agents[first].act(observations[first])}
            observations[second] = env.first_turn(actions[first])
            if second in waiting:
                agents[second].learn(waiting.pop(second).seen(observations[second]))
            actions[second] = agents[second].act(observations[second])
            next_observations, rewards, terminations, truncations, infos = env.second_turn(actions[second])
        else:
            actions = {side: agent.act(observations[side]) for side, agent in agents.items()}
            next_observations, rewards, terminations, truncations, infos = env.step(actions)
        steps += 1
        ended = any(terminations.values()) or any(truncations.values())
        for side in agents:
            returns[side] += float(rewards[side])
        for side in learning:
            reward = float(rewards[side])
            step = Waiting(observations[side], actions[side], reward, terminations[side], truncations[side])
            if turns and side == second and not ended:
                waiting[side] = step
            else:
                agents[side].learn(step.seen(next_observations[side]))
        observations = next_observations
        if on_frame is not None:
            on_frame(env.render())
        if on_step is not None:
            on_step(infos["right"])
        if ended:
            infos = final_infos(env, infos)
            break
    return PlayedGame(
        steps,
        returns,
        {side: infos[side] for side in agents},
        {side: agent.stats() for side, agent in agents.items()},
        time.perf_counter() - started,
    )


def final_infos(env: Any, infos: dict[Side, dict[str, Any]]) -> dict[Side, dict[str, Any]]:
    """A game's last infos with the game's ``fingerprint`` in each, where the env keeps one (Pong's
    ``env.fingerprint``: a text, which the env keeps out of its infos for clients that make tensors of them)."""
    fingerprint = getattr(env, "fingerprint", None)
    if fingerprint is None:
        return infos
    return {side: {**info, "fingerprint": fingerprint} for side, info in infos.items()}


def in_turns(env: Any) -> bool:
    """Whether ``env``'s players decide in turn within a step (the two-player arena's fair timing:
    :mod:`arena.worlds.pong.two_player`): it then offers ``start``, ``first_turn``, ``second_turn`` and
    ``turn_order`` beside the parallel API."""
    return bool(getattr(env, "staggered", False))
