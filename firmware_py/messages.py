"""Typed messages between firmware modules. Every field says its unit and frame.

Times are microseconds of the firmware clock (in lockstep: the plant's
HIL_SENSOR.time_usec). Measurements arrive in SI units; MAVLink units stay at the
HAL boundary.
"""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class ImuSample:
    time_us: int
    accel_frd_m_s2: tuple[float, float, float]   # specific force, body FRD
    gyro_frd_rad_s: tuple[float, float, float]


@dataclass(frozen=True)
class MagSample:
    time_us: int
    field_frd_gauss: tuple[float, float, float]


@dataclass(frozen=True)
class BaroSample:
    time_us: int
    pressure_pa: float
    temperature_c: float


@dataclass(frozen=True)
class GpsSample:
    time_us: int                 # when the fix was received (its data is older by the receiver latency)
    lat_deg: float
    lon_deg: float
    alt_amsl_m: float
    vel_ned_m_s: tuple[float, float, float]
    fix_type: int                # MAVLink GPS_FIX_TYPE (3 = 3D)
    eph_m: float
    epv_m: float
    satellites: int


@dataclass(frozen=True)
class BatterySample:
    time_us: int
    index: int
    voltage_v: float
    current_a: float
    remaining: float             # state of charge [0, 1], negative if unknown


@dataclass(frozen=True)
class SensorFrame:
    """Everything that arrived for one main-loop tick."""
    imu: ImuSample
    mag: MagSample | None = None
    baro: BaroSample | None = None
    gps: GpsSample | None = None


@dataclass(frozen=True)
class StateEstimate:
    time_us: int
    pos_ned_m: tuple[float, float, float]        # relative to the estimator origin (home)
    vel_ned_m_s: tuple[float, float, float]
    euler_rad: tuple[float, float, float]        # roll, pitch, yaw (Z-Y-X)
    rates_frd_rad_s: tuple[float, float, float]
    vel_body_m_s: tuple[float, float, float]
    accel_ned_m_s2: tuple[float, float, float]   # estimated kinematic acceleration
    origin: tuple[float, float, float] | None    # lat deg, lon deg, alt m AMSL of NED (0,0,0); None until set
    valid: bool                                  # attitude and position trustworthy enough to fly

    def full_state(self) -> list[float]:
        """[X, Y, Z, phi, theta, psi, U, V, W, P, Q, R] (DESIGN.md state order)."""
        return [*self.pos_ned_m, *self.euler_rad, *self.vel_body_m_s, *self.rates_frd_rad_s]


@dataclass(frozen=True)
class Reference:
    """What the navigator asks of the controller at one instant (NED, SI)."""
    pos_ned_m: tuple[float, float, float]
    vel_ned_m_s: tuple[float, float, float] = (0.0, 0.0, 0.0)
    accel_ned_m_s2: tuple[float, float, float] = (0.0, 0.0, 0.0)
    yaw_rad: float = 0.0
    yaw_rate_rad_s: float = 0.0
    # attitude hold (seed 001 sec. 6.2): roll, pitch, yaw to hold [rad]; the altitude of
    # pos_ned_m is held by the collective, the horizontal position is not held
    attitude_rad: tuple[float, float, float] | None = None
    # attitude offboard with a thrust (SET_ATTITUDE_TARGET): the collective [N] instead of the
    # vertical loop; with body rates also, the inner loop tracks these FRD rates [rad/s] (no
    # attitude error) with that collective
    thrust_n: float | None = None
    rates_frd_rad_s: tuple[float, float, float] | None = None
