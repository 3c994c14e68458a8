"""The thrust-direction step shared by the cascades (ISMC, SMC, PD/lead/PID): a virtual NED
acceleration -> desired roll and pitch and the collective thrust; and the Euler rates.

Seed 000 eq. 5.76-5.78, re-derived for the Z-Y-X model: (v_N, v_E) are rotated by the
estimated yaw into the heading frame, a_f = c psi v_N + s psi v_E (forward), a_r = -s psi v_N +
c psi v_E (right); with u_z = g - v_D (the vertical specific thrust, kept in [0.25 g, 2 g])
    theta_d = atan(-a_f / u_z),   phi_d = atan(a_r cos(theta_d) / u_z),
    u1 = m u_z / (cos phi cos theta)          (eq. 5.95 in NED)
which inverts eq. 5.12 exactly; to first order it is the seed's theta = -a_x / g, phi = a_y / g.
The horizontal demand is scaled down so the tilt stays within ``max_tilt_rad``.

A held attitude (ALTCTL, attitude offboard: ``Reference.attitude_rad``) replaces the outer
loop's roll and pitch by the asked ones, each limited to ``HOLD_TILT_RAD`` (``held_tilt``); the
vertical loop still gives u_z, so the collective is the same u1 at the held tilt.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

HOLD_TILT_RAD = math.radians(30.0)      # a held attitude tilts at most this much (reference.py's)


@dataclass(frozen=True)
class TiltLimits:
    """The outer loop's thrust-direction limits, precomputed from ``max_tilt_rad``."""
    max_tilt_rad: float
    tan_tilt: float
    min_cos: float             # floor of cos(phi) cos(theta) in u1
    uz_min: float              # vertical specific thrust range [m/s^2]
    uz_max: float

    @classmethod
    def from_tilt(cls, max_tilt_rad: float, g: float) -> "TiltLimits":
        return cls(max_tilt_rad, math.tan(max_tilt_rad), math.cos(max_tilt_rad) ** 2,
                   0.25 * g, 2.0 * g)


def desired_tilt(acc_n: float, acc_e: float, acc_d: float, psi: float, g: float,
                 tilt: TiltLimits) -> tuple[float, float, float]:
    """(phi_d, theta_d, u_z) for the virtual acceleration (NED, m/s^2) at heading psi."""
    uz = g - acc_d
    uz = tilt.uz_min if uz < tilt.uz_min else tilt.uz_max if uz > tilt.uz_max else uz
    cpsi, spsi = math.cos(psi), math.sin(psi)
    a_f = cpsi * acc_n + spsi * acc_e
    a_r = -spsi * acc_n + cpsi * acc_e
    a_h = math.hypot(a_f, a_r)
    a_lim = uz * tilt.tan_tilt
    if a_h > a_lim:
        k = a_lim / a_h
        a_f *= k
        a_r *= k
    theta_d = math.atan2(-a_f, uz)
    phi_d = math.atan2(a_r * math.cos(theta_d), uz)
    return phi_d, theta_d, uz


def held_tilt(attitude_rad, acc_d: float, g: float, tilt: TiltLimits
              ) -> tuple[float, float, float, float]:
    """(phi_d, theta_d, psi_d, u_z) for a held attitude: roll and pitch as asked, each limited
    to ``HOLD_TILT_RAD``; u_z from the vertical demand as in ``desired_tilt``."""
    phi_d, theta_d, psi_d = attitude_rad
    lim = HOLD_TILT_RAD
    phi_d = -lim if phi_d < -lim else lim if phi_d > lim else phi_d
    theta_d = -lim if theta_d < -lim else lim if theta_d > lim else theta_d
    uz = g - acc_d
    uz = tilt.uz_min if uz < tilt.uz_min else tilt.uz_max if uz > tilt.uz_max else uz
    return phi_d, theta_d, psi_d, uz


def collective_n(mass_kg: float, uz: float, cphi: float, cth: float, tilt: TiltLimits) -> float:
    """u1 = m u_z / (cos phi cos theta), the cosine product floored at ``tilt.min_cos``."""
    cc = cphi * cth
    if cc < tilt.min_cos:
        cc = tilt.min_cos
    return mass_kg * uz / cc


def euler_rates(phi: float, theta: float, p: float, q: float, r: float
                ) -> tuple[float, float, float]:
    """Euler-angle rates from FRD body rates (Z-Y-X, seed 000 eq. 3.27)."""
    cphi, sphi = math.cos(phi), math.sin(phi)
    qs_rc = q * sphi + r * cphi
    return p + math.tan(theta) * qs_rc, q * cphi - r * sphi, qs_rc / math.cos(theta)


def thrust_accel_ned(thrust_n: float, mass_kg: float, g: float, phi: float, theta: float,
                     psi: float) -> tuple[float, float, float]:
    """The NED acceleration that ``thrust_n`` along -z body and gravity give at this attitude."""
    cphi, sphi = math.cos(phi), math.sin(phi)
    cth, sth = math.cos(theta), math.sin(theta)
    cpsi, spsi = math.cos(psi), math.sin(psi)
    f = -thrust_n / mass_kg          # specific force along body z (down)
    # third column of the Z-Y-X body-to-NED rotation
    return (f * (cpsi * sth * cphi + spsi * sphi),
            f * (spsi * sth * cphi - cpsi * sphi),
            f * cth * cphi + g)
