"""Integral sliding-mode cascade of seed 000 (Cardoso 2020, sec. 5.2.2, eq. 5.82-5.95), in NED,
and with ``integral=False`` the plain SMC of sec. 5.2.1 (eq. 5.63-5.75):
    s = e' + lambda e,   v = x_r'' - lambda e' - k sw(s / Phi),
no integrators, so a constant disturbance d leaves the offset at which k sw(lambda e / Phi) = d.
``drag_n_s_m`` (the airframe's linear drag, N s/m) adds the drag at the reference velocity,
(c / m) x_r', to the virtual acceleration (0 = off, the seed's model has no drag).

Surfaces (eq. 5.82-5.83, n = 3):  s = e' + 2 lambda e + lambda^2 int(e) dt,  e = x - x_r.
Law (eq. 5.88-5.89, with -k sw(s) as in 5.89-5.95):
    v = x_r'' - 2 lambda e' - lambda^2 e - k sw(s / Phi),   sw = sgn | sat | tanh (eq. 5.79-5.81)
which gives s' = -k sw(s/Phi) + (model error), so s -> 0 and then e obeys
(d/dt + lambda)^2 int(e) = 0: an integral action with a double pole at -lambda.

Outer loop (position), one surface per NED axis, lambda_pos (seed: 0.5) for N and E and
lambda_alt for D (a separate altitude lambda). Frame conversion from the seed: seed
000 has z *up* (L445-449); here D is down. With e_D = D - D_r = -e_z and sw odd,
s_D = -s_z, and the seed's u1 = m/(c phi c theta) (-k sw(s_z) + z_r'' - 2 lambda e_z' -
lambda^2 e_z + g) (eq. 5.95) becomes
    u1 = m (g - v_D) / (cos phi cos theta),  v_D = D_r'' - 2 lambda e_D' - lambda^2 e_D - k sw(s_D/Phi).
v_N, v_E are the virtual accelerations u_x, u_y of eq. 5.93-5.94.

Desired attitude (eq. 5.76-5.78; the step itself is ``tilt.desired_tilt``). Seed 000 assumes psi ~ 0 (its translational model 3.14
has no yaw); here (v_N, v_E) are rotated by the estimated yaw into the heading frame,
a_f = c psi v_N + s psi v_E (forward), a_r = -s psi v_N + c psi v_E (right), so the
law works at any heading. With u_z = g - v_D (the vertical specific thrust, the
seed's undefined u_z) the Z-Y-X thrust direction gives exactly
    theta_d = atan(-a_f / u_z),   phi_d = atan(a_r cos(theta_d) / u_z),
which is eq. 5.78 re-derived for the Z-Y-X model (the seed's version inverts its
simplified 3.14; the two agree to first order). The horizontal demand is scaled down
so the tilt stays within ``max_tilt_rad``; u_z is kept in [0.25 g, 2 g].

Inner loop (attitude), lambda_att (seed: 5) for roll and pitch, lambda_yaw for yaw:
    tau_x = Ixx v_phi   - (Iyy - Izz) Q R       (eq. 5.90; seed: u2 = tau_x / l)
    tau_y = Iyy v_theta - (Izz - Ixx) R P       (eq. 5.91; seed: u3 = tau_y / l)
    tau_z = Izz v_psi   - (Ixx - Iyy) P Q       (eq. 5.92; seed: u4)
with v the law above on the Euler-angle errors (yaw error wrapped to [-pi, pi] and
limited to ``max_yaw_err_rad``, integrated only inside that limit, so a heading step
turns at about 2 lambda_yaw max_yaw_err),
Euler rates from the body rates by eq. 3.27, and the small-angle step of seed 000
eq. 3.27-3.28 (Euler accelerations taken as body angular accelerations). The seed
puts -k sw(s) outside the I/l factor; here k is inside, in rad/s^2 (k_seed = k I / l).
The firmware model has no rotor inertia, so the seed's I_r Omega gyroscopic terms are
left to the switching term as a model error.

Desired-angle derivatives (the inner loop needs phi_d', theta_d', seed L1675):
``desired_rates="filtered"`` takes phi_d' and theta_d' from a first-order filtered
("dirty") derivative, D(s) = s / (tau s + 1), of the outer loop's phi_d, theta_d;
phi_d'' = theta_d'' = 0. ``"zero"`` takes them all as zero (the inner loop then damps
the absolute rate). psi_d' is the reference yaw rate, psi_d'' = 0.

Attitude hold (``Reference.attitude_rad``: ALTCTL, attitude offboard): (phi_d, theta_d, psi_d)
are the asked ones (``tilt.held_tilt``, roll and pitch at most 30 deg) instead of the outer loop's;
the D surface still holds the reference altitude (u1 = m u_z / (cos phi cos theta)); the N and E
surfaces are not flown and their integrals are held at zero. With ``Reference.thrust_n`` (attitude
offboard's thrust field) that collective is used as it is (PX4 flies it open loop) and the D surface
is not flown either; with ``Reference.rates_frd_rad_s`` the inner surfaces act on the body-rate
error alone (s = P - P_d ..., the attitude error and its integral zero), as PX4's rate controller.

Integrators and limits: the position error is limited (horizontal norm to
``max_pos_err_m``, vertical to ``max_alt_err_m``), as in ``StateFeedback``, so a far
waypoint gives a cruise on the surface at |e'| = 2 lambda e_max instead of an
unbounded demand; an axis integrates only while its error is inside that limit
(conditional integration), and every integral is clamped (``pos_int_limit_m_s``,
``att_int_limit_rad_s``). All integrators and filters are reset while ``armed`` is
False (and by ``reset()``); the output is then 0 V. dt comes from
``StateEstimate.time_us`` and is clamped to [0, ``dt_max_s``] (the first tick after a
reset uses ``dt_nominal_s``). Non-finite inputs or outputs give the hover volts with
``nonfinite`` set and ``fault_count`` incremented; non-finite results also reset the
integrators.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from quadsitl_common.esc import V_MIN
from quadsitl_common.rotations import wrap_pi

from ..messages import Reference, StateEstimate
from ..model import VehicleModel
from .allocation import PlusAllocator
from .common import (CascadeLaw, ControlOutput, ErrorLimits, all_finite, check_cascade_args,
                     get_switching, inputs_finite)
from .siso import SampleClock
from .tilt import HOLD_TILT_RAD, TiltLimits, collective_n, desired_tilt, euler_rates, held_tilt

__all__ = ["DesiredRateFilter", "Ismc", "SampleClock", "SlidingSurfaces", "TiltLimits"]

DEG = math.pi / 180.0


@dataclass(frozen=True)
class SlidingSurfaces:
    """One loop's three surfaces (eq. 5.82-5.89): lambda [1/s], k, 1/Phi per axis, and the
    bound on each integral of the error. a1, a0: the surface s = e' + a1 e + a0 int(e) and the
    law's v = x_r'' - a1 e' - a0 e - k sw(s/Phi): (2 lambda, lambda^2) for the ISMC, (lambda, 0)
    for the SMC (eq. 5.63, 5.68)."""
    lam: tuple[float, float, float]
    k: tuple[float, float, float]
    inv_phi: tuple[float, float, float]
    int_limit: float
    a1: tuple[float, float, float]
    a0: tuple[float, float, float]

    @classmethod
    def make(cls, lam, k, inv_phi, int_limit: float, integral: bool) -> "SlidingSurfaces":
        if integral:
            return cls(lam, k, inv_phi, int_limit, tuple(2.0 * v for v in lam),
                       tuple(v * v for v in lam))
        return cls(lam, k, inv_phi, int_limit, lam, (0.0, 0.0, 0.0))


class DesiredRateFilter:
    """phi_d', theta_d': a first-order filtered derivative D(s) = s / (tau s + 1) of the outer
    loop's phi_d, theta_d ("filtered"), or zero ("zero")."""

    def __init__(self, mode: str, tau_s: float) -> None:
        self.mode = mode
        self.tau_s = tau_s
        self.reset()

    def reset(self) -> None:
        self.prev: tuple[float, float] | None = None
        self.rate = [0.0, 0.0]

    def update(self, phi_d: float, theta_d: float, dt: float) -> tuple[float, float]:
        if self.mode != "filtered":
            return 0.0, 0.0
        prev = self.prev
        if prev is not None and dt > 0.0:
            tau = self.tau_s
            a = 1.0 / (tau + dt)
            rd = self.rate
            rd[0] = (tau * rd[0] + (phi_d - prev[0])) * a
            rd[1] = (tau * rd[1] + (theta_d - prev[1])) * a
        self.prev = (phi_d, theta_d)
        return self.rate[0], self.rate[1]


class Ismc(CascadeLaw):
    """ISMC cascade: StateEstimate + Reference -> four ESC volts.

    Gains: ``lambda_*`` [1/s]; ``k_pos``/``k_alt`` [m/s^2] with ``phi_pos``/``phi_alt`` [m/s];
    ``k_att``/``k_yaw`` [rad/s^2] with ``phi_att``/``phi_yaw`` [rad/s]. ``switching`` is
    "sgn", "sat" or "tanh" (seed 000 recommends tanh).

    Defaults: lambda 5 (attitude, yaw) and 0.5 (N, E) are the seed's (L1591); altitude
    uses 1.0 so a take-off settles in about 6 s rather than 12. The seed gives no k: k_pos
    = 1 m/s^2 and k_alt = 2 m/s^2 exceed the 0.5 m/s^2 disturbance of sec. 5.2.2 plus
    drag (k must exceed the disturbance or the integral action is lost: at rest
    k sw(lambda^2 int(e) / Phi) must carry it); k_att = 5 rad/s^2, k_yaw = 2 rad/s^2.
    Phi = 0.1 (the seed's only value, fig. 5.44) on attitude and yaw; 0.2 m/s on position
    and altitude, because with 0.1 the outer gain k / Phi = 10 1/s sits on top of the
    attitude loop and white estimate noise of 5 cm / 5 cm/s then shakes the tilt by
    about 8 deg (0.2 leaves it below 1.5 deg, disturbance peak 7.7 cm instead of 3.9).
    ``desired_rates`` defaults to "zero": on smooth references both modes track alike
    (3 m circle at 1 m/s: 8.7 cm), but the filtered derivative turns a waypoint step into
    a rate kick (66 vs 37 deg/s on a 5 m step) and differentiates estimate noise.
    """

    def __init__(self, model: VehicleModel, *,
                 lambda_pos: float = 0.5, lambda_alt: float = 1.0,
                 lambda_att: float = 5.0, lambda_yaw: float = 5.0,
                 k_pos: float = 1.0, phi_pos: float = 0.2,
                 k_alt: float = 2.0, phi_alt: float = 0.2,
                 k_att: float = 5.0, phi_att: float = 0.1,
                 k_yaw: float = 2.0, phi_yaw: float = 0.1,
                 switching: str = "tanh",
                 max_tilt_rad: float = 25.0 * DEG,
                 max_pos_err_m: float = 1.0, max_alt_err_m: float = 0.5,
                 max_yaw_err_rad: float = 5.0 * DEG,
                 pos_int_limit_m_s: float = 2.0, att_int_limit_rad_s: float = 0.2,
                 desired_rates: str = "zero", desired_rate_tau_s: float = 0.05,
                 dt_nominal_s: float = 0.0025, dt_max_s: float = 0.02,
                 integral: bool = True, drag_n_s_m: float = 0.0,
                 armed: bool = False):
        positive = dict(lambda_pos=lambda_pos, lambda_alt=lambda_alt, lambda_att=lambda_att,
                        lambda_yaw=lambda_yaw, phi_pos=phi_pos, phi_alt=phi_alt, phi_att=phi_att,
                        phi_yaw=phi_yaw, max_tilt_rad=max_tilt_rad, max_pos_err_m=max_pos_err_m,
                        max_alt_err_m=max_alt_err_m, max_yaw_err_rad=max_yaw_err_rad,
                        pos_int_limit_m_s=pos_int_limit_m_s,
                        att_int_limit_rad_s=att_int_limit_rad_s,
                        desired_rate_tau_s=desired_rate_tau_s, dt_nominal_s=dt_nominal_s,
                        dt_max_s=dt_max_s)
        check_cascade_args(positive, dict(k_pos=k_pos, k_alt=k_alt, k_att=k_att, k_yaw=k_yaw,
                                          drag_n_s_m=drag_n_s_m),
                           max_yaw_err_rad=max_yaw_err_rad, max_tilt_rad=max_tilt_rad)
        if desired_rates not in ("filtered", "zero"):
            raise ValueError(f"desired_rates must be 'filtered' or 'zero', got {desired_rates!r}")
        self.model = model
        self.alloc = PlusAllocator(model)
        self.sw = get_switching(switching)
        self.switching = switching
        self.integral = bool(integral)
        self.pos = SlidingSurfaces.make((lambda_pos, lambda_pos, lambda_alt),       # N, E, D
                                        (k_pos, k_pos, k_alt),
                                        (1.0 / phi_pos, 1.0 / phi_pos, 1.0 / phi_alt),
                                        pos_int_limit_m_s, self.integral)
        self.att = SlidingSurfaces.make((lambda_att, lambda_att, lambda_yaw),       # phi, theta, psi
                                        (k_att, k_att, k_yaw),
                                        (1.0 / phi_att, 1.0 / phi_att, 1.0 / phi_yaw),
                                        att_int_limit_rad_s, self.integral)
        self.drag_per_kg = drag_n_s_m / model.mass_kg          # 1/s
        self.tilt = TiltLimits.from_tilt(max_tilt_rad, model.g)
        self.hold_tilt = TiltLimits.from_tilt(max(max_tilt_rad, HOLD_TILT_RAD), model.g)
        self.limits = ErrorLimits(max_pos_err_m, max_alt_err_m, max_yaw_err_rad)
        self.rate_filter = DesiredRateFilter(desired_rates, desired_rate_tau_s)
        self.clock = SampleClock(dt_nominal_s, dt_max_s)
        self.fault_count = 0
        self._armed = False
        self.reset()
        self.armed = armed

    # ------------------------------------------------------------------ state
    def reset(self) -> None:
        """Zero the integrators and the desired-rate filters (called while disarmed)."""
        self.int_pos = [0.0, 0.0, 0.0]          # int(e) N, E, D [m s]
        self.int_att = [0.0, 0.0, 0.0]          # int(e) phi, theta, psi [rad s]
        self.clock.reset()
        self.rate_filter.reset()
        self.s_pos = (0.0, 0.0, 0.0)
        self.s_att = (0.0, 0.0, 0.0)
        self.desired_euler = (0.0, 0.0, 0.0)
        self.thrust_n = 0.0
        self.torque_nm = (0.0, 0.0, 0.0)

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
        sw = self.sw
        g = self.model.g
        limits, tilt, surf = self.limits, self.tilt, self.pos

        # ---- outer loop: position surfaces (eq. 5.93-5.95 in NED)
        e = [pos[0] - ref.pos_ned_m[0], pos[1] - ref.pos_ned_m[1], pos[2] - ref.pos_ned_m[2]]
        eh = math.hypot(e[0], e[1])
        h_free = eh <= limits.max_pos_err_m
        if not h_free:
            k = limits.max_pos_err_m / eh
            e[0] *= k
            e[1] *= k
        v_free = -limits.max_alt_err_m <= e[2] <= limits.max_alt_err_m
        if not v_free:
            e[2] = limits.max_alt_err_m if e[2] > 0.0 else -limits.max_alt_err_m
        held = ref.attitude_rad
        ip = self.int_pos
        if held is not None:            # attitude hold: the horizontal loops are not flown
            h_free = False
            ip[0] = ip[1] = 0.0
        lim = surf.int_limit
        integral = self.integral
        drag = self.drag_per_kg
        acc = [0.0, 0.0, 0.0]
        s_out = [0.0, 0.0, 0.0]
        for j in range(3):
            if integral and (h_free if j < 2 else v_free):
                i_j = ip[j] + e[j] * dt
                ip[j] = -lim if i_j < -lim else lim if i_j > lim else i_j
            a1, a0 = surf.a1[j], surf.a0[j]
            de = vel[j] - ref.vel_ned_m_s[j]
            s = de + a1 * e[j] + a0 * ip[j]
            s_out[j] = s
            acc[j] = (ref.accel_ned_m_s2[j] - a1 * de - a0 * e[j]
                      - surf.k[j] * sw(s * surf.inv_phi[j]))
            if drag:                   # the airframe's drag at the reference velocity
                acc[j] += drag * ref.vel_ned_m_s[j]
        self.s_pos = (s_out[0], s_out[1], s_out[2])

        # ---- desired roll/pitch (eq. 5.76-5.78, heading frame, Z-Y-X)
        if held is None:
            phi_d, theta_d, uz = desired_tilt(acc[0], acc[1], acc[2], psi, g, tilt)
            psi_d = ref.yaw_rad
        else:
            phi_d, theta_d, psi_d, uz = held_tilt(held, acc[2], g, tilt)
            tilt = self.hold_tilt
        dphi_d, dtheta_d = self.rate_filter.update(phi_d, theta_d, dt)
        self.desired_euler = (phi_d, theta_d, psi_d)

        # ---- inner loop: attitude surfaces (eq. 5.90-5.92)
        eul_rate = euler_rates(phi, theta, p, q, r)                                  # eq. 3.27
        epsi = wrap_pi(psi - psi_d)
        yaw_free = -limits.max_yaw_err_rad <= epsi <= limits.max_yaw_err_rad
        if not yaw_free:
            epsi = limits.max_yaw_err_rad if epsi > 0.0 else -limits.max_yaw_err_rad
        ea = (phi - phi_d, theta - theta_d, epsi)
        dea = (eul_rate[0] - dphi_d, eul_rate[1] - dtheta_d, eul_rate[2] - ref.yaw_rate_rad_s)
        ia = self.int_att
        rates = ref.rates_frd_rad_s
        if rates is not None:       # body rates: the rate error only (attitude error and integral off)
            ea, yaw_free = (0.0, 0.0, 0.0), False
            dea = (p - rates[0], q - rates[1], r - rates[2])
            ia[0] = ia[1] = ia[2] = 0.0
        surf = self.att
        lim = surf.int_limit
        va = [0.0, 0.0, 0.0]
        s_out = [0.0, 0.0, 0.0]
        for j in range(3):
            if integral and (yaw_free if j == 2 or rates is not None else True):
                i_j = ia[j] + ea[j] * dt
                ia[j] = -lim if i_j < -lim else lim if i_j > lim else i_j
            a1, a0 = surf.a1[j], surf.a0[j]
            s = dea[j] + a1 * ea[j] + a0 * ia[j]
            s_out[j] = s
            va[j] = -a1 * dea[j] - a0 * ea[j] - surf.k[j] * sw(s * surf.inv_phi[j])
        self.s_att = (s_out[0], s_out[1], s_out[2])
        ixx, iyy, izz = self.model.inertia_kg_m2
        tx = ixx * va[0] - (iyy - izz) * q * r
        ty = iyy * va[1] - (izz - ixx) * r * p
        tz = izz * va[2] - (ixx - iyy) * p * q
        thrust = ref.thrust_n
        if thrust is None:
            thrust = collective_n(self.model.mass_kg, uz, math.cos(phi), math.cos(theta), tilt)
        else:                       # open loop: the altitude integral would only wind up
            ip[2] = 0.0
        self.thrust_n = thrust
        self.torque_nm = (tx, ty, tz)

        out = self.alloc.volts(thrust, tx, ty, tz)
        if out.nonfinite or not all_finite(out.volts_v):
            self.fault_count += 1
            self.int_pos = [0.0, 0.0, 0.0]
            self.int_att = [0.0, 0.0, 0.0]
            self.rate_filter.reset()
            return ControlOutput(self.alloc.hover_volts, False, True)
        return out
