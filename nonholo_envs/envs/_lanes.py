"""SIMD lane kernels: the disk's control interval for a block of ``LANES`` envs at once.

The scalar kernel (:func:`nonholo_envs.envs._stepping.disk_env_step_into`) advances one env;
called per env from a ``prange`` loop, each core does one env's arithmetic at a time and the
vector units idle.  Here a block of ``LANES`` envs is laid out component by component
(structure of arrays) in one flat buffer with compile-time row offsets, and every RK4 stage is a
loop over the lanes whose body is the *same* scalar arithmetic the scalar kernel inlines
(:func:`~nonholo_envs.plants._disk_generated.mass_bias_terms`,
:func:`~nonholo_envs.plants._kernels.disk_mass_schur`,
:func:`~nonholo_envs.inverse_dynamics.omega_F_terms`,
:func:`~nonholo_envs.inverse_dynamics.gamma_terms`,
:func:`~nonholo_envs.inverse_dynamics.auxiliary_nu_terms`, the limits of
:mod:`~nonholo_envs.envs._stepping`), so LLVM's loop vectorizer runs it 4 lanes per
instruction.  Without fast-math the vector instructions round exactly as the scalar ones: a
lane's result is bit for bit the scalar kernel's (tested).

What the lanes do not handle they hand back: a lane whose layer turns singular (sin(theta) or
psi1' near zero), whose mass-matrix solve leaves the fast path, or whose state turns
non-finite is flagged and its whole control interval is recomputed by the scalar kernel, which
then decides its status exactly as a single env does.  Only the exact plant with the exact
nominal model has lanes (``model = nominal_model = EXACT``); :mod:`nonholo_envs.envs.vector`
uses the scalar kernel otherwise.

Envs are sorted by substep count before they are cut into blocks, so a block's lanes mostly
share one count; a lane with fewer substeps than its block's largest idles (masked) for the
rest.
"""

# ruff: noqa: N803, N806
from __future__ import annotations

from math import cos, sin

import numpy as np
from numba import njit, prange

from nonholo_envs import inverse_dynamics as idl
from nonholo_envs.envs import _stepping as st
from nonholo_envs.plants import _kernels as k
from nonholo_envs.plants._disk_generated import mass_bias_terms
from nonholo_envs.sim import disk_omega_max, substep_count

LANES = 64  # envs per block: the vector loops' trip count (a compile-time constant)

# rows of a block's buffer (each row: LANES values, one per env).  All offsets are constants,
# so that the vectorizer sees that loads and stores of different rows never overlap.
_Y = 0  # current state (13)
_YT = 13  # RK4 stage state (13), the input of every right-hand side
_KD = 26  # derivative at the stage state (13), the output of every right-hand side
_ACC = 39  # k1 + 2 k2 + 2 k3, accumulated in the scalar kernel's order (13)
_ACT = 52  # physical action (3)
_P = 55  # plant parameters (14)
_PN = 69  # nominal parameters (14)
_DIST = 83  # torque disturbance (3)
_TRIG = 86  # sin, cos of theta, phi, alpha1, alpha2 at the stage state (8)
_TAU = 94  # actuator torque at the stage (3)
_TAU_LAST = 97  # torque at the start of the last substep (3)
_HS = 100  # substep length
_NSUB = 101  # substep count
_BAD = 102  # 1.0: hand this lane to the scalar kernel
_ROWS = 103

_BIG = 1.7976931348623157e308  # largest double: |v| <= _BIG is False for inf and NaN


@njit(cache=True, inline="always")
def _trig(B):
    """sin and cos of the angles of the stage state (libm, lane by lane)."""
    for ln in range(LANES):
        th = B[_YT * LANES + ln]
        ph = B[(_YT + 1) * LANES + ln]
        a1 = B[(_YT + 3) * LANES + ln]
        a2 = B[(_YT + 4) * LANES + ln]
        B[_TRIG * LANES + ln] = sin(th)
        B[(_TRIG + 1) * LANES + ln] = cos(th)
        B[(_TRIG + 2) * LANES + ln] = sin(ph)
        B[(_TRIG + 3) * LANES + ln] = cos(ph)
        B[(_TRIG + 4) * LANES + ln] = sin(a1)
        B[(_TRIG + 5) * LANES + ln] = cos(a1)
        B[(_TRIG + 6) * LANES + ln] = sin(a2)
        B[(_TRIG + 7) * LANES + ln] = cos(a2)


@njit(cache=True, inline="always")
def _terms(B, ln, prow, s_th, c_th, s_a1, c_a1, s_a2, c_a2, th_d, ph_d, ps_d, a1_d, a2_d):
    """M, h of (2.60) for lane ``ln`` with the parameters in rows ``prow``.."""
    return mass_bias_terms(
        c_a1, c_a2, c_th, s_a1, s_a2, s_th, th_d, ph_d, ps_d, a1_d, a2_d,
        B[prow * LANES + ln], B[(prow + 1) * LANES + ln], B[(prow + 2) * LANES + ln],
        B[(prow + 3) * LANES + ln], B[(prow + 4) * LANES + ln], B[(prow + 5) * LANES + ln],
        B[(prow + 6) * LANES + ln], B[(prow + 7) * LANES + ln], B[(prow + 8) * LANES + ln],
        B[(prow + 9) * LANES + ln], B[(prow + 10) * LANES + ln], B[(prow + 11) * LANES + ln],
        B[(prow + 12) * LANES + ln], B[(prow + 13) * LANES + ln])


@njit(cache=True, inline="always")
def _rhs_lane(B, ln, mode, sub, tm0, tm1, tm2, om1, om2, psi_min):
    """:func:`~nonholo_envs.envs._stepping.disk_env_rhs` of lane ``ln``: the stage state's
    derivative to ``_KD``, the torque to ``_TAU``; flags the lane where the scalar kernel
    would leave its fast path.  ``sub`` is the substep index (lanes past
    their count are idle and never flagged)."""
    th_d = B[(_YT + 5) * LANES + ln]
    ph_d = B[(_YT + 6) * LANES + ln]
    ps_d = B[(_YT + 7) * LANES + ln]
    a1_d = B[(_YT + 8) * LANES + ln]
    a2_d = B[(_YT + 9) * LANES + ln]
    u3 = B[(_YT + 12) * LANES + ln]
    s_th = B[_TRIG * LANES + ln]
    c_th = B[(_TRIG + 1) * LANES + ln]
    s_ph = B[(_TRIG + 2) * LANES + ln]
    c_ph = B[(_TRIG + 3) * LANES + ln]
    s_a1 = B[(_TRIG + 4) * LANES + ln]
    c_a1 = B[(_TRIG + 5) * LANES + ln]
    s_a2 = B[(_TRIG + 6) * LANES + ln]
    c_a2 = B[(_TRIG + 7) * LANES + ln]
    act0 = B[_ACT * LANES + ln]
    act1 = B[(_ACT + 1) * LANES + ln]
    act2 = B[(_ACT + 2) * LANES + ln]
    bad = False
    du3 = 0.0
    if mode == st.DISK_TORQUE:
        t0 = act0
        t1 = act1
        t2 = act2
    else:
        if mode == st.DISK_U:
            v0 = act0
            v1 = act1
            v2 = act2
        else:
            bad = bad | (abs(ps_d) < psi_min)
            du3, v1 = idl.auxiliary_nu_terms(B[_PN * LANES + ln], s_ph, c_ph, ph_d, ps_d, u3,
                                             act1, act2)
            v0 = act0
            v2 = u3
        bad = bad | (abs(s_th) < 1e-12)
        n = _terms(B, ln, _PN, s_th, c_th, s_a1, c_a1, s_a2, c_a2, th_d, ph_d, ps_d, a1_d, a2_d)
        o01, o02, o10, o11, o20, o21, o22, f0, f1, f2 = idl.omega_F_terms(
            n[0], n[1], n[5], n[6], n[9], n[12], n[14], n[15], n[16], n[17], n[18], n[19], s_th)
        t0, t1, t2 = idl.gamma_terms(o01, o02, o10, o11, o20, o21, o22, f0, f1, f2, v0, v1, v2)
    t0 = st.clip_torque(t0, tm0)
    t1 = st.rotor_speed_cut(st.clip_torque(t1, tm1), a1_d, om1)
    t2 = st.rotor_speed_cut(st.clip_torque(t2, tm2), a2_d, om2)
    m = _terms(B, ln, _P, s_th, c_th, s_a1, c_a1, s_a2, c_a2, th_d, ph_d, ps_d, a1_d, a2_d)
    b2 = (t0 + B[_DIST * LANES + ln]) - m[17]
    b3 = (t1 + B[(_DIST + 1) * LANES + ln]) - m[18]
    b4 = (t2 + B[(_DIST + 2) * LANES + ln]) - m[19]
    ok, x0, x1, x2, x3, x4 = k.disk_mass_schur(m[0], m[1], m[3], m[5], m[6], m[8], m[9], m[12],
                                               m[14], -m[15], -m[16], b2, b3, b4)
    piv = (m[9] > 0.0) & (m[12] > 0.0) & (m[14] > 0.0)
    bad = bad | (not (ok & piv))
    a = B[_P * LANES + ln]
    for i in range(5):
        B[(_KD + i) * LANES + ln] = B[(_YT + 5 + i) * LANES + ln]
    B[(_KD + 5) * LANES + ln] = x0
    B[(_KD + 6) * LANES + ln] = x1
    B[(_KD + 7) * LANES + ln] = x2
    B[(_KD + 8) * LANES + ln] = x3
    B[(_KD + 9) * LANES + ln] = x4
    B[(_KD + 10) * LANES + ln] = a * ps_d * s_ph
    B[(_KD + 11) * LANES + ln] = -a * ps_d * c_ph
    B[(_KD + 12) * LANES + ln] = du3
    B[_TAU * LANES + ln] = t0
    B[(_TAU + 1) * LANES + ln] = t1
    B[(_TAU + 2) * LANES + ln] = t2
    active = sub < B[_NSUB * LANES + ln]
    B[_BAD * LANES + ln] = 1.0 if bad & active else B[_BAD * LANES + ln]


@njit(cache=True, error_model="numpy")
def _stage(B, mode, sub, tm0, tm1, tm2, om1, om2, psi_min):
    """The right-hand side at every lane's stage state: trig, then the vectorised arithmetic
    (a loop per action mode, so that the mode is a constant in each)."""
    _trig(B)
    if mode == st.DISK_TORQUE:
        for ln in range(LANES):
            _rhs_lane(B, ln, st.DISK_TORQUE, sub, tm0, tm1, tm2, om1, om2, psi_min)
    elif mode == st.DISK_U:
        for ln in range(LANES):
            _rhs_lane(B, ln, st.DISK_U, sub, tm0, tm1, tm2, om1, om2, psi_min)
    else:
        for ln in range(LANES):
            _rhs_lane(B, ln, st.DISK_NU, sub, tm0, tm1, tm2, om1, om2, psi_min)


@njit(cache=True, error_model="numpy")
def _after_stage(B, stage, sub):
    """RK4 bookkeeping after stage 1-4 (the scalar kernel's formulas and order): the next
    stage state y + (c h) k, the sum k1 + 2 k2 + 2 k3 and, after stage 4, the update
    y += h/6 (k1 + 2 k2 + 2 k3 + k4) of the lanes still in their substeps."""
    if stage == 1:
        for ln in range(LANES):
            ch = 0.5 * B[_HS * LANES + ln]
            for i in range(13):
                kd = B[(_KD + i) * LANES + ln]
                B[(_ACC + i) * LANES + ln] = kd
                B[(_YT + i) * LANES + ln] = B[(_Y + i) * LANES + ln] + ch * kd
            active = sub < B[_NSUB * LANES + ln]
            for i in range(3):
                last = B[(_TAU_LAST + i) * LANES + ln]
                B[(_TAU_LAST + i) * LANES + ln] = B[(_TAU + i) * LANES + ln] if active else last
    elif stage == 2 or stage == 3:
        c = 0.5 if stage == 2 else 1.0
        for ln in range(LANES):
            ch = c * B[_HS * LANES + ln]
            for i in range(13):
                kd = B[(_KD + i) * LANES + ln]
                B[(_ACC + i) * LANES + ln] = B[(_ACC + i) * LANES + ln] + 2.0 * kd
                B[(_YT + i) * LANES + ln] = B[(_Y + i) * LANES + ln] + ch * kd
    else:
        for ln in range(LANES):
            active = sub < B[_NSUB * LANES + ln]
            h6 = B[_HS * LANES + ln] / 6.0
            finite = True
            for i in range(13):
                y = B[(_Y + i) * LANES + ln]
                new = y + h6 * (B[(_ACC + i) * LANES + ln] + B[(_KD + i) * LANES + ln])
                finite = finite & (abs(new) <= _BIG)
                new = new if active else y
                B[(_Y + i) * LANES + ln] = new
                B[(_YT + i) * LANES + ln] = new
            flag = active & (not finite)
            B[_BAD * LANES + ln] = 1.0 if flag else B[_BAD * LANES + ln]


@njit(cache=True)
def _disk_block(B, n_max, mode, tau_max, omega_max, psi_min):
    """The control interval of one block's lanes (RK4, ``n_max`` substeps at most)."""
    tm0, tm1, tm2 = tau_max[0], tau_max[1], tau_max[2]
    om1, om2 = omega_max[0], omega_max[1]
    for sub in range(n_max):
        for stage in range(1, 5):
            _stage(B, mode, sub, tm0, tm1, tm2, om1, om2, psi_min)
            _after_stage(B, stage, sub)


@njit(cache=True, parallel=True)
def disk_step_lanes(Y, mode, ACT, P, mp, PN, mn, tau_max, omega_max, psi_min, DIST, dt, h_max,
                    angle_step, active, Y_out, status, torque, nsub):
    """Drop-in for the scalar batch kernel of :mod:`nonholo_envs.envs.vector` (same
    arguments and outputs), for ``mp = mn = EXACT``: blocks of ``LANES`` envs in parallel.
    Returns how many envs were handed to the scalar kernel."""
    idx = np.nonzero(active)[0]
    m = idx.shape[0]
    counts = np.empty(m, dtype=np.int64)
    for j in range(m):
        counts[j] = substep_count(dt, disk_omega_max(Y[idx[j]]), h_max, angle_step)
    perm = np.argsort(counts, kind="mergesort")
    order = idx[perm]
    counts = counts[perm]
    n_blocks = (m + LANES - 1) // LANES
    handed = np.zeros(n_blocks, dtype=np.int64)
    for blk in prange(n_blocks):
        B = np.zeros(_ROWS * LANES)
        lo = blk * LANES
        hi = min(m, lo + LANES)
        n_max = 0
        for ln in range(LANES):
            j = min(lo + ln, hi - 1)  # idle padding lanes repeat the block's last env
            i = order[j]
            n = counts[j] if lo + ln < hi else 0
            n_max = max(n_max, n)
            for c in range(13):
                B[(_Y + c) * LANES + ln] = Y[i, c]
                B[(_YT + c) * LANES + ln] = Y[i, c]
            for c in range(3):
                B[(_ACT + c) * LANES + ln] = ACT[i, c]
                B[(_DIST + c) * LANES + ln] = DIST[i, c]
            for c in range(14):
                B[(_P + c) * LANES + ln] = P[i, c]
                B[(_PN + c) * LANES + ln] = PN[i, c]
            B[_HS * LANES + ln] = dt / counts[j]
            B[_NSUB * LANES + ln] = n
        _disk_block(B, n_max, mode, tau_max, omega_max, psi_min)
        for ln in range(hi - lo):
            i = order[lo + ln]
            if B[_BAD * LANES + ln] != 0.0:  # the scalar kernel (called, not inlined: rare)
                handed[blk] += 1
                y_new, s, tau_last, n = st.disk_env_step(Y[i], mode, ACT[i], P[i], mp, PN[i], mn,
                                                         tau_max, omega_max, psi_min, DIST[i],
                                                         dt, h_max, angle_step)
                Y_out[i] = y_new
                status[i] = s
                torque[i] = tau_last
                nsub[i] = n
            else:
                for c in range(13):
                    Y_out[i, c] = B[(_Y + c) * LANES + ln]
                for c in range(3):
                    torque[i, c] = B[(_TAU_LAST + c) * LANES + ln]
                status[i] = st.OK
                nsub[i] = counts[lo + ln]
    return handed.sum()
