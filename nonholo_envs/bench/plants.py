"""Cost of one right-hand-side evaluation and one RK4 substep: compiled (numba) vs plain numpy.

Run with ``python -m nonholo_envs.bench.plants`` (or ``make bench``).  The plain-numpy peer
evaluates the same derived expressions (``sympy.lambdify`` of the Kane derivation, numpy
backend) and solves with ``numpy.linalg.solve``; both run in this process on the same states.
"""

from __future__ import annotations

import time

import numpy as np
import sympy as sp
from numba import njit

from nonholo_envs.derivation import crane as crane_derivation
from nonholo_envs.derivation import disk as disk_derivation
from nonholo_envs.plants import Crane, DiskRodRotors
from nonholo_envs.plants import _kernels as kernels
from nonholo_envs.sim import crane_rk4, disk_rk4


def _best(fn, repeat: int = 5) -> float:
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


@njit(cache=True)
def _disk_rhs_loop(y, tau, p, n):
    M = np.empty((5, 5))
    h = np.empty(5)
    qdd = np.empty(5)
    dy = np.empty(12)
    acc = 0.0
    for i in range(n):
        y[7] = 4.0 + 1e-9 * i  # defeat hoisting
        kernels.disk_rhs(y, tau, p, 0, dy, M, h, qdd)
        acc += dy[5]
    return acc


@njit(cache=True)
def _crane_rhs_loop(y, u, p, n):
    qdd = np.empty(3)
    dy = np.empty(6)
    ws = kernels.crane_reduced_workspace()
    acc = 0.0
    for i in range(n):
        y[3] = 0.5 + 1e-9 * i
        kernels.crane_rhs(y, u, p, 0, dy, qdd, ws)
        acc += dy[3]
    return acc


def _numpy_disk():
    eq = disk_derivation.derive_kane()
    s = eq.syms
    fM = sp.lambdify([s.q, s.params], eq.mass_matrix, "numpy", cse=True)
    fh = sp.lambdify([s.q, s.qd, s.params], eq.bias, "numpy", cse=True)

    def rhs(y, tau, p):
        q, qd = y[:5], y[5:10]
        M = np.asarray(fM(q, p), dtype=float)
        rhs_vec = -np.ravel(fh(q, qd, p)).astype(float)
        rhs_vec[2:] += tau
        qdd = np.linalg.solve(M, rhs_vec)
        a = p[0]
        return np.concatenate([qd, qdd, [a * qd[2] * np.sin(q[1]), -a * qd[2] * np.cos(q[1])]])

    return rhs


def _numpy_crane():
    eq = crane_derivation.derive_kane()
    s = eq.syms
    fM = sp.lambdify([s.q, s.params], eq.mass_matrix, "numpy", cse=True)
    fh = sp.lambdify([s.q, s.qd, s.params], eq.bias, "numpy", cse=True)
    fB = sp.lambdify([s.q, s.params], eq.input_matrix, "numpy", cse=True)

    def rhs(y, u, p):
        q, qd = y[:3], y[3:]
        M = np.asarray(fM(q, p), dtype=float)
        b = np.asarray(fB(q, p), dtype=float) @ u - np.ravel(fh(q, qd, p)).astype(float)
        return np.concatenate([qd, np.linalg.solve(M, b)])

    return rhs


def _rk4_numpy(rhs, y, u, p, h, n):
    for _ in range(n):
        k1 = rhs(y, u, p)
        k2 = rhs(y + 0.5 * h * k1, u, p)
        k3 = rhs(y + 0.5 * h * k2, u, p)
        k4 = rhs(y + h * k3, u, p)
        y = y + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    return y


def main() -> None:
    disk, crane = DiskRodRotors(), Crane()
    y_disk = DiskRodRotors.state([1.5, 0.3, 0.0, 0.2, -0.4], [0.1, 0.2, 4.0, 50.0, -30.0])
    tau = np.array([0.1, 0.01, -0.01])
    y_crane = np.array([0.0, 1.45, 0.05, 0.5, 0.1, 0.0])
    u = np.array([2500.0, -2500.0])
    rows = []
    for name, y, inp, p, loop, rk4, np_rhs in (
        ("disk-rod-rotors", y_disk, tau, disk.kernel_params, _disk_rhs_loop, disk_rk4,
         _numpy_disk()),
        ("crane", y_crane, u, crane.kernel_params, _crane_rhs_loop, crane_rk4, _numpy_crane()),
    ):
        n_c, n_np = 200_000, 2_000
        loop(y.copy(), inp, p, 10)  # compile / load cache
        rk4(y, inp, p, 0, 1e-5, 10)
        t_rhs_c = _best(lambda: loop(y.copy(), inp, p, n_c)) / n_c  # noqa: B023
        t_rk4_c = _best(lambda: rk4(y, inp, p, 0, 1e-5, n_c // 4)) / (n_c // 4)  # noqa: B023
        t_rhs_np = _best(lambda: [np_rhs(y, inp, p) for _ in range(n_np)], 3) / n_np  # noqa: B023
        t_rk4_np = _best(lambda: _rk4_numpy(np_rhs, y, inp, p, 1e-5, n_np // 4), 3) / (n_np // 4)  # noqa: B023
        rows.append((name, t_rhs_c, t_rhs_np, t_rk4_c, t_rk4_np))
    print(f"{'plant':<16} {'RHS numba':>11} {'RHS numpy':>11} {'ratio':>7}   "
          f"{'RK4 numba':>11} {'RK4 numpy':>11} {'ratio':>7}")
    for name, a, b, c, d in rows:
        print(f"{name:<16} {a * 1e6:>9.3f}us {b * 1e6:>9.2f}us {b / a:>6.0f}x   "
              f"{c * 1e6:>9.3f}us {d * 1e6:>9.2f}us {d / c:>6.0f}x")
    print("target: >= 50x faster than plain numpy per call")


if __name__ == "__main__":
    main()
