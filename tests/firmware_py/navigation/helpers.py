"""A perfect-tracking vehicle for navigator tests: the estimate follows the reference (with an
optional lag), so the Commander's logic is tested without the plant or a controller."""
from __future__ import annotations

import math

from firmware_py.messages import StateEstimate
from firmware_py.navigation.commander import Commander
from firmware_py.navigation.modes import NavState, Outcome
from firmware_py.storage.mission_store import MissionItem
from firmware_py.storage.param_table import TABLE
from quadsitl_common import mission_items as mi

ORIGIN = (-15.7939, -47.8828, 1172.0)
DT_US = 2500                      # 400 Hz
NAV_EVERY = 8                     # navigate() at 50 Hz, after update(), as the Vehicle's task table runs it
# MAV_CMD numbers, short
WP, LOITER_UNLIM, LOITER_TIME, RTL, LAND, TAKEOFF = (mi.CMD_NAV_WAYPOINT, mi.CMD_NAV_LOITER_UNLIM,
                                                     mi.CMD_NAV_LOITER_TIME, mi.CMD_NAV_RETURN_TO_LAUNCH,
                                                     mi.CMD_NAV_LAND, mi.CMD_NAV_TAKEOFF)
JUMP, SPEED, CAM_TRIGG_DIST, LAND_START = (mi.CMD_DO_JUMP, mi.CMD_DO_CHANGE_SPEED,
                                           mi.CMD_DO_SET_CAM_TRIGG_DIST, mi.CMD_DO_LAND_START)
DELAY, LOITER_TO_ALT, SERVO = mi.CMD_NAV_DELAY, mi.CMD_NAV_LOITER_TO_ALT, mi.CMD_DO_SET_SERVO
ROI_LOCATION, ROI_NONE = mi.CMD_DO_SET_ROI_LOCATION, mi.CMD_DO_SET_ROI_NONE
IMAGE_START, IMAGE_STOP = mi.CMD_IMAGE_START_CAPTURE, mi.CMD_IMAGE_STOP_CAPTURE


class FakeParams:
    def __init__(self, **overrides):
        self.values = {p.name: p.default for p in TABLE}
        for k, v in overrides.items():
            assert k in self.values, k
            self.values[k] = v

    def get(self, name):
        return self.values[name]


class MissionLog:
    """What the GCS mission service reads of the Commander's mission, as a test sees it: every
    item reached in order (the service announces the newest), the state, the mode, the current item."""

    def __init__(self, commander: Commander):
        self.cmd = commander
        self._reached: list[int] = []
        self._serial = commander.mission.reached_serial

    def poll(self) -> None:
        m = self.cmd.mission
        if m.reached_serial != self._serial:
            assert m.reached_serial == self._serial + 1, "two items reached between polls"
            self._serial = m.reached_serial
            self._reached.append(m.last_reached)

    @property
    def reached(self) -> list[int]:
        self.poll()
        return self._reached

    @property
    def mission_state(self) -> int:
        return self.cmd.mission.state

    @property
    def mission_mode(self) -> int:
        return self.cmd.mission.mode

    @property
    def current(self) -> int:
        return self.cmd.mission.current

    def replace(self, items):
        """A new mission from the GCS (the mission service's upload)."""
        self.poll()
        self.cmd.load_mission(tuple(items))
        self.poll()


def item(seq, command, x=0.0, y=0.0, z=0.0, frame=6, p1=0.0, p2=0.0, p3=0.0, p4=math.nan):
    """A MissionItem from degrees (global frames) or metres (LOCAL_NED)."""
    scale = 1e4 if frame == 1 else (1.0 if frame == 2 else 1e7)
    return MissionItem(seq, frame, command, (p1, p2, p3, p4), round(x * scale), round(y * scale), z)


def ll(n_m, e_m):
    """Latitude, longitude of a point n_m north, e_m east of ORIGIN."""
    from quadsitl_common.geodesy import ned_to_geodetic
    lat, lon, _ = ned_to_geodetic(n_m, e_m, 0.0, ORIGIN)
    return lat, lon


class SimVehicle:
    """Drives a Commander: each tick the estimate moves to the reference (first-order lag tau_s)."""

    def __init__(self, commander: Commander, tau_s: float = 0.0):
        self.cmd = commander
        self.t_us = 0
        self.pos = [0.0, 0.0, 0.0]
        self.vel = [0.0, 0.0, 0.0]
        self.yaw = 0.0
        self.tau = tau_s
        self.refs = []            # (t_s, Reference)
        self.ticks = 0
        self.texts: list[str] = []
        self.log = MissionLog(commander)

    def estimate(self):
        return StateEstimate(self.t_us, tuple(self.pos), tuple(self.vel), (0.0, 0.0, self.yaw),
                             (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), ORIGIN, True)

    def step(self):
        est = self.estimate()
        self.log.poll()
        ref = self.cmd.update(est)
        if self.ticks % NAV_EVERY == 0:
            self.cmd.navigate(est)
            self.log.poll()
        self.ticks += 1
        self.t_us += DT_US
        dt = DT_US * 1e-6
        if ref is not None:
            self.refs.append((self.t_us * 1e-6, ref))
            if self.tau <= 0:
                new = list(ref.pos_ned_m)
            else:
                k = dt / self.tau
                new = [p + k * (r - p) for p, r in zip(self.pos, ref.pos_ned_m)]
            new[2] = min(new[2], 0.0)          # the ground
            self.vel = [(a - b) / dt for a, b in zip(new, self.pos)]
            self.pos = new
            self.yaw = ref.yaw_rad
        else:
            self.vel = [0.0, 0.0, 0.0]
        return ref

    def run(self, seconds, until=None):
        for _ in range(round(seconds * 1e6 / DT_US)):
            self.step()
            if until is not None and until():
                return True
        return False


def make(items=None, tau_s=0.0, **params):
    """A Commander with ``items`` loaded (None: no mission) on a SimVehicle; its MissionLog is ``sim.log``."""
    texts = []
    cmd = Commander(FakeParams(**params), lambda sev, text: texts.append(text))
    if items is not None:
        cmd.load_mission(tuple(items))
    sim = SimVehicle(cmd, tau_s)
    sim.texts = texts
    sim.step()          # one estimate so arming has something to check
    return cmd, sim


def inspection(n=5, alt=5.0):
    """Take-off, then n waypoints 20 m apart zig-zagging 10 m east-west."""
    return [item(0, TAKEOFF, z=alt)] + [item(i, WP, *ll(20.0 * i, 10.0 * (i % 2)), z=alt + i)
                                        for i in range(1, n + 1)]


def speed(v):
    return math.sqrt(sum(x * x for x in v))


def fly_mission(items, seconds=300.0, tau_s=0.3, **params):
    """Armed and started on ``items``: (the MissionLog, the Commander, the SimVehicle)."""
    cmd, sim = make(items, tau_s=tau_s, **params)
    assert cmd.arm().outcome is Outcome.ACCEPTED
    assert cmd.mission_start().outcome is Outcome.ACCEPTED
    return sim.log, cmd, sim


def airborne(alt_m, **params):
    """Armed, taken off to ``alt_m`` and loitering there: (the Commander, the SimVehicle)."""
    cmd, sim = make(**params)
    cmd.arm()
    cmd.takeoff(alt_m)
    assert sim.run(30, until=lambda: cmd.nav is NavState.LOITER)
    return cmd, sim
