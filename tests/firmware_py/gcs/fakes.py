"""Fakes for the GcsServices specs: a link, a clock, a commander and a vehicle view that
implement the Protocols of gcs/views.py fully, and a client that talks to the services over
the fake link. No tests here."""
import math

from firmware_py.gcs.services import GcsServices
from firmware_py.hal.storage import MemoryStorage
from firmware_py.messages import BatterySample, GpsSample, Reference, StateEstimate
from firmware_py.navigation.commander import CommandResult, NavState, Outcome
from firmware_py.storage.boards import BOARDS
from firmware_py.storage.eeprom import Eeprom
from firmware_py.storage.param_table import TABLE
from firmware_py.storage.params import ParamStore
from quadsitl_common.mavlink_udp import mavlink as M, new_codec, parse_datagram

TICK_US = 2500
ORIGIN = (-15.7939, -47.8828, 1172.0)


class FakeLink:
    def __init__(self, name="gcs"):
        self.name, self.inbox, self.sent = name, [], []

    def send(self, data):
        self.sent.append(data)

    def receive(self, max_datagrams=1 << 16):
        out, self.inbox = self.inbox[:max_datagrams], self.inbox[max_datagrams:]
        return out


class FakeClock:
    def __init__(self, t_us=10_000_000):
        self.t_us = t_us

    def now_us(self):
        return self.t_us


class FakeCommander:
    """The commander API the services code against; every command is recorded and answered
    with `self.results.get(name, ACCEPTED)`."""

    def __init__(self):
        self.armed, self.landed, self.nav = False, True, NavState.IDLE
        self.home_ned = None
        self.home_geodetic = None
        self.failsafe = None
        self.camera_triggers = []
        self.prearm = None
        self.calls = []
        self.results = {}
        self.heartbeats = []

    @property
    def mode(self):
        return self.nav

    def _do(self, name, *args):
        self.calls.append((name, *args))
        return self.results.get(name, CommandResult(Outcome.ACCEPTED))

    def landed_state(self):
        return M.MAV_LANDED_STATE_IN_AIR if self.armed and not self.landed else M.MAV_LANDED_STATE_ON_GROUND

    def prearm_failure(self):
        return self.prearm

    def arm(self, force=False):
        r = self._do("arm", force)
        if r.outcome is Outcome.ACCEPTED:
            self.armed = True
        return r

    def disarm(self, force=False):
        r = self._do("disarm", force)
        if r.outcome is Outcome.ACCEPTED:
            self.armed = False
        return r

    def takeoff(self, altitude_m=None):
        return self._do("takeoff", altitude_m)

    def land(self):
        return self._do("land")

    def orbit(self, radius_m, velocity_m_s, yaw_behaviour, lat_deg, lon_deg, alt_amsl_m):
        return self._do("orbit", radius_m, velocity_m_s, yaw_behaviour, lat_deg, lon_deg, alt_amsl_m)

    def change_altitude(self, alt_amsl_m):
        return self._do("change_altitude", alt_amsl_m)

    def condition_yaw(self, angle_deg, rate_deg_s, direction, relative):
        return self._do("condition_yaw", angle_deg, rate_deg_s, direction, relative)

    def set_home(self, use_current, lat_deg, lon_deg, alt_amsl_m):
        return self._do("set_home", use_current, lat_deg, lon_deg, alt_amsl_m)

    def start_capture(self, interval_s, count):
        return self._do("start_capture", interval_s, count)

    def stop_capture(self):
        return self._do("stop_capture")

    def rtl(self):
        return self._do("rtl")

    def mission_start(self, first_seq=None):
        return self._do("mission_start", first_seq)

    def set_mode(self, nav):
        r = self._do("set_mode", nav)
        if r.outcome is Outcome.ACCEPTED:
            self.nav = nav
        return r

    def set_mission_current(self, seq, reset=False):
        return self._do("set_mission_current", seq, reset)

    def change_speed(self, m_s):
        return self._do("change_speed", m_s)

    def reposition(self, lat, lon, alt_amsl, yaw_rad):
        return self._do("reposition", lat, lon, alt_amsl, yaw_rad)

    def land_start(self):
        return self._do("land_start")

    def set_trigger_distance(self, dist_m):
        self.calls.append(("set_trigger_distance", dist_m))     # the real one answers nothing

    def gcs_heartbeat(self, now_us):
        self.heartbeats.append(now_us)


class FakeView:
    def __init__(self):
        self.estimate = StateEstimate(10_000_000, (1.0, 2.0, -3.0), (0.5, 0.0, -0.2), (0.1, -0.05, 0.5),
                                      (0.01, 0.02, 0.03), (0.5, 0.0, -0.2), (0.0, 0.0, 0.0), ORIGIN, True)
        self.packs = [BatterySample(0, 0, 12.0, 3.0, 0.8), BatterySample(0, 1, 11.4, 2.0, 0.6)]
        self.last_gps = GpsSample(9_900_000, -15.79391, -47.88281, 1175.0, (0.0, 1.0, 0.0), 3, 0.8, 1.2, 12)
        self.reference = Reference((1.0, 2.0, -3.5), (0.5, 0.0, -0.1), (0.0, 0.1, 0.0), 0.3, 0.05)
        self.truth_msg = None
        self.timing = (0, 0, 0.0)          # (task overruns, late ticks, p99 lateness us)

    def truth(self):
        return self.truth_msg

    def attitude_target(self):
        return (0.1, -0.2, 0.3)

    def estimator_test_ratios(self):
        return 0.25, 0.5

    def batteries(self):
        return self.packs

    def pwm_us(self):
        return (1500.0, 1500.0, 1500.0, 1500.0)

    def load(self):
        return 0.25

    def bad_input_count(self):
        return 0

    def loop_timing(self):
        return self.timing

    def sensor_health_bits(self):
        return 0xFFFFFFFF

    def geodetic(self):
        return (-15.79389, -47.88278, ORIGIN[2] + 3.0)

    def home_altitude_amsl(self):
        return ORIGIN[2]


def param_store(board="pixhawk"):
    eeprom = Eeprom(MemoryStorage(BOARDS[board].storage_bytes), board)
    eeprom.mount(lambda: None)
    params = ParamStore(TABLE, eeprom)
    params.load()
    return params


def quiet_home(gcs):
    """No HOME_POSITION broadcast unless home moves (or a test sets `streams.home.next_us`)."""
    gcs.streams.home.next_us = 1 << 62
    gcs.streams.home.sent = gcs.home()


class Bench:
    """GcsServices on two fake links with the fakes above, and a pymavlink client (255/190)."""

    def __init__(self, streams=False, missions=None, board="pixhawk"):
        self.clock, self.links = FakeClock(), [FakeLink("gcs"), FakeLink("api")]
        self.commander, self.view, self.params = FakeCommander(), FakeView(), param_store(board)
        self.gcs = GcsServices(self.links, system_id=1, params=self.params, commander=self.commander,
                               view=self.view, clock=self.clock, missions=missions)
        if not streams:
            for ls in self.gcs.links:
                ls.intervals_us = {}
        self.client = new_codec(255, 190)
        self.rx = new_codec(255, 190)
        quiet_home(self.gcs)

    def send(self, msg, link=0):
        self.links[link].inbox.append(msg.pack(self.client))

    def tick(self, dt_us=TICK_US, link=0):
        """Advance the clock, run the services once; everything sent on `link`, decoded."""
        self.clock.t_us += dt_us
        for lk in self.links:
            lk.sent.clear()
        self.gcs.update()
        return [m for d in self.links[link].sent for m in parse_datagram(self.rx, d)[0]]

    def command(self, command, *params, confirmation=0, link=0, target=(1, 1)):
        p = [*params, *[math.nan] * (7 - len(params))]
        self.send(self.client.command_long_encode(*target, command, confirmation, *p), link)
        return self.tick(link=link)

    def command_int(self, command, frame, p1, p2, p3, p4, x, y, z, link=0):
        self.send(self.client.command_int_encode(1, 1, frame, command, 0, 0, p1, p2, p3, p4, x, y, z), link)
        return self.tick(link=link)


def of_type(msgs, name):
    return [m for m in msgs if m.get_type() == name]


def ack(msgs, command):
    acks = [m for m in of_type(msgs, "COMMAND_ACK") if m.command == command]
    assert len(acks) == 1, f"expected one COMMAND_ACK for {command}, got {msgs}"
    return acks[0]
