import dataclasses
import json
import math
from datetime import UTC, datetime, timedelta
from pathlib import Path

import numpy as np
import pytest

from hmapsearch.cli.main import main
from hmapsearch.errors import HmapsearchError
from hmapsearch.field.example import cut_tracks
from hmapsearch.field.plan import success_curve
from hmapsearch.field.reach import forecast, history_paths
from hmapsearch.field.replan import replan, replay


def test_replaying_the_planned_tracks_gives_the_trials_density(synth_plan):
    # the replay of flown tracks follows the trial's step order: replaying the plan's own
    # paths reproduces the density the trial had at the same step
    plan, _ = synth_plan
    k = sorted(plan.densities)[2]
    looks = [np.unique(np.concatenate([f.cells[f.steps == j] for f in plan.flights]), axis=0)
             for j in range(k)]  # the UAVs that reach a cell at step j look at it
    eps = 1e-3 * plan.fmap.tm.hmap.c
    p, q = replay(plan.p_launch, looks, plan.fmap, plan.mission, plan.timing.sigma, eps)
    np.testing.assert_allclose(p, plan.planner_densities[k], rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(q, plan.q_map[:k], rtol=1e-9, atol=1e-15)


def test_replan_from_flown_tracks(synth_plan, tmp_path, capsys):
    plan, out = synth_plan
    flown = cut_tracks(out / "tracks.geojson", tmp_path / "flown.geojson",
                       "2024-06-01T10:04:00Z")
    nf = "2024-06-01T10:06:00Z"
    again = replan(out, flown, nf)
    assert again.timing.launch.isoformat().startswith("2024-06-01T10:06:00")
    # the search starts after the take-off: 16 min and the take-off after the sighting
    t1 = again.timing
    assert t1.elapsed_steps == pytest.approx((16 * 60 + t1.takeoff_s) / t1.step_s)
    # the flown looks lowered the density where the UAVs flew, against no looks at all
    from hmapsearch.field.plan import spread

    t = plan.timing
    # steps flown by 10:04 (the search began after the take-off), and from one search's start
    # to the next (6 min: the same take-off)
    n4, n6 = round((240 - t.takeoff_s) / t.step_s), 360 / t.step_s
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
    assert meta["launch_time"] == "2024-06-01T10:06:00Z"
    assert not Path(meta["replanned_from"]).is_absolute()  # relative to the plan folder
    assert (out2 / meta["replanned_from"]).resolve() == out.resolve()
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


def _state(z, p=None, h=None):
    p = z["p_launch"].copy() if p is None else p
    h = z["hmap"].copy() if h is None else h
    return {"p_launch": p, "hmap": h}


@pytest.mark.parametrize("make, match", [
    (lambda z: _state(z, p=np.where(z["p_launch"] > 0, np.nan, 0.0)),
     r"state.npz: p_launch must be a 2-D array of finite numbers >= 0, it has values that are "
     r"not finite numbers >= 0"),
    (lambda z: _state(z, h=np.full_like(z["hmap"], np.nan)), r"state.npz: hmap must be a 2-D"),
    (lambda z: _state(z, p=-z["p_launch"]), r"p_launch must be .* it has values"),
    (lambda z: _state(z, p=z["p_launch"][None]), r"p_launch must be .* it has shape \(1, "),
    (lambda z: _state(z, p=z["p_launch"][1:]), r"p_launch has shape \(\d+, \d+\), hmap"),
    (lambda z: _state(z, p=np.zeros_like(z["p_launch"])), r"p_launch holds no density"),
    (lambda z: {"hmap": z["hmap"]}, r"state.npz holds no array 'p_launch'"),
    (lambda z: b"garbage, not an archive", r"state.npz is not a NumPy .npz archive"),
    (lambda z: b"PK\x03\x04 a damaged archive", r"state.npz is not a NumPy .npz archive"),
])
def test_a_bad_state_file_is_one_line_saying_what_is_wrong(synth_plan, tmp_path, make, match):
    import shutil

    _, out = synth_plan
    prev = tmp_path / "prev"
    shutil.copytree(out, prev)
    with np.load(out / "state.npz") as z:
        assert (z["p_launch"] >= 0).all() and np.isfinite(z["hmap"]).all()  # as plan writes
        state = make(z)
    if isinstance(state, bytes):
        (prev / "state.npz").write_bytes(state)
    else:
        np.savez(prev / "state.npz", **state)
    flown = cut_tracks(out / "tracks.geojson", tmp_path / "flown.geojson",
                       "2024-06-01T10:04:00Z")
    with pytest.raises(HmapsearchError, match=match) as info:
        replan(prev, flown, "2024-06-01T10:06:00Z")
    assert "differs from" not in str(info.value) and "pickled" not in str(info.value)


def test_a_moved_plan_folder_replans_and_a_missing_file_names_mission(tmp_path, capsys):
    """``plan.json`` names the mission's files relative to the plan folder: a folder moved
    with them re-plans; one copied without them says which file is missing and that
    ``--mission`` can name it."""
    import shutil

    from field_helpers import road_mission

    here = tmp_path / "here"
    here.mkdir()
    first = here / "plans" / "first"
    assert main(["plan", str(road_mission(here)), "--out", str(first)]) == 0
    meta = json.loads((first / "plan.json").read_text())
    assert meta["mission"]["map"]["layers"] == "../../layers.toml"
    moved = tmp_path / "elsewhere"
    shutil.move(here, moved)  # the mission's folder, with the plan in it
    flown = cut_tracks(moved / "plans" / "first" / "tracks.geojson", tmp_path / "flown.geojson",
                       "2024-06-01T10:02:00Z")
    nf = "2024-06-01T10:03:00Z"
    args = ["--flown", str(flown), "--not-found-at", nf]
    assert main(["plan", "--from", str(moved / "plans" / "first"), *args, "--out",
                 str(tmp_path / "next")]) == 0
    alone = tmp_path / "alone"
    shutil.copytree(moved / "plans" / "first", alone)  # the plan folder only
    with pytest.raises(HmapsearchError, match=r"plan\.json names map\.layers = "
                       r"'\.\./\.\./layers\.toml', which is missing \(.*\); give --mission"):
        replan(alone, flown, nf)
    capsys.readouterr()
    assert main(["plan", "--from", str(alone), *args, "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--mission" in err and "layers.toml" in err
    assert main(["plan", "--mission", str(moved / "mission.toml"), "--from", str(alone), *args,
                 "--out", str(tmp_path / "again")]) == 0
    assert (tmp_path / "again" / "plan.json").is_file()


def test_flown_looks_condition_the_walkers_as_the_plans_own_looks(synth_plan):
    # tracks that sit on the planned cells at the planned step times, flown for the whole
    # sortie: the walkers they would have found are exactly the plan's success at its end
    # (within the Monte Carlo error of 20 000 walkers: the longer walk draws other walkers)
    plan, _ = synth_plan
    t, fm = plan.timing, plan.fmap
    times = t.start.timestamp() + np.arange(t.steps) * t.step_s  # step 0: the search's start
    tracks = [(times, np.c_[fm.tm.extent[0] + (plan.paths[:, v, 1] + 0.5) * fm.cell,
                            fm.tm.extent[1] + (plan.paths[:, v, 0] + 0.5) * fm.cell])
              for v in range(plan.paths.shape[1])]
    nxt = dataclasses.replace(t, launch=t.launch + timedelta(seconds=t.steps * t.step_s))
    nxt_paths = plan.paths[::-1][:5]  # the way back: its first looks where the last ones were
    tw, allp, lead = history_paths(tracks, fm, nxt, nxt_paths)
    assert lead == t.steps and tw.launch == t.launch
    # the tracks look where and when the plan's UAVs look: on reaching a cell
    def cells(a):
        return {tuple(c) for c in a if c[0] >= 0}

    assert all(cells(allp[k]) == cells(plan.walk_paths[k]) for k in range(lead))
    assert (allp[lead:, :2] == nxt_paths).all()
    fc = forecast(plan.mission, fm, tw, allp, lead=lead)
    assert fc.flown == pytest.approx(plan.success[-1], abs=0.015)
    # and the re-plan's curve is the same walkers' curve given no find in the lead steps
    s = forecast(plan.mission, fm, tw, allp).success
    assert fc.flown == pytest.approx(s[lead - 1], abs=1e-12)
    np.testing.assert_allclose(fc.success, (s[lead:] - s[lead - 1]) / (1 - s[lead - 1]),
                               atol=1e-12)
    assert fc.success[0] > 0.0  # the first look of the way back finds some


def test_a_replan_counts_the_whole_target_given_the_flown_tracks(synth_plan, tmp_path):
    # the planned tracks as written (their times those of the flown legs, straight legs faster
    # than diagonal ones), re-planned at the end of the sortie: the walkers they would have
    # found are close to the plan's success (the looks a step off the plan's here and there)
    plan, out = synth_plan
    t = plan.timing
    end = t.start.timestamp() + t.steps * t.step_s
    nf = datetime.fromtimestamp(end, UTC).strftime("%Y-%m-%dT%H:%M:%SZ")
    again = replan(out, out / "tracks.geojson", nf)
    assert again.rest is not None and again.walkers > 0
    # the flown steps, then the re-plan's own take-off before its search starts
    assert abs(again.lead - (t.steps + round(t.takeoff_s / t.step_s))) <= 1
    line = next(n for n in again.notes if n.startswith("whole target: the flown tracks"))
    flown = float(line.split("probability ")[1].split(" %")[0]) / 100
    assert flown == pytest.approx(plan.success[-1], abs=0.1)
    # the re-plan's own success is that of the walkers left, and --check simulates the same
    from hmapsearch.field.check import check

    c = check(again, 4000, seed=3)
    for p, s, se in zip(c.predicted, c.simulated, c.stderr, strict=True):
        assert abs(p - s) < 4 * se + 0.01
    assert c.n < 4000  # only the targets the flown tracks did not find
def test_flown_looks_on_reaching_a_cell_with_the_tracks_footprint():
    from datetime import UTC, datetime
    from types import SimpleNamespace

    from hmapsearch.field.reach import looks_per_step

    fm = SimpleNamespace(tm=SimpleNamespace(extent=(0.0, 0.0, 500.0, 500.0)), cell=50.0,
                         shape=(10, 10))
    t0 = datetime(2024, 6, 1, 10, tzinfo=UTC)
    t = SimpleNamespace(start=t0, step_s=2.5)
    # 6.25 m/s east from x = 125 m in row 5: x = 125 + 15.625 k at step k, in columns
    # 2, 2, 3, 3, 3, 4, 4, 4, 5: a look on reaching a cell, at steps 0, 2, 5 and 8
    times = t0.timestamp() + np.array([0.0, 40.0])
    xy = np.array([[125.0, 275.0], [375.0, 275.0]])
    looks = looks_per_step([(times, xy, 3)], fm, t, 9, [3])
    assert [len(c) for c in looks] == [9, 0, 9, 0, 0, 9, 0, 0, 9]
    assert {tuple(c) for c in looks[0]} == {(r, c) for r in (4, 5, 6) for c in (1, 2, 3)}
    assert [len(c) for c in looks_per_step([(times, xy, None)], fm, t, 3)] == [1, 0, 1]


def _damaged(out, tmp_path, edit, name="prev"):
    """A copy of the plan folder ``out`` whose ``plan.json`` is ``edit(meta)`` (or, for a
    string, that text)."""
    import shutil

    prev = tmp_path / name
    shutil.copytree(out, prev)
    meta = json.loads((out / "plan.json").read_text())
    new = edit(meta)
    (prev / "plan.json").write_text(new if isinstance(new, str) else json.dumps(new))
    return prev


def _without(key):
    return lambda m: {k: v for k, v in m.items() if k != key}


@pytest.mark.parametrize("edit, match", [
    (_without("mission"), r"plan\.json has no 'mission', which plan writes"),
    (_without("launch_time"), r"plan\.json has no 'launch_time'"),
    (_without("cell_m"), r"plan\.json has no 'cell_m'"),
    (lambda m: [m], r"plan\.json must be a JSON object, as plan writes it, got an array"),
    (lambda m: {**m, "mission": "x"}, r"plan\.json mission must be an object"),
    (lambda m: {**m, "launch_time": 5}, r"plan\.json launch_time must be an ISO 8601 time"),
    (lambda m: {**m, "pace": 0}, r"plan\.json pace must be >= 1, got 0$"),
    (lambda m: {**m, "pace": -1}, r"plan\.json pace must be >= 1, got -1$"),
    (lambda m: {**m, "pace": 1e-300}, r"plan\.json pace must be >= 1, got 1e-300$"),
    (lambda m: {**m, "pace": "abc"}, r"plan\.json pace must be a finite number, got 'abc'"),
    (lambda m: {**m, "pace": None}, r"plan\.json pace must be a finite number, got None"),
    (lambda m: {**m, "pace": 10**400}, r"plan\.json pace must be a finite number, got 1000"),
    (lambda m: {**m, "pace": 2}, r"plan\.json pace must be <= 1\.41421 \(sqrt 2"),
    (lambda m: {**m, "cell_m": "x"}, r"plan\.json cell_m must be a finite number, got 'x'"),
    (lambda m: {**m, "cell_m": 0}, r"plan\.json cell_m must be > 0, got 0"),
    (lambda m: {**m, "mission": {**m["mission"], "planner": {"params": 5}}},
     r"plan\.json: planner\.params must be a table of keyword arguments, got 5"),
    (lambda m: "[" * 100_000 + "]" * 100_000,
     r"plan\.json: not a readable plan output: arrays or objects nested too deeply"),
])
def test_a_damaged_plan_json_is_one_line_naming_the_field(synth_plan, tmp_path, edit, match):
    # a plan.json edited or damaged is refused in one line naming the file and the field (it
    # was a KeyError, a TypeError, a division by zero; a tiny pace built a list of ~1e300
    # steps)
    plan, out = synth_plan
    prev = _damaged(out, tmp_path, edit)
    with pytest.raises(HmapsearchError, match=match) as info:
        replan(prev, out / "tracks.geojson", "2024-06-01T10:10:00Z", fmap=plan.fmap)
    assert str(info.value).startswith(f"--from {str(prev)!r}: plan.json")
    assert "\n" not in str(info.value)


def test_a_plan_json_of_another_cell_than_its_map_is_refused(synth_plan, tmp_path):
    plan, out = synth_plan
    prev = _damaged(out, tmp_path, lambda m: {**m, "cell_m": 50.0})
    with pytest.raises(HmapsearchError, match=r"the mission's map \(\d+ x \d+ cells of 100 m\) "
                       r"has other cells than the previous plan's \(\d+ x \d+ cells of 50 m\)"):
        replan(prev, out / "tracks.geojson", "2024-06-01T10:10:00Z", fmap=plan.fmap)


def test_a_tiny_pace_on_the_command_line_is_one_line_at_once(synth_plan, tmp_path):
    # the pace of 1e-300 made steps of 5e-299 s: the looks of 1e300 steps were gathered until
    # the memory ran out (here held to 6 GB of address space, so that it ends)
    import resource
    import subprocess
    import sys

    def limit():
        resource.setrlimit(resource.RLIMIT_AS, (6 * 10**9, 6 * 10**9))

    _, out = synth_plan
    prev = _damaged(out, tmp_path, lambda m: {**m, "pace": 1e-300})
    proc = subprocess.run([sys.executable, "-m", "hmapsearch.cli", "plan", "--from", str(prev),
                           "--flown", str(out / "tracks.geojson"), "--not-found-at",
                           "2024-06-01T10:10:00Z", "--out", str(tmp_path / "next")],
                          capture_output=True, text=True, timeout=300, preexec_fn=limit)
    assert proc.returncode == 2, proc.stderr[-2000:]
    assert proc.stderr == (f"hmapsearch: error: --from {str(prev)!r}: plan.json pace must be "
                           ">= 1, got 1e-300\n")
    assert not (tmp_path / "next").exists()


def _feature(**over):
    f = {"type": "Feature", "properties": {"times": ["2024-06-01T10:01:00Z",
                                                     "2024-06-01T10:02:00Z"], "uav": 1},
         "geometry": {"type": "LineString", "coordinates": [[25.65, 60.98], [25.66, 60.99]]}}
    for k, v in over.items():
        (f["geometry"] if k == "coordinates" else f)[k] = v
    return f


@pytest.mark.parametrize("data, match", [
    ({"features": 5}, r"features must be a list of Feature objects, got 5"),
    ({"features": ["abc"]}, r"feature 1 must be a Feature object, got 'abc'"),
    ({"features": [_feature(), None]}, r"feature 2 must be a Feature object, got None"),
    ({"features": [_feature(geometry="LineString")]},
     r"feature 1 geometry must be an object or null, got 'LineString'"),
    ({"features": [_feature(properties="x")]},
     r"feature 1 properties must be an object or null, got 'x'"),
    ({"features": [_feature(coordinates=None)]},
     r"feature 1 coordinates must be a list of \[lon, lat\] positions, got None"),
    ({"features": [_feature(coordinates=[5])]},
     r"feature 1 coordinates\[0\] must be a position \[lon, lat\] of numbers, got 5"),
    ({"features": [_feature(coordinates=[["a", "b"], [25.66, 60.99]])]},
     r"feature 1 coordinates\[0\] must be a position \[lon, lat\] of numbers, got \['a'"),
    ({"features": [_feature(coordinates=[[25.65, 60.98], [25.66]])]},
     r"feature 1 coordinates\[1\] must be a position \[lon, lat\] of numbers, got \[25\.66\]"),
    ({"features": [_feature(coordinates=[[float("nan"), 60.98], [25.66, 60.99]])]},
     r"feature 1 coordinates\[0\] must be a longitude within ±180° and a latitude within "
     r"±90°, got \[nan, 60\.98\]"),
    ({"features": [_feature(coordinates=[[25.65, 60.98], [25.66, float("inf")]])]},
     r"feature 1 coordinates\[1\] must be a longitude .* got \[25\.66, inf\]"),
    ({"features": [_feature(coordinates=[[1e308, 1e308], [25.66, 60.99]])]},
     r"feature 1 coordinates\[0\] must be a longitude within ±180°"),
    ({"features": [_feature(coordinates=[[10**400, 60.98], [25.66, 60.99]])]},
     r"feature 1 coordinates\[0\] must be a longitude within ±180°"),
    ({"features": [_feature(properties={"times": ["2024-06-01T10:01:00Z", 5]})]},
     r"feature 1: track 1 properties\.times\[1\] must be an ISO 8601 time"),
    (None, r"must be a GeoJSON FeatureCollection \(an object\), got null"),
    ("[" * 100_000 + "]" * 100_000,
     r"not a readable GeoJSON file: arrays or objects nested too deeply to read"),
])
def test_a_malformed_flown_file_is_one_line_naming_the_feature(synth_plan, tmp_path, data, match):
    # malformed GeoJSON in --flown was a TypeError, an AttributeError, a ValueError or a
    # RecursionError; NaN and infinite coordinates were taken, with a RuntimeWarning
    import warnings

    plan, out = synth_plan
    flown = tmp_path / "flown.geojson"
    flown.write_text(data if isinstance(data, str) else json.dumps(data))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(HmapsearchError, match=match) as info:
            replan(out, flown, "2024-06-01T10:10:00Z", fmap=plan.fmap)
    assert str(info.value).startswith(f"--flown {str(flown)!r}: ")
    assert "\n" not in str(info.value)


def test_a_flown_file_larger_than_the_memory_can_parse_is_refused_before_it_is_read(
        synth_plan, tmp_path, monkeypatch):
    """34 bytes of memory per byte of JSON (the worst measured): a 100 kB file under a 1 MB
    limit would need 3.4 MB."""
    plan, out = synth_plan
    flown = tmp_path / "flown.geojson"
    flown.write_text(json.dumps({"features": []}) + " " * 100_000)
    monkeypatch.setenv("HMAPSEARCH_MAX_MEMORY", "1M")
    with pytest.raises(HmapsearchError, match=r"^--flown '.*flown\.geojson' \(100\.0 kB\) "
                       r"needs about 3\.4 MB, more than the 1\.0 MB of memory allowed"):
        replan(out, flown, "2024-06-01T10:10:00Z", fmap=plan.fmap)
    monkeypatch.setenv("HMAPSEARCH_MAX_MEMORY", "4M")  # enough: the file is read
    with pytest.raises(HmapsearchError, match="no LineString track"):
        replan(out, flown, "2024-06-01T10:10:00Z", fmap=plan.fmap)


def test_flown_looks_beyond_the_memory_are_refused_before_they_are_gathered():
    # 10^12 steps of looks were gathered into a list until the memory ran out (here held to
    # 6 GB of address space, so that it ends); now refused before, with what it would need
    import subprocess
    import sys

    code = """
import resource
resource.setrlimit(resource.RLIMIT_AS, (6 * 10**9, 6 * 10**9))
from datetime import UTC, datetime
from types import SimpleNamespace
import numpy as np
from hmapsearch.errors import HmapsearchError
from hmapsearch.field.reach import looks_per_step
fm = SimpleNamespace(tm=SimpleNamespace(extent=(0.0, 0.0, 500.0, 500.0)), cell=50.0,
                     shape=(10, 10))
t = SimpleNamespace(start=datetime(2024, 6, 1, 10, tzinfo=UTC), step_s=2.5)
times = t.start.timestamp() + np.array([0.0, 40.0])
try:
    looks_per_step([(times, np.zeros((2, 2)), None)], fm, t, 10**12)
except HmapsearchError as exc:
    print(exc)
"""
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.startswith("--flown: the looks of 1 flown track(s) over 1000000000000 "
                                  "steps needs about "), proc.stdout
    assert "give flown tracks that span a shorter time" in proc.stdout
