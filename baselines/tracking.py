"""Chapter 3's tracking controller, (3.3) and (3.10)-(3.11) through (3.8) and (3.1).

Two faces share one compiled law, :func:`tracking_law`:

* :func:`simulate_tracking` - the dissertation's continuous closed loop (controller evaluated
  at every RK4 stage, reference (3.12) at the stage time), used by ``nonholo reproduce``;
* :class:`TrackingController` - a reference policy with an SB3-style ``predict`` for
  ``nonholo/DiskTrack-v0`` in ``nu`` mode, reading only the observation.

The controller's contact point is its *own* estimate, integrated from (2.73) with its own
radius a' (this is why a disk-radius error shrinks or grows the tracked circle by a/a',
chapter 5), and its d^2x_c/dt^2 uses u3 in place of the measured psi1''.
"""

# ruff: noqa: N803, N806
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from baselines._env_access import env_attribute_getter, one_blas_thread, predict_batch
from nonholo_envs import inverse_dynamics as layers
from nonholo_envs.codes import FAILED, OK
from nonholo_envs.plants import DiskParams, DiskRodRotors, model_code, section_3_3_state
from nonholo_envs.plants import _kernels as kernels
from nonholo_envs.sim import disk_omega_max, rk4_substeps, substep_count
from nonholo_envs.tasks.plan import polynomial_reference
from nonholo_envs.tasks.spec import (
    ObservationLayout,
    TaskSpec,
    check_observation_frame,
    track_observation,
)


@dataclass(frozen=True)
class TrackingGains:
    """k1, k2 of (3.3) (s^2 + k1 s + k2 Hurwitz) and gamma of (3.10)-(3.11)."""

    k1: float = 10.0
    k2: float = 24.0
    gamma: tuple[float, float, float] = (15.0, 75.0, 125.0)

    def __post_init__(self) -> None:
        g1, g2, g3 = self.gamma
        if not (self.k1 > 0 and self.k2 > 0):
            raise ValueError("k1, k2 must be > 0 so that s^2 + k1 s + k2 is Hurwitz")
        if not (g1 > 0 and g3 > 0 and g1 * g2 > g3):
            raise ValueError("gamma must make s^3 + g1 s^2 + g2 s + g3 Hurwitz "
                             "(g1, g3 > 0 and g1 g2 > g3)")

    def as_array(self) -> np.ndarray:
        return np.array([self.k1, self.k2, *self.gamma], dtype=np.float64)


@njit(cache=True, inline="always")
def tracking_law(theta, theta_d, phi, phi_d, psi1_d, u3, est_x, est_y, ref, a_c, gains):
    """(u1, nu1, nu2) of (3.3), (3.10), (3.11).

    ``est_x, est_y``: the controller's contact-point estimate; ``ref`` (4, 2): reference
    position, velocity, acceleration, jerk; ``a_c``: the controller's radius a'.
    """
    sp = math.sin(phi)
    cp = math.cos(phi)
    vx = a_c * psi1_d * sp
    vy = -a_c * psi1_d * cp
    ax = a_c * (u3 * sp + psi1_d * phi_d * cp)
    ay = a_c * (-u3 * cp + psi1_d * phi_d * sp)
    k1, k2, g1, g2, g3 = gains[0], gains[1], gains[2], gains[3], gains[4]
    u1 = -k1 * theta_d - k2 * (theta - 0.5 * math.pi)
    nu1 = ref[3, 0] - g1 * (ax - ref[2, 0]) - g2 * (vx - ref[1, 0]) - g3 * (est_x - ref[0, 0])
    nu2 = ref[3, 1] - g1 * (ay - ref[2, 1]) - g2 * (vy - ref[1, 1]) - g3 * (est_y - ref[0, 1])
    return u1, nu1, nu2


@njit(cache=True, inline="always")
def circle_reference(t, R, w, out):
    """(3.12): x = R cos(w t), y = R sin(w t), with derivatives up to the jerk."""
    c = math.cos(w * t)
    s = math.sin(w * t)
    out[0, 0] = R * c
    out[0, 1] = R * s
    out[1, 0] = -R * w * s
    out[1, 1] = R * w * c
    out[2, 0] = -R * w * w * c
    out[2, 1] = -R * w * w * s
    out[3, 0] = R * w * w * w * s
    out[3, 1] = -R * w * w * w * c


@njit(cache=True, inline="always")
def _reference(t, kind, R, w, coeffs, out):
    if kind == 0:
        circle_reference(t, R, w, out)
    else:
        polynomial_reference(t, coeffs, out)


@njit(cache=True, inline="always")
def _closed_loop_rhs(t, y, pp, mp, pn, mn, a_c, gains, rk, R, w, cf, dy, tau, ws):
    """Plant (12) + u3 + controller's contact estimate (2): d/dt under chapter 3's law.

    Reference: circle (rk = 0, radius R, rate w) or polynomial coefficients cf (rk = 1).
    """
    M, h, Om, F, qdd, uvec, ref = ws
    _reference(t, rk, R, w, cf, ref)
    u1, nu1, nu2 = tracking_law(y[0], y[5], y[1], y[6], y[7], y[12], y[13], y[14], ref, a_c,
                                gains)
    if abs(y[7]) < 1e-9:
        return False
    du3, u2 = layers.auxiliary_nu(a_c, y[1], y[6], y[7], y[12], nu1, nu2)
    uvec[0] = u1
    uvec[1] = u2
    uvec[2] = y[12]
    if not layers.inverse_dynamics_u(mn, y[0:5], y[5:10], uvec, pn, tau, M, h, Om, F):
        return False
    if not kernels.disk_rhs(y[0:12], tau, pp, mp, dy[0:12], M, h, qdd):
        return False
    dy[12] = du3
    dy[13], dy[14] = layers.contact_velocity(a_c, y[1], y[7])  # (2.73) with its own radius
    return True


@njit(cache=True, inline="always")
def _closed_loop_stage(t, y, args, dy, ws, substep, stage):
    """:func:`_closed_loop_rhs` as :func:`~nonholo_envs.sim.rk4_substeps` calls it; the torque
    of the interval's first evaluation (at the sample time) is kept."""
    pp, mp, pn, mn, a_c, gains, rk, R, w, cf = args
    loop_ws, tau, first = ws
    ok = _closed_loop_rhs(t, y, pp, mp, pn, mn, a_c, gains, rk, R, w, cf, dy, tau, loop_ws)
    if substep == 0 and stage == 0:
        for j in range(3):
            first[j] = tau[j]
    return OK if ok else FAILED


@njit(cache=True)
def _simulate(y0, pp, mp, pn, mn, a_c, gains, rk, R, w, cf, t_end, dt_out, h_max, angle_step):
    n_out = int(round(t_end / dt_out))
    out = np.empty((n_out + 1, 15))
    torques = np.zeros((n_out + 1, 3))
    out[0] = y0
    loop_ws = (np.empty((5, 5)), np.empty(5), np.empty((3, 3)), np.empty(3), np.empty(5),
               np.empty(3), np.empty((4, 2)))
    tau = np.empty(3)
    ws = (loop_ws, tau, np.empty(3))
    k1, k2, k3, k4, yt = (np.empty(15), np.empty(15), np.empty(15), np.empty(15),
                          np.empty(15))
    args = (pp, mp, pn, mn, a_c, gains, rk, R, w, cf)
    y = y0.copy()
    t = 0.0
    for i in range(n_out):
        n = substep_count(dt_out, disk_omega_max(y), h_max, angle_step)
        hs = dt_out / n
        status = rk4_substeps(_closed_loop_stage, t, y, n, hs, args, ws, k1, k2, k3, k4, yt,
                              False, 15)
        for j in range(3):  # the torque at the sample time
            torques[i, j] = ws[2][j]
        if status != OK:
            return out[: i + 1], torques[: i + 1], False
        for _ in range(n):
            t += hs
        out[i + 1] = y
    ok = _closed_loop_rhs(t, y, pp, mp, pn, mn, a_c, gains, rk, R, w, cf, k1, tau, loop_ws)
    for j in range(3):
        torques[n_out, j] = tau[j]
    return out, torques, ok


@dataclass(frozen=True)
class TrackingRun:
    """Result of :func:`simulate_tracking`, sampled every ``dt_out``.

    ``states`` columns: q (5), qd (5), x_c, y_c, u3, controller estimate (x_c', y_c').
    ``torques``: (Gamma_psi1, Gamma_alpha1, Gamma_alpha2) at the sample times.
    """

    t: np.ndarray
    states: np.ndarray
    torques: np.ndarray
    ok: bool

    @property
    def tracking_error(self) -> np.ndarray:
        """|r_c - r_dr| of the true contact point, (3.12) circle."""
        return self._err(self.states[:, 10:12])

    @property
    def estimate_error(self) -> np.ndarray:
        """|r_c' - r_dr| of the controller's own estimate."""
        return self._err(self.states[:, 13:15])

    def _err(self, xy):
        ref = np.stack([self.radius * np.cos(self.omega * self.t),
                        self.radius * np.sin(self.omega * self.t)], axis=1)
        return np.hypot(*(xy - ref).T)

    radius: float = 8.0
    omega: float = math.pi / 5


def thesis_initial_state() -> np.ndarray:
    """Section 3.3: theta = 60 deg, phi = pi/2, psi1' = 4 rad/s, at the origin, u3 = 0."""
    return np.concatenate([section_3_3_state(), np.zeros(3)])


def simulate_tracking(
    plant: DiskRodRotors,
    controller_params: DiskParams | None = None,
    controller_model: str | None = None,
    gains: TrackingGains | None = None,
    t_end: float = 10.0,
    dt_out: float = 0.002,
    radius: float = 8.0,
    omega: float = math.pi / 5,
    y0: np.ndarray | None = None,
    h_max: float = 1e-3,
    angle_step: float = 0.02,
) -> TrackingRun:
    """Chapter 3's closed loop on the circle (3.12), unbounded actuators, continuous control.

    The controller (with ``controller_params``, default the plant's: chapter 5 passes the
    Table 5.1 controller values) is evaluated at every RK4 stage; the step follows the
    rotor-rate substep rule of :mod:`nonholo_envs.sim` with ``h_max`` and ``angle_step``.
    """
    nominal = DiskRodRotors(controller_params or plant.params,
                            model=controller_model or plant.model)
    model_code(nominal.model)
    y = thesis_initial_state() if y0 is None else np.asarray(y0, dtype=np.float64).copy()
    if y.shape != (15,):
        raise ValueError("y0 must have 15 entries: q, qd, x_c, y_c, u3, estimate (2)")
    states, torques, ok = _simulate(
        y, plant.kernel_params, plant.kernel_model, nominal.kernel_params, nominal.kernel_model,
        nominal.params.a, (gains or TrackingGains()).as_array(), 0, radius, omega,
        np.zeros((6, 2)), t_end, dt_out, h_max, angle_step,
    )
    t = np.arange(states.shape[0]) * dt_out
    return TrackingRun(t, states, torques, bool(ok), radius, omega)


def mode_action(mode: str, u1: float, nu1: float, nu2: float, o: np.ndarray, u3: float,
                dt: float, nominal: DiskRodRotors, layout: ObservationLayout):
    """The physical action of a disk env's mode for the chapter 3/4 auxiliary inputs.

    ``nu``: (u1, nu1, nu2) as is.  ``u``: (u1, u2, u3) with (du3/dt, u2) of (3.8) and the
    controller's own u3 advanced by one interval.  ``torque``: (3.1) applied to that u at the
    state read from the observation ``o`` (a disk env's, with its ``layout``), with the
    controller's parameters.  Returns (action, u3 for the next interval).
    """
    if mode == "nu":
        return np.array([u1, nu1, nu2]), u3
    q, qd = observed_disk_state(o, layout)
    phi, ph_d, psi_d = q[1], qd[1], qd[2]
    du3, u2 = layers.disk_nu_layer(nominal.params.a, phi, ph_d, psi_d, u3, [nu1, nu2])
    uvec = np.array([u1, u2, u3])
    if mode == "u":
        return uvec, u3 + dt * du3
    return layers.disk_torques_from_u(nominal, q, qd, uvec), u3 + dt * du3


def observed_disk_state(o: np.ndarray, layout: ObservationLayout
                        ) -> tuple[np.ndarray, np.ndarray]:
    """q, qd of (2.60) from a disk env's observation ``o`` and its ``layout`` (the env's
    :class:`~nonholo_envs.tasks.TaskSpec` observation: names and scales of the entries).

    psi1 is not observed (nothing depends on it) and is returned as 0.
    """
    i, x = layout.index, np.asarray(o, dtype=np.float64) * layout.scales
    q = np.array([x[i("theta - pi/2")] + 0.5 * math.pi,
                  math.atan2(x[i("sin(phi)")], x[i("cos(phi)")]), 0.0,
                  math.atan2(x[i("sin(alpha1)")], x[i("cos(alpha1)")]),
                  math.atan2(x[i("sin(alpha2)")], x[i("cos(alpha2)")])])
    qd = np.array([x[i("theta_dot")], x[i("phi_dot")], x[i("psi1_dot")], x[i("alpha1_dot")],
                   x[i("alpha2_dot")]])
    return q, qd


def set_disk_policy_settings(policy, dt: float, action_scale, action_mode: str,
                             omega_scale: float, observation_frame: str = "world") -> None:
    """The settings every disk policy keeps (``dt``, ``action_scale``, ``action_mode``,
    ``omega_scale``, ``observation_frame`` and the DiskTrack observation ``layout`` at that
    scale); ValueError unless ``action_mode`` is one of ``policy.modes`` and
    ``observation_frame`` one of the env's."""
    if action_mode not in policy.modes:
        raise ValueError(f"{type(policy).__name__} supports action modes {policy.modes}, "
                         f"got {action_mode!r}")
    policy.dt = float(dt)
    policy.action_scale = np.asarray(action_scale, dtype=np.float64)
    policy.action_mode = action_mode
    policy.omega_scale = float(omega_scale)
    policy.observation_frame = check_observation_frame(observation_frame)
    policy.layout = track_observation(policy.omega_scale)


def in_world_frame(obs: np.ndarray, layout: ObservationLayout, observation_frame: str
                   ) -> np.ndarray:
    """Disk observations ``obs`` in the ground frame the controllers are written in: as
    given, or rotated back (:meth:`~nonholo_envs.tasks.ObservationLayout.to_world`) from an
    env made with ``observation_frame="heading"``."""
    return layout.to_world(obs) if observation_frame == "heading" else obs


def disk_task_spec(env, task: str, controller: str) -> TaskSpec:
    """The :class:`~nonholo_envs.tasks.TaskSpec` of a disk env (``gym.make`` through any
    wrappers, or a vector env of them); ValueError unless it is the task ``task``
    (``"DiskTrack"`` or ``"DiskPointToPoint"``, any version), told by its observation."""
    from nonholo_envs.tasks import spec as task_spec

    layouts = {"DiskTrack": [task_spec.track_observation(1.0)],
               "DiskPointToPoint": [task_spec.point_to_point_observation(1.0, 1.0, guided)
                                    for guided in (False, True)]}  # guide=None, "gramian"
    try:
        spec = env_attribute_getter(env)("task_spec")
    except AttributeError:
        spec = None
    names = layouts[task][0].names
    if not isinstance(spec, TaskSpec) or spec.observation.names not in [
            layout.names for layout in layouts[task]]:
        raise ValueError(f"{controller} needs a nonholo/{task} environment (its observation: "
                         f"{len(names)} entries)")
    return spec


def rotor_rate_scale(spec: TaskSpec) -> float:
    """The rotor rates' observation scale of a disk task (rad/s)."""
    layout = spec.observation
    return layout.entries[layout.index("alpha1_dot")].scale


class TrackingController:
    """Chapter 3's controller as a reference policy for ``nonholo/DiskTrack-v0``.

    It reads only the observation (the table in :class:`nonholo_envs.envs.DiskTrackEnv`) and
    the env's control interval and action scaling, taken once by :meth:`for_env` from
    ``env.unwrapped`` (or ``get_attr`` on a vector env).  Its recurrent ``state`` (one row per
    env) holds its own contact-point estimate error, integrated from (2.73) with its own radius
    a' (``nominal_params.a``), and, in the ``u`` and ``torque`` modes, its u3 of (3.8).

    Parameters
    ----------
    dt, action_scale, action_mode, omega_scale
        The env's control interval, action scale, action mode and rotor-rate observation scale.
    nominal_params : DiskParams, optional
        The controller's own parameters (default :class:`DiskParams()`, the Table 5.1
        "controller values").
    gains : TrackingGains, optional
        k1, k2, gamma; default (10, 24, (15, 75, 125)).
    model : str
        Model used by the controller's own (3.1) in ``torque`` mode.
    observation_frame : str
        The env's ``observation_frame`` ("world" or "heading"; :meth:`for_env` reads it).
    """

    modes = ("nu", "u", "torque")

    def __init__(self, dt: float, action_scale, action_mode: str = "nu",
                 omega_scale: float = 400.0, nominal_params: DiskParams | None = None,
                 gains: TrackingGains | None = None, model: str = "exact",
                 observation_frame: str = "world") -> None:
        set_disk_policy_settings(self, dt, action_scale, action_mode, omega_scale,
                                 observation_frame)
        self.nominal = DiskRodRotors(nominal_params or DiskParams(), model=model)
        self.gains = gains or TrackingGains()
        self._g = self.gains.as_array()

    @classmethod
    def for_env(cls, env, **kwargs) -> TrackingController:
        """Build the controller for an env made with ``gym.make("nonholo/DiskTrack-v0")``
        (through any wrappers) or an SB3 / Gymnasium vector env of them."""
        spec = disk_task_spec(env, "DiskTrack", "TrackingController")
        return cls(spec.dt, spec.action_scale, spec.action_mode, rotor_rate_scale(spec),
                   observation_frame=spec["observation_frame"], **kwargs)

    @one_blas_thread
    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        """SB3-style: actions in [-1, 1] for one observation (25,) or a batch (N, 25)."""
        obs, single, _ = predict_batch(observation, state, episode_start, 25, "DiskTrack-v0")
        obs = in_world_frame(obs, self.layout, self.observation_frame)
        n = obs.shape[0]
        starts = np.ones(n, bool) if episode_start is None and state is None else \
            np.asarray(episode_start if episode_start is not None else np.zeros(n), bool)
        st = np.zeros((n, 5)) if state is None else np.array(state, dtype=np.float64)
        actions = np.empty((n, 3))
        a_c = self.nominal.params.a
        lay = self.layout
        i_lean, i_thd, i_sp, i_cp, i_phd, i_psid, i_u3 = (lay.index(name) for name in (
            "theta - pi/2", "theta_dot", "sin(phi)", "cos(phi)", "phi_dot", "psi1_dot", "u3"))
        error = lay.span("x_c_x error", "x_c_y error")
        ref_v, ref_a, ref_j = (lay.span(f"reference {d}_x", f"reference {d}_y")
                               for d in "vaj")
        for i in range(n):
            o = obs[i]
            x = o * lay.scales  # the physical values
            lean, th_d, sp, cp, ph_d = x[i_lean], x[i_thd], x[i_sp], x[i_cp], x[i_phd]
            psi_d = x[i_psid]
            v_hat = np.array(layers.contact_velocity_terms(a_c, sp, cp, psi_d))  # (2.73)
            ev = v_hat - x[ref_v]
            if starts[i]:  # estimate starts at the true error
                st[i] = (x[error][0], x[error][1], ev[0], ev[1], 0.0)
            else:  # d(estimate error)/dt = v_hat - v_ref, trapezoidal over the interval
                st[i, 0:2] += 0.5 * self.dt * (st[i, 2:4] + ev)
                st[i, 2:4] = ev
            u3 = x[i_u3] if self.action_mode == "nu" else st[i, 4]
            # the law needs estimate - reference only: pass the estimate error against a zero
            # reference position, with the observed reference velocity, acceleration, jerk
            ref = np.array([[0.0, 0.0], x[ref_v], x[ref_a], x[ref_j]])
            u1, nu1, nu2 = tracking_law(lean + 0.5 * math.pi, th_d, math.atan2(sp, cp), ph_d,
                                        psi_d, u3, st[i, 0], st[i, 1], ref, a_c, self._g)
            phys, st[i, 4] = mode_action(self.action_mode, u1, nu1, nu2, o, u3, self.dt,
                                         self.nominal, lay)
            actions[i] = np.clip(phys / self.action_scale, -1.0, 1.0)
        actions = actions.astype(np.float32)
        return (actions[0] if single else actions), st
