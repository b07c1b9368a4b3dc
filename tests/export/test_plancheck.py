"""The .plan check: QGC's plan schema, the MAVLink command table, the mission's shape."""

import copy
import json

import pytest

from hmapsearch.export.plancheck import COMMANDS, check_document, run_check
from hmapsearch.export.qgc import plan_document

HOME = (25.70, 61.00, 80.0)
LEG = [(25.701, 61.001), (25.703, 61.001), (25.703, 61.003)]


def _doc(**kw):
    return plan_document(LEG, 40.0, HOME, speed=12.0, **kw)


@pytest.mark.parametrize("kw", [
    {}, {"finish": "land"}, {"vehicle": "fixedwing", "takeoff": (25.70, 61.004)},
    {"vehicle": "fixedwing", "finish": "land", "approach": (25.70, 60.997, 30.0, 70.0)},
    {"firmware": "ardupilot", "hold": 4.5},
])
def test_the_documents_this_package_writes_pass(kw):
    assert check_document(_doc(**kw)) == []


def _broken(edit, **kw):
    doc = copy.deepcopy(_doc(**kw))
    edit(doc["mission"]["items"], doc)
    return check_document(doc)


@pytest.mark.parametrize(("edit", "problem"), [
    (lambda it, d: it.pop(0), "item 1 must be MAV_CMD_NAV_TAKEOFF (22), got 16"),
    (lambda it, d: it.pop(), "the last item must be MAV_CMD_NAV_RETURN_TO_LAUNCH (20) or "
                             "MAV_CMD_NAV_LAND (21), got 16"),
    (lambda it, d: it[-1]["params"].__setitem__(0, 5.0),
     "item 5 (MAV_CMD_NAV_RETURN_TO_LAUNCH): param1 (empty) must be 0, got 5.0"),
    (lambda it, d: it[0]["params"].__setitem__(6, 0.0),
     "item 1 (MAV_CMD_NAV_TAKEOFF): param7 (altitude, m above home) must be > 0, got 0.0"),
    (lambda it, d: it[2]["params"].__setitem__(2, 20.0),
     "item 3 (MAV_CMD_NAV_WAYPOINT): param3 (pass radius, m (0: through the waypoint)) must "
     "be 0 (fly through), got 20.0"),
    (lambda it, d: it[2].__setitem__("frame", 0),
     "item 3 (MAV_CMD_NAV_WAYPOINT): frame 0 must be 3 (MAV_FRAME_GLOBAL_RELATIVE_ALT)"),
    (lambda it, d: it[1]["params"].__setitem__(4, 95.0),
     "item 2 (MAV_CMD_NAV_WAYPOINT): param5 (latitude, deg) must be -90..90, not 0, got 95.0"),
    (lambda it, d: it[1].__setitem__("Altitude", 50.0),
     "item 2 (MAV_CMD_NAV_WAYPOINT): Altitude must equal param7"),
    (lambda it, d: it[1].__setitem__("command", 17), "item 2: command 17 is not in the table"),
    (lambda it, d: it[3].__setitem__("doJumpId", 9), "item 4: doJumpId must be 4, got 9"),
    (lambda it, d: it.insert(2, copy.deepcopy(it[0])), "the mission must take off once"),
    (lambda it, d: it.insert(2, copy.deepcopy(it[-1])), "ends the mission before its last"),
    (lambda it, d: d.__setitem__("fileType", "Mission"), "fileType must be 'Plan'"),
    (lambda it, d: d["mission"].__setitem__("version", 1), "mission.version must be 2"),
    (lambda it, d: d["mission"].__setitem__("firmwareType", 99), "mission.firmwareType 99"),
    (lambda it, d: d["mission"].__setitem__("plannedHomePosition", [61.0, 25.7]),
     "mission.plannedHomePosition must be [lat, lon, alt AMSL]"),
    (lambda it, d: d.pop("rallyPoints"), "rallyPoints must be an object with version 2"),
])
def test_each_broken_rule_is_named(edit, problem):
    bad = _broken(edit)
    assert any(problem in line for line in bad), bad


def test_a_landing_away_from_home_and_a_fixed_wing_landing_without_its_sequence():
    def move(it, d):
        it[-1]["params"][4] += 0.001  # 111 m north
    bad = _broken(move, finish="land")
    assert any("the landing is 111.2 m from the home position" in b for b in bad), bad

    def bare(it, d):
        del it[-3:-1]
        for i, item in enumerate(it):
            item["doJumpId"] = i + 1
    bad = _broken(bare, vehicle="fixedwing", finish="land",
                  approach=(25.70, 60.997, 30.0, 70.0))
    assert bad == ["a fixed-wing landing must be DO_LAND_START (189), NAV_LOITER_TO_ALT (31), "
                   "NAV_LAND (21)"]


def test_the_command_table_is_mavlinks():
    """Ids, names and the empty parameters agree with MAVLink's common.xml (pymavlink)."""
    common = pytest.importorskip("pymavlink.dialects.v20.common")
    for cid, cmd in COMMANDS.items():
        entry = common.enums["MAV_CMD"][cid]
        assert entry.name == cmd.name
        for k, p in enumerate(cmd.params, start=1):
            theirs = entry.param.get(k, "Empty").strip().rstrip(".").lower()
            if theirs in ("empty", "reserved"):
                assert p.meaning == "empty" or not p.ok(1.0), (cmd.name, k)
            if p.meaning == "empty":
                assert theirs in ("empty", "reserved") or "ignored in commands" in theirs or (
                    "empty" in theirs), (cmd.name, k, theirs)
        for k, word in ((5, "latitude"), (6, "longitude")):
            if cmd.params[k - 1].meaning.startswith(word):
                assert word in entry.param[k].lower()
    for name, value in (("MAV_FRAME_MISSION", 2), ("MAV_FRAME_GLOBAL_RELATIVE_ALT", 3)):
        assert getattr(common, name) == value


def test_check_plan_command(tmp_path, capsys):
    good, bad = tmp_path / "good.plan", tmp_path / "bad.plan"
    good.write_text(json.dumps(_doc()))
    doc = _doc()
    doc["mission"]["items"].pop(0)
    bad.write_text(json.dumps(doc))
    assert run_check([good]) == 0
    assert "ok" in capsys.readouterr().out
    assert run_check([tmp_path]) == 1
    out = capsys.readouterr().out
    assert "FAIL" in out and "item 1 must be MAV_CMD_NAV_TAKEOFF" in out


def test_check_plan_from_the_command_line(tmp_path, capsys):
    from hmapsearch.cli.main import main

    good = tmp_path / "uav1.plan"
    good.write_text(json.dumps(_doc(vehicle="fixedwing", takeoff=(25.70, 61.004))))
    assert main(["check-plan", str(tmp_path)]) == 0
    assert "ok" in capsys.readouterr().out
    assert main(["check-plan", str(tmp_path / "missing.plan")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "does not exist" in err
    (tmp_path / "uav2.plan").write_text("{not json")
    assert main(["check-plan", str(tmp_path)]) == 1
    assert "FAIL" in capsys.readouterr().out
    # nested too deeply for the JSON reader: one problem of the file, the others still checked
    (tmp_path / "uav3.plan").write_text("[" * 100_000 + "]" * 100_000)
    assert main(["check-plan", str(tmp_path)]) == 1
    out = capsys.readouterr().out
    assert "FAIL" in out and "nested too deeply to read" in out and "ok   " in out
    assert main(["check-plan", "/dev/null"]) == 2
    assert "is not a regular file" in capsys.readouterr().err


def test_a_plan_file_too_large_to_parse_is_a_problem_of_that_file(tmp_path, monkeypatch,
                                                                  capsys):
    """Refused before it is read, with what it would need (34 bytes a byte); the other files
    are still checked."""
    good, big = tmp_path / "a.plan", tmp_path / "b.plan"
    good.write_text(json.dumps(_doc()))
    big.write_text(json.dumps(_doc()) + " " * 100_000)
    monkeypatch.setenv("HMAPSEARCH_MAX_MEMORY", "1M")
    assert run_check([tmp_path]) == 1
    out = capsys.readouterr().out
    assert "reading it (10" in out and "needs about 3.4 MB, more than the 1.0 MB" in out
    assert out.count("ok") == 1
