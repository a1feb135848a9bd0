"""Plant API: contact kinematics (2.73), structure of M(q), batching, and input validation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import random_crane_states, random_disk_states
from scipy.integrate import solve_ivp

from nonholo_envs.plants import Crane, CraneParams, DiskParams, DiskRodRotors


# ------------------------------------------------------------------------------------------
# kinematics
# ------------------------------------------------------------------------------------------
def _frame(theta, phi):
    k = np.array([np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi), np.cos(theta)])
    i_th = np.array([np.cos(theta) * np.cos(phi), np.cos(theta) * np.sin(phi), -np.sin(theta)])
    i_ph = np.array([-np.sin(phi), np.cos(phi), 0.0])
    return k, i_th, i_ph


def test_contact_velocity_matches_rolling_geometry(rng):
    """(2.73) against v_P = v_C + a d(i_theta)/dt with v_C = omega_D x (-a i_theta), (2.47)."""
    disk = DiskRodRotors()
    a = disk.params.a
    q, qd = random_disk_states(rng, 50)
    got = disk.contact_velocity(q, qd)
    for (th, ph, *_), (dth, dph, dps, *_), v in zip(q, qd, got):
        k, i_th, i_ph = _frame(th, ph)
        omega_frame = dph * np.array([0, 0, 1.0]) + dth * i_ph  # (2.33)
        omega_disk = omega_frame + dps * k  # (2.30)-(2.32)
        v_c = np.cross(omega_disk, -a * i_th)
        v_p = v_c + a * np.cross(omega_frame, i_th)
        np.testing.assert_allclose(v, v_p[:2], atol=1e-12)
        assert abs(v_p[2]) < 1e-12  # the contact point stays on the ground


def test_contact_point_integrated_with_the_state_traces_the_rolled_arc():
    disk = DiskRodRotors()
    y0 = DiskRodRotors.state([np.pi / 2 - 0.1, 0.0, 0.0, 0.0, 0.0], [0.2, 0.6, 5.0, 10.0, -5.0])
    ts = np.linspace(0, 3, 3001)
    sol = solve_ivp(lambda t, y: disk.rhs(y, np.zeros(3)), (0, 3), y0, method="DOP853",
                    t_eval=ts, rtol=1e-11, atol=1e-11)
    path = np.sum(np.hypot(np.diff(sol.y[10]), np.diff(sol.y[11])))
    rolled = disk.params.a * np.trapezoid(np.abs(sol.y[7]), ts)
    assert abs(path - rolled) < 1e-5 * rolled  # |v_c| = a |dpsi1/dt|


def test_straight_upright_rolling():
    disk = DiskRodRotors()
    phi = 0.7
    v = disk.contact_velocity([np.pi / 2, phi, 0, 0, 0], [0, 0, 4.0, 0, 0])
    # phi = 0 rolls towards -J, phi = pi/2 towards +I (section 2.2)
    np.testing.assert_allclose(v, 4.0 * disk.params.a * np.array([np.sin(phi), -np.cos(phi)]))
    acc = disk.accelerations([np.pi / 2, phi, 0, 0, 0], [0, 0, 4.0, 0, 0], [0, 0, 0])
    np.testing.assert_allclose(acc, 0.0, atol=1e-12)  # upright straight rolling is a solution


def test_crane_wheel_rates_follow_rolling_constraints(rng):
    crane = Crane()
    q, qd = random_crane_states(rng, 20)
    p = crane.params
    w = crane.wheel_rates(q, qd)
    # (6.13): wheel centres (6.8)-(6.9) move at a dpsi_i/dt
    xw1_dot = qd[:, 0] - p.l01 * qd[:, 1] * np.cos(q[:, 1] / 2)
    xw2_dot = qd[:, 0] + p.l01 * qd[:, 1] * np.cos(q[:, 1] / 2)
    np.testing.assert_allclose(w[:, 0] * p.a, xw1_dot)
    np.testing.assert_allclose(w[:, 1] * p.a, xw2_dot)
    np.testing.assert_allclose(crane.power(q, qd, [[1.0, 0.0]] * 20), w[:, 0])


# ------------------------------------------------------------------------------------------
# structure of the equations
# ------------------------------------------------------------------------------------------
def test_disk_mass_matrix_structure(rng):
    disk = DiskRodRotors()
    p = disk.params
    q, _ = random_disk_states(rng, 30)
    Ms = disk.mass_matrix(q)
    for Mi in Ms:
        np.testing.assert_allclose(Mi, Mi.T, atol=1e-15)
        assert np.all(np.linalg.eigvalsh(Mi) > 0)
    # entries of (2.60) that do not depend on q
    np.testing.assert_allclose(Ms[:, 2, 2], p.I_D3 + p.m * p.a**2)
    np.testing.assert_allclose(Ms[:, 3, 3], p.I_rotor1)
    np.testing.assert_allclose(Ms[:, 4, 4], p.I_rotor2)
    np.testing.assert_allclose(Ms[:, 0, 3], p.I_rotor1)
    np.testing.assert_allclose(Ms[:, 1, 4], -p.I_rotor2 * np.sin(q[:, 0]))


@pytest.mark.parametrize("model", ["exact", "thesis"])
def test_sparse_mass_solve_equals_dense_solve(model, rng):
    """solve_disk_mass takes its fast path on every M of (2.60) (exact zeros where psi1 and
    the rotors do not couple) and agrees with a dense solve; other matrices fall back."""
    from nonholo_envs.plants._kernels import solve_disk_mass

    disk = DiskRodRotors(model=model)
    q, _ = random_disk_states(rng, 30)
    zeros = [(0, 2), (0, 4), (1, 3), (2, 3), (2, 4), (3, 4)]
    for Mi in disk.mass_matrix(q):
        assert all(Mi[i, j] == 0.0 and Mi[j, i] == 0.0 for i, j in zeros)
        assert np.array_equal(Mi, Mi.T)  # exactly symmetric: the fast path's other check
        b = rng.normal(size=5)
        x = np.empty(5)
        assert solve_disk_mass(Mi.copy(), b.copy(), x)
        np.testing.assert_allclose(x, np.linalg.solve(Mi, b), rtol=1e-12, atol=1e-12)
    dense = rng.normal(size=(5, 5))
    dense = dense @ dense.T + np.eye(5)
    b = rng.normal(size=5)
    x = np.empty(5)
    assert solve_disk_mass(dense.copy(), b.copy(), x)
    np.testing.assert_allclose(x, np.linalg.solve(dense, b), rtol=1e-12)
    assert not solve_disk_mass(np.zeros((5, 5)), b.copy(), x)


def test_disk_default_parameters_are_section_3_3():
    p = DiskParams()
    assert (p.m_D, p.m_R1, p.m_R2, p.m_o1, p.m_o2, p.a) == (10, 0.75, 0.25, 0.5, 0.5, 0.4)
    assert (p.L12, p.L13, p.L11, p.L_o1, p.L_o2, p.g) == (0.75, 0.5, 0.25, 0.3, 0.3, 9.81)
    assert p.m_R == 1.0 and p.m == 12.0
    assert math.isclose(p.I_D1, 0.4) and math.isclose(p.I_D3, 0.8)
    assert math.isclose(p.I_R1, (0.75 * 0.25**2 + 0.25 * 0.75**2) / 3)
    assert math.isclose(p.I_rotor1, 0.5 * 0.09 / 12)
    assert DiskParams(I_D1=1.5).I_D1 == 1.5  # derived inertias are overridable


def test_crane_default_parameters_are_section_6_7():
    p = CraneParams()
    assert (p.M, p.m, p.m0, p.m_D, p.l, p.L, p.a) == (1000, 100, 50, 50, 4, 2.5, 0.5)
    assert p.I_D == 0.5 * 50 * 0.25 and math.isclose(p.I_R, 100 * 16 / 12)
    assert math.isclose(p.theta_s, 2 * math.asin(0.125))
    assert math.isclose(p.theta_o, 2 * math.acos(0.5))


# ------------------------------------------------------------------------------------------
# batching
# ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("model", ["exact", "thesis"])
def test_disk_batched_equals_looped(model, rng):
    disk = DiskRodRotors(model=model)
    q, qd = random_disk_states(rng, 16)
    tau = rng.uniform(-1, 1, (16, 3))
    batched = (disk.mass_matrix(q), disk.bias(q, qd), disk.accelerations(q, qd, tau),
               disk.energy(q, qd), disk.contact_velocity(q, qd))
    for i in range(16):
        looped = (disk.mass_matrix(q[i]), disk.bias(q[i], qd[i]),
                  disk.accelerations(q[i], qd[i], tau[i]), disk.energy(q[i], qd[i]),
                  disk.contact_velocity(q[i], qd[i]))
        for b, s in zip(batched, looped):
            assert np.array_equal(b[i], s)


@pytest.mark.parametrize("model", ["exact", "thesis"])
def test_crane_batched_equals_looped(model, rng):
    crane = Crane(model=model)
    q, qd = random_crane_states(rng, 16)
    u = rng.uniform(-1000, 1000, (16, 2))
    acc, energy = crane.accelerations(q, qd, u), crane.energy(q, qd)
    red = crane.reduced_form(q, qd)
    for i in range(16):
        assert np.array_equal(acc[i], crane.accelerations(q[i], qd[i], u[i]))
        assert energy[i] == crane.energy(q[i], qd[i])
        one = crane.reduced_form(q[i], qd[i])
        for key in red:
            assert np.array_equal(red[key][i], one[key])


# ------------------------------------------------------------------------------------------
# validation
# ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("field,value", [("m_D", 0.0), ("a", -0.4), ("L12", float("nan")),
                                         ("m_o2", float("inf")), ("I_D1", -1.0),
                                         ("I_rotor2", 0.0), ("L_o1", "0.3")])
def test_disk_params_reject_non_physical_values(field, value):
    with pytest.raises(ValueError, match=field):
        DiskParams(**{field: value})


@pytest.mark.parametrize("value", [-9.81, float("nan")])
def test_params_reject_bad_gravity(value):
    with pytest.raises(ValueError, match="g must be"):
        DiskParams(g=value)
    with pytest.raises(ValueError, match="g must be"):
        CraneParams(g=value)


@pytest.mark.parametrize("field,value", [("M", 0.0), ("m", -1.0), ("l", float("nan")),
                                         ("I_R", -2.0), ("a", 0.0)])
def test_crane_params_reject_non_physical_values(field, value):
    with pytest.raises(ValueError, match=rf"\b{field}\b"):
        CraneParams(**{field: value})


def test_crane_params_reject_inconsistent_geometry():
    with pytest.raises(ValueError, match="L must be < l"):
        CraneParams(L=4.5)
    with pytest.raises(ValueError, match="a must be < l"):
        CraneParams(a=5.0, L=3.0)


def test_unknown_model_and_wrong_params_type():
    with pytest.raises(ValueError, match="unknown model 'printed'.*'exact', 'thesis'"):
        DiskRodRotors(model="printed")
    with pytest.raises(ValueError, match="unknown model"):
        Crane(model="exakt")
    with pytest.raises(TypeError, match="DiskParams"):
        DiskRodRotors(params=CraneParams())
    with pytest.raises(TypeError, match="CraneParams"):
        Crane(params=DiskParams())


def test_wrong_shapes_and_non_finite_inputs():
    disk, crane = DiskRodRotors(), Crane()
    with pytest.raises(ValueError, match=r"q must have shape \(5,\) or \(N, 5\); got shape \(4,\)"):
        disk.mass_matrix(np.zeros(4))
    with pytest.raises(ValueError, match=r"tau must have shape \(3,\)"):
        disk.accelerations(np.ones(5), np.zeros(5), np.zeros(5))
    with pytest.raises(ValueError, match="tau must be finite"):
        disk.accelerations(np.ones(5), np.zeros(5), [0.0, np.nan, 0.0])
    with pytest.raises(ValueError, match="qd must be finite"):
        disk.bias(np.ones(5), [np.inf, 0, 0, 0, 0])
    with pytest.raises(ValueError, match="same batch size"):
        disk.bias(np.ones((3, 5)), np.zeros((2, 5)))
    with pytest.raises(ValueError, match=r"u must have shape \(2,\)"):
        crane.accelerations(np.ones(3), np.zeros(3), np.zeros(3))
    with pytest.raises(ValueError, match="u must be finite"):
        crane.accelerations(np.ones(3), np.zeros(3), [np.nan, 0.0])


def test_plant_layers_import_without_sympy_or_gymnasium():
    """Plants, integrator and inverse-dynamics layers are importable with Gymnasium, sympy and
    torch unavailable (the layers above them are not needed)."""
    import subprocess
    import sys

    code = ("import sys\n"
            "for m in ('gymnasium', 'sympy', 'torch', 'stable_baselines3'):\n"
            "    sys.modules[m] = None  # makes 'import m' fail\n"
            "import nonholo_envs.plants, nonholo_envs.sim, nonholo_envs.inverse_dynamics\n"
            "from nonholo_envs.plants import DiskRodRotors\n"
            "print(DiskRodRotors().energy([1.5, 0, 0, 0, 0], [0, 0, 4, 0, 0]) > 0)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "True"
