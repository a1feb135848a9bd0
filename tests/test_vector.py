"""Batched vector envs: step-for-step equal to N single envs, Gymnasium and SB3 contracts."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import nonholo_envs  # noqa: F401
from nonholo_envs.envs.vector import DiskTrackVectorEnv

CASES = [
    ("nonholo/DiskTrack-v0", {"action_mode": "nu", "episode_seconds": 1.0}),
    ("nonholo/DiskTrack-v0", {"action_mode": "torque", "reference": "random",
                              "randomize": {"m_D": 0.2, "a": 0.1}, "episode_seconds": 1.5}),
    ("nonholo/DiskTrack-v0", {"action_mode": "nu", "rotor_penalty": (0.3, 0.5),
                              "episode_seconds": 1.0}),
    ("nonholo/DiskTrack-v0", {"action_mode": "u", "max_tracking_error": 1.0,
                              "torque_disturbance": (1.0, 0.5, 0.5)}),
    ("nonholo/DiskPointToPoint-v0", {"action_mode": "nu", "t_f": 1.0}),
    ("nonholo/CraneTransport-v0", {"action_mode": "delta", "t_f": 2.0}),
    ("nonholo/CraneTransport-v0", {"action_mode": "torque", "randomize": {"m": 0.2}}),
    ("nonholo/DiskTrack-v1", {"action_mode": "torque", "episode_seconds": 1.5,
                              "tracking_scale": 0.05}),
    ("nonholo/CraneTransport-v1", {"action_mode": "delta", "t_f": 2.0}),
    ("nonholo/DiskPointToPoint-v1", {"action_mode": "nu", "t_f_range": (0.6, 1.2)}),
    ("nonholo/DiskPointToPoint-v1", {"action_mode": "torque", "t_f_range": (0.6, 1.2),
                                     "guide": "gramian", "rotor_penalty": (0.3, 0.5)}),
    ("nonholo/DiskPointToPoint-v1", {"action_mode": "nu", "t_f_range": (0.6, 1.2),
                                     "guide": "gramian", "max_tracking_error": 0.2,
                                     "randomize": {"a": 0.1}}),
    ("nonholo/DiskTrack-v2", {"action_mode": "nu", "episode_seconds": 1.0,
                              "observation_frame": "heading"}),
    ("nonholo/DiskPointToPoint-v1", {"action_mode": "torque", "t_f_range": (0.6, 1.2),
                                     "guide": "gramian", "observation_frame": "heading"}),
]


def _compare_infos(ib, is_):
    for key in is_:
        if key.startswith("_") or key in ("final_obs", "final_info", "params"):
            continue
        assert key in ib, key
        mask = is_["_" + key]
        np.testing.assert_array_equal(ib["_" + key], mask, err_msg=key)
        if is_[key].dtype == object:
            assert list(ib[key][mask]) == list(is_[key][mask]), key
        else:
            np.testing.assert_allclose(np.asarray(ib[key][mask], float),
                                       np.asarray(is_[key][mask], float), rtol=0, atol=1e-12,
                                       err_msg=key)


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
@pytest.mark.parametrize("env_id,kwargs", CASES)
def test_batched_env_reproduces_single_envs_through_autoresets(env_id, kwargs, mode):
    n = 3
    batched = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point",
                           autoreset_mode=mode, **kwargs)
    sync = gym.make_vec(env_id, num_envs=n, vectorization_mode="sync",
                        vector_kwargs={"autoreset_mode": mode}, **kwargs)
    assert batched.metadata["autoreset_mode"] == mode
    ob, _ = batched.reset(seed=7)
    os_, _ = sync.reset(seed=7)
    np.testing.assert_array_equal(ob, os_)
    rng = np.random.default_rng(0)
    ended = 0
    for _ in range(120):
        a = rng.uniform(-1, 1, batched.action_space.shape).astype(np.float32)
        rb, rs = batched.step(a), sync.step(a)
        np.testing.assert_allclose(rb[0], rs[0], rtol=0, atol=1e-12)
        np.testing.assert_allclose(rb[1], rs[1], rtol=0, atol=1e-12)
        np.testing.assert_array_equal(rb[2], rs[2])
        np.testing.assert_array_equal(rb[3], rs[3])
        _compare_infos(rb[4], rs[4])
        if mode == AutoresetMode.SAME_STEP and "final_obs" in rs[4]:
            for i in np.nonzero(rs[4]["_final_obs"])[0]:
                np.testing.assert_allclose(rb[4]["final_obs"][i], rs[4]["final_obs"][i],
                                           atol=1e-12)
                _compare_infos(rb[4]["final_info"], rs[4]["final_info"])
        ended += int(np.sum(rs[2] | rs[3]))
    assert ended >= 2  # the autoreset path ran


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
@pytest.mark.parametrize("env_id,extra", [
    ("nonholo/CraneTransport-v0", {}),
    ("nonholo/CraneTransport-v0", {"randomize": {"m": 0.2, "L": 0.1}}),
    ("nonholo/CraneTransport-v1", {}),  # the load, the goal and the swing drawn per episode
])
def test_crane_autoreset_is_batched_and_equals_the_templates_reset(mode, env_id, extra):
    """The crane's autoreset draws each env's plant, start and goal from its own np_random
    without calling the template's reset, and gives what SyncVectorEnv's resets give (params
    included)."""
    n, kwargs = 4, {"action_mode": "torque", "t_f": 0.5, **extra}
    batched = gym.make_vec(env_id, num_envs=n, autoreset_mode=mode,
                           vectorization_mode="vector_entry_point", **kwargs)
    sync = gym.make_vec(env_id, num_envs=n, vectorization_mode="sync",
                        vector_kwargs={"autoreset_mode": mode}, **kwargs)
    np.testing.assert_array_equal(batched.reset(seed=3)[0], sync.reset(seed=3)[0])

    def no_reset(**kwargs):
        raise AssertionError("the template's reset ran")

    for env in batched.unwrapped.envs:
        env.reset = no_reset
    rng = np.random.default_rng(1)
    ended = 0
    for _ in range(35):
        a = rng.uniform(-0.3, 0.3, batched.action_space.shape).astype(np.float32)
        (ob, rb, tb, trb, ib), (os_, rs, ts, trs, is_) = batched.step(a), sync.step(a)
        np.testing.assert_array_equal(ob, os_)
        np.testing.assert_array_equal(rb, rs)
        np.testing.assert_array_equal(tb | trb, ts | trs)
        _compare_infos(ib, is_)
        if "params" in is_:
            np.testing.assert_array_equal(ib["_params"], is_["_params"])
            assert list(ib["params"][is_["_params"]]) == list(is_["params"][is_["_params"]])
        if mode == AutoresetMode.SAME_STEP and "final_obs" in is_:
            np.testing.assert_array_equal(ib["_final_obs"], is_["_final_obs"])
            _compare_infos(ib["final_info"], is_["final_info"])
        assert [e.x_f for e in batched.unwrapped.envs] == list(sync.get_attr("x_f"))
        ended += int(np.sum(ts | trs))
    assert ended >= 2 * n  # every env reset at least twice


def test_make_vec_defaults_to_the_batched_env_and_its_spaces():
    envs = gym.make_vec("nonholo/DiskTrack-v0", num_envs=4)
    assert isinstance(envs.unwrapped, DiskTrackVectorEnv)
    assert envs.observation_space.shape == (4, 25) and envs.action_space.shape == (4, 3)
    assert envs.single_observation_space == gym.make("nonholo/DiskTrack-v0").observation_space
    obs, info = envs.reset(seed=[1, 2, 3, 4])
    assert obs.dtype == np.float32 and envs.observation_space.contains(obs)
    assert {"time", "torque", "params"} <= set(info)
    obs, rew, term, trunc, info = envs.step(envs.action_space.sample())
    assert rew.shape == (4,) and term.dtype == bool and trunc.dtype == bool
    assert envs.observation_space.contains(obs)
    # per-env seeds give per-env starts; the same seeds give the same starts
    again, _ = envs.reset(seed=[1, 2, 3, 4])
    first, _ = envs.reset(seed=[1, 2, 3, 4])
    np.testing.assert_array_equal(again, first)
    assert len({tuple(row) for row in first[:, :2]}) == 4
    envs.close()


def test_per_env_randomised_plants():
    envs = gym.make_vec("nonholo/DiskTrack-v0", num_envs=5, randomize={"m_D": 0.2})
    envs.reset(seed=0)
    masses = envs.unwrapped._P[:, 2]
    assert len(set(masses)) == 5 and np.all(np.abs(masses / 10.0 - 1) <= 0.2)
    assert np.all(envs.unwrapped._PN[:, 2] == 10.0)  # the layer keeps the nominal model


def test_bad_input_is_refused_clearly():
    envs = gym.make_vec("nonholo/DiskTrack-v0", num_envs=3)
    envs.reset(seed=0)
    with pytest.raises(ValueError, match=r"actions must have shape \(3, 3\)"):
        envs.step(np.zeros((2, 3)))
    a = np.zeros((3, 3))
    a[1, 0] = np.nan
    with pytest.raises(ValueError, match=r"finite; envs \[1\]"):
        envs.step(a)
    with pytest.raises(ValueError, match="num_envs must be an integer >= 1"):
        gym.make_vec("nonholo/DiskTrack-v0", num_envs=0, vectorization_mode="vector_entry_point")
    with pytest.raises(ValueError, match="autoreset_mode"):
        gym.make_vec("nonholo/DiskTrack-v0", num_envs=2, autoreset_mode="Whenever")
    with pytest.raises(ValueError, match="unknown action_mode 'v'"):
        gym.make_vec("nonholo/DiskTrack-v0", num_envs=2, action_mode="v")
    with pytest.raises(ValueError, match="reset got 2 seeds for 3 envs"):
        envs.reset(seed=[1, 2])


def test_sb3_vec_env_matches_dummy_vec_env_and_trains():
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env

    from nonholo_envs.envs.sb3_vec_env import make_sb3_vec_env

    kw = {"action_mode": "torque", "episode_seconds": 1.0}
    ours = make_sb3_vec_env("nonholo/DiskTrack-v0", 3, seed=5, env_kwargs=kw)
    ref = make_vec_env("nonholo/DiskTrack-v0", n_envs=3, seed=5, env_kwargs=kw)
    np.testing.assert_array_equal(ours.reset(), ref.reset())
    rng = np.random.default_rng(1)
    dones_seen = 0
    for _ in range(110):
        a = rng.uniform(-1, 1, (3, 3)).astype(np.float32)
        (ob, rb, db, ib), (os_, rs, ds, is_) = ours.step(a), ref.step(a)
        np.testing.assert_allclose(ob, os_, atol=1e-12)
        np.testing.assert_allclose(rb, rs, atol=1e-6)
        np.testing.assert_array_equal(db, ds)
        for x, y in zip(ib, is_):
            assert set(x) == set(y)  # every entry, of the single env's type
            for key in y:
                if key == "episode":
                    assert x[key]["l"] == y[key]["l"]
                    assert x[key]["r"] == pytest.approx(y[key]["r"], abs=1e-4)
                    continue
                assert type(x[key]) is type(y[key]), key
                if isinstance(y[key], (float, np.ndarray)):
                    np.testing.assert_allclose(x[key], y[key], atol=1e-12, err_msg=key)
                else:
                    assert x[key] == y[key], key
            if "terminal_observation" in y:
                dones_seen += 1
                np.testing.assert_allclose(x["terminal_observation"],
                                           y["terminal_observation"], atol=1e-12)
                assert x["episode"]["l"] == y["episode"]["l"]
    assert dones_seen == 6
    assert ours.get_attr("dt") == [0.02] * 3 and ours.get_attr("spec")[0].id.endswith("v0")
    with pytest.raises(ValueError, match="cannot set 'lean_target' per env"):
        ours.set_attr("lean_target", "upright", indices=[0])  # the batch reads it once
    ours.set_attr("reference_spec", "line", indices=[0])
    assert ours.get_attr("reference_spec") == ["line", "circle", "circle"]
    assert ours.env_method("physical_state", indices=1)[0]["q"].shape == (5,)
    model = PPO("MlpPolicy", ours, n_steps=64, batch_size=64, n_epochs=1, seed=0)
    model.learn(256)
    assert model.num_timesteps >= 256


def _disk_rows(mode: int, plants: str):
    """Disk kernel inputs over three blocks: mixed substep counts, randomised plants (every
    env, none: the layer's M, h reused for the plant, or some), disturbances, idle envs, and
    rows a lane must hand back (singular layer, a NaN action).  Returns (Y, act, dist,
    PlantPair, DiskActuation, Interval, active)."""
    from nonholo_envs.envs import _lanes
    from nonholo_envs.envs._stepping import DiskActuation, PlantPair, control_interval
    from nonholo_envs.plants import DiskRodRotors
    from nonholo_envs.sim import DISK_SUBSTEP

    rng = np.random.default_rng(mode)
    n = 2 * _lanes.LANES + 22
    p = DiskRodRotors()._p
    Y = np.zeros((n, 13))
    Y[:, 0] = np.pi / 2 + 0.1 * rng.standard_normal(n)
    Y[:, 1:5] = rng.uniform(-7, 7, (n, 4))
    Y[:, 5:10] = rng.standard_normal((n, 5))
    Y[:, 7] += 5.0
    Y[:, 8:10] *= rng.choice([1.0, 30.0, 300.0], (n, 2))  # 20 to ~200 substeps
    Y[:, 12] = rng.standard_normal(n)
    act = rng.standard_normal((n, 3)) * (3.0 if mode == 0 else 20.0)
    P = p * rng.uniform(0.9, 1.1, (n, 14))
    PN = np.tile(p, (n, 1))
    if plants != "randomised":
        nominal = np.ones(n, bool) if plants == "nominal" else rng.random(n) < 0.8
        nominal[3:6] = True  # the lanes handed back too
        P[nominal] = PN[nominal]
    dist = np.where(rng.random((n, 1)) < 0.3, rng.standard_normal((n, 3)), 0.0)
    active = rng.random(n) > 0.05
    Y[3, 7] = 0.01  # psi1' below psi_min: nu-mode layer singular
    Y[4, 0] = 1e-13  # sin(theta) ~ 0: the u and nu layers are singular
    act[5] = np.nan  # non-finite state
    active[3:6] = True
    actuation = DiskActuation(mode, np.array([5.0, 5.0, 5.0]), np.array([400.0, 400.0]), 0.5)
    return (Y, act, dist, PlantPair(P, 0, PN, 0), actuation,
            control_interval(0.02, DISK_SUBSTEP), active)


def _crane_rows(mode: int):
    """Crane kernel inputs: mixed substep counts, randomised plants, idle envs, and a row
    the scalar kernel fails on (a NaN action); as :func:`_disk_rows` without ``dist``."""
    from nonholo_envs.envs import _lanes
    from nonholo_envs.envs._stepping import CraneActuation, PlantPair, control_interval
    from nonholo_envs.plants import Crane
    from nonholo_envs.sim import CRANE_SUBSTEP

    rng = np.random.default_rng(10 + mode)
    n = 2 * _lanes.LANES + 22
    p = Crane()._p
    Y = np.zeros((n, 8))
    Y[:, 0] = rng.uniform(-2, 2, n)
    Y[:, 1] = rng.uniform(0.5, 2.5, n)
    Y[:, 2] = rng.uniform(-0.5, 0.5, n)
    Y[:, 3:6] = rng.standard_normal((n, 3)) * rng.choice([0.1, 3.0, 20.0], (n, 1))
    Y[:, 6:8] = rng.standard_normal((n, 2))
    act = rng.standard_normal((n, 2)) * (2.0 if mode == 0 else 1.0)
    P = p * rng.uniform(0.9, 1.1, (n, p.shape[0]))
    PN = np.tile(p, (n, 1))
    active = rng.random(n) > 0.05
    act[7] = np.nan
    active[7] = True
    actuation = CraneActuation(mode, np.array([3.0, 3.0]), np.array([0.2, 0.3]))
    return (Y, act, PlantPair(P, 0, PN, 0), actuation, control_interval(0.05, CRANE_SUBSTEP),
            active)


@pytest.mark.parametrize("plants", ["randomised", "nominal", "mixed"])
@pytest.mark.parametrize("mode", [0, 1, 2])  # torque, u, nu
def test_simd_lanes_are_bit_for_bit_the_scalar_kernel(mode, plants):
    """The SIMD lane kernel (envs/_lanes.py) against the scalar batch kernel it replaces:
    identical states, statuses, torques and substep counts on :func:`_disk_rows`."""
    from nonholo_envs.envs import _lanes
    from nonholo_envs.envs._stepping import BatchOutputs
    from nonholo_envs.envs.vector import _disk_step_batch

    Y, act, dist, plant_pair, actuation, interval, active = _disk_rows(mode, plants)
    n = Y.shape[0]
    out = []
    for kernel in (_disk_step_batch, _lanes.disk_step_lanes):
        res = BatchOutputs(Y.copy(), np.full(n, -1), np.zeros((n, 3)),
                           np.zeros(n, dtype=np.int64))
        handed = kernel(Y, act, dist, plant_pair, actuation, interval, active, res)
        out.append((res, handed))
    (scalar, _), (lanes, handed) = out
    for a, b in zip(scalar, lanes):
        np.testing.assert_array_equal(a, b)
    status = scalar[1][active]
    assert len(np.unique(scalar[3][active])) > 3  # blocks with mixed substep counts
    assert np.count_nonzero(status != 0) == 1 + mode  # NaN; + sin(theta) ~ 0; + psi1'
    # only the lanes the scalar kernel fails on, plus the few leaving the fast path, go back
    assert np.count_nonzero(status != 0) <= handed <= 5


@pytest.mark.parametrize("mode", [0, 1, 2])  # torque, v, delta
def test_crane_simd_lanes_are_bit_for_bit_the_scalar_kernel(mode):
    """As above for the crane, on :func:`_crane_rows`."""
    from nonholo_envs.envs import _lanes
    from nonholo_envs.envs._stepping import BatchOutputs
    from nonholo_envs.envs.vector import _crane_step_batch

    Y, act, plant_pair, actuation, interval, active = _crane_rows(mode)
    n = Y.shape[0]
    out = []
    for kernel in (_crane_step_batch, _lanes.crane_step_lanes):
        res = BatchOutputs(Y.copy(), np.full(n, -1), np.zeros((n, 2)),
                           np.zeros(n, dtype=np.int64))
        handed = kernel(Y, act, np.zeros((n, 0)), plant_pair, actuation, interval, active, res)
        out.append((res, handed))
    (scalar, _), (lanes, handed) = out
    for a, b in zip(scalar, lanes):
        np.testing.assert_array_equal(a, b)
    status = scalar[1][active]
    assert len(np.unique(scalar[3][active])) > 3
    assert np.count_nonzero(status != 0) == 1
    assert 1 <= handed <= 3


@pytest.mark.parametrize("model", [0, 1])  # exact, thesis (the scalar kernel's alone)
@pytest.mark.parametrize("mode", [0, 1, 2])
def test_the_single_envs_one_lane_step_is_bit_for_bit_the_scalar_kernel(mode, model):
    """The single envs' control interval (``disk_step_one``, ``crane_step_one``: the lanes'
    arithmetic on one lane) against the scalar kernel, row by row on the rows above: the
    same state, status, torque and substeps, the rows a lane would hand back and the
    thesis model (which only the scalar kernel has) included."""
    from nonholo_envs.envs import _lanes
    from nonholo_envs.envs import _stepping as st

    Y, act, dist, plant_pair, actuation, interval, _ = _disk_rows(mode, "mixed")
    statuses = set()
    for i in range(Y.shape[0]):
        row = (plant_pair.params[i], model, plant_pair.nominal_params[i], model)
        args = (Y[i], act[i], dist[i], row, tuple(actuation), tuple(interval))
        one, scalar = _lanes.disk_step_one(*args), st.disk_env_step(*args)
        for a, b in zip(one, scalar):
            np.testing.assert_array_equal(a, b)
        statuses.add(int(scalar[1]))
    assert len(statuses) == (2 if mode == 0 else 3) or model == 1
    Y, act, plant_pair, actuation, interval, _ = _crane_rows(mode)
    for i in range(Y.shape[0]):
        row = (plant_pair.params[i], model, plant_pair.nominal_params[i], model)
        args = (Y[i], act[i], row, tuple(actuation), tuple(interval))
        for a, b in zip(_lanes.crane_step_one(*args), st.crane_env_step(*args)):
            np.testing.assert_array_equal(a, b)


def test_batched_info_merge_equals_gymnasiums_add_info():
    """_add_infos (the batched envs' merge of reset infos) equals Gymnasium's _add_info called
    env by env: same keys in the same order, dtypes, values and masks."""
    venv = DiskTrackVectorEnv(num_envs=5, episode_seconds=1.0)
    pairs = [
        (1, {"time": 0.0, "n": 3, "ok": True, "torque": np.array([1.0, 2.0]), "obj": "a",
             "nested": {"x": 1.5}, "flag": np.bool_(True), "f32": np.float32(2.5)}),
        (3, {"time": 1.0, "n": 4, "ok": False, "torque": np.array([3.0, 4.0]), "obj": None,
             "nested": {"x": 2.5}, "flag": np.bool_(False), "f32": np.float32(1.5),
             "mixed": 1}),
        (4, {"time": 2, "n": 5, "ok": True, "torque": np.array([5.0, 6.0]), "obj": (1, 2),
             "nested": {"x": 3.5, "y": "z"}, "mixed": 2.0}),
    ]
    start = {"time": np.arange(5.0), "_time": np.zeros(5, dtype=bool)}
    ref = {k: v.copy() for k, v in start.items()}
    for i, info in pairs:
        ref = venv._add_info(ref, info, i)
    got = venv._add_infos({k: v.copy() for k, v in start.items()}, pairs)
    assert list(got) == list(ref)

    def same(a, b):
        if isinstance(a, dict):
            assert list(a) == list(b)
            for key in a:
                same(a[key], b[key])
        else:
            assert a.dtype == b.dtype and a.shape == b.shape
            assert list(a.ravel()) == list(b.ravel())

    same(got, ref)


@pytest.mark.parametrize("n_blocks,n_threads", [(1, 2), (2, 2), (7, 2), (32, 2), (33, 3)])
def test_blocks_are_spread_over_the_threads_shares(n_blocks, n_threads):
    """The lane kernel's blocks come sorted by cost; each thread's contiguous share of the
    parallel loop gets every n_threads-th of them, so that the shares cost about the same."""
    from nonholo_envs.envs._lanes import spread_blocks

    order = spread_blocks(n_blocks, n_threads)
    assert sorted(order) == list(range(n_blocks))
    cost = np.sort(np.random.default_rng(n_blocks).uniform(1.0, 5.0, n_blocks))  # substeps
    bounds = np.linspace(0, n_blocks, n_threads + 1).round().astype(int)
    shares = [cost[order[lo:hi]].sum() for lo, hi in zip(bounds[:-1], bounds[1:])]
    assert max(shares) - min(shares) <= cost.max() + 1e-12
    sorted_shares = [cost[lo:hi].sum() for lo, hi in zip(bounds[:-1], bounds[1:])]
    if n_blocks >= 7:  # in sorted order the last share would be the dearest by far
        assert max(shares) - min(shares) < 0.5 * (max(sorted_shares) - min(sorted_shares))
