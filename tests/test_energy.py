"""Energy conservation and power balance of both plants (DOP853, rtol = atol = 1e-11).

* zero input: the total energy is conserved to < 1e-9 relative over a physically meaningful
  window, for the exact disk, the printed disk (whose h error is gyroscopic) and the exact crane;
  the printed crane (h2 misprint) drifts by several per cent in 0.6 s;
* with inputs: dE/dt = Gamma . qd at random states, and E(T) - E(0) equals the input work.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import random_crane_states, random_disk_states
from scipy.integrate import solve_ivp

from nonholo_envs.plants import Crane, DiskRodRotors

TOL = dict(rtol=1e-11, atol=1e-11)


def _disk_start():
    # leaning a little, rolling at 1.6 m/s (section 3.3), rotors spinning at +/- tens of rad/s
    q0 = [np.pi / 2 - 0.05, 0.3, 0.0, 0.2, -0.4]
    return DiskRodRotors.state(q0, [0.0, 0.1, 4.0, 20.0, -30.0])


def _flow_derivative(f_energy, y, ydot, eps):
    """dE/dt along the flow by a 4th-order central difference."""
    e = [f_energy(y + k * eps * ydot) for k in (-2, -1, 1, 2)]
    return (e[0] - 8 * e[1] + 8 * e[2] - e[3]) / (12 * eps)


@pytest.mark.parametrize("model", ["exact", "thesis"])
def test_disk_energy_conserved_at_zero_torque(model):
    disk = DiskRodRotors(model=model)
    y0 = _disk_start()
    sol = solve_ivp(lambda t, y: disk.rhs(y, np.zeros(3)), (0.0, 5.0), y0, method="DOP853",
                    dense_output=False, t_eval=np.linspace(0, 5, 201), **TOL)
    assert sol.success
    q, qd = sol.y[:5].T, sol.y[5:10].T
    E = disk.energy(q, qd)
    T0 = E[0] - disk.energy(q[0], np.zeros(5))
    drift = np.max(np.abs(E - E[0])) / max(abs(E[0]), T0)
    assert drift < 1e-9
    # the window is meaningful: the disk rolls ~3 m and leans, without falling
    assert np.hypot(*sol.y[10:12, -1]) > 2.0
    assert np.all(np.abs(sol.y[0] - np.pi / 2) < 0.5)


def test_crane_energy_conserved_at_zero_torque():
    crane = Crane()
    # section 6.7 start, thrown upward and sideways: the links first close, then open again
    y0 = np.array([0.0, 1.45, 0.1, 1.0, -2.5, 0.3])
    sol = solve_ivp(lambda t, y: crane.rhs(y, np.zeros(2)), (0.0, 1.0), y0, method="DOP853",
                    t_eval=np.linspace(0, 1, 101), **TOL)
    assert sol.success
    E = crane.energy(sol.y[:3].T, sol.y[3:].T)
    T0 = E[0] - crane.energy(y0[:3], np.zeros(3))
    assert np.max(np.abs(E - E[0])) / max(abs(E[0]), T0) < 1e-9
    p = crane.params
    assert np.all((sol.y[1] > p.theta_s) & (sol.y[1] < p.theta_o))  # physical range (6.19)


def test_printed_crane_model_drifts_in_energy():
    crane = Crane(model="thesis")
    y0 = np.array([0.0, 1.45, 0.0, 0.0, 0.0, 0.0])  # section 6.7 initial conditions
    sol = solve_ivp(lambda t, y: crane.rhs(y, np.zeros(2)), (0.0, 0.6), y0, method="DOP853", **TOL)
    E = crane.energy(sol.y[:3].T, sol.y[3:].T)
    drift = abs(E[-1] - E[0]) / abs(E[0])
    assert drift > 0.05
    exact = Crane()
    sol = solve_ivp(lambda t, y: exact.rhs(y, np.zeros(2)), (0.0, 0.6), y0, method="DOP853", **TOL)
    E = exact.energy(sol.y[:3].T, sol.y[3:].T)
    assert abs(E[-1] - E[0]) / abs(E[0]) < 1e-9


@pytest.mark.parametrize("model", ["exact", "thesis"])
def test_disk_power_balance(model, rng):
    disk = DiskRodRotors(model=model)
    q, qd = random_disk_states(rng, 50)
    for qi, qdi in zip(q, qd):
        tau = rng.uniform(-2, 2, 3)
        y = np.concatenate([qi, qdi, [0.0, 0.0]])
        ydot = disk.rhs(y, tau)
        dE = _flow_derivative(lambda z: disk.energy(z[:5], z[5:10]), y, ydot, 1e-3)
        P = disk.power(qdi, tau)
        scale = np.abs(tau).max() * np.abs(qdi[2:]).max() + 1.0
        assert abs(dE - P) < 1e-6 * scale


def test_crane_power_balance(rng):
    crane = Crane()
    q, qd = random_crane_states(rng, 50)
    for qi, qdi in zip(q, qd):
        u = rng.uniform(-3000, 3000, 2)
        y = np.concatenate([qi, qdi])
        ydot = crane.rhs(y, u)
        dE = _flow_derivative(lambda z: crane.energy(z[:3], z[3:]), y, ydot, 1e-4)
        P = crane.power(qi, qdi, u)
        assert abs(dE - P) < 1e-6 * (abs(P) + 1e3)


def test_printed_crane_model_violates_power_balance(rng):
    crane = Crane(model="thesis")
    q, qd = random_crane_states(rng, 20)
    worst = 0.0
    for qi, qdi in zip(q, qd):
        y = np.concatenate([qi, qdi])
        ydot = crane.rhs(y, np.zeros(2))
        worst = max(worst, abs(_flow_derivative(lambda z: crane.energy(z[:3], z[3:]), y, ydot,
                                                1e-4)))
    assert worst > 10.0  # watts of spurious power from the misprint


def test_disk_work_equals_energy_change_under_scripted_torque():
    disk = DiskRodRotors()

    def tau(t):
        return np.array([0.3 * np.sin(0.7 * t), 0.02 * np.sin(1.3 * t), 0.02 * np.cos(0.9 * t)])

    def f(t, z):
        dy = disk.rhs(z[:12], tau(t))
        return np.concatenate([dy, [disk.power(z[5:10], tau(t))]])

    z0 = np.concatenate([_disk_start(), [0.0]])
    sol = solve_ivp(f, (0.0, 3.0), z0, method="DOP853", **TOL)
    z = sol.y[:, -1]
    dE = disk.energy(z[:5], z[5:10]) - disk.energy(z0[:5], z0[5:10])
    assert abs(z[12]) > 0.1  # the inputs did real work
    assert abs(dE - z[12]) < 1e-9 * abs(disk.energy(z0[:5], z0[5:10]))
