"""The vehicle: the task table and the data flow between modules. No I/O of its own.

    sensors -> estimator -> commander (reference) -> controller -> pwm out     every tick
    gcs services (receive every tick; each stream when it is due)              every tick
    navigator (mission items, RTL, landing, failsafes) 50 Hz, battery monitor 10 Hz,
    parameter persistence 1 Hz

Everything it touches in the world goes through the Hal.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol, runtime_checkable

from quadsitl_common.geodesy import ned_to_geodetic

from .control.common import IdleLaw
from .hal import Hal, StorageError
from .messages import SensorFrame, StateEstimate
from .scheduler import Scheduler, Task

if TYPE_CHECKING:
    from .estimation.estimator import Estimator

MAV_SEVERITY = {"emergency": 0, "alert": 1, "critical": 2, "error": 3, "warning": 4, "notice": 5,
                "info": 6}
SENSOR_GYRO, SENSOR_ACCEL, SENSOR_MAG, SENSOR_BARO = 1, 2, 4, 8
SENSOR_GPS, SENSOR_MOTORS, SENSOR_AHRS, SENSOR_BATTERY = 32, 1 << 15, 1 << 21, 1 << 25
SENSOR_STALE_US = 500_000
NAVIGATOR_MAX_HZ = 50


def navigator_rate_hz(loop_rate_hz: int) -> int:
    """The navigator's decisions (waypoint reached? link silent too long?) need tens of Hz, not
    the loop rate: 50 Hz, or the fastest slower rate that divides the loop rate (a task table
    rate must, and SCHED_LOOP_RATE need not be a multiple of 50)."""
    return next(r for r in range(min(NAVIGATOR_MAX_HZ, int(loop_rate_hz)), 0, -1) if loop_rate_hz % r == 0)


@runtime_checkable
class SteersToEulerAngles(Protocol):
    """A law that computes the attitude it steers to (the ISMC's desired angles)."""
    desired_euler: tuple[float, float, float]


@dataclass
class Outputs:
    volts: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    pwm_us: tuple[float, ...] = (1000.0, 1000.0, 1000.0, 1000.0)
    nonfinite_count: int = 0


class Vehicle:
    def __init__(self, hal: Hal, *, params, estimator: Estimator, controller_factory, pwm_mapper, commander,
                 loop_rate_hz: int, timer, log=print, extra_tasks=()):
        self.hal = hal
        self.params = params
        self.estimator = estimator
        # the controller is rebuilt from the parameters at every arming (CTRL_TYPE, ISMC gains)
        self.controller_factory = controller_factory
        try:
            self.controller = controller_factory()
        except ValueError as exc:          # no law can be built: the prearm check says why
            self.controller = IdleLaw()
            log(f"firmware_py: no controller ({exc})")
        self.pwm_mapper = pwm_mapper
        self.commander = commander
        self.log = log
        self.frame: SensorFrame | None = None
        self.last_gps = None            # the newest GpsSample (GPS_RAW_INT), None before the first
        self.estimate: StateEstimate | None = None
        self.reference = None
        self.out = Outputs()
        self.services = None            # GcsServices, attached by the builder
        self._last_seen_us = {"mag": None, "baro": None, "gps": None}
        self._was_armed = False
        # budgets [us] for this Python firmware on the reference machine; the sum stays below
        # the 2500 us tick at 400 Hz so a real-time run without faults shows (almost) no overrun
        self.scheduler = Scheduler(loop_rate_hz, [
            Task(self.run_estimator, loop_rate_hz, 800, name="estimator"),
            Task(self.run_commander, loop_rate_hz, 200, name="commander"),
            Task(self.run_controller, loop_rate_hz, 400, name="controller"),
            Task(self.run_pwm_out, loop_rate_hz, 300, name="pwm_out"),
            Task(self.run_gcs, loop_rate_hz, 600, priority=1, name="gcs"),
            Task(self.run_navigator, navigator_rate_hz(loop_rate_hz), 300, priority=1, name="navigator"),
            Task(self.run_battery_monitor, 10, 100, priority=2, name="battery"),
            Task(self.run_param_save, 1, 20_000, priority=3, name="param_save"),
            *extra_tasks,
        ], timer=timer)

    # ------------------------------------------------------------------ fast tasks
    def tick(self, frame: SensorFrame) -> None:
        self.frame = frame
        now, seen = frame.imu.time_us, self._last_seen_us
        if frame.mag is not None:
            seen["mag"] = now
        if frame.baro is not None:
            seen["baro"] = now
        if frame.gps is not None:
            seen["gps"] = now
            self.last_gps = frame.gps
        self.scheduler.tick()

    def run_estimator(self) -> None:
        self.estimate = self.estimator.update(self.frame, self.out.volts)

    def run_commander(self) -> None:
        self.reference = self.commander.update(self.estimate)

    def run_navigator(self) -> None:
        """After the tick's outputs: what it decides (a new target, a landing) the reference
        follows from the next tick."""
        self.commander.navigate(self.estimate)

    def run_controller(self) -> None:
        armed = self.commander.armed
        if armed != self._was_armed:
            if armed:
                try:
                    self.controller = self.controller_factory()
                except ValueError as exc:      # keep the previous law rather than fly none
                    self.notify("error", f"controller not rebuilt: {exc}")   # long texts go out in chunks
            self.controller.reset()          # integrators start from zero at every arming
            self._was_armed = armed
        self.controller.armed = armed and self.reference is not None
        if self.reference is None:
            self.out.volts = (0.0, 0.0, 0.0, 0.0)
            return
        result = self.controller.update(self.estimate, self.reference)
        if result.nonfinite:
            self.out.nonfinite_count += 1
            if self.out.nonfinite_count == 1:
                self.notify("critical", "controller output not finite: holding hover volts")
        self.out.volts = result.volts_v

    def run_pwm_out(self) -> None:
        armed = self.commander.armed
        self.out.pwm_us = self.pwm_mapper(self.out.volts, armed and self.reference is not None)
        self.hal.pwm.write(self.out.pwm_us, armed)

    def run_gcs(self) -> None:
        if self.services is not None:
            self.services.update()

    def run_battery_monitor(self) -> None:
        """Feed the battery failsafe: the state of charge of the emptiest pack (-1: unknown)."""
        packs = self.batteries()
        known = [b.remaining for b in packs if math.isfinite(b.remaining) and b.remaining >= 0.0]
        self.commander.battery(min(known) if known else -1.0)
        if len(packs) == 4:                 # one pack per motor: Bar-Shalom's M (seed 001 eq. 6.44)
            self.controller.pack_voltages([b.voltage_v for b in packs])

    def run_param_save(self) -> None:
        try:
            self.params.save()
        except (StorageError, OSError) as exc:   # a full or failing EEPROM must not stop the loop
            self.notify("error", f"parameter save failed: {exc}"[:50])

    # ------------------------------------------------------------------ views for services
    def notify(self, severity: str | int, text: str) -> None:
        sev = MAV_SEVERITY[severity] if isinstance(severity, str) else severity
        self.log(f"firmware_py: {text}")
        if self.services is not None:
            self.services.statustext(sev, text)

    def pwm_us(self):
        return self.out.pwm_us

    def batteries(self):
        return self.hal.sensors.batteries()

    def estimator_test_ratios(self) -> tuple[float, float]:
        """(GPS velocity, GPS horizontal position) innovation test ratios of the last fix."""
        e = self.estimator
        return e.gps_vel_test_ratio, e.gps_pos_test_ratio

    def attitude_target(self) -> tuple[float, float, float] | None:
        """The attitude the controller steers to (roll, pitch, yaw rad): the ISMC's desired
        angles, or the state feedback's x_ref (level, the reference yaw); None when idle."""
        if self.reference is None or not self.commander.armed:
            return None
        if self.reference.attitude_rad is not None:       # ALTCTL: the attitude it holds
            return tuple(self.reference.attitude_rad)
        if isinstance(self.controller, SteersToEulerAngles):
            return tuple(self.controller.desired_euler)
        return (0.0, 0.0, self.reference.yaw_rad)

    def truth(self):
        """The plant's last HIL_STATE_QUATERNION (None before the first, or from a sim link
        that has no truth)."""
        return self.hal.sensors.truth

    def load(self) -> float:
        return self.scheduler.load

    def loop_timing(self) -> tuple[int, int, float]:
        """(task overruns, ticks started > 0.5 ms late, p99 tick-start lateness us); the last
        two from the real-time pacer (hal/pacing.py), zero in lockstep."""
        pacer = self.hal.sensors.pacer
        if pacer is None:
            return self.scheduler.overruns(), 0, 0.0
        return self.scheduler.overruns(), pacer.late_count, pacer.lateness_percentiles_us()[1]

    def bad_input_count(self) -> int:
        return sum(self.hal.sensors.stats.counts.values())

    def geodetic(self):
        est = self.estimate
        return ned_to_geodetic(*est.pos_ned_m, est.origin)

    def home_altitude_amsl(self) -> float | None:
        est, home = self.estimate, self.commander.home_ned
        if est is None or est.origin is None:
            return None
        return est.origin[2] - (home[2] if home else 0.0)

    def sensor_health_bits(self) -> int:
        now = self.frame.imu.time_us if self.frame else 0
        bits = SENSOR_GYRO | SENSOR_ACCEL | SENSOR_MOTORS
        for name, bit in (("mag", SENSOR_MAG), ("baro", SENSOR_BARO), ("gps", SENSOR_GPS)):
            seen = self._last_seen_us[name]
            if seen is not None and now - seen < (2_000_000 if name == "gps" else SENSOR_STALE_US):
                bits |= bit
        if self.estimate is not None and self.estimate.valid:
            bits |= SENSOR_AHRS
        b = self.batteries()
        if b and all(x.remaining < 0 or x.remaining > 0.0 for x in b) and \
                all(math.isfinite(x.voltage_v) for x in b):
            bits |= SENSOR_BATTERY
        return bits

    @property
    def estimate_view(self):
        return self.estimate
