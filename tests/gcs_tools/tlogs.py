"""Telemetry logs written by hand for the flight-log, report and reader tests: a Tlog that writes
records as MAVProxy does, and the quaternion of Z-Y-X Euler angles."""
import struct

from pymavlink.dialects.v20 import common as mavlink2

from quadsitl_common.rotations import quat_from_euler

M = mavlink2
HOME = (-15.7939, -47.8828, 1172.0)
PX4_LOITER = (4 << 16) | (3 << 24)          # PX4 custom_mode main AUTO, sub LOITER
PX4_TAKEOFF = (4 << 16) | (2 << 24)


class Tlog:
    """Writes tlog records (8-byte big-endian wall time in us + the MAVLink frame) as MAVProxy does."""

    def __init__(self, path, sysid=1, compid=1):
        self.path = path
        self.f = open(path, "wb")
        self.mavs = {}
        self.sysid, self.compid = sysid, compid
        self.wall_us = 1_700_000_000_000_000

    def mav(self, sysid=None, compid=None):
        key = (sysid or self.sysid, compid or self.compid)
        if key not in self.mavs:
            self.mavs[key] = M.MAVLink(None, srcSystem=key[0], srcComponent=key[1])
        return self.mavs[key]

    def add(self, make, *, sysid=None, compid=None, wall_step_us=1000):
        """``make(mav)`` returns a message; the wall clock advances slower than the vehicle's."""
        mav = self.mav(sysid, compid)
        self.wall_us += wall_step_us
        self.f.write(struct.pack(">Q", self.wall_us) + make(mav).pack(mav))

    def heartbeat(self, custom_mode=PX4_LOITER, armed=False, **kw):
        base = M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (M.MAV_MODE_FLAG_SAFETY_ARMED if armed else 0)
        self.add(lambda m: m.heartbeat_encode(M.MAV_TYPE_QUADROTOR, M.MAV_AUTOPILOT_PX4, base, custom_mode,
                                              M.MAV_STATE_ACTIVE), **kw)

    def attitude(self, t_ms, roll=0.0, **kw):
        self.add(lambda m: m.attitude_encode(t_ms, roll, 0.0, 0.0, 0.0, 0.0, 0.0), **kw)

    def close(self, tail: bytes = b""):
        self.f.write(tail)
        self.f.close()
        return self.path


def quaternion_wxyz(roll, pitch, yaw):
    """Z-Y-X Euler angles -> scalar-first quaternion, body to NED (the project's one rotation maths)."""
    return list(quat_from_euler(roll, pitch, yaw))
