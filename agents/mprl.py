"""MPRL, the paper's Algorithm 1: MPC acts whenever a model is available, Q-learning otherwise, and
MPC shapes Q-learning's rewards (r̄ when both agree, r̲ when not).

:func:`mprl_step` is one iteration k of Algorithm 1's main loop, line by line; :class:`MPRLAgent` runs
it every step for any :class:`MPRLTask` (Pong's defence, the pendulum's safety band). Q-learning also
learns from the task's own rewards exactly as pure Q-L does (:mod:`agents.qlearning`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from agents.qlearning import QLearningAgent, TabularTask
from agents.qtable import QTable, State


class MPRLTask(TabularTask, Protocol):
    """A task as Algorithm 1 sees it: Q-L's state and actions, and a model-based controller."""

    def model_action(self, observation: Any) -> int | None:
        """MPC's action u_k when a model of the current situation is available (the handover condition
        holds), else None."""
        ...


@dataclass(frozen=True, slots=True)
class Step:
    """What Algorithm 1 saves at step k (line 21 or 24): s_k, Q-L's action a_k, MPC's u_k (None when Q-L
    acted) and the action applied; ``shaped`` is s_{k−1} when step k updated it with r̄ or r̲."""

    state: State
    ql_action: int
    mpc_action: int | None
    shaped: State | None = None

    @property
    def applied(self) -> int:
        return self.ql_action if self.mpc_action is None else self.mpc_action


def mprl_step(
    task: MPRLTask,
    q: QTable,
    observation: Any,
    previous: Step | None,
    rng: np.random.Generator,
    r_agree: float,
    r_disagree: float,
    epsilon: float = 0.0,
) -> Step:
    """One iteration k of Algorithm 1; ``previous`` is step k−1 (None at k = 0). Returns step k."""
    u_k = task.model_action(observation)  # line 8: is a model available?
    s_k = task.state(observation)  # line 10: get s_k (and x_k, inside the task's controller)
    a_k = q.greedy(s_k, rng, epsilon)  # line 19 (and 23): Q-L's action is always computed
    if u_k is not None:  # line 9: model available
        shaped = None
        if previous is not None and previous.mpc_action is not None:  # line 11: k ≥ 1 and u_{k−1} exists
            reward = r_agree if previous.ql_action == previous.mpc_action else r_disagree  # lines 12-16
            q.update(previous.state, previous.mpc_action, reward, s_k)
            shaped = previous.state
        return Step(s_k, a_k, u_k, shaped)  # lines 18-21: apply u_k, save x_k, s_k, a_k, u_k
    return Step(s_k, a_k, None)  # lines 23-24: apply a_k, save s_k, a_k


class MPRLAgent(QLearningAgent):
    """Algorithm 1 over an :class:`MPRLTask`. Reports the share of steps each component controlled, and
    ``ql_in_shaped_share``: the share of Q-L's decisions taken in a state that r̄/r̲ have updated since
    the agent was made, i.e. how often MPC's reward shaping can reach what Q-L does (Figure 4)."""

    def __init__(
        self,
        task: MPRLTask,
        r_agree: float = 0.1,
        r_disagree: float = 0.0,
        alpha: float = 0.7,
        gamma: float = 0.7,
        epsilon: float = 0.0,
        tie_action: int | None = None,
    ) -> None:
        super().__init__(task, alpha, gamma, epsilon, tie_action)
        self.task: MPRLTask = task
        self.r_agree, self.r_disagree = r_agree, r_disagree
        self._previous: Step | None = None
        self._steps = {"mpc": 0, "ql": 0, "ql_in_shaped": 0}
        self._shaped: set[State] = set()

    def reset(self, seed: int | None = None) -> None:
        super().reset(seed)
        self._previous = None
        self._steps = {"mpc": 0, "ql": 0, "ql_in_shaped": 0}

    def act(self, observation: Any) -> int:
        if self.training:
            step = mprl_step(
                self.task, self.q, observation, self._previous, self.rng, self.r_agree, self.r_disagree, self.epsilon
            )
        else:  # frozen: the same decisions, but Q is left untouched
            step = mprl_step(self.task, self.q, observation, None, self.rng, self.r_agree, self.r_disagree)
        self._previous = step
        self._steps["mpc" if step.mpc_action is not None else "ql"] += 1
        if step.shaped is not None:
            self._shaped.add(step.shaped)
        elif step.mpc_action is None and step.state in self._shaped:
            self._steps["ql_in_shaped"] += 1
        self.remember(step.state, step.applied)
        return step.applied

    def stats(self) -> dict[str, float]:
        mpc, ql = self._steps["mpc"], self._steps["ql"]
        total = max(1, mpc + ql)
        return super().stats() | {
            "mpc_share": mpc / total,
            "ql_share": ql / total,
            "ql_in_shaped_share": self._steps["ql_in_shaped"] / max(1, ql),
        }
