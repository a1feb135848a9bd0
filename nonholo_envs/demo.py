"""Scripted demonstration runs of both plants (used by ``nonholo demo``).

Until the environments and controllers land, these are open-loop or simple-feedback runs that
show the plants behave: the disk rolling with its rotors spinning (exact against printed
model), and the crane carried 20 m by a gravity-compensating PD law on (x, theta).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from nonholo_envs.plants import SECTION_6_7_THETA, Crane, DiskRodRotors, section_6_7_state
from nonholo_envs.sim import rollout


@dataclass(frozen=True)
class Trajectory:
    """Sampled states of one run: ``t`` (K+1,), ``states`` (K+1, n), ``energy`` (K+1,)."""

    t: np.ndarray
    states: np.ndarray
    energy: np.ndarray


def disk_scripted_torque(t: float, state: np.ndarray) -> np.ndarray:
    """Smooth scripted torques (Gamma_psi1, Gamma_alpha1, Gamma_alpha2) in N m."""
    return np.array([0.3 * np.sin(0.7 * t), 0.02 * np.sin(1.3 * t), 0.02 * np.cos(0.9 * t)])


def disk_demo(model: str = "exact", seconds: float = 10.0, dt: float = 0.01,
              rotor_rates: tuple[float, float] = (1000.0, 1000.0)) -> Trajectory:
    """The disk rolling at 1.6 m/s (section 3.3 speed) under :func:`disk_scripted_torque`."""
    disk = DiskRodRotors(model=model)
    y0 = DiskRodRotors.state([np.pi / 2 - 0.05, 0.3, 0.0, 0.0, 0.0],
                             [0.0, 0.1, 4.0, *rotor_rates])
    n = int(round(seconds / dt))
    states, _ = rollout(disk, y0, disk_scripted_torque, dt, n_steps=n)
    return Trajectory(np.arange(n + 1) * dt, states, disk.energy(states[:, :5], states[:, 5:10]))


def crane_transport_feedback(crane: Crane, x_f: float = 20.0, t_f: float = 10.0,
                             theta_ref: float = SECTION_6_7_THETA):
    """Gravity-compensating PD wheel torques carrying the crane from x = 0 to ``x_f``.

    The desired generalized forces on (x, theta) are mapped to wheel torques through the input
    matrix E of (6.15).  This is a demonstration law, not the dissertation's controller.
    """
    p = crane.params

    def torques(t: float, y: np.ndarray) -> np.ndarray:
        s = min(t / t_f, 1.0)
        x_ref = x_f * (3 * s**2 - 2 * s**3)
        v_ref = x_f * (6 * s - 6 * s**2) / t_f
        q_x = -2000.0 * (y[0] - x_ref) - 3000.0 * (y[3] - v_ref)
        dV = -p.g * p.l01 * (p.m + p.M + p.m0) * np.sin(y[1] / 2)  # dV/dtheta, (6.14)
        q_theta = dV - 24000.0 * (y[1] - theta_ref) - 10000.0 * y[4]
        s_sum = p.a * q_x
        s_diff = p.a * q_theta / (p.l01 * np.cos(y[1] / 2))
        return np.array([0.5 * (s_sum - s_diff), 0.5 * (s_sum + s_diff)])

    return torques


def crane_demo(model: str = "exact", seconds: float = 10.0, dt: float = 0.01) -> Trajectory:
    """The crane from the section 6.7 initial state carried 20 m in 10 s."""
    crane = Crane(model=model)
    y0 = section_6_7_state()
    n = int(round(seconds / dt))
    states, _ = rollout(crane, y0, crane_transport_feedback(crane), dt, n_steps=n)
    return Trajectory(np.arange(n + 1) * dt, states, crane.energy(states[:, :3], states[:, 3:]))


def write_demo_figure(path, seconds: float = 10.0) -> dict[str, float]:
    """Run both demos (exact and printed models) and save a 2x3 PNG figure to ``path``: the
    disk's path, lean and energy, the crane's position, swing and joint angle with the bounds
    of (6.24), one quantity per axis.

    Returns headline numbers of the runs.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from nonholo_envs.envs.crane import CraneTask

    de, dp = disk_demo("exact", seconds), disk_demo("thesis", seconds)
    ce = crane_demo("exact", seconds)
    task = CraneTask()
    exact, printed = {"color": "C0", "label": "exact (this package)"}, {
        "color": "C1", "ls": "--", "label": "printed (Appendix A)"}
    fig, ax = plt.subplots(2, 3, figsize=(14, 7.5))
    ax[0, 0].plot(de.states[:, 10], de.states[:, 11], **exact)
    ax[0, 0].plot(dp.states[:, 10], dp.states[:, 11], **printed)
    ax[0, 0].set(title="disk: contact point path", xlabel="x_c [m]", ylabel="y_c [m]")
    ax[0, 0].axis("equal")
    ax[0, 1].plot(de.t, np.degrees(de.states[:, 0] - np.pi / 2), **exact)
    ax[0, 1].plot(dp.t, np.degrees(dp.states[:, 0] - np.pi / 2), **printed)
    ax[0, 1].set(title="disk: lean", xlabel="t [s]", ylabel="theta - pi/2 [deg]")
    ax[0, 2].plot(de.t, de.energy - de.energy[0], **exact)
    ax[0, 2].plot(dp.t, dp.energy - dp.energy[0], **printed)
    ax[0, 2].set(title="disk: energy (changes by the input work only)", xlabel="t [s]",
                 ylabel="E(t) - E(0) [J]")
    ax[0, 0].legend(loc="best", fontsize="small")
    crane = {"color": "C2", "label": "demo PD law (not the planner)"}
    ax[1, 0].plot(ce.t, ce.states[:, 0], **crane)
    ax[1, 0].axhline(task.x_f, color="k", ls=":", lw=1, label="goal x_f")
    ax[1, 0].set(title="crane: position", xlabel="t [s]", ylabel="x [m]")
    ax[1, 0].legend(loc="lower right", fontsize="small")
    ax[1, 1].plot(ce.t, np.degrees(ce.states[:, 2]), **crane)
    ax[1, 1].set(title="crane: load swing", xlabel="t [s]", ylabel="alpha [deg]")
    ax[1, 2].plot(ce.t, np.degrees(ce.states[:, 1]), **crane)
    ax[1, 2].set(title="crane: joint angle", xlabel="t [s]", ylabel="theta [deg]")
    for axis, (low, high) in ((ax[1, 1], (-task.gamma1, task.gamma1)),
                              (ax[1, 2], (task.theta_min, task.theta_max))):
        for bound in (low, high):
            axis.axhline(np.degrees(bound), color="r", ls=":", lw=1)
        axis.plot([], [], color="r", ls=":", lw=1, label="bound of (6.24)")
        axis.legend(loc="best", fontsize="small")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    gap = np.hypot(*(de.states[-1, 10:12] - dp.states[-1, 10:12]))
    return {
        "disk_final_contact_gap_exact_vs_printed_m": float(gap),
        "disk_max_lean_deg": float(np.degrees(np.max(np.abs(de.states[:, 0] - np.pi / 2)))),
        "crane_final_x_m": float(ce.states[-1, 0]),
        "crane_max_swing_deg": float(np.degrees(np.max(np.abs(ce.states[:, 2])))),
    }
