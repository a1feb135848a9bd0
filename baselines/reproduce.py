"""``nonholo reproduce``: the dissertation's numerical studies of chapters 3 and 5.

Each study runs in the dissertation's own setting - its printed model by default
(``model="exact"`` for the first-principles plant), unbounded actuators, the section 3.3
initial conditions, the circle (3.12), gains k1 = 10, k2 = 24, gamma = (15, 75, 125) - with the
controller evaluated continuously (at every RK4 stage), writes the figures the dissertation
shows as PNG and ``chN.json`` with the headline numbers.

Step: the rotor-rate substep rule with ``angle_step`` = 0.2 rad by default.  Rotor 1 winds up
to ~1e5 rad/s here; under the chapter 3 law the inverse dynamics cancels the rotor-angle
dependence of M(q), so the disk's states are insensitive to the rotor-angle resolution
(``tests/test_reproduce.py`` checks 0.2 against 0.05 rad).
"""

from __future__ import annotations

import json
import math
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from baselines.point_to_point import simulate_point_to_point
from baselines.tracking import (
    TrackingGains,
    TrackingRun,
    circle_reference,
    simulate_tracking,
    tracking_law,
)
from nonholo_envs import inverse_dynamics as layers
from nonholo_envs.plants import TABLE_5_1, DiskParams, DiskRodRotors, table_5_1
from nonholo_envs.tasks.plan import contact_q, polynomial_reference

DEFAULT_ANGLE_STEP = 0.2
_DT_OUT = 0.002


def auxiliary_inputs(t: np.ndarray, states: np.ndarray, reference, a_c: float,
                     gains: np.ndarray) -> np.ndarray:
    """(u1, u2, u3) of a run at its sample times, recomputed with the same law.

    ``reference(t, out)`` fills the (4, 2) reference; ``gains`` is (k1, k2, gamma1..3).
    """
    out = np.empty((len(t), 3))
    ref = np.empty((4, 2))
    for i, (ti, y) in enumerate(zip(t, states)):
        reference(ti, ref)
        u1, nu1, nu2 = tracking_law(y[0], y[5], y[1], y[6], y[7], y[12], y[13], y[14], ref,
                                    a_c, gains)
        _, u2 = layers.auxiliary_nu(a_c, y[1], y[6], y[7], y[12], nu1, nu2)
        out[i] = (u1, u2, y[12])
    return out


def _circle_inputs(run: TrackingRun, a_c: float) -> np.ndarray:
    return auxiliary_inputs(run.t, run.states,
                            lambda t, out: circle_reference(t, run.radius, run.omega, out),
                            a_c, TrackingGains().as_array())


def _run_case(args):
    case, model, t_end, angle_step = args
    plant_params = table_5_1(case) if case else DiskParams()
    return case, simulate_tracking(DiskRodRotors(plant_params, model=model),
                                   controller_params=DiskParams(), controller_model=model,
                                   t_end=t_end, dt_out=_DT_OUT, angle_step=angle_step)


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(plt, path: Path, t, series, ylabel: str, title: str, xy: bool = False,
          bounds: tuple[float, ...] = (), bound_label: str = "") -> None:
    fig, ax = plt.subplots(figsize=(6, 3.6))
    for label, values in series:
        if xy:
            ax.plot(values[0], values[1], label=label)
        else:
            ax.plot(t, values, label=label)
    for k, bound in enumerate(bounds):  # the constraint the figure is about, dotted red
        ax.axhline(bound, color="r", ls=":", lw=1, label=bound_label if k == 0 else None)
    if bounds:
        ax.legend(fontsize=8)
    ax.set(xlabel="x_c [m]" if xy else "t [s]", ylabel=ylabel, title=title)
    if xy:
        ax.axis("equal")
    if len(series) > 1:
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


def _at(run: TrackingRun, t: float, values: np.ndarray) -> float:
    return float(values[min(int(round(t / _DT_OUT)), len(values) - 1)])


def reproduce_ch3(out: Path, model: str = "thesis", t_end: float = 10.0,
                  angle_step: float = DEFAULT_ANGLE_STEP) -> dict:
    """Section 3.3: figures 3.1-3.15 and ch3.json."""
    out.mkdir(parents=True, exist_ok=True)
    _, run = _run_case((0, model, t_end, angle_step))
    if not run.ok:
        raise FloatingPointError("the chapter 3 closed loop hit a singular state")
    u = _circle_inputs(run, DiskParams().a)
    s, t = run.states, run.t
    plt = _plt()
    figs = [
        ("3.1", s[:, 0] - math.pi / 2, "theta - pi/2 [rad]"),
        ("3.2", s[:, 5], "dtheta/dt [rad/s]"), ("3.3", s[:, 1], "phi [rad]"),
        ("3.4", s[:, 6], "dphi/dt [rad/s]"), ("3.5", s[:, 7], "dpsi1/dt [rad/s]"),
        ("3.6", s[:, 8] / 1000, "dalpha1/dt [1000 rad/s]"),
        ("3.7", s[:, 9] / 1000, "dalpha2/dt [1000 rad/s]"),
        ("3.8", u[:, 0], "u1 [rad/s^2]"), ("3.9", u[:, 1], "u2 [rad/s^2]"),
        ("3.10", u[:, 2], "u3 [rad/s^2]"), ("3.11", run.torques[:, 0], "Gamma_psi1 [N m]"),
        ("3.12", run.torques[:, 1], "Gamma_alpha1 [N m]"),
        ("3.13", run.torques[:, 2], "Gamma_alpha2 [N m]"),
        ("3.14", np.hypot(s[:, 10], s[:, 11]), "sqrt(x_c^2 + y_c^2) [m]"),
    ]
    for num, values, label in figs:
        _save(plt, out / f"fig{num}.png", t, [("", values)], label, f"Figure {num} ({model})")
    _save(plt, out / "fig3.15.png", t, [("contact point", (s[:, 10], s[:, 11])),
                                        ("reference (3.12)", (8 * np.cos(run.omega * t),
                                                              8 * np.sin(run.omega * t)))],
          "y_c [m]", f"Figure 3.15 ({model})", xy=True)
    err = run.tracking_error
    numbers = {
        "model": model, "t_end_s": t_end, "angle_step_rad": angle_step,
        "theta_minus_half_pi_rad": {str(ts): _at(run, ts, s[:, 0] - math.pi / 2)
                                    for ts in (1, 2, 5, 10) if ts <= t_end},
        "tracking_error_m": {str(ts): _at(run, ts, err) for ts in (1, 2, 5, 10) if ts <= t_end},
        "peak_abs_torque_Nm": dict(zip(("Gamma_psi1", "Gamma_alpha1", "Gamma_alpha2"),
                                       np.abs(run.torques).max(axis=0).tolist())),
        "peak_abs_rotor_rate_rad_s": dict(zip(("alpha1_dot", "alpha2_dot"),
                                              np.abs(s[:, 8:10]).max(axis=0).tolist())),
        "rotor1_mean_acceleration_last_5s_rad_s2": float(
            (s[-1, 8] - _at(run, t_end - 5, s[:, 8])) / 5) if t_end > 5 else None,
    }
    (out / "ch3.json").write_text(json.dumps(numbers, indent=2) + "\n")
    return numbers


def reproduce_ch5(out: Path, model: str = "thesis", t_end: float = 30.0,
                  angle_step: float = DEFAULT_ANGLE_STEP, workers: int = 2) -> dict:
    """Section 5.3: the six cases of Table 5.1, figures 5.1-5.19 and ch5.json.

    ``theta_offset_deg`` and ``radius_m`` are means over the last 10 s (or the last third of a
    shorter run); ``controller_radius_estimate_m`` is the same mean of the controller's own
    contact-point estimate.
    """
    out.mkdir(parents=True, exist_ok=True)
    jobs = [(case, model, t_end, angle_step) for case in range(7)]
    if workers > 1:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            runs = dict(pool.map(_run_case, jobs))
    else:
        runs = dict(map(_run_case, jobs))
    window = min(10.0, t_end / 3)
    numbers = {"model": model, "t_end_s": t_end, "window_s": window,
               "angle_step_rad": angle_step, "cases": {}}
    for case in range(1, 7):
        run = runs[case]
        last = run.t >= t_end - window - 1e-9
        s = run.states[last]
        numbers["cases"][str(case)] = {
            "system_values": TABLE_5_1[case],
            "completed": run.ok,
            "theta_offset_deg": float(np.degrees(np.mean(s[:, 0] - math.pi / 2))),
            "radius_m": float(np.mean(np.hypot(s[:, 10], s[:, 11]))),
            "controller_radius_estimate_m": float(np.mean(np.hypot(s[:, 13], s[:, 14]))),
        }
    plt = _plt()
    groups = [((1, 2), "mass", 1), ((3, 4), "size", 8), ((5, 6), "disk radius", 13)]
    for cases, what, first in groups:
        series = {c: runs[c] for c in (0, *cases)}
        u = {c: _circle_inputs(r, DiskParams().a) for c, r in series.items()}

        def label(c):
            return "Controller" if c == 0 else f"case {c}"  # noqa: B023

        panels = [
            ("theta - pi/2 [rad]", lambda r, c: r.states[:, 0] - math.pi / 2),
            ("dalpha1/dt [1000 rad/s]", lambda r, c: r.states[:, 8] / 1000),
            ("dalpha2/dt [1000 rad/s]", lambda r, c: r.states[:, 9] / 1000),
            ("u1 [rad/s^2]", lambda r, c: u[c][:, 0]),  # noqa: B023
            ("u3 [rad/s^2]", lambda r, c: u[c][:, 2]),  # noqa: B023
            ("Gamma_alpha1 [N m]", lambda r, c: r.torques[:, 1]),
            ("sqrt(x_c^2 + y_c^2) [m]", lambda r, c: np.hypot(r.states[:, 10], r.states[:, 11])),
        ]
        if what == "size":
            panels = [panels[i] for i in (0, 1, 2, 4, 6)]
        if what == "disk radius":
            panels = [panels[i] for i in (0, 1, 2, 3, 5, 6)]
        num = first
        for ylabel, fn in panels:
            _save(plt, out / f"fig5.{num}.png", series[0].t,
                  [(label(c), fn(r, c)) for c, r in series.items()], ylabel,
                  f"Figure 5.{num}: {what} varied ({model})")
            num += 1
        if what == "disk radius":
            _save(plt, out / f"fig5.{num}.png", None,
                  [(label(c), (r.states[:, 10], r.states[:, 11])) for c, r in series.items()],
                  "y_c [m]", f"Figure 5.{num}: {what} varied ({model})", xy=True)
    (out / "ch5.json").write_text(json.dumps(numbers, indent=2) + "\n")
    return numbers


def reproduce_ch4(out: Path, model: str = "thesis", t_end: float = 10.0,
                  angle_step: float = DEFAULT_ANGLE_STEP, target=(10.0, 10.0),
                  final_velocity=(0.0, 1.6), final_acceleration=(0.0, 0.0)) -> dict:
    """Section 4.5: the open-loop Gramian law (4.10)-(4.17) from the section 4.5 start to P2
    in t_f = ``t_end``, figures 4.1-4.20 and ch4.json (with the closed-loop variant's errors).

    The dissertation does not state P2, t_f or the final velocity in its text; the ones used
    are written to ch4.json.
    """
    out.mkdir(parents=True, exist_ok=True)
    plant = DiskRodRotors(model=model)
    runs = {cl: simulate_point_to_point(plant, target, final_velocity, final_acceleration,
                                        t_end, closed_loop=cl, dt_out=_DT_OUT,
                                        angle_step=angle_step) for cl in (False, True)}
    run = runs[False]
    if not run.ok:
        raise FloatingPointError("the chapter 4 closed loop hit a singular state")
    s, t = run.states, run.t
    a = plant.params.a
    g = TrackingGains().as_array()
    g[2:] = 0.0
    u = auxiliary_inputs(t, s, lambda ti, o: polynomial_reference(min(ti, t_end), run.plan, o),
                         a, g)
    q = np.array([contact_q(y, a) for y in s])  # (K, 3, 2)
    plt = _plt()
    figs = [
        ("4.1", s[:, 0] - math.pi / 2, "theta - pi/2 [rad]"),
        ("4.2", s[:, 5], "dtheta/dt [rad/s]"), ("4.3", s[:, 1], "phi [rad]"),
        ("4.4", s[:, 6], "dphi/dt [rad/s]"), ("4.5", s[:, 7], "dpsi1/dt [rad/s]"),
        ("4.6", s[:, 8] / 1000, "dalpha1/dt [1000 rad/s]"),
        ("4.7", s[:, 9] / 1000, "dalpha2/dt [1000 rad/s]"),
        ("4.8", u[:, 0], "u1 [rad/s^2]"), ("4.9", u[:, 1], "u2 [rad/s^2]"),
        ("4.10", u[:, 2], "u3 [rad/s^2]"), ("4.11", run.torques[:, 0], "Gamma_psi1 [N m]"),
        ("4.12", run.torques[:, 1], "Gamma_alpha1 [N m]"),
        ("4.13", run.torques[:, 2], "Gamma_alpha2 [N m]"),
        ("4.15", q[:, 0, 0], "x_c [m]"), ("4.16", q[:, 0, 1], "y_c [m]"),
        ("4.17", q[:, 1, 0], "dx_c/dt [m/s]"), ("4.18", q[:, 2, 0], "d2x_c/dt2 [m/s^2]"),
        ("4.19", q[:, 1, 1], "dy_c/dt [m/s]"), ("4.20", q[:, 2, 1], "d2y_c/dt2 [m/s^2]"),
    ]
    for num, values, label in figs:
        _save(plt, out / f"fig{num}.png", t, [("", values)], label, f"Figure {num} ({model})")
    _save(plt, out / "fig4.14.png", t, [("contact point", (q[:, 0, 0], q[:, 0, 1]))],
          "y_c [m]", f"Figure 4.14 ({model})", xy=True)
    numbers = {"model": model, "angle_step_rad": angle_step,
               "P1_m": q[0, 0].tolist(), "initial_velocity_m_s": q[0, 1].tolist(),
               "P2_m": list(target), "t_f_s": t_end, "final_velocity_m_s": list(final_velocity),
               "final_acceleration_m_s2": list(final_acceleration)}
    for cl, r in runs.items():
        qf = contact_q(r.states[-1], a)
        key = "closed_loop" if cl else "open_loop"
        numbers[key] = {
            "completed": r.ok,
            "final_position_error_m": float(np.hypot(*(qf[0] - target))),
            "final_velocity_error_m_s": float(np.hypot(*(qf[1] - final_velocity))),
            "final_acceleration_error_m_s2": float(np.hypot(*(qf[2] - final_acceleration))),
            "final_lean_rad": float(r.states[-1, 0] - math.pi / 2),
        }
    (out / "ch4.json").write_text(json.dumps(numbers, indent=2) + "\n")
    return numbers


def reproduce_ch6(out: Path, model: str = "exact", t_end: float = 10.0,
                  angle_step: float = DEFAULT_ANGLE_STEP) -> dict:
    """Section 6.7: a feasible command strategy (F(c) = 0) for the crane with t_f = ``t_end``
    (the dissertation does not state t_f), figures 6.2-6.11 and ch6.json.

    The crane is always the exact model: the printed h2 is a misprint.  ``model`` and
    ``angle_step`` are accepted for a uniform command line and recorded.
    """
    from baselines.crane import FeasibleCraneController, penalty_and_gradient
    from nonholo_envs.inverse_dynamics import crane_torques_from_v
    from nonholo_envs.plants import Crane

    out.mkdir(parents=True, exist_ok=True)
    ctrl = FeasibleCraneController(t_f=t_end)
    z0 = ctrl._eta0(None)
    # compile (or load from cache) before timing the solve
    penalty_and_gradient(np.zeros(2 * ctrl.n_nodes), z0, ctrl.t_f, ctrl.n_nodes, 2,
                         ctrl._consts(ctrl.task), 0.0, ctrl.task.x_f, ctrl._eps(ctrl.task),
                         np.ones(5), 1e-7)
    sol = ctrl.solve()
    t, eta = ctrl.trajectory()
    crane = Crane()
    q = eta[:, [0, 2, 4]]
    qd = eta[:, [1, 3, 5]]
    u = crane_torques_from_v(crane, q, qd, eta[:, 6:8])
    task = ctrl.task
    plt = _plt()
    figs = [("6.2", eta[:, 0], "x [m]"), ("6.3", eta[:, 1], "dx/dt [m/s]"),
            ("6.4", eta[:, 2], "theta [rad]"), ("6.5", eta[:, 3], "dtheta/dt [rad/s]"),
            ("6.6", np.degrees(eta[:, 4]), "alpha [deg]"),
            ("6.7", np.degrees(eta[:, 5]), "dalpha/dt [deg/s]"),
            ("6.8", eta[:, 6], "v1 [m/s^2]"), ("6.9", eta[:, 7], "v2 [rad/s^2]"),
            ("6.10", u[:, 0], "u1 [N m]"), ("6.11", u[:, 1], "u2 [N m]")]
    limits = {"6.4": (task.theta_min, task.theta_max),
              "6.6": (-math.degrees(task.gamma1), math.degrees(task.gamma1)),
              "6.7": (-math.degrees(task.gamma2), math.degrees(task.gamma2))}
    for num, values, label in figs:
        _save(plt, out / f"fig{num}.png", t, [("", values)], label, f"Figure {num} (exact)",
              bounds=limits.get(num, ()), bound_label="bound of (6.24)")
    final = eta[-1]
    numbers = {
        "model": "exact", "t_f_s": t_end, "N": ctrl.n_nodes, "beta": list(ctrl.beta),
        "F_c": sol.F_printed, "F_c_tightened": sol.F_tight, "iterations": sol.iterations,
        "evaluations": sol.evaluations, "solve_wall_time_s": sol.wall_time_s,
        "final_state": dict(zip(("x", "x_dot", "theta", "theta_dot", "alpha", "alpha_dot",
                                 "v1", "v2"), final.tolist())),
        "terminal_set_6_29": bool(task.in_terminal_set(final[[0, 2, 4, 1, 3, 5]])),
        "path_constraints_6_30": bool(all(task.path_violation(e[[0, 2, 4, 1, 3, 5]]) == 0
                                          for e in eta)),
        "max_abs_alpha_deg": float(np.degrees(np.abs(eta[:, 4]).max())),
        "alpha_limit_deg": math.degrees(task.gamma1),
        "max_abs_alpha_dot_deg_s": float(np.degrees(np.abs(eta[:, 5]).max())),
        "alpha_dot_limit_deg_s": math.degrees(task.gamma2),
        "theta_range_rad": [float(eta[:, 2].min()), float(eta[:, 2].max())],
        "torque_range_Nm": {"u1": [float(u[:, 0].min()), float(u[:, 0].max())],
                            "u2": [float(u[:, 1].min()), float(u[:, 1].max())]},
        "c": sol.c.tolist(),
    }
    (out / "ch6.json").write_text(json.dumps(numbers, indent=2) + "\n")
    return numbers


CHAPTERS = {"ch3": reproduce_ch3, "ch4": reproduce_ch4, "ch5": reproduce_ch5,
            "ch6": reproduce_ch6}
