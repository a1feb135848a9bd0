"""The crane task, CraneTransport-v0 (chapter 6), written once.

Observation, reward, success and termination are compiled functions of the state after a
control interval and the task's parameters (:class:`CraneArgs`), called by the single env on
its state and by the batched env on each env of the batch (:func:`outcome_batch`).  The path
constraints (6.24) and the terminal set (6.29) are :func:`path_violation` and
:func:`in_terminal_set`, which :class:`~nonholo_envs.envs.CraneTask` uses too.

Augmented crane state ``y`` (8): q = (x, theta, alpha), qd, and v = (v1, v2) of (6.23).
"""

# ruff: noqa: N803, N806
from __future__ import annotations

import math
from typing import NamedTuple

from numba import njit, prange

from nonholo_envs.codes import FAILED, SINGULAR_LAYER, SUBSTEP_LIMIT
from nonholo_envs.tasks.disk import bounded

#: termination codes of the crane task (index into :data:`TERMINATIONS`; 0: none)
NONE, SINGULAR, INTEGRATION_FAILURE, STEP_LIMIT, OUT_OF_RANGE = range(5)
TERMINATIONS = (None, "singular", "integration_failure", "substep_limit", "out_of_range")
#: ``info`` reward terms, in the order of the terms array
TERMS = ("cost", "reward_closeness", "reward_terminal")


class CraneArgs(NamedTuple):
    """CraneTransport's parameters, as the compiled task functions take them (the
    :class:`~nonholo_envs.envs.CraneTask` fields, the horizon and the action mode; the
    episode's goal x_f is an argument of its own, drawn per episode with ``x_f_range``)."""

    x_scale: float  # m: the observation's scale of x - x_f (the CraneTask's x_f)
    theta_min: float  # rad
    theta_max: float
    gamma1: float
    gamma2: float
    eps1: float
    eps2: float
    eps4: float
    t_f: float  # s
    dt: float  # s
    delta_mode: bool  # v is the filter's state (6.23), else the held action
    v_scale1: float  # the action scale of (v1, v2), m/s^2 and rad/s^2
    v_scale2: float


@njit(cache=True)
def path_violation(th, al, dal, theta_min, theta_max, gamma1, gamma2):
    """Size of the violation of (6.24) (0 inside A_p of (6.28))."""
    return (max(theta_min - th, 0.0) + max(th - theta_max, 0.0)
            + max(abs(al) - gamma1, 0.0) + max(abs(dal) - gamma2, 0.0))


@njit(cache=True)
def in_terminal_set(dx, xd, thd, eps1, eps2, eps4):
    """(x - x_f, x', theta') in A_f of (6.29)."""
    return abs(dx) <= eps1 and abs(xd) <= eps2 and abs(thd) <= eps4


@njit(cache=True)
def observe(y, v_held, t, x_f, task, obs):
    """The observation (the table of :class:`~nonholo_envs.envs.CraneTransportEnv`) with the
    episode's goal ``x_f`` (``task``: as in :func:`outcome`)."""
    task = CraneArgs(*task)
    v1, v2 = (y[6], y[7]) if task.delta_mode else (v_held[0], v_held[1])
    obs[0] = bounded((y[0] - x_f) / task.x_scale)
    obs[1] = bounded(y[3] / 2.0)
    obs[2] = bounded(y[1])
    obs[3] = bounded(y[4])
    obs[4] = bounded(y[2] / task.gamma1)
    obs[5] = bounded(y[5] / task.gamma2)
    obs[6] = bounded(v1 / task.v_scale1)
    obs[7] = bounded(v2 / task.v_scale2)
    obs[8] = bounded((task.t_f - t) / task.t_f)


@njit(cache=True)
def outcome(y, status, t, v_held, x_f, theta_range, violations, task, obs, terms):
    """The task after a control interval towards the episode's goal ``x_f``: writes the
    observation and the reward terms (:data:`TERMS`); returns (reward, termination code,
    truncated, in A_f, success, violations so far).

    Reward ``dt/t_f max(0, 1 - |x - x_f| / x_f)`` (x 0.1 while (6.24) is violated), at t_f
    plus ``10 [in A_f] + 5 exp(-(|x - x_f| / 0.5)^2)``; terminated out of the plant's theta
    range; success at t_f: in A_f with no violating step.  ``task``: the :class:`CraneArgs`
    or the plain tuple of their fields (what the single env passes: numba's dispatcher types
    a plain tuple in C, a NamedTuple in Python)."""
    task = CraneArgs(*task)
    code = NONE
    if status == SINGULAR_LAYER:
        code = SINGULAR
    elif status == FAILED:
        code = INTEGRATION_FAILURE
    elif status == SUBSTEP_LIMIT:
        code = STEP_LIMIT
    elif not (theta_range[0] <= y[1] <= theta_range[1]):
        code = OUT_OF_RANGE
    cost = path_violation(y[1], y[2], y[5], task.theta_min, task.theta_max, task.gamma1,
                          task.gamma2)
    violations += cost > 0
    truncated = code == NONE and t >= task.t_f - 1e-9
    closeness = max(0.0, 1.0 - abs(y[0] - x_f) / x_f)
    reward = task.dt / task.t_f * closeness * (0.1 if cost > 0 else 1.0)
    in_af = in_terminal_set(y[0] - x_f, y[3], y[4], task.eps1, task.eps2, task.eps4)
    bonus = 0.0
    if truncated:
        bonus = 10.0 * in_af + 5.0 * math.exp(-((abs(y[0] - x_f) / 0.5) ** 2))
        reward += bonus
    terms[0] = cost
    terms[1] = closeness
    terms[2] = bonus
    observe(y, v_held, t, x_f, task, obs)
    return reward, code, truncated, in_af, truncated and in_af and violations == 0, violations


@njit(cache=True, parallel=True)
def outcome_batch(Y, STATUS, T, V_HELD, X_F, THETA_RANGE, VIOLATIONS, task, active, OBS,
                  TERMS, REWARD, CODE, TRUNCATED, IN_AF, SUCCESS):
    """:func:`outcome` of every active env of a batch (rows of the arrays; ``VIOLATIONS`` is
    updated)."""
    for i in prange(Y.shape[0]):
        if active[i]:
            (REWARD[i], CODE[i], TRUNCATED[i], IN_AF[i], SUCCESS[i],
             VIOLATIONS[i]) = outcome(Y[i], STATUS[i], T[i], V_HELD[i], X_F[i],
                                      THETA_RANGE[i], VIOLATIONS[i], task, OBS[i], TERMS[i])


@njit(cache=True)
def observe_batch(Y, V_HELD, T, X_F, task, rows, OBS):
    """:func:`observe` of the batch rows ``rows`` (the envs an autoreset restarts: a serial
    loop, since a parallel region outside the step's thread choice waits for descheduled
    threads when other processes hold the cores)."""
    for j in range(rows.shape[0]):
        i = rows[j]
        observe(Y[i], V_HELD[i], T[i], X_F[i], task, OBS[i])
