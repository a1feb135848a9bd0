"""The folder of a run (``nonholo train``, ``nonholo imitate``) and of a shipped agent.

It is rl-zoo3's log folder of one experiment, so that ``python -m rl_zoo3.enjoy`` reads it as
it is (``--algo ALGO --env ENV_ID --gym-packages nonholo_envs -f FOLDER --exp-id ID``, with
``--load-best`` or ``--load-checkpoint N``), with the statistics and the run record of every
model file beside it, so that each model also loads on its own (``nonholo compare``,
``nonholo train --resume``)::

    FOLDER/ALGO/ENV_NAME_ID/          ENV_NAME: the env id with "/" as "-" (rl-zoo3's)
        ENV_NAME.zip                  the final model (or the one saved when interrupted)
        ENV_NAME/vecnormalize.pkl     its observation statistics
        ENV_NAME/config.yml           the hyperparameters (rl-zoo3's file)
        ENV_NAME/args.yml             the arguments, with the env kwargs (rl-zoo3's file)
        best_model.zip                the best model by the evaluation during training
        best_model_vecnormalize.pkl   its statistics (rl-zoo3's ``--load-best`` uses the final
                                      ones instead)
        rl_model_N_steps.zip          checkpoints, with SB3's rl_model_vecnormalize_N_steps.pkl
        evaluations.npz               the evaluations during training (SB3's EvalCallback)
        run.json                      the run record: command, versions, seed, env kwargs,
                                      status, steps (``best_timesteps`` for the best model)
        replay_buffer.pkl             SAC's buffer, when interrupted
        tb/                           TensorBoard
"""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path
from typing import Any

#: SB3's CheckpointCallback name prefix (rl-zoo3's ``rl_model_N_steps.zip``)
CHECKPOINT_PREFIX = "rl_model"
BEST_MODEL = "best_model.zip"
RUN_RECORD = "run.json"
EVALUATIONS = "evaluations.npz"
REPLAY_BUFFER = "replay_buffer.pkl"
_CHECKPOINT = re.compile(rf"{CHECKPOINT_PREFIX}_(\d+)_steps")


def env_name(env_id: str) -> str:
    """rl-zoo3's folder name of an env id (``huggingface_sb3.EnvironmentName``):
    ``nonholo/DiskTrack-v0`` -> ``nonholo-DiskTrack-v0``."""
    return env_id.replace("/", "-")


def final_model(run_dir: str | Path, env_id: str) -> Path:
    """``RUN_DIR/ENV_NAME.zip``: the run's final model."""
    return Path(run_dir) / f"{env_name(env_id)}.zip"


#: a run's models: its final one, and the best by its evaluations during training
#: (``best_model.zip``, rl-zoo3's ``--load-best``)
MODELS = ("final", "best")


def run_model(run_dir: str | Path, env_id: str, which: str = "final") -> Path:
    """The run's ``"final"`` model (:func:`final_model`) or its ``"best"`` one
    (``RUN_DIR/best_model.zip``: the best by the run's evaluations during training)."""
    if which not in MODELS:
        raise ValueError(f"which must be one of {', '.join(MODELS)}, got {which!r}")
    return final_model(run_dir, env_id) if which == "final" else Path(run_dir) / BEST_MODEL


def params_dir(run_dir: str | Path, env_id: str) -> Path:
    """``RUN_DIR/ENV_NAME``: rl-zoo3's folder of the final statistics and the run's
    configuration."""
    return Path(run_dir) / env_name(env_id)


def checkpoint_model(run_dir: str | Path, steps: int) -> Path:
    """``RUN_DIR/rl_model_N_steps.zip``."""
    return Path(run_dir) / f"{CHECKPOINT_PREFIX}_{steps}_steps.zip"


def stats_path(model: str | Path) -> Path:
    """The VecNormalize statistics saved with ``model``: ``rl_model_vecnormalize_N_steps.pkl``
    beside a checkpoint, ``best_model_vecnormalize.pkl`` beside the best model and
    ``ENV_NAME/vecnormalize.pkl`` for the final ``ENV_NAME.zip``."""
    model = Path(model)
    found = _CHECKPOINT.fullmatch(model.stem)
    if found:
        return model.with_name(f"{CHECKPOINT_PREFIX}_vecnormalize_{found[1]}_steps.pkl")
    if model.name == BEST_MODEL:
        return model.with_name("best_model_vecnormalize.pkl")
    return model.with_suffix("") / "vecnormalize.pkl"


def read_run(model: str | Path) -> dict[str, Any]:
    """The run record (``run.json``) beside a model file, ``{}`` if there is none."""
    path = Path(model).with_name(RUN_RECORD)
    return json.loads(path.read_text()) if path.exists() else {}


def model_steps(model: str | Path) -> int:
    """The step count of a model file of a run: from a checkpoint's name, else from the run
    record (``best_timesteps`` for the best model, ``timesteps`` for the final one)."""
    model = Path(model)
    found = _CHECKPOINT.fullmatch(model.stem)
    if found:
        return int(found[1])
    key = "best_timesteps" if model.name == BEST_MODEL else "timesteps"
    return int(read_run(model).get(key, 0))


def latest_model(run_dir: str | Path) -> Path:
    """The newest model of a run folder: the final model or the checkpoint with the most
    steps, whichever is further on (a run killed without its final save has only the
    checkpoints); ValueError if there is neither."""
    run_dir = Path(run_dir)
    run = read_run(run_dir / RUN_RECORD)
    if run.get("env_id"):
        finals = [final_model(run_dir, run["env_id"])]
    else:  # no record: any model that is neither the best nor a checkpoint
        finals = [p for p in run_dir.glob("*.zip")
                  if p.name != BEST_MODEL and not _CHECKPOINT.fullmatch(p.stem)]
    found = [p for p in [*run_dir.glob(f"{CHECKPOINT_PREFIX}_*_steps.zip"), *finals]
             if p.is_file()]
    if not found:
        raise ValueError(f"{run_dir} holds no final model (ENV_NAME.zip beside run.json) and "
                         f"no checkpoint ({CHECKPOINT_PREFIX}_N_steps.zip): nothing to resume")
    return max(found, key=lambda p: (model_steps(p), not _CHECKPOINT.fullmatch(p.stem)))


def run_files(run_dir: str | Path) -> list[Path]:
    """The files and folders of a run in ``run_dir`` (what ``overwrite`` removes)."""
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        return []
    named = {RUN_RECORD, EVALUATIONS, REPLAY_BUFFER, "tb"}
    return sorted(p for p in run_dir.iterdir()
                  if p.name in named or p.suffix in (".zip", ".pkl")
                  or (p.is_dir() and (p / "config.yml").exists()))


def clear_run(run_dir: str | Path) -> None:
    """Remove the run in ``run_dir`` (:func:`run_files`); other files stay."""
    for path in run_files(run_dir):
        shutil.rmtree(path) if path.is_dir() and not path.is_symlink() else path.unlink()


def next_run_dir(folder: str | Path, algo: str, env_id: str) -> Path:
    """rl-zoo3's folder of a new experiment: ``FOLDER/ALGO/ENV_NAME_ID`` with ID one more than
    the highest there (1 for the first)."""
    base = Path(folder) / algo
    pattern = re.compile(rf"{re.escape(env_name(env_id))}_(\d+)")
    ids = [int(m[1]) for p in (base.iterdir() if base.is_dir() else [])
           if (m := pattern.fullmatch(p.name))]
    return base / f"{env_name(env_id)}_{max(ids, default=0) + 1}"


def write_zoo_config(run_dir: str | Path, record: dict[str, Any]) -> None:
    """rl-zoo3's ``ENV_NAME/config.yml`` (hyperparameters, with the env kwargs and, for a
    residual agent, its env wrapper) and ``ENV_NAME/args.yml`` (arguments) from the run
    record, so that ``rl_zoo3.enjoy`` makes the env the model was trained on."""
    import yaml

    from agents._io import write_text

    hp = dict(record.get("hyperparams") or {})
    hp["env_kwargs"] = dict(record.get("env_kwargs") or {})
    hp["normalize"] = hp.get("normalize", bool(record.get("normalize")))
    hp.setdefault("policy", "MlpPolicy")
    if record.get("residual"):
        hp["env_wrapper"] = [{"agents.residual.ResidualAction": dict(record["residual"])}]
    args = {"algo": record["algo"], "env": record["env_id"], "env_kwargs": hp["env_kwargs"],
            "seed": record.get("seed"),
            "n_timesteps": record.get("target_timesteps", record.get("timesteps")),
            "gym_packages": ["nonholo_envs"]}
    where = params_dir(run_dir, record["env_id"])
    where.mkdir(parents=True, exist_ok=True)
    write_text(where / "config.yml", yaml.safe_dump(dict(sorted(hp.items()))))
    write_text(where / "args.yml", yaml.safe_dump(dict(sorted(args.items()))))
