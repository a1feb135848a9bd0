"""Learned and analytic policies on the same seeded episodes (``nonholo compare``).

Every policy runs through one evaluation loop (:func:`evaluate`) on episodes ``seed,
seed + 1, ...``: the same initial states, references and plant parameters, since everything an
env draws at reset comes from its seeded ``np_random`` and not from the action mode.  Each
policy gets the env in its own action mode (analytic controllers their natural one, learned
agents the one they were trained in); the scenario sets the plant.
"""

from __future__ import annotations

import json
import math
import sys
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

import nonholo_envs
from agents._io import jsonable, policy_color, save_figure, write_json, write_text
from nonholo_envs._progress import progress
from nonholo_envs.envs.references import Circle

#: Table 5.1 cases 1-6 (the plant's values; every policy keeps its nominal DiskParams())
SCENARIOS = ("nominal", *(f"table5.1-case{k}" for k in range(1, 7)), "rotor-limits",
             "disturbed")
#: the disk tasks (:func:`nonholo_envs.task_name`: every version of their ids)
DISK_TASKS = ("DiskTrack", "DiskPointToPoint")


#: what every policy's evaluation env gets unless the caller sets it: a DiskTrack episode whose
#: contact point strays more than 5 m from the reference ends as ``lost_reference`` (a runaway
#: reported as such, not as a "time limit" episode hundreds of metres away)
EVAL_DEFAULTS: dict[str, dict[str, Any]] = {"DiskTrack": {"max_tracking_error": 5.0}}
#: bootstrap replications of the medians' confidence intervals
REPS = 2000


def evaluation_kwargs(env_id: str, scenario: str = "nominal",
                      env_kwargs: dict[str, Any] | None = None) -> dict[str, Any]:
    """The env kwargs of an evaluation: :data:`EVAL_DEFAULTS` of its task, the scenario's,
    then the caller's (which win)."""
    return {**EVAL_DEFAULTS.get(nonholo_envs.task_name(env_id), {}),
            **scenario_kwargs(env_id, scenario), **(env_kwargs or {})}


def scenario_kwargs(env_id: str, scenario: str) -> dict[str, Any]:
    """Env kwargs of a scenario.

    ``table5.1-caseK``: the plant has Table 5.1's case-K parameters while the env's layer and
    every policy keep the nominal DiskParams(); ``rotor-limits``: rotor-speed bound 200 rad/s
    (half the default); ``disturbed``: random torques of standard deviation (2, 0.5, 0.5) N m
    on (psi1, alpha1, alpha2), redrawn every step.
    """
    if scenario not in SCENARIOS:
        raise ValueError(f"unknown scenario {scenario!r}; allowed: {', '.join(SCENARIOS)}")
    if scenario == "nominal":
        return {}
    if nonholo_envs.task_name(env_id) not in DISK_TASKS:
        raise ValueError(f"scenario {scenario!r} is defined for the disk tasks "
                         f"({', '.join(DISK_TASKS)}); {env_id} has 'nominal' only")
    from nonholo_envs.envs import DiskLimits
    from nonholo_envs.plants import DiskParams, table_5_1

    if scenario.startswith("table5.1-case"):
        case = int(scenario[-1])
        return {"params": table_5_1(case), "nominal_params": DiskParams()}
    if scenario == "rotor-limits":
        return {"limits": DiskLimits(rotor_speed=(200.0, 200.0))}
    return {"torque_disturbance": (2.0, 0.5, 0.5)}


@dataclass
class EpisodeRecord:
    """One episode: scalars plus the traces the figures use."""

    seed: int
    ret: float
    success: bool
    steps: int
    termination: str | None
    metrics: dict[str, float]
    traces: dict[str, list] = field(default_factory=dict)


def _metrics(env, infos: list[dict], rotor: list[float], ended: bool,
             start_distance: float) -> dict[str, float]:
    """The episode's metrics; ``ended``: it ended before its horizon (a termination).

    Errors do not flatter an early end: DiskTrack's ``tracking_rmse`` runs over the whole
    horizon, each step after the end counted at the lost bound (the env's
    ``max_tracking_error``, else the largest error of the episode), and an ended episode's
    ``final_error`` is that bound (``tracking_rmse_run``: over the steps run only);
    DiskPointToPoint's ``final_error`` of an ended episode is at least the start's distance
    from the target (no progress credited).  ``cost``: the sum of ``info["cost"]``."""
    base = env.unwrapped
    task = nonholo_envs.task_name(base.spec.id)
    torque = np.array([i["torque"] for i in infos])
    out = {"effort_rms": float(np.sqrt(np.mean(np.sum(torque**2, axis=1))))}
    last = infos[-1]
    if task == "DiskTrack":
        err = np.array([i["tracking_error"] for i in infos])
        horizon = max(len(err), int(round(base.episode_seconds / base.dt)))
        bound = base.max_tracking_error or float(np.max(err))
        lost = horizon - len(err) if ended else 0
        out["tracking_rmse"] = float(np.sqrt((np.sum(err**2) + lost * bound**2) / horizon))
        out["tracking_rmse_run"] = float(np.sqrt(np.mean(err**2)))
        out["final_error"] = bound if ended else float(err[-1])
    elif task == "DiskPointToPoint":
        dist = float(last.get("final_position_error", last["distance"]))
        out["final_error"] = max(dist, start_distance) if ended else dist
        out["final_velocity_error"] = float(last.get("final_velocity_error", math.nan))
    else:
        out["violations"] = float(last["violations"])
    if "cost" in last:
        out["cost"] = float(sum(i["cost"] for i in infos))
    if rotor:
        out["peak_rotor_speed"] = float(np.max(rotor))
    return out


def evaluate(policy, env, seeds, record_traces: bool = True,
             what: str | None = None) -> list[EpisodeRecord]:
    """Run ``policy`` (SB3-style ``predict``) on ``env`` for the episodes ``seeds``
    (progress on stderr as ``what`` when it takes a while: :mod:`nonholo_envs._progress`).

    On a circle reference the metrics include ``radius_error``: |mean distance of the contact
    point from the centre over the second half of the episode - R|, chapter 5's measure.
    """
    task = nonholo_envs.task_name(env.unwrapped.spec.id)
    disk = task in DISK_TASKS
    records = []
    seeds = list(seeds)
    for seed in progress(seeds, len(seeds), what or "evaluate"):
        obs, _ = env.reset(seed=int(seed))
        base = env.unwrapped
        start_distance = (float(np.hypot(*(base.target - base.start)))
                          if task == "DiskPointToPoint" else math.nan)
        state, start = None, np.array([True])
        infos, rotor, ret = [], [], 0.0
        traces: dict[str, list] = {"t": [], "contact": [], "lean": [], "torque": [],
                                   "error": [], "x": []}
        while True:
            action, state = policy.predict(obs, state, start, deterministic=True)
            start = np.array([False])
            obs, reward, terminated, truncated, info = env.step(action)
            ret += float(reward)
            infos.append(info)
            phys = env.unwrapped.physical_state()
            if disk:
                rotor.append(float(np.max(np.abs(phys["qd"][3:5]))))
            if record_traces:
                traces["t"].append(info["time"])
                traces["torque"].append(np.asarray(info["torque"]).tolist())
                if disk:
                    traces["contact"].append(phys["contact"].tolist())
                    traces["lean"].append(float(phys["q"][0] - math.pi / 2))
                    traces["error"].append(float(info.get("tracking_error",
                                                          info.get("distance", 0.0))))
                else:
                    traces["x"].append(float(phys["q"][0]))
                    traces["lean"].append(float(phys["q"][2]))  # load swing alpha
            if terminated or truncated:
                break
        metrics = _metrics(env, infos, rotor, terminated, start_distance)
        if not disk:  # the crane: distance from x_f at the end
            metrics["final_error"] = abs(float(phys["q"][0]) - env.unwrapped.x_f)
        ref = getattr(env.unwrapped, "reference", None)
        if isinstance(ref, Circle) and record_traces:  # chapter 5's measure: the circle radius
            c = np.array(traces["contact"])[len(traces["contact"]) // 2:]
            radius = float(np.mean(np.hypot(*(c - np.asarray(ref.center)).T)))
            metrics["radius_error"] = abs(radius - ref.radius)
        records.append(EpisodeRecord(int(seed), ret, bool(info.get("is_success", False)),
                                     len(infos), info.get("termination"), metrics,
                                     traces if record_traces else {}))
    return records


def wilson(successes: int, n: int, z: float = 1.959964) -> tuple[float, float]:
    """Wilson score 95% interval of a success rate of ``successes`` out of ``n``."""
    if n == 0:
        return math.nan, math.nan
    p = successes / n
    d = 1 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return max(0.0, min(p, c - h)), min(1.0, max(p, c + h))  # p inside despite rounding


def median_ci(values, reps: int = REPS, seed: int = 0) -> tuple[float, float, float]:
    """(median, 95% percentile-bootstrap interval) of the finite ``values``."""
    v = np.asarray([x for x in values if x is not None and math.isfinite(x)], dtype=float)
    if v.size == 0:
        return math.nan, math.nan, math.nan
    boot = np.median(np.random.default_rng(seed).choice(v, (reps, v.size)), axis=1)
    lo, hi = np.percentile(boot, [2.5, 97.5])
    return float(np.median(v)), float(lo), float(hi)


def _summary(name: str, mode: str, recs: list[EpisodeRecord]) -> dict[str, Any]:
    """A policy's row: success with its Wilson interval; per metric the median over episodes
    with its bootstrap interval (``KEY_ci``) and the mean (``KEY_mean``); terminations and
    runaways (episodes ended ``lost_reference``)."""
    rets = np.array([r.ret for r in recs])
    keys = sorted({k for r in recs for k in r.metrics})
    k = sum(r.success for r in recs)
    row = {"policy": name, "action_mode": mode, "episodes": len(recs),
           "success_rate": k / len(recs), "success_ci": list(wilson(k, len(recs))),
           "return_mean": float(rets.mean()), "return_std": float(rets.std()),
           "return_median": float(np.median(rets)), "terminations": {},
           "runaways": sum(r.termination == "lost_reference" for r in recs)}
    for r in recs:
        if r.termination:
            row["terminations"][r.termination] = row["terminations"].get(r.termination, 0) + 1
    for key in keys:
        vals = [r.metrics.get(key, math.nan) for r in recs]
        med, lo, hi = median_ci(vals)
        row[key] = med
        row[f"{key}_ci"] = [lo, hi]
        finite = [v for v in vals if math.isfinite(v)]
        row[f"{key}_mean"] = float(np.mean(finite)) if finite else math.nan
    return row


#: the metric each task's pairing compares (lower is better)
PAIRED_METRIC = {"DiskTrack": "tracking_rmse", "DiskPointToPoint": "final_error",
                 "CraneTransport": "final_error"}


def paired(reference: list[EpisodeRecord], other: list[EpisodeRecord],
           metric: str) -> dict[str, Any]:
    """``other`` against ``reference`` episode by episode (same seeds): the median of
    other - reference of ``metric`` with its bootstrap 95% interval, the fraction of episodes
    where ``other`` is lower, and the success counts (both, reference only, other only,
    neither)."""
    ref = {r.seed: r for r in reference}
    pairs = [(ref[r.seed], r) for r in other if r.seed in ref]
    diffs = [o.metrics.get(metric, math.nan) - a.metrics.get(metric, math.nan)
             for a, o in pairs]
    med, lo, hi = median_ci(diffs)
    finite = [d for d in diffs if math.isfinite(d)]
    return {"metric": metric, "episodes": len(pairs), "median_difference": med,
            "ci": [lo, hi], "lower_fraction": (float(np.mean([d < 0 for d in finite]))
                                               if finite else math.nan),
            "both": sum(a.success and o.success for a, o in pairs),
            "reference_only": sum(a.success and not o.success for a, o in pairs),
            "other_only": sum(o.success and not a.success for a, o in pairs),
            "neither": sum(not (a.success or o.success) for a, o in pairs)}


def kwargs_notice(spec: str, trained: dict[str, Any], used: dict[str, Any]) -> str | None:
    """One line naming the env kwargs in which a learned model's evaluation differs from its
    training (None if none does): ``key: evaluated X, trained Y`` (``default``: not set)."""
    def show(d, key):
        return repr(d[key]) if key in d else "default"

    diff = [key for key in sorted(set(trained) | set(used))
            if json.dumps(trained.get(key), sort_keys=True, default=str)
            != json.dumps(used.get(key), sort_keys=True, default=str)]
    if not diff:
        return None
    parts = [f"{key}: evaluated {show(used, key)}, trained {show(trained, key)}" for key in diff]
    return f"notice: {spec} is evaluated away from its training env kwargs ({'; '.join(parts)})"


_COLUMNS = [("success_rate", "success [95% CI]", "{:.0%}"),
            ("tracking_rmse", "RMSE, full episode [m]", "{:.3g}"),
            ("final_error", "final error", "{:.3g}"),
            ("radius_error", "radius error [m]", "{:.3g}"),
            ("violations", "violations", "{:.1f}"),
            ("cost", "cost", "{:.3g}"),
            ("peak_rotor_speed", "peak rotor [rad/s]", "{:.0f}"),
            ("effort_rms", "effort RMS [N m]", "{:.3g}")]


def format_table(rows: list[dict[str, Any]]) -> str:
    """Markdown table of the summary rows: success with its Wilson 95% interval, medians over
    episodes with their bootstrap 95% intervals."""
    cols = [c for c in _COLUMNS if any(c[0] in r for r in rows)]
    head = ["policy", "mode", "return (median)"] + [c[1] for c in cols] + ["ended by"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        cells = [r["policy"], r["action_mode"], f"{r['return_median']:.1f}"]
        for key, _, fmt in cols:
            v = r.get(key, math.nan)
            ci = r.get("success_ci" if key == "success_rate" else f"{key}_ci")
            if v is None or (isinstance(v, float) and math.isnan(v)):
                cells.append("-")
            elif ci and all(math.isfinite(c) for c in ci):
                cells.append(f"{fmt.format(v)} [{fmt.format(ci[0])}, {fmt.format(ci[1])}]")
            else:
                cells.append(fmt.format(v))
        limit = r["episodes"] - sum(r["terminations"].values())
        ends = ", ".join([f"{k} x{v}" for k, v in r["terminations"].items()]
                         + ([f"time limit x{limit}"] if limit else []))
        cells.append(ends)
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


#: the env kwargs a learned policy is evaluated with as it was trained, unless the caller sets
#: them: its action mode and scale, its step, DiskTrack's reference, DiskPointToPoint's
#: ``guide`` (which adds the plan's entries to the observation the network reads) and the disk
#: tasks' ``observation_frame`` (the frame of the planar entries it reads)
TRAINED_KWARGS = ("action_mode", "reference", "dt", "action_scale", "guide",
                  "observation_frame")


def compare(env_id: str, policies: list[str], episodes: int = 10, seed: int = 0,
            scenario: str = "nominal", out: str | Path | None = None,
            env_kwargs: dict[str, Any] | None = None,
            zoo_dir: str | Path | None = None) -> tuple[list[dict], str]:
    """Run every policy on episodes ``seed .. seed + episodes - 1`` of ``env_id`` under
    ``scenario``; write ``out/report.md``, ``out/report.json`` and figures if ``out``.
    ``zoo:NAME`` policies are looked up in ``zoo_dir`` (default the user's zoo), then in the
    package's (:func:`agents.policies.zoo_dirs`).

    Returns the summary rows and the markdown table.
    """
    import gymnasium as gym

    from agents.policies import (
        ANALYTIC_POLICIES,
        LearnedPolicy,
        check_policy_spec,
        load_policy,
        natural_modes,
        zoo_path,
    )

    if env_id not in nonholo_envs.ENV_IDS:
        raise ValueError(f"unknown env id {env_id!r}; registered: "
                         f"{', '.join(nonholo_envs.ENV_IDS)}")
    if episodes <= 0:
        raise ValueError("episodes must be > 0")
    if not policies:
        raise ValueError("give at least one policy")
    for spec in policies:  # every name checked before any policy runs
        check_policy_spec(spec, env_id, zoo_dir)
    base = evaluation_kwargs(env_id, scenario, env_kwargs)
    seeds = list(range(seed, seed + episodes))
    rows, all_records, used, notices = [], {}, {}, []
    for spec in policies:
        kwargs = dict(base)
        if spec in ANALYTIC_POLICIES:
            kwargs.setdefault("action_mode", natural_modes(env_id)[spec])
        else:
            path = zoo_path(spec[4:], zoo_dir) if spec.startswith("zoo:") else Path(spec)
            trained = LearnedPolicy(path).env_kwargs
            for key in TRAINED_KWARGS:
                if key in trained:
                    kwargs.setdefault(key, trained[key])
            notice = kwargs_notice(spec, trained, kwargs)
            if notice:
                notices.append(notice)
                print(notice, file=sys.stderr)
        env = gym.make(env_id, **kwargs)
        policy = load_policy(spec, env, zoo_dir)
        t0 = time.time()
        recs = evaluate(policy, env, seeds, what=f"compare {spec}")
        row = _summary(spec, env.unwrapped.action_mode, recs)
        row["wall_time_s"] = round(time.time() - t0, 1)
        rows.append(row)
        all_records[spec] = recs
        used[spec] = jsonable(kwargs)
        env.close()
    reference = next((p for p in policies if p in ANALYTIC_POLICIES), policies[0])
    metric = PAIRED_METRIC[nonholo_envs.task_name(env_id)]
    pairing = {spec: paired(all_records[reference], all_records[spec], metric)
               for spec in policies if spec != reference}
    table = format_table(rows)
    if out is not None:
        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        figures = _figures(env_id, all_records, out, base)
        figures.append(_outcomes_figure(env_id, rows, all_records, out))
        lines = [f"# nonholo compare: {env_id}, scenario {scenario}", "",
                 f"Episodes: seeds {seeds[0]}-{seeds[-1]} ({episodes}); the same initial "
                 f"states, references and plant for every policy. Success: rate with its "
                 f"Wilson 95% interval; metrics: medians over episodes with bootstrap 95% "
                 f"intervals; errors over the full episode (an episode that ends early counts "
                 f"its remaining steps at the lost bound).", "",
                 f"Env kwargs (every policy): `{json.dumps(jsonable(base), sort_keys=True)}`"]
        if nonholo_envs.task_name(env_id) == "DiskTrack":
            refs = sorted({str(k.get("reference", "circle")) for k in used.values()})
            lines.append(f"Reference: {', '.join(refs)}")
        lines += ["", *[f"- {spec}: `{json.dumps(k, sort_keys=True)}`" for spec, k in
                        used.items()], "", *notices, "", table, ""]
        if pairing:
            lines += [f"Paired against `{reference}` (same episodes): median of the difference "
                      f"in {metric} [95% CI], fraction of episodes lower, successes "
                      f"(both / {reference} only / policy only / neither).", "",
                      "| policy | median difference | lower in | successes |",
                      "|---|---|---|---|"]
            for spec, pr in pairing.items():
                lines.append(f"| {spec} | {pr['median_difference']:.3g} [{pr['ci'][0]:.3g}, "
                             f"{pr['ci'][1]:.3g}] | {pr['lower_fraction']:.0%} | {pr['both']} / "
                             f"{pr['reference_only']} / {pr['other_only']} / {pr['neither']} |")
            lines.append("")
        lines += [f"![{f.stem}]({f.name})" for f in figures]
        write_text(out / "report.md", "\n".join(lines) + "\n")
        write_json(out / "report.json",
                   {"env_id": env_id, "scenario": scenario, "seeds": seeds,
                    "env_kwargs": jsonable(base), "policy_env_kwargs": used,
                    "notices": notices, "reference_policy": reference, "pairing": pairing,
                    "rows": rows,
                    "episodes": {k: [_scalars(r) for r in v] for k, v in all_records.items()}})
    return rows, table


def _scalars(rec: EpisodeRecord) -> dict[str, Any]:
    d = asdict(rec)
    d.pop("traces")
    return d


def _figures(env_id: str, records: dict[str, list[EpisodeRecord]], out: Path,
             env_kwargs: dict[str, Any]) -> list[Path]:
    """The first episode of each policy: contact-point paths over the reference (DiskTrack,
    DiskPointToPoint), and the error (disk) or position (crane), the lean or swing, and the
    actuator use (largest |torque_i| / bound_i) against time, one quantity per axis, the
    bounds drawn, the axes scaled to the policies that stayed in bounds (a fall is marked and
    named in the legend), each policy in its own colour (:func:`agents._io.policy_color`)."""
    import matplotlib

    matplotlib.use("Agg")
    import gymnasium as gym
    import matplotlib.pyplot as plt

    paths = []
    task = nonholo_envs.task_name(env_id)
    disk = task in DISK_TASKS
    firsts = {k: v[0] for k, v in records.items()}
    env = gym.make(env_id, **{k: v for k, v in env_kwargs.items() if k != "action_mode"})
    env.reset(seed=next(iter(firsts.values())).seed)
    base = env.unwrapped
    limits = getattr(base, "limits", None)
    bounds = np.asarray(limits.torque, dtype=float) if limits is not None else None

    def label(name: str, rec: EpisodeRecord) -> str:
        ended = rec.termination
        return name if ended in ("", "time limit", None) else (
            f"{name} ({ended} at {rec.traces['t'][-1]:.1f} s)")

    if disk:
        fig, ax = plt.subplots(figsize=(7, 6.5))
        for name, rec in firsts.items():
            c = np.array(rec.traces["contact"])
            ax.plot(c[:, 0], c[:, 1], color=policy_color(name), lw=1.5, alpha=0.8,
                    label=label(name, rec))
            if rec.termination not in ("", "time limit", None):
                ax.plot(*c[-1], "x", color=policy_color(name), ms=9, mew=2)
        if task == "DiskTrack":  # on top, so that it shows where the paths cover it
            ts = np.linspace(0, base.episode_seconds, 400)
            pts = np.array([base.reference(t)[0] for t in ts])
            ax.plot(pts[:, 0], pts[:, 1], color=policy_color("reference"), ls="--", lw=1,
                    zorder=5, label="reference")
        else:
            ax.plot(*base.target, "*", color=policy_color("reference"), ms=12, zorder=5,
                    label="target P2")
        ax.set(aspect="equal", xlabel="x [m]", ylabel="y [m]",
               title=f"contact-point paths, episode seed {next(iter(firsts.values())).seed}")
        ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.1), ncol=2,
                  frameon=False)
        paths.append(_save(fig, out / "paths.png"))
    fig, axes = plt.subplots(3, 1, figsize=(9, 9), sharex=True)
    kept: list[list[float]] = [[], [], []]
    for name, rec in firsts.items():
        t = np.asarray(rec.traces["t"])
        series = [np.asarray(rec.traces["error"] if disk else rec.traces["x"]),
                  np.degrees(rec.traces["lean"]),
                  np.abs(np.array(rec.traces["torque"])) / bounds if bounds is not None
                  else np.abs(np.array(rec.traces["torque"]))]
        series[2] = series[2].max(axis=1)
        fell = rec.termination not in ("", "time limit", None)
        for k, (axis, values) in enumerate(zip(axes, series)):
            axis.plot(t, values, color=policy_color(name), lw=1.2,
                      label=label(name, rec) if k == 0 else None)
            if fell:
                axis.plot(t[-1], values[-1], "x", color=policy_color(name), ms=8, mew=2)
            else:
                kept[k] += [float(np.nanmin(values)), float(np.nanmax(values))]
    if disk:
        axes[0].set_yscale("log")
        axes[0].set(ylabel="tracking error [m]" if task == "DiskTrack"
                    else "distance to P2 [m]")
        limit = math.degrees(getattr(base, "lean_limit", math.radians(45.0)))
        axes[1].set(ylabel="lean theta - pi/2 [deg]")
        for sign in (-1, 1):
            axes[1].axhline(sign * limit, color="r", ls=":", lw=1)
    else:
        axes[0].axhline(base.x_f, color="k", ls=":", lw=1)
        axes[0].set(ylabel="x [m] (goal dotted)")
        for sign in (-1, 1):
            axes[1].axhline(sign * math.degrees(base.task.gamma1), color="r", ls=":", lw=1)
        axes[1].set(ylabel="load swing alpha [deg]")
    axes[2].set(ylabel="actuator use max |torque_i| / bound_i" if bounds is not None
                else "max |torque_i| [N m]", xlabel="t [s]")
    if bounds is not None:
        axes[2].axhline(1.0, color="r", ls=":", lw=1)
    for k in (1, 2):  # scaled to what stayed in bounds; the bounds show when close
        if kept[k]:
            low, high = min(kept[k]), max(kept[k])
            pad = 0.1 * (high - low) + 1e-3
            axes[k].set_ylim(low - pad, high + pad)
    axes[0].set_title(f"episode seed {next(iter(firsts.values())).seed}; dotted red: bounds")
    axes[0].legend(fontsize=8, loc="best")
    paths.append(_save(fig, out / "time_series.png"))
    return paths


def _outcomes_figure(env_id: str, rows: list[dict[str, Any]],
                     records: dict[str, list[EpisodeRecord]], out: Path) -> Path:
    """Over all episodes: success rates with their Wilson intervals, and the distribution of
    the paired metric per policy with the failed episodes in red."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    metric = PAIRED_METRIC[nonholo_envs.task_name(env_id)]
    names = [r["policy"] for r in rows]
    fig, (a0, a1) = plt.subplots(1, 2, figsize=(10, 0.6 * len(names) + 2))
    y = np.arange(len(names))
    rate = np.array([r["success_rate"] for r in rows])
    ci = np.array([r["success_ci"] for r in rows]).T
    a0.barh(y, rate, color=[policy_color(n) for n in names], alpha=0.6)
    a0.errorbar(rate, y, xerr=np.clip([rate - ci[0], ci[1] - rate], 0.0, None), fmt="none",
                color="k", capsize=3)
    a0.set(yticks=y, yticklabels=names, xlim=(0, 1), xlabel="success rate (Wilson 95%)")
    for j, name in enumerate(names):
        vals = np.array([r.metrics.get(metric, math.nan) for r in records[name]])
        ok = np.array([r.success for r in records[name]])
        jitter = j + np.random.default_rng(j).uniform(-0.2, 0.2, len(vals))
        a1.scatter(vals[ok], jitter[ok], s=12, color="tab:green", label="success" if j == 0
                   else None)
        a1.scatter(vals[~ok], jitter[~ok], s=16, color="tab:red", marker="x",
                   label="failure" if j == 0 else None)
        finite = vals[np.isfinite(vals)]
        if finite.size:
            a1.plot([np.median(finite)] * 2, [j - 0.3, j + 0.3], color="k")
    a1.set(yticks=y, yticklabels=[], xlabel=f"{metric} (every episode; bar: median)")
    if metric.endswith("rmse") or metric == "final_error":
        a1.set_xscale("log")
    a1.legend(fontsize=7)
    return _save(fig, out / "outcomes.png")


def _save(fig, path: Path) -> Path:
    import matplotlib.pyplot as plt

    fig.tight_layout()
    save_figure(fig, path)
    plt.close(fig)
    return path
