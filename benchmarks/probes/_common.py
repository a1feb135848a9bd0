"""What the probe scripts of this folder share (experiments, not part of the package)."""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.vec_env import VecEnv, VecNormalize

from agents import compare
from agents.train import algo_kwargs, load_hyperparams, make_vec_env


class NormalisedPolicy:
    """A model acting on observations normalised with its training statistics, in the
    ``predict`` interface that ``agents.compare.evaluate`` calls."""

    def __init__(self, model, venv: VecNormalize) -> None:
        self.model, self.venv = model, venv

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        action, state = self.model.predict(self.venv.normalize_obs(observation[None]),
                                           deterministic=deterministic)
        return action[0], state


def tuning_episodes(env_id: str, action_mode: str, model, venv: VecNormalize, episodes: int,
                    keys: tuple[str, ...], base: int = 9000) -> tuple[list, dict]:
    """``agents.compare.evaluate``'s records of the model (deterministic) on the tuning
    episodes ``base, base + 1, ...``, and the metrics ``keys`` of them as arrays (NaN where
    a record lacks one)."""
    env = gym.make(env_id, action_mode=action_mode)
    records = compare.evaluate(NormalisedPolicy(model, venv), env,
                               range(base, base + episodes), record_traces=False,
                               what="tuning episodes")
    return records, {key: np.array([r.metrics.get(key, np.nan) for r in records], dtype=float)
                     for key in keys}


def train_ppo(env_id: str, action_mode: str, seed: int, steps: float, eval_every: float,
              out: str, wrap: Callable[[VecEnv, dict], VecEnv],
              evaluate: Callable[[PPO, VecNormalize, int], dict]) -> None:
    """PPO with the recipe of ``agents/hyperparams/ppo.yml`` on the batched env (what
    ``nonholo train`` uses), the training reward shaped by ``wrap(venv, env_kwargs)``.
    Every ``eval_every`` steps it prints ``evaluate(model, venv, 20)`` (20 tuning episodes)
    and saves ``OUT.zip``, ``OUT_vecnorm.pkl`` and ``OUT.json``; at the end it prints
    ``evaluate(model, venv, 50)``."""
    torch.set_num_threads(1)
    hp = load_hyperparams("ppo", env_id)
    env_kwargs = {**hp.get("env_kwargs", {}), "action_mode": action_mode}
    base = make_vec_env(env_id, hp["n_envs"], seed, env_kwargs)
    venv = VecNormalize(wrap(base, env_kwargs), norm_obs=True, norm_reward=False)
    model = PPO(hp.get("policy", "MlpPolicy"), venv, seed=seed, device="cpu",
                **algo_kwargs(hp))
    t0, done, every = time.time(), 0, int(eval_every)
    while done < int(steps):
        model.learn(every, reset_num_timesteps=False)
        done += every
        venv.training = False
        figures = evaluate(model, venv, 20)
        venv.training = True
        print(done, figures, round(time.time() - t0), flush=True)
        model.save(out + ".zip")
        venv.save(out + "_vecnorm.pkl")
        Path(out + ".json").write_text(json.dumps({"steps": done, **figures}))
    venv.training = False
    print("final, 50 tuning episodes:", evaluate(model, venv, 50), flush=True)


def add_run_arguments(parser, steps: float, eval_every: float) -> None:
    """The options every probe takes: action mode, budget, evaluation period, seed, output."""
    parser.add_argument("--action-mode", choices=("torque", "u", "nu"), default="torque")
    parser.add_argument("--steps", type=float, default=steps, help="env steps")
    parser.add_argument("--eval-every", type=float, default=eval_every,
                        help="env steps between figures")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", required=True,
                        help="prefix of OUT.zip, OUT_vecnorm.pkl, OUT.json")
