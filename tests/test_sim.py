"""RK4 with the substep rule against a tight DOP853 reference (issue: exact plants, item 5).

Each case integrates 10 s of a scripted input held over 10 ms control intervals (zero-order
hold), once with :func:`nonholo_envs.sim.rollout` and once with scipy's DOP853 over the same
intervals, and bounds the state error in the mixed norm max_i |y_i - y_ref_i| / max(1, |y_ref_i|)
at every interval boundary: 5e-5 for the disk (its substep rule is chosen from measured error to
hold an episode within 1e-4: nonholo_envs.sim), 1e-6 for the crane.

The reference runs at rtol = 1e-13: at rtol = 1e-10 the reference itself is off by ~2e-6 once a
rotor spins at 1,000-10,000 rad/s (its rotor angle reaches 1e5 rad), so it cannot certify 1e-6.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from nonholo_envs.demo import crane_transport_feedback, disk_scripted_torque
from nonholo_envs.plants import Crane, DiskRodRotors
from nonholo_envs.sim import CRANE_SUBSTEP, DISK_SUBSTEP, SubstepRule, make_rhs, rollout

DT = 0.01
REF = dict(method="DOP853", rtol=1e-13, atol=1e-12)


def _mixed_error(a, b):
    return np.max(np.abs(a - b) / np.maximum(1.0, np.abs(b)))


def _reference(plant, y0, inputs, n_steps, dt):
    """DOP853 over the same zero-order-hold intervals; inputs(t, state) like rollout's."""
    f = make_rhs(plant)
    y = np.asarray(y0, float)
    out = [y]
    for i in range(n_steps):
        u = np.asarray(inputs(i * dt, y.copy()), float)
        sol = solve_ivp(lambda t, z, u=u: f(z, u), (0.0, dt), y, **REF)
        assert sol.success
        y = sol.y[:, -1]
        out.append(y)
    return np.array(out)


@pytest.mark.slow
@pytest.mark.parametrize(
    "rotor_rates",
    [(0.0, 0.0), (1000.0, 1000.0), (10000.0, 0.0), (0.0, 10000.0)],
    ids=["rotors-at-rest", "rotors-1e3", "rotor1-1e4", "rotor2-1e4"],
)
def test_disk_rk4_matches_dop853_over_10s(rotor_rates):
    disk = DiskRodRotors()
    y0 = DiskRodRotors.state([np.pi / 2 - 0.05, 0.3, 0, 0, 0], [0.0, 0.1, 4.0, *rotor_rates])
    n = int(round(10.0 / DT))
    states, subs = rollout(disk, y0, disk_scripted_torque, DT, n_steps=n)
    ref = _reference(disk, y0, disk_scripted_torque, n, DT)
    assert _mixed_error(states, ref) <= 5e-5  # measured 2.0e-5 with rotor 1 at 1e4 rad/s
    # the scenario is what it claims: the rotors keep their rates and the disk stays up
    assert np.max(np.abs(states[:, 8:10])) >= 0.99 * max(abs(r) for r in rotor_rates)
    assert np.all(np.abs(states[:, 0] - np.pi / 2) < 0.5)
    # and the rule took the substeps it promises: |alpha_dot| h <= its angle at that rate
    omega = np.max(np.abs(states[:-1, 5:10]), axis=1)
    h = DT / subs
    angle = np.array([DISK_SUBSTEP.angle(w) for w in omega])
    assert np.all(omega * h <= angle * (1 + 1e-12))
    assert np.all(h <= DISK_SUBSTEP.h_max * (1 + 1e-12))


@pytest.mark.parametrize("model", ["exact", "thesis"])
def test_crane_rk4_matches_dop853_over_10s(model):
    crane = Crane(model=model)
    y0 = np.array([0.0, 1.45, 0.0, 0.0, 0.0, 0.0])  # section 6.7
    n = int(round(10.0 / DT))
    ctrl = crane_transport_feedback(crane)  # scripted feedback, held over each interval
    states, _ = rollout(crane, y0, ctrl, DT, n_steps=n)
    ref = _reference(crane, y0, ctrl, n, DT)
    assert _mixed_error(states, ref) <= 1e-6
    assert states[-1, 0] > 15.0  # it really travelled
    assert np.max(np.abs(states[:, 2])) > 1e-3  # and the load really swung


def test_substep_rule():
    rule = SubstepRule(h_max=1e-3, angle_step=0.02)
    assert rule.substeps(0.01, 0.0) == 10
    assert rule.substeps(0.01, 20.0) == 10  # 20 rad/s * 1e-3 s = angle_step: h_max governs
    assert rule.substeps(0.01, 1000.0) == 500
    assert rule.substeps(0.01, 10000.0) == 5000
    assert rule.substeps(1e-6, 0.0) == 1
    assert CRANE_SUBSTEP.h_max >= DISK_SUBSTEP.h_max
    with pytest.raises(ValueError, match="angle_step must be finite and > 0"):
        SubstepRule(h_max=1e-3, angle_step=0.0)
    with pytest.raises(ValueError, match="h_max"):
        SubstepRule(h_max=float("nan"), angle_step=0.02)
    with pytest.raises(ValueError, match="omega_ref must be > 0"):
        SubstepRule(h_max=1e-3, angle_step=0.02, omega_ref=0.0)
    with pytest.raises(ValueError, match="taper must be finite and >= 0"):
        SubstepRule(h_max=1e-3, angle_step=0.02, omega_ref=1.0, taper=-1.0)


def test_tapered_substep_rule():
    """Above omega_ref the angle step shrinks as (omega_ref / w)^taper; max_rate inverts the
    count; the compiled count and the rule agree."""
    rule = SubstepRule(h_max=2e-3, angle_step=0.3, omega_ref=400.0, taper=0.22)
    assert rule.angle(400.0) == 0.3 and rule.angle(100.0) == 0.3
    assert rule.angle(10000.0) == pytest.approx(0.3 * 0.04**0.22)
    assert rule.substeps(0.02, 400.0) == 27  # 400 * 0.02 / 0.3 = 26.7
    w = 10000.0
    assert rule.substeps(0.02, w) == math.ceil(0.02 * w / rule.angle(w))  # 1,353, not 667
    for n in (27, 1000, 25_000):
        w = rule.max_rate(0.02, n)
        assert rule.substeps(0.02, w * (1 - 1e-9)) <= n < rule.substeps(0.02, w * 1.001)
    untapered = SubstepRule(h_max=2e-3, angle_step=0.3)
    assert untapered.substeps(0.02, 1e4) == 667
    assert untapered.max_rate(0.02, 667) == pytest.approx(10005.0)


def test_make_rhs_equals_plant_rhs(rng):
    for plant, n, m in ((DiskRodRotors(), 12, 3), (Crane(), 6, 2)):
        y = np.concatenate([[1.4, 1.2], rng.uniform(-1, 1, n - 2)])
        u = rng.uniform(-1, 1, m)
        np.testing.assert_array_equal(make_rhs(plant)(y, u), plant.rhs(y, u))
    with pytest.raises(TypeError, match="DiskRodRotors or a Crane"):
        make_rhs(object())


def test_rollout_input_validation():
    disk = DiskRodRotors()
    y0 = DiskRodRotors.state([1.5, 0, 0, 0, 0], [0, 0, 4, 0, 0])
    with pytest.raises(ValueError, match=r"inputs must have shape \(n_steps, 3\)"):
        rollout(disk, y0, np.zeros((5, 2)), DT)
    with pytest.raises(ValueError, match="finite array of shape"):
        rollout(disk, y0, np.full((3, 3), np.nan), DT)
    with pytest.raises(ValueError, match=r"state0 must be a finite array of shape \(12,\)"):
        rollout(disk, y0[:10], np.zeros((3, 3)), DT)
    with pytest.raises(ValueError, match="dt must be finite and > 0"):
        rollout(disk, y0, np.zeros((3, 3)), 0.0)
    with pytest.raises(ValueError, match="n_steps is required"):
        rollout(disk, y0, disk_scripted_torque, DT)
    with pytest.raises(TypeError, match="DiskRodRotors or a Crane"):
        rollout(object(), y0, np.zeros((3, 3)), DT)
    states, subs = rollout(disk, y0, np.zeros((3, 3)), DT)
    assert states.shape == (4, 12) and subs.shape == (3,)
