"""Behaviour cloning: an SB3 PPO policy network trained to imitate an analytic controller
(``nonholo imitate``).

The teacher (``thesis`` or ``lean``, :func:`agents.policies.analytic_policy`) drives seeded
episodes of the env in its mode; with probability ``noise`` per step the executed action is
perturbed (DART-style: the labels stay the teacher's actions at the visited states, so the
student also learns to recover).  The student is an SB3 ``PPO`` model with the
hyperparameter file's policy architecture, its action mean regressed onto the teacher's
actions (mean squared error, Adam) on observations normalised with the data's own statistics,
saved as ``vecnormalize.pkl``.  The result is an ordinary run directory: ``nonholo compare``,
``nonholo ship`` and ``nonholo train --resume`` take it like any other.
"""

from __future__ import annotations

import json
import shlex
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np


def collect(env, teacher, episodes: int, seed: int, noise: float, rng: np.random.Generator):
    """(observations, teacher actions, successes) over ``episodes`` seeded episodes."""
    obs_list, act_list, successes = [], [], []
    for k in range(episodes):
        obs, _ = env.reset(seed=seed + k)
        state, start = None, np.array([True])
        while True:
            action, state = teacher.predict(obs, state, start)
            start = np.array([False])
            obs_list.append(np.asarray(obs, dtype=np.float32))
            act_list.append(np.asarray(action, dtype=np.float32))
            executed = action + noise * rng.standard_normal(action.shape)
            obs, _, term, trunc, info = env.step(np.clip(executed, -1, 1).astype(np.float32))
            if term or trunc:
                successes.append(bool(info.get("is_success", False)))
                break
    return np.array(obs_list), np.array(act_list), successes


def imitate(env_id: str, teacher: str = "lean", out: str | Path = "runs/imitate", *,
            action_mode: str | None = None, episodes: int = 40, seed: int = 0,
            noise: float = 0.1, epochs: int = 40, env_kwargs: dict[str, Any] | None = None,
            command: str | None = None) -> Path:
    """Clone ``teacher`` into an SB3 PPO policy; write the run directory ``out``."""
    import gymnasium as gym
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    import nonholo_envs  # noqa: F401
    from agents.policies import analytic_policy
    from agents.train import algo_kwargs, load_hyperparams, run_versions

    if episodes <= 0 or epochs <= 0 or not (noise >= 0):
        raise ValueError("episodes and epochs must be > 0 and noise >= 0")
    hp = load_hyperparams("ppo", env_id)
    kwargs = dict(hp.get("env_kwargs") or {})
    kwargs.pop("max_tracking_error", None)  # the teacher needs no training aid
    kwargs.update(env_kwargs or {})
    if action_mode is not None:
        kwargs["action_mode"] = action_mode
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    torch.manual_seed(seed)
    torch.set_num_threads(1)
    t0 = time.time()
    env = gym.make(env_id, **kwargs)
    policy = analytic_policy(teacher, env)
    rng = np.random.default_rng(seed)
    X, Y, successes = collect(env, policy, episodes, seed, noise, rng)

    venv = VecNormalize(DummyVecEnv([lambda: gym.make(env_id, **kwargs)]), norm_reward=False)
    venv.obs_rms.mean = X.mean(axis=0).astype(np.float64)
    venv.obs_rms.var = X.var(axis=0).astype(np.float64) + 1e-6
    venv.obs_rms.count = float(len(X))
    ppo_kwargs = algo_kwargs(hp)
    ppo_kwargs["policy_kwargs"] = {**ppo_kwargs.get("policy_kwargs", {}), "log_std_init": -3.0}
    model = PPO(hp.get("policy", "MlpPolicy"), venv, seed=seed, device="cpu", **ppo_kwargs)
    Xn = torch.as_tensor(np.clip((X - venv.obs_rms.mean) / np.sqrt(venv.obs_rms.var + 1e-8),
                                 -10, 10), dtype=torch.float32)
    Yt = torch.as_tensor(Y, dtype=torch.float32)
    pol = model.policy
    opt = torch.optim.Adam(pol.parameters(), lr=1e-3)
    n = len(Xn)
    losses = []
    for _ in range(epochs):
        perm = torch.randperm(n)
        total = 0.0
        for b in range(0, n, 256):
            idx = perm[b:b + 256]
            mean = pol.action_net(pol.mlp_extractor.forward_actor(pol.extract_features(
                Xn[idx], pol.pi_features_extractor)))
            loss = torch.mean((mean - Yt[idx]) ** 2)
            opt.zero_grad()
            loss.backward()
            opt.step()
            total += float(loss.detach()) * len(idx)
        losses.append(total / n)
    wall = time.time() - t0
    model.save(str(out / "model.zip"))
    venv.save(str(out / "vecnormalize.pkl"))
    record = {
        "command": command or " ".join(shlex.quote(a) for a in sys.argv),
        "env_id": env_id, "algo": "ppo", "training": f"behaviour cloning of '{teacher}'",
        "env_kwargs": kwargs, "seed": seed, "n_envs": 1, "timesteps": int(n),
        "timesteps_this_run": int(n), "wall_time_s": round(wall, 1), "interrupted": False,
        "residual": None, "resumed_from": None, "normalize": True,
        "teacher": teacher, "teacher_success_rate": float(np.mean(successes)),
        "episodes": episodes, "noise": noise, "epochs": epochs,
        "final_mse": losses[-1], "versions": run_versions(),
    }
    (out / "run.json").write_text(json.dumps(record, indent=2) + "\n")
    return out
