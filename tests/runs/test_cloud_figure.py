"""``hmapsearch figure cloud``: the particle cloud beside the diffusion, one trial."""

from __future__ import annotations

import numpy as np
import pytest

from hmapsearch.cli.main import main
from hmapsearch.config.assemble import build_setup
from hmapsearch.config.catalog import resolve
from hmapsearch.config.scenario import load_scenario
from hmapsearch.errors import HmapsearchError
from hmapsearch.runs import cloud_figure as cf
from hmapsearch.sim import run_trial, trial_seed
from hmapsearch.sim.engine import Trial
from hmapsearch.viz import plot_cloud

DIFF, PART = cf.DIFFUSION, cf.PARTICLES


@pytest.fixture(scope="module")
def table1():
    """``particles/table1`` on seed 2004, whose trial 2 runs past step 33 under both models
    (the shipped report seed may find it sooner)."""
    return load_scenario(resolve("particles/table1")).override({"run.seed": 2004})


@pytest.fixture
def figures(keep_figures):
    """The figures fig_cloud draws, written and kept open for inspection."""
    return keep_figures(plot_cloud, write=True)


def _state(sc, variant, trial, step):
    t = Trial(build_setup(sc.resolve(variant)), trial_seed(sc.run.seed, trial))
    t.run_until(step)
    return t


def _cloud(ax):
    (pts,) = ax.collections
    return np.asarray(pts.get_offsets()), np.asarray(pts.get_array())


def test_the_panels_show_each_models_density_of_the_same_trial(table1, figures, tmp_path):
    steps = (26, 33)
    out = cf.cloud_figure(table1, tmp_path / "c.png", trial=2, steps=steps)
    assert out.path.stat().st_size > 0 and out.steps == steps
    (fig,) = figures
    panels = fig.axes[:4]
    assert len(fig.axes) == 4 + 2  # 2 rows x 2 steps, a colour bar per row
    assert [ax.get_title() for ax in panels] == ["step k = 26", "step k = 33"] * 2
    n = table1.resolve(PART).density.particles
    assert DIFF in panels[0].get_ylabel() and f"N = {n}" in panels[2].get_ylabel()
    g = build_setup(table1.resolve(PART)).hmap_obj.grid
    for c, step in enumerate(steps):
        dens = _state(table1, DIFF, 2, step).density
        im = panels[c].images[1]  # over the map
        arr = im.get_array()
        np.testing.assert_array_equal(arr.data, dens)
        np.testing.assert_array_equal(arr.mask, dens <= im.norm.vmin)
        xy, w = _state(table1, PART, 2, step).particles
        order = np.argsort(w, kind="stable")
        offsets, colours = _cloud(panels[2 + c])
        assert len(offsets) == w.size == n
        np.testing.assert_allclose(offsets, xy[order] * [g.dx, g.dy])
        np.testing.assert_allclose(colours, w[order] * w.size)
    # the cloud moved between the steps: the panels are not one cloud drawn twice
    assert not np.allclose(_cloud(panels[2])[0], _cloud(panels[3])[0])


def test_a_detection_before_a_step_is_in_its_title_and_the_state_stops(table1, figures,
                                                                       tmp_path):
    def k_detect(variant, i):
        return run_trial(build_setup(table1.resolve(variant)),
                         trial_seed(table1.run.seed, i)).k_detect

    # the first trial in which the particles find the target well before the diffusion
    trial, k_det, k_diff = next((i, kp, kd) for i in range(40)
                                if (kp := k_detect(PART, i)) is not None
                                and (kd := k_detect(DIFF, i)) is not None and kp + 8 < kd)
    steps = (k_det - 3, k_det + 1, k_det + 8)
    out = cf.cloud_figure(table1, tmp_path / "d.png", trial=trial, steps=steps)
    assert out.results[PART].k_detect == k_det and out.results[DIFF].k_detect == k_diff
    (fig,) = figures
    top, bottom = fig.axes[:3], fig.axes[3:6]
    assert bottom[0].get_title() == f"step k = {k_det - 3}"
    for ax, step in zip(bottom[1:], steps[1:], strict=True):
        assert ax.get_title() == f"step k = {step}\nfound at step {k_det} (state then)"
    assert all("found" not in ax.get_title() for ax in top)
    star = [ln for ax in bottom for ln in ax.lines if ln.get_marker() == "*"]
    assert len(star) == 2
    # both later panels show the cloud as it was at the detection, not as it went on
    xy, w = _state(table1, PART, trial, k_det).particles
    g = build_setup(table1.resolve(PART)).hmap_obj.grid
    for ax in bottom[1:]:
        np.testing.assert_allclose(_cloud(ax)[0], xy[np.argsort(w, kind="stable")] * g.dx)
    assert not np.allclose(_cloud(bottom[0])[0], _cloud(bottom[1])[0])


def test_binned_puts_the_particles_density_under_the_cloud(table1, figures, tmp_path):
    cf.cloud_figure(table1, tmp_path / "b.png", trial=2, steps=(30,), binned=True)
    (fig,) = figures
    under = fig.axes[1].images[1]
    assert under.get_alpha() < 1 and under.get_zorder() < fig.axes[1].collections[0].get_zorder()
    np.testing.assert_array_equal(under.get_array().data, _state(table1, PART, 2, 30).density)


def test_default_steps_start_at_the_reach_step_and_stay_in_the_trial(table1):
    setup = build_setup(table1.resolve(DIFF))
    assert cf.default_steps(setup) == (26, 51, 101, 176)
    short = build_setup(table1.resolve(DIFF).override({"run.max_steps": 60}))
    assert cf.default_steps(short) == (26, 51, 85)
    assert cf.parse_steps("50,26,50") == (26, 50)
    assert len(cf.parse_steps(",".join(map(str, range(1, cf.MAX_STEPS + 1))))) == cf.MAX_STEPS
    with pytest.raises(HmapsearchError, match=r"--steps: at most 12 steps .*got 13"):
        cf.parse_steps(",".join(map(str, range(1, 14))))


def test_variants_are_checked(table1):
    with pytest.raises(HmapsearchError, match="--particles: unknown variant 'nope'"):
        cf.resolve_pair(table1, DIFF, "nope")
    with pytest.raises(HmapsearchError, match="other target settings"):
        cf.resolve_pair(table1, "heading/ppp-diffusion/1", PART)
    # a mismatched particle model meets the same target: allowed
    a, b = cf.resolve_pair(table1, DIFF, "road-vs-heading/ppp-particles/1")
    assert a.target == b.target and b.density.motion == "random-heading"


def test_the_command_writes_the_figure_and_says_what_each_trial_did(tmp_path, capsys):
    shipped = load_scenario(resolve("particles/table1"))  # the command runs its own seed
    found = {v: run_trial(build_setup(shipped.resolve(v)), trial_seed(shipped.run.seed, 0))
             for v in (DIFF, PART)}
    out = tmp_path / "fig" / "cloud.png"
    assert main(["figure", "cloud", "particles/table1", "--steps", "26,30", "--out",
                 str(out)]) == 0
    text = capsys.readouterr().out
    for v, r in found.items():
        said = f"found at step {r.k_detect}" if r.found else f"not found in {r.steps} steps"
        assert f"{v}: {said}" in text
    assert "steps drawn: 26, 30" in text and f"wrote {out}" in text
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("args, needle", [
    (["--particles", "nope"], "--particles: unknown variant 'nope'"),
    (["--particles", DIFF], f"--particles: variant '{DIFF}' has density.model 'diffusion'"),
    (["--diffusion", PART], f"--diffusion: variant '{PART}' has density.model 'particles'"),
    (["--steps", "0,30"], "--steps: expected positive integers separated by commas"),
    (["--steps", "26,x"], "got '26,x'"),
    (["--steps", "5000"], "--steps: step 5000 is outside the trial's steps 1 .. 425"),
    (["--trial", "-1"], "argument --trial: expected an integer >= 0, got '-1'"),
    (["--out", "x.txt"], "--out 'x.txt': the figure is written as PNG or PDF"),
    (["--out", "cloud"], "--out 'cloud': the figure is written as PNG or PDF"),
    (["--out", "x.svg"], "name a file ending in .png or .pdf"),
])
def test_bad_input_is_one_line_naming_the_field(args, needle, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)  # a relative --out lands here
    argv = ["figure", "cloud", "particles/table1", "--out", str(tmp_path / "x.png"), *args]
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse's own errors
        code = exc.code
    err = capsys.readouterr().err
    assert code == 2
    assert err.startswith("hmapsearch: error: ") and err.count("\n") == 1
    assert needle in err
    assert not (tmp_path / "x.png").exists() and not (tmp_path / "x.txt").exists()


def test_a_mixture_row_draws_the_binned_mixture_with_its_weights(figures, tmp_path):
    # the default mixture's variant of particles/mixture, beside its diffusion
    sc = load_scenario(resolve("particles/mixture"))
    mix = "road/ppp-ti-mixture/1"
    steps = (27, 40)
    out = cf.cloud_figure(sc, tmp_path / "m.png", trial=1, steps=steps, particles=mix)
    (fig,) = figures
    panels = fig.axes[:4]
    assert "mixture of 3" in panels[2].get_ylabel()
    setup = build_setup(sc.resolve(mix))
    for c, step in enumerate(steps):
        t = _state(sc, mix, 1, step)
        assert setup.model.labels() == ("road particles", "random-heading particles",
                                        "barrier")
        road, heading, barrier = t.weights  # two a line, so that neighbours do not overlap
        assert panels[2 + c].get_title().splitlines()[1:3] == [
            f"w: road {road:.2f}, heading {heading:.2f},", f"barrier {barrier:.2f}"]
        assert not panels[2 + c].collections  # no cloud of points: the binned density
        np.testing.assert_array_equal(panels[2 + c].images[1].get_array().data, t.density)
    assert out.results[mix].steps > 0


def test_the_default_file_names_the_seed_and_the_variants_it_was_given():
    """Another seed or other variants get another default file, not the default one."""
    from hmapsearch.runs.cloud_figure import DIFFUSION, PARTICLES, default_name

    assert default_name(3) == "cloud-trial3.png"
    assert default_name(0, 5) == "cloud-trial0_seed-5.png"
    assert default_name(0, None, "heading/ppp-diffusion/1", PARTICLES) == (
        "cloud-trial0_road_ppp-ti-particles_1_vs_heading_ppp-diffusion_1.png")
    assert default_name(0, None, DIFFUSION, PARTICLES) == "cloud-trial0.png"
