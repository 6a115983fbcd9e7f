"""Pong as each algorithm sees it (the paper's "Implementing Q-L", "Implementing MPC" and "Handover
between MPRL components"); every task reads the egocentric observation of :mod:`arena.worlds.pong`.

* :class:`PongState`, Q-L's state s_t (5 integers in the 80×80 egocentric grid): ball x, ball y, ball
  velocity x and y rounded to the nearest integer, own paddle y (rounded). While the ball is out of play
  the perception reports it at mid-court with zero velocity, so all those steps share one ball part of
  the state.
* :class:`PongControl`, the MPC step, written once: coast the paddle (every step), predict the ball's
  intercept, solve the QP of :mod:`agents.mpc.paddle_qp` towards it. Pure MPC (the paper's baseline)
  defends whenever the ball comes at you and returns to mid-court (:data:`REST_Y`) while it goes away or
  is out of play.
* :class:`PongHandover`, MPRL's task: a model is available, and MPC acts, when the ball comes at you
  (v_x < 0) and its predicted intercept is far from the paddle, ‖y_ball(t+T) − y_paddle(t)‖ > H_y;
  otherwise Q-L acts.
* :class:`PongInput`, what DQN's network sees: the perception features scaled to about [-1, 1] (an MLP)
  or the Nature-DQN grey frames (a CNN).
"""

from __future__ import annotations

from typing import Annotated, ClassVar

import cv2
import numpy as np

from agents.base import Task, Transition
from agents.mpc.paddle_qp import PaddleQP
from agents.parameters import OneOf, Range
from agents.qlearning.table import State
from arena.worlds.pong.actions import ACTION_NAMES, STAY
from arena.worlds.pong.ball import Intercept, predict_intercept
from arena.worlds.pong.paddle import PADDLE_Y_MAX, PADDLE_Y_MIN, CoastingPaddle
from arena.worlds.pong.perception import FEATURE_NAMES, GRID, PongFeatures

REST_Y = 0.5 * (PADDLE_Y_MIN + PADDLE_Y_MAX)  # where pure MPC waits while the ball goes away
Horizon = Annotated[int, Range(1, 500)]  # the QP's N: a few hundred steps cross the court many times
FRAME_SIZE = 84
FRAME_STACK = 4
# Features scaled to about [-1, 1]: positions by the grid, velocities by a fast ball's speed per step.
_FEATURE_CENTRE = np.array([GRID / 2, GRID / 2, 0, 0, 0.5, GRID / 2, GRID / 2], np.float32)
_FEATURE_SCALE = np.array([GRID / 2, GRID / 2, 4, 4, 0.5, GRID / 2, GRID / 2], np.float32)


class PongState(Task):
    """Pong: the paper's 5-D state (ball x, y, vx, vy, own paddle y), learning from the points."""

    world: ClassVar[str] = "pong"
    n_actions = len(ACTION_NAMES)
    state_dim = 5
    stay = STAY

    def state(self, observation: dict) -> State:
        f = PongFeatures.from_array(observation["features"])
        return tuple(round(v) for v in (f.ball_x, f.ball_y, f.ball_vx, f.ball_vy, f.paddle_y))


class PongControl(Task):
    """Pong: defends towards the predicted intercept whenever the ball comes at you, back to mid-court
    otherwise."""

    world: ClassVar[str] = "pong"

    def __init__(
        self,
        horizon: Horizon = 16,
        effort: Annotated[float, Range(0, 100)] = 0.01,
        deadzone: Annotated[float, Range(0, 1, open_high=True)] = 0.5,
    ) -> None:
        """``horizon``: the QP's N steps; ``effort``: ρ, the weight of the control effort; ``deadzone``: the
        first control's magnitude below which the paddle stays."""
        self.qp = PaddleQP(horizon=horizon, effort=effort, deadzone=deadzone)
        self.paddle = CoastingPaddle()

    def reset(self) -> None:
        self.qp.reset_stats()
        self.paddle.reset()

    def _look(self, observation: dict) -> tuple[float, float, Intercept | None]:
        """The measured paddle height, the coasted one (updated on every call) and the ball's intercept
        (None while the ball goes away or is out of play)."""
        f = PongFeatures.from_array(observation["features"])
        coasted = self.paddle.update(f.paddle_y)
        hit = predict_intercept(f.ball_x, f.ball_y, f.ball_vx, f.ball_vy) if f.ball_visible else None
        return f.paddle_y, coasted, hit

    def action(self, observation: dict) -> int:
        """Pure MPC's action: towards the intercept, or to :data:`REST_Y` when no ball comes."""
        _, paddle_y, hit = self._look(observation)
        if hit is None:
            return self.qp.action(paddle_y, REST_Y, self.qp.horizon)
        return self.qp.action(paddle_y, hit.y, hit.steps)

    def handover(self, observation: dict, h_y: float) -> int | None:
        """MPC's action when v_x < 0 and |y_ball(t+T) − y_paddle(t)| > H_y, else None (call it every step,
        so the coasted paddle stays current)."""
        measured, paddle_y, hit = self._look(observation)
        if hit is None or abs(hit.y - measured) <= h_y:
            return None
        return self.qp.action(paddle_y, hit.y, hit.steps)

    def stats(self) -> dict[str, float]:
        return self.qp.stats()


class PongHandover(PongState):
    """Pong: MPC defends when the ball comes at you and its intercept is more than h_y away, Q-L otherwise."""

    def __init__(self, h_y: Annotated[float, Range(0, GRID)] = 5.0, horizon: Horizon = 16) -> None:
        """``h_y``: H_y, grid units between the paddle and the intercept above which MPC takes over;
        ``horizon``: the MPC's N steps."""
        self.h_y = h_y
        self.control = PongControl(horizon=horizon)

    def reset(self) -> None:
        self.control.reset()

    def model_action(self, observation: dict) -> int | None:
        return self.control.handover(observation, self.h_y)

    def stats(self) -> dict[str, float]:
        return self.control.stats()


def grey_frame(frame: np.ndarray) -> np.ndarray:
    """A 210x160x3 frame as the Nature DQN sees it: 84x84 grey, uint8."""
    grey = cv2.cvtColor(frame, cv2.COLOR_RGB2GRAY)
    return cv2.resize(grey, (FRAME_SIZE, FRAME_SIZE), interpolation=cv2.INTER_AREA)


class PongInput(Task):
    """Pong: the perception features (an MLP) or 4 stacked 84x84 grey frames (the Nature CNN)."""

    world: ClassVar[str] = "pong"
    n_actions = len(ACTION_NAMES)

    def __init__(
        self, mode: Annotated[str, OneOf("features", "pixels")] = "features", point_ends_episode: bool = True
    ) -> None:
        """``mode``: what the network sees; ``point_ends_episode``: a point is a terminal state for the TD
        target, the usual Atari "episodic life" treatment (after a point the ball is served afresh, so the
        next rally does not depend on how this one was played)."""
        self.mode, self.point_ends_episode = mode, point_ends_episode
        self.shape = (len(FEATURE_NAMES),) if mode == "features" else (FRAME_SIZE, FRAME_SIZE)
        self.stack = None if mode == "features" else FRAME_STACK  # pixels: always 4 frames

    def encode(self, observation: dict[str, np.ndarray]) -> np.ndarray:
        """One observation as the network's input: float32 scaled features or a uint8 grey frame."""
        if self.mode == "features":
            return ((observation["features"] - _FEATURE_CENTRE) / _FEATURE_SCALE).astype(np.float32, copy=False)
        return grey_frame(observation["pixels"])

    def terminal(self, transition: Transition) -> bool:
        """Whether the TD target of ``transition`` stops there (the game's end, or a point)."""
        return transition.terminated or (self.point_ends_episode and transition.reward != 0)
