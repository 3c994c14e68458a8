"""The bare lockstep exchange: the physical reference the full SITL stack is measured against.

Issue 10 states the speed goal as a ratio: plant + firmware over UDP against two bare Python
processes that do only the lockstep exchange (DESIGN.md contract, steps 2-4) and nothing
else. This file is those two processes:

- the "plant" encodes with pymavlink, per 400 Hz period, one datagram composed like
  ``sitl_plant.lockstep.LockstepSimulator.encode_sample``'s (BATTERY_STATUS at 10 Hz, HIL_GPS
  at the default airframe's 10 Hz, then HIL_STATE_QUATERNION and HIL_SENSOR with the mag and
  baro bits at their own rates), sends it over loopback UDP and waits for the
  HIL_ACTUATOR_CONTROLS with the same ``time_usec`` (resending after a timeout, like the plant);
- the "firmware" parses every datagram with ``parse_datagram`` and answers each new HIL_SENSOR
  with one pymavlink-encoded HIL_ACTUATOR_CONTROLS (LOCKSTEP flag, armed), like ``UdpSimLink``.

No physics and no firmware logic: field values are plausible hover numbers that change a
little each period so nothing is cached. The CRC is whatever pymavlink uses as installed
(``fastcrc`` when present); ``main`` says which.

Run: ``python bench/exchange_bench.py`` (prints unpinned and pinned rates). The roles are
started as ``python bench/exchange_bench.py --role plant|firmware ...``.
"""
from __future__ import annotations

import argparse
import os
import socket
import subprocess
import sys
from pathlib import Path
from time import perf_counter

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from quadsitl_common.mavlink_udp import mavlink, new_codec, parse_datagram  # noqa: E402

PERIOD_US = 2500                    # 400 Hz sensor period, as the default plant
GPS_PERIOD_US = 100_000             # savs.json gps_rate_hz = 10
BATTERY_PERIOD_US = 100_000         # sitl_plant.lockstep BATTERY_PERIOD_US
MAG_PERIOD_US, BARO_PERIOD_US = 10_000, 20_000     # savs.json mag 100 Hz, baro 50 Hz
ACCEL_GYRO_BITS, MAG_BITS = 0b111111, 0b111 << 6   # sitl_plant.plant field bits
BARO_BITS = (1 << 9) | (1 << 11) | (1 << 12)
LAT_E7, LON_E7, ALT_MM = -157939000, -478828000, 1172000   # DESIGN.md default home
REPLY_TIMEOUT_S = 0.05              # the plant's default reply timeout
WARMUP_S = 0.5                      # exchanged but not counted (caches, branch predictors, CPU clock)


def fastcrc_active() -> bool:
    """True when pymavlink computes its CRC with the fastcrc extension."""
    from pymavlink.dialects.v20 import common
    return common.mcrf4xx is not None


# ---------------------------------------------------------------------- plant role
def encode_period(mav: mavlink.MAVLink, time_us: int) -> bytes:
    """One period's datagram, composed like the real plant's ``encode_sample``."""
    w = 1e-3 * (time_us // PERIOD_US % 97)          # a small wobble so every period differs
    out = bytearray()
    if time_us % BATTERY_PERIOD_US == 0:
        out += mav.battery_status_encode(
            0, mavlink.MAV_BATTERY_FUNCTION_ALL, mavlink.MAV_BATTERY_TYPE_LIPO, 32767,
            [3900, 3900, 3900] + [65535] * 7, 850, int(time_us * 1e-5), -1, 93).pack(mav)
    if time_us % GPS_PERIOD_US == 0:
        out += mav.hil_gps_encode(time_us, 3, LAT_E7 + 3, LON_E7 - 2, ALT_MM + 10_000, 80, 120,
                                  2, 1, -1, 0, 65535, 12).pack(mav)
    out += mav.hil_state_quaternion_encode(
        time_us, (1.0 - w * w, w, -w, 0.5 * w), 0.01 + w, -0.02, 0.003, LAT_E7 + 3, LON_E7 - 2,
        ALT_MM + 10_000, 1, -1, 0, 0, 0, 2, -3, -1000).pack(mav)
    fields = ACCEL_GYRO_BITS
    if time_us % MAG_PERIOD_US == 0:
        fields |= MAG_BITS
    if time_us % BARO_PERIOD_US == 0:
        fields |= BARO_BITS
    out += mav.hil_sensor_encode(
        time_us, 0.02 + w, -0.01, -9.81 + w, 0.001, -0.002 + w, 0.0005, 0.21, 0.03 + w, -0.45,
        887.2 + w, 0.0, 1182.0 + w, 24.5, fields).pack(mav)
    return bytes(out)


def run_plant(seconds: float, cpu: int | None) -> None:
    """Bind, print the port, wait for the firmware's HEARTBEAT, exchange; print the count."""
    if cpu is not None:
        os.sched_setaffinity(0, {cpu})
    mav = new_codec(1, mavlink.MAV_COMP_ID_USER1)
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    print(f"port {sock.getsockname()[1]}", flush=True)
    sock.settimeout(10.0)
    _, peer = sock.recvfrom(65535)          # the firmware announces itself, as in the contract
    sock.settimeout(REPLY_TIMEOUT_S)
    time_us, counted, resends = 0, 0, 0
    t_start = perf_counter()
    t_count, t_end = t_start + WARMUP_S, t_start + WARMUP_S + seconds
    t0 = now = t_start
    while now < t_end:
        time_us += PERIOD_US
        datagram = encode_period(mav, time_us)
        sock.sendto(datagram, peer)
        while True:
            try:
                data, _ = sock.recvfrom(65535)
            except socket.timeout:
                resends += 1
                sock.sendto(datagram, peer)
                continue
            msgs, _ = parse_datagram(mav, data)
            if any(m.get_type() == "HIL_ACTUATOR_CONTROLS" and m.time_usec == time_us for m in msgs):
                break
        now = perf_counter()
        if now >= t_count:
            if counted == 0:
                t0 = now
            counted += 1
    print(f"result {counted - 1} {now - t0:.6f} {resends}", flush=True)


# ---------------------------------------------------------------------- firmware role
def run_firmware(port: int, cpu: int | None) -> None:
    """Answer every new HIL_SENSOR with one HIL_ACTUATOR_CONTROLS; exit when the plant goes quiet."""
    if cpu is not None:
        os.sched_setaffinity(0, {cpu})
    mav = new_codec(1, mavlink.MAV_COMP_ID_AUTOPILOT1)
    plant = ("127.0.0.1", port)
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    sock.sendto(mav.heartbeat_encode(mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_PX4,
                                     0, 0, 0).pack(mav), plant)
    sock.settimeout(1.0)
    controls = [0.426] * 4 + [0.0] * 12           # hover: (2.852 V -> 1463 us - 1000) / 1000
    armed, last_us, reply = mavlink.MAV_MODE_FLAG_SAFETY_ARMED, -1, b""
    while True:
        try:
            data, _ = sock.recvfrom(65535)
        except socket.timeout:
            return
        msgs, _ = parse_datagram(mav, data)
        for m in msgs:
            if m.get_type() != "HIL_SENSOR":
                continue
            if m.time_usec != last_us:            # a resent sample is answered with the last reply
                last_us = m.time_usec
                reply = mav.hil_actuator_controls_encode(last_us, controls, armed, 1).pack(mav)
            sock.sendto(reply, plant)


# ---------------------------------------------------------------------- driver
def bare_exchange_rate(pin: bool, seconds: float = 5.0) -> float:
    """Round trips per second of the bare exchange; ``pin`` puts both processes on CPU 0."""
    me = [sys.executable, str(Path(__file__).resolve())]
    cpu = ["--cpu", "0"] if pin else []
    plant = subprocess.Popen(me + ["--role", "plant", "--seconds", str(seconds)] + cpu,
                             stdout=subprocess.PIPE, text=True)
    firmware = None
    try:
        port = int(plant.stdout.readline().split()[1])
        firmware = subprocess.Popen(me + ["--role", "firmware", "--port", str(port)] + cpu)
        out, _ = plant.communicate(timeout=seconds + 30)
        _, trips, elapsed, _ = out.split()
        return int(trips) / float(elapsed)
    finally:
        for proc in (plant, firmware):
            if proc is not None and proc.poll() is None:
                proc.kill()
            if proc is not None:
                proc.wait()


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--role", choices=("plant", "firmware"))
    ap.add_argument("--port", type=int)
    ap.add_argument("--cpu", type=int)
    ap.add_argument("--seconds", type=float, default=5.0)
    args = ap.parse_args(argv)
    if args.role == "plant":
        return run_plant(args.seconds, args.cpu)
    if args.role == "firmware":
        return run_firmware(args.port, args.cpu)
    print(f"== bare lockstep exchange (pymavlink {'with' if fastcrc_active() else 'without'} fastcrc, "
          f"{args.seconds:.0f} s each) ==")
    for pin in (False, True):
        rate = bare_exchange_rate(pin, args.seconds)
        print(f"  {'one CPU ' if pin else 'two CPUs'}: {rate:7.0f} round trips/s = "
              f"{rate * PERIOD_US * 1e-6:5.1f} x real time at 400 Hz")


if __name__ == "__main__":
    main()
