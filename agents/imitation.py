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
``plan-lqr``, not an open-loop plan).

``value_episodes`` then fit the *value* network too: the student drives that many new
seeded episodes with the stochastic policy PPO starts from (the clone's mean, the recipe's
``log_std_init``), and the value head is regressed
onto their discounted returns of the training reward (``gamma``: the PPO run's discount,
default the hyperparameter file's;
an episode cut by the time limit is bootstrapped with the fitted value, as PPO does).  With
an untrained value head the first PPO advantages of a run started from the clone are noise;
fitted so, the head explained 76% of the first rollout's returns (DiskTrack-v1, torque mode,
seed 0).  ``nonholo train --pretrained RUN`` starts PPO from this folder.

The result is an ordinary run folder: ``nonholo compare``, ``nonholo ship``, ``nonholo train
--pretrained`` and ``rl_zoo3.enjoy`` take it like any other.
"""

from __future__ import annotations

import shlex
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from agents import layout
from agents._io import jsonable, write_json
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


#: the value fit: sweeps of fitted returns (each bootstraps the cut episodes with the last
#: sweep's values) and minibatch steps per sweep at least
VALUE_SWEEPS = 4
VALUE_STEPS = 1000


def _action_mean(pol, Xn):
    """An SB3 actor-critic policy's action mean for the normalised observations ``Xn``
    (a float32 tensor, one row each)."""
    return pol.action_net(pol.mlp_extractor.forward_actor(pol.extract_features(
        Xn, pol.pi_features_extractor)))


def deterministic_action(pol, obs: np.ndarray) -> np.ndarray:
    """What ``model.predict(obs, deterministic=True)`` returns for one normalised observation
    of a Box-action PPO ``model`` with policy ``pol`` (its mean, clipped to [-1, 1]), without
    SB3's per-call checks and conversions: DAgger asks the student at every step."""
    import torch

    x = torch.as_tensor(np.asarray(obs, dtype=np.float32)[None])
    with torch.no_grad():
        return np.clip(_action_mean(pol, x).numpy()[0], -1.0, 1.0)


def _minibatch_pass(opt, perm, loss_of, sched=None) -> float:
    """One pass of Adam steps over the rows ``perm`` in minibatches of 256 (``loss_of(idx)``
    the batch's mean loss; ``sched`` stepped after each); returns the summed loss x rows."""
    total = 0.0
    for b in range(0, len(perm), 256):
        idx = perm[b:b + 256]
        loss = loss_of(idx)
        opt.zero_grad()
        loss.backward()
        opt.step()
        if sched is not None:
            sched.step()
        total += float(loss.detach()) * len(idx)
    return total


def rollouts(env, actor, episodes: int, seed: int, what: str = "imitate: value episodes"):
    """(observations, rewards, episode ends) of ``episodes`` seeded episodes driven by
    ``actor(obs)``; an episode end is 1 where the env terminated and -1 where it was
    truncated (its return continues past the last observation), and each episode closes with
    an extra row (end 2, reward 0) holding the state after its last step."""
    obs_list, rewards, ends = [], [], []
    for k in progress(range(episodes), episodes, what):
        obs, _ = env.reset(seed=seed + k)
        while True:
            obs_list.append(np.asarray(obs, dtype=np.float32))
            obs, reward, term, trunc, _ = env.step(actor(obs))
            rewards.append(float(reward))
            ends.append(1 if term else (-1 if trunc else 0))
            if term or trunc:
                obs_list.append(np.asarray(obs, dtype=np.float32))  # the bootstrap state
                rewards.append(0.0)
                ends.append(2)  # marks the extra row: no transition from it
                break
    return np.array(obs_list), np.array(rewards), np.array(ends)


def discounted_returns(rewards: np.ndarray, ends: np.ndarray, gamma: float,
                       bootstrap: np.ndarray) -> np.ndarray:
    """Discounted returns of the rows of :func:`rollouts`: terminated episodes end in 0,
    truncated ones in ``bootstrap`` (the value of the state after the cut, on its extra
    row).  Extra rows get their bootstrap value."""
    out = np.zeros(len(rewards))
    g = 0.0
    for i in range(len(rewards) - 1, -1, -1):
        if ends[i] == 2:
            out[i] = g = float(bootstrap[i])
            continue
        if ends[i] == 1:
            g = 0.0
        g = rewards[i] + gamma * g
        out[i] = g
    return out


def imitate(env_id: str, teacher: str = "lean", out: str | Path | None = None, *,
            folder: str | Path = "logs",
            action_mode: str | None = None, episodes: int = 40, seed: int = 0,
            noise: float = 0.1, epochs: int = 40, dagger: int = 0,
            value_episodes: int = 20, gamma: float | None = None,
            net_arch: list[int] | None = None, lr_schedule: str = "constant",
            env_kwargs: dict[str, Any] | None = None,
            hyperparams: dict[str, Any] | None = None, command: str | None = None,
            overwrite: bool = False) -> Path:
    """Clone ``teacher`` into an SB3 PPO policy (then ``dagger`` DAgger rounds of
    ``episodes`` student episodes each); write the run folder ``out`` (None: rl-zoo3's next
    experiment folder ``FOLDER/ppo/ENV_NAME_ID``); then fit the value network on
    ``value_episodes`` student episodes (0: leave it untrained; see the module doc) with the
    discount ``gamma`` (None: the hyperparameter file's; give the PPO run's if it differs).

    ``hyperparams`` overrides entries of the PPO hyperparameter file's (as ``nonholo train
    --hyperparams`` does), e.g. ``policy_kwargs`` for the clone's action noise
    (``log_std_init``), which the value fit and a PPO run started from the clone keep;
    ``net_arch`` (hidden layer sizes of the policy and value networks) overrides the
    hyperparameter file's; ``lr_schedule`` is "constant" (Adam at 1e-3) or "cosine"
    (annealed to 1e-5 over each fit).  The run record's ``hyperparams`` (and rl-zoo3's
    ``config.yml``) hold the recipe the model was built with: the file's entries, the overrides,
    ``net_arch`` and the one-env batch.  A directory that already holds a run is refused as
    ``out`` unless ``overwrite``."""
    import gymnasium as gym

    require("train", "behaviour cloning")
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    import nonholo_envs  # noqa: F401
    from agents.policies import analytic_policy
    from agents.train import (
        algo_kwargs,
        expression,
        load_hyperparams,
        prepare_run_dir,
        run_versions,
    )

    if episodes <= 0 or epochs <= 0 or not (noise >= 0) or dagger < 0 or value_episodes < 0:
        raise ValueError("episodes and epochs must be > 0, noise >= 0, dagger >= 0 and "
                         "value_episodes >= 0")
    if gamma is not None and not 0 < gamma <= 1:
        raise ValueError(f"gamma must be in (0, 1], got {gamma!r}")
    if lr_schedule not in ("constant", "cosine"):
        raise ValueError(f"unknown lr_schedule {lr_schedule!r}; allowed: 'constant', 'cosine'")
    if net_arch is not None and (not net_arch or not all(int(n) > 0 for n in net_arch)):
        raise ValueError(f"net_arch must be a list of layer sizes > 0, got {net_arch!r}")
    hp = {**load_hyperparams("ppo", env_id), **(hyperparams or {})}
    train_kwargs = {**(hp.get("env_kwargs") or {}), **(env_kwargs or {})}
    if action_mode is not None:
        train_kwargs["action_mode"] = action_mode
    kwargs = dict(train_kwargs)
    if "max_tracking_error" not in (env_kwargs or {}):
        kwargs.pop("max_tracking_error", None)  # the teacher needs no training aid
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
    # the recipe's action noise (log_std_init), so that the value fit and a PPO run started
    # from the clone see the same exploring policy
    ppo_kwargs["policy_kwargs"] = dict(ppo_kwargs.get("policy_kwargs", {}))
    if net_arch is not None:
        arch = [int(n) for n in net_arch]
        ppo_kwargs["policy_kwargs"]["net_arch"] = {"pi": arch, "vf": list(arch)}
    model = PPO(hp.get("policy", "MlpPolicy"), venv, seed=seed, device="cpu", **ppo_kwargs)
    # the recipe the model was built with: the one-env batch and `net_arch` change it after
    # the merge (the record's "hyperparams", as `nonholo train` records its merged recipe)
    built = {**hp, "n_envs": 1, "batch_size": ppo_kwargs["batch_size"]}
    if ppo_kwargs["policy_kwargs"]:
        built["policy_kwargs"] = expression(ppo_kwargs["policy_kwargs"], "policy_kwargs")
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
        def loss_of(idx):
            return torch.mean((_action_mean(pol, Xn[idx]) - Yt[idx]) ** 2)

        for _ in progress(range(epochs), epochs, what, unit="epochs"):
            total = _minibatch_pass(opt, torch.randperm(n), loss_of, sched)
        return total / n

    def student(obs):
        return deterministic_action(pol, normalized(obs))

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

    value_fit = None
    if value_episodes:
        critic = [*pol.mlp_extractor.value_net.parameters(), *pol.value_net.parameters()]
        opt_value = torch.optim.Adam(critic, lr=1e-3)

        def values(Xn: torch.Tensor) -> torch.Tensor:
            latent = pol.mlp_extractor.forward_critic(pol.extract_features(
                Xn, pol.vf_features_extractor))
            return pol.value_net(latent).flatten()

        def sampled(obs):  # the stochastic policy PPO's first rollouts draw from
            action, _ = model.predict(normalized(obs).astype(np.float32), deterministic=False)
            return action

        value_env = gym.make(env_id, **train_kwargs)  # the reward PPO will see
        value_seed = seed + (dagger + 1) * episodes
        Xv, Rv, Ev = rollouts(value_env, sampled, value_episodes, value_seed)
        value_env.close()
        Xn = torch.as_tensor(normalized(Xv), dtype=torch.float32)
        rows = np.flatnonzero(Ev != 2)
        gamma = float(hp.get("gamma", 0.99) if gamma is None else gamma)
        bootstrap = np.zeros(len(Xv))
        # each sweep: `epochs` passes over the data, at least VALUE_STEPS minibatch steps
        passes = max(epochs, -(-VALUE_STEPS // -(-len(rows) // 256)))
        shuffle = np.random.default_rng(seed)
        after_cut = np.flatnonzero(Ev == 2)
        truncated = after_cut[Ev[after_cut - 1] == -1]  # the extra rows that bootstrap

        def value_loss(idx):
            return torch.mean((values(Xn[idx]) - target[idx]) ** 2)

        for sweep in range(VALUE_SWEEPS):  # fitted returns: each bootstraps the cut episodes
            target = torch.as_tensor(discounted_returns(Rv, Ev, gamma, bootstrap),
                                     dtype=torch.float32)
            if sweep == 0:  # start the head at the mean return, not 0
                with torch.no_grad():
                    pol.value_net.bias.fill_(float(target[rows].mean()))
            for _ in progress(range(passes), passes,
                              f"imitate: value fit {sweep + 1}/{VALUE_SWEEPS}", unit="epochs"):
                _minibatch_pass(opt_value, torch.as_tensor(rows[shuffle.permutation(len(rows))]),
                                value_loss)
            with torch.no_grad():
                fitted = values(Xn).numpy().astype(np.float64)
            bootstrap = np.zeros(len(Xv))
            bootstrap[truncated] = fitted[truncated]
        residual = target.numpy()[rows] - fitted[rows]
        value_fit = {"episodes": value_episodes,
                     "seeds": [value_seed, value_seed + value_episodes - 1],
                     "gamma": gamma, "return_mean": float(target.numpy()[rows].mean()),
                     "explained_variance": float(1 - residual.var()
                                                 / max(target.numpy()[rows].var(), 1e-12))}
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
        "value_fit": value_fit, "net_arch": net_arch, "lr_schedule": lr_schedule,
        "hyperparams": jsonable(built),
        "final_mse": final_mse, "versions": run_versions(),
    }
    write_json(out / layout.RUN_RECORD, record)
    layout.write_zoo_config(out, record)
    return out
