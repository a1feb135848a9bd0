"""The disk-rod-rotors system of chapter 2: a disk rolling without slipping, a rod held along
the disk's radius, and two slender-bar rotors.

Coordinates q = (theta, phi, psi1, alpha1, alpha2) (section 2.4): lean, heading, disk spin and
the two rotor angles; qd = dq/dt.  Inputs tau = (Gamma_psi1, Gamma_alpha1, Gamma_alpha2).
The equations of motion are (2.60), M(q) qdd + h(q, qd) = (0, 0, Gamma_psi1, Gamma_alpha1,
Gamma_alpha2), and the contact point moves by (2.73).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from nonholo_envs.plants import _kernels as kernels
from nonholo_envs.plants._base import CompiledPlant
from nonholo_envs.plants._disk_generated import mass_bias_terms
from nonholo_envs.plants._validation import (
    as_batch,
    as_batches,
    check_nonnegative_field,
    check_positive_fields,
)


@dataclass(frozen=True)
class DiskParams:
    """Parameters of the disk-rod-rotors system; defaults are those of section 3.3.

    Masses in kg, lengths in m, inertias in kg m^2, g in m/s^2.  Inertias left as ``None`` are
    derived with the "thin wheel" and "slender rod" approximations of section 2.3.

    Attributes
    ----------
    m_D, a : float
        Mass and radius of the disk.
    m_R1, m_R2, L11, L12 : float
        Rod: mass and length of its part below (m_R1, L11) and above (m_R2, L12) the disk centre.
        The rod's centre of mass is at the disk centre (section 2.1 nomenclature).
    m_o1, m_o2 : float
        Rotor masses; rotor 1 sits at L12, rotor 2 at L13 above the disk centre along -i_theta.
    L13 : float
        Distance from the disk centre to rotor 2.
    L_o1, L_o2 : float
        Rotor lengths (slender bars).
    g : float
        Gravitational acceleration (>= 0).
    I_D1, I_D3 : float, optional
        Disk inertia about a diameter and about its axis; default m_D a^2 / 4 and m_D a^2 / 2.
    I_R1, I_R3 : float, optional
        Rod inertia about i_phi and about k; default (m_R1 L11^2 + m_R2 L12^2) / 3 each.
    I_rotor1, I_rotor2 : float, optional
        Transverse inertia of each rotor, I_o1^(1) = I_o2^(1) and I_o1^(2) = I_o3^(2) of
        section 2.3; default m_oi L_oi^2 / 12 (the inertia about the bar's own length is 0).

    Notes
    -----
    The rod is held at psi2 = pi/2 (section 2.2) by an ideal constraint, so it turns with the
    frame (k, i_theta, i_phi).  The total mass is m = m_D + m_R + m_o1 + m_o2 with
    m_R = m_R1 + m_R2.
    """

    m_D: float = 10.0
    m_R1: float = 0.75
    m_R2: float = 0.25
    m_o1: float = 0.5
    m_o2: float = 0.5
    a: float = 0.4
    L11: float = 0.25
    L12: float = 0.75
    L13: float = 0.5
    L_o1: float = 0.3
    L_o2: float = 0.3
    g: float = 9.81
    I_D1: float | None = None
    I_D3: float | None = None
    I_R1: float | None = None
    I_R3: float | None = None
    I_rotor1: float | None = None
    I_rotor2: float | None = None

    def __post_init__(self) -> None:
        check_positive_fields(
            self,
            ("m_D", "m_R1", "m_R2", "m_o1", "m_o2", "a", "L11", "L12", "L13", "L_o1", "L_o2",
             "I_D1", "I_D3", "I_R1", "I_R3", "I_rotor1", "I_rotor2"),
        )
        check_nonnegative_field(self, "g")
        derived = {
            "I_D1": 0.25 * self.m_D * self.a**2,
            "I_D3": 0.5 * self.m_D * self.a**2,
            "I_R1": (self.m_R1 * self.L11**2 + self.m_R2 * self.L12**2) / 3.0,
            "I_R3": (self.m_R1 * self.L11**2 + self.m_R2 * self.L12**2) / 3.0,
            "I_rotor1": self.m_o1 * self.L_o1**2 / 12.0,
            "I_rotor2": self.m_o2 * self.L_o2**2 / 12.0,
        }
        for name, value in derived.items():
            if getattr(self, name) is None:
                object.__setattr__(self, name, float(value))

    @property
    def m_R(self) -> float:
        """Rod mass m_R = m_R1 + m_R2."""
        return self.m_R1 + self.m_R2

    @property
    def m(self) -> float:
        """Total mass m = m_D + m_R + m_o1 + m_o2 of (2.56)."""
        return self.m_D + self.m_R + self.m_o1 + self.m_o2

    def as_array(self) -> np.ndarray:
        """Parameter vector in the order of ``nonholo_envs.derivation.disk.PARAM_NAMES``."""
        return np.array(
            [self.a, self.g, self.m_D, self.m_R, self.m_o1, self.m_o2, self.L12, self.L13,
             self.I_D1, self.I_D3, self.I_R1, self.I_R3, self.I_rotor1, self.I_rotor2],
            dtype=np.float64,
        )


#: Table 5.1's "system values" (chapter 5, cases 1-6): the plant's parameters that differ
#: from :class:`DiskParams` (the controllers keep DiskParams(), the "controller values").
TABLE_5_1 = {
    1: dict(m_D=8.0, m_R1=0.6, m_R2=0.25, m_o1=0.4, m_o2=0.4),
    2: dict(m_D=12.0, m_R1=0.9, m_R2=0.25, m_o1=0.6, m_o2=0.6),
    3: dict(L11=0.2, L12=0.6, L13=0.41, L_o1=0.24, L_o2=0.24),
    4: dict(L11=0.3, L12=0.9, L13=0.6, L_o1=0.36, L_o2=0.36),
    5: dict(a=0.36),
    6: dict(a=0.44),
}


def table_5_1(case: int) -> DiskParams:
    """The plant of Table 5.1's ``case`` (1-6); ValueError for another case."""
    if case not in TABLE_5_1:
        raise ValueError(f"Table 5.1 has cases 1-6, got {case!r}")
    return DiskParams(**TABLE_5_1[case])


def section_3_3_state() -> np.ndarray:
    """Section 3.3's initial state (q, qd, x_c, y_c) (12): theta = 60 deg, phi = pi/2,
    psi1_dot = 4 rad/s, at the origin, everything else 0."""
    y = np.zeros(12)
    y[0], y[1], y[7] = math.radians(60.0), math.pi / 2, 4.0
    return y


@njit(cache=True)
def _mass_bias_batch(model, Q, QD, p, Ms, hs):  # noqa: N803
    for i in range(Q.shape[0]):
        kernels.disk_mass_bias(model, Q[i], QD[i], p, Ms[i], hs[i])


@njit(cache=True)
def _accel_batch(model, Q, QD, TAU, p, out):  # noqa: N803
    M = np.empty((5, 5))
    h = np.empty(5)
    ok = np.empty(Q.shape[0], dtype=np.bool_)
    for i in range(Q.shape[0]):
        ok[i] = kernels.disk_accelerations(model, Q[i], QD[i], TAU[i], p, out[i], M, h)
    return ok


@njit(cache=True)
def _energy_batch(model, Q, QD, p, out):  # noqa: N803
    for i in range(Q.shape[0]):
        out[i] = kernels.disk_energy(model, Q[i], QD[i], p)


_H_THETA = 15  # h_theta's place in mass_bias_terms' result (after M's 15 upper-triangle entries)


@njit(cache=True)
def _balance_lean(model, p, turn_rate, psi1_rate, alpha1, alpha2):
    """Root of h_theta nearest pi/2 within +-1.4 rad (bracketed on a 0.1 rad grid, then the
    Illinois method to 1e-14 rad); NaN if there is none.  See
    :meth:`DiskRodRotors.balance_lean`."""
    if turn_rate == 0.0:
        return 0.5 * np.pi
    q = np.zeros(5)
    qd = np.zeros(5)
    q[3], q[4] = alpha1, alpha2
    qd[1], qd[2] = turn_rate, psi1_rate
    M = np.empty((5, 5))
    h = np.empty(5)
    c1, s1, c2, s2 = math.cos(alpha1), math.sin(alpha1), math.cos(alpha2), math.sin(alpha2)

    def h_theta(theta):
        if model == kernels.EXACT:  # only h_theta's share of the generated arithmetic (same values)
            return mass_bias_terms(c1, c2, math.cos(theta), s1, s2, math.sin(theta), 0.0,
                                   turn_rate, psi1_rate, 0.0, 0.0, p[0], p[1], p[2], p[3], p[4],
                                   p[5], p[6], p[7], p[8], p[9], p[10], p[11], p[12],
                                   p[13])[_H_THETA]
        q[0] = theta
        kernels.disk_mass_bias(model, q, qd, p, M, h)
        return h[0]

    step = 0.1
    h_mid = h_theta(0.5 * np.pi)
    if h_mid == 0.0:
        return 0.5 * np.pi
    inner = np.array([h_mid, h_mid])
    for i in range(1, 15):
        for side in range(2):
            b = 0.5 * np.pi + (i if side == 0 else -i) * step
            fb = h_theta(b)
            if fb * inner[side] <= 0.0:
                a = b - step if side == 0 else b + step
                fa = inner[side]
                last = 0
                for _ in range(100):  # Illinois: regula falsi that halves a stale end
                    c = b - fb * (b - a) / (fb - fa)
                    fc = h_theta(c)
                    if fc * fb < 0.0:
                        a, fa = b, fb
                        last = 0
                    else:
                        if last == 1:
                            fa *= 0.5
                        last = 1
                    b, fb = c, fc
                    if abs(b - a) < 1e-14 or fc == 0.0:
                        break
                return b
            inner[side] = fb
    return np.nan


class DiskRodRotors(CompiledPlant):
    """The disk-rod-rotors plant: equations (2.60) and (2.73), no Gymnasium.

    Parameters
    ----------
    params : DiskParams, optional
        Physical parameters; default :class:`DiskParams()` (section 3.3).
    model : {"exact", "thesis"}
        ``"exact"`` (default): h(q, qd) from the first-principles derivation
        (:mod:`nonholo_envs.derivation.disk`, Kane's method with the rolling constraint).
        ``"thesis"``: the printed M of (2.60) and h of Appendix A, for reproduction studies.
        The two share M(q); their h differ by a gyroscopic term that does no work.

    Notes
    -----
    Every method accepts a single state (arrays of shape (5,)) or a batch (shape (N, 5)) and
    returns results of the matching shape.  Torque arrays have 3 entries per state.
    """

    params_type = DiskParams
    n_q = 5
    n_tau = 3

    # ---------------------------------------------------------------------------------------
    def mass_matrix(self, q) -> np.ndarray:
        """M(q) of (2.60), shape (5, 5) or (N, 5, 5)."""
        Q, single = as_batch(q, 5, "q")
        Ms, _ = self._mass_bias(Q, np.zeros_like(Q))
        return Ms[0] if single else Ms

    def bias(self, q, qd) -> np.ndarray:
        """h(q, qd) of (2.60) (Coriolis, centrifugal, gyroscopic and gravity terms)."""
        (Q, QD), single = as_batches((q, 5, "q"), (qd, 5, "qd"))
        _, hs = self._mass_bias(Q, QD)
        return hs[0] if single else hs

    def _mass_bias(self, Q, QD):  # noqa: N803
        Ms = np.empty((Q.shape[0], 5, 5))
        hs = np.empty((Q.shape[0], 5))
        _mass_bias_batch(self._model, Q, QD, self._p, Ms, hs)
        return Ms, hs

    def generalized_force(self, tau) -> np.ndarray:
        """Gamma = (0, 0, Gamma_psi1, Gamma_alpha1, Gamma_alpha2) of (2.60)."""
        T, single = as_batch(tau, 3, "tau")
        G = np.zeros((T.shape[0], 5))
        G[:, 2:] = T
        return G[0] if single else G

    def accelerations(self, q, qd, tau) -> np.ndarray:
        """qdd solving M(q) qdd + h(q, qd) = Gamma.

        Raises
        ------
        FloatingPointError
            If M(q) is singular at the given state (it is not for physical parameters).
        """
        (Q, QD, T), single = as_batches((q, 5, "q"), (qd, 5, "qd"), (tau, 3, "tau"))
        out = np.empty_like(Q)
        ok = _accel_batch(self._model, Q, QD, T, self._p, out)
        if not np.all(ok):
            raise FloatingPointError("M(q) is singular at the given state")
        return out[0] if single else out

    def energy(self, q, qd):
        """Total energy T + V: T = qd.M(q).qd / 2, V of (2.46)."""
        (Q, QD), single = as_batches((q, 5, "q"), (qd, 5, "qd"))
        out = np.empty(Q.shape[0])
        _energy_batch(self._model, Q, QD, self._p, out)
        return float(out[0]) if single else out

    def power(self, qd, tau):
        """Power of the inputs, Gamma . qd (= dE/dt along solutions)."""
        (QD, T), single = as_batches((qd, 5, "qd"), (tau, 3, "tau"))
        out = np.einsum("ij,ij->i", QD[:, 2:], T)
        return float(out[0]) if single else out

    def contact_velocity(self, q, qd) -> np.ndarray:
        """(dx_c/dt, dy_c/dt) of the contact point, (2.73)."""
        (Q, QD), single = as_batches((q, 5, "q"), (qd, 5, "qd"))
        a = self.params.a
        v = np.stack([a * QD[:, 2] * np.sin(Q[:, 1]), -a * QD[:, 2] * np.cos(Q[:, 1])], axis=1)
        return v[0] if single else v

    def contact_point_offset(self, q) -> np.ndarray:
        """a i_theta: the contact point relative to the disk centre, (2.72), shape (3,)."""
        Q, single = as_batch(q, 5, "q")
        th, ph = Q[:, 0], Q[:, 1]
        a = self.params.a
        r = a * np.stack(
            [np.cos(th) * np.cos(ph), np.cos(th) * np.sin(ph), -np.sin(th)], axis=1
        )
        return r[0] if single else r

    def rhs(self, state, tau) -> np.ndarray:
        """d/dt of the full state (q, qd, x_c, y_c), shape (12,) or (N, 12)."""
        (Y, T), single = as_batches((state, 12, "state"), (tau, 3, "tau"))
        qdd = self.accelerations(Y[:, :5], Y[:, 5:10], T)
        out = np.concatenate([Y[:, 5:10], qdd, self.contact_velocity(Y[:, :5], Y[:, 5:10])], 1)
        return out[0] if single else out

    def balance_lean(self, turn_rate: float, psi1_rate: float, alpha=(0.0, 0.0)) -> float:
        """theta of the steady turn: the root of the theta row of h in (2.60) nearest upright.

        A steady turn (theta_dot = 0, constant phi_dot and psi1_dot, rotors at rest) needs no
        torque on theta when h_theta(theta, phi_dot, psi1_dot) = 0.  This is the lean at which
        rotor 1 needs no steady torque: the disk rolls like a coin on a circle of radius
        a |psi1_rate / turn_rate|.
        (The phi, psi1 and alpha2 rows vanish there; the alpha1 row leaves a small gyroscopic
        torque, 5e-4 N m on the default circle of (3.12).)

        Parameters
        ----------
        turn_rate, psi1_rate : float
            phi_dot and psi1_dot of the turn (rad/s).
        alpha : (float, float)
            Rotor angles (they enter M(q) and so h).

        Returns
        -------
        float
            theta in (pi/2 - 1.4, pi/2 + 1.4), to 1e-14 rad; pi/2 for ``turn_rate = 0``.

        Raises
        ------
        ValueError
            If the rates are not finite or no balancing lean exists within 80 deg of upright.
        """
        w, s = float(turn_rate), float(psi1_rate)
        if not (math.isfinite(w) and math.isfinite(s)):
            raise ValueError(f"turn_rate and psi1_rate must be finite, got {w!r}, {s!r}")
        a1, a2 = (float(x) for x in alpha)
        theta = _balance_lean(self._model, self._p, w, s, a1, a2)
        if not np.isfinite(theta):
            raise ValueError(f"no steady turn balances the lean within 80 deg of upright at "
                             f"turn_rate={w} rad/s, psi1_rate={s} rad/s")
        return float(theta)

    @staticmethod
    def state(q, qd, contact=(0.0, 0.0)) -> np.ndarray:
        """Assemble the full state (q, qd, x_c, y_c) used by :mod:`nonholo_envs.sim`."""
        out = np.concatenate([np.asarray(q, float), np.asarray(qd, float),
                              np.asarray(contact, float)])
        if out.shape != (12,):
            raise ValueError("state needs q (5), qd (5) and contact (2)")
        return out
