"""The mission protocol, driven through GcsServices with pymavlink messages, a fake link and a fake clock."""
import math

import pytest

from firmware_py.gcs.mission_checks import SUPPORTED_COMMANDS
from firmware_py.gcs.missions import MAX_TRIES, RETRY_TIMEOUT_US, UINT16_MAX, MissionService
from firmware_py.gcs.services import GcsServices
from firmware_py.navigation.commander import Commander
from firmware_py.navigation.mission_commands import COMMANDS, DO_COMMANDS, POSITION_COMMANDS
from firmware_py.hal.storage import MemoryStorage
from firmware_py.storage.boards import BOARDS
from firmware_py.storage.eeprom import Eeprom
from firmware_py.storage.mission_store import DatamanStore, EepromMissionStore, dataman_bytes
from quadsitl_common.mavlink_udp import mavlink as M, new_codec, parse_datagram
from tests.firmware_py.gcs.fakes import FakeClock, FakeLink, FakeView, param_store
from tests.firmware_py.navigation.helpers import FakeParams

TICK_US = 2500                                   # one 400 Hz firmware tick
LAT, LON = -15.7939, -47.8828


class Vehicle:
    """A MissionService inside GcsServices (as the firmware builds it), handing its missions to a
    Commander on the ground (``nav``), and a client codec."""

    def __init__(self, store=None):
        self.storage = MemoryStorage(dataman_bytes(50))
        self.store = store or DatamanStore(self.storage, capacity=50)
        self.clock, self.link, self.texts = FakeClock(t_us=0), FakeLink(), []
        self.nav = Commander(FakeParams(), lambda sev, text: self.texts.append(text))
        self.missions = MissionService(self.store, self.nav, system_id=1,
                                       notify=lambda sev, text: self.texts.append(text))
        self.gcs = GcsServices([self.link], system_id=1, params=param_store(), commander=self.nav,
                               view=FakeView(), clock=self.clock, missions=self.missions)
        self.gcs.links[0].intervals_us = {}      # no telemetry streams in these tests
        self.client = new_codec(255, 190)
        self.rx = new_codec(255, 190)
        self.tick()                              # the boot-time MISSION_CURRENT

    def send(self, msg, codec=None):
        self.link.inbox.append(msg.pack(codec or self.client))

    def tick(self, dt_us=TICK_US, keep=("MISSION_CURRENT", "STATUSTEXT")):
        """Advance the clock one step, run the services; the mission replies (not `keep` types)."""
        self.clock.t_us += dt_us
        self.link.sent.clear()
        self.gcs.update()
        out = [m for d in self.link.sent for m in parse_datagram(self.rx, d)[0]]
        self.all = out
        return [m for m in out if m.get_type() not in keep]

    def exchange(self, msg):
        self.send(msg)
        return self.tick()

    def upload(self, items, mission_type=M.MAV_MISSION_TYPE_MISSION):
        """A well-behaved client: answer every request, return the final MISSION_ACK."""
        out = self.exchange(self.client.mission_count_encode(1, 1, len(items), mission_type))
        for _ in range(10 * len(items) + 10):
            for m in out:
                if m.get_type() == "MISSION_ACK":
                    return m
                if m.get_type() == "MISSION_REQUEST_INT":
                    self.send(items[m.seq])
            out = self.tick()
        raise AssertionError("upload never ended")

    def download(self):
        out = self.exchange(self.client.mission_request_list_encode(1, 1))
        count = one(out, "MISSION_COUNT").count
        items = []
        for seq in range(count):
            items.append(one(self.exchange(self.client.mission_request_int_encode(1, 1, seq)),
                             "MISSION_ITEM_INT"))
        self.exchange(self.client.mission_ack_encode(1, 1, M.MAV_MISSION_ACCEPTED))
        return items


def one(msgs, kind):
    found = [m for m in msgs if m.get_type() == kind]
    assert len(found) == 1, f"expected one {kind}, got {[m.get_type() for m in msgs]}"
    return found[0]


def wp(codec, seq, lat=LAT, lon=LON, alt=10.0, command=M.MAV_CMD_NAV_WAYPOINT,
       frame=M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, params=(0.0, 2.0, 0.0, math.nan), current=0):
    return codec.mission_item_int_encode(1, 1, seq, frame, command, current, 1, *params,
                                         round(lat * 1e7), round(lon * 1e7), alt)


def plan(v, n=5):
    """Takeoff, waypoints, a jump back, a speed change, RTL: the commands we support."""
    c = v.client
    items = [wp(c, 0, alt=5.0, command=M.MAV_CMD_NAV_TAKEOFF, params=(0, 0, 0, math.nan))]
    items += [wp(c, i, lat=LAT + 1e-4 * i, alt=5.0 + i) for i in range(1, n - 2)]
    items.append(c.mission_item_int_encode(1, 1, n - 2, M.MAV_FRAME_MISSION, M.MAV_CMD_DO_CHANGE_SPEED,
                                           0, 1, 1, 3.0, -1, 0, 0, 0, 0))
    items.append(c.mission_item_int_encode(1, 1, n - 1, M.MAV_FRAME_MISSION,
                                           M.MAV_CMD_NAV_RETURN_TO_LAUNCH, 0, 1, 0, 0, 0, 0, 0, 0, 0))
    return items


def fields(m):
    return (m.seq, m.frame, m.command, m.autocontinue, m.x, m.y,
            *(round(v, 6) if math.isfinite(v) else "nan" for v in (m.param1, m.param2, m.param3,
                                                                     m.param4, m.z)))


# ---------------------------------------------------------------------------- upload / download
def test_an_uploaded_mission_downloads_identical_and_reaches_the_navigator():
    v = Vehicle()
    items = plan(v, 6)
    ack = v.upload(items)
    assert ack.type == M.MAV_MISSION_ACCEPTED and ack.target_system == 255
    assert [fields(m) for m in v.download()] == [fields(m) for m in items]
    mission = v.missions.mission
    assert v.nav.mission.items is mission and len(mission) == 6      # navigation flies what was stored
    assert mission[2].x == pytest.approx(LAT + 2e-4) and mission[2].y == pytest.approx(LON)
    assert mission[2].z == 7.0 and mission[2].params[1] == 2.0 and math.isnan(mission[2].params[3])
    assert mission[4].command == M.MAV_CMD_DO_CHANGE_SPEED and mission[4].params[1] == 3.0


def test_the_mission_survives_a_reboot_of_the_store():
    v = Vehicle()
    v.upload(plan(v))
    rebooted = Vehicle(DatamanStore(v.storage.reboot(), capacity=50))
    assert [fields(m) for m in rebooted.download()] == [fields(m) for m in plan(v)]


def test_a_legacy_mission_request_is_answered_with_a_float_mission_item_as_px4_does():
    """A pymavlink script doing waypoint_request_send(i) waits for MISSION_ITEM."""
    v = Vehicle()
    v.upload(plan(v))
    v.exchange(v.client.mission_request_list_encode(1, 1))
    item = one(v.exchange(v.client.mission_request_encode(1, 1, 1)), "MISSION_ITEM")
    assert item.seq == 1 and item.x == pytest.approx(LAT + 1e-4, abs=1e-6)
    assert item.frame == M.MAV_FRAME_GLOBAL_RELATIVE_ALT                 # the float frame of _INT 6
    item = one(v.exchange(v.client.mission_request_int_encode(1, 1, 1)), "MISSION_ITEM_INT")
    assert item.x == round((LAT + 1e-4) * 1e7)


def test_a_legacy_float_mission_item_is_accepted_and_stored_as_degE7():
    v = Vehicle()
    c = v.client
    item = c.mission_item_encode(1, 1, 0, M.MAV_FRAME_GLOBAL_RELATIVE_ALT, M.MAV_CMD_NAV_WAYPOINT, 0, 1,
                                 0, 0, 0, 0, LAT, LON, 12.0)
    assert v.upload([item]).type == M.MAV_MISSION_ACCEPTED
    assert v.missions.mission[0].x == pytest.approx(LAT, abs=1e-6)      # float32 on the wire


def test_a_count_of_zero_clears_the_mission():
    v = Vehicle()
    v.upload(plan(v))
    assert v.upload([]).type == M.MAV_MISSION_ACCEPTED
    assert v.missions.mission == () and v.download() == []


# ---------------------------------------------------------------------------- lossy links
def test_an_unanswered_request_is_repeated_every_250_ms_five_times_then_error_and_the_old_mission_kept():
    v = Vehicle()
    v.upload(plan(v))
    old = v.missions.mission
    first = one(v.exchange(v.client.mission_count_encode(1, 1, 3)), "MISSION_REQUEST_INT")
    assert first.seq == 0
    times = [v.clock.t_us]
    while True:
        out = v.tick()
        if out:
            times.append(v.clock.t_us)
            if out[0].get_type() == "MISSION_ACK":
                break
            assert one(out, "MISSION_REQUEST_INT").seq == 0
    assert out[0].type == M.MAV_MISSION_ERROR
    assert len(times) == MAX_TRIES + 1                 # five requests, then the ACK
    gaps = [b - a for a, b in zip(times, times[1:])]
    assert all(RETRY_TIMEOUT_US <= g < RETRY_TIMEOUT_US + TICK_US for g in gaps)
    assert v.missions.mission == old
    assert any("timed out at item 0; old mission kept" in t for t in v.texts)


def test_progress_resets_the_retry_count():
    v = Vehicle()
    items = plan(v)
    v.exchange(v.client.mission_count_encode(1, 1, len(items)))
    for seq, item in enumerate(items):
        for _ in range(int(3 * RETRY_TIMEOUT_US / TICK_US)):     # each item late by three retries
            v.tick()
        out = v.exchange(item)
    assert one(out, "MISSION_ACK").type == M.MAV_MISSION_ACCEPTED


def test_an_item_out_of_sequence_gets_the_expected_one_requested_again_and_duplicates_are_ignored():
    v = Vehicle()
    items = plan(v)
    v.exchange(v.client.mission_count_encode(1, 1, len(items)))
    assert one(v.exchange(items[0]), "MISSION_REQUEST_INT").seq == 1
    assert one(v.exchange(items[3]), "MISSION_REQUEST_INT").seq == 1      # skipped ahead: ask again
    assert v.exchange(items[0]) == []                                     # duplicate: ignored
    for item in items[1:]:
        out = v.exchange(item)
    assert one(out, "MISSION_ACK").type == M.MAV_MISSION_ACCEPTED
    assert [fields(m) for m in v.download()] == [fields(m) for m in items]


def test_a_repeated_count_repeats_the_request_and_a_repeated_last_item_repeats_the_ack():
    v = Vehicle()
    items = plan(v)
    count = v.client.mission_count_encode(1, 1, len(items))
    v.exchange(count)
    v.exchange(items[0])
    assert one(v.exchange(count), "MISSION_REQUEST_INT").seq == 1         # our request was lost
    for item in items[1:]:
        v.exchange(item)
    assert one(v.exchange(items[-1]), "MISSION_ACK").type == M.MAV_MISSION_ACCEPTED   # ACK was lost
    assert v.exchange(items[1]) == []                                     # stale duplicate


def test_the_old_mission_is_kept_while_an_upload_is_under_way_and_when_it_fails():
    v = Vehicle()
    v.upload(plan(v))
    old = v.missions.mission
    v.exchange(v.client.mission_count_encode(1, 1, 4))
    v.exchange(wp(v.client, 0, lat=1.0))
    assert v.missions.mission == old
    ack = one(v.exchange(wp(v.client, 1, lat=95.0)), "MISSION_ACK")
    assert ack.type == M.MAV_MISSION_INVALID_PARAM5_X
    assert v.missions.mission == old
    assert [fields(m) for m in v.download()] == [fields(m) for m in plan(v)]


def test_a_cancelled_upload_keeps_the_old_mission():
    v = Vehicle()
    v.upload(plan(v))
    v.exchange(v.client.mission_count_encode(1, 1, 4))
    v.exchange(v.client.mission_ack_encode(1, 1, M.MAV_MISSION_OPERATION_CANCELLED))
    assert len(v.missions.mission) == 5
    assert v.tick(RETRY_TIMEOUT_US) == []                  # no more requests: the upload is over
    assert "Mission upload cancelled; old mission kept" in v.texts


# ---------------------------------------------------------------------------- ACK codes
GLOBAL_FRAMES = [M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, M.MAV_FRAME_GLOBAL_INT,
                 M.MAV_FRAME_GLOBAL_RELATIVE_ALT, M.MAV_FRAME_GLOBAL]


@pytest.mark.parametrize("frame", GLOBAL_FRAMES)
@pytest.mark.parametrize("lat, lon, alt, code", [
    (90.5, LON, 10.0, M.MAV_MISSION_INVALID_PARAM5_X),
    (-91.0, LON, 10.0, M.MAV_MISSION_INVALID_PARAM5_X),
    (LAT, 180.5, 10.0, M.MAV_MISSION_INVALID_PARAM6_Y),
    (LAT, LON, 20_000.0, M.MAV_MISSION_INVALID_PARAM7),
    (LAT, LON, math.nan, M.MAV_MISSION_INVALID_PARAM7),
    (LAT, LON, -2000.0, M.MAV_MISSION_INVALID_PARAM7),
])
def test_bad_coordinates_are_refused_with_the_param_that_is_wrong(frame, lat, lon, alt, code):
    v = Vehicle()
    ack = v.upload([wp(v.client, 0, lat=lat, lon=lon, alt=alt, frame=frame)])
    assert ack.type == code
    assert v.missions.mission == ()
    assert any(t.startswith("Mission rejected: item 0") for t in v.texts)


@pytest.mark.parametrize("x, y, z, code", [
    (math.nan, LON, 10.0, M.MAV_MISSION_INVALID_PARAM5_X),
    (LAT, math.nan, 10.0, M.MAV_MISSION_INVALID_PARAM6_Y),
    (math.inf, LON, 10.0, M.MAV_MISSION_INVALID_PARAM5_X),
])
def test_nan_where_a_position_is_required_is_refused(x, y, z, code):
    v = Vehicle()
    item = v.client.mission_item_encode(1, 1, 0, M.MAV_FRAME_GLOBAL_RELATIVE_ALT, M.MAV_CMD_NAV_WAYPOINT,
                                        0, 1, 0, 0, 0, 0, x, y, z)
    assert v.upload([item]).type == code


@pytest.mark.parametrize("north, east, down, code", [
    (10.0, 5.0, -3.0, M.MAV_MISSION_ACCEPTED),
    (150_000.0, 0.0, -3.0, M.MAV_MISSION_INVALID_PARAM5_X),
    (0.0, -150_000.0, -3.0, M.MAV_MISSION_INVALID_PARAM6_Y),
    (0.0, 0.0, -50_000.0, M.MAV_MISSION_INVALID_PARAM7),
])
def test_local_ned_items_are_checked_in_metres(north, east, down, code):
    v = Vehicle()
    item = v.client.mission_item_int_encode(1, 1, 0, M.MAV_FRAME_LOCAL_NED, M.MAV_CMD_NAV_WAYPOINT, 0, 1,
                                            0, 0, 0, 0, round(north * 1e4), round(east * 1e4), down)
    assert v.upload([item]).type == code
    if code == M.MAV_MISSION_ACCEPTED:
        it = v.missions.mission[0]
        assert (it.x, it.y, it.z) == pytest.approx((10.0, 5.0, -3.0))


@pytest.mark.parametrize("frame", [M.MAV_FRAME_BODY_FRD, M.MAV_FRAME_LOCAL_ENU, M.MAV_FRAME_GLOBAL_TERRAIN_ALT])
def test_a_frame_we_cannot_fly_is_unsupported_frame(frame):
    v = Vehicle()
    assert v.upload([wp(v.client, 0, frame=frame)]).type == M.MAV_MISSION_UNSUPPORTED_FRAME


def test_a_waypoint_in_the_mission_frame_has_no_position_and_is_unsupported_frame():
    v = Vehicle()
    assert v.upload([wp(v.client, 0, frame=M.MAV_FRAME_MISSION)]).type == M.MAV_MISSION_UNSUPPORTED_FRAME


@pytest.mark.parametrize("command", [M.MAV_CMD_NAV_VTOL_TAKEOFF, M.MAV_CMD_DO_MOUNT_CONTROL, 31337])
def test_a_command_we_cannot_execute_is_unsupported(command):
    v = Vehicle()
    ack = v.upload([wp(v.client, 0), wp(v.client, 1, command=command)])
    assert ack.type == M.MAV_MISSION_UNSUPPORTED
    assert any(f"command {command} not supported" in t for t in v.texts)


@pytest.mark.parametrize("command", [M.MAV_CMD_NAV_WAYPOINT, M.MAV_CMD_NAV_LOITER_UNLIM,
                                     M.MAV_CMD_NAV_LOITER_TIME, M.MAV_CMD_NAV_LAND, M.MAV_CMD_NAV_TAKEOFF,
                                     M.MAV_CMD_NAV_LOITER_TURNS, M.MAV_CMD_NAV_LOITER_TO_ALT,
                                     M.MAV_CMD_DO_SET_ROI_LOCATION])
def test_every_position_command_we_fly_is_accepted(command):
    v = Vehicle()
    assert v.upload([wp(v.client, 0, command=command)]).type == M.MAV_MISSION_ACCEPTED


@pytest.mark.parametrize("command, params", [
    (M.MAV_CMD_NAV_DELAY, (5.0, -1, -1, -1)), (M.MAV_CMD_DO_SET_SERVO, (5, 1500, 0, 0)),
    (M.MAV_CMD_DO_SET_ROI_NONE, (0, 0, 0, 0)), (M.MAV_CMD_DO_SET_ROI, (0, 0, 0, 0)),
    (M.MAV_CMD_IMAGE_START_CAPTURE, (0, 2.0, 10, 0)), (M.MAV_CMD_IMAGE_STOP_CAPTURE, (0, 0, 0, 0)),
])
def test_the_commands_survey_and_inspection_plans_use_are_accepted(command, params):
    """QGC surveys (IMAGE_START_CAPTURE, ROI) and hand-written plans (NAV_DELAY, DO_SET_SERVO)."""
    v = Vehicle()
    item = wp(v.client, 1, command=command, frame=M.MAV_FRAME_MISSION, params=params, lat=0.0, lon=0.0, alt=0.0)
    assert v.upload([wp(v.client, 0), item]).type == M.MAV_MISSION_ACCEPTED


@pytest.mark.parametrize("command, params, code", [
    (M.MAV_CMD_NAV_DELAY, (-1, 12, 30, 0), M.MAV_MISSION_INVALID_PARAM1),          # until a time of day
    (M.MAV_CMD_DO_SET_ROI, (1, 0, 0, 0), M.MAV_MISSION_INVALID_PARAM1),            # ROI of the next waypoint
    (M.MAV_CMD_IMAGE_START_CAPTURE, (0, -2.0, 10, 0), M.MAV_MISSION_INVALID_PARAM2),
])
def test_what_those_commands_cannot_do_here_is_refused_naming_the_param(command, params, code):
    v = Vehicle()
    item = wp(v.client, 1, command=command, frame=M.MAV_FRAME_MISSION, params=params, lat=0.0, lon=0.0, alt=0.0)
    assert v.upload([wp(v.client, 0), item]).type == code


def test_a_jump_to_an_item_that_does_not_exist_is_invalid_param1():
    v = Vehicle()
    jump = v.client.mission_item_int_encode(1, 1, 1, M.MAV_FRAME_MISSION, M.MAV_CMD_DO_JUMP, 0, 1,
                                            7, 2, 0, 0, 0, 0, 0)
    assert v.upload([wp(v.client, 0), jump]).type == M.MAV_MISSION_INVALID_PARAM1


def test_an_item_beyond_the_announced_count_is_invalid_sequence():
    v = Vehicle()
    v.exchange(v.client.mission_count_encode(1, 1, 2))
    assert one(v.exchange(wp(v.client, 5)), "MISSION_ACK").type == M.MAV_MISSION_INVALID_SEQUENCE


def test_a_download_request_beyond_the_count_is_invalid_sequence():
    v = Vehicle()
    v.upload(plan(v))
    v.exchange(v.client.mission_request_list_encode(1, 1))
    ack = one(v.exchange(v.client.mission_request_int_encode(1, 1, 9)), "MISSION_ACK")
    assert ack.type == M.MAV_MISSION_INVALID_SEQUENCE


def test_more_items_than_the_mega2560_holds_is_no_space_naming_the_limit():
    eeprom = Eeprom(MemoryStorage(BOARDS["mega2560"].storage_bytes), "mega2560")
    eeprom.format()
    v = Vehicle(EepromMissionStore(eeprom))
    ack = one(v.exchange(v.client.mission_count_encode(1, 1, 40)), "MISSION_ACK")
    assert ack.type == M.MAV_MISSION_NO_SPACE
    assert "Mission rejected: 40 items, the mega2560 holds 15" in v.texts
    assert v.upload([wp(v.client, i) for i in range(15)]).type == M.MAV_MISSION_ACCEPTED


def test_a_second_client_is_refused_while_an_upload_is_under_way():
    v = Vehicle()
    other = new_codec(245, 190)                            # MAVSDK's default ids
    v.exchange(v.client.mission_count_encode(1, 1, 3))
    v.send(other.mission_count_encode(1, 1, 2), other)
    ack = one(v.tick(), "MISSION_ACK")
    assert ack.type == M.MAV_MISSION_ERROR and ack.target_system == 245


def test_messages_for_another_vehicle_are_ignored():
    v = Vehicle()
    assert v.exchange(v.client.mission_count_encode(7, 1, 3)) == []
    assert v.exchange(v.client.mission_request_list_encode(1, 99)) == []


# ---------------------------------------------------------------------------- fence, rally, clear
@pytest.mark.parametrize("kind", [M.MAV_MISSION_TYPE_FENCE, M.MAV_MISSION_TYPE_RALLY])
def test_fence_and_rally_uploads_are_unsupported_where_the_store_keeps_missions_only(kind):
    # (the board stores keep all three: tests/firmware_py/gcs/test_missions_fence.py)
    class MissionOnly:
        board, capacity = "pixhawk", 50

        def __init__(self):
            self.items = ()

        def load(self):
            from firmware_py.storage.mission_store import LoadReport
            return LoadReport(self.items, "ok")

        def save(self, items):
            self.items = tuple(items)

    v = Vehicle(MissionOnly())
    v.upload(plan(v))
    ack = one(v.exchange(v.client.mission_count_encode(1, 1, 4, kind)), "MISSION_ACK")
    assert (ack.type, ack.mission_type) == (M.MAV_MISSION_UNSUPPORTED, kind)
    count = one(v.exchange(v.client.mission_request_list_encode(1, 1, kind)), "MISSION_COUNT")
    assert (count.count, count.mission_type) == (0, kind)
    ack = one(v.exchange(v.client.mission_clear_all_encode(1, 1, kind)), "MISSION_ACK")
    assert (ack.type, ack.mission_type) == (M.MAV_MISSION_ACCEPTED, kind)
    assert len(v.missions.mission) == 5                    # the mission itself untouched


def test_clear_all_empties_the_mission_and_the_store():
    v = Vehicle()
    v.upload(plan(v))
    ack = one(v.exchange(v.client.mission_clear_all_encode(1, 1)), "MISSION_ACK")
    assert ack.type == M.MAV_MISSION_ACCEPTED
    assert v.missions.mission == () and DatamanStore(v.storage.reboot(), capacity=50).load().items == ()
    assert one(v.exchange(v.client.mission_request_list_encode(1, 1)), "MISSION_COUNT").count == 0


# ---------------------------------------------------------------------------- current / reached
def current_msgs(v):
    return [m for m in v.all if m.get_type() == "MISSION_CURRENT"]


def test_set_current_is_answered_with_mission_current_and_tells_the_navigator():
    v = Vehicle()
    v.upload(plan(v))
    v.exchange(v.client.mission_set_current_encode(1, 1, 3))
    assert [m.seq for m in current_msgs(v)] == [3]
    assert v.missions.current == 3 and v.nav.mission.current == 3
    v.exchange(v.client.mission_set_current_encode(1, 1, 42))
    assert [m.seq for m in current_msgs(v)] == [3]
    assert "Mission item 42 not in list (5 items)" in v.texts


def test_mission_current_is_broadcast_at_1_hz_with_total_and_state():
    v = Vehicle()
    seen = []
    for _ in range(int(3e6 / TICK_US)):
        v.tick()
        seen += [(v.clock.t_us, m) for m in current_msgs(v)]
    assert len(seen) == 3
    assert seen[0][1].total == 65535 and seen[0][1].mission_state == M.MISSION_STATE_NO_MISSION
    v.upload(plan(v))
    for _ in range(int(1e6 / TICK_US)):
        v.tick()
        seen += [m for m in current_msgs(v)]
    last = seen[-1]
    assert (last.total, last.mission_state) == (5, M.MISSION_STATE_NOT_STARTED)


def test_the_navigator_moves_current_and_announces_items_reached():
    v = Vehicle()
    v.upload(plan(v))
    assert v.nav.mission.set_current(2) and not v.nav.mission.set_current(5)
    v.nav.mission.reach(1, v.clock.t_us)
    v.tick()
    assert [m.seq for m in current_msgs(v)] == [2]
    assert [m.seq for m in v.all if m.get_type() == "MISSION_ITEM_REACHED"] == [1]
    reached = 0
    for _ in range(int(15e6 / TICK_US)):                    # repeated ten times with MISSION_CURRENT
        v.tick()
        reached += sum(m.get_type() == "MISSION_ITEM_REACHED" for m in v.all)
    assert reached == 10


def test_a_corrupt_store_is_reported_and_the_vehicle_starts_without_a_mission():
    v = Vehicle()
    v.upload(plan(v))
    storage = v.storage.reboot()
    for off in (0, dataman_bytes(50) // 2):
        storage.write_block(off + 30, b"garbage")
    rebooted = Vehicle(DatamanStore(storage, capacity=50))
    assert rebooted.missions.mission == ()
    assert "Stored mission corrupt" in rebooted.missions.load_problem


def test_the_upload_validator_accepts_exactly_the_commands_the_table_flies():
    assert SUPPORTED_COMMANDS == set(COMMANDS)
    assert all(COMMANDS[c][1] is None for c in DO_COMMANDS)                 # a DO_ item is done when started
    assert POSITION_COMMANDS <= set(COMMANDS) - DO_COMMANDS


def test_mission_current_carries_navigations_state_and_mode_and_its_reaches():
    v = Vehicle()
    v.upload(plan(v))
    v.nav.mission.set_state(3, in_mission=True)              # what the navigator writes when it flies
    v.tick(1_000_000)
    last = current_msgs(v)[-1]
    assert (last.mission_state, last.mission_mode) == (3, 1)
    v.nav.mission.reach(0, v.clock.t_us)
    v.tick()
    assert [m.seq for m in v.all if m.get_type() == "MISSION_ITEM_REACHED"] == [0]


# ---------------------------------------------------------------------------- partners
def test_a_strangers_unfinished_upload_does_not_block_another_gcs_download():
    v = Vehicle()
    assert v.upload(plan(v)).type == M.MAV_MISSION_ACCEPTED
    stranger = new_codec(66, 1)
    v.send(stranger.mission_count_encode(1, 1, 3), stranger)      # starts, never sends an item
    v.tick()
    out = v.exchange(v.client.mission_request_list_encode(1, 1))
    assert one(out, "MISSION_COUNT").count == 5                     # the download is served at once
    item = one(v.exchange(v.client.mission_request_int_encode(1, 1, 2)), "MISSION_ITEM_INT")
    assert item.seq == 2


def test_a_second_upload_during_an_upload_is_refused_to_its_sender_as_px4():
    v = Vehicle()
    first = new_codec(66, 1)
    v.send(first.mission_count_encode(1, 1, 3), first)
    v.tick()
    out = v.exchange(v.client.mission_count_encode(1, 1, 2))
    ack_ = one(out, "MISSION_ACK")
    assert (ack_.type, ack_.target_system, ack_.target_component) == (M.MAV_MISSION_ERROR, 255, 190)


def test_two_gcs_download_at_once_each_its_snapshot():
    v = Vehicle()
    v.upload(plan(v))
    other = new_codec(66, 1)
    v.send(other.mission_request_list_encode(1, 1), other)
    assert one(v.tick(), "MISSION_COUNT").count == 5
    assert one(v.exchange(v.client.mission_request_list_encode(1, 1)), "MISSION_COUNT").count == 5
    for seq in range(5):
        for codec in (other, v.client):
            v.send(codec.mission_request_int_encode(1, 1, seq), codec)
            item = one(v.tick(), "MISSION_ITEM_INT")
            assert (item.seq, item.target_system) == (seq, codec.srcSystem)


def test_a_mission_stored_by_one_gcs_is_announced_to_every_link_by_mission_current():
    v = Vehicle()
    v.upload(plan(v, n=4))
    v.tick()
    currents = [m for m in v.all if m.get_type() == "MISSION_CURRENT"]
    assert currents == [] or currents[-1].total == 4
    v.upload(plan(v, n=4))                                          # the same upload: no news to wait for
    v.exchange(v.client.mission_clear_all_encode(1, 1))
    currents = [m for m in v.all if m.get_type() == "MISSION_CURRENT"]
    assert currents and currents[-1].total == UINT16_MAX
