"""Chapter 4's point-to-point controller: the open-loop Gramian law (4.10)-(4.17), and the
closed-loop variant the dissertation suggests in section 4.6 (track the planned path with the
chapter 3 feedback).

The plan is the contact-point path driven by nu^c of (4.16)-(4.17); since nu^c is quadratic in
t, the planned x_c(t), y_c(t) are quintics, which :func:`gramian_plan` returns as polynomial
coefficients so the same compiled closed loop as chapter 3 can follow them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from baselines._env_access import one_blas_thread, predict_batch
from baselines.tracking import (
    TrackingGains,
    _simulate,
    disk_task_spec,
    in_world_frame,
    mode_action,
    rotor_rate_scale,
    thesis_initial_state,
    tracking_law,
)
from nonholo_envs import inverse_dynamics as layers
from nonholo_envs.plants import DiskParams, DiskRodRotors
from nonholo_envs.tasks.plan import contact_q, gramian_plan, polynomial_reference
from nonholo_envs.tasks.spec import check_observation_frame, point_to_point_observation


def nu_c(plan: np.ndarray, t: float) -> np.ndarray:
    """nu^c(t) of (4.10): the jerk of the plan."""
    out = np.empty((4, 2))
    polynomial_reference(t, plan, out)
    return out[3]


@dataclass(frozen=True)
class PointToPointRun:
    """Result of :func:`simulate_point_to_point` (columns as in ``TrackingRun``)."""

    t: np.ndarray
    states: np.ndarray
    torques: np.ndarray
    plan: np.ndarray
    ok: bool

    def planned(self) -> np.ndarray:
        """Planned (position, velocity, acceleration, jerk) at the sample times, (K, 4, 2)."""
        out = np.empty((len(self.t), 4, 2))
        for i, t in enumerate(self.t):
            polynomial_reference(t, self.plan, out[i])
        return out


def simulate_point_to_point(
    plant: DiskRodRotors,
    target=(10.0, 10.0),
    final_velocity=(0.0, 1.6),
    final_acceleration=(0.0, 0.0),
    t_f: float = 10.0,
    closed_loop: bool = False,
    controller_params: DiskParams | None = None,
    gains: TrackingGains | None = None,
    y0: np.ndarray | None = None,
    dt_out: float = 0.002,
    h_max: float = 1e-3,
    angle_step: float = 0.2,
) -> PointToPointRun:
    """Chapter 4's closed loop from the section 4.5 start (default), controller continuous.

    Open loop (default): nu = nu^c(t) of (4.10), u1 by (4.3).  ``closed_loop=True``: the
    chapter 3 law tracks the planned path (section 4.6).
    """
    nominal = DiskRodRotors(controller_params or plant.params, model=plant.model)
    y = thesis_initial_state() if y0 is None else np.asarray(y0, dtype=np.float64).copy()
    q1 = contact_q(y, nominal.params.a)
    q2 = np.array([target, final_velocity, final_acceleration], dtype=np.float64)
    plan = gramian_plan(q1, q2, t_f)
    g = (gains or TrackingGains()).as_array()
    if not closed_loop:
        g[2:] = 0.0  # no position feedback: nu = the plan's jerk = nu^c(t)
    states, torques, ok = _simulate(
        y, plant.kernel_params, plant.kernel_model, nominal.kernel_params, nominal.kernel_model,
        nominal.params.a, g, 1, 0.0, 0.0, plan, t_f, dt_out, h_max, angle_step,
    )
    return PointToPointRun(np.arange(states.shape[0]) * dt_out, states, torques, plan, bool(ok))


def point_to_point_settings(env, who: str) -> dict:
    """The settings a point-to-point policy reads once from a ``nonholo/DiskPointToPoint``
    env's :class:`~nonholo_envs.tasks.TaskSpec` (through wrappers, or the first env of a
    vector env); ValueError naming ``who``.

    A drawn target (``target_range``) needs nothing more: the policies plan in the frame of
    the spec's target, from the contact point observed relative to the episode's (the plant
    and the plan are the same under a shift); a drawn horizon (``t_f_range``) is read from the
    observation at each episode start (:class:`Horizon`)."""
    spec = disk_task_spec(env, "DiskPointToPoint", who)
    return {"dt": spec.dt, "action_scale": spec.action_scale, "action_mode": spec.action_mode,
            "omega_scale": rotor_rate_scale(spec), "limits": spec.limits,
            **{name: spec[name] for name in ("target", "final_velocity", "final_acceleration",
                                             "t_f", "t_f_range", "observation_frame")}}


class Horizon:
    """The time of a DiskPointToPoint episode from its observation's last entry,
    ``(t_f - t) / scale``: ``scale`` is ``t_f`` or, with ``t_f_range``, its top, and the
    episode's t_f is the entry at the start times the scale."""

    def __init__(self, t_f: float, t_f_range: tuple[float, float] | None = None) -> None:
        self.t_f, self.t_f_range = float(t_f), t_f_range
        self.scale = self.t_f if t_f_range is None else float(t_f_range[1])

    def at_start(self, entry: float) -> float:
        """The episode's t_f from the entry of its first observation (t = 0)."""
        return self.t_f if self.t_f_range is None else float(entry) * self.scale

    def elapsed(self, entry: float, t_f: float) -> float:
        """t from the entry, in an episode of horizon ``t_f``."""
        if self.t_f_range is None:
            return self.t_f * (1.0 - entry)
        return t_f - float(entry) * self.scale


#: the observation sizes of DiskPointToPoint: unguided, and with ``guide="gramian"``
_SIZES = tuple(len(point_to_point_observation(1.0, 1.0, guided)) for guided in (False, True))
#: the unguided observation's entries (the planar ones keep their scale 1 at any scales)
_UNGUIDED = point_to_point_observation(1.0, 1.0)


def point_to_point_batch(observation, state, episode_start, observation_frame: str = "world"):
    """(observations (N, 20) in the ground frame, single?, episode starts (N,)) of an
    SB3-style ``predict`` call on an env's observations in ``observation_frame``; every env
    starts when there is no recurrent ``state`` yet.  A guided env's observations (32:
    ``guide="gramian"``) are taken too; the policies read their first 20 entries."""
    obs, single, starts = predict_batch(observation, state, episode_start, _SIZES,
                                        "DiskPointToPoint-v0")
    obs = in_world_frame(obs[:, :_SIZES[0]], _UNGUIDED, observation_frame)
    return obs, single, starts


class PointToPointController:
    """Chapter 4's controller as a reference policy for ``nonholo/DiskPointToPoint-v0`` in the
    ``nu``, ``u`` and ``torque`` modes.

    At the start of an episode it plans from the observed contact point (the env's target minus
    the observed offset; velocity from (2.73), acceleration with u3 = 0) to the env's target,
    final velocity and acceleration in t_f, then applies nu^c(t) (open loop) or, with
    ``closed_loop=True``, the chapter 3 feedback around the plan.  Time is read from the
    observation's last entry (:class:`Horizon`).  Recurrent state per env: the controller's
    own contact-point estimate (2), its last velocity (2), the plan coefficients (12), in the
    ``u`` and ``torque`` modes its own u3 of (3.8), and the episode's t_f.
    ``observation_frame`` is the env's ("world" or "heading"; :meth:`for_env` reads it).
    """

    def __init__(self, dt: float, action_scale, target, final_velocity, final_acceleration,
                 t_f: float, closed_loop: bool = False,
                 nominal_params: DiskParams | None = None,
                 gains: TrackingGains | None = None, action_mode: str = "nu",
                 omega_scale: float = 400.0,
                 t_f_range: tuple[float, float] | None = None,
                 observation_frame: str = "world") -> None:
        if action_mode not in ("nu", "u", "torque"):
            raise ValueError(f"PointToPointController supports 'nu', 'u', 'torque'; got "
                             f"{action_mode!r}")
        self.action_mode, self.omega_scale = action_mode, float(omega_scale)
        self.observation_frame = check_observation_frame(observation_frame)
        self.dt, self.t_f = float(dt), float(t_f)
        self.horizon = Horizon(t_f, t_f_range)
        self.layout = point_to_point_observation(self.omega_scale, self.horizon.scale)
        self.action_scale = np.asarray(action_scale, dtype=np.float64)
        self.q2 = np.array([target, final_velocity, final_acceleration], dtype=np.float64)
        self.closed_loop = closed_loop
        self.nominal = DiskRodRotors(nominal_params or DiskParams())
        self._g = (gains or TrackingGains()).as_array()
        if not closed_loop:
            self._g[2:] = 0.0

    @classmethod
    def for_env(cls, env, **kwargs) -> PointToPointController:
        """Build it for ``gym.make("nonholo/DiskPointToPoint-v0")`` (through any wrappers) or
        an SB3 vector env of them."""
        spec = point_to_point_settings(env, "PointToPointController")
        return cls(spec["dt"], spec["action_scale"], spec["target"], spec["final_velocity"],
                   spec["final_acceleration"], spec["t_f"], action_mode=spec["action_mode"],
                   omega_scale=spec["omega_scale"], t_f_range=spec["t_f_range"],
                   observation_frame=spec["observation_frame"], **kwargs)

    @one_blas_thread
    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        """SB3-style: actions for one observation (20,) or a batch (N, 20)."""
        obs, single, starts = point_to_point_batch(observation, state, episode_start,
                                                   self.observation_frame)
        n = obs.shape[0]
        st = np.zeros((n, 18)) if state is None else np.array(state, dtype=np.float64)
        a_c = self.nominal.params.a
        actions = np.empty((n, 3))
        ref = np.empty((4, 2))
        lay = self.layout
        i_lean, i_thd, i_sp, i_cp, i_phd, i_psid, i_u3, i_left = (lay.index(name) for name in (
            "theta - pi/2", "theta_dot", "sin(phi)", "cos(phi)", "phi_dot", "psi1_dot", "u3",
            "t_f - t"))
        to_target = lay.span("P2_x - x_c", "P2_y - y_c")
        for i in range(n):
            o = obs[i]
            x = o * lay.scales  # the physical values
            sp, cp, ph_d, psi_d = x[i_sp], x[i_cp], x[i_phd], x[i_psid]
            u3 = x[i_u3] if self.action_mode == "nu" else st[i, 16]
            v_hat = np.array(layers.contact_velocity_terms(a_c, sp, cp, psi_d))  # (2.73)
            if starts[i]:
                st[i, 17] = self.horizon.at_start(o[i_left])
                pos = self.q2[0] - x[to_target]
                acc = a_c * psi_d * ph_d * np.array([cp, sp])  # u3 = 0 at reset
                plan = gramian_plan(np.array([pos, v_hat, acc]), self.q2, st[i, 17])
                st[i, 0:2], st[i, 2:4], st[i, 4:16], st[i, 16] = pos, v_hat, plan.ravel(), 0.0
                u3 = 0.0
            else:
                st[i, 0:2] += 0.5 * self.dt * (st[i, 2:4] + v_hat)
                st[i, 2:4] = v_hat
            t_f = st[i, 17]
            t = self.horizon.elapsed(o[i_left], t_f)
            polynomial_reference(min(t, t_f), st[i, 4:16].reshape(6, 2), ref)
            u1, nu1, nu2 = tracking_law(x[i_lean] + 0.5 * math.pi, x[i_thd],
                                        math.atan2(sp, cp), ph_d, psi_d, u3, st[i, 0],
                                        st[i, 1], ref, a_c, self._g)
            phys, st[i, 16] = mode_action(self.action_mode, u1, nu1, nu2, o, u3, self.dt,
                                          self.nominal, lay)
            actions[i] = np.clip(phys / self.action_scale, -1.0, 1.0)
        actions = actions.astype(np.float32)
        return (actions[0] if single else actions), st

