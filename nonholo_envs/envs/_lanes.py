"""SIMD lane kernels: a control interval of ``LANES`` envs at once, for both plants.

The scalar kernels (:func:`nonholo_envs.envs._stepping.disk_env_step_into`,
:func:`~nonholo_envs.envs._stepping.crane_env_step_into`) advance one env; called per env from
a ``prange`` loop, each core does one env's arithmetic at a time and the vector units idle.
Here a block of ``LANES`` envs is laid out component by component (structure of arrays) in
one flat buffer with compile-time row offsets, and every RK4 stage is a loop over the lanes
whose body is the *same* scalar arithmetic the scalar kernels inline (the generated
``mass_bias_terms`` / ``mass_bias_input_terms``, :func:`~nonholo_envs.plants._kernels.
disk_mass_schur`, :func:`~nonholo_envs.plants._kernels.crane_reduce_terms`,
:func:`~nonholo_envs.plants._kernels.crane_qdd_terms`, the layers' ``*_terms`` functions of
:mod:`nonholo_envs.inverse_dynamics` and the limits of :mod:`~nonholo_envs.envs._stepping`),
so LLVM's loop vectorizer runs it 4 lanes per instruction.  Without fast-math the vector
instructions round exactly as the scalar ones: a lane's result is bit for bit the scalar
kernel's (tested).

What the lanes do not handle they hand back: a lane whose layer turns singular, whose solve
leaves the fast path, or whose state turns non-finite is flagged and its whole control
interval is recomputed by the scalar kernel, which then decides its status exactly as a
single env does.  Only the exact plant with the exact nominal model has lanes
(``model = nominal_model = EXACT``); :mod:`nonholo_envs.envs.vector` uses the scalar kernels
otherwise.

Envs are sorted by substep count before they are cut into blocks, so a block's lanes mostly
share one count; a lane with fewer substeps than its block's largest idles (masked) for the
rest.

The single envs run the same arithmetic on a one-lane buffer (:func:`disk_step_one`,
:func:`crane_step_one`): every lane function takes the buffer's lane count ``L`` as an
argument, and the loops that call them are written once (``_disk_stage_of``,
``_after_stage_of``, ...) and compiled twice, for ``L = LANES`` and ``L = 1``, each with its
count a constant.  On one lane nothing is vectorised, but the scalars stay in registers and
the mass matrix is solved through its structure: a control interval cost 3.4-3.5x less than
the scalar kernel's (disk) and 6.7-7.1x less (crane), measured in one process, interleaved,
on random-action episodes; the result is bit for bit the same (tested).
"""

# ruff: noqa: N803, N806
from __future__ import annotations

from math import cos, sin

import numpy as np
from numba import njit, prange

from nonholo_envs import inverse_dynamics as layers
from nonholo_envs.envs import _stepping as stepping
from nonholo_envs.plants import _crane_generated as crane_gen  # the terms' index constants
from nonholo_envs.plants import _disk_generated as disk_gen
from nonholo_envs.plants import _kernels as kernels
from nonholo_envs.plants._crane_generated import mass_bias_input_terms
from nonholo_envs.plants._disk_generated import mass_bias_terms
from nonholo_envs.sim import (
    MAX_SUBSTEPS,
    crane_omega_max,
    disk_omega_max,
    rk4_stage_state,
    rk4_update,
    rk4_weight_sum,
    substep_count,
)

LANES = 32  # envs per block: the vector loops' trip count (a compile-time constant); 32
# rather than 64 so that N = 64 envs (the training default) still fill both cores

DISK, CRANE = 0, 1

# rows of a block's buffer (each row: LANES values, one per env).  All offsets are constants,
# so that the vectorizer sees that loads and stores of different rows never overlap.  Sized
# for the disk; the crane leaves the rows it does not need at zero (state 8, parameters 10,
# action and torque 2, trig 4).
_Y = 0  # current state (13)
_YT = 13  # RK4 stage state (13), the input of every right-hand side
_KD = 26  # derivative at the stage state (13), the output of every right-hand side
_ACC = 39  # k1 + 2 k2 + 2 k3, accumulated in the scalar kernel's order (13)
_ACT = 52  # physical action (3)
_P = 55  # plant parameters (14)
_PN = 69  # nominal parameters (14)
_DIST = 83  # torque disturbance (3)
_TRIG = 86  # disk: sin, cos of theta, phi, alpha1, alpha2; crane: of alpha, theta/2 (8)
_TAU = 94  # actuator torque at the stage (3)
_TAU_LAST = 97  # torque at the start of the last substep (3)
_HS = 100  # substep length
_NSUB = 101  # substep count
_BAD = 102  # 1.0: hand this lane to the scalar kernel
_ROWS = 103

_BIG = 1.7976931348623157e308  # largest double: |v| <= _BIG is False for inf and NaN


@njit(cache=True, inline="always")
def _disk_trig(B, L, ln):
    """sin and cos of the disk's angles at lane ``ln``'s stage state (libm)."""
    th = B[_YT * L + ln]
    ph = B[(_YT + 1) * L + ln]
    a1 = B[(_YT + 3) * L + ln]
    a2 = B[(_YT + 4) * L + ln]
    B[_TRIG * L + ln] = sin(th)
    B[(_TRIG + 1) * L + ln] = cos(th)
    B[(_TRIG + 2) * L + ln] = sin(ph)
    B[(_TRIG + 3) * L + ln] = cos(ph)
    B[(_TRIG + 4) * L + ln] = sin(a1)
    B[(_TRIG + 5) * L + ln] = cos(a1)
    B[(_TRIG + 6) * L + ln] = sin(a2)
    B[(_TRIG + 7) * L + ln] = cos(a2)


@njit(cache=True, inline="always")
def _disk_terms(B, L, ln, prow, s_th, c_th, s_a1, c_a1, s_a2, c_a2, th_d, ph_d, ps_d, a1_d,
                a2_d):
    """M, h of (2.60) for lane ``ln`` with the parameters in rows ``prow``.."""
    return mass_bias_terms(
        c_a1, c_a2, c_th, s_a1, s_a2, s_th, th_d, ph_d, ps_d, a1_d, a2_d,
        B[prow * L + ln], B[(prow + 1) * L + ln], B[(prow + 2) * L + ln],
        B[(prow + 3) * L + ln], B[(prow + 4) * L + ln], B[(prow + 5) * L + ln],
        B[(prow + 6) * L + ln], B[(prow + 7) * L + ln], B[(prow + 8) * L + ln],
        B[(prow + 9) * L + ln], B[(prow + 10) * L + ln], B[(prow + 11) * L + ln],
        B[(prow + 12) * L + ln], B[(prow + 13) * L + ln])


@njit(cache=True, inline="always")
def _disk_rhs_lane(B, L, ln, mode, nominal, sub, tm0, tm1, tm2, om1, om2, psi_min):
    """:func:`~nonholo_envs.envs._stepping.disk_env_rhs` of lane ``ln``: the stage state's
    derivative to ``_KD``, the torque to ``_TAU``; flags the lane where the scalar kernel
    would leave its fast path.  ``sub`` is the substep index (lanes past
    their count are idle and never flagged).  ``nominal`` (a constant): every lane's plant
    is its nominal model, so the layer's M, h are the plant's, bit for bit (as in the
    scalar kernel)."""
    th_d = B[(_YT + 5) * L + ln]
    ph_d = B[(_YT + 6) * L + ln]
    ps_d = B[(_YT + 7) * L + ln]
    a1_d = B[(_YT + 8) * L + ln]
    a2_d = B[(_YT + 9) * L + ln]
    u3 = B[(_YT + 12) * L + ln]
    s_th = B[_TRIG * L + ln]
    c_th = B[(_TRIG + 1) * L + ln]
    s_ph = B[(_TRIG + 2) * L + ln]
    c_ph = B[(_TRIG + 3) * L + ln]
    s_a1 = B[(_TRIG + 4) * L + ln]
    c_a1 = B[(_TRIG + 5) * L + ln]
    s_a2 = B[(_TRIG + 6) * L + ln]
    c_a2 = B[(_TRIG + 7) * L + ln]
    act0 = B[_ACT * L + ln]
    act1 = B[(_ACT + 1) * L + ln]
    act2 = B[(_ACT + 2) * L + ln]
    bad = False
    du3 = 0.0
    if mode == stepping.DISK_TORQUE:
        t0 = act0
        t1 = act1
        t2 = act2
    else:
        if mode == stepping.DISK_U:
            v0 = act0
            v1 = act1
            v2 = act2
        else:
            bad = bad | (abs(ps_d) < psi_min)
            du3, v1 = layers.auxiliary_nu_terms(B[_PN * L + ln], s_ph, c_ph, ph_d, ps_d, u3,
                                                act1, act2)
            v0 = act0
            v2 = u3
        bad = bad | (abs(s_th) < 1e-12)
        n = _disk_terms(B, L, ln, _PN, s_th, c_th, s_a1, c_a1, s_a2, c_a2, th_d, ph_d, ps_d, a1_d,
                        a2_d)
        o01, o02, o10, o11, o20, o21, o22, f0, f1, f2 = layers.omega_F_terms(
            n[disk_gen.M00], n[disk_gen.M01], n[disk_gen.M11], n[disk_gen.M12],
            n[disk_gen.M22], n[disk_gen.M33], n[disk_gen.M44], n[disk_gen.H0], n[disk_gen.H1],
            n[disk_gen.H2], n[disk_gen.H3], n[disk_gen.H4], s_th)
        t0, t1, t2 = layers.gamma_terms(o01, o02, o10, o11, o20, o21, o22, f0, f1, f2, v0, v1, v2)
    t0 = stepping.clip_torque(t0, tm0)
    t1 = stepping.rotor_speed_cut(stepping.clip_torque(t1, tm1), a1_d, om1)
    t2 = stepping.rotor_speed_cut(stepping.clip_torque(t2, tm2), a2_d, om2)
    if nominal and mode != stepping.DISK_TORQUE:
        m = n
    else:
        m = _disk_terms(B, L, ln, _P, s_th, c_th, s_a1, c_a1, s_a2, c_a2, th_d, ph_d, ps_d, a1_d,
                        a2_d)
    b2 = (t0 + B[_DIST * L + ln]) - m[disk_gen.H2]
    b3 = (t1 + B[(_DIST + 1) * L + ln]) - m[disk_gen.H3]
    b4 = (t2 + B[(_DIST + 2) * L + ln]) - m[disk_gen.H4]
    ok, x0, x1, x2, x3, x4 = kernels.disk_mass_schur(
        m[disk_gen.M00], m[disk_gen.M01], m[disk_gen.M03], m[disk_gen.M11], m[disk_gen.M12],
        m[disk_gen.M14], m[disk_gen.M22], m[disk_gen.M33], m[disk_gen.M44],
        -m[disk_gen.H0], -m[disk_gen.H1], b2, b3, b4)
    bad = bad | (not ok)
    a = B[_P * L + ln]
    for i in range(5):
        B[(_KD + i) * L + ln] = B[(_YT + 5 + i) * L + ln]
    B[(_KD + 5) * L + ln] = x0
    B[(_KD + 6) * L + ln] = x1
    B[(_KD + 7) * L + ln] = x2
    B[(_KD + 8) * L + ln] = x3
    B[(_KD + 9) * L + ln] = x4
    B[(_KD + 10) * L + ln] = a * ps_d * s_ph
    B[(_KD + 11) * L + ln] = -a * ps_d * c_ph
    B[(_KD + 12) * L + ln] = du3
    B[_TAU * L + ln] = t0
    B[(_TAU + 1) * L + ln] = t1
    B[(_TAU + 2) * L + ln] = t2
    _flag(B, L, ln, sub, bad)


@njit(cache=True, inline="always")
def _flag(B, L, ln, sub, bad):
    """Mark lane ``ln`` for the scalar kernel if ``bad`` while it is still in its substeps."""
    active = sub < B[_NSUB * L + ln]
    B[_BAD * L + ln] = 1.0 if bad & active else B[_BAD * L + ln]


@njit(cache=True, inline="always")
def _disk_stage_of(B, L, mode, sub, C, nominal):
    """The disk's right-hand side at each of the ``L`` lanes' stage states: trig, then the
    vectorised arithmetic (a loop per action mode and, in the layer's modes, per
    ``nominal``: see :func:`block_is_nominal`; so that both are constants in each loop).
    ``C``: (tau_max (3), omega_max (2), psi_min)."""
    tm0, tm1, tm2, om1, om2, psi_min = C[0], C[1], C[2], C[3], C[4], C[5]
    for ln in range(L):
        _disk_trig(B, L, ln)
    if mode == stepping.DISK_TORQUE:
        for ln in range(L):
            _disk_rhs_lane(B, L, ln, stepping.DISK_TORQUE, False, sub, tm0, tm1, tm2, om1, om2,
                           psi_min)
    elif mode == stepping.DISK_U and nominal:
        for ln in range(L):
            _disk_rhs_lane(B, L, ln, stepping.DISK_U, True, sub, tm0, tm1, tm2, om1, om2,
                           psi_min)
    elif mode == stepping.DISK_U:
        for ln in range(L):
            _disk_rhs_lane(B, L, ln, stepping.DISK_U, False, sub, tm0, tm1, tm2, om1, om2,
                           psi_min)
    elif nominal:
        for ln in range(L):
            _disk_rhs_lane(B, L, ln, stepping.DISK_NU, True, sub, tm0, tm1, tm2, om1, om2,
                           psi_min)
    else:
        for ln in range(L):
            _disk_rhs_lane(B, L, ln, stepping.DISK_NU, False, sub, tm0, tm1, tm2, om1, om2,
                           psi_min)


@njit(cache=True, error_model="numpy")
def _disk_stage(B, mode, sub, C, nominal=False):
    """:func:`_disk_stage_of` for a block of ``LANES`` envs."""
    _disk_stage_of(B, LANES, mode, sub, C, nominal)


@njit(cache=True, error_model="numpy")
def _disk_stage_one(B, mode, sub, C, nominal=False):
    """:func:`_disk_stage_of` for one env (the single env's control interval)."""
    _disk_stage_of(B, 1, mode, sub, C, nominal)


@njit(cache=True, inline="always")
def _crane_trig(B, L, ln):
    """sin and cos of the crane's alpha and theta/2 at lane ``ln``'s stage state."""
    half = 0.5 * B[(_YT + 1) * L + ln]
    al = B[(_YT + 2) * L + ln]
    B[_TRIG * L + ln] = sin(al)
    B[(_TRIG + 1) * L + ln] = cos(al)
    B[(_TRIG + 2) * L + ln] = sin(half)
    B[(_TRIG + 3) * L + ln] = cos(half)


@njit(cache=True, inline="always")
def _crane_terms(B, L, ln, prow, s_al, c_al, s_h, c_h, x_d, th_d, al_d):
    """M, h, B of the crane for lane ``ln`` with the parameters in rows ``prow``.."""
    return mass_bias_input_terms(
        c_al, c_h, s_al, s_h, x_d, th_d, al_d,
        B[prow * L + ln], B[(prow + 1) * L + ln], B[(prow + 2) * L + ln],
        B[(prow + 3) * L + ln], B[(prow + 4) * L + ln], B[(prow + 5) * L + ln],
        B[(prow + 6) * L + ln], B[(prow + 7) * L + ln], B[(prow + 8) * L + ln],
        B[(prow + 9) * L + ln])


@njit(cache=True, inline="always")
def _crane_reduce(m):
    """:func:`~nonholo_envs.plants._kernels.crane_reduce_terms` of the entries of M and h in
    ``m`` (a :func:`_crane_terms` result): (n00, n01, n10, n11, f0, f1, H0, H1, H2)."""
    return kernels.crane_reduce_terms(
        m[crane_gen.M00], m[crane_gen.M01], m[crane_gen.M02], m[crane_gen.M11], m[crane_gen.M12],
        m[crane_gen.M22], m[crane_gen.H0], m[crane_gen.H1], m[crane_gen.H2])


@njit(cache=True, inline="always")
def _crane_rhs_lane(B, L, ln, mode, sub, um0, um1, be0, be1):
    """:func:`~nonholo_envs.envs._stepping.crane_env_rhs` of lane ``ln`` (see
    :func:`_disk_rhs_lane`)."""
    x_d = B[(_YT + 3) * L + ln]
    th_d = B[(_YT + 4) * L + ln]
    al_d = B[(_YT + 5) * L + ln]
    s_al = B[_TRIG * L + ln]
    c_al = B[(_TRIG + 1) * L + ln]
    s_h = B[(_TRIG + 2) * L + ln]
    c_h = B[(_TRIG + 3) * L + ln]
    act0 = B[_ACT * L + ln]
    act1 = B[(_ACT + 1) * L + ln]
    bad = False
    dv0 = 0.0
    dv1 = 0.0
    if mode == stepping.CRANE_TORQUE:
        u0 = act0
        u1 = act1
    else:
        if mode == stepping.CRANE_V:
            v0 = act0
            v1 = act1
        else:
            v0 = B[(_YT + 6) * L + ln]
            v1 = B[(_YT + 7) * L + ln]
            dv0, dv1 = layers.command_filter_terms(v0, v1, act0, act1, be0, be1)
        n = _crane_terms(B, L, ln, _PN, s_al, c_al, s_h, c_h, x_d, th_d, al_d)
        n00, n01, n10, n11, f0, f1, _, _, _ = _crane_reduce(n)
        ok_layer, u0, u1 = layers.wheel_torques_terms(
            n00, n01, n10, n11, f0, f1, n[crane_gen.B00], n[crane_gen.B01], n[crane_gen.B10],
            n[crane_gen.B11], v0, v1)
        bad = bad | (not ok_layer)
    u0 = stepping.clip_torque(u0, um0)
    u1 = stepping.clip_torque(u1, um1)
    m = _crane_terms(B, L, ln, _P, s_al, c_al, s_h, c_h, x_d, th_d, al_d)
    n00, n01, n10, n11, f0, f1, H0, H1, H2 = _crane_reduce(m)
    ok, a0, a1, a2 = kernels.crane_qdd_terms(
        n00, n01, n10, n11, f0, f1, m[crane_gen.B00], m[crane_gen.B01], m[crane_gen.B10],
        m[crane_gen.B11], H0, H1, H2, u0, u1)
    bad = bad | (not ok)
    B[_KD * L + ln] = x_d
    B[(_KD + 1) * L + ln] = th_d
    B[(_KD + 2) * L + ln] = al_d
    B[(_KD + 3) * L + ln] = a0
    B[(_KD + 4) * L + ln] = a1
    B[(_KD + 5) * L + ln] = a2
    B[(_KD + 6) * L + ln] = dv0
    B[(_KD + 7) * L + ln] = dv1
    B[_TAU * L + ln] = u0
    B[(_TAU + 1) * L + ln] = u1
    _flag(B, L, ln, sub, bad)


@njit(cache=True, inline="always")
def _crane_stage_of(B, L, mode, sub, C):
    """The crane's right-hand side at each of the ``L`` lanes' stage states.  ``C``: (u_max
    (2), beta (2))."""
    um0, um1, be0, be1 = C[0], C[1], C[2], C[3]
    for ln in range(L):
        _crane_trig(B, L, ln)
    if mode == stepping.CRANE_TORQUE:
        for ln in range(L):
            _crane_rhs_lane(B, L, ln, stepping.CRANE_TORQUE, sub, um0, um1, be0, be1)
    elif mode == stepping.CRANE_V:
        for ln in range(L):
            _crane_rhs_lane(B, L, ln, stepping.CRANE_V, sub, um0, um1, be0, be1)
    else:
        for ln in range(L):
            _crane_rhs_lane(B, L, ln, stepping.CRANE_DELTA, sub, um0, um1, be0, be1)


@njit(cache=True, error_model="numpy")
def _crane_stage(B, mode, sub, C):
    """:func:`_crane_stage_of` for a block of ``LANES`` envs."""
    _crane_stage_of(B, LANES, mode, sub, C)


@njit(cache=True, error_model="numpy")
def _crane_stage_one(B, mode, sub, C):
    """:func:`_crane_stage_of` for one env."""
    _crane_stage_of(B, 1, mode, sub, C)


@njit(cache=True, inline="always")
def _after_stage_of(B, L, stage, sub):
    """RK4 bookkeeping of ``L`` lanes after stage 0-3 with the tableau of :func:`~nonholo_envs.sim.
    rk4_substeps` (its functions, in its order): the sum k1 + 2 k2 + 2 k3 and the next stage
    state or, after stage 3, the update of the lanes still in their substeps, whose new state
    is also the next substep's first stage state."""
    if stage < 3:
        for ln in range(L):
            h = B[_HS * L + ln]
            for i in range(13):
                kd = B[(_KD + i) * L + ln]
                B[(_ACC + i) * L + ln] = rk4_weight_sum(B[(_ACC + i) * L + ln], kd, stage)
                B[(_YT + i) * L + ln] = rk4_stage_state(B[(_Y + i) * L + ln], kd, h,
                                                            stage)
        if stage == 0:  # the torque of the substep's first stage: info["torque"]
            for ln in range(L):
                active = sub < B[_NSUB * L + ln]
                for i in range(3):
                    last = B[(_TAU_LAST + i) * L + ln]
                    B[(_TAU_LAST + i) * L + ln] = B[(_TAU + i) * L + ln] if active else last
    else:
        for ln in range(L):
            active = sub < B[_NSUB * L + ln]
            h = B[_HS * L + ln]
            finite = True
            for i in range(13):
                y = B[(_Y + i) * L + ln]
                new = rk4_update(y, B[(_ACC + i) * L + ln], B[(_KD + i) * L + ln], h)
                finite = finite & (abs(new) <= _BIG)
                new = new if active else y
                B[(_Y + i) * L + ln] = new
                B[(_YT + i) * L + ln] = new
            flag = active & (not finite)
            B[_BAD * L + ln] = 1.0 if flag else B[_BAD * L + ln]


@njit(cache=True, error_model="numpy")
def _after_stage(B, stage, sub):
    """:func:`_after_stage_of` for a block of ``LANES`` envs."""
    _after_stage_of(B, LANES, stage, sub)


@njit(cache=True, error_model="numpy")
def _after_stage_one(B, stage, sub):
    """:func:`_after_stage_of` for one env."""
    _after_stage_of(B, 1, stage, sub)


@njit(cache=True, inline="always")
def _is_nominal_of(B, L, n_params):
    """Whether each of the ``L`` lanes' plant parameters (the first ``n_params`` rows from
    ``_P``) equal its nominal model's: then the layer's M, h serve the plant too."""
    for c in range(n_params):
        for ln in range(L):
            if B[(_P + c) * L + ln] != B[(_PN + c) * L + ln]:
                return False
    return True


@njit(cache=True)
def block_is_nominal(B, n_params):
    """:func:`_is_nominal_of` for a block of ``LANES`` envs."""
    return _is_nominal_of(B, LANES, n_params)


@njit(cache=True)
def _block(B, n_max, plant, mode, C, nominal):
    """The control interval of one block's lanes (RK4, ``n_max`` substeps at most)."""
    for sub in range(n_max):
        for stage in range(4):
            if plant == DISK:
                _disk_stage(B, mode, sub, C, nominal)
            else:
                _crane_stage(B, mode, sub, C)
            _after_stage(B, stage, sub)


@njit(cache=True)
def _block_one(B, n, plant, mode, C, nominal):
    """:func:`_block` for a one-lane buffer (one env, ``n`` substeps).  Its own loop, not
    :func:`_block` with a flag: a call of the 32-lane stages from here would make a single
    env's first step compile them too."""
    for sub in range(n):
        for stage in range(4):
            if plant == DISK:
                _disk_stage_one(B, mode, sub, C, nominal)
            else:
                _crane_stage_one(B, mode, sub, C)
            _after_stage_one(B, stage, sub)


@njit(cache=True)
def order_by_substeps(plant, Y, active, dt, interval):
    """The active envs sorted by their substep count (the substep rule of
    :mod:`nonholo_envs.sim`), and those counts: (order, counts)."""
    idx = np.nonzero(active)[0]
    counts = np.empty(idx.shape[0], dtype=np.int64)
    for j in range(idx.shape[0]):
        w = disk_omega_max(Y[idx[j]]) if plant == DISK else crane_omega_max(Y[idx[j]])
        counts[j] = substep_count(dt, w, interval.h_max, interval.angle_step,
                                  interval.omega_ref, interval.taper)
    perm = np.argsort(counts, kind="mergesort")
    return idx[perm], counts[perm]


@njit(cache=True, inline="always")
def _fill_of(B, L, Y, ACT, P, PN, DIST, order, counts, lo, hi, dt):
    """Load envs ``order[lo:hi]`` (``counts``: their substep counts) into the ``L`` lanes of
    the zeroed buffer ``B``; idle padding lanes repeat the last env.  Returns the largest
    count."""
    n_max = 0
    for ln in range(L):
        j = min(lo + ln, hi - 1)
        i = order[j]
        n = counts[j] if lo + ln < hi else 0
        n_max = max(n_max, n)
        for c in range(Y.shape[1]):
            B[(_Y + c) * L + ln] = Y[i, c]
            B[(_YT + c) * L + ln] = Y[i, c]
        for c in range(ACT.shape[1]):
            B[(_ACT + c) * L + ln] = ACT[i, c]
        for c in range(DIST.shape[1]):
            B[(_DIST + c) * L + ln] = DIST[i, c]
        for c in range(P.shape[1]):
            B[(_P + c) * L + ln] = P[i, c]
            B[(_PN + c) * L + ln] = PN[i, c]
        B[_HS * L + ln] = dt / counts[j]
        B[_NSUB * L + ln] = n
    return n_max


@njit(cache=True)
def fill_block(B, Y, ACT, P, PN, DIST, order, counts, lo, hi, dt):
    """:func:`_fill_of` for a block of ``LANES`` envs."""
    return _fill_of(B, LANES, Y, ACT, P, PN, DIST, order, counts, lo, hi, dt)


@njit(cache=True)
def spread_blocks(n_blocks, n_threads):
    """The blocks in the order the parallel loop takes them: every ``n_threads``-th block from
    0, then from 1, ...  numba hands each thread a contiguous share of the loop, and the blocks
    are sorted by substep count (their cost), so that in sorted order the last thread would
    get all the dear blocks (under random actions two threads were then hardly faster than
    one); strided, every thread's share spans the whole range of costs."""
    out = np.empty(n_blocks, dtype=np.int64)
    j = 0
    for k in range(n_threads):
        for blk in range(k, n_blocks, n_threads):
            out[j] = blk
            j += 1
    return out


@njit(cache=True, parallel=True)
def _step_lanes(plant, Y, ACT, DIST, plants, mode, C, interval, active, out, handed,
                n_threads):
    """Blocks of ``LANES`` envs in parallel (``C``: the constants of the block kernels; the
    loop runs on ``n_threads`` threads, see :func:`spread_blocks`); the envs a lane hands
    back are marked in ``handed`` (their outputs are left to the scalar kernel)."""
    dt = interval.dt
    # the outputs bound by attribute before the prange loop (see _stepping.DiskScratch)
    state, status, torque, substeps = out.state, out.status, out.torque, out.substeps
    order, counts = order_by_substeps(plant, Y, active, dt, interval)
    m = order.shape[0]
    while m > 0 and counts[m - 1] > MAX_SUBSTEPS:  # sorted: the envs over the bound are last
        m -= 1
        status[order[m]] = stepping.SUBSTEP_LIMIT
        substeps[order[m]] = counts[m]
    n_blocks = (m + LANES - 1) // LANES
    order_blocks = spread_blocks(n_blocks, n_threads)
    for j in prange(n_blocks):
        blk = order_blocks[j]
        B = np.zeros(_ROWS * LANES)
        lo = blk * LANES
        hi = min(m, lo + LANES)
        n_max = fill_block(B, Y, ACT, plants.params, plants.nominal_params, DIST, order, counts,
                           lo, hi, dt)
        nominal = (plants.model == plants.nominal_model
                   and block_is_nominal(B, plants.params.shape[1]))
        _block(B, n_max, plant, mode, C, nominal)
        for ln in range(hi - lo):
            i = order[lo + ln]
            if B[_BAD * LANES + ln] != 0.0:
                handed[i] = True
            else:
                for c in range(Y.shape[1]):
                    state[i, c] = B[(_Y + c) * LANES + ln]
                for c in range(torque.shape[1]):
                    torque[i, c] = B[(_TAU_LAST + c) * LANES + ln]
                status[i] = stepping.OK
                substeps[i] = counts[lo + ln]


@njit(cache=True, inline="always")
def _store(out, i, y_new, s, last, n):
    state, status, torque, substeps = out.state, out.status, out.torque, out.substeps
    state[i] = y_new
    status[i] = s
    torque[i] = last
    substeps[i] = n


@njit(cache=True)
def has_lanes(model, nominal_model):
    """Whether the lane kernels handle this plant model and nominal model (both exact); the
    scalar kernels of :mod:`~nonholo_envs.envs._stepping` handle every pair."""
    return model == kernels.EXACT and nominal_model == kernels.EXACT


@njit(cache=True, inline="always")
def _disk_constants(actuation):
    """The disk stages' ``C``: (tau_max (3), omega_max (2), psi_min)."""
    tm = actuation.tau_max
    om = actuation.omega_max
    return np.array([tm[0], tm[1], tm[2], om[0], om[1], actuation.psi_min])


@njit(cache=True, inline="always")
def _crane_constants(actuation):
    """The crane stages' ``C``: (u_max (2), beta (2))."""
    return np.array([actuation.u_max[0], actuation.u_max[1], actuation.beta[0],
                     actuation.beta[1]])


@njit(cache=True)
def disk_step_lanes(Y, ACT, DIST, plants, actuation, interval, active, out, n_threads=1):
    """Drop-in for the disk's scalar batch kernel of :mod:`nonholo_envs.envs.vector` (same
    arguments and outputs; ``n_threads``: numba's thread count for the call, whose shares of
    the blocks it balances) for exact plant and nominal models.  Returns how many envs were
    handed to the scalar kernel (rare: a singular layer, a solve off the fast path, a
    non-finite state), which then decides them exactly as a single env does."""
    C = _disk_constants(actuation)
    handed = np.zeros(Y.shape[0], dtype=np.bool_)
    _step_lanes(DISK, Y, ACT, DIST, plants, actuation.mode, C, interval, active, out, handed,
                n_threads)
    back = np.nonzero(handed)[0]
    for i in back:
        y_new, s, last, n = stepping.disk_env_step(Y[i], ACT[i], DIST[i],
                                                   stepping.plant_row(plants, i), actuation,
                                                   interval)
        _store(out, i, y_new, s, last, n)
    return back.shape[0]


@njit(cache=True)
def crane_step_lanes(Y, ACT, DIST, plants, actuation, interval, active, out, n_threads=1):
    """Drop-in for the crane's scalar batch kernel (see :func:`disk_step_lanes`)."""
    C = _crane_constants(actuation)
    handed = np.zeros(Y.shape[0], dtype=np.bool_)
    _step_lanes(CRANE, Y, ACT, DIST, plants, actuation.mode, C, interval, active, out, handed,
                n_threads)
    back = np.nonzero(handed)[0]
    for i in back:
        y_new, s, last, n = stepping.crane_env_step(Y[i], ACT[i], stepping.plant_row(plants, i),
                                                    actuation, interval)
        _store(out, i, y_new, s, last, n)
    return back.shape[0]


@njit(cache=True)
def _step_one(plant, y, act, dist, plants, mode, C, interval, n_torque):
    """One env's control interval through the lane arithmetic on a one-lane buffer: (ok,
    new state, torque at the start of the last substep, substeps); ``ok`` False where a lane
    would be handed to the scalar kernel (or the substeps exceed the bound)."""
    dt = interval.dt
    w = disk_omega_max(y) if plant == DISK else crane_omega_max(y)
    n = substep_count(dt, w, interval.h_max, interval.angle_step, interval.omega_ref,
                      interval.taper)
    if n > MAX_SUBSTEPS:
        return False, y.copy(), np.zeros(n_torque), n
    B = np.zeros(_ROWS)
    P = plants.params.reshape((1, plants.params.shape[0]))
    PN = plants.nominal_params.reshape((1, plants.nominal_params.shape[0]))
    order = np.zeros(1, dtype=np.int64)
    counts = np.full(1, n, dtype=np.int64)
    _fill_of(B, 1, y.reshape((1, y.shape[0])), act.reshape((1, act.shape[0])), P, PN,
             dist.reshape((1, dist.shape[0])), order, counts, 0, 1, dt)
    nominal = plants.model == plants.nominal_model and _is_nominal_of(B, 1, P.shape[1])
    _block_one(B, n, plant, mode, C, nominal)
    y_new = np.empty(y.shape[0])
    for c in range(y.shape[0]):
        y_new[c] = B[_Y + c]
    tau = np.empty(n_torque)
    for c in range(n_torque):
        tau[c] = B[_TAU_LAST + c]
    return B[_BAD] == 0.0, y_new, tau, n


@njit(cache=True)
def disk_step_one(y, act, dist, plants, actuation, interval):
    """Drop-in for :func:`~nonholo_envs.envs._stepping.disk_env_step` (same arguments, plain
    tuples or the bundles, and returns): the single env's control interval.  For the exact
    plant and nominal model it runs the lanes' arithmetic on one lane (scalars in registers
    and the structured solve: a control interval 3.4-3.5x cheaper than the scalar kernel's), so a
    single env's step is bit for bit a batched env's; otherwise, and where a lane would be
    handed back, the scalar kernel decides."""
    pp = stepping.PlantPair(*plants)
    ac = stepping.DiskActuation(*actuation)
    if has_lanes(pp.model, pp.nominal_model):
        ok, y_new, tau, n = _step_one(DISK, y, act, dist, pp, ac.mode, _disk_constants(ac),
                                      stepping.Interval(*interval), 3)
        if ok:
            return y_new, stepping.OK, tau, n
    return stepping.disk_env_step(y, act, dist, plants, actuation, interval)


@njit(cache=True)
def crane_step_one(y, act, plants, actuation, interval):
    """Drop-in for :func:`~nonholo_envs.envs._stepping.crane_env_step` (see
    :func:`disk_step_one`)."""
    pp = stepping.PlantPair(*plants)
    ac = stepping.CraneActuation(*actuation)
    if has_lanes(pp.model, pp.nominal_model):
        ok, y_new, tau, n = _step_one(CRANE, y, act, np.zeros(0), pp, ac.mode,
                                      _crane_constants(ac),
                                      stepping.Interval(*interval), 2)
        if ok:
            return y_new, stepping.OK, tau, n
    return stepping.crane_env_step(y, act, plants, actuation, interval)
