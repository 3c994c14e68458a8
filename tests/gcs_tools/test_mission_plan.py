"""QGroundControl .plan files: doJumpId mapped to seq, every bad item named by its JSON path
and field, ComplexItems refused, and a written file that is a QGC plan."""
import json
import math

import pytest

from gcs_tools.mission_files import read_mission
from gcs_tools.mission_model import M
from gcs_tools.mission_plan import write_plan
from tests.gcs_tools.mission_fixtures import DATA, HOME, error_of, write


def test_plan_reads_the_same_kind_of_items_and_maps_do_jump_ids():
    m = read_mission(DATA / "square.plan")
    assert m.home == HOME
    assert [it.command for it in m.items] == [22, 16, 16, 178, 16, 177, 20]
    assert m.items[2].x == -157938500 and m.items[2].y == -478277500 and m.items[2].z == 4.5
    assert m.items[5].command == M.MAV_CMD_DO_JUMP
    assert m.items[5].param1 == 2.0           # doJumpId 3 is seq 2
    assert m.items[3].param1 == 1.0           # DO_CHANGE_SPEED untouched
    assert math.isnan(m.items[0].param4)      # null is NaN


def test_plan_do_jump_follows_the_doJumpId_not_the_position(tmp_path):
    doc = json.loads((DATA / "square.plan").read_text())
    items = doc["mission"]["items"]
    for k, it in enumerate(items):
        it["doJumpId"] = 10 * (k + 1)
    items[5]["params"][0] = 50                # the fifth item
    m = read_mission(write(tmp_path, "ids.plan", json.dumps(doc)))
    assert m.items[5].param1 == 4.0


def plan_with(tmp_path, change):
    doc = json.loads((DATA / "square.plan").read_text())
    change(doc)
    return write(tmp_path, "mission.plan", json.dumps(doc, indent=1))


@pytest.mark.parametrize("change, expected", [
    (lambda d: d["mission"]["items"][2]["params"].__setitem__(4, 95.2),
     "mission.items[2]: latitude: 95.2 is outside [-90, 90]"),
    (lambda d: d["mission"]["items"][1]["params"].__setitem__(5, None),
     "mission.items[1]: longitude: nan is not a finite number"),
    (lambda d: d["mission"]["items"][1].__setitem__("command", 31337),
     "mission.items[1]: command: 31337 is not a known MAV_CMD"),
    (lambda d: d["mission"]["items"][1]["params"].pop(),
     "mission.items[1]: params: must be a list of 7 numbers (null for NaN)"),
    (lambda d: d["mission"]["items"][5]["params"].__setitem__(0, 42),
     "mission.items[5]: param1 (DO_JUMP target doJumpId): 42 is no item's doJumpId"),
    (lambda d: d["mission"]["items"][1].__setitem__("frame", "3"),
     "mission.items[1]: frame: '3' is not an integer"),
    (lambda d: d["mission"].__setitem__("plannedHomePosition", [-15.79, 200, 0]),
     "mission.plannedHomePosition: longitude: 200 is outside [-180, 180]"),
    (lambda d: d.__setitem__("fileType", "GeoFence"),
     "fileType: 'GeoFence' is not a QGroundControl mission plan (\"Plan\")"),
    (lambda d: d["mission"].__setitem__("version", 1),
     "mission: version: 1 is not supported (QGC writes 2)"),
])
def test_plan_errors_name_the_item_and_field(tmp_path, change, expected):
    path = plan_with(tmp_path, change)
    assert error_of(path) == f"{path}: {expected}"


def test_complex_item_is_refused_clearly():
    msg = error_of(DATA / "survey.plan")
    assert msg.startswith(f"{DATA / 'survey.plan'}: mission.items[1]: type: ComplexItem 'survey' is not supported")


def test_bad_json_names_the_line(tmp_path):
    path = write(tmp_path, "mission.plan", '{\n "fileType": "Plan",\n "mission": {,\n}')
    assert error_of(path).startswith(f"{path}:3: not valid JSON: ")


def test_written_plan_is_a_qgc_plan(tmp_path):
    write_plan(tmp_path / "out.plan", read_mission(DATA / "inspection.waypoints"))
    doc = json.loads((tmp_path / "out.plan").read_text())
    assert (doc["fileType"], doc["version"], doc["groundStation"]) == ("Plan", 1, "QGroundControl")
    mission = doc["mission"]
    assert (mission["version"], mission["firmwareType"], mission["vehicleType"]) == (2, 12, 2)
    assert mission["plannedHomePosition"] == list(HOME)
    assert mission["hoverSpeed"] > 0 and mission["cruiseSpeed"] > 0
    assert doc["geoFence"] == {"circles": [], "polygons": [], "version": 2}
    assert doc["rallyPoints"] == {"points": [], "version": 2}
    items = mission["items"]
    assert [it["doJumpId"] for it in items] == list(range(1, len(items) + 1))
    assert items[5]["command"] == M.MAV_CMD_DO_JUMP and items[5]["params"][0] == 2   # jumps to doJumpId 2
    assert items[0]["params"][3] is None                                           # NaN as QGC writes it
    assert items[0]["frame"] == 3
