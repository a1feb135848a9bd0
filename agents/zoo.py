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
import shutil
from pathlib import Path
from typing import Any

from agents.compare import compare
from agents.policies import NATURAL_MODE, ZOO_DIR, zoo_path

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
    path.write_text("\n".join(lines))
    (ZOO_DIR / name / "card.json").write_text(json.dumps(
        [{k: v for k, v in r.items() if k != "table"} for r in results], indent=2,
        default=str) + "\n")
    return path


def ship(run_dir: str | Path, name: str, episodes: int = 100, seed: int = CARD_SEED,
         scenarios: tuple[str, ...] = ("nominal",), notes: str = "") -> Path:
    """Copy a run into ``agents/zoo/NAME`` and write its card."""
    run_dir = Path(run_dir)
    for needed in ("model.zip", "run.json"):
        if not (run_dir / needed).exists():
            raise ValueError(f"{run_dir} has no {needed}: not a finished `nonholo train` run")
    dest = ZOO_DIR / name
    dest.mkdir(parents=True, exist_ok=True)
    for fname in ("model.zip", "vecnormalize.pkl", "run.json"):
        if (run_dir / fname).exists():
            shutil.copy2(run_dir / fname, dest / fname)
    return write_card(name, episodes, seed, scenarios, notes)
