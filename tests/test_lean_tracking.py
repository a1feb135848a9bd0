"""The lean-aware tracking controller, the steady turn it schedules, and the layer it uses."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import nonholo_envs  # noqa: F401
from baselines.lean_tracking import (
    LeanAwareTrackingController,
    LeanTrackingWeights,
    design_steady_turn,
)
from baselines.tracking import TrackingController
from nonholo_envs.inverse_dynamics import contact_jerk, disk_nu_layer
from nonholo_envs.plants import DiskParams, DiskRodRotors
from nonholo_envs.sim import rollout

CIRCLE_RATE = math.pi / 5  # (3.12): R = 8 m, w = pi/5 rad/s
CIRCLE_SPIN = 8 * CIRCLE_RATE / 0.4


def test_balance_lean_is_a_torque_free_steady_turn():
    """Rolled from the balance lean with no torque, the disk keeps its lean and turn rate and
    its contact point runs on the circle of radius a psi1_dot / phi_dot (an independent check
    of the root: the full dynamics, not the theta row alone)."""
    disk = DiskRodRotors()
    theta = disk.balance_lean(CIRCLE_RATE, CIRCLE_SPIN)
    assert math.degrees(theta - math.pi / 2) == pytest.approx(23.31, abs=0.01)
    y0 = disk.state([theta, 0, 0, 0, 0], [0, CIRCLE_RATE, CIRCLE_SPIN, 0, 0], [8.0, 0.0])
    ys, _ = rollout(disk, y0, np.zeros((100, 3)), 0.02)
    # (drift 1e-4 rad in 2 s: the steady turn is only marginally stable, and the alpha1 row
    # of h leaves 5e-4 N m unbalanced)
    assert np.max(np.abs(ys[:, 0] - theta)) < 2e-4
    assert np.max(np.abs(ys[:, 6] - CIRCLE_RATE)) < 2e-4
    radius = disk.params.a * CIRCLE_SPIN / CIRCLE_RATE  # 8 m
    centre = np.array([8.0, 0.0]) + radius * np.array([1.0, 0.0])  # phi = 0: v along -y
    np.testing.assert_allclose(np.hypot(*(ys[:, 10:12] - centre).T), radius, atol=1e-3)
    # upright is not: from theta = pi/2 at the same rates the disk wobbles and on average
    # stops turning
    y0[0] = math.pi / 2
    ys, _ = rollout(disk, y0, np.zeros((100, 3)), 0.02)
    assert abs(np.mean(ys[:, 6])) < 0.1 * CIRCLE_RATE and np.min(ys[:, 0]) < math.pi / 2 - 0.04


def test_balance_lean_symmetry_and_errors():
    disk = DiskRodRotors()
    th = disk.balance_lean(CIRCLE_RATE, CIRCLE_SPIN)
    assert disk.balance_lean(-CIRCLE_RATE, CIRCLE_SPIN) == pytest.approx(math.pi - th, abs=1e-9)
    assert disk.balance_lean(0.0, 5.0) == math.pi / 2
    with pytest.raises(ValueError, match="no steady turn"):
        disk.balance_lean(3.0, 60.0)  # a 1.2 m circle at 24 m/s
    with pytest.raises(ValueError, match="finite"):
        disk.balance_lean(float("nan"), 1.0)


def test_contact_jerk_inverts_the_nu_layer(rng):
    a = 0.4
    for _ in range(50):
        phi, phi_d, psi_d, u3 = (rng.uniform(-3, 3), rng.uniform(-2, 2), rng.uniform(1, 10),
                                 rng.uniform(-5, 5))
        du3, u2 = rng.uniform(-20, 20, 2)
        nu = contact_jerk(a, phi, phi_d, psi_d, u3, du3, u2)
        np.testing.assert_allclose(disk_nu_layer(a, phi, phi_d, psi_d, u3, nu), [du3, u2],
                                   rtol=1e-10, atol=1e-10)


@pytest.mark.parametrize("mode", ["torque", "u", "nu"])
def test_design_stabilises_the_linearised_turn(mode):
    from scipy.linalg import expm

    d = design_steady_turn(DiskRodRotors(), 1 / 8, 8 * CIRCLE_RATE, 0.02, mode=mode)
    n = d.A.shape[0]
    big = np.zeros((n + 3, n + 3))
    big[:n, :n], big[:n, n:] = d.A, d.B
    phi = expm(big * 0.02)
    closed = phi[:n, :n] - phi[:n, n:] @ d.gain
    assert np.max(np.abs(np.linalg.eigvals(closed))) < 1.0
    # the open loop is not asymptotically stable (neutral and oscillating modes)
    assert np.max(np.abs(np.linalg.eigvals(phi[:n, :n]))) > 1.0 - 1e-6
    assert np.max(np.abs(d.torque)) < 1e-3  # the steady turn needs (almost) no torque


@pytest.mark.parametrize("mode", ["torque", "u", "nu"])
def test_the_batched_linearisation_is_the_one_at_a_time_difference(mode):
    """design_steady_turn differentiates all coordinates in one batch; each column must be
    the central difference taken alone (one row per call), bit for bit."""
    from baselines.lean_tracking import _error_rates

    plant = DiskRodRotors()
    d = design_steady_turn(plant, -0.3, 1.2, 0.02, mode=mode)
    h = plant.bias(np.array([d.theta, 0, 0, 0, 0.0]),
                   np.array([0, d.turn_rate, d.spin_rate, 0, 0.0]))
    turn = (d.theta, d.turn_rate, d.spin_rate, d.speed, h[2:5].copy())
    n = d.A.shape[0]
    x0, v0 = np.zeros(n), np.zeros(3)

    def alone(x, v):
        rates, tau = _error_rates(plant, mode, x[None], v[None], turn)
        return rates[0], tau[0]

    A, B = np.empty((n, n)), np.empty((n, 3))
    for i in range(n + 3):
        e = np.zeros(n + 3)
        e[i] = 1e-6
        (fp, _), (fm, _) = alone(x0 + e[:n], v0 + e[n:]), alone(x0 - e[:n], v0 - e[n:])
        (A if i < n else B)[:, i if i < n else i - n] = (fp - fm) / 2e-6
    assert np.array_equal(d.A, A) and np.array_equal(d.B, B)
    assert np.array_equal(d.torque, alone(x0, v0)[1])


def _episode(env, policy, seed):
    obs, _ = env.reset(seed=seed)
    state, start, peak = None, np.array([True]), 0.0
    while True:
        action, state = policy.predict(obs, state, start)
        start = np.array([False])
        obs, _, term, trunc, info = env.step(action)
        peak = max(peak, float(np.max(np.abs(env.unwrapped.physical_state()["qd"][3:5]))))
        if term or trunc:
            return info, peak


@pytest.mark.parametrize("mode", ["torque", "u", "nu"])
def test_lean_aware_tracks_the_circle_where_tracking_controller_saturates(mode):
    env = gym.make("nonholo/DiskTrack-v0", action_mode=mode)  # default circle and limits
    lean = LeanAwareTrackingController.for_env(env)
    for seed in (0, 1, 2):
        info, peak = _episode(env, lean, seed)
        assert "termination" not in info and info["is_success"], info
        assert info["tracking_error"] < 0.1
        assert peak < 0.9 * 400.0  # never at the rotor-speed bound
    if mode == "nu":  # the chapter 3 controller on the same episodes
        ch3 = TrackingController.for_env(env)
        for seed in (0, 1, 2):
            info, peak = _episode(env, ch3, seed)
            assert info["termination"] == "fallen" and peak >= 400.0


@pytest.mark.parametrize("reference", ["line", "figure8"])
def test_lean_aware_on_other_references(reference):
    env = gym.make("nonholo/DiskTrack-v0", action_mode="torque", reference=reference,
                   episode_seconds=10.0)
    info, peak = _episode(env, LeanAwareTrackingController.for_env(env), 0)
    assert info["is_success"] and peak < 400.0


def test_lean_aware_tracks_moderate_turns_and_falls_in_the_corner_they_cut():
    """DiskTrack-v2's references are where ``lean`` tracks; v1's fast, sharp corner (a main
    term at 4.9 m/s and 2.0 m/s^2, tuning seed 9051) runs its rotors to the bound."""
    env = gym.make("nonholo/DiskTrack-v2", action_mode="torque")
    lean = LeanAwareTrackingController.for_env(env)
    for seed in range(9300, 9304):
        info, peak = _episode(env, lean, seed)
        assert "termination" not in info and info["is_success"], (seed, info)
    v1 = gym.make("nonholo/DiskTrack-v1", action_mode="torque")
    info, peak = _episode(v1, LeanAwareTrackingController.for_env(v1), 9051)
    ref = v1.unwrapped.reference
    assert ref.speed > 4.0 and ref.speed * abs(ref.omega[0]) > 1.8
    assert not info["is_success"] and peak >= 400.0


def test_lean_aware_with_its_own_parameters_and_a_vector_env():
    from stable_baselines3.common.env_util import make_vec_env

    vec = make_vec_env("nonholo/DiskTrack-v0", n_envs=2, seed=0,
                       env_kwargs={"action_mode": "u", "episode_seconds": 4.0})
    ctrl = LeanAwareTrackingController.for_env(vec, nominal_params=DiskParams(m_D=11.0))
    obs = vec.reset()
    for _ in range(150):
        actions, state = ctrl.predict(obs)
        obs, _, dones, infos = vec.step(actions)
    assert actions.shape == (2, 3) and actions.dtype == np.float32 and state is None
    assert all(info["tracking_error"] < 0.25 for info in infos)


def test_lean_aware_errors():
    with pytest.raises(ValueError, match="needs a nonholo/DiskTrack environment"):
        LeanAwareTrackingController.for_env(gym.make("nonholo/DiskPointToPoint-v0"))
    with pytest.raises(ValueError, match="supports action modes"):
        LeanAwareTrackingController(0.02, (1, 1, 1), action_mode="v")
    ctrl = LeanAwareTrackingController.for_env(gym.make("nonholo/DiskTrack-v0"))
    with pytest.raises(ValueError, match="observation must have 25 entries"):
        ctrl.predict(np.zeros(13))
    with pytest.raises(ValueError, match="position must be finite and > 0"):
        LeanTrackingWeights(position=0.0)
    with pytest.raises(ValueError, match="speed > 0"):
        design_steady_turn(DiskRodRotors(), 0.1, 0.0, 0.02)


def test_env_starts_in_the_steady_turn_of_its_reference():
    disk = DiskRodRotors()
    env = gym.make("nonholo/DiskTrack-v0")
    leans = [env.reset(seed=s)[0][0] for s in range(20)]
    expected = disk.balance_lean(CIRCLE_RATE, CIRCLE_SPIN) - math.pi / 2
    assert abs(np.mean(leans) - expected) < 0.015 and 0.005 < np.std(leans) < 0.05
    env = gym.make("nonholo/DiskTrack-v0", reference="line")
    assert abs(np.mean([env.reset(seed=s)[0][0] for s in range(20)])) < 0.015


@pytest.mark.parametrize("mode", ["torque", "u", "nu"])
def test_lean_aware_point_to_point_within_default_limits(mode):
    from baselines.lean_tracking import LeanAwarePointToPointController
    from baselines.point_to_point import PointToPointController

    env = gym.make("nonholo/DiskPointToPoint-v0", action_mode=mode)
    for seed in (0, 1):
        info, peak = _episode(env, LeanAwarePointToPointController.for_env(env), seed)
        assert info["is_success"] and info["final_position_error"] < 0.05, info
        assert peak < 200.0
    if mode == "nu":  # chapter 4's open-loop law holds the disk upright through the turn
        info, peak = _episode(env, PointToPointController.for_env(env), 0)
        assert info["termination"] == "fallen" and peak >= 400.0


def test_point_to_point_controllers_read_the_guided_observations_first_20_entries():
    from baselines.lean_tracking import LeanAwarePointToPointController

    env = gym.make("nonholo/DiskPointToPoint-v1", guide="gramian")
    info, _ = _episode(env, LeanAwarePointToPointController.for_env(env), 2)
    assert info["is_success"] and info["final_position_error"] < 0.1, info


def test_point_to_point_controllers_read_a_drawn_target_and_horizon():
    """DiskPointToPoint-v1 draws P2 and t_f per episode: the controllers plan for the
    episode's horizon (read from the first observation) towards its target (in the frame of
    the spec's target), and lean reaches it."""
    from baselines.lean_tracking import LeanAwarePointToPointController
    from baselines.point_to_point import PointToPointController

    env = gym.make("nonholo/DiskPointToPoint-v1")
    for cls in (LeanAwarePointToPointController, PointToPointController):
        ctrl = cls.for_env(env)
        for seed in (3, 4):
            obs, _ = env.reset(seed=seed)
            _, state = ctrl.predict(obs, None, np.array([True]))
            assert state[0, -1] == pytest.approx(env.unwrapped.horizon, rel=1e-6)
    lean = LeanAwarePointToPointController.for_env(env)
    info, _ = _episode(env, lean, 11)
    base = env.unwrapped
    assert info["is_success"] and base.horizon != base.t_f
    assert not np.allclose(base.target, base.target0)
    assert base._t == pytest.approx(base.horizon, abs=base.dt)


def test_lean_aware_point_to_point_errors():
    from baselines.lean_tracking import LeanAwarePointToPointController

    with pytest.raises(ValueError, match="needs a nonholo/DiskPointToPoint environment"):
        LeanAwarePointToPointController.for_env(gym.make("nonholo/CraneTransport-v0"))
    ctrl = LeanAwarePointToPointController.for_env(gym.make("nonholo/DiskPointToPoint-v0"))
    with pytest.raises(ValueError, match="20 or 32 entries"):
        ctrl.predict(np.zeros(25))


def test_the_gramian_plan_is_time_consistent():
    """Planned again from a state on it over the time left, the Gramian path (4.10)-(4.17)
    is the same path: what lets LeanAwarePointToPointController(replan_until=...) plan at
    every step without changing an on-path episode."""
    from nonholo_envs.tasks.plan import gramian_plan, polynomial_reference

    q1 = np.array([[0.0, 0.0], [2.0, 0.5], [0.3, -0.2]])
    q2 = np.array([[12.0, 5.0], [0.0, 1.5], [0.0, 0.0]])
    plan, at = gramian_plan(q1, q2, 10.0).reshape(6, 2), np.empty((4, 2))
    polynomial_reference(3.0, plan, at)
    again, there = gramian_plan(at[:3].copy(), q2, 7.0).reshape(6, 2), np.empty((4, 2))
    for s in (0.0, 2.5, 7.0):
        polynomial_reference(3.0 + s, plan, at)
        polynomial_reference(s, again, there)
        np.testing.assert_allclose(there, at, rtol=1e-9, atol=1e-9)
    # off the path it is another path: the start's plan is not what a new one would be
    polynomial_reference(3.0, plan, at)
    off = gramian_plan(at[:3] + [[0.5, 0.0], [0, 0], [0, 0]], q2, 7.0).reshape(6, 2)
    assert not np.allclose(off, again)


def test_lean_replan_plans_again_until_its_last_seconds_and_arrives():
    from agents.policies import REPLAN_UNTIL, analytic_policy
    from baselines.lean_tracking import LeanAwarePointToPointController

    env = gym.make("nonholo/DiskPointToPoint-v1")
    policy = analytic_policy("lean-replan", env)
    assert policy.replan_until == REPLAN_UNTIL
    obs, _ = env.reset(seed=7000)
    state, start, left = None, np.array([True]), []
    while True:
        action, state = policy.predict(obs, state, start)
        start = np.array([False])
        left.append(float(state[0, 12]))  # the horizon of the plan in force
        obs, _, term, trunc, info = env.step(action)
        if term or trunc:
            break
    assert info["is_success"] and info["final_position_error"] < 0.1, info
    dt, t_f = env.unwrapped.dt, env.unwrapped.horizon
    # each step's plan spans the time left until REPLAN_UNTIL, then the last one is kept
    k = int(round((t_f - REPLAN_UNTIL) / dt))
    np.testing.assert_allclose(left[1:k - 1], t_f - dt * np.arange(1, k - 1), atol=1e-6)
    assert len(set(np.round(left[k + 1:], 9))) == 1
    # DiskPointToPoint-v0's fixed horizon: a plan made mid-episode keeps its own time
    v0 = gym.make("nonholo/DiskPointToPoint-v0")
    info, _ = _episode(v0, analytic_policy("lean-replan", v0), 0)
    assert info["is_success"] and info["final_position_error"] < 0.1, info
    with pytest.raises(ValueError, match="replan_until must be None or a finite"):
        LeanAwarePointToPointController.for_env(env, replan_until=0.0)
    with pytest.raises(ValueError, match="'lean-replan' is for the DiskPointToPoint task"):
        analytic_policy("lean-replan", gym.make("nonholo/DiskTrack-v1"))


@pytest.mark.parametrize("env_id,cls_name,kwargs", [
    ("nonholo/DiskTrack-v2", "LeanAwareTrackingController", {}),
    ("nonholo/DiskTrack-v2", "TrackingController", {}),
    ("nonholo/DiskPointToPoint-v1", "LeanAwarePointToPointController", {}),
    ("nonholo/DiskPointToPoint-v1", "PointToPointController", {"guide": "gramian"})])
def test_controllers_act_alike_on_either_observation_frame(env_id, cls_name, kwargs):
    """A controller built for an env with observation_frame="heading" rotates the planar
    entries back (for_env reads the frame from the task spec): its actions are the ground
    frame's, up to the float32 rounding of the observation; built for the ground frame
    and fed heading-frame observations, they differ."""
    import baselines.lean_tracking as lean_module
    import baselines.point_to_point as p2p_module
    import baselines.tracking as tracking_module

    cls = next(getattr(m, cls_name) for m in (lean_module, p2p_module, tracking_module)
               if hasattr(m, cls_name))
    world = gym.make(env_id, action_mode="torque", **kwargs)
    heading = gym.make(env_id, action_mode="torque", observation_frame="heading", **kwargs)
    on_world, on_heading = cls.for_env(world), cls.for_env(heading)
    assert (on_world.observation_frame, on_heading.observation_frame) == ("world", "heading")
    ow, _ = world.reset(seed=5)
    oh, _ = heading.reset(seed=5)
    sw = sh = sx = None
    start = np.array([True])
    worst = 0.0
    for _ in range(25):
        aw, sw = on_world.predict(ow, sw, start)
        ah, sh = on_heading.predict(oh, sh, start)
        ax, sx = on_world.predict(oh, sx, start)
        worst = max(worst, float(np.abs(ax - aw).max()))
        np.testing.assert_allclose(ah, aw, atol=1e-3)
        start = np.array([False])
        ow = world.step(aw)[0]
        oh = heading.step(aw)[0]
    assert worst > 1e-2
