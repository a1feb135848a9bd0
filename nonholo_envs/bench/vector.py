"""Steps per second of the nonholo tasks next to Gymnasium peers, single and batched.

Prints, on this machine and in one process: Gymnasium's Pendulum-v1 and MuJoCo's
InvertedDoublePendulum-v5 (if mujoco is installed: ``pip install -e ".[bench]"``) via gym.make;
each nonholo task via gym.make (torque mode, default limits), a Gymnasium SyncVectorEnv of 64
of them, and the batched env (``gym.make_vec``, vector_entry_point) for N = 64, 1024, 8192; and
the compiled limit: the right-hand-side evaluations alone (the batched env's SIMD lane
right-hand side for the same states, blocks and substep counts, 4 per RK4 substep, one parallel
numba loop).  Everything is measured in interleaved rounds and
reported as medians (this machine's speed drifts by tens of percent over a minute).  The
substep rule is the plant issue's: the accuracy is unchanged, only the bookkeeping differs.

    python -m nonholo_envs.bench.vector [--quick]
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np
from numba import njit, prange

import nonholo_envs  # noqa: F401
from nonholo_envs.envs import _lanes as lanes
from nonholo_envs.envs._stepping import DiskActuation, control_interval
from nonholo_envs.sim import CRANE_SUBSTEP, DISK_SUBSTEP


def single_rate(env_id: str, seconds: float, **kwargs) -> float:
    env = gym.make(env_id, **kwargs)
    rng = np.random.default_rng(0)
    env.reset(seed=0)
    env.action_space.seed(0)
    acts = [env.action_space.sample() * 0.0 for _ in range(1)]
    env.step(acts[0])  # compile / warm up
    env.reset(seed=0)
    n, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        _, _, term, trunc, _ = env.step(acts[0] if kwargs else env.action_space.sample())
        n += 1
        if term or trunc:
            env.reset(seed=int(rng.integers(1 << 30)))
    return n / (time.perf_counter() - t0)


def vector_rate(envs, seconds: float) -> float:
    envs.reset(seed=0)
    a = np.zeros(envs.action_space.shape, dtype=np.float32)
    envs.step(a)  # compile / warm up
    n, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds or n == 0:
        envs.step(a)
        n += 1
    return n * envs.num_envs / (time.perf_counter() - t0)


@njit(cache=True, parallel=True)
def _lane_rhs_only(Bs, n_max, plant, mode, C, same_model, n_params):
    """4 right-hand sides per substep of every block, nothing else (no RK4 bookkeeping);
    the layer's M, h serve the plant where the step kernel reuses them."""
    for blk in prange(Bs.shape[0]):
        B = Bs[blk]
        nominal = same_model and lanes.block_is_nominal(B, n_params)
        for _ in range(4 * n_max[blk]):
            for ln in range(lanes.LANES):  # a new state each time: nothing can be hoisted
                B[(lanes._YT + 5) * lanes.LANES + ln] += 1e-12
            if plant == lanes.DISK:
                lanes._disk_stage(B, mode, 0, C, nominal)
            else:
                lanes._crane_stage(B, mode, 0, C)


def compiled_limit(envs, seconds: float, batches: np.ndarray | None = None,
                   seed: int | list[int] = 0, states: int = 4) -> float:
    """Env-steps/s if a step cost only its right-hand-side evaluations: the SIMD lane
    right-hand side of the batched env, for the same states, blocks and substep counts.

    ``batches``: (k, N, n_act) actions of the regime measured (None: zero actions, from the
    state after one zero step).  With them the limit is taken at ``states`` points of the
    episode that the rate measurement steps through (the env reset with ``seed``, then the
    batches cycled): after steps ``k / (2 states)``, ``3 k / (2 states)``, ..., each with the
    substep counts and actions of its next step, and timed in turn."""
    base = envs.unwrapped
    act = base.envs[0].actuation
    plant, C, loads = limit_blocks(envs, batches, seed, states)

    def call():
        for Bs, n_max in loads:
            _lane_rhs_only(Bs, n_max, plant, act.mode, C, base._model == base._nominal_model,
                           base._P.shape[1])

    call()
    reps, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds or reps == 0:
        call()
        reps += 1
    return reps * base.num_envs * len(loads) / (time.perf_counter() - t0)


def limit_blocks(envs, batches: np.ndarray | None = None, seed: int | list[int] = 0,
                 states: int = 4) -> tuple[int, np.ndarray, list[tuple[np.ndarray, np.ndarray]]]:
    """The work :func:`compiled_limit` times: (plant code, block constants, and per state
    the filled lane blocks with each block's substep count)."""
    base = envs.unwrapped
    if batches is None:
        batches, states = np.zeros((2, *envs.action_space.shape), dtype=np.float32), 1
    e0 = base.envs[0]
    n = base.num_envs
    act = e0.actuation
    if isinstance(act, DiskActuation):
        plant, rule, dist = lanes.DISK, DISK_SUBSTEP, np.zeros((n, 3))
        C = np.array([*act.tau_max, *act.omega_max, act.psi_min])
    else:
        plant, rule, dist = lanes.CRANE, CRANE_SUBSTEP, np.zeros((n, 0))
        C = np.array([*act.u_max, *act.beta])
    k = len(batches)
    at = sorted({max(1, (2 * j + 1) * k // (2 * states)) for j in range(states)})
    envs.reset(seed=seed)
    loads, done = [], 0
    for stop in at:
        while done < stop:
            envs.step(batches[done % k])
            done += 1
        phys = batches[done % k].astype(np.float64) * base.action_scale
        order, counts = lanes.order_by_substeps(plant, base._Y, np.ones(n, dtype=bool),
                                                base.dt, control_interval(base.dt, rule))
        n_blocks = (n + lanes.LANES - 1) // lanes.LANES
        Bs = np.zeros((n_blocks, lanes._ROWS * lanes.LANES))
        n_max = np.array([lanes.fill_block(Bs[b], base._Y, phys, base._P, base._PN, dist,
                                           order, counts, b * lanes.LANES,
                                           min(n, (b + 1) * lanes.LANES), base.dt)
                          for b in range(n_blocks)])
        loads.append((Bs, n_max))
    return plant, C, loads


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="shorter timings, N <= 1024")
    parser.add_argument("--rounds", type=int, default=3,
                        help="interleaved rounds; rates and ratios are medians over them")
    args = parser.parse_args()
    secs = 0.5 if args.quick else 1.0
    rounds = 1 if args.quick else args.rounds
    kw = {"action_mode": "torque"}
    ids = list(nonholo_envs.ENV_IDS)
    vecs = {env_id: {n: gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point",
                                     **kw) for n in ((64, 1024) if args.quick else
                                                     (64, 1024, 8192))} for env_id in ids}
    syncs = {env_id: gym.make_vec(env_id, num_envs=64, vectorization_mode="sync", **kw)
             for env_id in ids}
    rates: dict[str, list[float]] = {}

    def record(name, rate):
        rates.setdefault(name, []).append(rate)

    try:
        import mujoco  # noqa: F401

        have_mujoco = True
    except ImportError:
        have_mujoco = False
    for _ in range(rounds):  # interleaved, so that drifts in machine speed hit all alike
        record("Pendulum-v1 (gym.make)", single_rate("Pendulum-v1", secs))
        if have_mujoco:
            record("InvertedDoublePendulum-v5 (gym.make, MuJoCo)",
                   single_rate("InvertedDoublePendulum-v5", secs))
        for env_id in ids:
            record(f"{env_id} (gym.make, torque)", single_rate(env_id, secs, **kw))
            record(f"{env_id} SyncVectorEnv N=64", vector_rate(syncs[env_id], secs))
            for n, envs in vecs[env_id].items():
                record(f"{env_id} batched N={n}", vector_rate(envs, secs))
            record(f"{env_id} compiled RHS limit N=1024", compiled_limit(vecs[env_id][1024],
                                                                         secs))
    med = {name: float(np.median(v)) for name, v in rates.items()}

    def ratio(a, b):
        return float(np.median(np.array(rates[a]) / np.array(rates[b])))

    width = max(len(k) for k in med)
    print(f"{'':{width}}  steps/s (median of {rounds} interleaved rounds of {secs:g} s)")
    if not have_mujoco:
        print("InvertedDoublePendulum-v5: unavailable (pip install -e '.[bench]')")
    for name, rate in med.items():
        print(f"{name:{width}}  {rate:12,.0f}")
    print()
    for env_id in ids:
        single = f"{env_id} (gym.make, torque)"
        parts = [f"single / Pendulum-v1 = {ratio(single, 'Pendulum-v1 (gym.make)'):.2f}"]
        if have_mujoco:
            parts.append("single / InvertedDoublePendulum-v5 = "
                         f"{ratio(single, 'InvertedDoublePendulum-v5 (gym.make, MuJoCo)'):.2f}")
        b1024 = f"{env_id} batched N=1024"
        parts.append(f"batched(1024) / SyncVectorEnv(64) = "
                     f"{ratio(b1024, f'{env_id} SyncVectorEnv N=64'):.1f}")
        parts.append(f"batched(1024) / compiled limit = "
                     f"{ratio(b1024, f'{env_id} compiled RHS limit N=1024'):.0%}")
        print(f"{env_id}: " + ", ".join(parts))


if __name__ == "__main__":
    main()
