"""A synthetic flight whose metrics are known (a first-order 2 m climb, a north sway, hover PWM),
written as a .tlog for the report and report-metrics tests."""
import math

import numpy as np

from tests.gcs_tools.tlogs import PX4_LOITER, PX4_TAKEOFF, Tlog, M

PX4_LAND = (4 << 16) | (6 << 24)
TAU_S = 1.0              # first-order climb: t_s(2%) = tau ln 50
HOVER_PWM_US = 1463      # 2.852 V, seed 001 eq. 6.5
SWAY_M = 0.05            # north oscillation amplitude while holding


def height_m(t):
    return np.where(t < 2.0, 0.0, 2.0 * (1 - np.exp(-(t - 2.0) / TAU_S)))


def fly_synthetic(path, *, reference=True, motors=True, battery=True):
    """Arm at 2 s, take off (a 2 m step of the reference) and hold until 15 s, land, disarm at 18 s."""
    log = Tlog(path)
    for k in range(0, 20 * 50 + 1):
        t = k / 50
        ms = 20 * k
        h = float(height_m(np.array(t)))
        north = SWAY_M * math.sin(2 * math.pi * t / 4.0) if 2.0 <= t <= 15.0 else 0.0
        log.add(lambda m: m.attitude_encode(ms, 0.01 * math.sin(t), 0.0, 0.0, 0.01 * math.cos(t), 0.0, 0.0))
        log.add(lambda m: m.local_position_ned_encode(ms, north, 0.0, -h, 0.0, 0.0, 0.0))
        if k % 50 == 0:
            armed = 2.0 <= t < 18.0
            mode = PX4_TAKEOFF if 2.0 <= t < 5.0 else PX4_LAND if 15.0 <= t < 18.0 else PX4_LOITER
            log.heartbeat(mode, armed=armed)
        if reference and k % 5 == 0:
            h_ref = 2.0 if 2.0 <= t < 15.0 else (max(0.0, 2.0 - (t - 15.0)) if t >= 15.0 else 0.0)
            log.add(lambda m: m.position_target_local_ned_encode(ms, M.MAV_FRAME_LOCAL_NED, 0, 0.0, 0.0, -h_ref,
                                                                 0, 0, 0, 0, 0, 0, 0.0, 0.0))
        if motors:
            pwm = HOVER_PWM_US if 2.0 <= t < 18.0 else 1000
            log.add(lambda m: m.servo_output_raw_encode(ms * 1000, 0, *([pwm] * 4 + [0] * 4)))
        if battery and k % 100 == 0:
            log.add(lambda m: m.battery_status_encode(0, 0, 1, 32767, [4100] * 3 + [65535] * 7,
                                                      450 if 2 <= t < 18 else 0, -1, -1, 100 - k // 100))
    log.add(lambda m: m.statustext_encode(M.MAV_SEVERITY_INFO, b"Takeoff <2 m> & hold"))
    return log.close()
