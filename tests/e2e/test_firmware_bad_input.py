"""Bad input on every firmware socket never crashes the loop; it is counted and reported."""
import math
import socket
import subprocess
import sys
import time

from pymavlink.dialects.v20 import common as mavlink

from tests.conftest import free_udp_port
from tests.ground_station import M, GroundStation


class FakePlant:
    """Plays the plant side of the lockstep contract with hand-made samples."""

    def __init__(self, port):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", port))
        self.sock.settimeout(10.0)
        self.mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=25)
        self.peer = None
        self.t_us = 0

    def wait_firmware(self):
        _, self.peer = self.sock.recvfrom(65535)

    def sensor(self, *, acc=(0.0, 0.0, -9.80665), time_us=None):
        t = self.t_us if time_us is None else time_us
        return self.mav.hil_sensor_encode(t, *acc, 0.0, 0.0, 0.0, 0.2, 0.0, 0.0, 880.0, 0.0, 1170.0,
                                          20.0, 0x1FFF).pack(self.mav)

    def step(self, extra=b"", **kw):
        """Send extra datagram(s) then one sample; return the controls reply."""
        if extra:
            self.sock.sendto(extra, self.peer)
        self.sock.sendto(self.sensor(**kw), self.peer)
        while True:
            data, _ = self.sock.recvfrom(65535)
            for m in self.mav.parse_buffer(data) or []:
                if m.get_type() == "HIL_ACTUATOR_CONTROLS":
                    return m

    def close(self):
        self.sock.close()


def test_bad_input_on_sim_and_gcs_links_is_counted_and_never_crashes(tmp_path):
    sim_port, gcs_port, api_port = free_udp_port(), free_udp_port(), free_udp_port()
    plant = FakePlant(sim_port)
    fw = subprocess.Popen([sys.executable, "-m", "firmware_py", "--instance", "191", "--sim-port", str(sim_port),
                           "--gcs-port", str(gcs_port), "--api-port", str(api_port),
                           "--eeprom", str(tmp_path / "e.bin")], stderr=subprocess.PIPE, text=True)
    gcs = GroundStation(gcs_port, target_system=192)
    try:
        plant.wait_firmware()
        replies = []
        mav = plant.mav
        junk = [b"", b"\x00" * 3, b"\xfd\x20\x00\x00garbage", b"\xfe" + bytes(range(60)),
                mav.command_long_encode(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0).pack(mav),   # wrong link
                plant.sensor()[:-3]]                                                    # truncated
        for k in range(400):
            plant.t_us = k * 2500
            extra = junk[k % len(junk)] if k % 7 == 0 else b""
            acc = (math.nan, 0.0, -9.8) if k % 50 == 25 else (0.0, 0.0, -9.80665)
            replies.append(plant.step(extra, acc=acc))
            if k == 200:
                replies.append(plant.step(time_us=plant.t_us))                  # a repeat: no new tick
        assert [r.time_usec for r in replies[:5]] == [0, 2500, 5000, 7500, 10000]
        assert replies[200].time_usec == replies[201].time_usec == 500000   # answered, not re-ticked
        assert fw.poll() is None
        # the GCS side: heartbeat arrives; then junk of every kind
        gcs.wait_heartbeat(timeout_s=5)
        out = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        target = ("127.0.0.1", 18570 + 191)
        for data in (b"\xfd\xff" + b"\x01" * 300, b"hello", b"\xfe\x05\x00"):
            out.sendto(data, target)
        g = gcs.conn.mav
        g.command_long_send(77, 1, M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)   # other system
        g.command_long_send(192, 1, 31999, 0, math.nan, 0, 0, 0, 0, 0, 0)                 # unknown command
        g.command_long_send(192, 1, M.MAV_CMD_NAV_TAKEOFF, 0, math.nan, math.nan, math.nan, math.nan,
                            math.nan, math.nan, math.inf)
        g.param_set_send(192, 1, b"MPC_XY_VEL_MAX", math.nan, M.MAV_PARAM_TYPE_REAL32)
        g.param_set_send(192, 1, b"NO_SUCH_PARAM", 1.0, M.MAV_PARAM_TYPE_REAL32)
        g.param_set_send(192, 1, b"\xff\xfeBAD\x1b[2J\x07NAME", 1.0, M.MAV_PARAM_TYPE_REAL32)   # raw bytes
        g.param_request_read_send(192, 1, b"", 9999)
        g.mission_count_send(192, 1, 3)                                                     # no service yet
        for k in range(400, 600):
            plant.t_us = k * 2500
            plant.step()
        assert fw.poll() is None
        acks, texts = [], []
        deadline = time.monotonic() + 5
        while time.monotonic() < deadline:
            m = gcs.recv(["COMMAND_ACK", "PARAM_VALUE", "STATUSTEXT"], timeout_s=0.5)
            if m is not None:
                (texts if m.get_type() == "STATUSTEXT" else acks).append(m)
            if len(acks) >= 3 and any("BAD" in t.text for t in texts):
                break
        kinds = {(m.get_type(), getattr(m, "command", None), getattr(m, "result", None)) for m in acks}
        assert ("COMMAND_ACK", 31999, M.MAV_RESULT_UNSUPPORTED) in kinds
        # the raw name is quoted escaped, in one STATUSTEXT (gcs/texts.py)
        quoted = [t for t in texts if "BAD" in t.text]
        assert quoted and quoted[0].text.startswith("[pm] unknown param: \\xff\\xfeBAD\\x1b[2J")
        assert len(quoted[0].text.encode()) <= 50 and quoted[0].id == 0
        echo = [m for m in acks if m.get_type() == "PARAM_VALUE"]
        assert echo and echo[0].param_value == 4.0                 # NaN refused, old value echoed
    finally:
        fw.terminate()
        _, err = fw.communicate(timeout=20)
        gcs.close()
        plant.close()
    assert fw.returncode == 0, err
    assert "ignored malformed datagram on the sim link" in err
    assert "ignored unexpected COMMAND_LONG on the sim link" in err
    assert "ignored non-finite accel in HIL_SENSOR" in err
    assert "malformed MAVLink" in err and "message for another system" not in err   # normal behind a router
    assert "Traceback" not in err
