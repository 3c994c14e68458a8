"""Discrete steady-state Kalman estimator for the 400 Hz loop (seed 001 ch. V, extended).

One call of :meth:`Estimator.update` per main-loop tick. Gains are designed once at
construction (``design.py``: c2d + dlqe in plain numpy, about 10 ms, used in the filter form
``M = P C' (C P C' + R)^-1``); the tick itself is plain float arithmetic (about 10 us).

Per tick, in data-flow order:

1. rates ``[P Q R]``: predict with the seed's linear model ``rate' = B_att (u - u_eq)``
   (eq. 3.46 / control_spec A4; ``u`` = motor voltages commanded last tick, through a
   first-order rotor lag and the dead zone) plus the rigid-body coupling of eq. 3.36;
   correct with the bias-corrected gyro (gain ``rate.M``).
2. Euler angles: propagate with the exact Z-Y-X kinematics of eq. 3.36 from the estimated
   rates, so tilted flight is integrated correctly.
3. navigation, per NED axis ``[pos vel bias]``: predict with the specific force rotated to
   NED plus gravity (the c2d ZOH model of the axis at the loop period).
4. roll, pitch: the accelerometer's gravity direction ``g_b = f - R' a_kin`` with the
   estimated kinematic acceleration ``a_kin`` removed (while GPS aids the horizontal channels
   that is the GPS-aided estimate, gain ``tilt.M``; without GPS its horizontal part is taken
   as zero, i.e. levelling, with the slower gain ``tilt_level.M``); states [angle, gyro bias].
5. yaw (when a magnetometer sample arrived): tilt-compensated field + declination, gain
   ``heading.M`` designed at the magnetometer period.
6. barometer (when a sample arrived): ISA pressure height relative to the start (mean of
   the samples while settling), gain ``nav_baro.M`` on the down channel (baro period).
7. GPS (when a fix arrived): the fix describes ``gps_delay_s`` ago, so it is compared with the
   estimate of that many ticks ago (ring buffer of the state minus the corrections applied
   so far, so that corrections made since then count) and the correction is applied to the
   current state: gains ``nav_h.M`` per horizontal axis, preceded after a reset by the
   start-up gains ``nav_h_startup``. GPS height refines the altitude of the origin
   (``origin_alt.M``) while z stays barometric; with the barometer silent, GPS height and
   vertical speed correct the down channel (``nav_v_gps.M``). The first good fix sets the
   NED origin (flat earth about it, R = 6378137 m, ``quadsitl_common.geodesy``): its lat/lon
   are the fix's, its altitude that of z = 0 (the start).

Tilt and GPS: with GPS the roll/pitch innovation is, in effect, the navigation channel's
horizontal acceleration error (bias state) seen as a tilt (a tilt error and a horizontal
accelerometer bias look the same to GPS). Whatever the tilt correction explains is moved out
of the bias state in the same tick, so the navigation acceleration, and therefore the
navigation channel's designed (dlqe) dynamics, are not disturbed by the attitude update.
What remains in roll/pitch is the accelerometer's own horizontal bias over g.

Before the first fix the horizontal position is dead reckoning relative to the start and
``valid`` speaks for the attitude only; after it, ``valid`` also needs a fix within
``gps_timeout_s``. Without GPS the horizontal velocity leaks to zero with
``unaided_velocity_tau_s`` (bounded drift rather than a runaway).

Frames and units: NED earth frame, FRD body frame, SI; Euler angles Z-Y-X.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from quadsitl_common.geodesy import geodetic_to_ned

from ..messages import SensorFrame, StateEstimate
from ..model import V_MAX, VehicleModel
from .design import (EstimatorConfig, EstimatorDesign, design_estimator, dead_zone_volts,
                     pressure_altitude_m)

_TWO_PI = 2.0 * math.pi
_MAX_TILT_COS = math.cos(math.radians(85.0))   # keep tan/sec of the kinematics finite


def _wrap(a: float) -> float:
    """Angle to [-pi, pi)."""
    return (a + math.pi) % _TWO_PI - math.pi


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


class Estimator:
    """Steady-state discrete Kalman estimator of the full state.

    Parameters
    ----------
    model : VehicleModel
        The firmware's model (from parameters): gives B_att and u_eq.
    config : EstimatorConfig
        Noise, sensor rates, GPS delay, declination.
    loop_rate_hz : float
        Rate at which :meth:`update` is called (the loop period is 1/loop_rate_hz).
    """

    def __init__(self, model: VehicleModel, config: EstimatorConfig | None = None,
                 loop_rate_hz: float = 400.0):
        if not (loop_rate_hz > 0 and math.isfinite(loop_rate_hz)):
            raise ValueError(f"loop_rate_hz must be positive, got {loop_rate_hz!r}")
        self.model = model
        self.config = cfg = config or EstimatorConfig()
        for name in ("mag_rate_hz", "baro_rate_hz", "gps_rate_hz"):
            if getattr(cfg, name) > loop_rate_hz:
                raise ValueError(f"{name} = {getattr(cfg, name)} exceeds the loop rate {loop_rate_hz}")
        self.loop_rate_hz = float(loop_rate_hz)
        self.ts_s = 1.0 / loop_rate_hz
        self.design: EstimatorDesign = design_estimator(model, cfg, loop_rate_hz)
        d = self.design
        # ---- gains as plain floats (the tick must not touch numpy)
        self._m_rate = tuple(float(d.rate.M[i, i]) for i in range(3))
        self._b_rate = [[float(v) for v in row] for row in d.attitude_B[3:6]]
        self._u_eq = tuple(float(v) for v in d.u_eq)
        self._v_dead = dead_zone_volts(model)
        ixx, iyy, izz = model.inertia_kg_m2
        self._gyro_coupling = ((izz - iyy) / ixx, (ixx - izz) / iyy, (iyy - ixx) / izz)
        self._m_tilt = (float(d.tilt.M[0, 0]), float(d.tilt.M[1, 0]))
        self._m_level = (float(d.tilt_level.M[0, 0]), float(d.tilt_level.M[1, 0]))
        self._m_head = (float(d.heading.M[0, 0]), float(d.heading.M[1, 0]))
        self._m_h = tuple(tuple(float(v) for v in row) for row in d.nav_h.M)         # 3x2
        self._m_h_startup = tuple(tuple(tuple(float(v) for v in row) for row in M) for M in d.nav_h_startup)
        self._m_off_startup = tuple(float(M[0, 0]) for M in d.origin_alt_startup)
        self._m_vgps = tuple(tuple(float(v) for v in row) for row in d.nav_v_gps.M)  # 3x2
        self._m_baro = tuple(float(v) for v in d.nav_baro.M[:, 0])                   # 3
        self._m_off = float(d.origin_alt.M[0, 0])
        # GPS innovation gate: steady innovation covariance times sigma^2; the position part
        # uses the receiver's own eph when it says it is worse than the configured noise
        self._gate2 = cfg.gps_gate_sigma ** 2
        self._p_prior_pos = float(d.nav_h.P[0, 0])
        self._gate_vel2 = self._gate2 * float(d.nav_h.S[1, 1])
        self._delay_ticks = max(0, round(cfg.gps_delay_s * loop_rate_hz))
        self._gps_timeout_us = round(cfg.gps_timeout_s * 1e6)
        self._baro_timeout_us = round(cfg.baro_timeout_s * 1e6)
        self._settle_us = round(cfg.attitude_settle_s * 1e6)
        self.reset()

    # ------------------------------------------------------------------ public
    def reset(self) -> None:
        """Forget everything (origin, alignment, biases): as at power-up."""
        self._last_time_us: int | None = None
        self._last_estimate: StateEstimate | None = None
        self._tick = 0
        self.gps_pos_test_ratio = 0.0        # of the last GPS fix (ESTIMATOR_STATUS)
        self.gps_vel_test_ratio = 0.0
        self._aligned_us: int | None = None
        self._heading_aligned = False
        # attitude
        self.phi = self.theta = self.psi = 0.0             # rad, Z-Y-X
        self.p = self.q = self.r = 0.0                      # rad/s, FRD
        self.bgx = self.bgy = self.bgz = 0.0                # gyro bias, body [rad/s]
        self._u_f = list(self._u_eq)                        # lagged motor voltages [V]
        self._u_init = False
        # navigation (NED): position, velocity, specific-force bias
        self.pn = self.pe = self.pd = 0.0
        self.vn = self.ve = self.vd = 0.0
        self.bn = self.be = self.bd = 0.0
        self.a_kin = (0.0, 0.0, 0.0)                        # estimated kinematic accel, NED
        self._baro_ref_m: float | None = None
        self._baro_ref_n = 0
        self.origin_alt_correction_m = 0.0
        self._last_baro_us: int | None = None
        self._last_gps_us: int | None = None
        self.origin: tuple[float, float, float] | None = None
        # GPS latency: ring buffer of (pos, vel) - (sum of corrections applied so far)
        n = self._delay_ticks + 1
        self._hist = [(0.0, 0.0, 0.0, 0.0, 0.0, 0.0)] * n
        self._hist_len = 0
        self._corr = [0.0] * 6
        self.gps_rejected = 0
        self.gps_resets = 0
        self.bad_samples = 0
        self._consecutive_rejects = 0
        self._h_fixes = 0                       # fixes used since the last horizontal reset
        self._alt_fixes = 0                     # GPS heights used for the origin altitude

    def design_report(self) -> dict:
        """Every channel's design (period, M, L, covariances, poles) as plain lists."""
        return {c.name: c.summary() for c in self.design.channels()}

    @property
    def status(self) -> EstimatorStatus:
        t = self._last_time_us or 0
        return EstimatorStatus(
            attitude_valid=self._attitude_valid(t), heading_aligned=self._heading_aligned,
            horizontal_aided=self._h_aided(t), vertical_aided=self._v_aided(t),
            origin_set=self.origin is not None, gps_rejected=self.gps_rejected,
            gps_resets=self.gps_resets, bad_samples=self.bad_samples,
            gyro_bias_rad_s=(self.bgx, self.bgy, self.bgz),
            accel_bias_ned_m_s2=(self.bn, self.be, self.bd),
            origin_alt_correction_m=self.origin_alt_correction_m)

    def update(self, frame: SensorFrame, u_volts=None) -> StateEstimate:
        """One loop tick: predict with the IMU sample, correct with whatever arrived.

        ``u_volts``: the four motor voltages commanded on the previous tick (held since);
        None means "unknown" and the rate model is given no torque.
        A repeated ``time_us`` (lockstep resend) returns the last estimate unchanged.
        """
        imu = frame.imu
        t_us = imu.time_us
        last = self._last_time_us
        T = self.ts_s
        if last is None:
            dt = T
        else:
            if t_us == last and self._last_estimate is not None:
                return self._last_estimate
            dt = (t_us - last) * 1e-6
            dt = T * 0.5 if dt < T * 0.5 else (T * 2.0 if dt > T * 2.0 else dt)
        self._last_time_us = t_us
        ax, ay, az = imu.accel_frd_m_s2
        gx, gy, gz = imu.gyro_frd_rad_s
        if not math.isfinite(ax + ay + az + gx + gy + gz):
            # a corrupt IMU sample: skip this tick's prediction (hold), report it
            self.bad_samples += 1
            est = self._make_estimate(t_us)
            self._last_estimate = est
            return est
        if self._aligned_us is None:
            self._align(ax, ay, az, t_us)

        # ---- 1. rates: seed model prediction, gyro correction
        self._predict_rates(u_volts, dt)
        mp, mq, mr = self._m_rate
        p = self.p + mp * (gx - self.bgx - self.p)
        q = self.q + mq * (gy - self.bgy - self.q)
        r = self.r + mr * (gz - self.bgz - self.r)
        self.p, self.q, self.r = p, q, r

        # ---- 2. Euler kinematics (eq. 3.36)
        phi, theta = self.phi, self.theta
        sf, cf = math.sin(phi), math.cos(phi)
        ct = math.cos(theta)
        if ct < _MAX_TILT_COS:
            ct = _MAX_TILT_COS
        st = math.sin(theta)
        qs_rc = q * sf + r * cf
        phi += dt * (p + st / ct * qs_rc)
        theta += dt * (q * cf - r * sf)
        psi = self.psi + dt * qs_rc / ct

        # ---- 3. navigation prediction: a = R f + g - bias (ZOH c2d of the axis model)
        sf, cf = math.sin(phi), math.cos(phi)
        st, ct = math.sin(theta), math.cos(theta)
        sp, cp = math.sin(psi), math.cos(psi)
        r11, r12, r13 = ct * cp, sf * st * cp - cf * sp, cf * st * cp + sf * sp
        r21, r22, r23 = ct * sp, cf * cp + sf * st * sp, cf * st * sp - sf * cp
        r31, r32, r33 = -st, sf * ct, cf * ct
        g = self.model.g
        an = r11 * ax + r12 * ay + r13 * az - self.bn
        ae = r21 * ax + r22 * ay + r23 * az - self.be
        ad = r31 * ax + r32 * ay + r33 * az + g - self.bd
        h2 = 0.5 * dt * dt
        self.pn += dt * self.vn + h2 * an
        self.pe += dt * self.ve + h2 * ae
        self.pd += dt * self.vd + h2 * ad
        self.vn += dt * an
        self.ve += dt * ae
        self.vd += dt * ad
        h_aided = self._h_aided(t_us)
        if not h_aided and self.config.unaided_velocity_tau_s > 0.0:
            k = dt / self.config.unaided_velocity_tau_s
            self.vn -= k * self.vn
            self.ve -= k * self.ve
        self.a_kin = (an, ae, ad)

        # ---- 4. roll and pitch from the accelerometer's gravity direction
        kn, ke = (an, ae) if h_aided else (0.0, 0.0)
        kd = ad if self._v_aided(t_us) else 0.0
        # g_b = f - R' a_kin (body frame)
        gbx = ax - (r11 * kn + r21 * ke + r31 * kd)
        gby = ay - (r12 * kn + r22 * ke + r32 * kd)
        gbz = az - (r13 * kn + r23 * ke + r33 * kd)
        gnorm2 = gbx * gbx + gby * gby + gbz * gbz
        m_a, m_b = self._m_tilt if h_aided else self._m_level
        if 0.25 * g * g < gnorm2 < 2.25 * g * g:
            e_phi = _wrap(math.atan2(-gby, -gbz) - phi)
            e_theta = math.atan2(gbx, math.sqrt(gby * gby + gbz * gbz)) - theta
            phi += m_a * e_phi
            theta += m_a * e_theta
            # bias gains act on Euler-axis rates; map to body: w = T^-1 eul_dot
            self._correct_gyro_bias(m_b * e_phi, m_b * e_theta, 0.0, phi, theta)
            if h_aided:
                # While GPS aids, the innovation is the navigation channel's acceleration
                # error (bias state) seen as a tilt: a tilt error and a horizontal
                # specific-force bias are the same to GPS. The part the tilt now explains
                # is moved out of the bias state so the navigation acceleration (and so
                # the navigation channel's designed dynamics) is unchanged by the move.
                sf, cf = math.sin(phi), math.cos(phi)
                st, ct = math.sin(theta), math.cos(theta)
                f_n = (ct * cp) * ax + (sf * st * cp - cf * sp) * ay + (cf * st * cp + sf * sp) * az
                f_e = (ct * sp) * ax + (cf * cp + sf * st * sp) * ay + (cf * st * sp - sf * cp) * az
                f_d = -st * ax + sf * ct * ay + cf * ct * az
                self.bn += f_n - (an + self.bn)
                self.be += f_e - (ae + self.be)
                self.bd += f_d + g - (ad + self.bd)

        # ---- 5. yaw from the magnetometer, at its own rate
        mag = frame.mag
        if mag is not None:
            psi = self._mag_update(mag.field_frd_gauss, phi, theta, psi)
        self.phi, self.theta, self.psi = phi, theta, _wrap(psi)

        # ---- 6. barometer
        baro = frame.baro
        if baro is not None and baro.pressure_pa > 0.0 and math.isfinite(baro.pressure_pa):
            self._baro_update(baro.pressure_pa, t_us)

        # ---- 7. GPS (delayed)
        gps = frame.gps
        if gps is not None:
            self._gps_update(gps, t_us)

        # ---- ring buffer entry for this tick (state minus corrections so far)
        c = self._corr
        n = len(self._hist)
        self._hist[self._tick % n] = (self.pn - c[0], self.pe - c[1], self.pd - c[2],
                                      self.vn - c[3], self.ve - c[4], self.vd - c[5])
        self._tick += 1
        if self._hist_len < n:
            self._hist_len += 1

        if not math.isfinite(self.phi + self.theta + self.psi + self.pn + self.pe + self.pd
                             + self.vn + self.ve + self.vd + self.p + self.q + self.r):
            bad = self.bad_samples + 1     # should never happen; start over rather than fly NaN
            self.reset()
            self.bad_samples = bad
        est = self._make_estimate(t_us)
        self._last_estimate = est
        return est

    # ------------------------------------------------------------------ steps
    def _align(self, ax: float, ay: float, az: float, t_us: int) -> None:
        """Level from the first accelerometer sample (seed eq. 5.31 starts at 0, level and
        north; this starts at the measured tilt). The first magnetometer sample sets the
        heading (``_mag_update``)."""
        if ax * ax + ay * ay + az * az > 1e-6:
            self.phi = math.atan2(-ay, -az)
            self.theta = math.atan2(ax, math.sqrt(ay * ay + az * az))
        self._aligned_us = t_us

    def _predict_rates(self, u_volts, dt: float) -> None:
        uf = self._u_f
        if u_volts is not None:
            if not self._u_init:
                uf[:] = [float(v) for v in u_volts]
                self._u_init = True
            tau = self.config.motor_time_constant_s
            a = 1.0 if tau <= 0.0 else dt / (tau + dt)
            for i in range(4):
                v = u_volts[i]
                if v == v:                                   # skip NaN commands
                    uf[i] += a * (v - uf[i])
        # torque from the linear model about hover, inside the motors' working range
        du = []
        for i in range(4):
            v = uf[i]
            lo = self._v_dead[i]
            v = lo if v < lo else (V_MAX if v > V_MAX else v)
            du.append(v - self._u_eq[i] if u_volts is not None else 0.0)
        bp, bq, br = self._b_rate
        p, q, r = self.p, self.q, self.r
        kx, ky, kz = self._gyro_coupling
        self.p = p + dt * (bp[0] * du[0] + bp[1] * du[1] + bp[2] * du[2] + bp[3] * du[3] - kx * q * r)
        self.q = q + dt * (bq[0] * du[0] + bq[1] * du[1] + bq[2] * du[2] + bq[3] * du[3] - ky * r * p)
        self.r = r + dt * (br[0] * du[0] + br[1] * du[1] + br[2] * du[2] + br[3] * du[3] - kz * p * q)

    def _correct_gyro_bias(self, d_phi: float, d_theta: float, d_psi: float,
                           phi: float, theta: float) -> None:
        # the gains correct "Euler-rate bias"; body bias = T(phi, theta)^-1 times that, with
        # T^-1 = [[1, 0, -st], [0, cf, sf ct], [0, -sf, cf ct]]; angle' = ... - bias, so a
        # positive angle innovation lowers the bias (M[1] < 0 carries the sign)
        sf, cf = math.sin(phi), math.cos(phi)
        st, ct = math.sin(theta), math.cos(theta)
        self.bgx += d_phi - st * d_psi
        self.bgy += cf * d_theta + sf * ct * d_psi
        self.bgz += -sf * d_theta + cf * ct * d_psi

    def _mag_update(self, m, phi: float, theta: float, psi: float) -> float:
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
        psi_m = math.atan2(-hy, hx) + self.config.mag_declination_rad
        if not self._heading_aligned:
            self._heading_aligned = True
            return psi_m
        e = _wrap(psi_m - psi)
        m_a, m_b = self._m_head
        self._correct_gyro_bias(0.0, 0.0, m_b * e, phi, theta)
        return psi + m_a * e

    def _baro_update(self, p_pa: float, t_us: int) -> None:
        """Down channel from ISA pressure height relative to the start (z = 0)."""
        h = pressure_altitude_m(p_pa)
        if self._baro_ref_m is None or not self._baro_fresh(t_us):
            # first sample, or back after a gap: z continues from its current value
            self._baro_ref_m = h + self.pd
            self._baro_ref_n = 1
        elif self._baro_ref_n and not self._attitude_valid(t_us):
            # still settling at the start (z = 0): its height is the mean of the samples so
            # far, since one sample would put its own noise into every later z
            n = self._baro_ref_n + 1
            self._baro_ref_m += (h - self._baro_ref_m) / n
            self._baro_ref_n = n
        else:
            self._baro_ref_n = 0
        self._last_baro_us = t_us
        z = -(h - self._baro_ref_m)
        e = z - self.pd
        k0, k1, k2 = self._m_baro
        self.pd += k0 * e
        self.vd += k1 * e
        self.bd += k2 * e
        c = self._corr
        c[2] += k0 * e
        c[5] += k1 * e

    def _delayed(self) -> tuple[float, ...]:
        """(pos, vel) NED of gps_delay_s ago, with every correction since then applied."""
        n = len(self._hist)
        back = min(self._delay_ticks, self._hist_len)
        if back == 0:
            return (self.pn, self.pe, self.pd, self.vn, self.ve, self.vd)
        h = self._hist[(self._tick - back) % n]
        c = self._corr
        return tuple(h[i] + c[i] for i in range(6))

    def _gps_update(self, gps, t_us: int) -> None:
        cfg = self.config
        if gps.fix_type < cfg.gps_min_fix_type or not (gps.eph_m <= cfg.gps_max_eph_m):
            return
        vel = gps.vel_ned_m_s
        if not math.isfinite(gps.lat_deg + gps.lon_deg + gps.alt_amsl_m + vel[0] + vel[1] + vel[2]):
            return
        pn0, pe0, pd0, vn0, ve0, vd0 = self._delayed()
        c = self._corr
        if self.origin is None:
            # origin at the fix; height continuous with the barometric height so far
            self.origin = (gps.lat_deg, gps.lon_deg, gps.alt_amsl_m + pd0)
            self._reset_horizontal(0.0, 0.0, vel, pn0, pe0, vn0, ve0)
            self._last_gps_us = t_us
            return
        n, e, d = geodetic_to_ned(gps.lat_deg, gps.lon_deg, gps.alt_amsl_m, self.origin)
        en, ee = n - pn0, e - pe0
        evn, eve = vel[0] - vn0, vel[1] - ve0
        sig = max(cfg.gps_pos_noise_m, gps.eph_m)
        gate_pos2 = self._gate2 * (self._p_prior_pos + sig * sig)
        # innovation test ratios as PX4 reports them (innovation^2 / gate^2 / variance; > 1 rejected)
        self.gps_pos_test_ratio = max(en * en, ee * ee) / gate_pos2
        self.gps_vel_test_ratio = max(evn * evn, eve * eve) / self._gate_vel2
        if (en * en > gate_pos2 or ee * ee > gate_pos2
                or evn * evn > self._gate_vel2 or eve * eve > self._gate_vel2):
            self.gps_rejected += 1
            self._consecutive_rejects += 1
            if (self._consecutive_rejects >= cfg.gps_reset_after_rejects
                    or not self._h_aided(t_us)):
                self._reset_horizontal(n, e, vel, pn0, pe0, vn0, ve0)
                self.gps_resets += 1
                self._consecutive_rejects = 0
                self._last_gps_us = t_us
            return
        self._consecutive_rejects = 0
        self._last_gps_us = t_us
        # start-up gains since the last reset (time-varying Kalman), then the dlqe gain
        sched = self._m_h_startup
        k = self._h_fixes
        (k00, k01), (k10, k11), (k20, k21) = sched[k if k < len(sched) else -1]
        self._h_fixes = k + 1
        dpn, dvn, dbn = k00 * en + k01 * evn, k10 * en + k11 * evn, k20 * en + k21 * evn
        dpe, dve, dbe = k00 * ee + k01 * eve, k10 * ee + k11 * eve, k20 * ee + k21 * eve
        self.pn += dpn; self.vn += dvn; self.bn += dbn
        self.pe += dpe; self.ve += dve; self.be += dbe
        c[0] += dpn; c[1] += dpe; c[3] += dvn; c[4] += dve
        # height: with the barometer, z stays barometric (relative to the start) and GPS
        # height refines the origin's altitude (the datum of z = 0); without it, GPS height
        # and vertical speed correct the down channel directly
        ed = d - pd0
        if self._baro_fresh(t_us):
            sched = self._m_off_startup
            n_alt = self._alt_fixes
            k = sched[n_alt if n_alt < len(sched) else -1] * ed
            self._alt_fixes = n_alt + 1
            lat0, lon0, alt0 = self.origin
            self.origin = (lat0, lon0, alt0 - k)
            self.origin_alt_correction_m -= k
        else:
            evd = vel[2] - vd0
            (k00, k01), (k10, k11), (k20, k21) = self._m_vgps
            dp, dv = k00 * ed + k01 * evd, k10 * ed + k11 * evd
            self.pd += dp; self.vd += dv; self.bd += k20 * ed + k21 * evd
            c[2] += dp; c[5] += dv

    def _reset_horizontal(self, n: float, e: float, vel, pn0: float, pe0: float,
                          vn0: float, ve0: float) -> None:
        """Put the delayed estimate on the fix; keep the motion since then."""
        c = self._corr
        dpn, dpe = n - pn0, e - pe0
        dvn, dve = vel[0] - vn0, vel[1] - ve0
        self.pn += dpn; self.pe += dpe; self.vn += dvn; self.ve += dve
        c[0] += dpn; c[1] += dpe; c[3] += dvn; c[4] += dve
        self.bn = self.be = 0.0
        self._h_fixes = 0                       # start-up gains again

    # ------------------------------------------------------------------ output
    def _h_aided(self, t_us: int) -> bool:
        return self._last_gps_us is not None and t_us - self._last_gps_us <= self._gps_timeout_us

    def _baro_fresh(self, t_us: int) -> bool:
        return self._last_baro_us is not None and t_us - self._last_baro_us <= self._baro_timeout_us

    def _v_aided(self, t_us: int) -> bool:
        return self._baro_fresh(t_us) or self._h_aided(t_us)

    def _attitude_valid(self, t_us: int) -> bool:
        return (self._aligned_us is not None and self._heading_aligned
                and t_us - self._aligned_us >= self._settle_us)

    def _make_estimate(self, t_us: int) -> StateEstimate:
        phi, theta, psi = self.phi, self.theta, self.psi
        sf, cf = math.sin(phi), math.cos(phi)
        st, ct = math.sin(theta), math.cos(theta)
        sp, cp = math.sin(psi), math.cos(psi)
        vn, ve, vd = self.vn, self.ve, self.vd
        # body velocity = R' v_ned
        u = ct * cp * vn + ct * sp * ve - st * vd
        v = (sf * st * cp - cf * sp) * vn + (cf * cp + sf * st * sp) * ve + sf * ct * vd
        w = (cf * st * cp + sf * sp) * vn + (cf * st * sp - sf * cp) * ve + cf * ct * vd
        valid = self._attitude_valid(t_us) and (self.origin is None or self._h_aided(t_us))
        return StateEstimate(t_us, (self.pn, self.pe, self.pd), (vn, ve, vd), (phi, theta, psi),
                             (self.p, self.q, self.r), (u, v, w), self.a_kin, self.origin, valid)
