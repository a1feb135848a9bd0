"""The ``nonholo`` command line.

Subcommands
-----------
demo       simulate both plants (exact and printed models) and write a figure
reproduce  the dissertation's numerical studies (chapters 3-6): figures and JSON
bench      print the plant benchmark (compiled vs plain numpy)
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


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
                  "angle_step": args.angle_step or DEFAULT_ANGLE_STEP}
        if args.seconds is not None:
            kwargs["t_end"] = args.seconds
        numbers = CHAPTERS[chapter](out, **kwargs)
        print(json.dumps({chapter: numbers}, indent=2))
    print(f"wrote figures and JSON to {out}")
    return 0


def _bench(args: argparse.Namespace) -> int:
    bench = Path(__file__).resolve().parents[1] / "benchmarks" / "bench_plants.py"
    if not bench.exists():
        print(f"benchmark script not found at {bench} (run from a source checkout)",
              file=sys.stderr)
        return 2
    import runpy

    runpy.run_path(str(bench), run_name="__main__")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``nonholo``."""
    parser = argparse.ArgumentParser(prog="nonholo", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    demo = sub.add_parser("demo", help="simulate both plants and write out/demo.png")
    demo.add_argument("--out", default="out", help="output directory (default: out)")
    demo.add_argument("--seconds", type=float, default=10.0, help="simulated time (default 10)")
    demo.set_defaults(func=_demo)
    rep = sub.add_parser("reproduce", help="reproduce the dissertation's numerical studies")
    rep.add_argument("chapter", choices=["ch3", "ch4", "ch5", "ch6", "all"],
                     help="study to run")
    rep.add_argument("--out", default="out/reproduce", help="output directory")
    rep.add_argument("--model", choices=["thesis", "exact"], default="thesis",
                     help="disk model: the printed equations (default) or the exact ones; "
                          "the crane (ch6) is always exact")
    rep.add_argument("--seconds", type=float, default=None,
                     help="simulated time (default: 10 s ch3, t_f = 10 s ch4 and ch6, 30 s ch5)")
    rep.add_argument("--angle-step", type=float, default=None,
                     help="substep rule angle bound in rad (default 0.2)")
    rep.set_defaults(func=_reproduce)
    bench = sub.add_parser("bench", help="benchmark the compiled plants against plain numpy")
    bench.set_defaults(func=_bench)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``nonholo`` console script."""
    args = build_parser().parse_args(argv)
    if (getattr(args, "seconds", None) or 1.0) <= 0:
        build_parser().error("--seconds must be > 0")
    if (getattr(args, "angle_step", None) or 1.0) <= 0:
        build_parser().error("--angle-step must be > 0")
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
