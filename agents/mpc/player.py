"""Model predictive control alone as a player (the paper's baseline): the world's :class:`ControlTask`
decides every step (Pong: :class:`~agents.tasks.pong.PongControl`, the pendulum:
:class:`~agents.tasks.pendulum.PendulumControl`)."""

from __future__ import annotations

from typing import Any, ClassVar, Protocol

from agents.base import Task, TaskPlayer
from agents.tasks.pendulum import PendulumControl
from agents.tasks.pong import PongControl


class ControlTask(Protocol):
    """A world's model predictive controller: an action for every observation."""

    def action(self, observation: Any) -> int: ...

    def reset(self) -> None: ...

    def stats(self) -> dict[str, float]: ...


class MPCPlayer(TaskPlayer):
    """Model predictive control alone (OSQP, the paper's baseline); it does not learn."""

    name: ClassVar[str] = "mpc"
    tasks: ClassVar[dict[str, type[Task]]] = {"pong": PongControl, "pendulum": PendulumControl}
    reads_pixels = False  # the perception's features, in every world

    def __init__(self, task: ControlTask) -> None:
        super().__init__(task)
        self.task: ControlTask = task

    def act(self, observation: Any) -> int:
        return self.task.action(observation)
