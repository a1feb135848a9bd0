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

An agent shipped from a cell of a ``nonholo benchmark`` folder (``--benchmark DIR``, RUN_DIR
being ``DIR/cells/TASK/MODE/LABEL/seedN/run``, or ``.../clone`` for a clone alone) also
carries the benchmark's figures over every training seed of that cell's agent
(:func:`agents.benchmark.report.agent_figures`, stored in ``benchmark.json``): a card
rests on all the seeds of its training command, not on the one shipped.  ``nonholo card NAME
--benchmark DIR`` refreshes them (more seeds finished).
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
    sha256,
    shipped_agents,
    user_zoo_dir,
    write_manifest,
    zoo_path,
)

CARD_SEED = 1000
BENCHMARK_RECORD = "benchmark.json"


def evaluate_card(name: str, episodes: int = 100, seed: int = CARD_SEED,
                  scenario: str = "nominal",
                  zoo_dir: str | Path | None = None) -> dict[str, Any]:
    """Evaluate the shipped agent ``name`` (in :func:`agents.policies.zoo_dirs`) beside the
    analytic controllers of its task, every policy on the agent's training reference if it
    was trained on one (DiskTrack's ``reference``), so that all track the same paths, and in
    the agent's guided observation if it was trained with one (DiskPointToPoint's
    ``guide``)."""
    run = json.loads((agent_dir(name, zoo_dir) / layout.RUN_RECORD).read_text())
    env_id = run["env_id"]
    policies = [f"zoo:{name}", *natural_modes(env_id)]
    # the agent's training reference (DiskTrack) and guide (DiskPointToPoint) for every policy
    shared = {key: run["env_kwargs"][key] for key in ("reference", "guide")
              if key in run["env_kwargs"]} or None
    rows, table = compare(env_id, policies, episodes=episodes, seed=seed, scenario=scenario,
                          env_kwargs=shared, zoo_dir=zoo_dir)
    return {"env_id": env_id, "rows": rows, "table": table, "episodes": episodes, "seed": seed,
            "scenario": scenario, "env_kwargs": shared or {}}


def write_card(name: str, episodes: int = 100, seed: int = CARD_SEED,
               scenarios: tuple[str, ...] = ("nominal",), notes: str = "",
               zoo_dir: str | Path | None = None,
               benchmark: str | Path | None = None) -> Path:
    """Measure and write the agent's ``card.md`` (and ``card.json``) in its folder (found in
    :func:`agents.policies.zoo_dirs`); without ``notes`` the card keeps the Notes it has.
    ``benchmark``: a benchmark folder whose cell the agent was shipped from, to refresh its
    figures over training seeds (None: the card keeps those it has).  ValueError for an agent
    in a folder that cannot be written (the installed package), or a ``benchmark`` the
    agent was not shipped from."""
    zoo_path(name, zoo_dir)
    where = agent_dir(name, zoo_dir)
    _check_writable(where, name)
    if benchmark is not None:
        write_json(where / BENCHMARK_RECORD, _refreshed_figures(name, where, Path(benchmark)))
    path = where / "card.md"
    if not notes and path.exists():
        old = path.read_text().split("\n## Notes\n", 1)
        notes = old[1].strip() if len(old) == 2 else ""
    run = json.loads((where / layout.RUN_RECORD).read_text())
    figures = (json.loads((where / BENCHMARK_RECORD).read_text())
               if (where / BENCHMARK_RECORD).is_file() else None)
    results = [evaluate_card(name, episodes, seed, sc, zoo_dir) for sc in scenarios]
    timed_from = _timed_from(run)
    how = (f"{run['algo'].upper()} policy network trained by {run['training']}"
           if run.get("training") else
           f"{run['algo'].upper()} started from {run['pretrained_training']}"
           if run.get("pretrained_training") else run["algo"].upper())
    lines = [f"# {name}", "",
             f"{how} on `{run['env_id']}`, env kwargs "
             f"`{json.dumps(run['env_kwargs'])}`"
             + (f", residual on the `{run['residual']['controller']}` controller (scale "
                f"{run['residual']['scale']})" if run.get("residual") else "") + ".", "",
             "## Training", "", *_training_commands(run, figures), "",
             *(["The agent is the run's best model by its own evaluations during "
                "training (`best_model.zip`, as rl-zoo3's `--load-best` picks it), the "
                "one the benchmark evaluated, not its final model.", ""]
               if run.get("shipped_model") == "best" else []),
             f"seed {run['seed']}, {run['timesteps']:,} timesteps, {run['n_envs']} envs, "
             f"wall time {run['wall_time_s'] / 60:.1f} min on this machine (2 cores)"
             + (f" from step {timed_from:,} on (earlier steps untimed)"
                if timed_from else "") + ", "
             f"versions {json.dumps(run['versions'])}.", "", "## Evaluation", "",
             f"    nonholo card {name} --episodes {episodes} --seed {seed}", ""]
    for res in results:
        ref = res.get("env_kwargs", {}).get("reference")
        lines += [f"Scenario `{res['scenario']}`"
                  + (f", reference `{ref}` (the agent's, for every policy)" if ref else "")
                  + f", {episodes} episodes, seeds {seed}-{seed + episodes - 1}, deterministic "
                  f"actions:", "", res["table"], ""]
    if figures is not None:
        lines += _benchmark_section(figures, run["seed"])
    if notes:
        lines += ["## Notes", "", notes, ""]
    write_text(path, "\n".join(lines))
    write_json(where / "card.json",
               [{k: v for k, v in r.items() if k != "table"} for r in results])
    return path


def ship(run_dir: str | Path, name: str, episodes: int = 100, seed: int = CARD_SEED,
         scenarios: tuple[str, ...] = ("nominal",), notes: str = "",
         zoo_dir: str | Path | None = None, benchmark: str | Path | None = None) -> Path:
    """Copy a run's final model (from a benchmark cell: the model the cell evaluated, its
    final or its best one) into the shipped agent ``name`` of the zoo ``zoo_dir``
    (default :func:`agents.policies.user_zoo_dir`; ``name`` is a name, never a path; a new
    name gets rl-zoo3's next folder ``ZOO/ALGO/ENV_NAME_ID``, one shipped in that zoo is
    replaced in its folder, one shipped in another zoo is refused), write its checksum
    manifest (``SHA256SUMS``, which ``zoo:NAME`` verifies before loading) and its card.
    ``benchmark``: the benchmark folder whose cell ran ``run_dir``; the card then reports
    the benchmark's figures over all the training seeds of that cell's agent."""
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
    figures = None
    if benchmark is not None:
        from agents.benchmark.report import agent_figures

        figures = agent_figures(benchmark, run_dir)
    which = figures["model"] if figures else "final"  # the model the benchmark measured
    model = layout.run_model(run_dir, run["env_id"], which)
    if not model.is_file():
        raise ValueError(f"{run_dir} has no {which} model {model.name}")
    if run.get("status", "finished") != "finished":
        raise ValueError(f"{run_dir} is unfinished (status {run['status']}): finish it with "
                         f"`nonholo train ... --resume {run_dir}` before shipping it")
    stats = layout.stats_path(model)
    if run.get("normalize") and not stats.is_file():
        raise ValueError(f"{run_dir} normalised its observations but has no {stats}")
    if figures is not None:
        figures["model_sha256"] = sha256(model)
    dest = elsewhere or layout.next_run_dir(zoo, run["algo"], run["env_id"])
    _check_writable(zoo, name)
    layout.clear_run(dest)
    (dest / BENCHMARK_RECORD).unlink(missing_ok=True)
    if figures is not None:
        dest.mkdir(parents=True, exist_ok=True)
        write_json(dest / BENCHMARK_RECORD, figures)
    shipped = layout.final_model(dest, run["env_id"])
    layout.params_dir(dest, run["env_id"]).mkdir(parents=True, exist_ok=True)
    write_bytes(shipped, model.read_bytes())
    if stats.is_file():
        write_bytes(layout.stats_path(shipped), stats.read_bytes())
    run["agent"] = name
    if which != "final":
        run["shipped_model"] = which
    write_json(dest / layout.RUN_RECORD, run)
    layout.write_zoo_config(dest, run)
    write_manifest(dest)
    return write_card(name, episodes, seed, scenarios, notes, zoo)


def _refreshed_figures(name: str, where: Path, benchmark: Path) -> dict[str, Any]:
    """The figures of ``benchmark`` for the cell the agent in ``where`` was shipped from,
    checked to hold the shipped model."""
    from agents.benchmark.report import agent_figures
    from agents.benchmark.run import model_folder

    old = where / BENCHMARK_RECORD
    if not old.is_file():
        raise ValueError(f"agent {name!r} was not shipped from a benchmark cell: ship it "
                         f"with `nonholo ship DIR/cells/TASK/MODE/LABEL/seedN/run {name} "
                         f"--benchmark DIR`")
    cell = json.loads(old.read_text())["cell"]
    run_dir = model_folder(benchmark / "cells" / cell)
    figures = agent_figures(benchmark, run_dir)
    env_id = json.loads((where / layout.RUN_RECORD).read_text())["env_id"]
    figures["model_sha256"] = sha256(layout.final_model(where, env_id))
    if sha256(layout.run_model(run_dir, env_id, figures["model"])) != figures["model_sha256"]:
        raise ValueError(f"agent {name!r}: the model of cell {cell} in {benchmark} is not the "
                         f"shipped one (the cell ran again): ship it anew with `nonholo ship "
                         f"{run_dir} {name} --benchmark {benchmark}`")
    return figures


def _benchmark_section(fig: dict[str, Any], shipped_seed: int) -> list[str]:
    """The card's lines of the benchmark figures ``fig`` (:func:`agent_figures`)."""
    seeds = fig["seeds"]
    ep = fig["episode_seeds"]
    steps = sorted({v for v in fig["timesteps"].values() if v})
    lines = ["## Benchmark over training seeds", "",
             f"The same training command run with {len(seeds)} training seed(s) "
             f"({', '.join(map(str, seeds))}; this agent is seed {shipped_seed}), each "
             f"evaluated on the held-out episode seeds {ep[0]}-{ep[-1]} ({len(ep)} per "
             f"seed, never used in training or tuning): agent `{fig['agent']}`, cell "
             f"`{fig['cell']}` of `nonholo benchmark report {fig['benchmark']}`"
             + (f", {steps[0]:,}" + (f"-{steps[-1]:,}" if len(steps) > 1 else "")
                + " env steps each" if steps else "")
             + ". The IQM and its 95% stratified-bootstrap CI are over training seeds "
               "(rliable); an analytic controller's interval is Wilson's over episodes.", ""]
    if fig.get("spec_seeds") and len(seeds) < len(fig["spec_seeds"]):
        lines += [f"Only {len(seeds)} of the benchmark's {len(fig['spec_seeds'])} training "
                  f"seeds have finished.", ""]
    lines += [f"| evaluation | policy | success | per seed ({', '.join(map(str, seeds))}) | "
              f"ended early | final error (median) |", "|---|---|---|---|---|---|"]

    def err(v):
        return "-" if v is None else f"{v:.3g}"

    for name, e in fig["evaluations"].items():
        iqm = (f"IQM {e['iqm']:.2f} [{e['ci'][0]:.2f}, {e['ci'][1]:.2f}]" if "iqm" in e
               else "-")
        ended = ", ".join(f"{k} x{v}" for k, v in sorted(e["ended"].items())) or "none"
        lines.append(f"| {name} | this agent's command | {iqm} | "
                     f"{', '.join(f'{v:.2f}' for v in e['per_seed'])} | "
                     f"{ended} of {e['episodes']} | {err(e['final_error_median'])} |")
        for ctrl, a in e["analytic"].items():
            lo, hi = a["success_ci"]
            lines.append(f"| {name} | {ctrl} ({a['action_mode']}, analytic) | "
                         f"{a['success']:.2f} [{lo:.2f}, {hi:.2f}] | - | - | "
                         f"{err(a['final_error_median'])} |")
    paired = {name: e["paired"] for name, e in fig["evaluations"].items() if "paired" in e}
    if paired:
        from agents.benchmark.report import BEYOND_SUCCESS, paired_cells

        lines += ["", "Each seed against the best analytic controller on the same episodes: "
                  "the median over episodes of (this command's - the controller's) error "
                  "with its 95% bootstrap CI (negative: lower); *beyond*: seeds with >= "
                  f"{BEYOND_SUCCESS:.0%} success and an error lower by more than the CI.", "",
                  f"| evaluation | against | error | difference per seed "
                  f"({', '.join(map(str, seeds))}) | beyond |", "|---|---|---|---|---|"]
        for name, pr in paired.items():
            diffs, beyond = paired_cells(pr)
            lines.append(f"| {name} | {pr['reference']} ({pr['reference_mode']}) | "
                         f"`{pr['metric']}` | {diffs} | {beyond} |")
    return lines + [""]


def _timed_from(run: dict[str, Any]) -> int:
    """The step from which a run record's ``wall_time_s`` counts (0: the whole run).

    ``wall_time_from_steps`` when the record says so; for a record of a resumed run written
    before records kept the whole run's time (no ``wall_time_this_run_s``), the step it
    resumed from, as its time is that of its last part alone."""
    if run.get("wall_time_from_steps"):
        return int(run["wall_time_from_steps"])
    if run.get("resumed_from") and "wall_time_this_run_s" not in run:
        return int(run["timesteps"] - run.get("timesteps_this_run", run["timesteps"]))
    return 0


def _training_commands(run: dict[str, Any], figures: dict[str, Any] | None) -> list[str]:
    """The Training section's command lines: for an agent shipped from a benchmark cell the
    ``nonholo imitate`` / ``nonholo train`` commands that train it as the cell did (the
    run's own record names the benchmark's spec file as it was given, a path of the machine
    that ran it), else the command its run recorded."""
    if figures and figures.get("commands"):
        return [f"Trained as cell `{figures['cell']}` of the benchmark "
                f"`{figures['benchmark']}` (`nonholo benchmark run`; its spec is the "
                f"folder's `spec.json`), as these commands train it:", "",
                *(f"    {c}" for c in figures["commands"])]
    return [f"    {run['command']}"]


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
