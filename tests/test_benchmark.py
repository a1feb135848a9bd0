"""`nonholo benchmark`: specs are checked, cells run on a local Ray, a killed worker's cell
resumes, a rerun redoes nothing, and the report's statistics are rliable's."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from agents.benchmark import parse_spec
from agents.benchmark.report import REPS, _aggregate, report, score_matrices, wilson
from agents.benchmark.run import cell_dir, resumable_model, schedule

ROOT = Path(__file__).resolve().parents[1]
TINY_PPO = {"n_envs": 2, "n_steps": 64, "batch_size": 64, "n_epochs": 1}


def _spec(**over) -> dict:
    spec = {"seeds": [0], "episodes": 2, "eval_seed": 7000,
            "tasks": [{"name": "track", "env": "nonholo/DiskTrack-v0",
                       "env_kwargs": {"episode_seconds": 1.0}, "action_modes": ["torque"],
                       "controllers": ["lean"],
                       "evaluate": [{"name": "circle"},
                                    {"name": "line", "env_kwargs": {"reference": "line"}}]}],
            "algorithms": [{"name": "ppo", "timesteps": 512, "hyperparams": TINY_PPO,
                            "eval_freq": 256, "eval_episodes": 1, "checkpoint_freq": 128}]}
    spec.update(over)
    return spec


@pytest.mark.parametrize("change, message", [
    ({"seeds": []}, "seeds: expected a non-empty list"),
    ({"seeds": [0, 0]}, "repeated seeds"),
    ({"eval_seed": 1000}, "1000-1099 are the shipped cards'"),
    ({"colour": 1}, "unknown key(s) colour"),
    ({"tasks": [{"name": "t", "env": "nonholo/Nope-v0", "action_modes": ["torque"]}]},
     "unknown env 'nonholo/Nope-v0'"),
    ({"tasks": [{"name": "t", "env": "nonholo/CraneTransport-v0", "action_modes": ["nu"]}]},
     "expected a non-empty list of torque, v, delta"),
    ({"tasks": [{"name": "t", "env": "nonholo/CraneTransport-v0", "action_modes": ["v"],
                 "controllers": ["lean"]}]}, "controller 'lean' has no"),
    ({"tasks": [{"name": "t", "env": "nonholo/CraneTransport-v0", "action_modes": ["v"],
                 "evaluate": [{"name": "c5", "scenario": "table5.1-case5"}]}]},
     "defined for the disk tasks"),
    ({"algorithms": [{"name": "dqn", "timesteps": 10}]}, "unknown algorithm 'dqn'"),
    ({"algorithms": [{"name": "ppo", "timesteps": -1}]}, "timesteps must be a positive"),
    ({"algorithms": [{"name": "ppo", "timesteps": {"crane": 10}}]},
     "timesteps per task must name each task once: track; got crane"),
    ({"algorithms": [{"name": "ppo", "timesteps": {"track": 0}}]}, "timesteps must be a positive"),
    ({"algorithms": [{"name": "ppo", "timesteps": 0}]},
     "timesteps must be a positive integer (or one per task), got 0"),
    ({"algorithms": [{"name": "sac", "timesteps": 10, "pretrain": {"teacher": "lean"}}]},
     "pretrain goes with ppo, not sac"),
    ({"algorithms": [{"name": "ppo", "timesteps": 10, "residual": "lean",
                      "pretrain": {"teacher": "lean"}}]}, "pretrain and residual exclude"),
    ({"algorithms": [{"name": "ppo", "timesteps": 10, "pretrain": {"teacher": "plan-lqr"}}]},
     "teacher 'plan-lqr' has no controller for task track"),
    ({"algorithms": [{"name": "ppo", "timesteps": 10, "pretrain": {"teacher": {"crane": "lean"}}}]},
     "teacher per task must name each task once: track; got crane"),
    ({"algorithms": [{"name": "ppo", "timesteps": 10,
                      "pretrain": {"teacher": "lean", "dagger": -1}}]},
     "dagger must be an integer >= 0, got -1"),
    ({"algorithms": [{"name": "ppo", "timesteps": 10, "pretrain": {"dagger": 1}}]},
     "pretrain: missing key(s) teacher"),
    ({"algorithms": [{"name": "ppo", "timesteps": 10, "tasks": ["crane"]}]},
     "tasks must be a non-empty list of distinct task names among track; got ['crane']"),
    ({"algorithms": [{"name": "ppo", "timesteps": 10, "tasks": []}]},
     "tasks must be a non-empty list"),
    ({"algorithms": [{"name": "ppo", "timesteps": 10}, {"name": "ppo", "timesteps": 20}]},
     "two algorithms with the same label (name, residual, teacher) on task track"),
    ({"algorithms": [{"name": "ppo", "timesteps": 10,
                      "pretrain": {"teacher": "lean", "net_arch": [64, 0]}}]},
     "net_arch must be a non-empty list of layer sizes > 0, got [64, 0]"),
    ({"algorithms": [{"name": "ppo", "timesteps": 10,
                      "pretrain": {"teacher": "lean", "lr_schedule": "step"}}]},
     "lr_schedule must be 'constant' or 'cosine', got 'step'"),
    ({"tasks": [{"name": "crane", "env": "nonholo/CraneTransport-v1",
                 "action_modes": ["torque", "delta"]}],
      "algorithms": [{"name": "ppo", "timesteps": 0, "pretrain": {"teacher": "plan-lqr"}}]},
     "teacher 'plan-lqr' does not act in task crane's torque mode (it acts in v, delta): "
     "give the entry action_modes: [delta]"),
    ({"tasks": [{"name": "crane", "env": "nonholo/CraneTransport-v1", "action_modes": ["torque"]}],
      "algorithms": [{"name": "ppo", "timesteps": 0, "pretrain": {"teacher": "plan-lqr"}}]},
     "(it acts in v, delta): the task runs in torque only"),
    ({"algorithms": [{"name": "ppo", "timesteps": 10, "action_modes": ["nu"]}]},
     "action_modes ['nu']: task track runs in torque only"),
    ({"algorithms": [{"name": "ppo", "timesteps": 10, "action_modes": []}]},
     "action_modes must be a non-empty list of distinct action modes, got []"),
    ({"algorithms": [{"name": "ppo", "timesteps": 10, "action_modes": "torque"}]},
     "action_modes must be a non-empty list"),
    ({"algorithms": [{"name": "ppo", "timesteps": 10, "model": "worst"}]},
     "model must be one of final, best, got 'worst'"),
    ({"algorithms": [{"name": "ppo", "timesteps": 0, "model": "best",
                      "pretrain": {"teacher": "lean"}}]},
     "model 'best' needs RL steps: a clone alone (timesteps 0) has no evaluations"),
])
def test_a_bad_spec_is_refused_naming_what_is_wrong(change, message):
    with pytest.raises(ValueError) as err:
        parse_spec(_spec(**change))
    assert message in str(err.value)
    assert "\n" not in str(err.value)


def test_cells_of_a_spec():
    spec = parse_spec(_spec(seeds=[0, 1, 2], algorithms=[
        {"name": "ppo", "timesteps": 100}, {"name": "ppo", "timesteps": 100,
                                             "residual": "lean"}]))
    ids = [c.id for c in spec.cells()]
    assert ids == [f"track/torque/{a}/seed{s}" for a in ("ppo", "ppo+lean") for s in (0, 1, 2)
                   ] + ["track/torque/random", "track/torque/lean"]
    assert spec.episode_seeds() == [7000, 7001]
    # a run starts the cheap reference cells first, then the learned ones in the spec's order
    assert [c.id for c in schedule(spec.cells())] == ids[-2:] + ids[:-2]
    # learned cells that only evaluate their kept models again go before those that train
    again = {"track/torque/ppo+lean/seed1"}
    assert [c.id for c in schedule(spec.cells(), again)] == (
        ids[-2:] + ["track/torque/ppo+lean/seed1"] + [i for i in ids[:-2] if i not in again])


def test_a_pretrained_algorithm_is_its_own_cells_and_leaves_the_others_definitions():
    plain = {"name": "ppo", "timesteps": 100}
    before = parse_spec(_spec(algorithms=[plain]))
    spec = parse_spec(_spec(algorithms=[plain, {**plain, "pretrain": {"teacher": "lean",
                                                                       "dagger": 1}}]))
    by_id = {c.id: c for c in spec.cells()}
    assert "track/torque/ppo-bc-lean/seed0" in by_id
    # adding a pretrained algorithm redoes no finished cell of the plain one
    assert (by_id["track/torque/ppo/seed0"].definition(spec)
            == before.cells()[0].definition(before))
    assert "pretrain" not in by_id["track/torque/ppo/seed0"].definition(spec)["algorithm"]
    bc = by_id["track/torque/ppo-bc-lean/seed0"].definition(spec)["algorithm"]["pretrain"]
    assert bc == {"teacher": "lean", "dagger": 1}
    per_task = parse_spec(_spec(algorithms=[{**plain, "pretrain": {"teacher": {"track": "lean"}}}]))
    assert per_task.algorithms[0].label == "ppo-bc"
    assert per_task.cells()[0].definition(per_task)["algorithm"]["pretrain"]["teacher"] == "lean"


def test_an_algorithm_may_run_on_some_tasks_only():
    crane = {"name": "crane", "env": "nonholo/CraneTransport-v1", "action_modes": ["delta"]}
    plain = {"name": "ppo", "timesteps": 100}
    tasks = [_spec()["tasks"][0], crane]
    spec = parse_spec(_spec(tasks=tasks, algorithms=[
        plain, {"name": "ppo", "timesteps": {"track": 50}, "tasks": ["track"],
                "pretrain": {"teacher": "lean"}}]))
    learned = [c.id for c in spec.cells() if c.kind == "learned"]
    assert learned == ["track/torque/ppo/seed0", "track/torque/ppo-bc-lean/seed0",
                       "crane/delta/ppo/seed0"]
    # lean has no crane version: refused only where the algorithm runs
    before = parse_spec(_spec(tasks=tasks, algorithms=[plain]))
    assert ([c.definition(spec) for c in spec.cells() if c.policy == "ppo"]
            == [c.definition(before) for c in before.cells() if c.policy == "ppo"])


def test_an_algorithm_may_run_in_some_action_modes_only():
    track = {**_spec()["tasks"][0], "action_modes": ["torque", "nu"]}
    plain = {"name": "ppo", "timesteps": 100}
    spec = parse_spec(_spec(tasks=[track], algorithms=[
        plain, {**plain, "pretrain": {"teacher": "lean"}, "action_modes": ["torque"]}]))
    learned = [c.id for c in spec.cells() if c.kind == "learned"]
    assert learned == ["track/torque/ppo/seed0", "track/torque/ppo-bc-lean/seed0",
                       "track/nu/ppo/seed0"]
    # the restriction is not part of a cell's definition: adding it redoes no cell
    both = parse_spec(_spec(tasks=[track], algorithms=[
        plain, {**plain, "pretrain": {"teacher": "lean"}}]))
    by_id = {c.id: c for c in both.cells()}
    for cell in spec.cells():
        assert cell.definition(spec) == by_id[cell.id].definition(both)
    # one label twice on a task, in other modes each: one cell folder per mode
    split = parse_spec(_spec(tasks=[track], algorithms=[
        {**plain, "action_modes": ["torque"]},
        {**plain, "action_modes": ["nu"], "hyperparams": {"n_epochs": 5}}]))
    cells = {c.id: c for c in split.cells() if c.kind == "learned"}
    assert list(cells) == ["track/torque/ppo/seed0", "track/nu/ppo/seed0"]
    assert cells["track/nu/ppo/seed0"].algorithm.hyperparams == {"n_epochs": 5}
    # the stored spec (DIR/spec.json) reads back, with or without the key
    assert type(spec).from_dict(json.loads(json.dumps(spec.to_dict()))) == spec
    old = json.loads(json.dumps(both.to_dict()))
    for a in old["algorithms"]:
        del a["action_modes"]
    assert type(both).from_dict(old) == both


def test_one_label_may_run_with_other_options_on_other_tasks():
    crane = {"name": "crane", "env": "nonholo/CraneTransport-v1", "action_modes": ["delta"]}
    tasks = [_spec()["tasks"][0], crane]
    split = parse_spec(_spec(tasks=tasks, algorithms=[
        {"name": "ppo", "timesteps": 100, "tasks": ["track"]},
        {"name": "ppo", "timesteps": 100, "tasks": ["crane"], "hyperparams": {"n_epochs": 5}}]))
    by_id = {c.id: c for c in split.cells() if c.kind == "learned"}
    assert list(by_id) == ["track/torque/ppo/seed0", "crane/delta/ppo/seed0"]
    assert by_id["crane/delta/ppo/seed0"].algorithm.hyperparams == {"n_epochs": 5}
    # the track cell's definition is the one of a single entry on both tasks
    joint = parse_spec(_spec(tasks=tasks, algorithms=[{"name": "ppo", "timesteps": 100}]))
    assert (by_id["track/torque/ppo/seed0"].definition(split)
            == joint.cells()[0].definition(joint))


def test_a_pretrained_cell_trains_from_its_clone(tmp_path):
    from agents.benchmark.run import run_cell

    spec = parse_spec(_spec(algorithms=[{
        "name": "ppo", "timesteps": 256, "hyperparams": {**TINY_PPO, "gamma": 0.98},
        "eval_freq": 256,
        "eval_episodes": 1, "checkpoint_freq": 256,
        "pretrain": {"teacher": "lean", "episodes": 1, "epochs": 2, "value_episodes": 1}}]))
    cell = spec.cells()[0]
    result = run_cell(spec, cell, tmp_path)
    here = cell_dir(tmp_path, cell)
    clone = json.loads((here / "clone" / "run.json").read_text())
    run = json.loads((here / "run" / "run.json").read_text())
    assert clone["teacher"] == "lean" and clone["seed"] == 0 and clone["value_fit"]["episodes"] == 1
    assert clone["value_fit"]["gamma"] == 0.98  # the run's discount, not ppo.yml's
    assert run["hyperparams"]["gamma"] == 0.98
    assert run["pretrained"].startswith(str(here / "clone"))
    assert run["pretrained_training"] == "behaviour cloning of 'lean'"
    assert run["timesteps"] == 256 and result["episodes"] == 4


def test_a_clone_alone_is_a_cell_evaluated_without_rl_steps(tmp_path):
    from agents.benchmark.run import run_cell
    from agents.policies import load_policy

    pretrain = {"teacher": "lean", "episodes": 1, "epochs": 2, "value_episodes": 1}
    spec = parse_spec(_spec(algorithms=[
        {"name": "ppo", "timesteps": 0, "pretrain": pretrain},
        {"name": "ppo", "timesteps": 128, "hyperparams": TINY_PPO, "pretrain": pretrain,
         "eval_freq": 128, "eval_episodes": 1, "checkpoint_freq": 128}]))
    assert spec.algorithms[0].label == "bc-lean" and spec.algorithms[0].clone_only
    assert spec.algorithms[1].label == "ppo-bc-lean" and not spec.algorithms[1].clone_only
    cell, ppo_cell = spec.cells()[:2]
    assert cell.id == "track/torque/bc-lean/seed0"
    assert cell.definition(spec)["algorithm"]["timesteps"] == 0
    result = run_cell(spec, cell, tmp_path)
    here = cell_dir(tmp_path, cell)
    assert not (here / "run").exists()  # no PPO run
    assert result["timesteps"] == 0 and result["episodes"] == 4
    # the episodes are the clone's: its deterministic policy gives the same first return
    import gymnasium as gym

    from agents.benchmark.run import eval_env_kwargs
    from agents.compare import evaluate

    env = gym.make(cell.task.env, **eval_env_kwargs(cell, cell.task.evaluate[0]))
    policy = load_policy(str(here / "clone" / "nonholo-DiskTrack-v0.zip"), env)
    first = evaluate(policy, env, [7000], record_traces=False)[0]
    rows = [json.loads(line) for line in (here / "episodes.jsonl").read_text().splitlines()]
    assert rows[0]["episode_seed"] == 7000 and rows[0]["return"] == pytest.approx(first.ret)
    # PPO from a clone of the same definition starts from a copy of it, not a new one
    run_cell(spec, ppo_cell, tmp_path)
    copied = cell_dir(tmp_path, ppo_cell) / "clone"
    assert ((copied / "run.json").read_text() == (here / "clone" / "run.json").read_text())
    assert json.loads((copied / "run.json").read_text())["command"].endswith(
        f"(cell {cell.id}, clone)")
    run = json.loads((cell_dir(tmp_path, ppo_cell) / "run" / "run.json").read_text())
    assert run["pretrained"].startswith(str(copied)) and run["timesteps"] == 128
    # the clone alone ships from its clone folder, with its own cells' figures; the PPO
    # cell's copy of the clone is not that cell's agent
    from agents.benchmark.report import agent_figures
    from agents.zoo import ship

    (tmp_path / "spec.json").write_text(json.dumps(spec.to_dict()))
    figures = agent_figures(tmp_path, here / "clone", reps=50)
    assert figures["agent"] == "bc-lean/torque" and figures["seeds"] == [0]
    assert [c.split()[1] for c in figures["commands"]] == ["imitate"]
    assert figures["evaluations"]["circle"]["per_seed"] == [np.mean(
        [r["success"] for r in rows if r["eval"] == "circle"])]
    with pytest.raises(ValueError, match="is not the run of a finished learned cell"):
        agent_figures(tmp_path, copied, reps=50)
    card = ship(here / "clone", "clone-agent", episodes=1, zoo_dir=tmp_path / "zoo",
                benchmark=tmp_path).read_text()
    assert "agent `bc-lean/torque`, cell `track/torque/bc-lean/seed0`" in card
    assert "env steps each" not in card  # no RL steps
    # a per-task budget of 0 must be every task's
    crane = {"name": "crane", "env": "nonholo/CraneTransport-v1", "action_modes": ["delta"]}
    with pytest.raises(ValueError, match="timesteps 0 .the clone alone. must be every task's"):
        parse_spec(_spec(tasks=[_spec()["tasks"][0], crane], algorithms=[{
            "name": "ppo", "timesteps": {"track": 0, "crane": 10},
            "pretrain": {"teacher": {"track": "lean", "crane": "plan-lqr"}}}]))


def test_a_new_evaluation_set_evaluates_the_kept_model_and_only_the_new_set(tmp_path,
                                                                           monkeypatch):
    """A cell whose definition changed in its evaluation alone keeps its trained model and
    the episodes of its unchanged sets; a change of what it trains on redoes it."""
    import agents.compare
    from agents.benchmark.run import run_cell, stored_change, training_definition

    algos = [{"name": "ppo", "timesteps": 128, "hyperparams": TINY_PPO, "eval_freq": 128,
              "eval_episodes": 1, "checkpoint_freq": 128}]
    spec = parse_spec(_spec(algorithms=algos))
    cell = spec.cells()[0]
    run_cell(spec, cell, tmp_path)
    here = cell_dir(tmp_path, cell)
    model = here / "run" / "nonholo-DiskTrack-v0.zip"
    before = model.read_bytes(), model.stat().st_mtime_ns
    rows = (here / "episodes.jsonl").read_text().splitlines()
    task = _spec()["tasks"][0]
    task["evaluate"] = [*task["evaluate"], {"name": "case5", "scenario": "table5.1-case5"}]
    wider = parse_spec(_spec(tasks=[task], algorithms=algos))
    new = wider.cells()[0]
    assert new.id == cell.id and new.definition(wider) != cell.definition(spec)
    assert training_definition(new.definition(wider)) == training_definition(
        cell.definition(spec))
    assert stored_change(here, cell.definition(spec)) is None
    assert stored_change(here, new.definition(wider)) == "evaluation"
    assert stored_change(tmp_path / "absent", new.definition(wider)) is None
    evaluated = []
    real = agents.compare.evaluate

    def counting(policy, env, seeds, **kw):
        evaluated.append(env.unwrapped.base_params.a)
        return real(policy, env, seeds, **kw)

    monkeypatch.setattr(agents.compare, "evaluate", counting)
    result = run_cell(wider, new, tmp_path)
    assert evaluated == [pytest.approx(0.36)]  # the new set only (case 5's disk radius)
    assert (model.read_bytes(), model.stat().st_mtime_ns) == before  # not trained again
    again = (here / "episodes.jsonl").read_text().splitlines()
    assert again[:len(rows)] == rows and len(again) == len(rows) + 2
    assert result["episodes"] == 6 and json.loads(again[-1])["eval"] == "case5"
    assert json.loads((here / "definition.json").read_text()) == new.definition(wider)
    # what the cell trains on changed: redone from scratch, and so reported, whatever an
    # older result.json of the folder says (the folder's definition.json decides both)
    task["env_kwargs"] = {"episode_seconds": 0.5}
    other = parse_spec(_spec(tasks=[task], algorithms=algos))
    assert stored_change(here, other.cells()[0].definition(other)) == "training"
    (here / "result.json").write_text(json.dumps(
        {**result, "definition": other.cells()[0].definition(other)}))
    assert stored_change(here, other.cells()[0].definition(other)) == "training"
    (here / "result.json").unlink()
    run_cell(other, other.cells()[0], tmp_path)
    assert model.stat().st_mtime_ns != before[1]
    assert json.loads((here / "run" / "run.json").read_text())["env_kwargs"][
        "episode_seconds"] == 0.5


def test_model_best_evaluates_the_runs_best_model_on_every_set_without_training(
        tmp_path, monkeypatch):
    """``model: best`` is an evaluation choice: the kept run's best_model.zip is evaluated
    on every set again (none of the final model's episodes kept), the run is not redone;
    the default leaves the definitions of cells stored before the key as they were."""
    import agents.policies
    from agents.benchmark.run import run_cell, stored_change

    algos = [{"name": "ppo", "timesteps": 256, "hyperparams": TINY_PPO, "eval_freq": 128,
              "eval_episodes": 1, "checkpoint_freq": 128}]
    spec = parse_spec(_spec(algorithms=algos))
    cell = spec.cells()[0]
    assert "model" not in cell.definition(spec)["algorithm"]
    run_cell(spec, cell, tmp_path)
    here = cell_dir(tmp_path, cell)
    model = here / "run" / "nonholo-DiskTrack-v0.zip"
    before = model.stat().st_mtime_ns
    best = parse_spec(_spec(algorithms=[{**algos[0], "model": "best"}]))
    new = best.cells()[0]
    assert new.id == cell.id and new.definition(best)["algorithm"]["model"] == "best"
    assert stored_change(here, new.definition(best)) == "evaluation"
    loaded = []
    real = agents.policies.load_policy

    def recording(spec_or_path, env, *args, **kw):
        loaded.append(Path(spec_or_path).name)
        return real(spec_or_path, env, *args, **kw)

    monkeypatch.setattr(agents.policies, "load_policy", recording)
    result = run_cell(best, new, tmp_path)
    assert loaded == ["best_model.zip", "best_model.zip"]  # both sets, again
    assert result["model"] == "best" and result["episodes"] == 4
    assert model.stat().st_mtime_ns == before  # not trained again
    (here / "run" / "best_model.zip").unlink()
    (here / "result.json").unlink()
    with pytest.raises(ValueError, match="holds no best_model.zip"):
        run_cell(best, new, tmp_path)


def test_a_budget_per_task_is_each_cells_and_only_its_definition():
    crane = {"name": "crane", "env": "nonholo/CraneTransport-v1", "action_modes": ["delta"]}
    tasks = [_spec()["tasks"][0], crane]

    def cells(budget):
        spec = parse_spec(_spec(tasks=tasks, algorithms=[{"name": "ppo", "timesteps": budget}]))
        return spec, {c.id: c for c in spec.cells() if c.kind == "learned"}

    spec, by_id = cells({"track": 300, "crane": 200})
    assert spec.algorithms[0].budget("track") == 300 and spec.algorithms[0].budget("crane") == 200
    track, crane_cell = by_id["track/torque/ppo/seed0"], by_id["crane/delta/ppo/seed0"]
    assert track.definition(spec)["algorithm"]["timesteps"] == 300
    spec2, by_id2 = cells({"track": 300, "crane": 999})  # another task's budget changed
    assert by_id2["track/torque/ppo/seed0"].definition(spec2) == track.definition(spec)
    assert by_id2["crane/delta/ppo/seed0"].definition(spec2) != crane_cell.definition(spec)
    spec3, by_id3 = cells(300)  # one budget for all: the same definition as 300 per task
    assert by_id3["track/torque/ppo/seed0"].definition(spec3) == track.definition(spec)


def _complete_checkpoint(run: Path) -> bool:
    """Whether ``run`` holds a checkpoint a resume can load: its model and, saved after it,
    its statistics (a worker killed between the two leaves a checkpoint that is skipped)."""
    import pickle

    for stats in run.glob("rl_model_vecnormalize_*_steps.pkl"):
        try:
            with open(stats, "rb") as f:
                pickle.load(f)
        except Exception:  # noqa: BLE001 - still being written
            continue
        return True
    return False


def _wait_for(predicate, timeout: float, proc: subprocess.Popen) -> None:
    t0 = time.time()
    while not predicate():
        if proc.poll() is not None:
            raise AssertionError(f"the benchmark ended early: {proc.communicate()}")
        if time.time() - t0 > timeout:
            proc.kill()
            raise AssertionError(f"timed out: {proc.communicate()}")
        time.sleep(0.2)


def test_benchmark_runs_on_ray_resumes_a_killed_worker_and_never_redoes_a_cell(tmp_path):
    """A learned cell, the random policy and an analytic controller on a local Ray: the
    learned cell's worker is SIGKILLed after its first checkpoint, Ray retries the cell and
    the retry resumes the run from that checkpoint; a second run of the command redoes
    nothing; the report is written from the episodes."""
    spec = _spec()
    spec["algorithms"][0]["timesteps"] = 6000
    path = tmp_path / "spec.yml"
    path.write_text(yaml.safe_dump(spec))
    out = tmp_path / "bench"
    code = "import sys; from nonholo_envs.cli import main; sys.exit(main(sys.argv[1:]))"
    cmd = [sys.executable, "-c", code, "benchmark", "run", str(path), "--out", str(out)]
    proc = subprocess.Popen(cmd, cwd=ROOT, text=True, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE)
    learned = out / "cells" / "track" / "torque" / "ppo" / "seed0"
    run = learned / "run"
    _wait_for(lambda: _complete_checkpoint(run) and (learned / "worker.pid").is_file(), 600,
              proc)
    os.kill(int((learned / "worker.pid").read_text()), signal.SIGKILL)
    stdout, stderr = proc.communicate(timeout=600)
    assert proc.returncode == 0, stderr
    assert "benchmark complete" in stdout
    record = json.loads((run / "run.json").read_text())
    assert record["status"] == "finished" and record["timesteps"] >= 6000
    assert record["resumed_from"], "the retried cell started again instead of resuming"
    cells = ["track/torque/ppo/seed0", "track/torque/random", "track/torque/lean"]
    results = {c: out / "cells" / c / "result.json" for c in cells}
    assert all(p.is_file() for p in results.values())
    stamps = {c: p.stat().st_mtime_ns for c, p in results.items()}
    for c in cells:
        rows = [json.loads(x) for x in (out / "cells" / c / "episodes.jsonl").read_text()
                .splitlines()]
        assert [(r["eval"], r["episode_seed"]) for r in rows] == [
            ("circle", 7000), ("circle", 7001), ("line", 7000), ("line", 7001)]
        assert [(r["reference"], r["scenario"]) for r in rows] == [
            ("circle", "nominal")] * 2 + [("line", "nominal")] * 2
        assert all({"tracking_rmse", "final_error", "peak_rotor_speed", "cost"} <= set(r)
                   for r in rows)
        assert all(isinstance(r["success"], bool) and np.isfinite(r["return"]) for r in rows)
    again = subprocess.run(cmd, cwd=ROOT, text=True, capture_output=True, timeout=300)
    assert again.returncode == 0, again.stderr
    assert "3 cells, 3 already done, 0 to run" in again.stderr
    assert {c: p.stat().st_mtime_ns for c, p in results.items()} == stamps
    # more episodes change every cell's definition: the finished cells are redone
    grown = tmp_path / "grown.yml"
    spec["episodes"] = 3
    grown.write_text(yaml.safe_dump(spec))
    from agents.benchmark import load_spec
    from agents.benchmark.run import is_done

    assert not any(is_done(out, c, load_spec(grown)) for c in load_spec(grown).cells())
    assert all(is_done(out, c, load_spec(path)) for c in load_spec(path).cells())
    dest = report(out, reps=200)
    body = (dest / "report.md").read_text()
    assert "| ppo/torque | 1 | 2 |" in body and "lean (torque, analytic)" in body
    assert (dest / "performance_profiles.png").is_file()


def _fake_cell(out: Path, cell: str, kind: str, policy: str, mode: str, seed, scores):
    """A finished cell whose episodes have the given (eval set, success list, return)."""
    here = out / "cells" / cell
    here.mkdir(parents=True)
    task = cell.split("/")[0]
    rows = []
    for evalset, successes, ret in scores:
        for k, s in enumerate(successes):
            rows.append({"cell": cell, "kind": kind, "task": task, "env": "nonholo/DiskTrack-v0",
                         "eval": evalset, "action_mode": mode, "policy": policy,
                         "train_seed": seed, "episode_seed": 7000 + k, "success": bool(s),
                         "return": float(ret), "steps": 10, "termination": None})
    (here / "episodes.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    (here / "result.json").write_text(json.dumps({"cell": cell, "kind": kind, "task": task,
                                                  "policy": policy, "action_mode": mode}))


def test_report_statistics_are_rliables_on_a_fixed_record(tmp_path):
    from rliable import library as rly
    from rliable import metrics

    rng = np.random.default_rng(3)
    success = {"ppo": rng.random((5, 2)), "sac": rng.random((5, 2))}
    out = tmp_path / "bench"
    for algo, table in success.items():
        for seed in range(5):
            k = [round(10 * table[seed, j]) for j in range(2)]
            scores = [(e, [1] * k[j] + [0] * (10 - k[j]), 100 + 50 * table[seed, j])
                      for j, e in enumerate(("a", "b"))]
            _fake_cell(out, f"t/torque/{algo}/seed{seed}", "learned", algo, "torque", seed,
                       scores)
    _fake_cell(out, "t/torque/random", "random", "random", "torque", None,
               [("a", [0] * 10, 100.0), ("b", [0] * 10, 100.0)])
    _fake_cell(out, "t/torque/lean", "analytic", "lean", "torque", None,
               [("a", [1] * 9 + [0], 150.0), ("b", [1] * 8 + [0] * 2, 150.0)])
    (out / "report").mkdir(parents=True)
    (out / "report" / "curves_gone.png").write_bytes(b"a task no longer run")
    dest = report(out, reps=REPS)
    assert not (dest / "curves_gone.png").exists()  # an earlier report's figure: removed
    assert (dest / "aggregate_success.png").is_file()
    got = json.loads((dest / "report.json").read_text())
    rounded = {a: np.round(10 * t) / 10 for a, t in success.items()}
    np.random.seed(0)  # rliable 1.2 draws from np.random (report.seeded)
    points, cis = rly.get_interval_estimates({f"{a}/torque": t for a, t in rounded.items()},
                                             _aggregate, reps=REPS)
    for a in success:
        agg = got["agents"][f"{a}/torque"]["success_aggregates"]
        assert agg["IQM"]["point"] == pytest.approx(metrics.aggregate_iqm(rounded[a]))
        for i, name in enumerate(("Median", "IQM", "Mean", "Optimality Gap")):
            assert agg[name]["point"] == pytest.approx(points[f"{a}/torque"][i])
            assert agg[name]["ci"] == pytest.approx(list(cis[f"{a}/torque"][:, i]))
        # the normalised return: random 100 -> 0, the best analytic 150 -> 1
        ret = np.array(got["agents"][f"{a}/torque"]["return"])
        np.testing.assert_allclose(ret, success[a], atol=1e-12)
    lean = got["analytic"]["t/a"]["lean"]
    assert lean["success"] == 0.9 and lean["success_ci"] == pytest.approx(list(wilson(9, 10)))
    prob = got["probability_of_improvement"]["ppo/torque > sac/torque"]
    np.random.seed(0)
    p, ci = rly.get_interval_estimates(
        {"x": (rounded["ppo"], rounded["sac"])}, metrics.probability_of_improvement, reps=REPS)
    assert prob["probability"] == pytest.approx(float(p["x"]))
    assert prob["ci"] == pytest.approx([float(c) for c in np.ravel(ci["x"])])
    assert score_matrices([])["success"] == {}


def test_report_leaves_out_cells_the_stored_spec_defines_otherwise(tmp_path):
    from agents.benchmark.report import current_results, read_episodes

    spec = parse_spec(_spec(seeds=[0, 1]))
    out = tmp_path / "bench"
    for cell in spec.cells():
        _fake_cell(out, cell.id, cell.kind, cell.policy, cell.action_mode, cell.seed,
                   [("circle", [1, 0], 1.0)])
        record = json.loads((out / "cells" / cell.id / "result.json").read_text())
        stale = cell.id == "track/torque/ppo/seed1"  # finished under an older definition
        record["definition"] = {"old": True} if stale else cell.definition(spec)
        (out / "cells" / cell.id / "result.json").write_text(json.dumps(record))
    _fake_cell(out, "track/torque/sac/seed0", "learned", "sac", "torque", 0,
               [("circle", [1, 1], 1.0)])  # not in the spec
    every = read_episodes(out)  # without spec.json: every finished cell
    assert {r["cell"] for r in every} >= {"track/torque/ppo/seed1", "track/torque/sac/seed0"}
    (out / "spec.json").write_text(json.dumps(spec.to_dict()))
    kept, left_out = current_results(out)
    assert sorted(left_out) == ["track/torque/ppo/seed1", "track/torque/sac/seed0"]
    assert len(kept) == len(spec.cells()) - 1
    assert {r["cell"] for r in read_episodes(out)} == {c.id for c in spec.cells()} - {
        "track/torque/ppo/seed1"}
    dest = report(out, reps=50)
    assert json.loads((dest / "report.json").read_text())["left_out"] == left_out
    assert "Left out: 2 stored cell(s)" in (dest / "report.md").read_text()
    # the headline: the first evaluation set of each task, every agent and controller
    headline = (dest / "headline.md").read_text().splitlines()
    assert headline[2:] == [
        "| track/circle | ppo (torque) | 1 | IQM 0.50 [0.50, 0.50] | 0.50 |",
        "| track/circle | lean (torque, analytic) | - | 0.50 [0.09, 0.91] | - |"]
    assert "\n".join(headline) in (dest / "report.md").read_text()


def test_learned_runs_are_paired_with_the_best_analytic_controller_episode_by_episode():
    from agents.benchmark.report import against_analytic, against_analytic_lines

    def rows(kind, policy, seed, successes, errors, evalset="circle"):
        return [{"cell": "c", "kind": kind, "task": "track", "env": "nonholo/DiskTrack-v2",
                 "eval": evalset, "action_mode": "torque", "policy": policy,
                 "train_seed": seed, "episode_seed": 7000 + k, "success": bool(s),
                 "return": 1.0, "steps": 10, "termination": None, "tracking_rmse": err}
                for k, (s, err) in enumerate(zip(successes, errors))]

    n = 20
    base = np.linspace(0.1, 0.3, n)
    record = (rows("analytic", "lean", None, [1] * 10 + [0] * 10, base)
              + rows("analytic", "thesis", None, [0] * n, base + 5)  # not the best
              + rows("random", "random", None, [0] * n, base + 9)
              # seed 0: every episode, error 0.05 lower; seed 1: lower but 90% success;
              # seed 2: all succeed, error the same up to noise of both signs
              + rows("learned", "ppo", 0, [1] * n, base - 0.05)
              + rows("learned", "ppo", 1, [1] * 18 + [0] * 2, base - 0.05)
              + rows("learned", "ppo", 2, [1] * n, base + 0.01 * (-1) ** np.arange(n))
              + rows("learned", "ppo", 3, [1] * n, base - 0.05, evalset="other"))
    got = against_analytic(record)
    assert set(got) == {"track/circle"}  # "other" has no analytic controller
    e = got["track/circle"]
    assert (e["reference"], e["reference_success"], e["metric"]) == ("lean", 0.5,
                                                                     "tracking_rmse")
    assert e["reference_median"] == pytest.approx(np.median(base))
    a = e["agents"]["ppo/torque"]
    assert a["seeds"] == [0, 1, 2] and a["success"] == [1.0, 0.9, 1.0]
    assert a["median_difference"][:2] == pytest.approx([-0.05, -0.05])
    assert a["ci"][0] == pytest.approx([-0.05, -0.05])  # every pair the same difference
    lo, hi = a["ci"][2]
    assert lo < 0 < hi
    assert a["beyond"] == [True, False, False]
    text = "\n".join(against_analytic_lines(got))
    assert "| track/circle | lean (torque): 0.50, tracking_rmse 0.2 | ppo/torque |" in text
    assert text.rstrip().endswith("| 1 of 3 |")
    assert against_analytic_lines({}) == []
    # rows without the task's error (an older record) are left out, not an error
    assert against_analytic([{k: v for k, v in r.items() if k != "tracking_rmse"}
                             for r in record]) == {}


def test_wilson_interval():
    lo, hi = wilson(50, 50)
    assert hi == 1.0 and 0.92 < lo < 0.94  # 95% Wilson bound of 50/50
    assert wilson(0, 10)[0] == 0.0


def test_benchmark_extra_pins_what_rliable_needs():
    """rliable 1.2 needs pandas < 3 and arch < 8 (see pyproject.toml): the pins are in the
    extra, and with what is installed rliable bootstraps with its default random_state."""
    import arch
    import pandas
    import tomllib
    from rliable import library as rly
    from rliable import metrics

    extra = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"][
        "optional-dependencies"]["benchmark"]
    assert "pandas<3" in extra and "arch<8" in extra
    assert int(pandas.__version__.split(".")[0]) < 3 and int(arch.__version__.split(".")[0]) < 8
    point, ci = rly.get_interval_estimates({"a": np.linspace(0, 1, 10)[:, None]},
                                           lambda x: np.array([metrics.aggregate_iqm(x)]),
                                           reps=100)
    assert ci["a"][0, 0] <= point["a"][0] <= ci["a"][1, 0]


def test_resumable_model_skips_a_torn_checkpoint(tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    (run / "run.json").write_text(json.dumps({"env_id": "nonholo/DiskTrack-v0",
                                              "normalize": False, "timesteps": 0}))
    assert resumable_model(run) is None
    import zipfile

    with zipfile.ZipFile(run / "rl_model_128_steps.zip", "w") as z:
        z.writestr("data", "ok")
    (run / "rl_model_256_steps.zip").write_bytes(b"PK\x03\x04 torn")
    assert resumable_model(run) == run / "rl_model_128_steps.zip"
    # a normalising run: a complete model whose statistics were torn mid-write is skipped
    import pickle

    (run / "run.json").write_text(json.dumps({"env_id": "nonholo/DiskTrack-v0",
                                              "normalize": True, "timesteps": 0}))
    with zipfile.ZipFile(run / "rl_model_384_steps.zip", "w") as z:
        z.writestr("data", "ok")
    (run / "rl_model_vecnormalize_384_steps.pkl").write_bytes(pickle.dumps({"obs": 1})[:5])
    assert resumable_model(run) is None  # the 128-step model has no statistics at all
    (run / "rl_model_vecnormalize_128_steps.pkl").write_bytes(pickle.dumps({"obs": 1}))
    assert resumable_model(run) == run / "rl_model_128_steps.zip"
    assert cell_dir(tmp_path, parse_spec(_spec()).cells()[0]) == (
        tmp_path / "cells" / "track" / "torque" / "ppo" / "seed0")


def test_the_default_spec_is_held_out_and_over_five_seeds():
    from agents.benchmark import load_spec

    spec = load_spec(ROOT / "agents" / "benchmark" / "default.yml")
    assert len(spec.seeds) >= 5
    assert min(spec.episode_seeds()) >= 7000  # not the cards' 1000-1099 nor training's
    assert {t.env for t in spec.tasks} == {"nonholo/DiskTrack-v2",
                                           "nonholo/DiskPointToPoint-v1",
                                           "nonholo/CraneTransport-v1"}
    assert {a.label for a in spec.algorithms} == {"ppo", "ppo-bc-lean", "ppo-bc-lean-replan",
                                                  "bc-lean", "bc-plan-lqr", "sac"}
    # of the crane's torque and delta modes plan-lqr acts in delta: its clone's cells
    assert [c.id for c in spec.cells() if c.policy == "bc-plan-lqr"] == [
        f"crane/delta/bc-plan-lqr/seed{s}" for s in spec.seeds]
    track = next(t for t in spec.tasks if t.env == "nonholo/DiskTrack-v2")
    import gymnasium as gym

    trained_on = track.env_kwargs.get("reference", gym.spec(track.env).kwargs["reference"])
    assert trained_on == "moderate_turns"
    assert track.evaluate[0].name == trained_on and not track.evaluate[0].env_kwargs
    assert any(e.env_kwargs.get("reference", trained_on) != trained_on for e in track.evaluate)


def test_the_randomised_spec_evaluates_the_plants_it_did_not_train_on():
    """Trained with the disk radius randomised, evaluated without it: on the circle's own
    plant, under Table 5.1 cases 5 and 6 (the plant alone off nominal) and disturbed, and on
    the references it was not trained on."""
    import gymnasium as gym

    from agents.benchmark import load_spec
    from agents.benchmark.run import eval_env_kwargs

    spec = load_spec(ROOT / "agents" / "benchmark" / "randomised.yml")
    assert len(spec.seeds) >= 5 and min(spec.episode_seeds()) >= 7000
    (task,) = spec.tasks
    assert task.env_kwargs["randomize"] == {"a": 0.12}
    learned = next(c for c in spec.cells() if c.kind == "learned")
    seen = {}
    for evalset in task.evaluate:
        base = gym.make(task.env, **eval_env_kwargs(learned, evalset)).unwrapped
        base.reset(seed=7000)
        seen[evalset.name] = (base.reference_spec, evalset.scenario, base.plant.params.a)
    assert seen == {"circle": ("circle", "nominal", 0.4),
                    "circle_case5": ("circle", "table5.1-case5", 0.36),
                    "circle_case6": ("circle", "table5.1-case6", 0.44),
                    "circle_disturbed": ("circle", "disturbed", 0.4),
                    "moderate_turns": ("moderate_turns", "nominal", 0.4),
                    "moderate_case5": ("moderate_turns", "table5.1-case5", 0.36)}


def _free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_benchmark_joins_a_running_ray_cluster(tmp_path):
    """``--address HOST:PORT``: a cluster started with ``ray start --head`` (on this
    machine's loopback) runs the cells, and without ``--address`` the benchmark still starts a
    Ray of its own beside it (``ray.init()`` alone would join the running cluster and refuse
    ``num_cpus``); the head is stopped by its own process group, never by ``ray stop`` (which
    would stop every Ray on the machine)."""
    ray_cli = str(Path(sys.executable).parent / "ray")
    port = _free_port()
    env = {**os.environ, "PYTHONPATH": str(ROOT), "RAY_USAGE_STATS_ENABLED": "0"}
    log = open(tmp_path / "head.log", "w")  # closed in the finally below
    head = subprocess.Popen([ray_cli, "start", "--head", "--block", f"--port={port}",
                             "--node-ip-address=127.0.0.1", "--num-cpus=2",
                             "--include-dashboard=false", "--disable-usage-stats"],
                            env=env, stdout=log, stderr=subprocess.STDOUT,
                            start_new_session=True)
    try:
        t0 = time.time()
        while subprocess.run([ray_cli, "status", f"--address=127.0.0.1:{port}"], env=env,
                             capture_output=True).returncode != 0:
            assert head.poll() is None, (tmp_path / "head.log").read_text()[-3000:]
            assert time.time() - t0 < 120, "the Ray head did not come up"
            time.sleep(1)
        spec = _spec()
        path = tmp_path / "spec.yml"
        path.write_text(yaml.safe_dump(spec))
        out = tmp_path / "bench"
        code = "import sys; from nonholo_envs.cli import main; sys.exit(main(sys.argv[1:]))"
        done = subprocess.run([sys.executable, "-c", code, "benchmark", "run", str(path),
                               "--out", str(out), "--address", f"127.0.0.1:{port}"],
                              cwd=ROOT, env=env, text=True, capture_output=True, timeout=600)
        assert done.returncode == 0, done.stderr[-3000:]
        assert "benchmark complete" in done.stdout
        for cell in ("track/torque/ppo/seed0", "track/torque/random", "track/torque/lean"):
            assert (out / "cells" / cell / "result.json").is_file(), cell
        # without --address the benchmark starts its own Ray, not joining the running one
        local = subprocess.run([sys.executable, "-c", code, "benchmark", "run", str(path),
                                "--out", str(tmp_path / "local")], cwd=ROOT, env=env,
                               text=True, capture_output=True, timeout=600)
        assert local.returncode == 0, local.stderr[-3000:]
    finally:
        os.killpg(head.pid, signal.SIGTERM)
        try:
            head.wait(timeout=60)
        except subprocess.TimeoutExpired:
            os.killpg(head.pid, signal.SIGKILL)
        log.close()


def test_the_recipe_file_is_part_of_a_cells_definition(tmp_path, monkeypatch):
    import agents.train
    from agents.benchmark.run import adopt_recorded_recipes, is_done

    spec = parse_spec(_spec())
    cell = spec.cells()[0]
    current = cell.definition(spec)
    recipe = agents.train.load_hyperparams("ppo", "nonholo/DiskTrack-v0")
    assert current["algorithm"]["recipe"] == json.loads(json.dumps(recipe))
    # an edit of agents/hyperparams/ppo.yml changes the definition (the cell is redone)
    table = yaml.safe_load((agents.train.HYPERPARAMS_DIR / "ppo.yml").read_text())
    table["nonholo/DiskTrack-v0"]["n_epochs"] = 99
    (tmp_path / "conf").mkdir()
    (tmp_path / "conf" / "ppo.yml").write_text(yaml.safe_dump(table))
    with monkeypatch.context() as m:
        m.setattr(agents.train, "HYPERPARAMS_DIR", tmp_path / "conf")
        assert cell.definition(spec) != current

    # a cell stored before the recipe entered the definition: kept only when its run
    # recorded the hyperparameters the recipe and the spec's overrides give
    legacy = json.loads(json.dumps(current))
    del legacy["algorithm"]["recipe"]
    ran = {**json.loads(json.dumps(recipe)), **{k: v for k, v in TINY_PPO.items()
                                                 if k != "n_envs"}}
    for out, recorded, kept in ((tmp_path / "same", ran, True),
                                (tmp_path / "other", {**ran, "n_epochs": 7}, False)):
        here = cell_dir(out, cell)
        (here / "run").mkdir(parents=True)
        (here / "definition.json").write_text(json.dumps(legacy))
        (here / "result.json").write_text(json.dumps({"definition": legacy}))
        (here / "run" / "run.json").write_text(json.dumps({"hyperparams": recorded}))
        assert not is_done(out, cell, spec)
        assert adopt_recorded_recipes(out, spec.cells(), spec) == ([cell.id] if kept else [])
        assert is_done(out, cell, spec) is kept
        assert (json.loads((here / "definition.json").read_text()) == current) is kept


def test_a_cells_commands_train_what_the_benchmark_trains(tmp_path, monkeypatch):
    """`cell_commands` run through the command line call imitate and train with the
    arguments the benchmark itself passes them for that cell."""
    import inspect
    import shlex

    import agents.imitation
    import agents.train
    from agents.benchmark.run import _train_cell, cell_commands
    from nonholo_envs.cli import main

    calls: list[tuple[str, dict]] = []

    def fake(kind, func):
        defaults = {k: p.default for k, p in inspect.signature(func).parameters.items()
                    if p.default is not inspect.Parameter.empty}

        def record(env, *args, **kwargs):
            out = Path(kwargs.pop("out", None) or args[-1])
            names = list(inspect.signature(func).parameters)[1:1 + len(args)]
            calls.append((kind, {**defaults, **dict(zip(names, args)), **kwargs, "env": env}))
            out.mkdir(parents=True, exist_ok=True)
            (out / "run.json").write_text(json.dumps({"status": "finished", "timesteps": 1,
                                                      "target_timesteps": 1}))
            return out
        return record

    monkeypatch.setattr(agents.train, "train", fake("train", agents.train.train))
    monkeypatch.setattr(agents.imitation, "imitate", fake("imitate", agents.imitation.imitate))
    spec = parse_spec(_spec(algorithms=[{
        "name": "ppo", "timesteps": 300, "hyperparams": {**TINY_PPO, "learning_rate": 5e-05},
        "eval_freq": 100, "checkpoint_freq": 100,
        "pretrain": {"teacher": "lean", "episodes": 3, "dagger": 2, "noise": 0.1,
                     "net_arch": [8, 8], "lr_schedule": "cosine"}}]))
    cell = spec.cells()[0]
    _train_cell(spec, cell, cell_dir(tmp_path, cell) / "run", tmp_path)
    bench, calls[:] = list(calls), []
    commands = cell_commands(cell, str(tmp_path / "runs"))
    assert [c.split()[1] for c in commands] == ["imitate", "train"]
    monkeypatch.chdir(tmp_path)
    for command in commands:
        assert main(shlex.split(command)[1:]) == 0
    assert [k for k, _ in calls] == [k for k, _ in bench] == ["imitate", "train"]
    ignore = {"out", "pretrained", "overwrite", "command", "progress_bar", "resume", "folder"}
    for (_, ours), (_, cli) in zip(bench, calls):
        differ = {k: (ours.get(k), cli.get(k)) for k in set(ours) | set(cli) - ignore
                  if k not in ignore and ours.get(k) != cli.get(k)}
        assert not differ, differ
    assert calls[1][1]["pretrained"] == str(tmp_path / "runs" / "track-torque-ppo-bc-lean-seed0"
                                            "-clone")
    assert "--env-kwargs episode_seconds:1.0" in commands[0]


def test_an_agent_shipped_from_a_benchmark_cell_reports_every_training_seed(tmp_path):
    from rliable import metrics

    from agents.benchmark.report import agent_figures
    from agents.benchmark.run import run_cell
    from agents.zoo import ship, write_card

    task = _spec()["tasks"][0]
    task["evaluate"] = task["evaluate"][::-1]  # line, then circle: the card keeps this order
    spec = parse_spec(_spec(seeds=[0, 1], tasks=[task], algorithms=[{
        "name": "ppo", "timesteps": 128, "hyperparams": TINY_PPO, "eval_freq": 128,
        "eval_episodes": 1, "checkpoint_freq": 128}]))
    out = tmp_path / "bench"
    (out).mkdir()
    (out / "spec.json").write_text(json.dumps(spec.to_dict()))
    for cell in spec.cells():
        if cell.id != "track/torque/random":
            run_cell(spec, cell, out)
    run0 = cell_dir(out, spec.cells()[0]) / "run"
    rates = {s: {e: np.mean([r["success"] for r in map(json.loads, (
        cell_dir(out, spec.cells()[s]) / "episodes.jsonl").read_text().splitlines())
        if r["eval"] == e]) for e in ("circle", "line")} for s in (0, 1)}
    figures = agent_figures(out, run0, reps=200)
    assert figures["seeds"] == [0, 1] and figures["agent"] == "ppo/torque"
    assert list(figures["evaluations"]) == ["line", "circle"]
    for e in ("circle", "line"):
        got = figures["evaluations"][e]
        assert got["per_seed"] == [rates[0][e], rates[1][e]]
        col = np.array([[rates[0][e]], [rates[1][e]]])
        assert got["iqm"] == pytest.approx(metrics.aggregate_iqm(col))
        assert got["ci"][0] <= got["iqm"] <= got["ci"][1]
        assert got["episodes"] == 4 and set(got["analytic"]) == {"lean"}
        paired = got["paired"]  # each seed against lean, episode by episode
        assert (paired["reference"], paired["metric"]) == ("lean", "tracking_rmse")
        assert paired["seeds"] == [0, 1] and paired["success"] == got["per_seed"]
        assert len(paired["median_difference"]) == len(paired["beyond"]) == 2
    zoo = tmp_path / "zoo"
    card = ship(run0, "bench-agent", episodes=1, zoo_dir=zoo, benchmark=out).read_text()
    assert "## Benchmark over training seeds" in card and "per seed (0, 1)" in card
    assert "held-out episode seeds 7000-7001" in card and "this agent is seed 0" in card
    assert "    nonholo train nonholo/DiskTrack-v0 --algo ppo --action-mode torque --seed 0" in card
    training = card.split("## Training")[1].split("## Evaluation")[0]
    assert "Trained as cell `track/torque/ppo/seed0` of the benchmark" in training
    assert "    nonholo train nonholo/DiskTrack-v0" in training
    recorded = json.loads((run0 / "run.json").read_text())["command"]
    assert recorded.startswith("nonholo benchmark run") and recorded not in training
    assert "| lean (torque, analytic) |" in card.replace("| circle ", "| ").replace(
        "| line ", "| ")
    assert "| circle | lean (torque) | `tracking_rmse` | " in card
    # a re-measured card keeps the figures; --benchmark refreshes them from the same cell
    assert "## Benchmark over training seeds" in write_card("bench-agent", episodes=1,
                                                           zoo_dir=zoo).read_text()
    assert "per seed (0, 1)" in write_card("bench-agent", episodes=1, zoo_dir=zoo,
                                           benchmark=out).read_text()
    # refused: a run that is no cell of the benchmark; a cell that ran again since
    import shutil

    shutil.copytree(run0, tmp_path / "elsewhere")
    with pytest.raises(ValueError, match="is not the run of a finished learned cell"):
        ship(tmp_path / "elsewhere", "other", episodes=1, zoo_dir=zoo, benchmark=out)
    model = run0 / "nonholo-DiskTrack-v0.zip"
    model.write_bytes(model.read_bytes() + b"\0")
    with pytest.raises(ValueError, match="is not the shipped one .the cell ran again."):
        write_card("bench-agent", episodes=1, zoo_dir=zoo, benchmark=out)


def test_an_agent_shipped_from_a_best_model_cell_is_the_best_model(tmp_path):
    """A cell evaluated with ``model: best`` ships the model it evaluated (the run's
    best_model.zip and its statistics), and its card says so; without a benchmark the
    final model ships."""
    from agents.benchmark.run import run_cell
    from agents.zoo import ship, write_card

    spec = parse_spec(_spec(algorithms=[{
        "name": "ppo", "timesteps": 256, "hyperparams": TINY_PPO, "eval_freq": 128,
        "eval_episodes": 1, "checkpoint_freq": 128, "model": "best"}]))
    out = tmp_path / "bench"
    out.mkdir()
    (out / "spec.json").write_text(json.dumps(spec.to_dict()))
    for cell in spec.cells():
        if cell.id != "track/torque/random":
            run_cell(spec, cell, out)
    run0 = cell_dir(out, spec.cells()[0]) / "run"
    best, final = run0 / "best_model.zip", run0 / "nonholo-DiskTrack-v0.zip"
    assert best.read_bytes() != final.read_bytes()
    zoo = tmp_path / "zoo"
    card = ship(run0, "best-agent", episodes=1, zoo_dir=zoo, benchmark=out).read_text()
    where = zoo / "ppo" / "nonholo-DiskTrack-v0_1"
    assert (where / "nonholo-DiskTrack-v0.zip").read_bytes() == best.read_bytes()
    assert ((where / "nonholo-DiskTrack-v0" / "vecnormalize.pkl").read_bytes()
            == (run0 / "best_model_vecnormalize.pkl").read_bytes())
    assert "the run's best model by its own evaluations during training" in card
    assert "per seed (0)" in write_card("best-agent", episodes=1, zoo_dir=zoo,
                                       benchmark=out).read_text()
    ship(run0, "final-agent", episodes=1, zoo_dir=zoo)
    assert ((zoo / "ppo" / "nonholo-DiskTrack-v0_2" / "nonholo-DiskTrack-v0.zip").read_bytes()
            == final.read_bytes())


def test_a_task_reports_the_seeds_that_ran_on_it(tmp_path):
    """An agent (algorithm, mode) with seeds 0-1 on one task and seed 0 on another: each
    task's IQM is over its own seeds, neither left out as incomplete."""
    out = tmp_path / "bench"
    for task, seeds in (("a", (0, 1)), ("b", (0,))):
        for seed in seeds:
            _fake_cell(out, f"{task}/torque/ppo/seed{seed}", "learned", "ppo", "torque", seed,
                       [("nominal", [1, seed], 1.0)])
    per_task = json.loads((report(out, reps=50) / "report.json").read_text())["per_task"]
    assert per_task["a/nominal"]["ppo/torque"]["per_seed"] == [0.5, 1.0]
    assert per_task["a/nominal"]["ppo/torque"]["seeds"] == [0, 1]
    assert per_task["b/nominal"]["ppo/torque"] == {"iqm": 0.5, "ci": [0.5, 0.5],
                                                   "per_seed": [0.5], "seeds": [0]}


def test_a_cells_command_quotes_the_env_kwargs_a_shell_would_split():
    """A dict-valued env kwarg (``randomize: {a: 0.12}``) has a space in its text: the card's
    command line quotes it, and the command line reads back the task's kwargs."""
    import shlex

    from agents.benchmark.run import cell_commands
    from agents.train import parse_key_values
    from nonholo_envs.cli import split_list

    task = _spec()["tasks"][0]
    task["env_kwargs"] = {"reference": "circle", "randomize": {"a": 0.12, "m_D": 0.1}}
    spec = parse_spec(_spec(tasks=[task], algorithms=[{"name": "sac", "timesteps": 100}]))
    cell = next(c for c in spec.cells() if c.kind == "learned")
    (command,) = cell_commands(cell)
    args = shlex.split(command)
    given = args[args.index("--env-kwargs") + 1]
    assert parse_key_values(split_list(given)) == task["env_kwargs"]
    plain = parse_spec(_spec(algorithms=[{"name": "sac", "timesteps": 100}]))
    (command,) = cell_commands(next(c for c in plain.cells() if c.kind == "learned"))
    assert "--env-kwargs episode_seconds:1.0 " in command  # nothing to quote, left bare
