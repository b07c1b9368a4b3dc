import dataclasses
from pathlib import Path

import pytest

from hmapsearch.cli import keyref
from hmapsearch.config.scenario import KIND_ONLY, SECTIONS, MapConfig, scenario_from_dict
from hmapsearch.errors import HmapsearchError

ROOT = Path(__file__).resolve().parents[2]


def test_committed_reference_is_the_generated_one():
    committed = (ROOT / "docs" / "keys.md").read_text(encoding="utf-8")
    assert committed == keyref.generate(), "run `make keys` and commit docs/keys.md"
    assert "docs/keys.md" in (ROOT / "README.md").read_text(encoding="utf-8")


def test_every_key_has_a_unit_and_equation_entry_and_a_description():
    keys = {f"{s}.{f.name}" for s, cls in SECTIONS.items() for f in dataclasses.fields(cls)}
    assert keys == set(keyref.SCENARIO_META)
    assert set(KIND_ONLY) <= keys
    for cls in SECTIONS.values():
        assert set(keyref.attributes(cls)) >= {f.name for f in dataclasses.fields(cls)}
    text = keyref.generate()
    assert "| `speed_ms` | `float` | required | m/s |" in text
    assert "| `eps_rel` | `float` | `0.001` | 1 (times c) | eq. 13 | all |" in text


def test_a_key_without_a_description_fails_the_generation():
    @dataclasses.dataclass
    class Bad:
        """A config with an undocumented key.

        Attributes:
            a: documented.
        """

        a: int = 1
        b: int = 2

    with pytest.raises(KeyError, match="documents no attribute 'b'"):
        keyref.section_table("bad", Bad, lambda k, f: ("", ""))


@pytest.mark.parametrize(("data", "message"), [
    ({"map": {"kind": "cross", "angles": [0.0, 60.0, 120.0]}},
     "map.angles does not apply to map.kind = 'cross' (only to three_roads, road_network)"),
    ({"map": {"kind": "three_roads", "layers": "x.toml"}},
     "map.layers does not apply to map.kind = 'three_roads' (only to terrain)"),
    ({"map": {"kind": "cross"}, "target": {"start_radius": 2.0}},
     "target.start_radius does not apply to map.kind = 'cross' (only to array, terrain)"),
    ({"map": {"kind": "three_roads", "angles": [0.0, 45.0, 90.0]},
      "variants": [{"name": "a"}, {"name": "b", "set": {"map.kind": "cross"}}]},
     "map.angles does not apply to map.kind = 'cross' (variant 'b')"),
])
def test_keys_a_map_kind_does_not_read_are_refused(data, message):
    with pytest.raises(HmapsearchError) as err:
        scenario_from_dict(data)
    assert message in str(err.value)


def test_keys_of_the_kind_are_accepted():
    sc = scenario_from_dict({"map": {"kind": "three_roads", "n": 40, "angles": [0, 50, 100]}})
    assert sc.map.angles == (0.0, 50.0, 100.0)
    assert MapConfig().kind == "three_roads"
