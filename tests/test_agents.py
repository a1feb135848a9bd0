"""SB3 training, resume, rl-zoo3 compatibility, residual learning and `nonholo compare`."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import nonholo_envs  # noqa: F401
from agents.compare import compare, scenario_kwargs
from agents.policies import LearnedPolicy, agent_dir, load_policy, shipped_agents
from agents.residual import ResidualAction
from agents.train import load_hyperparams, parse_key_values, train

ROOT = Path(__file__).resolve().parents[1]
TRACK = "nonholo-DiskTrack-v0.zip"  # the final model of a DiskTrack run (agents.layout)
SMALL_PPO = {"n_envs": 2, "n_steps": 128, "batch_size": 64, "n_epochs": 2}


@pytest.fixture(scope="module")
def ppo_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("ppo")
    train("nonholo/DiskTrack-v0", "ppo", out, timesteps=512, hyperparams=SMALL_PPO,
          eval_freq=256, eval_episodes=1, checkpoint_freq=256, progress_bar=False,
          env_kwargs={"episode_seconds": 2.0})
    return out


def test_ppo_smoke_run_writes_model_statistics_and_record(ppo_run):
    for name in (TRACK, "nonholo-DiskTrack-v0/vecnormalize.pkl", "run.json", "tb",
                 "best_model.zip", "evaluations.npz"):
        assert (ppo_run / name).exists(), name
    record = json.loads((ppo_run / "run.json").read_text())
    assert record["timesteps"] == 512 and record["seed"] == 0 and record["algo"] == "ppo"
    assert record["status"] == "finished" and record["target_timesteps"] == 512
    assert record["env_kwargs"]["action_mode"] == "nu"  # from agents/hyperparams/ppo.yml
    assert {"torch", "stable_baselines3", "gymnasium"} <= set(record["versions"])
    assert record["wall_time_s"] > 0 and record["command"]
    assert sorted(p.name for p in ppo_run.glob("rl_model_*")) == [
        "rl_model_256_steps.zip", "rl_model_512_steps.zip",
        "rl_model_vecnormalize_256_steps.pkl", "rl_model_vecnormalize_512_steps.pkl"]


def test_resume_continues_the_step_count(ppo_run, tmp_path):
    train("nonholo/DiskTrack-v0", "ppo", tmp_path, timesteps=512, hyperparams=SMALL_PPO,
          resume=ppo_run / "rl_model_256_steps.zip", eval_freq=10_000,
          checkpoint_freq=10_000, progress_bar=False, env_kwargs={"episode_seconds": 2.0})
    record = json.loads((tmp_path / "run.json").read_text())
    assert record["timesteps"] == 512 and record["timesteps_this_run"] == 256
    # the wall time counts the resumed model's: that of its checkpoint in the first run
    first = json.loads((ppo_run / "run.json").read_text())
    times = first["checkpoint_wall_times"]
    assert list(times) == ["256", "512"] and 0 < times["256"] < times["512"]
    assert times["512"] <= first["wall_time_s"] and first["wall_time_from_steps"] == 0
    assert record["wall_time_s"] == pytest.approx(
        times["256"] + record["wall_time_this_run_s"], abs=0.11)
    assert record["wall_time_this_run_s"] > 0 and record["wall_time_from_steps"] == 0
    # a model whose training time is not recorded: the time counts from its steps on
    import shutil

    copy = tmp_path / "copy"
    shutil.copytree(ppo_run, copy)
    untimed = {k: v for k, v in first.items() if k != "checkpoint_wall_times"}
    (copy / "run.json").write_text(json.dumps(untimed))
    train("nonholo/DiskTrack-v0", "ppo", tmp_path / "again", timesteps=512,
          hyperparams=SMALL_PPO, resume=copy / "rl_model_256_steps.zip", eval_freq=10_000,
          checkpoint_freq=10_000, progress_bar=False, env_kwargs={"episode_seconds": 2.0})
    record = json.loads((tmp_path / "again" / "run.json").read_text())
    assert record["wall_time_from_steps"] == 256
    assert record["wall_time_s"] == record["wall_time_this_run_s"]


def test_sac_smoke_run(tmp_path):
    train("nonholo/CraneTransport-v0", "sac", tmp_path, timesteps=300,
          hyperparams={"learning_starts": 100, "batch_size": 32, "buffer_size": 1000},
          eval_freq=10_000, progress_bar=False)
    policy = LearnedPolicy(tmp_path / "nonholo-CraneTransport-v0.zip")
    env = gym.make("nonholo/CraneTransport-v0", action_mode="delta")
    policy.check_env(env)
    obs, _ = env.reset(seed=0)
    action, _ = policy.predict(obs)
    assert action.shape == (2,) and env.action_space.contains(action)


def test_ctrl_c_saves_the_model(tmp_path, monkeypatch):
    from stable_baselines3.common.callbacks import CheckpointCallback

    def interrupt(self):
        raise KeyboardInterrupt

    monkeypatch.setattr(CheckpointCallback, "_on_step", interrupt)
    train("nonholo/DiskTrack-v0", "ppo", tmp_path, timesteps=10_000, hyperparams=SMALL_PPO,
          progress_bar=False)
    record = json.loads((tmp_path / "run.json").read_text())
    assert record["interrupted"] and (tmp_path / TRACK).exists()
    assert record["timesteps"] < 10_000


def test_model_on_a_mismatched_env_or_mode_is_refused(ppo_run, tmp_path):
    with pytest.raises(ValueError, match="trained on observations"):
        load_policy(str(ppo_run / TRACK), gym.make("nonholo/CraneTransport-v0"))
    with pytest.raises(ValueError, match="trained in action mode 'nu'"):
        load_policy(str(ppo_run / TRACK),
                    gym.make("nonholo/DiskTrack-v0", action_mode="torque"))
    with pytest.raises(ValueError, match=r"trained with action_scale \(30.0, 50.0, 50.0\)"):
        load_policy(str(ppo_run / TRACK),
                    gym.make("nonholo/DiskTrack-v0", action_scale=(3.0, 15.0, 15.0)))
    for name in (TRACK, "nonholo-DiskTrack-v0/vecnormalize.pkl"):  # the same model, at a scale
        (tmp_path / name).parent.mkdir(exist_ok=True)
        (tmp_path / name).write_bytes((ppo_run / name).read_bytes())
    record = json.loads((ppo_run / "run.json").read_text())
    record["env_kwargs"]["action_scale"] = [3.0, 15.0, 15.0]
    (tmp_path / "run.json").write_text(json.dumps(record))
    load_policy(str(tmp_path / TRACK),
                gym.make("nonholo/DiskTrack-v0", action_scale=(3.0, 15.0, 15.0)))
    with pytest.raises(ValueError, match=r"this env uses \(30.0, 50.0, 50.0\)"):
        load_policy(str(tmp_path / TRACK), gym.make("nonholo/DiskTrack-v0"))
    with pytest.raises(ValueError, match="trained with observation_frame 'world'; this env "
                                         "uses 'heading'"):
        load_policy(str(ppo_run / TRACK),
                    gym.make("nonholo/DiskTrack-v0", observation_frame="heading"))
    record["env_kwargs"]["observation_frame"] = "heading"
    (tmp_path / "run.json").write_text(json.dumps(record))
    load_policy(str(tmp_path / TRACK), gym.make(
        "nonholo/DiskTrack-v0", action_scale=(3.0, 15.0, 15.0), observation_frame="heading"))
    with pytest.raises(ValueError, match="no shipped agent 'nope'"):
        load_policy("zoo:nope", gym.make("nonholo/DiskTrack-v0"))
    with pytest.raises(ValueError, match="unknown policy"):
        load_policy("pid", gym.make("nonholo/DiskTrack-v0"))


def test_hyperparameter_files_and_arguments():
    for algo in ("ppo", "sac"):
        for env_id in nonholo_envs.ENV_IDS:
            hp = load_hyperparams(algo, env_id)
            assert "n_timesteps" in hp and "policy" in hp
    with pytest.raises(ValueError, match="no ppo hyperparameters"):
        load_hyperparams("ppo", "Pendulum-v1")
    with pytest.raises(ValueError, match="unknown algo"):
        load_hyperparams("dqn", "nonholo/DiskTrack-v0")
    assert parse_key_values(["action_mode:torque", "dt:0.01", "randomize:{'m_D': 0.2}"]) == {
        "action_mode": "torque", "dt": 0.01, "randomize": {"m_D": 0.2}}
    with pytest.raises(ValueError, match="key:value"):
        parse_key_values(["action_mode"])


def test_rl_zoo3_trains_from_our_hyperparameter_file(tmp_path):
    cmd = [sys.executable, "-m", "rl_zoo3.train", "--algo", "ppo", "--env",
           "nonholo/DiskTrack-v0", "--gym-packages", "nonholo_envs", "-conf",
           str(ROOT / "agents" / "hyperparams" / "ppo.yml"), "-n", "256", "-f",
           str(tmp_path), "--eval-freq", "-1", "--hyperparams", "n_envs:1", "n_steps:128",
           "batch_size:64", "n_epochs:1", "--env-kwargs", "episode_seconds:2.0"]
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=600, cwd=ROOT)
    assert res.returncode == 0, res.stderr[-2000:]
    models = list(tmp_path.rglob("nonholo-DiskTrack-v0.zip"))
    assert models, list(tmp_path.rglob("*"))


def test_residual_with_zero_action_is_the_controller():
    env = ResidualAction(gym.make("nonholo/DiskTrack-v0", action_mode="torque"), "lean")
    ref = gym.make("nonholo/DiskTrack-v0", action_mode="torque")
    ctrl = load_policy("lean", ref)
    obs, _ = env.reset(seed=3)
    obs_ref, _ = ref.reset(seed=3)
    for _ in range(50):
        obs, *_ = env.step(np.zeros(3, np.float32))
        obs_ref, *_ = ref.step(ctrl.predict(obs_ref)[0])
    np.testing.assert_array_equal(obs, obs_ref)
    with pytest.raises(ValueError, match="residual scale"):
        ResidualAction(gym.make("nonholo/DiskTrack-v0"), "lean", scale=0.0)


def test_compare_writes_the_table_and_figures(ppo_run, tmp_path):
    rows, table = compare("nonholo/DiskTrack-v0", ["thesis", "lean", str(ppo_run / TRACK)],
                          episodes=2, seed=0, out=tmp_path)
    assert [r["policy"] for r in rows] == ["thesis", "lean", str(ppo_run / TRACK)]
    by = {r["policy"]: r for r in rows}
    assert by["lean"]["success_rate"] == 1.0 and by["thesis"]["success_rate"] == 0.0
    assert by["thesis"]["terminations"] == {"fallen": 2}
    assert by["lean"]["peak_rotor_speed"] < 400 and by["lean"]["tracking_rmse"] < 0.1
    for name in ("report.md", "report.json", "paths.png", "time_series.png"):
        assert (tmp_path / name).stat().st_size > 0
    assert "| lean | torque |" in (tmp_path / "report.md").read_text()
    data = json.loads((tmp_path / "report.json").read_text())
    assert data["seeds"] == [0, 1] and len(data["episodes"]["lean"]) == 2


def test_compare_scenarios():
    kw = scenario_kwargs("nonholo/DiskTrack-v0", "table5.1-case5")
    assert kw["params"].a == pytest.approx(0.36) and kw["nominal_params"].a == 0.4
    assert scenario_kwargs("nonholo/DiskTrack-v0", "rotor-limits")["limits"].rotor_speed == (
        200.0, 200.0)
    with pytest.raises(ValueError, match="allowed: nominal"):
        scenario_kwargs("nonholo/DiskTrack-v0", "windy")
    with pytest.raises(ValueError, match="'nominal' only"):
        scenario_kwargs("nonholo/CraneTransport-v0", "disturbed")
    rows, _ = compare("nonholo/DiskTrack-v0", ["lean"], episodes=1, scenario="disturbed",
                      env_kwargs={"episode_seconds": 4.0})
    assert rows[0]["success_rate"] == 1.0


SHIPPED = sorted(shipped_agents())


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_agent_loads_and_reaches_its_card(name):
    card = json.loads((agent_dir(name) / "card.json").read_text())
    nominal = next(r for r in card if r["scenario"] == "nominal")
    claimed = next(r for r in nominal["rows"] if r["policy"] == f"zoo:{name}")
    rows, _ = compare(nominal["env_id"], [f"zoo:{name}"], episodes=4, seed=nominal["seed"])
    assert rows[0]["success_rate"] >= claimed["success_rate"] - 0.25
    text = (agent_dir(name) / "card.md").read_text()
    assert "nonholo train" in text or "nonholo imitate" in text


def test_compare_command_line(tmp_path, capsys):
    from nonholo_envs.cli import main

    assert main(["compare", "nonholo/DiskPointToPoint-v0", "--policies", "thesis,lean",
                 "--episodes", "1", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "| lean | torque |" in out and (tmp_path / "report.md").exists()
    with pytest.raises(SystemExit):  # argparse: one usage line, exit 2
        main(["compare", "nonholo/DiskTrack-v0", "--scenario", "stormy", "--out", str(tmp_path)])
    assert "invalid choice: 'stormy'" in capsys.readouterr().err


def test_behaviour_cloning_writes_a_loadable_run(tmp_path):
    from agents.imitation import imitate

    imitate("nonholo/DiskTrack-v0", "lean", tmp_path, action_mode="torque", episodes=1,
            epochs=2, env_kwargs={"episode_seconds": 1.0})
    record = json.loads((tmp_path / "run.json").read_text())
    assert record["teacher"] == "lean" and record["timesteps"] == 50
    assert record["teacher_success_rate"] == 1.0 and record["final_mse"] < 1.0
    policy = load_policy(str(tmp_path / TRACK),
                         gym.make("nonholo/DiskTrack-v0", action_mode="torque"))
    action, _ = policy.predict(np.zeros(25, np.float32))
    assert action.shape == (3,)
    with pytest.raises(ValueError, match="episodes and epochs"):
        imitate("nonholo/DiskTrack-v0", "lean", tmp_path, episodes=0)
    with pytest.raises(ValueError, match="unknown lr_schedule 'step'"):
        imitate("nonholo/DiskTrack-v0", "lean", tmp_path, lr_schedule="step")
    with pytest.raises(ValueError, match="net_arch must be"):
        imitate("nonholo/DiskTrack-v0", "lean", tmp_path, net_arch=[0])
    with pytest.raises(ValueError, match=r"gamma must be in \(0, 1\], got 1.5"):
        imitate("nonholo/DiskTrack-v0", "lean", tmp_path, gamma=1.5)


def test_discounted_returns_end_a_fall_at_zero_and_bootstrap_a_time_limit():
    from agents.imitation import discounted_returns

    # episode 1: two steps, then terminated; episode 2: two steps, then truncated
    rewards = np.array([1.0, 2.0, 0.0, 1.0, 1.0, 0.0])
    ends = np.array([0, 1, 2, 0, -1, 2])
    bootstrap = np.array([0, 0, 0, 0, 0, 10.0])
    g = discounted_returns(rewards, ends, 0.5, bootstrap)
    np.testing.assert_allclose(g[:2], [1 + 0.5 * 2, 2])
    np.testing.assert_allclose(g[3:5], [1 + 0.5 * (1 + 0.5 * 10), 1 + 0.5 * 10])


def test_a_clones_value_network_is_fitted_to_its_returns(tmp_path):
    import pickle

    import torch
    from stable_baselines3 import PPO

    from agents.imitation import imitate
    from agents.layout import stats_path

    kwargs = {"episode_seconds": 5.0}
    imitate("nonholo/DiskTrack-v0", "lean", tmp_path, action_mode="torque", episodes=2,
            epochs=30, value_episodes=3, env_kwargs=kwargs)
    fit = json.loads((tmp_path / "run.json").read_text())["value_fit"]
    assert fit["episodes"] == 3 and fit["seeds"] == [2, 4] and fit["gamma"] == 0.99
    assert fit["explained_variance"] > 0.9
    model = PPO.load(str(tmp_path / TRACK), device="cpu")
    with open(stats_path(tmp_path / TRACK), "rb") as f:
        rms = pickle.load(f).obs_rms
    env = gym.make("nonholo/DiskTrack-v0", action_mode="torque", **kwargs)
    def normalized(obs):
        return np.clip((obs - rms.mean) / np.sqrt(rms.var + 1e-8), -10, 10).astype(np.float32)

    obs, _ = env.reset(seed=2)  # the first value episode's start
    with torch.no_grad():
        value = float(model.policy.predict_values(torch.as_tensor(normalized(obs)[None]))[0, 0])
    returns = []
    model.policy.set_training_mode(False)
    torch.manual_seed(0)
    for _ in range(8):  # the policy the values are of: the clone's mean and the recipe's noise
        obs, _ = env.reset(seed=2)
        ret, discount, done = 0.0, 1.0, False
        while not done:
            obs, reward, term, trunc, _ = env.step(model.predict(normalized(obs),
                                                                 deterministic=False)[0])
            ret, discount, done = ret + discount * reward, discount * 0.99, term or trunc
        returns.append(ret)
    # an untrained value head says about 0; this one the discounted return from that start
    ret = float(np.mean(returns))
    assert ret > 50 and abs(value - ret) < 0.15 * ret, (value, returns)


def test_train_starts_a_new_run_from_a_pretrained_policy(tmp_path):
    import pickle

    import torch
    from stable_baselines3 import PPO

    from agents.imitation import imitate
    from agents.layout import stats_path
    from agents.train import train

    kwargs = {"episode_seconds": 1.0}
    imitate("nonholo/DiskTrack-v0", "lean", tmp_path / "clone", action_mode="torque",
            episodes=1, epochs=2, value_episodes=1, env_kwargs=kwargs)
    tiny = {"n_steps": 64, "batch_size": 64, "n_epochs": 1, "learning_rate": 0.0}
    train("nonholo/DiskTrack-v0", "ppo", tmp_path / "run", action_mode="torque", timesteps=128,
          n_envs=2, hyperparams=tiny, env_kwargs=kwargs, pretrained=tmp_path / "clone",
          progress_bar=False)
    record = json.loads((tmp_path / "run" / "run.json").read_text())
    assert record["pretrained"] == str(tmp_path / "clone" / TRACK)
    assert record["timesteps"] == 128  # a new run: from step 0, not the clone's sample count
    clone = PPO.load(str(tmp_path / "clone" / TRACK), device="cpu").policy.state_dict()
    run = PPO.load(str(tmp_path / "run" / TRACK), device="cpu").policy.state_dict()
    for name, value in clone.items():  # learning rate 0: the run still holds the clone
        assert torch.equal(value, run[name]), name
    stats = []
    for folder in ("clone", "run"):  # and the clone's observation statistics, unchanged
        with open(stats_path(tmp_path / folder / TRACK), "rb") as f:
            stats.append(pickle.load(f).obs_rms)
    np.testing.assert_array_equal(stats[0].mean, stats[1].mean)
    np.testing.assert_array_equal(stats[0].var, stats[1].var)
    with pytest.raises(ValueError, match="goes with neither --resume nor --residual"):
        train("nonholo/DiskTrack-v0", "ppo", tmp_path / "x", pretrained=tmp_path / "clone",
              residual="lean")
    imitate("nonholo/DiskTrack-v0", "lean", tmp_path / "small", action_mode="torque",
            episodes=1, epochs=1, value_episodes=0, net_arch=[8], env_kwargs=kwargs)
    with pytest.raises(ValueError, match="network is not this recipe's"):
        train("nonholo/DiskTrack-v0", "ppo", tmp_path / "y", action_mode="torque",
              timesteps=128, n_envs=2, hyperparams=tiny, env_kwargs=kwargs,
              pretrained=tmp_path / "small", progress_bar=False)
    with pytest.raises(ValueError, match="no model to start from at"):
        train("nonholo/DiskTrack-v0", "ppo", tmp_path / "z", pretrained=tmp_path / "nothing")
    with pytest.raises(ValueError, match="no model to resume at"):
        train("nonholo/DiskTrack-v0", "ppo", tmp_path / "z", resume=tmp_path / "nothing")
    with pytest.raises(ValueError, match="is a ppo run on nonholo/DiskTrack-v0, not sac on"):
        train("nonholo/DiskTrack-v0", "sac", tmp_path / "z", pretrained=tmp_path / "clone")


def test_dagger_rounds_label_the_students_states(tmp_path):
    from agents.imitation import imitate

    imitate("nonholo/CraneTransport-v0", "plan-lqr", tmp_path, episodes=1, epochs=2,
            dagger=1, net_arch=[32, 32], lr_schedule="cosine")
    record = json.loads((tmp_path / "run.json").read_text())
    # a teacher episode of 200 steps, then the (2-epoch, so short-lived) student's on seed 1
    assert 200 < record["timesteps"] <= 400 and record["dagger_rounds"][0]["seeds"] == [1, 1]
    assert record["training"] == "behaviour cloning of 'plan-lqr' with 1 DAgger rounds"
    policy = load_policy(str(tmp_path / "nonholo-CraneTransport-v0.zip"),
                         gym.make("nonholo/CraneTransport-v0", action_mode="delta"))
    assert policy.model.policy.net_arch == {"pi": [32, 32], "vf": [32, 32]}


def test_remeasured_card_keeps_its_notes(tmp_path, monkeypatch):
    import shutil

    import agents.policies
    import agents.zoo

    name = "crane-delta-bc-lqr"
    folder = agent_dir(name).relative_to(agents.policies.ZOO_DIR)
    shutil.copytree(agents.policies.ZOO_DIR / folder, tmp_path / folder)
    monkeypatch.setattr(agents.policies, "ZOO_DIR", tmp_path)
    notes = (tmp_path / folder / "card.md").read_text().split("## Notes")[1].strip()
    card = agents.zoo.write_card(name, episodes=1).read_text()
    assert "1 episodes, seeds 1000-1000" in card and card.rstrip().endswith(notes)
    assert "| plan-lqr | delta |" in card
    card = agents.zoo.write_card(name, episodes=1, notes="new notes").read_text()
    assert card.rstrip().endswith("## Notes\n\nnew notes") and notes not in card


def test_imitate_takes_the_recipes_overrides_through_the_command_line(tmp_path):
    """`nonholo imitate --hyperparams` overrides ppo.yml's entries as `nonholo train`'s does:
    here the clone's action noise, which a PPO run started from it keeps."""
    from stable_baselines3 import PPO

    from nonholo_envs.cli import main

    kwargs = ("policy_kwargs:dict(log_std_init=-3.0, ortho_init=False, activation_fn=nn.Tanh, "
              "net_arch=dict(pi=[64, 64], vf=[64, 64]))")
    assert main(["imitate", "nonholo/DiskTrack-v0", "--action-mode", "torque", "--episodes", "1",
                 "--epochs", "1", "--value-episodes", "0", "--env-kwargs", "episode_seconds:0.5",
                 "--hyperparams", kwargs, "--out", str(tmp_path)]) == 0
    log_std = PPO.load(str(tmp_path / TRACK), device="cpu").policy.log_std.detach().numpy()
    assert np.allclose(log_std, -3.0)  # the recipe's is -2
    record = json.loads((tmp_path / "run.json").read_text())
    assert record["hyperparams"]["policy_kwargs"].startswith("dict(log_std_init=-3.0")


def test_a_clones_record_holds_the_recipe_its_model_was_built_with(tmp_path):
    """The run record and rl-zoo3's config.yml list the whole recipe (as `nonholo train`'s
    do), with what changes the model after the merge: `--net-arch` and the one-env batch."""
    import yaml
    from stable_baselines3 import PPO

    from agents.layout import params_dir
    from agents.train import algo_kwargs, expression, load_hyperparams, safe_eval
    from nonholo_envs.cli import main

    assert main(["imitate", "nonholo/DiskTrack-v0", "--action-mode", "torque", "--episodes", "1",
                 "--epochs", "1", "--value-episodes", "0", "--env-kwargs", "episode_seconds:0.5",
                 "--net-arch", "16,8", "--hyperparams", "gamma:0.97", "--out",
                 str(tmp_path)]) == 0
    model = PPO.load(str(tmp_path / TRACK), device="cpu")
    config = yaml.safe_load((params_dir(tmp_path, "nonholo/DiskTrack-v0") / "config.yml")
                            .read_text())
    recipe = load_hyperparams("ppo", "nonholo/DiskTrack-v0")
    assert set(recipe) <= set(config) and config["n_envs"] == 1
    built = algo_kwargs(config)
    assert built["gamma"] == model.gamma == 0.97 and built["n_steps"] == model.n_steps
    assert built["batch_size"] == model.batch_size <= model.n_steps < recipe["batch_size"]
    arch = built["policy_kwargs"]["net_arch"]
    assert arch == {"pi": [16, 8], "vf": [16, 8]}
    assert [m.out_features for m in model.policy.mlp_extractor.policy_net
            if hasattr(m, "out_features")] == [16, 8]
    record = json.loads((tmp_path / "run.json").read_text())
    assert record["hyperparams"]["policy_kwargs"] == config["policy_kwargs"]
    value = {"net_arch": {"pi": [4], "vf": (2,)}, "activation_fn": safe_eval("nn.ReLU", "a"),
             "optimizer_kwargs": {"eps": 1e-5, "amsgrad": False}, "x": None}
    assert safe_eval(expression(value, "policy_kwargs"), "policy_kwargs") == value
    with pytest.raises(ValueError, match="cannot be written as an expression"):
        expression({"f": print}, "policy_kwargs")


def test_the_students_fast_action_is_what_sb3_predicts():
    """DAgger's student skips SB3's predict; its action must stay the one predict returns,
    clipping included (the head's bias pushes some means outside [-1, 1])."""
    import torch
    from stable_baselines3 import PPO

    from agents.imitation import deterministic_action

    env = gym.make("nonholo/DiskTrack-v0", action_mode="torque")
    model = PPO("MlpPolicy", env, seed=3, device="cpu")
    with torch.no_grad():
        model.policy.action_net.weight.mul_(20.0)
        model.policy.action_net.bias.copy_(torch.tensor([1.2, 0.0, -0.95]))
    obs = np.random.default_rng(0).normal(0.0, 2.0, (64, 25)).astype(np.float32)
    expected = np.array([model.predict(o, deterministic=True)[0] for o in obs])  # one by one,
    got = np.array([deterministic_action(model.policy, o) for o in obs])  # as DAgger asks
    assert got.dtype == expected.dtype == np.float32
    assert np.array_equal(got, expected)
    assert np.any(np.abs(expected) == 1.0) and np.any(np.abs(expected) < 1.0)


def test_imitate_command_line_rejects_bad_layer_sizes(capsys):
    from nonholo_envs.cli import main

    for bad in ("0,64", "25x", ""):
        with pytest.raises(SystemExit):
            main(["imitate", "nonholo/CraneTransport-v0", "--net-arch", bad])
        assert "expected layer sizes > 0 like 256,256" in capsys.readouterr().err


def test_a_card_says_from_which_step_a_run_was_timed():
    """A record of a resumed run that predates whole-run timing (no wall_time_this_run_s)
    timed only its last part: the card counts from the step it resumed at."""
    from agents.zoo import _timed_from

    assert _timed_from({"timesteps": 3000, "wall_time_s": 9.0}) == 0
    assert _timed_from({"timesteps": 3000, "wall_time_from_steps": 1000}) == 1000
    old = {"timesteps": 3000, "timesteps_this_run": 500, "resumed_from": "rl_model_2500.zip"}
    assert _timed_from(old) == 2500
    assert _timed_from({**old, "wall_time_this_run_s": 4.0, "wall_time_from_steps": 0}) == 0


def test_a_card_runs_every_policy_on_the_agents_training_reference(tmp_path, monkeypatch):
    """An agent trained on one reference is carded beside the analytic controllers on that
    reference, not on the env's default (which would compare different paths)."""
    import agents.zoo
    from agents.imitation import imitate

    run = tmp_path / "run"
    imitate("nonholo/DiskTrack-v2", "lean", run, action_mode="torque", episodes=1, epochs=2,
            env_kwargs={"episode_seconds": 1.0, "reference": "line"})
    seen = []
    real = agents.zoo.compare

    def recording(*args, **kwargs):
        seen.append(kwargs.get("env_kwargs"))
        return real(*args, **kwargs)

    monkeypatch.setattr(agents.zoo, "compare", recording)
    card = agents.zoo.ship(run, "line-agent", episodes=1, zoo_dir=tmp_path / "zoo").read_text()
    assert seen == [{"reference": "line"}]
    assert "Scenario `nominal`, reference `line` (the agent's, for every policy)" in card
    assert "| lean | torque |" in card
