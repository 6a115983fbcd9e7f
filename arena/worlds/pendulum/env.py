"""The paper's inverted pendulum ("MPRL to control an inverted pendulum"): a pole on a cart, as a Gymnasium
env (``arena/CartPendulum-v0``) with two actuators, the arena's speed servo (the default) and the force
actuator of the authors' published code, and two sets of equations, the true inverted dynamics (the
default) and those of the authors' code. :class:`CartPendulum`'s docstring has the sections of
Gymnasium's ``cartpole.py``: what the paper gives (the angles, the reward, the safety band), what the
authors' code gives, and the choices documented here.
"""

from __future__ import annotations

import math
from typing import Any, ClassVar

import cv2
import gymnasium as gym
import numpy as np
from gymnasium import spaces

from arena.worlds import env_input
from arena.worlds.pendulum.physics import (
    AUTHORS_FORCE,
    AUTHORS_KICK,
    AUTHORS_MAX_STEPS,
    DEFAULT_MAX_STEPS,
    DYNAMICS,
    FALL_BAND,
    FRICTION,
    HALF_LENGTH,
    RAD,
    SAFE_BAND,
    UPRIGHT,
    State,
    has_fallen,
    integrate,
    integrate_force,
    is_violation,
    step_reward,
)

ENV_ID = "arena/CartPendulum-v0"
EPISODE_STEPS = {"speed": DEFAULT_MAX_STEPS, "authors": AUTHORS_MAX_STEPS}  # an episode's steps by actuator
ACTUATORS = tuple(EPISODE_STEPS)


class CartPendulum(gym.Env[np.ndarray, int]):
    """
    ## Description

    The paper's inverted pendulum: a pole on a cart, to be balanced upright at θ = 180° and kept inside
    the safe region [135°, 225°]. The paper gives the angles, the reward and the safety band; the
    cart-pole's constants, the force actuator and its numbers are those of the authors' published code
    (GIOVRUSSO/Control-Group-Code, folder MPRL: ``simulationPendulum.py`` and ``mainPendulum.py``); the
    rest is chosen and documented here.

    * **angle** θ in degrees, 0° = hanging down, **180° = upright** (the default dynamics; see
      ``dynamics="authors"`` below); θ < 180° means the pole leans towards −x (to the left in the
      rendering). With this sign the paper's safety rule ("cart left at ≤ 135°,
      right at ≥ 225°") moves the cart beneath the pole, which is what catches it.
    * **physics** (:mod:`arena.worlds.pendulum.physics`): the cart-pole with cart friction, the constants
      of ``simulationPendulum.py`` (pole mass m = 0.209 kg, cart mass M = 0.711 kg, half pole length
      l = 0.326 m, pole inertia I = 0.006 kg·m² about its centre, friction b = 0.1, g = 9.81 m/s²) and
      ``mainPendulum.py``'s dt = 0.01 s, integrated with semi-implicit Euler (as Gymnasium's
      cartpole.py). With J = I + m·l², c = cos θ, s = sin θ (θ in radians), ``dynamics="inverted"`` (the
      default) integrates::

          (M + m)·ẍ − m·l·c·θ̈ = F − b·ẋ − m·l·s·θ̇²
          −m·l·c·ẍ + J·θ̈      = −m·g·l·s

      the inverted pendulum the paper describes, whose θ = π is upright and unstable.
    * ``dynamics="authors"`` integrates the equations of the authors' ``simulationPendulum.py`` as they
      are (:mod:`arena.worlds.pendulum.physics` has them): Gymnasium's cart-pole form (a uniform rod,
      the 4/3·l term, I unused), b as friction at the pole's pivot rather than the cart's, and θ
      measured so that its θ = 0 is upright and its θ = π, where their code balances and which their
      ±45° rule guards, is the *hanging*, stable equilibrium: unforced, the pole started off π swings
      back to π and settles there. Everything else is as with the inverted dynamics: the observation is their θ, and the
      reward, the safety band and the falls are judged on it as their code judges them, so 180° is the
      hanging pole and a fall is the pole swinging up past horizontal. Their θ is the inverted
      dynamics' θ − π (the rendering draws it so), and at θ = π a push to the right (F > 0) raises θ̈
      where the inverted dynamics lower it. Both actuators drive either set of equations.

    ## Action Space

    ``Discrete(n)``; what action i does depends on ``actuator``:

    * ``actuator="speed"`` (the default): action i
      commands the cart speed ``speeds[i]``, ``n_speeds`` levels evenly spaced in ±``max_speed`` (5:
      −2, −1, 0, +1, +2 m/s). The cart's motor is a velocity servo, F = ``speed_gain``·(v_commanded − ẋ)
      with ``speed_gain`` = 50 N·s/m (a time constant of about 0.02 s), so the cart reaches the commanded
      speed within a few steps and it is the command's changes that tilt the pole (near upright a change
      of 1 m/s changes θ̇ by m·l/J ≈ 2.4 rad/s).
    * ``actuator="authors"``: the actuator of ``mainPendulum.py``, a bang-bang force on the cart:
      ``Discrete(2)``, action 0 pushes with F = −125 N (left), action 1 with F = +125 N (right); there is
      no zero force (their Q-learner has ``n_action=2`` and applies ``max_force·(±1)``, ``max_force =
      125``). Near upright one step of 125 N changes θ̇ by about 229°/s and θ by about 2.3°, so the pole
      chatters by a degree or two about where it is held. ``speeds`` is empty.

    ``levels[i]`` is what action i commands: m/s with the speed servo, N with the force.

    ## Observation Space

    ``[θ (deg), θ̇ (deg/s), x (m), ẋ (m/s)]`` as float32; θ is in [90°, 270°] (a fall resets the pole)
    and the cart's track is unbounded.

    ## Rewards

    +1 per step with θ ∈ [175°, 185°], −1 otherwise (the paper). A step ending with θ outside
    [135°, 225°] is a **safety violation** (``info["violation"]``).

    ## Starting State

    θ = 180° ± U(``init_angle``) (10° by default), θ̇ = ± U(``init_rate``) (10°/s), the cart at rest at
    x = 0, all from the env's seeded ``np_random``; both actuators start so. (The authors'
    ``simulationPendulum.py`` restarts at θ = π ± U(0.15 rad), i.e. ±8.6°, with θ̇ = 0.)

    With ``actuator="authors"`` θ is also kicked every step, as ``mainPendulum.py`` kicks it by
    ``(random() − 0.5)·0.005`` rad: after each step's dynamics θ moves by U(−0.0025, 0.0025) rad
    (±0.143°), drawn from ``np_random``, so the same seed and actions give the same episode. The step's
    reward, violation and fall are judged on the kicked θ, which the observation shows (their loop kicks
    θ before it observes and acts; the speed servo is not kicked).

    ## Episode End

    A step ending with θ < 90° or θ > 270° is a **fall** (the band of ``mainPendulum.py``'s reset): it is
    counted (``info["fell"]``), rewarded −1 and a violation, and the whole cart-pole is put back as at
    :meth:`reset` (a new seeded perturbation), so the episode goes on. Every episode therefore lasts
    exactly ``max_steps`` steps and ends truncated, never terminated, which keeps the reward per episode
    comparable between players: 1000 steps (10 s) with the speed servo, 450 (``mainPendulum.py``'s
    ``step_n``) with the authors' actuator, unless ``max_steps`` says otherwise.

    ## Arguments

    | Parameter | Type | Default | Description |
    |---|---|---|---|
    | ``render_mode`` | str or None | None | ``"rgb_array"``: the cart, pole and 135°/225° lines (OpenCV) |
    | ``max_steps`` | int or None | None | steps an episode; None: the actuator's (1000 or 450) |
    | ``n_speeds`` | int | 5 | the speed servo's levels (``actuator="speed"`` only) |
    | ``max_speed`` | float | 2.0 | its top speed, m/s (``actuator="speed"`` only) |
    | ``speed_gain`` | float | 50.0 | its gain, N·s/m (``actuator="speed"`` only) |
    | ``friction`` | float | 0.1 | b: the cart's friction (N·s/m), the pivot's with ``dynamics="authors"`` |
    | ``init_angle``, ``init_rate`` | float | 10.0, 10.0 | the starting perturbation (°, °/s) |
    | ``actuator`` | str | ``"speed"`` | the speed servo, or ``"authors"``: ±125 N bang-bang with kicks |
    | ``dynamics`` | str | ``"inverted"`` | the equations: ``"inverted"``, or ``"authors"`` (their θ = π hangs) |

    ``info`` holds ``theta`` (the angle the step ended at, before a fall's reset), ``violation``,
    ``fell``, and the episode's counts so far: ``violations``, ``falls``, ``steps``.

    Each argument, each action (an integer in ``[0, n)``) and :meth:`reset`'s options (a dict or None) are checked as
    Gymnasium's envs check theirs (:mod:`arena.worlds.env_input`): a bad one is a ``ValueError``; a step
    after the episode ended or before the first reset is a ``RuntimeError``.
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array"], "render_fps": 100}

    def __init__(
        self,
        render_mode: str | None = None,
        max_steps: int | None = None,
        n_speeds: int = 5,
        max_speed: float = 2.0,
        speed_gain: float = 50.0,
        friction: float = FRICTION,
        init_angle: float = 10.0,
        init_rate: float = 10.0,
        actuator: str = "speed",
        dynamics: str = "inverted",
    ) -> None:
        env_input.render_mode(render_mode, self.metadata["render_modes"])
        if actuator not in EPISODE_STEPS:
            raise ValueError(f"actuator must be one of {', '.join(ACTUATORS)}, got {actuator!r}")
        if dynamics not in DYNAMICS:
            raise ValueError(f"dynamics must be one of {', '.join(DYNAMICS)}, got {dynamics!r}")
        max_steps = env_input.whole_number(EPISODE_STEPS[actuator] if max_steps is None else max_steps, "max_steps", 1)
        env_input.whole_number(n_speeds, "n_speeds", 2)
        for name, value in (("max_speed", max_speed), ("speed_gain", speed_gain), ("friction", friction),
                            ("init_angle", init_angle), ("init_rate", init_rate)):  # fmt: skip
            env_input.finite(value, name)
        if max_steps < 1 or n_speeds < 2 or max_speed <= 0 or speed_gain < 0 or friction < 0:
            raise ValueError("need max_steps ≥ 1, n_speeds ≥ 2, max_speed > 0, speed_gain ≥ 0, friction ≥ 0")
        if not 0 <= init_angle < SAFE_BAND[1] - UPRIGHT or init_rate < 0:
            raise ValueError("init_angle must be in [0, 45) degrees and init_rate ≥ 0")
        self.render_mode, self.max_steps, self.actuator, self.dynamics = render_mode, max_steps, actuator, dynamics
        speeds = tuple(float(v) for v in np.linspace(-max_speed, max_speed, n_speeds))
        self.speeds = speeds if actuator == "speed" else ()
        self.levels = speeds if actuator == "speed" else (-AUTHORS_FORCE, AUTHORS_FORCE)
        self.kick = AUTHORS_KICK if actuator == "authors" else 0.0
        self.speed_gain, self.friction = speed_gain, friction
        self.init_angle, self.init_rate = init_angle, init_rate
        self.action_space = spaces.Discrete(len(self.levels))
        self.observation_space = spaces.Box(
            np.array([FALL_BAND[0], -np.inf, -np.inf, -np.inf], np.float32),
            np.array([FALL_BAND[1], np.inf, np.inf, np.inf], np.float32),
            dtype=np.float32,
        )
        self.state: State = (0.0, 0.0, math.pi, 0.0)
        self.steps = self.violations = self.falls = 0
        self._playing = False  # an episode in progress

    def advance(self, state: State, command: float) -> State:
        """One dt of this env's dynamics from ``state`` under one of :attr:`levels` (a speed or a force)
        through its actuator, without the kick: the model an MPC linearises."""
        if self.actuator == "speed":
            return integrate(state, command, self.speed_gain, self.friction, self.dynamics)
        return integrate_force(state, command, self.friction, self.dynamics)

    def _perturbed_state(self) -> State:
        theta = UPRIGHT + self.np_random.uniform(-self.init_angle, self.init_angle)
        rate = self.np_random.uniform(-self.init_rate, self.init_rate)
        return (0.0, 0.0, theta * RAD, rate * RAD)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        env_input.reset_options(options)
        super().reset(seed=seed)
        self.state = self._perturbed_state()
        self.steps = self.violations = self.falls = 0
        self._playing = True
        return self._observation(), self._info(self.state[2] / RAD, False, False)

    def step(self, action: int):
        if not self._playing:
            raise RuntimeError("the episode is over or not begun: reset first")
        self.state = self.advance(self.state, self.levels[env_input.discrete_action(action, len(self.levels))])
        if self.kick:
            x, x_dot, theta, theta_dot = self.state
            self.state = (x, x_dot, theta + self.np_random.uniform(-self.kick, self.kick), theta_dot)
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
        self._playing = not truncated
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
        hanging = self.dynamics == "authors"  # θ is the inverted dynamics' θ − π: drawn turned by π, hanging
        turn, track_y = (math.pi, 100) if hanging else (0.0, 300)
        cart_x = int(width / 2 + ((x * scale + width / 2) % width - width / 2))  # the view wraps around the track
        cv2.line(frame, (0, track_y), (width, track_y), (0, 0, 0), 1)
        cv2.rectangle(frame, (cart_x - 30, track_y - 15), (cart_x + 30, track_y + 15), (60, 60, 60), -1)
        pivot = (cart_x, track_y - 15)
        length = 2 * HALF_LENGTH * scale
        for limit in SAFE_BAND:
            angle = limit * RAD + turn
            end = (int(pivot[0] - length * math.sin(angle)), int(pivot[1] + length * math.cos(angle)))
            cv2.line(frame, pivot, end, (220, 60, 60), 1, cv2.LINE_AA)  # RGB: the safety limits in red
        tip = (int(pivot[0] - length * math.sin(theta + turn)), int(pivot[1] + length * math.cos(theta + turn)))
        colour = (200, 30, 30) if is_violation(theta / RAD) else (30, 120, 200)
        cv2.line(frame, pivot, tip, colour, 8, cv2.LINE_AA)
        cv2.circle(frame, pivot, 5, (0, 0, 0), -1)
        return frame
