"""The dissertation's inverse-dynamics layers, compiled (numba) and shared by the environments'
action modes and the controllers of :mod:`baselines`.

Disk-rod-rotors (chapter 3)
    :func:`disk_omega_F`        Omega(q) and F(q, p) of (2.62)-(2.66), from M and h of (2.60).
    :func:`inverse_dynamics_u`  Gamma' = Omega(q) u + F(q, p), (3.1), so that
                                (theta'', phi'', psi1'') = (u1, u2, u3), (3.2).
    :func:`auxiliary_nu`        (du3/dt, u2) of (3.8) from nu = (nu1, nu2), so that the contact
                                point obeys (x_c''', y_c''') = nu, (3.9).
    :func:`contact_jerk`        its inverse: the nu of given (du3/dt, u2), (3.6)-(3.7).
    :func:`contact_velocity`, :func:`contact_acceleration`
                                the contact point's velocity (2.73) and its derivative.
Crane (chapter 6)
    :func:`inverse_dynamics_v`  u = E^{-1} (N v + f), (6.20), so that (x'', theta'') = v, (6.21).
    :func:`command_filter`      dv/dt = (delta - v) / beta, (6.23).

All of them take the *nominal* parameter vector and model code of whoever applies them (an
environment's ``nominal_params`` or a controller's own), so model mismatch (chapter 5) is the
plant's parameters differing from the ones passed here.  Python wrappers with checks are at the
bottom of the module.
"""

from __future__ import annotations

from math import cos, sin

import numpy as np
from numba import njit

from nonholo_envs.plants import Crane, DiskRodRotors
from nonholo_envs.plants import _kernels as kernels
from nonholo_envs.plants._validation import as_batches


@njit(cache=True, inline="always")
def omega_F_terms(m00, m01, m11, m12, m22, m33, m44, h0, h1, h2, h3, h4, sin_theta):
    """The entries of Omega (2.64) and F (2.63) from those of M and h of (2.60):
    (o01, o02, o10, o11, o20, o21, o22, f0, f1, f2); o00 = o12 = 0.

    Uses only the structure of M(q): m13 = m15 = m24 = m34 = m35 = m45 = 0, m14 = m44 and
    m25 = -m55 sin(theta), which both the exact and the printed model have.  Scalars in and
    out, shared by :func:`disk_omega_F` and the SIMD lane kernels.
    """
    s = sin_theta
    return (m12, m22,
            -(m00 - m33),  # -m'11, (2.65)
            -m01,
            m01 / s,
            (m11 - m44 * s * s) / s,  # m'22 / sin(theta), (2.66)
            m12 / s,
            h2, h3 - h0, h4 + h1 / s)


@njit(cache=True, inline="always")
def gamma_terms(o01, o02, o10, o11, o20, o21, o22, f0, f1, f2, u0, u1, u2):
    """Gamma' = Omega u + F, (3.1), from the entries of :func:`omega_F_terms`."""
    return (0.0 * u0 + o01 * u1 + o02 * u2 + f0,
            o10 * u0 + o11 * u1 + 0.0 * u2 + f1,
            o20 * u0 + o21 * u1 + o22 * u2 + f2)


@njit(cache=True, inline="always")
def disk_omega_F(M, h, sin_theta, Om, F):
    """Omega (3x3) of (2.64) and F (3) of (2.63) from the rows of (2.60)
    (:func:`omega_F_terms`)."""
    o01, o02, o10, o11, o20, o21, o22, f0, f1, f2 = omega_F_terms(
        M[0, 0], M[0, 1], M[1, 1], M[1, 2], M[2, 2], M[3, 3], M[4, 4], h[0], h[1], h[2], h[3],
        h[4], sin_theta)
    Om[0, 0] = 0.0
    Om[0, 1] = o01
    Om[0, 2] = o02
    Om[1, 0] = o10
    Om[1, 1] = o11
    Om[1, 2] = 0.0
    Om[2, 0] = o20
    Om[2, 1] = o21
    Om[2, 2] = o22
    F[0] = f0
    F[1] = f1
    F[2] = f2


@njit(cache=True, inline="always")
def inverse_dynamics_u(model, q, qd, u, p, tau, M, h, Om, F):
    """Gamma' = Omega(q) u + F(q, p), (3.1), written into ``tau``; False where sin(theta) = 0."""
    s = sin(q[0])
    if abs(s) < 1e-12:
        return False
    kernels.disk_mass_bias(model, q, qd, p, M, h)
    disk_omega_F(M, h, s, Om, F)
    tau[0], tau[1], tau[2] = gamma_terms(Om[0, 1], Om[0, 2], Om[1, 0], Om[1, 1], Om[2, 0],
                                         Om[2, 1], Om[2, 2], F[0], F[1], F[2], u[0], u[1], u[2])
    return True


@njit(cache=True, inline="always")
def auxiliary_nu(a, phi, phi_d, psi1_d, u3, nu1, nu2):
    """(du3/dt, u2) of (3.8), with g_c1, g_c2 of (3.4)-(3.5) and Lambda of (3.7).

    ``a`` is the (nominal) disk radius.  Singular where psi1_d = 0 (det Lambda = psi1_d);
    the caller must check.
    """
    return auxiliary_nu_terms(a, sin(phi), cos(phi), phi_d, psi1_d, u3, nu1, nu2)


@njit(cache=True, inline="always")
def auxiliary_nu_terms(a, sin_phi, cos_phi, phi_d, psi1_d, u3, nu1, nu2):
    """:func:`auxiliary_nu` from sin(phi), cos(phi) (shared with the SIMD lane kernels)."""
    sp = sin_phi
    cp = cos_phi
    g1 = 2.0 * u3 * phi_d * cp - psi1_d * phi_d * phi_d * sp
    g2 = 2.0 * u3 * phi_d * sp + psi1_d * phi_d * phi_d * cp
    r1 = nu1 - a * g1
    r2 = nu2 - a * g2
    du3 = (sp * r1 - cp * r2) / a
    u2 = (cp * r1 + sp * r2) / (a * psi1_d)
    return du3, u2


@njit(cache=True, inline="always")
def contact_jerk(a, phi, phi_d, psi1_d, u3, du3, u2):
    """(x_c''', y_c''') = a g_c + a Lambda (du3/dt, u2) of (3.6)-(3.7): the inverse of (3.8).

    The nu for which :func:`auxiliary_nu` returns (``du3``, ``u2``).
    """
    sp = sin(phi)
    cp = cos(phi)
    g1 = 2.0 * u3 * phi_d * cp - psi1_d * phi_d * phi_d * sp
    g2 = 2.0 * u3 * phi_d * sp + psi1_d * phi_d * phi_d * cp
    return (a * (g1 + sp * du3 + cp * psi1_d * u2),
            a * (g2 - cp * du3 + sp * psi1_d * u2))


@njit(cache=True, inline="always")
def contact_velocity(a, phi, psi1_d):
    """(x_c', y_c') of (2.73): the contact point rolls along the disk's heading."""
    return contact_velocity_terms(a, sin(phi), cos(phi), psi1_d)


@njit(cache=True, inline="always")
def contact_velocity_terms(a, sin_phi, cos_phi, psi1_d):
    """:func:`contact_velocity` from sin(phi), cos(phi) (e.g. as observed)."""
    return a * psi1_d * sin_phi, -a * psi1_d * cos_phi


@njit(cache=True, inline="always")
def contact_acceleration(a, phi, phi_d, psi1_d, psi1_dd):
    """(x_c'', y_c'') from differentiating (2.73)."""
    sp = sin(phi)
    cp = cos(phi)
    return (a * (psi1_dd * sp + psi1_d * phi_d * cp),
            a * (-psi1_dd * cp + psi1_d * phi_d * sp))


@njit(cache=True, inline="always")
def inverse_dynamics_v(model, q, qd, v, p, u, ws):
    """Wheel torques u = E^{-1} (N v + f) of (6.20); False where cos(theta/2) = 0."""
    N, f, E, H, work = ws
    kernels.crane_reduced(model, q, qd, p, N, f, E, H, work)
    ok, u0, u1 = wheel_torques_terms(N[0, 0], N[0, 1], N[1, 0], N[1, 1], f[0], f[1], E[0, 0],
                                     E[0, 1], E[1, 0], E[1, 1], v[0], v[1])
    if ok:
        u[0] = u0
        u[1] = u1
    return ok


@njit(cache=True, inline="always")
def wheel_torques_terms(n00, n01, n10, n11, f0, f1, e00, e01, e10, e11, v0, v1):
    """(ok, u) of (6.20) from the entries of N, f, E; ``ok`` False where |det E| < 1e-12
    (u is then meaningless).  Shared with the SIMD lane kernels."""
    r0 = n00 * v0 + n01 * v1 + f0
    r1 = n10 * v0 + n11 * v1 + f1
    det = e00 * e11 - e01 * e10
    ok = not (abs(det) < 1e-12)
    d = det if ok else 1.0
    return ok, (e11 * r0 - e01 * r1) / d, (e00 * r1 - e10 * r0) / d


@njit(cache=True, inline="always")
def command_filter(v, delta, beta):
    """dv_i/dt = (delta_i - v_i) / beta_i, (6.23)."""
    return command_filter_terms(v[0], v[1], delta[0], delta[1], beta[0], beta[1])


@njit(cache=True, inline="always")
def command_filter_terms(v0, v1, delta0, delta1, beta0, beta1):
    """:func:`command_filter` on scalars (shared with the SIMD lane kernels)."""
    return (delta0 - v0) / beta0, (delta1 - v1) / beta1


# --------------------------------------------------------------------------------------------
# Python wrappers (single or batched states), with checks
# --------------------------------------------------------------------------------------------
@njit(cache=True)
def _u_batch(model, Q, QD, U, p, out):  # noqa: N803
    M = np.empty((5, 5))
    h = np.empty(5)
    Om = np.empty((3, 3))
    F = np.empty(3)
    ok = np.empty(Q.shape[0], dtype=np.bool_)
    for i in range(Q.shape[0]):
        ok[i] = inverse_dynamics_u(model, Q[i], QD[i], U[i], p, out[i], M, h, Om, F)
    return ok


@njit(cache=True)
def _v_batch(model, Q, QD, V, p, out):  # noqa: N803
    ws = kernels.crane_reduced_workspace()
    ok = np.empty(Q.shape[0], dtype=np.bool_)
    for i in range(Q.shape[0]):
        ok[i] = inverse_dynamics_v(model, Q[i], QD[i], V[i], p, out[i], ws)
    return ok


def disk_torques_from_u(disk: DiskRodRotors, q, qd, u) -> np.ndarray:
    """Gamma' of (3.1) for the auxiliary input u = (u1, u2, u3), using ``disk``'s parameters and
    model (pass the nominal plant to model a controller's knowledge).

    Raises
    ------
    ValueError
        On wrong shapes, non-finite input, or sin(theta) = 0 (Omega of (2.64) is singular).
    """
    (Q, QD, U), single = as_batches((q, 5, "q"), (qd, 5, "qd"), (u, 3, "u"))
    out = np.empty_like(U)
    ok = _u_batch(disk.kernel_model, Q, QD, U, disk.kernel_params, out)
    if not np.all(ok):
        raise ValueError("(3.1) is singular where sin(theta) = 0 (the disk lies flat)")
    return out[0] if single else out


def disk_nu_layer(a: float, phi: float, phi_d: float, psi1_d: float, u3: float,
                  nu) -> tuple[float, float]:
    """(du3/dt, u2) of (3.8) for nu = (nu1, nu2) with disk radius ``a``.

    Raises
    ------
    ValueError
        Where psi1_d = 0 (Lambda of (3.7) is singular) or on non-finite input.
    """
    nu = np.asarray(nu, dtype=float)
    vals = np.array([a, phi, phi_d, psi1_d, u3, *nu])
    if nu.shape != (2,) or not np.all(np.isfinite(vals)):
        raise ValueError("nu must be 2 finite numbers and the state finite")
    if abs(psi1_d) < 1e-12:
        raise ValueError("(3.8) is singular where dpsi1/dt = 0 (det Lambda = dpsi1/dt, (3.7))")
    return auxiliary_nu(a, phi, phi_d, psi1_d, u3, nu[0], nu[1])


def crane_torques_from_v(crane: Crane, q, qd, v) -> np.ndarray:
    """Wheel torques of (6.20) for v = (v1, v2), with ``crane``'s parameters and model."""
    (Q, QD, V), single = as_batches((q, 3, "q"), (qd, 3, "qd"), (v, 2, "v"))
    out = np.empty_like(V)
    ok = _v_batch(crane.kernel_model, Q, QD, V, crane.kernel_params, out)
    if not np.all(ok):
        raise ValueError("(6.20) is singular where cos(theta/2) = 0 (det E = 0, (6.17))")
    return out[0] if single else out
