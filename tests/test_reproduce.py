"""The dissertation's claims for chapters 3 and 5, asserted at its own precision.

CI runs the chapter 5 cases for 15 s (means over the last 5 s) instead of the command's 30 s
(means over the last 10 s); the transients have died out well before 10 s.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from baselines.reproduce import TABLE_5_1, reproduce_ch3
from baselines.tracking import TrackingGains, simulate_tracking
from nonholo_envs.cli import main
from nonholo_envs.plants import DiskParams, DiskRodRotors


@pytest.fixture(scope="module")
def ch3_numbers(tmp_path_factory):
    out = tmp_path_factory.mktemp("ch3")
    return out, reproduce_ch3(out, model="thesis", t_end=10.0)


def test_chapter3_converges_exponentially(ch3_numbers):
    _, n = ch3_numbers
    err = n["tracking_error_m"]
    lean = n["theta_minus_half_pi_rad"]
    assert err["10"] < 1e-6 and abs(lean["10"]) < 1e-6  # section 3.3
    assert err["1"] > err["2"] > err["5"] > err["10"]  # monotone, exponential decay
    assert err["5"] / err["2"] < 1e-4
    # facts of the closed loop: ~350 N m from the 8 m start, rotor 1 winds up ~6,250 rad/s^2
    assert 300 < n["peak_abs_torque_Nm"]["Gamma_psi1"] < 400
    assert 5500 < abs(n["rotor1_mean_acceleration_last_5s_rad_s2"]) < 7000


def test_chapter3_writes_its_figures(ch3_numbers):
    out, _ = ch3_numbers
    for num in range(1, 16):
        png = out / f"fig3.{num}.png"
        assert png.read_bytes()[:4] == b"\x89PNG"
    assert json.loads((out / "ch3.json").read_text())["model"] == "thesis"


def test_exact_model_converges_too():
    run = simulate_tracking(DiskRodRotors(model="exact"), t_end=6.0, dt_out=0.01, angle_step=0.2)
    assert run.ok and run.tracking_error[-1] < 1e-5


@pytest.mark.slow
@pytest.mark.parametrize("case", range(1, 7))
def test_table_5_1_case(case):
    plant = DiskRodRotors(DiskParams(**TABLE_5_1[case]), model="thesis")
    run = simulate_tracking(plant, controller_params=DiskParams(), t_end=15.0, dt_out=0.01,
                            angle_step=0.2)
    assert run.ok
    last = run.t >= 10.0
    offset = math.degrees(np.mean(run.states[last, 0] - math.pi / 2))
    radius = np.mean(np.hypot(run.states[last, 10], run.states[last, 11]))
    estimate = np.mean(np.hypot(run.states[last, 13], run.states[last, 14]))
    expected = {1: (3.0, 8.0), 2: (-4.0, 8.0), 5: (3.0, 7.2), 6: (-4.0, 8.8)}
    if case in (3, 4):
        assert abs(offset) < 1.0  # "differs with less than 1 deg"
        assert abs(radius - 8.0) < 0.01
    else:
        off, r = expected[case]
        assert abs(offset - off) < 0.5  # about +3 / -4 degrees
        assert abs(radius - r) < 0.02  # (a / a') 8 m: 7.2 and 8.8 m
    assert abs(estimate - 8.0) < 0.01  # the controller believes it tracks the 8 m circle


def test_rotor_angle_resolution_does_not_change_the_disk_states():
    plant = DiskRodRotors(DiskParams(a=0.36), model="thesis")
    coarse = simulate_tracking(plant, controller_params=DiskParams(), t_end=4.0, dt_out=0.01,
                               angle_step=0.2)
    fine = simulate_tracking(plant, controller_params=DiskParams(), t_end=4.0, dt_out=0.01,
                             angle_step=0.02)
    disk = [0, 1, 2, 5, 6, 7, 10, 11]
    assert np.max(np.abs(coarse.states[:, disk] - fine.states[:, disk])) < 1e-6


def test_gains_and_cli_validation(tmp_path):
    with pytest.raises(ValueError, match="Hurwitz"):
        TrackingGains(gamma=(1.0, 1.0, 5.0))
    with pytest.raises(SystemExit):
        main(["reproduce", "ch7"])
    with pytest.raises(SystemExit):
        main(["reproduce", "ch3", "--seconds", "-2"])
    assert main(["reproduce", "ch3", "--seconds", "1", "--out", str(tmp_path)]) == 0
    assert (tmp_path / "fig3.1.png").exists() and (tmp_path / "ch3.json").exists()


def test_gramian_inverse_as_printed_is_the_inverse():
    from nonholo_envs.tasks.plan import gramian_inverse

    for T in (0.5, 3.0, 10.0):
        C = np.array([[T**5 / 20, T**4 / 8, T**3 / 6], [T**4 / 8, T**3 / 3, T**2 / 2],
                      [T**3 / 6, T**2 / 2, T]])  # (4.11) with (4.12)
        np.testing.assert_allclose(C @ gramian_inverse(T), np.eye(3), atol=1e-9)


def test_gramian_plan_meets_both_ends():
    from nonholo_envs.tasks.plan import gramian_plan, polynomial_reference

    q1 = np.array([[0.0, 0.0], [1.6, 0.0], [0.0, 0.0]])
    q2 = np.array([[10.0, 10.0], [0.0, 1.6], [0.0, 0.0]])
    plan = gramian_plan(q1, q2, 10.0)
    out = np.empty((4, 2))
    polynomial_reference(0.0, plan, out)
    np.testing.assert_allclose(out[:3], q1, atol=1e-12)
    polynomial_reference(10.0, plan, out)
    np.testing.assert_allclose(out[:3], q2, atol=1e-9)


def test_chapter4_reaches_p2_exactly(tmp_path):
    from baselines.reproduce import reproduce_ch4

    n = reproduce_ch4(tmp_path, model="thesis")
    for key in ("open_loop", "closed_loop"):
        assert n[key]["completed"]
        assert n[key]["final_position_error_m"] < 1e-6  # section 4.5
        assert n[key]["final_velocity_error_m_s"] < 1e-6
    assert n["P2_m"] == [10.0, 10.0] and n["t_f_s"] == 10.0
    for num in range(1, 21):
        assert (tmp_path / f"fig4.{num}.png").exists()


def test_chapter6_feasible_command_strategy(tmp_path):
    from baselines.reproduce import reproduce_ch6

    n = reproduce_ch6(tmp_path)
    assert n["F_c"] == 0.0  # a feasible command vector, (6.34)
    assert n["terminal_set_6_29"] and n["path_constraints_6_30"]  # (6.30)-(6.31)
    assert n["max_abs_alpha_deg"] <= 6.0 and n["max_abs_alpha_dot_deg_s"] <= 6.0
    assert abs(n["final_state"]["x"] - 20.0) <= 0.1
    for num in range(2, 12):
        assert (tmp_path / f"fig6.{num}.png").exists()
