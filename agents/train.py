"""Stable-Baselines3 training on the nonholo environments (``nonholo train``).

Hyperparameters live in rl-zoo3's YAML format, ``agents/hyperparams/{ppo,sac}.yml`` keyed by
env id, so the same files drive ``python -m rl_zoo3.train --algo ppo --env
nonholo/DiskTrack-v0 --gym-packages nonholo_envs -conf agents/hyperparams/ppo.yml``.

A run folder is rl-zoo3's (:mod:`agents.layout`): ``ENV_NAME.zip`` with its statistics and
rl-zoo3's configuration in ``ENV_NAME/``, ``best_model.zip`` (by the evaluation on separately
seeded envs) and ``rl_model_N_steps.zip`` checkpoints, each with its statistics beside it,
``evaluations.npz``, ``tb/`` (TensorBoard) and ``run.json`` (the exact command, versions,
seed, timesteps, wall time, status).  SIGTERM, Ctrl-C and exceptions save the run first.
"""

from __future__ import annotations

import ast
import platform
import shlex
import signal
import sys
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np

from agents import layout
from agents._io import jsonable, write_json
from agents.layout import latest_model, model_steps, read_run, stats_path
from agents.policies import checked_stats_path
from nonholo_envs._extras import require

HYPERPARAMS_DIR = Path(__file__).resolve().parent / "hyperparams"
ALGOS = ("ppo", "sac")

#: rl-zoo3 keys that are not constructor arguments of the algorithm
_ZOO_KEYS = ("n_envs", "n_timesteps", "normalize", "env_kwargs", "policy")


def parse_key_values(items: list[str] | None) -> dict[str, Any]:
    """``["action_mode:nu", "n_steps:512"]`` -> dict (rl-zoo3's ``key:value`` arguments)."""
    out: dict[str, Any] = {}
    for item in items or []:
        key, sep, value = item.partition(":")
        if not sep or not key:
            raise ValueError(f"env kwarg {item!r} must look like key:value")
        try:
            out[key] = ast.literal_eval(value)
        except (ValueError, SyntaxError):
            out[key] = value
    return out


def load_hyperparams(algo: str, env_id: str, path: str | Path | None = None) -> dict[str, Any]:
    """The rl-zoo3 entry for ``env_id`` in ``path`` (default ``agents/hyperparams/ALGO.yml``)."""
    import yaml

    if algo not in ALGOS:
        raise ValueError(f"unknown algo {algo!r}; allowed: {', '.join(ALGOS)}")
    path = Path(path) if path else HYPERPARAMS_DIR / f"{algo}.yml"
    table = yaml.safe_load(path.read_text())
    if env_id not in table:
        raise ValueError(f"no {algo} hyperparameters for {env_id!r} in {path}; "
                         f"available: {', '.join(table)}")
    return dict(table[env_id])


#: the names a hyperparameter expression may use (rl-zoo3's convention for ``policy_kwargs``
#: and ``normalize``), evaluated with no builtins and no attribute starting with "_"
_EXPR_NAMES = ("nn", "th", "dict", "list", "tuple", "float", "int", "bool", "True", "False",
               "None")


def safe_eval(text: str, key: str) -> Any:
    """A hyperparameter string such as ``"dict(net_arch=[256, 256], activation_fn=nn.Tanh)"``
    evaluated as rl-zoo3 does, but only from literals, calls and the names of
    :data:`_EXPR_NAMES` (a YAML file from elsewhere cannot run code through it)."""
    import torch
    from torch import nn

    try:
        tree = ast.parse(text, mode="eval")
    except SyntaxError as err:
        raise ValueError(f"hyperparameter {key}={text!r} is not a Python expression: "
                         f"{err.msg}") from None
    allowed = (ast.Expression, ast.Call, ast.Name, ast.Attribute, ast.Constant, ast.Dict,
               ast.List, ast.Tuple, ast.keyword, ast.Load, ast.UnaryOp, ast.USub, ast.UAdd)
    for node in ast.walk(tree):
        bad = (not isinstance(node, allowed)
               or (isinstance(node, ast.Name) and node.id not in _EXPR_NAMES)
               or (isinstance(node, ast.Attribute) and node.attr.startswith("_")))
        if bad:
            raise ValueError(f"hyperparameter {key}={text!r}: only literals, calls and the "
                             f"names {', '.join(_EXPR_NAMES)} (and their public attributes) "
                             f"are allowed")
    scope = {"__builtins__": {}, "nn": nn, "th": torch, "dict": dict, "list": list,
             "tuple": tuple, "float": float, "int": int, "bool": bool}
    return eval(compile(tree, key, "eval"), scope)  # noqa: S307 - checked above


def expression(value: Any, key: str) -> str:
    """The inverse of :func:`safe_eval`: ``value`` (literals, dicts, lists, tuples and torch
    classes such as ``nn.Tanh``) as the expression rl-zoo3 writes in its YAML, e.g.
    ``"dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), activation_fn=nn.Tanh)"``."""
    import torch
    from torch import nn

    if isinstance(value, dict):
        if not all(isinstance(k, str) and k.isidentifier() for k in value):
            raise ValueError(f"hyperparameter {key}: dict keys must be names, got {value!r}")
        return "dict(" + ", ".join(f"{k}={expression(v, key)}" for k, v in value.items()) + ")"
    if isinstance(value, (list, tuple)):
        items = ", ".join(expression(v, key) for v in value)
        if isinstance(value, list):
            return f"[{items}]"
        return f"({items},)" if len(value) == 1 else f"({items})"
    if value is None or isinstance(value, (bool, int, float, str)):
        return repr(value)
    for prefix, module in (("nn", nn), ("th.optim", torch.optim)):
        if isinstance(value, type) and getattr(module, value.__name__, None) is value:
            return f"{prefix}.{value.__name__}"
    raise ValueError(f"hyperparameter {key}: {value!r} cannot be written as an expression; "
                     f"allowed: literals, dict, list, tuple, torch.nn and torch.optim classes")


def linear_schedule(start: float):
    """rl-zoo3's ``lin_X``: X times the progress remaining, never below 0 (the last rollout
    of a run overshoots the requested total, where SB3's progress goes negative)."""
    def schedule(progress_remaining: float) -> float:
        return max(progress_remaining, 0.0) * start

    return schedule


def algo_kwargs(hp: dict[str, Any]) -> dict[str, Any]:
    """The algorithm's constructor arguments from an rl-zoo3 entry (strings evaluated as
    rl-zoo3 does, safely: ``policy_kwargs`` as an expression (:func:`safe_eval`), ``lin_X`` as
    a linear schedule (:func:`linear_schedule`))."""
    kwargs = {k: v for k, v in hp.items() if k not in _ZOO_KEYS}
    if isinstance(kwargs.get("policy_kwargs"), str):
        kwargs["policy_kwargs"] = safe_eval(kwargs["policy_kwargs"], "policy_kwargs")
    for key in ("learning_rate", "clip_range"):  # rl-zoo3's "lin_0.001" schedules
        val = kwargs.get(key)
        if isinstance(val, str) and val.startswith("lin_"):
            try:
                kwargs[key] = linear_schedule(float(val[4:]))
            except ValueError:
                raise ValueError(f"hyperparameter {key}={val!r}: expected lin_<number>, "
                                 f"e.g. lin_1e-3") from None
    return kwargs


def make_vec_env(env_id: str, n_envs: int, seed: int, env_kwargs: dict[str, Any],
                 wrapper_kwargs: dict[str, Any] | None = None, vec_env: str = "batched"):
    """The training VecEnv: ``n_envs`` envs seeded ``seed, seed + 1, ...``, monitored.

    ``vec_env="batched"`` (default): :class:`nonholo_envs.envs.sb3_vec_env.SB3VecEnv`, all envs
    stepped in one compiled call; ``"dummy"``: SB3's ``DummyVecEnv`` of ``gym.make`` envs.
    Residual learning (``wrapper_kwargs``: each env wrapped in
    :class:`agents.residual.ResidualAction`) uses ``"dummy"``.
    """
    import gymnasium as gym
    from stable_baselines3.common.env_util import make_vec_env as sb3_make_vec_env

    import nonholo_envs  # noqa: F401

    if vec_env not in ("batched", "dummy"):
        raise ValueError(f"vec_env must be 'batched' or 'dummy', got {vec_env!r}")
    if vec_env == "batched" and not wrapper_kwargs:
        from nonholo_envs.envs.sb3_vec_env import make_sb3_vec_env

        return make_sb3_vec_env(env_id, n_envs, seed, env_kwargs)
    wrapper = None
    if wrapper_kwargs:
        from agents.residual import ResidualAction

        def wrapper(env: gym.Env) -> gym.Env:
            return ResidualAction(env, **wrapper_kwargs)

    return sb3_make_vec_env(env_id, n_envs=n_envs, seed=seed, env_kwargs=env_kwargs,
                            wrapper_class=wrapper)


def run_versions() -> dict[str, str]:
    """Versions recorded in ``run.json``."""
    import gymnasium
    import stable_baselines3
    import torch

    import nonholo_envs

    return {"python": platform.python_version(), "numpy": np.__version__,
            "torch": torch.__version__, "gymnasium": gymnasium.__version__,
            "stable_baselines3": stable_baselines3.__version__,
            "nonholo_envs": getattr(nonholo_envs, "__version__", "0")}


def run_dir_of(model: Path) -> Path:
    """The run folder a model file belongs to (its directory: :mod:`agents.layout`)."""
    return Path(model).parent


def prepare_run_dir(out: Path, continuing: bool, overwrite: bool) -> None:
    """Refuse to train into a directory that holds another run, unless ``overwrite`` (which
    removes that run's files: :func:`agents.layout.clear_run`) or the run is the one being
    resumed."""
    held = [p.name for p in layout.run_files(out)]
    if held and not continuing:
        if not overwrite:
            raise ValueError(f"{out} already holds a training run ({', '.join(held)}): pass "
                             f"--resume {out} to continue it, --overwrite to replace it, or "
                             f"another --out")
        layout.clear_run(out)
    out.mkdir(parents=True, exist_ok=True)


class _StopOnSignal:
    """SIGTERM and SIGINT (what a scheduler, Ray or Ctrl-C sends) ask ``learn`` to stop at the
    next env step, so the run is saved whole; a second signal interrupts at once."""

    def __init__(self) -> None:
        self.requested: str | None = None
        self._old: dict[int, Any] = {}

    def __enter__(self) -> _StopOnSignal:
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGTERM, signal.SIGINT):
                self._old[sig] = signal.signal(sig, self._handle)
        return self

    def _handle(self, signum, frame) -> None:
        if self.requested is not None:
            raise KeyboardInterrupt
        self.requested = signal.Signals(signum).name
        print(f"{self.requested}: saving the run at the next step (again to stop at once)",
              file=sys.stderr, flush=True)

    def __exit__(self, *exc) -> None:
        for sig, old in self._old.items():
            signal.signal(sig, old)


def _stop_callback(stopper: _StopOnSignal, on_policy: bool):
    """The callback that stops ``learn`` when ``stopper`` asks, and records the last rollout
    boundary: an on-policy model stopped mid-rollout is saved with the step count it was
    trained on, so that ``--resume`` ends where an uninterrupted run ends."""
    from stable_baselines3.common.callbacks import BaseCallback

    class StopOnSignal(BaseCallback):
        boundary = 0

        def _on_training_start(self) -> None:
            self.boundary = self.model.num_timesteps

        def _on_rollout_start(self) -> None:
            if on_policy:
                self.boundary = self.model.num_timesteps

        def _on_step(self) -> bool:
            return stopper.requested is None

    return StopOnSignal()


def _record_callback(out: Path, record: dict[str, Any], every: int, start_steps: int):
    """The callback that brings the run record's ``timesteps`` and ``wall_time_s`` up to
    date at each checkpoint (every ``every`` calls, after the checkpoint callback) and
    records the wall time of each checkpoint (``checkpoint_wall_times``, by step count): a
    run resumed from a checkpoint, even of a run killed before its final record, counts the
    wall time its model took to train."""
    from stable_baselines3.common.callbacks import BaseCallback

    base = float(record["wall_time_s"])

    class RecordProgress(BaseCallback):
        def _on_training_start(self) -> None:
            self.t0 = time.time()

        def _on_step(self) -> bool:
            if self.n_calls % every == 0:
                elapsed = time.time() - self.t0
                steps = int(self.model.num_timesteps)
                record.update({"timesteps": steps, "timesteps_this_run": steps - start_steps,
                               "wall_time_s": round(base + elapsed, 1),
                               "wall_time_this_run_s": round(elapsed, 1)})
                record["checkpoint_wall_times"][str(steps)] = record["wall_time_s"]
                _write_record(out, record)
            return True

    return RecordProgress()


#: info keys summed over an episode and logged as ``env/episode_<key>`` (the reward terms and
#: the safe-RL cost of every task)
EPISODE_SUMS = ("reward_track", "reward_lean", "reward_progress", "reward_closeness",
                "reward_terminal", "penalty_rotor", "cost")
#: info keys logged at an episode's last step as ``env/final_<key>``
EPISODE_FINALS = ("tracking_error", "distance", "violations")


def _env_scalars_callback(task_spec):
    """A callback that logs what the envs report to TensorBoard, besides SB3's ``rollout/``
    scalars, averaged between dumps: per finished episode ``env/success_rate``,
    ``env/termination/REASON`` (the share of episodes ended by each reason, ``time_limit``
    for truncation), the sums of the reward terms and of the cost (:data:`EPISODE_SUMS`),
    final errors (:data:`EPISODE_FINALS`) and the episode's peak rotor speed
    (``env/episode_peak_rotor_speed``, rad/s, disk tasks); per step ``env/substeps``."""
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.vec_env import VecNormalize

    rotors = [n for n in ("alpha1_dot", "alpha2_dot") if n in task_spec.observation.names]

    class EnvScalars(BaseCallback):
        def _on_training_start(self) -> None:
            n = self.training_env.num_envs
            env = self.training_env  # the statistics wrapper, if any: its raw observations
            while not isinstance(env, VecNormalize) and hasattr(env, "venv"):
                env = env.venv
            self.normalizer = env if isinstance(env, VecNormalize) else None
            self.sums = {key: np.zeros(n) for key in EPISODE_SUMS}
            self.peak = np.zeros(n)
            self.reasons: set[str] = set()

        def _on_step(self) -> bool:
            infos, dones = self.locals["infos"], self.locals["dones"]
            n = len(infos)
            for key in self.sums:  # vectorised over the envs: a few us per step
                if key in infos[0]:
                    self.sums[key] += np.fromiter((inf[key] for inf in infos), float, n)
            if "substeps" in infos[0]:
                self.logger.record_mean("env/substeps", float(np.mean(
                    np.fromiter((inf["substeps"] for inf in infos), float, n))))
            if rotors:
                obs = (self.normalizer.get_original_obs() if self.normalizer is not None
                       else self.locals["new_obs"])
                speed = np.max(np.abs([task_spec.observation.value(obs, r) for r in rotors]),
                               axis=0)
                self.peak = np.maximum(self.peak, speed)
            for i in np.flatnonzero(dones):
                info = infos[i]
                self.logger.record_mean("env/success_rate", float(info.get("is_success", 0)))
                reason = info.get("termination") or (
                    "time_limit" if info.get("TimeLimit.truncated") else "other")
                self.reasons.add(reason)
                for seen in self.reasons:  # a share: 0 for the reasons this episode missed
                    self.logger.record_mean(f"env/termination/{seen}", float(seen == reason))
                for key, sums in self.sums.items():
                    if key in info:
                        self.logger.record_mean(f"env/episode_{key}", float(sums[i]))
                    sums[i] = 0.0
                for key in EPISODE_FINALS:
                    if key in info:
                        self.logger.record_mean(f"env/final_{key}", float(info[key]))
                if rotors:
                    self.logger.record_mean("env/episode_peak_rotor_speed", float(self.peak[i]))
                    self.peak[i] = 0.0
            return True

    return EnvScalars()


def _save_best_files(venv, out: Path, record: dict[str, Any]):
    """A callback (EvalCallback's ``callback_on_new_best``) that writes the statistics of
    ``best_model.zip`` beside it and its step count (``best_timesteps``) into the run record,
    so that it loads on its own."""
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.vec_env import VecNormalize

    class SaveBeside(BaseCallback):
        def _on_step(self) -> bool:
            if isinstance(venv, VecNormalize):
                venv.save(str(stats_path(out / layout.BEST_MODEL)))
            record["best_timesteps"] = int(self.model.num_timesteps)
            write_json(out / layout.RUN_RECORD, record)
            return True

    return SaveBeside()


def _restore_evaluations(callback, path: Path) -> None:
    """Give a resumed run's EvalCallback the evaluations so far (``evaluations.npz``), so
    that it appends to them and ``best_model.zip`` is replaced only by a better model."""
    if not path.exists():
        return
    data = np.load(path)
    callback.evaluations_timesteps = [int(t) for t in data["timesteps"]]
    callback.evaluations_results = [list(r) for r in data["results"]]
    callback.evaluations_length = [list(r) for r in data["ep_lengths"]]
    if "successes" in data:
        callback.evaluations_successes = [list(r) for r in data["successes"]]
    if len(data["results"]):
        callback.best_mean_reward = float(np.max(np.mean(data["results"], axis=1)))


def train(env_id: str, algo: str = "ppo", out: str | Path | None = None, *,
          folder: str | Path = "logs",
          action_mode: str | None = None, timesteps: int | None = None, seed: int = 0,
          n_envs: int | None = None, env_kwargs: dict[str, Any] | None = None,
          conf: str | Path | None = None, hyperparams: dict[str, Any] | None = None,
          residual: str | None = None,
          residual_scale: float = 0.3, resume: str | Path | None = None,
          pretrained: str | Path | None = None, overwrite: bool = False,
          eval_freq: int | None = None, eval_episodes: int | None = None,
          checkpoint_freq: int | None = None, progress_bar: bool = True,
          command: str | None = None, verbose: int = 0, vec_env: str = "batched") -> Path:
    """Train ``algo`` on ``env_id`` and write the run folder ``out`` (see the module doc;
    None: rl-zoo3's next experiment folder ``FOLDER/ALGO/ENV_NAME_ID``,
    :func:`agents.layout.next_run_dir`, or the resumed run's folder).

    ``conf`` is the rl-zoo3 YAML file (default ``agents/hyperparams/ALGO.yml``) and
    ``hyperparams`` overrides its entries (rl-zoo3's ``--hyperparams``).
    ``action_mode`` and ``env_kwargs`` override the YAML's ``env_kwargs``; ``residual`` names
    an analytic controller ("thesis" or "lean") whose action the agent's is added to
    (:class:`agents.residual.ResidualAction`); ``timesteps`` is the run's total (default the
    entry's ``n_timesteps``).

    ``resume`` is a run directory (its newest model: :func:`latest_model`) or a model file of
    a run: training continues from its step count up to the total, with the run's own
    hyperparameters and env kwargs (the arguments given here override them), into ``out``
    (None: the resumed run's directory); ``eval_freq`` (default 20,000 steps),
    ``eval_episodes`` (5) and ``checkpoint_freq`` (50,000) default to the resumed run's.  A
    directory that already holds a run is refused as ``out`` unless it is the one resumed or
    ``overwrite`` is set (its files are removed).

    ``pretrained`` is a run directory (its newest model) or a model file whose policy (actor,
    value network and action noise) and observation statistics start a *new* run: step 0,
    this recipe's hyperparameters, e.g. a behaviour clone with its fitted value network
    (:func:`agents.imitation.imitate`).  Its network architecture must be the recipe's; its
    observation statistics stay fixed through the run (updated by exploring states, they
    would change the inputs the network was fitted on: at learning rate 0, a clone's
    evaluation 10k steps in returned 675 with updated statistics, 958 with frozen ones).

    SIGTERM, SIGINT and exceptions never lose the run: the model, its statistics and
    ``run.json`` (``"status"``: finished, interrupted or failed) are saved, then an exception
    is re-raised.  ``vec_env`` is "batched" (default) or "dummy" (:func:`make_vec_env`).
    Returns the run directory.
    """
    require("train", "training")
    import torch
    from stable_baselines3 import PPO, SAC
    from stable_baselines3.common.callbacks import (
        CallbackList,
        CheckpointCallback,
        EvalCallback,
    )
    from stable_baselines3.common.vec_env import VecNormalize

    if algo not in ALGOS:
        raise ValueError(f"unknown algo {algo!r}; allowed: {', '.join(ALGOS)}")
    if pretrained is not None and (resume is not None or residual is not None):
        raise ValueError("--pretrained starts a new run from a policy: it goes with neither "
                         "--resume nor --residual")
    start_from, start_record = (_model_of(pretrained, env_id, algo, "to start from")
                                if pretrained is not None else (None, {}))
    prev: dict[str, Any] = {}
    if resume is not None:
        resume, prev = _model_of(resume, env_id, algo, "to resume")
    if out is None:
        out = (run_dir_of(resume) if resume is not None
               else layout.next_run_dir(folder, algo, env_id))
    out = Path(out)
    continuing = resume is not None and run_dir_of(resume).resolve() == out.resolve()
    if continuing and overwrite:
        raise ValueError("--overwrite would delete the run that --resume continues")
    if prev.get("hyperparams"):
        hp = dict(prev["hyperparams"])
    else:
        hp = load_hyperparams(algo, env_id, conf)
    hp.update(hyperparams or {})
    kwargs = dict(prev["env_kwargs"]) if "env_kwargs" in prev else dict(
        hp.get("env_kwargs") or {})
    kwargs.update(env_kwargs or {})
    if action_mode is not None:
        kwargs["action_mode"] = action_mode
    n_envs = int(n_envs if n_envs is not None else prev.get("n_envs", hp.get("n_envs", 1)))
    if timesteps is None:
        timesteps = prev.get("target_timesteps") or float(hp["n_timesteps"])
    timesteps = int(timesteps)
    if timesteps <= 0 or n_envs <= 0:
        raise ValueError(f"timesteps and n_envs must be > 0, got {timesteps} and {n_envs}")
    schedule = {"eval_freq": 20_000, "eval_episodes": 5, "checkpoint_freq": 50_000}
    for key, given in (("eval_freq", eval_freq), ("eval_episodes", eval_episodes),
                       ("checkpoint_freq", checkpoint_freq)):
        schedule[key] = int(given if given is not None else prev.get(key, schedule[key]))
        if schedule[key] <= 0:
            raise ValueError(f"{key} must be > 0, got {schedule[key]}")
    eval_freq, eval_episodes, checkpoint_freq = schedule.values()
    if residual is None and prev.get("residual"):
        residual, residual_scale = prev["residual"]["controller"], prev["residual"]["scale"]
    wrapper_kwargs = {"controller": residual, "scale": residual_scale} if residual else None
    prepare_run_dir(out, continuing, overwrite)
    torch.set_num_threads(1)

    normalize = hp.get("normalize", False)
    norm_kwargs = safe_eval(normalize, "normalize") if isinstance(normalize, str) else {}
    cls = {"ppo": PPO, "sac": SAC}[algo]
    start_steps = 0
    if resume is not None:
        stats = checked_stats_path(resume, prev)
        if normalize and stats is None:
            raise ValueError(f"{resume} has no VecNormalize statistics beside it "
                             f"({stats_path(resume).name}) and its hyperparameters normalise "
                             f"observations: nothing to resume them from")
        start_steps = model_steps(resume) if prev else 0
    train_seed = seed + start_steps  # a resumed run does not replay the first episodes
    venv = make_vec_env(env_id, n_envs, train_seed, kwargs, wrapper_kwargs, vec_env)
    eval_venv = make_vec_env(env_id, 1, seed + 10_000, kwargs, wrapper_kwargs, vec_env)
    if resume is not None:
        if normalize:
            venv = VecNormalize.load(str(stats), venv)
            eval_venv = VecNormalize.load(str(stats), eval_venv)
        model = cls.load(str(resume), env=venv, tensorboard_log=str(out / "tb"),
                         device="cpu")
        buffer = resume.with_name(layout.REPLAY_BUFFER)
        if algo == "sac" and buffer.exists() and resume == layout.final_model(
                run_dir_of(resume), env_id):
            model.load_replay_buffer(str(buffer))
    else:
        if normalize:
            venv = VecNormalize(venv, **norm_kwargs)
            eval_venv = VecNormalize(eval_venv, **norm_kwargs)
        model = cls(hp.get("policy", "MlpPolicy"), venv, seed=seed, device="cpu",
                    tensorboard_log=str(out / "tb"), verbose=verbose, **algo_kwargs(hp))
        if start_from is not None:
            _start_from(model, venv if normalize else None, start_from, start_record)
    if normalize:
        eval_venv.training = False
        eval_venv.norm_reward = False
    start_steps = int(model.num_timesteps)
    # the wall time of the steps the model starts with, from the resumed run's record: at
    # each checkpoint (``checkpoint_wall_times``), or at its end; unknown (a model of no run
    # of this kind): counted from ``wall_time_from_steps``
    known = {**prev.get("checkpoint_wall_times", {}),
             **({str(prev["timesteps"]): prev["wall_time_s"]}
                if prev.get("timesteps") and prev.get("status") != "running" else {})}
    base_wall = float(known.get(str(start_steps), 0.0)) if start_steps else 0.0
    wall_from = start_steps if start_steps and str(start_steps) not in known else 0
    record = {
        "command": command or " ".join(shlex.quote(a) for a in sys.argv),
        "env_id": env_id, "algo": algo, "env_kwargs": jsonable(kwargs), "seed": seed,
        "n_envs": n_envs, "vec_env": "dummy" if wrapper_kwargs else vec_env,
        "status": "running", "timesteps": start_steps, "target_timesteps": timesteps,
        "timesteps_this_run": 0, "wall_time_s": base_wall, "wall_time_this_run_s": 0.0,
        "wall_time_from_steps": wall_from,
        "checkpoint_wall_times": {k: v for k, v in (prev.get("checkpoint_wall_times") or {})
                                  .items() if continuing and int(k) <= start_steps},
        "interrupted": False,
        "residual": wrapper_kwargs, "resumed_from": str(resume) if resume else None,
        "pretrained": (str(start_from) if start_from is not None
                       else prev.get("pretrained") if continuing else None),
        "pretrained_training": (start_record.get("training") if start_from is not None
                                else prev.get("pretrained_training") if continuing else None),
        "normalize": bool(normalize), "hyperparams": jsonable(hp), **schedule,
        "versions": run_versions(),
    }
    if prev.get("resumed_from") and continuing:
        record["resumed_from"] = [*_as_list(prev["resumed_from"]), str(resume)]
    _write_record(out, record)
    stopper = _StopOnSignal()
    eval_cb = EvalCallback(eval_venv, n_eval_episodes=eval_episodes,
                           eval_freq=max(eval_freq // n_envs, 1),
                           best_model_save_path=str(out), log_path=str(out),
                           deterministic=True, verbose=0,
                           callback_on_new_best=_save_best_files(venv, out, record))
    _restore_evaluations(eval_cb, out / layout.EVALUATIONS)
    stop_cb = _stop_callback(stopper, on_policy=algo == "ppo")
    task_spec = venv.get_attr("task_spec")[0]
    callbacks = CallbackList([
        stop_cb,
        _env_scalars_callback(task_spec),
        CheckpointCallback(max(checkpoint_freq // n_envs, 1), str(out),
                           name_prefix=layout.CHECKPOINT_PREFIX,
                           save_vecnormalize=bool(normalize)),
        _record_callback(out, record, max(checkpoint_freq // n_envs, 1), start_steps),
        eval_cb,
    ])
    t0 = time.time()
    status, error = "finished", None
    try:
        with stopper:
            if timesteps > start_steps:
                model.learn(total_timesteps=timesteps - start_steps, callback=callbacks,
                            progress_bar=progress_bar, reset_num_timesteps=False,
                            tb_log_name=algo)
        if stopper.requested:
            status = "interrupted"
    except KeyboardInterrupt:
        status = "interrupted"
    except BaseException as err:
        status, error = "failed", f"{type(err).__name__}: {err}"
        raise
    finally:
        if status != "finished" and algo == "ppo" and model.num_timesteps > stop_cb.boundary:
            model.num_timesteps = stop_cb.boundary  # the steps the saved policy learned from
        if status != "finished":
            print(f"{status}: saving the run in {out} at {model.num_timesteps} steps "
                  f"(continue it with --resume {out})", file=sys.stderr)
        final = layout.final_model(out, env_id)
        model.save(str(final))
        if normalize:
            stats_path(final).parent.mkdir(exist_ok=True)
            venv.save(str(stats_path(final)))
        if algo == "sac" and status != "finished":
            model.save_replay_buffer(str(out / layout.REPLAY_BUFFER))
        elapsed = time.time() - t0
        record.update({"status": status, "timesteps": int(model.num_timesteps),
                       "timesteps_this_run": int(model.num_timesteps - start_steps),
                       "wall_time_s": round(base_wall + elapsed, 1),
                       "wall_time_this_run_s": round(elapsed, 1),
                       "interrupted": status != "finished"})
        if stopper.requested:
            record["signal"] = stopper.requested
        if error:
            record["error"] = error
        _write_record(out, record)
        venv.close()
        eval_venv.close()
    return out


def _model_of(given: str | Path, env_id: str, algo: str,
              what: str) -> tuple[Path, dict[str, Any]]:
    """The model file ``given`` names (a run directory: its newest model) and its run
    record, checked to be ``algo`` on ``env_id``; ``what`` ("to resume", "to start from")
    names the use in the error."""
    path = Path(given)
    if path.is_dir():
        path = latest_model(path)
    elif not path.is_file():
        raise ValueError(f"no model {what} at {given}: give a run directory or a model .zip")
    record = read_run(path)
    if record and (record.get("env_id"), record.get("algo")) != (env_id, algo):
        raise ValueError(f"{path} is a {record.get('algo')} run on {record.get('env_id')}, "
                         f"not {algo} on {env_id}")
    return path, record


def _start_from(model, venv, path: Path, record: dict[str, Any]) -> None:
    """Load the policy parameters of the model file ``path`` (its run record ``record``) into
    ``model`` and, where the run normalises observations (``venv`` a VecNormalize), its
    observation statistics."""
    import torch
    from stable_baselines3.common.save_util import load_from_zip_file

    _, params, _ = load_from_zip_file(str(path), device="cpu")
    theirs = params["policy"]
    ours = model.policy.state_dict()
    shapes = {k: tuple(v.shape) for k, v in ours.items()}
    if shapes != {k: tuple(v.shape) for k, v in theirs.items()}:
        raise ValueError(f"{path}'s network is not this recipe's (policy_kwargs net_arch): "
                         f"train it with the same architecture")
    model.policy.load_state_dict({k: torch.as_tensor(v) for k, v in theirs.items()})
    if venv is not None:
        stats = checked_stats_path(path, record)
        if stats is None:
            raise ValueError(f"{path} has no VecNormalize statistics beside it "
                             f"({stats_path(path).name}) and this recipe normalises "
                             f"observations")
        import pickle

        with open(stats, "rb") as f:
            saved = pickle.load(f)
        venv.obs_rms = saved.obs_rms
        # frozen: the statistics are part of the policy learned on them; updated by the
        # first rollouts' (exploring) states they would change what the network sees
        venv.training = False


def _write_record(out: Path, record: dict[str, Any]) -> None:
    """The run record (``run.json``, beside every model file of the run) and rl-zoo3's
    configuration files (:func:`agents.layout.write_zoo_config`)."""
    write_json(out / layout.RUN_RECORD, record)
    layout.write_zoo_config(out, record)


def _as_list(value) -> list:
    return value if isinstance(value, list) else [value]
