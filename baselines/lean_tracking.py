"""Beyond the dissertation: a tracking controller that leans into the turn.

Chapter 3's law holds the disk vertical, theta = pi/2, through a turn.  There the theta row of
h in (2.60) does not vanish, so rotor 1 must supply it without end (23.5 N m on the circle
(3.12)) and winds up without bound.  A rolling disk can instead turn like a coin: at the lean
:meth:`~nonholo_envs.plants.DiskRodRotors.balance_lean` of the reference's curvature and speed
the theta row balances and the steady turn needs no torque at all.

:class:`LeanAwareTrackingController` schedules that steady turn from the reference's curvature
kappa and speed V (read from the DiskTrack-v0 observation) and stabilises it with a discrete
LQR designed on the linearisation of (2.60), (2.73) about it, in the frame moving with the
reference (Bryson's rule: each weight is the inverse square of an acceptable deviation, see
:class:`LeanTrackingWeights`).  The linearisation shows why the lean must be *steered*: rotor 1
moves theta'' by only 0.3 rad/s^2 per N m, while phi'' (from rotor 2 and from the wheel torque
Gamma_psi1) moves the lean through the gyroscopic and centrifugal terms, so the LQR tracks the
scheduled lean mostly through the heading, as a rider does.  The rotor rates are states of the
design, which keeps them well inside the default 400 rad/s bound.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np
from scipy.linalg import expm, solve_discrete_are

from baselines._env_access import one_blas_thread, predict_batch
from baselines.point_to_point import Horizon, point_to_point_batch, point_to_point_settings
from baselines.tracking import (
    disk_task_spec,
    in_world_frame,
    observed_disk_state,
    rotor_rate_scale,
    set_disk_policy_settings,
)
from nonholo_envs import inverse_dynamics as layers
from nonholo_envs.plants import DiskParams, DiskRodRotors
from nonholo_envs.tasks.plan import gramian_plan, polynomial_reference
from nonholo_envs.tasks.spec import check_observation_frame, point_to_point_observation

_LEAK = 0.01  # 1/s, see design_steady_turn
_N_Z = 9  # lean, lean rate, heading, turn rate, spin rate, 2 rotor rates, along, lateral


@dataclass(frozen=True)
class LeanTrackingWeights:
    """Acceptable deviations for the LQR (Bryson's rule: weight = 1 / deviation^2).

    Attributes
    ----------
    lean, lean_rate : float
        theta - theta* (rad) and theta_dot (rad/s).
    heading, turn_rate : float
        Heading error against the reference tangent (rad) and phi_dot - Omega_ref (rad/s).
    spin_rate : float
        psi1_dot - V / a (rad/s).
    rotor_speed : float
        alpha1_dot, alpha2_dot (rad/s); keeps the rotors inside their speed bound.
    position : float
        Along- and cross-track error of the contact point (m).
    torque : (float, float, float)
        Gamma_psi1, Gamma_alpha1, Gamma_alpha2 (N m).
    """

    lean: float = 0.1
    lean_rate: float = 1.0
    heading: float = 0.1
    turn_rate: float = 0.5
    spin_rate: float = 2.0
    rotor_speed: float = 150.0
    position: float = 0.1
    torque: tuple[float, float, float] = (20.0, 5.0, 5.0)

    def __post_init__(self) -> None:
        for f in fields(self):
            vals = np.atleast_1d(np.asarray(getattr(self, f.name), dtype=np.float64))
            if f.name == "torque" and vals.shape != (3,):
                raise ValueError("LeanTrackingWeights.torque needs 3 entries")
            if not np.all(np.isfinite(vals)) or not np.all(vals > 0):
                raise ValueError(f"LeanTrackingWeights.{f.name} must be finite and > 0, got "
                                 f"{getattr(self, f.name)!r}")

    def matrices(self) -> tuple[np.ndarray, np.ndarray]:
        """Q (9x9) and R (3x3) of the discrete LQR."""
        dev = [self.lean, self.lean_rate, self.heading, self.turn_rate, self.spin_rate,
               self.rotor_speed, self.rotor_speed, self.position, self.position]
        return np.diag(1.0 / np.square(dev)), np.diag(1.0 / np.square(self.torque))


@dataclass(frozen=True)
class SteadyTurnDesign:
    """The scheduled steady turn and its LQR gain for one action mode.

    ``theta``: balance lean; ``turn_rate`` Omega = kappa V; ``spin_rate`` V / a;
    ``torque``: the torque that holds the turn (h rows 3-5, about 0); ``gain`` K of
    v = -K x, where v is the mode's input deviation (torque: tau - torque; u: (u1, u2, u3);
    nu: (u1, u2, du3/dt)) and x the error state (z, plus u3 in nu mode); ``A``, ``B``: the
    continuous linearisation.
    """

    mode: str
    theta: float
    turn_rate: float
    spin_rate: float
    speed: float
    torque: np.ndarray
    gain: np.ndarray
    A: np.ndarray
    B: np.ndarray


def _error_rates(plant: DiskRodRotors, mode: str, X: np.ndarray, V: np.ndarray, turn):
    """(dx/dt, tau) in the frame moving along the steady turn ``turn`` = (theta*, Omega,
    psi1_dot*, V, tau*) for the error states ``X`` (m, n) under the mode's input deviations
    ``V`` (m, 3) held by the layer, one row each: rates (m, n) and torques (m, 3).  Every
    row is computed as it would be alone (the plant's kernels run row by row; the kinematic
    rows use ``math``), so a batch of perturbations gives the columns of a one-at-a-time
    finite difference exactly."""
    theta, turn_rate, spin_rate, speed, tau0 = turn
    m = X.shape[0]
    Q = np.zeros((m, 5))
    Q[:, 0] = theta + X[:, 0]
    QD = np.stack([X[:, 1], turn_rate + X[:, 3], spin_rate + X[:, 4], X[:, 5], X[:, 6]], 1)
    if mode == "torque":
        tau = tau0 + V
    else:  # (3.1) with u = (u1, u2, u3); in nu mode u3 is the state x[9], v[2] = du3/dt
        U = np.stack([V[:, 0], V[:, 1], X[:, 9] if mode == "nu" else V[:, 2]], 1)
        tau = layers.disk_torques_from_u(plant, Q, QD, U)
    qdd = plant.accelerations(Q, QD, tau)
    a = plant.params.a
    rates = np.empty_like(X)
    for r in range(m):
        x, spin = X[r], QD[r, 2]
        along, cross, heading = x[7], x[8], x[2]
        rates[r, :_N_Z] = (x[1], qdd[r, 0], x[3], qdd[r, 1], qdd[r, 2], qdd[r, 3], qdd[r, 4],
                           a * spin * math.cos(heading) - speed + turn_rate * cross,
                           a * spin * math.sin(heading) - turn_rate * along)
    if mode == "nu":
        rates[:, _N_Z] = V[:, 2]
    return rates, tau


def design_steady_turn(plant: DiskRodRotors, curvature: float, speed: float, dt: float,
                       weights: LeanTrackingWeights | None = None,
                       mode: str = "torque") -> SteadyTurnDesign:
    """Linearise (2.60), (2.73) about the steady turn of ``curvature`` (1/m) at ``speed`` (m/s)
    and design the discrete LQR for the input of action ``mode`` held over ``dt``.

    The error state is z = (theta - theta*, theta_dot, heading error, phi_dot - Omega,
    psi1_dot - V/a, alpha1_dot, alpha2_dot, along-track, cross-track error), and u3 in
    ``nu`` mode.  The cost is the same in every mode: z' Q z + tau' R tau with the torque
    tau that the mode's layer ((3.1), and (3.8) in nu mode) produces, plus (nu mode) du3/dt
    against the jerk a du3/dt = 50 m/s^3.
    """
    if not (speed > 0 and math.isfinite(speed) and math.isfinite(curvature)):
        raise ValueError(f"the steady turn needs a finite speed > 0 and a finite curvature, "
                         f"got speed={speed!r}, curvature={curvature!r}")
    if mode not in ("torque", "u", "nu"):
        raise ValueError(f"mode must be 'torque', 'u' or 'nu', got {mode!r}")
    w = weights or LeanTrackingWeights()
    a = plant.params.a
    turn_rate, spin_rate = curvature * speed, speed / a
    theta = plant.balance_lean(turn_rate, spin_rate)
    h = plant.bias(np.array([theta, 0, 0, 0, 0.0]), np.array([0, turn_rate, spin_rate, 0, 0.0]))
    turn = (theta, turn_rate, spin_rate, speed, h[2:5].copy())
    n = _N_Z + (mode == "nu")
    # central differences of step 1e-6 in each of the k coordinates of (x, v), in one batch:
    # rows +e_i, then -e_i (0.0 - keeps the other entries +0.0), then (0, 0), where the
    # torque is tau* (in the u and nu modes u = 0 gives tau* too)
    k = n + 3
    steps = np.vstack([np.eye(k) * 1e-6, 0.0 - np.eye(k) * 1e-6, np.zeros((1, k))])
    rates, tau = _error_rates(plant, mode, steps[:, :n], steps[:, n:], turn)
    tau_star = tau[-1]
    jac_rates = ((rates[:k] - rates[k:2 * k]) / 2e-6).T  # column j: d/d(x, v)_j
    jac_tau = ((tau[:k] - tau[k:2 * k]) / 2e-6).T
    A, B = jac_rates[:, :n].copy(), jac_rates[:, n:].copy()
    C, D = jac_tau[:, :n].copy(), jac_tau[:, n:].copy()
    big = np.zeros((n + 3, n + 3))
    big[:n, :n], big[:n, n:] = A, B
    Phi = expm(big * dt)
    # design for e^{-0.01 dt} Ad: on a straight line the upright disk has a neutral mode
    # that no input moves to first order (a lean/yaw-momentum combination of (2.60)), which
    # the Riccati equation cannot accept on the unit circle; every other mode is unaffected
    Ad, Bd = Phi[:n, :n] * math.exp(-_LEAK * dt), Phi[:n, n:]
    Qz, R = w.matrices()
    Q = np.zeros((n, n))
    Q[:_N_Z, :_N_Z] = Qz
    Rv = np.zeros((3, 3))
    if mode == "nu":
        Rv[2, 2] = (a / 50.0) ** 2
    Qx, Rx, Nx = Q + C.T @ R @ C, D.T @ R @ D + Rv, C.T @ R @ D
    P = solve_discrete_are(Ad, Bd, Qx, Rx, s=Nx)
    K = np.linalg.solve(Rx + Bd.T @ P @ Bd, Bd.T @ P @ Ad + Nx.T)
    return SteadyTurnDesign(mode, theta, turn_rate, spin_rate, speed, tau_star, K, A, B)


class LeanAwareTrackingController:
    """Tracking with the lean scheduled from the reference, for ``nonholo/DiskTrack-v0``.

    At each step it reads the reference's velocity and acceleration (observation 19-22), takes
    the steady turn of that curvature and speed (:func:`design_steady_turn`, designs cached on
    a grid of 0.002 1/m and 0.02 m/s), and applies tau = tau* - K z with z built from the
    observation (lean, rates, heading against the reference tangent, contact-point error in
    the reference's frame).  ``torque`` mode sends tau; ``u`` mode the accelerations
    (theta'', phi'', psi1'') that tau produces in the controller's own model, which (3.1)
    turns back into tau; ``nu`` mode additionally the contact jerk of (3.6)-(3.7)
    (:func:`nonholo_envs.inverse_dynamics.contact_jerk`) that makes the env's u3 reach that
    psi1'' over one interval.  It is stateless: ``predict`` passes ``state`` through.

    Parameters
    ----------
    dt, action_scale, action_mode, omega_scale
        The env's control interval, action scale, action mode and rotor-rate observation scale.
    torque_limits : (float, float, float) or None
        The env's torque bounds (tau is clipped to them before the u / nu conversion).
    nominal_params : DiskParams, optional
        The controller's own parameters (default :class:`DiskParams()`).
    weights : LeanTrackingWeights, optional
        LQR weights.
    model : str
        The controller's model ("exact" or "thesis").
    observation_frame : str
        The env's ``observation_frame`` ("world" or "heading"; :meth:`for_env` reads it).
    """

    modes = ("torque", "u", "nu")

    def __init__(self, dt: float, action_scale, action_mode: str = "torque",
                 omega_scale: float = 400.0, torque_limits=(20.0, 5.0, 5.0),
                 nominal_params: DiskParams | None = None,
                 weights: LeanTrackingWeights | None = None, model: str = "exact",
                 observation_frame: str = "world") -> None:
        set_disk_policy_settings(self, dt, action_scale, action_mode, omega_scale,
                                 observation_frame)
        lay = self.layout
        self._ref_v, self._ref_a = (lay.span(f"reference {d}_x", f"reference {d}_y")
                                    for d in "va")
        self._error = lay.span("x_c_x error", "x_c_y error")
        self._u3 = lay.index("u3")
        self.torque_limits = (np.full(3, np.inf) if torque_limits is None
                              else np.asarray(torque_limits, dtype=np.float64))
        self.nominal = DiskRodRotors(nominal_params or DiskParams(), model=model)
        self.weights = weights or LeanTrackingWeights()
        self._designs: dict[tuple[int, int], SteadyTurnDesign] = {}

    @classmethod
    def for_env(cls, env, **kwargs) -> LeanAwareTrackingController:
        """Build it for ``gym.make("nonholo/DiskTrack-v0")`` (through any wrappers) or an SB3 /
        Gymnasium vector env of them."""
        spec = disk_task_spec(env, "DiskTrack", "LeanAwareTrackingController")
        return cls(spec.dt, spec.action_scale, spec.action_mode, rotor_rate_scale(spec),
                   torque_limits=None if spec.limits is None else spec.limits.torque,
                   observation_frame=spec["observation_frame"], **kwargs)

    def design(self, curvature: float, speed: float) -> SteadyTurnDesign:
        """The (cached) steady-turn design nearest to ``curvature``, ``speed``."""
        key = (round(curvature / 0.002), round(speed / 0.02))
        if key not in self._designs:
            self._designs[key] = design_steady_turn(self.nominal, key[0] * 0.002,
                                                    max(key[1] * 0.02, 0.02), self.dt,
                                                    self.weights, self.action_mode)
        return self._designs[key]

    def physical_action(self, o: np.ndarray) -> np.ndarray:
        """The action in physical units for one DiskTrack-v0 observation ``o``."""
        phys = o * self.layout.scales  # the physical values
        vr, ar = phys[self._ref_v], phys[self._ref_a]
        speed = max(float(np.hypot(*vr)), 0.02)
        curvature = float(vr[0] * ar[1] - vr[1] * ar[0]) / speed**3
        d = self.design(curvature, speed)
        tangent = vr / speed
        normal = np.array([-tangent[1], tangent[0]])
        e = phys[self._error]
        q, qd = observed_disk_state(o, self.layout)
        heading = math.remainder(q[1] - 0.5 * math.pi - math.atan2(vr[1], vr[0]), 2 * math.pi)
        x = [q[0] - d.theta, qd[0], heading, qd[1] - curvature * speed,
             qd[2] - speed / self.nominal.params.a, qd[3], qd[4], e @ tangent, e @ normal]
        u3 = phys[self._u3]
        if self.action_mode == "nu":
            x.append(u3)
        v = -d.gain @ np.array(x)
        if self.action_mode == "torque":
            return np.clip(d.torque + v, -self.torque_limits, self.torque_limits)
        if self.action_mode == "u":
            return v
        nu = layers.contact_jerk(self.nominal.params.a, q[1], qd[1], qd[2], u3, v[2], v[1])
        return np.array([v[0], nu[0], nu[1]])

    @one_blas_thread
    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        """SB3-style: actions in [-1, 1] for one observation (25,) or a batch (N, 25)."""
        obs, single, _ = predict_batch(observation, state, episode_start, 25, "DiskTrack-v0")
        obs = in_world_frame(obs, self.layout, self.observation_frame)
        actions = np.clip(np.array([self.physical_action(o) for o in obs]) / self.action_scale,
                          -1.0, 1.0).astype(np.float32)
        return (actions[0] if single else actions), state


class LeanAwarePointToPointController:
    """Chapter 4's plan, tracked leaning: for ``nonholo/DiskPointToPoint-v0``.

    At each episode start it plans the Gramian path (4.10)-(4.17) from the observed contact
    point to the env's target, final velocity and acceleration in t_f
    (:func:`nonholo_envs.tasks.plan.gramian_plan`, as :class:`PointToPointController` does), and
    then tracks the planned path with :class:`LeanAwareTrackingController` - the closed-loop
    variant of section 4.6 with the lean scheduled from the path's curvature and speed, so it
    works within the default actuator limits.  Time is read from the observation's last entry
    (:class:`~baselines.point_to_point.Horizon`); the recurrent state holds the plan (12
    coefficients per env) and the episode's t_f.

    With ``replan_until`` (s) it plans again at every step while more than that is left:
    from the observed position and velocity, the acceleration of the plan in force, to the
    same target, final velocity and acceleration in the time left.  The Gramian plan is
    time-consistent (planned again from a state on it, it is the same path), so on the path
    this changes nothing; off it, the action becomes a function of what the env observes
    (and the plan's acceleration, close to the observed one), not of where the episode
    started, which is what a behaviour clone fits.  Planned again over the last seconds, the
    path asks for more jerk than the lean tracks (on 10 DiskPointToPoint-v1 episodes, torque
    mode: 10 succeeded re-planning until 4 s before t_f, 2 until 1 s; planning from the
    observed acceleration instead, 2 of 20 until 3 s).

    Parameters
    ----------
    dt, action_scale, target, final_velocity, final_acceleration, t_f, action_mode,
    omega_scale, torque_limits
        The env's settings (see :meth:`for_env`).
    replan_until : float or None
        Plan again at every step while more than this many seconds are left (None: plan once,
        at the episode start, as section 4.6 does).
    observation_frame : str
        The env's ``observation_frame`` ("world" or "heading"; :meth:`for_env` reads it).
    **kwargs
        ``nominal_params``, ``weights``, ``model`` of the tracking controller.
    """

    def __init__(self, dt: float, action_scale, target, final_velocity, final_acceleration,
                 t_f: float, action_mode: str = "torque", omega_scale: float = 400.0,
                 torque_limits=(20.0, 5.0, 5.0),
                 t_f_range: tuple[float, float] | None = None,
                 replan_until: float | None = None, observation_frame: str = "world",
                 **kwargs) -> None:
        if replan_until is not None and not (math.isfinite(replan_until) and replan_until > 0):
            raise ValueError(f"replan_until must be None or a finite number of seconds > 0, "
                             f"got {replan_until!r}")
        self.replan_until = replan_until
        self.observation_frame = check_observation_frame(observation_frame)
        self.tracker = LeanAwareTrackingController(dt, action_scale, action_mode, omega_scale,
                                                   torque_limits, **kwargs)
        self.q2 = np.array([target, final_velocity, final_acceleration], dtype=np.float64)
        self.t_f = float(t_f)
        self.horizon = Horizon(t_f, t_f_range)
        self.action_scale = self.tracker.action_scale
        self.layout = point_to_point_observation(self.tracker.omega_scale, self.horizon.scale)

    @classmethod
    def for_env(cls, env, **kwargs) -> LeanAwarePointToPointController:
        """Build it for ``gym.make("nonholo/DiskPointToPoint-v0")`` (or v1; through any
        wrappers) or an SB3 / Gymnasium vector env of them."""
        spec = point_to_point_settings(env, "LeanAwarePointToPointController")
        limits = spec["limits"]
        return cls(spec["dt"], spec["action_scale"], spec["target"], spec["final_velocity"],
                   spec["final_acceleration"], spec["t_f"], spec["action_mode"],
                   spec["omega_scale"], None if limits is None else limits.torque,
                   t_f_range=spec["t_f_range"], observation_frame=spec["observation_frame"],
                   **kwargs)

    @one_blas_thread
    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        """SB3-style: actions for one observation (20,) or a batch (N, 20)."""
        obs, single, starts = point_to_point_batch(observation, state, episode_start,
                                                   self.observation_frame)
        n = obs.shape[0]
        plans = np.zeros((n, 13)) if state is None else np.array(state, dtype=np.float64)
        a = self.tracker.nominal.params.a
        ref = np.empty((4, 2))
        actions = np.empty((n, 3))
        lay, tracked = self.layout, self.tracker.layout
        to_target, to_velocity, to_acceleration = (
            lay.span(f"{what}_x - {of}", f"{what}_y - {to}") for what, of, to in (
                ("P2", "x_c", "y_c"), ("final v", "v_c,x", "v_c,y"),
                ("final a", "a_c,x", "a_c,y")))
        i_left, i_sp, i_cp, i_phd, i_psid = (lay.index(name) for name in (
            "t_f - t", "sin(phi)", "cos(phi)", "phi_dot", "psi1_dot"))
        plant = lay.span("theta - pi/2", "u3")  # the plant's entries, the same in both tasks
        assert lay.names[plant] == tracked.names[plant]
        for i, o in enumerate(obs):
            x = o * lay.scales  # the physical values
            pos = self.q2[0] - x[to_target]
            vel = self.q2[1] - x[to_velocity]
            if starts[i]:
                acc0 = a * x[i_psid] * x[i_phd] * np.array([x[i_cp], x[i_sp]])  # u3 = 0
                plans[i, 12] = t_f = self.horizon.at_start(o[i_left])
                plans[i, :12] = gramian_plan(np.array([pos, vel, acc0]), self.q2, t_f).ravel()
            t_f = plans[i, 12]  # the horizon of the plan in force
            if self.replan_until is None:
                t = min(self.horizon.elapsed(o[i_left], t_f), t_f)
            else:  # a plan made mid-episode has its own time: t_f minus the time left
                t = min(max(t_f - float(o[i_left]) * self.horizon.scale, 0.0), t_f)
            polynomial_reference(t, plans[i, :12].reshape(6, 2), ref)
            if not starts[i] and self.replan_until is not None and t_f - t > self.replan_until:
                plans[i, 12] = t_f - t  # plan again over the time left
                plans[i, :12] = gramian_plan(np.array([pos, vel, ref[2]]), self.q2,
                                             plans[i, 12]).ravel()
                polynomial_reference(0.0, plans[i, :12].reshape(6, 2), ref)
            acc = self.q2[2] - x[to_acceleration]
            # the DiskTrack observation of tracking the plan, in its own scales
            task = np.concatenate([pos - ref[0], vel - ref[1], acc - ref[2], ref[1], ref[2],
                                   ref[3]])
            tracking = np.concatenate([o[plant], task / tracked.scales[plant.stop:]])
            actions[i] = self.tracker.physical_action(tracking)
        actions = np.clip(actions / self.action_scale, -1.0, 1.0).astype(np.float32)
        return (actions[0] if single else actions), plans
