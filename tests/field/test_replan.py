import json
import math

import numpy as np
import pytest

from hmapsearch.cli import main
from hmapsearch.errors import HmapsearchError
from hmapsearch.field.example import cut_tracks
from hmapsearch.field.plan import success_curve
from hmapsearch.field.replan import replan, replay


def test_replaying_the_planned_tracks_gives_the_trials_density(synth_plan):
    # the replay of flown tracks follows the trial's step order: replaying the plan's own
    # paths reproduces the density the trial had at the same step
    plan, _ = synth_plan
    k = sorted(plan.densities)[2]
    looks = [np.unique(plan.paths[j], axis=0) for j in range(k)]
    eps = 1e-3 * plan.fmap.tm.hmap.c
    p, q = replay(plan.p_launch, looks, plan.fmap, plan.mission, plan.timing.sigma, eps)
    np.testing.assert_allclose(p, plan.densities[k], rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(q, plan.q_map[:k], rtol=1e-9, atol=1e-15)


def test_replan_from_flown_tracks(synth_plan, tmp_path, capsys):
    plan, out = synth_plan
    flown = cut_tracks(out / "tracks.geojson", tmp_path / "flown.geojson",
                       "2024-06-01T10:04:00Z")
    nf = "2024-06-01T10:06:00Z"
    again = replan(out, flown, nf)
    assert again.timing.launch.isoformat().startswith("2024-06-01T10:06:00")
    assert again.timing.elapsed_steps == pytest.approx(16 * 60 / again.timing.step_s)
    # the flown looks lowered the density where the UAVs flew, against no looks at all
    from hmapsearch.field.plan import spread

    t = plan.timing
    n4, n6 = round(240 / t.step_s), 360 / t.step_s  # steps in 4 and 6 minutes
    blind = spread(plan.p_launch, plan.fmap, plan.mission,
                   t.tau(t.elapsed_steps, t.elapsed_steps + n6), n6)
    flown_cells = np.unique(plan.paths[:n4].reshape(-1, 2), axis=0)
    on = again.p_launch[flown_cells[:, 0], flown_cells[:, 1]].sum()
    assert on < 0.85 * blind[flown_cells[:, 0], flown_cells[:, 1]].sum()
    assert again.p_launch.sum() == pytest.approx(1.0)
    assert "would have found the target with probability" in again.notes[0]
    p_flown = float(again.notes[0].split("probability ")[1].split(" %")[0]) / 100
    # the re-plan's figure is the diffusion's (on the map), as the plan's own q_map
    assert p_flown == pytest.approx(success_curve(plan.q_map)[n4 - 1], abs=0.05)
    # the command line writes the next sortie and names where it came from
    out2 = tmp_path / "next"
    assert main(["plan", "--from", str(out), "--flown", str(flown), "--not-found-at", nf,
                 "--out", str(out2)]) == 0
    assert "re-plan: 2 flown track(s)" in capsys.readouterr().out
    meta = json.loads((out2 / "plan.json").read_text())
    assert meta["replanned_from"] == str(out) and meta["launch_time"] == "2024-06-01T10:06:00Z"
    np.testing.assert_allclose(np.load(out2 / "state.npz")["p_launch"], again.p_launch)


def test_replan_errors(synth_plan, tmp_path):
    _, out = synth_plan
    flown = cut_tracks(out / "tracks.geojson", tmp_path / "flown.geojson",
                       "2024-06-01T10:04:00Z")
    with pytest.raises(HmapsearchError, match="is before the end of the flown tracks"):
        replan(out, flown, "2024-06-01T10:03:00Z")
    with pytest.raises(HmapsearchError, match="is before the previous launch"):
        replan(out, flown, "2024-06-01T09:59:00Z")
    with pytest.raises(HmapsearchError, match="not a plan's output folder"):
        replan(tmp_path, flown, "2024-06-01T10:06:00Z")
    bad = json.loads(flown.read_text())
    del bad["features"][0]["properties"]["times"]
    (tmp_path / "bad.geojson").write_text(json.dumps(bad))
    with pytest.raises(HmapsearchError, match=r"track 1 needs properties\.times"):
        replan(out, tmp_path / "bad.geojson", "2024-06-01T10:06:00Z")
    assert main(["plan", "--from", str(out), "--out", str(tmp_path / "x")]) == 2


def test_cut_tracks_interpolates_the_last_vertex(synth_plan, tmp_path):
    _, out = synth_plan
    flown = json.loads(cut_tracks(out / "tracks.geojson", tmp_path / "f.geojson",
                                  "2024-06-01T10:01:02.500000Z").read_text())
    f = flown["features"][0]
    assert f["properties"]["times"][-1] == "2024-06-01T10:01:02.500000Z"
    assert len(f["geometry"]["coordinates"]) == len(f["properties"]["times"])
    assert not math.isnan(f["geometry"]["coordinates"][-1][0])


def test_a_re_plan_gap_beyond_the_work_limit_says_how_long_a_time_it_covers(synth_plan, tmp_path):
    # two years between the end of the flown tracks and --not-found-at: the spread over that
    # gap is refused with the time it covers (it was reported as a sub-step count per step)
    _, out = synth_plan
    flown = cut_tracks(out / "tracks.geojson", tmp_path / "flown.geojson",
                       "2024-06-01T10:04:00Z")
    with pytest.raises(HmapsearchError, match=r"^--not-found-at 2026-06-01T10:04:00Z: the "
                       r"2 years from the end of the flown sortie to it, spreading the density "
                       r"over that time: .* cell updates, about .* of computing, more than the "
                       r"limit of 1e\+11"):
        replan(out, flown, "2026-06-01T10:04:00Z")
