"""The disk tasks, DiskTrack-v0 (chapter 3) and DiskPointToPoint-v0 (chapter 4), written once.

Each task's observation, reward, success and termination is a compiled function of the state
after a control interval and the task's parameters (a named bundle: :class:`TrackArgs`,
:class:`PointToPointArgs`).  The single env calls it on its state; the batched env calls the
same function on each env of the batch, in parallel (the ``*_batch`` kernels), so the two
agree bit for bit by construction.  The observation tables are in the envs' docstrings and in
their :class:`~nonholo_envs.tasks.TaskSpec`.

Augmented disk state ``y`` (13): q = (theta, phi, psi1, alpha1, alpha2) of (2.60), qd,
contact point (x_c, y_c) and u3 of (3.8).
"""

# ruff: noqa: N803, N806
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit, prange

from nonholo_envs import inverse_dynamics as layers
from nonholo_envs._chunks import CHUNKS, chunk
from nonholo_envs.codes import FAILED, SINGULAR_LAYER, SUBSTEP_LIMIT
from nonholo_envs.plants import _kernels as kernels
from nonholo_envs.plants.disk import _balance_lean
from nonholo_envs.tasks.plan import polynomial_reference
from nonholo_envs.tasks.spec import OBS_BOUND

#: termination codes of the disk tasks (index into :data:`TERMINATIONS`; 0: none)
NONE, FALLEN, SINGULAR_LEAN, SINGULAR_ROLLING, INTEGRATION_FAILURE, STEP_LIMIT, \
    LOST_REFERENCE = range(7)
#: ``info["termination"]`` of each code
TERMINATIONS = (None, "fallen", "singular_lean", "singular_rolling", "integration_failure",
                "substep_limit", "lost_reference")
#: entries of the observation common to both tasks (the plant's state)
N_PHYSICAL = 13
#: ``info`` reward terms of DiskTrack, in the order of the terms array
TRACK_TERMS = ("reward_track", "reward_lean", "effort_factor", "tracking_error",
               "lean_target", "cost", "penalty_rotor")
#: ``info`` reward terms of DiskPointToPoint (the last two at t_f only)
P2P_TERMS = ("reward_progress", "reward_lean", "effort_factor", "distance", "cost",
             "final_position_error", "final_velocity_error")
#: ``info`` reward terms of DiskPointToPoint with ``guide="gramian"``: DiskTrack's against
#: the plan, then as DiskPointToPoint's (the last two at t_f only)
GUIDED_P2P_TERMS = (*TRACK_TERMS, "distance", "final_position_error", "final_velocity_error")
#: a rotor's step costs (:func:`safety_cost`) from this fraction of its speed bound
ROTOR_COST_FRACTION = 0.95
#: the lean's step costs beyond this fraction of ``lean_limit`` (30 deg of the default 45)
LEAN_COST_FRACTION = 2.0 / 3.0
#: The steady-turn lean is reused while the reference's turn rate and speed agree with the
#: ones it was solved for to this relative tolerance (a circle: equal up to rounding).
LEAN_CACHE_RTOL = 1e-14


#: the task-args fields :func:`safety_cost` reads, the last of :class:`TrackArgs` and
#: :class:`PointToPointArgs` (flat: a NamedTuple nested in the args of a ``prange`` kernel is
#: refused by numba's parallel wrapper)
SAFETY_FIELDS = ("cost_torque0", "cost_torque1", "cost_torque2", "cost_rotor1", "cost_rotor2",
                 "cost_lean")


@njit(cache=True)
def safety_cost(y, torque, task):
    """The safe-RL cost of a step (Safety-Gymnasium's convention: 0 when safe): the number of
    events at the step's end among an actuator torque at its bound (3; ``torque`` is the
    torque of the last substep; ``task.cost_torque0-2``, N m, inf if unbounded), a rotor at
    :data:`ROTOR_COST_FRACTION` of its speed bound or more (2; ``task.cost_rotor1-2``,
    rad/s), and the lean beyond ``task.cost_lean`` (1, rad).  A rotor torque cut by the
    rotor-speed limit (:func:`nonholo_envs.envs._stepping.rotor_speed_cut`, only at the
    speed bound) is counted by that rotor's speed event."""
    cost = 0.0
    if abs(torque[0]) >= task.cost_torque0 * (1.0 - 1e-12):
        cost += 1.0
    if abs(torque[1]) >= task.cost_torque1 * (1.0 - 1e-12):
        cost += 1.0
    if abs(torque[2]) >= task.cost_torque2 * (1.0 - 1e-12):
        cost += 1.0
    if abs(y[8]) >= ROTOR_COST_FRACTION * task.cost_rotor1:
        cost += 1.0
    if abs(y[9]) >= ROTOR_COST_FRACTION * task.cost_rotor2:
        cost += 1.0
    if abs(y[0] - math.pi / 2) > task.cost_lean:
        cost += 1.0
    return cost


class TrackArgs(NamedTuple):
    """DiskTrack's parameters, as the compiled task functions take them."""

    nu_mode: bool  # the action mode is "nu" (|psi1_dot| < psi_min is singular there)
    psi_min: float  # rad/s
    lean_limit: float  # rad
    omega_scale: float  # rotor-rate observation scale, rad/s
    max_tracking_error: float  # m (inf: none)
    upright: bool  # lean target pi/2 instead of the steady turn's
    rotor_penalty: bool
    w_torque: float
    w_speed: float
    rotor_torque1: float  # the rotor torque bounds the penalty divides by, N m
    rotor_torque2: float
    tracking_scale: float  # m, the length scale of r_track's sharp term
    heading_frame: bool  # observation_frame="heading": the planar entries rotated by -phi
    cost_torque0: float  # SAFETY_FIELDS: the actuator and rotor-speed bounds, the cost's lean
    cost_torque1: float
    cost_torque2: float
    cost_rotor1: float
    cost_rotor2: float
    cost_lean: float


class PointToPointArgs(NamedTuple):
    """DiskPointToPoint's parameters, as the compiled task functions take them."""

    nu_mode: bool
    psi_min: float
    lean_limit: float
    omega_scale: float
    final_vx: float  # m/s
    final_vy: float
    final_ax: float  # m/s^2
    final_ay: float
    t_scale: float  # s: the observation's scale of t_f - t (t_f, or the top of t_f_range)
    dt: float  # s
    heading_frame: bool  # as in TrackArgs
    cost_torque0: float  # SAFETY_FIELDS, as in TrackArgs
    cost_torque1: float
    cost_torque2: float
    cost_rotor1: float
    cost_rotor2: float
    cost_lean: float


@njit(cache=True)
def new_scratch():
    """The work arrays of one env's task functions: (work (7, 5), kinematics (3, 2))."""
    return np.empty((7, 5)), np.empty((3, 2))


@njit(cache=True, inline="always")
def bounded(v):
    """An observation entry: NaN -> 0, clipped to [-OBS_BOUND, OBS_BOUND]."""
    if v != v:
        return 0.0
    if v > OBS_BOUND:
        return OBS_BOUND
    if v < -OBS_BOUND:
        return -OBS_BOUND
    return v


@njit(cache=True)
def contact_kinematics(model, y, torque, p, work, kin):
    """``kin`` = contact point position, velocity (2.73) and acceleration (its derivative,
    with psi1'' of (2.60) under ``torque``; 0 where M is singular), rows of (3, 2)."""
    qdd = work[6]
    ok = kernels.disk_accelerations(model, y[0:5], y[5:10], torque, p, qdd, work[0:5], work[5])
    psi_dd = qdd[2] if ok else 0.0
    a = p[0]
    kin[0, 0] = y[10]
    kin[0, 1] = y[11]
    kin[1, 0], kin[1, 1] = layers.contact_velocity(a, y[1], y[7])
    kin[2, 0], kin[2, 1] = layers.contact_acceleration(a, y[1], y[6], y[7], psi_dd)


@njit(cache=True)
def physical_observation(y, omega_scale, obs):
    """Entries 0-12 of both disk tasks' observations (the tables of the envs)."""
    obs[0] = bounded(y[0] - math.pi / 2)
    obs[1] = bounded(y[5])
    obs[2] = bounded(math.sin(y[1]))
    obs[3] = bounded(math.cos(y[1]))
    obs[4] = bounded(y[6])
    obs[5] = bounded(y[7] / 10.0)
    obs[6] = bounded(math.sin(y[3]))
    obs[7] = bounded(math.cos(y[3]))
    obs[8] = bounded(math.sin(y[4]))
    obs[9] = bounded(math.cos(y[4]))
    obs[10] = bounded(y[8] / omega_scale)
    obs[11] = bounded(y[9] / omega_scale)
    obs[12] = bounded(y[12] / 10.0)


@njit(cache=True, inline="always")
def to_heading_frame(y, obs, first, last):
    """Rotate the planar vectors ``obs[i], obs[i + 1]`` for i in ``range(first, last, 2)`` by
    -phi of state ``y``: into the disk's heading frame (``observation_frame="heading"``; the
    plant is the same under a rotation of the ground plane, so a policy reading this frame
    need not learn the rotation).  :meth:`~nonholo_envs.tasks.ObservationLayout.to_world`
    rotates them back."""
    s, c = math.sin(y[1]), math.cos(y[1])
    for i in range(first, last, 2):
        x, z = obs[i], obs[i + 1]
        obs[i] = bounded(c * x + s * z)
        obs[i + 1] = bounded(c * z - s * x)


@njit(cache=True, inline="always")
def termination(status, y, nu_mode, psi_min, lean_limit):
    """The termination code of a disk state after a step that ended with ``status``."""
    if status == SINGULAR_LAYER:
        return SINGULAR_ROLLING if nu_mode and abs(y[7]) < psi_min else SINGULAR_LEAN
    if status == FAILED:
        return INTEGRATION_FAILURE
    if status == SUBSTEP_LIMIT:
        return STEP_LIMIT
    if abs(y[0] - math.pi / 2) > lean_limit:
        return FALLEN
    if nu_mode and abs(y[7]) < psi_min:
        return SINGULAR_ROLLING
    return NONE


@njit(cache=True, inline="always")
def effort_factor(action):
    """1 - 0.1 mean(a^2) of the normalised action."""
    s = 0.0
    for v in action:
        s += v * v
    return 1.0 - 0.1 * s / action.shape[0]


@njit(cache=True)
def steady_turn_target(model, p, ref, upright, cache):
    """theta_t of DiskTrack's lean term: the steady-turn lean
    (:meth:`~nonholo_envs.plants.DiskRodRotors.balance_lean`) of the reference's curvature
    and speed, pi/2 when upright is asked, the reference is at rest or no lean balances.
    ``cache`` (3,) = (turn rate, speed, lean) of the last solve, reused while both rates agree
    to :data:`LEAN_CACHE_RTOL` (NaN: nothing solved yet)."""
    vx, vy = ref[1, 0], ref[1, 1]
    speed = math.hypot(vx, vy)
    if upright or speed < 1e-6:
        return math.pi / 2
    turn = (vx * ref[2, 1] - vy * ref[2, 0]) / speed**2
    if not (abs(turn - cache[0]) <= LEAN_CACHE_RTOL * abs(cache[0])
            and abs(speed - cache[1]) <= LEAN_CACHE_RTOL * cache[1]):
        cache[0] = turn
        cache[1] = speed
        cache[2] = _balance_lean(model, p, turn, speed / p[0], 0.0, 0.0)
    return cache[2] if math.isfinite(cache[2]) else math.pi / 2


# -- DiskTrack-v0 ----------------------------------------------------------------------------
@njit(cache=True)
def track_observe(model, y, torque, p, ref, task, work, kin, obs):
    """DiskTrack's observation of state ``y`` against the reference ``ref`` (4, 2) =
    (position, velocity, acceleration, jerk) at the state's time; its planar entries in the
    heading frame if ``task.heading_frame`` (:func:`to_heading_frame`; ``task``: as in
    :func:`track_outcome`)."""
    task = TrackArgs(*task)
    contact_kinematics(model, y, torque, p, work, kin)
    physical_observation(y, task.omega_scale, obs)
    tracking_entries(kin, ref, obs, 13)
    if task.heading_frame:
        to_heading_frame(y, obs, 13, 25)


@njit(cache=True, inline="always")
def tracking_entries(kin, ref, obs, at):
    """``obs[at:at + 12]``: the contact point's errors against the reference ``ref`` (4, 2)
    (position, velocity, acceleration; ``kin`` of :func:`contact_kinematics`) and the
    reference's velocity, acceleration and jerk (DiskTrack's entries 13-24)."""
    for j in range(2):
        obs[at + j] = bounded(kin[0, j] - ref[0, j])
        obs[at + 2 + j] = bounded(kin[1, j] - ref[1, j])
        obs[at + 4 + j] = bounded(kin[2, j] - ref[2, j])
        obs[at + 6 + j] = bounded(ref[1, j])
        obs[at + 8 + j] = bounded(ref[2, j])
        obs[at + 10 + j] = bounded(ref[3, j])


@njit(cache=True)
def track_outcome(model, y, torque, p, status, action, ref, task, lean_cache, work, kin, obs,
                  terms):
    """DiskTrack after a control interval: writes the observation and the reward terms
    (:data:`TRACK_TERMS`); returns (reward, termination code, success).

    Reward ``(0.7 r_track + 0.3 r_lean) (1 - 0.1 mean(a^2))`` minus the rotor penalty if
    set, ``r_track = 0.5 exp(-(e / tracking_scale)^2) + 0.5 exp(-e / 5 m)``; success: not
    terminated and tracking error < 0.25 m.  ``task``: the
    :class:`TrackArgs`, or the plain tuple of their fields (what the single env passes:
    numba's dispatcher types a plain tuple in C, a NamedTuple in Python)."""
    task = TrackArgs(*task)
    track_observe(model, y, torque, p, ref, task, work, kin, obs)
    code, err = tracking_termination(status, y, kin, ref, task)
    reward = track_reward(model, y, torque, p, action, ref, err, task, lean_cache, terms)
    return reward, code, code == NONE and err < 0.25


@njit(cache=True, inline="always")
def tracking_termination(status, y, kin, ref, task):
    """(termination code, tracking error |r_c - ref|) of a tracking task (``task``: a
    :class:`TrackArgs`): :func:`termination`, and ``"lost_reference"`` beyond
    ``max_tracking_error``."""
    code = termination(status, y, task.nu_mode, task.psi_min, task.lean_limit)
    err = math.hypot(kin[0, 0] - ref[0, 0], kin[0, 1] - ref[0, 1])
    if code == NONE and err > task.max_tracking_error:
        code = LOST_REFERENCE
    return code, err


@njit(cache=True, inline="always")
def track_reward(model, y, torque, p, action, ref, err, task, lean_cache, terms):
    """DiskTrack's reward at tracking error ``err`` against ``ref`` (``task``: a
    :class:`TrackArgs`; see :func:`track_outcome`); writes :data:`TRACK_TERMS` to ``terms``."""
    track = 0.5 * math.exp(-((err / task.tracking_scale) ** 2)) + 0.5 * math.exp(-err / 5.0)
    target = steady_turn_target(model, p, ref, task.upright, lean_cache)
    lean = math.exp(-(((y[0] - target) / 0.2) ** 2))
    eff = effort_factor(action)
    reward = (0.7 * track + 0.3 * lean) * eff
    terms[0] = track
    terms[1] = lean
    terms[2] = eff
    terms[3] = err
    terms[4] = target - math.pi / 2
    terms[5] = safety_cost(y, torque, task)
    terms[6] = 0.0
    if task.rotor_penalty:
        t1, t2 = torque[1] / task.rotor_torque1, torque[2] / task.rotor_torque2
        r1, r2 = y[8] / task.omega_scale, y[9] / task.omega_scale
        terms[6] = (task.w_torque * ((t1 * t1 + t2 * t2) / 2.0)
                    + task.w_speed * ((r1 * r1 + r2 * r2) / 2.0))
        reward -= terms[6]
    return reward


@njit(cache=True, parallel=True)
def track_outcome_batch(model, Y, TORQUE, P, STATUS, A, REF, task, LEAN_CACHE, active, OBS,
                        TERMS, REWARD, CODE, SUCCESS):
    """:func:`track_outcome` of every active env of a batch (rows of the arrays)."""
    for c in prange(CHUNKS):
        work, kin = new_scratch()
        lo, hi = chunk(c, Y.shape[0])
        for i in range(lo, hi):
            if active[i]:
                REWARD[i], CODE[i], SUCCESS[i] = track_outcome(
                    model, Y[i], TORQUE[i], P[i], STATUS[i], A[i], REF[i], task,
                    LEAN_CACHE[i], work, kin, OBS[i], TERMS[i])


# -- DiskPointToPoint-v0 ---------------------------------------------------------------------
@njit(cache=True)
def p2p_observe(model, y, torque, p, t, t_f, target, task, work, kin, obs):
    """DiskPointToPoint's observation of state ``y`` at time ``t`` with the episode's horizon
    ``t_f`` and target P2 ``target`` (``task``: as in :func:`p2p_outcome`)."""
    task = PointToPointArgs(*task)
    contact_kinematics(model, y, torque, p, work, kin)
    physical_observation(y, task.omega_scale, obs)
    obs[13] = bounded(target[0] - kin[0, 0])
    obs[14] = bounded(target[1] - kin[0, 1])
    obs[15] = bounded(task.final_vx - kin[1, 0])
    obs[16] = bounded(task.final_vy - kin[1, 1])
    obs[17] = bounded(task.final_ax - kin[2, 0])
    obs[18] = bounded(task.final_ay - kin[2, 1])
    obs[19] = bounded((t_f - t) / task.t_scale)
    if task.heading_frame:
        to_heading_frame(y, obs, 13, 19)


@njit(cache=True)
def p2p_outcome(model, y, torque, p, status, t, t_f, action, target, start, task, work, kin,
                obs, terms):
    """DiskPointToPoint after a control interval: writes the observation and the reward terms
    (:data:`P2P_TERMS`); returns (reward, termination code, success, at t_f).

    Per step ``0.5 dt/t_f [exp(-|P2 - r_c| / |P2 - P1|) + exp(-((theta - pi/2)/0.2)^2)]
    (1 - 0.1 mean(a^2))``, at t_f plus ``10 exp(-(|e_p|/0.5)^2) + 5 exp(-(|e_v|/0.5)^2)``;
    success at t_f: final position error < 0.2 m and velocity error < 0.3 m/s.  ``task``: the
    :class:`PointToPointArgs` or the plain tuple of their fields (see :func:`track_outcome`)."""
    task = PointToPointArgs(*task)
    p2p_observe(model, y, torque, p, t, t_f, target, task, work, kin, obs)
    code = termination(status, y, task.nu_mode, task.psi_min, task.lean_limit)
    dist = math.hypot(target[0] - kin[0, 0], target[1] - kin[0, 1])
    span = max(math.hypot(target[0] - start[0], target[1] - start[1]), 1.0)
    progress = math.exp(-dist / span)
    lean = math.exp(-(((y[0] - math.pi / 2) / 0.2) ** 2))
    eff = effort_factor(action)
    reward = 0.5 * task.dt / t_f * (progress + lean) * eff
    terms[0] = progress
    terms[1] = lean
    terms[2] = eff
    terms[3] = dist
    terms[4] = safety_cost(y, torque, task)
    bonus, success, final = arrival(code, t, t_f, dist, kin, task, terms, 5)
    return reward + bonus, code, success, final


@njit(cache=True, inline="always")
def arrival(code, t, t_f, dist, kin, task, terms, at):
    """DiskPointToPoint's end: (bonus, success, at t_f).  At t_f (not terminated) the bonus
    ``10 exp(-(|e_p|/0.5)^2) + 5 exp(-(|e_v|/0.5)^2)`` and success |e_p| < 0.2 m and
    |e_v| < 0.3 m/s, with ``dist`` = |e_p| = |P2 - r_c| and e_v the final velocity minus the
    contact point's; ``terms[at]``, ``terms[at + 1]`` = |e_p|, |e_v| at t_f, else NaN."""
    final = code == NONE and t >= t_f - 1e-9
    ev = math.hypot(task.final_vx - kin[1, 0], task.final_vy - kin[1, 1])
    terms[at] = dist if final else math.nan
    terms[at + 1] = ev if final else math.nan
    bonus = 0.0
    if final:
        bonus = 10 * math.exp(-((dist / 0.5) ** 2)) + 5 * math.exp(-((ev / 0.5) ** 2))
    return bonus, final and dist < 0.2 and ev < 0.3, final


@njit(cache=True, parallel=True)
def p2p_outcome_batch(model, Y, TORQUE, P, STATUS, T, T_F, A, TARGET, START, task, active,
                      OBS, TERMS, REWARD, CODE, SUCCESS, FINAL):
    """:func:`p2p_outcome` of every active env of a batch (rows of the arrays)."""
    for c in prange(CHUNKS):
        work, kin = new_scratch()
        lo, hi = chunk(c, Y.shape[0])
        for i in range(lo, hi):
            if active[i]:
                REWARD[i], CODE[i], SUCCESS[i], FINAL[i] = p2p_outcome(
                    model, Y[i], TORQUE[i], P[i], STATUS[i], T[i], T_F[i], A[i], TARGET[i],
                    START[i], task, work, kin, OBS[i], TERMS[i])


# -- DiskPointToPoint(guide="gramian") --------------------------------------------------------
@njit(cache=True)
def guided_p2p_observe(model, y, torque, p, t, t_f, target, plan, task, work, kin, ref, obs):
    """The guided DiskPointToPoint's observation: :func:`p2p_observe`'s entries 0-19, then
    :func:`tracking_entries` against the episode's plan (``plan``: the coefficients (6, 2)
    of :func:`~nonholo_envs.tasks.plan.gramian_plan`, evaluated at min(t, t_f) into ``ref``
    (4, 2)) as entries 20-31."""
    p2p_observe(model, y, torque, p, t, t_f, target, task, work, kin, obs)
    polynomial_reference(min(t, t_f), plan, ref)
    tracking_entries(kin, ref, obs, 20)
    if PointToPointArgs(*task).heading_frame:
        to_heading_frame(y, obs, 20, 32)


@njit(cache=True)
def guided_p2p_outcome(model, y, torque, p, status, t, t_f, action, target, plan, task,
                       guide, lean_cache, work, kin, ref, obs, terms):
    """The guided DiskPointToPoint after a control interval: writes the observation
    (:func:`guided_p2p_observe`) and the reward terms (:data:`GUIDED_P2P_TERMS`); returns
    (reward, termination code, success, at t_f).

    Per step DiskTrack's reward for tracking the plan (:func:`track_reward` with ``guide``,
    the :class:`TrackArgs` of the tracking settings), its ``"lost_reference"`` if the plan
    is lost by more than their ``max_tracking_error``, and at t_f the unguided task's bonus
    and success (:func:`arrival`).  ``task``: the :class:`PointToPointArgs` (or their plain
    tuple, as ``guide``)."""
    task = PointToPointArgs(*task)
    guide = TrackArgs(*guide)
    guided_p2p_observe(model, y, torque, p, t, t_f, target, plan, task, work, kin, ref, obs)
    code, err = tracking_termination(status, y, kin, ref, guide)
    reward = track_reward(model, y, torque, p, action, ref, err, guide, lean_cache, terms)
    dist = math.hypot(target[0] - kin[0, 0], target[1] - kin[0, 1])
    terms[7] = dist
    bonus, success, final = arrival(code, t, t_f, dist, kin, task, terms, 8)
    return reward + bonus, code, success, final


@njit(cache=True, parallel=True)
def guided_p2p_outcome_batch(model, Y, TORQUE, P, STATUS, T, T_F, A, TARGET, PLAN, task,
                             guide, LEAN_CACHE, active, OBS, TERMS, REWARD, CODE, SUCCESS,
                             FINAL):
    """:func:`guided_p2p_outcome` of every active env of a batch (rows of the arrays)."""
    for c in prange(CHUNKS):
        work, kin = new_scratch()
        ref = np.empty((4, 2))
        lo, hi = chunk(c, Y.shape[0])
        for i in range(lo, hi):
            if active[i]:
                REWARD[i], CODE[i], SUCCESS[i], FINAL[i] = guided_p2p_outcome(
                    model, Y[i], TORQUE[i], P[i], STATUS[i], T[i], T_F[i], A[i], TARGET[i],
                    PLAN[i], task, guide, LEAN_CACHE[i], work, kin, ref, OBS[i], TERMS[i])
