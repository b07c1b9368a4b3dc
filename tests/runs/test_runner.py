"""``hmapsearch run``'s folder: all files of one run, or the earlier run's untouched."""

from __future__ import annotations

import pytest

from hmapsearch.runs import runner
from hmapsearch.viz import plot

SCENARIO = """
name = "small"
[map]
kind = "three_roads"
n = 24
[vehicles]
count = 2
converging = 1
[run]
max_steps = 20
seed = 1
snapshots = [5]
"""


def _files(folder):
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


def test_a_run_stopped_while_writing_leaves_the_earlier_run_in_its_folder(tmp_path,
                                                                          monkeypatch):
    (tmp_path / "s.toml").write_text(SCENARIO, encoding="utf-8")
    out = tmp_path / "out"
    runner.run_one(runner.prepare(tmp_path / "s.toml"), out, gif=False)
    before = _files(out)

    def stopped(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(plot, "fig4_paths", stopped)  # after record.json and figs 1-3
    with pytest.raises(KeyboardInterrupt):
        runner.run_one(runner.prepare(tmp_path / "s.toml", seed=2), out, gif=False)
    assert _files(out) == before
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []


def test_a_run_replaces_the_earlier_runs_files(tmp_path):
    (tmp_path / "s.toml").write_text(SCENARIO, encoding="utf-8")
    out = tmp_path / "out"
    runner.run_one(runner.prepare(tmp_path / "s.toml"), out, gif=True)
    (out / "mine.txt").write_text("the user's own", encoding="utf-8")
    _, _, written = runner.run_one(runner.prepare(tmp_path / "s.toml", seed=2), out, gif=False)
    assert sorted(p.name for p in out.iterdir()) == sorted([p.name for p in written]
                                                           + ["mine.txt"])
    assert all(p.parent == out for p in written)
