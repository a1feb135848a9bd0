"""Every policy behind one SB3-style ``predict``: analytic controllers and learned agents.

Policy specs (``nonholo compare --policies``):

``thesis``       the dissertation's controller of the env's task (chapter 3 TrackingController,
                 chapter 4 PointToPointController, chapter 6 FeasibleCranePolicy)
``lean``         LeanAwareTrackingController (DiskTrack-v0), LeanAwarePointToPointController
                 (DiskPointToPoint-v0)
``lean-replan``  LeanAwarePointToPointController planning again at every step until 4 s
                 before t_f (``replan_until=4.0``; DiskPointToPoint only): a teacher whose
                 actions follow from the observation, for behaviour cloning
``plan-lqr``     chapter 6's feasible plan (solved with margins: terminal tolerances x 0.1,
                 swing bounds x 0.95) tracked by a time-varying LQR: FeasibleCranePolicy with
                 ``feedback`` (CraneTransport-v0)
``zoo:NAME``     the shipped agent NAME (``agents/zoo/ALGO/ENV_NAME_ID``, rl-zoo3's layout:
                 :mod:`agents.layout`), its files checked against its ``SHA256SUMS``
``PATH.zip``     an SB3 model file of a run folder (statistics and ``run.json`` beside it:
                 :func:`agents.layout.stats_path`)
"""

from __future__ import annotations

import hashlib
import json
import os
import pickle
import re
import warnings
from pathlib import Path
from typing import Any

import numpy as np

import nonholo_envs
from agents import layout
from agents.layout import read_run, stats_path
from nonholo_envs._extras import require

#: the agents shipped with the package (read-only once installed)
ZOO_DIR = Path(__file__).resolve().parent / "zoo"
#: the environment variable naming the user's zoo (default :func:`user_zoo_dir`)
ZOO_ENV = "NONHOLO_ZOO_DIR"
#: the analytic policies of each task (:func:`nonholo_envs.task_name`, every version) and
#: the action mode each runs in by default
NATURAL_MODE = {"DiskTrack": {"thesis": "nu", "lean": "torque"},
                "DiskPointToPoint": {"thesis": "nu", "lean": "torque", "lean-replan": "torque"},
                "CraneTransport": {"thesis": "delta", "plan-lqr": "delta"}}
ANALYTIC_POLICIES = ("thesis", "lean", "lean-replan", "plan-lqr")
#: ``lean-replan``'s ``replan_until`` (s): planned again over the last seconds, the path asks
#: for more jerk than the lean tracks (LeanAwarePointToPointController)
REPLAN_UNTIL = 4.0


def natural_modes(env_id: str) -> dict[str, str]:
    """The analytic policies of ``env_id``'s task with their default action modes
    (:data:`NATURAL_MODE`; empty for an id that is not registered here)."""
    if env_id not in nonholo_envs.ENV_IDS:
        return {}
    return NATURAL_MODE.get(nonholo_envs.task_name(env_id), {})


def action_modes_of(name: str, env_id: str) -> tuple[str, ...]:
    """The action modes of ``env_id`` the analytic policy ``name`` acts in (every mode of
    the env, except ``plan-lqr``: the modes of its LQR, :data:`baselines.crane.FEEDBACK_MODES`)."""
    modes = nonholo_envs.env_class(env_id).ACTION_MODES
    if name == "plan-lqr":
        from baselines.crane import FEEDBACK_MODES

        return tuple(m for m in modes if m in FEEDBACK_MODES)
    return tuple(modes)


def env_id_of(env) -> str:
    """The registered id behind ``env`` (a gym env through wrappers, or an SB3 VecEnv)."""
    spec = env.get_attr("spec")[0] if hasattr(env, "get_attr") else env.unwrapped.spec
    if spec is None:
        raise ValueError("the env was not made with gym.make: its id is unknown")
    return spec.id


def analytic_policy(name: str, env):
    """The analytic controller ``name`` (one of :data:`ANALYTIC_POLICIES`) for ``env``'s
    task."""
    env_id = env_id_of(env)
    task = nonholo_envs.task_name(env_id)
    if name == "plan-lqr":
        if task != "CraneTransport":
            raise ValueError(f"'plan-lqr' is for the CraneTransport task, not {env_id}")
        from baselines.crane import FeasibleCranePolicy, PlanTrackingWeights

        return FeasibleCranePolicy.for_env(env, feedback=PlanTrackingWeights(),
                                           terminal_margin=0.1, path_margin=0.95)
    if name == "lean-replan":
        if task != "DiskPointToPoint":
            raise ValueError(f"'lean-replan' is for the DiskPointToPoint task, not {env_id}")
        from baselines.lean_tracking import LeanAwarePointToPointController

        return LeanAwarePointToPointController.for_env(env, replan_until=REPLAN_UNTIL)
    if name == "lean":
        from baselines import lean_tracking

        if task == "DiskTrack":
            return lean_tracking.LeanAwareTrackingController.for_env(env)
        if task == "DiskPointToPoint":
            return lean_tracking.LeanAwarePointToPointController.for_env(env)
        raise ValueError(f"'lean' is for the disk tasks, not {env_id}")
    if name != "thesis":
        raise ValueError(f"unknown analytic policy {name!r}; allowed: "
                         f"{', '.join(map(repr, ANALYTIC_POLICIES))}")
    if task == "DiskTrack":
        from baselines.tracking import TrackingController

        return TrackingController.for_env(env)
    if task == "DiskPointToPoint":
        from baselines.point_to_point import PointToPointController

        return PointToPointController.for_env(env)
    if task == "CraneTransport":
        from baselines.crane import FeasibleCranePolicy

        return FeasibleCranePolicy.for_env(env)
    raise ValueError(f"no analytic policy for {env_id}")


class LearnedPolicy:
    """An SB3 model (PPO or SAC) with its VecNormalize observation statistics.

    Parameters
    ----------
    path : str or Path
        The model ``.zip``; the VecNormalize statistics saved with it (:func:`stats_path`, if
        present) normalise the observations as in training, and ``run.json`` (if present)
        names the algorithm and the env kwargs it was trained with.
    """

    def __init__(self, path: str | Path) -> None:
        require("train", f"the learned policy {path}")
        from stable_baselines3 import PPO, SAC

        self.path = Path(path)
        if not self.path.exists():
            raise ValueError(f"no model file at {self.path}")
        self.run = read_run(self.path)
        if not self.run:
            on = ("the statistics beside it" if stats_path(self.path).exists()
                  else "raw observations")
            warnings.warn(f"{self.path} has no run.json beside it: its action mode, action "
                          f"scale and normalisation are unknown; evaluated in the env's "
                          f"mode, on {on}", stacklevel=2)
        algo = self.run.get("algo")
        classes = {"ppo": PPO, "sac": SAC}
        order = [classes[algo]] if algo in classes else [PPO, SAC]
        err = None
        for cls in order:
            try:
                self.model = cls.load(str(self.path), device="cpu")
                break
            except Exception as e:  # noqa: BLE001 - try the next algorithm
                err = e
        else:
            raise ValueError(f"{self.path} is not a PPO or SAC model: {err}")
        stats = checked_stats_path(self.path, self.run)
        self._norm = None
        if stats is not None:
            with open(stats, "rb") as f:
                vn = pickle.load(f)
            self._norm = (vn.obs_rms.mean, np.sqrt(vn.obs_rms.var + vn.epsilon), vn.clip_obs)

    @property
    def env_kwargs(self) -> dict:
        """The env kwargs recorded at training (``run.json``), e.g. the action mode."""
        return dict(self.run.get("env_kwargs") or {})

    def check_env(self, env) -> None:
        """ValueError unless ``env``'s observation and action spaces, action mode, action
        scale and observation frame are the model's (``run.json``; no ``action_scale`` there
        means the mode's default, no ``observation_frame`` the ground frame)."""
        get = env.get_attr if hasattr(env, "get_attr") else None
        obs_space = get("observation_space")[0] if get else env.observation_space
        act_space = get("action_space")[0] if get else env.action_space
        mine = (self.model.observation_space, self.model.action_space)
        if obs_space.shape != mine[0].shape or act_space.shape != mine[1].shape:
            raise ValueError(f"{self.path} was trained on observations {mine[0].shape} and "
                             f"actions {mine[1].shape}; this env has {obs_space.shape} and "
                             f"{act_space.shape}")
        mode = self.env_kwargs.get("action_mode")
        env_mode = get("action_mode")[0] if get else env.unwrapped.action_mode
        if mode is not None and env_mode != mode:
            raise ValueError(f"{self.path} was trained in action mode {mode!r}; this env "
                             f"uses {env_mode!r}")
        env_scale = np.asarray(get("action_scale")[0] if get else env.unwrapped.action_scale)
        trained = self.env_kwargs.get("action_scale")
        if trained is None:
            table = (get("DEFAULT_ACTION_SCALE")[0] if get
                     else env.unwrapped.DEFAULT_ACTION_SCALE)
            trained = table[env_mode]
        trained = np.asarray(trained, dtype=np.float64)
        if trained.shape != env_scale.shape or not np.allclose(trained, env_scale,
                                                               rtol=1e-12, atol=0.0):
            raise ValueError(f"{self.path} was trained with action_scale "
                             f"{tuple(trained.tolist())} (the physical value of action +1); "
                             f"this env uses {tuple(env_scale.tolist())}: make it with "
                             f"action_scale={tuple(trained.tolist())}")
        frame = self.env_kwargs.get("observation_frame", "world")
        try:
            env_frame = get("observation_frame")[0] if get else env.unwrapped.observation_frame
        except AttributeError:  # the crane: no frame to choose
            env_frame = "world"
        if env_frame != frame:
            raise ValueError(f"{self.path} was trained with observation_frame {frame!r}; this "
                             f"env uses {env_frame!r}: make it with "
                             f"observation_frame={frame!r}")

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        """SB3-style, on raw (un-normalised) observations."""
        obs = np.asarray(observation, dtype=np.float32)
        if self._norm is not None:
            mean, std, clip = self._norm
            obs = np.clip((obs - mean) / std, -clip, clip).astype(np.float32)
        return self.model.predict(obs, state, episode_start, deterministic)


class ResidualPolicy:
    """A residual agent (trained with :class:`agents.residual.ResidualAction`) on top of its
    analytic controller: action = clip(controller + scale * agent, -1, 1)."""

    def __init__(self, learned: LearnedPolicy, base, scale: float) -> None:
        self.learned, self.base, self.scale = learned, base, float(scale)

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        base_state, own_state = state if state is not None else (None, None)
        base, base_state = self.base.predict(observation, base_state, episode_start)
        res, own_state = self.learned.predict(observation, own_state, episode_start,
                                              deterministic)
        action = np.clip(base + self.scale * res, -1.0, 1.0).astype(np.float32)
        return action, (base_state, own_state)


def checked_stats_path(model: str | Path, run: dict[str, Any] | None = None) -> Path | None:
    """The VecNormalize statistics of a model file (:func:`agents.layout.stats_path`);
    ValueError naming the missing file when its run normalised observations (``run.json``
    beside it) and the statistics are not there.  None for a run without normalisation."""
    run = read_run(model) if run is None else run
    stats = stats_path(Path(model))
    if run.get("normalize") and not stats.exists():
        raise ValueError(f"{model} was trained on normalised observations but its statistics "
                         f"{stats} are missing: without them it would act on raw "
                         f"observations")
    return stats if stats.exists() else None


#: a shipped agent's name: letters, digits, ".", "_" and "-", not starting with "."
_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]*")


def check_agent_name(name: str) -> str:
    """``name`` if it can name a shipped agent; else ValueError (no path separators, no
    "..", no absolute paths: a name never reaches outside the zoo)."""
    if not isinstance(name, str) or not _NAME.fullmatch(name) or ".." in name:
        raise ValueError(f"agent name {name!r} must be letters, digits, '.', '_' and '-' "
                         f"(a name, not a path)")
    return name


def user_zoo_dir() -> Path:
    """The user's zoo, where ``nonholo ship`` writes by default: ``$NONHOLO_ZOO_DIR``, else
    ``zoo`` in the user's data directory (``~/.local/share/nonholo-envs/zoo`` on Linux)."""
    if os.environ.get(ZOO_ENV):
        return Path(os.environ[ZOO_ENV]).expanduser()
    try:
        from platformdirs import user_data_path
    except ImportError:  # the core install: the XDG default
        base = Path(os.environ.get("XDG_DATA_HOME") or Path.home() / ".local" / "share")
        return base / "nonholo-envs" / "zoo"
    return user_data_path("nonholo-envs") / "zoo"


def zoo_dirs(zoo_dir: str | Path | None = None) -> list[Path]:
    """The zoos searched for ``zoo:NAME``, in order: ``zoo_dir`` (default
    :func:`user_zoo_dir`), then the package's :data:`ZOO_DIR`."""
    first = Path(zoo_dir) if zoo_dir is not None else user_zoo_dir()
    return [first] + ([ZOO_DIR] if first.resolve() != ZOO_DIR.resolve() else [])


def shipped_agents(zoo_dir: str | Path | None = None) -> dict[str, Path]:
    """The shipped agents: name -> folder (``ZOO/ALGO/ENV_NAME_ID``, rl-zoo3's layout, the
    name in its ``run.json``), over :func:`zoo_dirs` (a name in the first zoo hides the same
    name further on; ``nonholo ship`` never makes such a pair)."""
    found: dict[str, Path] = {}
    for zoo in reversed(zoo_dirs(zoo_dir)):
        for record in sorted(zoo.glob("*/*/run.json")):
            name = json.loads(record.read_text()).get("agent")
            if name:
                found[name] = record.parent
    return found


def agent_dir(name: str, zoo_dir: str | Path | None = None) -> Path:
    """The folder of the shipped agent ``name`` (:func:`shipped_agents`); ValueError naming
    the shipped agents if there is none."""
    check_agent_name(name)
    have = shipped_agents(zoo_dir)
    if name not in have:
        raise ValueError(f"no shipped agent {name!r}; shipped: {', '.join(have) or 'none'}")
    return have[name]


def zoo_path(name: str, zoo_dir: str | Path | None = None) -> Path:
    """The model of the shipped agent ``name`` (``ENV_NAME.zip`` of its folder, searched in
    :func:`zoo_dirs`), its files verified against the agent's checksum manifest; ValueError
    naming the shipped agents if absent."""
    where = agent_dir(name, zoo_dir)
    verify_manifest(where)
    return layout.final_model(where, read_run(where / layout.RUN_RECORD)["env_id"])


def manifest_files(agent: Path) -> list[str]:
    """The files of a shipped agent its manifest covers: the pickles, the run record and
    rl-zoo3's configuration (which rl-zoo3 reads with an unsafe YAML loader), relative to
    its folder."""
    env_id = read_run(agent / layout.RUN_RECORD)["env_id"]
    model = layout.final_model(agent, env_id)
    params = layout.params_dir(agent, env_id)
    return [p.relative_to(agent).as_posix() for p in (
        model, layout.stats_path(model), params / "config.yml", params / "args.yml",
        agent / layout.RUN_RECORD)]


def write_manifest(agent: Path) -> Path:
    """Write ``SHA256SUMS`` (``sha256sum`` format) of the agent's :func:`manifest_files`."""
    lines = [f"{sha256(agent / f)}  {f}" for f in manifest_files(agent)
             if (agent / f).exists()]
    path = agent / "SHA256SUMS"
    path.write_text("\n".join(lines) + "\n")
    return path


def verify_manifest(agent: Path) -> None:
    """ValueError unless every file of the agent's ``SHA256SUMS`` has its checksum (a changed
    or replaced pickle is never loaded) and the manifest covers its model, statistics, run
    record and configuration."""
    path = agent / "SHA256SUMS"
    name = str(agent)
    if not path.exists():
        raise ValueError(f"shipped agent {name} has no SHA256SUMS manifest: refusing to "
                         f"load its pickles")
    listed = {}
    for line in path.read_text().splitlines():
        digest, _, fname = line.partition("  ")
        listed[fname] = digest
    for fname, digest in listed.items():
        inside = (agent / fname).resolve().is_relative_to(agent.resolve())
        if not inside or ".." in Path(fname).parts:
            raise ValueError(f"shipped agent {name}: SHA256SUMS names {fname!r}, outside "
                             f"its folder")
        if sha256(agent / fname) != digest:
            raise ValueError(f"shipped agent {name}: {fname} does not match its SHA256SUMS "
                             f"checksum (changed or replaced); not loading it")
    for fname in manifest_files(agent):
        if (agent / fname).exists() and fname not in listed:
            raise ValueError(f"shipped agent {name}: {fname} is not in its SHA256SUMS "
                             f"manifest")


def sha256(path: Path) -> str:
    """The SHA-256 hex digest of the file at ``path`` (ValueError when it is missing)."""
    if not path.is_file():
        raise ValueError(f"{path} is missing")
    return hashlib.sha256(path.read_bytes()).hexdigest()


def check_policy_spec(spec: str, env_id: str, zoo_dir: str | Path | None = None) -> None:
    """ValueError unless ``spec`` names a policy for ``env_id`` (see the module doc; ``zoo:``
    names are looked up in :func:`zoo_dirs`), so that a list of policies is checked before
    any of them runs."""
    if spec in ANALYTIC_POLICIES:
        if spec not in natural_modes(env_id):
            raise ValueError(f"policy {spec!r} has no controller for {env_id}; its analytic "
                             f"policies: {', '.join(natural_modes(env_id)) or 'none'}")
    elif spec.startswith("zoo:"):
        zoo_path(spec[4:], zoo_dir)
        require("train", f"the learned policy {spec}")
    elif spec.endswith(".zip"):
        if not Path(spec).is_file():
            raise ValueError(f"no model file at {spec}")
        require("train", f"the learned policy {spec}")
    else:
        raise ValueError(f"unknown policy {spec!r}; allowed: "
                         f"{', '.join(map(repr, ANALYTIC_POLICIES))}, 'zoo:NAME' or a path to "
                         f"a model .zip")


def load_policy(spec: str, env, zoo_dir: str | Path | None = None):
    """The policy named by ``spec`` (see the module doc; ``zoo:`` names are looked up in
    :func:`zoo_dirs`), checked against ``env``."""
    if spec in ANALYTIC_POLICIES:
        return analytic_policy(spec, env)
    if spec.startswith("zoo:"):
        policy = LearnedPolicy(zoo_path(spec[4:], zoo_dir))
    elif spec.endswith(".zip"):
        policy = LearnedPolicy(spec)
    else:
        raise ValueError(f"unknown policy {spec!r}; allowed: "
                         f"{', '.join(map(repr, ANALYTIC_POLICIES))}, 'zoo:NAME' or a path to "
                         f"a model .zip")
    policy.check_env(env)
    residual = policy.run.get("residual")
    if residual:
        return ResidualPolicy(policy, analytic_policy(residual["controller"], env),
                              residual["scale"])
    return policy
