"""The shipped equations of motion against the symbolic derivations (issue: exact plants).

* the generated numba code equals Kane's derivation at random states and parameters;
* Kane's method equals an independent Lagrange-d'Alembert derivation with the centre (x, y, z)
  free and the rolling constraint enforced by multipliers (<= 1e-10 relative, >= 50 states);
* the printed M(q) of (2.60) is exact; the printed h of Appendix A is the dissertation's own
  procedure (constraint substituted into (2.44)-(2.45)) and differs from the exact h by a
  gyroscopic term that does no work;
* the crane's Lagrangian equals the printed (6.14); the printed (6.15)-(6.16) equal the exact
  ones except for h2, whose first term has l01 where l01^2 belongs.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import sympy as sp
from conftest import (
    random_crane_params,
    random_crane_states,
    random_disk_params,
    random_disk_states,
)

from nonholo_envs.derivation import crane as crane_derivation
from nonholo_envs.derivation import disk as disk_derivation
from nonholo_envs.plants import Crane, CraneParams, DiskParams, DiskRodRotors

N_STATES = 60


@pytest.fixture(scope="module")
def disk_kane():
    return disk_derivation.derive_kane()


@pytest.fixture(scope="module")
def disk_lda():
    return disk_derivation.derive_lagrange_dalembert()


@pytest.fixture(scope="module")
def crane_kane():
    return crane_derivation.derive_kane()


@pytest.fixture(scope="module")
def crane_lda():
    return crane_derivation.derive_lagrange_dalembert()


def _rel(a, b):
    return np.max(np.abs(np.asarray(a) - np.asarray(b))) / max(np.max(np.abs(b)), 1e-300)


# ------------------------------------------------------------------------------------------
# disk
# ------------------------------------------------------------------------------------------
def test_disk_generated_code_equals_kane_derivation(disk_kane, rng):
    s = disk_kane.syms
    f_M = sp.lambdify([s.q, s.params], disk_kane.mass_matrix, cse=True)
    f_h = sp.lambdify([s.q, s.qd, s.params], disk_kane.bias, cse=True)
    for _ in range(N_STATES):
        params = random_disk_params(rng)
        plant = DiskRodRotors(params)
        q, qd = random_disk_states(rng, 1)
        p = params.as_array()
        assert _rel(plant.mass_matrix(q[0]), f_M(q[0], p)) < 1e-13
        assert _rel(plant.bias(q[0], qd[0]), np.ravel(f_h(q[0], qd[0], p))) < 1e-12


def _kkt_accelerations(sysm, input_symbols, params, qf, qdf, inputs):
    """Solve M qdd - A^T lambda = Q - rest, A qdd = -rate for one unreduced state."""
    if not hasattr(sysm, "_num"):
        args = [sysm.q_full, sysm.qd_full, sysm.syms.params]
        object.__setattr__(sysm, "_num", (
            sp.lambdify(args, sysm.mass_full, cse=True),
            sp.lambdify(args, sysm.rest, cse=True),
            sp.lambdify(args, sysm.constraint_rate, cse=True),
            sp.lambdify([input_symbols], sysm.generalized_force),
        ))
    f_M, f_r, f_rate, f_Q = sysm._num
    p = params.as_array()
    M = np.asarray(f_M(qf, qdf, p), float)
    r = np.ravel(np.asarray(f_r(qf, qdf, p), float))
    rate = np.ravel(np.asarray(f_rate(qf, qdf, p), float))
    Q = np.ravel(np.asarray(f_Q(inputs), float))
    A = _constraint_matrix(sysm, qf, p)
    n, m = M.shape[0], A.shape[0]
    K = np.block([[M, -A.T], [A, np.zeros((m, m))]])
    return np.linalg.solve(K, np.concatenate([Q - r, -rate]))[:n]


def _constraint_matrix(sysm, qf, p):
    if not hasattr(sysm, "_A"):
        object.__setattr__(sysm, "_A", sp.lambdify([sysm.q_full, sysm.qd_full, sysm.syms.params],
                                                   sysm.constraint, cse=True))
    return np.asarray(sysm._A(qf, np.zeros(len(qf)), p), float)


def _lda_accelerations(sysm, params, q, qd, tau):
    """Disk: the centre (x, y, z) is free; (2.48)-(2.50) fix its velocity."""
    qf = np.concatenate([np.zeros(3), q])
    qf[2] = params.a * np.sin(q[0])  # z of the centre (2.50), integrated
    A = _constraint_matrix(sysm, qf, params.as_array())
    qdf = np.concatenate([-A[:, 3:] @ qd, qd])  # A[:, :3] is the identity
    return _kkt_accelerations(sysm, sysm.syms.tau, params, qf, qdf, tau)[3:]


def test_disk_kane_equals_lagrange_dalembert(disk_lda, rng):
    worst = 0.0
    for _ in range(N_STATES):
        params = random_disk_params(rng)
        q, qd = random_disk_states(rng, 1)
        tau = rng.uniform(-2, 2, 3)
        ref = _lda_accelerations(disk_lda, params, q[0], qd[0], tau)
        got = DiskRodRotors(params).accelerations(q[0], qd[0], tau)
        worst = max(worst, _rel(got, ref))
    assert worst <= 1e-10


def test_disk_printed_model_is_the_thesis_procedure(rng):
    """model='thesis' reproduces (2.60) + Appendix A, which is the printed procedure."""
    th = disk_derivation.derive_thesis_procedure()
    s = th.syms
    f_M = sp.lambdify([s.q, s.params], th.mass_matrix, cse=True)
    f_h = sp.lambdify([s.q, s.qd, s.params], th.bias, cse=True)
    for _ in range(N_STATES):
        base = random_disk_params(rng)
        params = DiskParams(**{**base.__dict__, "I_R3": base.I_R1})  # printed: I_R3 = I_R1
        plant = DiskRodRotors(params, model="thesis")
        q, qd = random_disk_states(rng, 1)
        p = params.as_array()
        assert _rel(plant.mass_matrix(q[0]), f_M(q[0], p)) < 1e-12
        assert _rel(plant.bias(q[0], qd[0]), np.ravel(f_h(q[0], qd[0], p))) < 1e-12


def test_printed_mass_matrix_is_exact_and_printed_bias_is_not(rng):
    exact, thesis = DiskRodRotors(), DiskRodRotors(model="thesis")
    q, qd = random_disk_states(rng, N_STATES)
    np.testing.assert_allclose(exact.mass_matrix(q), thesis.mass_matrix(q), rtol=0, atol=1e-13)
    dh = exact.bias(q, qd) - thesis.bias(q, qd)
    # the printed h is wrong (by O(1) N m at these states) ...
    assert np.median(np.abs(dh[:, 1:3]).max(axis=1)) > 1e-2
    # ... by a gyroscopic term: it does no work, so energy cannot reveal it
    work = np.einsum("ij,ij->i", dh, qd)
    scale = np.abs(dh).max(axis=1) * np.abs(qd).max(axis=1)
    assert np.max(np.abs(work) / scale) < 1e-12
    # and it is exactly the constraint-substitution error in the rotors' cross terms
    p = exact.params
    c = p.a * (p.L12 * p.m_o1 + p.L13 * p.m_o2) * np.sin(q[:, 0])
    np.testing.assert_allclose(dh[:, 1], c * qd[:, 0] * qd[:, 2], atol=1e-12)
    np.testing.assert_allclose(dh[:, 2], -c * qd[:, 0] * qd[:, 1], atol=1e-12)
    np.testing.assert_allclose(dh[:, [0, 3, 4]], 0.0, atol=1e-12)


# ------------------------------------------------------------------------------------------
# crane
# ------------------------------------------------------------------------------------------
def test_crane_generated_code_equals_kane_derivation(crane_kane, rng):
    s = crane_kane.syms
    f_M = sp.lambdify([s.q, s.params], crane_kane.mass_matrix, cse=True)
    f_h = sp.lambdify([s.q, s.qd, s.params], crane_kane.bias, cse=True)
    f_B = sp.lambdify([s.q, s.params], crane_kane.input_matrix, cse=True)
    for _ in range(N_STATES):
        params = random_crane_params(rng)
        plant = Crane(params)
        q, qd = random_crane_states(rng, 1)
        p = params.as_array()
        assert _rel(plant.mass_matrix(q[0]), f_M(q[0], p)) < 1e-13
        assert _rel(plant.bias(q[0], qd[0]), np.ravel(f_h(q[0], qd[0], p))) < 1e-12
        assert _rel(plant.input_matrix(q[0]), f_B(q[0], p)) < 1e-13


def test_crane_lagrangian_is_the_printed_one(crane_lda):
    printed = crane_derivation.printed_lagrangian()
    assert sp.simplify(sp.expand_trig(crane_lda.lagrangian - printed)) == 0


def _crane_lda_accelerations(sysm, params, q, qd, u):
    """Crane: the wheel angles are free; (6.13) fixes their rates."""
    qf = np.concatenate([q, [0.0, 0.0]])
    A = _constraint_matrix(sysm, qf, params.as_array())
    qdf = np.concatenate([qd, np.linalg.solve(A[:, 3:], -A[:, :3] @ qd)])
    return _kkt_accelerations(sysm, sysm.syms.u, params, qf, qdf, u)[:3]


def test_crane_kane_equals_lagrange_dalembert(crane_lda, rng):
    worst = 0.0
    for _ in range(N_STATES):
        params = random_crane_params(rng)
        q, qd = random_crane_states(rng, 1)
        u = rng.uniform(-3000, 3000, 2)
        ref = _crane_lda_accelerations(crane_lda, params, q[0], qd[0], u)
        got = Crane(params).accelerations(q[0], qd[0], u)
        worst = max(worst, _rel(got, ref))
    assert worst <= 1e-10


def test_crane_printed_equations_differ_only_by_the_h2_misprint(rng):
    params = CraneParams()
    exact, thesis = Crane(params), Crane(params, model="thesis")
    q, qd = random_crane_states(rng, N_STATES)
    re, rt = exact.reduced_form(q, qd), thesis.reduced_form(q, qd)
    for key in ("N", "E", "H", "G"):
        np.testing.assert_allclose(rt[key], re[key], rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(rt["f"][:, 0], re["f"][:, 0], rtol=1e-12, atol=1e-9)
    l01 = params.l01
    k = 0.5 * params.m0 + 0.5 * params.M - params.m_D - params.I_D / params.a**2
    s2, c2 = np.sin(q[:, 1] / 2), np.cos(q[:, 1] / 2)
    misprint = (l01 - l01**2) * k * qd[:, 1] ** 2 * s2 * c2
    np.testing.assert_allclose(rt["f"][:, 1] - re["f"][:, 1], misprint, rtol=1e-9, atol=1e-9)
    assert np.max(np.abs(misprint)) > 1.0


def test_shipped_generated_code_is_the_code_generators_output(disk_kane, crane_kane):
    """The shipped modules are what ``python -m nonholo_envs.derivation`` writes today."""
    from nonholo_envs.derivation.codegen import generate_crane_source, generate_disk_source

    plants = Path(__file__).resolve().parents[1] / "nonholo_envs" / "plants"
    assert (plants / "_disk_generated.py").read_text() == generate_disk_source(disk_kane)
    assert (plants / "_crane_generated.py").read_text() == generate_crane_source(crane_kane)
