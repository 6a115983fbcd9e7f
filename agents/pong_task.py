"""Pong as the tabular learners see it (the paper's "Implementing Q-L" and "Handover between MPRL
components").

Q-L state s_t (5 integers in the 80×80 egocentric grid): ball x, ball y, ball velocity x and y rounded
to the nearest integer, own paddle y (rounded). While the ball is out of play the perception reports it
at mid-court with zero velocity, so all those steps share one ball part of the state.

Handover: a model is available, and MPC acts, when the ball comes at you (v_x < 0) and its predicted
intercept is far from the paddle, ‖y_ball(t+T) − y_paddle(t)‖ > H_y; otherwise Q-L acts.
"""

from __future__ import annotations

from agents.mpc import PaddleMPC
from agents.qtable import State
from arena.worlds.pong.ball import predict_intercept
from arena.worlds.pong.paddle import CoastingPaddle
from arena.worlds.pong.perception import PongFeatures


class PongState:
    """The paper's 5-D Q-L state over Pong's three actions (a :class:`~agents.qlearning.TabularTask`)."""

    n_actions = 3
    state_dim = 5

    def state(self, observation: dict) -> State:
        f = PongFeatures.from_array(observation["features"])
        return tuple(round(v) for v in (f.ball_x, f.ball_y, f.ball_vx, f.ball_vy, f.paddle_y))


class PongDefence(PongState):
    """Pong as an :class:`~agents.mprl.MPRLTask`: MPC defends when the handover condition holds."""

    def __init__(self, h_y: float = 5.0, controller: PaddleMPC | None = None) -> None:
        self.h_y = h_y
        self.controller = controller if controller is not None else PaddleMPC()
        self.paddle = CoastingPaddle()

    def reset(self) -> None:
        self.paddle.reset()
        self.controller.reset_stats()

    def model_action(self, observation: dict) -> int | None:
        """MPC's action when v_x < 0 and |y_ball(t+T) − y_paddle(t)| > H_y, else None (called every step)."""
        f = PongFeatures.from_array(observation["features"])
        coasted = self.paddle.update(f.paddle_y)
        hit = predict_intercept(f.ball_x, f.ball_y, f.ball_vx, f.ball_vy) if f.ball_visible else None
        if hit is None or abs(hit.y - f.paddle_y) <= self.h_y:
            return None
        return self.controller.action(coasted, hit.y, hit.steps)
