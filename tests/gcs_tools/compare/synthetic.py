"""A synthetic compare flight whose Table 5.7 values are known: the reference holds, then at T0
steps 1 m up; the truth lags it by a north error 0.05 + 0.3 sin(t) m and climbs as a first-order
response (tau 1 s: t_s(2%) = ln 50 s, no overshoot); motor 1 steps +0.2 V at T0 + 1 s."""
import math

from quadsitl_common.geodesy import ned_to_geodetic
from tests.gcs_tools.tlogs import HOME, M, PX4_LOITER, Tlog, quaternion_wxyz

from gcs_tools.compare.scenario import Scenario

TAU_S = 1.0
BIAS_M, SWAY_M = 0.05, 0.3
HOVER_PWM_US = 1463


def scenario(**kw) -> Scenario:
    base = dict(name="synthetic", path="synthetic.toml", duration_s=10.0, steady_from_s=5.0)
    return Scenario(**{**base, **kw})


def north_error_m(t: float) -> float:
    return BIAS_M + SWAY_M * math.sin(t)


def write(path, sc: Scenario, *, speed_m_s: float = 1.0, rate_rad_s: float = 0.5, overshoot: float = 0.0,
          drop=()):
    """Samples at 50 Hz from 0 to the scenario's end; ``drop``: sample indices left out (lost frames)."""
    log = Tlog(path)
    t0 = sc.t0_s
    log.add(lambda m: m.home_position_encode(int(round(HOME[0] * 1e7)), int(round(HOME[1] * 1e7)),
                                             int(round(HOME[2] * 1000)), 0, 0, 0, [1, 0, 0, 0], 0, 0, 0, 0))
    for k in range(int(round(sc.end_s * 50)) + 12):
        t = k / 50
        ms = 20 * k
        if k % 50 == 0:
            log.heartbeat(PX4_LOITER, armed=t >= 1.0)
        log.add(lambda m: m.attitude_encode(ms, 0.0, 0.0, 0.0, rate_rad_s, 0.0, 0.0))
        if k in drop:
            continue
        h_ref = 2.5 + (1.0 if t >= t0 else 0.0)
        n_ref = 0.0
        n = n_ref - (north_error_m(t) if t >= t0 else 0.0)
        rise = 0.0 if t < t0 else 1.0 - math.exp(-(t - t0) / TAU_S)
        if overshoot and t0 + 2.0 <= t <= t0 + 4.0:
            rise += overshoot * math.sin(math.pi * (t - t0 - 2.0) / 2.0)      # a bump above the final height
        h = 2.5 + rise
        lat, lon, alt = ned_to_geodetic(n, 0.0, -h, HOME)
        q = quaternion_wxyz(0.0, 0.0, 0.0)
        vn = speed_m_s * 100
        log.add(lambda m: m.hil_state_quaternion_encode(ms * 1000, q, rate_rad_s, 0.0, 0.0, int(round(lat * 1e7)),
                                                        int(round(lon * 1e7)), int(round(alt * 1000)),
                                                        int(vn), 0, 0, 0, 0, 0, 0, -1000))
        log.add(lambda m: m.position_target_local_ned_encode(ms, M.MAV_FRAME_LOCAL_NED, 0, n_ref, 0.0, -h_ref,
                                                             0, 0, 0, 0, 0, 0, 0.0, 0.0))
        log.add(lambda m: m.attitude_target_encode(ms, 0, [1, 0, 0, 0], 0, 0, 0, 0.5))
        pwm1 = HOVER_PWM_US + (50 if t >= t0 + 1.0 else 0)
        log.add(lambda m: m.servo_output_raw_encode(ms * 1000, 0, pwm1, *([HOVER_PWM_US] * 3 + [0] * 4)))
    return log.close()
