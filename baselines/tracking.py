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

from nonholo_envs import inverse_dynamics as idl
from nonholo_envs.plants import DiskParams, DiskRodRotors
from nonholo_envs.plants import _kernels as k
from nonholo_envs.plants.disk import model_code
from nonholo_envs.sim import _substeps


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
def _closed_loop_rhs(t, y, pp, mp, pn, mn, a_c, gains, R, w, dy, tau, ws):
    """Plant (12) + u3 + controller's contact estimate (2): d/dt under chapter 3's law."""
    M, h, Om, F, qdd, uvec, ref = ws
    circle_reference(t, R, w, ref)
    u1, nu1, nu2 = tracking_law(y[0], y[5], y[1], y[6], y[7], y[12], y[13], y[14], ref, a_c,
                                gains)
    if abs(y[7]) < 1e-9:
        return False
    du3, u2 = idl.auxiliary_nu(a_c, y[1], y[6], y[7], y[12], nu1, nu2)
    uvec[0] = u1
    uvec[1] = u2
    uvec[2] = y[12]
    if not idl.inverse_dynamics_u(mn, y[0:5], y[5:10], uvec, pn, tau, M, h, Om, F):
        return False
    if not k.disk_rhs(y[0:12], tau, pp, mp, dy[0:12], M, h, qdd):
        return False
    dy[12] = du3
    dy[13] = a_c * y[7] * math.sin(y[1])  # the controller's (2.73) with its own radius
    dy[14] = -a_c * y[7] * math.cos(y[1])
    return True


@njit(cache=True)
def _simulate(y0, pp, mp, pn, mn, a_c, gains, R, w, t_end, dt_out, h_max, angle_step):
    n_out = int(round(t_end / dt_out))
    out = np.empty((n_out + 1, 15))
    torques = np.zeros((n_out + 1, 3))
    out[0] = y0
    ws = (np.empty((5, 5)), np.empty(5), np.empty((3, 3)), np.empty(3), np.empty(5),
          np.empty(3), np.empty((4, 2)))
    k1 = np.empty(15)
    k2 = np.empty(15)
    k3 = np.empty(15)
    k4 = np.empty(15)
    yt = np.empty(15)
    tau = np.empty(3)
    y = y0.copy()
    t = 0.0
    for i in range(n_out):
        n = _substeps(dt_out, max(abs(y[5]), abs(y[6]), abs(y[7]), abs(y[8]), abs(y[9])),
                      h_max, angle_step)
        hs = dt_out / n
        for sub in range(n):
            ok = _closed_loop_rhs(t, y, pp, mp, pn, mn, a_c, gains, R, w, k1, tau, ws)
            if sub == 0:  # torque at the sample time
                for j in range(3):
                    torques[i, j] = tau[j]
            for j in range(15):
                yt[j] = y[j] + 0.5 * hs * k1[j]
            ok &= _closed_loop_rhs(t + 0.5 * hs, yt, pp, mp, pn, mn, a_c, gains, R, w, k2, tau,
                                   ws)
            for j in range(15):
                yt[j] = y[j] + 0.5 * hs * k2[j]
            ok &= _closed_loop_rhs(t + 0.5 * hs, yt, pp, mp, pn, mn, a_c, gains, R, w, k3, tau,
                                   ws)
            for j in range(15):
                yt[j] = y[j] + hs * k3[j]
            ok &= _closed_loop_rhs(t + hs, yt, pp, mp, pn, mn, a_c, gains, R, w, k4, tau, ws)
            if not ok:
                return out[: i + 1], torques[: i + 1], False
            for j in range(15):
                y[j] += hs / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])
            t += hs
        out[i + 1] = y
    ok = _closed_loop_rhs(t, y, pp, mp, pn, mn, a_c, gains, R, w, k1, tau, ws)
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
    y = np.zeros(15)
    y[0], y[1], y[7] = math.radians(60.0), math.pi / 2, 4.0
    return y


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
        y, plant._p, plant._model, nominal._p, nominal._model, nominal.params.a,
        (gains or TrackingGains()).as_array(), radius, omega, t_end, dt_out, h_max, angle_step,
    )
    t = np.arange(states.shape[0]) * dt_out
    return TrackingRun(t, states, torques, bool(ok), radius, omega)
