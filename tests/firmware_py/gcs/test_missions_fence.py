"""Fence and rally points over the mission protocol (gcs/missions.py, gcs/mission_geo.py): upload,
download, clear, refusals with their MAV_MISSION_RESULT and STATUSTEXT, storage across a reboot,
and the hand-over to navigation (the breach failsafe's fence, RTL's rally points)."""
import math

import pytest

from firmware_py.gcs.mission_geo import fence_status
from firmware_py.gcs.missions import MissionService
from firmware_py.hal.storage import MemoryStorage
from firmware_py.navigation.commander import Commander
from firmware_py.storage.boards import BOARDS
from firmware_py.storage.eeprom import Eeprom
from firmware_py.storage.mission_store import DatamanStore, EepromMissionStore
from quadsitl_common.mavlink_udp import mavlink as M
from tests.firmware_py.gcs.test_missions import LAT, LON, Vehicle, one, plan
from tests.firmware_py.navigation.helpers import FakeParams

FENCE, RALLY = M.MAV_MISSION_TYPE_FENCE, M.MAV_MISSION_TYPE_RALLY
POLY_IN, POLY_EX = M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION, M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION
CIRC_IN, CIRC_EX = M.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION, M.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION


def geo(codec, seq, command, lat, lon, p1=0.0, alt=0.0, kind=FENCE, frame=M.MAV_FRAME_GLOBAL):
    return codec.mission_item_int_encode(1, 1, seq, frame, command, 0, 1, p1, 0, 0, 0,
                                         round(lat * 1e7), round(lon * 1e7), alt, kind)


def fence_plan(c):
    """A square inclusion polygon ~220 m across, an exclusion circle of 20 m inside it."""
    d = 1e-3
    square = [(LAT - d, LON - d), (LAT + d, LON - d), (LAT + d, LON + d), (LAT - d, LON + d)]
    items = [geo(c, i, POLY_IN, lat, lon, 4) for i, (lat, lon) in enumerate(square)]
    return items + [geo(c, 4, CIRC_EX, LAT + 5e-4, LON, 20.0)]


def rally_plan(c):
    return [geo(c, i, M.MAV_CMD_NAV_RALLY_POINT, LAT + 8e-4, LON + 1e-4 * i, alt=15.0, kind=RALLY,
                frame=M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT) for i in range(2)]


def download(v, kind):
    out = v.exchange(v.client.mission_request_list_encode(1, 1, kind))
    count = one(out, "MISSION_COUNT")
    assert count.mission_type == kind
    items = [one(v.exchange(v.client.mission_request_int_encode(1, 1, seq, kind)), "MISSION_ITEM_INT")
             for seq in range(count.count)]
    v.exchange(v.client.mission_ack_encode(1, 1, M.MAV_MISSION_ACCEPTED, kind))
    return items


def wire(m):
    return (m.seq, m.frame, m.command, m.param1, m.param2, m.param3, m.param4, m.x, m.y, m.z, m.mission_type)


def test_fence_and_rally_upload_download_identical_and_the_mission_untouched():
    v = Vehicle()
    assert v.upload(plan(v)).type == M.MAV_MISSION_ACCEPTED
    fence, rally = fence_plan(v.client), rally_plan(v.client)
    ack = v.upload(fence, FENCE)
    assert (ack.type, ack.mission_type) == (M.MAV_MISSION_ACCEPTED, FENCE)
    ack = v.upload(rally, RALLY)
    assert (ack.type, ack.mission_type) == (M.MAV_MISSION_ACCEPTED, RALLY)
    assert [wire(m) for m in download(v, FENCE)] == [wire(m) for m in fence]
    assert [wire(m) for m in download(v, RALLY)] == [wire(m) for m in rally]
    assert len(v.download()) == 5
    # handed to navigation: the breach failsafe's fence, RTL's rally points
    assert [z.kind for z in v.nav.failsafes.fence.zones] == ["inclusion polygon", "exclusion circle"]
    assert [rp.seq for rp in v.nav._rtl.rally] == [0, 1] and v.nav._rtl.rally[0].relative
    assert fence_status(v.nav) == (True, False)


def test_fence_and_rally_survive_a_reboot_on_both_boards():
    v = Vehicle()
    v.upload(fence_plan(v.client), FENCE)
    v.upload(rally_plan(v.client), RALLY)
    nav = Commander(FakeParams(), lambda sev, text: None)
    again = MissionService(DatamanStore(v.storage.reboot(), capacity=50), nav, system_id=1)
    assert len(again.geo[FENCE]) == 5 and len(again.geo[RALLY]) == 2 and nav.failsafes.fence.loaded
    storage = MemoryStorage(BOARDS["mega2560"].storage_bytes)
    ee = Eeprom(storage, "mega2560")
    ee.format()
    v = Vehicle(EepromMissionStore(ee))
    assert v.upload(fence_plan(v.client), FENCE).type == M.MAV_MISSION_ACCEPTED
    ee = Eeprom(storage.reboot(), "mega2560")
    ee.mount(lambda: None)
    assert len(MissionService(EepromMissionStore(ee), nav, system_id=1).geo[FENCE]) == 5


def test_a_fence_that_does_not_fit_beside_the_mission_is_no_space_naming_the_room():
    storage = MemoryStorage(BOARDS["mega2560"].storage_bytes)
    ee = Eeprom(storage, "mega2560")
    ee.format()
    v = Vehicle(EepromMissionStore(ee))
    assert v.upload(plan(v, 12)).type == M.MAV_MISSION_ACCEPTED
    ack = one(v.exchange(v.client.mission_count_encode(1, 1, 5, FENCE)), "MISSION_ACK")
    assert (ack.type, ack.mission_type) == (M.MAV_MISSION_NO_SPACE, FENCE)
    assert "Fence rejected: 5 fence items, the mega2560 holds 3 beside what is stored" in v.texts
    ack = one(v.exchange(v.client.mission_count_encode(1, 1, 33, RALLY)), "MISSION_ACK")
    assert ack.type == M.MAV_MISSION_NO_SPACE


def bad_fences(c):
    good = fence_plan(c)
    return [
        (good[:3], M.MAV_MISSION_INVALID_PARAM1, "item 0 polygon of 4 vertices but 3 items left"),
        ([geo(c, i, POLY_IN, LAT + 1e-4 * i, LON, 2) for i in range(2)], M.MAV_MISSION_INVALID_PARAM1,
         "item 0 polygon of 2 vertices"),
        (good[:2] + [geo(c, 2, POLY_EX, LAT, LON, 4), geo(c, 3, POLY_EX, LAT, LON, 4)],
         M.MAV_MISSION_INVALID_PARAM1, "item 2 vertex of a 4-vertex polygon from item 0 has command 5002"),
        ([geo(c, 0, CIRC_IN, LAT, LON, 0.0)], M.MAV_MISSION_INVALID_PARAM1, "item 0 circle radius 0 m"),
        ([geo(c, 0, CIRC_IN, LAT, LON, math.nan)], M.MAV_MISSION_INVALID_PARAM1, "circle radius nan"),
        ([c.mission_item_int_encode(1, 1, 0, 0, CIRC_IN, 0, 1, 5, 0, 0, 0, 95 * 10**7, 0, 0, FENCE)],
         M.MAV_MISSION_INVALID_PARAM5_X, "item 0 latitude 95 outside +-90"),
        ([geo(c, 0, M.MAV_CMD_NAV_WAYPOINT, LAT, LON)], M.MAV_MISSION_UNSUPPORTED,
         "item 0 command 16 is not a fence item"),
        ([geo(c, 0, CIRC_IN, LAT, LON, 5.0, frame=M.MAV_FRAME_LOCAL_NED)], M.MAV_MISSION_UNSUPPORTED_FRAME,
         "item 0 frame 1 not supported"),
    ]


@pytest.mark.parametrize("case", range(8))
def test_a_bad_fence_is_refused_with_its_result_code_and_a_text_naming_the_item(case):
    v = Vehicle()
    v.upload(fence_plan(v.client), FENCE)
    items, code, words = bad_fences(v.client)[case]
    ack = v.upload(items, FENCE)
    assert (ack.type, ack.mission_type) == (code, FENCE)
    assert any(t.startswith("Mission rejected: ") and words in t for t in v.texts), v.texts
    assert len(download(v, FENCE)) == 5                   # the old fence kept


def test_a_bad_rally_point_is_refused_and_nan_altitude_named():
    v = Vehicle()
    items = [geo(v.client, 0, M.MAV_CMD_NAV_RALLY_POINT, LAT, LON, alt=math.nan, kind=RALLY)]
    ack = v.upload(items, RALLY)
    assert (ack.type, ack.mission_type) == (M.MAV_MISSION_INVALID_PARAM7, RALLY)
    assert any("item 0 altitude nan m" in t for t in v.texts)
    ack = v.upload([geo(v.client, 0, CIRC_IN, LAT, LON, 5.0, kind=RALLY)], RALLY)
    assert ack.type == M.MAV_MISSION_UNSUPPORTED


def test_clear_all_clears_one_type_or_all_three():
    v = Vehicle()
    v.upload(plan(v))
    v.upload(fence_plan(v.client), FENCE)
    v.upload(rally_plan(v.client), RALLY)
    ack = one(v.exchange(v.client.mission_clear_all_encode(1, 1, FENCE)), "MISSION_ACK")
    assert (ack.type, ack.mission_type) == (M.MAV_MISSION_ACCEPTED, FENCE)
    assert download(v, FENCE) == [] and len(download(v, RALLY)) == 2 and len(v.download()) == 5
    assert not v.nav.failsafes.fence.loaded
    one(v.exchange(v.client.mission_clear_all_encode(1, 1, M.MAV_MISSION_TYPE_ALL)), "MISSION_ACK")
    assert download(v, RALLY) == [] and v.download() == [] and v.nav._rtl.rally == ()
    assert DatamanStore(v.storage.reboot(), capacity=50).load().rally == ()


def test_an_empty_fence_upload_clears_it():
    v = Vehicle()
    v.upload(fence_plan(v.client), FENCE)
    ack = one(v.exchange(v.client.mission_count_encode(1, 1, 0, FENCE)), "MISSION_ACK")
    assert (ack.type, ack.mission_type) == (M.MAV_MISSION_ACCEPTED, FENCE)
    assert download(v, FENCE) == []
