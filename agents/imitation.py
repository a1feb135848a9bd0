"""Behaviour cloning: an SB3 PPO policy network trained to imitate an analytic controller
(``nonholo imitate``).

The teacher (``thesis`` or ``lean``, :func:`agents.policies.analytic_policy`) drives seeded
episodes of the env in its mode; with probability ``noise`` per step the executed action is
perturbed (DART-style: the labels stay the teacher's actions at the visited states, so the
student also learns to recover).  The student is an SB3 ``PPO`` model with the
hyperparameter file's policy architecture, its action mean regressed onto the teacher's
actions (mean squared error, Adam) on observations normalised with the data's own statistics,
saved with it (the run folder of :mod:`agents.layout`).

``dagger`` rounds (DAgger, Ross et al. 2011) then run the *student* on new seeded episodes,
label the states it visits with the teacher's actions, add them to the data and train on
the union; this needs a teacher that acts from any state (a feedback law, e.g. ``lean`` or
``plan-lqr``, not an open-loop plan).  The result is an ordinary run folder: ``nonholo
compare``, ``nonholo ship``, ``nonholo train --resume`` and ``rl_zoo3.enjoy`` take it like any
other.
"""

from __future__ import annotations

import shlex
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from agents import layout
from agents.layout import stats_path
from nonholo_envs._extras import require
from nonholo_envs._progress import progress


def collect(env, teacher, episodes: int, seed: int, noise: float, rng: np.random.Generator,
            actor=None, what: str = "imitate: episodes"):
    """(observations, teacher actions, successes) over ``episodes`` seeded episodes.

    The executed action is ``actor(obs)`` (the teacher's own action if ``actor`` is None)
    plus Gaussian noise of std ``noise``; the label is always the teacher's action."""
    obs_list, act_list, successes = [], [], []
    for k in progress(range(episodes), episodes, what):
        obs, _ = env.reset(seed=seed + k)
        state, start = None, np.array([True])
        while True:
            action, state = teacher.predict(obs, state, start)
            start = np.array([False])
            obs_list.append(np.asarray(obs, dtype=np.float32))
            act_list.append(np.asarray(action, dtype=np.float32))
            executed = action if actor is None else actor(obs)
            executed = executed + noise * rng.standard_normal(action.shape)
            obs, _, term, trunc, info = env.step(np.clip(executed, -1, 1).astype(np.float32))
            if term or trunc:
                successes.append(bool(info.get("is_success", False)))
                break
    return np.array(obs_list), np.array(act_list), successes


def imitate(env_id: str, teacher: str = "lean", out: str | Path | None = None, *,
            folder: str | Path = "logs",
            action_mode: str | None = None, episodes: int = 40, seed: int = 0,
            noise: float = 0.1, epochs: int = 40, dagger: int = 0,
            net_arch: list[int] | None = None, lr_schedule: str = "constant",
            env_kwargs: dict[str, Any] | None = None, command: str | None = None,
            overwrite: bool = False) -> Path:
    """Clone ``teacher`` into an SB3 PPO policy (then ``dagger`` DAgger rounds of
    ``episodes`` student episodes each); write the run folder ``out`` (None: rl-zoo3's next
    experiment folder ``FOLDER/ppo/ENV_NAME_ID``).

    ``net_arch`` (hidden layer sizes of the policy and value networks) overrides the
    hyperparameter file's; ``lr_schedule`` is "constant" (Adam at 1e-3) or "cosine"
    (annealed to 1e-5 over each fit).  A directory that already holds a run is refused as
    ``out`` unless ``overwrite``."""
    import gymnasium as gym

    require("train", "behaviour cloning")
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    import nonholo_envs  # noqa: F401
    from agents._io import write_json
    from agents.policies import analytic_policy
    from agents.train import algo_kwargs, load_hyperparams, prepare_run_dir, run_versions

    if episodes <= 0 or epochs <= 0 or not (noise >= 0) or dagger < 0:
        raise ValueError("episodes and epochs must be > 0, noise >= 0 and dagger >= 0")
    if lr_schedule not in ("constant", "cosine"):
        raise ValueError(f"unknown lr_schedule {lr_schedule!r}; allowed: 'constant', 'cosine'")
    if net_arch is not None and (not net_arch or not all(int(n) > 0 for n in net_arch)):
        raise ValueError(f"net_arch must be a list of layer sizes > 0, got {net_arch!r}")
    hp = load_hyperparams("ppo", env_id)
    kwargs = dict(hp.get("env_kwargs") or {})
    kwargs.pop("max_tracking_error", None)  # the teacher needs no training aid
    kwargs.update(env_kwargs or {})
    if action_mode is not None:
        kwargs["action_mode"] = action_mode
    out = Path(out) if out is not None else layout.next_run_dir(folder, "ppo", env_id)
    prepare_run_dir(out, continuing=False, overwrite=overwrite)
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
    # one env here: a minibatch larger than its rollout would only draw SB3's warning
    ppo_kwargs["batch_size"] = min(int(ppo_kwargs.get("batch_size", 64)),
                                   int(ppo_kwargs.get("n_steps", 2048)))
    ppo_kwargs["policy_kwargs"] = {**ppo_kwargs.get("policy_kwargs", {}), "log_std_init": -3.0}
    if net_arch is not None:
        arch = [int(n) for n in net_arch]
        ppo_kwargs["policy_kwargs"]["net_arch"] = {"pi": arch, "vf": list(arch)}
    model = PPO(hp.get("policy", "MlpPolicy"), venv, seed=seed, device="cpu", **ppo_kwargs)
    pol = model.policy
    opt = torch.optim.Adam(pol.parameters(), lr=1e-3)

    def normalized(x):
        return np.clip((x - venv.obs_rms.mean) / np.sqrt(venv.obs_rms.var + 1e-8), -10, 10)

    def fit(X, Y, what: str = "imitate: fit") -> float:
        """``epochs`` epochs of mean squared error of the action mean on (X, Y)."""
        Xn = torch.as_tensor(normalized(X), dtype=torch.float32)
        Yt = torch.as_tensor(Y, dtype=torch.float32)
        n = len(Xn)
        for group in opt.param_groups:
            group["lr"] = 1e-3
        sched = (torch.optim.lr_scheduler.CosineAnnealingLR(
            opt, epochs * ((n + 255) // 256), eta_min=1e-5) if lr_schedule == "cosine" else None)
        for _ in progress(range(epochs), epochs, what, unit="epochs"):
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
                if sched is not None:
                    sched.step()
                total += float(loss.detach()) * len(idx)
        return total / n

    def student(obs):
        action, _ = model.predict(normalized(obs).astype(np.float32), deterministic=True)
        return action

    final_mse = fit(X, Y)
    rounds = []
    for r in range(1, dagger + 1):  # DAgger: label the student's own states
        Xr, Yr, student_successes = collect(env, policy, episodes, seed + r * episodes, noise,
                                            rng, actor=student,
                                            what=f"imitate: DAgger round {r}, episodes")
        rounds.append({"round": r, "seeds": [seed + r * episodes, seed + (r + 1) * episodes - 1],
                       "student_success_rate": float(np.mean(student_successes))})
        X, Y = np.concatenate([X, Xr]), np.concatenate([Y, Yr])
        final_mse = fit(X, Y, f"imitate: DAgger round {r}, fit")
    wall = time.time() - t0
    final = layout.final_model(out, env_id)
    model.save(str(final))
    stats_path(final).parent.mkdir(exist_ok=True)
    venv.save(str(stats_path(final)))
    record = {
        "command": command or " ".join(shlex.quote(a) for a in sys.argv),
        "env_id": env_id, "algo": "ppo",
        "training": f"behaviour cloning of '{teacher}'" + (f" with {dagger} DAgger rounds"
                                                           if dagger else ""),
        "env_kwargs": kwargs, "seed": seed, "n_envs": 1, "timesteps": len(X),
        "timesteps_this_run": len(X), "target_timesteps": len(X), "status": "finished",
        "wall_time_s": round(wall, 1), "interrupted": False,
        "residual": None, "resumed_from": None, "normalize": True,
        "teacher": teacher, "teacher_success_rate": float(np.mean(successes)),
        "episodes": episodes, "noise": noise, "epochs": epochs, "dagger_rounds": rounds,
        "net_arch": net_arch, "lr_schedule": lr_schedule,
        "final_mse": final_mse, "versions": run_versions(),
    }
    write_json(out / layout.RUN_RECORD, record)
    layout.write_zoo_config(out, record)
    return out
