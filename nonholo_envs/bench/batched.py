"""Batched env steps/s against Gymnasium's SyncVectorEnv, like with like, at 1 and 2 threads.

Every side steps the same kind of precomputed action batches (no sampling in the timed loop)
in the regimes of :mod:`nonholo_envs.bench.single` (zero, uniform random, an analytic
controller's recorded episode given to every env from the recorded seed), for the v1 ids and
every action mode: SyncVectorEnv of N = 64 ``gym.make`` envs, and the batched env
(``gym.make_vec``, vector_entry_point) for N in {64, 1024, 8192} with its thread count fixed
at 1, fixed at 2, and chosen by measurement (the default, ``num_threads=None``), beside each
N's compiled limit in the same regime (:func:`nonholo_envs.bench.vector.compiled_limit`: the
right-hand sides alone, for the states, substep counts and actions of the same episode).
Rounds are interleaved; rates are medians with their ranges.  The last columns count the
rounds in which the default was at least as fast as one thread, and give the default's rate
over the compiled limit (median over rounds, per N).

    python -m nonholo_envs.bench.batched [--rounds 3] [--seconds 0.5] [--with-torch]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import gymnasium as gym
import numba
import numpy as np

import nonholo_envs
from nonholo_envs.bench.single import (
    RECORD_SEED,
    add_common_options,
    load_torch_as_in_training,
    recorded_actions,
)
from nonholo_envs.bench.vector import compiled_limit

#: the newest id of each task (what the benchmark trains on)
IDS = tuple(max((i for i in nonholo_envs.ENV_IDS if nonholo_envs.task_name(i) == task),
                key=lambda i: int(i.rsplit("-v", 1)[1]))
            for task in dict.fromkeys(map(nonholo_envs.task_name, nonholo_envs.ENV_IDS)))
SIZES = (64, 1024, 8192)
N_BATCHES = 64


def action_batches(space: gym.spaces.Box, regime: str, recorded, n_envs: int,
                   seed: int = 0) -> np.ndarray:
    """(N_BATCHES, n_envs, n_act) precomputed actions of the regime."""
    shape = (N_BATCHES, n_envs, *space.shape)
    if regime == "zero":
        return np.zeros(shape, dtype=np.float32)
    if regime == "policy":
        k = min(N_BATCHES, len(recorded))
        reps = np.resize(recorded[:k], (N_BATCHES, *space.shape))
        return np.broadcast_to(reps[:, None, :], shape).astype(np.float32)
    rng = np.random.default_rng(seed)
    return rng.uniform(space.low, space.high, shape).astype(np.float32)


def steps_per_second(envs, batches: np.ndarray, seconds: float, seed) -> float:
    """Env-steps/s of stepping ``envs`` through ``batches`` (cycled); warmed up first."""
    envs.reset(seed=seed)
    envs.step(batches[0])
    envs.reset(seed=seed)
    n, k, t0 = 0, 0, time.perf_counter()
    while True:
        envs.step(batches[k])
        n += 1
        k = k + 1 if k + 1 < len(batches) else 0
        if time.perf_counter() - t0 >= seconds and n >= 3:
            return n * batches.shape[1] / (time.perf_counter() - t0)


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=3, help="interleaved rounds")
    parser.add_argument("--seconds", type=float, default=0.5, help="seconds per case and round")
    parser.add_argument("--ids", default=",".join(IDS), help="comma-separated ids")
    parser.add_argument("--sizes", default=",".join(map(str, SIZES)),
                        help="comma-separated batch sizes")
    add_common_options(parser)
    args = parser.parse_args(argv)
    load_torch_as_in_training(args.with_torch)
    sizes = [int(s) for s in args.sizes.split(",")]
    threads = [1, 2, None] if numba.config.NUMBA_NUM_THREADS >= 2 else [1]
    cases = []  # (name, envs, batches, seed, threads)
    for env_id in args.ids.split(","):
        for mode in nonholo_envs.env_class(env_id).ACTION_MODES:
            recorded = recorded_actions(env_id, mode)
            for regime in ("zero", "random", "policy"):
                if regime == "policy" and recorded is None:
                    continue

                def seeds(n, regime=regime):
                    return [RECORD_SEED] * n if regime == "policy" else 0

                sync = gym.make_vec(env_id, num_envs=64, vectorization_mode="sync",
                                    action_mode=mode)
                cases.append((f"{env_id} {mode} {regime} sync64", sync,
                              action_batches(sync.single_action_space, regime, recorded, 64),
                              seeds(64), 1))
                for n in sizes:
                    for t in threads:
                        envs = gym.make_vec(env_id, num_envs=n,
                                            vectorization_mode="vector_entry_point",
                                            action_mode=mode, num_threads=t)
                        batches = action_batches(envs.single_action_space, regime, recorded,
                                                 n)
                        cases.append((f"{env_id} {mode} {regime} batched{n} t{t or 'auto'}",
                                      envs, batches, seeds(n), t))
                    cases.append((f"{env_id} {mode} {regime} limit{n}", envs, batches,
                                  seeds(n), None))
    rates: dict[str, list[float]] = {c[0]: [] for c in cases}
    for _ in range(args.rounds):
        for name, envs, batches, seed, _ in cases:
            if " limit" in name:
                rates[name].append(compiled_limit(envs, args.seconds, batches, seed))
            else:
                rates[name].append(steps_per_second(envs, batches, args.seconds, seed))
    rows = []
    for name, values in rates.items():
        env_id, mode, regime, kind = name.split(" ")[:4]
        row = {"case": name, "steps_per_s": float(np.median(values)),
               "range": [float(min(values)), float(max(values))]}
        if kind.startswith("batched") and name.endswith("tauto"):
            limit = np.array(rates[f"{env_id} {mode} {regime} limit{kind[7:]}"])
            row["of_limit"] = float(np.median(np.array(values) / limit))
        if kind != "sync64":
            sync = np.array(rates[f"{env_id} {mode} {regime} sync64"])
            row["x_sync64"] = float(np.median(np.array(values) / sync))
        rows.append(row)
    print("| id | mode | regime | SyncVectorEnv 64 | " + " | ".join(
        f"batched {n}: 1 / 2 / chosen threads" for n in sizes) + " | chosen >= 1 thread | "
        "chosen / compiled limit (" + " / ".join(map(str, sizes)) + ") |")
    print("|---|---|---|---:|" + "---:|" * len(sizes) + "---:|---:|")
    by = {r["case"]: r for r in rows}
    for name in rates:
        if not name.endswith("sync64"):
            continue
        stem = name[: -len(" sync64")]
        cells, shares, wins, total = [], [], 0, 0
        for n in sizes:
            one = by[f"{stem} batched{n} t1"]
            two = by.get(f"{stem} batched{n} t2", one)
            auto = by.get(f"{stem} batched{n} tauto", one)
            cells.append(f"{one['steps_per_s']:,.0f} / {two['steps_per_s']:,.0f} / "
                         f"{auto['steps_per_s']:,.0f}")
            shares.append(f"{auto['of_limit']:.0%}" if "of_limit" in auto else "-")
            if auto is not one:
                a = rates[f"{stem} batched{n} t1"]
                b = rates[f"{stem} batched{n} tauto"]
                wins += sum(y >= x for x, y in zip(a, b))
                total += len(a)
        env_id, mode, regime = stem.split(" ")
        print(f"| `{env_id}` | {mode} | {regime} | {by[name]['steps_per_s']:,.0f} | "
              + " | ".join(cells) + f" | {wins}/{total} | {' / '.join(shares)} |")
    result = {"rows": rows, "rounds": args.rounds, "seconds": args.seconds,
              "threads": [t or "chosen" for t in threads], "with_torch": args.with_torch}
    if args.json:
        Path(args.json).write_text(json.dumps(result, indent=2) + "\n")
    return result


if __name__ == "__main__":
    main()
