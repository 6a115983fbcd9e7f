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
* :class:`PongHitZone`, ``mprl-plus``'s task (beyond the paper): MPC brings the paddle to the ball and
  back to mid-court, and Q-L acts only in the hit zone, where its state says where on the paddle the
  ball will meet it: what Q-L decides there is what the hit does.
* :class:`PongInput`, what DQN's network sees: the perception features scaled to about [-1, 1] (an MLP)
  or the Nature-DQN grey frames (a CNN).
"""

from __future__ import annotations

import math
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

    def ball_heading(self, observation: dict) -> int:
        """+1 while the ball comes at you, −1 while it goes away, 0 out of play (``crediting="hits"``,
        :mod:`agents.mprl.crediting`)."""
        f = PongFeatures.from_array(observation["features"])
        return (f.ball_vx < 0) - (f.ball_vx > 0) if f.ball_visible else 0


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
        self.coasted = REST_Y  # the coasted paddle height of the latest step

    def reset(self) -> None:
        self.qp.reset_stats()
        self.paddle.reset()

    def _look(self, observation: dict) -> tuple[float, float, Intercept | None]:
        """The measured paddle height, the coasted one (updated on every call) and the ball's intercept
        (None while the ball goes away or is out of play)."""
        f = PongFeatures.from_array(observation["features"])
        coasted = self.coasted = self.paddle.update(f.paddle_y)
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

    def outside_hit_zone(self, observation: dict, h_y: float, last_steps: int) -> int | None:
        """Pure MPC's action (:meth:`action`) unless the ball comes and its intercept is within h_y of the
        paddle, |y_ball(t+T) − y_paddle(t)| ≤ H_y: there "stay" until the last ``last_steps`` steps before
        the hit, and None in them (call it every step, like :meth:`handover`)."""
        measured, paddle_y, hit = self._look(observation)
        if hit is None:
            return self.qp.action(paddle_y, REST_Y, self.qp.horizon)
        if abs(hit.y - measured) > h_y:
            return self.qp.action(paddle_y, hit.y, hit.steps)
        return None if hit.steps <= last_steps else STAY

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


class PongHitZone(PongState):
    """Pong, beyond the paper: MPC brings the paddle to the ball and back to mid-court, Q-L picks where on the
    paddle the ball meets it.

    **Handover.** A model is available whenever the ball is not in the hit zone: MPC defends towards the
    intercept while it is more than ``h_y`` away, and waits at mid-court while the ball goes away or is out
    of play (pure MPC's plan, :class:`PongControl`). In the hit zone, |y_ball(t+T) − y_paddle(t)| ≤ H_y
    with the ball coming, the paddle waits ("stay", the plan of ``mprl``'s fixed controller) until the last
    ``last_steps`` steps before the hit, and Q-L decides those, and nowhere else: each of its decisions
    moves the point of contact by about half a paddle (a held move goes ≈ 4 grid units, then ≈ 10), and
    the offsets that win are near the paddle's edge.

    **State** (3 integers), for what Q-L decides there:

    * ``offset``: round(y_ball(t+T) − ŷ_paddle(t)), where on the paddle the ball will meet it if the paddle
      stays: ŷ is the coasted height, where the paddle's inertia takes it
      (:class:`~arena.worlds.pong.paddle.CoastingPaddle`, read from this step's :meth:`model_action`,
      which Algorithm 1 calls first);
    * ``steps``: T, the steps until the ball reaches the paddle line, capped at ``last_steps`` + 1 (the
      waiting steps, where MPC's plan is "stay");
    * ``rising``: the sign of the ball's vertical velocity (−1, 0, +1).

    Few states (11 offsets × 2 deciding steps × 3 directions with H_y = 5), so that each is met often
    within the paper's 50 games.

    While the ball goes away or is out of play the state is :attr:`NO_BALL`, and outside the zone it is
    (±1, 0, 0) by the side of the intercept: states where MPC acts and Q-L never does, apart from every
    state Q-L decides in, so MPC's r̄/r̲ (which update the states of MPC's steps) never reach those.

    Why not the paper's state: in Pong MPRL (:class:`PongHandover`) Q-L acts in states of absolute ball
    and paddle positions, mostly while the ball goes away, where nothing it does changes the next hit,
    and a point's reward reaches only the step it was scored on (docs/results.md: learning not shown).
    Here every Q-L decision changes the offset of the coming hit, and the offset decides the return: in
    Atari Pong the ball leaves the paddle steeper and faster the farther from its centre it hits."""

    state_dim = 3
    NO_BALL: ClassVar[State] = (0, 0, 2)

    def __init__(
        self,
        h_y: Annotated[float, Range(0, GRID)] = 5.0,
        last_steps: Annotated[int, Range(1, 20)] = 2,
        horizon: Horizon = 16,
    ) -> None:
        """``h_y``: H_y, the half-height of the hit zone in grid units (MPRL's handover threshold);
        ``last_steps``: how many steps before the hit Q-L decides (before them the paddle waits);
        ``horizon``: the MPC's N steps."""
        self.h_y, self.last_steps = h_y, last_steps
        self.control = PongControl(horizon=horizon)

    def reset(self) -> None:
        self.control.reset()

    def model_action(self, observation: dict) -> int | None:
        return self.control.outside_hit_zone(observation, self.h_y, self.last_steps)

    def state(self, observation: dict) -> State:
        f = PongFeatures.from_array(observation["features"])
        hit = predict_intercept(f.ball_x, f.ball_y, f.ball_vx, f.ball_vy) if f.ball_visible else None
        if hit is None:
            return self.NO_BALL
        if abs(hit.y - f.paddle_y) > self.h_y:  # outside the zone (as model_action decides): MPC's states
            return (int(math.copysign(1, hit.y - f.paddle_y)), 0, 0)
        rising = (f.ball_vy > 0.5) - (f.ball_vy < -0.5)
        return round(hit.y - self.control.coasted), min(hit.steps, self.last_steps + 1), rising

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
