"""The estimator's per-tick constants: every gain, gate and period as plain floats.

Built once from the design (``design.py``) so the 400 Hz tick never touches numpy. Frozen:
nothing in the tick changes a gain.
"""
from __future__ import annotations

from dataclasses import dataclass

from ..model import VehicleModel
from .design import EstimatorConfig, EstimatorDesign, dead_zone_volts

Pair = tuple[float, float]
Rows3x2 = tuple[Pair, Pair, Pair]


@dataclass(frozen=True)
class TickGains:
    # rates: gyro gain per axis, the torque model rate' = B_att (u - u_eq), gyroscopic coupling
    m_rate: tuple[float, float, float]
    b_rate: tuple[tuple[float, ...], ...]        # rows P, Q, R of B_att (rad/s^2 per V)
    u_eq: tuple[float, ...]                      # hover volts
    v_dead: tuple[float, ...]                    # below this a motor gives no thrust [V]
    gyro_coupling: tuple[float, float, float]    # (Izz-Iyy)/Ixx, (Ixx-Izz)/Iyy, (Iyy-Ixx)/Izz
    # attitude: (angle, bias) gains
    m_tilt: Pair                                 # roll/pitch, GPS-aided
    m_level: Pair                                # roll/pitch, levelling (no GPS)
    m_head: Pair                                 # yaw, magnetometer
    # navigation: (pos, vel, bias) x (pos, vel innovation)
    m_h: Rows3x2                                 # horizontal, steady state
    m_h_startup: tuple[Rows3x2, ...]             # horizontal, after a reset (ends in m_h)
    m_vgps: Rows3x2                              # down channel from GPS (barometer silent)
    m_baro: tuple[float, float, float]           # down channel from the barometer
    m_off: float                                 # origin altitude from GPS height
    m_off_startup: tuple[float, ...]             # the same from the first heights (ends in m_off)
    # GPS innovation gate: steady innovation covariance times sigma^2; the position part
    # uses the receiver's own eph when it says it is worse than the configured noise
    gate2: float
    p_prior_pos: float
    gate_vel2: float
    # timing, in loop ticks and microseconds
    delay_ticks: int
    gps_timeout_us: int
    baro_timeout_us: int
    settle_us: int

    @classmethod
    def from_design(cls, d: EstimatorDesign, model: VehicleModel, cfg: EstimatorConfig,
                    loop_rate_hz: float) -> "TickGains":
        ixx, iyy, izz = model.inertia_kg_m2
        gate2 = cfg.gps_gate_sigma ** 2
        return cls(
            m_rate=tuple(float(d.rate.M[i, i]) for i in range(3)),
            b_rate=tuple(tuple(float(v) for v in row) for row in d.attitude_B[3:6]),
            u_eq=tuple(float(v) for v in d.u_eq),
            v_dead=dead_zone_volts(model),
            gyro_coupling=((izz - iyy) / ixx, (ixx - izz) / iyy, (iyy - ixx) / izz),
            m_tilt=(float(d.tilt.M[0, 0]), float(d.tilt.M[1, 0])),
            m_level=(float(d.tilt_level.M[0, 0]), float(d.tilt_level.M[1, 0])),
            m_head=(float(d.heading.M[0, 0]), float(d.heading.M[1, 0])),
            m_h=tuple(tuple(float(v) for v in row) for row in d.nav_h.M),
            m_h_startup=tuple(tuple(tuple(float(v) for v in row) for row in M) for M in d.nav_h_startup),
            m_vgps=tuple(tuple(float(v) for v in row) for row in d.nav_v_gps.M),
            m_baro=tuple(float(v) for v in d.nav_baro.M[:, 0]),
            m_off=float(d.origin_alt.M[0, 0]),
            m_off_startup=tuple(float(M[0, 0]) for M in d.origin_alt_startup),
            gate2=gate2,
            p_prior_pos=float(d.nav_h.P[0, 0]),
            gate_vel2=gate2 * float(d.nav_h.S[1, 1]),
            delay_ticks=max(0, round(cfg.gps_delay_s * loop_rate_hz)),
            gps_timeout_us=round(cfg.gps_timeout_s * 1e6),
            baro_timeout_us=round(cfg.baro_timeout_s * 1e6),
            settle_us=round(cfg.attitude_settle_s * 1e6))
