"""``hmapsearch demo`` (and ``make demo``): the paper's Figs. 1-4 from its own scenarios."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from hmapsearch import cross, three_roads
from hmapsearch.runs.runner import prepare, run_one, summary
from hmapsearch.viz.plot import fig1_hmaps


def paper_scenario(name: str) -> Path:
    """The path of a scenario shipped with the package (``fig3``, ``table1``, ...)."""
    path = Path(str(resources.files("hmapsearch") / "data" / "paper" / f"{name}.toml"))
    if not path.exists():  # a source checkout without the package data link
        path = Path(__file__).resolve().parents[3] / "scenarios" / "paper" / f"{name}.toml"
    return path


def run_demo(out: Path) -> int:
    out.mkdir(parents=True, exist_ok=True)
    written = [fig1_hmaps([cross(56, 1), three_roads(56, 1)], out / "fig1_hmaps.png")]
    for name in ("fig3", "fig4"):
        sc = prepare(paper_scenario(name))
        setup, result, files = run_one(sc, out / name, gif=name == "fig4")
        print(summary(sc, setup, result))
        written += files
    for w in written:
        print(f"wrote {w}")
    return 0
