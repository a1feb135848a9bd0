"""Batched environments: N copies of a task stepped in one compiled, parallel call.

``gym.make_vec("nonholo/DiskTrack-v0", num_envs=1024, vectorization_mode="vector_entry_point",
**kwargs)`` returns a :class:`DiskTrackVectorEnv` (likewise for the other two ids) that takes
the same kwargs as ``gym.make`` and reproduces N single envs step for step.  Its design:

* **reset** runs the single env's own ``reset`` on a per-env template (so parameter
  randomisation, references and initial states come from that env's seeded ``np_random``
  exactly as in ``gym.make``), then copies the state into the batch arrays.  The crane's
  autoresets without randomisation are batched instead: each env's start is drawn from its
  template's ``np_random`` as the template's reset would draw it, and state, observations and
  infos are set for all of them at once;
* **step** advances every env in one numba ``prange`` call of the *same* compiled control
  interval the single env uses (:func:`nonholo_envs.envs._stepping.disk_env_step`: substep
  rule, layer at every RK4 stage, limits), each env with its own plant parameters, and then
  calls the task's compiled observation, reward, success and termination on each env in
  parallel: the functions the single env calls (:mod:`nonholo_envs.tasks`).  For the exact
  models the interval runs in SIMD lanes (:mod:`nonholo_envs.envs._lanes`), bit for bit the
  scalar kernel's arithmetic, 4 envs per vector instruction.

``metadata["autoreset_mode"]`` is ``NEXT_STEP`` by default (Gymnasium's default) or
``SAME_STEP`` (``autoreset_mode=`` argument), with ``final_obs`` / ``final_info`` in the infos.
:class:`SB3VecEnv` exposes the same core to Stable-Baselines3.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numba
import numpy as np
from gymnasium.vector import AutoresetMode
from gymnasium.vector.utils import batch_space
from numba import njit, prange

from nonholo_envs._chunks import CHUNKS, chunk
from nonholo_envs._notice import FirstUseNotice
from nonholo_envs.envs import _stepping as stepping
from nonholo_envs.envs._common import (
    NEVER_RESET,
    check_positive,
    check_randomize,
    check_vector,
    raise_reset_needed,
    randomized_params,
    uniform,
)
from nonholo_envs.envs._lanes import crane_step_lanes, disk_step_lanes, has_lanes
from nonholo_envs.envs._threads import ThreadChooser
from nonholo_envs.envs.crane import CraneTransportEnv, near_thesis_start
from nonholo_envs.envs.disk import DiskPointToPointEnv, DiskTrackEnv
from nonholo_envs.envs.references import make_reference, reference_batch
from nonholo_envs.sim import CRANE_SUBSTEP, DISK_SUBSTEP
from nonholo_envs.tasks import crane as crane_task
from nonholo_envs.tasks import disk as disk_task

# ------------------------------------------------------------------------------------------
# compiled batch kernels
# ------------------------------------------------------------------------------------------
# (1) numba loses a prange body's stores through a NamedTuple (see _stepping.DiskScratch):
# the kernels bind the output arrays by attribute before the loop.


@njit(cache=True, parallel=True)
def _disk_step_batch(Y, ACT, DIST, plants, actuation, interval, active, out, n_threads=1):
    """:func:`~nonholo_envs.envs._stepping.disk_env_step` of every active env (rows of ``Y``,
    ``ACT``, ``DIST`` and of ``plants``' parameters) into ``out``
    (:class:`~nonholo_envs.envs._stepping.BatchOutputs`).  The signature is the lane
    kernels' (:func:`~nonholo_envs.envs._lanes.disk_step_lanes`); ``n_threads`` is unused
    here: the rows go to numba's threads in :data:`CHUNKS` fixed chunks."""
    state, status, torque, substeps = out.state, out.status, out.torque, out.substeps  # (1)
    for c in prange(CHUNKS):
        scratch = stepping.disk_step_scratch()
        lo, hi = chunk(c, Y.shape[0])
        for i in range(lo, hi):
            if active[i]:
                s, n = stepping.disk_env_step_into(Y[i], ACT[i], DIST[i],
                                                   stepping.plant_row(plants, i), actuation,
                                                   interval, scratch)
                state[i] = scratch.y
                status[i] = s
                torque[i] = scratch.tau_last
                substeps[i] = n


@njit(cache=True, parallel=True)
def _crane_step_batch(Y, ACT, DIST, plants, actuation, interval, active, out, n_threads=1):
    """As :func:`_disk_step_batch` for the crane (``DIST`` is unused: no disturbance)."""
    state, status, torque, substeps = out.state, out.status, out.torque, out.substeps  # (1)
    for c in prange(CHUNKS):
        scratch = stepping.crane_step_scratch()
        lo, hi = chunk(c, Y.shape[0])
        for i in range(lo, hi):
            if active[i]:
                s, n = stepping.crane_env_step_into(Y[i], ACT[i], stepping.plant_row(plants, i),
                                                    actuation, interval, scratch)
                state[i] = scratch.y
                status[i] = s
                torque[i] = scratch.u_last
                substeps[i] = n


# ------------------------------------------------------------------------------------------
class _BatchedVectorEnv(FirstUseNotice, gym.vector.VectorEnv):
    """Shared machinery: templates, seeding, autoreset, info batching.

    ``num_threads``: numba's thread count for the compiled part of a step; None (default)
    chooses between 1 and numba's NUMBA_NUM_THREADS by timing the steps under each, so that
    a batch is never slower than on one thread when other processes hold the cores
    (:mod:`nonholo_envs.envs._threads`; ``envs.unwrapped.threads.current`` is the choice).
    """

    env_class: type = gym.Env
    notice_label = "batched environment"
    n_state = 0

    def __init__(self, num_envs: int = 1, autoreset_mode: str | AutoresetMode =
                 AutoresetMode.NEXT_STEP, max_episode_steps: int | None = None,
                 render_mode: str | None = None, num_threads: int | None = None,
                 **kwargs: Any) -> None:
        if not (isinstance(num_envs, (int, np.integer)) and num_envs >= 1):
            raise ValueError(f"num_envs must be an integer >= 1, got {num_envs!r}")
        #: numba's thread count per step: chosen by measurement (None), never slower than 1
        self.threads = ThreadChooser(num_threads)
        try:
            mode = AutoresetMode(autoreset_mode)
        except ValueError as err:
            raise ValueError(f"autoreset_mode must be 'NextStep' or 'SameStep', got "
                             f"{autoreset_mode!r}") from err
        if mode not in (AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP):
            raise ValueError("autoreset_mode must be NEXT_STEP or SAME_STEP")
        if render_mode is not None:
            raise ValueError("the batched envs do not render; use gym.make for rendering")
        if max_episode_steps is not None and not (int(max_episode_steps) >= 1):
            raise ValueError("max_episode_steps must be >= 1 or None")
        self.num_envs = int(num_envs)
        self.envs = [self.env_class(**kwargs) for _ in range(self.num_envs)]
        e0 = self.envs[0]
        #: the task's parameters, read once for the batch (refreshed by templates_changed)
        self._task_args = e0.task_args()
        self.autoreset_mode = mode
        self.metadata = {**e0.metadata, "autoreset_mode": mode}
        self.render_mode = None
        self.max_episode_steps = None if max_episode_steps is None else int(max_episode_steps)
        self.single_observation_space = e0.observation_space
        self.single_action_space = e0.action_space
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.action_mode = e0.action_mode
        self.action_scale = e0.action_scale
        self.dt = e0.dt
        n = self.num_envs
        self._Y = np.zeros((n, self.n_state))
        self._t = np.zeros(n)
        self._elapsed = np.zeros(n, dtype=np.int64)
        self._P = np.zeros((n, e0.plant.kernel_params.shape[0]))
        self._PN = np.tile(e0.nominal.kernel_params, (n, 1))
        self._autoreset = np.zeros(n, dtype=bool)
        self._obs = np.zeros((n, *self.single_observation_space.shape), dtype=np.float32)
        self._mode = e0.actuation.mode
        self._model = e0.plant.kernel_model
        self._nominal_model = e0.nominal.kernel_model
        self._torque = np.zeros((n, self.single_action_space.shape[0]))
        self._plants: list = [None] * n  # the plant object each row of _P was loaded from
        self._needs_reset: str | None = NEVER_RESET

    # -- subclass hooks ------------------------------------------------------------------
    def _load(self, i: int) -> None:
        """Copy template i's state (after its reset) into the batch arrays."""
        env = self.envs[i]
        state = env.episode_state()
        self._Y[i] = state["y"]
        self._t[i] = state["t"]
        if env.plant is not self._plants[i]:  # a new (randomised) plant at this reset
            self._plants[i] = env.plant
            self._P[i] = env.plant.kernel_params
            self._new_plant(i)
        self._torque[i] = state["torque"]
        self._elapsed[i] = 0

    def _new_plant(self, i: int) -> None:
        """Hook: env i's template has a new plant (per-plant batch arrays to refresh)."""

    def templates_changed(self) -> None:
        """Drop what the batch keeps from its templates between resets (call after setting
        their attributes, as :class:`SB3VecEnv`'s ``set_attr`` and ``env_method`` do)."""
        self._task_args = self.envs[0].task_args()

    def settable_attrs(self) -> tuple[str, ...]:
        """The template attributes :meth:`set_template_attr` honours per env: those the
        template's own ``reset`` reads (the plant's parameters, their randomisation, the
        task's draws).  Everything else is read once for the whole batch."""
        return ("base_params", "randomize")

    def set_template_attr(self, name: str, value: Any, indices) -> None:
        """Set attribute ``name`` of the templates ``indices``; it takes effect at each of
        those envs' next reset.  ValueError for an attribute the batch cannot honour per env
        (see :meth:`settable_attrs`) or an invalid value."""
        allowed = self.settable_attrs()
        if name not in allowed:
            raise ValueError(f"the batched env cannot set {name!r} per env (it reads it once "
                             f"for the whole batch); settable per env, from the next reset: "
                             f"{', '.join(allowed)}; for anything else make a new env with "
                             f"the keyword argument")
        for i in indices:
            env = self.envs[i]
            if name == "base_params" and type(value) is not type(env.base_params):
                raise ValueError(f"base_params must be a {type(env.base_params).__name__}, "
                                 f"got {type(value).__name__}")
            if name == "base_params":  # the env's randomisation must still draw valid plants
                check_randomize(env.randomize, type(value), value)
            if name == "randomize":
                value = check_randomize(value, type(env.base_params), env.base_params)
            setattr(env, name, self._checked_attr(name, value))
        self.templates_changed()

    def _checked_attr(self, name: str, value: Any) -> Any:
        """Hook: the task's validation of a settable attribute's value."""
        return value

    def _integrate(self, kernel, active: np.ndarray, phys: np.ndarray, dist: np.ndarray,
                   rule) -> tuple[np.ndarray, np.ndarray]:
        """One control interval of every active env with the batch ``kernel`` (``kernel(Y,
        actions, disturbances, plants, actuation, interval, active, outputs, n_threads)``,
        ``n_threads``: numba's thread count, over which the lane kernels balance the
        threads' shares) under the
        :class:`~nonholo_envs.sim.SubstepRule` ``rule``; the envs whose step succeeded take
        the new state, torque and time.  Returns (status, substeps)."""
        n = self.num_envs
        e0 = self.envs[0]
        out = stepping.BatchOutputs(self._Y.copy(), np.zeros(n, dtype=np.int64),
                                    self._torque.copy(), np.zeros(n, dtype=np.int64))
        plants = stepping.PlantPair(self._P, self._model, self._PN, self._nominal_model)
        kernel(self._Y, phys, dist, plants, e0.actuation, stepping.control_interval(e0.dt, rule),
               active, out, numba.get_num_threads())
        ok = active & (out.status == stepping.OK)
        self._Y[ok] = out.state[ok]
        self._torque[ok] = out.torque[ok]
        self._t[ok] += self.dt
        return out.status, out.substeps

    def _advance(self, active: np.ndarray, phys: np.ndarray) -> dict[str, Any]:
        raise NotImplementedError

    # -- Gymnasium API --------------------------------------------------------------------
    def _reset(self, *, seed: int | list | None = None, options: dict | None = None):
        if seed is None:
            seeds = [None] * self.num_envs
        elif isinstance(seed, (int, np.integer)):
            seeds = [int(seed) + i for i in range(self.num_envs)]
        else:
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise ValueError(f"reset got {len(seeds)} seeds for {self.num_envs} envs")
        infos: dict[str, Any] = {}
        for i, s in enumerate(seeds):
            self._obs[i], info = self.envs[i].reset(seed=s, options=options)
            self._load(i)
            infos = self._add_info(infos, info, i)
        self._autoreset[:] = False
        self._needs_reset = None
        return self._obs.copy(), infos

    def _check_actions(self, actions) -> np.ndarray:
        a = np.asarray(actions, dtype=np.float64)
        shape = (self.num_envs, *self.single_action_space.shape)
        if a.shape != shape:
            raise ValueError(f"actions must have shape {shape} (num_envs, action dim) with "
                             f"entries in [-1, 1]; got shape {a.shape}")
        if not np.all(np.isfinite(a)):
            bad = np.nonzero(~np.all(np.isfinite(a), axis=1))[0]
            raise ValueError(f"actions must be finite; envs {bad.tolist()} got NaN or inf")
        return np.clip(a, -1.0, 1.0)

    def _step(self, actions):
        if self._needs_reset:
            raise_reset_needed(self._needs_reset)
        a = self._check_actions(actions)
        n = self.num_envs
        rewards = np.zeros(n)
        terms = np.zeros(n, dtype=bool)
        truncs = np.zeros(n, dtype=bool)
        infos: dict[str, Any] = {}
        resetting = self._autoreset.copy() if self.autoreset_mode == AutoresetMode.NEXT_STEP \
            else np.zeros(n, dtype=bool)
        active = ~resetting
        if np.any(active):
            with self.threads.run() as timing:
                out = self._advance(active, a)
                timing.work = float(out["info"]["substeps"][0][active].sum())
            rewards[active] = out["reward"][active]
            terms[active] = out["terminated"][active]
            self._elapsed[active] += 1
            truncs[active] = out["truncated"][active]
            if self.max_episode_steps is not None:
                truncs[active] |= self._elapsed[active] >= self.max_episode_steps
            for key, (vals, mask) in out["info"].items():
                infos[key] = vals
                infos["_" + key] = mask & active
        infos = self._reset_ended(np.nonzero(resetting)[0], infos)
        if self.autoreset_mode == AutoresetMode.SAME_STEP:
            ended = np.nonzero(terms | truncs)[0]
            for i in ended:
                final = {key: vals[i] for key, vals in infos.items()
                         if not key.startswith("_") and key not in ("final_obs", "final_info")
                         and infos["_" + key][i]}
                for key in final:  # the top level holds the reset's info, as in SyncVectorEnv
                    infos["_" + key] = infos["_" + key].copy()
                    infos["_" + key][i] = False
                infos = self._add_info(infos, {"final_obs": self._obs[i].copy(),
                                               "final_info": final}, i)
            infos = self._reset_ended(ended, infos)
        self._autoreset = terms | truncs
        return self._obs.copy(), rewards, terms, truncs, infos

    def _reset_ended(self, idx: np.ndarray, infos: dict[str, Any]) -> dict[str, Any]:
        """Autoreset the envs ``idx`` (their templates' ``reset()``, then :meth:`_load`) and
        merge their reset infos into ``infos``, as SyncVectorEnv does env by env."""
        pairs = []
        for i in idx:
            self._obs[i], info = self.envs[i].reset()
            self._load(i)
            pairs.append((i, info))
        return self._add_infos(infos, pairs)

    def _add_infos(self, infos: dict[str, Any], pairs: list[tuple[int, dict]]) -> dict[str, Any]:
        """``_add_info(infos, info, i)`` for every (i, info) of ``pairs`` in order, with one
        array assignment per key where the values are plain (Gymnasium's rules for the new
        arrays' dtypes: from the first value)."""
        by_key: dict[str, list] = {}
        for i, info in pairs:
            for key, value in info.items():
                by_key.setdefault(key, []).append((i, value))
        for key, entries in by_key.items():
            first = entries[0][1]
            if key == "final_obs" or len(entries) == 1 or any(
                    isinstance(v, dict) or type(v) is not type(first) for _, v in entries):
                for i, value in entries:
                    infos = self._add_info(infos, {key: value}, i)
                continue
            self._add_info_column(infos, key, np.array([i for i, _ in entries]),
                                  [v for _, v in entries])
        return infos

    def _add_info_column(self, infos: dict[str, Any], key: str, idx: np.ndarray,
                         values) -> None:
        """``infos[key][idx] = values`` and its mask, for values of one plain type (a number,
        an array of one shape, or an object), creating the arrays as ``_add_info`` does."""
        first = values[0]
        numeric = type(first) in (int, float, bool) or isinstance(first, np.number)
        if key not in infos:
            if numeric:
                infos[key] = np.zeros(self.num_envs, dtype=type(first))
            elif isinstance(first, np.ndarray):
                infos[key] = np.zeros((self.num_envs, *first.shape), dtype=first.dtype)
            else:
                infos[key] = np.full(self.num_envs, fill_value=None, dtype=object)
        if numeric or isinstance(first, np.ndarray):
            infos[key][idx] = values
        else:
            for i, value in zip(idx, values):
                infos[key][i] = value
        mask = infos.get(f"_{key}", np.zeros(self.num_envs, dtype=np.bool_))
        mask[idx] = True
        infos[f"_{key}"] = mask

    def close_extras(self, **kwargs: Any) -> None:
        for env in self.envs:
            env.close()

    # -- shared post-processing -----------------------------------------------------------
    def _step_info(self, active: np.ndarray, nsub: np.ndarray, codes: np.ndarray,
                   names: tuple) -> dict[str, tuple]:
        """The infos every task has: time, torque, substeps and the termination names of the
        codes (``names[code]``)."""
        info = {"time": (self._t.copy(), active.copy()),
                "torque": (self._torque.copy(), active.copy()),
                "substeps": (nsub, active.copy())}
        done = active & (codes != 0)
        if np.any(done):
            info["termination"] = (np.array(names, dtype=object)[codes], done)
        return info


# ------------------------------------------------------------------------------------------
class _DiskVectorEnv(_BatchedVectorEnv):
    n_state = 13

    def __init__(self, num_envs: int = 1, **kwargs: Any) -> None:
        super().__init__(num_envs, **kwargs)
        e0 = self.envs[0]
        self._disturbed = bool(np.any(e0.torque_disturbance > 0))
        self._n_terms = len(e0.term_names)
        every = e0.info_terms(False)  # (index, name) of every step's info terms, then the end's
        self._every_terms = (np.array([j for j, _ in every]), tuple(n for _, n in every))
        self._end_terms = e0.info_terms(True)[len(every):]

    def _physics(self, active: np.ndarray, phys: np.ndarray):
        """One control interval of every active env; returns (status, substeps)."""
        n = self.num_envs
        dist = np.zeros((n, 3))
        if self._disturbed:
            for i in np.nonzero(active)[0]:
                env = self.envs[i]
                dist[i] = env.np_random.normal(0.0, 1.0, 3) * env.torque_disturbance
        lanes = has_lanes(self._model, self._nominal_model)
        kernel = disk_step_lanes if lanes else _disk_step_batch
        return self._integrate(kernel, active, phys, dist, DISK_SUBSTEP)

    def _outputs(self):
        """Arrays the task kernels fill: terms, reward, code, success."""
        n = self.num_envs
        return (np.zeros((n, self._n_terms)), np.zeros(n), np.zeros(n, dtype=np.int64),
                np.zeros(n, dtype=np.bool_))

    def _result(self, active, nsub, reward, codes, truncated, terms, success, final=None):
        """The step's result; ``info`` holds the single env's terms
        (:meth:`~nonholo_envs.envs.disk._DiskEnv.info_terms`), those of the end where
        ``final``."""
        info = self._step_info(active, nsub, codes, disk_task.TERMINATIONS)
        columns, names = self._every_terms
        for j, key in zip(columns, names):
            info[key] = (terms[:, j].copy(), active.copy())
        info["is_success"] = (success, active.copy())
        if final is not None and np.any(final):
            for j, key in self._end_terms:
                info[key] = (terms[:, j].copy(), final)
        return {"reward": reward, "terminated": codes != 0, "truncated": truncated,
                "info": info}


class DiskTrackVectorEnv(_DiskVectorEnv):
    """N :class:`~nonholo_envs.envs.DiskTrackEnv` batched (``vector_entry_point`` of
    ``nonholo/DiskTrack-v0``); same kwargs and semantics, see the module doc."""

    env_class = DiskTrackEnv

    def __init__(self, num_envs: int = 1, **kwargs: Any) -> None:
        super().__init__(num_envs, **kwargs)
        # per env: the (turn rate, speed) and lean of the last steady-turn solve
        # (nonholo_envs.tasks.disk.steady_turn_target)
        self._lean_cache = np.full((self.num_envs, 3), np.nan)
        # the references' batch evaluator, and the reference all envs share (None if not)
        self._reference_batch = None
        self._shared_reference = None

    def _new_plant(self, i: int) -> None:
        self._lean_cache[i] = np.nan

    def _load(self, i: int) -> None:
        super()._load(i)
        batch, ref = self._reference_batch, self.envs[i].reference
        if batch is None:
            return
        if self._shared_reference is not None:
            if not self._shared_reference.same_as(ref):
                self._reference_batch = None  # the references are no longer all the same
        elif not (hasattr(batch, "replace") and batch.replace(i, ref)):
            self._reference_batch = None  # rebuilt for the new references at the next step

    def templates_changed(self) -> None:
        super().templates_changed()
        self._reference_batch = None

    def settable_attrs(self) -> tuple[str, ...]:
        return (*super().settable_attrs(), "reference_spec")

    def _checked_attr(self, name: str, value: Any) -> Any:
        if name == "reference_spec":
            make_reference(value, np.random.default_rng(0))  # ValueError if not a reference
        return value

    def _advance(self, active, a):
        e0 = self.envs[0]
        status, nsub = self._physics(active, a * self.action_scale)
        if self._reference_batch is None:
            self._reference_batch, self._shared_reference = reference_batch(
                [e.reference for e in self.envs])
        ref = np.ascontiguousarray(self._reference_batch(self._t), dtype=np.float64)
        terms, reward, codes, success = self._outputs()
        disk_task.track_outcome_batch(self._model, self._Y, self._torque, self._P, status, a,
                                      ref, self._task_args, self._lean_cache, active, self._obs,
                                      terms, reward, codes, success)
        truncated = (codes == 0) & (self._t >= e0.episode_seconds - 1e-9)
        return self._result(active, nsub, reward, codes, truncated, terms, success)


class DiskPointToPointVectorEnv(_DiskVectorEnv):
    """N :class:`~nonholo_envs.envs.DiskPointToPointEnv` batched (``vector_entry_point`` of
    ``nonholo/DiskPointToPoint-v0``); same kwargs and semantics, see the module doc."""

    env_class = DiskPointToPointEnv

    def __init__(self, num_envs: int = 1, **kwargs: Any) -> None:
        super().__init__(num_envs, **kwargs)
        self._target = np.zeros((self.num_envs, 2))
        self._start = np.zeros((self.num_envs, 2))
        self._horizon = np.zeros(self.num_envs)  # each env's t_f this episode
        e0 = self.envs[0]
        self._guided = e0.guide is not None
        self._plan = np.zeros((self.num_envs, 6, 2))  # each env's plan (guide="gramian")
        self._lean_cache = np.full((self.num_envs, 3), np.nan)
        self._guide_args = e0.guide_args()

    def _load(self, i: int) -> None:
        super()._load(i)
        env = self.envs[i]
        self._target[i] = env.target
        self._start[i] = env.start
        self._horizon[i] = env.horizon
        self._plan[i] = env.plan
        self._lean_cache[i] = np.nan  # as the template's at its reset

    def templates_changed(self) -> None:
        super().templates_changed()
        self._guide_args = self.envs[0].guide_args()

    def settable_attrs(self) -> tuple[str, ...]:
        return (*super().settable_attrs(), "target0", "target_range")

    def _checked_attr(self, name: str, value: Any) -> Any:
        if name == "target0":
            return check_vector("target0 (P2, m)", value, 2, minimum=None)
        if name == "target_range" and value is not None:
            return check_positive("target_range", value)
        return value

    def _advance(self, active, a):
        status, nsub = self._physics(active, a * self.action_scale)
        terms, reward, codes, success = self._outputs()
        final = np.zeros(self.num_envs, dtype=np.bool_)
        if self._guided:
            disk_task.guided_p2p_outcome_batch(
                self._model, self._Y, self._torque, self._P, status, self._t, self._horizon,
                a, self._target, self._plan, self._task_args, self._guide_args,
                self._lean_cache, active, self._obs, terms, reward, codes, success, final)
        else:
            disk_task.p2p_outcome_batch(self._model, self._Y, self._torque, self._P, status,
                                        self._t, self._horizon, a, self._target, self._start,
                                        self._task_args, active, self._obs, terms, reward,
                                        codes, success, final)
        truncated = (codes == 0) & (self._t >= self._horizon - 1e-9)
        return self._result(active, nsub, reward, codes, truncated, terms, success, final)


class CraneTransportVectorEnv(_BatchedVectorEnv):
    """N :class:`~nonholo_envs.envs.CraneTransportEnv` batched (``vector_entry_point`` of
    ``nonholo/CraneTransport-v0``); same kwargs and semantics, see the module doc."""

    env_class = CraneTransportEnv
    n_state = 8

    def __init__(self, num_envs: int = 1, **kwargs: Any) -> None:
        super().__init__(num_envs, **kwargs)
        self._v_held = np.zeros((self.num_envs, 2))
        self._x_f = np.zeros(self.num_envs)  # each env's goal this episode
        self._violations = np.zeros(self.num_envs, dtype=np.int64)
        self._theta_range = np.zeros((self.num_envs, 2))
        self._params: list = [None] * self.num_envs  # the CraneParams of each row of _P
        self._near_thesis = self._fast_resets()

    def _load(self, i: int) -> None:
        super()._load(i)
        env = self.envs[i]
        state = env.episode_state()
        self._v_held[i] = state["v_held"]
        self._violations[i] = state["violations"]
        self._x_f[i] = state["x_f"]

    def _new_plant(self, i: int) -> None:
        self._row_params(i, self.envs[i].plant.params)

    def _row_params(self, i: int, params) -> None:
        """Row i's plant is now ``params``: what the batch derives from them per env."""
        self._params[i] = params
        self._theta_range[i] = (params.theta_s, params.theta_o)

    def _reset_ended(self, idx: np.ndarray, infos: dict[str, Any]) -> dict[str, Any]:
        """Autoreset, batched where a template's ``reset()`` would draw a "near_thesis"
        start: each env draws from its own ``np_random`` what the template's reset draws, in
        its order (the randomised plant, the start's two normals, the goal x_f), then state,
        plant rows, observation and infos are set for all of them at once (the templates,
        which the batch never steps, are left as they are).  Other templates reset
        themselves."""
        near = self._near_thesis[idx]
        if not np.all(near):
            infos = super()._reset_ended(idx[~near], infos)
        fast = idx[near].tolist()
        if not fast:
            return infos
        rows = np.array(fast)
        z = np.empty((len(fast), 2))
        params = []
        for k, i in enumerate(fast):
            env = self.envs[i]
            rng = env.np_random
            p = randomized_params(env.base_params, env.randomize, rng)
            z[k] = rng.standard_normal(2)
            if env.x_f_range is not None:  # (the template's x_f follows: get_attr reads it)
                self._x_f[i] = env.x_f = uniform(rng, *env.x_f_range)
            if p is not self._params[i]:  # a new plant: its row of the kernels' parameters
                self._plants[i] = None  # (so that a template's reset reloads its own)
                self._P[i] = p.as_array()
                self._row_params(i, p)
            params.append(p)
        self._Y[rows] = 0.0
        self._Y[rows, 1], self._Y[rows, 2] = near_thesis_start(z, self.envs[0].start_std)
        self._t[rows] = 0.0
        self._elapsed[rows] = 0
        self._torque[rows] = 0.0
        self._v_held[rows] = 0.0
        self._violations[rows] = 0
        crane_task.observe_batch(self._Y, self._v_held, self._t, self._x_f,
                                 self._task_args, rows, self._obs)
        self._add_info_column(infos, "time", rows, np.zeros(len(fast)))
        self._add_info_column(infos, "torque", rows, np.zeros((len(fast), 2)))
        self._add_info_column(infos, "params", rows, params)
        return infos

    def _fast_resets(self) -> np.ndarray:
        """Which templates' ``reset()`` :meth:`_reset_ended` may do for them in batch (those
        that draw a "near_thesis" start as env 0 does)."""
        e0 = self.envs[0]
        return np.array([type(env) is CraneTransportEnv and env.start_std == e0.start_std
                         and env.model == e0.model for env in self.envs])

    def templates_changed(self) -> None:
        super().templates_changed()
        self._near_thesis = self._fast_resets()

    def _advance(self, active, a):
        n = self.num_envs
        phys = a * self.action_scale
        lanes = has_lanes(self._model, self._nominal_model)
        kernel = crane_step_lanes if lanes else _crane_step_batch
        status, nsub = self._integrate(kernel, active, phys, np.zeros((n, 0)), CRANE_SUBSTEP)
        ok = active & (status == stepping.OK)
        if self._mode == stepping.CRANE_V:
            self._v_held[ok] = phys[ok]
        terms = np.zeros((n, len(crane_task.TERMS)))
        reward = np.zeros(n)
        codes = np.zeros(n, dtype=np.int64)
        truncated, in_af, success = (np.zeros(n, dtype=np.bool_) for _ in range(3))
        crane_task.outcome_batch(self._Y, status, self._t, self._v_held, self._x_f,
                                 self._theta_range, self._violations, self._task_args, active,
                                 self._obs, terms, reward, codes, truncated, in_af, success)
        info = self._step_info(active, nsub, codes, crane_task.TERMINATIONS)
        info["cost"] = (terms[:, 0].copy(), active.copy())
        info["violations"] = (self._violations.copy(), active.copy())
        for j, key in enumerate(crane_task.TERMS[1:], start=1):
            info[key] = (terms[:, j].copy(), active.copy())
        info["in_terminal_set"] = (in_af, active.copy())
        info["is_success"] = (success, active.copy())
        return {"reward": reward, "terminated": codes != 0, "truncated": truncated,
                "info": info}
