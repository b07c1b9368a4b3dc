"""MkDocs hooks: the pages generated at build time, so that none of them is typed by hand.

- ``reference/cli.md``: every command and option of the command line, from its argparse parser.
- ``tutorials/<name>.md``: each ``docs/tutorials/<name>.py`` run in a fresh folder, its code
  split into cells at ``# %%`` lines, each cell followed by what it printed and the figures it
  saved (``savefig`` / files ending in ``.png`` written into the working folder).
- the committed result charts (``results/**/*.png``) as ``results/...`` files of the site.

A tutorial that fails fails the build.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import os
import tempfile
from pathlib import Path


ROOT = Path(__file__).resolve().parents[1]
TUTORIALS = Path(__file__).resolve().parent / "tutorials"


def cli_reference() -> str:
    from hmapsearch.cli.main import build_parser

    parser = build_parser()
    out = ["# Command line", "",
           "Generated from the argparse parser of `hmapsearch` when this site is built "
           "(`hmapsearch COMMAND --help` prints the same).", ""]

    def walk(p: argparse.ArgumentParser, prefix: str, level: int) -> None:
        out.extend([f"{'#' * level} `{prefix}`", "", "```text", p.format_help().rstrip(), "```",
                    ""])
        for action in p._actions:
            if isinstance(action, argparse._SubParsersAction):
                for name, sub in action.choices.items():
                    walk(sub, f"{prefix} {name}", min(level + 1, 4))

    walk(parser, "hmapsearch", 2)
    return "\n".join(out) + "\n"


def cells(source: str) -> list[str]:
    """The cells of a tutorial script, split at ``# %%`` lines (the module docstring first)."""
    parts, cur = [], []
    for line in source.splitlines():
        if line.startswith("# %%"):
            parts.append("\n".join(cur).strip("\n"))
            cur = []
        else:
            cur.append(line)
    parts.append("\n".join(cur).strip("\n"))
    return [p for p in parts if p]


def run_tutorial(path: Path, *, fence: str = "python", note: str = "") -> tuple[str, dict[str, bytes]]:
    """The page of one tutorial and the figures it wrote, by file name; ``fence`` is the info
    string of its code blocks, ``note`` the line that says where the page comes from."""
    source = path.read_text(encoding="utf-8")
    body = cells(source)
    doc = body.pop(0) if body and body[0].startswith('"""') else '"""' + path.stem + '"""'
    title, _, intro = doc.strip('"').strip().partition("\n")
    lines = [f"# {title.strip()}", "", intro.strip(), "",
             note or f"This page is `docs/tutorials/{path.name}`, run when the site is built.", ""]
    figures: dict[str, bytes] = {}
    namespace: dict[str, object] = {"__name__": "__tutorial__"}
    with tempfile.TemporaryDirectory() as tmp:
        here = os.getcwd()
        os.chdir(tmp)
        try:
            for cell in body:
                seen = set(os.listdir(tmp))
                buf = io.StringIO()
                with contextlib.redirect_stdout(buf):
                    exec(compile(cell, str(path), "exec"), namespace)
                lines += [f"```{fence}", cell, "```", ""]
                if buf.getvalue().strip():
                    lines += ["```text", buf.getvalue().rstrip(), "```", ""]
                for name in sorted(set(os.listdir(tmp)) - seen):
                    if name.endswith(".png"):
                        figures[f"{path.stem}-{name}"] = Path(tmp, name).read_bytes()
                        lines += [f"![{name}]({path.stem}-{name})", ""]
        finally:
            os.chdir(here)
    return "\n".join(lines) + "\n", figures


def on_files(files, config):
    from mkdocs.structure.files import File

    files.append(File.generated(config, "reference/cli.md", content=cli_reference()))
    for script in sorted(TUTORIALS.glob("*.py")):
        page, figures = run_tutorial(script)
        files.append(File.generated(config, f"tutorials/{script.stem}.md", content=page))
        for name, data in figures.items():
            files.append(File.generated(config, f"tutorials/{name}", content=data))
    for png in sorted((ROOT / "results").rglob("*.png")):
        rel = png.relative_to(ROOT).as_posix()
        files.append(File.generated(config, rel, abs_src_path=str(png)))
    return files


def write_tutorial(script: Path, page: Path) -> None:
    """Run a tutorial kept out of the build (``make tutorials``: one that trains for minutes)
    and write its page and figures beside it; its code blocks are ``{.python .no-run}``
    (Python on the site), which the docs test compiles without running them."""
    rel = script.resolve().relative_to(ROOT).as_posix()
    text, figures = run_tutorial(script, fence="{.python .no-run}", note=(
        f"This page is written by `make tutorials`, which runs `{rel}` (not part of "
        "`make docs` or `make test`: it trains for minutes); what it printed is below each "
        "cell."))
    page.write_text(text, encoding="utf-8")
    for name, data in figures.items():
        (page.parent / name).write_bytes(data)
    print(f"wrote {page}")


if __name__ == "__main__":
    import sys

    write_tutorial(Path(sys.argv[1]), Path(sys.argv[2]))

__all__ = ["cells", "cli_reference", "on_files", "run_tutorial", "write_tutorial"]
