"""Chapter 4's plan of the contact point's path: the Gramian law (4.10)-(4.17).

The point-to-point problem of chapter 4 steers the contact point r_c from Q1 of (4.8)
(position, velocity, acceleration at t = 0) to Q2 of (4.9) at t = t_f with the jerk
nu^c(t) = gamma(t) c of (4.16)-(4.17).  Since nu^c is quadratic in t, the planned x_c(t),
y_c(t) are quintics: :func:`gramian_plan` returns their coefficients and
:func:`polynomial_reference` evaluates such a path (position, velocity, acceleration, jerk)
in compiled code.  The controllers of ``baselines.point_to_point`` and
``baselines.lean_tracking`` plan with these functions, and so does
``DiskPointToPoint(guide="gramian")``, which observes and rewards tracking the plan.
"""

# ruff: noqa: N803, N806
from __future__ import annotations

import math

import numpy as np
from numba import njit


def gramian_inverse(t_f: float) -> np.ndarray:
    """(C')^{-1} of (4.15) as printed."""
    T = t_f
    return 3.0 / T**5 * np.array([
        [240.0, -120.0 * T, 20.0 * T**2],
        [-120.0 * T, 64.0 * T**2, -12.0 * T**3],
        [20.0 * T**2, -12.0 * T**3, 3.0 * T**4],
    ])


def gramian_plan(q1: np.ndarray, q2: np.ndarray, t_f: float) -> np.ndarray:
    """Polynomial coefficients (6, 2) of the path steered by nu^c of (4.10), (4.16)-(4.17).

    Parameters
    ----------
    q1, q2 : array_like, shape (3, 2)
        (position, velocity, acceleration) x (x, y) at 0 and t_f (the Q1 of (4.8) and Q2 of
        (4.9)).
    t_f : float
        The horizon (s), > 0.

    Returns
    -------
    ndarray, shape (6, 2)
        Row k multiplies t^k (:func:`polynomial_reference`'s ``coeffs``).
    """
    q1 = np.asarray(q1, dtype=np.float64)
    q2 = np.asarray(q2, dtype=np.float64)
    if q1.shape != (3, 2) or q2.shape != (3, 2):
        raise ValueError("q1 and q2 must be (3, 2): position, velocity, acceleration x (x, y)")
    if not (math.isfinite(t_f) and t_f > 0):
        raise ValueError(f"t_f must be finite and > 0, got {t_f!r}")
    T = t_f
    alpha = np.array([[1.0, T, T**2 / 2], [0.0, 1.0, T], [0.0, 0.0, 1.0]])  # (4.13)
    c = gramian_inverse(T) @ (q2 - alpha @ q1)  # (4.16)-(4.17): nu = gamma(t) c
    # nu(t) = c0 (T - t)^2 / 2 + c1 (T - t) + c2 = A0 + A1 t + A2 t^2
    A0 = c[0] * T**2 / 2 + c[1] * T + c[2]
    A1 = -c[0] * T - c[1]
    A2 = c[0] / 2
    return np.array([q1[0], q1[1], q1[2] / 2, A0 / 6, A1 / 24, A2 / 60])


def contact_q(y: np.ndarray, a: float) -> np.ndarray:
    """(position, velocity, acceleration) (3, 2) of the contact point of the augmented disk
    state ``y`` (13), with its u3 for psi1'': (2.73) and its derivative (a: the disk's
    radius)."""
    sp, cp = math.sin(y[1]), math.cos(y[1])
    return np.array([
        y[10:12],
        [a * y[7] * sp, -a * y[7] * cp],
        [a * (y[12] * sp + y[7] * y[6] * cp), a * (-y[12] * cp + y[7] * y[6] * sp)],
    ])


@njit(cache=True, inline="always")
def polynomial_reference(t, coeffs, out):
    """Reference from polynomial coefficients: coeffs[k, j] multiplies t^k in coordinate j;
    ``out`` (4, 2) = position, velocity, acceleration and jerk at ``t``."""
    for j in range(2):
        for d in range(4):
            acc = 0.0
            for kk in range(d, coeffs.shape[0]):
                f = 1.0
                for m in range(d):
                    f *= kk - m
                acc += f * coeffs[kk, j] * t ** (kk - d)
            out[d, j] = acc
