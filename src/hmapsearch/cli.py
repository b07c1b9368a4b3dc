"""The command line: ``hmapsearch demo | run | mc | reproduce``. No logic of its own."""

from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path

from hmapsearch.errors import HmapsearchError


def _demo(args: argparse.Namespace) -> int:
    from hmapsearch import demo

    return demo.run_demo(Path(args.out))


def _run(args: argparse.Namespace) -> int:
    from hmapsearch.runner import prepare, run_one, summary

    sc = prepare(args.scenario, variant=args.variant, planner=args.planner,
                 converging=args.converging, seed=args.seed)
    out = Path(args.out) if args.out else Path("out") / sc.name
    setup, result, written = run_one(sc, out, gif=not args.no_gif)
    print(summary(sc, setup, result))
    for w in written:
        print(f"wrote {w}")
    return 0


def _nonneg_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got {text!r}")
    return value


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="hmapsearch",
        description="Search for a moving target with UAVs on hospitability maps.",
    )
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("demo", help="run the paper's Fig. 3 and Fig. 4 scenarios, write figures")
    p.add_argument("--out", default="out/demo", help="output folder (default: out/demo)")
    p.set_defaults(func=_demo)

    p = sub.add_parser("run", help="run one trial of a scenario: figures, JSON record, summary")
    p.add_argument("scenario", help="scenario TOML file")
    p.add_argument("--seed", type=_nonneg_int, help="root seed (default: the scenario's)")
    p.add_argument("--out", help="output folder (default: out/<scenario name>)")
    p.add_argument("--variant", help="the variant to run (default: the first)")
    p.add_argument("--planner", help="override the planner by name")
    p.add_argument("--converging", type=_nonneg_int, help="number of converging vehicles")
    p.add_argument("--no-gif", action="store_true", help="skip the animation")
    p.set_defaults(func=_run)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("default")
            return int(args.func(args) or 0)
    except HmapsearchError as exc:
        print(f"hmapsearch: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("hmapsearch: interrupted; results already written stay on disk", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
