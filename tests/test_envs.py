"""The registered environments: Gymnasium/SB3 conventions, exact layers, accuracy, bad input."""

from __future__ import annotations

import math
import pickle
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as hs
from scipy.integrate import solve_ivp
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import nonholo_envs  # noqa: F401  (registers the ids)
from nonholo_envs.envs import DiskLimits
from nonholo_envs.envs import _stepping as st
from nonholo_envs.plants import CraneParams, DiskParams

ENV_MODES = [
    ("nonholo/DiskTrack-v0", "torque"), ("nonholo/DiskTrack-v0", "u"),
    ("nonholo/DiskTrack-v0", "nu"),
    ("nonholo/DiskPointToPoint-v0", "torque"), ("nonholo/DiskPointToPoint-v0", "u"),
    ("nonholo/DiskPointToPoint-v0", "nu"),
    ("nonholo/CraneTransport-v0", "torque"), ("nonholo/CraneTransport-v0", "v"),
    ("nonholo/CraneTransport-v0", "delta"),
    ("nonholo/DiskTrack-v1", "torque"), ("nonholo/DiskTrack-v1", "nu"),
    ("nonholo/DiskTrack-v2", "torque"),
]
TERMINATIONS = {"fallen", "singular_lean", "singular_rolling", "integration_failure",
                "out_of_range", "singular", "lost_reference", "substep_limit"}


@pytest.mark.parametrize("env_id,mode,kwargs", [
    *((env_id, mode, {}) for env_id, mode in ENV_MODES),
    ("nonholo/DiskPointToPoint-v1", "torque", {"guide": "gramian"}),
    ("nonholo/DiskPointToPoint-v1", "nu", {"guide": "gramian"}),
    ("nonholo/DiskTrack-v2", "nu", {"observation_frame": "heading"}),
    ("nonholo/DiskPointToPoint-v1", "torque", {"guide": "gramian",
                                               "observation_frame": "heading"})])
def test_gymnasium_and_sb3_checkers_pass_without_warnings(env_id, mode, kwargs):
    env = gym.make(env_id, action_mode=mode, render_mode="rgb_array", **kwargs)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped, skip_render_check=False)
        sb3_check_env(env.unwrapped, warn=True)
    assert [str(w.message) for w in caught] == []
    env.close()


def test_versions_keep_their_defaults_and_name_their_task():
    """A version's changed defaults live in its registration; v0 stays as it was."""
    from nonholo_envs.envs.references import Circle, RandomTurns

    v0, v1 = gym.make("nonholo/DiskTrack-v0"), gym.make("nonholo/DiskTrack-v1")
    assert gym.spec("nonholo/DiskTrack-v0").kwargs == {}
    assert v0.unwrapped.max_tracking_error is None and v1.unwrapped.max_tracking_error == 5.0
    v0.reset(seed=3)
    assert isinstance(v0.unwrapped.reference, Circle)
    refs = []
    for seed in (3, 4, 3):
        v1.reset(seed=seed)
        ref = v1.unwrapped.reference
        assert isinstance(ref, RandomTurns) and 2.0 <= ref.speed <= 5.0
        refs.append(ref(1.0))
    assert not np.allclose(refs[0], refs[1]) and np.array_equal(refs[0], refs[2])
    envs = gym.make_vec("nonholo/DiskTrack-v1", num_envs=2,
                        vectorization_mode="vector_entry_point")
    assert envs.envs[0].max_tracking_error == 5.0 and envs.envs[0].reference_spec == \
        "random_turns"
    v2 = gym.make("nonholo/DiskTrack-v2")
    assert v2.unwrapped.max_tracking_error == 5.0
    for seed in range(20):  # v1's turns with the main term's speed and lateral acceleration cut
        v2.reset(seed=seed)
        ref = v2.unwrapped.reference
        assert isinstance(ref, RandomTurns) and 2.0 <= ref.speed <= 4.0
        assert ref.speed * abs(ref.omega[0]) <= 1.8
    crane = gym.make("nonholo/CraneTransport-v1")
    goals, loads = set(), set()
    for seed in range(5):
        obs, info = crane.reset(seed=seed)
        goal = crane.unwrapped.x_f
        assert 10.0 <= goal <= 20.0 and obs[0] == pytest.approx(-goal / 20.0, rel=1e-6)
        goals.add(goal)
        loads.add(info["params"].M)
        assert 800.0 <= info["params"].M <= 1200.0
    assert len(goals) == 5 and len(loads) == 5
    v0 = gym.make("nonholo/CraneTransport-v0")
    v0.reset(seed=0)
    assert v0.unwrapped.x_f == 20.0
    with pytest.raises(ValueError, match="x_f_range must be"):
        gym.make("nonholo/CraneTransport-v1", x_f_range=(20.0, 10.0))
    assert nonholo_envs.task_name("nonholo/DiskTrack-v1") == "DiskTrack"
    assert nonholo_envs.task_name("nonholo/CraneTransport-v0") == "CraneTransport"
    assert nonholo_envs.env_class("nonholo/DiskTrack-v1") is type(v1.unwrapped)
    assert nonholo_envs.env_class("nonholo/CraneTransport-v0").ACTION_MODES == (
        "torque", "v", "delta")
    for bad in (nonholo_envs.task_name, nonholo_envs.env_class):
        with pytest.raises(ValueError, match="unknown env 'nonholo/Disk-v9'; registered: "):
            bad("nonholo/Disk-v9")


def test_random_references_stay_in_their_documented_ranges():
    """The speed and curvature ranges :class:`RandomSmooth` documents, on fresh seeds."""
    from nonholo_envs.envs.references import make_reference, reference_batch

    ts = np.linspace(0.0, 20.0, 1001)
    # random_turns: the bounds its docstring derives (speed 0.75-1.25 of U(2, 5) m/s,
    # acceleration < 2.2 + 0.12 * 5 m/s^2) and the measured peak curvature with a margin
    # moderate_turns: the same of U(2, 4) m/s and 1.8 + 0.12 * 4 m/s^2 (curvature at most
    # 2.28 / 1.5^2)
    for name, speed, curvature, lateral in (("random", (1.5, 4.8), 0.12, None),
                                            ("random_turns", (1.5, 6.25), 1.0, 2.8),
                                            ("moderate_turns", (1.5, 5.0), 1.02, 2.28)):
        peaks = []
        for seed in range(10_000, 10_200):
            ref = make_reference(name, np.random.default_rng(seed))
            r = reference_batch([ref] * 1001)[0](ts)
            v, a = r[:, 1], r[:, 2]
            sp = np.hypot(v[:, 0], v[:, 1])
            cross = np.abs(v[:, 0] * a[:, 1] - v[:, 1] * a[:, 0])
            assert speed[0] <= sp.min() and sp.max() <= speed[1], (name, seed)
            peaks.append(((cross / sp**3).max(), (cross / sp).max()))
        peaks = np.array(peaks)
        assert peaks[:, 0].max() <= curvature, name
        if lateral is not None:
            assert peaks[:, 1].max() <= lateral, name


def test_module_prefixed_id_and_spec():
    env = gym.make("nonholo_envs:nonholo/DiskTrack-v0")
    assert env.spec.max_episode_steps == 1000
    assert env.unwrapped.action_mode == "nu"
    assert gym.make("nonholo/CraneTransport-v0").spec.max_episode_steps == 200


@pytest.mark.parametrize("env_id,mode", ENV_MODES)
def test_seeded_determinism(env_id, mode):
    actions = np.random.default_rng(1).uniform(-0.3, 0.3, (40, 3))
    runs = []
    for _ in range(2):
        env = gym.make(env_id, action_mode=mode, randomize={"a": 0.1} if "Disk" in env_id
                       else {"M": 0.1})
        obs, _ = env.reset(seed=7)
        out = [obs]
        for a in actions:
            obs, r, term, trunc, _ = env.step(a[: env.action_space.shape[0]])
            out.append(np.append(obs, r))
            if term or trunc:
                break
        runs.append(out)
    assert len(runs[0]) == len(runs[1])
    for x, y in zip(*runs):
        np.testing.assert_array_equal(x, y)
    other, _ = gym.make(env_id, action_mode=mode).reset(seed=8)
    assert not np.array_equal(other, runs[0][0])


def test_draws_are_numpys_uniform_bit_for_bit():
    """The resets' scalar draws (``uniform``: the randomised plants, the crane's goal) are
    Generator.uniform's numbers, so that a seed draws the episode it drew before."""
    from nonholo_envs.envs._common import randomized_params, uniform

    for lo, hi in [(0.8, 1.2), (10.0, 20.0), (8.0, 12.0), (-math.pi, math.pi)]:
        a, b = np.random.default_rng(3), np.random.default_rng(3)
        assert ([uniform(a, lo, hi) for _ in range(2000)]
                == [float(b.uniform(lo, hi)) for _ in range(2000)])
    base = CraneParams()
    drawn = [randomized_params(base, {"M": 0.2, "l": 0.05}, np.random.default_rng(s))
             for s in (5, 6)]
    rng = np.random.default_rng(5)
    m, l = base.M * float(rng.uniform(0.8, 1.2)), base.l * float(rng.uniform(0.95, 1.05))
    assert drawn[0] == CraneParams(M=m, l=l)  # I_R = m l^2 / 12 follows the drawn l
    assert drawn[1] != drawn[0] and base == CraneParams()


def _u_mode_run(**kwargs):
    """50 steps of a constant u action, unbounded; returns (start state, end state, u)."""
    env = gym.make("nonholo/DiskTrack-v0", action_mode="u", limits=None, **kwargs).unwrapped
    env.reset(seed=0)
    s0 = env.physical_state()
    a = np.array([0.02, -0.01, 0.03], dtype=np.float32)
    u = a.astype(float) * env.action_scale
    for _ in range(50):
        env.step(a)
    return s0, env.physical_state(), u


def test_u_mode_is_exactly_the_double_integrator():
    s0, s, u = _u_mode_run()
    t = s["t"]
    expect = s0["q"][:3] + s0["qd"][:3] * t + 0.5 * u * t**2
    np.testing.assert_allclose(s["q"][:3], expect, rtol=0, atol=1e-9)
    np.testing.assert_allclose(s["qd"][:3], s0["qd"][:3] + u * t, rtol=0, atol=1e-9)


def test_nu_mode_gives_the_contact_jerk_exactly():
    env = gym.make("nonholo/DiskTrack-v0", action_mode="nu", limits=None).unwrapped
    env.reset(seed=0)
    s0 = env.physical_state()
    a = env.plant.params.a
    th, ph, ps = s0["q"][:3]
    dth, dph, dps = s0["qd"][:3]
    v0 = a * dps * np.array([np.sin(ph), -np.cos(ph)])
    acc0 = a * dps * dph * np.array([np.cos(ph), np.sin(ph)])  # u3(0) = 0
    act = np.array([0.0, 0.02, -0.01], dtype=np.float32)
    nu = act[1:].astype(float) * env.action_scale[1:]
    for _ in range(50):
        env.step(act)
    s = env.physical_state()
    t = s["t"]
    expect = s0["contact"] + v0 * t + 0.5 * acc0 * t**2 + nu * t**3 / 6
    np.testing.assert_allclose(s["contact"], expect, rtol=0, atol=1e-7)


def test_mismatched_nominal_model_breaks_exactness():
    s0, s, u = _u_mode_run(nominal_params=DiskParams(a=0.44))  # layer: 10% larger disk
    expect = s0["q"][:3] + s0["qd"][:3] * s["t"] + 0.5 * u * s["t"] ** 2
    assert np.max(np.abs(s["q"][:3] - expect)) > 1e-3


def _zoh_reference(derivative, y0, actions, dt):
    y = np.asarray(y0, float)
    for act in actions:
        sol = solve_ivp(lambda t, z, act=act: derivative(z, act), (0, dt), y, method="DOP853",
                        rtol=1e-11, atol=1e-11)
        y = sol.y[:, -1]
    return y


@pytest.mark.parametrize("mode,kwargs,amp", [("u", {"limits": None}, (0.01, 0.2, 0.2)),
                                              ("nu", {"limits": None}, (0.01, 0.2, 0.2)),
                                              ("torque", {}, (0.05, 0.05, 0.05))])
def test_disk_episode_matches_dop853_reference(mode, kwargs, amp):
    """2 s of seeded actions against DOP853 on the same zero-order-hold closed loop (the
    actuator limits make the right-hand side non-smooth where they bind, which DOP853 cannot
    cross at tight tolerance, so the limit-free modes run unbounded and torque mode stays
    inside its bounds)."""
    env = gym.make("nonholo/DiskTrack-v0", action_mode=mode, **kwargs).unwrapped
    env.reset(seed=3)
    y0 = env._y.copy()
    rng = np.random.default_rng(0)
    acts = rng.uniform(-1, 1, (100, 3)) * np.asarray(amp)
    for a in acts:
        _, _, term, _, _ = env.step(a)
        assert not term
    phys = acts * env.action_scale

    def derivative(z, act):
        dy, _, status = st.disk_env_derivative(
            z, act, np.zeros(3), st.plant_pair(env.plant, env.nominal), env.actuation)
        assert status == st.OK
        return dy

    ref = _zoh_reference(derivative, y0, phys, env.dt)
    assert np.max(np.abs(env._y - ref)) <= 1e-4
    assert np.max(np.abs(env._y[8:10])) < env._omega_max[0]  # no limit was reached


@pytest.mark.parametrize("mode", ["u", "nu"])
@pytest.mark.parametrize("case", [None, 5])
def test_the_layers_mass_matrix_drives_the_plant_only_when_it_is_the_plants(mode, case):
    """In u and nu mode the layer builds the nominal model's M, h at the stage state; when the
    plant is the nominal model the right-hand side reuses them.  Either way the derivative is
    the plant's under the layer's torque, bit for bit: the torque-mode derivative under that
    torque (which builds the plant's M, h itself).  Table 5.1 case 5 is a plant that is not
    the nominal model: reusing the layer's M, h there would give another derivative."""
    from nonholo_envs.plants import DiskParams, table_5_1

    kwargs = {} if case is None else {"params": table_5_1(case), "nominal_params": DiskParams()}
    layered = gym.make("nonholo/DiskTrack-v0", action_mode=mode, **kwargs).unwrapped
    torque = gym.make("nonholo/DiskTrack-v0", action_mode="torque", **kwargs).unwrapped
    rng = np.random.default_rng(1)
    for k in range(20):
        layered.reset(seed=k)
        for a in rng.uniform(-1, 1, (5, 3)):  # move off the start state
            layered.step(a.astype(np.float32))
        y = layered._y.copy()
        act = rng.uniform(-1, 1, 3) * layered.action_scale
        dy, tau, status = st.disk_env_derivative(
            y, act, np.zeros(3), st.plant_pair(layered.plant, layered.nominal), layered.actuation)
        assert status == st.OK
        dy_t, tau_t, status_t = st.disk_env_derivative(
            y, tau, np.zeros(3), st.plant_pair(torque.plant, torque.nominal), torque.actuation)
        assert status_t == st.OK
        np.testing.assert_array_equal(tau_t, tau)
        np.testing.assert_array_equal(dy_t[:12], dy[:12])


def test_crane_episode_matches_dop853_reference():
    env = gym.make("nonholo/CraneTransport-v0", action_mode="delta").unwrapped
    env.reset(seed=3)
    y0 = env._y.copy()
    acts = np.tile([0.5, 0.0], (60, 1))
    for a in acts:
        env.step(a)
    phys = acts * env.action_scale

    def derivative(z, act):
        dy, _, status = st.crane_env_derivative(
            z, act, st.plant_pair(env.plant, env.nominal), env.actuation)
        assert status == st.OK
        return dy

    ref = _zoh_reference(derivative, y0, phys, env.dt)
    assert np.max(np.abs(env._y - ref)) <= 1e-4
    assert env._y[0] > 1.0  # it moved


def test_termination_reasons():
    env = gym.make("nonholo/DiskTrack-v0", action_mode="torque")
    env.reset(seed=0)
    for _ in range(500):
        # brake the wheel: a disk that stops rolling falls over
        _, r, term, trunc, info = env.step(np.array([-1.0, 0.0, 0.0], dtype=np.float32))
        assert r >= 0
        if term:
            break
    assert info["termination"] == "fallen" and not info["is_success"]

    env = gym.make("nonholo/DiskTrack-v0", action_mode="nu")
    y = np.zeros(12)
    y[0], y[7] = np.pi / 2, 0.01  # barely rolling: Lambda of (3.7) is singular
    env.reset(seed=0, options={"initial_state": y})
    _, _, term, _, info = env.step(np.zeros(3, dtype=np.float32))
    assert term and info["termination"] == "singular_rolling"

    env = gym.make("nonholo/CraneTransport-v0", action_mode="torque")
    env.reset(seed=0)
    for _ in range(200):
        _, _, term, trunc, info = env.step(np.zeros(2, dtype=np.float32))
        if term or trunc:
            break
    assert term and info["termination"] == "out_of_range"

    env = gym.make("nonholo/CraneTransport-v0", action_mode="v")
    env.reset(seed=0)
    n = 0
    while True:
        _, _, term, trunc, info = env.step(np.zeros(2, dtype=np.float32))
        n += 1
        if term or trunc:
            break
    assert trunc and not term and n == 200 and info["is_success"] is False
    assert "termination" not in info


def test_the_guided_point_to_point_task_is_disktrack_on_the_gramian_plan():
    """DiskPointToPoint(guide="gramian") plans (4.10)-(4.17) from the episode's initial state
    to Q2 in its t_f, observes the errors against the plan as DiskTrack's entries 13-24 do
    (entries 20-31) and pays DiskTrack's reward for tracking it; its end (bonus, success)
    is the unguided task's.  The lean tracker of DiskTrack, reading those entries, reaches
    P2."""
    from baselines.lean_tracking import LeanAwareTrackingController
    from nonholo_envs.tasks.plan import polynomial_reference

    env = gym.make("nonholo/DiskPointToPoint-v1", action_mode="torque", guide="gramian",
                   tracking_scale=0.15, rotor_penalty=(0.3, 0.5))
    base = env.unwrapped
    names = base.task_spec.observation.names
    assert env.observation_space.shape == (32,)
    assert names[20:] == gym.make("nonholo/DiskTrack-v2").unwrapped.task_spec.observation.names[13:]
    tracker = LeanAwareTrackingController(base.dt, base.action_scale, "torque",
                                          base.omega_scale, base.limits.torque)
    for seed in (0, 1):
        obs, _ = env.reset(seed=seed)
        ref = np.empty((4, 2))
        polynomial_reference(0.0, base.plan, ref)  # the plan starts at the initial state
        np.testing.assert_allclose(ref[0], base.physical_state()["contact"], atol=1e-12)
        polynomial_reference(base.horizon, base.plan, ref)  # and ends at Q2
        np.testing.assert_allclose(ref[:3], [base.target, base.final_velocity,
                                             base.final_acceleration], atol=1e-9)
        ret, final = 0.0, None
        while True:
            action, _ = tracker.predict(np.concatenate([obs[:13], obs[20:]]))
            obs, r, term, trunc, info = env.step(action)
            t = min(base.physical_state()["t"], base.horizon)  # the plan ends at t_f
            polynomial_reference(t, base.plan, ref)
            e = float(np.hypot(*(base.physical_state()["contact"] - ref[0])))
            assert info["tracking_error"] == pytest.approx(e, abs=1e-12)
            np.testing.assert_allclose(obs[20:22], base.physical_state()["contact"] - ref[0],
                                       atol=1e-6)
            track = 0.5 * math.exp(-((e / 0.15) ** 2)) + 0.5 * math.exp(-e / 5.0)
            assert info["reward_track"] == pytest.approx(track, rel=1e-12)
            ret += r
            if term or trunc:
                final = info
                break
        assert trunc and not term and final["is_success"], final
        assert final["final_position_error"] < 0.1 and "penalty_rotor" in final
        assert final["distance"] == final["final_position_error"]
    with pytest.raises(ValueError, match="unknown guide 'spline'; allowed: 'gramian'"):
        gym.make("nonholo/DiskPointToPoint-v1", guide="spline")
    with pytest.raises(ValueError, match="need guide='gramian'"):
        gym.make("nonholo/DiskPointToPoint-v1", tracking_scale=0.15)
    unguided = gym.make("nonholo/DiskPointToPoint-v1")
    assert unguided.observation_space.shape == (20,)
    unguided.reset(seed=0)
    info = unguided.step(np.zeros(3, dtype=np.float32))[4]
    assert "reward_progress" in info and "reward_track" not in info


def test_tracking_scale_sets_the_sharp_tracking_term():
    """``tracking_scale`` s: r_track = 0.5 exp(-(e/s)^2) + 0.5 exp(-e/5 m), s = 0.5 m by
    default; the observation, termination and success do not depend on it."""
    runs = {}
    for scale in (0.5, 0.05):
        env = gym.make("nonholo/DiskTrack-v2", action_mode="torque", tracking_scale=scale)
        obs, _ = env.reset(seed=3)
        out = env.step(np.array([0.3, -0.1, 0.2], dtype=np.float32))
        e = out[4]["tracking_error"]
        assert out[4]["reward_track"] == pytest.approx(
            0.5 * math.exp(-((e / scale) ** 2)) + 0.5 * math.exp(-e / 5.0), rel=1e-12)
        assert env.unwrapped.task_spec["tracking_scale"] == scale
        runs[scale] = out
    np.testing.assert_array_equal(runs[0.5][0], runs[0.05][0])
    assert runs[0.5][1] > runs[0.05][1]  # e > 0: the sharper term pays less
    assert runs[0.5][4]["is_success"] == runs[0.05][4]["is_success"]
    with pytest.raises(ValueError, match="tracking_scale must be a finite number > 0"):
        gym.make("nonholo/DiskTrack-v2", tracking_scale=0.0)


def test_thesis_setting_runs_unbounded():
    env = gym.make("nonholo/DiskTrack-v0", action_mode="u", limits=None, model="thesis")
    obs, _ = env.reset(seed=0, options={"initial_state": "thesis"})
    s = env.unwrapped.physical_state()
    assert math.isclose(s["q"][0], math.radians(60)) and s["qd"][2] == 4.0
    assert np.all(np.isfinite(obs))


def test_info_torque_and_physical_state():
    env = gym.make("nonholo/DiskTrack-v0", action_mode="torque")
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.array([0.5, -0.2, 0.1], dtype=np.float32))
    np.testing.assert_allclose(info["torque"], [10.0, -1.0, 0.5])
    for key in ("reward_track", "reward_lean", "effort_factor", "tracking_error", "time"):
        assert key in info
    s = env.unwrapped.physical_state()
    assert set(s) == {"q", "qd", "contact", "u3", "t"} and s["t"] == pytest.approx(0.02)
    env = gym.make("nonholo/CraneTransport-v0", action_mode="v")
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.array([0.5, 0.0], dtype=np.float32))
    assert info["torque"].shape == (2,) and "cost" in info and "violations" in info


@pytest.mark.parametrize("env_id", ["nonholo/DiskTrack-v0", "nonholo/DiskPointToPoint-v0",
                                    "nonholo/CraneTransport-v0"])
def test_render_rgb_array(env_id):
    env = gym.make(env_id, render_mode="rgb_array")
    env.reset(seed=0)
    first = env.render()
    env.step(env.action_space.sample())
    second = env.render()
    assert first.dtype == np.uint8 and first.ndim == 3 and first.shape[2] == 3
    assert first.shape == second.shape and first.shape[0] >= 200
    assert first.std() > 0  # something is drawn
    env.close()


def test_envs_pickle_and_run_in_subprocesses():
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import SubprocVecEnv

    env = gym.make("nonholo/DiskTrack-v0")
    env.reset(seed=0)
    clone = pickle.loads(pickle.dumps(env))
    a = np.zeros(3, dtype=np.float32)
    np.testing.assert_array_equal(env.step(a)[0], clone.step(a)[0])
    # worker processes import the package through the module-prefixed id
    vec = make_vec_env("nonholo_envs:nonholo/CraneTransport-v0", n_envs=2,
                       vec_env_cls=SubprocVecEnv, seed=0)
    obs = vec.reset()
    for _ in range(3):
        obs, _, _, _ = vec.step(np.zeros((2, 2), dtype=np.float32))
    assert obs.shape == (2, 9) and np.all(np.isfinite(obs))
    vec.close()


@pytest.mark.parametrize(
    "kwargs,match",
    [
        ({"foo": 1}, "unknown argument.*'foo'.*allowed: reference, lean_target, "
                     "max_tracking_error, rotor_penalty, tracking_scale, action_mode"),
        ({"rotor_penalty": (0.3, -1.0)}, r"rotor_penalty must be None or \(w_torque, w_speed\)"),
        ({"rotor_penalty": 0.3}, r"rotor_penalty must be None or \(w_torque, w_speed\)"),
        ({"action_mode": "v"}, "unknown action_mode 'v'; allowed: 'torque', 'u', 'nu'"),
        ({"reference": "spiral"}, "unknown reference 'spiral'; allowed: 'circle'"),
        ({"params": CraneParams()}, "params must be a DiskParams"),
        ({"dt": -0.01}, "dt must be a finite number > 0"),
        ({"randomize": {"colour": 0.1}}, "cannot randomize 'colour'; allowed: m_D"),
        ({"randomize": {"a": 1.5}}, r"randomize\['a'\] must be in \[0, 1\)"),
        ({"render_mode": "ascii"}, "unknown render_mode 'ascii'"),
        ({"lean_limit": 2.0}, "lean_limit must be < pi/2"),
        ({"model": "printed"}, "unknown model 'printed'"),
    ],
)
def test_bad_constructor_arguments(kwargs, match):
    with pytest.raises(ValueError, match=match):
        gym.make("nonholo/DiskTrack-v0", **kwargs)


def test_rotor_penalty_subtracts_the_rotor_torque_and_speed_term():
    kwargs = {"action_mode": "torque"}
    plain = gym.make("nonholo/DiskTrack-v0", **kwargs)
    pen = gym.make("nonholo/DiskTrack-v0", rotor_penalty=(0.3, 0.5), **kwargs)
    plain.reset(seed=4)
    pen.reset(seed=4)
    rng = np.random.default_rng(0)
    for _ in range(40):
        a = rng.uniform(-1, 1, 3).astype(np.float32)
        _, r0, *_ = plain.step(a)
        _, r1, _, _, info = pen.step(a)
        tau = info["torque"][1:3] / 5.0  # default rotor torque bounds
        rates = pen.unwrapped.physical_state()["qd"][3:5] / 400.0  # default speed bound
        expected = 0.3 * np.mean(tau**2) + 0.5 * np.mean(rates**2)
        assert info["penalty_rotor"] == pytest.approx(expected, rel=1e-12)
        assert r1 == pytest.approx(r0 - expected, abs=1e-12)
    assert info["penalty_rotor"] > 1e-4  # the random torques spun the rotors up
    assert "penalty_rotor" not in plain.step(a)[4]


def test_bad_actions_and_options():
    env = gym.make("nonholo/DiskTrack-v0")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action must be finite"):
        env.step(np.array([np.nan, 0, 0], dtype=np.float32))
    with pytest.raises(ValueError, match=r"action must have shape \(3,\)"):
        env.step(np.zeros(2, dtype=np.float32))
    with pytest.raises(ValueError, match="unknown initial_state 'upright'"):
        env.reset(options={"initial_state": "upright"})
    with pytest.raises(ValueError, match="a reference callable must return"):
        bad = gym.make("nonholo/DiskTrack-v0", reference=lambda t: np.zeros(3))
        bad.reset(seed=0)
    crane = gym.make("nonholo/CraneTransport-v0")
    crane.reset(seed=0)
    with pytest.raises(ValueError, match="action must be finite"):
        crane.step(np.array([np.inf, 0.0], dtype=np.float32))
    with pytest.raises(ValueError, match="unknown action_mode 'u'; allowed: 'torque', 'v'"):
        gym.make("nonholo/CraneTransport-v0", action_mode="u")


@pytest.mark.parametrize("name", ["circle", "line", "figure8", "random", "random_turns",
                                  "moderate_turns"])
def test_references_are_consistent_derivatives(name):
    """Each reference's rows are the time derivatives of the previous row."""
    from nonholo_envs.envs.references import make_reference

    ref = make_reference(name, np.random.default_rng(0))
    for t in (0.0, 1.3, 7.7):
        h = 1e-5
        d = (ref(t + h) - ref(t - h)) / (2 * h)
        np.testing.assert_allclose(d[:3], ref(t)[1:], rtol=1e-6, atol=1e-6)
    if name == "circle":  # (3.12)
        np.testing.assert_allclose(ref(2.5)[0], [8 * math.cos(math.pi / 2), 8.0], atol=1e-12)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    case=hs.sampled_from(ENV_MODES),
    seed=hs.integers(0, 2**31 - 1),
    scale=hs.floats(0.8, 1.2),
    actions=hs.lists(hs.lists(hs.floats(-1, 1), min_size=3, max_size=3), min_size=1,
                     max_size=25),
)
def test_fuzz_random_actions_parameters_and_seeds(case, seed, scale, actions):
    env_id, mode = case
    if "Disk" in env_id:
        params = DiskParams(m_D=10 * scale, a=0.4 * scale, L12=0.75 / scale)
    else:
        params = CraneParams(M=1000 * scale, l=4 * scale)
    env = gym.make(env_id, action_mode=mode, params=params, randomize={"m_o1": 0.2}
                   if "Disk" in env_id else {"m": 0.2})
    obs, _ = env.reset(seed=seed)
    assert np.all(np.isfinite(obs)) and env.observation_space.contains(obs)
    n_act = env.action_space.shape[0]
    for a in actions:
        obs, r, term, trunc, info = env.step(np.asarray(a[:n_act], dtype=np.float32))
        assert np.all(np.isfinite(obs)) and env.observation_space.contains(obs)
        assert np.isfinite(r) and r >= 0
        if term:
            assert info["termination"] in TERMINATIONS
            break
        if trunc:
            break


def _mixed(a, b) -> float:
    return float(np.max(np.abs(a - b) / np.maximum(1.0, np.abs(b))))


RL_REGIMES = {  # mode, env kwargs, actions: what exploration and a trained policy send
    "torque-random": ("torque", {"limits": DiskLimits(rotor_speed=(1e6, 1e6))}, "random"),
    "nu-random": ("nu", {"limits": None}, "random"),
    "u-random": ("u", {"limits": None}, "random"),
    "torque-lean": ("torque", {}, "lean"),
}


@pytest.mark.slow
@pytest.mark.parametrize("regime", list(RL_REGIMES))
def test_episode_stays_within_1e_4_of_dop853_in_the_regimes_rl_visits(regime):
    """The integration contract (issue 16): a default DiskTrack-v1 episode, run until it ends,
    within 1e-4 of DOP853 (rtol 1e-11) on the same zero-order-hold closed loop, mixed norm, under
    uniform random full-range actions in each mode (rotors at several hundred rad/s; the rotor
    speed cut, which DOP853 cannot cross at tight tolerance, lifted or absent) and under the
    lean controller's actions over the full 1000 steps with the default limits."""
    from agents.policies import analytic_policy

    mode, kwargs, actions = RL_REGIMES[regime]
    env = gym.make("nonholo/DiskTrack-v1", action_mode=mode, **kwargs)
    obs, _ = env.reset(seed=7001)
    base = env.unwrapped
    y0, rng = base._y.copy(), np.random.default_rng(16)
    policy = analytic_policy("lean", env) if actions == "lean" else None
    acts, peak = [], 0.0
    while True:
        act = (rng.uniform(-1, 1, 3).astype(np.float32) if policy is None
               else policy.predict(obs)[0])
        acts.append(np.asarray(act, float))
        obs, _, term, trunc, info = env.step(act)
        peak = max(peak, float(np.max(np.abs(base._y[8:10]))))
        if term or trunc:
            break
    assert info.get("termination") in (None, "fallen", "lost_reference"), info

    def derivative(z, act):
        dy, _, status = st.disk_env_derivative(
            z, act, np.zeros(3), st.plant_pair(base.plant, base.nominal), base.actuation)
        assert status == st.OK
        return dy

    ref = _zoh_reference(derivative, y0, np.array(acts) * base.action_scale, base.dt)
    assert _mixed(base._y, ref) <= 1e-4
    if actions == "random":  # the regime is what it claims
        assert peak >= 200.0 and len(acts) >= 50, (peak, len(acts))
    else:
        assert len(acts) == 1000 and peak < base._omega_max[0]  # no limit reached


@pytest.mark.parametrize("mode", ["torque", "v", "delta"])
def test_crane_episode_stays_within_1e_4_of_dop853_under_random_actions(mode):
    """The integration contract for the crane's substep rule (5 ms, issue 16): a default
    CraneTransport-v1 episode under uniform random full-range actions, run until it ends,
    within 1e-4 of DOP853 (rtol 1e-11) on the same zero-order-hold closed loop, mixed norm
    (measured: 1.3e-8 torque, 1.3e-10 v, 3.6e-8 delta on seeds 7001-7002)."""
    env = gym.make("nonholo/CraneTransport-v1", action_mode=mode)
    env.reset(seed=7002)
    base = env.unwrapped
    y0, rng, acts = base._y.copy(), np.random.default_rng(16), []
    while True:
        act = rng.uniform(-1, 1, 2).astype(np.float32)
        acts.append(np.asarray(act, float))
        _, _, term, trunc, info = env.step(act)
        if term or trunc:
            break
    assert info["substeps"] == 10 and len(acts) >= 9

    def derivative(z, act):
        dy, _, status = st.crane_env_derivative(
            z, act, st.plant_pair(base.plant, base.nominal), base.actuation)
        assert status == st.OK
        return dy

    ref = _zoh_reference(derivative, y0, np.array(acts) * base.action_scale, base.dt)
    assert _mixed(base._y, ref) <= 1e-4


def _rotated(beta):
    """A reference turning at 0.4 rad/s, rotated by ``beta`` (rows (4, 2) times R(beta)^T)."""
    c, s = math.cos(beta), math.sin(beta)
    rot = np.array([[c, -s], [s, c]])

    def reference(t):
        w, r = 0.4, 6.0
        z = np.array([[math.cos(w * t), math.sin(w * t)]])
        dz = np.array([[-math.sin(w * t), math.cos(w * t)]])
        rows = np.concatenate([r * z, r * w * dz, -r * w * w * z, -r * w**3 * dz])
        rows[0] -= [r, 0.0]
        return rows @ rot.T
    return reference


def test_the_heading_frame_is_the_ground_frame_rotated_by_phi_and_invariant_to_turning_the_scene():
    """observation_frame="heading": the planar entries are the ground frame's rotated by -phi
    (ObservationLayout.to_world inverts it), and turning the whole scene (reference, start
    heading and contact point) by an angle leaves them unchanged while the ground frame's
    change.  Bad frames get a one-line error."""
    world = gym.make("nonholo/DiskTrack-v2", action_mode="torque", reference=_rotated(0.0))
    heading = gym.make("nonholo/DiskTrack-v2", action_mode="torque", reference=_rotated(0.0),
                       observation_frame="heading")
    assert heading.unwrapped.task_spec["observation_frame"] == "heading"
    world.reset(seed=4)
    y0 = world.unwrapped._y.copy()
    beta = 1.1
    turned_y0 = y0.copy()
    turned_y0[1] += beta
    c, s = math.cos(beta), math.sin(beta)
    turned_y0[10:12] = [c * y0[10] - s * y0[11], s * y0[10] + c * y0[11]]
    turned = gym.make("nonholo/DiskTrack-v2", action_mode="torque", reference=_rotated(beta),
                      observation_frame="heading")
    turned_world = gym.make("nonholo/DiskTrack-v2", action_mode="torque",
                            reference=_rotated(beta))
    ow, _ = world.reset(seed=4, options={"initial_state": y0})
    oh, _ = heading.reset(seed=4, options={"initial_state": y0})
    ot, _ = turned.reset(seed=4, options={"initial_state": turned_y0})
    otw, _ = turned_world.reset(seed=4, options={"initial_state": turned_y0})
    layout = heading.unwrapped.task_spec.observation
    rng = np.random.default_rng(1)
    for _ in range(40):
        np.testing.assert_allclose(layout.to_world(oh), ow, atol=2e-5)
        np.testing.assert_allclose(ot[13:], oh[13:], atol=2e-4)
        assert np.abs(otw[13:] - ow[13:]).max() > 0.1  # the ground frame turns with the scene
        a = rng.uniform(-1, 1, 3).astype(np.float32)
        ow, oh, ot, otw = (env.step(a)[0] for env in (world, heading, turned, turned_world))
    with pytest.raises(ValueError, match="unknown observation_frame 'body'; allowed: 'world', "
                                         "'heading'"):
        gym.make("nonholo/DiskPointToPoint-v1", observation_frame="body")
