"""Learned and analytic policies on the same seeded episodes (``nonholo compare``).

Every policy runs through one evaluation loop (:func:`evaluate`) on episodes ``seed,
seed + 1, ...``: the same initial states, references and plant parameters, since everything an
env draws at reset comes from its seeded ``np_random`` and not from the action mode.  Each
policy gets the env in its own action mode (analytic controllers their natural one, learned
agents the one they were trained in); the scenario sets the plant.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from agents._io import save_figure, write_json, write_text
from nonholo_envs.envs.references import Circle

#: Table 5.1 cases 1-6 (the plant's values; every policy keeps its nominal DiskParams())
SCENARIOS = ("nominal", *(f"table5.1-case{k}" for k in range(1, 7)), "rotor-limits",
             "disturbed")
DISK_IDS = ("nonholo/DiskTrack-v0", "nonholo/DiskPointToPoint-v0")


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
    if env_id not in DISK_IDS:
        raise ValueError(f"scenario {scenario!r} is defined for the disk tasks "
                         f"({', '.join(DISK_IDS)}); {env_id} has 'nominal' only")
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


def _metrics(env_id: str, infos: list[dict], rotor: list[float]) -> dict[str, float]:
    torque = np.array([i["torque"] for i in infos])
    out = {"effort_rms": float(np.sqrt(np.mean(np.sum(torque**2, axis=1))))}
    last = infos[-1]
    if env_id == "nonholo/DiskTrack-v0":
        err = np.array([i["tracking_error"] for i in infos])
        out["tracking_rmse"] = float(np.sqrt(np.mean(err**2)))
        out["final_error"] = float(err[-1])
    elif env_id == "nonholo/DiskPointToPoint-v0":
        out["final_error"] = float(last.get("final_position_error", last["distance"]))
        out["final_velocity_error"] = float(last.get("final_velocity_error", math.nan))
    else:
        out["violations"] = float(last["violations"])
    if rotor:
        out["peak_rotor_speed"] = float(np.max(rotor))
    return out


def evaluate(policy, env, seeds, record_traces: bool = True) -> list[EpisodeRecord]:
    """Run ``policy`` (SB3-style ``predict``) on ``env`` for the episodes ``seeds``.

    On a circle reference the metrics include ``radius_error``: |mean distance of the contact
    point from the centre over the second half of the episode - R|, chapter 5's measure.
    """
    env_id = env.unwrapped.spec.id
    disk = env_id in DISK_IDS
    records = []
    for seed in seeds:
        obs, _ = env.reset(seed=int(seed))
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
        metrics = _metrics(env_id, infos, rotor)
        if not disk:  # the crane: distance from x_f at the end
            metrics["final_error"] = abs(float(phys["q"][0]) - env.unwrapped.task.x_f)
        ref = getattr(env.unwrapped, "reference", None)
        if isinstance(ref, Circle) and record_traces:  # chapter 5's measure: the circle radius
            c = np.array(traces["contact"])[len(traces["contact"]) // 2:]
            radius = float(np.mean(np.hypot(*(c - np.asarray(ref.center)).T)))
            metrics["radius_error"] = abs(radius - ref.radius)
        records.append(EpisodeRecord(int(seed), ret, bool(info.get("is_success", False)),
                                     len(infos), info.get("termination"), metrics,
                                     traces if record_traces else {}))
    return records


def _summary(name: str, mode: str, recs: list[EpisodeRecord]) -> dict[str, Any]:
    rets = np.array([r.ret for r in recs])
    keys = sorted({k for r in recs for k in r.metrics})
    row = {"policy": name, "action_mode": mode, "episodes": len(recs),
           "success_rate": float(np.mean([r.success for r in recs])),
           "return_mean": float(rets.mean()), "return_std": float(rets.std()),
           "terminations": {}}
    for r in recs:
        if r.termination:
            row["terminations"][r.termination] = row["terminations"].get(r.termination, 0) + 1
    for k in keys:
        vals = np.array([r.metrics.get(k, np.nan) for r in recs])
        row[k] = float(np.nanmean(vals)) if np.any(np.isfinite(vals)) else math.nan
    return row


_COLUMNS = [("success_rate", "success", "{:.0%}"), ("tracking_rmse", "RMSE [m]", "{:.3g}"),
            ("final_error", "final error", "{:.3g}"),
            ("radius_error", "radius error [m]", "{:.3g}"),
            ("violations", "violations", "{:.1f}"),
            ("peak_rotor_speed", "peak rotor [rad/s]", "{:.0f}"),
            ("effort_rms", "effort RMS [N m]", "{:.3g}")]


def format_table(rows: list[dict[str, Any]]) -> str:
    """Markdown table of the summary rows."""
    cols = [c for c in _COLUMNS if any(c[0] in r for r in rows)]
    head = ["policy", "mode", "return (mean +- std)"] + [c[1] for c in cols] + ["ended by"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        cells = [r["policy"], r["action_mode"], f"{r['return_mean']:.1f} +- {r['return_std']:.1f}"]
        for key, _, fmt in cols:
            v = r.get(key, math.nan)
            cells.append("-" if v is None or (isinstance(v, float) and math.isnan(v))
                         else fmt.format(v))
        limit = r["episodes"] - sum(r["terminations"].values())
        ends = ", ".join([f"{k} x{v}" for k, v in r["terminations"].items()]
                         + ([f"time limit x{limit}"] if limit else []))
        cells.append(ends)
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def compare(env_id: str, policies: list[str], episodes: int = 10, seed: int = 0,
            scenario: str = "nominal", out: str | Path | None = None,
            env_kwargs: dict[str, Any] | None = None) -> tuple[list[dict], str]:
    """Run every policy on episodes ``seed .. seed + episodes - 1`` of ``env_id`` under
    ``scenario``; write ``out/report.md``, ``out/report.json`` and figures if ``out``.

    Returns the summary rows and the markdown table.
    """
    import gymnasium as gym

    import nonholo_envs  # noqa: F401
    from agents.policies import (
        ANALYTIC_POLICIES,
        NATURAL_MODE,
        LearnedPolicy,
        check_policy_spec,
        load_policy,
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
        check_policy_spec(spec, env_id)
    base = {**scenario_kwargs(env_id, scenario), **(env_kwargs or {})}
    seeds = list(range(seed, seed + episodes))
    rows, all_records = [], {}
    for spec in policies:
        kwargs = dict(base)
        if spec in ANALYTIC_POLICIES:
            kwargs.setdefault("action_mode", NATURAL_MODE[env_id][spec])
        else:
            path = zoo_path(spec[4:]) if spec.startswith("zoo:") else Path(spec)
            trained = LearnedPolicy(path).env_kwargs
            for key in ("action_mode", "reference", "dt", "action_scale"):
                if key in trained:
                    kwargs.setdefault(key, trained[key])
        env = gym.make(env_id, **kwargs)
        policy = load_policy(spec, env)
        t0 = time.time()
        recs = evaluate(policy, env, seeds)
        row = _summary(spec, env.unwrapped.action_mode, recs)
        row["wall_time_s"] = round(time.time() - t0, 1)
        rows.append(row)
        all_records[spec] = recs
        env.close()
    table = format_table(rows)
    if out is not None:
        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        figures = _figures(env_id, all_records, out, base)
        header = (f"# nonholo compare: {env_id}, scenario {scenario}\n\n"
                  f"Episodes: seeds {seeds[0]}-{seeds[-1]} ({episodes}); the same initial "
                  f"states, references and plant for every policy.\n\n")
        body = header + table + "\n\n" + "\n".join(f"![{f.stem}]({f.name})" for f in figures)
        write_text(out / "report.md", body + "\n")
        write_json(out / "report.json",
                   {"env_id": env_id, "scenario": scenario, "seeds": seeds, "rows": rows,
                    "episodes": {k: [_scalars(r) for r in v] for k, v in all_records.items()}})
    return rows, table


def _scalars(rec: EpisodeRecord) -> dict[str, Any]:
    d = asdict(rec)
    d.pop("traces")
    return d


def _figures(env_id: str, records: dict[str, list[EpisodeRecord]], out: Path,
             env_kwargs: dict[str, Any]) -> list[Path]:
    """Paths over the reference, errors and lean vs time, torques (first episode each)."""
    import matplotlib

    matplotlib.use("Agg")
    import gymnasium as gym
    import matplotlib.pyplot as plt

    paths = []
    disk = env_id in DISK_IDS
    firsts = {k: v[0] for k, v in records.items()}
    if disk:
        fig, ax = plt.subplots(figsize=(6, 6))
        if env_id == "nonholo/DiskTrack-v0":
            env = gym.make(env_id, **{k: v for k, v in env_kwargs.items()
                                      if k not in ("action_mode",)})
            env.reset(seed=next(iter(firsts.values())).seed)
            ref = env.unwrapped.reference
            ts = np.linspace(0, env.unwrapped.episode_seconds, 400)
            pts = np.array([ref(t)[0] for t in ts])
            ax.plot(pts[:, 0], pts[:, 1], "k--", lw=1, label="reference")
        for name, rec in firsts.items():
            c = np.array(rec.traces["contact"])
            ax.plot(c[:, 0], c[:, 1], label=name)
        ax.set(aspect="equal", xlabel="x [m]", ylabel="y [m]", title="contact-point paths")
        ax.legend(fontsize=7)
        paths.append(_save(fig, out / "paths.png"))
    fig, axes = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
    for name, rec in firsts.items():
        t = rec.traces["t"]
        axes[0].plot(t, rec.traces["error"] if disk else rec.traces["x"], label=name)
        axes[1].plot(t, np.degrees(rec.traces["lean"]), label=name)
        axes[2].plot(t, np.linalg.norm(np.array(rec.traces["torque"]), axis=1), label=name)
    axes[0].set(ylabel="error [m]" if disk else "x [m]")
    if disk:
        axes[0].set_yscale("log")
    axes[1].set(ylabel="lean [deg]" if disk else "load swing [deg]")
    axes[2].set(ylabel="|torque| [N m]", xlabel="t [s]")
    axes[0].legend(fontsize=7)
    paths.append(_save(fig, out / "time_series.png"))
    return paths


def _save(fig, path: Path) -> Path:
    import matplotlib.pyplot as plt

    fig.tight_layout()
    save_figure(fig, path)
    plt.close(fig)
    return path
