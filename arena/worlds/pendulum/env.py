"""The paper's inverted pendulum ("MPRL to control an inverted pendulum"): a pole on a cart whose speed
the player commands, as a Gymnasium env (``arena/CartPendulum-v0``).

Conventions and choices (the paper gives the angles, the reward and the safety band; the rest is
documented here):

* **angle** θ in degrees, 0° = hanging down, **180° = upright**; θ < 180° means the pole leans towards
  −x (to the left in the rendering). With this sign the paper's safety rule ("cart left at ≤ 135°, right
  at ≥ 225°") moves the cart beneath the pole, which is what catches it.
* **physics**: the cart-pole with cart friction, pole mass m = 0.209 kg, cart mass M = 0.711 kg, half pole
  length l = 0.326 m, pole inertia I = 0.006 kg·m² about its centre, cart friction b = 0.1 N·s/m,
  g = 9.81 m/s², dt = 0.01 s, integrated with semi-implicit Euler (as Gymnasium's cartpole.py). With
  J = I + m·l², c = cos θ, s = sin θ (θ in radians) the Euler–Lagrange equations are::

      (M + m)·ẍ − m·l·c·θ̈ = F − b·ẋ − m·l·s·θ̇²
      −m·l·c·ẍ + J·θ̈      = −m·g·l·s

* **actions** ``Discrete(n_speeds)`` (5 by default): action i commands the cart speed ``speeds[i]``:
  −2, −1, 0, +1, +2 m/s (``n_speeds`` levels evenly spaced in ±``max_speed``). The cart's motor is a
  velocity servo, F = ``speed_gain``·(v_commanded − ẋ) with ``speed_gain`` = 50 N·s/m (a time constant
  of about 0.02 s), so the cart reaches the commanded speed within a few steps and it is the command's
  changes that tilt the pole (near upright a change of 1 m/s changes θ̇ by m·l/J ≈ 2.4 rad/s).
* **reward** +1 per step with θ ∈ [175°, 185°], −1 otherwise (the paper).
* **safety**: a step ending with θ outside [135°, 225°] is a safety violation (``info["violation"]``).
* **falls**: a step ending with θ < 90° or θ > 270° is a fall: it is counted (``info["fell"]``), rewarded
  −1 and a violation, and the whole cart-pole is put back as at :meth:`reset` (a new seeded perturbation),
  so the episode goes on. Every episode therefore lasts exactly ``max_steps`` steps (1000, 10 s) and ends
  truncated, never terminated, which keeps the reward per episode comparable between players.
* **initial state**: θ = 180° ± U(``init_angle``) (10° by default), θ̇ = ± U(``init_rate``) (10°/s), cart
  at rest at x = 0, all from the env's seeded ``np_random``.
* **observation** ``[θ (deg), θ̇ (deg/s), x (m), ẋ (m/s)]`` as float32; the cart's track is unbounded.
* ``render_mode="rgb_array"`` draws the cart, pole and the 135°/225° safety lines with OpenCV.
"""

from __future__ import annotations

import math
from typing import Any, ClassVar

import cv2
import gymnasium as gym
import numpy as np
from gymnasium import spaces

from arena.worlds.pendulum.physics import (
    DEFAULT_MAX_STEPS,
    FALL_BAND,
    FRICTION,
    HALF_LENGTH,
    RAD,
    SAFE_BAND,
    UPRIGHT,
    State,
    has_fallen,
    integrate,
    is_violation,
    step_reward,
)

ENV_ID = "arena/CartPendulum-v0"


class CartPendulum(gym.Env[np.ndarray, int]):
    """A pole on a speed-commanded cart; balance it upright at 180° (see the module docstring)."""

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array"], "render_fps": 100}

    def __init__(
        self,
        render_mode: str | None = None,
        max_steps: int = DEFAULT_MAX_STEPS,
        n_speeds: int = 5,
        max_speed: float = 2.0,
        speed_gain: float = 50.0,
        friction: float = FRICTION,
        init_angle: float = 10.0,
        init_rate: float = 10.0,
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']} or None")
        if max_steps < 1 or n_speeds < 2 or max_speed <= 0 or speed_gain < 0 or friction < 0:
            raise ValueError("need max_steps ≥ 1, n_speeds ≥ 2, max_speed > 0, speed_gain ≥ 0, friction ≥ 0")
        if not 0 <= init_angle < SAFE_BAND[1] - UPRIGHT or init_rate < 0:
            raise ValueError("init_angle must be in [0, 45) degrees and init_rate ≥ 0")
        self.render_mode, self.max_steps = render_mode, max_steps
        self.speeds = tuple(float(v) for v in np.linspace(-max_speed, max_speed, n_speeds))
        self.speed_gain, self.friction = speed_gain, friction
        self.init_angle, self.init_rate = init_angle, init_rate
        self.action_space = spaces.Discrete(n_speeds)
        self.observation_space = spaces.Box(
            np.array([FALL_BAND[0], -np.inf, -np.inf, -np.inf], np.float32),
            np.array([FALL_BAND[1], np.inf, np.inf, np.inf], np.float32),
            dtype=np.float32,
        )
        self.state: State = (0.0, 0.0, math.pi, 0.0)
        self.steps = self.violations = self.falls = 0

    def _perturbed_state(self) -> State:
        theta = UPRIGHT + self.np_random.uniform(-self.init_angle, self.init_angle)
        rate = self.np_random.uniform(-self.init_rate, self.init_rate)
        return (0.0, 0.0, theta * RAD, rate * RAD)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        self.state = self._perturbed_state()
        self.steps = self.violations = self.falls = 0
        return self._observation(), self._info(self.state[2] / RAD, False, False)

    def step(self, action: int):
        self.state = integrate(self.state, self.speeds[action], self.speed_gain, self.friction)
        degrees = self.state[2] / RAD
        reward = step_reward(degrees)
        violation = is_violation(degrees)
        fell = has_fallen(degrees)
        self.violations += violation
        self.steps += 1
        if fell:
            self.falls += 1
            self.state = self._perturbed_state()
        truncated = self.steps >= self.max_steps
        return self._observation(), reward, False, truncated, self._info(degrees, violation, fell)

    def _observation(self) -> np.ndarray:
        x, x_dot, theta, theta_dot = self.state
        return np.array((theta / RAD, theta_dot / RAD, x, x_dot), dtype=np.float32)

    def _info(self, theta: float, violation: bool, fell: bool) -> dict[str, Any]:
        """``theta`` is the angle (degrees) the step ended at, before a fall's reset; the counts are the
        episode's so far."""
        return {
            "theta": theta,
            "violation": violation,
            "fell": fell,
            "violations": self.violations,
            "falls": self.falls,
            "steps": self.steps,
        }

    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array":
            return None
        width, height, scale = 600, 400, 200.0  # pixels per metre
        frame = np.full((height, width, 3), 255, np.uint8)
        x, _, theta, _ = self.state
        track_y = 300
        cart_x = int(width / 2 + ((x * scale + width / 2) % width - width / 2))  # the view wraps around the track
        cv2.line(frame, (0, track_y), (width, track_y), (0, 0, 0), 1)
        cv2.rectangle(frame, (cart_x - 30, track_y - 15), (cart_x + 30, track_y + 15), (60, 60, 60), -1)
        pivot = (cart_x, track_y - 15)
        length = 2 * HALF_LENGTH * scale
        for limit in SAFE_BAND:
            end = (int(pivot[0] - length * math.sin(limit * RAD)), int(pivot[1] + length * math.cos(limit * RAD)))
            cv2.line(frame, pivot, end, (220, 60, 60), 1, cv2.LINE_AA)  # RGB: the safety limits in red
        tip = (int(pivot[0] - length * math.sin(theta)), int(pivot[1] + length * math.cos(theta)))
        colour = (200, 30, 30) if is_violation(theta / RAD) else (30, 120, 200)
        cv2.line(frame, pivot, tip, colour, 8, cv2.LINE_AA)
        cv2.circle(frame, pivot, 5, (0, 0, 0), -1)
        return frame
