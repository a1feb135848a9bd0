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


class PlantPair(NamedTuple):
    """The plant an env integrates and the nominal model its inverse-dynamics layer inverts:
    the ``kernel_params`` and ``kernel_model`` of each (a batch holds one row of parameters
    per env, with one model code for all)."""

    params: np.ndarray
    model: int
    nominal_params: np.ndarray
    nominal_model: int


def plant_pair(plant, nominal) -> PlantPair:
    """:class:`PlantPair` of an env's ``plant`` and ``nominal`` model (compiled plants)."""
    return PlantPair(plant.kernel_params, plant.kernel_model, nominal.kernel_params,
                     nominal.kernel_model)


@njit(cache=True, inline="always")
def plant_row(plants, i):
    """Env ``i``'s :class:`PlantPair` from a batch's (parameters one row per env)."""
    return PlantPair(plants.params[i], plants.model, plants.nominal_params[i],
                     plants.nominal_model)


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


class Interval(NamedTuple):
    """A control interval's length ``dt`` (s) and the substep rule that cuts it
    (:class:`~nonholo_envs.sim.SubstepRule`'s fields)."""

    dt: float
    h_max: float
    angle_step: float
    omega_ref: float
    taper: float


def control_interval(dt: float, rule) -> Interval:
    """:class:`Interval` of length ``dt`` under the :class:`~nonholo_envs.sim.SubstepRule`
    ``rule``."""
    return Interval(float(dt), *rule.fields)


class DiskScratch(NamedTuple):
    """Preallocated arrays of one disk control interval (:func:`disk_env_step_into`).

    In a ``prange`` body numba loses a store ``bundle.field[i] = x`` into an array reached
    through a NamedTuple (numba issues #5872, #7135, #10338); binding the array to a name
    first (``a = bundle.field; a[i] = x``) stores.  The kernels here and in
    :mod:`~nonholo_envs.envs.vector` and :mod:`~nonholo_envs.envs._lanes` only write that way,
    and the batch tests compare every output with the single env's.
    """

    layer: tuple  # the workspace of :func:`disk_env_rhs`
    k1: np.ndarray  # RK4 stage derivatives (13 each)
    k2: np.ndarray
    k3: np.ndarray
    k4: np.ndarray
    yt: np.ndarray  # RK4 stage state (13)
    tau: np.ndarray  # actuator torque at the stage (3)
    tau_last: np.ndarray  # torque at the start of the last substep (3): info["torque"]
    y: np.ndarray  # the state, new after the interval (13)


class CraneScratch(NamedTuple):
    """Preallocated arrays of one crane control interval (:func:`crane_env_step_into`)."""

    layer: tuple  # nominal reduced-model workspace of the layer (6.20)
    plant: tuple  # the plant's accelerations and reduced-model workspace
    k1: np.ndarray  # (8 each), as in DiskScratch
    k2: np.ndarray
    k3: np.ndarray
    k4: np.ndarray
    yt: np.ndarray
    u: np.ndarray  # wheel torques at the stage (2)
    v: np.ndarray  # the command v at the stage (2)
    u_last: np.ndarray  # wheel torques at the start of the last substep (2)
    y: np.ndarray  # the state, new after the interval (8)


class BatchOutputs(NamedTuple):
    """What a batch kernel writes per env: new state, status, last torque, substep count."""

    state: np.ndarray
    status: np.ndarray
    torque: np.ndarray
    substeps: np.ndarray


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
def same_values(a, b):
    """Whether the parameter rows ``a`` and ``b`` hold the same values."""
    if a.shape[0] != b.shape[0]:
        return False
    for i in range(a.shape[0]):
        if a[i] != b[i]:
            return False
    return True


@njit(cache=True, inline="always")
def disk_env_rhs(y, act, dist, plants, actuation, dy, tau, ws):
    """d/dt of the augmented disk state under the action mode; returns a status code.

    ``act``: the physical action; ``plants``: :class:`PlantPair`; ``actuation``:
    :class:`DiskActuation`.  ``tau`` receives the actuator torque (layer output after the
    limits); the plant is driven by ``tau + dist`` (``dist``: an external torque disturbance,
    zeros for none).
    """
    M, h, Om, F, qdd, uvec = ws
    mode = actuation.mode
    pn = plants.nominal_params
    q = y[0:5]
    qd = y[5:10]
    du3 = 0.0
    built = False  # M, h of the plant at this state are in the workspace
    if mode == DISK_TORQUE:
        for i in range(3):
            tau[i] = act[i]
    else:
        if mode == DISK_U:
            for i in range(3):
                uvec[i] = act[i]
        else:
            if abs(qd[2]) < actuation.psi_min:
                return SINGULAR_LAYER
            du3, u2 = layers.auxiliary_nu(pn[0], q[1], qd[1], qd[2], y[12], act[1], act[2])
            uvec[0] = act[0]
            uvec[1] = u2
            uvec[2] = y[12]
        if not layers.inverse_dynamics_u(plants.nominal_model, q, qd, uvec, pn, tau, M, h, Om,
                                          F):
            return SINGULAR_LAYER
        # the layer built the nominal model's M, h at this state: the plant's, bit for bit,
        # when the plant is the nominal model (no randomisation, no Table 5.1 case)
        built = plants.model == plants.nominal_model and same_values(plants.params, pn)
    _limit(tau, actuation.tau_max, actuation.omega_max, qd)
    for i in range(3):
        uvec[i] = tau[i] + dist[i]
    if built:
        ok = kernels.disk_rhs_of(y[0:12], uvec, plants.params, dy[0:12], M, h, qdd)
    else:
        ok = kernels.disk_rhs(y[0:12], uvec, plants.params, plants.model, dy[0:12], M, h, qdd)
    if not ok:
        return FAILED
    dy[12] = du3
    return OK


@njit(cache=True, inline="always")
def disk_env_workspace():
    """Scratch arrays for :func:`disk_env_rhs`."""
    return (np.empty((5, 5)), np.empty(5), np.empty((3, 3)), np.empty(3), np.empty(5),
            np.empty(3))


# inline="always": arrays allocated in the function that uses them let LLVM keep a control
# interval's stage arithmetic in registers; allocated behind a call, the crane's interval ran
# 15-25% slower (measured in one process, interleaved)
@njit(cache=True, inline="always")
def disk_step_scratch():
    """:class:`DiskScratch` for :func:`disk_env_step_into`."""
    return DiskScratch(disk_env_workspace(), np.empty(13), np.empty(13), np.empty(13),
                       np.empty(13), np.empty(13), np.empty(3), np.empty(3), np.empty(13))


@njit(cache=True)
def disk_env_step(y, act, dist, plants, actuation, interval):
    """One control interval (RK4, substep rule of :mod:`nonholo_envs.sim`) from state ``y``
    under the physical action ``act`` and torque disturbance ``dist`` (:class:`PlantPair`,
    :class:`DiskActuation`, :class:`Interval`).

    Returns (y_new, status, torque applied at the start of the last substep, n_substeps).

    The bundles may be plain tuples of their fields in order (what the single env passes:
    numba's dispatcher types a plain tuple in C, a NamedTuple in Python, 1.1 against 3.6 us a
    call measured here).
    """
    plants, actuation = PlantPair(*plants), DiskActuation(*actuation)
    scratch = disk_step_scratch()
    status, n = disk_env_step_into(y, act, dist, plants, actuation, Interval(*interval),
                                   scratch)
    return scratch.y.copy(), status, scratch.tau_last.copy(), n


# inline="always": called across a function boundary from a prange body (the batch kernels of
# envs/vector.py) the same loop ran 2-2.5x slower (measured on the crane, 2 cores)
@njit(cache=True, inline="always")
def disk_env_step_into(y0, act, dist, plants, actuation, interval, scratch):
    """:func:`disk_env_step` into preallocated ``scratch`` (:class:`DiskScratch`): the new
    state lands in ``scratch.y``, the last torque in ``scratch.tau_last``; returns
    (status, n)."""
    dt = interval.dt
    n = substep_count(dt, disk_omega_max(y0), interval.h_max, interval.angle_step,
                      interval.omega_ref, interval.taper)
    if n > MAX_SUBSTEPS:
        return SUBSTEP_LIMIT, n
    y = scratch.y  # arrays bound before writing: see the note on numba at DiskScratch
    tau_last = scratch.tau_last
    for i in range(13):
        y[i] = y0[i]
    for i in range(3):
        tau_last[i] = 0.0
    return rk4_substeps(_disk_env_stage, 0.0, y, n, dt / n, (act, dist, plants, actuation),
                        (scratch.layer, scratch.tau, tau_last), scratch.k1, scratch.k2,
                        scratch.k3, scratch.k4, scratch.yt, True, 13), n


# not inlined: written out four times by rk4_substeps, the inlined layer and plant made the
# first step of a fresh install compile for 79 s (CPU, 2-core Xeon); called, 16 s, with a
# control interval's cost unchanged within the noise (-4% to +5% by mode, interleaved runs)
@njit(cache=True)
def _disk_env_stage(t, y, args, dy, ws, substep, stage):
    """:func:`disk_env_rhs` as :func:`~nonholo_envs.sim.rk4_substeps` calls it; the torque of
    each substep's first stage is kept (the last one is the step's ``info["torque"]``)."""
    act, dist, plants, actuation = args
    layer_ws, tau, tau_last = ws
    status = disk_env_rhs(y, act, dist, plants, actuation, dy, tau, layer_ws)
    if stage == 0 and status == OK:
        for i in range(3):
            tau_last[i] = tau[i]
    return status


@njit(cache=True)
def disk_env_derivative(y, act, dist, plants, actuation):
    """(d y/dt, torque, status) of the augmented disk state, for reference integrators."""
    dy = np.empty(13)
    tau = np.empty(3)
    st = disk_env_rhs(y, act, dist, plants, actuation, dy, tau, disk_env_workspace())
    return dy, tau, st


@njit(cache=True, inline="always")
def crane_env_rhs(y, act, plants, actuation, dy, u, v, ws_nom, ws_plant):
    """d/dt of the augmented crane state under the action mode (:class:`PlantPair`,
    :class:`CraneActuation`); returns a status code."""
    mode = actuation.mode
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
            dv0, dv1 = layers.command_filter(v, act, actuation.beta)
        if not layers.inverse_dynamics_v(plants.nominal_model, q, qd, v, plants.nominal_params,
                                          u, ws_nom):
            return SINGULAR_LAYER
    for i in range(2):
        u[i] = clip_torque(u[i], actuation.u_max[i])
    qdd = ws_plant
    if not kernels.crane_accelerations(plants.model, q, qd, u, plants.params, qdd[0], qdd[1]):
        return FAILED
    for i in range(3):
        dy[i] = y[3 + i]
        dy[3 + i] = qdd[0][i]
    dy[6] = dv0
    dy[7] = dv1
    return OK


@njit(cache=True, inline="always")
def crane_env_workspace():
    """Scratch arrays for :func:`crane_env_rhs`: (nominal layer, plant)."""
    return kernels.crane_reduced_workspace(), (np.empty(3), kernels.crane_reduced_workspace())


@njit(cache=True, inline="always")  # allocated where it is used: see disk_step_scratch
def crane_step_scratch():
    """:class:`CraneScratch` for :func:`crane_env_step_into`."""
    ws_nom, ws_plant = crane_env_workspace()
    return CraneScratch(ws_nom, ws_plant, np.empty(8), np.empty(8), np.empty(8), np.empty(8),
                        np.empty(8), np.empty(2), np.empty(2), np.empty(2), np.empty(8))


@njit(cache=True)
def crane_env_step(y, act, plants, actuation, interval):
    """One control interval of the crane (see :func:`disk_env_step`); returns (y_new, status,
    last torques, n_substeps); the bundles may be plain tuples, as there."""
    plants, actuation = PlantPair(*plants), CraneActuation(*actuation)
    scratch = crane_step_scratch()
    status, n = crane_env_step_into(y, act, plants, actuation, Interval(*interval), scratch)
    return scratch.y.copy(), status, scratch.u_last.copy(), n


@njit(cache=True, inline="always")  # see disk_env_step_into
def crane_env_step_into(y0, act, plants, actuation, interval, scratch):
    """:func:`crane_env_step` into preallocated ``scratch`` (:class:`CraneScratch`): the new
    state lands in ``scratch.y``, the last torques in ``scratch.u_last``; returns
    (status, n)."""
    dt = interval.dt
    n = substep_count(dt, crane_omega_max(y0), interval.h_max, interval.angle_step,
                      interval.omega_ref, interval.taper)
    if n > MAX_SUBSTEPS:
        return SUBSTEP_LIMIT, n
    y = scratch.y  # see the note at DiskScratch
    u_last = scratch.u_last
    for i in range(8):
        y[i] = y0[i]
    u_last[0] = 0.0
    u_last[1] = 0.0
    return rk4_substeps(_crane_env_stage, 0.0, y, n, dt / n, (act, plants, actuation),
                        (scratch.layer, scratch.plant, scratch.u, scratch.v, u_last),
                        scratch.k1, scratch.k2, scratch.k3, scratch.k4, scratch.yt, True, 13), n


# not inlined, as _disk_env_stage: the crane's first step compiled for 38 s (CPU), now 8 s,
# a control interval's cost unchanged within the noise (interleaved runs)
@njit(cache=True)
def _crane_env_stage(t, y, args, dy, ws, substep, stage):
    """:func:`crane_env_rhs` as :func:`~nonholo_envs.sim.rk4_substeps` calls it; the torques
    of each substep's first stage are kept."""
    act, plants, actuation = args
    ws_nom, ws_plant, u, v, u_last = ws
    status = crane_env_rhs(y, act, plants, actuation, dy, u, v, ws_nom, ws_plant)
    if stage == 0 and status == OK:
        u_last[0] = u[0]
        u_last[1] = u[1]
    return status


@njit(cache=True)
def crane_env_derivative(y, act, plants, actuation):
    """(d y/dt, torques, status) of the augmented crane state, for reference integrators."""
    dy = np.empty(8)
    u = np.empty(2)
    v = np.empty(2)
    ws_nom, ws_plant = crane_env_workspace()
    st = crane_env_rhs(y, act, plants, actuation, dy, u, v, ws_nom, ws_plant)
    return dy, u, st
