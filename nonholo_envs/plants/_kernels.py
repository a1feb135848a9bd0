"""Compiled (numba) kernels shared by the plants and the integrators.

State layouts
-------------
disk  : y = (theta, phi, psi1, alpha1, alpha2, d/dt of those five, x_c, y_c)   (12)
crane : y = (x, theta, alpha, d/dt of those three)                             (6)

``model`` is 0 for the exact (first-principles) equations and 1 for the printed ones.
"""

# ruff: noqa: N803, N806  (matrix names follow the dissertation: M, N, E, H, G)
from __future__ import annotations

from math import cos, sin

import numpy as np
from numba import njit

from nonholo_envs.plants._crane_generated import mass_bias_input as crane_exact_mass_bias_input
from nonholo_envs.plants._disk_generated import mass_bias as disk_exact_mass_bias

EXACT = 0
THESIS = 1
_MODELS = {"exact": EXACT, "thesis": THESIS}


def model_code(model: str) -> int:
    """The kernels' code of a model name ("exact": (2.60) / (6.15) as derived, "thesis": the
    dissertation's printed equations); ValueError naming the allowed names."""
    try:
        return _MODELS[model]
    except (KeyError, TypeError):
        raise ValueError(
            f"unknown model {model!r}; allowed: {', '.join(repr(m) for m in _MODELS)}"
        ) from None

DISK_NQ = 5
DISK_NY = 12
CRANE_NQ = 3
CRANE_NY = 6


# --------------------------------------------------------------------------------------------
# small dense linear algebra
# --------------------------------------------------------------------------------------------
@njit(cache=True)
def solve_small(A, b, x):
    """Solve A x = b for a small dense matrix by Gaussian elimination with partial pivoting.

    ``A`` and ``b`` are overwritten.  Returns False if A is numerically singular.
    """
    n = b.shape[0]
    for k in range(n):
        piv = k
        big = abs(A[k, k])
        for i in range(k + 1, n):
            if abs(A[i, k]) > big:
                big = abs(A[i, k])
                piv = i
        if big == 0.0 or not np.isfinite(big):
            return False
        if piv != k:
            for j in range(n):
                tmp = A[k, j]
                A[k, j] = A[piv, j]
                A[piv, j] = tmp
            tmp = b[k]
            b[k] = b[piv]
            b[piv] = tmp
        inv = 1.0 / A[k, k]
        for i in range(k + 1, n):
            f = A[i, k] * inv
            if f != 0.0:
                for j in range(k + 1, n):
                    A[i, j] -= f * A[k, j]
                b[i] -= f * b[k]
    for i in range(n - 1, -1, -1):
        s = b[i]
        for j in range(i + 1, n):
            s -= A[i, j] * x[j]
        x[i] = s / A[i, i]
    return True


# --------------------------------------------------------------------------------------------
# disk-rod-rotors: printed model, (2.60) and Appendix A
# --------------------------------------------------------------------------------------------
@njit(cache=True)
def disk_thesis_mass_bias(q, qd, p, M, h):
    """Fill M of (2.60) and h of (A.1)-(A.5) exactly as printed.

    The printed model has a single rod inertia I_R1 (= I_R3, section 2.3); p[11] is ignored.
    """
    th = q[0]
    a1 = q[3]
    a2 = q[4]
    dth = qd[0]
    dph = qd[1]
    dps = qd[2]
    da1 = qd[3]
    da2 = qd[4]
    a = p[0]
    g = p[1]
    m_D = p[2]
    m_R = p[3]
    m_o1 = p[4]
    m_o2 = p[5]
    L12 = p[6]
    L13 = p[7]
    I_D1 = p[8]
    I_D3 = p[9]
    I_R1 = p[10]
    Io1 = p[12]  # I_o1^(1)
    Io2 = p[13]  # I_o1^(2)
    m = m_D + m_R + m_o1 + m_o2
    ma2 = m * a * a
    I1 = I_R1 + m_o1 * (L12 * L12 + 2.0 * a * L12) + m_o2 * (L13 * L13 + 2.0 * a * L13)
    st = sin(th)
    ct = cos(th)
    s2 = sin(a2)
    c2 = cos(a2)
    sta = sin(th + a1)
    cta = cos(th + a1)
    cross = m_o1 * a * L12 + m_o2 * a * L13
    for i in range(5):
        for j in range(5):
            M[i, j] = 0.0
    M[0, 0] = I1 + I_D1 + Io1 + Io2 * s2 * s2 + ma2
    M[0, 1] = -Io2 * ct * s2 * c2
    M[0, 3] = Io1
    M[1, 1] = ((I_D1 + Io2) * st * st + (I1 + I_D3 + Io2 * c2 * c2 + ma2) * ct * ct
               + Io1 * cta * cta)
    M[1, 2] = (I_D3 + cross + ma2) * ct
    M[1, 4] = -Io2 * st
    M[2, 2] = I_D3 + ma2
    M[3, 3] = Io1
    M[4, 4] = Io2
    M[1, 0] = M[0, 1]
    M[3, 0] = M[0, 3]
    M[2, 1] = M[1, 2]
    M[4, 1] = M[1, 4]
    # dL/dtheta as printed under (A.5)
    dL = ((I_D1 - I1) * dph * dph * st * ct
          - I_D3 * dph * st * (dps + dph * ct)
          - cross * dph * dps * st
          - Io1 * dph * dph * sta * cta
          - Io2 * dph * ct * (da2 - dph * st)
          + Io2 * dph * st * c2 * (dth * s2 - dph * ct * c2)
          - (a * (m_D + m_R) + m_o1 * (a + L12) + m_o2 * (a + L13)) * g * ct)
    h[0] = (Io2 * (2.0 * dth * da2 * s2 * c2 + dph * da2 * s2 * s2 * ct)
            + Io2 * (dth * dph * st * s2 * c2 - dph * da2 * ct * c2 * c2)
            + ma2 * dph * st * (dps + dph * ct) - dL)
    h[1] = (2.0 * (I_D1 + Io2 - I1 - I_D3 - ma2) * dph * dth * st * ct
            - (I_D3 + cross) * dps * dth * st
            - 2.0 * Io1 * dph * (dth + da1) * cta * sta
            - 2.0 * Io2 * dth * da2 * ct * c2 * c2 + Io2 * dth * dth * st * s2 * c2
            - 2.0 * Io2 * dph * (da2 * ct * ct * s2 * c2 + dth * st * ct * c2 * c2))
    h[2] = -(I_D3 + cross + 2.0 * ma2) * dph * dth * st
    h[3] = Io1 * dph * dph * cta * sta
    h[4] = (-Io2 * dph * dth * ct
            - Io2 * (dth * s2 - dph * c2 * ct) * (dth * c2 + dph * s2 * ct))


@njit(cache=True, inline="always")
def disk_mass_bias(model, q, qd, p, M, h):
    """M(q) and h(q, qd) of (2.60) for the chosen model."""
    if model == EXACT:
        disk_exact_mass_bias(q, qd, p, M, h)
    else:
        disk_thesis_mass_bias(q, qd, p, M, h)


@njit(cache=True)
def disk_potential(theta, p):
    """V of (2.46)."""
    a = p[0]
    return (a * (p[2] + p[3]) + p[4] * (a + p[6]) + p[5] * (a + p[7])) * p[1] * sin(theta)


@njit(cache=True)
def disk_energy(model, q, qd, p):
    """T + V: T = qd^T M(q) qd / 2 with M of (2.60), V of (2.46)."""
    M = np.empty((5, 5))
    h = np.empty(5)
    disk_mass_bias(model, q, qd, p, M, h)
    T = 0.0
    for i in range(5):
        for j in range(5):
            T += 0.5 * qd[i] * M[i, j] * qd[j]
    return T + disk_potential(q[0], p)


@njit(cache=True, inline="always")
def solve_disk_mass(M, b, x):
    """Solve M x = b for the mass matrix of (2.60) by its sparsity; False if singular.

    In (2.60) the spin psi1 couples only to phi, rotor 1 only to theta and rotor 2 only to
    phi (M[0,2] = M[0,4] = M[1,3] = M[2,3] = M[2,4] = M[3,4] = 0), so x2, x3, x4 follow from
    x0, x1 and two Schur complements leave a 2x2 system: about 40 operations against about
    150 for :func:`solve_small`.  Any other pattern, or a non-positive pivot, goes to
    :func:`solve_small` (``M`` and ``b`` are then overwritten).
    """
    if (M[0, 2] != 0.0 or M[0, 4] != 0.0 or M[1, 3] != 0.0 or M[2, 3] != 0.0
            or M[2, 4] != 0.0 or M[3, 4] != 0.0 or M[2, 0] != 0.0 or M[4, 0] != 0.0
            or M[3, 1] != 0.0 or M[3, 2] != 0.0 or M[4, 2] != 0.0 or M[4, 3] != 0.0
            or M[1, 0] != M[0, 1] or M[3, 0] != M[0, 3] or M[2, 1] != M[1, 2]
            or M[4, 1] != M[1, 4]):
        return solve_small(M, b, x)
    ok, x0, x1, x2, x3, x4 = disk_mass_schur(M[0, 0], M[0, 1], M[0, 3], M[1, 1], M[1, 2],
                                             M[1, 4], M[2, 2], M[3, 3], M[4, 4], b[0], b[1],
                                             b[2], b[3], b[4])
    if not ok:
        return solve_small(M, b, x)
    x[0] = x0
    x[1] = x1
    x[2] = x2
    x[3] = x3
    x[4] = x4
    return True


@njit(cache=True, inline="always")
def disk_mass_schur(m00, m01, m03, m11, m12, m14, m22, m33, m44, b0, b1, b2, b3, b4):
    """(ok, x) of M x = b for M of (2.60) with its zeros (:func:`solve_disk_mass`), from the
    nonzero upper-triangle entries: two Schur complements and a 2x2 system.  ``ok`` is False
    where a pivot ``m22``, ``m33``, ``m44`` is not positive or the 2x2 system is not positive
    definite (x is then meaningless).  Scalars in and out, so that the SIMD lane kernels of
    :mod:`nonholo_envs.envs._lanes` inline the same arithmetic."""
    piv = (m22 > 0.0) & (m33 > 0.0) & (m44 > 0.0)
    m22 = m22 if piv else 1.0  # no division by zero on the path the caller discards
    m33 = m33 if piv else 1.0
    m44 = m44 if piv else 1.0
    r2 = m12 / m22
    r3 = m03 / m33
    r4 = m14 / m44
    a00 = m00 - r3 * m03
    a11 = m11 - r2 * m12 - r4 * m14
    c0 = b0 - r3 * b3
    c1 = b1 - r2 * b2 - r4 * b4
    det = a00 * a11 - m01 * m01
    ok = piv & (a00 > 0.0) & (det > 0.0) & (det < np.inf)
    d = det if ok else 1.0
    x0 = (a11 * c0 - m01 * c1) / d
    x1 = (a00 * c1 - m01 * c0) / d
    return ok, x0, x1, (b2 - m12 * x1) / m22, (b3 - m03 * x0) / m33, (b4 - m14 * x1) / m44


@njit(cache=True, inline="always")
def disk_accelerations(model, q, qd, tau, p, qdd, M, h):
    """qdd from M qdd = Gamma - h with Gamma = (0, 0, tau0, tau1, tau2); False if singular."""
    disk_mass_bias(model, q, qd, p, M, h)
    return disk_accelerations_of(tau, qdd, M, h)


@njit(cache=True, inline="always")
def disk_accelerations_of(tau, qdd, M, h):
    """:func:`disk_accelerations` with ``M``, ``h`` of the state already built (overwrites
    ``h``)."""
    h[0] = -h[0]
    h[1] = -h[1]
    h[2] = tau[0] - h[2]
    h[3] = tau[1] - h[3]
    h[4] = tau[2] - h[4]
    return solve_disk_mass(M, h, qdd)


@njit(cache=True, inline="always")
def disk_rhs(y, tau, p, model, dy, M, h, qdd):
    """dy/dt of the full disk state, including the contact point from (2.73)."""
    disk_mass_bias(model, y[0:5], y[5:10], p, M, h)
    return disk_rhs_of(y, tau, p, dy, M, h, qdd)


@njit(cache=True, inline="always")
def disk_rhs_of(y, tau, p, dy, M, h, qdd):
    """:func:`disk_rhs` with ``M``, ``h`` of the state already built (overwrites ``h``): an
    inverse-dynamics layer that inverted this very plant at this state has them."""
    ok = disk_accelerations_of(tau, qdd, M, h)
    for i in range(5):
        dy[i] = y[5 + i]
        dy[5 + i] = qdd[i]
    a = p[0]
    dy[10] = a * y[7] * sin(y[1])
    dy[11] = -a * y[7] * cos(y[1])
    return ok


# --------------------------------------------------------------------------------------------
# crane
# --------------------------------------------------------------------------------------------
@njit(cache=True, inline="always")
def crane_thesis_reduced(q, qd, p, N, f, E, H):
    """N, f, E of (6.15) and H1, H2, G of (6.16) exactly as printed (h2 with its l01 misprint).

    H receives (H1, H2, G).
    """
    th = q[1]
    al = q[2]
    dth = qd[1]
    dal = qd[2]
    Mload = p[0]
    m = p[1]
    m0 = p[2]
    m_D = p[3]
    l = p[4]
    L = p[5]
    a = p[6]
    g = p[7]
    I_D = p[8]
    l01 = 0.5 * l
    s2 = sin(0.5 * th)
    c2 = cos(0.5 * th)
    sa = sin(al)
    ca = cos(al)
    N[0, 0] = m0 + 2.0 * m + 2.0 * m_D + Mload * sa * sa + 2.0 * I_D / (a * a)
    N[0, 1] = Mload * l01 * s2 * sa * ca
    N[1, 0] = N[0, 1]
    N[1, 1] = (2.0 / 3.0 * m * l01 * l01 + 2.0 * (m_D + I_D / (a * a)) * l01 * l01 * c2 * c2
               + m0 * l01 * l01 * s2 * s2 + Mload * l01 * l01 * s2 * s2 * ca * ca)
    E[0, 0] = 1.0 / a
    E[0, 1] = 1.0 / a
    E[1, 0] = -l01 / a * c2
    E[1, 1] = l01 / a * c2
    h1 = -Mload * L * dal * dal * sa
    h2 = (l01 * (0.5 * m0 + 0.5 * Mload - m_D - I_D / (a * a)) * dth * dth * s2 * c2
          - g * l01 * (Mload + m + m0) * s2 - Mload * L * l01 * dal * dal * s2 * ca)
    h3 = -Mload * L * (0.5 * l01 * dth * dth * c2 - g) * sa
    f[0] = h1 - h3 * ca / L
    f[1] = h2 + h3 * l01 / L * s2 * sa
    H[0] = -ca / L
    H[1] = l01 / L * s2 * sa
    H[2] = (0.5 * l01 * dth * dth * c2 - g) * sa / L


@njit(cache=True)
def crane_workspace():
    """Scratch arrays (M, h, B) for :func:`crane_exact_reduced`, allocated once per caller."""
    return np.empty((3, 3)), np.empty(3), np.empty((3, 2))


@njit(cache=True, inline="always")
def crane_exact_reduced(q, qd, p, N, f, E, H, work):
    """N, f, E, (H1, H2, G) of (6.15)-(6.16) from the exact M, h, B (Schur complement on alpha)."""
    M, h, B = work
    crane_exact_mass_bias_input(q, qd, p, M, h, B)
    (N[0, 0], N[0, 1], N[1, 0], N[1, 1], f[0], f[1], H[0], H[1],
     H[2]) = crane_reduce_terms(M[0, 0], M[0, 1], M[0, 2], M[1, 1], M[1, 2], M[2, 2], h[0], h[1],
                                h[2])
    for i in range(2):
        for j in range(2):
            E[i, j] = B[i, j]


@njit(cache=True, inline="always")
def crane_reduce_terms(m00, m01, m02, m11, m12, m22, h0, h1, h2):
    """(N, f) of (6.15) and (H1, H2, G) of (6.16) from the upper triangle of the symmetric M and
    from h, by the Schur complement on alpha: (n00, n01, n10, n11, f0, f1, H0, H1, H2).
    Scalars in and out (shared with the SIMD lane kernels)."""
    H0 = -m02 / m22
    H1 = -m12 / m22
    H2 = -h2 / m22
    return (m00 + m02 * H0, m01 + m02 * H1, m01 + m12 * H0, m11 + m12 * H1,
            h0 + m02 * H2, h1 + m12 * H2, H0, H1, H2)


@njit(cache=True, inline="always")
def crane_reduced(model, q, qd, p, N, f, E, H, work):
    """(6.15)-(6.16) in reduced form for the chosen model."""
    if model == EXACT:
        crane_exact_reduced(q, qd, p, N, f, E, H, work)
    else:
        crane_thesis_reduced(q, qd, p, N, f, E, H)


@njit(cache=True, inline="always")
def crane_reduced_workspace():
    """Scratch arrays (N, f, E, H, (M, h, B)) for :func:`crane_accelerations`."""
    return np.empty((2, 2)), np.empty(2), np.empty((2, 2)), np.empty(3), crane_workspace()


@njit(cache=True, inline="always")
def crane_accelerations(model, q, qd, u, p, qdd, ws):
    """(xdd, thetadd, alphadd) from N q'' = E u - f and (6.16); False if singular."""
    N, f, E, H, work = ws
    crane_reduced(model, q, qd, p, N, f, E, H, work)
    ok, a0, a1, a2 = crane_qdd_terms(N[0, 0], N[0, 1], N[1, 0], N[1, 1], f[0], f[1], E[0, 0],
                                     E[0, 1], E[1, 0], E[1, 1], H[0], H[1], H[2], u[0], u[1])
    if not ok:
        return False
    qdd[0] = a0
    qdd[1] = a1
    qdd[2] = a2
    return True


@njit(cache=True, inline="always")
def crane_qdd_terms(n00, n01, n10, n11, f0, f1, e00, e01, e10, e11, H0, H1, H2, u0, u1):
    """(ok, xdd, thetadd, alphadd) from N q'' = E u - f and (6.16); ``ok`` False where det N
    is zero or not finite.  Scalars in and out (shared with the SIMD lane kernels)."""
    r0 = e00 * u0 + e01 * u1 - f0
    r1 = e10 * u0 + e11 * u1 - f1
    det = n00 * n11 - n01 * n10
    ok = (det != 0.0) & (abs(det) < np.inf)
    d = det if ok else 1.0
    a0 = (n11 * r0 - n01 * r1) / d
    a1 = (n00 * r1 - n10 * r0) / d
    return ok, a0, a1, H0 * a0 + H1 * a1 + H2


@njit(cache=True)
def crane_potential(q, p):
    """V = 2 g l01 (m + M + m0) cos(theta/2) - g L M cos(alpha), from (6.14)."""
    return (p[7] * p[4] * (p[1] + p[0] + p[2]) * cos(0.5 * q[1])
            - p[7] * p[5] * p[0] * cos(q[2]))


@njit(cache=True)
def crane_energy(q, qd, p):
    """T + V with the exact kinetic energy (wheels included through (6.13))."""
    M, h, B = crane_workspace()
    crane_exact_mass_bias_input(q, qd, p, M, h, B)
    T = 0.0
    for i in range(3):
        for j in range(3):
            T += 0.5 * qd[i] * M[i, j] * qd[j]
    return T + crane_potential(q, p)


@njit(cache=True, inline="always")
def crane_rhs(y, u, p, model, dy, qdd, ws):
    """dy/dt of the crane state (x, theta, alpha, xd, thetad, alphad); ws from
    :func:`crane_reduced_workspace`."""
    ok = crane_accelerations(model, y[0:3], y[3:6], u, p, qdd, ws)
    for i in range(3):
        dy[i] = y[3 + i]
        dy[3 + i] = qdd[i]
    return ok


@njit(cache=True, inline="always")
def all_finite(y):
    """All entries of the 1-d array ``y`` finite (a loop: no temporary array per substep)."""
    for i in range(y.shape[0]):
        if not np.isfinite(y[i]):
            return False
    return True
