import numpy as np
import pytest

from hmapsearch import cross
from hmapsearch.config.assemble import build_setup
from hmapsearch.config.scenario import Scenario
from hmapsearch.experiments.reproduce import PAPER, TITLES
from hmapsearch.runs.runner import looked_cells
from hmapsearch.sim import run_trial, trial_seed
from hmapsearch.viz import plot


@pytest.fixture
def figures(keep_figures):
    """The figures the plot functions would save, kept open for inspection."""
    return keep_figures(plot)


def test_fig2_has_no_colour_bar_over_an_all_zero_map(figures, tmp_path):
    zero, peak = np.zeros((8, 8)), np.zeros((8, 8))
    peak[3, 4] = 1.0
    plot.fig2_maps(zero, zero, tmp_path / "a.png")
    plot.fig2_maps(peak, peak, tmp_path / "b.png")
    empty, full = figures
    assert len(empty.axes) == 2 and "no static-target prior" in empty.axes[0].texts[0].get_text()
    assert len(full.axes) == 3 and not full.axes[0].texts  # the prior's colour bar


def _trial(**sets):
    sc = Scenario().override({"vehicles.converging": 2, "run.max_steps": 40,
                              "run.stop_on_detection": False, **sets})
    setup = build_setup(sc)
    return setup, run_trial(setup, trial_seed(1, 0), record=True)


def test_looked_cells_are_the_converging_footprints_before_the_step():
    setup, res = _trial(**{"vehicles.footprint": 3})
    conv = np.flatnonzero(setup.converging)
    mask = looked_cells(setup, res.paths, 10)
    want = np.zeros_like(mask)
    for row, col in res.paths[:10, conv].reshape(-1, 2):
        want[max(row - 1, 0):row + 2, max(col - 1, 0):col + 2] = True
    np.testing.assert_array_equal(mask, want)
    drive = res.paths[5, np.flatnonzero(~setup.converging)[0]]
    assert not want[tuple(drive)] and not mask[tuple(drive)]


def test_fig3_shows_the_looked_at_cells_and_tells_modes_apart(figures, tmp_path):
    setup, res = _trial()
    steps = [10, 20]
    dens = [np.full(setup.hmap.shape, 1.0 / setup.hmap.size)] * 2
    plot.fig3_density(dens, steps, setup.hmap_obj, tmp_path / "f.png",
                      vehicles=[res.paths[s] for s in steps], modes=setup.modes,
                      looked=[looked_cells(setup, res.paths, s) for s in steps])
    (fig,) = figures
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert labels == ["converging UAV", "drive-search UAV",
                      "cells looked at so far (p lowered there)"]
    markers = {line.get_marker() for line in fig.axes[0].lines}
    assert markers == {"^", "s"}


def test_fig4_paths_stop_at_the_detection_and_the_legend_sits_outside(figures, tmp_path):
    h = cross(20, 1)
    paths = np.zeros((11, 2, 2), dtype=np.int64)
    paths[:, 0, 1] = np.arange(11)  # both fly one lane
    paths[:, 1, 1] = np.arange(11)
    tp = np.column_stack([np.linspace(3, 8, 11), np.full(11, 10.5)])
    plot.fig4_paths(h, paths, ["converging", "drive"], tmp_path / "p.png", last_known=(10, 10),
                    target_path=tp, found_at=6, static=[(2.5, 2.5)])
    (fig,) = figures
    ax = fig.axes[0]
    by_label = {line.get_label(): line for line in ax.lines}
    uav1, uav2 = by_label["UAV1 (converging)"], by_label["UAV2 (drive)"]
    assert len(uav1.get_xdata()) == 7  # steps 0..6, then faint
    assert len(by_label["target (to the detection)"].get_xdata()) == 7
    # one lane, yet apart: offsets, and the converging path drawn wider
    assert np.all(np.abs(uav1.get_ydata() - uav2.get_ydata()) > 0.1)
    legend = ax.get_legend()
    labels = [t.get_text() for t in legend.get_texts()]
    for want in ("start (UAV colour)", "static target", "after the detection",
                 "detection (step 6)", "last known"):
        assert want in labels
    fig.canvas.draw()
    box = legend.get_window_extent().transformed(ax.transAxes.inverted())
    assert box.x0 > 1.0  # right of the axes, over no data


def test_animation_titles_give_the_true_step_on_one_colour_scale(tmp_path):
    setup, res = _trial()
    steps = [0, 8, 16, 24]
    dens = [np.full(setup.hmap.shape, 10.0**-k) for k in range(4)]
    fig, update = plot.search_animation(setup.hmap_obj, dens, res.paths[steps],
                                        res.target_path[steps], steps=steps,
                                        modes=setup.modes, detection=(16, (5.0, 5.0)))
    ax = fig.axes[0]
    im = ax.images[-1]
    det = next(line for line in ax.lines if line.get_label().startswith("detection"))
    seen = []
    for i in range(len(steps)):
        update(i)
        seen.append((ax.get_title(), im.norm.vmin, im.norm.vmax, det.get_visible()))
    assert [s[0].split("  ")[0] for s in seen] == [f"step k = {k}" for k in steps]
    assert {(s[1], s[2]) for s in seen} == {(1e-6, 1.0)}  # fixed, from all frames
    assert [s[3] for s in seen] == [False, False, True, True]
    assert "detected at step 16" in seen[2][0]
    assert len(fig.axes) == 2  # the colour bar
    assert {line.get_marker() for line in ax.lines} >= {"^", "s"}
    plot.pyplot().close(fig)


def test_reproduce_chart_has_intervals_and_paper_bars_only_beside_its_planners(figures, tmp_path):
    rows = []
    for k in (1, 2, 3):
        for pl in ("exhaustive-road", "exhaustive-expanding", "lawnmower", "ppp"):
            rows.append({"table": "table1", "converging": k, "planner": pl, "trials": 40,
                         "T": 20.0, "T_lo": 15.0, "T_hi": 26.0, "P": 0.5, "P_lo": 0.35,
                         "P_hi": 0.65})
    plot.reproduce_chart(rows, PAPER, TITLES, tmp_path / "r.png")
    (fig,) = figures
    t_ax, p_ax = fig.axes[0], fig.axes[1]
    assert "N = 40" in t_ax.get_title()
    for ax in (t_ax, p_ax):
        hatched = [b for b in ax.patches if b.get_hatch()]
        assert len(hatched) == 3 * 2  # paper exhaustive and PPP at each count, no more
        from matplotlib.container import BarContainer

        bars = [c for c in ax.containers if isinstance(c, BarContainer)]
        ours = [c for c in bars if not c.patches[0].get_hatch()]
        assert len(ours) == 3 * 4 and all(c.errorbar is not None for c in ours)
        # each paper bar stands right after our bars that read it
        xs = sorted((b.get_x(), bool(b.get_hatch())) for b in ax.patches if b.get_x() < 1.5)
        assert [h for _, h in xs] == [False, False, True, False, True, False]


def test_a_title_with_characters_the_font_lacks_saves_without_a_warning(tmp_path):
    import warnings

    fig = plot.pyplot().figure()
    fig.suptitle("plan \U00056dd8\x91")  # a scenario or mission name may hold any character
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        plot.save_figure(fig, tmp_path / "t.png")
    assert (tmp_path / "t.png").stat().st_size > 0
    assert [str(w.message) for w in caught] == []
