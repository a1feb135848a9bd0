"""Solve time of chapter 6's feasible command search, and the cost of one penalty + gradient
evaluation: compiled parallel rollouts vs the same RK4 rollout in plain numpy (the peer).

Run with ``python -m nonholo_envs.bench.crane_solve`` (or ``make bench``).
"""

from __future__ import annotations

import math
import statistics
import time

import numpy as np

from baselines.crane import FeasibleCraneController, penalty_and_gradient


def _numpy_penalty(ctrl: FeasibleCraneController, c: np.ndarray, z0: np.ndarray) -> float:
    """(6.34) by a plain-numpy RK4 rollout of (6.21)-(6.23) with the same steps."""
    p, task, w = ctrl.params, ctrl.task, ctrl.weights
    n, T = ctrl.n_nodes, ctrl.t_f
    n_steps = (n - 1) * ctrl.steps_per_interval
    h, dnode = T / n_steps, T / (n - 1)

    def delta(t):
        j = min(int(t / dnode), n - 2)
        b = (t - j * dnode) / dnode
        return np.array([(1 - b) * c[j] + b * c[j + 1], (1 - b) * c[n + j] + b * c[n + j + 1]])

    def G(z, lam):
        return (max(z - lam, 0.0) + min(z + lam, 0.0)) ** 2

    def f(z, d):
        th, thd, al, ald, v1, v2 = z[2:8]
        dal = (-math.cos(al) / p.L * v1 + p.l01 / p.L * math.sin(th / 2) * math.sin(al) * v2
               + (0.5 * p.l01 * thd**2 * math.cos(th / 2) - p.g) * math.sin(al) / p.L)
        g12 = (max(th - task.theta_max, 0.0) + min(th - task.theta_min, 0.0)) ** 2
        return np.array([z[1], v1, thd, v2, ald, dal, (d[0] - v1) / ctrl.beta[0],
                         (d[1] - v2) / ctrl.beta[1], g12, G(al, task.gamma1) + G(ald, task.gamma2)])

    z = np.concatenate([z0, [0.0, 0.0]])
    for i in range(n_steps):
        t = i * h
        k1 = f(z, delta(t))
        k2 = f(z + 0.5 * h * k1, delta(t + 0.5 * h))
        k3 = f(z + 0.5 * h * k2, delta(t + 0.5 * h))
        k4 = f(z + h * k3, delta(t + h))
        z = z + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return (w.P1 * G(z[0] - task.x_f, task.eps1) + w.P2 * G(z[1], task.eps2)
            + w.P4 * G(z[3], task.eps4) + w.P9 * z[8] + w.P10 * z[9])


def main() -> None:
    ctrl = FeasibleCraneController()
    z0 = ctrl._eta0(None)
    c = ctrl.initial_guess(z0)
    w = ctrl.weights
    P = np.array([w.P1, w.P2, w.P4, w.P9, w.P10])
    args = (z0, ctrl.t_f, ctrl.n_nodes, ctrl.steps_per_interval, ctrl._consts(ctrl.task), 0.0,
            ctrl.task.x_f, ctrl._eps(ctrl.task), P, 1e-7)
    penalty_and_gradient(c, *args)  # compile / load cache
    reps = 20
    t0 = time.perf_counter()
    for _ in range(reps):
        penalty_and_gradient(c, *args)
    t_comp = (time.perf_counter() - t0) / reps
    t0 = time.perf_counter()
    base = _numpy_penalty(ctrl, c, z0)
    for k in range(len(c)):  # forward-difference gradient, 2N + 1 rollouts in all
        ck = c.copy()
        ck[k] += 1e-7
        _numpy_penalty(ctrl, ck, z0)
    t_np = time.perf_counter() - t0
    solves = []
    for _ in range(3):
        sol = FeasibleCraneController().solve()
        solves.append(sol.wall_time_s)
    print(f"penalty + gradient (2N+1 = {len(c) + 1} rollouts): compiled {t_comp * 1e3:.2f} ms, "
          f"numpy {t_np * 1e3:.0f} ms, ratio {t_np / t_comp:.0f}x  (F(c0) = {base:.3g})")
    print(f"feasible solve, section 6.7 with t_f = 10 s: median {statistics.median(solves):.2f} s "
          f"over 3 runs ({sol.iterations} iterations, {sol.evaluations} evaluations, "
          f"F(c) = {sol.F_printed}); same evaluations in numpy would take "
          f"~{sol.evaluations * t_np:.0f} s; target <= 2 s")


if __name__ == "__main__":
    main()
