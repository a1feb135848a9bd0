"""Shipped agents (``ZOO/ALGO/ENV_NAME_ID``, rl-zoo3's layout) and their cards.

``nonholo ship RUN_DIR NAME`` copies a training run's final model with its statistics, its
``run.json`` (which records the name) and rl-zoo3's configuration into the agent's folder of
a zoo: ``--zoo-dir`` (default the user's zoo, :func:`agents.policies.user_zoo_dir`, never the
installed package; a source checkout ships into the package with ``--zoo-dir agents/zoo``),
rl-zoo3's next experiment folder for a new name (:mod:`agents.layout`), so
that ``python -m rl_zoo3.enjoy --algo ALGO --env ENV_ID --gym-packages nonholo_envs -f
ZOO --exp-id ID`` runs it as well as ``zoo:NAME``, and writes ``card.md``: the
training command, seed,
timesteps and wall time, and an evaluation table measured by :func:`evaluate_card` on stated
seeds (default 100 episodes, seeds 1000-1099, never used in training: training envs are seeded
from the run's seed, its evaluation envs from seed + 10000).  ``nonholo card NAME`` re-measures
a shipped agent's card; anyone can rerun it.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from agents import layout
from agents._io import write_bytes, write_json, write_text
from agents.compare import compare
from agents.policies import (
    agent_dir,
    check_agent_name,
    natural_modes,
    shipped_agents,
    user_zoo_dir,
    write_manifest,
    zoo_path,
)

CARD_SEED = 1000


def evaluate_card(name: str, episodes: int = 100, seed: int = CARD_SEED,
                  scenario: str = "nominal",
                  zoo_dir: str | Path | None = None) -> dict[str, Any]:
    """Evaluate the shipped agent ``name`` (in :func:`agents.policies.zoo_dirs`) beside the
    analytic controllers of its task."""
    run = json.loads((agent_dir(name, zoo_dir) / layout.RUN_RECORD).read_text())
    env_id = run["env_id"]
    policies = [f"zoo:{name}", *natural_modes(env_id)]
    rows, table = compare(env_id, policies, episodes=episodes, seed=seed, scenario=scenario,
                          zoo_dir=zoo_dir)
    return {"env_id": env_id, "rows": rows, "table": table, "episodes": episodes, "seed": seed,
            "scenario": scenario}


def write_card(name: str, episodes: int = 100, seed: int = CARD_SEED,
               scenarios: tuple[str, ...] = ("nominal",), notes: str = "",
               zoo_dir: str | Path | None = None) -> Path:
    """Measure and write the agent's ``card.md`` (and ``card.json``) in its folder (found in
    :func:`agents.policies.zoo_dirs`); without ``notes`` the card keeps the Notes it has.
    ValueError for an agent in a folder that cannot be written (the installed package)."""
    zoo_path(name, zoo_dir)
    where = agent_dir(name, zoo_dir)
    _check_writable(where, name)
    path = where / "card.md"
    if not notes and path.exists():
        old = path.read_text().split("\n## Notes\n", 1)
        notes = old[1].strip() if len(old) == 2 else ""
    run = json.loads((where / layout.RUN_RECORD).read_text())
    results = [evaluate_card(name, episodes, seed, sc, zoo_dir) for sc in scenarios]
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
         scenarios: tuple[str, ...] = ("nominal",), notes: str = "",
         zoo_dir: str | Path | None = None) -> Path:
    """Copy a run's final model into the shipped agent ``name`` of the zoo ``zoo_dir``
    (default :func:`agents.policies.user_zoo_dir`; ``name`` is a name, never a path; a new
    name gets rl-zoo3's next folder ``ZOO/ALGO/ENV_NAME_ID``, one shipped in that zoo is
    replaced in its folder, one shipped in another zoo is refused), write its checksum
    manifest (``SHA256SUMS``, which ``zoo:NAME`` verifies before loading) and its card."""
    run_dir = Path(run_dir)
    check_agent_name(name)
    zoo = Path(zoo_dir) if zoo_dir is not None else user_zoo_dir()
    elsewhere = shipped_agents(zoo).get(name)
    if elsewhere is not None and not elsewhere.resolve().is_relative_to(zoo.resolve()):
        raise ValueError(f"agent name {name!r} is taken by {elsewhere}; choose another name "
                         f"(or replace it there with --zoo-dir {elsewhere.parents[1]})")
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
    dest = elsewhere or layout.next_run_dir(zoo, run["algo"], run["env_id"])
    _check_writable(zoo, name)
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
    return write_card(name, episodes, seed, scenarios, notes, zoo)


def _check_writable(folder: Path, name: str) -> None:
    """ValueError unless ``folder`` can be written and is not inside an installed package."""
    installed = any(part in ("site-packages", "dist-packages") for part in folder.parts)
    probe = folder
    while not probe.exists() and probe != probe.parent:
        probe = probe.parent
    if installed or not os.access(probe, os.W_OK):
        raise ValueError(f"agent {name!r}: {folder} is read-only (an installed package); "
                         f"re-measure it with `nonholo compare ENV --policies zoo:{name}`, or "
                         f"ship a copy into a writable zoo (--zoo-dir, default "
                         f"{user_zoo_dir()})")
