"""Attitude state of the estimator: Euler angles, body rates, gyro bias and their updates.

The rate prediction (seed model ``rate' = B_att (u - u_eq)`` through a rotor lag, eq. 3.46,
plus the rigid-body coupling of eq. 3.36), the gyro-bias correction that every angle
innovation feeds, the first-sample alignment and the magnetometer heading. The Euler
kinematics and the accelerometer tilt update stay in the tick (``estimator.py``), since
they share the rotation with the navigation prediction.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from quadsitl_common.esc import V_MAX
from quadsitl_common.rotations import wrap_pi

from .gains import TickGains

wrap = wrap_pi                     # the estimator's angles live in [-pi, pi]


@dataclass(slots=True)
class AttitudeState:
    phi: float = 0.0            # rad, Z-Y-X
    theta: float = 0.0
    psi: float = 0.0
    p: float = 0.0              # rad/s, FRD
    q: float = 0.0
    r: float = 0.0
    bgx: float = 0.0            # gyro bias, body [rad/s]
    bgy: float = 0.0
    bgz: float = 0.0
    aligned_us: int | None = None   # when the first accelerometer sample levelled it
    heading_aligned: bool = False   # a magnetometer sample has set the yaw

    def align(self, ax: float, ay: float, az: float, t_us: int) -> None:
        """Level from the first accelerometer sample (seed eq. 5.31 starts at 0, level and
        north; this starts at the measured tilt). The first magnetometer sample sets the
        heading (``mag_heading``)."""
        if ax * ax + ay * ay + az * az > 1e-6:
            self.phi = math.atan2(-ay, -az)
            self.theta = math.atan2(ax, math.sqrt(ay * ay + az * az))
        self.aligned_us = t_us

    def valid(self, t_us: int, settle_us: int) -> bool:
        return (self.aligned_us is not None and self.heading_aligned
                and t_us - self.aligned_us >= settle_us)

    def correct_gyro_bias(self, d_phi: float, d_theta: float, d_psi: float,
                          phi: float, theta: float) -> None:
        # the gains correct "Euler-rate bias"; body bias = T(phi, theta)^-1 times that, with
        # T^-1 = [[1, 0, -st], [0, cf, sf ct], [0, -sf, cf ct]]; angle' = ... - bias, so a
        # positive angle innovation lowers the bias (M[1] < 0 carries the sign)
        sf, cf = math.sin(phi), math.cos(phi)
        st, ct = math.sin(theta), math.cos(theta)
        self.bgx += d_phi - st * d_psi
        self.bgy += cf * d_theta + sf * ct * d_psi
        self.bgz += -sf * d_theta + cf * ct * d_psi


class RatePredictor:
    """Body-rate prediction from the motor voltages commanded last tick (seed A4 rows 4-6).

    Owns the lagged motor voltages: a first-order rotor lag of ``motor_time_constant_s``,
    started at the first command it sees (before that, at the hover volts)."""

    def __init__(self, gains: TickGains, motor_time_constant_s: float):
        self._g = gains
        self._tau_s = motor_time_constant_s
        self.u_f = list(gains.u_eq)             # lagged motor voltages [V]
        self.u_init = False

    def predict(self, att: AttitudeState, u_volts, dt: float) -> None:
        g = self._g
        uf = self.u_f
        if u_volts is not None:
            if not self.u_init:
                uf[:] = [float(v) for v in u_volts]
                self.u_init = True
            tau = self._tau_s
            a = 1.0 if tau <= 0.0 else dt / (tau + dt)
            for i in range(4):
                v = u_volts[i]
                if v == v:                                   # skip NaN commands
                    uf[i] += a * (v - uf[i])
        # torque from the linear model about hover, inside the motors' working range
        du = []
        for i in range(4):
            v = uf[i]
            lo = g.v_dead[i]
            v = lo if v < lo else (V_MAX if v > V_MAX else v)
            du.append(v - g.u_eq[i] if u_volts is not None else 0.0)
        bp, bq, br = g.b_rate
        p, q, r = att.p, att.q, att.r
        kx, ky, kz = g.gyro_coupling
        att.p = p + dt * (bp[0] * du[0] + bp[1] * du[1] + bp[2] * du[2] + bp[3] * du[3] - kx * q * r)
        att.q = q + dt * (bq[0] * du[0] + bq[1] * du[1] + bq[2] * du[2] + bq[3] * du[3] - ky * r * p)
        att.r = r + dt * (br[0] * du[0] + br[1] * du[1] + br[2] * du[2] + br[3] * du[3] - kz * p * q)


def mag_heading(att: AttitudeState, gains: TickGains, declination_rad: float, m,
                phi: float, theta: float, psi: float) -> float:
    """Yaw after one magnetometer sample: tilt-compensated field + declination, gain
    ``heading.M`` (designed at the magnetometer period). The first sample sets the yaw."""
    mx, my, mz = m
    if not math.isfinite(mx + my + mz):
        return psi
    sf, cf = math.sin(phi), math.cos(phi)
    st, ct = math.sin(theta), math.cos(theta)
    # de-rotate roll and pitch: horizontal components of the field
    hx = mx * ct + (my * sf + mz * cf) * st
    hy = my * cf - mz * sf
    if hx * hx + hy * hy < 1e-8:
        return psi
    psi_m = math.atan2(-hy, hx) + declination_rad
    if not att.heading_aligned:
        att.heading_aligned = True
        return psi_m
    e = wrap(psi_m - psi)
    m_a, m_b = gains.m_head
    att.correct_gyro_bias(0.0, 0.0, m_b * e, phi, theta)
    return psi + m_a * e
