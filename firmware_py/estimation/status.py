"""What the estimator reports about itself: aiding, alignment, gate counters, biases."""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class EstimatorStatus:
    attitude_valid: bool        # aligned and settled
    heading_aligned: bool       # a magnetometer sample has set the yaw
    horizontal_aided: bool      # a GPS fix was used within gps_timeout_s
    vertical_aided: bool        # barometer (or GPS height) within its timeout
    origin_set: bool
    gps_rejected: int           # fixes refused by the innovation gate (total)
    gps_resets: int             # horizontal resets to GPS after repeated rejections
    bad_samples: int            # IMU samples with non-finite values (skipped)
    gyro_bias_rad_s: tuple[float, float, float]
    accel_bias_ned_m_s2: tuple[float, float, float]
    origin_alt_correction_m: float   # GPS-learnt change of the origin altitude since it was set

