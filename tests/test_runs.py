"""Training and evaluation never lose a run or report a wrong number silently: signals,
crashes, resumes, statistics beside every model, the command line's user errors, files."""

from __future__ import annotations

import json
import math
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import nonholo_envs  # noqa: F401
from agents import layout
from agents.layout import latest_model
from agents.policies import LearnedPolicy, load_policy
from agents.train import algo_kwargs, linear_schedule, safe_eval, train

ROOT = Path(__file__).resolve().parents[1]
TRACK = "nonholo-DiskTrack-v0"  # rl-zoo3's name of nonholo/DiskTrack-v0
SMALL = {"n_envs": 2, "n_steps": 64, "batch_size": 64, "n_epochs": 1}
ROLLOUT = SMALL["n_envs"] * SMALL["n_steps"]
SHORT = {"episode_seconds": 1.0}


def _nonholo(*args: str, **kwargs) -> subprocess.Popen:
    code = "import sys; from nonholo_envs.cli import main; sys.exit(main(sys.argv[1:]))"
    return subprocess.Popen([sys.executable, "-c", code, *args], cwd=ROOT, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, **kwargs)


def _hp_args() -> list[str]:
    return ["--hyperparams", ",".join(f"{k}:{v}" for k, v in SMALL.items()), "--env-kwargs",
            ",".join(f"{k}:{v}" for k, v in SHORT.items())]


def test_sigterm_saves_the_run_and_resume_ends_where_an_uninterrupted_run_ends(tmp_path):
    out = tmp_path / "run"
    total = 6000  # not a multiple of the rollout: an uninterrupted run ends at 6016
    proc = _nonholo("train", "nonholo/DiskTrack-v0", "--out", str(out), "--timesteps",
                    str(total), "--checkpoint-freq", "512", "--eval-freq", "512",
                    "--eval-episodes", "1", "--no-progress", *_hp_args())
    deadline = time.time() + 300
    while not (list(out.glob("rl_model_*_steps.zip")) and (out / "evaluations.npz").exists()):
        assert proc.poll() is None, proc.communicate()
        assert time.time() < deadline
        time.sleep(0.2)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 128 + signal.SIGTERM, err
    record = json.loads((out / "run.json").read_text())
    assert record["status"] == "interrupted" and record["signal"] == "SIGTERM"
    stopped, stopped_wall = record["timesteps"], record["wall_time_s"]
    assert 0 < stopped < total and stopped % ROLLOUT == 0  # the steps the policy learned from
    for name in (f"{TRACK}.zip", f"{TRACK}/vecnormalize.pkl", f"{TRACK}/config.yml"):
        assert (out / name).exists(), name
    before = {p.name for p in out.glob("rl_model_*")}
    evals_before = list(np.load(out / "evaluations.npz")["timesteps"])
    policy = LearnedPolicy(out / f"{TRACK}.zip")  # loadable on its own, with its statistics
    assert policy._norm is not None
    # a new run into the same directory is refused; --resume continues it
    again = _nonholo("train", "nonholo/DiskTrack-v0", "--out", str(out), "--no-progress")
    _, err = again.communicate(timeout=120)
    assert again.returncode == 2 and "already holds a training run" in err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    resumed = _nonholo("train", "nonholo/DiskTrack-v0", "--resume", str(out), "--no-progress")
    _, err = resumed.communicate(timeout=300)
    assert resumed.returncode == 0, err
    record = json.loads((out / "run.json").read_text())
    assert record["status"] == "finished"
    assert record["timesteps"] == math.ceil(total / ROLLOUT) * ROLLOUT
    assert record["timesteps_this_run"] == record["timesteps"] - stopped
    assert record["wall_time_s"] == pytest.approx(  # both parts of the run
        stopped_wall + record["wall_time_this_run_s"], abs=0.11)
    assert before <= {p.name for p in out.glob("rl_model_*")}  # none lost
    evals = list(np.load(out / "evaluations.npz")["timesteps"])
    assert evals[:len(evals_before)] == evals_before and len(evals) > len(evals_before)


def test_a_crash_inside_a_callback_leaves_a_loadable_model(tmp_path, monkeypatch):
    from stable_baselines3.common.callbacks import EvalCallback

    def crash(self):
        if self.num_timesteps >= 2 * ROLLOUT:
            raise RuntimeError("injected fault")
        return True

    monkeypatch.setattr(EvalCallback, "_on_step", crash)
    with pytest.raises(RuntimeError, match="injected fault"):
        train("nonholo/DiskTrack-v0", "ppo", tmp_path, timesteps=10 * ROLLOUT,
              hyperparams=SMALL, env_kwargs=SHORT, progress_bar=False)
    record = json.loads((tmp_path / "run.json").read_text())
    assert record["status"] == "failed" and "injected fault" in record["error"]
    assert record["timesteps"] == ROLLOUT  # the last rollout the policy was trained on
    policy = load_policy(str(tmp_path / f"{TRACK}.zip"), gym.make("nonholo/DiskTrack-v0"))
    assert policy.predict(np.zeros(25, np.float32))[0].shape == (3,)
    assert latest_model(tmp_path) == tmp_path / f"{TRACK}.zip"


def test_every_model_file_loads_on_its_own(tmp_path):
    train("nonholo/DiskTrack-v0", "ppo", tmp_path, timesteps=4 * ROLLOUT, action_mode="torque",
          hyperparams=SMALL, env_kwargs=SHORT, eval_freq=ROLLOUT, eval_episodes=1,
          checkpoint_freq=2 * ROLLOUT, progress_bar=False)
    models = [tmp_path / f"{TRACK}.zip", tmp_path / "best_model.zip",
              *sorted(tmp_path.glob("rl_model_*_steps.zip"))]
    assert len(models) == 4
    for path in models:
        policy = LearnedPolicy(path)
        assert policy._norm is not None and policy.env_kwargs["action_mode"] == "torque"
        with pytest.raises(ValueError, match="trained in action mode 'torque'"):
            load_policy(str(path), gym.make("nonholo/DiskTrack-v0"))
    # a normalised run whose statistics are missing is refused, naming the file
    (tmp_path / "best_model_vecnormalize.pkl").unlink()
    with pytest.raises(ValueError, match="trained on normalised observations but its "
                                         "statistics .*best_model_vecnormalize.pkl are missing"):
        LearnedPolicy(tmp_path / "best_model.zip")
    from agents.compare import compare

    with pytest.raises(ValueError, match="vecnormalize.pkl are missing"):
        compare("nonholo/DiskTrack-v0", [str(tmp_path / "best_model.zip")],
                episodes=1)


def test_a_guided_model_is_evaluated_in_its_guided_observation(tmp_path):
    """compare and the cards give a model trained with DiskPointToPoint's ``guide`` the
    guided env (32 observation entries, not 20) without being told."""
    from agents.compare import compare

    train("nonholo/DiskPointToPoint-v1", "ppo", tmp_path, timesteps=ROLLOUT,
          action_mode="torque", hyperparams=SMALL, env_kwargs={"guide": "gramian"},
          progress_bar=False)
    model = str(tmp_path / "nonholo-DiskPointToPoint-v1.zip")
    rows, _ = compare("nonholo/DiskPointToPoint-v1", ["lean", model], episodes=1, out=tmp_path)
    assert [r["policy"] for r in rows] == ["lean", model]
    used = json.loads((tmp_path / "report.json").read_text())["policy_env_kwargs"]
    assert used[model]["guide"] == "gramian" and "guide" not in used["lean"]


def _enjoy(folder: Path, exp_id: int, *extra: str, steps: int = 60) -> str:
    """``python -m rl_zoo3.enjoy`` on a run folder; its output."""
    done = subprocess.run([sys.executable, "-m", "rl_zoo3.enjoy", "--algo", "ppo", "--env",
                           "nonholo/DiskTrack-v0",
                           "--gym-packages", "nonholo_envs", "-f", str(folder), "--exp-id",
                           str(exp_id), "--no-render", "-n", str(steps), *extra], cwd=ROOT,
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    return done.stdout


def test_rl_zoo3_enjoy_reads_runs_and_shipped_agents(tmp_path):
    first = train("nonholo/DiskTrack-v0", "ppo", folder=tmp_path, timesteps=2 * ROLLOUT,
                  action_mode="torque", hyperparams=SMALL, env_kwargs=SHORT, eval_freq=ROLLOUT,
                  eval_episodes=1, checkpoint_freq=ROLLOUT, progress_bar=False)
    assert first == tmp_path / "ppo" / f"{TRACK}_1"  # rl-zoo3's next experiment folder
    assert layout.next_run_dir(tmp_path, "ppo", "nonholo/DiskTrack-v0").name == f"{TRACK}_2"
    for extra, model in (((), f"{TRACK}.zip"), (("--load-best",), "best_model.zip"),
                         (("--load-checkpoint", str(ROLLOUT)), f"rl_model_{ROLLOUT}_steps.zip")):
        out = _enjoy(tmp_path, 1, *extra)
        assert f"Loading {first / model}" in out and "Loading running average" in out
    config = (first / TRACK / "config.yml").read_text()
    assert "action_mode: torque" in config  # the env the model was trained on, torque mode
    from agents.policies import ZOO_DIR, agent_dir

    residual = agent_dir("disktrack-torque-residual-rand")  # its wrapper comes from config.yml
    out = _enjoy(ZOO_DIR, int(residual.name.rsplit("_", 1)[1]), steps=1000)  # one episode
    assert f"Loading {residual / (TRACK + '.zip')}" in out and "Success rate: 100.00%" in out


def test_ship_writes_rl_zoo3_folders_with_manifests(tmp_path, monkeypatch):
    import agents.policies
    import agents.zoo

    run = train("nonholo/DiskTrack-v0", "ppo", tmp_path / "run", timesteps=ROLLOUT,
                action_mode="torque", hyperparams=SMALL, env_kwargs=SHORT, progress_bar=False)
    zoo, package = tmp_path / "zoo", tmp_path / "package"
    monkeypatch.setenv("NONHOLO_ZOO_DIR", str(zoo))  # the user's zoo: ship's default
    folder = agents.policies.agent_dir("crane-delta-ppo").relative_to(agents.policies.ZOO_DIR)
    shutil.copytree(agents.policies.ZOO_DIR / folder, package / folder)
    monkeypatch.setattr(agents.policies, "ZOO_DIR", package)
    agents.zoo.ship(run, "mine", episodes=1)
    agents.zoo.ship(run, "other", episodes=1)
    agents.zoo.ship(run, "mine", episodes=1)  # shipped again: replaced in its folder
    assert agents.policies.shipped_agents() == {
        "mine": zoo / "ppo" / f"{TRACK}_1", "other": zoo / "ppo" / f"{TRACK}_2",
        "crane-delta-ppo": package / folder}
    assert not any(package.glob(f"*/{TRACK}_*"))  # the package's zoo is left alone
    with pytest.raises(ValueError, match="'crane-delta-ppo' is taken by .*choose another"):
        agents.zoo.ship(run, "crane-delta-ppo", episodes=1)
    other = tmp_path / "other-zoo"  # an explicit zoo, searched before the package's
    agents.zoo.ship(run, "third", episodes=1, zoo_dir=other)
    assert agents.policies.zoo_path("third", other) == other / "ppo" / f"{TRACK}_1" / (
        f"{TRACK}.zip")
    with pytest.raises(ValueError, match="no shipped agent 'third'"):
        agents.policies.zoo_path("third")
    where = zoo / "ppo" / f"{TRACK}_1"
    assert agents.policies.zoo_path("mine") == where / f"{TRACK}.zip"
    listed = [line.split("  ")[1] for line in (where / "SHA256SUMS").read_text().splitlines()]
    assert listed == [f"{TRACK}.zip", f"{TRACK}/vecnormalize.pkl", f"{TRACK}/config.yml",
                      f"{TRACK}/args.yml", "run.json"]
    assert "| zoo:mine | torque |" in (where / "card.md").read_text()
    record = json.loads((run / "run.json").read_text())
    (run / "run.json").write_text(json.dumps({**record, "status": "interrupted"}))
    with pytest.raises(ValueError, match="is unfinished \\(status interrupted\\): finish it"):
        agents.zoo.ship(run, "mine", episodes=1)
    (run / "run.json").write_text(json.dumps(record))
    layout.stats_path(run / f"{TRACK}.zip").unlink()
    with pytest.raises(ValueError, match="normalised its observations but has no .*"
                                         "vecnormalize.pkl"):
        agents.zoo.ship(run, "mine", episodes=1)


def test_card_refuses_an_agent_installed_read_only(tmp_path, monkeypatch):
    import agents.policies
    import agents.zoo

    name = "crane-delta-ppo"
    folder = agents.policies.agent_dir(name).relative_to(agents.policies.ZOO_DIR)
    installed = tmp_path / "lib" / "site-packages" / "agents" / "zoo"
    shutil.copytree(agents.policies.ZOO_DIR / folder, installed / folder)
    monkeypatch.setattr(agents.policies, "ZOO_DIR", installed)
    card = (installed / folder / "card.md").read_text()
    with pytest.raises(ValueError, match="is read-only .*nonholo compare ENV --policies "
                                         "zoo:crane-delta-ppo"):
        agents.zoo.write_card(name, episodes=1)
    assert (installed / folder / "card.md").read_text() == card


def test_linear_schedules_never_go_below_zero():
    lr = algo_kwargs({"learning_rate": "lin_1e-3", "clip_range": "lin_0.2"})
    assert lr["learning_rate"](1.0) == 1e-3 and lr["learning_rate"](0.5) == 5e-4
    assert lr["learning_rate"](-0.1) == 0.0 and lr["clip_range"](-2.0) == 0.0
    assert linear_schedule(3.0)(0.25) == 0.75
    with pytest.raises(ValueError, match="expected lin_<number>"):
        algo_kwargs({"learning_rate": "lin_fast"})


def test_hyperparameter_expressions_cannot_run_code():
    from torch import nn

    assert safe_eval("dict(net_arch=[64, 64], activation_fn=nn.Tanh, log_std_init=-2)",
                     "policy_kwargs") == {"net_arch": [64, 64], "activation_fn": nn.Tanh,
                                          "log_std_init": -2}
    assert safe_eval("dict(norm_obs=True, norm_reward=False)", "normalize") == {
        "norm_obs": True, "norm_reward": False}
    for bad in ("__import__('os').system('true')", "open('/etc/passwd')",
                "().__class__.__bases__[0].__subclasses__()", "nn.__dict__",
                "dict(a=eval('1'))", "[x for x in (1,)]"):
        with pytest.raises(ValueError, match="only literals, calls and the names"):
            safe_eval(bad, "policy_kwargs")


USER_ERRORS = [
    ["compare", "nonholo/DiskTrak-v0"],
    ["compare", "nonholo/DiskTrack-v0", "--policies", "lean,zoo:disktrack-nu-ppx"],
    ["compare", "nonholo/DiskTrack-v0", "--policies", "lean,plan-lqr"],
    ["compare", "nonholo/DiskTrack-v0", "--policies", "lean,nothere.zip"],
    ["compare", "nonholo/DiskTrack-v0", "--episodes", "0"],
    ["compare", "nonholo/DiskTrack-v0", "--scenario", "stormy"],
    ["compare", "nonholo/DiskTrack-v0", "--env-kwargs", "dt:-1", "--policies", "lean"],
    ["compare", "nonholo/DiskTrack-v0", "--env-kwargs", "colour:red", "--policies", "lean"],
    ["compare", "nonholo/DiskTrack-v0", "--env-kwargs", "dt", "--policies", "lean"],
    ["compare", "nonholo/DiskTrack-v0", "--policies", "zoo:../../etc"],
    ["train", "nonholo/DiskTrack-v0", "--timesteps", "0"],
    ["train", "nonholo/DiskTrack-v0", "--n-envs", "0"],
    ["train", "nonholo/DiskTrack-v0", "--timesteps", "-5"],
    ["train", "nonholo/DiskTrack-v0", "--algo", "dqn"],
    ["train", "nonholo/DiskTrack-v0", "--resume", "/nonexistent/run"],
    ["train", "nonholo/DiskTrack-v0", "--action-mode", "v", "--timesteps", "10"],
    ["train", "nonholo/DiskTrack-v0", "--hyperparams", "policy_kwargs:__import__('os')",
     "--timesteps", "10"],
    ["train", "nonholo/DiskTrack-v0", "--conf-file", "/nonexistent.yml"],
    ["train", "nonholo/DiskTrack-v0", "--hyperparams", "n_steps:128", "batch_size:64"],
    ["train", "nonholo/DiskTrack-v0", "-conf", "agents/hyperparams/ppo.yml"],
    ["card", "crane-delta-ppo", "--scenarios", "nominal,stormy"],
    ["demo", "--seconds", "0"],
    ["demo", "--seconds", "nan"],
    ["reproduce", "ch3", "--angle-step", "0"],
    ["reproduce", "ch9"],
    ["imitate", "nonholo/DiskTrack-v0", "--episodes", "0"],
    ["imitate", "nonholo/DiskTrack-v0", "--teacher", "plan-lqr", "--episodes", "1"],
    ["ship", "/nonexistent/run", "x"],
    ["ship", str(ROOT / "agents" / "zoo" / "crane-delta-ppo"), "../../x"],
    ["ship", str(ROOT / "agents" / "zoo" / "crane-delta-ppo"), "/abs/path"],
    ["card", "nope"],
    ["card", "../zoo/crane-delta-ppo"],
    ["bench", "gpu"],
    ["frobnicate"],
]


@pytest.mark.parametrize("argv", USER_ERRORS, ids=[" ".join(a)[:60] for a in USER_ERRORS])
def test_user_errors_print_one_line_and_exit_2(argv, tmp_path):
    if argv[0] == "train":
        argv = [*argv, "--out", str(tmp_path / "run"), "--no-progress"]
    proc = _nonholo(*argv)
    out, err = proc.communicate(timeout=300)
    assert proc.returncode == 2, (out, err)
    assert "Traceback" not in err and "error" in err, err
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1 or lines[0].startswith("usage:"), err  # argparse adds its usage


def test_a_typo_in_the_last_policy_is_caught_before_any_policy_runs(monkeypatch):
    import agents.compare
    from agents.compare import compare

    ran = []
    monkeypatch.setattr(agents.compare, "evaluate", lambda *a, **k: ran.append(a) or [])
    with pytest.raises(ValueError, match="no shipped agent 'disktrack-nu-ppx'"):
        compare("nonholo/DiskTrack-v0", ["thesis", "lean", "zoo:disktrack-nu-ppx"])
    assert ran == []


def test_zoo_names_are_confined_and_checksums_verified(tmp_path, monkeypatch):
    import agents.policies
    import agents.zoo

    for bad in ("../../x", "/abs/path", "a/b", "..", ".hidden", ""):
        with pytest.raises(ValueError, match="must be letters, digits"):
            agents.policies.zoo_path(bad)
        with pytest.raises(ValueError, match="must be letters, digits"):
            agents.zoo.ship(agents.policies.agent_dir("crane-delta-ppo"), bad)
    name = "crane-delta-ppo"
    folder = agents.policies.agent_dir(name).relative_to(agents.policies.ZOO_DIR)
    shutil.copytree(agents.policies.ZOO_DIR / folder, tmp_path / folder)
    monkeypatch.setattr(agents.policies, "ZOO_DIR", tmp_path)
    agents.policies.zoo_path(name)  # the shipped manifest holds
    for changed in ("nonholo-CraneTransport-v0/vecnormalize.pkl",
                    "nonholo-CraneTransport-v0/config.yml"):  # rl-zoo3 loads it unsafely
        data = (tmp_path / folder / changed).read_bytes()
        (tmp_path / folder / changed).write_bytes(data + b"\n")
        with pytest.raises(ValueError, match=f"{changed} does not match its SHA256SUMS"):
            agents.policies.zoo_path(name)
        (tmp_path / folder / changed).write_bytes(data)
    manifest = tmp_path / folder / "SHA256SUMS"
    lines = manifest.read_text()
    manifest.write_text(lines + f"{'0' * 64}  ../../outside.txt\n")
    with pytest.raises(ValueError, match="outside its folder"):
        agents.policies.zoo_path(name)
    manifest.write_text("".join(lines.splitlines(True)[1:]))  # the model left out
    with pytest.raises(ValueError, match="is not in its SHA256SUMS manifest"):
        agents.policies.zoo_path(name)
    manifest.unlink()
    with pytest.raises(ValueError, match="has no SHA256SUMS manifest"):
        agents.policies.zoo_path(name)


def test_every_shipped_agent_has_a_valid_manifest():
    from agents.policies import ZOO_DIR, verify_manifest

    agents_dirs = [p.parent for p in ZOO_DIR.glob("*/*/run.json")]
    assert len(agents_dirs) >= 7
    for path in agents_dirs:
        verify_manifest(path)


def test_reports_do_not_follow_symlinks(tmp_path):
    from agents.compare import compare

    target = tmp_path / "precious.txt"
    target.write_text("keep me")
    out = tmp_path / "out"
    out.mkdir()
    (out / "report.md").symlink_to(target)
    (out / "paths.png").symlink_to(target)
    compare("nonholo/DiskTrack-v0", ["lean"], episodes=1, out=out,
            env_kwargs={"episode_seconds": 0.2})
    assert target.read_text() == "keep me"
    assert not (out / "report.md").is_symlink() and "lean" in (out / "report.md").read_text()


def test_numba_cache_goes_to_a_user_directory_when_the_package_is_read_only(tmp_path,
                                                                           monkeypatch):
    from nonholo_envs import numba_cache_dir

    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    assert numba_cache_dir(tmp_path) is None  # writable: numba's default, beside the sources
    monkeypatch.setattr(os, "access", lambda path, mode: False)
    from numba.core import config

    old = config.CACHE_DIR
    try:
        path = numba_cache_dir(Path("/usr/lib/python3/site-packages/nonholo_envs"))
        assert path == str(tmp_path / "nonholo_envs" / "numba") == os.environ["NUMBA_CACHE_DIR"]
        assert config.CACHE_DIR == path
        monkeypatch.setenv("NUMBA_CACHE_DIR", "/elsewhere")
        assert numba_cache_dir() == "/elsewhere"  # the user's choice wins
    finally:
        config.CACHE_DIR = old


def test_training_logs_the_envs_scalars_to_tensorboard(tmp_path):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    run = train("nonholo/DiskTrack-v0", "ppo", tmp_path / "run", timesteps=2 * ROLLOUT,
                action_mode="torque", hyperparams=SMALL, env_kwargs=SHORT, progress_bar=False,
                eval_freq=10**6)
    events = EventAccumulator(str(next((run / "tb").iterdir())))
    events.Reload()
    tags = set(events.Tags()["scalars"])
    for tag in ("env/success_rate", "env/termination/time_limit", "env/episode_reward_track",
                "env/episode_cost", "env/final_tracking_error", "env/episode_peak_rotor_speed",
                "env/substeps"):
        assert tag in tags, sorted(tags)
    share = [e.value for e in events.Scalars("env/termination/time_limit")]
    assert all(0.0 <= v <= 1.0 for v in share)
    peak = [e.value for e in events.Scalars("env/episode_peak_rotor_speed")]
    assert all(0.0 <= v <= 400.0 * 1.01 for v in peak)  # within the rotor-speed bound
