"""Shipped agents (``agents/zoo/NAME``) and their cards.

``nonholo ship RUN_DIR NAME`` copies a training run's ``model.zip``, ``vecnormalize.pkl`` and
``run.json`` into ``agents/zoo/NAME`` and writes ``card.md``: the training command, seed,
timesteps and wall time, and an evaluation table measured by :func:`evaluate_card` on stated
seeds (default 100 episodes, seeds 1000-1099, never used in training: training envs are seeded
from the run's seed, its evaluation envs from seed + 10000).  ``nonholo card NAME`` re-measures
a shipped agent's card; anyone can rerun it.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from agents._io import write_bytes, write_json, write_text
from agents.compare import compare
from agents.policies import NATURAL_MODE, ZOO_DIR, check_agent_name, write_manifest, zoo_path

CARD_SEED = 1000


def evaluate_card(name: str, episodes: int = 100, seed: int = CARD_SEED,
                  scenario: str = "nominal") -> dict[str, Any]:
    """Evaluate the shipped agent ``name`` beside the analytic controllers of its task."""
    run = json.loads((ZOO_DIR / name / "run.json").read_text())
    env_id = run["env_id"]
    policies = [f"zoo:{name}", *NATURAL_MODE[env_id]]
    rows, table = compare(env_id, policies, episodes=episodes, seed=seed, scenario=scenario)
    return {"env_id": env_id, "rows": rows, "table": table, "episodes": episodes, "seed": seed,
            "scenario": scenario}


def write_card(name: str, episodes: int = 100, seed: int = CARD_SEED,
               scenarios: tuple[str, ...] = ("nominal",), notes: str = "") -> Path:
    """Measure and write ``agents/zoo/NAME/card.md`` (and ``card.json``); without ``notes``
    the card keeps the Notes it has."""
    zoo_path(name)
    path = ZOO_DIR / name / "card.md"
    if not notes and path.exists():
        old = path.read_text().split("\n## Notes\n", 1)
        notes = old[1].strip() if len(old) == 2 else ""
    run = json.loads((ZOO_DIR / name / "run.json").read_text())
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
    write_json(ZOO_DIR / name / "card.json",
               [{k: v for k, v in r.items() if k != "table"} for r in results])
    return path


def ship(run_dir: str | Path, name: str, episodes: int = 100, seed: int = CARD_SEED,
         scenarios: tuple[str, ...] = ("nominal",), notes: str = "") -> Path:
    """Copy a run into ``agents/zoo/NAME`` (``NAME``: a folder name, never a path), write its
    checksum manifest (``SHA256SUMS``, which ``zoo:NAME`` verifies before loading) and its
    card."""
    run_dir = Path(run_dir)
    check_agent_name(name)
    for needed in ("model.zip", "run.json"):
        if not (run_dir / needed).is_file():
            raise ValueError(f"{run_dir} has no {needed}: not a `nonholo train` run")
    run = json.loads((run_dir / "run.json").read_text())
    if run.get("status", "finished") != "finished":
        raise ValueError(f"{run_dir} is a {run['status']} run: finish it with "
                         f"`nonholo train ... --resume {run_dir}` before shipping it")
    if run.get("normalize") and not (run_dir / "vecnormalize.pkl").is_file():
        raise ValueError(f"{run_dir} normalised its observations but has no vecnormalize.pkl")
    dest = ZOO_DIR / name
    dest.mkdir(parents=True, exist_ok=True)
    for fname in ("model.zip", "vecnormalize.pkl", "run.json"):
        if (run_dir / fname).is_file():
            write_bytes(dest / fname, (run_dir / fname).read_bytes())
    write_manifest(dest)
    return write_card(name, episodes, seed, scenarios, notes)
