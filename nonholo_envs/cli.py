"""The ``nonholo`` command line (``nonholo --help``; :data:`DESCRIPTION`).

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
    print(f"demo: simulating {args.seconds:g} s of the disk (exact and printed models) and the "
          f"crane ...", file=sys.stderr, flush=True)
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
    for k, chapter in enumerate(chapters, 1):
        print(f"reproduce: {chapter} ({k}/{len(chapters)}) ...", file=sys.stderr, flush=True)
        kwargs = {"model": "exact" if chapter == "ch6" else args.model,
                  "angle_step": (DEFAULT_ANGLE_STEP if args.angle_step is None
                                 else args.angle_step)}
        if args.seconds is not None:
            kwargs["t_end"] = args.seconds
        numbers = CHAPTERS[chapter](out, **kwargs)
        print(json.dumps({chapter: numbers}, indent=2))
    print(f"wrote figures and JSON to {out}")
    return 0


def _compile(args: argparse.Namespace) -> int:
    import time

    from nonholo_envs._compile import main as compile_all

    t0 = time.perf_counter()
    print("compile: making, resetting and stepping every env in every action mode, single and "
          "batched, so that numba caches their kernels (once after an install or an update: "
          "a few minutes)", file=sys.stderr, flush=True)
    compile_all()
    print(f"compile: done in {time.perf_counter() - t0:.0f} s; later processes load the cached "
          f"kernels", file=sys.stderr)
    return 0


def _bench(args: argparse.Namespace) -> int:
    import runpy

    from nonholo_envs._extras import require

    modules = {"plants": ["plants"], "vector": ["vector"], "crane": ["crane_solve"],
               "single": ["single"], "batched": ["batched"],
               "all": ["plants", "crane_solve", "single", "batched", "vector"]}[
        args.which]
    if "plants" in modules:
        require("derive", "nonholo bench plants (the plain-numpy peer is lambdified sympy)")
    for module in modules:
        saved = sys.argv
        sys.argv = [module] + (["--quick"] if args.quick and module == "vector" else [])
        try:
            runpy.run_module(f"nonholo_envs.bench.{module}", run_name="__main__")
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
                 resume=args.resume, pretrained=args.pretrained, overwrite=args.overwrite,
                 eval_freq=args.eval_freq,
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
    from agents.policies import natural_modes
    from agents.train import parse_key_values

    policies = args.policies or list(natural_modes(args.env))
    rows, table = compare(args.env, policies, episodes=args.episodes, seed=args.seed,
                          scenario=args.scenario, out=args.out,
                          env_kwargs=parse_key_values(args.env_kwargs), zoo_dir=args.zoo_dir)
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
                   epochs=args.epochs, dagger=args.dagger,
                   value_episodes=args.value_episodes, gamma=args.gamma,
                   lr_schedule=args.lr_schedule,
                   net_arch=args.net_arch,
                   env_kwargs=parse_key_values(args.env_kwargs),
                   hyperparams=parse_key_values(args.hyperparams) if args.hyperparams else None,
                   overwrite=args.overwrite,
                   command="nonholo " + shlex.join(sys.argv[1:]) if argv_is_cli() else None)
    print(f"wrote {final_model(path, args.env)} and {path / 'run.json'}")
    return 0


def _ship(args: argparse.Namespace) -> int:
    from agents.zoo import ship

    _check_scenarios(args.scenarios)
    path = ship(args.run, args.name, episodes=args.episodes, seed=args.seed,
                scenarios=tuple(args.scenarios), notes=args.notes, zoo_dir=args.zoo_dir,
                benchmark=args.benchmark)
    print(path.read_text())
    return 0


def _card(args: argparse.Namespace) -> int:
    from agents.zoo import write_card

    _check_scenarios(args.scenarios)
    path = write_card(args.name, episodes=args.episodes, seed=args.seed,
                      scenarios=tuple(args.scenarios), zoo_dir=args.zoo_dir,
                      benchmark=args.benchmark)
    print(path.read_text())
    return 0


def _check_scenarios(names: list[str]) -> None:
    from agents.compare import SCENARIOS

    bad = [n for n in names if n not in SCENARIOS]
    if bad:
        raise ValueError(f"unknown scenario {bad[0]!r}; allowed: {', '.join(SCENARIOS)}")


def _benchmark(args: argparse.Namespace) -> int:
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


def argv_is_cli() -> bool:
    """True when running as the ``nonholo`` command (sys.argv holds its arguments)."""
    return Path(sys.argv[0]).name in ("nonholo", "cli.py", "__main__.py")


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


class _Formatter(argparse.ArgumentDefaultsHelpFormatter, argparse.RawDescriptionHelpFormatter):
    """Defaults shown after every option's help (an option without a value, a flag, has its
    meaning in the help itself: "(None: ...)"); descriptions kept as written."""

    def _get_help_string(self, action: argparse.Action) -> str:
        if action.default is None or action.default is False:
            return action.help or ""
        return super()._get_help_string(action)


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser whose "unrecognized arguments" error explains the list syntax."""

    def error(self, message: str):
        if message.startswith("unrecognized arguments") and ":" in message.split(":", 1)[1]:
            message += (" (a list is one argument, comma-separated, or the option repeated: "
                        "--env-kwargs reference:line,dt:0.02)")
        super().error(message)


def split_list(text: str) -> list[str]:
    """``"a:1,b:[2,3]"`` -> ``["a:1", "b:[2,3]"]``: split at the commas outside brackets and
    quotes (the list syntax of every list option of ``nonholo``)."""
    items, depth, quote, start = [], 0, "", 0
    for i, ch in enumerate(text):
        if quote:
            quote = "" if ch == quote else quote
        elif ch in "'\"":
            quote = ch
        elif ch in "([{":
            depth += 1
        elif ch in ")]}":
            depth -= 1
        elif ch == "," and depth == 0:
            items.append(text[start:i])
            start = i + 1
    items.append(text[start:])
    return [item.strip() for item in items if item.strip()]


class _Items(list):
    """A list default shown as it is typed: ``a,b``."""

    def __str__(self) -> str:
        return ",".join(map(str, self))


class _ListAction(argparse.Action):
    """A list option: comma-separated (:func:`split_list`), the option repeatable; each item
    converted by ``item_type``; a given list replaces the default."""

    def __init__(self, *args, item_type=str, **kwargs) -> None:
        self.item_type = item_type
        super().__init__(*args, **kwargs)

    def __call__(self, parser, namespace, values, option_string=None) -> None:
        current = getattr(namespace, self.dest, None)
        items = [] if current is None or current is self.default else list(current)
        for item in split_list(values):
            try:
                items.append(self.item_type(item))
            except argparse.ArgumentTypeError as err:
                raise argparse.ArgumentError(self, str(err)) from None
        if not items:
            try:
                self.item_type(values)  # its own message, if it has one
            except argparse.ArgumentTypeError as err:
                raise argparse.ArgumentError(self, str(err)) from None
            raise argparse.ArgumentError(self, f"expected at least one item, got {values!r}")
        setattr(namespace, self.dest, items)


def _layer_size(text: str) -> int:
    try:
        size = int(text)
    except ValueError:
        size = 0
    if size <= 0:
        raise argparse.ArgumentTypeError(f"expected layer sizes > 0 like 256,256, got {text!r}")
    return size


def _version() -> str:
    from nonholo_envs import __version__

    return f"nonholo-envs {__version__}"


DESCRIPTION = """\
Simulate, control, train and compare on the nonholonomic systems of the dissertation
"Control of the motion of nonholonomic systems": the disk-rod-rotors (chapter 2) and the
articulated crane (chapter 6). Lists are comma-separated (--policies lean,thesis) or the
option repeated. A user error prints one line and exits 2 (NONHOLO_DEBUG=1: the traceback).
"""


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``nonholo``."""
    from agents.compare import SCENARIOS
    from agents.policies import ANALYTIC_POLICIES, ZOO_ENV
    from nonholo_envs import ENV_IDS, env_class

    env_ids = list(ENV_IDS)
    modes = sorted({m for i in env_ids for m in env_class(i).ACTION_MODES})
    zoo_help = (f"zoo searched first for zoo:NAME, then the package's (None: ${ZOO_ENV} or "
                f"the user's data directory)")

    parser = _Parser(prog="nonholo", description=DESCRIPTION, formatter_class=_Formatter)
    parser.add_argument("--version", action="version", version=_version())
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    def command(name: str, helptext: str, func) -> argparse.ArgumentParser:
        cmd = sub.add_parser(name, help=helptext, description=helptext[0].upper() + helptext[1:]
                             + ".", formatter_class=_Formatter)
        cmd.set_defaults(func=func)
        return cmd

    def env_arg(cmd: argparse.ArgumentParser) -> None:
        cmd.add_argument("env", choices=env_ids, metavar="ENV",
                         help=f"registered id: {', '.join(env_ids)}")

    def env_kwargs(cmd: argparse.ArgumentParser) -> None:
        cmd.add_argument("--env-kwargs", action=_ListAction, default=None,
                         metavar="KEY:VALUE,...",
                         help="env kwargs, rl-zoo3 style, e.g. reference:line,dt:0.02")

    def run_folder(cmd: argparse.ArgumentParser, algo: str) -> None:
        cmd.add_argument("--out", default=None, help="run folder (None: rl-zoo3's next "
                         f"FOLDER/{algo}/ENV_NAME_ID, or the resumed run's)")
        cmd.add_argument("-f", "--folder", default="logs",
                         help="rl-zoo3's log folder of the default --out")
        cmd.add_argument("--overwrite", action="store_true",
                         help="replace the run already in --out (else it is refused)")

    demo = command("demo", "simulate both plants (exact and printed models) and write a figure",
                   _demo)
    demo.add_argument("--out", default="out", help="output directory")
    demo.add_argument("--seconds", type=POSITIVE, default=10.0, help="simulated time [s]")

    rep = command("reproduce", "reproduce the dissertation's numerical studies (chapters 3-6)",
                  _reproduce)
    rep.add_argument("chapter", choices=["ch3", "ch4", "ch5", "ch6", "all"],
                     help="study to run")
    rep.add_argument("--out", default="out/reproduce", help="output directory")
    rep.add_argument("--model", choices=["thesis", "exact"], default="thesis",
                     help="disk model: the printed equations or the exact ones; the crane "
                          "(ch6) is always exact")
    rep.add_argument("--seconds", type=POSITIVE, default=None,
                     help="simulated time [s] (None: 10 s ch3, t_f = 10 s ch4 and ch6, "
                          "30 s ch5)")
    rep.add_argument("--angle-step", type=POSITIVE, default=None,
                     help="substep rule's angle bound [rad] (None: 0.2)")

    command("compile", "compile and cache every env's kernels now (the set-up command runs "
                       "it), so that the first step of a later process does not wait", _compile)

    bench = command("bench", "steps/s of the envs against Gymnasium peers, single and batched",
                    _bench)
    bench.add_argument("which", nargs="?",
                       choices=["single", "batched", "vector", "plants", "crane", "all"],
                       default="single",
                       help="single: every id, mode and action regime against "
                            "InvertedDoublePendulum-v5 on the same precomputed actions; batched: "
                            "SyncVectorEnv against the batched env at 1, 2 and chosen threads; "
                            "vector: the zero-action table with the compiled limit; plants: RHS "
                            "vs numpy; crane: the "
                            "feasible planner's solve time")
    bench.add_argument("--quick", action="store_true", help="shorter timings, N <= 1024")

    tr = command("train", "train a PPO or SAC agent (Stable-Baselines3, rl-zoo3 "
                 "hyperparameter files)", _train)
    env_arg(tr)
    tr.add_argument("--algo", choices=["ppo", "sac"], default="ppo", help="algorithm")
    tr.add_argument("--action-mode", choices=modes, default=None,
                    help="action mode (None: the hyperparameter file's env_kwargs)")
    tr.add_argument("--timesteps", type=POSITIVE_INT, default=None,
                    help="the run's total timesteps (None: n_timesteps of the "
                         "hyperparameters; a resumed run trains the remainder)")
    tr.add_argument("--seed", type=int, default=0, help="training seed (evaluation envs are "
                    "seeded from seed + 10000)")
    tr.add_argument("--n-envs", type=POSITIVE_INT, default=None,
                    help="parallel envs (None: the hyperparameter file's)")
    env_kwargs(tr)
    tr.add_argument("--conf-file", dest="conf", default=None,
                    help="rl-zoo3 YAML file (None: agents/hyperparams/ALGO.yml)")
    tr.add_argument("--hyperparams", action=_ListAction, default=None,
                    metavar="KEY:VALUE,...",
                    help="override entries of the YAML file, e.g. n_steps:512,batch_size:64")
    tr.add_argument("--residual", choices=list(ANALYTIC_POLICIES), default=None,
                    help="learn a residual on top of this analytic controller")
    tr.add_argument("--residual-scale", type=POSITIVE, default=0.3,
                    help="action = clip(controller + scale * agent action, -1, 1)")
    tr.add_argument("--resume", default=None, metavar="RUN_DIR_OR_ZIP",
                    help="continue a run: its directory (newest model) or a model .zip")
    tr.add_argument("--pretrained", default=None, metavar="RUN_DIR_OR_ZIP",
                    help="start a new run from this model's policy and observation "
                         "statistics, e.g. a `nonholo imitate` clone with its value network")
    tr.add_argument("--eval-freq", type=POSITIVE_INT, default=None,
                    help="steps between evaluations on separately seeded envs (None: 20000, "
                         "or the resumed run's)")
    tr.add_argument("--eval-episodes", type=POSITIVE_INT, default=None,
                    help="episodes per evaluation (None: 5, or the resumed run's)")
    tr.add_argument("--checkpoint-freq", type=POSITIVE_INT, default=None,
                    help="steps between checkpoints (None: 50000, or the resumed run's)")
    run_folder(tr, "ALGO")
    tr.add_argument("--no-progress", action="store_true", help="no progress bar")
    tr.add_argument("--vec-env", choices=["batched", "dummy"], default="batched",
                    help="batched: all envs in one compiled call; dummy: SB3's DummyVecEnv "
                         "of gym.make envs")

    cmp_ = command("compare", "run analytic and learned policies on the same seeded episodes",
                   _compare)
    env_arg(cmp_)
    cmp_.add_argument("--policies", action=_ListAction, default=None, metavar="POLICY,...",
                      help=f"{', '.join(ANALYTIC_POLICIES)}, zoo:NAME, RUN/MODEL.zip (a model "
                           "file of a run folder) (None: the task's analytic controllers)")
    cmp_.add_argument("--episodes", type=POSITIVE_INT, default=10,
                      help="episodes per policy (seeds SEED, SEED + 1, ...)")
    cmp_.add_argument("--seed", type=int, default=0, help="first episode seed")
    cmp_.add_argument("--scenario", default="nominal", choices=SCENARIOS, metavar="SCENARIO",
                      help=f"plant and disturbance scenario: {', '.join(SCENARIOS)}")
    env_kwargs(cmp_)
    cmp_.add_argument("--out", default="out/compare", help="output directory")
    cmp_.add_argument("--zoo-dir", default=None, help=zoo_help)

    im = command("imitate", "behaviour-clone an analytic controller into an SB3 PPO policy",
                 _imitate)
    env_arg(im)
    im.add_argument("--teacher", choices=list(ANALYTIC_POLICIES), default="lean",
                    help="the analytic controller cloned")
    im.add_argument("--action-mode", choices=modes, default=None,
                    help="action mode (None: the teacher's)")
    im.add_argument("--episodes", type=POSITIVE_INT, default=40,
                    help="teacher episodes (and student episodes per DAgger round)")
    im.add_argument("--seed", type=int, default=0, help="first episode seed")
    im.add_argument("--noise", type=NONNEGATIVE, default=0.1,
                    help="std of the perturbation of executed actions (labels stay clean)")
    im.add_argument("--epochs", type=POSITIVE_INT, default=40, help="epochs per fit")
    im.add_argument("--dagger", type=COUNT, default=0,
                    help="DAgger rounds: student episodes labelled by the teacher")
    im.add_argument("--value-episodes", type=COUNT, default=20,
                    help="student episodes whose returns fit the value network (for "
                         "`nonholo train --pretrained`; 0: leave it untrained)")
    im.add_argument("--gamma", type=float, default=None,
                    help="discount of the value fit: the PPO run's (None: ppo.yml's)")
    im.add_argument("--net-arch", action=_ListAction, item_type=_layer_size, default=None,
                    metavar="N,N,...",
                    help="hidden layer sizes (None: the hyperparameter file's)")
    im.add_argument("--lr-schedule", choices=["constant", "cosine"], default="constant",
                    help="learning rate: constant 1e-3, or cosine-annealed to 1e-5 per fit")
    im.add_argument("--hyperparams", action=_ListAction, default=None, metavar="KEY:VALUE,...",
                    help="override entries of agents/hyperparams/ppo.yml, e.g. policy_kwargs "
                         "(the clone's log_std_init: its action noise)")
    env_kwargs(im)
    run_folder(im, "ppo")

    bm = command("benchmark", "learned vs analytic controllers over tasks, action modes, "
                 "algorithms and seeds, on Ray", _benchmark)
    bm_sub = bm.add_subparsers(dest="action", required=True, metavar="ACTION")
    bm_run = bm_sub.add_parser("run", help="run every cell of SPEC.yml not yet done in --out",
                               formatter_class=_Formatter)
    bm_run.add_argument("spec", metavar="SPEC.yml", help="benchmark spec, e.g. "
                        "agents/benchmark/default.yml")
    bm_run.add_argument("--out", required=True, help="benchmark folder (a rerun continues it)")
    bm_run.add_argument("--address", default=None, metavar="auto|ray://HOST:PORT",
                        help="join a running Ray cluster (None: a local Ray in-process)")
    bm_run.add_argument("--max-concurrent", type=POSITIVE_INT, default=None,
                        help="cells in flight at most (None: CPUs / cpus_per_trial)")
    bm_run.set_defaults(func=_benchmark)
    bm_rep = bm_sub.add_parser("report", help="rliable statistics of a benchmark folder",
                               formatter_class=_Formatter)
    bm_rep.add_argument("out", metavar="DIR", help="benchmark folder")
    bm_rep.set_defaults(func=_benchmark)

    for name, func, helptext in (("ship", _ship, "copy a training run into a zoo as the agent "
                                  "NAME and write its card"),
                                 ("card", _card, "re-measure a shipped agent's card")):
        p = command(name, helptext, func)
        if name == "ship":
            p.add_argument("run", help="run directory of `nonholo train`")
        p.add_argument("name", help="agent name (letters, digits, '.', '_', '-')")
        p.add_argument("--episodes", type=POSITIVE_INT, default=100,
                       help="evaluation episodes")
        p.add_argument("--seed", type=int, default=1000, help="first evaluation seed")
        p.add_argument("--scenarios", action=_ListAction, default=_Items(["nominal"]),
                       metavar="SCENARIO,...",
                       help=f"evaluation scenarios: {', '.join(SCENARIOS)}")
        p.add_argument("--benchmark", default=None, metavar="DIR", help=(
            "benchmark folder whose cell RUN is (DIR/cells/TASK/MODE/LABEL/seedN/run, or "
            ".../clone for a clone alone): the "
            "card reports the benchmark's figures over all that cell's training seeds"
            if name == "ship" else "benchmark folder the agent was shipped from: refresh "
            "the card's figures over training seeds (None: keep those it has)"))
        if name == "ship":
            p.add_argument("--notes", default="", help="text for the card's Notes section")
            p.add_argument("--zoo-dir", default=None, help="zoo written (None: "
                           f"${ZOO_ENV} or the user's data directory; a source checkout "
                           "ships into the package with agents/zoo)")
        else:
            p.add_argument("--zoo-dir", default=None, help=zoo_help)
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
