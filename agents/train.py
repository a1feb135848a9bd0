"""Stable-Baselines3 training on the nonholo environments (``nonholo train``).

Hyperparameters live in rl-zoo3's YAML format, ``agents/hyperparams/{ppo,sac}.yml`` keyed by
env id, so the same files drive ``python -m rl_zoo3.train --algo ppo --env
nonholo/DiskTrack-v0 --gym-packages nonholo_envs -conf agents/hyperparams/ppo.yml``.

A run directory holds ``model.zip`` and ``vecnormalize.pkl`` (observation statistics, saved
with every checkpoint), ``checkpoints/``, ``best/`` (by the evaluation on separately seeded
envs), ``tb/`` (TensorBoard) and ``run.json`` (the exact command, versions, seed, timesteps,
wall time).  Ctrl-C saves the model and its statistics before exiting.
"""

from __future__ import annotations

import ast
import json
import platform
import shlex
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from agents.policies import stats_path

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


def algo_kwargs(hp: dict[str, Any]) -> dict[str, Any]:
    """The algorithm's constructor arguments from an rl-zoo3 entry (strings evaluated as
    rl-zoo3 does: ``policy_kwargs`` as a Python expression, ``lin_X`` as a linear schedule)."""
    kwargs = {k: v for k, v in hp.items() if k not in _ZOO_KEYS}
    for key in ("policy_kwargs",):
        if isinstance(kwargs.get(key), str):  # rl-zoo3's convention: a Python expression
            import torch
            from torch import nn

            kwargs[key] = eval(kwargs[key], {"nn": nn, "th": torch, "dict": dict})
    for key in ("learning_rate", "clip_range"):  # rl-zoo3's "lin_0.001" schedules
        val = kwargs.get(key)
        if isinstance(val, str) and val.startswith("lin_"):
            start = float(val[4:])
            kwargs[key] = lambda progress, s=start: progress * s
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


def train(env_id: str, algo: str = "ppo", out: str | Path = "runs/run", *,
          action_mode: str | None = None, timesteps: int | None = None, seed: int = 0,
          n_envs: int | None = None, env_kwargs: dict[str, Any] | None = None,
          conf: str | Path | None = None, hyperparams: dict[str, Any] | None = None,
          residual: str | None = None,
          residual_scale: float = 0.3, resume: str | Path | None = None,
          eval_freq: int = 20_000, eval_episodes: int = 5, checkpoint_freq: int = 50_000,
          progress_bar: bool = True, command: str | None = None, verbose: int = 0,
          vec_env: str = "batched") -> Path:
    """Train ``algo`` on ``env_id`` and write the run directory ``out`` (see the module doc).

    ``conf`` is the rl-zoo3 YAML file (default ``agents/hyperparams/ALGO.yml``) and
    ``hyperparams`` overrides its entries (rl-zoo3's ``--hyperparams``).
    ``action_mode`` and ``env_kwargs`` override the YAML's ``env_kwargs``; ``residual`` names
    an analytic controller ("thesis" or "lean") whose action the agent's is added to
    (:class:`agents.residual.ResidualAction`); ``resume`` is a checkpoint ``.zip`` whose step
    count the run continues; ``vec_env`` is "batched" (default) or "dummy"
    (:func:`make_vec_env`).  Returns the run directory.
    """
    import torch
    from stable_baselines3 import PPO, SAC
    from stable_baselines3.common.callbacks import (
        CallbackList,
        CheckpointCallback,
        EvalCallback,
    )
    from stable_baselines3.common.vec_env import VecNormalize

    hp = load_hyperparams(algo, env_id, conf)
    hp.update(hyperparams or {})
    kwargs = dict(hp.get("env_kwargs") or {})
    kwargs.update(env_kwargs or {})
    if action_mode is not None:
        kwargs["action_mode"] = action_mode
    n_envs = int(n_envs or hp.get("n_envs", 1))
    timesteps = int(timesteps or float(hp["n_timesteps"]))
    if timesteps <= 0 or n_envs <= 0:
        raise ValueError("timesteps and n_envs must be > 0")
    wrapper_kwargs = {"controller": residual, "scale": residual_scale} if residual else None
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    torch.set_num_threads(1)

    venv = make_vec_env(env_id, n_envs, seed, kwargs, wrapper_kwargs, vec_env)
    eval_venv = make_vec_env(env_id, 1, seed + 10_000, kwargs, wrapper_kwargs, vec_env)
    normalize = hp.get("normalize", False)
    norm_kwargs = eval(normalize, {"dict": dict}) if isinstance(normalize, str) else {}
    cls = {"ppo": PPO, "sac": SAC}[algo]
    if resume is not None:
        resume = Path(resume)
        stats = stats_path(resume)
        if normalize:
            venv = VecNormalize.load(str(stats), venv)
            eval_venv = VecNormalize.load(str(stats), eval_venv)
        model = cls.load(str(resume), env=venv, tensorboard_log=str(out / "tb"),
                         device="cpu")
    else:
        if normalize:
            venv = VecNormalize(venv, **norm_kwargs)
            eval_venv = VecNormalize(eval_venv, **norm_kwargs)
        model = cls(hp.get("policy", "MlpPolicy"), venv, seed=seed, device="cpu",
                    tensorboard_log=str(out / "tb"), verbose=verbose, **algo_kwargs(hp))
    if normalize:
        eval_venv.training = False
        eval_venv.norm_reward = False
    callbacks = CallbackList([
        CheckpointCallback(max(checkpoint_freq // n_envs, 1), str(out / "checkpoints"),
                           name_prefix="model", save_vecnormalize=bool(normalize)),
        EvalCallback(eval_venv, n_eval_episodes=eval_episodes,
                     eval_freq=max(eval_freq // n_envs, 1), best_model_save_path=str(out / "best"),
                     log_path=str(out / "eval"), deterministic=True, verbose=0),
    ])
    start_steps = model.num_timesteps
    t0 = time.time()
    interrupted = False
    try:
        model.learn(total_timesteps=timesteps, callback=callbacks, progress_bar=progress_bar,
                    reset_num_timesteps=resume is None, tb_log_name=algo)
    except KeyboardInterrupt:
        interrupted = True
        print("interrupted: saving the model", file=sys.stderr)
    wall = time.time() - t0
    model.save(str(out / "model.zip"))
    if normalize:
        venv.save(str(out / "vecnormalize.pkl"))
    record = {
        "command": command or " ".join(shlex.quote(a) for a in sys.argv),
        "env_id": env_id, "algo": algo, "env_kwargs": _jsonable(kwargs), "seed": seed,
        "n_envs": n_envs, "vec_env": "dummy" if wrapper_kwargs else vec_env,
        "timesteps": int(model.num_timesteps),
        "timesteps_this_run": int(model.num_timesteps - start_steps),
        "wall_time_s": round(wall, 1), "interrupted": interrupted,
        "residual": wrapper_kwargs, "resumed_from": str(resume) if resume else None,
        "normalize": bool(normalize), "hyperparams": _jsonable(hp), "versions": run_versions(),
    }
    (out / "run.json").write_text(json.dumps(record, indent=2) + "\n")
    venv.close()
    eval_venv.close()
    return out


def _jsonable(obj):
    return json.loads(json.dumps(obj, default=repr))
