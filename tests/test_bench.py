"""The single-env benchmark compares like with like (issue 16): the same kind of precomputed
action sequence for every side, the policy regime replaying a controller's own episode."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import nonholo_envs  # noqa: F401
from nonholo_envs.bench import single

pytest.importorskip("mujoco")


def test_action_sequences_are_precomputed_per_regime():
    env = gym.make("nonholo/DiskTrack-v1", action_mode="nu")
    zero = single.action_sequence(env.action_space, "zero", None)
    rand = single.action_sequence(env.action_space, "random", None)
    assert zero.shape == rand.shape == (single.N_ACTIONS, 3) and not zero.any()
    assert rand.dtype == np.float32 and rand.min() < -0.99 and rand.max() > 0.99
    np.testing.assert_array_equal(rand, single.action_sequence(env.action_space, "random",
                                                               None))


def test_the_policy_regime_replays_the_controllers_episode():
    from agents.policies import analytic_policy

    acts = single.recorded_actions("nonholo/CraneTransport-v1", "delta")
    env = gym.make("nonholo/CraneTransport-v1", action_mode="delta")
    policy = analytic_policy("plan-lqr", env)
    obs, _ = env.reset(seed=single.RECORD_SEED)
    state, start = None, np.array([True])
    for _ in range(len(acts)):  # the controller itself, closed loop
        action, state = policy.predict(obs, state, start, deterministic=True)
        start = np.array([False])
        obs, *_ = env.step(action)
    closed = env.unwrapped.physical_state()["q"]
    env.reset(seed=single.RECORD_SEED)
    for a in acts:  # the replay
        env.step(a)
    np.testing.assert_array_equal(env.unwrapped.physical_state()["q"], closed)
    assert len(acts) == 200  # a full episode
    assert single.recorded_actions("nonholo/CraneTransport-v1", "torque") is not None  # thesis


def test_every_mode_and_regime_is_measured_against_the_peer(capsys):
    result = single.main(["--rounds", "1", "--seconds", "0.05", "--ids",
                          "nonholo/CraneTransport-v1"])
    cases = {row["case"] for row in result["rows"]}
    assert cases == {f"nonholo/CraneTransport-v1 {m} {r}" for m in ("torque", "v", "delta")
                     for r in single.REGIMES}
    assert all(row["steps_per_s"] > 0 and row["ratio"] > 0 for row in result["rows"])
    assert "| `nonholo/CraneTransport-v1` | delta | random |" in capsys.readouterr().out


def test_the_batched_bench_measures_the_newest_id_of_each_task():
    from nonholo_envs.bench.batched import IDS

    assert IDS == ("nonholo/DiskTrack-v2", "nonholo/DiskPointToPoint-v1",
                   "nonholo/CraneTransport-v1")
    assert len({nonholo_envs.task_name(i) for i in nonholo_envs.ENV_IDS}) == len(IDS)


def test_the_compiled_limit_is_taken_in_the_regime_measured():
    """Under random torques the rotors spin up, so a step integrates more substeps than at
    zero torque (where they stay near rest): the limit's work, taken on the states and
    substep counts of the same episode, is larger, with the regime's own actions."""
    from nonholo_envs.bench.batched import action_batches
    from nonholo_envs.bench.vector import compiled_limit, limit_blocks

    envs = gym.make_vec("nonholo/DiskTrack-v2", num_envs=64,
                        vectorization_mode="vector_entry_point", action_mode="torque")
    rand = action_batches(envs.single_action_space, "random", None, 64)
    zero = action_batches(envs.single_action_space, "zero", None, 64)

    def substeps(loads):  # the substeps the timed loop integrates, per state taken
        return sum(int(n_max.sum()) for _, n_max in loads) / len(loads)

    random_loads, zero_loads = limit_blocks(envs, rand)[2], limit_blocks(envs, zero)[2]
    assert len(random_loads) == len(zero_loads) == 4  # four points of the episode
    assert substeps(random_loads) > 1.2 * substeps(zero_loads)  # deterministic: seeded
    assert substeps(random_loads) > 1.2 * substeps(limit_blocks(envs)[2])  # one zero step
    # the blocks hold the regime's own actions: the random torques, not zeros
    assert np.abs(random_loads[0][0]).sum() > np.abs(zero_loads[0][0]).sum()
    assert compiled_limit(envs, 0.05, rand) > 0


def test_the_batched_bench_reports_the_share_of_the_compiled_limit(capsys):
    from nonholo_envs.bench import batched

    result = batched.main(["--rounds", "1", "--seconds", "0.02", "--sizes", "64", "--ids",
                           "nonholo/CraneTransport-v1"])
    chosen = [r for r in result["rows"] if r["case"].endswith("batched64 tauto")]
    # a share, not its size: 0.02 s windows beside other processes put it anywhere from
    # 0.08 to above 5 (the two are timed apart)
    assert len(chosen) == 9 and all(0 < r["of_limit"] < math.inf for r in chosen)
    out = capsys.readouterr().out
    assert "chosen / compiled limit (64)" in out and out.count("%") >= 9
