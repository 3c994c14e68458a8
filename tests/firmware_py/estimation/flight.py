"""A 60 s test flight of the real plant, flown by a truth-fed controller (tests only).

The controller reads the plant's truth on purpose: the point is to exercise the estimator
with the sensor stream of a real mission (take-off, 10-20 deg tilts, moves of several
metres at up to ~4 m/s, yaw turns), not to test a controller. The estimator is fed exactly
as the firmware feeds it: HIL_SENSOR fields become a SensorFrame (hPa -> Pa, the
fields_updated bits tell whether the magnetometer and barometer samples are fresh), a GPS
fix becomes a GpsSample, and ``u_volts`` is the voltage commanded on the previous tick.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from firmware_py.messages import BaroSample, GpsSample, ImuSample, MagSample, SensorFrame
from firmware_py.model import DEFAULT_MODEL, VehicleModel
from quadsitl_common.geodesy import geodetic_to_ned
from sitl_plant import airframes
from sitl_plant.motor import voltage_to_pwm_us
from sitl_plant.plant import BARO_BITS, MAG_BITS, Plant, SensorSample

G = DEFAULT_MODEL.g


# --------------------------------------------------------------------------- mission
@dataclass(frozen=True)
class Leg:
    t_end_s: float
    pos_ned_m: tuple[float, float, float]
    yaw_rad: float


def _legs(*rows) -> tuple[Leg, ...]:
    t, out = 0.0, []
    for dur, pos, yaw_deg in rows:
        t += dur
        out.append(Leg(round(t, 6), pos, math.radians(yaw_deg)))
    return tuple(out)


# (duration, NED target, yaw deg): minimum-jerk from the previous leg's target.
# A 6 m move in 3.4 s peaks at 3.3 m/s and 3.0 m/s^2 (17 deg of tilt, more with the
# position loop's correction); the mission reaches about 4 m/s and 25 deg.
MISSION: tuple[Leg, ...] = _legs(
    (2.0, (0.0, 0.0, 0.0), 0.0),            # on the ground, motors off
    (3.0, (0.0, 0.0, -2.0), 0.0),           # take-off to 2 m
    (1.5, (0.0, 0.0, -2.0), 0.0),
    (3.4, (6.0, 0.0, -2.0), 0.0),           # 6 m north
    (1.5, (6.0, 0.0, -2.0), 0.0),
    (2.0, (6.0, 0.0, -2.0), 90.0),          # yaw to east
    (3.4, (6.0, 6.0, -2.0), 90.0),          # 6 m east, nose first
    (1.5, (6.0, 6.0, -2.0), 90.0),
    (4.0, (0.0, 6.0, -3.0), 200.0),         # back south, climbing and yawing
    (1.5, (0.0, 6.0, -3.0), 200.0),
    (4.0, (0.0, -2.0, -2.5), 120.0),        # 8 m west
    (1.5, (0.0, -2.0, -2.5), 120.0),
    (3.5, (5.0, 2.0, -2.0), 30.0),          # diagonal
    (1.0, (5.0, 2.0, -2.0), 30.0),
    (2.5, (2.0, 2.0, -2.0), 30.0),          # short hops
    (2.5, (2.0, 5.0, -2.0), -30.0),
    (2.5, (-1.0, 5.0, -2.0), -30.0),
    (1.5, (-1.0, 5.0, -2.0), -90.0),
    (4.6, (4.0, -2.0, -2.0), -150.0),       # long diagonal, yawing
    (1.5, (4.0, -2.0, -2.0), -150.0),
    (4.0, (0.0, 0.0, -1.5), -360.0),        # home, with a full turn
    (7.1, (0.0, 0.0, -1.5), -360.0),        # hover to 60 s
)


def _min_jerk(s: float) -> tuple[float, float, float]:
    """Position, velocity, acceleration factors of the 5th-order rest-to-rest profile."""
    s = min(max(s, 0.0), 1.0)
    return (10 * s**3 - 15 * s**4 + 6 * s**5, 30 * s**2 - 60 * s**3 + 30 * s**4,
            60 * s - 180 * s**2 + 120 * s**3)


def reference(t_s: float, mission=MISSION):
    """(pos, vel, acc NED, yaw, yaw rate) of the mission at time t."""
    prev = mission[0]
    for leg in mission[1:]:
        if t_s < leg.t_end_s:
            dur = leg.t_end_s - prev.t_end_s
            f, fd, fdd = _min_jerk((t_s - prev.t_end_s) / dur)
            dp = [b - a for a, b in zip(prev.pos_ned_m, leg.pos_ned_m)]
            dy = leg.yaw_rad - prev.yaw_rad
            return (tuple(a + f * d for a, d in zip(prev.pos_ned_m, dp)),
                    tuple(fd * d / dur for d in dp), tuple(fdd * d / dur**2 for d in dp),
                    prev.yaw_rad + f * dy, fd * dy / dur)
        prev = leg
    return prev.pos_ned_m, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), prev.yaw_rad, 0.0


# --------------------------------------------------------------------------- controller
def _euler_to_dcm(phi, theta, psi):
    sf, cf, st, ct, sp, cp = (math.sin(phi), math.cos(phi), math.sin(theta), math.cos(theta),
                              math.sin(psi), math.cos(psi))
    return ((ct * cp, sf * st * cp - cf * sp, cf * st * cp + sf * sp),
            (ct * sp, cf * cp + sf * st * sp, cf * st * sp - sf * cp),
            (-st, sf * ct, cf * ct))


def _cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _unit(a):
    n = math.sqrt(a[0] ** 2 + a[1] ** 2 + a[2] ** 2)
    return (a[0] / n, a[1] / n, a[2] / n)


class TruthController:
    """Position PD with feedforward -> thrust vector -> geometric attitude PD -> "+" mixer."""

    def __init__(self, model: VehicleModel = DEFAULT_MODEL, pos_wn: float = 2.5, att_wn: float = 14.0):
        self.m = model
        self.kp, self.kd = pos_wn ** 2, 2 * 0.9 * pos_wn
        self.ki = 0.5
        self.ka, self.kw = att_wn ** 2, 2 * 0.8 * att_wn
        self.int_pos = [0.0, 0.0, 0.0]

    def volts(self, truth, t_s: float, dt_s: float, mission=MISSION) -> tuple[float, ...]:
        if t_s < mission[0].t_end_s:
            return (0.0, 0.0, 0.0, 0.0)
        pr, vr, ar, yaw_r, yaw_rate_r = reference(t_s, mission)
        p, v = truth.pos_ned_m, truth.vel_ned_m_s
        acc = []
        for i in range(3):
            e = pr[i] - p[i]
            self.int_pos[i] = min(max(self.int_pos[i] + e * dt_s, -1.0), 1.0)
            acc.append(ar[i] + self.kp * e + self.kd * (vr[i] - v[i]) + self.ki * self.int_pos[i])
        f_ned = (acc[0], acc[1], acc[2] - G)                 # required specific force
        fn = math.sqrt(sum(c * c for c in f_ned))
        zb = (-f_ned[0] / fn, -f_ned[1] / fn, -f_ned[2] / fn)   # body z (down) axis
        xc = (math.cos(yaw_r), math.sin(yaw_r), 0.0)
        yb = _unit(_cross(zb, xc))
        xb = _cross(yb, zb)
        Rd = tuple(zip(xb, yb, zb))                          # columns x_b, y_b, z_b
        R = _euler_to_dcm(*truth.euler_rad)
        # e_R = 0.5 vee(Rd' R - R' Rd)
        RtRd = [[sum(R[k][i] * Rd[k][j] for k in range(3)) for j in range(3)] for i in range(3)]
        e_r = (0.5 * (RtRd[2][1] - RtRd[1][2]), 0.5 * (RtRd[0][2] - RtRd[2][0]),
               0.5 * (RtRd[1][0] - RtRd[0][1]))
        w = truth.rates_frd_rad_s
        w_ref_z = yaw_rate_r * R[2][2]
        ixx, iyy, izz = self.m.inertia_kg_m2
        mx = ixx * (self.ka * e_r[0] - self.kw * w[0])
        my = iyy * (self.ka * e_r[1] - self.kw * w[1])
        mz = izz * (0.3 * self.ka * e_r[2] - 0.6 * self.kw * (w[2] - w_ref_z))
        # thrust along the actual body z axis that gives the required specific force there
        zb_now = (R[0][2], R[1][2], R[2][2])
        thrust = max(-self.m.mass_kg * sum(f_ned[i] * zb_now[i] for i in range(3)), 0.1 * self.m.mass_kg * G)
        d, k = self.m.arm_m, self.m.k_mf_m
        f1 = thrust / 4 + my / (2 * d) - mz / (4 * k)
        f3 = thrust / 4 - my / (2 * d) - mz / (4 * k)
        f2 = thrust / 4 - mx / (2 * d) + mz / (4 * k)
        f4 = thrust / 4 + mx / (2 * d) + mz / (4 * k)
        return tuple(self.m.volts_for_thrust(i, f) for i, f in enumerate((f1, f2, f3, f4)))


# --------------------------------------------------------------------------- sensor path
def frame_from_sample(s: SensorSample, home) -> SensorFrame:
    """What the firmware's HIL_SENSOR / HIL_GPS handlers produce."""
    imu = ImuSample(s.time_us, s.accel_frd_m_s2, s.gyro_frd_rad_s)
    mag = MagSample(s.time_us, s.mag_frd_gauss) if s.fields_updated & MAG_BITS == MAG_BITS else None
    baro = (BaroSample(s.time_us, s.pressure_hpa * 100.0, s.temperature_c)
            if s.fields_updated & BARO_BITS == BARO_BITS else None)
    gps = None
    if s.gps is not None:
        f = s.gps
        gps = GpsSample(s.time_us, f.lat_deg, f.lon_deg, f.alt_m, f.vel_ned_m_s, 3, f.eph_m, f.epv_m, 12)
    return SensorFrame(imu, mag, baro, gps)


@dataclass
class Record:
    t_s: list
    truth_pos: list
    truth_vel: list
    truth_euler: list
    truth_rates: list
    est: list                # StateEstimate per tick
    accel: list
    mag: list                # (time index, field) of fresh samples
    airborne: list


def fly(estimator=None, *, seed: int = 7, duration_s: float = 60.0, overrides=None,
        drop_gps_after_s: float | None = None, drop_mag_after_s: float | None = None,
        drop_baro_after_s: float | None = None, mission=MISSION, on_tick=None) -> Record:
    """Fly the mission on a noisy plant, feeding ``estimator`` (if given) every tick."""
    af = airframes.load("savs", overrides or {})
    plant = Plant(af, seed=seed, sensor_noise=True)
    ctrl = TruthController()
    rec = Record([], [], [], [], [], [], [], [], [])
    u_prev = (0.0, 0.0, 0.0, 0.0)
    dt = plant.period_us * 1e-6
    n = round(duration_s / dt)
    for _ in range(n):
        s = plant.sample()
        t = s.time_us * 1e-6
        fr = frame_from_sample(s, plant.home)
        if drop_gps_after_s is not None and t >= drop_gps_after_s:
            fr = SensorFrame(fr.imu, fr.mag, fr.baro, None)
        if drop_mag_after_s is not None and t >= drop_mag_after_s:
            fr = SensorFrame(fr.imu, None, fr.baro, fr.gps)
        if drop_baro_after_s is not None and t >= drop_baro_after_s:
            fr = SensorFrame(fr.imu, fr.mag, None, fr.gps)
        tr = s.truth
        if estimator is not None:
            rec.est.append(estimator.update(fr, u_prev))
        if on_tick is not None:
            on_tick(s, fr, u_prev)
        u = ctrl.volts(tr, t, dt, mission)
        rec.t_s.append(t)
        rec.truth_pos.append(tr.pos_ned_m)
        rec.truth_vel.append(tr.vel_ned_m_s)
        rec.truth_euler.append(tr.euler_rad)
        rec.truth_rates.append(tr.rates_frd_rad_s)
        rec.accel.append(s.accel_frd_m_s2)
        rec.mag.append(fr.mag.field_frd_gauss if fr.mag is not None else None)
        rec.airborne.append(not tr.on_ground)
        plant.advance([voltage_to_pwm_us(v) for v in u])
        u_prev = u
    return rec


def origin_offset_ned(origin, home) -> tuple[float, float, float]:
    """NED position of the estimator's origin relative to the plant's home."""
    return geodetic_to_ned(origin[0], origin[1], origin[2], home)
