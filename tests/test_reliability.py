"""Bad input, undefined states and bounded work of the environments (each case once failed
silently, hung or raised a confusing error)."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import nonholo_envs  # noqa: F401
from nonholo_envs.envs import CraneLimits, DiskLimits
from nonholo_envs.envs.crane import CraneTask
from nonholo_envs.envs.sb3_vec_env import make_sb3_vec_env
from nonholo_envs.plants import DiskParams
from nonholo_envs.sim import DISK_SUBSTEP, MAX_SUBSTEPS

IDS = ("nonholo/DiskTrack-v0", "nonholo/DiskPointToPoint-v0", "nonholo/CraneTransport-v0")


@pytest.mark.parametrize("env_id", IDS)
def test_reset_options_are_checked(env_id):
    env = gym.make(env_id)
    with pytest.raises(ValueError, match="reset options must be a dict or None"):
        env.reset(options="bogus")
    with pytest.raises(ValueError, match="unknown reset option.*'initial_statee'.*allowed: "
                                         "'initial_state'"):
        env.reset(options={"initial_statee": "thesis"})
    env.reset(seed=0, options={"initial_state": "thesis"})


@pytest.mark.parametrize("make,match", [
    (lambda: DiskLimits(torque=5), r"DiskLimits.torque must be 3 finite numbers > 0, got 5"),
    (lambda: DiskLimits(rotor_speed=(400, -1)), "DiskLimits.rotor_speed must be 2 finite"),
    (lambda: CraneLimits(torque="big"), "CraneLimits.torque must be 2 finite numbers"),
    (lambda: CraneTask(x_f=0), r"CraneTask.x_f must be a finite number > 0, got 0"),
    (lambda: CraneTask(x_f=math.nan), "CraneTask.x_f must be a finite number > 0, got nan"),
    (lambda: gym.make("nonholo/CraneTransport-v0", beta=0.1),
     r"beta \(the filter time constants of \(6.23\), s\) must be 2 finite numbers > 0"),
    (lambda: gym.make("nonholo/DiskTrack-v0", torque_disturbance=1.0),
     "torque_disturbance .* must be 3 finite numbers >= 0"),
    (lambda: gym.make("nonholo/CraneTransport-v0", randomize={"L": 0.3, "l": 0.3}),
     r"randomize=.* can draw an invalid plant \(at L x1.3, l x0.7\).*L must be < l"),
    (lambda: gym.make("nonholo/DiskTrack-v0", randomize={"a": True}),
     r"randomize\['a'\] must be in \[0, 1\)"),
])
def test_bad_parameters_are_refused_at_construction(make, match):
    with pytest.raises(ValueError, match=match):
        make()


def test_valid_randomisation_never_draws_an_invalid_plant():
    env = gym.make("nonholo/CraneTransport-v0", randomize={"L": 0.2, "l": 0.2})
    for seed in range(300):  # 0.2: L <= 2.5 * 1.2 = 3 < l >= 4 * 0.8 = 3.2 at every draw
        env.reset(seed=seed)
    vec = gym.make_vec("nonholo/CraneTransport-v0", num_envs=4,
                       vectorization_mode="vector_entry_point", randomize={"L": 0.2, "l": 0.2})
    vec.reset(seed=0)
    for _ in range(5):
        vec.step(np.zeros((4, 2)))


def test_a_state_too_fast_to_integrate_is_refused_at_reset():
    env = gym.make("nonholo/DiskTrack-v0", action_mode="torque", limits=None)
    y = np.zeros(13)
    y[0], y[7], y[8] = math.pi / 2, 4.0, 1e9
    with pytest.raises(ValueError, match="turns at 1e\\+09 rad/s.*more than 25000 substeps"):
        env.reset(options={"initial_state": y})
    tiny = gym.make("nonholo/DiskTrack-v0", params=DiskParams(a=1e-6))
    with pytest.raises(ValueError, match="more than 25000 substeps"):
        tiny.reset(seed=0)  # psi1' = speed / a = 5e6 rad/s
    crane = gym.make("nonholo/CraneTransport-v0")
    with pytest.raises(ValueError, match="more than 25000 substeps"):
        crane.reset(options={"initial_state": [0, 1.45, 0, 0, 1e12, 0]})


def test_a_step_never_takes_more_than_the_substep_bound():
    """Rotor 1 spun up past the bound's rate ends the episode ("substep_limit"), single and
    batched, instead of a step that never returns."""
    w_limit = DISK_SUBSTEP.max_rate(0.02, MAX_SUBSTEPS)
    y = np.zeros(13)
    y[0], y[7], y[8] = math.pi / 2, 4.0, w_limit - 400.0  # ~ 15 steps of +5 N m below it
    action = np.array([0.0, 1.0, 0.0], dtype=np.float32)
    env = gym.make("nonholo/DiskTrack-v0", action_mode="torque", limits=None)
    env.reset(seed=0, options={"initial_state": y})
    n_steps = 0
    terminated = False
    while not terminated and n_steps < 60:
        _, _, terminated, _, info = env.step(action)
        n_steps += 1
    assert info["termination"] == "substep_limit" and info["substeps"] > MAX_SUBSTEPS
    assert n_steps > 3
    vec = gym.make_vec("nonholo/DiskTrack-v0", num_envs=3, action_mode="torque", limits=None,
                       vectorization_mode="vector_entry_point")
    vec.reset(seed=0, options={"initial_state": y})
    for _ in range(n_steps):
        _, _, terms, _, infos = vec.step(np.tile(action, (3, 1)))
    assert terms.all() and list(infos["termination"]) == ["substep_limit"] * 3


@pytest.mark.parametrize("env_id", IDS)
def test_stepping_before_reset_or_after_the_end_is_an_error(env_id):
    env = gym.make(env_id).unwrapped  # no OrderEnforcing wrapper: the env itself refuses
    action = np.zeros(env.action_space.shape, dtype=np.float32)
    with pytest.raises(gym.error.ResetNeeded, match="before calling env.reset"):
        env.step(action)
    env.reset(seed=0)
    mode_kwargs = {"nonholo/CraneTransport-v0": {"t_f": 0.2}}.get(env_id,
                                                                  {"episode_seconds": 0.1})
    short = gym.make(env_id, **mode_kwargs).unwrapped
    short.reset(seed=0)
    ended = False
    while not ended:
        _, _, terminated, truncated, _ = short.step(action)
        ended = terminated or truncated
    with pytest.raises(gym.error.ResetNeeded, match="the episode has ended"):
        short.step(action)
    short.reset(seed=1)
    short.step(action)
    vec = gym.make_vec(env_id, num_envs=2, vectorization_mode="vector_entry_point")
    with pytest.raises(gym.error.ResetNeeded, match="before calling env.reset"):
        vec.step(np.zeros((2, *env.action_space.shape)))


def test_a_fallen_disk_is_not_stepped_on():
    env = gym.make("nonholo/DiskTrack-v0", action_mode="torque").unwrapped
    env.reset(seed=0)
    terminated = False
    while not terminated:
        _, _, terminated, truncated, info = env.step(np.ones(3, dtype=np.float32))
        assert not truncated
    assert info["termination"] == "fallen"
    lean = env.physical_state()["q"][0]
    with pytest.raises(gym.error.ResetNeeded):
        env.step(np.ones(3, dtype=np.float32))
    assert env.physical_state()["q"][0] == lean  # nothing simulated


def test_set_attr_is_honoured_per_env_or_refused():
    venv = make_sb3_vec_env("nonholo/DiskPointToPoint-v0", n_envs=3, seed=0)
    for name in ("action_scale", "max_tracking_error", "lean_limit", "episode_seconds",
                 "torque_disturbance", "dt"):
        with pytest.raises(ValueError, match=f"cannot set '{name}' per env.*settable per env"):
            venv.set_attr(name, 1.0)
    with pytest.raises(ValueError, match="target0 .* must be 2 finite numbers"):
        venv.set_attr("target0", 3.0)
    venv.reset()
    venv.set_attr("target0", (4.0, -2.0), indices=[1])
    venv.set_attr("base_params", DiskParams(m_D=15.0), indices=[2])
    obs = venv.reset()
    inner = venv.venv.venv.unwrapped  # VecMonitor -> SB3VecEnv -> the batched env
    assert [tuple(e.target) for e in inner.envs] == [(10.0, 10.0), (4.0, -2.0), (10.0, 10.0)]
    assert abs(obs[1, 13] - obs[0, 13]) > 5.0  # P2 - r_c sees env 1's own target
    venv.step(np.zeros((3, 3)))
    assert inner._P[2, 0] == inner._P[0, 0] and inner.envs[2].plant.params.m_D == 15.0
    assert not np.array_equal(inner._P[2], inner._P[0])  # env 2 steps its own plant
    with pytest.raises(ValueError, match="base_params must be a DiskParams"):
        venv.set_attr("base_params", 3.0)
    venv.close()


def test_a_slow_first_use_prints_one_notice(monkeypatch, capsys):
    import time

    from nonholo_envs import _notice

    monkeypatch.setattr(_notice, "NOTICE_AFTER", 0.05)
    monkeypatch.setattr(_notice, "_done", set())
    monkeypatch.setattr(_notice, "_said", set())
    for _ in range(2):  # the first run is slow (compiling): one line; the second is silent
        with _notice.first_use_notice("disk environment", "test.step"):
            time.sleep(0.3)
    with _notice.first_use_notice("disk environment", "test.reset"):  # said once per kind
        time.sleep(0.3)
    err = capsys.readouterr().err
    assert err.count("nonholo_envs: compiling the disk environment kernels") == 1
    with _notice.first_use_notice("crane environment"):  # a fast first use says nothing
        pass
    assert capsys.readouterr().err == ""
    env = gym.make("nonholo/CraneTransport-v0")  # the envs' first reset and step go through it
    env.reset(seed=0)
    env.step(env.action_space.sample())
    assert {"CraneTransportEnv.reset", "CraneTransportEnv.step"} <= _notice._done
