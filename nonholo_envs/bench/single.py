"""Single-env steps/s against MuJoCo's InvertedDoublePendulum-v5, like with like.

Every side steps the same kind of precomputed action sequence through the same loop (no
``action_space.sample()`` inside the timed loop), in the regimes reinforcement learning
visits, for every registered id and every action mode:

- ``zero``: zero actions;
- ``random``: uniform random actions over the whole box (what exploration sends; the peer
  gets uniform random actions over its own box);
- ``policy``: the actions an analytic controller of the task took in that mode on a recorded
  episode, replayed from the same seed, so that the env visits the controller's own states
  without paying for the controller (the peer gets its random sequence: it has no
  controller).

Rounds are interleaved (every case once per round) and reported as medians with their range;
the ratio is the median over rounds of (ours / peer) in the same round.  ``--with-torch``
imports torch first and sets its threads as ``nonholo train`` does, the load of a process
that also trains.

    python -m nonholo_envs.bench.single [--rounds 5] [--seconds 1.0] [--with-torch]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

import nonholo_envs

PEER = "InvertedDoublePendulum-v5"
REGIMES = ("zero", "random", "policy")
#: the analytic controllers whose actions make the ``policy`` regime, per task: the first that
#: runs in the mode
POLICY = {"DiskTrack": ("lean",), "DiskPointToPoint": ("lean",),
          "CraneTransport": ("plan-lqr", "thesis")}
N_ACTIONS = 4096
#: the episode seed the policy regime is recorded on and replayed from
RECORD_SEED = 7000


def add_common_options(parser: argparse.ArgumentParser) -> None:
    """``--with-torch`` and ``--json``, shared by the like-with-like benchmarks."""
    parser.add_argument("--with-torch", action="store_true",
                        help="import torch first and set its threads as nonholo train does")
    parser.add_argument("--json", default=None, help="also write the results here")


def load_torch_as_in_training(wanted: bool) -> None:
    """Import torch with one intra-op thread, as :func:`agents.train.train` sets it, so that
    the measurement runs in a process like a training one."""
    if wanted:
        import torch

        torch.set_num_threads(1)


def recorded_actions(env_id: str, mode: str, seed: int = RECORD_SEED) -> np.ndarray | None:
    """The actions of the task's analytic controller (the first of :data:`POLICY` that runs in
    ``mode``) over one episode of ``env_id``; None when none does."""
    from agents.policies import analytic_policy

    env = gym.make(env_id, action_mode=mode)
    for name in POLICY[nonholo_envs.task_name(env_id)]:
        try:
            policy = analytic_policy(name, env)
            break
        except ValueError:
            continue
    else:
        return None
    obs, _ = env.reset(seed=seed)
    state, start, acts = None, np.array([True]), []
    for _ in range(N_ACTIONS):
        action, state = policy.predict(obs, state, start, deterministic=True)
        start = np.array([False])
        acts.append(np.asarray(action, dtype=np.float32))
        obs, _, term, trunc, _ = env.step(action)
        if term or trunc:
            break
    return np.array(acts)


def action_sequence(space: gym.spaces.Box, regime: str, recorded: np.ndarray | None,
                    seed: int = 0) -> np.ndarray:
    """A precomputed action sequence of the regime for ``space``."""
    if regime == "zero":
        return np.zeros((N_ACTIONS, *space.shape), dtype=space.dtype)
    if regime == "policy" and recorded is not None:
        return recorded.astype(space.dtype)
    rng = np.random.default_rng(seed)
    return rng.uniform(space.low, space.high, (N_ACTIONS, *space.shape)).astype(space.dtype)


def steps_per_second(env: gym.Env, actions: np.ndarray, seconds: float, seed: int = 0,
                     replay: bool = False) -> float:
    """The loop every side runs: step through ``actions`` (cycled), reset when an episode
    ends (with the next seed, or with ``seed`` again to ``replay`` a recorded episode);
    warmed up by one step first."""
    env.reset(seed=seed)
    env.step(actions[0])
    env.reset(seed=seed)
    n, k, episode = 0, 0, seed
    t0 = time.perf_counter()
    while True:
        _, _, term, trunc, _ = env.step(actions[k])
        n += 1
        k += 1
        if k == len(actions):
            k = 0
        if term or trunc:
            episode += 0 if replay else 1
            env.reset(seed=episode)
            k = 0
        if n % 64 == 0 and time.perf_counter() - t0 >= seconds:
            return n / (time.perf_counter() - t0)


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=5, help="interleaved rounds")
    parser.add_argument("--seconds", type=float, default=1.0, help="seconds per case and round")
    parser.add_argument("--ids", default=",".join(nonholo_envs.ENV_IDS),
                        help="comma-separated ids")
    add_common_options(parser)
    args = parser.parse_args(argv)
    load_torch_as_in_training(args.with_torch)
    cases: dict[str, tuple[gym.Env, np.ndarray, bool]] = {}
    peer = gym.make(PEER)
    for regime in ("zero", "random"):
        cases[f"{PEER} {regime}"] = (peer, action_sequence(peer.action_space, regime, None),
                                     False)
    for env_id in args.ids.split(","):
        for mode in nonholo_envs.env_class(env_id).ACTION_MODES:
            env = gym.make(env_id, action_mode=mode)
            recorded = recorded_actions(env_id, mode)
            for regime in REGIMES:
                if regime == "policy" and recorded is None:
                    continue
                cases[f"{env_id} {mode} {regime}"] = (
                    env, action_sequence(env.action_space, regime, recorded),
                    regime == "policy")
    rates: dict[str, list[float]] = {name: [] for name in cases}
    for _ in range(args.rounds):
        for name, (env, actions, replay) in cases.items():
            rates[name].append(steps_per_second(env, actions, args.seconds,
                                                seed=RECORD_SEED if replay else 0,
                                                replay=replay))
    rows = []
    for name, values in rates.items():
        if name.startswith(PEER):
            continue
        regime = name.rsplit(" ", 1)[1]
        against = rates[f"{PEER} {'zero' if regime == 'zero' else 'random'}"]
        ratio = np.array(values) / np.array(against)
        rows.append({"case": name, "steps_per_s": float(np.median(values)),
                     "range": [float(min(values)), float(max(values))],
                     "ratio": float(np.median(ratio)),
                     "ratio_range": [float(ratio.min()), float(ratio.max())]})
    peer_rates = {r: float(np.median(rates[f"{PEER} {r}"])) for r in ("zero", "random")}
    print(f"{PEER}: zero {peer_rates['zero']:,.0f}, random {peer_rates['random']:,.0f} "
          f"steps/s (median of {args.rounds} rounds of {args.seconds:g} s)")
    print("| id | mode | regime | steps/s | x IDP-v5 (range) |")
    print("|---|---|---|---:|---:|")
    for row in rows:
        env_id, mode, regime = row["case"].split(" ")
        print(f"| `{env_id}` | {mode} | {regime} | {row['steps_per_s']:,.0f} | "
              f"{row['ratio']:.2f} ({row['ratio_range'][0]:.2f}-{row['ratio_range'][1]:.2f}) |")
    result = {"peer": peer_rates, "rows": rows, "rounds": args.rounds,
              "seconds": args.seconds, "with_torch": args.with_torch}
    if args.json:
        Path(args.json).write_text(json.dumps(result, indent=2) + "\n")
    return result


if __name__ == "__main__":
    main()
