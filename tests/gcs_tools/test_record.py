"""quadsitl record against a small fake vehicle on loopback UDP: a standard tlog pymavlink reads
back, the truth-stream request (refusal is a warning), --until-disarmed, SIGTERM, bad input."""
import argparse
import signal
import socket
import struct
import subprocess
import sys
import threading
import time

import numpy as np
import pytest
from pymavlink import mavutil
from pymavlink.dialects.v20 import common as mavlink

from gcs_tools import record
from gcs_tools import telemetry as tm
from gcs_tools.link import Link
from gcs_tools.tlog_reader import load
from tests.conftest import free_udp_port

M = mavlink
LOITER = 3 << 24 | 4 << 16


class FakeVehicle(threading.Thread):
    """Sends HEARTBEAT (every 10th frame) and ATTITUDE to a GCS port every 5 ms; answers
    COMMAND_LONG with ``ack_result``; ``arm_plan`` is the armed flag of each heartbeat in turn."""

    def __init__(self, gcs_port: int, *, ack_result=M.MAV_RESULT_ACCEPTED, arm_plan=(), sysid=7):
        super().__init__(daemon=True)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.setblocking(False)
        self.gcs = ("127.0.0.1", gcs_port)
        self.mav = mavlink.MAVLink(None, srcSystem=sysid, srcComponent=1)
        self.ack_result = ack_result
        self.arm_plan = list(arm_plan)
        self.commands: list[tuple[int, float, float]] = []
        self.sent: list[bytes] = []
        self.stopped = threading.Event()

    def send(self, msg):
        buf = msg.pack(self.mav)
        self.mav.seq = (self.mav.seq + 1) % 256
        self.sent.append(bytes(buf))
        self.sock.sendto(buf, self.gcs)

    def run(self):
        k = 0
        while not self.stopped.is_set():
            if k % 10 == 0:
                armed = self.arm_plan.pop(0) if self.arm_plan else False
                base = M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (M.MAV_MODE_FLAG_SAFETY_ARMED if armed else 0)
                self.send(self.mav.heartbeat_encode(M.MAV_TYPE_QUADROTOR, M.MAV_AUTOPILOT_PX4, base, LOITER,
                                                    M.MAV_STATE_STANDBY))
            self.send(self.mav.attitude_encode(k * 5, 0, 0, 0, 0, 0, 0))
            k += 1
            try:
                while True:
                    data, _ = self.sock.recvfrom(2048)
                    for msg in self.mav.parse_buffer(data) or []:
                        if msg.get_type() == "COMMAND_LONG":
                            self.commands.append((msg.command, msg.param1, msg.param2))
                            self.send(self.mav.command_ack_encode(msg.command, self.ack_result))
            except BlockingIOError:
                pass
            time.sleep(0.005)

    def stop(self):
        self.stopped.set()
        self.join(timeout=5)
        self.sock.close()


@pytest.fixture
def port():
    return free_udp_port()


@pytest.fixture
def vehicle(port):
    v = FakeVehicle(port)
    v.start()
    yield v
    v.stop()


def run_cli(*argv):
    ap = argparse.ArgumentParser()
    sub = ap.add_subparsers(dest="cmd", required=True)
    record.register(sub)
    args = ap.parse_args(["record", *argv])
    return args.func(args)


def read_back(path):
    """Every message pymavlink's own tlog reader finds in ``path``."""
    conn = mavutil.mavlink_connection(str(path))
    out = []
    while (m := conn.recv_match()) is not None:
        out.append(m)
    conn.close()
    return out


def test_recorder_writes_frames_as_sent_with_wall_stamps(tmp_path, port, vehicle):
    path = tmp_path / "r.tlog"
    link = Link.open(f"udpin:127.0.0.1:{port}")
    t0 = time.time()
    rec = record.Recorder(link, path).start()
    while rec.messages < 100:
        rec.poll(1.0)
    summary = rec.stop()
    t1 = time.time()
    link.close()
    back = read_back(path)
    assert len(back) == summary.messages >= 100
    assert {m.get_type() for m in back} == {"HEARTBEAT", "ATTITUDE"}
    assert all(t0 - 1e-3 <= m._timestamp <= t1 for m in back)
    sent = set(vehicle.sent)
    from_vehicle = [m for m in back if m.get_srcSystem() != 255]
    assert from_vehicle and all(bytes(m.get_msgbuf()) in sent for m in from_vehicle)   # raw frames, byte for byte
    ours = [m for m in back if m.get_srcSystem() == 255]              # our GCS heartbeats: both directions
    assert ours and all(m.get_type() == "HEARTBEAT" and m.type == mavutil.mavlink.MAV_TYPE_GCS for m in ours)
    assert path.stat().st_size == summary.bytes


def test_recorder_thread_records_while_nobody_reads(tmp_path, port, vehicle):
    link = Link.open(f"udpin:127.0.0.1:{port}")
    rec = record.Recorder(link, tmp_path / "r.tlog").start(thread=True)
    deadline = time.monotonic() + 20
    while rec.messages < 50 and time.monotonic() < deadline:
        time.sleep(0.05)
    summary = rec.stop()
    link.close()
    assert summary.messages >= 50 and rec.error is None
    assert len(read_back(tmp_path / "r.tlog")) == summary.messages


def test_cli_asks_for_truth_and_reference_streams(tmp_path, port, vehicle, capsys):
    assert run_cli(str(tmp_path / "r.tlog"), "--master", f"udpin:127.0.0.1:{port}", "--duration", "0.5") == 0
    assert (M.MAV_CMD_SET_MESSAGE_INTERVAL, 115, 20000) in vehicle.commands
    assert (M.MAV_CMD_SET_MESSAGE_INTERVAL, 85, 20000) in vehicle.commands
    captured = capsys.readouterr()
    assert "warning" not in captured.err
    assert "streams asked for at 50 Hz: HIL_STATE_QUATERNION ACCEPTED, POSITION_TARGET_LOCAL_NED ACCEPTED" in captured.out
    n = int(captured.out.split("recorded ")[1].split()[0])
    assert n == len(read_back(tmp_path / "r.tlog")) > 0
    assert any(m.get_type() == "COMMAND_ACK" for m in read_back(tmp_path / "r.tlog"))    # the acks are logged too


def test_no_truth_sends_no_command(tmp_path, port, vehicle):
    assert run_cli(str(tmp_path / "r.tlog"), "--master", f"udpin:127.0.0.1:{port}", "--duration", "0.3",
                   "--no-truth") == 0
    assert vehicle.commands == []


def test_a_vehicle_refusing_truth_is_a_warning(tmp_path, port, capsys):
    v = FakeVehicle(port, ack_result=M.MAV_RESULT_UNSUPPORTED)
    v.start()
    try:
        assert run_cli(str(tmp_path / "r.tlog"), "--master", f"udpin:127.0.0.1:{port}", "--duration", "0.3") == 0
    finally:
        v.stop()
    err = capsys.readouterr().err
    assert "quadsitl record: warning: vehicle did not stream HIL_STATE_QUATERNION: MAV_RESULT_UNSUPPORTED" in err
    assert "POSITION_TARGET_LOCAL_NED: MAV_RESULT_UNSUPPORTED" in err


def test_until_disarmed_stops_after_arming_and_disarming(tmp_path, port, capsys):
    v = FakeVehicle(port, arm_plan=[False] * 3 + [True] * 5 + [False] * 1000)
    v.start()
    try:
        assert run_cli(str(tmp_path / "r.tlog"), "--master", f"udpin:127.0.0.1:{port}", "--until-disarmed",
                       "--no-truth", "--duration", "60") == 0
    finally:
        v.stop()
    assert "vehicle armed and disarmed: stopping" in capsys.readouterr().out
    armed = [tm.is_armed(m) for m in read_back(tmp_path / "r.tlog") if m.get_type() == "HEARTBEAT"]
    assert True in armed and armed[-1] is False and len(armed) < 30    # stopped soon after, not at 60 s


def test_sigterm_flushes_and_closes_the_log(tmp_path, port, vehicle):
    path = tmp_path / "r.tlog"
    code = ("import argparse, sys; from gcs_tools import record; ap = argparse.ArgumentParser(); "
            "record.register(ap.add_subparsers(dest='c')); a = ap.parse_args(sys.argv[1:]); sys.exit(a.func(a))")
    p = subprocess.Popen([sys.executable, "-c", code, "record", str(path), "--master", f"udpin:127.0.0.1:{port}",
                          "--no-truth"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert p.stdout.readline().startswith("recording system 7")
        time.sleep(0.5)
        p.send_signal(signal.SIGTERM)
        out, err = p.communicate(timeout=30)
    finally:
        if p.poll() is None:
            p.kill()
    assert p.returncode == 0, err
    n = int(out.split("recorded ")[1].split()[0])
    reader = tm.TlogReader(path)
    assert sum(1 for _ in reader) == n > 0
    assert reader.totals.truncated_bytes == 0 and reader.totals.bad_bytes == 0


def test_bad_input_is_refused_and_loses_nothing(tmp_path, port, capsys):
    keep = tmp_path / "old.tlog"
    keep.write_bytes(b"precious")
    assert run_cli(str(keep), "--master", f"udpin:127.0.0.1:{port}") == 1
    assert capsys.readouterr().err.strip() == f"quadsitl record: error: {keep} exists; use --force to overwrite it"
    assert keep.read_bytes() == b"precious"
    assert run_cli(str(tmp_path / "x.csv")) == 2
    assert run_cli(str(tmp_path / "x.tlog"), "--master", str(keep)) == 1
    assert "is a file; record needs a live link" in capsys.readouterr().err
    assert run_cli(str(tmp_path / "nodir" / "x.tlog")) == 1
    assert "no such directory" in capsys.readouterr().err


def test_no_vehicle_is_an_error_and_leaves_no_empty_file(tmp_path, port, capsys):
    out = tmp_path / "r.tlog"
    assert run_cli(str(out), "--master", f"udpin:127.0.0.1:{port}", "--timeout", "0.5") == 1
    assert capsys.readouterr().err.strip() == \
        "quadsitl record: error: no heartbeat from any autopilot within 0.5 s (nothing recorded)"
    assert not out.exists()


def test_sigterm_before_any_vehicle_stops_at_once_and_leaves_nothing(tmp_path, port):
    path = tmp_path / "r.tlog"
    code = ("import argparse, sys; from gcs_tools import record; ap = argparse.ArgumentParser(); "
            "record.register(ap.add_subparsers(dest='c')); a = ap.parse_args(sys.argv[1:]); sys.exit(a.func(a))")
    p = subprocess.Popen([sys.executable, "-c", code, "record", str(path), "--master", f"udpin:127.0.0.1:{port}",
                          "--timeout", "120"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 30
        while not path.exists() and time.monotonic() < deadline:     # started, waiting for a heartbeat
            time.sleep(0.05)
        p.send_signal(signal.SIGTERM)
        out, err = p.communicate(timeout=20)                          # well before --timeout 120
    finally:
        if p.poll() is None:
            p.kill()
    assert p.returncode == 0, err
    assert "nothing recorded" in out and not path.exists()


def test_recorder_writes_what_a_live_connection_receives(tmp_path):
    class FakeConn:
        message_hooks = []

    conn, mav = FakeConn(), M.MAVLink(None, srcSystem=1, srcComponent=1)
    path = tmp_path / "live.tlog"
    with record.TlogRecorder(conn, path):
        for t_ms in (0, 50, 100):
            msg = mav.attitude_encode(t_ms, 0, 0, 0, 0, 0, 0)
            msg.pack(mav)                              # as received: the frame bytes are set
            for hook in conn.message_hooks:
                hook(conn, msg)
    assert conn.message_hooks == []
    hb = mav.heartbeat_encode(M.MAV_TYPE_QUADROTOR, M.MAV_AUTOPILOT_PX4, 0, 0, 0)
    with open(path, "ab") as f:                        # the autopilot id comes from a heartbeat
        f.write(struct.pack(">Q", 0) + hb.pack(mav))
    np.testing.assert_allclose(load(path).get("ATTITUDE").time_s, [0.0, 0.05, 0.1])
