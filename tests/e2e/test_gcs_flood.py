"""Floods and fuzz on the GCS link of a hovering vehicle (real processes, --speed 1): the lockstep
keeps real time, HEARTBEAT stays at 1 Hz, the hover holds, and what was dropped is counted.

The sender runs in the test process: pre-packed datagrams on a UDP socket to the firmware's own
GCS port, paced by the wall clock, while a ground station listens as QGC does. ``run_flood`` and
``fuzz_datagrams`` are shared with bench/flood_bench.py (the full 30 s / 1e5 versions).
"""
from __future__ import annotations

import math
import os
import random
import socket
import time
from dataclasses import dataclass

import numpy as np
import pytest

from quadsitl_common.mavlink_udp import mavlink as M, new_codec
from quadsitl_common.px4_sitl import GCS_LOCAL_PORT
from sitl_plant import truth_log
from tests.e2e.sitl_run import Sitl
from tests.ground_station import GroundStation

FLOODER = (200, 1)                   # the flood's system/component id: not the ground station's
SETTLE_S = 4.0                       # hover settling after the climb, sim time


@dataclass
class FloodResult:
    sent: int                        # datagrams the sender put on the socket
    replies: int                     # datagrams the vehicle sent back to the sender
    wall_s: float                    # the flood's duration, wall clock
    pace: float                      # sim seconds per wall second during the flood
    heartbeat_hz: float              # the vehicle's HEARTBEAT rate at the ground station
    max_heartbeat_gap_s: float
    hover_error_m: float             # truth: the largest distance from the hover point before the flood
    log: str                         # the processes' output (the firmware's last words)


def fanout_datagrams(target_sysid: int, n: int = 512) -> list[bytes]:
    """The requests that fan out, in turn: parameter list, mission list, REQUEST_MESSAGE, a
    command answered with an ACK."""
    c = new_codec(*FLOODER)
    nan = math.nan
    make = (lambda: c.param_request_list_encode(target_sysid, 1),
            lambda: c.mission_request_list_encode(target_sysid, 1, 0),
            lambda: c.command_long_encode(target_sysid, 1, M.MAV_CMD_REQUEST_MESSAGE, 0,
                                          M.MAVLINK_MSG_ID_AUTOPILOT_VERSION, 0, 0, 0, 0, 0, 0),
            lambda: c.command_long_encode(target_sysid, 1, 31999, 0, nan, nan, nan, nan, nan, nan, nan))
    return [make[i % len(make)]().pack(c) for i in range(n)]


# messages a fuzz must not send valid to us: they would (rightly) fly the vehicle somewhere else
_FLIGHT_CHANGING = {"COMMAND_LONG", "COMMAND_INT", "SET_MODE", "MISSION_SET_CURRENT",
                    "SET_POSITION_TARGET_LOCAL_NED", "SET_POSITION_TARGET_GLOBAL_INT",
                    "SET_ATTITUDE_TARGET", "MANUAL_CONTROL", "RC_CHANNELS_OVERRIDE", "PARAM_SET",
                    "SETUP_SIGNING", "PARAM_EXT_SET", "FILE_TRANSFER_PROTOCOL"}
_WILD = (math.nan, math.inf, -math.inf, 3.4e38, -3.4e38, 1e-45, 0.0)


def _frame(codec, cls, payload: bytes, mavlink1: bool = False) -> bytes:
    msg = cls.__new__(cls)
    M.MAVLink_message.__init__(msg, cls.id, cls.msgname)
    return msg._pack(codec, cls.crc_extra, payload, force_mavlink1=mavlink1)


def _wild_payload(cls, rng: random.Random) -> bytes:
    """A payload of `cls` with random fields, floats NaN/inf/huge, integers at their extremes."""
    size = cls.unpacker.size
    vals = list(cls.unpacker.unpack(bytes(rng.getrandbits(8) for _ in range(size))))
    for i, v in enumerate(vals):
        if isinstance(v, float):
            vals[i] = rng.choice(_WILD)
        elif isinstance(v, int) and rng.random() < 0.5:
            vals[i] = 0
    return cls.unpacker.pack(*vals)


def fuzz_datagrams(n: int, seed: int = 12) -> list[bytes]:
    """`n` hostile datagrams: random bytes, truncated and bit-flipped frames, every message type
    with wild fields (MAVLink 2 and 1), 65 kB datagrams. Seeded: the same list every run."""
    rng = random.Random(seed)
    codec = new_codec(*FLOODER)
    classes = sorted((cls for cls in M.mavlink_map.values()), key=lambda c: c.id)
    safe = [c for c in classes if c.msgname not in _FLIGHT_CHANGING]
    valid_safe = [c for c in safe if c.id < 256]        # MAVLink 1 carries ids below 256 only
    out = []
    for k in range(n):
        kind = k % 8
        if kind == 0:
            out.append(bytes(rng.getrandbits(8) for _ in range(rng.randrange(1, 300))))
        elif kind in (1, 2):
            cls = classes[rng.randrange(len(classes))]
            frame = bytearray(_frame(codec, cls, _wild_payload(cls, rng)))
            if kind == 1:
                frame = frame[:rng.randrange(1, len(frame))]                   # truncated
            else:
                for _ in range(rng.randrange(1, 4)):                           # bit-flipped
                    i = rng.randrange(len(frame))
                    frame[i] ^= 1 << rng.randrange(8)
            out.append(bytes(frame))
        elif kind in (3, 4, 5):
            cls = safe[rng.randrange(len(safe))]
            out.append(_frame(codec, cls, _wild_payload(cls, rng)))
        elif kind == 6:
            cls = valid_safe[rng.randrange(len(valid_safe))]
            out.append(_frame(codec, cls, _wild_payload(cls, rng), mavlink1=True))
        elif k % 64 == 7:
            out.append(os.urandom(65_000) if rng.random() < 0.5 else
                       b"".join(_frame(codec, c, _wild_payload(c, rng)) for c in rng.choices(safe, k=300))[:65_000])
        else:
            out.append(b"\xfd" + bytes(rng.getrandbits(8) for _ in range(rng.randrange(0, 40))))
    return out


def hover(gcs: GroundStation, height_m: float = 2.0) -> None:
    gcs.wait_heartbeat()
    assert gcs.arm().result == M.MAV_RESULT_ACCEPTED
    assert gcs.takeoff(height_m).result == M.MAV_RESULT_ACCEPTED
    gcs.wait_relative_alt(height_m, tol_m=0.1)
    gcs.wait_sim_time(gcs.recv("ATTITUDE").time_boot_ms / 1000.0 + SETTLE_S)


def run_flood(tmp_path, make_datagrams, *, rate_hz: float, duration_s: float, speed: str = "1") -> FloodResult:
    """Hover, then send `make_datagrams(vehicle sysid)` (cycled) at `rate_hz` for `duration_s`
    to the firmware's GCS port while a ground station watches HEARTBEAT and ATTITUDE; stop and
    read the truth log."""
    run = Sitl(tmp_path, firmware_args=["--wipe"], speed=speed)
    sysid = run.instance + 1
    datagrams = make_datagrams(sysid)
    gcs = GroundStation(run.gcs_port, target_system=sysid)
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    sock.setblocking(False)
    target = ("127.0.0.1", GCS_LOCAL_PORT + run.instance)
    heartbeats, attitude = [], []           # wall time; (wall time, sim time)
    sent = replies = 0
    try:
        hover(gcs)
        t_before = gcs.recv("ATTITUDE").time_boot_ms / 1000.0
        t0 = time.monotonic()
        while (now := time.monotonic()) - t0 < duration_s:
            due = min(int((now - t0) * rate_hz), sent + 2000)
            while sent < due:
                try:
                    sock.sendto(datagrams[sent % len(datagrams)], target)
                except (BlockingIOError, OSError):
                    pass                    # a full socket buffer: the datagram is lost, like on a radio
                sent += 1
            while True:
                try:
                    sock.recv(65535)
                    replies += 1
                except (BlockingIOError, OSError):
                    break
            if now - gcs._last_hb >= 1.0:
                gcs.heartbeat()             # as QGC: without it the data-link-loss failsafe lands the vehicle
            while (m := gcs.conn.recv_match(blocking=False)) is not None:
                if m.get_srcSystem() != sysid:
                    continue
                if m.get_type() == "HEARTBEAT":
                    heartbeats.append(time.monotonic())
                elif m.get_type() == "ATTITUDE":
                    attitude.append((time.monotonic(), m.time_boot_ms / 1000.0))
            time.sleep(0.0005)
        wall_s = time.monotonic() - t0
    finally:
        gcs.close()
        sock.close()
        run.stop()
    assert len(attitude) > 2, "no telemetry during the flood"
    (w0, s0), (w1, s1) = attitude[0], attitude[-1]
    t = truth_log.load(run.truth_path)
    ts = t["time_s"]
    pos = np.stack([t["n_m"], t["e_m"], t["d_m"]])
    before = (ts > t_before - 2.0) & (ts <= t_before)
    during = (ts >= s0) & (ts <= s1)
    ref = pos[:, before].mean(axis=1, keepdims=True)
    err = float(np.max(np.linalg.norm(pos[:, during] - ref, axis=0)))
    gaps = np.diff([t0, *heartbeats, t0 + wall_s])
    return FloodResult(sent, replies, wall_s, (s1 - s0) / (w1 - w0), len(heartbeats) / wall_s,
                       float(gaps.max()), err, run.log_text())


def check(r: FloodResult, *, pace_tol: float, hb_tol: float, hover_m: float) -> None:
    print(f"flood: {r.sent} datagrams in {r.wall_s:.1f} s ({r.sent / r.wall_s:.0f}/s), {r.replies} replies; "
          f"sim pace {r.pace:.3f}, HEARTBEAT {r.heartbeat_hz:.2f} Hz (max gap {r.max_heartbeat_gap_s:.2f} s), "
          f"hover error {r.hover_error_m * 100:.1f} cm")
    assert abs(r.pace - 1.0) <= pace_tol, f"sim pace {r.pace:.3f} x wall"
    assert abs(r.heartbeat_hz - 1.0) <= hb_tol, f"HEARTBEAT {r.heartbeat_hz:.2f} Hz"
    assert r.hover_error_m < hover_m, f"hover error {r.hover_error_m * 100:.1f} cm"
    assert "Traceback" not in r.log


def test_a_fanout_flood_of_5_s_keeps_real_time_heartbeat_and_hover(tmp_path):
    """The CI-sized flood: 20,000 requests a second for 5 s (the bounds wider than the 30 s
    version's: 5 s holds only five heartbeats)."""
    r = run_flood(tmp_path, fanout_datagrams, rate_hz=20_000, duration_s=5.0)
    check(r, pace_tol=0.10, hb_tol=0.25, hover_m=0.10)
    assert r.max_heartbeat_gap_s < 2.0
    assert r.replies < 0.05 * r.sent                    # no amplification: a small share answered
    assert "gcs: datagrams dropped over the input budget" in r.log
    assert "gcs: requests over the reply limit" in r.log


@pytest.mark.slow
def test_a_fanout_flood_of_30_s_keeps_real_time_heartbeat_and_hover(tmp_path):
    """The issue's must-show: 20,000 msg/s for 30 s at --speed 1: sim time within 5 % of wall
    time, HEARTBEAT 1 Hz +-10 %, the hover within 10 cm."""
    r = run_flood(tmp_path, fanout_datagrams, rate_hz=20_000, duration_s=30.0)
    check(r, pace_tol=0.05, hb_tol=0.10, hover_m=0.10)
    assert r.max_heartbeat_gap_s < 1.6


def test_a_fuzz_of_10000_datagrams_does_not_crash_and_the_hover_holds(tmp_path):
    """The CI-sized fuzz (bench/flood_bench.py sends 1e5): random bytes, cut and bit-flipped
    frames, every message type with NaN/inf/huge fields, MAVLink 1, 65 kB datagrams."""
    r = run_flood(tmp_path, lambda sysid: fuzz_datagrams(10_000), rate_hz=2_500, duration_s=4.0)
    check(r, pace_tol=0.15, hb_tol=0.5, hover_m=0.10)
    assert r.sent >= 9_000
    assert "malformed MAVLink" in r.log
