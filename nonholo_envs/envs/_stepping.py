"""Compiled control-interval stepping of the actuated plants (plant + layer + actuator limits).

The inverse-dynamics layer of the action mode runs inside the right-hand side, i.e. at every RK4
stage of every substep, so with a perfect nominal model and no limits u-mode gives
theta'' = u1 exactly and nu-mode gives x_c''' = nu1 exactly.

Disk augmented state: (q, qd, x_c, y_c, u3)           (13)
Crane augmented state: (x, theta, alpha, rates, v1, v2) (8)
"""

# ruff: noqa: N803, N806
from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from nonholo_envs import inverse_dynamics as layers
from nonholo_envs.codes import (  # noqa: F401 - the codes the envs read from here
    CRANE_DELTA,
    CRANE_TORQUE,
    CRANE_V,
    DISK_NU,
    DISK_TORQUE,
    DISK_U,
    FAILED,
    OK,
    SINGULAR_LAYER,
    SUBSTEP_LIMIT,
)
from nonholo_envs.plants import _kernels as kernels
from nonholo_envs.sim import (
    MAX_SUBSTEPS,
    crane_omega_max,
    disk_omega_max,
    rk4_substeps,
    substep_count,
)


class DiskActuation(NamedTuple):
    """What the disk's control interval takes besides state, action and plant: the action
    mode's code, the actuator limits and the layer's singularity bound."""

    mode: int
    tau_max: np.ndarray  # |Gamma_psi1|, |Gamma_alpha1|, |Gamma_alpha2| bounds, N m
    omega_max: np.ndarray  # rotor-speed bounds, rad/s
    psi_min: float  # |psi1_dot| below which (3.8) is singular, rad/s


class CraneActuation(NamedTuple):
    """What the crane's control interval takes besides state, action and plant."""

    mode: int
    u_max: np.ndarray  # wheel-torque bounds, N m
    beta: np.ndarray  # the filter time constants of (6.23), s


@njit(cache=True, inline="always")
def clip_torque(tau, tau_max):
    """The motor's torque bound: ``tau`` clipped to [-tau_max, tau_max] (NaN stays NaN)."""
    if tau > tau_max:
        return tau_max
    if tau < -tau_max:
        return -tau_max
    return tau


@njit(cache=True, inline="always")
def rotor_speed_cut(tau, omega, omega_max):
    """The rotor-speed limit: torque that would push a rotor past ``omega_max`` is cut."""
    if abs(omega) >= omega_max and tau * omega > 0.0:
        return 0.0
    return tau


@njit(cache=True, inline="always")
def _limit(tau, tau_max, omega_max, qd):
    for i in range(tau.shape[0]):
        tau[i] = clip_torque(tau[i], tau_max[i])
    for j in range(2):
        tau[1 + j] = rotor_speed_cut(tau[1 + j], qd[3 + j], omega_max[j])


@njit(cache=True, inline="always")
def disk_env_rhs(y, mode, act, pp, mp, pn, mn, tau_max, omega_max, psi_min, dist, dy, tau, ws):
    """d/dt of the augmented disk state under the action mode; returns a status code.

    ``tau`` receives the actuator torque (layer output after the limits); the plant is driven
    by ``tau + dist`` (``dist``: an external torque disturbance, zeros for none).
    """
    M, h, Om, F, qdd, uvec = ws
    q = y[0:5]
    qd = y[5:10]
    du3 = 0.0
    if mode == DISK_TORQUE:
        for i in range(3):
            tau[i] = act[i]
    else:
        if mode == DISK_U:
            for i in range(3):
                uvec[i] = act[i]
        else:
            if abs(qd[2]) < psi_min:
                return SINGULAR_LAYER
            du3, u2 = layers.auxiliary_nu(pn[0], q[1], qd[1], qd[2], y[12], act[1], act[2])
            uvec[0] = act[0]
            uvec[1] = u2
            uvec[2] = y[12]
        if not layers.inverse_dynamics_u(mn, q, qd, uvec, pn, tau, M, h, Om, F):
            return SINGULAR_LAYER
    _limit(tau, tau_max, omega_max, qd)
    for i in range(3):
        uvec[i] = tau[i] + dist[i]
    if not kernels.disk_rhs(y[0:12], uvec, pp, mp, dy[0:12], M, h, qdd):
        return FAILED
    dy[12] = du3
    return OK


@njit(cache=True)
def disk_env_workspace():
    """Scratch arrays for :func:`disk_env_rhs`."""
    return (np.empty((5, 5)), np.empty(5), np.empty((3, 3)), np.empty(3), np.empty(5),
            np.empty(3))


@njit(cache=True)
def disk_step_scratch():
    """Scratch for :func:`disk_env_step_into`: (layer workspace, k1-k4, stage state, torque,
    last torque, state)."""
    return (disk_env_workspace(), np.empty(13), np.empty(13), np.empty(13), np.empty(13),
            np.empty(13), np.empty(3), np.empty(3), np.empty(13))


@njit(cache=True)
def disk_env_step(y, mode, act, pp, mp, pn, mn, tau_max, omega_max, psi_min, dist, dt, h_max,
                  angle_step):
    """One control interval (RK4, substep rule of :mod:`nonholo_envs.sim`).

    Returns (y_new, status, torque applied at the start of the last substep, n_substeps).
    """
    scratch = disk_step_scratch()
    status, n = disk_env_step_into(y, mode, act, pp, mp, pn, mn, tau_max, omega_max, psi_min,
                                   dist, dt, h_max, angle_step, scratch)
    return scratch[8].copy(), status, scratch[7].copy(), n


# inline="always": called across a function boundary from a prange body (the batch kernels of
# envs/vector.py) the same loop ran 2-2.5x slower (measured on the crane, 2 cores)
@njit(cache=True, inline="always")
def disk_env_step_into(y0, mode, act, pp, mp, pn, mn, tau_max, omega_max, psi_min, dist, dt,
                       h_max, angle_step, scratch):
    """:func:`disk_env_step` into preallocated ``scratch`` (:func:`disk_step_scratch`): the new
    state lands in ``scratch[8]``, the last torque in ``scratch[7]``; returns (status, n)."""
    ws, k1, k2, k3, k4, yt, tau, tau_last, y = scratch
    n = substep_count(dt, disk_omega_max(y0), h_max, angle_step)
    if n > MAX_SUBSTEPS:
        return SUBSTEP_LIMIT, n
    for i in range(13):
        y[i] = y0[i]
    for i in range(3):
        tau_last[i] = 0.0
    args = (mode, act, pp, mp, pn, mn, tau_max, omega_max, psi_min, dist)
    return rk4_substeps(_disk_env_stage, 0.0, y, n, dt / n, args, (ws, tau, tau_last), k1, k2,
                        k3, k4, yt, True), n


@njit(cache=True, inline="always")
def _disk_env_stage(t, y, args, dy, ws, substep, stage):
    """:func:`disk_env_rhs` as :func:`~nonholo_envs.sim.rk4_substeps` calls it; the torque of
    each substep's first stage is kept (the last one is the step's ``info["torque"]``)."""
    mode, act, pp, mp, pn, mn, tau_max, omega_max, psi_min, dist = args
    layer_ws, tau, tau_last = ws
    status = disk_env_rhs(y, mode, act, pp, mp, pn, mn, tau_max, omega_max, psi_min, dist, dy,
                          tau, layer_ws)
    if stage == 0 and status == OK:
        for i in range(3):
            tau_last[i] = tau[i]
    return status


@njit(cache=True)
def disk_env_derivative(y, mode, act, pp, mp, pn, mn, tau_max, omega_max, psi_min, dist):
    """(d y/dt, torque, status) of the augmented disk state, for reference integrators."""
    dy = np.empty(13)
    tau = np.empty(3)
    st = disk_env_rhs(y, mode, act, pp, mp, pn, mn, tau_max, omega_max, psi_min, dist, dy, tau,
                      disk_env_workspace())
    return dy, tau, st


@njit(cache=True, inline="always")
def crane_env_rhs(y, mode, act, pp, mp, pn, mn, u_max, beta, dy, u, v, ws_nom, ws_plant):
    """d/dt of the augmented crane state under the action mode; returns a status code."""
    q = y[0:3]
    qd = y[3:6]
    dv0 = 0.0
    dv1 = 0.0
    if mode == CRANE_TORQUE:
        u[0] = act[0]
        u[1] = act[1]
    else:
        if mode == CRANE_V:
            v[0] = act[0]
            v[1] = act[1]
        else:
            v[0] = y[6]
            v[1] = y[7]
            dv0, dv1 = layers.command_filter(v, act, beta)
        if not layers.inverse_dynamics_v(mn, q, qd, v, pn, u, ws_nom):
            return SINGULAR_LAYER
    for i in range(2):
        u[i] = clip_torque(u[i], u_max[i])
    qdd = ws_plant
    if not kernels.crane_accelerations(mp, q, qd, u, pp, qdd[0], qdd[1]):
        return FAILED
    for i in range(3):
        dy[i] = y[3 + i]
        dy[3 + i] = qdd[0][i]
    dy[6] = dv0
    dy[7] = dv1
    return OK


@njit(cache=True)
def crane_env_workspace():
    """Scratch arrays for :func:`crane_env_rhs`: (nominal layer, plant)."""
    return kernels.crane_reduced_workspace(), (np.empty(3), kernels.crane_reduced_workspace())


@njit(cache=True)
def crane_step_scratch():
    """Scratch for :func:`crane_env_step_into`: (layer and plant workspaces, k1-k4, stage state,
    u, v, last torques, state)."""
    ws_nom, ws_plant = crane_env_workspace()
    return (ws_nom, ws_plant, np.empty(8), np.empty(8), np.empty(8), np.empty(8), np.empty(8),
            np.empty(2), np.empty(2), np.empty(2), np.empty(8))


@njit(cache=True)
def crane_env_step(y, mode, act, pp, mp, pn, mn, u_max, beta, dt, h_max, angle_step):
    """One control interval of the crane; returns (y_new, status, last torques, n_substeps)."""
    scratch = crane_step_scratch()
    status, n = crane_env_step_into(y, mode, act, pp, mp, pn, mn, u_max, beta, dt, h_max,
                                    angle_step, scratch)
    return scratch[10].copy(), status, scratch[9].copy(), n


@njit(cache=True, inline="always")  # see disk_env_step_into
def crane_env_step_into(y0, mode, act, pp, mp, pn, mn, u_max, beta, dt, h_max, angle_step,
                        scratch):
    """:func:`crane_env_step` into preallocated ``scratch`` (:func:`crane_step_scratch`): the
    new state lands in ``scratch[10]``, the last torques in ``scratch[9]``; returns
    (status, n)."""
    ws_nom, ws_plant, k1, k2, k3, k4, yt, u, v, u_last, y = scratch
    n = substep_count(dt, crane_omega_max(y0), h_max, angle_step)
    if n > MAX_SUBSTEPS:
        return SUBSTEP_LIMIT, n
    for i in range(8):
        y[i] = y0[i]
    u_last[0] = 0.0
    u_last[1] = 0.0
    args = (mode, act, pp, mp, pn, mn, u_max, beta)
    return rk4_substeps(_crane_env_stage, 0.0, y, n, dt / n, args,
                        (ws_nom, ws_plant, u, v, u_last), k1, k2, k3, k4, yt, True), n


@njit(cache=True, inline="always")
def _crane_env_stage(t, y, args, dy, ws, substep, stage):
    """:func:`crane_env_rhs` as :func:`~nonholo_envs.sim.rk4_substeps` calls it; the torques
    of each substep's first stage are kept."""
    mode, act, pp, mp, pn, mn, u_max, beta = args
    ws_nom, ws_plant, u, v, u_last = ws
    status = crane_env_rhs(y, mode, act, pp, mp, pn, mn, u_max, beta, dy, u, v, ws_nom,
                           ws_plant)
    if stage == 0 and status == OK:
        u_last[0] = u[0]
        u_last[1] = u[1]
    return status


@njit(cache=True)
def crane_env_derivative(y, mode, act, pp, mp, pn, mn, u_max, beta):
    """(d y/dt, torques, status) of the augmented crane state, for reference integrators."""
    dy = np.empty(8)
    u = np.empty(2)
    v = np.empty(2)
    ws_nom, ws_plant = crane_env_workspace()
    st = crane_env_rhs(y, mode, act, pp, mp, pn, mn, u_max, beta, dy, u, v, ws_nom, ws_plant)
    return dy, u, st
