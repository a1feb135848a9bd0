"""DiskPointToPoint shaping probe of docs/training.md (DiskPointToPoint-v1, plain PPO).

An experiment, not part of the package: the shaping below is a VecEnv wrapper of this script,
not DiskPointToPoint's reward.  It trains PPO with the recipe of
``agents/hyperparams/ppo.yml`` on the batched env (what ``nonholo train`` uses) and prints,
every ``--eval-every`` steps, on tuning episodes 9000-9019 (at the end on 9000-9049): the
success rate, the medians of ``nonholo compare``'s final error (a fall's is at least the
start's distance from P2) and of the final velocity error (at t_f), the falls, and the
medians of the peak rotor speed and of the safety cost per episode.

The shaping pays the approach, ``k (d - d')`` per step (``d = |P2 - r_c|`` before and after
it, ``k = --k`` per metre), and a fall (a termination) takes back all the episode earned,
``k (d_0 - d')``; the end at t_f keeps it, so the episode's shaping is ``k (d_0 - d_T)``.
(A potential-based term ``gamma Phi(s') - Phi(s)`` with Phi = 0 at the end would pay the
final distance back: a first run of it ended 30 m from P2.)  ``--cost-weight c`` also
subtracts ``c dt/t_f info["cost"]`` per step (the safety cost of the rotors' speed bound
and of the lean).

Example::

    python benchmarks/probes/p2p_shaping.py --k 0.5 --cost-weight 2 --steps 10e6 --out /tmp/p2p
"""

from __future__ import annotations

import argparse

import gymnasium as gym
import numpy as np
from _common import (  # this folder's (the script's own directory is on sys.path)
    add_run_arguments,
    train_ppo,
    tuning_episodes,
)
from stable_baselines3.common.vec_env import VecEnvWrapper

import nonholo_envs  # noqa: F401  (registers the ids)

ENV_ID = "nonholo/DiskPointToPoint-v1"
#: the observation's entries of P2 - r_c (DiskPointToPointEnv's table)
TARGET_OFFSET = slice(13, 15)


class ApproachShaping(VecEnvWrapper):
    """Adds ``k (d - d')`` per step (``d = |P2 - r_c|`` before and after it), takes back the
    episode's ``k (d_0 - d')`` at a fall (a termination; the end at t_f keeps it), and
    subtracts ``cost_weight dt/t_f cost``."""

    def __init__(self, venv, k: float, cost_weight: float, dt: float, t_f: float) -> None:
        super().__init__(venv)
        self.k, self.cost_weight, self.scale = k, cost_weight, dt / t_f
        self.start = np.zeros(venv.num_envs)
        self.last = np.zeros(venv.num_envs)

    @staticmethod
    def _distance(obs: np.ndarray) -> np.ndarray:
        return np.hypot(obs[:, TARGET_OFFSET.start], obs[:, TARGET_OFFSET.start + 1])

    def reset(self):
        obs = self.venv.reset()
        self.start = self.last = self._distance(obs)
        return obs

    def step_wait(self):
        obs, reward, done, infos = self.venv.step_wait()
        d = np.array([i["distance"] for i in infos])  # after the step (before an autoreset)
        cost = np.array([i.get("cost", 0.0) for i in infos])
        fell = done & ~np.array([bool(i.get("TimeLimit.truncated", False)) for i in infos])
        shaped = (reward + self.k * (self.last - d) - fell * self.k * (self.start - d)
                  - self.cost_weight * self.scale * cost)
        restart = self._distance(obs)  # an autoreset's new episode
        self.start = np.where(done, restart, self.start)
        self.last = np.where(done, restart, d)
        return obs, shaped.astype(np.float32), done, infos


def evaluate(model, venv, action_mode: str, episodes: int, base: int = 9000) -> dict:
    """The probe's figures on tuning episodes ``base, base + 1, ...`` (deterministic), from
    ``agents.compare.evaluate``'s records (a fall's final error is at least the start's
    distance from P2: no progress credited)."""
    records, m = tuning_episodes(ENV_ID, action_mode, model, venv, episodes, (
        "final_error", "final_velocity_error", "peak_rotor_speed", "cost"), base)
    v = m["final_velocity_error"]
    return {"success": float(np.mean([r.success for r in records])),
            "falls": sum(r.termination is not None for r in records),
            "final_error_median": round(float(np.median(m["final_error"])), 3),
            "velocity_error_median": round(float(np.nanmedian(v)), 3)
            if np.isfinite(v).any() else None,
            "peak_rotor_median": round(float(np.median(m["peak_rotor_speed"])), 1),
            "cost_median": round(float(np.median(m["cost"])), 2)}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--k", type=float, default=0.5, help="per metre of approach")
    p.add_argument("--cost-weight", type=float, default=0.0,
                   help="weight of the safety cost, c dt/t_f cost per step")
    add_run_arguments(p, steps=10e6, eval_every=1e6)
    a = p.parse_args()
    if a.k < 0 or a.cost_weight < 0 or a.eval_every < 1e4 or a.steps < a.eval_every:
        p.error("--k and --cost-weight must be >= 0, --eval-every >= 1e4 and --steps >= "
                f"--eval-every (got {a.k}, {a.cost_weight}, {a.eval_every:g}, {a.steps:g})")

    def shaped(venv, env_kwargs):
        probe = gym.make(ENV_ID, **env_kwargs).unwrapped
        return ApproachShaping(venv, a.k, a.cost_weight, probe.dt,
                               float(np.mean(probe.t_f_range)))

    train_ppo(ENV_ID, a.action_mode, a.seed, a.steps, a.eval_every, a.out, shaped,
              lambda model, venv, n: evaluate(model, venv, a.action_mode, n))


if __name__ == "__main__":
    main()
