"""One step of MPRL, the paper's Algorithm 1: MPC acts whenever a model is available, Q-learning
otherwise, and MPC shapes Q-learning's rewards (r̄ when both agree, r̲ when not).

:func:`mprl_step` is one iteration k of Algorithm 1's main loop, line by line; :class:`~agents.mprl.player.MPRLPlayer`
runs it every step for any :class:`MPRLTask` (Pong's defence, the pendulum's safety band).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from agents.qlearning.player import TabularTask
from agents.qlearning.table import QTable, State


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
