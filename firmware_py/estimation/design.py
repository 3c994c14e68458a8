"""Design-time maths of the estimator: models, c2d, steady-state Kalman gains (run once).

Every gain here is the steady-state gain of a discrete Kalman filter, obtained as in
seed 001 ch. V (Velosa 2011, sec. 5.5, eq. 5.29 ``Kest = kalmd(sys, Qk, Rk, ts)``):

1. a continuous model ``x' = A x + B u + G w``, ``y = C x + v`` (eq. 5.10);
2. c2d (zero-order hold) at the period at which the measurement arrives, and the
   discrete process-noise covariance ``Qd = int_0^Ts e^{A t} G Qc G' e^{A' t} dt`` (Van Loan),
   which is what MATLAB's ``kalmd`` does;
3. dlqe ``(Phi, I, C, Qd, Rd)``: the *predictor* gain ``L = Phi P C' (C P C' + R)^-1``
   and the a-priori covariance ``P`` (solution of the DARE).
   The estimator runs in the *current* (filter) form of eq. 5.18 with a prediction step in
   front (the [interp] of control_spec A7): ``x_bar = Phi x_hat + Gamma u``,
   ``x_hat = x_bar + M (y - C x_bar)`` with **M = P C' (C P C' + R)^-1** (eq. 5.22). ``L``
   is kept for inspection (``L = Phi M``; tested against ``control.dlqe``).

The design runs at every boot (it depends on EST_* parameters and the loop rate), so it is
done in plain numpy: importing scipy and python-control would cost about 1 s, twice the
whole start-up budget. ``c2d`` is ``control.linearize.zoh`` (a [13/13] Pade ``expm``), and
``dlqe`` is ``filter_dare``, the structure-preserving doubling algorithm on the DARE (a few
dozen small products, quadratic convergence; its DARE residual is at round-off). Both match
``control.c2d`` / ``control.dlqe`` to ~1e-11 relative, which the tests hold them to; being
plain deterministic numpy, every boot designs bit-identical gains.

A sensor that delivers every N loop ticks gets a gain designed with the model discretised at
its own period (c2d at N T): between its samples the channel only predicts, so the N-step
transition is exactly the c2d model at N T, and dlqe on it is the steady-state gain of the
multi-rate filter at that sensor's instants (tested against the per-tick recursion). That is
exact when one sensor aids a channel; so the down axis is split rather than given two
overlapping designs: the barometer aids z, and GPS height aids the altitude of z = 0.

After a reset to a GPS fix (the origin being set, or a return after an outage) the filter
first runs the time-varying Kalman gains from that instant (``startup_gains``: the Riccati
recursion from the reset covariance, computed once at design time), which end in the
steady-state dlqe gain; the origin-altitude channel does the same from its first GPS height.

Channels (state orders):
    rate      [P, Q, R]          body rates; rate' = B_att (u - u_eq) + w (seed A4 rows 4-6),
                                 measured by the bias-corrected gyro at the loop rate
    tilt      [angle, bias]      roll and pitch, each: angle' = w_meas - bias, measured by the
                                 accelerometer's gravity direction at the loop rate (GPS-aided)
    tilt_level [angle, bias]     the same without GPS (levelling: kinematic accel. unknown)
    heading   [psi, bias]        same model, measured by the tilt-compensated magnetometer at
                                 the magnetometer rate
    nav_h     [pos, vel, bias]   one per horizontal NED axis: vel' = a_meas - bias, GPS
                                 position and velocity at the GPS rate
    nav_baro  [pos, vel, bias]   down axis, barometric height at the baro rate
    nav_v_gps [pos, vel, bias]   down axis, GPS height and vertical speed (used when the
                                 barometer is silent)
    origin_alt [alt]             random walk: altitude of the barometric z = 0 (the NED origin)
                                 in the GPS frame, measured by GPS height + z at the GPS rate
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

import numpy as np

from quadsitl_common.esc import V_MAX

from ..control.linearize import zoh
from ..model import VehicleModel
from .riccati import filter_dare, van_loan_qd

# ISA troposphere (ICAO Doc 7488): the same constants as the plant's atmosphere model.
ISA_SEA_LEVEL_PA = 101325.0
ISA_SEA_LEVEL_K = 288.15
ISA_LAPSE_K_M = 0.0065
ISA_R_AIR = 287.05287          # J/(kg K)
ISA_G = 9.80665
ISA_EXP = ISA_G / (ISA_R_AIR * ISA_LAPSE_K_M)   # 5.25588
ISA_SEA_LEVEL_RHO = ISA_SEA_LEVEL_PA / (ISA_R_AIR * ISA_SEA_LEVEL_K)   # 1.225 kg/m^3

# World Magnetic Model 2025 at the default home (DESIGN.md, Brasilia -15.7939, -47.8828):
# F 22.8 uT, D -21.9 deg, I -9.3 deg; field NED (0.2088, -0.0839, -0.0368) gauss.
BRASILIA_DECLINATION_RAD = math.atan2(-0.0839, 0.2088)          # -0.3822 rad (-21.9 deg)
BRASILIA_HORIZONTAL_GAUSS = math.hypot(0.2088, -0.0839)         # 0.2250 gauss


def pressure_altitude_m(p_pa: float) -> float:
    """ISA pressure altitude [m] of a static pressure [Pa] (inverse of the ISA troposphere)."""
    return (ISA_SEA_LEVEL_K / ISA_LAPSE_K_M) * (1.0 - (p_pa / ISA_SEA_LEVEL_PA) ** (1.0 / ISA_EXP))


_MAY_BE_NEGATIVE = ("mag_declination_rad",)
# zero bias walks are allowed (the parameter table allows them): the bias is then a constant,
# learnt by the start-up gains and no longer moved by the steady-state gain
_MAY_BE_ZERO = ("motor_time_constant_s", "unaided_velocity_tau_s", "gps_delay_s", "gps_min_fix_type",
                "accel_bias_walk_m_s2_sqrt_s", "gyro_bias_walk_rad_s_sqrt_s")


@dataclass(frozen=True)
class EstimatorConfig:
    """Noise and timing of the estimator. Standard deviations are per sample unless the unit
    says per sqrt(s) (a continuous random walk). Unknown keys raise (it is a dataclass)."""
    # sensor white noise (per sample)
    accel_noise_m_s2: float = 0.04          # accelerometer, at the loop rate
    gyro_noise_rad_s: float = 0.004         # gyroscope, at the loop rate
    mag_noise_gauss: float = 0.002          # magnetometer, per axis
    baro_noise_pa: float = 1.2              # static pressure
    gps_pos_noise_m: float = 0.05           # GPS horizontal position, per axis
    gps_alt_noise_m: float = 0.1            # GPS height
    gps_vel_noise_m_s: float = 0.05         # GPS velocity, per axis
    # process noise (random walks)
    accel_bias_walk_m_s2_sqrt_s: float = 0.006     # NED specific-force bias state
    gyro_bias_walk_rad_s_sqrt_s: float = 4e-5      # gyro bias state
    rate_model_noise_rad_s2_sqrt_s: float = 0.5    # torque-model error on rate' = B (u - u_eq)
    angle_noise_rad_sqrt_s: float = 0.002          # kinematics / rate-estimate error on the angles
    baro_drift_m_sqrt_s: float = 0.002             # barometer drift against GPS height
    accel_bias_initial_m_s2: float = 0.1           # horizontal bias state at a reset (1 sigma)
    # effective noise of the accelerometer tilt measurement: unmodelled specific force
    # (drag, vibration, error of the kinematic-acceleration estimate) over g. With GPS the
    # kinematic acceleration is known and the measurement is good; without it (levelling,
    # a_kin taken as 0) every manoeuvre is a tilt error of several degrees, so its own gain.
    tilt_noise_rad: float = 0.05
    tilt_level_noise_rad: float = 0.5
    # timing
    mag_rate_hz: float = 100.0
    baro_rate_hz: float = 50.0
    gps_rate_hz: float = 10.0
    gps_delay_s: float = 0.1                # receiver latency: a fix describes this long ago
    gps_timeout_s: float = 0.5              # no fix for this long: horizontal aiding lost
    baro_timeout_s: float = 0.5
    # geometry / environment
    mag_declination_rad: float = BRASILIA_DECLINATION_RAD
    mag_horizontal_gauss: float = BRASILIA_HORIZONTAL_GAUSS   # converts mag noise to yaw noise
    # vehicle (estimator's own assumption, not the plant's)
    motor_time_constant_s: float = 0.02     # first-order lag of the rotor thrust
    # robustness
    gps_min_fix_type: int = 3               # MAVLink GPS_FIX_TYPE_3D_FIX
    gps_max_eph_m: float = 5.0
    gps_gate_sigma: float = 6.0             # innovation gate (in predicted innovation sigmas)
    gps_reset_after_rejects: int = 10       # consecutive rejected fixes before a reset to GPS
    unaided_velocity_tau_s: float = 10.0    # without GPS, horizontal velocity leaks to 0
    attitude_settle_s: float = 0.5          # after alignment, before the attitude is "valid"

    def __post_init__(self):
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ValueError(f"EstimatorConfig.{f.name} must be a finite number, got {v!r}")
            if f.name in _MAY_BE_NEGATIVE:
                continue
            if f.name in _MAY_BE_ZERO:
                if v < 0:
                    raise ValueError(f"EstimatorConfig.{f.name} must be >= 0, got {v!r}")
            elif v <= 0:
                raise ValueError(f"EstimatorConfig.{f.name} must be positive, got {v!r}")


class KalmanDesign:
    """One steady-state discrete Kalman design (kalmd equivalent).

    Attributes: ``name``, ``ts_s`` (design period), ``A, B, G, C`` (continuous model),
    ``Qc`` (continuous process-noise spectral density), ``Rd`` (per-sample measurement
    covariance), ``Phi, Gamma`` (c2d ZOH), ``Qd`` (Van Loan), ``L`` (dlqe predictor gain),
    ``P`` (a-priori steady covariance), ``M`` (filter-form gain), ``Pf`` (a-posteriori
    covariance ``(I - M C) P``), ``poles`` (eig(Phi - L C)).
    """

    def __init__(self, name: str, A, B, G, C, Qc, Rd, ts_s: float):
        self.name = name
        self.ts_s = float(ts_s)
        self.A, self.B, self.G, self.C = (np.atleast_2d(np.asarray(m, float)) for m in (A, B, G, C))
        self.Qc = np.atleast_2d(np.asarray(Qc, float))
        self.Rd = np.atleast_2d(np.asarray(Rd, float))
        n = self.A.shape[0]
        self.Phi, self.Gamma = zoh(self.A, self.B, self.ts_s)
        self.Qd = van_loan_qd(self.A, self.G, self.Qc, self.ts_s)
        self.P = filter_dare(self.Phi, self.C, self.Qd, self.Rd)
        S = self.C @ self.P @ self.C.T + self.Rd
        self.M = self.P @ self.C.T @ np.linalg.inv(S)
        self.L = self.Phi @ self.M                   # python-control's dlqe gain
        self.poles = np.linalg.eigvals(self.Phi - self.L @ self.C)
        self.S = S                                   # steady innovation covariance
        self.Pf = (np.eye(n) - self.M @ self.C) @ self.P

    def summary(self) -> dict:
        return {"name": self.name, "ts_s": self.ts_s, "M": self.M.tolist(), "L": self.L.tolist(),
                "P_prior": self.P.tolist(), "P_post": self.Pf.tolist(),
                "poles_abs": np.abs(self.poles).tolist(),
                "time_constants_s": [(-self.ts_s / math.log(abs(p))) if 0 < abs(p) < 1 else math.inf
                                     for p in self.poles]}


# ---------------------------------------------------------------------------- models
def attitude_model(model: VehicleModel):
    """Seed 001 6-state attitude model at hover, x = [phi theta psi P Q R], u = V1..V4.

    A = [[0, I3], [0, 0]] (control_spec A4, hover), B rows 4-6 from eq. 3.46 with
    dF_i/dV_i = c_i g: P row (c g d / Ixx)[0 -1 0 1], Q row (c g d / Iyy)[1 0 -1 0],
    R row (c g K_MF / Izz)[-1 1 -1 1] ("+" frame, seed numbering). Returns (A, B, u_eq).
    """
    ixx, iyy, izz = model.inertia_kg_m2
    d, k = model.arm_m, model.k_mf_m
    dfdv = [c * model.g for c in model.c_kgf_per_v]
    A = np.zeros((6, 6))
    A[0:3, 3:6] = np.eye(3)
    B = np.zeros((6, 4))
    B[3] = [0.0, -dfdv[1] * d / ixx, 0.0, dfdv[3] * d / ixx]
    B[4] = [dfdv[0] * d / iyy, 0.0, -dfdv[2] * d / iyy, 0.0]
    B[5] = [-dfdv[0] * k / izz, dfdv[1] * k / izz, -dfdv[2] * k / izz, dfdv[3] * k / izz]
    return A, B, np.array(model.hover_volts())


def design_rate(model: VehicleModel, cfg: EstimatorConfig, ts_s: float) -> KalmanDesign:
    _, B6, _ = attitude_model(model)
    q = cfg.rate_model_noise_rad_s2_sqrt_s ** 2
    return KalmanDesign("rate [P Q R] / gyro", np.zeros((3, 3)), B6[3:6], np.eye(3), np.eye(3),
                        q * np.eye(3), cfg.gyro_noise_rad_s ** 2 * np.eye(3), ts_s)


def _angle_bias_model():
    # x = [angle, gyro bias]; input = measured rate: angle' = w_meas - bias
    A = np.array([[0.0, -1.0], [0.0, 0.0]])
    B = np.array([[1.0], [0.0]])
    return A, B


def design_tilt(cfg: EstimatorConfig, ts_s: float, levelling: bool = False) -> KalmanDesign:
    A, B = _angle_bias_model()
    Qc = np.diag([cfg.angle_noise_rad_sqrt_s ** 2, cfg.gyro_bias_walk_rad_s_sqrt_s ** 2])
    if levelling:
        return KalmanDesign("tilt [angle bias] / accelerometer, levelling (no GPS)", A, B, np.eye(2),
                            [[1.0, 0.0]], Qc, [[cfg.tilt_level_noise_rad ** 2]], ts_s)
    return KalmanDesign("tilt [angle bias] / accelerometer, GPS-aided", A, B, np.eye(2), [[1.0, 0.0]],
                        Qc, [[cfg.tilt_noise_rad ** 2]], ts_s)


def mag_yaw_noise_rad(cfg: EstimatorConfig) -> float:
    """Heading noise of the tilt-compensated magnetometer: the across-field component of the
    noise over the horizontal field strength."""
    return cfg.mag_noise_gauss / cfg.mag_horizontal_gauss


def design_heading(cfg: EstimatorConfig) -> KalmanDesign:
    A, B = _angle_bias_model()
    Qc = np.diag([cfg.angle_noise_rad_sqrt_s ** 2, cfg.gyro_bias_walk_rad_s_sqrt_s ** 2])
    return KalmanDesign("heading [psi bias] / magnetometer", A, B, np.eye(2), [[1.0, 0.0]], Qc,
                        [[mag_yaw_noise_rad(cfg) ** 2]], 1.0 / cfg.mag_rate_hz)


def _nav_model():
    # x = [pos, vel, bias]; input = measured kinematic acceleration: vel' = a_meas - bias
    A = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, -1.0], [0.0, 0.0, 0.0]])
    B = np.array([[0.0], [1.0], [0.0]])
    return A, B


def _nav_qc(cfg: EstimatorConfig, loop_ts_s: float) -> np.ndarray:
    # accelerometer white noise per sample at the loop rate -> spectral density sigma^2 T
    return np.diag([0.0, cfg.accel_noise_m_s2 ** 2 * loop_ts_s, cfg.accel_bias_walk_m_s2_sqrt_s ** 2])


def design_nav_gps(cfg: EstimatorConfig, loop_ts_s: float, pos_noise_m: float, name: str) -> KalmanDesign:
    A, B = _nav_model()
    return KalmanDesign(name, A, B, np.eye(3), [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
                        _nav_qc(cfg, loop_ts_s), np.diag([pos_noise_m ** 2, cfg.gps_vel_noise_m_s ** 2]),
                        1.0 / cfg.gps_rate_hz)


def baro_height_noise_m(cfg: EstimatorConfig) -> float:
    """Pressure noise as height noise, dh = dp / (rho g) with the ISA sea-level density
    (conservative by 10 % at 1000 m, where the same pressure noise is a larger height)."""
    return cfg.baro_noise_pa / (ISA_SEA_LEVEL_RHO * ISA_G)


def design_nav_baro(cfg: EstimatorConfig, loop_ts_s: float) -> KalmanDesign:
    A, B = _nav_model()
    return KalmanDesign("nav down [pos vel bias] / baro", A, B, np.eye(3), [[1.0, 0.0, 0.0]],
                        _nav_qc(cfg, loop_ts_s), [[baro_height_noise_m(cfg) ** 2]], 1.0 / cfg.baro_rate_hz)


def design_origin_alt(cfg: EstimatorConfig, nav_baro: KalmanDesign) -> KalmanDesign:
    # y = GPS height + barometric z: GPS noise plus the baro channel's own error; the state
    # walks as the barometer drifts against GPS
    r = cfg.gps_alt_noise_m ** 2 + nav_baro.Pf[0, 0]
    return KalmanDesign("origin altitude / GPS height", [[0.0]], [[0.0]], [[1.0]], [[1.0]],
                        [[cfg.baro_drift_m_sqrt_s ** 2]], [[r]], 1.0 / cfg.gps_rate_hz)


@dataclass
class EstimatorDesign:
    loop_ts_s: float
    rate: KalmanDesign
    tilt: KalmanDesign
    tilt_level: KalmanDesign
    heading: KalmanDesign
    nav_h: KalmanDesign
    nav_baro: KalmanDesign
    nav_v_gps: KalmanDesign
    origin_alt: KalmanDesign
    attitude_A: np.ndarray = field(repr=False)
    attitude_B: np.ndarray = field(repr=False)
    u_eq: np.ndarray = field(repr=False)
    # start-up gains after the origin is set or the horizontal state is reset to a fix:
    # the time-varying Kalman gains from that instant, ending with the steady-state M
    nav_h_startup: list = field(default_factory=list, repr=False)
    origin_alt_startup: list = field(default_factory=list, repr=False)

    def channels(self) -> list[KalmanDesign]:
        return [self.rate, self.tilt, self.tilt_level, self.heading, self.nav_h, self.nav_baro,
                self.nav_v_gps, self.origin_alt]


def startup_gains(d: KalmanDesign, P0, rtol: float = 1e-3, max_steps: int = 3000) -> list[np.ndarray]:
    """Filter-form gains of the time-varying Kalman filter started with the a-posteriori
    covariance ``P0`` (e.g. right after a reset to a fix), one per measurement instant of
    ``d``, until they match the steady-state (dlqe) gain within ``rtol``; the list ends with
    ``d.M`` itself. The Riccati recursion is data-independent, so this is computed once.

    Why: after a reset the steady-state gain is not the optimal one. With a 0.5 m receiver the
    steady-state position time constant is 10 s, while averaging the first fixes brings the
    error down as 1/sqrt(n) in about a second.
    """
    P = np.array(P0, dtype=float)
    out: list[np.ndarray] = []
    # np.allclose(M, d.M, rtol, atol=rtol * max|d.M|) with the invariants out of the loop (it
    # runs at every boot: a few hundred steps of tiny matrices)
    tol = rtol * np.abs(d.M).max() + rtol * np.abs(d.M)
    Phi, Phi_T, C, C_T, Qd, Rd, ident = d.Phi, d.Phi.T, d.C, d.C.T, d.Qd, d.Rd, np.eye(P.shape[0])
    for _ in range(max_steps):
        P = Phi @ P @ Phi_T + Qd
        M = P @ C_T @ np.linalg.inv(C @ P @ C_T + Rd)
        if (np.abs(M - d.M) <= tol).all():
            break
        out.append(M)
        P = (ident - M @ C) @ P
    out.append(d.M.copy())
    return out


def design_estimator(model: VehicleModel, cfg: EstimatorConfig, loop_rate_hz: float) -> EstimatorDesign:
    ts = 1.0 / loop_rate_hz
    A, B, u_eq = attitude_model(model)
    nav_baro = design_nav_baro(cfg, ts)
    nav_h = design_nav_gps(cfg, ts, cfg.gps_pos_noise_m, "nav north/east [pos vel bias] / GPS")
    origin_alt = design_origin_alt(cfg, nav_baro)
    return EstimatorDesign(
        loop_ts_s=ts,
        rate=design_rate(model, cfg, ts),
        tilt=design_tilt(cfg, ts),
        tilt_level=design_tilt(cfg, ts, levelling=True),
        heading=design_heading(cfg),
        nav_h=nav_h,
        nav_baro=nav_baro,
        nav_v_gps=design_nav_gps(cfg, ts, cfg.gps_alt_noise_m, "nav down [pos vel bias] / GPS"),
        origin_alt=origin_alt,
        attitude_A=A, attitude_B=B, u_eq=u_eq,
        # reset to a fix: position and velocity carry that fix's noise, the bias is unknown
        nav_h_startup=startup_gains(nav_h, np.diag([cfg.gps_pos_noise_m ** 2, cfg.gps_vel_noise_m_s ** 2,
                                                    cfg.accel_bias_initial_m_s2 ** 2])),
        # the origin altitude starts as one GPS height
        origin_alt_startup=startup_gains(origin_alt, origin_alt.Rd))


def seed_attitude_design(model: VehicleModel, ts_s: float = 0.001, qk: float = 1e-4,
                         rk: float = 1e-4) -> KalmanDesign:
    """The seed's own design, for reference: 6-state hover model, G = I, C = I6, D = 0,
    Qk = Rk = 1e-4 I6, ts = 1 ms, kalmd (seed 001 eqs. 5.23-5.29). As in MATLAB's kalmd, Qk
    and Rk are continuous densities: Qd by Van Loan and Rd = Rk / ts."""
    A, B, _ = attitude_model(model)
    return KalmanDesign("seed 001 ch. V attitude (C = I6)", A, B, np.eye(6), np.eye(6),
                        qk * np.eye(6), rk / ts_s * np.eye(6), ts_s)


def dead_zone_volts(model: VehicleModel) -> tuple[float, ...]:
    """Below V0_i / c_i a motor gives no thrust (eq. 3.44): the linear B does not apply."""
    return tuple(min(v0 / c, V_MAX) for v0, c in zip(model.v0_kgf, model.c_kgf_per_v))
