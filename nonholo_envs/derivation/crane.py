"""First-principles equations of motion of the articulated crane (chapter 6, section 6.3).

* :func:`derive_kane` - Kane's method in q = (x, theta, alpha); the rolling constraints (6.13)
  are integrable, so the wheel angles are the holonomic functions
  psi_{1,2} = (x -/+ l sin(theta/2)) / a.  Generates the shipped code.
* :func:`derive_lagrange_dalembert` - the independent check: Lagrange's equations in
  (x, theta, alpha, psi1, psi2) with the Lagrangian built from the positions (6.7)-(6.12) and
  the constraints (6.13) enforced in kinematic form by multipliers, as the dissertation did.
* :func:`printed_lagrangian` - the printed Lagrangian (6.14), for a symbolic comparison.

Assumptions the dissertation leaves open (documented on :class:`nonholo_envs.plants.CraneParams`):
I_D = m_D a^2 / 2 (uniform disk), I_R = m l^2 / 12 (uniform link), l01 = l / 2, and the wheel
torque u_i is the generalized force on the wheel angle psi_i (no reaction on the links), which is
what the printed input matrix E of (6.15) implies.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp
import sympy.physics.mechanics as me

#: Order of the parameter vector used by the generated code and by every derivation here.
PARAM_NAMES: tuple[str, ...] = ("M", "m", "m0", "m_D", "l", "L", "a", "g", "I_D", "I_R")


@dataclass(frozen=True)
class CraneSymbols:
    """Plain symbols for the state, inputs and parameters of the crane."""

    q: tuple[sp.Symbol, ...]
    qd: tuple[sp.Symbol, ...]
    u: tuple[sp.Symbol, ...]
    params: tuple[sp.Symbol, ...]


def symbols() -> CraneSymbols:
    """Return the plain (time-free) symbols used in every derived expression."""
    return CraneSymbols(
        sp.symbols("x theta alpha", real=True),
        sp.symbols("x_d theta_d alpha_d", real=True),
        sp.symbols("u1 u2", real=True),
        sp.symbols(" ".join(PARAM_NAMES), positive=True),
    )


@dataclass(frozen=True)
class CraneEquations:
    """M(q) qdd + h(q, qd) = B(q) u with q = (x, theta, alpha), u = (u1, u2)."""

    mass_matrix: sp.Matrix
    bias: sp.Matrix
    input_matrix: sp.Matrix
    syms: CraneSymbols


def derive_kane() -> CraneEquations:
    """Derive M(q), h(q, qd) and B(q) exactly with Kane's method."""
    syms = symbols()
    Mload, m, m0, m_D, l, L, a, g, I_D, I_R = syms.params
    u1, u2 = syms.u
    x, th, al = me.dynamicsymbols("x theta alpha")
    dyn_q = [x, th, al]
    dyn_u = list(me.dynamicsymbols("w1:4"))
    N = me.ReferenceFrame("N")  # N.x = I, N.y = J, N.z = K (vertical)
    O = me.Point("O")
    O.set_vel(N, 0)
    s2, c2 = sp.sin(th / 2), sp.cos(th / 2)
    joint = O.locatenew("joint", x * N.x + l * c2 * N.z)  # (6.12)
    W1 = O.locatenew("W1", (x - l * s2) * N.x)  # (6.8)
    W2 = O.locatenew("W2", (x + l * s2) * N.x)  # (6.9)
    G1 = O.locatenew("G1", (x - l / 2 * s2) * N.x + l / 2 * c2 * N.z)  # (6.10)
    G2 = O.locatenew("G2", (x + l / 2 * s2) * N.x + l / 2 * c2 * N.z)  # (6.11)
    load = joint.locatenew("load", L * sp.sin(al) * N.x - L * sp.cos(al) * N.z)
    for P in (joint, W1, W2, G1, G2, load):
        P.set_vel(N, P.pos_from(O).dt(N))
    # wheel angles from the integrated rolling constraints (6.13): a psi_i = x_Wi
    F1 = N.orientnew("F1", "Axis", ((x - l * s2) / a, N.y))
    F2 = N.orientnew("F2", "Axis", ((x + l * s2) / a, N.y))
    link1 = N.orientnew("link1", "Axis", (th / 2, N.y))
    link2 = N.orientnew("link2", "Axis", (-th / 2, N.y))
    bodies = [
        me.RigidBody("wheel1", W1, F1, m_D, (me.inertia(F1, 0, I_D, 0), W1)),
        me.RigidBody("wheel2", W2, F2, m_D, (me.inertia(F2, 0, I_D, 0), W2)),
        me.RigidBody("link1", G1, link1, m, (me.inertia(link1, 0, I_R, 0), G1)),
        me.RigidBody("link2", G2, link2, m, (me.inertia(link2, 0, I_R, 0), G2)),
        me.Particle("joint_mass", joint, m0),
        me.Particle("load_mass", load, Mload),
    ]
    loads = [
        (joint, -m0 * g * N.z),
        (load, -Mload * g * N.z),
        (G1, -m * g * N.z),
        (G2, -m * g * N.z),
        (W1, -m_D * g * N.z),
        (W2, -m_D * g * N.z),
        (F1, u1 * N.y),
        (F2, u2 * N.y),
    ]
    kd = [qi.diff() - ui for qi, ui in zip(dyn_q, dyn_u)]
    km = me.KanesMethod(N, q_ind=dyn_q, u_ind=dyn_u, kd_eqs=kd)
    km.kanes_equations(bodies, loads)
    t = me.dynamicsymbols._t
    rep = {}
    for qi, ui, qds in zip(dyn_q, dyn_u, syms.qd):
        rep[qi.diff(t)] = qds
        rep[ui] = qds
    rep2 = dict(zip(dyn_q, syms.q))
    mass = sp.Matrix(km.mass_matrix).subs(rep).subs(rep2)
    forcing = sp.Matrix(km.forcing).subs(rep).subs(rep2)
    B = forcing.jacobian(sp.Matrix(syms.u))
    bias = -forcing.subs({u1: 0, u2: 0})
    return CraneEquations(mass, bias, B, syms)


@dataclass(frozen=True)
class CraneLagrangeDalembert:
    """Unreduced equations in (x, theta, alpha, psi1, psi2): M qdd + rest = Q + A^T lambda."""

    q_full: tuple[sp.Symbol, ...]
    qd_full: tuple[sp.Symbol, ...]
    mass_full: sp.Matrix
    rest: sp.Matrix
    constraint: sp.Matrix
    constraint_rate: sp.Matrix
    generalized_force: sp.Matrix
    lagrangian: sp.Expr
    syms: CraneSymbols


def derive_lagrange_dalembert() -> CraneLagrangeDalembert:
    """Lagrange's equations with the rolling constraints (6.13) as multiplier constraints."""
    syms = symbols()
    Mload, m, m0, m_D, l, L, a, g, I_D, I_R = syms.params
    t = sp.Symbol("t")
    Q = [sp.Function(n)(t) for n in ("x", "theta", "alpha", "psi1", "psi2")]
    x, th, al, p1, p2 = Q
    l01 = l / 2
    s2, c2 = sp.sin(th / 2), sp.cos(th / 2)
    r_D1 = sp.Matrix([x - l * s2, 0])  # (6.8)
    r_D2 = sp.Matrix([x + l * s2, 0])  # (6.9)
    r_1 = sp.Matrix([x - l01 * s2, l01 * c2])  # (6.10)
    r_2 = sp.Matrix([x + l01 * s2, l01 * c2])  # (6.11)
    r_0 = sp.Matrix([x, l * c2])  # (6.12)
    r_M = r_0 + L * sp.Matrix([sp.sin(al), -sp.cos(al)])

    def ke(mass, r):
        v = r.diff(t)
        return sp.Rational(1, 2) * mass * (v.T * v)[0]

    link_rate = th.diff(t) / 2  # each link turns at +/- dtheta/2
    T = (ke(m_D, r_D1) + ke(m_D, r_D2) + ke(m, r_1) + ke(m, r_2) + ke(m0, r_0) + ke(Mload, r_M)
         + sp.Rational(1, 2) * I_D * (p1.diff(t) ** 2 + p2.diff(t) ** 2)
         + 2 * sp.Rational(1, 2) * I_R * link_rate**2)
    V = g * (m * r_1[1] + m * r_2[1] + m0 * r_0[1] + Mload * r_M[1])
    Lag = T - V
    qd_f = [qi.diff(t) for qi in Q]
    qdd_f = [qi.diff(t, 2) for qi in Q]
    EL = sp.Matrix([Lag.diff(qdi).diff(t) - Lag.diff(qi) for qi, qdi in zip(Q, qd_f)])
    mass_full = EL.jacobian(qdd_f)
    zero_qdd = {qdd: 0 for qdd in qdd_f}
    rest = EL.subs(zero_qdd)
    cons = sp.Matrix([
        x.diff(t) - l01 * th.diff(t) * c2 - a * p1.diff(t),  # (6.13)
        x.diff(t) + l01 * th.diff(t) * c2 - a * p2.diff(t),
    ])
    A = cons.jacobian(qd_f)
    rate = cons.diff(t).subs(zero_qdd)
    u1, u2 = syms.u
    q_plain = syms.q + sp.symbols("psi1 psi2", real=True)
    qd_plain = syms.qd + sp.symbols("psi1_d psi2_d", real=True)
    rep = {qi.diff(t): qds for qi, qds in zip(Q, qd_plain)}
    rep2 = dict(zip(Q, q_plain))

    def plain(e):
        return sp.sympify(e).subs(rep).subs(rep2)

    return CraneLagrangeDalembert(
        q_plain, qd_plain, plain(mass_full), plain(rest), plain(A), plain(rate),
        sp.Matrix([0, 0, 0, u1, u2]), plain(Lag), syms,
    )


def printed_lagrangian() -> sp.Expr:
    """The Lagrangian (6.14) as printed, in the plain symbols (with psi1_d, psi2_d)."""
    syms = symbols()
    Mload, m, m0, m_D, l, L, a, g, I_D, I_R = syms.params
    _, th, al = syms.q
    xd, thd, ald = syms.qd
    p1d, p2d = sp.symbols("psi1_d psi2_d", real=True)
    l01 = l / 2
    c, s = sp.cos, sp.sin
    return sp.Rational(1, 4) * (
        4 * g * L * Mload * c(al) - 8 * g * l01 * m * c(th / 2) - 8 * g * l01 * Mload * c(th / 2)
        - 8 * g * l01 * m0 * c(th / 2) + 2 * (2 * m + Mload + 2 * m_D + m0) * xd**2
        + 4 * L * Mload * c(al) * xd * ald + 2 * L**2 * Mload * ald**2
        - 4 * L * l01 * Mload * s(al) * s(th / 2) * ald * thd
        + I_R * thd**2 + l01**2 * m * thd**2 + l01**2 * Mload * thd**2 + 2 * l01**2 * m_D * thd**2
        + l01**2 * m0 * thd**2 - l01**2 * Mload * c(th) * thd**2 + 2 * l01**2 * m_D * c(th) * thd**2
        - l01**2 * m0 * c(th) * thd**2 + 2 * I_D * p1d**2 + 2 * I_D * p2d**2
    )
