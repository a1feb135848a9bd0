"""The core install (issue 19): the envs, plants, analytic controllers and the commands that
need nothing more work without the optional extras; the others say which extra to install,
in one line.  The wheel itself is installed in a fresh venv by CI (``.ci/wheel``)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
import tomllib
from without_extras import HIDDEN

from nonholo_envs._extras import EXTRAS, MissingExtraError, require

ROOT = Path(__file__).resolve().parents[1]
CORE = ROOT / "tests" / "without_extras.py"


def _core(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(CORE), *args], cwd=cwd, capture_output=True,
                          text=True, timeout=600, env={**_env(), "PYTHONPATH": str(ROOT)})


def _env() -> dict[str, str]:
    import os

    return {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}


def test_core_dependencies_are_what_the_envs_need():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    core = {d.split(">")[0].split("=")[0].split("<")[0] for d in project["dependencies"]}
    assert core == {"numpy", "scipy", "numba", "matplotlib", "gymnasium", "threadpoolctl"}
    extras = project["optional-dependencies"]
    assert {"torch>=2.2", "stable-baselines3>=2.3"} <= set(extras["train"])
    assert any(d.startswith("moviepy") for d in extras["video"])
    assert any(d.startswith("ray") for d in extras["benchmark"])
    for modules in EXTRAS.values():  # the hidden set covers every extra's modules
        assert set(modules) <= HIDDEN


def test_envs_and_controllers_run_on_the_core_alone(tmp_path):
    code = """
import sys
import gymnasium as gym
import numpy as np
import nonholo_envs
from baselines import crane, point_to_point, reproduce, tracking
from agents.policies import analytic_policy
for env_id in nonholo_envs.ENV_IDS:
    for mode in nonholo_envs.env_class(env_id).ACTION_MODES:
        env = gym.make(env_id, action_mode=mode)
        env.reset(seed=0)
        env.step(env.action_space.sample())
env = gym.make("nonholo/DiskTrack-v0")
policy = analytic_policy("lean", env)
obs, _ = env.reset(seed=0)
env.step(policy.predict(obs, deterministic=True)[0])
assert not {"torch", "stable_baselines3", "yaml"} & set(sys.modules), sorted(sys.modules)
print("core ok")
"""
    done = _core("-c", code, cwd=tmp_path)
    assert done.returncode == 0 and "core ok" in done.stdout, done.stderr[-3000:]


def test_commands_on_the_core_run_or_name_the_extra(tmp_path):
    done = _core("-m", "nonholo_envs.cli", "compare", "nonholo/CraneTransport-v0",
                 "--episodes", "1", "--out", str(tmp_path / "c"), cwd=tmp_path)
    assert done.returncode == 0, done.stderr[-3000:]
    assert "| plan-lqr | delta |" in done.stdout
    for argv, extra in ((["train", "nonholo/DiskTrack-v0"], "train"),
                        (["compare", "nonholo/DiskTrack-v0", "--policies",
                          "lean,zoo:disktrack-nu-ppo", "--episodes", "1"], "train"),
                        (["benchmark", "report", str(tmp_path)], "benchmark"),
                        (["bench", "plants"], "derive")):
        done = _core("-m", "nonholo_envs.cli", *argv, cwd=tmp_path)
        lines = done.stderr.strip().splitlines()
        assert done.returncode == 2 and len(lines) == 1, done.stderr[-3000:]
        assert f"needs the '{extra}' extra" in lines[0]
        assert f"pip install 'nonholo-envs[{extra}]'" in lines[0]


def test_require_names_the_missing_modules_and_torchs_cpu_build(monkeypatch):
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda name, *a: None if name == "torch" else real(name, *a))
    with pytest.raises(MissingExtraError, match=r"training needs the 'train' extra \(torch "
                                                r"not installed\).*whl/cpu") as err:
        require("train", "training")
    assert isinstance(err.value, ImportError) and isinstance(err.value, ValueError)
    assert err.value.name == "torch"
    require("benchmark", "the benchmark")  # installed here: no error
