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


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="hmapsearch",
        description="Search for a moving target with UAVs on hospitability maps.",
    )
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("demo", help="propagate the paper's Fig. 1a density, write its figures")
    p.add_argument("--out", default="out/demo", help="output folder (default: out/demo)")
    p.set_defaults(func=_demo)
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
