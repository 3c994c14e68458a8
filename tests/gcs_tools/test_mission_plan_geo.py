"""QGroundControl .plan geoFence and rallyPoints sections and a null home altitude (gcs_tools/mission_plan.py)."""
import json
import math

import pytest

from gcs_tools.mission_model import M, MissionFileError
from gcs_tools.mission_plan import plan_dict, read_plan

PLAN = {
    "fileType": "Plan", "groundStation": "QGroundControl", "version": 1,
    "mission": {"version": 2, "firmwareType": 12, "vehicleType": 2, "cruiseSpeed": 15, "hoverSpeed": 5,
                "plannedHomePosition": [47.397742, 8.545594, None],
                "items": [{"type": "SimpleItem", "command": 22, "frame": 3, "autoContinue": True, "doJumpId": 1,
                           "params": [0, 0, 0, None, 47.397742, 8.545594, 10]},
                          {"type": "SimpleItem", "command": 16, "frame": 3, "autoContinue": True, "doJumpId": 2,
                           "params": [0, 0, 0, None, 47.3985, 8.5460, 10]}]},
    "geoFence": {"version": 2,
                 "polygons": [{"inclusion": True, "version": 1,
                               "polygon": [[47.396, 8.543], [47.400, 8.543], [47.400, 8.549], [47.396, 8.549]]},
                              {"inclusion": False, "version": 1,
                               "polygon": [[47.3990, 8.5440], [47.3995, 8.5440], [47.3995, 8.5445]]}],
                 "circles": [{"inclusion": False, "version": 1,
                              "circle": {"center": [47.3970, 8.5480], "radius": 25.5}}]},
    "rallyPoints": {"version": 2, "points": [[47.3990, 8.5470, 20], [47.3965, 8.5445, 15]]},
}


def read(doc):
    return read_plan("t.plan", json.dumps(doc))[0]


def test_the_fence_and_rally_sections_become_their_mission_types_as_mavsdk_imports_them():
    m = read(PLAN)
    assert len(m.items) == 2 and math.isnan(m.home[2]) and m.home[:2] == (47.397742, 8.545594)
    assert [it.command for it in m.fence] == [5001] * 4 + [5002] * 3 + [5004]
    assert [it.param1 for it in m.fence] == [4] * 4 + [3] * 3 + [25.5]
    assert {it.mission_type for it in m.fence} == {M.MAV_MISSION_TYPE_FENCE}
    assert [it.seq for it in m.fence] == list(range(8)) and m.fence[0].frame == M.MAV_FRAME_GLOBAL
    assert (m.fence[7].x, m.fence[7].y) == (473970000, 85480000)
    assert [(it.command, it.x, it.y, it.z, it.frame) for it in m.rally] == [
        (5100, 473990000, 85470000, 20.0, M.MAV_FRAME_GLOBAL_RELATIVE_ALT),
        (5100, 473965000, 85445000, 15.0, M.MAV_FRAME_GLOBAL_RELATIVE_ALT)]
    assert {it.mission_type for it in m.rally} == {M.MAV_MISSION_TYPE_RALLY}


def test_written_back_the_sections_and_the_null_home_altitude_are_the_same():
    doc = plan_dict(read(PLAN))
    assert doc["geoFence"]["polygons"] == [{k: v for k, v in p.items()} for p in PLAN["geoFence"]["polygons"]]
    assert doc["geoFence"]["circles"] == PLAN["geoFence"]["circles"]
    assert doc["rallyPoints"] == PLAN["rallyPoints"]
    assert doc["mission"]["plannedHomePosition"] == [47.397742, 8.545594, None]
    assert plan_dict(read(doc)) == doc


@pytest.mark.parametrize("patch, words", [
    (lambda d: d["geoFence"]["polygons"][0].update(polygon=[[47.0, 8.0], [47.1, 8.0]]),
     "geoFence.polygons[0]: polygon: 2 vertices, 3 or more needed"),
    (lambda d: d["geoFence"]["circles"][0]["circle"].update(radius=0), "radius: 0 m is not > 0"),
    (lambda d: d["geoFence"]["polygons"][1]["polygon"][2].__setitem__(0, 95.0), "geoFence.polygons[1].polygon[2]"),
    (lambda d: d["rallyPoints"]["points"][1].__setitem__(2, "high"), "rallyPoints.points[1]"),
    (lambda d: d["geoFence"]["polygons"][0].update(inclusion="yes"), "inclusion: 'yes' is not true/false"),
])
def test_a_bad_fence_or_rally_entry_is_refused_naming_where(patch, words):
    doc = json.loads(json.dumps(PLAN))
    patch(doc)
    with pytest.raises(MissionFileError) as err:
        read(doc)
    assert words in str(err.value)


def test_a_plan_without_the_sections_has_no_fence_and_no_rally():
    doc = {k: v for k, v in PLAN.items() if k not in ("geoFence", "rallyPoints")}
    m = read(doc)
    assert m.fence == [] and m.rally == []
