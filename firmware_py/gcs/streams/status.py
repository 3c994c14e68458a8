"""The identity and health streams: HEARTBEAT (PX4 modes), SYS_STATUS, EXTENDED_SYS_STATE,
BATTERY_STATUS and AUTOPILOT_VERSION (what this firmware really does). One function per message."""
from __future__ import annotations

import math

from quadsitl_common.mavlink_udp import mavlink

from .. import px4_modes
from ..mission_geo import fence_status
from .sources import StreamSources

M = mavlink
SENSOR_BITS = (M.MAV_SYS_STATUS_SENSOR_3D_GYRO | M.MAV_SYS_STATUS_SENSOR_3D_ACCEL |
               M.MAV_SYS_STATUS_SENSOR_3D_MAG | M.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE |
               M.MAV_SYS_STATUS_SENSOR_GPS | M.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS |
               M.MAV_SYS_STATUS_AHRS | M.MAV_SYS_STATUS_SENSOR_BATTERY)
PREARM_BIT = M.MAV_SYS_STATUS_PREARM_CHECK
GEOFENCE_BIT = M.MAV_SYS_STATUS_GEOFENCE
# What we really do (AUTOPILOT_VERSION.capabilities): MISSION_ITEM_INT missions, COMMAND_INT,
# bytewise PARAM_VALUE encoding, MAVLink 2. Not: offboard setpoints, terrain; nor FTP yet (gcs/ftp.py serves it).
CAPABILITIES = (M.MAV_PROTOCOL_CAPABILITY_MISSION_INT | M.MAV_PROTOCOL_CAPABILITY_COMMAND_INT |
                M.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE | M.MAV_PROTOCOL_CAPABILITY_MAVLINK2)
FIRMWARE_VERSION = (0, 4, 0)    # major, minor, patch of this firmware: AUTOPILOT_VERSION.middleware_sw_version
# flight_sw_version is the PX4 release whose dialect and behaviour this emulates: QGroundControl
# warns ("supports PX4 Pro firmware Version 1.4.1 and above") on anything older, 0 included
PX4_COMPATIBLE_VERSION = (1, 15, 0)
FIRMWARE_VERSION_TYPE_DEV = 0
UID_PREFIX = 0x5153_4954_0000_0000   # "QSIT": uid = prefix | system id, stable across reboots
MAX_CELLS = 10                       # BATTERY_STATUS.voltages
NO_CELL_MV = 65535


def base_mode(src: StreamSources) -> int:
    main, _ = px4_modes.of_nav(src.commander.mode)
    mode = M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | M.MAV_MODE_FLAG_STABILIZE_ENABLED | \
        M.MAV_MODE_FLAG_GUIDED_ENABLED           # PX4 get_mavlink_navigation_mode()
    mode |= M.MAV_MODE_FLAG_AUTO_ENABLED if main == "AUTO" else M.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED
    if src.commander.armed:
        mode |= M.MAV_MODE_FLAG_SAFETY_ARMED
    return mode


def system_status(src: StreamSources) -> int:
    c = src.commander
    if c.failsafe:
        return M.MAV_STATE_CRITICAL
    return M.MAV_STATE_ACTIVE if c.armed else M.MAV_STATE_STANDBY


def heartbeat(src: StreamSources, mav, now: int) -> list:
    custom = px4_modes.custom_mode(*px4_modes.of_nav(src.commander.mode))
    return [mav.heartbeat_encode(M.MAV_TYPE_QUADROTOR, M.MAV_AUTOPILOT_PX4, base_mode(src), custom,
                                 system_status(src))]


def geofence_bits(src: StreamSources) -> tuple[int, int]:
    """(present and enabled, healthy) MAV_SYS_STATUS_GEOFENCE bits, as PX4's health report gives
    them: present and enabled when GF_ACTION acts and a fence exists (GF_MAX_HOR_DIST or
    GF_MAX_VER_DIST > 0, or uploaded zones); healthy unless the vehicle is outside it. (A health bit is set for what
    is not present too, as PX4 sets it for every component without an error: MAVProxy's fence
    module says "fence breach" on a clear health bit whatever the present bit says.)"""
    p = src.params.get
    gh, gv = p("GF_MAX_HOR_DIST"), p("GF_MAX_VER_DIST")
    c, est = src.commander, src.view.estimate
    loaded, outside = fence_status(c)                  # an uploaded fence (MISSION_TYPE_FENCE)
    present = GEOFENCE_BIT if int(p("GF_ACTION")) != 0 and (gh > 0.0 or gv > 0.0 or loaded) else 0
    breached = bool(c.failsafe and "geofence" in c.failsafe) or outside
    if present and est is not None and c.home_ned is not None and c.armed:
        (hn, he, hd), (n, e, d) = c.home_ned, est.pos_ned_m
        breached = breached or (gh > 0.0 and math.hypot(n - hn, e - he) > gh) or (gv > 0.0 and hd - d > gv)
    return present, 0 if breached else GEOFENCE_BIT


def sys_status(src: StreamSources, mav, now: int) -> list:
    v = src.view
    health = v.sensor_health_bits() & SENSOR_BITS
    fence_present, fence_health = geofence_bits(src)
    present = SENSOR_BITS | PREARM_BIT | fence_present
    health |= fence_health
    if src.commander.prearm_failure() is None:
        health |= PREARM_BIT
    b = v.batteries()
    volt_mv = int(b[0].voltage_v * 1000) if b and math.isfinite(b[0].voltage_v) else 65535
    amps_ca = int(sum(x.current_a for x in b) * 100) if b else -1
    remaining = int(min(x.remaining for x in b) * 100) if b and all(x.remaining >= 0 for x in b) else -1
    overruns, late, p99_us = v.loop_timing()
    # drop_rate_comm / errors_comm: GCS input the budget dropped, and every bad, dropped or
    # rate-limited input (gcs/input_budget.py). errors_count1..4 are autopilot-specific: sim-link bad input, task overruns, and in
    # real time the ticks that started > 0.5 ms late and the p99 tick-start lateness [us]
    return [mav.sys_status_encode(present, present, health, min(int(v.load() * 1000), 1000), volt_mv,
                                  amps_ca, remaining, src.drop_rate_cpct(), src.bad_input_total() % 65536,
                                  v.bad_input_count() % 65536, min(overruns, 65535), min(late, 65535),
                                  min(int(p99_us), 65535))]


def extended_sys_state(src: StreamSources, mav, now: int) -> list:
    return [mav.extended_sys_state_encode(M.MAV_VTOL_STATE_UNDEFINED, src.commander.landed_state())]


def battery_status(src: StreamSources, mav, now: int) -> list:
    """One BATTERY_STATUS per pack."""
    cells = src.params.get("BAT_N_CELLS")
    out = []
    for b in src.view.batteries():
        volts = [NO_CELL_MV] * MAX_CELLS            # per cell [mV]
        if math.isfinite(b.voltage_v):
            for i in range(min(int(cells), MAX_CELLS)):
                volts[i] = min(int(b.voltage_v / cells * 1000), NO_CELL_MV - 1)
        amps_ca = int(b.current_a * 100) if math.isfinite(b.current_a) else -1
        remaining = int(round(b.remaining * 100)) if b.remaining >= 0 else -1
        out.append(mav.battery_status_encode(b.index, M.MAV_BATTERY_FUNCTION_ALL, M.MAV_BATTERY_TYPE_LIPO,
                                             32767, volts, amps_ca, -1, -1, remaining))
    return out


def _packed(version: tuple[int, int, int]) -> int:
    major, minor, patch = version
    return (major << 24) | (minor << 16) | (patch << 8) | FIRMWARE_VERSION_TYPE_DEV


def autopilot_version(src: StreamSources, mav, now: int) -> list:
    return [mav.autopilot_version_encode(CAPABILITIES, _packed(PX4_COMPATIBLE_VERSION), _packed(FIRMWARE_VERSION),
                                         0, 0, list(b"quadsitl"), [0] * 8, [0] * 8, 0, 0,
                                         UID_PREFIX | src.system_id)]


STREAMS = {"HEARTBEAT": heartbeat, "SYS_STATUS": sys_status, "EXTENDED_SYS_STATE": extended_sys_state,
           "BATTERY_STATUS": battery_status, "AUTOPILOT_VERSION": autopilot_version}
