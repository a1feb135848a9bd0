"""Shipped agents (``agents/zoo/ALGO/ENV_NAME_ID``, rl-zoo3's layout) and their cards.

``nonholo ship RUN_DIR NAME`` copies a training run's final model with its statistics, its
``run.json`` (which records the name) and rl-zoo3's configuration into the agent's folder of
``agents/zoo`` (rl-zoo3's next experiment folder for a new name, :mod:`agents.layout`), so
that ``python -m rl_zoo3.enjoy --algo ALGO --env ENV_ID --gym-packages nonholo_envs -f
agents/zoo --exp-id ID`` runs it as well as ``zoo:NAME``, and writes ``card.md``: the
training command, seed,
timesteps and wall time, and an evaluation table measured by :func:`evaluate_card` on stated
seeds (default 100 episodes, seeds 1000-1099, never used in training: training envs are seeded
from the run's seed, its evaluation envs from seed + 10000).  ``nonholo card NAME`` re-measures
a shipped agent's card; anyone can rerun it.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from agents import layout
from agents._io import write_bytes, write_json, write_text
from agents.compare import compare
from agents.policies import (
    ZOO_DIR,
    agent_dir,
    check_agent_name,
    natural_modes,
    shipped_agents,
    write_manifest,
    zoo_path,
)

CARD_SEED = 1000


def evaluate_card(name: str, episodes: int = 100, seed: int = CARD_SEED,
                  scenario: str = "nominal") -> dict[str, Any]:
    """Evaluate the shipped agent ``name`` beside the analytic controllers of its task."""
    run = json.loads((agent_dir(name) / layout.RUN_RECORD).read_text())
    env_id = run["env_id"]
    policies = [f"zoo:{name}", *natural_modes(env_id)]
    rows, table = compare(env_id, policies, episodes=episodes, seed=seed, scenario=scenario)
    return {"env_id": env_id, "rows": rows, "table": table, "episodes": episodes, "seed": seed,
            "scenario": scenario}


def write_card(name: str, episodes: int = 100, seed: int = CARD_SEED,
               scenarios: tuple[str, ...] = ("nominal",), notes: str = "") -> Path:
    """Measure and write the agent's ``card.md`` (and ``card.json``); without ``notes`` the
    card keeps the Notes it has."""
    zoo_path(name)
    where = agent_dir(name)
    path = where / "card.md"
    if not notes and path.exists():
        old = path.read_text().split("\n## Notes\n", 1)
        notes = old[1].strip() if len(old) == 2 else ""
    run = json.loads((where / layout.RUN_RECORD).read_text())
    results = [evaluate_card(name, episodes, seed, sc) for sc in scenarios]
    how = (f"{run['algo'].upper()} policy network trained by {run['training']}"
           if run.get("training") else run["algo"].upper())
    lines = [f"# {name}", "",
             f"{how} on `{run['env_id']}`, env kwargs "
             f"`{json.dumps(run['env_kwargs'])}`"
             + (f", residual on the `{run['residual']['controller']}` controller (scale "
                f"{run['residual']['scale']})" if run.get("residual") else "") + ".", "",
             "## Training", "", f"    {run['command']}", "",
             f"seed {run['seed']}, {run['timesteps']:,} timesteps, {run['n_envs']} envs, "
             f"wall time {run['wall_time_s'] / 60:.1f} min on this machine (2 cores), "
             f"versions {json.dumps(run['versions'])}.", "", "## Evaluation", "",
             f"    nonholo card {name} --episodes {episodes} --seed {seed}", ""]
    for res in results:
        lines += [f"Scenario `{res['scenario']}`, {episodes} episodes, seeds {seed}-"
                  f"{seed + episodes - 1}, deterministic actions:", "", res["table"], ""]
    if notes:
        lines += ["## Notes", "", notes, ""]
    write_text(path, "\n".join(lines))
    write_json(where / "card.json",
               [{k: v for k, v in r.items() if k != "table"} for r in results])
    return path


def ship(run_dir: str | Path, name: str, episodes: int = 100, seed: int = CARD_SEED,
         scenarios: tuple[str, ...] = ("nominal",), notes: str = "") -> Path:
    """Copy a run's final model into the shipped agent ``name`` (a name, never a path; a new
    name gets rl-zoo3's next folder ``agents/zoo/ALGO/ENV_NAME_ID``, a shipped one is
    replaced in its folder), write its checksum manifest (``SHA256SUMS``, which ``zoo:NAME``
    verifies before loading) and its card."""
    run_dir = Path(run_dir)
    check_agent_name(name)
    record = run_dir / layout.RUN_RECORD
    if not record.is_file():
        raise ValueError(f"{run_dir} has no {layout.RUN_RECORD}: not a `nonholo train` run")
    run = json.loads(record.read_text())
    model = layout.final_model(run_dir, run["env_id"])
    if not model.is_file():
        raise ValueError(f"{run_dir} has no final model {model.name}")
    if run.get("status", "finished") != "finished":
        raise ValueError(f"{run_dir} is unfinished (status {run['status']}): finish it with "
                         f"`nonholo train ... --resume {run_dir}` before shipping it")
    stats = layout.stats_path(model)
    if run.get("normalize") and not stats.is_file():
        raise ValueError(f"{run_dir} normalised its observations but has no {stats}")
    dest = shipped_agents().get(name) or layout.next_run_dir(ZOO_DIR, run["algo"],
                                                             run["env_id"])
    layout.clear_run(dest)
    shipped = layout.final_model(dest, run["env_id"])
    layout.params_dir(dest, run["env_id"]).mkdir(parents=True, exist_ok=True)
    write_bytes(shipped, model.read_bytes())
    if stats.is_file():
        write_bytes(layout.stats_path(shipped), stats.read_bytes())
    run["agent"] = name
    write_json(dest / layout.RUN_RECORD, run)
    layout.write_zoo_config(dest, run)
    write_manifest(dest)
    return write_card(name, episodes, seed, scenarios, notes)
