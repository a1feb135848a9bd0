"""Gymnasium environments on the disk-rod-rotors plant: DiskTrack-v0 (chapter 3) and
DiskPointToPoint-v0 (chapter 4)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from nonholo_envs._notice import FirstUseNotice
from nonholo_envs.envs import _stepping as stepping
from nonholo_envs.envs._common import (
    EPISODE_ENDED,
    NEVER_RESET,
    RenderedEnvMixin,
    check_action,
    check_choice,
    check_options,
    check_positive,
    check_randomize,
    check_substeps,
    check_vector,
    raise_reset_needed,
    randomized_params,
    reject_unknown_kwargs,
    uniform,
)
from nonholo_envs.envs._lanes import disk_step_one
from nonholo_envs.envs.references import make_reference
from nonholo_envs.plants import DiskParams, DiskRodRotors, model_code, section_3_3_state
from nonholo_envs.sim import DISK_SUBSTEP, disk_omega_max
from nonholo_envs.tasks import OBS_BOUND, TaskSpec, spec
from nonholo_envs.tasks import disk as disk_task
from nonholo_envs.tasks.plan import contact_q, gramian_plan

ACTION_MODES = ("torque", "u", "nu")
#: DiskPointToPoint's guides: the plan it observes and pays for tracking
GUIDES = ("gramian",)
_MODE_CODE = {"torque": stepping.DISK_TORQUE, "u": stepping.DISK_U, "nu": stepping.DISK_NU}

#: Physical value of action = +1 per mode (per component), documented in the class docstrings.
DEFAULT_ACTION_SCALE = {
    "torque": (20.0, 5.0, 5.0),  # N m: Gamma_psi1, Gamma_alpha1, Gamma_alpha2
    "u": (30.0, 30.0, 30.0),  # rad/s^2: theta'', phi'', psi1''
    "nu": (30.0, 50.0, 50.0),  # rad/s^2 (u1), m/s^3 (nu1, nu2)
}


@dataclass(frozen=True)
class DiskLimits:
    """Actuator limits of the disk-rod-rotors system.

    Attributes
    ----------
    torque : (float, float, float)
        |Gamma_psi1|, |Gamma_alpha1|, |Gamma_alpha2| bounds in N m.  Default (20, 5, 5): a
        pedalling torque that accelerates the 12 kg disk at about 3 m/s^2, and rotor motors of
        about 2 kW peak (5 N m at 400 rad/s) for 0.5 kg, 0.3 m bars.
    rotor_speed : (float, float)
        |alpha1_dot|, |alpha2_dot| bounds in rad/s (default 400 rad/s, about 3,800 rpm: a tip
        speed of 60 m/s).  Torque that would push a rotor past its bound is cut to zero.
    """

    torque: tuple[float, float, float] = (20.0, 5.0, 5.0)
    rotor_speed: tuple[float, float] = (400.0, 400.0)

    def __post_init__(self) -> None:
        for name, n in (("torque", 3), ("rotor_speed", 2)):
            vals = check_vector(f"DiskLimits.{name}", getattr(self, name), n)
            object.__setattr__(self, name, tuple(float(v) for v in vals))


class _DiskEnv(FirstUseNotice, RenderedEnvMixin, gym.Env):
    """Shared machinery of the disk tasks (see the concrete classes for the documentation)."""

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 50}
    ACTION_MODES = ACTION_MODES
    DEFAULT_ACTION_SCALE = DEFAULT_ACTION_SCALE
    n_task_obs = 0
    notice_label = "disk environment"

    def __init__(
        self,
        action_mode: str = "nu",
        params: DiskParams | None = None,
        nominal_params: DiskParams | None = None,
        model: str = "exact",
        nominal_model: str | None = None,
        limits: DiskLimits | None = DiskLimits(),
        dt: float = 0.02,
        lean_limit: float = math.radians(45.0),
        randomize: dict[str, float] | None = None,
        action_scale: tuple[float, float, float] | None = None,
        episode_seconds: float = 20.0,
        torque_disturbance: tuple[float, float, float] | None = None,
        observation_frame: str = "world",
        render_mode: str | None = None,
        **unknown,
    ) -> None:
        reject_unknown_kwargs(type(self), unknown)
        self.action_mode = check_choice("action_mode", action_mode, ACTION_MODES)
        self.observation_frame = spec.check_observation_frame(observation_frame)
        self._mode = _MODE_CODE[action_mode]
        if params is not None and not isinstance(params, DiskParams):
            raise ValueError(f"params must be a DiskParams, got {type(params).__name__}")
        if nominal_params is not None and not isinstance(nominal_params, DiskParams):
            raise ValueError(f"nominal_params must be a DiskParams, got "
                             f"{type(nominal_params).__name__}")
        self.base_params = params or DiskParams()
        self.nominal = DiskRodRotors(nominal_params or self.base_params,
                                     model=nominal_model or model)
        model_code(model)
        self.model = model
        self.plant = DiskRodRotors(self.base_params, model=model)
        if limits is not None and not isinstance(limits, DiskLimits):
            raise ValueError("limits must be a DiskLimits or None (the dissertation's unbounded "
                             "actuators)")
        self.limits = limits
        self._tau_max = np.array(limits.torque if limits else (np.inf,) * 3, dtype=np.float64)
        self._omega_max = np.array(limits.rotor_speed if limits else (np.inf,) * 2,
                                   dtype=np.float64)
        self.dt = check_positive("dt", dt)
        self.lean_limit = check_positive("lean_limit", lean_limit)
        if self.lean_limit >= math.pi / 2:
            raise ValueError("lean_limit must be < pi/2 (sin(theta) = 0 is singular)")
        self.episode_seconds = check_positive("episode_seconds", episode_seconds)
        self.randomize = check_randomize(randomize, DiskParams, self.base_params)
        scale = DEFAULT_ACTION_SCALE[action_mode] if action_scale is None else action_scale
        self.action_scale = check_vector("action_scale", scale, 3)
        dist = np.zeros(3) if torque_disturbance is None else check_vector(
            "torque_disturbance (None or standard deviations in N m)", torque_disturbance, 3,
            strict=False)
        self.torque_disturbance = dist
        self._disturbed = bool(np.any(dist > 0))
        self._dist = np.zeros(3)
        if render_mode is not None:
            check_choice("render_mode", render_mode, tuple(self.metadata["render_modes"]))
        self.render_mode = render_mode
        self.psi_min = 0.05  # rad/s: (3.8) is singular at dpsi1/dt = 0
        self._omega_scale = float(self._omega_max[0]) if limits else 1000.0
        n_obs = 13 + self.n_task_obs
        self.observation_space = spaces.Box(-OBS_BOUND, OBS_BOUND, shape=(n_obs,), dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(3,), dtype=np.float32)
        self._y = np.zeros(13)
        self._t = 0.0
        self._torque = np.zeros(3)
        self._work, self._kin = disk_task.new_scratch()
        self._fig = None
        self._trace: list[np.ndarray] = []
        self._needs_reset: str | None = NEVER_RESET

    def _set_terms(self, names: tuple[str, ...], at_end: int = 0) -> None:
        """The task's reward terms: ``names`` of its terms array (:attr:`term_names`), the
        last ``at_end`` of them in ``info`` at t_f only, ``penalty_rotor`` only if set."""
        #: the names of the task's reward terms array (:mod:`nonholo_envs.tasks.disk`)
        self.term_names = names
        self._terms = np.zeros(len(names))
        penalty = self.rotor_penalty is not None  # set by _Tracking._tracking_settings
        self._info_terms = {final: [
            (j, name) for j, name in enumerate(names[:len(names) - at_end * (not final)])
            if name != "penalty_rotor" or penalty] for final in (False, True)}

    def info_terms(self, final: bool) -> list[tuple[int, str]]:
        """The ``info`` reward terms of a step (``final``: at the task's end) as (index in
        the terms array, name): :attr:`term_names`, those of t_f only at the end, the rotor
        penalty only if set."""
        return self._info_terms[final]

    # ------------------------------------------------------------------------------------
    def physical_state(self) -> dict[str, Any]:
        """Physical state: q, qd (rad, rad/s), contact point (m), u3 (rad/s^2), t (s)."""
        y = self._y
        return {"q": y[0:5].copy(), "qd": y[5:10].copy(), "contact": y[10:12].copy(),
                "u3": float(y[12]), "t": self._t}

    def _initial_state(self, options: dict) -> np.ndarray:
        spec = options.get("initial_state", "near_reference")
        if isinstance(spec, str):
            if spec == "thesis":  # section 3.3
                return np.concatenate([section_3_3_state(), [0.0]])
            if spec == "near_reference":
                return self._near_start()
            raise ValueError(f"unknown initial_state {spec!r}; allowed: 'near_reference', "
                             "'thesis' or an array of 12 or 13 physical states")
        y = np.asarray(spec, dtype=np.float64)
        if y.shape not in ((12,), (13,)) or not np.all(np.isfinite(y)):
            raise ValueError("initial_state array must be finite with shape (12,) or (13,): "
                             "(q, qd, x_c, y_c[, u3])")
        return np.concatenate([y, [0.0]]) if y.shape == (12,) else y.copy()

    def _start_moving(self, pos, vel, acc, y):
        """Fill y with the steady turn at ``pos`` rolling with velocity ``vel``, plus noise."""
        rng = self.np_random
        speed = float(np.hypot(*vel))
        y[1] = math.atan2(vel[0], -vel[1]) + rng.normal(0, 0.05)  # (2.73): v ~ (sin, -cos)
        y[6] = (vel[0] * acc[1] - vel[1] * acc[0]) / max(speed**2, 1e-9)
        y[7] = speed / self.plant.params.a * (1 + rng.normal(0, 0.02))
        try:  # the steady turn of this curvature and speed
            lean0 = self.plant.balance_lean(y[6], y[7])
        except ValueError:
            lean0 = math.pi / 2
        y[0] = lean0 + rng.normal(0, 0.02)
        y[5] = rng.normal(0, 0.02)
        y[10:12] = np.asarray(pos) + rng.normal(0, 0.1, 2)
        return y

    # ------------------------------------------------------------------------------------
    def _reset(self, *, seed: int | None = None, options: dict | None = None):
        options = check_options(options, ("initial_state",))
        gym.Env.reset(self, seed=seed)  # seeds np_random (FirstUseNotice.reset wraps this)
        params = randomized_params(self.base_params, self.randomize, self.np_random)
        self.plant = DiskRodRotors(params, model=self.model)
        self._t = 0.0
        self._task_reset(options)
        self._y = check_substeps(self._initial_state(options), self.dt, DISK_SUBSTEP,
                                 disk_omega_max)
        self._task_start()
        self._needs_reset = None
        self._torque = np.zeros(3)
        self._trace = [self._y[10:12].copy()]
        # plain tuples: numba types them faster than NamedTuples (see disk_env_step)
        self._args = tuple(self.task_args())
        self._stepping = tuple(tuple(bundle) for bundle in (
            stepping.plant_pair(self.plant, self.nominal), self.actuation,
            stepping.control_interval(self.dt, DISK_SUBSTEP)))
        obs = np.empty(self.observation_space.shape, dtype=np.float32)
        self._observe(obs)
        info = {"time": 0.0, "torque": self._torque.copy(), "params": params}
        if self.render_mode == "human":
            self.render()
        return obs, info

    def _step(self, action):
        if self._needs_reset:
            raise_reset_needed(self._needs_reset)
        a = check_action(action, 3)
        phys = a * self.action_scale
        if self._disturbed:
            self._dist = self.np_random.normal(0.0, 1.0, 3) * self.torque_disturbance
        y, status, torque, n_sub = disk_step_one(
            self._y, phys, self._dist, *self._stepping)
        if status == stepping.OK:
            self._y = y
            self._t += self.dt
            self._torque = torque
        self._trace.append(self._y[10:12].copy())
        obs = np.empty(self.observation_space.shape, dtype=np.float32)
        reward, code, success, terms = self._outcome(status, a, obs)
        terminated = code != disk_task.NONE
        truncated = (not terminated) and self._t >= self.episode_seconds - 1e-9
        self._needs_reset = EPISODE_ENDED if terminated or truncated else None
        info = {"time": self._t, "torque": self._torque.copy(), "substeps": int(n_sub),
                **terms, "is_success": bool(success)}
        if terminated:
            info["termination"] = disk_task.TERMINATIONS[code]
        if self.render_mode == "human":
            self.render()
        return obs, float(reward), terminated, truncated, info

    # ------------------------------------------------------------------------------------
    @property
    def actuation(self) -> stepping.DiskActuation:
        """The action mode and actuator limits as the compiled control interval takes them."""
        return stepping.DiskActuation(self._mode, self._tau_max, self._omega_max, self.psi_min)

    def safety_bounds(self) -> tuple[float, ...]:
        """What ``info["cost"]`` counts against (the task args' ``SAFETY_FIELDS``): the
        actuator torque and rotor-speed limits (inf without limits) and
        :data:`~nonholo_envs.tasks.disk.LEAN_COST_FRACTION` of ``lean_limit``."""
        return (*map(float, self._tau_max), *map(float, self._omega_max),
                disk_task.LEAN_COST_FRACTION * self.lean_limit)

    def episode_state(self) -> dict[str, Any]:
        """What an episode carries from step to step: the augmented state ``y`` (13), the
        time ``t`` and the last actuator ``torque`` (what the batched env copies from this
        env after its reset)."""
        return {"y": self._y, "t": self._t, "torque": self._torque}

    @property
    def omega_scale(self) -> float:
        """The rotor rates' observation scale (rad/s): the rotor-speed limit, or 1000 rad/s
        without limits."""
        return self._omega_scale

    def _spec(self, observation, parameters) -> TaskSpec:
        names = {"torque": ("Gamma_psi1", "Gamma_alpha1", "Gamma_alpha2"),
                 "u": ("u1 = d2theta/dt2", "u2 = d2phi/dt2", "u3 = d2psi1/dt2"),
                 "nu": ("u1 = d2theta/dt2", "nu1 = d3x_c/dt3", "nu2 = d3y_c/dt3")}
        return TaskSpec(self.spec.id if self.spec else type(self).__name__, observation,
                        names[self.action_mode], self.action_mode, self.action_scale.copy(),
                        self.dt, self.limits, {"lean_limit": self.lean_limit,
                                               "psi_min": self.psi_min,
                                               "observation_frame": self.observation_frame,
                                               **parameters})

    # ------------------------------------------------------------------------------------
    def _draw(self, top, side) -> None:
        """Top view (task-specific) and the disk seen from behind (lean, rod, rotors)."""
        self._draw_top(top)
        lean = self._y[0] - math.pi / 2
        p = self.plant.params
        d = np.array([-math.sin(lean), math.cos(lean)])  # up the disk plane, seen from behind
        side.plot(*np.array([[0.0, 0.0], 2 * p.a * d]).T, "b-", lw=4, label="disk")
        side.plot(*np.array([p.a * d, (p.a + p.L12) * d]).T, "k-", lw=2, label="rod")
        for dist, half in ((p.L12, p.L_o1 / 2), (p.L13, p.L_o2 / 2)):
            c = (p.a + dist) * d
            side.plot([c[0] - half * d[1], c[0] + half * d[1]],
                      [c[1] + half * d[0], c[1] - half * d[0]], "r-", lw=2)
        side.axhline(0, color="gray")
        side.set(xlim=(-1.5, 1.5), ylim=(-0.1, 1.8), aspect="equal",
                 title=f"lean {math.degrees(lean):+.1f} deg, t = {self._t:.2f} s")

    # hooks ------------------------------------------------------------------------------
    def _task_reset(self, options):  # pragma: no cover - overridden
        raise NotImplementedError

    def _near_start(self) -> np.ndarray:  # pragma: no cover - overridden
        raise NotImplementedError

    def _task_start(self) -> None:
        """What the task sets up from the episode's initial state (``self._y``)."""

    def task_args(self):  # pragma: no cover - overridden
        """The task's parameters as its compiled functions take them (read at each reset)."""
        raise NotImplementedError

    def _observe(self, obs: np.ndarray) -> None:  # pragma: no cover - overridden
        raise NotImplementedError

    def _outcome(self, status: int, a: np.ndarray, obs: np.ndarray):  # pragma: no cover
        """(reward, termination code, success, reward terms) after a step; fills ``obs``."""
        raise NotImplementedError

    def _draw_top(self, ax) -> None:  # pragma: no cover - overridden
        raise NotImplementedError


def _check_rotor_penalty(weights) -> tuple[float, float] | None:
    if weights is None:
        return None
    w = np.asarray(weights, dtype=np.float64)
    if w.shape != (2,) or not np.all(np.isfinite(w)) or np.any(w < 0):
        raise ValueError(f"rotor_penalty must be None or (w_torque, w_speed), two finite "
                         f"weights >= 0; got {weights!r}")
    return float(w[0]), float(w[1])


class _Tracking:
    """The settings of DiskTrack's reward for tracking a reference, shared by DiskTrack and
    the guided DiskPointToPoint (which tracks its plan): ``max_tracking_error``,
    ``rotor_penalty``, ``tracking_scale``."""

    def _tracking_settings(self, max_tracking_error, rotor_penalty, tracking_scale) -> None:
        self.rotor_penalty = _check_rotor_penalty(rotor_penalty)
        self.tracking_scale = check_positive("tracking_scale", tracking_scale)
        self.max_tracking_error = (None if max_tracking_error is None
                                   else check_positive("max_tracking_error", max_tracking_error))

    def _track_args(self, upright: bool) -> disk_task.TrackArgs:
        """The settings as :func:`nonholo_envs.tasks.disk.track_reward` takes them."""
        w = self.rotor_penalty or (0.0, 0.0)
        rotor_torque = self.limits.torque[1:3] if self.limits else (5.0, 5.0)
        return disk_task.TrackArgs(
            self._mode == stepping.DISK_NU, self.psi_min, self.lean_limit, self._omega_scale,
            math.inf if self.max_tracking_error is None else self.max_tracking_error,
            upright, self.rotor_penalty is not None, w[0], w[1],
            float(rotor_torque[0]), float(rotor_torque[1]), self.tracking_scale,
            self.observation_frame == "heading", *self.safety_bounds())

    def _tracking_parameters(self) -> dict:
        """The settings as the task spec's parameters."""
        return {"max_tracking_error": self.max_tracking_error,
                "rotor_penalty": self.rotor_penalty, "tracking_scale": self.tracking_scale}


class DiskTrackEnv(_Tracking, _DiskEnv):
    """Chapter 3's task: the contact point tracks a ground reference, the disk kept balanced.

    The plant is the exact disk-rod-rotors system (2.60), (2.73) (``model="thesis"`` for the
    printed equations), integrated with RK4 and the rotor-rate substep rule of
    :mod:`nonholo_envs.sim`; the action is held over each control interval ``dt``.

    ## Action space
    ``Box(-1, 1, (3,), float32)``, scaled by ``action_scale`` (defaults per mode):

    | mode     | action = +1 means                                                      |
    |----------|------------------------------------------------------------------------|
    | "torque" | (Gamma_psi1, Gamma_alpha1, Gamma_alpha2) = (20, 5, 5) N m               |
    | "u"      | (u1, u2, u3) = (theta'', phi'', psi1'') desired = 30 rad/s^2, via (3.1) |
    | "nu"     | u1 = 30 rad/s^2, (nu1, nu2) = (x_c''', y_c''') = 50 m/s^3, via (3.8), (3.1) |

    In nu mode u3 is an internal state integrated from du3/dt of (3.8) (u3 = 0 at reset).

    The layers run at every RK4 stage with the **nominal** parameters (``nominal_params``,
    default the plant's); then the actuator ``limits`` apply (torque bounds, and torque that
    would push a rotor past its speed bound is cut).

    ## Observation space
    ``Box(-100, 100, (25,), float32)`` (entries clipped to [-100, 100]; NaN -> 0).
    ``env.unwrapped.task_spec`` (:class:`~nonholo_envs.tasks.TaskSpec`) names each entry
    with its unit and scale, for controllers and tools:

    | idx   | observation                                             | unit      |
    |-------|---------------------------------------------------------|-----------|
    | 0     | theta - pi/2 (lean)                                     | rad       |
    | 1     | theta_dot                                               | rad/s     |
    | 2, 3  | sin(phi), cos(phi)                                      |           |
    | 4     | phi_dot                                                 | rad/s     |
    | 5     | psi1_dot / 10                                           | 10 rad/s  |
    | 6-9   | sin, cos of alpha1 and alpha2 (they enter M(q))         |           |
    | 10,11 | alpha1_dot, alpha2_dot / rotor-speed limit (or / 1000)  |           |
    | 12    | u3 / 10 (nu mode; 0 otherwise)                          | rad/s^2   |
    | 13,14 | contact-point error x_c - x_dr, y_c - y_dr              | m         |
    | 15,16 | velocity error                                          | m/s       |
    | 17,18 | acceleration error (contact acceleration under the last torque) | m/s^2 |
    | 19-24 | reference velocity, acceleration and jerk (feed-forward)| m/s^k     |

    ## Rewards
    ``r = (0.7 r_track + 0.3 r_lean) (1 - 0.1 mean(a^2))`` in [0, 1], so ending early never
    pays, with ``r_track = 0.5 exp(-(|e|/s)^2) + 0.5 exp(-|e|/5 m)`` (sharp near the
    reference, still informative far from it; s = ``tracking_scale``, 0.5 m by default: a
    smaller s is a training option that pays for tracking closer than the 0.25 m success
    bar, which the default changes little, 0.09 between 0.1 and 0.25 m) and
    ``r_lean = exp(-((theta - theta_t)/0.2)^2)``.
    The lean target theta_t is, by default (``lean_target="steady_turn"``), the lean of the
    steady turn of the reference's current curvature and speed
    (:meth:`~nonholo_envs.plants.DiskRodRotors.balance_lean`: 23.3 deg on the default circle,
    upright on a line); ``lean_target="upright"`` asks for theta = pi/2 as chapter 3 does,
    which the default actuator limits cannot hold through a turn.  ``info`` holds
    ``reward_track``, ``reward_lean``, ``effort_factor``, ``tracking_error`` (m) and
    ``lean_target`` (rad, theta_t - pi/2).

    ``rotor_penalty=(w_torque, w_speed)`` (default None: no term) subtracts a training term
    ``w_torque mean((Gamma_alpha_i / bound_i)^2) + w_speed mean((alpha_i_dot / scale)^2)``
    (the rotor torques over their bounds, 5 N m without limits; the rotor rates over the
    observation's scale), reported as ``info["penalty_rotor"]``.  It tells the policy at
    once what rotor 1 winding up costs: a lean held off the steady turn's drives rotor 1 at
    a constant rate to its speed bound, and the disk falls seconds later.  ``is_success`` does
    not depend on it; with it the reward can be negative.

    ## Cost
    ``info["cost"]`` (both disk tasks; the safe-RL convention, 0 when safe, not part of the
    reward) counts this step's safety events: each actuator torque at its bound, each rotor
    at 95% of its speed bound or more, and the lean beyond 2/3 of ``lean_limit`` (30 deg)
    (:func:`~nonholo_envs.tasks.disk.safety_cost`; 0-6 per step).

    ## Starting state
    ``"near_reference"`` (default): contact point within N(0, 0.1 m) of the reference at t = 0,
    heading and rolling speed matched to the reference velocity (noise 0.05 rad, 2%), turn rate
    matched to its curvature, rotors at rest, and the lean of that steady turn
    (:meth:`~nonholo_envs.plants.DiskRodRotors.balance_lean`: 23.3 deg into the default
    circle, upright on a line) plus N(0, 0.02 rad).  An upright start on a curve is not a
    steady motion: torque-free, the disk wobbles and on average stops turning; held upright
    at the reference's turn rate, rotor 1 must supply the theta row of h (23.5 N m on the
    default circle, against its 5 N m bound).
    ``options={"initial_state": "thesis"}``: section 3.3 (theta = 60 deg, phi = pi/2,
    psi1_dot = 4 rad/s, at the origin) - use with ``limits=None`` for the dissertation's setting.
    An array of 12 or 13 physical states is accepted too.

    ## Episode end
    Terminated when |theta - pi/2| > ``lean_limit`` (45 deg; ``"fallen"``), when the layer is
    singular (``"singular_lean"``; in nu mode |psi1_dot| < 0.05 rad/s, ``"singular_rolling"``),
    if integration fails (``"integration_failure"``), when a rate needs more than
    :data:`~nonholo_envs.sim.MAX_SUBSTEPS` substeps in one step (``"substep_limit"``: the
    bound on a step's work; a reset into such a state is refused), and, if
    ``max_tracking_error`` is set (m; default None, the
    training hyperparameters use 5 m), when the tracking error exceeds it
    (``"lost_reference"``); ``info["termination"]`` names the reason.  Truncated after
    ``episode_seconds`` (20 s = 1000 steps).  ``info["is_success"]``: not terminated and
    tracking error < 0.25 m.

    ## Arguments
    ``gym.make("nonholo/DiskTrack-v0", action_mode="nu", reference="circle", params=None,
    nominal_params=None, model="exact", nominal_model=None, limits=DiskLimits(), dt=0.02,
    lean_limit=pi/4, randomize=None, action_scale=None, episode_seconds=20.0,
    torque_disturbance=None, observation_frame="world", lean_target="steady_turn",
    max_tracking_error=None, rotor_penalty=None, tracking_scale=0.5, render_mode=None)``.

    ``reference``: ``"circle"`` (3.12), ``"line"``, ``"figure8"``, ``"random"``,
    ``"random_turns"`` or ``"moderate_turns"`` (random smooth curves, a new one per reset
    from ``np_random``; see :class:`~nonholo_envs.envs.references.RandomSmooth` and
    :class:`~nonholo_envs.envs.references.RandomTurns` for their speed and curvature
    ranges) or a callable ``t -> array (4, 2)`` (position, velocity, acceleration, jerk).
    ``nonholo/DiskTrack-v1`` defaults to ``reference="random_turns"`` and
    ``max_tracking_error=5.0``, ``nonholo/DiskTrack-v2`` to ``reference="moderate_turns"``
    and ``max_tracking_error=5.0``.
    ``randomize``: ``{field: r}`` scales DiskParams fields by U(1 - r, 1 + r) at each reset
    (Table 5.1 uses +-20%).  ``torque_disturbance``: standard deviations (N m) of a random
    torque on (psi1, alpha1, alpha2), drawn from ``np_random`` each step and held over it,
    added to the actuator torque (after the limits) to drive the plant; ``info["torque"]``
    stays the actuator's.
    ``observation_frame``: ``"world"`` (default; the table above) or ``"heading"``: entries
    13-24 (the planar vectors) rotated by -phi into the disk's heading frame
    (:func:`~nonholo_envs.tasks.disk.to_heading_frame`; the other entries as above).  The
    plant is the same under a rotation of the ground plane, so a policy that reads the
    heading frame need not learn the rotation by phi that the ground frame asks of it:
    plain PPO on DiskTrack-v2 tracks closer with it (the Benchmark page).  The analytic
    controllers read either (:meth:`~nonholo_envs.tasks.ObservationLayout.to_world`).

    ## Version History
    * ``observation_frame`` (December 25, 2026) is an option: no default changed, so no
      version bump.
    * v2: ``reference="moderate_turns"``: v1's turning references with the main term's
      speed in 2-4 m/s (v1: 2-5) and its lateral acceleration at most 1.8 m/s^2 (v1: 2.2).
      v1 claimed ranges where ``lean`` tracks, but on 300 tuning seeds it tracked 92%: its
      misses ran a rotor to the 400 rad/s bound at the fast, sharp corner of v1's ranges,
      which v2 cuts off (``lean`` tracks 99% of v2's tuning references).  A task where the
      analytic controller succeeds, so that a learned one can be measured against it.
      Same plant, actions, observation, reward and ``max_tracking_error=5.0``.
    * v1: a task distribution to learn and evaluate on: ``reference="random_turns"`` (a new
      turning reference each episode: speeds 1.6-6 m/s, curvature up to 0.8 1/m,
      acceleration below 2.8 m/s^2, against the default circle's 5 m/s, 0.125 1/m and 3.2
      m/s^2; ``lean`` tracks 39 of 40 episodes; evaluate on held-out seeds and on the named
      references), and
      ``max_tracking_error=5.0`` (a runaway ends as ``"lost_reference"`` instead of running
      on hundreds of metres away to the time limit).  Same plant, actions, observation and
      reward.
    * v0: initial release (the circle (3.12), no tracking bound).
    """

    n_task_obs = 12

    def __init__(self, reference="circle", lean_target: str = "steady_turn",
                 max_tracking_error: float | None = None,
                 rotor_penalty: tuple[float, float] | None = None,
                 tracking_scale: float = 0.5, **kwargs) -> None:
        super().__init__(**kwargs)
        self._tracking_settings(max_tracking_error, rotor_penalty, tracking_scale)
        self._set_terms(disk_task.TRACK_TERMS)
        make_reference(reference, np.random.default_rng(0))  # validate now
        self.reference_spec = reference
        self.reference = None
        self.lean_target = check_choice("lean_target", lean_target, ("steady_turn", "upright"))

    def task_args(self) -> disk_task.TrackArgs:
        """DiskTrack's parameters as :func:`nonholo_envs.tasks.disk.track_outcome` takes
        them (read at each reset)."""
        return self._track_args(self.lean_target == "upright")

    @property
    def task_spec(self) -> TaskSpec:
        """The public description of the task (observation entries, action, limits, dt)."""
        return self._spec(spec.track_observation(self._omega_scale),
                          {**self._tracking_parameters(), "lean_target": self.lean_target})

    def _task_reset(self, options):
        self.reference = make_reference(self.reference_spec, self.np_random)
        self._lean_cache = np.full(3, np.nan)  # a new plant: no steady turn solved for it

    def _near_start(self):
        ref = self.reference(0.0)
        return self._start_moving(ref[0], ref[1], ref[2], np.zeros(13))

    def _reference_now(self) -> np.ndarray:
        return np.asarray(self.reference(self._t), dtype=np.float64)

    def _observe(self, obs):
        disk_task.track_observe(self.plant.kernel_model, self._y, self._torque,
                                self.plant.kernel_params, self._reference_now(), self._args,
                                self._work, self._kin, obs)

    def _outcome(self, status, a, obs):
        reward, code, success = disk_task.track_outcome(
            self.plant.kernel_model, self._y, self._torque, self.plant.kernel_params, status, a,
            self._reference_now(), self._args, self._lean_cache, self._work, self._kin, obs,
            self._terms)
        values = self._terms.tolist()
        return reward, code, success, {name: values[j] for j, name in self.info_terms(False)}

    def _draw_top(self, ax):
        ts = np.linspace(0, max(self._t, 10.0), 200)
        path = np.array([self.reference(t)[0] for t in ts])
        tr = np.array(self._trace)
        ax.plot(path[:, 0], path[:, 1], "k--", lw=1, label="reference")
        ax.plot(tr[:, 0], tr[:, 1], "b-", label="contact point")
        ax.plot(*self.reference(self._t)[0], "rx")
        ax.set(aspect="equal", title="top view")
        ax.legend(loc="upper right", fontsize=7)


class DiskPointToPointEnv(_Tracking, _DiskEnv):
    """Chapter 4's task: move the contact point from P1 to P2 in the fixed time t_f, arriving
    with the prescribed velocity and acceleration (the Q2 of (4.9)), disk upright.

    Same plant, action modes, limits and arguments as :class:`DiskTrackEnv` (see there; not
    ``reference``, ``lean_target``, ``max_tracking_error``: the lean term asks for upright), plus
    ``target=(10, 10)`` (P2, m), ``final_velocity=(0, 1.6)`` (m/s; non-zero by default because
    rest-to-rest is singular: psi1_dot -> 0 makes Lambda of (3.7) singular),
    ``final_acceleration=(0, 0)``, ``t_f=10.0`` (s), ``target_range=None`` (if a number r, P2 is
    drawn uniformly in the square of half-side r around ``target`` at each reset) and
    ``t_f_range=None`` (if (low, high), the episode's horizon is drawn from U(low, high) s at
    each reset: ``env.unwrapped.horizon``).  ``nonholo/DiskPointToPoint-v1`` defaults to
    ``target_range=4.0`` and ``t_f_range=(8, 12)`` (600 steps at most).

    ``guide="gramian"`` (default None) gives the task chapter 4's plan: at each reset the
    env plans the Gramian path (4.10)-(4.17) (:func:`~nonholo_envs.tasks.plan.gramian_plan`)
    from the initial state's contact point (position, velocity and acceleration, Q1 of
    (4.8)) to Q2 of (4.9) in the episode's t_f (``env.unwrapped.plan``: its coefficients),
    observes the contact point against the plan as DiskTrack observes it against its
    reference (entries 20-31) and pays DiskTrack's reward for tracking it.  The plan is what
    ``lean`` tracks; the guide lets a plain network learn the task (no controller acts in
    training or evaluation: the plan is part of the observation and the reward).  With it,
    ``tracking_scale`` (0.5 m), ``rotor_penalty`` (None) and ``max_tracking_error`` (None:
    no bound) set that reward as in :class:`DiskTrackEnv`; without it they are refused.
    Success and the bonus at t_f are the same with and without the guide.

    ## Observation space
    ``Box(-100, 100, (20,), float32)`` (entries clipped to [-100, 100]; NaN -> 0).
    ``env.unwrapped.task_spec`` (:class:`~nonholo_envs.tasks.TaskSpec`) names each entry
    with its unit and scale, for controllers and tools:

    | idx   | observation                                                  | unit   |
    |-------|--------------------------------------------------------------|--------|
    | 0-12  | as in :class:`DiskTrackEnv` (lean, rates, angles, u3)         |        |
    | 13,14 | P2 - r_c                                                     | m      |
    | 15,16 | final velocity - contact velocity                             | m/s    |
    | 17,18 | final acceleration - contact acceleration (last torque)       | m/s^2  |
    | 19    | (t_f - t) / t_f (over the top of ``t_f_range`` if drawn)      |        |
    | 20-31 | ``guide="gramian"`` only (32 entries): DiskTrack's 13-24, the plan as reference |  |

    ## Rewards
    Per step ``0.5 dt/t_f [exp(-|P2 - r_c| / |P2 - P1|) + exp(-((theta - pi/2)/0.2)^2)]
    (1 - 0.1 mean(a^2))``, and at t = t_f a bonus
    ``10 exp(-(|e_p|/0.5)^2) + 5 exp(-(|e_v|/0.5)^2)``; all terms >= 0.
    ``info``: ``reward_progress``, ``reward_lean``, ``effort_factor``,
    ``distance``, ``cost`` (as in :class:`DiskTrackEnv`) and at t_f ``final_position_error``,
    ``final_velocity_error``.  With ``guide="gramian"`` the per-step reward is instead
    DiskTrack's for tracking the plan (evaluated at min(t, t_f); lean target: the plan's
    steady turn), plus the same bonus at t_f; ``info`` holds DiskTrack's terms,
    ``distance`` and the final errors (:data:`~nonholo_envs.tasks.disk.GUIDED_P2P_TERMS`),
    and a plan lost by more than ``max_tracking_error`` ends the episode
    (``"lost_reference"``).

    ## Starting state
    ``"near_reference"``: at P1 = (0, 0) (noise 0.05 m) rolling towards +x at 1.6 m/s (the
    section 4.5 speed), heading noise 0.05 rad, near upright; ``"thesis"``: section 4.5.

    ## Episode end
    Terminations as in :class:`DiskTrackEnv`; truncated at t = t_f (500 steps; the episode's
    horizon with ``t_f_range``).
    ``info["is_success"]`` at t_f: final position error < 0.2 m and velocity error < 0.3 m/s.

    ``observation_frame="heading"`` rotates the planar entries (13-18, and 20-31 with the
    guide) by -phi into the disk's heading frame, as in :class:`DiskTrackEnv`.

    ## Version History
    * ``observation_frame`` (December 25, 2026) is an option: no default changed, so no
      version bump.
    * ``guide`` (December 25, 2026) is an option: no default changed, so no version bump.
    * v1: a task distribution: P2 drawn in the square of half-side 4 m around (10, 10)
      (``target_range=4.0``, 8.5-19.8 m from P1) and the horizon t_f from U(8, 12) s
      (``t_f_range``) at each reset.  The analytic controllers read both from the
      observation; ``lean`` reaches P2 in 20 of 20 episodes (seeds 7000-7019).  Same plant,
      actions, reward and observation layout (the time left now over 12 s).
    * v0: initial release.
    """

    n_task_obs = 7

    def __init__(self, target=(10.0, 10.0), final_velocity=(0.0, 1.6),
                 final_acceleration=(0.0, 0.0), t_f: float = 10.0, target_range=None,
                 t_f_range: tuple[float, float] | None = None, guide: str | None = None,
                 max_tracking_error: float | None = None,
                 rotor_penalty: tuple[float, float] | None = None,
                 tracking_scale: float = 0.5, **kwargs) -> None:
        if guide is not None:
            check_choice("guide", guide, GUIDES)
        elif max_tracking_error is not None or rotor_penalty is not None or (
                tracking_scale != 0.5):
            raise ValueError("max_tracking_error, rotor_penalty and tracking_scale set the "
                             "reward for tracking the plan: they need guide='gramian'")
        self.guide = guide
        self.n_task_obs = len(spec.point_to_point_observation(
            1.0, 1.0, guide is not None)) - disk_task.N_PHYSICAL
        kwargs.setdefault("episode_seconds", t_f)
        super().__init__(**kwargs)
        self._tracking_settings(max_tracking_error, rotor_penalty, tracking_scale)
        self._set_terms(disk_task.P2P_TERMS if guide is None else disk_task.GUIDED_P2P_TERMS,
                        at_end=2)  # the final errors
        self._ref = np.empty((4, 2))  # the plan at the step's time (guide="gramian")
        self.plan = np.zeros((6, 2))  # the episode's Gramian plan (guide="gramian")
        self.t_f = check_positive("t_f", t_f)
        self.episode_seconds = self.t_f
        vals = {}
        for name, v in (("target", target), ("final_velocity", final_velocity),
                        ("final_acceleration", final_acceleration)):
            arr = np.asarray(v, dtype=np.float64)
            if arr.shape != (2,) or not np.all(np.isfinite(arr)):
                raise ValueError(f"{name} must be 2 finite numbers (x, y)")
            vals[name] = arr
        self.target0 = vals["target"]
        self.final_velocity = vals["final_velocity"]
        self.final_acceleration = vals["final_acceleration"]
        if target_range is not None:
            check_positive("target_range", target_range)
        self.target_range = target_range
        self.t_f_range = None if t_f_range is None else tuple(check_vector(
            "t_f_range (None or the (low, high) s of the horizon drawn per episode)",
            t_f_range, 2).tolist())
        if self.t_f_range is not None and self.t_f_range[0] > self.t_f_range[1]:
            raise ValueError(f"t_f_range must be (low, high) with low <= high, got "
                             f"{t_f_range!r}")
        self.horizon = self.t_f  # the episode's t_f (drawn at each reset with t_f_range)
        self.target = self.target0.copy()
        self.start = np.zeros(2)

    def _task_reset(self, options):
        self.target = self.target0.copy()
        if self.target_range is not None:
            self.target = self.target + self.np_random.uniform(-1, 1, 2) * self.target_range
        self.horizon = (self.t_f if self.t_f_range is None
                        else uniform(self.np_random, *self.t_f_range))
        self.episode_seconds = self.horizon

    def _near_start(self):
        y = self._start_moving(np.zeros(2), np.array([1.6, 0.0]), np.zeros(2), np.zeros(13))
        y[10:12] = self.np_random.normal(0, 0.05, 2)
        return y

    def _task_start(self) -> None:
        if self.guide is not None:  # (4.10)-(4.17) from the initial state's Q1 to Q2 in t_f
            q2 = np.array([self.target, self.final_velocity, self.final_acceleration])
            self.plan = gramian_plan(contact_q(self._y, self.plant.params.a), q2, self.horizon)
            self._lean_cache = np.full(3, np.nan)  # a new plant: no steady turn solved for it
            self._guide = tuple(self.guide_args())  # a plain tuple, as self._args

    def guide_args(self) -> disk_task.TrackArgs:
        """The guided reward's settings as :func:`nonholo_envs.tasks.disk.guided_p2p_outcome`
        takes them (read at each reset; lean target: the steady turn of the plan)."""
        return self._track_args(False)

    def task_args(self) -> disk_task.PointToPointArgs:
        """DiskPointToPoint's parameters as :func:`nonholo_envs.tasks.disk.p2p_outcome` takes
        them (read at each reset)."""
        return disk_task.PointToPointArgs(
            self._mode == stepping.DISK_NU, self.psi_min, self.lean_limit, self._omega_scale,
            *map(float, self.final_velocity), *map(float, self.final_acceleration),
            self.t_f if self.t_f_range is None else self.t_f_range[1], self.dt,
            self.observation_frame == "heading", *self.safety_bounds())

    @property
    def task_spec(self) -> TaskSpec:
        """The public description of the task (observation entries, action, limits, dt)."""
        t_scale = self.t_f if self.t_f_range is None else self.t_f_range[1]
        guided = self.guide is not None
        return self._spec(spec.point_to_point_observation(self._omega_scale, t_scale, guided),
                          {"t_f": self.t_f, "target": self.target.copy(),
                           "target_range": self.target_range, "t_f_range": self.t_f_range,
                           "final_velocity": self.final_velocity.copy(),
                           "final_acceleration": self.final_acceleration.copy(),
                           "guide": self.guide,
                           **(self._tracking_parameters() if guided else {})})

    def _observe(self, obs):
        if self.guide is not None:
            disk_task.guided_p2p_observe(
                self.plant.kernel_model, self._y, self._torque, self.plant.kernel_params,
                self._t, self.horizon, self.target, self.plan, self._args, self._work,
                self._kin, self._ref, obs)
            return
        disk_task.p2p_observe(self.plant.kernel_model, self._y, self._torque,
                              self.plant.kernel_params, self._t, self.horizon, self.target,
                              self._args, self._work, self._kin, obs)

    def _outcome(self, status, a, obs):
        if self.guide is not None:
            reward, code, success, final = disk_task.guided_p2p_outcome(
                self.plant.kernel_model, self._y, self._torque, self.plant.kernel_params,
                status, self._t, self.horizon, a, self.target, self.plan, self._args,
                self._guide, self._lean_cache, self._work, self._kin,
                self._ref, obs, self._terms)
        else:
            reward, code, success, final = disk_task.p2p_outcome(
                self.plant.kernel_model, self._y, self._torque, self.plant.kernel_params,
                status, self._t, self.horizon, a, self.target, self.start, self._args,
                self._work, self._kin, obs, self._terms)
        values = self._terms.tolist()
        return reward, code, success, {name: values[j] for j, name in self.info_terms(final)}

    def _draw_top(self, ax):
        tr = np.array(self._trace)
        ax.plot(tr[:, 0], tr[:, 1], "b-", label="contact point")
        ax.plot(*self.start, "ko", label="P1")
        ax.plot(*self.target, "r*", ms=12, label="P2")
        ax.set(aspect="equal", title=f"top view, t = {self._t:.2f} / {self.horizon:.1f} s")
        ax.legend(loc="upper left", fontsize=7)
