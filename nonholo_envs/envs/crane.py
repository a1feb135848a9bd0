"""Gymnasium environment on the articulated crane: CraneTransport-v0 (chapter 6)."""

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
from nonholo_envs.envs._lanes import crane_step_one
from nonholo_envs.plants import SECTION_6_7_THETA, Crane, CraneParams, model_code
from nonholo_envs.sim import CRANE_SUBSTEP, crane_omega_max
from nonholo_envs.tasks import OBS_BOUND, TaskSpec, spec
from nonholo_envs.tasks import crane as crane_task

ACTION_MODES = ("torque", "v", "delta")
_MODE_CODE = {"torque": stepping.CRANE_TORQUE, "v": stepping.CRANE_V, "delta": stepping.CRANE_DELTA}
DEFAULT_ACTION_SCALE = {
    "torque": (8000.0, 8000.0),  # N m: u1, u2
    "v": (2.0, 1.0),  # m/s^2, rad/s^2: x'', theta''
    "delta": (2.0, 1.0),  # commands of (6.23), same units as v
}

#: section 6.7's start: theta = 1.45 rad; "near_thesis" adds N(0, 0.01^2) to theta and
#: draws alpha from N(0, 0.002^2)
THESIS_THETA = SECTION_6_7_THETA
NEAR_THESIS_STD = (0.01, 0.002)


def near_thesis_start(z: np.ndarray, std=NEAR_THESIS_STD) -> tuple[Any, Any]:
    """(theta, alpha) of the "near_thesis" start from standard normals ``z`` (..., 2)
    (``np_random.standard_normal(2)`` per reset; the batched env gathers them) and the
    standard deviations ``std`` of theta and alpha (rad; ``start_std``)."""
    return THESIS_THETA + std[0] * z[..., 0], std[1] * z[..., 1]


@dataclass(frozen=True)
class CraneLimits:
    """Wheel-torque bounds |u1|, |u2| in N m (default 8,000 N m: about three times the
    2,500 N m per wheel that holds the section 6.7 crane still at theta = 1.45 rad)."""

    torque: tuple[float, float] = (8000.0, 8000.0)

    def __post_init__(self) -> None:
        vals = check_vector("CraneLimits.torque", self.torque, 2)
        object.__setattr__(self, "torque", tuple(float(v) for v in vals))


@dataclass(frozen=True)
class CraneTask:
    """Path constraints (6.24) and terminal set (6.29) of section 6.7 (angles in rad)."""

    x_f: float = 20.0
    theta_min: float = 0.3
    theta_max: float = 2.0
    gamma1: float = math.radians(6.0)
    gamma2: float = math.radians(6.0)
    eps1: float = 0.1
    eps2: float = 0.1
    eps4: float = math.pi / 60.0

    def __post_init__(self) -> None:
        for name in ("x_f", "theta_min", "theta_max", "gamma1", "gamma2", "eps1", "eps2",
                     "eps4"):  # x_f > 0: the transport runs along +x (the observation / x_f)
            check_positive(f"CraneTask.{name}", getattr(self, name))
        if not self.theta_min < self.theta_max:
            raise ValueError("CraneTask.theta_min must be < theta_max")

    def path_violation(self, y: np.ndarray) -> float:
        """Size of the violation of (6.24) at state y (0 inside A_p of (6.28))."""
        return float(crane_task.path_violation(float(y[1]), float(y[2]), float(y[5]),
                                               self.theta_min, self.theta_max, self.gamma1,
                                               self.gamma2))

    def in_terminal_set(self, y: np.ndarray) -> bool:
        """y in A_f of (6.29)."""
        return bool(crane_task.in_terminal_set(float(y[0] - self.x_f), float(y[3]),
                                               float(y[4]), self.eps1, self.eps2, self.eps4))


class CraneTransportEnv(FirstUseNotice, RenderedEnvMixin, gym.Env):
    """Chapter 6's task: carry the crane from x = 0 to x_f = 20 m within t_f under the path
    constraints (6.24) and into the terminal set (6.29), parameters of section 6.7.

    The plant is the exact crane (``model="thesis"``: the printed (6.15)-(6.16) with its h2
    misprint), integrated with RK4; the action is held over each control interval ``dt``.

    ## Action space
    ``Box(-1, 1, (2,), float32)`` scaled by ``action_scale``:

    | mode     | action = +1 means                                                   |
    |----------|---------------------------------------------------------------------|
    | "torque" | wheel torques (u1, u2) = (8000, 8000) N m                            |
    | "v"      | (v1, v2) = desired (x'', theta'') = (2 m/s^2, 1 rad/s^2), via (6.20) |
    | "delta"  | commands (delta1, delta2) of the filter (6.23), beta = (0.1, 0.1) s, then (6.20) |

    The layer (6.20) runs at every RK4 stage with the nominal parameters; then the wheel
    torques are clipped to ``limits`` (``None`` for unbounded).

    ## Observation space
    ``Box(-100, 100, (9,), float32)`` (entries clipped to [-100, 100]; NaN -> 0).
    ``env.unwrapped.task_spec`` (:class:`~nonholo_envs.tasks.TaskSpec`) names each entry
    with its unit and scale, for controllers and tools:

    | idx | observation                                                          | unit   |
    |-----|----------------------------------------------------------------------|--------|
    | 0   | (x - x_f) / x_f of the CraneTask (the episode's x_f may be drawn)      |        |
    | 1   | x' / 2                                                                | 2 m/s  |
    | 2   | theta                                                                 | rad    |
    | 3   | theta'                                                                | rad/s  |
    | 4   | alpha / gamma1 (|.| > 1 violates (6.24))                              |        |
    | 5   | alpha' / gamma2                                                       |        |
    | 6,7 | v1, v2 / action scale (see below)                                     |        |
    | 8   | (t_f - t) / t_f                                                       |        |

    v is the filter state (6.23) in delta mode, the held v in v mode, and 0 in torque mode.

    ## Rewards
    Per step ``(dt/t_f) max(0, 1 - |x - x_f|/x_f)``, times 0.1 while a path constraint (6.24) is
    violated; at t = t_f a bonus ``10 [eta in A_f] + 5 exp(-(|x - x_f|/0.5)^2)``.  All >= 0.
    ``info["cost"]`` is the size of the (6.24) violation this step (safe-RL convention) and
    ``info["violations"]`` the number of violating steps so far.

    ## Starting state
    Section 6.7: x = 0, theta = 1.45 rad, at rest, v = 0, with seeded noise N(0, 0.01) on theta
    and N(0, 0.002) on alpha (``start_std``, rad); ``options={"initial_state": "thesis"}``
    gives it exactly.  The goal is the CraneTask's ``x_f`` (20 m) or, with
    ``x_f_range=(low, high)``, drawn from U(low, high) at each reset (``env.unwrapped.x_f``;
    the reward and terminal set use the episode's goal, the observation keeps the task's
    scale).

    ## Episode end
    Terminated when theta leaves the physical range [theta_s, theta_o] of (6.19)
    (``"out_of_range"``), on a singular layer (``"singular"``), a failed integration
    (``"integration_failure"``) or a rate that needs more than
    :data:`~nonholo_envs.sim.MAX_SUBSTEPS` substeps in one step (``"substep_limit"``); truncated
    at t = t_f
    (default 10 s; the dissertation does not state it).  ``info["is_success"]`` at t_f: the
    state is in A_f of (6.29) and no step violated (6.24).

    ## Arguments
    ``gym.make("nonholo/CraneTransport-v0", action_mode="v", params=None, nominal_params=None,
    model="exact", nominal_model=None, limits=CraneLimits(), task=CraneTask(), t_f=10.0,
    dt=0.05, beta=(0.1, 0.1), randomize=None, action_scale=None, x_f_range=None,
    start_std=(0.01, 0.002), render_mode=None)``.

    ``nonholo/CraneTransport-v1`` defaults to ``x_f_range=(10, 20)``,
    ``start_std=(0.03, 0.015)`` and ``randomize={"M": 0.2}`` (the load 800-1,200 kg; the
    controllers keep the nominal 1,000 kg).

    ## Version History
    * v1: a task distribution (v0 barely varies: an open-loop plan memorised passes):
      the goal ``x_f`` from U(10, 20) m, the start's swing ``start_std=(0.03, 0.015)`` rad
      and the load ``M`` within +-20% (``randomize={"M": 0.2}``), each episode.  The
      feasible planner of section 6.6 solves every goal and start of these ranges (20 of 20
      episodes, seeds 7000-7019; goals beyond 21 m or swings of (0.05, 0.035) rad it did not
      solve within 10 s); with the load spread its plan tracked by ``plan-lqr`` (nominal
      load) ended in A_f in 9 of 20 (with the plan-tracking weights of then; since
      theta and theta' are tracked tightly, ``baselines.crane.PlanTrackingWeights``,
      and each plan solved afresh, in 48 of 50 tuning episodes and all 50 of the
      benchmark's held-out ones).  Same plant,
      actions, observation (x - x_f still over the CraneTask's 20 m) and reward.
    * v0: initial release.

    Not a new version (v0 and v1 alike, December 24, 2026): the RK4 substep of
    :data:`~nonholo_envs.sim.CRANE_SUBSTEP` went from 2 to 5 ms (10 substeps a 50 ms step,
    not 25).  An episode moves by less than 4e-8 (mixed norm; uniform random actions in
    every mode), inside the 1e-4 integration contract; the dynamics, task and spaces are
    unchanged.
    """

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 20}
    ACTION_MODES = ACTION_MODES
    DEFAULT_ACTION_SCALE = DEFAULT_ACTION_SCALE
    notice_label = "crane environment"

    def __init__(
        self,
        action_mode: str = "v",
        params: CraneParams | None = None,
        nominal_params: CraneParams | None = None,
        model: str = "exact",
        nominal_model: str | None = None,
        limits: CraneLimits | None = CraneLimits(),
        task: CraneTask = CraneTask(),
        t_f: float = 10.0,
        dt: float = 0.05,
        beta: tuple[float, float] = (0.1, 0.1),
        randomize: dict[str, float] | None = None,
        action_scale: tuple[float, float] | None = None,
        x_f_range: tuple[float, float] | None = None,
        start_std: tuple[float, float] = NEAR_THESIS_STD,
        render_mode: str | None = None,
        **unknown,
    ) -> None:
        reject_unknown_kwargs(type(self), unknown)
        self.action_mode = check_choice("action_mode", action_mode, ACTION_MODES)
        self._mode = _MODE_CODE[action_mode]
        for name, val in (("params", params), ("nominal_params", nominal_params)):
            if val is not None and not isinstance(val, CraneParams):
                raise ValueError(f"{name} must be a CraneParams, got {type(val).__name__}")
        model_code(model)
        self.model = model
        self.base_params = params or CraneParams()
        self.plant = Crane(self.base_params, model=model)
        self.nominal = Crane(nominal_params or self.base_params, model=nominal_model or model)
        if limits is not None and not isinstance(limits, CraneLimits):
            raise ValueError("limits must be a CraneLimits or None (unbounded)")
        self.limits = limits
        self._u_max = np.array(limits.torque if limits else (np.inf, np.inf), dtype=np.float64)
        if not isinstance(task, CraneTask):
            raise ValueError("task must be a CraneTask")
        self.task = task
        self.x_f_range = None if x_f_range is None else tuple(check_vector(
            "x_f_range (None or the (low, high) m of the goal x_f drawn per episode)",
            x_f_range, 2).tolist())
        if self.x_f_range is not None and self.x_f_range[0] > self.x_f_range[1]:
            raise ValueError(f"x_f_range must be (low, high) with low <= high, got {x_f_range!r}")
        self.start_std = tuple(check_vector(
            "start_std (the standard deviations of theta and alpha at a near_thesis start, rad)",
            start_std, 2, strict=False).tolist())
        self.x_f = task.x_f  # the episode's goal (drawn at each reset with x_f_range)
        self.t_f = check_positive("t_f", t_f)
        self.dt = check_positive("dt", dt)
        self.beta = check_vector("beta (the filter time constants of (6.23), s)", beta, 2)
        self.randomize = check_randomize(randomize, CraneParams, self.base_params)
        scale = DEFAULT_ACTION_SCALE[action_mode] if action_scale is None else action_scale
        self.action_scale = check_vector("action_scale", scale, 2)
        if render_mode is not None:
            check_choice("render_mode", render_mode, tuple(self.metadata["render_modes"]))
        self.render_mode = render_mode
        self.observation_space = spaces.Box(-OBS_BOUND, OBS_BOUND, shape=(9,), dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        self._y = np.zeros(8)
        self._t = 0.0
        self._torque = np.zeros(2)
        self._v_held = np.zeros(2)
        self._violations = 0
        self._terms = np.zeros(len(crane_task.TERMS))
        self._fig = None
        self._trace: list[tuple[float, float, float]] = []
        self._needs_reset: str | None = NEVER_RESET

    def physical_state(self) -> dict[str, Any]:
        """Physical state: q = (x, theta, alpha), qd, v of (6.23) (delta mode), t."""
        y = self._y
        return {"q": y[0:3].copy(), "qd": y[3:6].copy(), "v": y[6:8].copy(), "t": self._t}

    def _reset(self, *, seed: int | None = None, options: dict | None = None):
        options = check_options(options, ("initial_state",))
        gym.Env.reset(self, seed=seed)  # seeds np_random (FirstUseNotice.reset wraps this)
        params = randomized_params(self.base_params, self.randomize, self.np_random)
        if params is not self.plant.params:  # a new (randomised) plant; else keep the one
            self.plant = Crane(params, model=self.model)
        spec = options.get("initial_state", "near_thesis")
        y = np.zeros(8)
        y[1] = THESIS_THETA
        if isinstance(spec, str):
            if spec == "near_thesis":
                y[1], y[2] = near_thesis_start(self.np_random.standard_normal(2),
                                               self.start_std)
            elif spec != "thesis":
                raise ValueError(f"unknown initial_state {spec!r}; allowed: 'near_thesis', "
                                 "'thesis' or an array of 6 or 8 physical states")
        else:
            arr = np.asarray(spec, dtype=np.float64)
            if arr.shape not in ((6,), (8,)) or not np.all(np.isfinite(arr)):
                raise ValueError("initial_state array must be finite with shape (6,) or (8,)")
            y[: arr.shape[0]] = arr
        self._y = check_substeps(y, self.dt, CRANE_SUBSTEP, crane_omega_max)
        self.x_f = (self.task.x_f if self.x_f_range is None
                    else uniform(self.np_random, *self.x_f_range))
        self._needs_reset = None
        self._t = 0.0
        self._torque = np.zeros(2)
        self._v_held = np.zeros(2)
        self._violations = 0
        self._trace = [(0.0, y[0], y[2])]
        # plain tuples: numba types them faster than NamedTuples (see disk_env_step)
        self._args = tuple(self.task_args())
        self._stepping = tuple(tuple(bundle) for bundle in (
            stepping.plant_pair(self.plant, self.nominal), self.actuation,
            stepping.control_interval(self.dt, CRANE_SUBSTEP)))
        self._theta_range = np.array([params.theta_s, params.theta_o])
        obs = np.empty(9, dtype=np.float32)
        crane_task.observe(self._y, self._v_held, self._t, self.x_f, self._args, obs)
        if self.render_mode == "human":
            self.render()
        return obs, {"time": 0.0, "torque": self._torque.copy(),
                                     "params": params}

    def _step(self, action):
        if self._needs_reset:
            raise_reset_needed(self._needs_reset)
        a = check_action(action, 2)
        phys = a * self.action_scale
        y, status, torque, n_sub = crane_step_one(self._y, phys, *self._stepping)
        if status == stepping.OK:
            self._y, self._torque = y, torque
            self._t += self.dt
            if self._mode == stepping.CRANE_V:
                self._v_held = phys
        self._trace.append((self._t, self._y[0], self._y[2]))
        obs = np.empty(9, dtype=np.float32)
        reward, code, truncated, in_af, success, self._violations = crane_task.outcome(
            self._y, status, self._t, self._v_held, self.x_f, self._theta_range,
            self._violations,
            self._args, obs, self._terms)
        terminated = code != crane_task.NONE
        self._needs_reset = EPISODE_ENDED if terminated or truncated else None
        cost, closeness, bonus = self._terms.tolist()
        info = {"time": self._t, "torque": self._torque.copy(), "substeps": int(n_sub),
                "cost": cost, "violations": self._violations,
                "reward_closeness": closeness, "reward_terminal": bonus,
                "in_terminal_set": bool(in_af), "is_success": bool(success)}
        if terminated:
            info["termination"] = crane_task.TERMINATIONS[code]
        if self.render_mode == "human":
            self.render()
        return obs, float(reward), terminated, bool(truncated), info

    @property
    def actuation(self) -> stepping.CraneActuation:
        """The action mode and actuator limits as the compiled control interval takes them."""
        return stepping.CraneActuation(self._mode, self._u_max, self.beta)

    def episode_state(self) -> dict[str, Any]:
        """What an episode carries from step to step: the augmented state ``y`` (8), the time
        ``t``, the last wheel ``torque``, the held ``v`` (v mode) and the count of
        ``violations`` of (6.24) and the episode's goal ``x_f`` (what the batched env copies
        from this env after its reset)."""
        return {"y": self._y, "t": self._t, "torque": self._torque, "v_held": self._v_held,
                "violations": self._violations, "x_f": self.x_f}

    def task_args(self) -> crane_task.CraneArgs:
        """The task's parameters as :func:`nonholo_envs.tasks.crane.outcome` takes them (read
        at each reset)."""
        c = self.task
        return crane_task.CraneArgs(
            c.x_f, c.theta_min, c.theta_max, c.gamma1, c.gamma2, c.eps1, c.eps2, c.eps4,
            self.t_f, self.dt, self._mode == stepping.CRANE_DELTA, float(self.action_scale[0]),
            float(self.action_scale[1]))

    @property
    def task_spec(self) -> TaskSpec:
        """The public description of the task (observation entries, action, limits, dt)."""
        names = {"torque": ("u1 (wheel torque)", "u2 (wheel torque)"),
                 "v": ("v1 = d2x/dt2", "v2 = d2theta/dt2"),
                 "delta": ("delta1 (filter input of v1)", "delta2 (filter input of v2)")}
        c = self.task
        return TaskSpec(self.spec.id if self.spec else type(self).__name__,
                        spec.crane_observation(c.x_f, c.gamma1, c.gamma2, self.action_scale,
                                               self.t_f),
                        names[self.action_mode], self.action_mode, self.action_scale.copy(),
                        self.dt, self.limits, {"task": c, "t_f": self.t_f, "beta": self.beta,
                                               "nominal_params": self.nominal.params,
                                               "x_f_range": self.x_f_range,
                                               "start_std": self.start_std})

    def _draw(self, side, trace) -> None:
        """Side view of the crane and the x, alpha traces."""
        p = self.plant.params
        x, th, al = self._y[0], self._y[1], self._y[2]
        s2, c2 = math.sin(th / 2), math.cos(th / 2)
        top = np.array([x, p.l * c2])
        for sgn in (-1, 1):
            wheel = np.array([x + sgn * p.l * s2, 0.0])
            side.plot([wheel[0], top[0]], [wheel[1], top[1]], "k-", lw=3)
            side.add_patch(self._fig.plt.Circle(wheel, p.a, fill=False, color="b"))
        load = top + p.L * np.array([math.sin(al), -math.cos(al)])
        side.plot([top[0], load[0]], [top[1], load[1]], "g-")
        side.plot(*load, "rs", ms=10)
        side.axhline(-p.a, color="gray")
        side.axvline(self.x_f, color="r", ls="--")
        side.set(xlim=(x - 6, x + 6), ylim=(-1, 5), aspect="equal",
                 title=f"crane, t = {self._t:.2f} s")
        tr = np.array(self._trace)
        trace.plot(tr[:, 0], tr[:, 1], label="x [m]")
        trace.plot(tr[:, 0], np.degrees(tr[:, 2]), label="alpha [deg]")
        trace.set(xlim=(0, self.t_f), xlabel="t [s]")
        trace.legend(fontsize=7)
