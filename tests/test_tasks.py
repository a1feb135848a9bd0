"""The tasks layer: each task written once (the single and the batched env call the same
compiled functions) and described by a public TaskSpec that the controllers read."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import nonholo_envs  # noqa: F401
from nonholo_envs.envs import crane as crane_env
from nonholo_envs.envs import disk as disk_env
from nonholo_envs.envs import vector
from nonholo_envs.tasks import TaskSpec
from nonholo_envs.tasks import crane as crane_task
from nonholo_envs.tasks import disk as disk_task


@pytest.mark.parametrize("batch, single", [
    (disk_task.track_outcome_batch, disk_task.track_outcome),
    (disk_task.p2p_outcome_batch, disk_task.p2p_outcome),
    (crane_task.outcome_batch, crane_task.outcome),
    (crane_task.observe_batch, crane_task.observe),
])
def test_batched_kernels_call_the_single_envs_task_functions(batch, single):
    # the batch kernel's loop body is the per-env function itself, not a copy of its maths
    assert single.__name__ in batch.py_func.__code__.co_names
    assert batch.py_func.__globals__[single.__name__] is single


def test_single_and_batched_envs_use_the_same_task_modules():
    assert disk_env.disk_task is vector.disk_task is disk_task
    assert crane_env.crane_task is vector.crane_task is crane_task


@pytest.mark.parametrize("name, calls", [
    ("track_outcome", ("nonholo/DiskTrack-v0", disk_env, "disk_task")),
    ("p2p_outcome", ("nonholo/DiskPointToPoint-v0", disk_env, "disk_task")),
    ("outcome", ("nonholo/CraneTransport-v0", crane_env, "crane_task")),
])
def test_the_single_env_steps_through_the_task_function(name, calls, monkeypatch):
    env_id, module, alias = calls
    seen = []
    real = getattr(module, alias)

    class Spy:  # the task module as the env sees it, recording the calls of ``name``
        def __getattr__(self, attr):
            value = getattr(real, attr)
            if attr == name:
                return lambda *args: seen.append(attr) or value(*args)
            return value

    monkeypatch.setattr(module, alias, Spy())
    env = gym.make(env_id)
    env.reset(seed=0)
    env.step(env.action_space.sample() * 0)
    assert seen == [name]


def _physical(env) -> dict[str, float]:
    """The physical quantities behind the observation entries, from the env's state."""
    base = env.unwrapped
    y = base._y
    if isinstance(base, crane_env.CraneTransportEnv):
        task = base.task
        v = y[6:8] if base.action_mode == "delta" else base._v_held
        return {"x - x_f": y[0] - task.x_f, "x_dot": y[3], "theta": y[1],
                "theta_dot": y[4], "alpha": y[2], "alpha_dot": y[5], "v1": v[0],
                "v2": v[1], "t_f - t": base.t_f - base._t}
    out = {"theta - pi/2": y[0] - np.pi / 2, "theta_dot": y[5], "sin(phi)": np.sin(y[1]),
           "cos(phi)": np.cos(y[1]), "phi_dot": y[6], "psi1_dot": y[7],
           "sin(alpha1)": np.sin(y[3]), "cos(alpha1)": np.cos(y[3]),
           "sin(alpha2)": np.sin(y[4]), "cos(alpha2)": np.cos(y[4]), "alpha1_dot": y[8],
           "alpha2_dot": y[9], "u3": y[12]}
    vel = base.plant.params.a * y[7] * np.array([np.sin(y[1]), -np.cos(y[1])])  # (2.73)
    if isinstance(base, disk_env.DiskTrackEnv):
        ref = base.reference(base._t)
        out.update({"x_c_x error": y[10] - ref[0, 0], "x_c_y error": y[11] - ref[0, 1],
                    "v_c_x error": vel[0] - ref[1, 0], "v_c_y error": vel[1] - ref[1, 1],
                    "reference v_x": ref[1, 0], "reference j_y": ref[3, 1]})
    else:
        out.update({"P2_x - x_c": base.target[0] - y[10], "P2_y - y_c": base.target[1] - y[11],
                    "final v_x - v_c,x": base.final_velocity[0] - vel[0],
                    "t_f - t": base.t_f - base._t})
    return out


@pytest.mark.parametrize("env_id, kwargs", [
    ("nonholo/DiskTrack-v0", {}), ("nonholo/DiskTrack-v0", {"limits": None}),
    ("nonholo/DiskPointToPoint-v0", {"action_mode": "torque"}),
    ("nonholo/CraneTransport-v0", {}), ("nonholo/CraneTransport-v0", {"action_mode": "delta"}),
])
def test_the_task_spec_names_every_observation_entry_with_its_scale(env_id, kwargs):
    env = gym.make(env_id, **kwargs)
    spec = env.unwrapped.task_spec
    assert isinstance(spec, TaskSpec) and spec.env_id == env_id
    assert len(spec.observation) == env.observation_space.shape[0]
    assert len(set(spec.observation.names)) == len(spec.observation)
    assert spec.dt == env.unwrapped.dt and spec.action_mode == env.unwrapped.action_mode
    assert np.array_equal(spec.action_scale, env.unwrapped.action_scale)
    assert len(spec.action) == env.action_space.shape[0]
    env.reset(seed=3)
    rng = np.random.default_rng(0)
    for _ in range(15):
        obs, *_ = env.step(rng.uniform(-0.3, 0.3, env.action_space.shape).astype(np.float32))
        for name, value in _physical(env).items():
            assert spec.observation.value(obs, name) == pytest.approx(value, rel=1e-6,
                                                                      abs=1e-5), name
    with pytest.raises(ValueError, match="has no entry 'psi2_dot'; its entries: "):
        spec.observation.index("psi2_dot")
    with pytest.raises(ValueError, match="has no task parameter 'nope'"):
        spec["nope"]


def test_controllers_read_the_spec_not_private_attributes():
    from baselines import crane, lean_tracking, point_to_point, tracking

    for module in (tracking, lean_tracking, point_to_point, crane):
        source = open(module.__file__).read()
        assert 'get("_' not in source and "_omega_scale" not in source, module.__name__
    env = gym.make("nonholo/DiskTrack-v0", limits=None)  # rotor rates over 1000 rad/s
    assert tracking.TrackingController.for_env(env).omega_scale == 1000.0
    with pytest.raises(ValueError, match="TrackingController needs a nonholo/DiskTrack env"):
        tracking.TrackingController.for_env(gym.make("nonholo/DiskPointToPoint-v0"))
    with pytest.raises(ValueError, match="needs a nonholo/CraneTransport environment"):
        crane.FeasibleCranePolicy.for_env(gym.make("nonholo/DiskTrack-v0"))


def test_disk_safety_cost_counts_each_event():
    """info["cost"] of the disk tasks: one per torque at its bound, rotor at 95% of its speed
    bound, and the lean beyond 2/3 of lean_limit; 0 when safe."""
    from collections import namedtuple

    bounds_of = namedtuple("Bounds", disk_task.SAFETY_FIELDS)
    bounds = bounds_of(20.0, 5.0, 5.0, 400.0, 400.0, math.radians(30.0))
    assert disk_task.TrackArgs._fields[-6:] == disk_task.SAFETY_FIELDS
    assert disk_task.PointToPointArgs._fields[-6:] == disk_task.SAFETY_FIELDS
    y = np.zeros(13)
    y[0] = math.pi / 2
    assert disk_task.safety_cost(y, np.array([19.9, -4.9, 0.0]), bounds) == 0.0
    assert disk_task.safety_cost(y, np.array([20.0, -5.0, 0.0]), bounds) == 2.0
    y[8], y[9] = 380.0, -379.0  # 95% of 400 is 380
    assert disk_task.safety_cost(y, np.zeros(3), bounds) == 1.0
    y[0] = math.pi / 2 - math.radians(31.0)
    assert disk_task.safety_cost(y, np.array([20.0, 5.0, -5.0]), bounds) == 5.0
    free = bounds_of(*(math.inf,) * 5, 1.0)  # limits=None: only the lean counts
    assert disk_task.safety_cost(y, np.array([1e6, 1e6, 1e6]), free) == 0.0


def test_disk_envs_report_cost_each_step():
    for env_id in ("nonholo/DiskTrack-v0", "nonholo/DiskPointToPoint-v1"):
        env = gym.make(env_id, action_mode="torque")
        env.reset(seed=0)
        _, _, _, _, info = env.step(np.array([1.0, 1.0, -1.0], dtype=np.float32))
        assert info["cost"] == 3.0  # full-scale torques sit on the default bounds
        _, _, _, _, info = env.step(np.zeros(3, dtype=np.float32))
        assert info["cost"] == 0.0
