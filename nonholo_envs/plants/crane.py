"""The articulated crane of chapter 6: two wheeled links joined at O, a load hanging from O.

Coordinates q = (x, theta, alpha) (section 6.3): horizontal position of O, angle between the
links, and swing angle of the load; inputs u = (u1, u2), the wheel torques.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from nonholo_envs.plants import _kernels as kernels
from nonholo_envs.plants._base import CompiledPlant
from nonholo_envs.plants._crane_generated import mass_bias_input
from nonholo_envs.plants._validation import (
    as_batch,
    as_batches,
    check_nonnegative_field,
    check_positive_fields,
)

#: Section 6.7's start: theta = 1.45 rad (x = 0, alpha = 0, at rest)
SECTION_6_7_THETA = 1.45


def section_6_7_state() -> np.ndarray:
    """Section 6.7's initial state (q, qd) (6): x = 0, theta = 1.45 rad, alpha = 0, at
    rest."""
    return np.array([0.0, SECTION_6_7_THETA, 0.0, 0.0, 0.0, 0.0])


@dataclass(frozen=True)
class CraneParams:
    """Parameters of the articulated crane; defaults are those of section 6.7.

    Attributes
    ----------
    M : float
        Mass of the hanging load (kg), on a massless rod of length L.
    m : float
        Mass of each link (kg), uniform, of length l.
    m0 : float
        Mass of the joint O (kg).
    m_D : float
        Mass of each wheel (kg), radius a.
    l, L, a : float
        Link length, load-rod length (L < l) and wheel radius (a < l), in m.
    g : float
        Gravitational acceleration (>= 0).
    I_D : float, optional
        Wheel inertia about its axle; the dissertation does not state it: default m_D a^2 / 2
        (uniform disk).
    I_R : float, optional
        Link inertia about its centre of mass; default m l^2 / 12 (uniform link, which is what
        N22 = (2/3) m l01^2 of (6.15) implies).

    Notes
    -----
    The wheel torque u_i is taken as the generalized force on the wheel angle psi_i (no
    reaction torque on the links), as the printed input matrix E of (6.15) implies.
    """

    M: float = 1000.0
    m: float = 100.0
    m0: float = 50.0
    m_D: float = 50.0
    l: float = 4.0  # noqa: E741 - the dissertation's name
    L: float = 2.5
    a: float = 0.5
    g: float = 9.81
    I_D: float | None = None
    I_R: float | None = None

    def __post_init__(self) -> None:
        check_positive_fields(self, ("M", "m", "m0", "m_D", "l", "L", "a", "I_D", "I_R"))
        check_nonnegative_field(self, "g")
        if not self.L < self.l:
            raise ValueError(f"CraneParams.L must be < l (section 6.2); got L={self.L}, l={self.l}")
        if not self.a < self.l:
            raise ValueError(f"CraneParams.a must be < l; got a={self.a}, l={self.l}")
        if self.I_D is None:
            object.__setattr__(self, "I_D", 0.5 * self.m_D * self.a**2)
        if self.I_R is None:
            object.__setattr__(self, "I_R", self.m * self.l**2 / 12.0)

    @property
    def l01(self) -> float:
        """l01 = l / 2 (section 6.3)."""
        return 0.5 * self.l

    @property
    def theta_s(self) -> float:
        """Smallest physical link angle, where the wheels touch: 2 asin(a / l), (6.19)."""
        return 2.0 * math.asin(self.a / self.l)

    @property
    def theta_o(self) -> float:
        """Largest physical link angle, where the load touches the ground, (6.19)."""
        return 2.0 * math.acos((self.L - self.a) / self.l)

    def as_array(self) -> np.ndarray:
        """Parameter vector in the order of ``nonholo_envs.derivation.crane.PARAM_NAMES``."""
        return np.array(
            [self.M, self.m, self.m0, self.m_D, self.l, self.L, self.a, self.g, self.I_D,
             self.I_R],
            dtype=np.float64,
        )


@njit(cache=True)
def _full_batch(Q, QD, p, Ms, hs, Bs):  # noqa: N803
    for i in range(Q.shape[0]):
        mass_bias_input(Q[i], QD[i], p, Ms[i], hs[i], Bs[i])


@njit(cache=True)
def _reduced_batch(model, Q, QD, p, Ns, fs, Es, Hs):  # noqa: N803
    work = kernels.crane_workspace()
    for i in range(Q.shape[0]):
        kernels.crane_reduced(model, Q[i], QD[i], p, Ns[i], fs[i], Es[i], Hs[i], work)


@njit(cache=True)
def _accel_batch(model, Q, QD, U, p, out):  # noqa: N803
    ok = np.empty(Q.shape[0], dtype=np.bool_)
    ws = kernels.crane_reduced_workspace()
    for i in range(Q.shape[0]):
        ok[i] = kernels.crane_accelerations(model, Q[i], QD[i], U[i], p, out[i], ws)
    return ok


@njit(cache=True)
def _energy_batch(Q, QD, p, out):  # noqa: N803
    for i in range(Q.shape[0]):
        out[i] = kernels.crane_energy(Q[i], QD[i], p)


class Crane(CompiledPlant):
    """The articulated crane plant, (6.15)-(6.16), no Gymnasium.

    Parameters
    ----------
    params : CraneParams, optional
        Physical parameters; default :class:`CraneParams()` (section 6.7).
    model : {"exact", "thesis"}
        ``"exact"`` (default): first-principles equations (:mod:`nonholo_envs.derivation.crane`).
        ``"thesis"``: N, f, E, H, G exactly as printed in (6.15)-(6.16), including the misprint
        in h2 (l01 where l01^2 belongs), which makes the energy drift.

    Notes
    -----
    Methods accept one state (shape (3,)) or a batch (shape (N, 3)).
    """

    params_type = CraneParams
    n_q = 3
    n_u = 2

    def _full(self, q, qd):
        (Q, QD), single = as_batches((q, 3, "q"), (qd, 3, "qd"))
        n = Q.shape[0]
        Ms, hs, Bs = np.empty((n, 3, 3)), np.empty((n, 3)), np.empty((n, 3, 2))
        _full_batch(Q, QD, self._p, Ms, hs, Bs)
        return Ms, hs, Bs, single

    def mass_matrix(self, q) -> np.ndarray:
        """Exact mass matrix of the unreduced equations M(q) qdd + h = B(q) u, shape (3, 3)."""
        Q, _ = as_batch(q, 3, "q")
        Ms, _, _, single = self._full(q, np.zeros_like(Q))
        return Ms[0] if single else Ms

    def bias(self, q, qd) -> np.ndarray:
        """Exact h(q, qd) of M(q) qdd + h(q, qd) = B(q) u."""
        _, hs, _, single = self._full(q, qd)
        return hs[0] if single else hs

    def input_matrix(self, q) -> np.ndarray:
        """B(q), shape (3, 2): generalized forces on (x, theta, alpha) per unit wheel torque."""
        Q, _ = as_batch(q, 3, "q")
        _, _, Bs, single = self._full(q, np.zeros_like(Q))
        return Bs[0] if single else Bs

    def reduced_form(self, q, qd) -> dict[str, np.ndarray]:
        """The form (6.15)-(6.16): N q'' + f = E u and alpha'' = H1 x'' + H2 theta'' + G.

        Returns a dict with keys ``"N"`` (2x2), ``"f"`` (2), ``"E"`` (2x2), ``"H"`` (2) and
        ``"G"`` (scalar), batched along a leading axis for batched input.  For
        ``model="exact"`` they follow from the exact M, h, B; for ``"thesis"`` they are the
        printed formulas.
        """
        (Q, QD), single = as_batches((q, 3, "q"), (qd, 3, "qd"))
        n = Q.shape[0]
        Ns, fs, Es = np.empty((n, 2, 2)), np.empty((n, 2)), np.empty((n, 2, 2))
        Hs = np.empty((n, 3))
        _reduced_batch(self._model, Q, QD, self._p, Ns, fs, Es, Hs)
        out = {"N": Ns, "f": fs, "E": Es, "H": Hs[:, :2], "G": Hs[:, 2]}
        if single:
            out = {key: (v[0] if key != "G" else float(v[0])) for key, v in out.items()}
        return out

    def accelerations(self, q, qd, u) -> np.ndarray:
        """(x'', theta'', alpha'') from (6.15)-(6.16) with wheel torques u = (u1, u2)."""
        (Q, QD, U), single = as_batches((q, 3, "q"), (qd, 3, "qd"), (u, 2, "u"))
        out = np.empty_like(Q)
        ok = _accel_batch(self._model, Q, QD, U, self._p, out)
        if not np.all(ok):
            raise FloatingPointError("N(q) is singular at the given state")
        return out[0] if single else out

    def energy(self, q, qd):
        """Total energy T + V of the crane (wheels, links, joint, load), from (6.14)."""
        (Q, QD), single = as_batches((q, 3, "q"), (qd, 3, "qd"))
        out = np.empty(Q.shape[0])
        _energy_batch(Q, QD, self._p, out)
        return float(out[0]) if single else out

    def power(self, q, qd, u):
        """Power of the wheel torques, (B(q) u) . qd = u1 dpsi1/dt + u2 dpsi2/dt."""
        (Q, QD, U), single = as_batches((q, 3, "q"), (qd, 3, "qd"), (u, 2, "u"))
        Bs = self.input_matrix(Q)
        out = np.einsum("ij,ijk,ik->i", QD, Bs, U)
        return float(out[0]) if single else out

    def wheel_rates(self, q, qd) -> np.ndarray:
        """(dpsi1/dt, dpsi2/dt) from the rolling constraints (6.13)."""
        (Q, QD), single = as_batches((q, 3, "q"), (qd, 3, "qd"))
        p = self.params
        c = p.l01 * QD[:, 1] * np.cos(0.5 * Q[:, 1])
        out = np.stack([(QD[:, 0] - c) / p.a, (QD[:, 0] + c) / p.a], axis=1)
        return out[0] if single else out

    def rhs(self, state, u) -> np.ndarray:
        """d/dt of the state (x, theta, alpha, x', theta', alpha')."""
        Y, single = as_batch(state, 6, "state")
        out = np.concatenate([Y[:, 3:], self.accelerations(Y[:, :3], Y[:, 3:], u)], axis=1)
        return out[0] if single else out
