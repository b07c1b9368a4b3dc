"""The command line's shared argparse pieces: one-line errors, integer options, the
``--allow-code`` flag."""

from __future__ import annotations

import argparse


def _int_at_least(text: str, low: int) -> int:
    from hmapsearch.common.validate import whole_number

    value = whole_number(text)
    if value is None or value < low:
        raise argparse.ArgumentTypeError(f"expected an integer >= {low}, got {text!r}")
    return value


def nonneg_int(text: str) -> int:
    return _int_at_least(text, 0)


def positive_int(text: str) -> int:
    return _int_at_least(text, 1)


class Parser(argparse.ArgumentParser):
    """argparse with one-line errors (no usage block), exit code 2."""

    def error(self, message: str):  # type: ignore[override]
        self.exit(2, f"hmapsearch: error: {message} (see {self.prog} --help)\n")


def allow_code_flag(p: argparse.ArgumentParser) -> None:
    p.add_argument("--allow-code", action="store_true",
                   help="let the scenario import the planner or density module it names "
                        "(runs its code; HMAPSEARCH_ALLOW_CODE=1 does the same)")


#: The options that name a file or folder to write (their flag by attribute).
PATH_OPTIONS = {"out": "--out", "plot": "--plot", "store": "--store", "csv": "--csv",
                "parquet": "--parquet", "store_dir": "--store-dir"}


def empty_path_option(args: argparse.Namespace) -> tuple[str, str] | None:
    """The flag of an output option given as an empty string (``--out ''``: read as the
    default, or as the current folder, it would write somewhere not asked for) and its
    value, or ``None``."""
    for attr, flag in PATH_OPTIONS.items():
        value = getattr(args, attr, None)
        if isinstance(value, str) and not value.strip():
            return flag, value
    return None
