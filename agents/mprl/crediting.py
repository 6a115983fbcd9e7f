"""How a point's reward reaches Q-learning in Pong MPRL: the paper's eq. 2 on the scoring step, or the
crediting of the authors' published script.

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
"""

from __future__ import annotations

from collections.abc import Sequence

from agents.qlearning.table import QTable, State

CREDITING = ("paper", "authors")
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
