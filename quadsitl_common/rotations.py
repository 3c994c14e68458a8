"""Angles and attitude in the project's conventions: Z-Y-X Euler (roll phi, pitch theta, yaw psi),
scalar-first quaternions ``q_wxyz`` rotating body FRD to NED."""
from __future__ import annotations

import math

TWO_PI = 2.0 * math.pi


def wrap_pi(angle_rad: float) -> float:
    """Wrap to [-pi, pi]."""
    return math.remainder(angle_rad, TWO_PI)


def quat_from_euler(roll_rad: float, pitch_rad: float, yaw_rad: float) -> tuple[float, float, float, float]:
    """Z-Y-X Euler angles -> q_wxyz (body to NED)."""
    cr, sr = math.cos(roll_rad / 2), math.sin(roll_rad / 2)
    cp, sp = math.cos(pitch_rad / 2), math.sin(pitch_rad / 2)
    cy, sy = math.cos(yaw_rad / 2), math.sin(yaw_rad / 2)
    return (cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy)


def euler_from_quat(qw: float, qx: float, qy: float, qz: float) -> tuple[float, float, float]:
    """Unit q_wxyz (body to NED) -> Z-Y-X (roll, pitch, yaw) [rad]."""
    roll = math.atan2(2 * (qw * qx + qy * qz), 1 - 2 * (qx * qx + qy * qy))
    s = 2 * (qw * qy - qz * qx)
    s = s if s < 1.0 else 1.0                      # max(-1.0, min(1.0, s)) without the calls
    s = s if s > -1.0 else -1.0
    pitch = math.asin(s)
    yaw = math.atan2(2 * (qw * qz + qx * qy), 1 - 2 * (qy * qy + qz * qz))
    return roll, pitch, yaw
