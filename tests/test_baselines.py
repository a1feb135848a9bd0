"""The chapter 3 controller as a reference policy in the registered environment."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import nonholo_envs  # noqa: F401
from baselines.tracking import TrackingController


def _episode(env, ctrl, seed):
    obs, _ = env.reset(seed=seed)
    state, start = None, np.array([True])
    while True:
        action, state = ctrl.predict(obs, state, start)
        start = np.array([False])
        obs, reward, term, trunc, info = env.step(action)
        if term or trunc:
            return info


@pytest.mark.parametrize("mode", ["nu", "u", "torque"])
def test_tracking_controller_succeeds_on_the_line_within_default_limits(mode):
    env = gym.make("nonholo/DiskTrack-v0", action_mode=mode, reference="line")
    ctrl = TrackingController.for_env(env)
    for seed in (0, 1):
        info = _episode(env, ctrl, seed)
        assert info["is_success"] and "termination" not in info
        assert info["tracking_error"] < 1e-4


def test_tracking_controller_on_the_circle_unbounded_and_saturated():
    env = gym.make("nonholo/DiskTrack-v0", action_mode="nu", limits=None, episode_seconds=3.0)
    info = _episode(env, TrackingController.for_env(env), 0)
    assert info["is_success"] and info["tracking_error"] < 1e-2
    # with the default rotor-speed limit the sustained turn saturates rotor 1: the disk falls
    env = gym.make("nonholo/DiskTrack-v0", action_mode="nu")
    info = _episode(env, TrackingController.for_env(env), 0)
    assert info["termination"] == "fallen"


def test_tracking_controller_on_a_vector_env():
    from stable_baselines3.common.env_util import make_vec_env

    vec = make_vec_env("nonholo/DiskTrack-v0", n_envs=2, seed=0,
                       env_kwargs={"reference": "line"})
    ctrl = TrackingController.for_env(vec)
    obs = vec.reset()
    state, starts = None, np.ones(2, bool)
    for _ in range(100):
        actions, state = ctrl.predict(obs, state, starts)
        obs, _, dones, infos = vec.step(actions)
        starts = dones
    assert actions.shape == (2, 3) and state.shape == (2, 5)
    assert all(info["tracking_error"] < 0.05 for info in infos)


def test_tracking_controller_rejects_other_envs():
    with pytest.raises(ValueError, match="needs a nonholo/DiskTrack environment"):
        TrackingController.for_env(gym.make("nonholo/CraneTransport-v0"))
    with pytest.raises(ValueError, match="supports action modes"):
        TrackingController(0.02, (1, 1, 1), action_mode="delta")
    ctrl = TrackingController.for_env(gym.make("nonholo/DiskTrack-v0"))
    with pytest.raises(ValueError, match="observation must have 25 entries"):
        ctrl.predict(np.zeros(20))


@pytest.mark.parametrize("mode,closed_loop,tol", [("nu", False, 0.2), ("nu", True, 1e-3),
                                                  ("u", True, 1e-3), ("torque", True, 0.05)])
def test_point_to_point_controller_reaches_p2(mode, closed_loop, tol):
    from baselines.point_to_point import PointToPointController

    # unbounded actuators; in torque mode the action must also be able to ask for the rotor
    # torques of the turn (hundreds of N m, as in chapter 3)
    scale = (400.0, 400.0, 400.0) if mode == "torque" else None
    env = gym.make("nonholo/DiskPointToPoint-v0", action_mode=mode, limits=None,
                   action_scale=scale)
    ctrl = PointToPointController.for_env(env, closed_loop=closed_loop)
    for seed in (0, 1):
        info = _episode(env, ctrl, seed)
        assert info["is_success"] and info["final_position_error"] < tol
    with pytest.raises(ValueError, match="needs a nonholo/DiskPointToPoint environment"):
        PointToPointController.for_env(gym.make("nonholo/DiskTrack-v0"))


@pytest.mark.parametrize("mode", ["delta", "v", "torque"])
def test_feasible_crane_policy_succeeds_in_the_environment(mode):
    from baselines.crane import FeasibleCranePolicy

    env = gym.make("nonholo/CraneTransport-v0", action_mode=mode)
    policy = FeasibleCranePolicy.for_env(env)
    for seed in (0, 1, 2):
        info = _episode(env, policy, seed)
        assert info["is_success"] and info["violations"] == 0 and info["in_terminal_set"]


def test_feasible_crane_policy_plays_an_episode_it_finds_no_feasible_plan_for():
    """CraneTransport-v1's episode 1008 (a card's evaluation seed): no command meets
    (6.34)'s printed tolerances from its start.  The policy warns, counts it and plays the
    best command found, so the episode is played and judged instead of ending the run."""
    from baselines.crane import FeasibleCranePolicy

    env = gym.make("nonholo/CraneTransport-v1", action_mode="delta")
    policy = FeasibleCranePolicy.for_env(env)
    with pytest.warns(RuntimeWarning, match="no feasible command found: F.c. = .* from this "
                                            "start; playing the best command found"):
        info = _episode(env, policy, 1008)
    assert policy.infeasible_starts == 1 and "is_success" in info
    assert not policy._plans[0][0].solution.feasible
    # an episode's plan depends on its start alone, not on the episodes before it: earlier
    # versions warm-started from the previous plan (infeasible ones included, then feasible
    # ones only), and over episodes 1000-1099 plan-lqr's success fell to 58% from the 85%
    # of plans solved afresh
    _episode(env, policy, 0)
    assert policy._plans[0][0].solution.feasible  # a feasible plan before the next one
    obs, _ = env.reset(seed=1)
    after, _ = policy.predict(obs, None, np.array([True]))
    fresh_policy = FeasibleCranePolicy.for_env(env)
    fresh, _ = fresh_policy.predict(obs, None, np.array([True]))
    np.testing.assert_array_equal(after, fresh)
    np.testing.assert_array_equal(policy._plans[0][0].solution.c,
                                  fresh_policy._plans[0][0].solution.c)


def _noisy_episode(env, policy, seed, noise):
    rng = np.random.default_rng(seed)
    obs, _ = env.reset(seed=seed)
    state, start = None, np.array([True])
    while True:
        action, state = policy.predict(obs, state, start)
        start = np.array([False])
        action = np.clip(action + noise * rng.standard_normal(2), -1, 1).astype(np.float32)
        obs, _, term, trunc, info = env.step(action)
        if term or trunc:
            return info


@pytest.mark.parametrize("mode,noise", [("delta", 0.05), ("v", 0.02)])
def test_plan_tracking_lqr_holds_the_plan_under_action_noise(mode, noise):
    """The open-loop plan sits on the swing bound of (6.24): perturbed actions (std ``noise``
    of the action scale, every step; v mode has no filter (6.23) to smooth them) violate it.
    The time-varying LQR about the same plan keeps every perturbed episode feasible and in
    A_f of (6.29)."""
    from baselines.crane import FeasibleCranePolicy, PlanTrackingWeights

    env = gym.make("nonholo/CraneTransport-v0", action_mode=mode)
    open_loop = FeasibleCranePolicy.for_env(env)
    tracked = FeasibleCranePolicy.for_env(env, feedback=PlanTrackingWeights())
    assert _noisy_episode(env, open_loop, 0, noise)["violations"] > 0
    for seed in (0, 1, 2):
        info = _noisy_episode(env, tracked, seed, noise)
        assert info["is_success"] and info["violations"] == 0, (mode, seed)
    # on the plan's own start, the feedback adds nothing to the plan (fresh policies: the
    # same solve from the same initial guess)
    obs, _ = env.reset(options={"initial_state": "thesis"})
    a_open, _ = FeasibleCranePolicy.for_env(env).predict(obs)
    a_tracked, _ = FeasibleCranePolicy.for_env(env, feedback=PlanTrackingWeights()).predict(obs)
    assert np.allclose(a_open, a_tracked, atol=1e-4)


def test_plan_tracking_holds_theta_dot_into_the_terminal_set_under_the_load_spread():
    """CraneTransport-v1 draws the load within +-20% while the plan and its LQR keep the
    nominal one.  With the earlier weights on theta, theta' (0.02 rad, 0.02 rad/s) these
    tuning episodes ended with theta' above eps4 of (6.29) and so outside A_f; with the
    default ones (1e-3 rad, 5e-4 rad/s) they end in A_f without a violation."""
    from baselines.crane import FeasibleCranePolicy, PlanTrackingWeights

    env = gym.make("nonholo/CraneTransport-v1", action_mode="delta")
    eps4 = env.unwrapped.task.eps4
    for weights, succeeds in ((PlanTrackingWeights(theta=0.02, theta_dot=0.02), False),
                              (PlanTrackingWeights(), True)):
        policy = FeasibleCranePolicy.for_env(env, feedback=weights, terminal_margin=0.1,
                                             path_margin=0.95)
        for seed in (9000, 9002, 9003):
            info = _episode(env, policy, seed)
            theta_dot = env.unwrapped.physical_state()["qd"][1]
            assert info["violations"] == 0, (weights, seed)
            assert info["is_success"] is succeeds and bool(abs(theta_dot) <= eps4) is succeeds, (
                weights, seed, theta_dot)


def test_plan_tracking_margins_end_the_plan_closer_to_x_f():
    from baselines.crane import FeasibleCranePolicy, PlanTrackingWeights

    env = gym.make("nonholo/CraneTransport-v0", action_mode="delta")
    errors = []
    for margin in (0.5, 0.1):
        policy = FeasibleCranePolicy.for_env(env, feedback=PlanTrackingWeights(),
                                             terminal_margin=margin)
        info = _episode(env, policy, 0)
        assert info["is_success"]
        errors.append(abs(env.unwrapped.physical_state()["q"][0] - env.unwrapped.task.x_f))
    assert errors[1] < 0.02 < errors[0] <= 0.1


def test_point_to_point_and_crane_policies_on_vector_envs():
    from stable_baselines3.common.env_util import make_vec_env

    from baselines.crane import FeasibleCranePolicy
    from baselines.point_to_point import PointToPointController

    for env_id, kwargs, make in [
        ("nonholo/DiskPointToPoint-v0", {"limits": None},
         lambda v: PointToPointController.for_env(v, closed_loop=True)),
        ("nonholo/CraneTransport-v0", {"action_mode": "delta"}, FeasibleCranePolicy.for_env),
    ]:
        vec = make_vec_env(env_id, n_envs=2, seed=0, env_kwargs=kwargs)
        policy = make(vec)
        obs = vec.reset()
        state, starts, done_infos = None, np.ones(2, bool), {}
        while len(done_infos) < 2:
            actions, state = policy.predict(obs, state, starts)
            obs, _, dones, infos = vec.step(actions)
            starts = dones
            for i in np.flatnonzero(dones):
                done_infos.setdefault(i, infos[i])
        assert all(info["is_success"] for info in done_infos.values()), env_id


def test_feasible_crane_controller_validation():
    from baselines.crane import FeasibleCraneController

    with pytest.raises(ValueError, match="n_nodes"):
        FeasibleCraneController(n_nodes=1)
    with pytest.raises(ValueError, match="zoh_dt must divide"):
        FeasibleCraneController(zoh_dt=0.3)
    with pytest.raises(RuntimeError, match="solve"):
        FeasibleCraneController().command(1.0)
    with pytest.raises(ValueError, match="eta0 must be 8"):
        FeasibleCraneController().penalty(np.zeros(22), eta0=np.zeros(3))
    with pytest.raises(ValueError, match="terminal_margin must be in"):
        FeasibleCraneController(terminal_margin=0.0)
    with pytest.raises(ValueError, match="path_margin must be in"):
        FeasibleCraneController(path_margin=1.5)
    from baselines.crane import FeasibleCranePolicy, PlanTrackingWeights

    with pytest.raises(ValueError, match="needs a nonholo/CraneTransport environment"):
        FeasibleCranePolicy.for_env(gym.make("nonholo/DiskTrack-v0"))
    with pytest.raises(ValueError, match="PlanTrackingWeights.alpha must be > 0"):
        PlanTrackingWeights(alpha=0.0)
    torque_env = gym.make("nonholo/CraneTransport-v0", action_mode="torque")
    with pytest.raises(ValueError, match="'delta' and 'v' modes"):
        FeasibleCranePolicy.for_env(torque_env, feedback=PlanTrackingWeights())


def test_controllers_predict_with_one_blas_thread():
    """The controllers' small linear algebra runs on one BLAS thread (OpenBLAS's threads
    waiting on each other under load made lean's predict 10x slower), restored after."""
    import scipy.linalg  # noqa: F401 - SciPy's own OpenBLAS loaded, as in the controllers
    from threadpoolctl import threadpool_info

    from baselines import crane, lean_tracking, point_to_point, tracking
    from baselines._env_access import one_blas_thread

    def blas_threads():
        return [lib["num_threads"] for lib in threadpool_info() if lib["user_api"] == "blas"]

    before = blas_threads()
    inside = one_blas_thread(blas_threads)()
    assert inside and all(n == 1 for n in inside)
    assert blas_threads() == before
    for cls in (lean_tracking.LeanAwareTrackingController,
                lean_tracking.LeanAwarePointToPointController,
                point_to_point.PointToPointController, tracking.TrackingController,
                crane.FeasibleCranePolicy):
        assert hasattr(cls.predict, "__wrapped__"), cls.__name__
