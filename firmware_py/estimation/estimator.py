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

from ..messages import SensorFrame, StateEstimate
from ..model import VehicleModel
from .attitude import AttitudeState, RatePredictor, mag_heading, wrap
from .baro import BaroChannel
from .design import EstimatorConfig, EstimatorDesign, design_estimator
from .gains import TickGains
from .gps import GpsChannel
from .nav import DelayLine, NavState
from .origin import NedOrigin
from .status import EstimatorStatus

_MAX_TILT_COS = math.cos(math.radians(85.0))   # keep tan/sec of the kinematics finite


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

    The state lives in small parts, each with its own updates: ``att`` (attitude.py),
    ``nav`` and the GPS delay ``line`` (nav.py), ``baro`` (baro.py), ``gps`` (gps.py) and
    ``origin`` (origin.py); ``gains`` (gains.py) holds every constant of the tick.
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
        self.gains = TickGains.from_design(self.design, model, cfg, loop_rate_hz)
        self.reset()

    # ------------------------------------------------------------------ public
    def reset(self) -> None:
        """Forget everything (origin, alignment, biases): as at power-up."""
        g = self.gains
        self._last_time_us: int | None = None
        self._last_estimate: StateEstimate | None = None
        self.bad_samples = 0                # IMU samples with non-finite values (skipped)
        self.att = AttitudeState()
        self.rates = RatePredictor(g, self.config.motor_time_constant_s)
        self.nav = NavState()
        self.line = DelayLine(g.delay_ticks)
        self.baro = BaroChannel(g)
        self.gps = GpsChannel(g, self.config)
        self.origin = NedOrigin()

    @property
    def gps_pos_test_ratio(self) -> float:
        """Horizontal position innovation test ratio of the last GPS fix (ESTIMATOR_STATUS)."""
        return self.gps.pos_test_ratio

    @property
    def gps_vel_test_ratio(self) -> float:
        """Horizontal velocity innovation test ratio of the last GPS fix (ESTIMATOR_STATUS)."""
        return self.gps.vel_test_ratio

    def design_report(self) -> dict:
        """Every channel's design (period, M, L, covariances, poles) as plain lists."""
        return {c.name: c.summary() for c in self.design.channels()}

    @property
    def status(self) -> EstimatorStatus:
        t = self._last_time_us or 0
        att, nav = self.att, self.nav
        return EstimatorStatus(
            attitude_valid=self._attitude_valid(t), heading_aligned=att.heading_aligned,
            horizontal_aided=self.gps.aided(t), vertical_aided=self._v_aided(t),
            origin_set=self.origin.lla is not None, gps_rejected=self.gps.rejected,
            gps_resets=self.gps.resets, bad_samples=self.bad_samples,
            gyro_bias_rad_s=(att.bgx, att.bgy, att.bgz),
            accel_bias_ned_m_s2=(nav.bn, nav.be, nav.bd),
            origin_alt_correction_m=self.origin.alt_correction_m)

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
        att, nav, gains, cfg = self.att, self.nav, self.gains, self.config
        if att.aligned_us is None:
            att.align(ax, ay, az, t_us)

        # ---- 1. rates: seed model prediction, gyro correction
        self.rates.predict(att, u_volts, dt)
        mp, mq, mr = gains.m_rate
        p = att.p + mp * (gx - att.bgx - att.p)
        q = att.q + mq * (gy - att.bgy - att.q)
        r = att.r + mr * (gz - att.bgz - att.r)
        att.p, att.q, att.r = p, q, r

        # ---- 2. Euler kinematics (eq. 3.36)
        phi, theta = att.phi, att.theta
        sf, cf = math.sin(phi), math.cos(phi)
        ct = math.cos(theta)
        if ct < _MAX_TILT_COS:
            ct = _MAX_TILT_COS
        st = math.sin(theta)
        qs_rc = q * sf + r * cf
        phi += dt * (p + st / ct * qs_rc)
        theta += dt * (q * cf - r * sf)
        psi = att.psi + dt * qs_rc / ct

        # ---- 3. navigation prediction: a = R f + g - bias (ZOH c2d of the axis model)
        sf, cf = math.sin(phi), math.cos(phi)
        st, ct = math.sin(theta), math.cos(theta)
        sp, cp = math.sin(psi), math.cos(psi)
        r11, r12, r13 = ct * cp, sf * st * cp - cf * sp, cf * st * cp + sf * sp
        r21, r22, r23 = ct * sp, cf * cp + sf * st * sp, cf * st * sp - sf * cp
        r31, r32, r33 = -st, sf * ct, cf * ct
        g = self.model.g
        an = r11 * ax + r12 * ay + r13 * az - nav.bn
        ae = r21 * ax + r22 * ay + r23 * az - nav.be
        ad = r31 * ax + r32 * ay + r33 * az + g - nav.bd
        h2 = 0.5 * dt * dt
        nav.pn += dt * nav.vn + h2 * an
        nav.pe += dt * nav.ve + h2 * ae
        nav.pd += dt * nav.vd + h2 * ad
        nav.vn += dt * an
        nav.ve += dt * ae
        nav.vd += dt * ad
        h_aided = self.gps.aided(t_us)
        if not h_aided and cfg.unaided_velocity_tau_s > 0.0:
            k = dt / cfg.unaided_velocity_tau_s
            nav.vn -= k * nav.vn
            nav.ve -= k * nav.ve
        nav.a_kin = (an, ae, ad)

        # ---- 4. roll and pitch from the accelerometer's gravity direction
        kn, ke = (an, ae) if h_aided else (0.0, 0.0)
        kd = ad if self._v_aided(t_us) else 0.0
        # g_b = f - R' a_kin (body frame)
        gbx = ax - (r11 * kn + r21 * ke + r31 * kd)
        gby = ay - (r12 * kn + r22 * ke + r32 * kd)
        gbz = az - (r13 * kn + r23 * ke + r33 * kd)
        gnorm2 = gbx * gbx + gby * gby + gbz * gbz
        m_a, m_b = gains.m_tilt if h_aided else gains.m_level
        if 0.25 * g * g < gnorm2 < 2.25 * g * g:
            e_phi = wrap(math.atan2(-gby, -gbz) - phi)
            e_theta = math.atan2(gbx, math.sqrt(gby * gby + gbz * gbz)) - theta
            phi += m_a * e_phi
            theta += m_a * e_theta
            # bias gains act on Euler-axis rates; map to body: w = T^-1 eul_dot
            att.correct_gyro_bias(m_b * e_phi, m_b * e_theta, 0.0, phi, theta)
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
                nav.bn += f_n - (an + nav.bn)
                nav.be += f_e - (ae + nav.be)
                nav.bd += f_d + g - (ad + nav.bd)

        # ---- 5. yaw from the magnetometer, at its own rate
        mag = frame.mag
        if mag is not None:
            psi = mag_heading(att, gains, cfg.mag_declination_rad, mag.field_frd_gauss, phi, theta, psi)
        att.phi, att.theta, att.psi = phi, theta, wrap(psi)

        # ---- 6. barometer
        baro = frame.baro
        if baro is not None and baro.pressure_pa > 0.0 and math.isfinite(baro.pressure_pa):
            self.baro.update(baro.pressure_pa, t_us, self._attitude_valid(t_us), nav, self.line.corr)

        # ---- 7. GPS (delayed)
        gps = frame.gps
        if gps is not None:
            self.gps.update(gps, t_us, nav, self.line, self.origin, self.baro)

        # ---- delay line entry for this tick (state minus corrections so far)
        self.line.push(nav)

        if not math.isfinite(att.phi + att.theta + att.psi + nav.pn + nav.pe + nav.pd
                             + nav.vn + nav.ve + nav.vd + att.p + att.q + att.r):
            bad = self.bad_samples + 1     # should never happen; start over rather than fly NaN
            self.reset()
            self.bad_samples = bad
        est = self._make_estimate(t_us)
        self._last_estimate = est
        return est

    # ------------------------------------------------------------------ output
    def _v_aided(self, t_us: int) -> bool:
        return self.baro.fresh(t_us) or self.gps.aided(t_us)

    def _attitude_valid(self, t_us: int) -> bool:
        return self.att.valid(t_us, self.gains.settle_us)

    def _make_estimate(self, t_us: int) -> StateEstimate:
        att, nav = self.att, self.nav
        phi, theta, psi = att.phi, att.theta, att.psi
        sf, cf = math.sin(phi), math.cos(phi)
        st, ct = math.sin(theta), math.cos(theta)
        sp, cp = math.sin(psi), math.cos(psi)
        vn, ve, vd = nav.vn, nav.ve, nav.vd
        # body velocity = R' v_ned
        u = ct * cp * vn + ct * sp * ve - st * vd
        v = (sf * st * cp - cf * sp) * vn + (cf * cp + sf * st * sp) * ve + sf * ct * vd
        w = (cf * st * cp + sf * sp) * vn + (cf * st * sp - sf * cp) * ve + cf * ct * vd
        origin = self.origin.lla
        valid = self._attitude_valid(t_us) and (origin is None or self.gps.aided(t_us))
        return StateEstimate(t_us, (nav.pn, nav.pe, nav.pd), (vn, ve, vd), (phi, theta, psi),
                             (att.p, att.q, att.r), (u, v, w), nav.a_kin, origin, valid)
