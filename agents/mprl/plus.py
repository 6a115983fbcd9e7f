"""``mprl-plus``, beyond the paper: MPRL (Algorithm 1, the same :func:`~agents.mprl.step.mprl_step`) on a
Pong task where what Q-L learns changes the outcome.

The paper's Pong MPRL does not measurably learn (docs/results.md, "Ablation": ``mprl`` against
``mprl(alpha=0)``, with its command): its Q-L acts mostly while the ball goes away, in states of absolute
positions where nothing it does changes the next hit, and a point's reward reaches only the step it was
scored on. ``mprl-plus`` changes the two levers that decide this, and nothing of Algorithm 1:

* **what Q-L controls** (:class:`~agents.tasks.pong.PongHitZone`): MPC brings the paddle to the ball and
  back to mid-court, and Q-L acts only in the hit zone, where its state is where on the paddle the ball
  will meet it;
* **where a point's reward goes** (``crediting="hits"``, :class:`~agents.mprl.crediting.HitCrediting`):
  the decisions of each approach get what the hit they ended in led to (+1 the opponent missed, 0 it
  returned the ball, −1 you missed).

α = 0.3 (``mprl``'s 0.7): one hit from one state can win, be returned or miss, and a smaller step keeps
a few unlucky outcomes from overturning what the state has earned (chosen on seed 0 against α = 0.7,
which played the same first five games and then fell from +20 to +15 while 0.3 stayed at +18 and more).

MPC's r̄/r̲ shaping is Algorithm 1's (lines 11-16): it updates the states of consecutive MPC steps, which
in this task are states Q-L never acts in, so here the learning comes from the points. ``alpha=0`` freezes
Q, and leaves the fixed controller "MPC outside the hit zone, stay inside" (ties go to stay; with the
ε = 0.01 random moves, as ``mprl``'s in Pong): the control of every learning claim.
"""

from __future__ import annotations

from typing import Any, ClassVar

from agents.base import Task
from agents.mprl.player import MPRLPlayer
from agents.tasks.pong import PongHitZone


class MPRLPlusPlayer(MPRLPlayer):
    """MPRL whose Q-L picks the hit: MPC outside the hit zone, Q-L in it, each hit credited with its outcome."""

    name: ClassVar[str] = "mprl-plus"
    tasks: ClassVar[dict[str, type[Task]]] = {"pong": PongHitZone}
    world_defaults: ClassVar[dict[str, dict[str, Any]]] = {
        "pong": {"alpha": 0.3, "epsilon": 0.01, "ties": "stay", "crediting": "hits", "pretrained": True},
    }
