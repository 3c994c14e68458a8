"""Seed 000's linear cascades (Cardoso 2020, sec. 5.1.4-5.1.6): PD, lead, PID, PID-opt, in NED.

Outer loop, per NED axis: a virtual acceleration v = C_pos(s)[e], e = r - y on the estimated
position (horizontal error norm limited to ``max_pos_err_m``, vertical to ``max_alt_err_m``: a far
set point gives a cruise on the rate terms, see ``siso``). Desired roll, pitch and collective from
v by the thrust-direction step shared with the ISMC (``tilt.desired_tilt``): eq. 5.12 inverted
exactly, the seed's theta = -a_x / g, phi = a_y / g to first order, in the heading frame of the
estimated yaw.

Inner loop, per Euler angle: tau = I C_att(s)[e_angle] minus the gyroscopic coupling
((Iyy - Izz) Q R, ... as in the ISMC, eq. 5.90-5.92): the compensators are designed for the
double integrator of eq. 5.11, which the rigid body is only at zero rate; cancelling the known
term keeps it one at any rate (its cost: three products). The seed's (I / l) K is ours with l
absorbed (our torques are N m; ``PlusAllocator`` takes thrust and torques). The yaw error is
wrapped and limited to ``max_yaw_err_rad``. The inner loop's reference rate is taken as zero (the
outer loop's output is not differentiated; the ISMC's "zero" mode); the sampled cascade that
results is what ``design.seed000.cascade_problem`` checks.

Attitude hold (``Reference.attitude_rad``: ALTCTL, attitude offboard): the inner loop tracks the
asked roll, pitch, yaw (``tilt.held_tilt``, at most 30 deg), the vertical compensator still holds
the reference altitude (u1 = m u_z / (cos phi cos theta)), the horizontal compensators are reset
and not flown, the tracking feed-forward is off. ``Reference.thrust_n`` (attitude offboard's thrust
field): that collective as it is, the vertical compensator reset and not flown;
``Reference.rates_frd_rad_s``: the attitude compensators act on the body-rate error alone (angle
error 0, no integration), as PX4's rate controller.

``tracking`` (sec. 5.1.4, "the second variant": the reference through the inverse of the
linearised plant added to the compensator output): v += r'' + (c / m) r' (the airframe's linear
drag at the reference velocity: the seed's model has none), and tau += I angle_ff'', angle_ff the
attitude the reference acceleration alone asks for (from the reference only, so noise-free; its
rate and acceleration by two filtered differences, tau ``ff_tau_s``; its rate also feeds the
inner loop's e').

``observer_rad_s`` (sec. 5.1.4, [27]): a constant-disturbance observer per NED axis
(``disturbance_observer``, triple pole at -observer_rad_s) on y'' = a + d, a the acceleration the
last commanded thrust gives at the present estimated attitude with gravity and drag; the law
subtracts d^ from v.

Defensive behaviour as the ISMC's: 0 V and every state reset while disarmed; dt from
``StateEstimate.time_us`` clamped to [0, ``dt_max_s``]; non-finite inputs give the hover volts
flagged ``nonfinite`` (state untouched), non-finite outputs the same and a reset.
"""
from __future__ import annotations

import math

from quadsitl_common.esc import V_MIN
from quadsitl_common.rotations import wrap_pi

from ..messages import Reference, StateEstimate
from ..model import VehicleModel
from .allocation import PlusAllocator
from .common import (CascadeLaw, ControlOutput, ErrorLimits, all_finite, check_cascade_args,
                     inputs_finite)
from .design.seed000 import CascadeDesign
from .disturbance_observer import DisturbanceObserver
from .siso import SampleClock, SisoSection
from .tilt import (HOLD_TILT_RAD, TiltLimits, collective_n, desired_tilt, euler_rates, held_tilt,
                   thrust_accel_ned)

DEG = math.pi / 180.0


class FeedForwardAttitude:
    """Rate and acceleration of the feed-forward roll and pitch by two cascaded filtered
    differences D(s) = s / (tau s + 1)."""

    def __init__(self, tau_s: float) -> None:
        self.tau_s = tau_s
        self.reset()

    def reset(self) -> None:
        self.prev: tuple[float, float, float, float] | None = None     # angles, rates
        self.rate = [0.0, 0.0]
        self.acc = [0.0, 0.0]

    def update(self, phi: float, theta: float, dt: float) -> None:
        prev = self.prev
        rate, acc = self.rate, self.acc
        if prev is not None and dt > 0.0:
            tau = self.tau_s
            k = 1.0 / (tau + dt)
            rate[0] = (tau * rate[0] + (phi - prev[0])) * k
            rate[1] = (tau * rate[1] + (theta - prev[1])) * k
            acc[0] = (tau * acc[0] + (rate[0] - prev[2])) * k
            acc[1] = (tau * acc[1] + (rate[1] - prev[3])) * k
        self.prev = (phi, theta, rate[0], rate[1])


class LinearCascade(CascadeLaw):
    """Linear cascade of seed 000: StateEstimate + Reference -> four ESC volts (the Ismc interface).

    ``design`` holds the attitude and position compensators (``design.seed000.design_cascade``)
    for the normalised plant 1/s^2. Integrator contributions are bounded in output units
    (``pos_int_limit_m_s2``, ``att_int_limit_rad_s2``) and integrate only while their error is
    inside its limit. The error limits are wider than the ISMC's (5 m, 2 m): the linear laws
    carry a constant disturbance on the proportional term (PD: d / (K z) = 1.1 m for the seed's
    0.5 m/s^2, lead 2.4 m, the seed's figures), which a 1 m clamp would turn into a drift; the
    cruise at the limit (PD: z e_max = 2.9 m/s) stays under the 4 m/s of eq. 5.25.
    """

    def __init__(self, model: VehicleModel, design: CascadeDesign, *,
                 tracking: bool = False, observer_rad_s: float | None = None,
                 drag_n_s_m: float = 0.0,
                 max_tilt_rad: float = 25.0 * DEG,
                 max_pos_err_m: float = 5.0, max_alt_err_m: float = 2.0,
                 max_yaw_err_rad: float = 5.0 * DEG,
                 pos_int_limit_m_s2: float = 2.0, att_int_limit_rad_s2: float = 5.0,
                 ff_tau_s: float = 0.05, observer_limit_m_s2: float = 3.0,
                 dt_nominal_s: float = 0.0025, dt_max_s: float = 0.02,
                 armed: bool = False):
        positive = dict(max_tilt_rad=max_tilt_rad, max_pos_err_m=max_pos_err_m,
                        max_alt_err_m=max_alt_err_m, max_yaw_err_rad=max_yaw_err_rad,
                        pos_int_limit_m_s2=pos_int_limit_m_s2,
                        att_int_limit_rad_s2=att_int_limit_rad_s2, ff_tau_s=ff_tau_s,
                        dt_nominal_s=dt_nominal_s, dt_max_s=dt_max_s)
        check_cascade_args(positive, dict(drag_n_s_m=drag_n_s_m),
                           max_yaw_err_rad=max_yaw_err_rad, max_tilt_rad=max_tilt_rad)
        self.model = model
        self.design = design
        self.alloc = PlusAllocator(model)
        pos_form, att_form = design.position.rate_form(), design.attitude.rate_form()
        self.pos = [SisoSection(pos_form, pos_int_limit_m_s2) for _ in range(3)]     # N, E, D
        self.att = [SisoSection(att_form, att_int_limit_rad_s2) for _ in range(3)]   # phi, theta, psi
        self.tracking = bool(tracking)
        self.drag_per_kg = drag_n_s_m / model.mass_kg          # 1/s
        self.observer = (None if observer_rad_s is None
                         else DisturbanceObserver(observer_rad_s, observer_limit_m_s2))
        self.ff = FeedForwardAttitude(ff_tau_s)
        self.tilt = TiltLimits.from_tilt(max_tilt_rad, model.g)
        self.hold_tilt = TiltLimits.from_tilt(max(max_tilt_rad, HOLD_TILT_RAD), model.g)
        self.limits = ErrorLimits(max_pos_err_m, max_alt_err_m, max_yaw_err_rad)
        self.clock = SampleClock(dt_nominal_s, dt_max_s)
        self.fault_count = 0
        self._armed = False
        self.reset()
        self.armed = armed

    # ------------------------------------------------------------------ state
    def reset(self) -> None:
        """Zero every compensator, the observer and the feed-forward filters."""
        for sec in self.pos + self.att:
            sec.reset()
        if self.observer is not None:
            self.observer.reset()
        self.ff.reset()
        self.clock.reset()
        self.desired_euler = (0.0, 0.0, 0.0)
        self.thrust_n = 0.0
        self.torque_nm = (0.0, 0.0, 0.0)

    @property
    def disturbance_m_s2(self) -> tuple[float, float, float]:
        """The observer's d^ (NED), zeros without one."""
        return (0.0, 0.0, 0.0) if self.observer is None else self.observer.estimate

    # ------------------------------------------------------------------ law
    def update(self, est: StateEstimate, ref: Reference) -> ControlOutput:
        if not self._armed:
            self.reset()
            return ControlOutput((V_MIN,) * 4, False, False)
        pos, vel = est.pos_ned_m, est.vel_ned_m_s
        phi, theta, psi = est.euler_rad
        p, q, r = est.rates_frd_rad_s
        if not inputs_finite(est, ref):
            self.fault_count += 1
            return ControlOutput(self.alloc.hover_volts, False, True)

        dt = self.clock.dt_s(est.time_us)
        g, m = self.model.g, self.model.mass_kg
        limits, drag = self.limits, self.drag_per_kg
        rp, rv, ra = ref.pos_ned_m, ref.vel_ned_m_s, ref.accel_ned_m_s2

        # ---- outer loop: v = C_pos[e] per NED axis
        e = [rp[0] - pos[0], rp[1] - pos[1], rp[2] - pos[2]]
        eh = math.hypot(e[0], e[1])
        h_free = eh <= limits.max_pos_err_m
        if not h_free:
            k = limits.max_pos_err_m / eh
            e[0] *= k
            e[1] *= k
        v_free = -limits.max_alt_err_m <= e[2] <= limits.max_alt_err_m
        if not v_free:
            e[2] = limits.max_alt_err_m if e[2] > 0.0 else -limits.max_alt_err_m
        sec = self.pos
        held = ref.attitude_rad
        if held is None:
            acc = [sec[0].update(e[0], rv[0] - vel[0], dt, h_free),
                   sec[1].update(e[1], rv[1] - vel[1], dt, h_free),
                   sec[2].update(e[2], rv[2] - vel[2], dt, v_free)]
        else:                               # attitude hold: the horizontal loops are not flown
            sec[0].reset()
            sec[1].reset()
            acc = [0.0, 0.0, sec[2].update(e[2], rv[2] - vel[2], dt, v_free)]
        if self.tracking:                   # the inverse of the plant: r'' + drag at r'
            for j in range(3):
                acc[j] += ra[j] + drag * rv[j]
        obs = self.observer
        if obs is not None:
            applied = thrust_accel_ned(self.thrust_n, m, g, phi, theta, psi)
            d = obs.update(pos, vel, (applied[0] - drag * vel[0], applied[1] - drag * vel[1],
                                      applied[2] - drag * vel[2]), dt)
            acc[0] -= d[0]
            acc[1] -= d[1]
            acc[2] -= d[2]
        tilt = self.tilt
        if held is None:
            phi_d, theta_d, uz = desired_tilt(acc[0], acc[1], acc[2], psi, g, tilt)
            psi_d = ref.yaw_rad
        else:
            phi_d, theta_d, psi_d, uz = held_tilt(held, acc[2], g, tilt)
            tilt = self.hold_tilt
        self.desired_euler = (phi_d, theta_d, psi_d)

        # ---- inner loop: tau = I C_att[e_angle] - gyroscopic terms (eq. 5.90-5.92 style)
        eul_rate = euler_rates(phi, theta, p, q, r)
        epsi = wrap_pi(psi_d - psi)
        yaw_free = -limits.max_yaw_err_rad <= epsi <= limits.max_yaw_err_rad
        if not yaw_free:
            epsi = limits.max_yaw_err_rad if epsi > 0.0 else -limits.max_yaw_err_rad
        if self.tracking and held is None:
            ff = self.ff
            phi_ff, theta_ff, _ = desired_tilt(ra[0] + drag * rv[0], ra[1] + drag * rv[1],
                                               ra[2] + drag * rv[2], psi_d, g, self.tilt)
            ff.update(phi_ff, theta_ff, dt)
            rate_ff, acc_ff = ff.rate, ff.acc
        else:
            if held is not None:
                self.ff.reset()          # a return to position tracking starts it afresh
            rate_ff = acc_ff = (0.0, 0.0)
        sec = self.att
        rates = ref.rates_frd_rad_s
        if rates is None:
            va0 = sec[0].update(phi_d - phi, rate_ff[0] - eul_rate[0], dt) + acc_ff[0]
            va1 = sec[1].update(theta_d - theta, rate_ff[1] - eul_rate[1], dt) + acc_ff[1]
            va2 = sec[2].update(epsi, ref.yaw_rate_rad_s - eul_rate[2], dt, yaw_free)
        else:                               # body rates: the rate error only
            va0 = sec[0].update(0.0, rates[0] - p, dt, False)
            va1 = sec[1].update(0.0, rates[1] - q, dt, False)
            va2 = sec[2].update(0.0, rates[2] - r, dt, False)
        ixx, iyy, izz = self.model.inertia_kg_m2
        tx = ixx * va0 - (iyy - izz) * q * r
        ty = iyy * va1 - (izz - ixx) * r * p
        tz = izz * va2 - (ixx - iyy) * p * q
        thrust = ref.thrust_n
        if thrust is None:
            thrust = collective_n(m, uz, math.cos(phi), math.cos(theta), tilt)
        else:                               # open loop: the altitude compensator would wind up
            self.pos[2].reset()
        self.thrust_n = thrust
        self.torque_nm = (tx, ty, tz)

        out = self.alloc.volts(thrust, tx, ty, tz)
        if out.nonfinite or not all_finite(out.volts_v):
            self.fault_count += 1
            self.reset()
            return ControlOutput(self.alloc.hover_volts, False, True)
        return out
