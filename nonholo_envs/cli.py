"""The ``nonholo`` command line.

Subcommands
-----------
demo       simulate both plants (exact and printed models) and write a figure
reproduce  the dissertation's numerical studies (chapters 3-6): figures and JSON
bench      steps/s of the envs against Gymnasium peers, single and batched
train      train an SB3 agent (PPO or SAC) with rl-zoo3-format hyperparameters
compare    run analytic and learned policies on the same seeded episodes
imitate    behaviour-clone an analytic controller into an SB3 PPO policy
ship       copy a training run into agents/zoo as the agent NAME and write its card
card       re-measure a shipped agent's card (evaluation on stated seeds)
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import signal
import sys
from pathlib import Path

#: exit status of a user error (argparse's too)
USAGE_ERROR = 2


def _demo(args: argparse.Namespace) -> int:
    from nonholo_envs.demo import write_demo_figure

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    path = out / "demo.png"
    numbers = write_demo_figure(path, seconds=args.seconds)
    (out / "demo.json").write_text(json.dumps(numbers, indent=2) + "\n")
    for key, value in numbers.items():
        print(f"{key:<45} {value:10.4f}")
    print(f"wrote {path} and {out / 'demo.json'}")
    return 0


def _reproduce(args: argparse.Namespace) -> int:
    from baselines.reproduce import CHAPTERS, DEFAULT_ANGLE_STEP

    out = Path(args.out)
    chapters = list(CHAPTERS) if args.chapter == "all" else [args.chapter]
    for chapter in chapters:
        kwargs = {"model": "exact" if chapter == "ch6" else args.model,
                  "angle_step": (DEFAULT_ANGLE_STEP if args.angle_step is None
                                 else args.angle_step)}
        if args.seconds is not None:
            kwargs["t_end"] = args.seconds
        numbers = CHAPTERS[chapter](out, **kwargs)
        print(json.dumps({chapter: numbers}, indent=2))
    print(f"wrote figures and JSON to {out}")
    return 0


def _bench(args: argparse.Namespace) -> int:
    root = Path(__file__).resolve().parents[1] / "benchmarks"
    scripts = {"plants": ["bench_plants.py"], "vector": ["bench_vector.py"],
               "all": ["bench_plants.py", "bench_vector.py"]}[args.which]
    if not (root / scripts[0]).exists():
        print(f"benchmark scripts not found in {root} (run from a source checkout)",
              file=sys.stderr)
        return 2
    import runpy

    for script in scripts:
        saved = sys.argv
        sys.argv = [script] + (["--quick"] if args.quick and script == "bench_vector.py"
                               else [])
        try:
            runpy.run_path(str(root / script), run_name="__main__")
        finally:
            sys.argv = saved
    return 0


def _train(args: argparse.Namespace) -> int:
    from agents.layout import final_model
    from agents.train import parse_key_values, train

    path = train(args.env, args.algo, args.out, folder=args.folder,
                 action_mode=args.action_mode,
                 timesteps=args.timesteps, seed=args.seed, n_envs=args.n_envs,
                 env_kwargs=parse_key_values(args.env_kwargs), conf=args.conf,
                 hyperparams=parse_key_values(args.hyperparams),
                 residual=args.residual, residual_scale=args.residual_scale,
                 resume=args.resume, overwrite=args.overwrite, eval_freq=args.eval_freq,
                 eval_episodes=args.eval_episodes, checkpoint_freq=args.checkpoint_freq,
                 progress_bar=not args.no_progress, vec_env=args.vec_env,
                 command="nonholo " + shlex.join(sys.argv[1:]) if argv_is_cli() else None)
    record = json.loads((path / "run.json").read_text())
    print(f"wrote {final_model(path, args.env)} and {path / 'run.json'} ({record['status']}, "
          f"{record['timesteps']:,} of {record['target_timesteps']:,} steps)")
    if record["status"] == "interrupted":  # the shell's convention: 128 + the signal
        return 128 + int(getattr(signal, record.get("signal") or "SIGINT"))
    return 0


def _compare(args: argparse.Namespace) -> int:
    from agents.compare import compare
    from agents.train import parse_key_values

    policies = [p for p in args.policies.split(",") if p]
    rows, table = compare(args.env, policies, episodes=args.episodes, seed=args.seed,
                          scenario=args.scenario, out=args.out,
                          env_kwargs=parse_key_values(args.env_kwargs))
    print(table)
    print(f"wrote {Path(args.out) / 'report.md'}, report.json and figures")
    return 0


def _imitate(args: argparse.Namespace) -> int:
    from agents.imitation import imitate
    from agents.layout import final_model
    from agents.train import parse_key_values

    path = imitate(args.env, args.teacher, args.out, folder=args.folder,
                   action_mode=args.action_mode,
                   episodes=args.episodes, seed=args.seed, noise=args.noise,
                   epochs=args.epochs, dagger=args.dagger, lr_schedule=args.lr_schedule,
                   net_arch=args.net_arch,
                   env_kwargs=parse_key_values(args.env_kwargs), overwrite=args.overwrite,
                   command="nonholo " + shlex.join(sys.argv[1:]) if argv_is_cli() else None)
    print(f"wrote {final_model(path, args.env)} and {path / 'run.json'}")
    return 0


def _ship(args: argparse.Namespace) -> int:
    from agents.zoo import ship

    path = ship(args.run, args.name, episodes=args.episodes, seed=args.seed,
                scenarios=tuple(args.scenarios.split(",")), notes=args.notes)
    print(path.read_text())
    return 0


def _card(args: argparse.Namespace) -> int:
    from agents.zoo import write_card

    path = write_card(args.name, episodes=args.episodes, seed=args.seed,
                      scenarios=tuple(args.scenarios.split(",")))
    print(path.read_text())
    return 0


def _benchmark(args: argparse.Namespace) -> int:
    _require("ray", "rliable")
    if args.action == "run":
        from agents.benchmark.run import run

        summary = run(args.spec, args.out, address=args.address,
                      max_concurrent=args.max_concurrent)
        if summary["failed"]:
            for cell, err in summary["failed"].items():
                print(f"failed: {cell}: {err}", file=sys.stderr)
            print(f"{len(summary['failed'])} cell(s) failed; run the same command again to "
                  f"retry them", file=sys.stderr)
            return 1
        print(f"benchmark complete in {args.out}; `nonholo benchmark report {args.out}` "
              f"writes the report")
        return 0
    from agents.benchmark.report import report

    dest = report(args.out)
    print(f"wrote {dest / 'report.md'}, report.json and figures")
    return 0


def _require(*modules: str) -> None:
    """ValueError naming the extra to install when an optional module is missing."""
    import importlib.util

    missing = [m for m in modules if importlib.util.find_spec(m) is None]
    if missing:
        raise ValueError(f"{', '.join(missing)} not installed: pip install -e "
                         f"'.[benchmark]' (or pip install 'nonholo-envs[benchmark]')")


def argv_is_cli() -> bool:
    """True when running as the ``nonholo`` command (sys.argv holds its arguments)."""
    return Path(sys.argv[0]).name in ("nonholo", "cli.py", "__main__.py")


def _layer_sizes(text: str) -> list[int]:
    """``--net-arch 256,256`` -> [256, 256]."""
    try:
        sizes = [int(n) for n in text.split(",")]
    except ValueError:
        sizes = []
    if not sizes or min(sizes) <= 0:
        raise argparse.ArgumentTypeError(f"expected layer sizes > 0 like 256,256, got {text!r}")
    return sizes


def _number(kind: type, minimum: float, strict: bool):
    """An argparse type: a ``kind`` (int or float) > ``minimum`` (>= if not ``strict``)."""
    def parse(text: str):
        try:
            value = kind(text)
        except ValueError:
            value = None
        ok = value is not None and value == value and (value > minimum if strict
                                                        else value >= minimum)
        if not ok:
            what = "an integer" if kind is int else "a number"
            raise argparse.ArgumentTypeError(f"expected {what} {'>' if strict else '>='} "
                                             f"{minimum:g}, got {text!r}")
        return value

    parse.__name__ = kind.__name__  # argparse names the type in its messages
    return parse


POSITIVE_INT = _number(int, 0, True)
COUNT = _number(int, 0, False)
POSITIVE = _number(float, 0.0, True)
NONNEGATIVE = _number(float, 0.0, False)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``nonholo``."""
    from agents.compare import SCENARIOS
    from agents.policies import ANALYTIC_POLICIES
    from nonholo_envs import ENV_IDS

    env_ids = list(ENV_IDS)

    parser = argparse.ArgumentParser(prog="nonholo", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    demo = sub.add_parser("demo", help="simulate both plants and write out/demo.png")
    demo.add_argument("--out", default="out", help="output directory (default: out)")
    demo.add_argument("--seconds", type=POSITIVE, default=10.0,
                      help="simulated time (default 10)")
    demo.set_defaults(func=_demo)
    rep = sub.add_parser("reproduce", help="reproduce the dissertation's numerical studies")
    rep.add_argument("chapter", choices=["ch3", "ch4", "ch5", "ch6", "all"],
                     help="study to run")
    rep.add_argument("--out", default="out/reproduce", help="output directory")
    rep.add_argument("--model", choices=["thesis", "exact"], default="thesis",
                     help="disk model: the printed equations (default) or the exact ones; "
                          "the crane (ch6) is always exact")
    rep.add_argument("--seconds", type=POSITIVE, default=None,
                     help="simulated time (default: 10 s ch3, t_f = 10 s ch4 and ch6, 30 s ch5)")
    rep.add_argument("--angle-step", type=POSITIVE, default=None,
                     help="substep rule angle bound in rad (default 0.2)")
    rep.set_defaults(func=_reproduce)
    bench = sub.add_parser("bench", help="steps/s against Gymnasium peers, single and batched; "
                                         "compiled plants against plain numpy")
    bench.add_argument("which", nargs="?", choices=["vector", "plants", "all"], default="vector",
                       help="vector: envs vs Pendulum-v1 / InvertedDoublePendulum-v5, "
                            "SyncVectorEnv and batched (default); plants: RHS vs numpy")
    bench.add_argument("--quick", action="store_true", help="shorter timings, N <= 1024")
    bench.set_defaults(func=_bench)
    tr = sub.add_parser("train", help="train a PPO or SAC agent (Stable-Baselines3)")
    tr.add_argument("env", choices=env_ids, metavar="ENV", help="registered id, e.g. "
                    "nonholo/DiskTrack-v0")
    tr.add_argument("--algo", choices=["ppo", "sac"], default="ppo")
    tr.add_argument("--action-mode", default=None,
                    help="action mode (default: the hyperparameter file's env_kwargs)")
    tr.add_argument("--timesteps", type=POSITIVE_INT, default=None,
                    help="the run's total timesteps (default: n_timesteps of the "
                         "hyperparameters; a resumed run trains the remainder)")
    tr.add_argument("--seed", type=int, default=0)
    tr.add_argument("--n-envs", type=POSITIVE_INT, default=None)
    tr.add_argument("--env-kwargs", nargs="*", default=None, metavar="KEY:VALUE",
                    help="extra env kwargs, rl-zoo3 style, e.g. reference:line")
    tr.add_argument("-conf", "--conf-file", dest="conf", default=None,
                    help="rl-zoo3 YAML file (default agents/hyperparams/ALGO.yml)")
    tr.add_argument("--hyperparams", nargs="*", default=None, metavar="KEY:VALUE",
                    help="override entries of the YAML file, e.g. n_steps:512")
    tr.add_argument("--residual", choices=list(ANALYTIC_POLICIES), default=None,
                    help="learn a residual on top of this analytic controller")
    tr.add_argument("--residual-scale", type=POSITIVE, default=0.3)
    tr.add_argument("--resume", default=None, metavar="RUN_DIR_OR_ZIP",
                    help="continue a run: its directory (newest model) or a model .zip")
    tr.add_argument("--overwrite", action="store_true",
                    help="replace the run already in --out (else it is refused)")
    tr.add_argument("--eval-freq", type=POSITIVE_INT, default=None,
                    help="steps between evaluations on separately seeded envs (default "
                         "20000, or the resumed run's)")
    tr.add_argument("--eval-episodes", type=POSITIVE_INT, default=None,
                    help="episodes per evaluation (default 5, or the resumed run's)")
    tr.add_argument("--checkpoint-freq", type=POSITIVE_INT, default=None,
                    help="steps between checkpoints (default 50000, or the resumed run's)")
    tr.add_argument("--out", default=None, help="run folder (default: rl-zoo3's next "
                    "FOLDER/ALGO/ENV_NAME_ID, or the resumed run's)")
    tr.add_argument("-f", "--folder", default="logs",
                    help="rl-zoo3's log folder for the default --out (default logs)")
    tr.add_argument("--no-progress", action="store_true", help="no progress bar")
    tr.add_argument("--vec-env", choices=["batched", "dummy"], default="batched",
                    help="batched: all envs in one compiled call (default); dummy: SB3's "
                         "DummyVecEnv of gym.make envs")
    tr.set_defaults(func=_train)
    cmp_ = sub.add_parser("compare", help="analytic and learned policies on the same episodes")
    cmp_.add_argument("env", choices=env_ids, metavar="ENV", help="registered id, e.g. "
                      "nonholo/DiskTrack-v0")
    cmp_.add_argument("--policies", default="thesis,lean",
                      help="comma-separated: thesis, lean, plan-lqr, zoo:NAME, "
                           "RUN/MODEL.zip (a model file of a run folder)")
    cmp_.add_argument("--episodes", type=POSITIVE_INT, default=10)
    cmp_.add_argument("--seed", type=int, default=0, help="first episode seed")
    cmp_.add_argument("--scenario", default="nominal", choices=SCENARIOS, metavar="SCENARIO",
                      help="nominal, table5.1-case1..6, rotor-limits or disturbed")
    cmp_.add_argument("--env-kwargs", nargs="*", default=None, metavar="KEY:VALUE")
    cmp_.add_argument("--out", default="out/compare", help="output directory")
    cmp_.set_defaults(func=_compare)
    im = sub.add_parser("imitate", help="behaviour-clone an analytic controller into an SB3 "
                                        "PPO policy")
    im.add_argument("env", choices=env_ids, metavar="ENV", help="registered id")
    im.add_argument("--teacher", choices=list(ANALYTIC_POLICIES), default="lean")
    im.add_argument("--action-mode", default=None)
    im.add_argument("--episodes", type=POSITIVE_INT, default=40)
    im.add_argument("--seed", type=int, default=0)
    im.add_argument("--noise", type=NONNEGATIVE, default=0.1,
                    help="std of the perturbation of executed actions (labels stay clean)")
    im.add_argument("--epochs", type=POSITIVE_INT, default=40)
    im.add_argument("--dagger", type=COUNT, default=0,
                    help="DAgger rounds: student episodes labelled by the teacher")
    im.add_argument("--net-arch", type=_layer_sizes, default=None, metavar="N,N,...",
                    help="hidden layer sizes (default: the hyperparameter file's)")
    im.add_argument("--lr-schedule", choices=["constant", "cosine"], default="constant")
    im.add_argument("--env-kwargs", nargs="*", default=None, metavar="KEY:VALUE")
    im.add_argument("--out", default=None, help="run folder (default: rl-zoo3's next "
                    "FOLDER/ppo/ENV_NAME_ID)")
    im.add_argument("-f", "--folder", default="logs",
                    help="rl-zoo3's log folder for the default --out (default logs)")
    im.add_argument("--overwrite", action="store_true",
                    help="replace the run already in --out (else it is refused)")
    im.set_defaults(func=_imitate)
    bm = sub.add_parser("benchmark", help="learned vs analytic controllers over tasks, action "
                                          "modes, algorithms and seeds, on Ray")
    bm_sub = bm.add_subparsers(dest="action", required=True)
    bm_run = bm_sub.add_parser("run", help="run every cell of SPEC.yml not yet done in --out")
    bm_run.add_argument("spec", metavar="SPEC.yml", help="benchmark spec, e.g. "
                        "agents/benchmark/default.yml")
    bm_run.add_argument("--out", required=True, help="benchmark folder (a rerun continues it)")
    bm_run.add_argument("--address", default=None, metavar="auto|ray://HOST:PORT",
                        help="join a running Ray cluster (default: a local Ray in-process)")
    bm_run.add_argument("--max-concurrent", type=POSITIVE_INT, default=None,
                        help="cells in flight at most (default: CPUs / cpus_per_trial)")
    bm_run.set_defaults(func=_benchmark)
    bm_rep = bm_sub.add_parser("report", help="rliable statistics of a benchmark folder")
    bm_rep.add_argument("out", metavar="DIR", help="benchmark folder")
    bm_rep.set_defaults(func=_benchmark)
    for name, func, helptext in (("ship", _ship, "copy a training run into agents/zoo as NAME "
                                  "and write its card"),
                                 ("card", _card, "re-measure a shipped agent's card")):
        p = sub.add_parser(name, help=helptext)
        if name == "ship":
            p.add_argument("run", help="run directory of `nonholo train`")
        p.add_argument("name", help="agent name in agents/zoo")
        p.add_argument("--episodes", type=POSITIVE_INT, default=100)
        p.add_argument("--seed", type=int, default=1000, help="first evaluation seed")
        p.add_argument("--scenarios", default="nominal",
                       help="comma-separated scenarios (see nonholo compare)")
        if name == "ship":
            p.add_argument("--notes", default="", help="text for the card's Notes section")
        p.set_defaults(func=func)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``nonholo`` console script.

    A user error (a bad argument, value or file) prints one line, ``nonholo COMMAND: error:
    ...``, and returns 2; ``NONHOLO_DEBUG=1`` shows the traceback instead.  Ctrl-C returns
    130 with nothing lost (``train`` saves its run first)."""
    import warnings

    import gymnasium as gym

    # Gymnasium calls an id with a newer version "out of date"; here every version is a task
    # of its own (v0 the dissertation's setting, v1 its distribution), named on purpose
    warnings.filterwarnings("ignore", message=".*is out of date", category=DeprecationWarning)
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except (ValueError, OSError, gym.error.Error) as err:
        if os.environ.get("NONHOLO_DEBUG"):
            raise
        text = " ".join(str(err).split()) or type(err).__name__
        print(f"nonholo {args.command}: error: {text}", file=sys.stderr)
        return USAGE_ERROR
    except KeyboardInterrupt:
        print(f"nonholo {args.command}: interrupted", file=sys.stderr)
        return 128 + int(signal.SIGINT)


if __name__ == "__main__":
    sys.exit(main())
