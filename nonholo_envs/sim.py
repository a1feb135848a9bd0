"""Fixed-step RK4 integration of the plants, with the rotor-rate substep rule.

The right-hand sides and the RK4 loops are compiled with numba (cached), so a whole control
interval - all its substeps - is one compiled call.

Substep rule
------------
The slender-bar rotors make M(q) of (2.60) depend on alpha1 and alpha2: entries oscillate at
twice the rotor rates.  A fixed step therefore has to shrink as the rotors spin up.  Over a
control interval of length ``dt`` the number of RK4 substeps is

    n = ceil(dt / h),   h = min(h_max, angle(omega_max) / omega_max),
    angle(w) = angle_step min(1, (omega_ref / w)^taper),

where ``omega_max`` is the largest angular rate of the state at the start of the interval
(for the disk: |theta_dot|, |phi_dot|, |psi1_dot|, |alpha1_dot|, |alpha2_dot|; for the crane:
|theta_dot|, |alpha_dot|; :class:`SubstepRule`).

The disk's rule :data:`DISK_SUBSTEP` (h_max = 2 ms, angle_step = 0.3 rad up to omega_ref =
400 rad/s, the default rotor-speed bound, then tapered with exponent 0.22) is chosen from
measured error, against scipy's DOP853 at rtol 1e-13, mixed norm max_i |y_i - y_ref_i| /
max(1, |y_ref_i|).  Over 10 s of scripted torques held 10 ms (``tests/test_sim.py``'s
scenario), by angle step (rad):

=========================  =======  =======  =======  =======  =========================
rotor rates [rad/s]        0.15     0.20     0.25     0.30     the rule (its angle step)
=========================  =======  =======  =======  =======  =========================
400, 400                   9.0e-7   3.3e-6   9.3e-6   2.4e-5   2.4e-5 (0.300)
1,000, 1,000               2.4e-6   9.3e-6   2.7e-5   6.9e-5   2.6e-5 (0.245)
3,000, 0                   6.0e-6   2.5e-5   7.5e-5   1.8e-4   2.1e-5 (0.193)
10,000, 0                  2.0e-5   8.4e-5   2.6e-4   6.3e-4   1.9e-5 (0.148)
=========================  =======  =======  =======  =======  =========================

The error grows as angle_step^4.5 and as the rate^0.8 (rotor 1; rotor 2's inertia is
smaller), so the angle step shrinks as (400 / w)^0.22 above 400 rad/s: every row stays near
2.5e-5, half of what ``tests/test_sim.py`` allows (5e-5, 0-10,000 rad/s) and a quarter of the
environments' integration contract (an episode's state within 1e-4 of DOP853 in every
regime: ``tests/test_envs.py``).  RL episodes there (uniform random full-range actions in
every mode, the rotor bound lifted: rotors at 260-20,000 rad/s; ``lean``'s actions) measured
5.8e-7 (torque), 3.5e-6 (nu), 2.0e-6 (u) and 5.6e-8 (lean).  Up to the rotor bound the rule
takes half the substeps of the former fixed 0.15 rad (27 instead of 54 per 20 ms step at 400
rad/s; h_max governs below 150 rad/s).

One integrator
--------------
:func:`rk4_substeps` is the one RK4 loop of the package, specialised by numba for each
right-hand side it is given: the plants here, the environments' actuated control interval
(:mod:`nonholo_envs.envs._stepping`), the chapter 3 closed loop and the chapter 6 planner
(:mod:`baselines`).  The batched envs' SIMD lane kernels, which lay many envs' states out
component by component, apply its tableau functions (:func:`rk4_stage_state`,
:func:`rk4_weight_sum`, :func:`rk4_update`) lane by lane.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from nonholo_envs.codes import FAILED, OK
from nonholo_envs.plants import _kernels as kernels


@dataclass(frozen=True)
class SubstepRule:
    """h = min(h_max, angle(omega_max) / omega_max); n = ceil(dt / h) substeps per interval,
    with the angle step tapered above ``omega_ref``: angle(w) = angle_step min(1,
    (omega_ref / w)^taper).

    Parameters
    ----------
    h_max : float
        Largest substep in seconds.
    angle_step : float
        Largest angle (rad) the fastest coordinate may turn in one substep, up to ``omega_ref``.
    omega_ref : float, optional
        Rate (rad/s) above which the angle step shrinks (default inf: never).
    taper : float, optional
        Exponent of that shrinking (default 0).
    """

    h_max: float
    angle_step: float
    omega_ref: float = math.inf
    taper: float = 0.0

    def __post_init__(self) -> None:
        for name in ("h_max", "angle_step"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"SubstepRule.{name} must be finite and > 0, got {v!r}")
        if not self.omega_ref > 0:
            raise ValueError(f"SubstepRule.omega_ref must be > 0 (inf: no taper), got "
                             f"{self.omega_ref!r}")
        if not (math.isfinite(self.taper) and self.taper >= 0):
            raise ValueError(f"SubstepRule.taper must be finite and >= 0, got {self.taper!r}")

    @property
    def fields(self) -> tuple[float, float, float, float]:
        """(h_max, angle_step, omega_ref, taper): the arguments :func:`substep_count` takes
        after (dt, omega_max)."""
        return (float(self.h_max), float(self.angle_step), float(self.omega_ref),
                float(self.taper))

    def angle(self, omega: float) -> float:
        """The largest angle (rad) one substep may turn at rate ``omega`` (rad/s)."""
        return float(substep_angle(float(omega), float(self.angle_step),
                                   float(self.omega_ref), float(self.taper)))

    def substeps(self, dt: float, omega_max: float) -> int:
        """Number of RK4 substeps for an interval ``dt`` starting at angular rate ``omega_max``."""
        return substep_count(dt, omega_max, *self.fields)

    def max_rate(self, dt: float, n: int) -> float:
        """The largest rate (rad/s) that ``n`` substeps of an interval ``dt`` integrate under
        this rule (the inverse of :meth:`substeps` where the angle step governs)."""
        w = self.angle_step * n / dt
        if w <= self.omega_ref:
            return w
        k = self.taper
        return (self.angle_step * self.omega_ref**k * n / dt) ** (1.0 / (1.0 + k))


#: Default rule for the disk-rod-rotors system: chosen from measured error (module doc).
DISK_SUBSTEP = SubstepRule(h_max=2e-3, angle_step=0.3, omega_ref=400.0, taper=0.22)
#: Default rule for the crane (its rates are small; h_max governs up to 10 rad/s): chosen
#: from measured error.  Episodes of CraneTransport-v1 under uniform random actions (two
#: seeds per mode, against DOP853 at rtol 1e-11, mixed norm) stay within 1.3e-8 (torque),
#: 1.3e-10 (v) and 3.6e-8 (delta) of it at 5 ms, against 3e-10 at the former 2 ms (25
#: substeps a 50 ms step, now 10); 10 ms would keep 6e-7.
CRANE_SUBSTEP = SubstepRule(h_max=5e-3, angle_step=0.05)


#: The most RK4 substeps one control interval of an environment may take: the bound on the
#: work of one ``step()``.  With :data:`DISK_SUBSTEP` at dt = 20 ms it admits rates up to
#: 109,000 rad/s (the default rotor bound is 400 rad/s); an env whose state needs more ends its
#: episode with ``info["termination"] = "substep_limit"``, and a reset into such a state is
#: refused.  :func:`rollout` is not bounded (its caller chose the horizon).
MAX_SUBSTEPS = 25_000


@njit(cache=True)
def substep_angle(omega, angle_step, omega_ref=math.inf, taper=0.0):
    """angle_step min(1, (omega_ref / omega)^taper): the largest angle (rad) one substep may
    turn at rate ``omega`` under the substep rule (:class:`SubstepRule`)."""
    if omega > omega_ref:
        return angle_step * (omega_ref / omega) ** taper
    return angle_step


@njit(cache=True)
def substep_count(dt, omega_max, h_max, angle_step, omega_ref=math.inf, taper=0.0):
    """n = ceil(dt / h) with h = min(h_max, angle / omega_max), angle = angle_step
    min(1, (omega_ref / omega_max)^taper): the substep rule (:class:`SubstepRule`; capped at
    2**62 so that absurd rates still give a defined integer)."""
    h = h_max
    angle = substep_angle(omega_max, angle_step, omega_ref, taper)
    if omega_max * h > angle:
        h = angle / omega_max
    q = min(math.ceil(dt / h - 1e-9), 4.0e18)
    return max(int(q), 1)


@njit(cache=True)
def disk_omega_max(y):
    """Largest angular rate of a disk state (the quantity the substep rule bounds)."""
    w = 0.0
    for i in range(5, 10):
        w = max(w, abs(y[i]))
    return w


@njit(cache=True)
def crane_omega_max(y):
    """Largest angular rate of a crane state."""
    return max(abs(y[4]), abs(y[5]))


@njit(cache=True, inline="always")
def rk4_stage_time(t, h, stage):
    """Time of RK4 stage ``stage`` (0-3) of the substep [t, t + h]: t + c h with the classical
    nodes c = 0, 1/2, 1/2, 1."""
    if stage == 0:
        return t
    return t + 0.5 * h if stage < 3 else t + h


@njit(cache=True, inline="always")
def rk4_stage_state(y, k, h, stage):
    """The state at which stage ``stage + 1`` evaluates, from stage ``stage``'s (0-2) derivative
    ``k``: y + c h k with c = 1/2, 1/2, 1 (one component)."""
    return y + (h if stage == 2 else 0.5 * h) * k


@njit(cache=True, inline="always")
def rk4_weight_sum(acc, k, stage):
    """The running sum k1 + 2 k2 + 2 k3 after stage ``stage`` (0-2) (one component)."""
    return k if stage == 0 else acc + 2.0 * k


@njit(cache=True, inline="always")
def rk4_update(y, acc, k4, h):
    """The substep's result y + h/6 (k1 + 2 k2 + 2 k3 + k4) from the running sum ``acc``."""
    return y + h / 6.0 * (acc + k4)


@njit(cache=True, inline="always")
def rk4_substeps(rhs, t, y, n, h, args, ws, k1, k2, k3, k4, yt, check_finite, m):
    """``n`` classical RK4 steps of size ``h`` of dy/dt = f(t, y), in place on ``y`` (of
    length ``m``).

    ``rhs(t, y, args, dy, ws, substep, stage)`` writes f into ``dy`` and returns a status
    (``OK`` = 0; ``substep`` and ``stage``, 0-3, let it record what it computed at a given
    stage); ``k1``-``k4`` (the stage derivatives) and ``yt`` (the stage state) are scratch
    arrays of length ``m``.  The tableau is that of :func:`rk4_stage_time`,
    :func:`rk4_stage_state`, :func:`rk4_weight_sum` and :func:`rk4_update`, which the SIMD
    lane kernels apply too.  Returns the first status that is not ``OK`` among a substep's
    four stages (``y`` is then left at that substep's start) or, with ``check_finite``,
    ``FAILED`` after a substep that made the state non-finite; else ``OK``.

    Written for speed, measured in one process against the loop it replaced (the disk's
    plant RK4, 12-16% apart): the stages are written out (a loop over them cost the crane's
    control interval 20%); the four stages run before their statuses are checked (a
    failing stage's successors compute on whatever it wrote, and are discarded); and the
    caller passes ``m`` as a literal (the state's length), which inlining makes the loops'
    constant bound.  The stage number reaches ``rhs`` as an int64, not a literal: a ``rhs``
    that is a compiled function of its own (not inlined) is then compiled once, not once per
    stage (the disk env's stage: 6 s of compilation instead of 27).
    """
    for sub in range(n):
        s0 = sub - sub  # 0, typed int64: a literal stage number compiles rhs once per stage
        s1 = rhs(t, y, args, k1, ws, sub, s0)
        for i in range(m):
            yt[i] = rk4_stage_state(y[i], k1[i], h, 0)
        s2 = rhs(rk4_stage_time(t, h, 1), yt, args, k2, ws, sub, s0 + 1)
        for i in range(m):
            yt[i] = rk4_stage_state(y[i], k2[i], h, 1)
        s3 = rhs(rk4_stage_time(t, h, 2), yt, args, k3, ws, sub, s0 + 2)
        for i in range(m):
            yt[i] = rk4_stage_state(y[i], k3[i], h, 2)
        s4 = rhs(rk4_stage_time(t, h, 3), yt, args, k4, ws, sub, s0 + 3)
        if s1 != OK or s2 != OK or s3 != OK or s4 != OK:
            return s1 if s1 != OK else (s2 if s2 != OK else (s3 if s3 != OK else s4))
        for i in range(m):
            acc = rk4_weight_sum(rk4_weight_sum(k1[i], k2[i], 1), k3[i], 2)
            y[i] = rk4_update(y[i], acc, k4[i], h)
        if check_finite and not kernels.all_finite(y):
            return FAILED
        t += h
    return OK


@njit(cache=True, inline="always")
def _disk_plant_rhs(t, y, args, dy, ws, substep, stage):
    tau, p, model = args
    M, hv, qdd = ws
    return OK if kernels.disk_rhs(y, tau, p, model, dy, M, hv, qdd) else FAILED


@njit(cache=True, inline="always")
def _crane_plant_rhs(t, y, args, dy, ws, substep, stage):
    u, p, model = args
    qdd, reduced = ws
    return OK if kernels.crane_rhs(y, u, p, model, dy, qdd, reduced) else FAILED


@njit(cache=True)
def disk_rk4(y, tau, p, model, h, n):
    """Advance a disk state ``n`` RK4 steps of size ``h`` with constant torque ``tau``.

    Returns (y_new, ok); ``ok`` is False when M became singular or the state non-finite.
    """
    y = y.copy()
    ws = (np.empty((5, 5)), np.empty(5), np.empty(5))
    status = rk4_substeps(_disk_plant_rhs, 0.0, y, n, h, (tau, p, model), ws, np.empty(12),
                          np.empty(12), np.empty(12), np.empty(12), np.empty(12), True, 12)
    return y, status == OK


@njit(cache=True)
def crane_rk4(y, u, p, model, h, n):
    """Advance a crane state ``n`` RK4 steps of size ``h`` with constant wheel torques ``u``."""
    y = y.copy()
    ws = (np.empty(3), kernels.crane_reduced_workspace())
    status = rk4_substeps(_crane_plant_rhs, 0.0, y, n, h, (u, p, model), ws, np.empty(6),
                          np.empty(6), np.empty(6), np.empty(6), np.empty(6), True, 6)
    return y, status == OK


@njit(cache=True)
def disk_step(y, tau, p, model, dt, h_max, angle_step, omega_ref, taper):
    """One control interval of the disk with the substep rule; returns (y, ok, n_substeps)."""
    n = substep_count(dt, disk_omega_max(y), h_max, angle_step, omega_ref, taper)
    y2, ok = disk_rk4(y, tau, p, model, dt / n, n)
    return y2, ok, n


@njit(cache=True)
def crane_step(y, u, p, model, dt, h_max, angle_step, omega_ref, taper):
    """One control interval of the crane with the substep rule; returns (y, ok, n_substeps)."""
    n = substep_count(dt, crane_omega_max(y), h_max, angle_step, omega_ref, taper)
    y2, ok = crane_rk4(y, u, p, model, dt / n, n)
    return y2, ok, n


def rollout(plant, state0, inputs, dt: float, n_steps: int | None = None,
            rule: SubstepRule | None = None):
    """Integrate a plant over ``n_steps`` control intervals of length ``dt`` with RK4.

    Parameters
    ----------
    plant : DiskRodRotors or Crane
        The plant (its parameters and model are used).
    state0 : array_like
        Full state: (q, qd, x_c, y_c) (12) for the disk, (q, qd) (6) for the crane.
    inputs : array_like or callable
        Inputs held over each interval (zero-order hold): an array of shape (n_steps, n_in), or
        a callable ``inputs(t, state) -> input`` evaluated at the start of each interval.
    dt : float
        Control interval in seconds.
    n_steps : int, optional
        Number of intervals; required when ``inputs`` is callable.
    rule : SubstepRule, optional
        Substep rule; default :data:`DISK_SUBSTEP` or :data:`CRANE_SUBSTEP`.

    Returns
    -------
    states : ndarray, shape (n_steps + 1, n_state)
    substeps : ndarray of int, shape (n_steps,)

    Raises
    ------
    FloatingPointError
        If the state becomes non-finite or the mass matrix singular.
    """
    from nonholo_envs.plants import Crane, DiskRodRotors

    if isinstance(plant, DiskRodRotors):
        step, n_state, n_in, default_rule = disk_step, 12, 3, DISK_SUBSTEP
    elif isinstance(plant, Crane):
        step, n_state, n_in, default_rule = crane_step, 6, 2, CRANE_SUBSTEP
    else:
        raise TypeError(f"plant must be a DiskRodRotors or a Crane, got {type(plant).__name__}")
    rule = rule or default_rule
    if not (math.isfinite(dt) and dt > 0):
        raise ValueError(f"dt must be finite and > 0, got {dt!r}")
    y = np.asarray(state0, dtype=np.float64)
    if y.shape != (n_state,) or not np.all(np.isfinite(y)):
        raise ValueError(f"state0 must be a finite array of shape ({n_state},), got {y.shape}")
    table = None
    if callable(inputs):
        if n_steps is None:
            raise ValueError("n_steps is required when inputs is a callable")
    else:
        table = np.asarray(inputs, dtype=np.float64)
        if table.ndim != 2 or table.shape[1] != n_in:
            raise ValueError(f"inputs must have shape (n_steps, {n_in}), got {table.shape}")
        n_steps = table.shape[0] if n_steps is None else n_steps
        if n_steps > table.shape[0]:
            raise ValueError(f"inputs has {table.shape[0]} rows, fewer than n_steps={n_steps}")
    states = np.empty((n_steps + 1, n_state))
    states[0] = y
    subs = np.empty(n_steps, dtype=np.int64)
    for i in range(n_steps):
        u = table[i] if table is not None else np.asarray(inputs(i * dt, y.copy()), float)
        if u.shape != (n_in,) or not np.all(np.isfinite(u)):
            raise ValueError(f"input at step {i} must be a finite array of shape ({n_in},)")
        y, ok, n = step(y, u, plant.kernel_params, plant.kernel_model, dt, *rule.fields)
        if not ok:
            raise FloatingPointError(f"integration failed at step {i} (t = {i * dt:g} s)")
        states[i + 1] = y
        subs[i] = n
    return states, subs


def make_rhs(plant):
    """A fast ``f(state, input) -> d state/dt`` for external integrators such as scipy's.

    It calls the compiled right-hand side directly, without the shape and finiteness checks of
    ``plant.rhs``; use it as ``solve_ivp(lambda t, y: f(y, u), ...)``.
    """
    from nonholo_envs.plants import Crane, DiskRodRotors

    if not isinstance(plant, (DiskRodRotors, Crane)):
        raise TypeError(f"plant must be a DiskRodRotors or a Crane, got {type(plant).__name__}")
    p, model = plant.kernel_params, plant.kernel_model
    if isinstance(plant, DiskRodRotors):
        M, h, qdd = np.empty((5, 5)), np.empty(5), np.empty(5)

        def f(y, u):
            dy = np.empty(12)
            kernels.disk_rhs(np.asarray(y, np.float64), np.asarray(u, np.float64), p, model, dy, M,
                             h, qdd)
            return dy
    else:
        qdd, ws = np.empty(3), kernels.crane_reduced_workspace()

        def f(y, u):
            dy = np.empty(6)
            kernels.crane_rhs(np.asarray(y, np.float64), np.asarray(u, np.float64), p, model, dy,
                              qdd, ws)
            return dy
    return f
