"""``nonholo benchmark run``: every cell of a spec on Ray, resumable.

Layout of the output folder ``DIR``::

    DIR/spec.json                     the spec last run
    DIR/cells/TASK/MODE/POLICY[/seedS]/
        definition.json               what the cell's result depends on
        run/                          the training run (learned cells; rl-zoo3's layout)
        episodes.jsonl                one line per evaluated episode
        result.json                   written last: the cell is done

A cell whose ``result.json`` holds the cell's current definition (task, action mode,
algorithm and budget, seed, evaluation) is never recomputed, so running the same command
again continues an interrupted benchmark, and a spec that grows (another task, more seeds)
only adds cells; a cell whose definition changed is redone.  A learned cell whose run folder
holds a partial run of the same definition resumes it from its newest complete model
(checkpoints every ``checkpoint_freq`` steps, or the model ``nonholo train`` saves on
SIGTERM); Ray retries a cell whose worker process dies, and the retry resumes so.
"""

from __future__ import annotations

import json
import math
import os
import re
import shlex
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from agents._io import write_json, write_text
from agents.benchmark.spec import BenchmarkSpec, Cell, EvalSet, load_spec
from nonholo_envs._extras import require

#: Ray's retries of a cell whose worker died (each resumes the run)
MAX_RETRIES = 3


def cell_dir(out: Path, cell: Cell) -> Path:
    """The folder of ``cell`` below the benchmark folder ``out``."""
    return Path(out) / "cells" / cell.id


def model_folder(here: Path, clone_only: bool | None = None,
                 result: dict[str, Any] | None = None) -> Path:
    """The folder of the model that the learned cell in ``here`` evaluates: its ``clone``
    (of ``nonholo imitate``) for a clone alone, else its ``run`` (of ``nonholo train``).
    ``clone_only`` None: as the finished cell's result records it (``timesteps`` 0 for a
    clone alone): ``result``, or its ``result.json`` when that is None."""
    if clone_only is None:
        path = Path(here) / "result.json"
        if result is None and path.is_file():
            result = json.loads(path.read_text())
        clone_only = result is not None and result.get("timesteps") == 0
    return Path(here) / ("clone" if clone_only else "run")


def evaluated_model(here: Path, cell: Cell) -> Path:
    """The model file the learned ``cell`` (in the folder ``here``) evaluates: its run's final
    model, or with the algorithm's ``model: best`` the run's best model by its evaluations
    during training (ValueError if the run made none)."""
    from agents.layout import BEST_MODEL, run_model

    folder = model_folder(here, cell.algorithm.clone_only)
    model = run_model(folder, cell.task.env, cell.algorithm.model)
    if cell.algorithm.model == "best" and not model.is_file():
        raise ValueError(f"cell {cell.id} evaluates its best model, but its run {folder} "
                         f"holds no {BEST_MODEL} (no evaluation during training: set the "
                         f"algorithm's eval_freq below its timesteps)")
    return model


def training_definition(definition: dict[str, Any]) -> dict[str, Any]:
    """A cell's definition (:meth:`Cell.definition`) without what only its evaluation
    depends on: the episodes, the task's evaluation sets, controllers and action modes, and
    the algorithm's ``model``.  A cell whose definition changed in these alone keeps its
    trained run."""
    kept = {k: v for k, v in definition.items() if k not in ("episodes", "eval_seed")}
    kept["task"] = {k: v for k, v in definition["task"].items()
                    if k not in ("evaluate", "controllers", "action_modes")}
    if kept.get("algorithm"):  # which of the run's models is evaluated
        kept["algorithm"] = {k: v for k, v in kept["algorithm"].items() if k != "model"}
    return kept


def stored_change(here: Path, definition: dict[str, Any]) -> str | None:
    """How the stored work in the cell folder ``here`` (its ``definition.json``) relates to
    the cell's current ``definition``: None when there is none or it is the same,
    "evaluation" when only the evaluation changed (the model is kept,
    :func:`training_definition`), "training" otherwise (the folder is redone).  The one
    rule by which :func:`run_cell` keeps or clears a folder and :func:`run` reports it."""
    stored = Path(here) / "definition.json"
    if not stored.is_file():
        return "training" if Path(here).exists() else None
    old = json.loads(stored.read_text())
    if old == definition:
        return None
    return ("evaluation" if training_definition(old) == training_definition(definition)
            else "training")


def _reusable_rows(here: Path, old: dict[str, Any], new: dict[str, Any]
                   ) -> dict[str, list[dict[str, Any]]]:
    """The stored episodes of ``here`` (a cell evaluated under the definition ``old``) per
    evaluation set that ``new`` evaluates in the same way: the same set, episodes, seed and
    model of the run."""
    path = here / "episodes.jsonl"
    if not path.is_file() or any(old[k] != new[k] for k in ("episodes", "eval_seed")):
        return {}
    if (old.get("algorithm") or {}).get("model") != (new.get("algorithm") or {}).get("model"):
        return {}  # another of the run's models: every set again
    same = [e["name"] for e in new["task"]["evaluate"] if e in old["task"]["evaluate"]]
    rows: dict[str, list[dict[str, Any]]] = {name: [] for name in same}
    for line in path.read_text().splitlines():
        row = json.loads(line)
        if row["eval"] in rows:
            rows[row["eval"]].append(row)
    return {k: v for k, v in rows.items() if len(v) == new["episodes"]}


def is_done(out: Path, cell: Cell, spec: BenchmarkSpec) -> bool:
    """Whether ``cell`` finished with its current definition (``result.json`` holds it)."""
    path = cell_dir(out, cell) / "result.json"
    if not path.is_file():
        return False
    return json.loads(path.read_text()).get("definition") == cell.definition(spec)


def adopt_recorded_recipes(out: Path, cells: list[Cell], spec: BenchmarkSpec) -> list[str]:
    """Keep the work of learned cells stored before a cell's definition held its recipe
    (the ``recipe`` entry: the hyperparameter file's entry for the env).

    Such a cell's stored definitions (``definition.json``, and ``result.json``'s) are
    updated to the current one only when they equal it but for the recipe and its run's
    ``run.json`` records the very hyperparameters that recipe and the spec's overrides give
    (what ``nonholo train`` ran with); any other cell is left to be redone as a changed one.
    Returns the ids of the cells updated."""
    adopted = []
    for cell in cells:
        if cell.kind != "learned":
            continue
        here = cell_dir(out, cell)
        run_json = here / "run" / "run.json"
        if not run_json.is_file():
            continue
        current = cell.definition(spec)
        legacy = json.loads(json.dumps(current))
        recipe = legacy["algorithm"].pop("recipe")
        overrides = {k: v for k, v in cell.algorithm.hyperparams.items() if k != "n_envs"}
        expected = json.loads(json.dumps({**recipe, **overrides}))
        if json.loads(run_json.read_text()).get("hyperparams") != expected:
            continue
        updated = False
        stored = here / "definition.json"
        if stored.is_file() and json.loads(stored.read_text()) == legacy:
            write_json(stored, current)
            updated = True
        result = here / "result.json"
        record = json.loads(result.read_text()) if result.is_file() else {}
        if record.get("definition") == legacy:
            write_json(result, {**record, "definition": current})
            updated = True
        if updated:
            adopted.append(cell.id)
    return adopted


def eval_env_kwargs(cell: Cell, evalset: EvalSet) -> dict[str, Any]:
    """The env kwargs of ``cell``'s episodes on ``evalset``: compare's evaluation defaults
    and the scenario's (:func:`agents.compare.evaluation_kwargs`), the task's, the set's, and
    the cell's action mode."""
    from agents.compare import evaluation_kwargs

    return {**evaluation_kwargs(cell.task.env, evalset.scenario,
                                {**cell.task.env_kwargs, **evalset.env_kwargs}),
            "action_mode": cell.action_mode}


class RandomPolicy:
    """Uniform random actions in [-1, 1] (the zero of the normalised return), seeded."""

    def __init__(self, env, seed: int) -> None:
        self.space = env.action_space
        self.space.seed(seed)

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        """A uniform sample of the action space."""
        return self.space.sample(), state


def reference_name(env) -> str | None:
    """The name of the reference a DiskTrack env tracks (``"moderate_turns"``, ``"circle"``,
    ...; ``"custom"`` for a callable); None for a task without one.  With the episode seed it
    names the episode's reference: a random reference is drawn from the reset's seed."""
    spec = getattr(env.unwrapped, "reference_spec", None)
    if spec is None or isinstance(spec, str):
        return spec
    return "custom"


def _episode_rows(cell: Cell, evalset: EvalSet, records,
                  reference: str | None) -> list[dict[str, Any]]:
    rows = []
    for r in records:
        row = {"cell": cell.id, "kind": cell.kind, "task": cell.task.name,
               "env": cell.task.env, "eval": evalset.name, "reference": reference,
               "scenario": evalset.scenario, "action_mode": cell.action_mode,
               "policy": cell.policy, "train_seed": cell.seed, "episode_seed": r.seed,
               "success": r.success, "return": r.ret, "steps": r.steps,
               "termination": r.termination}
        row.update(r.metrics)
        rows.append(row)
    return rows


def resumable_model(run: Path) -> Path | None:
    """The newest model of the partial run in ``run`` that a resume can load: a complete zip
    (a worker killed while saving leaves a torn one) with complete statistics where the run
    normalises observations (a worker killed while saving them leaves a torn pickle).  None
    when there is none (the run starts again)."""
    import pickle
    import zipfile

    from agents.layout import BEST_MODEL, model_steps, read_run, stats_path

    record = read_run(run / "run.json")
    models = [p for p in run.glob("*.zip") if p.name != BEST_MODEL]
    for model in sorted(models, key=model_steps, reverse=True):
        try:
            with zipfile.ZipFile(model) as z:
                if z.testzip() is not None:
                    continue
        except (zipfile.BadZipFile, OSError):
            continue
        if record.get("normalize"):
            try:  # the run's own statistics, written by this benchmark's worker
                with open(stats_path(model), "rb") as f:
                    pickle.load(f)
            except Exception:  # noqa: BLE001 - missing, or torn mid-write
                continue
        return model
    return None


def _train_cell(spec: BenchmarkSpec, cell: Cell, run: Path, out: Path) -> dict[str, Any]:
    """Train (or resume) the cell's run; returns its run.json (the clone's for a clone-only
    cell)."""
    from agents.layout import read_run
    from agents.train import train

    algo = cell.algorithm
    record = read_run(run / "run.json") if (run / "run.json").is_file() else {}
    if record.get("status") == "finished":
        return record
    if algo.clone_only:  # the clone is the cell's model
        return read_run(_clone_cell(spec, cell, run.parent / "clone", out) / "run.json")
    resume = resumable_model(run) if record else None
    pretrained = None
    if algo.pretrain and resume is None:
        pretrained = _clone_cell(spec, cell, run.parent / "clone", out)
    hp = dict(algo.hyperparams)
    n_envs = hp.pop("n_envs", None)
    train(cell.task.env, algo.name, out=run,
          action_mode=cell.action_mode, timesteps=algo.budget(cell.task.name), seed=cell.seed,
          n_envs=n_envs, env_kwargs=cell.task.env_kwargs, hyperparams=hp,
          residual=algo.residual, resume=resume, pretrained=pretrained,
          overwrite=resume is None and run.exists(),
          progress_bar=False, command=f"nonholo benchmark run {spec.source} (cell {cell.id})",
          **algo.schedule)
    record = read_run(run / "run.json")
    if record.get("status") != "finished":
        raise RuntimeError(f"cell {cell.id}: training ended {record.get('status')}")
    return record


def _clone_options(cell: Cell) -> dict[str, Any]:
    """``nonholo imitate``'s options for the clone of a pretrained cell."""
    options = {k: v for k, v in cell.algorithm.pretrain.items() if k != "teacher"}
    if "gamma" in cell.algorithm.hyperparams:  # the value fit discounts as the run will
        options["gamma"] = float(cell.algorithm.hyperparams["gamma"])
    return options


def _clone_definition(cell: Cell) -> dict[str, Any]:
    """Everything a pretrained cell's clone depends on: cells with the same one (``bc-lean``
    and ``ppo-bc-lean`` of one seed, say) share it, trained once."""
    return json.loads(json.dumps({
        "env": cell.task.env, "env_kwargs": cell.task.env_kwargs,
        "action_mode": cell.action_mode, "seed": cell.seed,
        "teacher": cell.algorithm.teacher(cell.task.name), "options": _clone_options(cell)},
        sort_keys=True))


def cell_commands(cell: Cell, out: str = "runs") -> list[str]:
    """The ``nonholo imitate`` and ``nonholo train`` command lines that train what the
    learned ``cell`` trains (the benchmark calls the same functions with the same
    arguments), writing under ``out``: a card's or a user's way to repeat one cell."""
    algo = cell.algorithm
    name = f"{out}/{cell.task.name}-{cell.action_mode}-{algo.label}-seed{cell.seed}"
    common = [f"--action-mode {cell.action_mode}", f"--seed {cell.seed}"]
    if cell.task.env_kwargs:
        common.append(f"--env-kwargs {_key_values(cell.task.env_kwargs)}")
    commands = []
    if algo.pretrain:
        flags = [f"--teacher {algo.teacher(cell.task.name)}", *common] + [
            f"--{k.replace('_', '-')} {','.join(map(str, v)) if isinstance(v, list) else v}"
            for k, v in _clone_options(cell).items()]
        commands.append(" ".join(["nonholo imitate", cell.task.env, *flags,
                                  f"--out {name}-clone"]))
    if not algo.clone_only:
        hp = dict(algo.hyperparams)
        n_envs = hp.pop("n_envs", None)
        flags = [f"--algo {algo.name}", *common, f"--timesteps {algo.budget(cell.task.name)}"]
        flags += [f"--n-envs {n_envs}"] if n_envs else []
        flags += [f"--hyperparams {_key_values(hp)}"] if hp else []
        flags += [f"--residual {algo.residual}"] if algo.residual else []
        flags += [f"--pretrained {name}-clone"] if algo.pretrain else []
        flags += [f"--{k.replace('_', '-')} {v}" for k, v in algo.schedule.items()]
        commands.append(" ".join(["nonholo train", cell.task.env, *flags, f"--out {name}"]))
    return commands


def _key_values(values: dict[str, Any]) -> str:
    """``KEY:VALUE,...`` as the command line's ``--hyperparams`` and ``--env-kwargs`` read,
    quoted for a POSIX shell where a value needs it (``randomize:{'a': 0.12}``)."""
    text = ",".join(f"{k}:{v}" for k, v in values.items())
    if re.fullmatch(r"[\w@%+=:,./-]*", text):
        return text
    return f'"{text}"' if not re.search(r'["$`\\!]', text) else shlex.quote(text)


def _clone_cell(spec: BenchmarkSpec, cell: Cell, clone: Path, out: Path) -> Path:
    """The behaviour clone a pretrained cell starts from (``nonholo imitate`` with the
    algorithm's ``pretrain`` options and the cell's seed, into ``clone``): a finished clone
    is reused, a finished one of another cell with the same :func:`_clone_definition`
    copied, a partial one redone.  ``clone/definition.json`` records its definition."""
    import shutil

    from agents.imitation import imitate
    from agents.layout import read_run

    wanted = _clone_definition(cell)
    stored = clone / "definition.json"
    if read_run(clone / "run.json").get("status") == "finished" and (
            not stored.is_file() or json.loads(stored.read_text()) == wanted):
        return clone  # (a clone from before the record: its cell's definition vouches)
    for other in spec.cells():
        src = cell_dir(out, other) / "clone"
        if (other.id == cell.id or other.kind != "learned" or not other.algorithm.pretrain
                or not (src / "definition.json").is_file()
                or json.loads((src / "definition.json").read_text()) != wanted
                or read_run(src / "run.json").get("status") != "finished"):
            continue
        if clone.exists():
            shutil.rmtree(clone)
        shutil.copytree(src, clone)
        return clone
    imitate(cell.task.env, wanted["teacher"], clone, action_mode=cell.action_mode,
            seed=cell.seed, env_kwargs=cell.task.env_kwargs, overwrite=True,
            command=f"nonholo benchmark run {spec.source} (cell {cell.id}, clone)",
            **_clone_options(cell))
    write_json(stored, wanted)
    return clone


def run_cell(spec: BenchmarkSpec, cell: Cell, out: str | Path) -> dict[str, Any]:
    """Do ``cell`` (train if learned, then evaluate on every set) unless it is done; returns
    its result record.  Safe to call again after any interruption."""
    import gymnasium as gym
    import numba

    import nonholo_envs  # noqa: F401
    from agents.compare import evaluate
    from agents.policies import load_policy

    here = cell_dir(Path(out), cell)
    if is_done(Path(out), cell, spec):
        return json.loads((here / "result.json").read_text())
    definition = cell.definition(spec)
    stored = here / "definition.json"
    reused: dict[str, list[dict[str, Any]]] = {}
    change = stored_change(here, definition)
    if change == "evaluation":
        # keep the model, and the episodes of the evaluation sets that did not change
        reused = _reusable_rows(here, json.loads(stored.read_text()), definition)
    elif change == "training":
        import shutil

        shutil.rmtree(here)  # another definition's work (finished or partial): redo it
    here.mkdir(parents=True, exist_ok=True)
    write_json(stored, definition)
    write_text(here / "worker.pid", f"{os.getpid()}\n")
    numba.set_num_threads(max(1, min(spec.cpus_per_trial, numba.config.NUMBA_NUM_THREADS)))
    t0 = time.time()
    result: dict[str, Any] = {"cell": cell.id, "kind": cell.kind, "task": cell.task.name,
                              "env": cell.task.env, "action_mode": cell.action_mode,
                              "policy": cell.policy, "train_seed": cell.seed,
                              "definition": definition}
    if cell.kind == "learned":
        record = _train_cell(spec, cell, here / "run", Path(out))
        result["train_wall_time_s"] = record.get("wall_time_s")
        result["timesteps"] = 0 if cell.algorithm.clone_only else record.get("timesteps")
        model = evaluated_model(here, cell)
        if cell.algorithm.model != "final":
            result["model"] = cell.algorithm.model
    rows = []
    for evalset in cell.task.evaluate:
        if evalset.name in reused:
            rows += reused[evalset.name]
            continue
        env = gym.make(cell.task.env, **eval_env_kwargs(cell, evalset))
        if cell.kind == "random":
            policy = RandomPolicy(env, spec.eval_seed)
        elif cell.kind == "analytic":
            policy = load_policy(cell.policy, env)
        else:
            policy = load_policy(str(model), env)
        rows += _episode_rows(cell, evalset, evaluate(policy, env, spec.episode_seeds(),
                                                      record_traces=False),
                              reference_name(env))
        env.close()
    write_text(here / "episodes.jsonl", "".join(json.dumps(_plain(r)) + "\n" for r in rows))
    result["episodes"] = len(rows)
    result["success_rate"] = float(np.mean([r["success"] for r in rows]))
    result["wall_time_s"] = round(time.time() - t0, 1)
    write_json(here / "result.json", result)
    return result


def _plain(row: dict[str, Any]) -> dict[str, Any]:
    return {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
            for k, v in row.items()}


def _format_eta(seconds: float) -> str:
    if not math.isfinite(seconds):
        return "?"
    s = int(round(seconds))
    return f"{s // 3600}:{s % 3600 // 60:02d}:{s % 60:02d}"


def schedule(cells: list[Cell], evaluate_only: set[str] = frozenset()) -> list[Cell]:
    """The order cells are started in: the reference cells (random, analytic) first, as they
    take minutes and every report normalises returns by them (an interrupted benchmark's
    report has them); then the learned cells that only evaluate their kept models again
    (ids in ``evaluate_only``: minutes, and the report's cells stay comparable); then the
    other learned cells in the spec's order."""
    return sorted(cells, key=lambda c: (c.kind == "learned", c.id not in evaluate_only))


def run(spec_path: str | Path, out: str | Path, address: str | None = None,
        max_concurrent: int | None = None, stream=sys.stderr) -> dict[str, Any]:
    """Run every cell of the spec at ``spec_path`` not yet done in ``out`` on Ray.

    ``address``: None or "local" starts a Ray in this process (CPUs: this machine's);
    "auto" or ``ray://HOST:PORT`` joins a running cluster.  ``max_concurrent``: cells in
    flight at most (default: as many as the CPUs allow, ``cpus_per_trial`` each), started in
    :func:`schedule`'s order.  Prints
    progress to ``stream``.  Returns {"done": [...], "failed": {cell: error}, "skipped": n}.
    """
    require("benchmark", "nonholo benchmark run")
    require("train", "nonholo benchmark run")
    import ray

    spec = load_spec(spec_path)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    write_json(out / "spec.json", spec.to_dict())
    cells = spec.cells()
    adopted = adopt_recorded_recipes(out, cells, spec)
    if adopted:
        print(f"benchmark: {len(adopted)} cell(s) stored before their definition held the "
              f"recipe ran the current one (run.json): kept", file=stream, flush=True)
    todo = [c for c in cells if not is_done(out, c, spec)]
    skipped = len(cells) - len(todo)
    changes = {c.id: stored_change(cell_dir(out, c), c.definition(spec)) for c in todo}
    stale = [i for i, change in changes.items() if change == "training"]
    again = [i for i, change in changes.items() if change == "evaluation"]
    for ids, what in ((stale, "changed definition and are redone"),
                      (again, "changed their evaluation only and are evaluated again (their "
                              "models kept)")):
        if ids:
            print(f"benchmark: {len(ids)} stored cell(s) {what}: {', '.join(ids[:5])}"
                  f"{' ...' if len(ids) > 5 else ''}", file=stream, flush=True)
    todo = schedule(todo, set(again))
    print(f"benchmark: {len(cells)} cells, {skipped} already done, {len(todo)} to run "
          f"({out})", file=stream, flush=True)
    summary: dict[str, Any] = {"done": [], "failed": {}, "skipped": skipped}
    if not todo:
        return summary
    if max_concurrent is not None and max_concurrent < 1:
        raise ValueError(f"--max-concurrent must be >= 1, got {max_concurrent}")
    started_here = not ray.is_initialized()
    if started_here:
        init: dict[str, Any] = {"include_dashboard": False, "log_to_driver": False,
                                "configure_logging": False}
        if address in (None, "local"):
            # "local": a new Ray in this process even when a `ray start` cluster runs on the
            # machine (without an address, ray.init would join that one)
            init["address"] = "local"
            init["num_cpus"] = os.cpu_count() or 1
        else:
            init["address"] = address
        ray.init(**init)
    try:
        total_cpus = int(ray.cluster_resources().get("CPU", 1))
        if spec.cpus_per_trial > total_cpus:
            raise ValueError(f"cpus_per_trial {spec.cpus_per_trial} exceeds the cluster's "
                             f"{total_cpus} CPUs")
        limit = max_concurrent or max(1, total_cpus // spec.cpus_per_trial)
        remote = ray.remote(num_cpus=spec.cpus_per_trial, max_retries=MAX_RETRIES,
                            retry_exceptions=False)(run_cell)
        spec_ref = ray.put(spec)
        pending = list(todo)
        running: dict[Any, tuple[Cell, float]] = {}
        durations: list[float] = []
        t_start = time.time()
        while pending or running:
            while pending and len(running) < limit:
                cell = pending.pop(0)
                running[remote.remote(spec_ref, cell, str(out.resolve()))] = (cell, time.time())
            ready, _ = ray.wait(list(running), num_returns=1, timeout=30.0)
            for ref in ready:
                cell, t0 = running.pop(ref)
                try:
                    ray.get(ref)
                    summary["done"].append(cell.id)
                    if cell.kind == "learned":
                        durations.append(time.time() - t0)
                    state = "done"
                except Exception as err:  # a cell's failure must not end the others
                    summary["failed"][cell.id] = " ".join(str(err).split())[-500:]
                    write_text(cell_dir(out, cell) / "error.txt", str(err) + "\n")
                    state = "FAILED"
                left_learned = sum(c.kind == "learned" for c in pending) + sum(
                    c.kind == "learned" for c, _ in running.values())
                mean = float(np.mean(durations)) if durations else math.nan
                eta = mean * left_learned / limit if left_learned else 0.0
                print(f"[{len(summary['done'])}/{len(todo)} done, {len(running)} running, "
                      f"{len(summary['failed'])} failed, {time.time() - t_start:.0f} s, "
                      f"ETA {_format_eta(eta)}] {cell.id}: {state}", file=stream, flush=True)
    finally:
        if started_here:
            ray.shutdown()
    return summary
