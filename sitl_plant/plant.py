"""The plant: one sensor period at a time, in the order of a physics recipe.

    update_wind -> motor commands (ESC, battery) -> sub-steps of
    [rotor lag -> forces/torques -> integrate rigid body -> ground] ->
    update_battery -> sample sensors -> time_advance

Time is kept as an integer number of microseconds so that lockstep runs are
bit-for-bit repeatable. Truth is returned next to every measurement.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from operator import attrgetter

from quadsitl_common.esc import pulse_us_to_volts
from quadsitl_common.geodesy import ned_to_geodetic
from quadsitl_common.rotations import euler_from_quat, quat_from_euler

from . import airframes
from .battery import LipoPack
from .environment import ground
from .environment.atmosphere import GRAVITY_M_S2, density_kg_m3
from .environment.wind import Wind
from .frame import Mixer, get_frame
from .integrators import fuse, get_integrator
from .motor import BenchFitMotor, PropellerData, SquareLawMotor, electrical_power_w, lag_factor
from .rigid_body import (BodyInputs, RigidBody, rates, rates_calm, rotate_body_to_ned,
                         rotate_ned_to_body, still_air)
from .sensors.gps import GpsFix
from .sensors.noise import NoiseSource
from .sensors.suite import SensorSuite

DEFAULT_HOME = (-15.7939, -47.8828, 1172.0)   # lat deg, lon deg, alt m AMSL (DESIGN.md)

_voltage_v = attrgetter("voltage_v")


class PlantDiverged(RuntimeError):
    pass


@dataclass
class InitialState:
    pos_ned_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    euler_rad: tuple[float, float, float] = (0.0, 0.0, 0.0)
    vel_body_m_s: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rates_rad_s: tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclass
class Truth:
    time_us: int
    pos_ned_m: tuple[float, float, float]
    vel_ned_m_s: tuple[float, float, float]
    vel_body_m_s: tuple[float, float, float]
    q_wxyz: tuple[float, float, float, float]
    euler_rad: tuple[float, float, float]
    rates_frd_rad_s: tuple[float, float, float]
    specific_force_frd_m_s2: tuple[float, float, float]
    thrust_n: tuple[float, ...]
    pwm_us: tuple[float, ...]
    battery_v: tuple[float, ...]
    on_ground: bool


@dataclass
class SensorSample:
    time_us: int
    accel_frd_m_s2: tuple[float, float, float]
    gyro_frd_rad_s: tuple[float, float, float]
    mag_frd_gauss: tuple[float, float, float]
    pressure_hpa: float
    pressure_alt_m: float
    temperature_c: float
    fields_updated: int
    gps: GpsFix | None
    truth: Truth


@dataclass
class BatteryReading:
    index: int
    voltage_v: float
    current_a: float
    consumed_mah: float
    remaining: float       # state of charge [0, 1]


class Plant:
    def __init__(self, airframe: dict | str = "savs", *, frame: str | None = None,
                 home=DEFAULT_HOME, sensor_rate_hz: float = 400.0, substeps: int = 3,
                 integrator: str = "rk4", seed: int = 0, sensor_noise: bool = True,
                 motor_lag: bool = True, wind: Wind | None = None,
                 initial: InitialState | None = None, mag_field_ned_gauss=None):
        af = airframes.load(airframe) if isinstance(airframe, str) else airframe
        self.airframe = af
        if sensor_rate_hz <= 0 or substeps < 1:
            raise ValueError("sensor rate must be positive and substeps >= 1")
        self.period_us = round(1e6 / sensor_rate_hz)
        self.substeps = int(substeps)
        self.h_s = self.period_us * 1e-6 / self.substeps
        self.period_s = self.period_us * 1e-6
        get_integrator(integrator)                    # refuses an unknown name
        # the integrator fused with the body's rates (integrators.fuse): in calm air, and in general
        self._steps = (fuse(integrator, rates_calm, 3), fuse(integrator, rates, 3))
        self.home = tuple(home)
        self.g = GRAVITY_M_S2
        body, mot, prop_af, bat, sens = (af["body"], af["motors"], af["propeller"], af["battery"],
                                         af["sensors"])
        self.body = RigidBody(body["mass_kg"], (body["inertia_xx_kg_m2"], body["inertia_yy_kg_m2"],
                                                body["inertia_zz_kg_m2"]), body["drag_n_s_m"], self.g)
        rows = get_frame(frame or mot["frame"])
        self.mixer = Mixer(rows, body["arm_m"], body["k_mf_m"])
        prop = PropellerData(prop_af["radius_m"], prop_af["ct"], prop_af["cp"],
                             prop_af["rotor_inertia_kg_m2"], density_kg_m3(self.home[2]))
        if mot["model"] == "bench_fit":
            self.motors = [BenchFitMotor(mot["c_kgf_per_v"][i], mot["v0_kgf"][i], mot["max_thrust_kgf"],
                                         bat["fit_pack_voltage_v"], self.g, prop) for i in range(4)]
        else:
            self.motors = [SquareLawMotor(mot["kv_rpm_per_v"], mot["dead_zone_v"], mot["max_rpm"], prop)
                           for _ in range(4)]
        self.k_mf = body["k_mf_m"]
        self.efficiency = mot["efficiency"]
        # per motor: torque per newton about x, y, z (frame table, eq. 3.46), rotor momentum per
        # rad/s about body z (CW seen from above is +z FRD, 000 eq. 3.26), 1/k_thrust
        d, jr = body["arm_m"], prop.rotor_inertia_kg_m2
        self._motor_coef = [(-row.y_per_arm * d, row.x_per_arm * d, row.spin * body["k_mf_m"],
                             -row.spin * jr, 1.0 / prop.k_thrust) for row in rows]
        self.lag = lag_factor(self.h_s, mot["time_constant_s"] if motor_lag else 0.0)
        n_packs = 1 if bat["layout"] == "shared" else 4
        self.packs = [LipoPack(int(bat["cells"]), bat["capacity_mah"], bat["internal_resistance_ohm"],
                               bat["cutoff_cell_v"], bat["initial_soc"]) for _ in range(n_packs)]
        self.avionics_a = bat["avionics_current_a"]
        self.wind = wind or Wind()
        self.noise = NoiseSource(seed)
        self.sensors = SensorSuite(sens, self.home, self.noise, 1.0 if sensor_noise else 0.0,
                                   mag_field_ned_gauss)

        init = initial or InitialState()
        self.x = [*init.pos_ned_m, *init.vel_body_m_s, *quat_from_euler(*init.euler_rad), *init.rates_rad_s]
        self.time_us = 0
        self.thrust_n = [0.0, 0.0, 0.0, 0.0]
        self.pwm_us = [1000.0] * 4
        self.on_ground = ground.constrain(self.x, lifting=False) if self.x[2] >= 0.0 else False

    # ------------------------------------------------------------------ stepping
    def advance(self, pwm_us, armed: bool = True) -> None:
        """Hold the pulse widths over one sensor period and integrate to the next sample time."""
        t_s = self.time_us * 1e-6
        dt_s = self.period_s
        body = self.body
        inp: BodyInputs = body.inputs
        inp.wind_ned_m_s, (an, ae, ad) = self.wind.advance(t_s, dt_s, self.noise)
        m = body.mass_kg
        inp.disturbance_ned_n = (m * an, m * ae, m * ad)
        self.pwm_us = pwm = list(map(float, pwm_us)) if armed else [1000.0] * 4
        packs = self.packs
        if len(packs) == 1:
            pack = packs[0]
            v0 = v1 = v2 = v3 = None if pack.empty else pack.voltage_v
        else:
            v0, v1, v2, v3 = [None if pack.empty else pack.voltage_v for pack in packs]
        m0, m1, m2, m3 = self.motors
        c0 = 0.0 if v0 is None else m0.thrust_n(pulse_us_to_volts(pwm[0]), v0)
        c1 = 0.0 if v1 is None else m1.thrust_n(pulse_us_to_volts(pwm[1]), v1)
        c2 = 0.0 if v2 is None else m2.thrust_n(pulse_us_to_volts(pwm[2]), v2)
        c3 = 0.0 if v3 is None else m3.thrust_n(pulse_us_to_volts(pwm[3]), v3)

        lag = self.lag
        (ax0, ay0, az0, ah0, ik0), (ax1, ay1, az1, ah1, ik1), (ax2, ay2, az2, ah2, ik2), \
            (ax3, ay3, az3, ah3, ik3) = self._motor_coef
        t0, t1, t2, t3 = self.thrust_n
        x = self.x
        # what the rates read after the wrench (body.held_inputs), fixed over the period; the fused
        # step for calm air holds to the bit unless fz is -0.0, i.e. every rotor stopped (is_calm:
        # the frame's force is (0.0, 0.0, fz))
        held_rest = body.held_inputs()[7:]
        calm_step, full_step = self._steps
        calm_air = still_air(held_rest)
        constrain = ground.constrain
        h = self.h_s
        mg = m * self.g
        dist_d = inp.disturbance_ned_n[2]
        sqrt = math.sqrt
        on_ground = self.on_ground
        for _ in range(self.substeps):
            # rotor lag (exact over the sub-step), then the frame table's wrench (eq. 3.46) and
            # the rotors' angular momentum from their speed (eq. 3.40), unrolled: the hot path
            t0 += (c0 - t0) * lag
            t1 += (c1 - t1) * lag
            t2 += (c2 - t2) * lag
            t3 += (c3 - t3) * lag
            w0, w1, w2, w3 = sqrt(t0 * ik0), sqrt(t1 * ik1), sqrt(t2 * ik2), sqrt(t3 * ik3)
            fz = -(t0 + t1 + t2 + t3)
            held = (0.0, 0.0, fz,
                    ax0 * t0 + ax1 * t1 + ax2 * t2 + ax3 * t3,
                    ay0 * t0 + ay1 * t1 + ay2 * t2 + ay3 * t3,
                    az0 * t0 + az1 * t1 + az2 * t2 + az3 * t3,
                    ah0 * w0 + ah1 * w1 + ah2 * w2 + ah3 * w3) + held_rest
            x = (calm_step if calm_air and fz != 0.0 else full_step)(x, h, held)
            # keep |q| = 1 (eq. 3.38's gamma term does this too, slowly)
            q0, q1, q2, q3 = x[6], x[7], x[8], x[9]
            qn = 1.0 / sqrt(q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3)
            q0 *= qn
            q1 *= qn
            q2 *= qn
            q3 *= qn
            x[6] = q0
            x[7] = q1
            x[8] = q2
            x[9] = q3
            if x[2] >= 0.0:
                r33 = q0 * q0 - q1 * q1 - q2 * q2 + q3 * q3
                on_ground = constrain(x, lifting=(fz * r33 + dist_d + mg) < 0.0)
            else:
                on_ground = False
        # the last sub-step's inputs stay with the body (truth's specific force reads them)
        inp.force_frd_n = held[:3]
        inp.torque_frd_nm = held[3:6]
        inp.rotor_momentum_z_nms = held[6]
        self.on_ground = on_ground
        if not math.isfinite(sum(x)):
            raise PlantDiverged(f"state became non-finite at t={self.time_us} us: {x}")
        self.thrust_n = [t0, t1, t2, t3]
        self.x = x
        self._update_battery(dt_s, (w0, w1, w2, w3))
        self.time_us += self.period_us

    def _update_battery(self, dt_s: float, rotor_speeds_rad_s) -> None:
        packs = self.packs
        k_mf, efficiency = self.k_mf, self.efficiency
        if len(packs) == 1:
            t0, t1, t2, t3 = self.thrust_n
            w0, w1, w2, w3 = rotor_speeds_rad_s
            pack = packs[0]
            # the sum of electrical_power_w over the motors, inlined: k_mf t w / efficiency
            pack.draw(0.0 + k_mf * t0 * w0 / efficiency + k_mf * t1 * w1 / efficiency
                      + k_mf * t2 * w2 / efficiency + k_mf * t3 * w3 / efficiency
                      + self.avionics_a * pack.open_circuit_v, dt_s)
            return
        power = [0.0] * len(packs)
        for i, (t, w) in enumerate(zip(self.thrust_n, rotor_speeds_rad_s)):
            power[i % len(packs)] += electrical_power_w(t, w, k_mf, efficiency)
        power[0] += self.avionics_a * packs[0].open_circuit_v
        for pack, p in zip(packs, power):
            pack.draw(p, dt_s)

    # ------------------------------------------------------------------ outputs
    def truth(self) -> Truth:
        x = self.x
        q = (x[6], x[7], x[8], x[9])
        vb = (x[3], x[4], x[5])
        if self.on_ground:
            sf = rotate_ned_to_body(q, (0.0, 0.0, -self.g))
        else:
            sf = self.body.specific_force_frd(x)
        return Truth(self.time_us, (x[0], x[1], x[2]), rotate_body_to_ned(q, vb), vb, q,
                     euler_from_quat(*q), (x[10], x[11], x[12]), sf, tuple(self.thrust_n),
                     tuple(self.pwm_us), tuple(map(_voltage_v, self.packs)), self.on_ground)

    def sample(self) -> SensorSample:
        """Measure the current state. Call exactly once per sensor period (it advances noise)."""
        tr = self.truth()
        time_us = self.time_us
        sensors = self.sensors
        accel, gyro, fields, fix = sensors.sample(time_us, self.period_s, tr.specific_force_frd_m_s2,
                                                  tr.rates_frd_rad_s, tr.q_wxyz, tr.pos_ned_m,
                                                  tr.vel_ned_m_s)
        p_hpa, p_alt, temp_c = sensors.last_baro
        return SensorSample(time_us, accel, gyro, sensors.last_mag, p_hpa, p_alt, temp_c,
                            fields, fix, tr)

    def batteries(self) -> list[BatteryReading]:
        return [BatteryReading(i, p.voltage_v, p.current_a, p.consumed_mah, p.soc)
                for i, p in enumerate(self.packs)]

    def geodetic(self) -> tuple[float, float, float]:
        return ned_to_geodetic(self.x[0], self.x[1], self.x[2], self.home)
