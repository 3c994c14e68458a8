"""What the GCS services read of the rest of the firmware, as typed seams.

Three views: the commander (arming, modes, the navigation commands, home), the vehicle
(estimate, reference, sensors, loop health: ``vehicle.Vehicle``) and the parameter store
(``storage.params.ParamStore``). The services call exactly these members and nothing else,
so a fake that implements a Protocol fully stands in for the real room in the tests.
"""
from __future__ import annotations

from typing import Protocol, Sequence

from ..messages import BatterySample, GpsSample, Reference, StateEstimate
from ..navigation.commander import CommandResult, NavState


class CommanderView(Protocol):
    """The commander (``navigation.commander.Commander``) as the GCS services use it."""
    armed: bool
    landed: bool
    nav: NavState
    home_ned: tuple[float, float, float] | None     # NED [m] about the estimator origin
    failsafe: str | None                            # why a failsafe is active, None when none
    camera_triggers: list[int]                      # time_us of each photo not yet announced

    @property
    def mode(self) -> NavState:
        """The mode a GCS sees (on the ground, the mode chosen there)."""

    @property
    def home_geodetic(self) -> tuple[float, float, float] | None:
        """Home (lat deg, lon deg, alt m AMSL), None while unknown."""

    def landed_state(self) -> int:
        """MAV_LANDED_STATE."""

    def prearm_failure(self) -> str | None:
        """Why arming would fail now, None when it would pass."""

    def arm(self, force: bool = False) -> CommandResult: ...
    def disarm(self, force: bool = False) -> CommandResult: ...

    def takeoff(self, altitude_m: float | None = None) -> CommandResult:
        """Climb to `altitude_m` above home (None: MIS_TAKEOFF_ALT)."""

    def land(self) -> CommandResult: ...
    def rtl(self) -> CommandResult: ...
    def set_mode(self, nav: NavState) -> CommandResult: ...
    def mission_start(self, first_seq: int | None = None) -> CommandResult: ...
    def set_mission_current(self, seq: int, reset: bool = False) -> CommandResult: ...
    def change_speed(self, speed_m_s: float) -> CommandResult: ...

    def reposition(self, lat_deg: float, lon_deg: float, alt_amsl_m: float, yaw_rad: float) -> CommandResult:
        """Go to the position and hold there; NaN yaw keeps the heading."""

    def orbit(self, radius_m: float, velocity_m_s: float, yaw_behaviour: float,
              lat_deg: float, lon_deg: float, alt_amsl_m: float) -> CommandResult:
        """DO_ORBIT (NaN: "not set", as PX4 reads it)."""

    def change_altitude(self, alt_amsl_m: float) -> CommandResult: ...
    def condition_yaw(self, angle_deg: float, rate_deg_s: float, direction: float, relative: float) -> CommandResult: ...

    def set_home(self, use_current: bool, lat_deg: float, lon_deg: float, alt_amsl_m: float) -> CommandResult:
        """DO_SET_HOME: here, or the point (NaN altitude: the present home's)."""

    def land_start(self) -> CommandResult: ...
    def set_trigger_distance(self, dist_m: float) -> CommandResult | None: ...
    def start_capture(self, interval_s: float, count: float) -> CommandResult: ...
    def stop_capture(self) -> CommandResult: ...

    def gcs_heartbeat(self, now_us: int) -> None:
        """A ground station said HEARTBEAT (the data-link-loss failsafe watches these)."""


class VehicleView(Protocol):
    """The vehicle (``vehicle.Vehicle``): what telemetry reports and commands check."""
    estimate: StateEstimate | None
    reference: Reference | None                     # what the controller tracks, None when idle
    last_gps: GpsSample | None

    def batteries(self) -> Sequence[BatterySample]: ...
    def pwm_us(self) -> Sequence[float]: ...

    def load(self) -> float:
        """Fraction of the loop period the tasks use."""

    def loop_timing(self) -> tuple[int, int, float]:
        """(task overruns, late ticks, p99 tick-start lateness us)."""

    def bad_input_count(self) -> int:
        """Datagrams the sim link ignored."""

    def sensor_health_bits(self) -> int:
        """MAV_SYS_STATUS_SENSOR bits of the sensors that are healthy now."""

    def geodetic(self) -> tuple[float, float, float]:
        """The estimate as (lat deg, lon deg, alt m AMSL); only with an estimator origin."""

    def home_altitude_amsl(self) -> float | None: ...

    def truth(self) -> object | None:
        """The plant's last HIL_STATE_QUATERNION, None on a HAL without truth."""

    def attitude_target(self) -> tuple[float, float, float] | None:
        """(roll, pitch, yaw) [rad] the controller steers to, None when idle."""

    def estimator_test_ratios(self) -> tuple[float, float]:
        """(GPS velocity, GPS horizontal position) innovation test ratios of the last fix."""


class EepromView(Protocol):
    def write_time_us(self, n_bytes: int) -> int:
        """How long writing `n_bytes` takes on this board's memory [us]."""


class ParamRow(Protocol):
    name: str
    type: str                                       # "INT32" or "REAL32"


class LoadReportView(Protocol):
    problem: str | None


class ParamStoreView(Protocol):
    """The parameter store (``storage.params.ParamStore``)."""
    eeprom: EepromView

    @property
    def count(self) -> int: ...

    def names(self) -> list[str]: ...
    def index_of(self, name: str) -> int: ...
    def row(self, name: str) -> ParamRow: ...
    def by_index(self, i: int) -> tuple[ParamRow, float | int]: ...
    def get(self, name: str) -> float | int: ...

    def set(self, name: str, value: object) -> tuple[bool, str]:
        """(accepted, reason naming the parameter when refused)."""

    def load(self) -> LoadReportView: ...
    def reset_to_defaults(self) -> None: ...

    def save(self) -> int:
        """Persist; the payload size in bytes. Raises EepromError (or OSError) on failure."""

