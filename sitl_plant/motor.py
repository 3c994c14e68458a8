"""ESC + motor + propeller models (Velosa 2011, section 3.3).

An ESC turns a pulse width into the control voltage of the seed (inverse of eq. 6.62,
``quadsitl_common.esc.pulse_us_to_volts``), a motor model turns that voltage into thrust,
and a first-order lag stands for the rotor's spin-up. Two motor models, chosen per airframe:

* ``bench_fit``: F_i = (c_i V_i - V0_i) g (eq. 3.44) with V the ESC input in
  [0, 5] V, zero in the dead zone c_i V_i <= V0_i and saturated at
  ``max_thrust_kgf``. The fit was taken on a charged pack; below the fit
  voltage, thrust falls with the square of the pack voltage (sag).
* ``square_law``: rotor speed w = Kv (V_m - V0) between dead zone and the rpm
  limit (eq. 3.39), V_m = throttle x pack voltage, F = 4 rho r^4 Ct w^2 / pi^2
  (eq. 3.40/3.42). Sag enters through V_m.

Both give reaction torque M_T = K_MF F (eq. 3.41) and a rotor speed for the
gyroscopic torque, and the electrical power drawn from the pack.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from quadsitl_common.esc import V_MAX


@dataclass(frozen=True)
class PropellerData:
    radius_m: float
    ct: float            # thrust coefficient (table 3.3.2)
    cp: float            # power coefficient
    rotor_inertia_kg_m2: float
    air_density_kg_m3: float

    @property
    def k_thrust(self) -> float:
        """F = k_thrust w^2, w in rad/s (eq. 3.40)."""
        return 4.0 * self.air_density_kg_m3 * self.radius_m ** 4 * self.ct / math.pi ** 2


class BenchFitMotor:
    def __init__(self, c_kgf_per_v: float, v0_kgf: float, max_thrust_kgf: float,
                 fit_pack_voltage_v: float, g: float, prop: PropellerData):
        self.c = c_kgf_per_v
        self.v0 = v0_kgf
        self.max_thrust_n = max_thrust_kgf * g
        self.fit_v = fit_pack_voltage_v
        self.g = g
        self.k_thrust = prop.k_thrust

    def thrust_n(self, esc_v: float, pack_v: float) -> float:
        f = (self.c * esc_v - self.v0) * self.g
        if f <= 0.0:
            return 0.0
        if self.max_thrust_n < f:
            f = self.max_thrust_n
        if pack_v < self.fit_v:
            f *= (pack_v / self.fit_v) ** 2
        return f

    def rotor_speed_rad_s(self, thrust_n: float) -> float:
        return math.sqrt(thrust_n / self.k_thrust) if thrust_n > 0.0 else 0.0


class SquareLawMotor:
    def __init__(self, kv_rpm_per_v: float, v0_v: float, max_rpm: float, prop: PropellerData):
        self.kv = kv_rpm_per_v * 2.0 * math.pi / 60.0
        self.v0 = v0_v
        self.w_max = max_rpm * 2.0 * math.pi / 60.0
        self.k_thrust = prop.k_thrust

    def thrust_n(self, esc_v: float, pack_v: float) -> float:
        throttle = min(max((esc_v - 1.0) / (V_MAX - 1.0), 0.0), 1.0)
        vm = throttle * pack_v
        if vm <= self.v0:
            return 0.0
        w = min(self.kv * (vm - self.v0), self.w_max)
        return self.k_thrust * w * w

    def rotor_speed_rad_s(self, thrust_n: float) -> float:
        return math.sqrt(thrust_n / self.k_thrust) if thrust_n > 0.0 else 0.0


def electrical_power_w(thrust_n: float, rotor_speed_rad_s: float, k_mf_m: float,
                       efficiency: float) -> float:
    """Shaft power M_T w = K_MF F w (eq. 3.41) over the motor+ESC efficiency."""
    return k_mf_m * thrust_n * rotor_speed_rad_s / efficiency


def lag_factor(dt_s: float, tau_s: float) -> float:
    """Exact step factor of a first-order lag held over dt (1 means no lag)."""
    return 1.0 if tau_s <= 0.0 else 1.0 - math.exp(-dt_s / tau_s)
