"""The ground side of the mission protocol against a scripted vehicle: what it sends, how it
copes with loss and legacy requests, and how refusals read. No sockets, no wall clock: a
silent vehicle is one whose time_boot_ms moves on by 2 s with each recv() and no answer."""
import struct

import pytest

from gcs_tools.link import Link

from gcs_tools import mission_client as mc
from gcs_tools.mission_model import M, Mission, MissionFileError, diff_missions, make_item
from tests.gcs_tools.mission_fixtures import short_mission

GCS = (255, 190)
VEHICLE = (1, 1)


@pytest.fixture(autouse=True)
def no_minimum_wait(monkeypatch):
    """The fake vehicle's clock is the only one that moves here (the real minimum guards
    against a socket backlog, which a fake has not)."""
    monkeypatch.setattr(mc, "MIN_WAIT_S", 0.0)


class FakeMav:
    """Records what the ground station sends; hands each message to the vehicle script."""

    srcSystem, srcComponent = GCS

    def __init__(self, vehicle):
        self.vehicle, self.sent = vehicle, []

    def _out(self, kind, **fields):
        self.sent.append((kind, fields))
        self.vehicle.on(kind, fields)

    def mission_count_send(self, ts, tc, count, mission_type=0):
        self._out("COUNT", count=count, target=(ts, tc))

    def mission_request_list_send(self, ts, tc, mission_type=0):
        self._out("REQUEST_LIST")

    def mission_request_int_send(self, ts, tc, seq, mission_type=0):
        self._out("REQUEST_INT", seq=seq)

    def mission_ack_send(self, ts, tc, type, mission_type=0):
        self._out("ACK", type=type)

    def mission_clear_all_send(self, ts, tc, mission_type=0):
        self._out("CLEAR_ALL")

    def command_long_send(self, ts, tc, command, confirmation, *params):
        self._out("COMMAND", command=command, params=params)

    def send(self, msg):
        self._out(msg.get_type(), msg=msg)


class FakeLink:
    is_log = False

    def __init__(self, vehicle):
        self.target_system, self.target_component = VEHICLE
        self.last = {}
        self.vehicle_ms = 0
        self.vehicle = vehicle
        self.mav = FakeMav(vehicle)

    def recv(self, types=None, timeout_s=1.0):
        while self.vehicle.outbox:
            msg = self.vehicle.outbox.pop(0)
            if types is None or msg.get_type() in types:
                return msg
        # silence: the vehicle's clock moves on with nothing to say (what ends a wait at once)
        self.vehicle_ms += 2000
        tick = M.MAVLink_system_time_message(0, self.vehicle_ms)
        tick._header = M.MAVLink_header(tick.id, srcSystem=VEHICLE[0], srcComponent=VEHICLE[1])
        return tick

    def wait_heartbeat(self):
        raise AssertionError("target already known")


class Vehicle:
    """A PX4-like mission server; ``script`` hooks let a test drop, repeat or refuse."""

    def __init__(self, stored=(), capacity=100, legacy=False, drop=(), refuse_item=None, home=None,
                 give_up=0, forgetful=False):
        self.stored, self.capacity, self.legacy = list(stored), capacity, legacy
        self.drop = list(drop)              # kinds of incoming message to ignore once each, in order
        self.refuse_item = refuse_item
        self.outbox, self.upload_count, self.received = [], None, {}
        self.home = home
        self.give_up = give_up              # uploads to end with MISSION_ACK ERROR at item 1
        self.forgetful = forgetful          # a lost request ends the download (PX4's timeout, sped up)
        self.downloading = False

    def reply(self, msg):
        self.outbox.append(msg)

    def ack(self, code):
        self.reply(M.MAVLink_mission_ack_message(*GCS, code, 0))

    def request(self, seq):
        cls = M.MAVLink_mission_request_message if self.legacy else M.MAVLink_mission_request_int_message
        self.reply(cls(*GCS, seq, 0))

    def on(self, kind, f):
        if self.drop and self.drop[0] == kind:
            self.drop.pop(0)
            if self.forgetful:
                self.downloading = False
            return
        if kind == "COUNT":
            if f["count"] > self.capacity:
                self.reply(M.MAVLink_statustext_message(M.MAV_SEVERITY_WARNING,
                                                        b"Mission rejected: too many items"))
                return self.ack(M.MAV_MISSION_NO_SPACE)
            self.upload_count, self.received = f["count"], {}
            return self.request(0) if f["count"] else self.ack(M.MAV_MISSION_ACCEPTED)
        if kind == "MISSION_ITEM_INT":
            msg = f["msg"]
            if self.refuse_item == msg.seq:
                return self.ack(M.MAV_MISSION_INVALID_PARAM5_X)
            if msg.seq == 1 and self.give_up:
                self.give_up -= 1
                return self.ack(M.MAV_MISSION_ERROR)
            self.received[msg.seq] = msg
            if len(self.received) == self.upload_count:
                self.stored = [self.received[k] for k in range(self.upload_count)]
                return self.ack(M.MAV_MISSION_ACCEPTED)
            return self.request(msg.seq + 1)
        if kind == "REQUEST_LIST":
            self.downloading = True
            return self.reply(M.MAVLink_mission_count_message(*GCS, len(self.stored), 0))
        if kind == "REQUEST_INT":
            if self.forgetful and not self.downloading:
                return
            it = self.stored[f["seq"]]
            return self.reply(M.MAVLink_mission_item_int_message(
                *GCS, it.seq, it.frame, it.command, 0, it.autocontinue, it.param1, it.param2, it.param3,
                it.param4, it.x, it.y, it.z, 0))
        if kind == "CLEAR_ALL":
            self.stored = []
            return self.ack(M.MAV_MISSION_ACCEPTED)
        if kind == "COMMAND" and self.home is not None:
            lat, lon, alt = self.home
            self.reply(M.MAVLink_home_position_message(lat, lon, alt, 0, 0, 0, [1, 0, 0, 0], 0, 0, 0))


def sent_kinds(link):
    return [k for k, _ in link.mav.sent]


def test_upload_answers_each_request_and_reports_progress():
    v = Vehicle()
    link, seen = FakeLink(v), []
    mc.upload(link, short_mission(3), progress=lambda d, n: seen.append((d, n)))
    assert sent_kinds(link) == ["COUNT", "MISSION_ITEM_INT", "MISSION_ITEM_INT", "MISSION_ITEM_INT"]
    assert [m.seq for m in v.stored] == [0, 1, 2]
    assert [m.current for m in v.stored] == [1, 0, 0]                     # QGC marks the first current
    assert all((m.target_system, m.target_component) == VEHICLE for m in v.stored)
    assert seen[-1] == (3, 3) and seen[0] == (1, 3)


def test_legacy_mission_request_is_answered_with_mission_item_int():
    v = Vehicle(legacy=True)
    link = FakeLink(v)
    mc.upload(link, short_mission(2))
    assert sent_kinds(link).count("MISSION_ITEM_INT") == 2 and len(v.stored) == 2


def test_lost_count_and_lost_item_are_sent_again():
    v = Vehicle(drop=["COUNT", "MISSION_ITEM_INT"])
    link = FakeLink(v)
    mc.upload(link, short_mission(3))
    assert sent_kinds(link) == ["COUNT", "COUNT", "MISSION_ITEM_INT", "MISSION_ITEM_INT",
                                "MISSION_ITEM_INT", "MISSION_ITEM_INT"]
    assert [m.seq for m in v.stored] == [0, 1, 2]


def test_re_requests_do_not_count_twice_in_progress():
    v = Vehicle()
    link, seen = FakeLink(v), []
    original = v.request
    v.request = lambda seq: (original(seq), original(seq))    # every request arrives twice
    mc.upload(link, short_mission(3), progress=lambda d, n: seen.append(d))
    assert seen == sorted(seen) and seen[-1] == 3 and max(seen.count(d) for d in (1, 2)) == 1


def test_silent_vehicle_gives_up_after_the_retries():
    v = Vehicle(drop=["COUNT"] * 99)
    link = FakeLink(v)
    with pytest.raises(mc.MissionTransferError, match="no answer to the MISSION_COUNT"):
        mc.upload(link, short_mission(2))
    assert sent_kinds(link) == ["COUNT"] * (mc.MAX_RETRIES + 1)


def test_no_space_is_a_readable_refusal_with_the_vehicle_reason():
    v = Vehicle(capacity=17)
    link = FakeLink(v)
    with pytest.raises(mc.MissionTransferError) as exc:
        mc.upload(link, short_mission(30))
    assert str(exc.value) == ("vehicle refused the mission: MAV_MISSION_NO_SPACE "
                              "(Mission rejected: too many items)")
    assert sent_kinds(link) == ["COUNT"]


def test_refused_item_is_named():
    v = Vehicle(refuse_item=1)
    with pytest.raises(mc.MissionTransferError,
                       match=r"refused the mission at item 1 \(NAV_WAYPOINT\): MAV_MISSION_INVALID_PARAM5_X"):
        mc.upload(FakeLink(v), short_mission(3))
    assert v.stored == []


def test_a_bad_mission_sends_nothing():
    v = Vehicle()
    link = FakeLink(v)
    bad = Mission([make_item(0, M.MAV_CMD_NAV_WAYPOINT, 95.0, 0, 5)])
    with pytest.raises(MissionFileError, match="latitude"):
        mc.upload(link, bad)
    assert link.mav.sent == []


def test_a_tlog_cannot_be_uploaded_to():
    link = FakeLink(Vehicle())
    link.is_log = True
    with pytest.raises(mc.MissionTransferError, match=r"\.tlog"):
        mc.upload(link, short_mission(2))


def test_download_retries_a_lost_item_acks_and_takes_home_position():
    v = Vehicle(stored=short_mission(3).items, drop=["REQUEST_INT"], home=(-157939000, -478828000, 1172078))
    link, seen = FakeLink(v), []
    got = mc.download(link, progress=lambda d, n: seen.append((d, n)))
    assert diff_missions(got, short_mission(3)) == []
    assert sent_kinds(link)[:4] == ["REQUEST_LIST", "REQUEST_INT", "REQUEST_LIST", "REQUEST_INT"]
    assert ("ACK", {"type": M.MAV_MISSION_ACCEPTED}) in link.mav.sent
    assert got.home == (-15.7939, -47.8828, 1172.078)
    assert seen == [(1, 3), (2, 3), (3, 3)]


def test_download_reopens_a_transfer_the_vehicle_dropped():
    v = Vehicle(stored=short_mission(3).items, drop=["REQUEST_INT"], forgetful=True)
    assert diff_missions(mc.download(FakeLink(v)), short_mission(3)) == []


def test_download_notices_the_mission_changing_under_it():
    v = Vehicle(stored=short_mission(3).items, drop=["REQUEST_INT"])
    original = v.on

    def on(kind, f):
        if kind == "REQUEST_LIST" and v.stored and len(v.stored) == 3 and v.drop == []:
            v.stored = v.stored[:2]               # someone else uploaded meanwhile
        original(kind, f)
    v.on = on
    with pytest.raises(mc.MissionTransferError, match=r"changed during the download \(3 items, now 2\)"):
        mc.download(FakeLink(v))


def test_upload_starts_over_when_the_vehicle_gives_up():
    v = Vehicle(give_up=1)
    link = FakeLink(v)
    mc.upload(link, short_mission(3))
    assert sent_kinds(link).count("COUNT") == 2 and [m.seq for m in v.stored] == [0, 1, 2]


def test_upload_stops_when_the_vehicle_keeps_giving_up():
    v = Vehicle(give_up=99)
    with pytest.raises(mc.MissionTransferError, match=r"at item 1 \(NAV_WAYPOINT\): MAV_MISSION_ERROR"):
        mc.upload(FakeLink(v), short_mission(3))
    assert v.give_up == 99 - mc.UPLOAD_ATTEMPTS


def test_download_without_home_position_has_no_home():
    got = mc.download(FakeLink(Vehicle(stored=short_mission(2).items)))
    assert got.home is None and len(got.items) == 2


def test_clear_empties_the_vehicle():
    v = Vehicle(stored=short_mission(2).items)
    mc.clear(FakeLink(v))
    assert v.stored == []


# ---------------------------------------------------------------------------- from a .tlog
def write_tlog(path, frames):
    """A .tlog of (sysid, compid, message) frames, 1 ms apart (UNIX-us stamp, then the packet)."""
    t_us = 1_700_000_000_000_000
    with open(path, "wb") as f:
        for sysid, compid, msg in frames:
            f.write(struct.pack(">Q", t_us) + msg.pack(M.MAVLink(None, srcSystem=sysid, srcComponent=compid)))
            t_us += 1000


def vehicle(msg):
    return (*VEHICLE, msg)


def gcs(msg):
    return (*GCS, msg)


HEARTBEAT = M.MAVLink_heartbeat_message(M.MAV_TYPE_QUADROTOR, M.MAV_AUTOPILOT_PX4, 0, 0, M.MAV_STATE_STANDBY, 3)


def upload_frames(items, final=M.MAV_MISSION_ACCEPTED):
    frames = [gcs(M.MAVLink_mission_count_message(*VEHICLE, len(items), 0))]
    for it in items:
        frames.append(vehicle(M.MAVLink_mission_request_int_message(*GCS, it.seq, 0)))
        frames.append(gcs(mc._addressed(it, *VEHICLE, 0)))
    return frames + [vehicle(M.MAVLink_mission_ack_message(*GCS, final, 0))]


def test_a_tlog_gives_the_last_mission_it_saw_complete(tmp_path):
    flown, refused = short_mission(3), short_mission(5)
    frames = [vehicle(HEARTBEAT)] + upload_frames(flown.items)
    frames += upload_frames(refused.items[:2], final=M.MAV_MISSION_NO_SPACE)      # never in force
    frames += [vehicle(M.MAVLink_home_position_message(-157939000, -478828000, 1172078, 0, 0, 0,
                                                       [1, 0, 0, 0], 0, 0, 0))]
    write_tlog(tmp_path / "flight.tlog", frames)
    link = Link.open(str(tmp_path / "flight.tlog"))
    link.wait_heartbeat()
    got = mc.download(link)
    assert diff_missions(got, flown) == []
    assert got.home == (-15.7939, -47.8828, 1172.078)


def test_a_tlog_download_by_another_station_and_a_clear(tmp_path):
    stored = short_mission(2)
    frames = [vehicle(HEARTBEAT), gcs(M.MAVLink_mission_request_list_message(*VEHICLE, 0)),
              vehicle(M.MAVLink_mission_count_message(*GCS, 2, 0))]
    for it in stored.items:
        frames.append(vehicle(mc._addressed(it, *GCS, 0)))
    frames.append(gcs(M.MAVLink_mission_ack_message(*VEHICLE, M.MAV_MISSION_ACCEPTED, 0)))
    write_tlog(tmp_path / "a.tlog", frames)
    link = Link.open(str(tmp_path / "a.tlog"))
    link.wait_heartbeat()
    assert diff_missions(mc.download(link), stored) == []

    frames += [gcs(M.MAVLink_mission_clear_all_message(*VEHICLE, 0)),
               vehicle(M.MAVLink_mission_ack_message(*GCS, M.MAV_MISSION_ACCEPTED, 0))]
    write_tlog(tmp_path / "b.tlog", frames)
    link = Link.open(str(tmp_path / "b.tlog"))
    link.wait_heartbeat()
    assert mc.download(link).items == []


def test_a_tlog_without_a_whole_mission_says_so(tmp_path):
    write_tlog(tmp_path / "c.tlog", [vehicle(HEARTBEAT)] + upload_frames(short_mission(3).items)[:-2])
    link = Link.open(str(tmp_path / "c.tlog"))
    link.wait_heartbeat()
    with pytest.raises(mc.MissionTransferError, match="no complete mission transfer"):
        mc.download(link)


def test_upload_returns_what_the_vehicle_says_of_the_mission_after_accepting_it():
    v = Vehicle()
    original = v.on

    def on(kind, f):
        if kind == "COUNT":                      # something unrelated, before the mission is in
            v.reply(M.MAVLink_statustext_message(M.MAV_SEVERITY_WARNING, b"Low battery"))
        original(kind, f)
        if v.outbox and v.outbox[-1].get_type() == "MISSION_ACK":
            v.reply(M.MAVLink_statustext_message(M.MAV_SEVERITY_CRITICAL,
                                                 b"Mission rejected: first waypoint too far away"))
    v.on = on
    warnings = mc.upload(FakeLink(v), short_mission(2))
    assert warnings == ["Mission rejected: first waypoint too far away"]
