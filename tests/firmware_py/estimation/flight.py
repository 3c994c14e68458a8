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

import numpy as np

from firmware_py.messages import BaroSample, GpsSample, ImuSample, MagSample, SensorFrame
from firmware_py.model import DEFAULT_MODEL, VehicleModel
from quadsitl_common.geodesy import geodetic_to_ned
from sitl_plant import airframes
from quadsitl_common.esc import volts_to_pulse_us
from sitl_plant.plant import Plant, SensorSample
from sitl_plant.sensors.suite import BARO_BITS, MAG_BITS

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


GROUND_S = MISSION[0].t_end_s      # motors off before this (the estimator aligns)


def orbit_reference(t_s: float, radius_m: float = 3.5, speed_m_s: float = 4.0,
                    height_m: float = 2.0):
    """Take-off, then a circle flown nose-first at up to 4 m/s: a sustained centripetal
    acceleration of v^2/r = 4.6 m/s^2 (25 deg of bank) with a continuous yaw turn; the
    accelerometer shows no tilt at all there, only the estimator can."""
    climb_end, start, spin_up, hold, spin_down = 5.0, 6.0, 10.0, 40.0, 48.0
    if t_s < climb_end:
        return reference(t_s)

    def ramp(t0, dur, t):
        """speed factor, its rate, and its integral (min-jerk 0 -> 1 over dur)."""
        s_ = min(max((t - t0) / dur, 0.0), 1.0)
        f, fd, _ = _min_jerk(s_)
        return f, fd / dur, dur * (2.5 * s_**4 - 3 * s_**5 + s_**6)

    up_f, up_fd, up_int = ramp(start, spin_up - start, t_s)
    dn_f, dn_fd, dn_int = ramp(hold, spin_down - hold, t_s)
    v = speed_m_s * (up_f - dn_f)
    vdot = speed_m_s * (up_fd - dn_fd)
    # arc length: the integral of the speed profile
    arc = speed_m_s * (up_int + min(max(t_s - spin_up, 0.0), hold - spin_up)
                       + min(max(t_s - hold, 0.0), spin_down - hold) - dn_int)
    ang = arc / radius_m                      # centre at (0, radius): start at the origin heading north
    c, s_ = math.cos(ang), math.sin(ang)
    pos = (radius_m * s_, radius_m * (1.0 - c), -height_m)
    tang = (c, s_, 0.0)
    norm = (-s_, c, 0.0)                       # towards the centre
    vel = (v * tang[0], v * tang[1], 0.0)
    acc = tuple(vdot * tang[i] + v * v / radius_m * norm[i] for i in range(3))
    return pos, vel, acc, ang, v / radius_m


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

    def volts(self, truth, t_s: float, dt_s: float, ref=reference) -> tuple[float, ...]:
        if t_s < GROUND_S:
            return (0.0, 0.0, 0.0, 0.0)
        pr, vr, ar, yaw_r, yaw_rate_r = ref(t_s)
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
def frame_from_sample(s: SensorSample) -> SensorFrame:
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


def without(frame: SensorFrame, *names: str) -> SensorFrame:
    """The frame with the named aiding sensors ("mag", "baro", "gps") absent this tick."""
    return SensorFrame(frame.imu, None if "mag" in names else frame.mag,
                       None if "baro" in names else frame.baro, None if "gps" in names else frame.gps)


@dataclass
class Flight:
    """One flight: what the firmware saw (frames, previous-tick voltages) and the truth."""
    home: tuple[float, float, float]
    t_s: np.ndarray              # [n]
    frames: list                 # SensorFrame per tick
    u_prev: list                 # voltages commanded on the previous tick
    truth_pos: np.ndarray        # [n, 3] NED from home [m]
    truth_vel: np.ndarray        # [n, 3] NED [m/s]
    truth_euler: np.ndarray      # [n, 3] rad
    truth_rates: np.ndarray      # [n, 3] rad/s FRD
    airborne: np.ndarray         # [n] bool
    est: list                    # StateEstimate per tick, if an estimator flew along


def fly(estimator=None, *, seed: int = 7, duration_s: float = 60.0, overrides=None,
        ref=reference, sensor_rate_hz: float = 400.0) -> Flight:
    """Fly a mission on the noisy plant; feed ``estimator`` (if given) every tick.

    The controller flies on truth, so the trajectory does not depend on the estimator and a
    recorded flight can be replayed through other estimators (:func:`replay`)."""
    af = airframes.load("savs", overrides or {})
    plant = Plant(af, seed=seed, sensor_noise=True, sensor_rate_hz=sensor_rate_hz)
    ctrl = TruthController()
    dt = plant.period_us * 1e-6
    n = round(duration_s / dt)
    t_s, frames, u_list, est = [], [], [], []
    pos, vel, eul, rates, air = [], [], [], [], []
    u_prev = (0.0, 0.0, 0.0, 0.0)
    for _ in range(n):
        s = plant.sample()
        t = s.time_us * 1e-6
        fr = frame_from_sample(s)
        if estimator is not None:
            est.append(estimator.update(fr, u_prev))
        tr = s.truth
        t_s.append(t); frames.append(fr); u_list.append(u_prev)
        pos.append(tr.pos_ned_m); vel.append(tr.vel_ned_m_s); eul.append(tr.euler_rad)
        rates.append(tr.rates_frd_rad_s); air.append(not tr.on_ground)
        u = ctrl.volts(tr, t, dt, ref)
        plant.advance([volts_to_pulse_us(v) for v in u])
        u_prev = u
    return Flight(tuple(plant.home), np.array(t_s), frames, u_list, np.array(pos), np.array(vel),
                  np.array(eul), np.array(rates), np.array(air), est)


def replay(flight: Flight, estimator, sensor_filter=None) -> list:
    """Feed a recorded flight's frames to ``estimator``; ``sensor_filter(frame, t_s)`` may
    alter each frame (sensor loss, corrupt samples). Returns the StateEstimates."""
    out = []
    for t, fr, u in zip(flight.t_s, flight.frames, flight.u_prev):
        if sensor_filter is not None:
            fr = sensor_filter(fr, t)
        out.append(estimator.update(fr, u))
    return out


# --------------------------------------------------------------------------- scoring
def wrap(a):
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


def raw_angles(flight: Flight, declination_rad: float):
    """Roll and pitch straight from the accelerometer (gravity direction, no compensation) and
    yaw from the magnetometer tilt-compensated with those, at the magnetometer samples.
    Returns (roll [n], pitch [n], mag tick indices [m], yaw [m])."""
    acc = np.array([fr.imu.accel_frd_m_s2 for fr in flight.frames])
    roll = np.arctan2(-acc[:, 1], -acc[:, 2])
    pitch = np.arctan2(acc[:, 0], np.hypot(acc[:, 1], acc[:, 2]))
    idx = np.array([k for k, fr in enumerate(flight.frames) if fr.mag is not None])
    m = np.array([flight.frames[k].mag.field_frd_gauss for k in idx])
    f, th = roll[idx], pitch[idx]
    hx = m[:, 0] * np.cos(th) + (m[:, 1] * np.sin(f) + m[:, 2] * np.cos(f)) * np.sin(th)
    hy = m[:, 1] * np.cos(f) - m[:, 2] * np.sin(f)
    return roll, pitch, idx, wrap(np.arctan2(-hy, hx) + declination_rad)


def rms(x, axis=0):
    return np.sqrt(np.mean(np.square(x), axis=axis))


@dataclass
class Scores:
    att_rms_rad: np.ndarray          # roll, pitch, yaw
    raw_att_rms_rad: np.ndarray      # accelerometer roll, pitch; magnetometer yaw
    att_max_rad: np.ndarray
    pos_rms_m: np.ndarray            # N, E (absolute, through the estimator's origin), D (from the start)
    alt_rms_m: float                 # absolute altitude (origin altitude - z) against truth
    vel_rms_m_s: np.ndarray
    rate_rms_rad_s: np.ndarray

    def table(self) -> str:
        d = np.degrees
        return (f"attitude RMS deg {d(self.att_rms_rad).round(3)} (raw {d(self.raw_att_rms_rad).round(2)}, "
                f"max {d(self.att_max_rad).round(2)}); pos RMS m {self.pos_rms_m.round(3)}, "
                f"alt {self.alt_rms_m:.3f}; vel RMS m/s {self.vel_rms_m_s.round(3)}; "
                f"rates RMS rad/s {self.rate_rms_rad_s.round(4)}")


def score(flight: Flight, est: list, declination_rad: float, t_from_s: float = 1.0) -> Scores:
    """Errors against truth from ``t_from_s`` (after alignment) to the end of the flight."""
    m = flight.t_s >= t_from_s
    eul = np.array([e.euler_rad for e in est])
    pos = np.array([e.pos_ned_m for e in est])
    vel = np.array([e.vel_ned_m_s for e in est])
    rates = np.array([e.rates_frd_rad_s for e in est])
    att_err = wrap(eul - flight.truth_euler)[m]
    roll, pitch, idx, yaw = raw_angles(flight, declination_rad)
    keep = flight.t_s[idx] >= t_from_s
    raw = np.array([rms(wrap(roll - flight.truth_euler[:, 0])[m]),
                    rms(wrap(pitch - flight.truth_euler[:, 1])[m]),
                    rms(wrap(yaw - flight.truth_euler[idx, 2])[keep])])
    origin = est[-1].origin
    off = np.array(geodetic_to_ned(*origin, flight.home)) if origin is not None else np.zeros(3)
    abs_err = pos + off - flight.truth_pos
    pos_rms = np.array([rms(abs_err[m, 0]), rms(abs_err[m, 1]), rms((pos[:, 2] - flight.truth_pos[:, 2])[m])])
    return Scores(rms(att_err), raw, np.abs(att_err).max(axis=0), pos_rms, float(rms(abs_err[m, 2])),
                  rms((vel - flight.truth_vel)[m]), rms((rates - flight.truth_rates)[m]))
