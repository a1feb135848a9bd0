"""Crane reward-shaping probes of docs/training.md (CraneTransport-v1, delta mode, plain PPO).

An experiment, not part of the package: the shaped rewards below are wrappers of this script,
not CraneTransport's reward.  Each run trains PPO with the recipe of
``agents/hyperparams/ppo.yml`` (8 envs) and prints, every 100k steps, on the tuning
episodes 9000-9019: the success rate, how many end inside A_f (6.29), the medians of
|x - x_f| and |x'| at the end and of the violating steps of (6.24), how many episodes have
no violating step, and the multiplier; at the end the same on 50 tuning episodes.

Rewards (added to the env's own; ``s = x + x'|x'| / (2 b) - x_f`` is where the crane would
stop braking at b = ``--braking`` (default 0.5 m/s^2; ``auto``: :func:`scheduled_braking`, the
rate the remaining time needs, clipped to 0.3-1.0 m/s^2, the swing bound g tan(gamma1) being
about 1.03 m/s^2);
``rest = exp(-(dx/0.5)^2 - (x'/0.2)^2 - (theta'/0.1)^2)``):

- ``rest``: ``10 (dt/t_f) g [dense(s) + (t/t_f)^2 (3 rest + w at_af)]``, g = 0.2 while (6.24)
  is violated; ``at_af = exp(-(dx/eps1)^2 - (x'/eps2)^2 - (theta'/eps4)^2)`` at A_f's scale,
  ``w = --terminal-weight`` (default 0);
- ``lagrangian``: the same minus ``10 (dt/t_f) lambda (1[violating] + 20 cost)``, where
  ``cost = info["cost"]`` and lambda follows dual ascent after every rollout,
  ``lambda <- max(0, lambda + lr_lambda (violating-step rate - budget))``.

Example (the chain of December 22, 2026: 3M steps of ``rest``, then ``lagrangian`` from it)::

    python benchmarks/probes/crane_shaping.py --reward rest --steps 3e6 --out /tmp/rest
    python benchmarks/probes/crane_shaping.py --reward lagrangian --init /tmp/rest \\
        --steps 3e6 --out /tmp/lag
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

import nonholo_envs  # noqa: F401  (registers the ids)
from agents.train import algo_kwargs, load_hyperparams

ENV_ID = "nonholo/CraneTransport-v1"


class Multiplier:
    """The Lagrange multiplier, shared by the envs' wrappers and the dual-ascent callback."""

    def __init__(self, value: float) -> None:
        self.value = value


def scheduled_braking(d: float, v: float, time_left: float, low: float = 0.3,
                      high: float = 1.0) -> float:
    """The rate b of the symmetric profile that covers the distance ``d`` from speed ``v``
    and stops in ``time_left``: accelerate at b to the peak V, then brake at b to rest, with
    ``(2 V - v) / b = time_left`` and ``(2 V^2 - v^2) / (2 b) = d``, so
    ``V = d/T + sqrt(d^2/T^2 - d v/T + v^2/2)`` and ``b = (2 V - v)/T`` (from rest:
    ``4 d / T^2``); clipped to [low, high] (also when d <= 0 or no time is left)."""
    if d <= 0.0 or time_left <= 0.0:
        return high
    T = time_left
    peak = d / T + np.sqrt(max(d * d / (T * T) - d * v / T + v * v / 2.0, 0.0))
    return float(np.clip((2.0 * peak - v) / T, low, high))


class ShapedCrane(gym.Wrapper):
    """The ``rest`` reward, minus ``multiplier`` times the path-constraint cost."""

    def __init__(self, env: gym.Env, multiplier: Multiplier, terminal_weight: float = 0.0,
                 braking: float | None = 0.5, settle: float = 1.0) -> None:
        """``braking``: b in m/s^2, or None for :func:`scheduled_braking` over the time left
        minus ``settle`` seconds (the time kept for the swing to settle into A_f)."""
        super().__init__(env)
        self.settle = settle
        self.multiplier, self.terminal_weight, self.braking = multiplier, terminal_weight, braking

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        u = self.env.unwrapped
        state = u.episode_state()
        x, xd, thd = state["y"][0], state["y"][3], state["y"][4]
        b = self.braking
        if b is None:
            b = scheduled_braking(u.x_f - x, xd, u.t_f - state["t"] - self.settle)
        stop = x + xd * abs(xd) / (2 * b) - u.x_f
        violating = info["cost"] > 0
        dense = (0.5 * np.exp(-(stop / 5.0) ** 2) + 0.5 * np.exp(-(stop / 0.5) ** 2)
                 + 0.5 * np.exp(-(abs(x - u.x_f) / 0.3) ** 2 - (xd / 0.2) ** 2
                                - (thd / 0.1) ** 2))
        rest = np.exp(-(abs(x - u.x_f) / 0.5) ** 2 - (xd / 0.2) ** 2 - (thd / 0.1) ** 2)
        c = u.task  # A_f's half-widths (6.29)
        at_af = np.exp(-(abs(x - u.x_f) / c.eps1) ** 2 - (xd / c.eps2) ** 2 - (thd / c.eps4) ** 2)
        shaped = (0.2 if violating else 1.0) * (
            dense + (state["t"] / u.t_f) ** 2 * (3.0 * rest + self.terminal_weight * at_af))
        penalty = self.multiplier.value * (1.0 * violating + 20.0 * info["cost"])
        return obs, reward + 10 * u.dt / u.t_f * (shaped - penalty), terminated, truncated, info


class DualAscent(BaseCallback):
    """After each rollout: ``lambda <- max(0, lambda + lr (violating-step rate - budget))``."""

    def __init__(self, multiplier: Multiplier, budget: float, lr: float) -> None:
        super().__init__()
        self.multiplier, self.budget, self.lr = multiplier, budget, lr
        self.steps = self.violating = 0

    def _on_rollout_start(self) -> None:
        self.steps = self.violating = 0

    def _on_step(self) -> bool:
        for info in self.locals["infos"]:
            self.steps += 1
            self.violating += info["cost"] > 0
        return True

    def _on_rollout_end(self) -> None:
        rate = self.violating / max(self.steps, 1)
        self.multiplier.value = max(0.0, self.multiplier.value + self.lr * (rate - self.budget))


def evaluate(model, venv, episodes: int, base: int = 9000) -> dict:
    """The probe's figures on tuning episodes ``base, base + 1, ...`` (deterministic)."""
    env = gym.make(ENV_ID, action_mode="delta")
    venv.training = False
    rows = []
    for k in range(episodes):
        obs, _ = env.reset(seed=base + k)
        while True:
            action, _ = model.predict(venv.normalize_obs(obs[None]), deterministic=True)
            obs, _, terminated, truncated, info = env.step(action[0])
            if terminated or truncated:
                y = env.unwrapped.episode_state()["y"]
                rows.append((info["is_success"], truncated and info["in_terminal_set"],
                             abs(y[0] - env.unwrapped.x_f), abs(y[3]), info["violations"],
                             env.unwrapped.x_f))
                break
    venv.training = True
    r = np.array(rows, dtype=float)
    band = np.clip((r[:, 5] - 10.0) // 2.5, 0, 3)
    return {"success": float(r[:, 0].mean()), "in_af": int(r[:, 1].sum()),
            "dx_median": round(float(np.median(r[:, 2])), 3),
            "speed_median": round(float(np.median(r[:, 3])), 3),
            "violating_median": float(np.median(r[:, 4])),
            "no_violation": int((r[:, 4] == 0).sum()),
            # successes / episodes with x_f in [10, 12.5), [12.5, 15), [15, 17.5), [17.5, 20] m
            "success_by_x_f": [f"{int(r[band == b, 0].sum())}/{int((band == b).sum())}"
                               for b in range(4)]}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--reward", choices=("rest", "lagrangian"), required=True)
    p.add_argument("--steps", type=float, default=3e6,
                   help="env steps of this run (with --init: steps added to the earlier run's)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--init", help="continue from OUT of an earlier run (model and statistics)")
    p.add_argument("--budget", type=float, default=0.005, help="violating-step rate allowed")
    p.add_argument("--lr-lambda", type=float, default=0.05)
    p.add_argument("--lambda0", type=float, default=None,
                   help="the starting multiplier (default: the --init run's, else 0)")
    p.add_argument("--terminal-weight", type=float, default=0.0,
                   help="weight of the term at A_f's scale, (t/t_f)^2 exp(-(dx/eps1)^2 - ...)")
    p.add_argument("--braking", default="0.5",
                   help="m/s^2: the braking b of the stopping point s = x + x'|x'|/(2 b) - x_f, "
                        "or 'auto': the rate the time left (minus --settle) needs")
    p.add_argument("--settle", type=float, default=1.0,
                   help="s: with --braking auto, the time kept at the end for settling")
    p.add_argument("--x-f-range", type=float, nargs=2, default=None, metavar=("LOW", "HIGH"),
                   help="m: the training goals' range (a curriculum stage; evaluation keeps "
                        "CraneTransport-v1's 10-20 m)")
    p.add_argument("--out", required=True, help="prefix of OUT.zip, OUT_vecnorm.pkl, OUT.json")
    a = p.parse_args()
    try:
        a.braking = None if a.braking == "auto" else float(a.braking)
    except ValueError:
        p.error(f"--braking must be a rate in m/s^2 or 'auto', got {a.braking!r}")
    if (a.steps < 100_000 or (a.braking is not None and a.braking <= 0) or a.lr_lambda < 0
            or not 0 <= a.budget <= 1 or a.settle < 0):
        p.error("--steps must be >= 1e5 (evaluations come every 100k), --braking > 0 or auto, "
                "--settle >= 0, --lr-lambda >= 0 and --budget in [0, 1]")
    if a.x_f_range is not None and not 0 < a.x_f_range[0] <= a.x_f_range[1]:
        p.error(f"--x-f-range must be LOW HIGH with 0 < LOW <= HIGH, got {a.x_f_range}")
    if a.init and not Path(a.init + ".zip").exists():
        p.error(f"--init {a.init}: no {a.init}.zip (give the OUT prefix of an earlier run)")
    torch.set_num_threads(1)
    lagrangian = a.reward == "lagrangian"  # else the multiplier stays 0
    multiplier = Multiplier(0.0)
    if lagrangian and a.lambda0 is not None:
        multiplier.value = a.lambda0
    elif lagrangian and a.init and Path(f"{a.init}.json").exists():
        multiplier.value = json.loads(Path(f"{a.init}.json").read_text())["lambda"]
    lr = a.lr_lambda if lagrangian else 0.0

    def make() -> DummyVecEnv:
        kwargs = {"action_mode": "delta"}
        if a.x_f_range is not None:
            kwargs["x_f_range"] = tuple(a.x_f_range)
        return DummyVecEnv([lambda: ShapedCrane(gym.make(ENV_ID, **kwargs),
                                                multiplier, a.terminal_weight, a.braking,
                                                a.settle)
                            for _ in range(8)])

    if a.init:
        venv = VecNormalize.load(a.init + "_vecnorm.pkl", make())
        venv.training = True
        venv.seed(a.seed)
        model = PPO.load(a.init + ".zip", env=venv, device="cpu", seed=a.seed)
    else:
        hp = load_hyperparams("ppo", ENV_ID)
        venv = VecNormalize(make(), norm_obs=True, norm_reward=False)
        venv.seed(a.seed)
        model = PPO(hp.get("policy", "MlpPolicy"), venv, seed=a.seed, device="cpu",
                    **algo_kwargs(hp))
    callback = DualAscent(multiplier, a.budget, lr)
    t0, done = time.time(), 0
    while done < int(a.steps):
        model.learn(100_000, reset_num_timesteps=False, callback=callback)
        done += 100_000
        figures = evaluate(model, venv, 20)
        print(done, figures, "lambda", round(multiplier.value, 3), round(time.time() - t0),
              flush=True)
        model.save(a.out + ".zip")
        venv.save(a.out + "_vecnorm.pkl")
        Path(a.out + ".json").write_text(json.dumps({"lambda": multiplier.value,
                                                     "steps": done, **figures}))
    print("final, 50 tuning episodes:", evaluate(model, venv, 50), flush=True)


if __name__ == "__main__":
    main()
