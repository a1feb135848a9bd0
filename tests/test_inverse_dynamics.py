"""The inverse-dynamics layers (3.1), (3.8), (6.20), (6.23) are exact for a perfect model."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import random_crane_states, random_disk_params, random_disk_states

from nonholo_envs.inverse_dynamics import (
    crane_torques_from_v,
    disk_nu_layer,
    disk_torques_from_u,
)
from nonholo_envs.plants import Crane, CraneParams, DiskRodRotors


@pytest.mark.parametrize("model", ["exact", "thesis"])
def test_u_layer_gives_the_double_integrator_3_2(model, rng):
    for _ in range(30):
        disk = DiskRodRotors(random_disk_params(rng), model=model)
        q, qd = random_disk_states(rng, 1)
        u = rng.uniform(-20, 20, 3)
        tau = disk_torques_from_u(disk, q[0], qd[0], u)
        qdd = disk.accelerations(q[0], qd[0], tau)
        np.testing.assert_allclose(qdd[:3], u, rtol=1e-10, atol=1e-10)


def test_u_layer_with_a_mismatched_model_is_not_exact(rng):
    plant = DiskRodRotors()
    nominal = DiskRodRotors(random_disk_params(rng))
    q, qd = random_disk_states(rng, 1)
    u = np.array([1.0, -2.0, 3.0])
    qdd = plant.accelerations(q[0], qd[0], disk_torques_from_u(nominal, q[0], qd[0], u))
    assert np.max(np.abs(qdd[:3] - u)) > 1e-2


def test_nu_layer_gives_the_contact_jerk_3_9(rng):
    """(3.8) inverts (3.6): x_c''' from (2.73) differentiated twice equals nu."""
    a = 0.4
    for _ in range(50):
        phi, phi_d, psi_d, u3 = rng.uniform(-3, 3), rng.uniform(-2, 2), rng.uniform(1, 10), \
            rng.uniform(-5, 5)
        nu = rng.uniform(-10, 10, 2)
        du3, u2 = disk_nu_layer(a, phi, phi_d, psi_d, u3, nu)
        # (3.6): third derivative of (2.73) with psi'' = u3, psi''' = du3, phi'' = u2
        sp, cp = np.sin(phi), np.cos(phi)
        jx = a * (du3 * sp + 2 * u3 * phi_d * cp + psi_d * u2 * cp - psi_d * phi_d**2 * sp)
        jy = a * (-du3 * cp + 2 * u3 * phi_d * sp + psi_d * u2 * sp + psi_d * phi_d**2 * cp)
        np.testing.assert_allclose([jx, jy], nu, rtol=1e-12, atol=1e-12)
    with pytest.raises(ValueError, match="singular where dpsi1/dt = 0"):
        disk_nu_layer(a, 0.0, 0.0, 0.0, 0.0, [1.0, 1.0])


@pytest.mark.parametrize("model", ["exact", "thesis"])
def test_v_layer_gives_the_double_integrator_6_21(model, rng):
    crane = Crane(CraneParams(), model=model)
    q, qd = random_crane_states(rng, 30)
    v = rng.uniform(-2, 2, (30, 2))
    u = crane_torques_from_v(crane, q, qd, v)
    np.testing.assert_allclose(crane.accelerations(q, qd, u)[:, :2], v, rtol=1e-9, atol=1e-9)


def test_layer_input_errors():
    with pytest.raises(ValueError, match=r"u must have shape \(3,\)"):
        disk_torques_from_u(DiskRodRotors(), np.ones(5), np.zeros(5), np.zeros(2))
    with pytest.raises(ValueError, match="sin\\(theta\\) = 0"):
        disk_torques_from_u(DiskRodRotors(), np.zeros(5), np.zeros(5), np.zeros(3))
    with pytest.raises(ValueError, match="v must be finite"):
        crane_torques_from_v(Crane(), np.ones(3), np.zeros(3), [np.nan, 0.0])
    with pytest.raises(ValueError, match="q and u must have the same batch size; got 2 and 3"):
        disk_torques_from_u(DiskRodRotors(), np.ones((2, 5)), np.zeros((2, 5)), np.ones((3, 3)))
    with pytest.raises(ValueError, match="q and qd must have the same batch size; got 4 and 1"):
        crane_torques_from_v(Crane(), np.ones((4, 3)), np.zeros(3), np.zeros((4, 2)))
