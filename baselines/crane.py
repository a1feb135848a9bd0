"""Chapter 6's feasible command strategy for the crane, (6.23)-(6.34).

The motion under (6.20) is the double integrator (6.21) with the load's swing (6.22) and the
command filter (6.23), so a rollout needs only H1, H2, G of (6.16) (exactly the printed ones:
the h2 misprint does not enter them).  :func:`solve_feasible` minimises the penalty functional
(6.34) over the 2N node values c of the piecewise-linear commands (6.25)-(6.27):

* rollouts are compiled (numba, fixed-step RK4 aligned with the nodes) and the 2N + 1
  rollouts of a forward-difference gradient run in one call;
* F(c) = 0 sits on the tolerance boundary, where plain minimisation creeps towards 0 without
  reaching it, so L-BFGS-B minimises F against *tightened* tolerances and stops as soon as F
  with the printed tolerances is exactly 0.
"""

# ruff: noqa: N803, N806
from __future__ import annotations

import copy
import dataclasses
import math
import time
import warnings
from dataclasses import dataclass, field

import numpy as np
from numba import njit, prange

from baselines._env_access import env_attribute_getter, one_blas_thread, predict_batch
from nonholo_envs.codes import OK
from nonholo_envs.envs.crane import CraneTask
from nonholo_envs.plants import SECTION_6_7_THETA, CraneParams
from nonholo_envs.sim import rk4_substeps
from nonholo_envs.tasks.spec import ObservationLayout, TaskSpec, crane_observation


@dataclass(frozen=True)
class PenaltyWeights:
    """P1, P2, P4, P9, P10 of (6.34), section 6.7 values."""

    P1: float = 10.0
    P2: float = 100.0
    P4: float = 10.0
    P9: float = 5e3
    P10: float = 5e2


@dataclass(frozen=True)
class PlanTrackingWeights:
    """Acceptable deviations from the plan for its time-varying LQR (Bryson's rule: weight =
    1 / deviation^2), each a fraction of the tolerance it protects: x, x' of eps1, eps2 of
    (6.29), theta, theta' in rad and rad/s, alpha, alpha' of gamma1, gamma2 of (6.24), the
    command change of the action scale.

    theta and theta' are held tightly (1e-3 rad, 5e-4 rad/s; 1% of eps4 = pi/60 rad/s for
    theta'): with the earlier 0.02 and 0.02, ``CraneTransport-v1``'s load spread (the plan
    and its LQR keep the nominal load) left theta' above eps4 at t_f, and ``plan-lqr`` ended
    in A_f of (6.29) in 10 of the 40 tuning episodes 9000-9039; with these in 36 of 40 (the
    4 misses violate (6.24); the 3 examined: theta past theta_max in the last second).
    Chosen on those episodes only, not on the benchmark's held-out ones, while plans were
    still warm-started from the previous episode's; with each plan solved afresh
    (:class:`FeasibleCranePolicy`) it succeeds in 48 of the tuning episodes 9000-9049."""

    x: float = 0.05
    x_dot: float = 0.05
    theta: float = 0.001
    theta_dot: float = 0.0005
    alpha: float = 0.1
    alpha_dot: float = 0.1
    command: float = 0.1
    terminal: float = 10.0  # the final-state weight, in units of the running one

    def __post_init__(self) -> None:
        for name in ("x", "x_dot", "theta", "theta_dot", "alpha", "alpha_dot", "command",
                     "terminal"):
            if not getattr(self, name) > 0:
                raise ValueError(f"PlanTrackingWeights.{name} must be > 0")


def plan_tracking_gains(controller: FeasibleCraneController, plan: np.ndarray,
                        commands: np.ndarray, dt: float, action_scale,
                        weights: PlanTrackingWeights | None = None) -> np.ndarray:
    """Time-varying LQR gains K_k (k = 0 .. n-1) that keep the crane on a held-command plan.

    The one-interval map of (6.21)-(6.23) (the planner's own model, commands held over ``dt``)
    is linearised by central differences about the planned state ``plan[k]`` and command
    ``commands[k]``; the backward Riccati recursion on it gives ``delta_k = commands[k] +
    K_k (plan[k] - eta_k)``.  Without the filter (``controller.command_filter`` False) the
    state is (x, x', theta, theta', alpha, alpha'); with it, v of (6.23) is appended.

    Parameters
    ----------
    controller : FeasibleCraneController
        The planner (its model constants, task tolerances and filter setting).
    plan : ndarray (n, 8)
        Planned augmented states eta at the control instants k dt.
    commands : ndarray (n, 2)
        The commands held over each interval (delta, or v without the filter).
    dt : float
        The control interval.
    action_scale : (float, float)
        The env's action scale: the command deviations are weighed in its units.
    weights : PlanTrackingWeights, optional

    Returns
    -------
    ndarray (n, 2, nx)
        The gains K_k.
    """
    w = weights or PlanTrackingWeights()
    task = controller.task
    nx = 8 if controller.command_filter else 6
    consts = controller._consts(task)
    scale = np.asarray(action_scale, dtype=np.float64)
    dev = np.array([w.x * task.eps1, w.x_dot * task.eps2, w.theta, w.theta_dot,
                    w.alpha * task.gamma1, w.alpha_dot * task.gamma2, *scale][:nx])
    Q = np.diag(1.0 / dev**2)
    R = np.diag(1.0 / (w.command * scale) ** 2)

    def step(z, d):
        zz = np.zeros(8)
        zz[:nx] = z
        c = np.array([d[0], d[0], d[1], d[1]])
        return rollout(c, zz, dt, 2, 4, consts, dt, False)[0][:nx]

    n = len(commands)
    A = np.empty((n, nx, nx))
    B = np.empty((n, nx, 2))
    for k in range(n):
        z0, d0 = plan[k][:nx], commands[k]
        for j in range(nx):
            e = 1e-6 * max(1.0, abs(z0[j]))
            dz = np.zeros(nx)
            dz[j] = e
            A[k, :, j] = (step(z0 + dz, d0) - step(z0 - dz, d0)) / (2 * e)
        for j in range(2):
            e = 1e-6 * max(1.0, abs(d0[j]))
            dd = np.zeros(2)
            dd[j] = e
            B[k, :, j] = (step(z0, d0 + dd) - step(z0, d0 - dd)) / (2 * e)
    P = w.terminal * Q
    K = np.empty((n, 2, nx))
    for k in range(n - 1, -1, -1):
        BtP = B[k].T @ P
        K[k] = np.linalg.solve(R + BtP @ B[k], BtP @ A[k])
        Acl = A[k] - B[k] @ K[k]
        P = Q + K[k].T @ R @ K[k] + Acl.T @ P @ Acl
        P = 0.5 * (P + P.T)
    return K


@njit(cache=True, inline="always")
def _G(z, lam):
    """(6.32)."""
    return (max(z - lam, 0.0) + min(z + lam, 0.0)) ** 2


@njit(cache=True, inline="always")
def _G12(z, lam1, lam2):
    """(6.33)."""
    return (max(z - lam2, 0.0) + min(z - lam1, 0.0)) ** 2


@njit(cache=True, inline="always")
def _deriv(z, d1, d2, l01, L, g, b1, b2, th_min, th_max, gam1, gam2, dz):
    th, thd, al, ald = z[2], z[3], z[4], z[5]
    if b1 > 0.0:  # v follows delta through the filter (6.23)
        v1, v2 = z[6], z[7]
    else:  # no filter (the env's "v" and "torque" modes): v is the held command itself
        v1, v2 = d1, d2
    s2 = math.sin(0.5 * th)
    c2 = math.cos(0.5 * th)
    sa = math.sin(al)
    ca = math.cos(al)
    dz[0] = z[1]
    dz[1] = v1  # (6.21)
    dz[2] = thd
    dz[3] = v2
    dz[4] = ald
    dz[5] = (-ca / L) * v1 + (l01 / L) * s2 * sa * v2 + (0.5 * l01 * thd * thd * c2 - g) * sa / L
    if b1 > 0.0:
        dz[6] = (d1 - v1) / b1  # (6.23)
        dz[7] = (d2 - v2) / b2
    else:
        dz[6] = 0.0
        dz[7] = 0.0
    dz[8] = _G12(th, th_min, th_max)  # integrands of (6.34)
    dz[9] = _G(al, gam1) + _G(ald, gam2)


@njit(cache=True, inline="always")
def _planner_stage(t, z, args, dz, held, substep, stage):
    """(6.21)-(6.23) and the integrands of (6.34) under the commands of ``c`` at time ``t``
    (held over ``zoh_dt`` intervals from the step's start ``t0``, or interpolated by
    (6.25)-(6.27)), as :func:`~nonholo_envs.sim.rk4_substeps` calls it."""
    c, n_nodes, delta_t, zoh_dt, t0, consts = args
    l01, L, g, b1, b2, th_min, th_max, gam1, gam2 = consts
    tt = t
    if zoh_dt > 0.0:  # held over [k zoh_dt, (k + 1) zoh_dt): use the step's start
        tt = math.floor((t0 + 1e-9) / zoh_dt) * zoh_dt
    j = min(int(tt / delta_t), n_nodes - 2)
    B = (tt - j * delta_t) / delta_t
    A = 1.0 - B
    d1 = A * c[j] + B * c[j + 1]
    d2 = A * c[n_nodes + j] + B * c[n_nodes + j + 1]
    if stage == 0:
        held[0] = d1
        held[1] = d2
    _deriv(z, d1, d2, l01, L, g, b1, b2, th_min, th_max, gam1, gam2, dz)
    return OK


@njit(cache=True)
def rollout(c, z0, t_f, n_nodes, steps_per_interval, consts, zoh_dt, keep):
    """Integrate (6.21)-(6.23) under the commands of c; returns the final augmented state and,
    if ``keep``, the samples at every RK4 step.  ``zoh_dt > 0`` holds delta over intervals of
    that length (as an environment does) instead of interpolating it (6.25)-(6.27)."""
    b1 = consts[3]
    delta_t = t_f / (n_nodes - 1)
    n_steps = (n_nodes - 1) * steps_per_interval
    h = t_f / n_steps
    z = np.zeros(10)
    z[:8] = z0
    out = np.empty((n_steps + 1 if keep else 1, 10))
    out[0] = z
    k1, k2, k3, k4, zt = (np.empty(10), np.empty(10), np.empty(10), np.empty(10),
                          np.empty(10))
    held = np.empty(2)  # the command at the step's start
    for i in range(n_steps):
        t = i * h
        rk4_substeps(_planner_stage, t, z, 1, h, (c, n_nodes, delta_t, zoh_dt, t, consts), held,
                     k1, k2, k3, k4, zt, False, 10)
        if b1 <= 0.0:  # record the command in force as v
            z[6] = held[0]
            z[7] = held[1]
        if keep:
            out[i + 1] = z
    if not keep:
        out[0] = z
    return out


@njit(cache=True, inline="always")
def _penalty(zf, x_f, eps1, eps2, eps4, P):
    """F(c) of (6.34) from the final augmented state (integrals in zf[8], zf[9])."""
    return (P[0] * _G(zf[0] - x_f, eps1) + P[1] * _G(zf[1], eps2) + P[2] * _G(zf[3], eps4)
            + P[3] * zf[8] + P[4] * zf[9])


@njit(cache=True, parallel=True)
def penalty_and_gradient(c, z0, t_f, n_nodes, spi, consts, zoh_dt, x_f, eps, P, fd):
    """F(c) and its forward-difference gradient: 2N + 1 rollouts in one parallel call."""
    n = c.shape[0]
    vals = np.empty(n + 1)
    for k in prange(n + 1):
        ck = c.copy()
        if k > 0:
            ck[k - 1] += fd
        zf = rollout(ck, z0, t_f, n_nodes, spi, consts, zoh_dt, False)[0]
        vals[k] = _penalty(zf, x_f, eps[0], eps[1], eps[2], P)
    return vals[0], (vals[1:] - vals[0]) / fd


@dataclass
class FeasibleSolution:
    """A command vector c of (6.25)-(6.27) and how it was found."""

    c: np.ndarray
    F_printed: float
    F_tight: float
    iterations: int
    evaluations: int
    wall_time_s: float
    t_f: float
    n_nodes: int
    feasible: bool
    history: list = field(default_factory=list)


class FeasibleCraneController:
    """Chapter 6's controller: a feasible command strategy found by minimising (6.34).

    Parameters
    ----------
    params : CraneParams, optional
        The controller's (nominal) parameters; section 6.7 by default.
    task : CraneTask, optional
        Path constraints (6.24) and terminal set (6.29) (section 6.7 values).
    t_f : float
        Final time (10 s default; the dissertation does not state it).
    n_nodes : int
        N of (6.25)-(6.27) (11).
    beta : (float, float)
        Filter constants of (6.23) (0.1 s).
    weights : PenaltyWeights
        P1, P2, P4, P9, P10 of section 6.7.
    zoh_dt : float
        0 for the dissertation's piecewise-linear commands; an environment's control interval
        to plan for commands held over each interval (what the env applies).
    command_filter : bool
        True: the commands drive v through (6.23) (the dissertation, the env's "delta" mode);
        False: the command is v itself (the env's "v" and "torque" modes).
    terminal_margin : float
        The plan is solved against the terminal tolerances of (6.29) scaled by this (0.5):
        smaller ends the plan closer to x_f, leaving more of A_f to feedback errors.
    path_margin : float
        ... and against the swing bounds gamma1, gamma2 of (6.24) scaled by this (0.98).
    """

    def __init__(self, params: CraneParams | None = None, task: CraneTask | None = None,
                 t_f: float = 10.0, n_nodes: int = 11, beta=(0.1, 0.1),
                 weights: PenaltyWeights | None = None, zoh_dt: float = 0.0,
                 steps_per_interval: int = 50, command_filter: bool = True,
                 terminal_margin: float = 0.5, path_margin: float = 0.98) -> None:
        if n_nodes < 2:
            raise ValueError("n_nodes (N of (6.25)) must be >= 2")
        if not (t_f > 0 and math.isfinite(t_f)):
            raise ValueError(f"t_f must be finite and > 0, got {t_f!r}")
        self.params = params or CraneParams()
        self.task = task or CraneTask()
        self.t_f = float(t_f)
        self.n_nodes = int(n_nodes)
        self.beta = tuple(float(b) for b in beta)
        self.weights = weights or PenaltyWeights()
        self.zoh_dt = float(zoh_dt)
        self.command_filter = bool(command_filter)
        if not 0.0 < terminal_margin <= 1.0:
            raise ValueError(f"terminal_margin must be in (0, 1], got {terminal_margin!r}")
        self.terminal_margin = float(terminal_margin)
        if not 0.0 < path_margin <= 1.0:
            raise ValueError(f"path_margin must be in (0, 1], got {path_margin!r}")
        self.path_margin = float(path_margin)
        if self.zoh_dt > 0:  # align the RK4 steps with the hold intervals, 4 per interval
            per = (self.t_f / (self.n_nodes - 1)) / self.zoh_dt
            if abs(per - round(per)) > 1e-9:
                raise ValueError("zoh_dt must divide the node spacing t_f / (n_nodes - 1)")
            steps_per_interval = 4 * max(1, int(round(per)))
        self.steps_per_interval = int(steps_per_interval)
        self.solution: FeasibleSolution | None = None

    def _consts(self, task: CraneTask) -> np.ndarray:
        p = self.params
        b1, b2 = self.beta if self.command_filter else (0.0, 0.0)
        return np.array([p.l01, p.L, p.g, b1, b2, task.theta_min, task.theta_max, task.gamma1,
                         task.gamma2])

    def _eps(self, task: CraneTask) -> np.ndarray:
        return np.array([task.eps1, task.eps2, task.eps4])

    def penalty(self, c, eta0=None, task: CraneTask | None = None) -> float:
        """F(c) of (6.34) with the given (default: printed) tolerances."""
        task = task or self.task
        z0 = self._eta0(eta0)
        zf = rollout(np.asarray(c, float), z0, self.t_f, self.n_nodes, self.steps_per_interval,
                     self._consts(task), self.zoh_dt, False)[0]
        w = self.weights
        return float(w.P1 * _G(zf[0] - task.x_f, task.eps1) + w.P2 * _G(zf[1], task.eps2)
                     + w.P4 * _G(zf[3], task.eps4) + w.P9 * zf[8] + w.P10 * zf[9])

    @staticmethod
    def _eta0(eta0) -> np.ndarray:
        if eta0 is None:  # section 6.7
            return np.array([0.0, 0.0, SECTION_6_7_THETA, 0.0, 0.0, 0.0, 0.0, 0.0])
        z = np.asarray(eta0, dtype=np.float64)
        if z.shape != (8,) or not np.all(np.isfinite(z)):
            raise ValueError("eta0 must be 8 finite numbers (x, x', theta, theta', alpha, "
                             "alpha', v1, v2)")
        return z

    def tightened(self, terminal: float | None = None, path: float | None = None) -> CraneTask:
        """The task with tightened tolerances: terminal ones scaled by ``terminal`` (default
        ``terminal_margin``), the swing bounds of (6.24) by ``path`` (default ``path_margin``;
        the feasible set is thin there: the 20 m move in 10 s needs almost all of the 6 deg
        and 6 deg/s), theta kept 0.05 rad further inside."""
        t = self.task
        terminal = self.terminal_margin if terminal is None else terminal
        path = self.path_margin if path is None else path
        return CraneTask(
            x_f=t.x_f, theta_min=t.theta_min + 0.05, theta_max=t.theta_max - 0.05,
            gamma1=t.gamma1 * path, gamma2=t.gamma2 * path,
            eps1=t.eps1 * terminal, eps2=t.eps2 * terminal, eps4=t.eps4 * terminal,
        )

    def initial_guess(self, z0: np.ndarray) -> np.ndarray:
        """delta1 = A sin(2 pi t / t_f), the acceleration profile that covers x_f - x(0) in t_f
        from rest to rest (A = 2 pi (x_f - x0) / t_f^2), sampled at the nodes; delta2 = 0."""
        tau = np.linspace(0.0, self.t_f, self.n_nodes)
        amp = 2 * math.pi * (self.task.x_f - z0[0]) / self.t_f**2
        return np.concatenate([amp * np.sin(2 * math.pi * tau / self.t_f),
                               np.zeros(self.n_nodes)])

    def solve(self, eta0=None, c0=None, max_iter: int = 2000) -> FeasibleSolution:
        """Find c with F(c) = 0 (printed tolerances); raises RuntimeError if none is found."""
        from scipy.optimize import minimize

        z0 = self._eta0(eta0)
        tight = self.tightened()
        consts_t, eps_t = self._consts(tight), self._eps(tight)
        w = self.weights
        P = np.array([w.P1, w.P2, w.P4, w.P9, w.P10])
        c = self.initial_guess(z0) if c0 is None else np.asarray(c0, float).copy()
        state = {"evals": 0, "history": []}
        t0 = time.perf_counter()

        def fun(cc):
            state["evals"] += 1
            return penalty_and_gradient(cc, z0, self.t_f, self.n_nodes,
                                        self.steps_per_interval, consts_t, self.zoh_dt,
                                        tight.x_f, eps_t, P, 1e-7)

        def callback(intermediate):
            xk = intermediate.x if hasattr(intermediate, "x") else intermediate
            f = self.penalty(xk, z0)
            state["history"].append(f)
            if f == 0.0:  # feasible; keep going until the tightened problem is solved too
                state["c"] = xk.copy()
                if self.penalty(xk, z0, tight) == 0.0:
                    raise StopIteration

        res = minimize(fun, c, jac=True, method="L-BFGS-B", callback=callback,
                       options={"maxiter": max_iter, "maxfun": 4 * max_iter, "ftol": 0.0,
                                "gtol": 1e-14, "maxcor": 30})
        c_best = state.get("c", res.x)
        wall = time.perf_counter() - t0
        F_printed = self.penalty(c_best, z0)
        sol = FeasibleSolution(
            c=c_best, F_printed=F_printed, F_tight=self.penalty(c_best, z0, tight),
            iterations=int(res.nit), evaluations=state["evals"], wall_time_s=wall,
            t_f=self.t_f, n_nodes=self.n_nodes, feasible=F_printed == 0.0,
            history=state["history"],
        )
        self.solution = sol
        if not sol.feasible:
            raise RuntimeError(f"no feasible command found: F(c) = {F_printed:.3e} after "
                               f"{res.nit} iterations")
        return sol

    def command(self, t: float) -> np.ndarray:
        """delta(t) of (6.25)-(6.27) for the solved c."""
        if self.solution is None:
            raise RuntimeError("call solve() first")
        c, n = self.solution.c, self.n_nodes
        dt_node = self.t_f / (n - 1)
        tt = min(max(t, 0.0), self.t_f)
        j = min(int(tt / dt_node), n - 2)
        B = (tt - j * dt_node) / dt_node
        return np.array([(1 - B) * c[j] + B * c[j + 1], (1 - B) * c[n + j] + B * c[n + j + 1]])

    def trajectory(self, eta0=None) -> tuple[np.ndarray, np.ndarray]:
        """(t, eta) of the planned motion (6.21)-(6.23) at every RK4 step."""
        if self.solution is None:
            raise RuntimeError("call solve() first")
        z = rollout(self.solution.c, self._eta0(eta0), self.t_f, self.n_nodes,
                    self.steps_per_interval, self._consts(self.task), self.zoh_dt, True)
        return np.linspace(0.0, self.t_f, z.shape[0]), z[:, :8]


#: the action modes :class:`FeasibleCranePolicy` closes the plan-tracking LQR in (``feedback``:
#: the ``plan-lqr`` policy); in ``torque`` mode it closes a PD loop of its own
FEEDBACK_MODES = ("delta", "v")


class FeasibleCranePolicy:
    """The feasible command strategy as a reference policy for ``nonholo/CraneTransport-v0``.

    At each episode start it solves (6.34) from the observed initial state (from the initial
    guess, so that an episode's plan does not depend on the episodes before it), planning for
    commands held over the env's control interval, then
    plays the plan: in ``delta`` mode the commands of (6.23); in ``v`` mode the planned v (the
    plan is made without the filter); in ``torque`` mode the wheel torques of (6.20) for the
    planned v at the observed state, with the controller's (nominal) parameters.  It reads the
    observation (time from its last entry, the state from the others) and, once, the env's
    parameters via :meth:`for_env`.

    The plan is open loop and sits on the swing bound of (6.24).  With ``feedback`` (delta
    and v modes) each command becomes ``plan command + K_k (plan_k - eta_k)``, the
    time-varying LQR of :func:`plan_tracking_gains` about the plan (the ``plan-lqr`` policy
    of ``nonholo compare``).  From a start where no command meets (6.34) it plays the best
    command found and warns (``infeasible_starts`` counts them).
    """

    def __init__(self, controller: FeasibleCraneController, dt: float, action_scale,
                 action_mode: str = "delta",
                 feedback: PlanTrackingWeights | None = None,
                 layout: ObservationLayout | None = None) -> None:
        from nonholo_envs.plants import Crane

        if action_mode not in ("delta", "v", "torque"):
            raise ValueError(f"FeasibleCranePolicy supports 'delta', 'v', 'torque'; got "
                             f"{action_mode!r}")
        self.controller = controller
        self.dt = float(dt)
        self.action_scale = np.asarray(action_scale, dtype=np.float64)
        self.action_mode = action_mode
        if feedback is not None and action_mode not in FEEDBACK_MODES:
            raise ValueError(f"feedback (plan-tracking LQR) is for the "
                             f"{' and '.join(map(repr, FEEDBACK_MODES))} modes; "
                             f"{action_mode!r} closes its own PD loop")
        if feedback is not None and not isinstance(feedback, PlanTrackingWeights):
            raise ValueError("feedback must be a PlanTrackingWeights or None")
        self.feedback = feedback
        task = controller.task
        #: the env's observation (default: of the controller's task, horizon and scale)
        self.layout = layout or crane_observation(task.x_f, task.gamma1, task.gamma2,
                                                  self.action_scale, controller.t_f)
        self._crane = Crane(controller.params)
        self.torque_gains = (4.0, 4.0)
        # env index -> (controller, plan t, plan eta[, plan at the control instants, gains])
        self._plans: dict[int, tuple] = {}
        #: episode starts from which no feasible command was found (each played with the
        #: best command found, and warned of)
        self.infeasible_starts = 0

    @classmethod
    def for_env(cls, env, feedback: PlanTrackingWeights | None = None,
                **kwargs) -> FeasibleCranePolicy:
        """Build it for ``gym.make("nonholo/CraneTransport-v0", action_mode=...)`` (through
        any wrappers) or an SB3 vector env of them; ``feedback`` adds the plan-tracking LQR
        (:func:`plan_tracking_gains`) in the delta and v modes; other keywords go to
        :class:`FeasibleCraneController` (e.g. ``terminal_margin``, ``path_margin``)."""
        try:
            spec = env_attribute_getter(env)("task_spec")
        except AttributeError:
            spec = None
        if not isinstance(spec, TaskSpec) or not isinstance(spec.parameters.get("task"),
                                                             CraneTask):
            raise ValueError("FeasibleCranePolicy needs a nonholo/CraneTransport environment")
        mode, task, t_f, beta = spec.action_mode, spec["task"], spec["t_f"], spec["beta"]
        nominal, dt, scale = spec["nominal_params"], spec.dt, spec.action_scale
        if mode == "torque":  # held torques follow the plan less closely: keep off the bounds
            task = dataclasses.replace(task, gamma1=0.95 * task.gamma1,
                                       gamma2=0.95 * task.gamma2)
        ctrl = FeasibleCraneController(params=nominal, task=task, t_f=t_f,
                                       beta=tuple(beta), zoh_dt=dt,
                                       command_filter=mode == "delta", **kwargs)
        return cls(ctrl, dt, scale, mode, feedback=feedback, layout=spec.observation)

    def _eta0(self, o: np.ndarray) -> np.ndarray:
        """(x, theta, alpha, rates, v) from an observation (v of (6.23) in delta mode; 0
        otherwise, where the plan starts from rest)."""
        lay = self.layout
        # the physical values; x - x_f is observed over the task's x_f, so the first entry
        # is the crane shifted to where the task's x_f is the episode's goal (the plant and
        # the plan are the same under a shift in x: one plan serves every x_f_range goal)
        x = o * lay.scales
        i = lay.index
        v = x[lay.span("v1", "v2")] if self.action_mode == "delta" else np.zeros(2)
        return np.array([(o[i("x - x_f")] + 1.0) * lay.scales[i("x - x_f")], x[i("x_dot")],
                         x[i("theta")], x[i("theta_dot")], x[i("alpha")], x[i("alpha_dot")],
                         v[0], v[1]])

    def _plan_for(self, i: int, eta: np.ndarray) -> tuple:
        """Solve (6.34) for env ``i`` from ``eta``, from the initial guess.

        Each episode's plan depends on its start alone.  Warm-started from the previous
        episode's plan, the plans drifted over a long evaluation: on CraneTransport-v1
        episodes 1000-1099 in one run, ``plan-lqr`` succeeded in 58 (7 of 1040-1059,
        where a fresh policy succeeds in 19); solved from the initial guess, in 85."""
        old = self._plans.get(i)
        ctrl = old[0] if old else copy.copy(self.controller)
        try:
            ctrl.solve(eta)
        except RuntimeError as err:
            # no command meets (6.34)'s printed tolerances from this start: play the best
            # one found (its solution), so the episode is played and judged, not lost
            self.infeasible_starts += 1
            warnings.warn(f"FeasibleCranePolicy: {err} from this start; playing the best "
                          f"command found", RuntimeWarning, stacklevel=2)
        plan = (ctrl, *ctrl.trajectory(eta))
        if self.feedback is not None:  # the plan and its commands at the control instants
            n = int(round(ctrl.t_f / self.dt))
            idx = np.minimum(np.rint(np.arange(n) * self.dt / plan[1][1]).astype(int),
                             len(plan[2]) - 1)
            commands = np.array([ctrl.command(k * self.dt) for k in range(n)])
            gains = plan_tracking_gains(ctrl, plan[2][idx], commands, self.dt,
                                        self.action_scale, self.feedback)
            plan = (*plan, plan[2][idx], gains)
        self._plans[i] = plan
        return plan

    @one_blas_thread
    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        """SB3-style: planned actions for one observation (9,) or a batch (N, 9)."""
        obs, single, starts = predict_batch(observation, state, episode_start, 9,
                                            "CraneTransport-v0")
        n = obs.shape[0]
        actions = np.empty((n, 2), dtype=np.float32)
        i_left = self.layout.index("t_f - t")
        for i, o in enumerate(obs):
            eta = self._eta0(o)
            ctrl, plan_t, plan, *tracking = (
                self._plan_for(i, eta) if starts[i] or i not in self._plans
                else self._plans[i])
            # steps start at multiples of dt; the float32 observation only approximates t
            k = round(ctrl.t_f * (1.0 - o[i_left]) / self.dt)  # entry: (t_f - t) / t_f
            t = k * self.dt
            command = ctrl.command(t)
            if tracking:  # plan-tracking LQR: delta_k = plan command + K_k (plan_k - eta_k)
                ref, gains = tracking
                k = min(max(k, 0), len(gains) - 1)
                nx = gains.shape[2]
                command = command + gains[k] @ (ref[k][:nx] - eta[:nx])
            if self.action_mode == "torque":
                # torques are held over the interval, so close the loop on (x, theta) around
                # the plan (PD, 2 rad/s) before mapping v to torques with (6.20)
                from nonholo_envs.inverse_dynamics import crane_torques_from_v

                ref = plan[min(int(round(t / plan_t[1])), len(plan) - 1)]
                kp, kd = self.torque_gains
                command = (command + kp * (ref[[0, 2]] - eta[[0, 2]])
                           + kd * (ref[[1, 3]] - eta[[1, 3]]))
                command = crane_torques_from_v(self._crane, eta[[0, 2, 4]], eta[[1, 3, 5]],
                                               command)
            actions[i] = np.clip(command / self.action_scale, -1.0, 1.0)
        return (actions[0] if single else actions), np.zeros(n)
