"""First-principles equations of motion of the disk-rod-rotors system (chapter 2).

Two independent derivations live here; neither is imported by the simulation hot path.

* :func:`derive_kane` - Kane's method (``sympy.physics.mechanics.KanesMethod``) with the
  rolling-without-slipping condition (2.47) built into the velocity of the disk centre,
  ``v_C = omega_D x (C - P)``, so the partial velocities are the constrained ones.  This is the
  derivation that generates the shipped numeric code (:mod:`nonholo_envs.plants._disk_generated`).
* :func:`derive_lagrange_dalembert` - Lagrange's equations with the centre (x, y, z) kept free,
  angular velocities taken from the direction-cosine matrices (2.25)-(2.26) as
  ``skew(dR/dt R^T)``, and the constraints (2.48)-(2.50) enforced by multipliers
  (Lagrange-d'Alembert).  Used by the tests as the second, independent check.

Modelling choices (section 2.2-2.3): the rod is held at psi2 = pi/2 by an ideal constraint, so it
turns with the frame (k, i_theta, i_phi); the rotors are slender bars (no inertia about their own
length); Gamma_psi1 acts between rod and disk about k, Gamma_alpha1 between rod and rotor 1 about
i_phi, Gamma_alpha2 between rod and rotor 2 about i_theta, so the generalized forces are
(0, 0, Gamma_psi1, Gamma_alpha1, Gamma_alpha2) as in (2.60).

The printed M(q) of (2.60) equals the mass matrix of both derivations.  The printed h of
Appendix A does not: it comes from substituting the rolling constraint into the rotors'
kinetic-energy cross terms (2.44)-(2.45) before differentiating, which is not allowed for a
nonholonomic constraint.  :func:`derive_thesis_procedure` reproduces that procedure.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp
import sympy.physics.mechanics as me

#: Order of the parameter vector used by the generated code and by every derivation here.
PARAM_NAMES: tuple[str, ...] = (
    "a", "g", "m_D", "m_R", "m_o1", "m_o2", "L12", "L13",
    "I_D1", "I_D3", "I_R1", "I_R3", "I_O1", "I_O2",
)


@dataclass(frozen=True)
class DiskSymbols:
    """Plain symbols for the state, inputs and parameters of the disk."""

    q: tuple[sp.Symbol, ...]
    qd: tuple[sp.Symbol, ...]
    qdd: tuple[sp.Symbol, ...]
    tau: tuple[sp.Symbol, ...]
    params: tuple[sp.Symbol, ...]


def symbols() -> DiskSymbols:
    """Return the plain (time-free) symbols used in every derived expression."""
    q = sp.symbols("theta phi psi1 alpha1 alpha2", real=True)
    qd = sp.symbols("theta_d phi_d psi1_d alpha1_d alpha2_d", real=True)
    qdd = sp.symbols("theta_dd phi_dd psi1_dd alpha1_dd alpha2_dd", real=True)
    tau = sp.symbols("Gamma_psi1 Gamma_alpha1 Gamma_alpha2", real=True)
    params = sp.symbols(" ".join(PARAM_NAMES), positive=True)
    return DiskSymbols(q, qd, qdd, tau, params)


@dataclass(frozen=True)
class DiskEquations:
    """M(q) qdd + h(q, qd) = Gamma, with Gamma = (0, 0, Gamma_psi1, Gamma_alpha1, Gamma_alpha2)."""

    mass_matrix: sp.Matrix
    bias: sp.Matrix
    syms: DiskSymbols


def _to_plain(expr, dyn_q, dyn_u, syms: DiskSymbols):
    """Replace dynamicsymbols (and their derivatives) by the plain symbols of ``syms``."""
    t = me.dynamicsymbols._t
    rep = {}
    for qi, ui, qds in zip(dyn_q, dyn_u, syms.qd):
        rep[qi.diff(t)] = qds
        rep[ui] = qds
    expr = expr.subs(rep)
    return expr.subs({qi: qs for qi, qs in zip(dyn_q, syms.q)})


def derive_kane() -> DiskEquations:
    """Derive M(q) and h(q, qd) of (2.60) exactly with Kane's method.

    Returns
    -------
    DiskEquations
        Mass matrix (5x5) and bias vector h (5), in the plain symbols of :func:`symbols`, with
        ``h = -(Kane forcing at zero input)`` so that ``M qdd + h = Gamma``.
    """
    syms = symbols()
    a, g, m_D, m_R, m_o1, m_o2, L12, L13, I_D1, I_D3, I_R1, I_R3, I_O1, I_O2 = syms.params
    G_psi, G_a1, G_a2 = syms.tau
    th, ph, ps, a1, a2 = me.dynamicsymbols("theta phi psi1 alpha1 alpha2")
    dyn_q = [th, ph, ps, a1, a2]
    dyn_u = list(me.dynamicsymbols("u1:6"))

    N = me.ReferenceFrame("N")
    Y = N.orientnew("Y", "Axis", (ph, N.z))  # Y.y = i_phi (2.17)
    F = Y.orientnew("F", "Axis", (th, Y.y))  # F.x = i_theta (2.16), F.y = i_phi, F.z = k (2.1)
    D = F.orientnew("D", "Axis", (ps, F.z))  # disk: (i_1, j_1, k) of (2.2)-(2.3)
    R1 = F.orientnew("R1", "Axis", (a1, F.y))  # rotor 1: bar along -R1.x = k_o1 (2.4)
    R2 = F.orientnew("R2", "Axis", (a2, F.x))  # rotor 2: bar along R2.y = k_o2 (2.7)

    O = me.Point("O")
    O.set_vel(N, 0)
    C = O.locatenew("C", 0)  # centre of the disk (and of the rod)
    # Rolling without slipping (2.47): the disk's material point at the contact P = C + a i_theta
    # is at rest, so v_C = omega_D x (C - P).
    C.set_vel(N, D.ang_vel_in(N).cross(-a * F.x))
    P1 = C.locatenew("P1", -L12 * F.x)  # (2.6)
    P2 = C.locatenew("P2", -L13 * F.x)  # (2.9)
    P1.v2pt_theory(C, N, F)
    P2.v2pt_theory(C, N, F)

    disk = me.RigidBody("disk", C, D, m_D, (me.inertia(D, I_D1, I_D1, I_D3), C))
    rod = me.RigidBody("rod", C, F, m_R, (me.inertia(F, 0, I_R1, I_R3), C))
    rotor1 = me.RigidBody("rotor1", P1, R1, m_o1, (me.inertia(R1, 0, I_O1, I_O1), P1))
    rotor2 = me.RigidBody("rotor2", P2, R2, m_o2, (me.inertia(R2, I_O2, 0, I_O2), P2))

    loads = [
        (C, -(m_D + m_R) * g * N.z),
        (P1, -m_o1 * g * N.z),
        (P2, -m_o2 * g * N.z),
        (D, G_psi * F.z),
        (R1, G_a1 * F.y),
        (R2, G_a2 * F.x),
        (F, -G_psi * F.z - G_a1 * F.y - G_a2 * F.x),
    ]
    kd = [qi.diff() - ui for qi, ui in zip(dyn_q, dyn_u)]
    km = me.KanesMethod(N, q_ind=dyn_q, u_ind=dyn_u, kd_eqs=kd)
    km.kanes_equations([disk, rod, rotor1, rotor2], loads)
    mass = _to_plain(km.mass_matrix, dyn_q, dyn_u, syms)
    forcing = _to_plain(km.forcing, dyn_q, dyn_u, syms)
    bias = -forcing.subs({G_psi: 0, G_a1: 0, G_a2: 0})
    return DiskEquations(sp.Matrix(mass), sp.Matrix(bias), syms)


def _skew_to_vec(W: sp.Matrix) -> sp.Matrix:
    return sp.Matrix([W[2, 1], W[0, 2], W[1, 0]])


@dataclass(frozen=True)
class LagrangeDalembertSystem:
    """Full unreduced system in q_full = (x, y, z, theta, phi, psi1, alpha1, alpha2).

    ``M_full(q) qdd_full + rest(q, qd) = Q + A(q)^T lambda`` and ``A qdd_full + Adot_qd = 0``.
    """

    q_full: tuple[sp.Symbol, ...]
    qd_full: tuple[sp.Symbol, ...]
    mass_full: sp.Matrix
    rest: sp.Matrix
    constraint: sp.Matrix
    constraint_rate: sp.Matrix
    generalized_force: sp.Matrix
    syms: DiskSymbols


def derive_lagrange_dalembert() -> LagrangeDalembertSystem:
    """Derive the unreduced equations with multipliers (the independent second check).

    Positions and orientations are written out in inertial components from (2.1)-(2.9) and
    (2.16)-(2.17); angular velocities are extracted from the direction-cosine matrices, and the
    rolling constraint is computed from ``v_C + omega_D x (a i_theta) = 0`` (2.47).
    """
    syms = symbols()
    a, g, m_D, m_R, m_o1, m_o2, L12, L13, I_D1, I_D3, I_R1, I_R3, I_O1, I_O2 = syms.params
    t = sp.Symbol("t")
    names = ["x", "y", "z", "theta", "phi", "psi1", "alpha1", "alpha2"]
    Q = [sp.Function(n)(t) for n in names]
    x, y, z, th, ph, ps, a1, a2 = Q
    k = sp.Matrix([sp.sin(th) * sp.cos(ph), sp.sin(th) * sp.sin(ph), sp.cos(th)])
    i_th = sp.Matrix([sp.cos(th) * sp.cos(ph), sp.cos(th) * sp.sin(ph), -sp.sin(th)])
    i_ph = sp.Matrix([-sp.sin(ph), sp.cos(ph), 0])
    i1 = sp.cos(ps) * i_th + sp.sin(ps) * i_ph
    j1 = -sp.sin(ps) * i_th + sp.cos(ps) * i_ph
    k_o1 = sp.cos(a1) * (-i_th) + sp.sin(a1) * k
    j_o1 = sp.sin(a1) * (-i_th) - sp.cos(a1) * k
    k_o2 = sp.cos(a2) * i_ph + sp.sin(a2) * k
    j_o2 = -sp.sin(a2) * i_ph + sp.cos(a2) * k

    def body_omega(R: sp.Matrix) -> sp.Matrix:
        """Angular velocity in the body axes (columns of R) from skew(dR/dt R^T)."""
        w_inertial = _skew_to_vec(sp.simplify(R.diff(t) * R.T))
        return R.T * w_inertial

    R_disk = sp.Matrix.hstack(i1, j1, k)
    R_rod = sp.Matrix.hstack(i_ph, -i_th, k)  # (i_2, j_2, k) of (2.2)-(2.3) at psi2 = pi/2
    R_rot1 = sp.Matrix.hstack(j_o1, -i_ph, k_o1)  # axes of I_Oj^(1), section 2.1 nomenclature
    R_rot2 = sp.Matrix.hstack(-i_th, k_o2, j_o2)  # axes of I_Oj^(2)
    w_disk = body_omega(R_disk)
    w_rod = body_omega(R_rod)
    w_rot1 = body_omega(R_rot1)
    w_rot2 = body_omega(R_rot2)
    # rotor 1 spins about i_phi, rotor 2 about i_theta relative to the rod (from (2.4), (2.7))
    r_c = sp.Matrix([x, y, z])
    r_1 = r_c - L12 * i_th
    r_2 = r_c - L13 * i_th

    def trans(m, r):
        v = r.diff(t)
        return sp.Rational(1, 2) * m * (v.T * v)[0]

    def rot(w, Id):
        return sp.Rational(1, 2) * sum(Ii * wi**2 for Ii, wi in zip(Id, w))

    T = (
        trans(m_D + m_R, r_c)
        + trans(m_o1, r_1)
        + trans(m_o2, r_2)
        + rot(w_disk, (I_D1, I_D1, I_D3))
        + rot(w_rod, (I_R1, 0, I_R3))  # I_R2 = 0 about the rod's own length
        + rot(w_rot1, (I_O1, I_O1, 0))
        + rot(w_rot2, (I_O2, 0, I_O2))
    )
    V = g * ((m_D + m_R) * r_c[2] + m_o1 * r_1[2] + m_o2 * r_2[2])
    L = T - V
    qd_f = [qi.diff(t) for qi in Q]
    qdd_f = [qi.diff(t, 2) for qi in Q]
    EL = sp.Matrix([L.diff(qdi).diff(t) - L.diff(qi) for qi, qdi in zip(Q, qd_f)])
    mass_full = EL.jacobian(qdd_f)
    zero_qdd = {qdd: 0 for qdd in qdd_f}
    rest = EL.subs(zero_qdd)

    # rolling constraint (2.47): v_C + omega_D x (a i_theta) = 0, omega_D in inertial axes
    w_disk_inertial = R_disk * w_disk
    cons = r_c.diff(t) + w_disk_inertial.cross(a * i_th)
    A = cons.jacobian(qd_f)
    constraint_rate = cons.diff(t).subs(zero_qdd)
    G_psi, G_a1, G_a2 = syms.tau
    gen_force = sp.Matrix([0, 0, 0, 0, 0, G_psi, G_a1, G_a2])

    q_plain = sp.symbols("x y z", real=True) + syms.q
    qd_plain = sp.symbols("x_d y_d z_d", real=True) + syms.qd
    rep = {qi.diff(t): qds for qi, qds in zip(Q, qd_plain)}
    rep2 = dict(zip(Q, q_plain))

    def plain(e):
        return sp.Matrix(e).subs(rep).subs(rep2)

    return LagrangeDalembertSystem(
        q_plain, qd_plain, plain(mass_full), plain(rest), plain(A), plain(constraint_rate),
        gen_force, syms,
    )


def derive_thesis_procedure() -> DiskEquations:
    """Repeat the dissertation's own procedure, (2.41)-(2.59), symbolically.

    The Lagrangian (2.41) with the printed kinetic energies (2.42)-(2.45) - in which the rolling
    constraint has already been substituted into the rotors' cross terms - is differentiated as
    in (2.51)-(2.55), and the constraint forces (2.57)-(2.59) of the total mass m are added.  The
    result must equal the printed (2.60) with Appendix A term for term.
    """
    syms = symbols()
    a, g, m_D, m_R, m_o1, m_o2, L12, L13, I_D1, I_D3, I_R1, I_R3, I_O1, I_O2 = syms.params
    m = m_D + m_R + m_o1 + m_o2
    t = sp.Symbol("t")
    th, ph, ps, a1, a2 = [sp.Function(n)(t) for n in ("theta", "phi", "psi1", "alpha1", "alpha2")]
    Qs = [th, ph, ps, a1, a2]
    dth, dph, dps, da1, da2 = [qi.diff(t) for qi in Qs]
    s, c = sp.sin, sp.cos
    K_D = (sp.Rational(1, 2) * I_D1 * (dth**2 + dph**2 * s(th) ** 2)
           + sp.Rational(1, 2) * I_D3 * (dps + dph * c(th)) ** 2)
    K_R = sp.Rational(1, 2) * I_R1 * (dth**2 + dph**2 * c(th) ** 2)
    K_o1 = (sp.Rational(1, 2) * I_O1 * (dph**2 * c(th + a1) ** 2 + (da1 + dth) ** 2)
            + sp.Rational(1, 2) * m_o1 * (L12**2 + 2 * a * L12) * (dth**2 + dph**2 * c(th) ** 2)
            + m_o1 * a * L12 * dph * dps * c(th))
    K_o2 = (sp.Rational(1, 2) * I_O2 * ((da2 - dph * s(th)) ** 2
                                        + (dth * s(a2) - dph * c(a2) * c(th)) ** 2)
            + sp.Rational(1, 2) * m_o2 * (L13**2 + 2 * a * L13) * (dth**2 + dph**2 * c(th) ** 2)
            + m_o2 * a * L13 * dph * dps * c(th))
    V = (a * (m_D + m_R) + m_o1 * (a + L12) + m_o2 * (a + L13)) * g * s(th)
    L = K_D + K_R + K_o1 + K_o2 - V  # the (x, y, z) kinetic terms are handled via (2.56)
    EL = sp.Matrix([L.diff(qi.diff(t)).diff(t) - L.diff(qi) for qi in Qs])
    # constraints (2.48)-(2.50) and multipliers from (2.56): lambda = -m (xdd, ydd, zdd)
    xd = a * (dth * s(th) * c(ph) + dph * c(th) * s(ph) + dps * s(ph))
    yd = a * (dth * s(th) * s(ph) - dph * c(th) * c(ph) - dps * c(ph))
    zd = a * dth * c(th)
    l1, l2, l3 = -m * xd.diff(t), -m * yd.diff(t), -m * zd.diff(t)
    Gc = sp.Matrix([
        l1 * a * s(th) * c(ph) + l2 * a * s(th) * s(ph) + l3 * a * c(th),
        l1 * a * c(th) * s(ph) - l2 * a * c(th) * c(ph),
        l1 * a * s(ph) - l2 * a * c(ph),
        0,
        0,
    ])
    lhs = EL - Gc
    qdd_f = [qi.diff(t, 2) for qi in Qs]
    mass = lhs.jacobian(qdd_f)
    bias = lhs.subs({qdd: 0 for qdd in qdd_f})
    rep = {}
    for qi, qds, qdds in zip(Qs, syms.qd, syms.qdd):
        rep[qi.diff(t, 2)] = qdds
        rep[qi.diff(t)] = qds
    rep2 = dict(zip(Qs, syms.q))
    mass = mass.subs(rep).subs(rep2)
    bias = bias.subs(rep).subs(rep2)
    return DiskEquations(sp.Matrix(mass), sp.Matrix(bias), syms)
