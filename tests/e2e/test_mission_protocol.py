"""The mission protocol over the firmware's real UDP GCS link (the vehicle in process): a QGC WPL 110 file uploaded with pymavlink,
downloaded back, kept across a firmware restart, and uploaded through a lossy UDP proxy."""
import random
import select
import socket
import threading
import time

import pytest
from pymavlink import mavwp

from tests.ground_station import M, GroundStation
from tests.conftest import free_udp_port
from tests.e2e.sitl_run import InProcessSitl as Sitl

# seq current frame command p1 p2 p3 p4 lat lon alt autocontinue: an inspection pass along the bike path
WPL = """QGC WPL 110
0\t1\t3\t22\t0\t0\t0\tnan\t-15.7939000\t-47.8828000\t5.000000\t1
1\t0\t3\t16\t0\t1.5\t0\tnan\t-15.7938100\t-47.8827200\t5.000000\t1
2\t0\t3\t16\t2\t1.5\t0\t90\t-15.7937200\t-47.8826400\t6.000000\t1
3\t0\t2\t178\t1\t3\t-1\t0\t0\t0\t0\t1
4\t0\t3\t16\t0\t1.5\t0\tnan\t-15.7936300\t-47.8825600\t6.500000\t1
5\t0\t3\t19\t5\t0\t0\t0\t-15.7935400\t-47.8824800\t7.000000\t1
6\t0\t3\t16\t0\t1.5\t0\tnan\t-15.7934500\t-47.8824000\t7.000000\t1
7\t0\t3\t16\t0\t1.5\t0\tnan\t-15.7933600\t-47.8823200\t6.000000\t1
8\t0\t2\t177\t1\t1\t0\t0\t0\t0\t0\t1
9\t0\t2\t20\t0\t0\t0\t0\t0\t0\t0\t1
"""
GLOBAL = {M.MAV_FRAME_GLOBAL, M.MAV_FRAME_GLOBAL_RELATIVE_ALT, M.MAV_FRAME_GLOBAL_INT,
          M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT}


def load_wpl(tmp_path):
    path = tmp_path / "inspection.waypoints"
    path.write_text(WPL)
    loader = mavwp.MAVWPLoader()
    assert loader.load(str(path)) == 10
    return [loader.wp(i) for i in range(loader.count())]


def to_int(wp, target):
    """MISSION_ITEM (floats, as MAVWPLoader reads the file) -> MISSION_ITEM_INT, as QGC sends it."""
    scale = 1e7 if wp.frame in GLOBAL else 1.0
    return M.MAVLink_mission_item_int_message(target, M.MAV_COMP_ID_AUTOPILOT1, wp.seq, wp.frame, wp.command,
                                              wp.current, wp.autocontinue, wp.param1, wp.param2, wp.param3,
                                              wp.param4, round(wp.x * scale), round(wp.y * scale), wp.z)


def key(m):
    """What must survive the round trip, in file units (NaN made comparable)."""
    scale = 1e-7 if m.get_type() == "MISSION_ITEM_INT" and m.frame in GLOBAL else 1.0
    nums = (m.param1, m.param2, m.param3, m.param4, m.z)
    return (m.seq, m.frame, m.command, m.autocontinue, round(m.x * scale, 7), round(m.y * scale, 7),
            *(round(v, 4) if v == v else "nan" for v in nums))


def recv(conn, types, target, timeout_s):
    msg = conn.recv_match(type=types, blocking=True, timeout=timeout_s)
    if msg is not None and msg.get_srcSystem() == target and getattr(msg, "target_system", 255) == 255:
        return msg
    return None


def upload(conn, target, items, timeout_s=60.0, silence_s=0.3):
    """A client that copes with loss, as QGC: answer every request; send MISSION_COUNT again when the
    vehicle is silent or gave up (MISSION_ACK not ACCEPTED). Returns the number of COUNTs sent."""
    counts, deadline = 0, time.monotonic() + timeout_s
    last = 0.0
    while time.monotonic() < deadline:
        if time.monotonic() - last > silence_s:
            conn.mav.mission_count_send(target, M.MAV_COMP_ID_AUTOPILOT1, len(items))
            counts, last = counts + 1, time.monotonic()
        msg = recv(conn, ["MISSION_REQUEST_INT", "MISSION_ACK"], target, 0.05)
        if msg is None:
            continue
        if msg.get_type() == "MISSION_ACK":
            if msg.type == M.MAV_MISSION_ACCEPTED:
                return counts
            last = 0.0                         # the vehicle gave up: start over
            continue
        last = time.monotonic()
        conn.mav.send(items[msg.seq])
    raise TimeoutError(f"upload not accepted after {counts} MISSION_COUNTs")


def download(conn, target, timeout_s=60.0, silence_s=0.3, retries=3):
    """Request the list, then each missing item until all are in; re-ask after silence, and
    start over with MISSION_REQUEST_LIST after `retries` silent re-asks."""
    deadline = time.monotonic() + timeout_s
    count, items, last, silent = None, {}, 0.0, 0
    while time.monotonic() < deadline:
        if time.monotonic() - last > silence_s:
            silent += 1
            if silent > retries:
                count, items, silent = None, {}, 0
            if count is None:
                conn.mav.mission_request_list_send(target, M.MAV_COMP_ID_AUTOPILOT1)
            else:
                conn.mav.mission_request_int_send(target, M.MAV_COMP_ID_AUTOPILOT1,
                                                  min(set(range(count)) - set(items)))
            last = time.monotonic()
        msg = recv(conn, ["MISSION_COUNT", "MISSION_ITEM_INT"], target, 0.05)
        if msg is None:
            continue
        if msg.get_type() == "MISSION_COUNT" and count is None:
            count = msg.count
        elif msg.get_type() == "MISSION_ITEM_INT" and count is not None:
            items[msg.seq] = msg
        else:
            continue
        if count is not None and len(items) == count:
            conn.mav.mission_ack_send(target, M.MAV_COMP_ID_AUTOPILOT1, M.MAV_MISSION_ACCEPTED)
            return [items[i] for i in range(count)]
        last, silent = 0.0, 0                     # progress: ask for the next one now
    raise TimeoutError(f"download incomplete: {len(items)} of {count}")


class LossyProxy(threading.Thread):
    """UDP between vehicle and client that drops, duplicates and reorders datagrams both ways.

    The vehicle sends to `vehicle_port`; the client listens on `client_port` and answers the proxy.
    A datagram picked for reordering is held back and sent after the next one (or after 20 ms).
    """

    def __init__(self, vehicle_port, client_port, drop=0.2, duplicate=0.1, reorder=0.1, seed=4):
        super().__init__(daemon=True)
        self.rng = random.Random(seed)
        self.drop, self.duplicate, self.reorder = drop, duplicate, reorder
        self.vehicle_side = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.vehicle_side.bind(("127.0.0.1", vehicle_port))
        self.client_side = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.client_side.bind(("127.0.0.1", 0))
        self.client_addr = ("127.0.0.1", client_port)
        self.vehicle_addr = None
        self.stats = {"forwarded": 0, "dropped": 0, "duplicated": 0, "reordered": 0}
        self.held = {}                                # socket -> (datagram, address, held since)
        self.running = True

    def run(self):
        while self.running:
            ready, _, _ = select.select([self.vehicle_side, self.client_side], [], [], 0.01)
            for sock in ready:
                data, addr = sock.recvfrom(65535)
                if sock is self.vehicle_side:
                    self.vehicle_addr = addr
                    self.impair(self.client_side, data, self.client_addr)
                elif self.vehicle_addr is not None:
                    self.impair(self.vehicle_side, data, self.vehicle_addr)
            for sock, (data, addr, since) in list(self.held.items()):
                if time.monotonic() - since > 0.02:
                    del self.held[sock]
                    sock.sendto(data, addr)

    def impair(self, out, data, addr):
        r = self.rng.random()
        if r < self.drop:
            self.stats["dropped"] += 1
            return
        if r < self.drop + self.reorder and out not in self.held:
            self.stats["reordered"] += 1
            self.held[out] = (data, addr, time.monotonic())
            return
        copies = 2 if self.rng.random() < self.duplicate else 1
        self.stats["duplicated"] += copies - 1
        for _ in range(copies):
            out.sendto(data, addr)
        self.stats["forwarded"] += 1
        if out in self.held:                         # the held one now arrives after this one
            held, held_addr, _ = self.held.pop(out)
            out.sendto(held, held_addr)

    def stop(self):
        self.running = False
        self.join(timeout=2)
        self.vehicle_side.close()
        self.client_side.close()


def with_vehicle(tmp_path, eeprom, board, body, proxy=False):
    run = Sitl(tmp_path, eeprom=eeprom, firmware_args=["--board", board])
    lossy = None
    if proxy:
        client_port = free_udp_port()
        lossy = LossyProxy(run.gcs_port, client_port)
        lossy.start()
        gcs = GroundStation(client_port, target_system=run.instance + 1)
    else:
        gcs = GroundStation(run.gcs_port, target_system=run.instance + 1)
    try:
        gcs.wait_heartbeat()
        return body(gcs, lossy), run
    finally:
        gcs.close()
        if lossy:
            lossy.stop()
        run.stop()


@pytest.mark.parametrize("board", ["pixhawk", "mega2560"])
def test_a_wpl_file_uploads_downloads_identical_and_survives_a_restart(tmp_path, board):
    eeprom = tmp_path / "eeprom.bin"
    wps = load_wpl(tmp_path)

    def up_and_down(gcs, _):
        upload(gcs.conn, gcs.target, [to_int(w, gcs.target) for w in wps])
        return download(gcs.conn, gcs.target)

    got, _ = with_vehicle(tmp_path, eeprom, board, up_and_down)
    assert [key(m) for m in got] == [key(w) for w in wps]
    assert (tmp_path / "eeprom.bin.dataman").exists() == (board == "pixhawk")

    got, run = with_vehicle(tmp_path, eeprom, board, lambda gcs, _: download(gcs.conn, gcs.target))
    assert [key(m) for m in got] == [key(w) for w in wps]
    assert "mission: 10 items loaded" in run.log_text()


def test_an_upload_through_a_lossy_link_completes_and_equals_the_file(tmp_path):
    wps = load_wpl(tmp_path)

    def lossy_round_trip(gcs, proxy):
        counts = upload(gcs.conn, gcs.target, [to_int(w, gcs.target) for w in wps])
        return counts, download(gcs.conn, gcs.target), dict(proxy.stats)

    (counts, got, stats), run = with_vehicle(tmp_path, tmp_path / "eeprom.bin", "pixhawk",
                                             lossy_round_trip, proxy=True)
    print(f"lossy link: {stats}, {counts} MISSION_COUNT(s) sent")
    assert [key(m) for m in got] == [key(w) for w in wps]
    assert stats["dropped"] > 0 and stats["duplicated"] > 0 and stats["reordered"] > 0
