"""DiskTrack precision probe of docs/training.md (DiskTrack-v2, plain PPO).

An experiment, not part of the package: the added term is a VecEnv wrapper of this script,
not DiskTrack's reward.  DiskTrack's tracking term ``0.5 exp(-(e/0.5 m)^2) + 0.5
exp(-e/5 m)`` changes by only 0.09 between an error of 0.1 m and the success bar's 0.25 m,
and about half of the benchmark's plain-PPO misses end 0.25-0.5 m off the reference.  This
script adds ``w exp(-(e/sigma)^2)`` per step (``e = info["tracking_error"]``; ``w =
--weight``, ``sigma = --scale``), trains PPO with the recipe of ``agents/hyperparams/ppo.yml``
on the batched env (what ``nonholo train`` uses), and prints, every ``--eval-every`` steps,
on tuning episodes 9000-9019 (at the end on 9000-9049): the success rate, the medians of
``nonholo compare``'s full-episode tracking RMSE, final error and peak rotor speed, and the
terminations.

Example::

    python benchmarks/probes/track_shaping.py --weight 0.5 --scale 0.1 --out /tmp/track
"""

from __future__ import annotations

import argparse
from collections import Counter

import numpy as np
from _common import (  # this folder's (the script's own directory is on sys.path)
    add_run_arguments,
    train_ppo,
    tuning_episodes,
)
from stable_baselines3.common.vec_env import VecEnvWrapper

import nonholo_envs  # noqa: F401  (registers the ids)

ENV_ID = "nonholo/DiskTrack-v2"


class PrecisionTerm(VecEnvWrapper):
    """Adds ``weight exp(-(e/scale)^2)`` to each step's reward, ``e`` the step's tracking
    error (``info["tracking_error"]``, after the step)."""

    def __init__(self, venv, weight: float, scale: float) -> None:
        super().__init__(venv)
        self.weight, self.scale = weight, scale

    def reset(self):
        return self.venv.reset()

    def step_wait(self):
        obs, reward, done, infos = self.venv.step_wait()
        e = np.array([i["tracking_error"] for i in infos])
        shaped = reward + self.weight * np.exp(-((e / self.scale) ** 2))
        return obs, shaped.astype(np.float32), done, infos


def evaluate(model, venv, action_mode: str, episodes: int, base: int = 9000) -> dict:
    """The probe's figures on tuning episodes ``base, base + 1, ...`` (deterministic), from
    ``agents.compare.evaluate``'s records."""
    records, m = tuning_episodes(ENV_ID, action_mode, model, venv, episodes,
                                 ("tracking_rmse", "final_error", "peak_rotor_speed"), base)
    return {"success": float(np.mean([r.success for r in records])),
            "terminations": dict(Counter(str(r.termination) for r in records
                                         if r.termination is not None)),
            **{f"{key}_median": round(float(np.median(v)), 3) for key, v in m.items()}}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--weight", type=float, default=0.5, help="w of w exp(-(e/sigma)^2)")
    p.add_argument("--scale", type=float, default=0.1, help="sigma of it, m")
    add_run_arguments(p, steps=12e6, eval_every=2e6)
    a = p.parse_args()
    if a.weight < 0 or a.scale <= 0 or a.eval_every < 1e4 or a.steps < a.eval_every:
        p.error("--weight must be >= 0, --scale > 0, --eval-every >= 1e4 and --steps >= "
                f"--eval-every (got {a.weight}, {a.scale}, {a.eval_every:g}, {a.steps:g})")
    train_ppo(ENV_ID, a.action_mode, a.seed, a.steps, a.eval_every, a.out,
              lambda venv, kwargs: PrecisionTerm(venv, a.weight, a.scale),
              lambda model, venv, n: evaluate(model, venv, a.action_mode, n))


if __name__ == "__main__":
    main()
