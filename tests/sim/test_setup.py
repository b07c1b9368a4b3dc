"""The bundles the compiled loop reads have one type whatever the file's spelling: an integer
where a float is meant (``target.speed = 0``, ``vehicles.pd = 1``) used to compile the whole
trial loop again for that type, minutes without a message, in every worker."""

import numba
import numpy as np
import pytest

from hmapsearch.config.assemble import build_setup
from hmapsearch.config.scenario import scenario_from_dict

# every float key a scenario may spell as an integer, the float spelling and the integer one
FLOAT_KEYS = {
    "target": {"speed": (0.0, 0), "start_radius": (2.0, 2)},
    "vehicles": {"pd": (1.0, 1), "pfa": (0.0, 0)},
    "density": {"sigma": (1.0, 1), "dt": (1.0, 1), "sigma0": (1.0, 1), "eps_rel": (1.0, 1),
                "speed": ([0.0, 1.0], [0, 1])},
}
MAP_KEYS = {"c": (1.0, 1), "width": (2.0, 2)}


def _scenario(tmp_path, spelling: int, kind: str, **sections):
    data = {sec: {k: v[spelling] for k, v in keys.items()} for sec, keys in FLOAT_KEYS.items()}
    if kind == "array":
        arr = np.ones((6, 5), dtype=np.float32 if spelling else np.float64)
        np.save(tmp_path / "h.npy", np.asfortranarray(arr) if spelling else arr)
        data["map"] = {"kind": "array", "file": "h.npy"}
    else:
        data["target"].pop("start_radius")
        data["map"] = {"kind": kind, "n": 12, **{k: v[spelling] for k, v in MAP_KEYS.items()}}
    data["run"] = {"max_steps": 5}
    for sec, keys in sections.items():
        data.setdefault(sec, {}).update(keys)
    return scenario_from_dict(data, base_dir=str(tmp_path))


@pytest.mark.parametrize("kind", ["cross", "three_roads", "array"])
@pytest.mark.parametrize("model", ["diffusion", "particles"])
def test_integer_spellings_give_the_float_spellings_types(tmp_path, kind, model):
    types = []
    for spelling in (0, 1):
        sc = _scenario(tmp_path, spelling, kind, density={"model": model})
        setup = build_setup(sc)
        assert setup.planner_kind is not None
        types.append([numba.typeof(setup.params_for(c)) for c in (False, True)])
        assert type(setup.speed) is float and type(setup.pd) is float
    assert types[0] == types[1]


def test_a_setup_made_by_hand_is_typed_too(tmp_path):
    setup = build_setup(_scenario(tmp_path, 0, "cross"))
    hand = setup.replace(speed=0, pd=1, pfa=0, footprint=np.int32(1), roads=np.bool_(True),
                         p0=np.asfortranarray(setup.p0))
    assert numba.typeof(hand.params_for(True)) == numba.typeof(setup.params_for(True))
    assert np.array_equal(hand.p0, setup.p0)
    assert type(hand.speed) is float and type(hand.footprint) is int


def test_the_setup_holds_each_value_once_in_its_bundles(tmp_path):
    """The view reads the bundles the compiled loop reads: no second copy to drift from them,
    and a value replaced by name reaches the bundle and what is derived from it."""
    setup = build_setup(_scenario(tmp_path, 0, "cross"))
    p = setup.params
    assert setup.converging is p.sensing.conv and setup.p0 is p.start.p0
    assert setup.hmap is setup.hmap_obj.values
    wider = setup.replace(pd=0.5, p0=2 * setup.p0)
    assert wider.params.sensing.pd == 0.5 and wider.density_params() is not p.density
    np.testing.assert_array_equal(wider.initial_search_map(), 2 * setup.initial_search_map())
    assert setup.params.sensing.pd == 1.0  # the setup itself is unchanged
    with pytest.raises(TypeError, match="no value named nope"):
        setup.replace(nope=1)


@pytest.mark.parametrize("name", ["nsub", "max_steps", "cap"])
def test_a_setup_whose_loops_would_not_run_is_refused(tmp_path, name):
    from hmapsearch.errors import HmapsearchError

    setup = build_setup(_scenario(tmp_path, 0, "cross"))
    with pytest.raises(HmapsearchError, match=rf"a trial setup's {name} must be >= 1, got 0"):
        setup.replace(**{name: 0})
