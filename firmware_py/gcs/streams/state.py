"""The vehicle-state streams: attitude, position, GPS, estimator, outputs, the controller's
targets, and the plant's truth relayed for flight reports. One function per message."""
from __future__ import annotations

import math
from typing import NamedTuple

from quadsitl_common.mavlink_udp import mavlink
from quadsitl_common.rotations import quat_from_euler

from ...messages import StateEstimate
from ...navigation.modes import NavState
from .sources import StreamSources

M = mavlink
ATTITUDE_ONLY_MASK = (M.ATTITUDE_TARGET_TYPEMASK_BODY_ROLL_RATE_IGNORE | M.ATTITUDE_TARGET_TYPEMASK_BODY_PITCH_RATE_IGNORE
                      | M.ATTITUDE_TARGET_TYPEMASK_BODY_YAW_RATE_IGNORE | M.ATTITUDE_TARGET_TYPEMASK_THROTTLE_IGNORE)
COG_MIN_SPEED_M_S = 0.2         # below this GPS_RAW_INT reports the course as unknown


def attitude(src: StreamSources, mav, now: int) -> list:
    est = src.view.estimate
    if est is None:
        return []
    r, p, y = est.euler_rad
    return [mav.attitude_encode(now // 1000, r, p, y, *est.rates_frd_rad_s)]


def attitude_quaternion(src: StreamSources, mav, now: int) -> list:
    est = src.view.estimate
    if est is None:
        return []
    return [mav.attitude_quaternion_encode(now // 1000, *quat_from_euler(*est.euler_rad), *est.rates_frd_rad_s)]


def local_position_ned(src: StreamSources, mav, now: int) -> list:
    est = src.view.estimate
    if est is None:
        return []
    return [mav.local_position_ned_encode(now // 1000, *est.pos_ned_m, *est.vel_ned_m_s)]


class _Global(NamedTuple):
    """The estimate placed on the Earth: position AMSL, heading, NED velocity."""
    est: StateEstimate
    lat_deg: float
    lon_deg: float
    alt_amsl_m: float
    heading_deg: float
    vel_ned_m_s: tuple[float, float, float]


def _global(src: StreamSources) -> _Global | None:
    """The estimate placed on the Earth once the estimator has an origin, else None."""
    est = src.view.estimate
    if est is None or est.origin is None:
        return None
    return _Global(est, *src.view.geodetic(), math.degrees(est.euler_rad[2]) % 360, est.vel_ned_m_s)


def global_position_int(src: StreamSources, mav, now: int) -> list:
    g = _global(src)
    if g is None:
        return []
    vn, ve, vd = g.vel_ned_m_s
    home = src.commander.home_ned
    home_d = home[2] if home else 0.0
    return [mav.global_position_int_encode(now // 1000, int(round(g.lat_deg * 1e7)), int(round(g.lon_deg * 1e7)),
                                           int(round(g.alt_amsl_m * 1000)),
                                           int(round((home_d - g.est.pos_ned_m[2]) * 1000)),
                                           int(vn * 100), int(ve * 100), int(vd * 100), int(g.heading_deg * 100))]


def vfr_hud(src: StreamSources, mav, now: int) -> list:
    g = _global(src)
    if g is None:
        return []
    vn, ve, vd = g.vel_ned_m_s
    pwm = list(src.view.pwm_us())
    throttle = sum(min(max((p - 1000.0) / 10.0, 0.0), 100.0) for p in pwm) / len(pwm) if pwm else 0
    ground = math.hypot(vn, ve)        # no airspeed sensor: PX4 reports ground speed too
    return [mav.vfr_hud_encode(ground, ground, int(g.heading_deg), int(round(throttle)), g.alt_amsl_m, -vd)]


def gps_raw_int(src: StreamSources, mav, now: int) -> list:
    g = src.view.last_gps
    if g is None:
        return []
    vn, ve, _ = g.vel_ned_m_s
    speed = math.hypot(vn, ve)
    cog = int(round(math.degrees(math.atan2(ve, vn)) % 360 * 100)) if speed > COG_MIN_SPEED_M_S else 65535
    return [mav.gps_raw_int_encode(g.time_us, g.fix_type, int(round(g.lat_deg * 1e7)),
                                   int(round(g.lon_deg * 1e7)), int(round(g.alt_amsl_m * 1000)),
                                   min(int(g.eph_m * 100), 65535), min(int(g.epv_m * 100), 65535),
                                   min(int(speed * 100), 65534), cog, min(g.satellites, 255))]


def estimator_status(src: StreamSources, mav, now: int) -> list:
    est = src.view.estimate
    if est is None:
        return []
    flags = 0
    if est.valid:
        flags |= (M.ESTIMATOR_ATTITUDE | M.ESTIMATOR_VELOCITY_HORIZ | M.ESTIMATOR_VELOCITY_VERT |
                  M.ESTIMATOR_POS_HORIZ_REL | M.ESTIMATOR_POS_VERT_ABS | M.ESTIMATOR_PRED_POS_HORIZ_REL)
        if est.origin is not None:
            flags |= M.ESTIMATOR_POS_HORIZ_ABS | M.ESTIMATOR_PRED_POS_HORIZ_ABS
    # GPS velocity and position test ratios of the last fix (PX4: > 1 is rejected); the
    # magnetometer, height, airspeed and terrain ratios are not computed here: 0
    vel_ratio, pos_ratio = src.view.estimator_test_ratios()
    acc_h = src.params.get("EST_GPS_P_NOISE")
    return [mav.estimator_status_encode(est.time_us, flags, vel_ratio, pos_ratio, 0, 0, 0, 0, acc_h, acc_h)]


def servo_output_raw(src: StreamSources, mav, now: int) -> list:
    pwm = [int(round(p)) for p in src.view.pwm_us()] + [0] * 8
    return [mav.servo_output_raw_encode(now % 2**32, 0, *pwm[:8])]


def position_target_local_ned(src: StreamSources, mav, now: int) -> list:
    """The reference the controller tracks (position, velocity, acceleration, yaw, yaw rate)."""
    ref = src.view.reference
    if ref is None:
        return []
    sp = offboard_setpoint(src)         # in OFFBOARD: the type_mask as received (what is commanded)
    mask = sp.type_mask if sp is not None and sp.attitude_rad is None else 0
    return [mav.position_target_local_ned_encode(now // 1000, M.MAV_FRAME_LOCAL_NED, mask, *ref.pos_ned_m,
                                                 *ref.vel_ned_m_s, *ref.accel_ned_m_s2, ref.yaw_rad,
                                                 ref.yaw_rate_rad_s)] + position_target_global_int(src, mav, now)


def offboard_setpoint(src: StreamSources):
    """The last OFFBOARD setpoint while in OFFBOARD (navigation/offboard.py), else None."""
    c = src.commander
    return c.offboard.last if c.nav is NavState.OFFBOARD else None


def position_target_global_int(src: StreamSources, mav, now: int) -> list:
    """In OFFBOARD after a SET_POSITION_TARGET_GLOBAL_INT: the target as received, with the
    reference's velocity, acceleration, yaw and yaw rate; sent with POSITION_TARGET_LOCAL_NED at its rate."""
    sp, ref = offboard_setpoint(src), src.view.reference
    if sp is None or sp.global_target is None or ref is None:
        return []
    lat_int, lon_int, alt_m, frame = sp.global_target
    return [mav.position_target_global_int_encode(now // 1000, frame, sp.type_mask, lat_int, lon_int, alt_m,
                                                  *ref.vel_ned_m_s, *ref.accel_ned_m_s2, ref.yaw_rad,
                                                  ref.yaw_rate_rad_s)]


def attitude_target(src: StreamSources, mav, now: int) -> list:
    target = src.view.attitude_target()
    if target is None:
        return []
    # only the attitude is a setpoint here: body rates and thrust are marked ignored
    return [mav.attitude_target_encode(now // 1000, ATTITUDE_ONLY_MASK, quat_from_euler(*target), 0.0, 0.0, 0.0, 0.0)]


def hil_state_quaternion(src: StreamSources, mav, now: int) -> list:
    t = src.view.truth()
    if t is None:
        return []
    return [mav.hil_state_quaternion_encode(t.time_usec, t.attitude_quaternion, t.rollspeed, t.pitchspeed,
                                            t.yawspeed, t.lat, t.lon, t.alt, t.vx, t.vy, t.vz,
                                            t.ind_airspeed, t.true_airspeed, t.xacc, t.yacc, t.zacc)]


STREAMS = {"ATTITUDE": attitude, "ATTITUDE_QUATERNION": attitude_quaternion,
           "LOCAL_POSITION_NED": local_position_ned, "GLOBAL_POSITION_INT": global_position_int,
           "VFR_HUD": vfr_hud, "GPS_RAW_INT": gps_raw_int, "ESTIMATOR_STATUS": estimator_status,
           "SERVO_OUTPUT_RAW": servo_output_raw, "POSITION_TARGET_LOCAL_NED": position_target_local_ned,
           "ATTITUDE_TARGET": attitude_target, "HIL_STATE_QUATERNION": hil_state_quaternion}
