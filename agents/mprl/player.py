"""MPRL as a player: Algorithm 1 (:func:`~agents.mprl.step.mprl_step`) every step, over the world's
:class:`~agents.mprl.step.MPRLTask` (Pong: :class:`~agents.tasks.pong.PongHandover`, the pendulum:
:class:`~agents.tasks.pendulum.PendulumHandover`). Q-learning also learns from the world's own rewards
exactly as pure Q-L does (:mod:`agents.qlearning.player`), and breaks ties the same way.

In Pong MPRL explores with ε = 0.01 by default while it learns (``ql`` keeps the paper's greedy ε = 0).
The emulator is deterministic, and so is a greedy policy between points, so a rally can repeat itself
exactly and never end: with the paper's ε = 0 MPRL games reach the step cap while MPRL leads, and
one random Q-L move in a hundred breaks those loops. A frozen MPRL (playing, not learning) keeps that ε
for the same reason: greedy, a trained MPRL loops to the step cap too (docs/results.md, "Exploration",
has both measurements with their commands). ``mprl(epsilon=0)`` is the paper's greedy MPRL, and the pendulum's default.

``crediting`` says how a Pong point reaches Q-L: ``"paper"`` (eq. 2 on the scoring step, as pure Q-L),
``"authors"``, the crediting of the authors' published script (every Q-L decision of a won rally +1, the
last three of a lost one −1), or ``"hits"`` (beyond the paper, ``mprl-plus``'s): the decisions of each
approach of the ball get the outcome of the hit it ended in (:mod:`agents.mprl.crediting`).

``mprl(alpha=0)`` learns nothing (eq. 2 with α = 0 writes nothing, whatever the crediting), so in Pong it
is a fixed controller: MPC where the handover gives it the ball, else Q-L's all-zero table, whose ties go
to "stay", with the ε = 0.01 random moves; ``mprl(alpha=0,epsilon=0)`` is that controller without them:
MPC when the ball comes and its intercept is more than H_y from the paddle, else stay.
"""

from __future__ import annotations

from typing import Annotated, Any, ClassVar

from agents.base import Task, Transition
from agents.mprl.crediting import CREDITING, HitCrediting, credit_point
from agents.mprl.step import MPRLTask, Step, mprl_step
from agents.parameters import OneOf, ParameterError, Range
from agents.qlearning.player import QLearningPlayer
from agents.qlearning.table import State
from agents.tasks.pendulum import PendulumHandover
from agents.tasks.pong import PongHandover


class MPRLPlayer(QLearningPlayer):
    """MPRL (Algorithm 1): a controller acts where the task has a model and shapes Q-L (r̄/r̲), Q-L elsewhere.

    Reports the share of steps each component controlled, and ``ql_in_shaped_share``: the share of Q-L's
    decisions taken in a state that r̄/r̲ have updated since the player was made, i.e. how often MPC's
    reward shaping can reach what Q-L does (Figure 4)."""

    name: ClassVar[str] = "mprl"
    tasks: ClassVar[dict[str, type[Task]]] = {"pong": PongHandover, "pendulum": PendulumHandover}
    world_defaults: ClassVar[dict[str, dict[str, Any]]] = {
        "pong": {"epsilon": 0.01, "ties": "stay", "pretrained": True},
        "pendulum": {"pretrained": True},
    }

    def __init__(
        self,
        task: MPRLTask,
        r_agree: Annotated[float, Range(-1, 1)] = 0.1,
        r_disagree: Annotated[float, Range(-1, 1)] = 0.0,
        alpha: Annotated[float, Range(0, 1)] = 0.7,
        gamma: Annotated[float, Range(0, 1)] = 0.7,
        epsilon: Annotated[float, Range(0, 1)] = 0.0,
        ties: Annotated[str, OneOf("stay", "random")] = "random",
        pretrained: bool = False,
        crediting: Annotated[str, OneOf(*CREDITING)] = "paper",
    ) -> None:
        """``r_agree``, ``r_disagree``: r̄ and r̲, the shaping rewards of a controller step on which Q-L
        agreed or not, on the scale of a point's ±1; ``crediting``: how a Pong point reaches Q-L (module
        docstring); the rest as for Q-L."""
        if crediting != "paper" and isinstance(task, PendulumHandover):
            raise ParameterError(
                f"{self.name}: crediting={crediting!r} credits Pong's points; the pendulum rewards every step"
            )
        super().__init__(task, alpha, gamma, epsilon, ties, pretrained)
        self.task: MPRLTask = task
        self.r_agree, self.r_disagree = r_agree, r_disagree
        self._previous: Step | None = None
        self._steps = {"mpc": 0, "ql": 0, "ql_in_shaped": 0}
        self._shaped: set[State] = set()
        self.crediting = crediting
        self._rally: list[tuple[State, int]] = []  # crediting="authors": Q-L's decisions since the last point
        self._hits = HitCrediting()  # crediting="hits"

    def reset(self, seed: int | None = None) -> None:
        super().reset(seed)
        self._previous = None
        self._rally = []
        self._hits.reset()
        self._steps = {"mpc": 0, "ql": 0, "ql_in_shaped": 0}

    def act(self, observation: Any) -> int:
        if self.training:
            step = mprl_step(
                self.task, self.q, observation, self._previous, self.rng, self.r_agree, self.r_disagree, self.epsilon
            )
        else:  # frozen: the same policy, ε included (see the module docstring), but Q is left untouched
            step = mprl_step(
                self.task, self.q, observation, None, self.rng, self.r_agree, self.r_disagree, self.epsilon
            )
        self._previous = step
        self._steps["mpc" if step.mpc_action is not None else "ql"] += 1
        if step.shaped is not None and self.q.alpha > 0:  # with α = 0 eq. 2 writes nothing: nothing was shaped
            self._shaped.add(step.shaped)
        elif step.mpc_action is None and step.state in self._shaped:
            self._steps["ql_in_shaped"] += 1
        self.remember(step.state, step.applied)
        if self.training and self.crediting == "authors" and step.mpc_action is None:
            self._rally.append((step.state, step.ql_action))
        if self.training and self.crediting == "hits":
            decided = step.ql_action if step.mpc_action is None else None
            self._hits.step(self.q, self.task, observation, step.state, decided)  # type: ignore[arg-type]
        return step.applied

    def learn(self, transition: Transition) -> None:
        """A point's reward: eq. 2 on the scoring step (``crediting="paper"``), the authors' crediting of the
        rally's Q-L decisions (``"authors"``, :func:`~agents.mprl.crediting.credit_point`) or the hit's
        (``"hits"``, :class:`~agents.mprl.crediting.HitCrediting`)."""
        if self.crediting == "paper":
            super().learn(transition)
        elif transition.reward != 0 and self.crediting == "authors":
            credit_point(self.q, self._rally, transition.reward)
            self._rally = []
        elif transition.reward != 0:
            self._hits.point(self.q, transition.reward)

    def flagged_states(self) -> set[State]:
        """The states r̄/r̲ have updated: a checkpoint keeps them, so a resumed run reports the same shares."""
        return self._shaped

    def restore_flagged(self, states: set[State]) -> None:
        self._shaped = set(states)

    def stats(self) -> dict[str, float]:
        mpc, ql = self._steps["mpc"], self._steps["ql"]
        total = max(1, mpc + ql)
        shares = {
            "mpc_share": mpc / total,
            "ql_share": ql / total,
            "ql_in_shaped_share": self._steps["ql_in_shaped"] / max(1, ql),
        }
        return self.table_stats() | shares | self.task.stats()
