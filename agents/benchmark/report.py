"""``nonholo benchmark report DIR``: rliable's statistics of a benchmark's episodes.

Scores
------
* **success**: per training run and evaluation task (a task's evaluation set), the fraction
  of its held-out episodes that succeeded.
* **normalised return**: the run's mean return on the evaluation task, mapped so that the
  random policy in the same action mode scores 0 and the best analytic controller 1.

An *agent* is an algorithm in an action mode (``ppo/nu``); its score matrix has one row per
training seed and one column per evaluation task it was run on.  Aggregates (median, IQM,
mean, optimality gap) come with 95% stratified-bootstrap confidence intervals
(:func:`rliable.library.get_interval_estimates`, ``reps`` replications, seeded: see
:func:`seeded`), performance
profiles with :func:`rliable.library.create_performance_profile`, and the probability of
improvement between two agents on the evaluation tasks both ran
(:func:`rliable.metrics.probability_of_improvement`).  Analytic controllers have no training
seeds: they appear as reference values (their success with a Wilson 95% interval over
episodes).  Sample-efficiency curves are the IQM over seeds of the training runs' own
evaluations (``evaluations.npz``) against env steps.
"""

from __future__ import annotations

import json
import math
from collections import defaultdict
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

from agents._io import save_figure, write_json, write_text
from agents.compare import PAIRED_METRIC, EpisodeRecord, paired, wilson
from nonholo_envs._extras import require

METRICS = ("Median", "IQM", "Mean", "Optimality Gap")
#: bootstrap replications of every interval (rliable's default is 50,000; 2,000 keeps a
#: report of a few hundred runs under a minute and moves the 95% bounds by < 0.01)
REPS = 2000
#: a learned run is *beyond* the analytic reference on an evaluation set when it succeeds in
#: at least this fraction of the episodes and its paired error is lower by more than the CI
#: (issue 18's bar: >= 95% success where ``lean`` has 50% / 80%, and a lower tracking error)
BEYOND_SUCCESS = 0.95


@contextmanager
def seeded(seed: int):
    """numpy's global RNG seeded for the block, then restored: rliable 1.2's stratified
    bootstrap draws its resamples from ``np.random`` and ignores its ``random_state``, so
    this is what makes a report's intervals reproducible."""
    state = np.random.get_state()
    np.random.seed(seed)
    try:
        yield np.random.RandomState(seed)
    finally:
        np.random.set_state(state)


def stored_spec(out: Path):
    """The spec the benchmark folder ``out`` last ran (``out/spec.json``; None without)."""
    from agents.benchmark.spec import BenchmarkSpec

    path = Path(out) / "spec.json"
    return BenchmarkSpec.from_dict(json.loads(path.read_text())) if path.is_file() else None


def current_results(out: str | Path) -> tuple[list[Path], list[str]]:
    """The ``result.json`` files of the finished cells of ``out`` that its spec
    (``out/spec.json``, the spec last run) defines as they are, and the ids of the stored
    cells left out: not in that spec, or finished under another definition (the next run
    redoes them).  Without ``spec.json`` every finished cell counts."""
    from agents.benchmark.run import cell_dir, is_done

    out = Path(out)
    found = sorted((out / "cells").rglob("result.json"))
    spec = stored_spec(out)
    if spec is None:
        return found, []
    kept = sorted(cell_dir(out, c) / "result.json" for c in spec.cells() if is_done(out, c, spec))
    current = set(kept)
    left_out = [str(json.loads(r.read_text()).get("cell")) for r in found if r not in current]
    return kept, left_out


def read_episodes(out: str | Path, results: list[Path] | None = None) -> list[dict[str, Any]]:
    """Every episode row of the finished cells of the benchmark folder ``out`` (``results``:
    their ``result.json`` files; None: :func:`current_results`'s)."""
    out = Path(out)
    rows = []
    for result in current_results(out)[0] if results is None else results:
        rows += [json.loads(line) for line in
                 (result.parent / "episodes.jsonl").read_text().splitlines() if line]
    if not rows:
        raise ValueError(f"{out} holds no finished cell (cells/*/result.json): run "
                         f"`nonholo benchmark run SPEC --out {out}` first")
    return rows


def agent_figures(out: str | Path, run_dir: str | Path, reps: int = REPS) -> dict[str, Any]:
    """The benchmark figures of the learned agent that ``run_dir`` trained: ``run_dir`` is
    the model's folder of a finished cell of the benchmark folder ``out``
    (:func:`agents.benchmark.run.model_folder`: its ``run``, or its ``clone`` for a clone
    alone), and the agent is
    its algorithm label in its action mode on its task, over every training seed that
    finished (:func:`current_results`).  Per evaluation set: the success rate per seed,
    their IQM with a 95% stratified-bootstrap CI, the episodes that ended early (by
    termination), the median final error over all episodes, and the task's analytic
    controllers (success with a Wilson 95% interval), and (``paired``) each seed against
    the best of them episode by episode (:func:`against_analytic`); ``commands``: the cell's
    :func:`agents.benchmark.run.cell_commands`.  ValueError when ``run_dir`` is no
    such run."""
    import warnings

    require("benchmark", "a card's benchmark figures")
    with warnings.catch_warnings():  # arch 7 warns that rliable passes a RandomState
        warnings.simplefilter("ignore", FutureWarning)
        return _agent_figures(Path(out), Path(run_dir).resolve(), reps)


def _agent_figures(out: Path, run_dir: Path, reps: int) -> dict[str, Any]:
    from agents.benchmark.run import cell_commands, model_folder

    results, _ = current_results(out)
    records = {p: json.loads(p.read_text()) for p in results}
    mine = next((r for p, r in records.items() if r.get("kind") == "learned" and model_folder(
        p.parent, result=r).resolve() == run_dir), None)
    if mine is None:
        raise ValueError(f"{run_dir} is not the run of a finished learned cell of the "
                         f"benchmark {out} (cells/TASK/MODE/LABEL/seedN/run, or .../clone "
                         f"for a clone alone)")
    same = [p for p, r in records.items() if r["task"] == mine["task"] and (
        r["kind"] == "analytic" or (r["kind"] == "learned" and r["policy"] == mine["policy"]
                                    and r["action_mode"] == mine["action_mode"]))]
    rows = read_episodes(out, same)
    agent = f"{mine['policy']}/{mine['action_mode']}"
    m = score_matrices(rows)
    spec = stored_spec(out)
    cell = next((c for c in spec.cells() if c.id == mine["cell"]), None) if spec else None
    figures: dict[str, Any] = {
        "benchmark": str(out), "cell": mine["cell"], "task": mine["task"],
        "env_id": mine["env"], "agent": agent, "model": mine.get("model", "final"),
        "seeds": m["seeds"][agent],
        "episode_seeds": sorted({r["episode_seed"] for r in rows}),
        "timesteps": {str(records[p]["train_seed"]): records[p].get("timesteps")
                      for p in same if records[p]["kind"] == "learned"},
        "spec_seeds": list(spec.seeds) if spec else None,
        "commands": cell_commands(cell) if cell is not None else [], "evaluations": {}}
    order = [e.name for e in cell.task.evaluate] if cell is not None else []

    def spec_order(name: str) -> tuple[int, str]:  # the spec's order of the evaluation sets
        return (order.index(name) if name in order else len(order), name)

    pairs = against_analytic(rows)
    names = [t.split("/", 1)[1] for t in m["tasks"][agent]]
    for j, name in sorted(enumerate(names), key=lambda jn: spec_order(jn[1])):
        etask = m["tasks"][agent][j]
        col = m["success"][agent][:, [j]]
        iqm = _iqm(col, reps)
        eps = [r for r in rows if r["kind"] == "learned" and r["eval"] == name]
        ended: dict[str, int] = defaultdict(int)
        for r in eps:
            if r["termination"]:
                ended[r["termination"]] += 1
        entry: dict[str, Any] = {
            "per_seed": col[:, 0].tolist(), "episodes": len(eps), "ended": dict(ended),
            "final_error_median": _median(eps, "final_error"), "analytic": {}}
        if iqm is not None:
            entry["iqm"], entry["ci"] = iqm[0], [iqm[1], iqm[2]]
        for ctrl, a in sorted(m["analytic"].get(etask, {}).items()):
            eps_c = [r for r in rows if r["kind"] == "analytic" and r["policy"] == ctrl
                     and r["eval"] == name]
            entry["analytic"][ctrl] = {"action_mode": a["action_mode"], "success": a["success"],
                                       "success_ci": list(a["success_ci"]),
                                       "final_error_median": _median(eps_c, "final_error")}
        pair = pairs.get(etask)
        if pair is not None and agent in pair["agents"]:
            entry["paired"] = {k: pair[k] for k in ("reference", "reference_mode", "metric")}
            entry["paired"].update(pair["agents"][agent])
        figures["evaluations"][name] = entry
    return figures


def _iqm(col: np.ndarray, reps: int) -> tuple[float, float, float] | None:
    """(IQM, 95% CI low, high) over the rows (training seeds) of the one-column score matrix
    ``col`` (:func:`interval_estimates`; None when incomplete)."""
    point, ci = interval_estimates({"x": col}, reps)
    if "x" not in point:
        return None
    return float(point["x"][1]), float(ci["x"][0][1]), float(ci["x"][1][1])


def _median(rows: list[dict[str, Any]], key: str) -> float | None:
    values = [r[key] for r in rows if r.get(key) is not None and math.isfinite(r[key])]
    return float(np.median(values)) if values else None


def _aggregate(x: np.ndarray) -> np.ndarray:
    from rliable import metrics

    return np.array([metrics.aggregate_median(x), metrics.aggregate_iqm(x),
                     metrics.aggregate_mean(x), metrics.aggregate_optimality_gap(x)])


def _runs(rows: list[dict[str, Any]]) -> dict[tuple, list[dict[str, Any]]]:
    """The episode rows of each run on each evaluation task: (kind, policy, action mode,
    training seed, ``task/eval``) -> rows."""
    runs: dict[tuple, list[dict[str, Any]]] = defaultdict(list)
    for r in rows:
        runs[(r["kind"], r["policy"], r["action_mode"], r["train_seed"],
              f"{r['task']}/{r['eval']}")].append(r)
    return runs


def score_matrices(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """The per-run scores: {"tasks": {agent: [eval task, ...]}, "success": {agent: (seeds x
    tasks)}, "return": {...}, "seeds": {agent: [...]}, "analytic": {eval task: {controller:
    {...}}}, "random": {(eval task, mode): mean return}}."""
    analytic: dict[str, dict[str, Any]] = defaultdict(dict)
    random: dict[tuple[str, str], float] = {}
    learned: dict[str, dict[tuple[int, str], tuple[float, float]]] = defaultdict(dict)
    for (kind, policy, mode, seed, etask), eps in _runs(rows).items():
        succ = float(np.mean([e["success"] for e in eps]))
        ret = float(np.mean([e["return"] for e in eps]))
        if kind == "analytic":
            k = sum(bool(e["success"]) for e in eps)
            analytic[etask][policy] = {"action_mode": mode, "success": succ,
                                       "success_ci": wilson(k, len(eps)), "return": ret,
                                       "episodes": len(eps)}
        elif kind == "random":
            random[(etask, mode)] = ret
        else:
            learned[f"{policy}/{mode}"][(seed, etask)] = (succ, ret)
    out: dict[str, Any] = {"tasks": {}, "seeds": {}, "success": {}, "return": {},
                           "analytic": dict(analytic), "random": random}
    for agent, cells in sorted(learned.items()):
        seeds = sorted({s for s, _ in cells})
        tasks = sorted({t for _, t in cells})
        mode = agent.split("/", 1)[1]
        succ = np.full((len(seeds), len(tasks)), np.nan)
        ret = np.full((len(seeds), len(tasks)), np.nan)
        for i, s in enumerate(seeds):
            for j, t in enumerate(tasks):
                if (s, t) in cells:
                    succ[i, j], raw = cells[(s, t)]
                    ret[i, j] = _normalise(raw, t, mode, analytic, random)
        out["tasks"][agent] = tasks
        out["seeds"][agent] = seeds
        out["success"][agent] = succ
        out["return"][agent] = ret
    return out


def _normalise(raw: float, etask: str, mode: str, analytic, random) -> float:
    best = max((a["return"] for a in analytic.get(etask, {}).values()), default=math.nan)
    zero = random.get((etask, mode), math.nan)
    if not (math.isfinite(best) and math.isfinite(zero)) or best == zero:
        return math.nan
    return (raw - zero) / (best - zero)


def against_analytic(rows: list[dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """Every learned training run against the best analytic controller of its evaluation
    set (the highest success rate; ties: the first by name), episode by episode on the same
    held-out episodes (:func:`agents.compare.paired`).

    The error is the task's :data:`agents.compare.PAIRED_METRIC` (lower is better).  Per
    evaluation set ``{"reference", "reference_mode", "reference_success",
    "reference_median", "metric", "agents": {agent: {"seeds", "success",
    "median_difference", "ci", "beyond"}}}``, one entry per training seed in each list;
    ``median_difference`` is the median over episodes of learned - reference, and ``beyond``
    is whether that seed succeeds in >= :data:`BEYOND_SUCCESS` of the episodes with an
    error lower by more than its 95% bootstrap CI (``ci[1] < 0``).  Evaluation sets without
    an analytic controller, or whose rows lack the error, are left out."""
    import nonholo_envs

    runs = _runs(rows)

    def records(eps: list[dict[str, Any]], metric: str) -> list[EpisodeRecord]:
        return [EpisodeRecord(int(e["episode_seed"]), float(e["return"]), bool(e["success"]),
                              int(e["steps"]), e.get("termination"),
                              {metric: float(e[metric])} if e.get(metric) is not None else {})
                for e in eps]

    out: dict[str, dict[str, Any]] = {}
    for t in sorted({k[4] for k in runs}):
        analytic = {k[1]: eps for k, eps in runs.items() if k[4] == t and k[0] == "analytic"}
        if not analytic:
            continue
        rates = {c: float(np.mean([e["success"] for e in eps])) for c, eps in analytic.items()}
        ref = max(sorted(rates), key=rates.__getitem__)
        metric = PAIRED_METRIC.get(nonholo_envs.task_name(analytic[ref][0]["env"]))
        ref_rows = analytic[ref]
        if metric is None or any(e.get(metric) is None for e in ref_rows):
            continue
        ref_recs = records(ref_rows, metric)
        entry: dict[str, Any] = {
            "reference": ref, "reference_mode": ref_rows[0]["action_mode"],
            "reference_success": rates[ref],
            "reference_median": _median(ref_rows, metric), "metric": metric, "agents": {}}
        learned = sorted(k for k in runs if k[4] == t and k[0] == "learned")
        for key in learned:
            eps = runs[key]
            pr = paired(ref_recs, records(eps, metric), metric)
            if not math.isfinite(pr["median_difference"]):
                continue
            success = float(np.mean([e["success"] for e in eps]))
            a = entry["agents"].setdefault(f"{key[1]}/{key[2]}", {
                "seeds": [], "success": [], "median_difference": [], "ci": [], "beyond": []})
            a["seeds"].append(key[3])
            a["success"].append(success)
            a["median_difference"].append(pr["median_difference"])
            a["ci"].append(pr["ci"])
            a["beyond"].append(bool(success >= BEYOND_SUCCESS and pr["ci"][1] < 0))
        if entry["agents"]:
            out[t] = entry
    return out


def paired_cells(seeds: dict[str, Any]) -> tuple[str, str]:
    """An agent's entry of :func:`against_analytic` as two table cells: the per-seed median
    differences with their 95% CIs, and the count of seeds beyond the reference."""
    diffs = ", ".join(f"{d:+.3g} [{lo:+.3g}, {hi:+.3g}]"
                      for d, (lo, hi) in zip(seeds["median_difference"], seeds["ci"]))
    return diffs, f"{sum(seeds['beyond'])} of {len(seeds['beyond'])}"


def against_analytic_lines(table: dict[str, dict[str, Any]]) -> list[str]:
    """The markdown section of :func:`against_analytic`'s ``table`` (no lines if empty)."""
    if not table:
        return []
    lines = ["## Against the best analytic controller, episode by episode", "",
             "Each training seed on the same held-out episodes as the evaluation set's best "
             "analytic controller: its success, and the median over episodes of (learned - "
             "analytic) of the task's error (`tracking_rmse`: over the whole episode, a lost "
             "reference counted; `final_error`) with its 95% bootstrap CI; negative is better. "
             f"*Beyond*: the seeds that succeed in >= {BEYOND_SUCCESS:.0%} of the episodes and "
             "whose error is lower by more than the CI.", "",
             "| evaluation task | analytic: success, median error | agent | success per seed "
             "| error difference per seed [95% CI] | beyond |", "|---|---|---|---|---|---|"]
    for t, e in table.items():
        ref = (f"{e['reference']} ({e['reference_mode']}): {e['reference_success']:.2f}, "
               f"{e['metric']} {e['reference_median']:.3g}")
        for agent, a in e["agents"].items():
            diffs, beyond = paired_cells(a)
            lines.append(f"| {t} | {ref} | {agent} | "
                         f"{', '.join(f'{s:.2f}' for s in a['success'])} | {diffs} | "
                         f"{beyond} |")
    return lines + [""]


def interval_estimates(scores: dict[str, np.ndarray], reps: int = REPS, seed: int = 0):
    """rliable's (point estimates, 95% CIs) of :data:`METRICS` for every agent's matrix
    (incomplete matrices, with a missing run, are left out)."""
    from rliable import library as rly

    full = {k: v for k, v in scores.items() if v.size and np.all(np.isfinite(v))}
    if not full:
        return {}, {}
    with seeded(seed) as rs:
        return rly.get_interval_estimates(full, _aggregate, reps=reps, random_state=rs)


def improvement(scores: dict[str, np.ndarray], tasks: dict[str, list[str]],
                reps: int = REPS, seed: int = 0) -> dict[str, dict[str, Any]]:
    """P(X > Y) with its 95% CI for every pair of agents that share evaluation tasks (same
    algorithm in two action modes, or two algorithms in one mode)."""
    from rliable import library as rly
    from rliable import metrics

    agents = sorted(k for k, v in scores.items() if v.size and np.all(np.isfinite(v)))
    pairs = {}
    for i, x in enumerate(agents):
        for y in agents[i + 1:]:
            ax, mx = x.split("/", 1)
            ay, my = y.split("/", 1)
            if ax != ay and mx != my:
                continue
            shared = [t for t in tasks[x] if t in tasks[y]]
            if not shared:
                continue
            sx = scores[x][:, [tasks[x].index(t) for t in shared]]
            sy = scores[y][:, [tasks[y].index(t) for t in shared]]
            pairs[f"{x} > {y}"] = (sx, sy, shared)
    if not pairs:
        return {}
    with seeded(seed) as rs:
        points, cis = rly.get_interval_estimates(
            {k: (sx, sy) for k, (sx, sy, _) in pairs.items()},
            metrics.probability_of_improvement, reps=reps, random_state=rs)
    return {k: {"probability": float(points[k]), "ci": [float(c) for c in np.ravel(cis[k])],
                "tasks": pairs[k][2]} for k in pairs}


def learning_curves(out: Path, reps: int = REPS, seed: int = 0,
                    results: list[Path] | None = None) -> dict[str, Any]:
    """Per training task and agent: env steps, and the IQM over seeds (with 95% CI) of the
    mean return of the runs' evaluations (``evaluations.npz``; ``results`` as in
    :func:`read_episodes`)."""
    from rliable import library as rly
    from rliable import metrics

    runs: dict[tuple[str, str], list[tuple[np.ndarray, np.ndarray]]] = defaultdict(list)
    for result in current_results(out)[0] if results is None else results:
        rec = json.loads(result.read_text())
        npz = result.parent / "run" / "evaluations.npz"
        if rec.get("kind") != "learned" or not npz.is_file():
            continue
        data = np.load(npz)
        runs[(rec["task"], f"{rec['policy']}/{rec['action_mode']}")].append(
            (data["timesteps"], data["results"].mean(axis=1)))
    curves: dict[str, Any] = {}
    for (task, agent), series in sorted(runs.items()):
        n = min(len(t) for t, _ in series)
        if n == 0:
            continue
        steps = series[0][0][:n]
        scores = np.stack([r[:n] for _, r in series])[:, None, :]  # runs x 1 task x frames

        def per_frame(s):
            return np.array([metrics.aggregate_iqm(s[..., f]) for f in range(s.shape[-1])])

        with seeded(seed) as rs:
            point, ci = rly.get_interval_estimates({agent: scores}, per_frame, reps=reps,
                                                   random_state=rs)
        curves.setdefault(task, {})[agent] = {"timesteps": steps.tolist(),
                                              "iqm": point[agent].tolist(),
                                              "ci": np.asarray(ci[agent]).tolist(),
                                              "runs": len(series)}
    return curves


def headline_table(out: Path, per_task: dict[str, Any],
                   analytic: dict[str, dict[str, Any]]) -> list[str]:
    """The report's summary (``report/headline.md``, the README's table): on each task's
    first evaluation set (the spec's), every agent's success IQM over training seeds [95% CI]
    with its per-seed rates, and the analytic controllers' success [Wilson 95%]."""
    spec = stored_spec(out)
    first = [f"{t.name}/{t.evaluate[0].name if t.evaluate else 'nominal'}"
             for t in (spec.tasks if spec else ())] or sorted(set(per_task) | set(analytic))
    episodes = spec.episodes if spec else None
    lines = [f"| task, evaluation set | policy (action mode) | training seeds | success "
             f"({episodes or 'all'} held-out episodes per seed) | per seed |",
             "|---|---|---|---|---|"]
    for t in first:
        for agent, e in sorted(per_task.get(t, {}).items()):
            policy, mode = agent.split("/", 1)
            lines.append(f"| {t} | {policy} ({mode}) | {len(e['per_seed'])} | IQM "
                         f"{_fmt_ci(e['iqm'], e['ci'])} | "
                         f"{', '.join(f'{v:.2f}' for v in e['per_seed'])} |")
        for ctrl, a in sorted(analytic.get(t, {}).items()):
            lines.append(f"| {t} | {ctrl} ({a['action_mode']}, analytic) | - | "
                         f"{_fmt_ci(a['success'], a['success_ci'])} | - |")
    return lines


def _fmt_ci(point: float, ci) -> str:
    return f"{point:.2f} [{ci[0]:.2f}, {ci[1]:.2f}]"


def report(out: str | Path, reps: int = REPS) -> Path:
    """Write ``out/report/report.md``, ``report.json`` and the figures; returns the folder."""
    import warnings

    require("benchmark", "nonholo benchmark report")

    with warnings.catch_warnings():  # arch 7 warns that rliable passes a RandomState
        warnings.simplefilter("ignore", FutureWarning)
        return _report(Path(out), reps)


def _report(out: Path, reps: int) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from rliable import library as rly
    from rliable import plot_utils

    results, left_out = current_results(out)
    rows = read_episodes(out, results)
    m = score_matrices(rows)
    dest = out / "report"
    dest.mkdir(parents=True, exist_ok=True)
    result: dict[str, Any] = {"agents": {}, "analytic": m["analytic"],
                              "random": {f"{t} ({mode})": v for (t, mode), v in
                                         m["random"].items()},
                              "metrics": list(METRICS), "reps": reps}
    lines = ["# nonholo benchmark report", "",
             f"{len(rows)} held-out episodes from {out}. Agents: an algorithm in an action "
             f"mode, one score per training seed and evaluation task; 95% stratified-bootstrap "
             f"confidence intervals ({reps} replications, rliable).", ""]
    if left_out:
        lines += [f"Left out: {len(left_out)} stored cell(s) that `spec.json` does not define "
                  f"as they ran (the next `nonholo benchmark run` redoes them): "
                  f"{', '.join(left_out)}.", ""]
    result["left_out"] = left_out
    figures = []
    for score in ("success", "return"):
        points, cis = interval_estimates(m[score], reps)
        for agent in m[score]:
            entry = result["agents"].setdefault(agent, {"seeds": m["seeds"][agent],
                                                        "tasks": m["tasks"][agent]})
            entry[score] = m[score][agent].tolist()
            if agent in points:
                entry[f"{score}_aggregates"] = {
                    name: {"point": float(points[agent][i]),
                           "ci": [float(cis[agent][0][i]), float(cis[agent][1][i])]}
                    for i, name in enumerate(METRICS)}
        title = "Success rate" if score == "success" else "Normalised return (random 0, best " \
                                                           "analytic 1)"
        lines += [f"## {title}", "", "| agent | seeds | tasks | " + " | ".join(METRICS) + " |",
                  "|---|---|---|" + "---|" * len(METRICS)]
        for agent in m[score]:
            if agent in points:
                vals = [_fmt_ci(points[agent][i], (cis[agent][0][i], cis[agent][1][i]))
                        for i in range(len(METRICS))]
            else:
                vals = ["incomplete"] * len(METRICS)
            lines.append(f"| {agent} | {len(m['seeds'][agent])} | {len(m['tasks'][agent])} | "
                         + " | ".join(vals) + " |")
        lines.append("")
        if points:
            fig, _ = plot_utils.plot_interval_estimates(
                points, cis, metric_names=list(METRICS), algorithms=sorted(points),
                xlabel=title, xlabel_y_coordinate=-0.3)
            figures.append(save_figure(fig, dest / f"aggregate_{score}.png"))
            plt.close(fig)
    # per evaluation task: every agent's IQM over seeds beside the analytic controllers
    etasks = sorted({t for ts in m["tasks"].values() for t in ts} | set(m["analytic"]))
    lines += ["## Per evaluation task (success rate)", "",
              "Learned: IQM over training seeds [95% CI]; analytic: rate over episodes "
              "[Wilson 95%].", "", "| evaluation task | policy | success | seeds |",
              "|---|---|---|---|"]
    per_task: dict[str, Any] = {}
    for t in etasks:
        for agent, tasks in m["tasks"].items():
            if t not in tasks:
                continue
            col = m["success"][agent][:, [tasks.index(t)]]
            ran = np.isfinite(col[:, 0])  # an agent's seeds on other tasks may not run here
            col = col[ran]
            iqm = _iqm(col, reps)
            if iqm is not None:
                p, lo, hi = iqm
                per_task.setdefault(t, {})[agent] = {
                    "iqm": p, "ci": [lo, hi], "per_seed": col[:, 0].tolist(),
                    "seeds": [s for s, r in zip(m["seeds"][agent], ran) if r]}
                lines.append(f"| {t} | {agent} | {_fmt_ci(p, (lo, hi))} | "
                             f"{', '.join(f'{v:.2f}' for v in col[:, 0])} |")
        for ctrl, a in sorted(m["analytic"].get(t, {}).items()):
            lines.append(f"| {t} | {ctrl} ({a['action_mode']}, analytic) | "
                         f"{_fmt_ci(a['success'], a['success_ci'])} | - |")
    result["per_task"] = per_task
    lines.append("")
    headline = headline_table(out, per_task, m["analytic"])
    write_text(dest / "headline.md", "\n".join(headline) + "\n")
    lines[lines.index("## Success rate"):lines.index("## Success rate")] = [
        "## Headline", "", *headline, ""]
    # performance profiles of the success rate, over the agents with complete matrices
    full = {k: v for k, v in m["success"].items() if v.size and np.all(np.isfinite(v))}
    if full:
        taus = np.linspace(0.0, 1.0, 51)
        with seeded(0):
            prof, prof_cis = rly.create_performance_profile(full, taus, reps=reps)
        fig, ax = plt.subplots(figsize=(6, 4))
        plot_utils.plot_performance_profiles(prof, taus, performance_profile_cis=prof_cis,
                                             xlabel=r"success rate $\tau$", ax=ax)
        ax.legend(sorted(full), loc="lower left", fontsize=8)
        figures.append(save_figure(fig, dest / "performance_profiles.png"))
        plt.close(fig)
    beyond = against_analytic(rows)
    result["against_analytic"] = beyond
    lines += against_analytic_lines(beyond)
    prob = improvement(m["success"], m["tasks"], reps)
    result["probability_of_improvement"] = prob
    if prob:
        lines += ["## Probability of improvement (success rate)", "",
                  "| pair | P(X > Y) | evaluation tasks |", "|---|---|---|"]
        for k, v in prob.items():
            lines.append(f"| {k} | {_fmt_ci(v['probability'], v['ci'])} | "
                         f"{len(v['tasks'])} |")
        lines.append("")
    curves = learning_curves(out, reps, results=results)
    result["learning_curves"] = curves
    for task, agents in curves.items():
        fig, ax = plt.subplots(figsize=(6, 4))
        for agent, c in agents.items():
            x = np.asarray(c["timesteps"])
            ax.plot(x, c["iqm"], label=f"{agent} ({c['runs']} runs)")
            ax.fill_between(x, c["ci"][0], c["ci"][1], alpha=0.2)
        ax.set_xlabel("env steps")
        ax.set_ylabel("evaluation return (IQM over seeds)")
        ax.set_title(task)
        ax.legend(fontsize=8)
        figures.append(save_figure(fig, dest / f"curves_{task}.png"))
        plt.close(fig)
    lines += [f"![{f.stem}]({f.name})" for f in figures]
    for stale in set(dest.glob("*.png")) - {Path(f) for f in figures}:
        stale.unlink()  # a figure of an earlier report this one has nothing to draw for
    write_text(dest / "report.md", "\n".join(lines) + "\n")
    write_json(dest / "report.json", result)
    return dest
