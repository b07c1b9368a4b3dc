import numpy as np
import pytest

from hmapsearch.config.assemble import build_setup
from hmapsearch.config.scenario import Scenario
from hmapsearch.errors import HmapsearchError
from hmapsearch.runs.demo import paper_scenario
from hmapsearch.runs.runner import prepare
from hmapsearch.sim import first_arrival_share_on_roads, run_trial, trial_seed


def test_fig4_behaviour_converging_vehicle_searches_the_roads():
    sc = prepare(paper_scenario("fig4"))
    setup = build_setup(sc)
    v = int(np.flatnonzero(setup.converging)[0])
    shares = []
    for i in range(10):
        r = run_trial(setup, trial_seed(sc.run.seed, i), record=True)
        assert r.k_arrival is not None and r.k_arrival <= 40
        shares.append(first_arrival_share_on_roads(setup, r, v))
    # after its arrival the converging vehicle stays on the roads, not the whole map
    # (roads are 2 of 56 rows and columns: 7 % of the map)
    assert np.mean(shares) > 0.85
    assert min(shares) > 0.7


def test_ppp_beats_random_on_table1():
    sc = prepare(paper_scenario("table1"), variant="ppp/1")
    n = 200
    found = {}
    for name in ("ppp", "random"):
        setup = build_setup(sc.override({"planner.name": name}))
        found[name] = sum(run_trial(setup, trial_seed(sc.run.seed, i)).found for i in range(n))
    assert found["ppp"] > found["random"] + 40, found


def test_same_seed_same_trial_and_T_on_the_clocks():
    sc = Scenario().override({"density.hmap_mode": "barrier", "run.max_steps": 100})
    setup = build_setup(sc)
    results = [run_trial(setup, trial_seed(3, i)) for i in range(30)]
    again = [run_trial(setup, trial_seed(3, i)) for i in range(30)]
    assert [r.record() for r in results] == [r.record() for r in again]
    found = [r for r in results if r.found]
    assert found, "some trial finds the target"
    for r in found:
        start = r.k_arrival if r.k_arrival is not None else r.k_detect  # found before arrival
        assert r.T == max(r.k_detect - start, 0)
        assert r.T < 100
    launch = build_setup(sc.override({"run.clock": "launch"}))
    for i in range(30):
        r = run_trial(launch, trial_seed(3, i))
        if r.found:
            assert r.T == r.k_detect
        else:
            assert r.steps == 100


def test_a_setups_later_trials_call_its_compiled_entries_and_run_the_same():
    """After a setup's first compiled trial its trials call the compiled entries directly (no
    type dispatch per call); they give the trials the dispatched calls give, and the entries
    go with the setup."""
    import gc

    from hmapsearch.sim import engine

    sc = Scenario().override({"density.hmap_mode": "barrier", "run.max_steps": 60})
    setup, fresh = build_setup(sc), build_setup(sc)
    key = (id(setup), True)
    first = [run_trial(setup, trial_seed(5, i), engine="compiled") for i in range(4)]
    assert key in engine._ENTRIES
    t = engine.Trial(setup, trial_seed(5, 0), engine="compiled")
    assert t._run_steps is engine._ENTRIES[key][1] is not engine.st.run_steps
    dispatched = [engine.Trial(fresh, trial_seed(5, i), engine="compiled") for i in range(4)]
    assert all(d._run_steps is engine.st.run_steps for d in dispatched)  # its first trials
    assert [r.record() for r in first] == [d.run().record() for d in dispatched]
    assert t.run().record() == first[0].record()
    del setup, t
    gc.collect()
    assert key not in engine._ENTRIES


def test_stop_on_detection_false_keeps_searching():
    sc = Scenario().override({"density.hmap_mode": "barrier", "run.max_steps": 60,
                              "run.stop_on_detection": False})
    setup = build_setup(sc)
    stop = build_setup(sc.override({"run.stop_on_detection": True}))
    for i in range(20):
        a = run_trial(setup, trial_seed(0, i))
        b = run_trial(stop, trial_seed(0, i))
        assert (a.found, a.T) == (b.found, b.T)
        if a.found:
            assert a.steps > b.steps


def test_static_targets_are_found_by_drive_search():
    sc = prepare(paper_scenario("fig4"))
    r = run_trial(build_setup(sc), trial_seed(sc.run.seed, 0))
    assert r.static_found == 2


def test_imperfect_sensor_finds_less_and_false_alarms_are_counted():
    base = Scenario().override({"density.hmap_mode": "barrier", "run.max_steps": 100,
                                "vehicles.converging": 2})
    perfect = build_setup(base)
    weak = build_setup(base.override({"vehicles.pd": 0.3, "vehicles.pfa": 0.01}))
    a = [run_trial(perfect, trial_seed(1, i)) for i in range(100)]
    b = [run_trial(weak, trial_seed(1, i)) for i in range(100)]
    assert sum(r.found for r in b) < sum(r.found for r in a)
    assert sum(r.false_alarms for r in b) > 0
    assert sum(r.false_alarms for r in a) == 0


def test_larger_footprint_and_absorbing_walls_run():
    sc = Scenario().override({"vehicles.footprint": 3, "density.boundary": "absorb",
                              "run.max_steps": 50})
    r = run_trial(build_setup(sc), 0, record=True)
    assert r.paths.shape[1] == 4


def test_last_known_off_the_map_is_named():
    with pytest.raises(HmapsearchError, match=r"density.last_known \[70.0, 3.0\] lies off the map"):
        build_setup(Scenario().override({"density.last_known": [70, 3]}))


def test_last_known_far_from_roads_is_named():
    with pytest.raises(HmapsearchError, match=r"\[2.5, 50.5\] lies on a cell with H = 0"):
        build_setup(Scenario().override({"density.last_known": [2.5, 50.5],
                                         "density.sigma0": 0.1}))


def test_trackers_see_the_same_trial_on_both_engines():
    from hmapsearch.sim import DensityTracker, DetectionTracker, PathTracker, Tracker

    class Counter(Tracker):
        def start(self, setup):
            self.steps, self.finished = 0, None

        def step(self, k, positions, target, density):
            assert k == self.steps
            self.steps += 1

        def finish(self, result):
            self.finished = result

    sc = Scenario().override({"density.hmap_mode": "barrier", "run.max_steps": 120,
                              "vehicles.converging": 2})
    setup = build_setup(sc)
    seen = {}
    for engine in ("compiled", "python"):
        tr = [PathTracker(), DensityTracker([0, 10, 50]), DetectionTracker(), Counter()]
        for i in range(10):
            r = run_trial(setup, trial_seed(4, i), engine=engine, trackers=tr)
            if r.found:
                break
        assert r.found, "a trial finds the target"
        paths, dens, det, cnt = tr
        assert cnt.steps == r.steps and cnt.finished is not None
        assert det.k == r.k_detect and det.vehicles is not None
        np.testing.assert_array_equal(det.position, r.target_path[r.k_detect])
        assert set(dens.snapshots) == {s for s in (0, 10, 50) if s < r.steps}
        for d in dens.snapshots.values():
            assert d.sum() == pytest.approx(1.0)
        seen[engine] = (paths.paths, dens.snapshots, det.k)
    np.testing.assert_array_equal(seen["compiled"][0], seen["python"][0])
    assert seen["compiled"][2] == seen["python"][2]
    for k, d in seen["compiled"][1].items():
        np.testing.assert_array_equal(d, seen["python"][1][k])


@pytest.mark.parametrize("engine", ["compiled", "python"])
def test_run_until_resumes_to_the_same_trial(engine):
    from hmapsearch.sim import Trial

    setup = build_setup(Scenario().override({"density.hmap_mode": "barrier",
                                             "run.max_steps": 150, "vehicles.converging": 2}))
    whole = run_trial(setup, trial_seed(5, 2), engine=engine, record=True)
    assert whole.steps > 41
    t = Trial(setup, trial_seed(5, 2), engine=engine)
    assert t.run_until(40) is False and t.k == 40
    assert t.density.sum() == pytest.approx(1.0)
    np.testing.assert_array_equal(t.positions, whole.paths[40])
    t.run_until(41)
    assert t.k == 41
    rest = t.run()
    assert rest.record() == whole.record()


def test_a_tracker_may_stop_the_trial():
    from hmapsearch.sim import Tracker

    class StopAt(Tracker):
        def step(self, k, positions, target, density):
            return k == 12

    setup = build_setup(Scenario().override({"run.max_steps": 150}))
    for engine in ("compiled", "python"):
        r = run_trial(setup, trial_seed(5, 2), engine=engine, trackers=[StopAt()])
        assert r.stopped and r.steps == 12 and len(r.paths) == 13


def test_the_reach_clock_is_the_same_for_every_planner():
    from hmapsearch.config.assemble import reach_step

    sc = Scenario().override({"run.clock": "reach", "run.max_steps": 60,
                              "run.stop_on_detection": False, "vehicles.converging": 1,
                              "density.hmap_mode": "barrier"})  # the loops other tests compile
    setups = {p: build_setup(sc.override({"planner.name": p})) for p in
              ("ppp", "lawnmower", "random")}
    k0 = {s.k0 for s in setups.values()}
    assert len(k0) == 1
    s = setups["ppp"]
    # corner starts on a 56 x 56 map, the junction near the centre: ~27 steps away, less the
    # arrival radius
    conv = s.starts[int(np.flatnonzero(s.converging)[0])]
    d = max(abs(conv.row - s.last_known_cell[0]), abs(conv.col - s.last_known_cell[1]))
    assert s.k0 == d - 1 == reach_step(s.starts, s.converging, s.last_known_cell, 1, 1)
    for p, st in setups.items():
        r = run_trial(st, trial_seed(3, 0))
        assert r.steps == s.k0 + 60, p  # one horizon for all
        if r.found:
            assert r.T == r.k_detect - s.k0


def test_a_planner_that_never_arrives_is_not_credited_t_zero():
    # the lawnmower sweeps the map strip by strip and need not pass the last-known cell
    for clock, zero_ok in (("arrival", True), ("reach", False)):
        sc = Scenario().override({"run.clock": clock, "planner.name": "lawnmower",
                                  "vehicles.converging": 3, "run.max_steps": 150})
        setup = build_setup(sc)
        ts = [r.T for r in (run_trial(setup, trial_seed(9, i)) for i in range(30)) if r.found]
        assert ts, "the lawnmower finds the target in some trials"
        if not zero_ok:
            assert min(ts) > 0


def test_the_trial_target_follows_target_motion():
    paths = {}
    for motion in ("road", "random-heading"):
        setup = build_setup(Scenario().override({"target.motion": motion, "map.width": 4,
                                                 "run.max_steps": 200,
                                                 "run.stop_on_detection": False}))
        for engine in ("compiled", "python"):
            r = run_trial(setup, trial_seed(1, 3), record=True, engine=engine)
            cells = np.floor(r.target_path).astype(int)
            assert (setup.hmap[cells[:, 1], cells[:, 0]] > 0).all()
            paths[motion, engine] = r.target_path
    np.testing.assert_array_equal(paths["road", "compiled"], paths["road", "python"])
    np.testing.assert_array_equal(paths["random-heading", "compiled"],
                                  paths["random-heading", "python"])
    assert not np.array_equal(paths["road", "compiled"], paths["random-heading", "compiled"])


def test_trial_particles_are_the_cloud_that_bins_to_the_density():
    from hmapsearch.config.catalog import resolve
    from hmapsearch.config.scenario import load_scenario
    from hmapsearch.sim.engine import Trial

    sc = load_scenario(resolve("particles/table2")).override({"density.particles": 500})
    t = Trial(build_setup(sc.resolve("road/ppp-ti-particles/1")), trial_seed(3, 0))
    t.run_until(40)
    xy, w = t.particles
    assert xy.shape == (500, 2) and w.shape == (500,)
    assert abs(w.sum() - 1.0) < 1e-12 and (w == 0).any()  # looks took weight away
    binned = np.zeros(t.density.shape)
    np.add.at(binned, (xy[:, 1].astype(int), xy[:, 0].astype(int)), w)
    np.testing.assert_allclose(binned, t.density, atol=1e-15)
    xy[:] = -1.0  # a copy: the trial's cloud stays
    assert (t.particles[0] >= 0).all()
    t.run_until(41)
    assert not np.array_equal(t.particles[0], xy)
    d = Trial(build_setup(sc.resolve("road/ppp-diffusion/1")), trial_seed(3, 0))
    assert d.particles is None


@pytest.mark.parametrize("seed", [-5, 2.5, True, "7"])
def test_a_seed_that_is_no_seed_is_one_line(seed):
    """NumPy's own error (``expected non-negative integer``) did not name the seed."""
    setup = build_setup(Scenario(name="seed").override({"map.n": 9, "run.max_steps": 3}))
    with pytest.raises(HmapsearchError, match=rf"^seed must be an integer >= 0, a SeedSequence "
                                              rf"or a Generator \(or None\), got {seed!r}$"):
        run_trial(setup, seed)
    assert run_trial(setup, 5) == run_trial(setup, np.int64(5))  # an integer is a seed
