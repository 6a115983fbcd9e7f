"""How a point's reward reaches Q-learning in Pong MPRL: the paper's eq. 2 on the scoring step, the
crediting of the authors' published script, or (beyond the paper) each hit credited with what it led to.

``crediting="paper"`` (the default, :meth:`agents.qlearning.player.QLearningPlayer.learn`): "the
state-action pair was updated whenever a point was scored", i.e. eq. 2 on the one transition that
carries the point's ±1, whoever (MPC or Q-L) acted there.

``crediting="authors"`` (:func:`credit_point`) reads the authors' Pong script, GIOVRUSSO/Control-Group-Code,
folder MPRL, ``workingCodePong.py`` (its ``main`` loop): every step on which Q-L acts (the paddle is within
5 of MPC's predicted intercept) appends Q-L's state and action to a list, and when a point is scored:

* won (reward > 0): every decision of the list but the last is updated with eq. 2, r = +1, in the order
  they were taken, each bootstrapping from the state of the *next decision in the list* (not from the
  env step after it); the last decision has no successor in the list and is left as it is;
* lost (reward < 0): only the three decisions before the last are updated the same way with r = −1
  (the script's slice ``game_states[len(game_states)-4:-1]``);

and the list is emptied (here also at every game's start, so a game cut by the step cap credits
nothing of its unfinished rally). The point's own transition gets no eq. 2 update of its own. Where
the script's slice wraps around (Python's negative indices: a rally of exactly three Q-L decisions
credits none of them on a loss, one of two credits the first), this reading takes what the slice is
meant to say, the up to three decisions before the last.

What the option does not take from the script: its Q-L is also updated on every step with 0.1 or 0 by a
"disagree" flag that is set once and never reset; here Algorithm 1's r̄/r̲ shaping
(:func:`agents.mprl.step.mprl_step`) is kept as the paper states it, so the option changes the crediting
of points and nothing else.

``crediting="hits"`` (:class:`HitCrediting`, ``mprl-plus``'s default) credits each of your hits with what
it led to: the Q-L decisions taken while the ball came at you (the approach that ended in your hit, or in
your miss) get the outcome of that hit: +1 if the opponent then missed, 0 if the opponent returned it (the
ball comes at you again), −1 if you missed. Each decision is updated with eq. 2 as a terminal transition,
Q(s, a) ← (1 − α) Q(s, a) + α r, so a hit's value is what it earns at once, whatever the rally does
after the opponent's return. This is what eq. 2 on the scoring step cannot do in Pong: with γ = 0.7 per
step a point's reward fades to 3 % within 10 steps, and the ball needs 30 and more to cross the court,
so the reward never reaches the hit that earned it.

One exception: a decision the opponent has already returned once in this rally earns :data:`RETURNED`
(−0.1) when it is returned again. Between deterministic players a rally can repeat itself exactly until
the step cap (a rally loop: the emulator, the CPU and a greedy policy are all deterministic), and a loop
leaves a 0-credited table unchanged forever; with the cost, the looping decision sinks below the moves
not yet tried (0) and Q-L tries another hit. A first return costs nothing, so a new state is not
abandoned for untried moves the first time its hit comes back (a cost on every return did that, and lost
most of the first game's points to the moves it then tried).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Protocol

from agents.qlearning.table import QTable, State

CREDITING = ("paper", "authors", "hits")
RETURNED = -0.1  # crediting="hits": a decision the opponent returns again in one rally
LOST_CREDITED = 3  # a lost point reaches only the last three decisions that have a successor


def credit_point(q: QTable, decisions: Sequence[tuple[State, int]], reward: float) -> None:
    """The authors' crediting of a point (module docstring): ``decisions`` are Q-L's (state, action) pairs
    since the last point, oldest first; a ``reward`` above 0 credits +1, below 0 −1, and 0 nothing."""
    if reward == 0:
        return
    credited = range(len(decisions) - 1)  # every decision with a successor in the list
    if reward < 0:
        credited = credited[-LOST_CREDITED:]
    for i in credited:
        state, action = decisions[i]
        q.update(state, action, 1.0 if reward > 0 else -1.0, decisions[i + 1][0])


class BallDirection(Protocol):
    """What ``crediting="hits"`` needs of a task: where the ball goes (Pong's tasks have it)."""

    def ball_heading(self, observation: Any) -> int:
        """+1 while the ball comes at you, −1 while it goes away, 0 while it is out of play."""
        ...


class HitCrediting:
    """``crediting="hits"`` (module docstring): Q-L's decisions of the current approach and of the last
    hit, each credited once its outcome is known."""

    def __init__(self) -> None:
        self.reset()

    def reset(self) -> None:
        """A new rally (and game): nothing of the last one is credited."""
        self._approach: list[tuple[State, int]] = []  # the ball is coming: decisions since it turned to you
        self._hit: list[tuple[State, int]] = []  # the ball goes away: the approach that ended in your hit
        self._returned: set[tuple[State, int]] = set()  # decisions the opponent returned in this rally
        self._incoming = False

    def step(self, q: QTable, task: BallDirection, observation: Any, state: State, ql_action: int | None) -> None:
        """One step: the ball's direction in ``observation``, and Q-L's decision there (None when MPC acted).
        A ball that turns to you again was returned: your last hit is credited 0, or :data:`RETURNED` where
        a decision of it was returned before in this rally."""
        heading = task.ball_heading(observation)
        incoming, away = heading > 0, heading < 0
        if incoming and not self._incoming:
            for decision in self._hit:
                q.update(*decision, RETURNED if decision in self._returned else 0.0, None)
                self._returned.add(decision)
            self._hit = []
        elif self._incoming and away:  # you hit it
            self._hit, self._approach = self._approach, []
        if incoming and ql_action is not None:
            self._approach.append((state, ql_action))
        if incoming or away:  # a ball out of play (a point, a serve) leaves the direction as it was
            self._incoming = incoming

    def point(self, q: QTable, reward: float) -> None:
        """A point: won, your last hit earned +1; lost, the approach you missed −1."""
        if reward > 0:
            credit(q, self._hit, 1.0)
        elif reward < 0:
            credit(q, self._approach, -1.0)
        self.reset()


def credit(q: QTable, decisions: Sequence[tuple[State, int]], reward: float) -> None:
    """Eq. 2 on each decision as a terminal transition with ``reward`` (α = 0 writes nothing)."""
    for state, action in decisions:
        q.update(state, action, reward, None)
