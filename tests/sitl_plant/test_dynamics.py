"""Rigid body, motors and frame: the behaviour a flight-controller developer relies on."""
import math

import pytest

from quadsitl_common.esc import pulse_us_to_volts, volts_to_pulse_us
from quadsitl_common.rotations import euler_from_quat, quat_from_euler
from sitl_plant import airframes
from sitl_plant.plant import InitialState, Plant
from sitl_plant.rigid_body import RigidBody

HOVER_PWM = volts_to_pulse_us(2.852)   # seed 001 eq. 6.62 at the hover voltage (eq. 5.5)


def quiet_plant(**kw):
    kw.setdefault("sensor_noise", False)
    kw.setdefault("motor_lag", False)
    return Plant(kw.pop("airframe", "savs"), **kw)


def test_eq_6_62_and_its_inverse():
    assert volts_to_pulse_us(0.5) == 1000.0
    assert volts_to_pulse_us(1.0) == 1000.0
    assert volts_to_pulse_us(5.0) == 2000.0
    assert volts_to_pulse_us(7.0) == 2000.0
    assert HOVER_PWM == pytest.approx(1463.0)
    for v in (1.5, 2.852, 4.2, 5.0):
        assert pulse_us_to_volts(volts_to_pulse_us(v)) == pytest.approx(v)


def test_hover_pwm_holds_vertical_acceleration_near_zero():
    p = quiet_plant(initial=InitialState(pos_ned_m=(0, 0, -5)))
    p.advance([HOVER_PWM] * 4)
    vd0 = p.truth().vel_ned_m_s[2]
    for _ in range(400):
        p.advance([HOVER_PWM] * 4)
    vd1 = p.truth().vel_ned_m_s[2]
    accel = (vd1 - vd0) / 1.0
    assert abs(accel) < 0.01
    assert abs(p.truth().specific_force_frd_m_s2[2] + p.g) < 0.01


def angular_accel_after(pwm):
    p = quiet_plant(initial=InitialState(pos_ned_m=(0, 0, -5)))
    p.advance(pwm)
    return [r / (p.period_us * 1e-6) for r in p.truth().rates_frd_rad_s]


def test_eq_3_46_signs_roll_pitch_yaw():
    h, more, less = HOVER_PWM, HOVER_PWM + 50, HOVER_PWM - 50
    # the other axes only see the small gyroscopic coupling of the rate just gained
    pdot, qdot, rdot = angular_accel_after([h, less, h, more])      # motor 4 over 2
    assert pdot > 1.0 and abs(qdot) < 0.01 * pdot and abs(rdot) < 1e-9
    pdot, qdot, rdot = angular_accel_after([more, h, less, h])      # 1 over 3
    assert qdot > 1.0 and abs(pdot) < 0.01 * qdot and abs(rdot) < 1e-9
    pdot, qdot, rdot = angular_accel_after([less, more, less, more])  # 2+4 over 1+3
    assert rdot > 0.01 and abs(pdot) < 1e-9 and abs(qdot) < 1e-9


def test_x_frame_is_the_same_numbering_turned_45_degrees():
    more, less = HOVER_PWM + 50, HOVER_PWM - 50
    p = quiet_plant(frame="x", initial=InitialState(pos_ned_m=(0, 0, -5)))
    p.advance([more, less, less, more])           # front pair (1 front-right, 4 front-left) up
    _, qrate, _ = p.truth().rates_frd_rad_s
    assert qrate > 0                               # nose up


def test_rotor_gyroscopic_torque_couples_roll_rate_into_pitch():
    # CW rotors (1, 3) faster than CCW (2, 4) but the reaction torque balanced out by
    # zeroing K_MF: a rolling body then pitches by -omega x h (seed 000 eq. 3.26).
    af = airframes.load("savs", {"body.k_mf_m": 0.0})
    p = Plant(af, sensor_noise=False, motor_lag=False,
              initial=InitialState(pos_ned_m=(0, 0, -5), rates_rad_s=(1.0, 0.0, 0.0)))
    p.advance([1600, 1400, 1600, 1400])
    assert p.truth().rates_frd_rad_s[1] > 1e-4      # h_z > 0 (CW is +z FRD), p > 0 -> +Q
    af = airframes.load("savs", {"body.k_mf_m": 0.0, "propeller.rotor_inertia_kg_m2": 0.0})
    p = Plant(af, sensor_noise=False, motor_lag=False,
              initial=InitialState(pos_ned_m=(0, 0, -5), rates_rad_s=(1.0, 0.0, 0.0)))
    p.advance([1600, 1400, 1600, 1400])
    assert abs(p.truth().rates_frd_rad_s[1]) < 1e-12


def test_quaternion_and_euler_forms_agree_on_a_small_angle_manoeuvre():
    from sitl_plant.integrators import rk4_step
    body = RigidBody(0.54, (0.0081, 0.0081, 0.0162), 0.1, 9.80665)
    xq = [0, 0, -10, 0.5, -0.2, 0.1, *quat_from_euler(0.05, -0.03, 0.2), 0.1, -0.05, 0.02]
    xe = [0, 0, -10, 0.5, -0.2, 0.1, 0.05, -0.03, 0.2, 0.1, -0.05, 0.02]
    h = 0.0025
    for k in range(int(4.0 / h)):
        t = k * h
        body.inputs.force_frd_n = (0.0, 0.0, -0.54 * 9.80665 * (1 + 0.1 * math.sin(t)))
        body.inputs.torque_frd_nm = (2e-3 * math.sin(3 * t), -1.5e-3 * math.cos(2 * t), 1e-3)
        body.inputs.rotor_momentum_z_nms = 0.01
        body.inputs.wind_ned_m_s = (1.0, -0.5, 0.0)
        xq = rk4_step(body.derivative, t, xq, h)
        xe = rk4_step(body.derivative_euler, t, xe, h)
    euler_q = euler_from_quat(*xq[6:10])
    assert max(abs(a - b) for a, b in zip(euler_q, xe[6:9])) < 1e-8
    assert max(abs(a - b) for a, b in zip(xq[0:6] + xq[10:], xe[0:6] + xe[9:])) < 1e-8
    assert max(abs(a) for a in xe[6:8]) > 0.05      # it did manoeuvre


def test_quaternion_stays_unit_over_60_s_of_tumbling():
    p = quiet_plant(initial=InitialState(pos_ned_m=(0, 0, -1000), rates_rad_s=(2.0, -1.0, 3.0)))
    worst = 0.0
    for k in range(60 * 400):
        p.advance([1500, 1470, 1450, 1490])
        if k % 100 == 0:
            q = p.truth().q_wxyz
            worst = max(worst, abs(math.sqrt(sum(c * c for c in q)) - 1.0))
    assert worst < 1e-12


def test_square_law_motor_hovers_and_sags_with_the_pack():
    af = airframes.load("savs", {"motors.model": "square_law"})
    p = Plant(af, sensor_noise=False, motor_lag=False, initial=InitialState(pos_ned_m=(0, 0, -50)))
    thrusts = {}
    for pwm in (1300, 1850, 1950, 2000):
        thrusts[pwm] = p.motors[0].thrust_n(pulse_us_to_volts(pwm), 12.0)
    assert thrusts[1300] == 0.0                 # 0.3 x 12 V is inside the 9 V dead zone (eq. 3.39)
    assert 0 < thrusts[1850] < thrusts[1950] < thrusts[2000]
    assert thrusts[2000] == pytest.approx(p.motors[0].k_thrust * (6000 * 2 * math.pi / 60) ** 2)
    assert p.motors[0].thrust_n(pulse_us_to_volts(1950), 11.0) < thrusts[1950]
    weight_share = 0.54 * 9.80665 / 4
    assert thrusts[1850] < weight_share < thrusts[2000]


def test_bench_fit_dead_zone_and_saturation():
    p = quiet_plant()
    m = p.motors[0]
    assert m.thrust_n(2.4, 11.1) == 0.0                  # c V < V0: no thrust
    assert m.thrust_n(5.0, 11.1) == pytest.approx(0.99 * 9.80665)
    assert m.thrust_n(2.852, 10.0) < m.thrust_n(2.852, 11.1)   # sag below the fit voltage


def test_per_motor_constants_may_differ():
    af = airframes.load("savs", {"motors.c_kgf_per_v": [0.398, 0.40, 0.398, 0.398]})
    p = Plant(af, sensor_noise=False, motor_lag=False)
    assert p.motors[1].thrust_n(3.0, 11.1) > p.motors[0].thrust_n(3.0, 11.1)


def test_motor_lag_delays_thrust():
    p = Plant("savs", sensor_noise=False, motor_lag=True, initial=InitialState(pos_ned_m=(0, 0, -5)))
    p.advance([HOVER_PWM] * 4)
    after_one = p.truth().thrust_n[0]
    for _ in range(200):
        p.advance([HOVER_PWM] * 4)
    settled = p.truth().thrust_n[0]
    assert 0 < after_one < 0.25 * settled                 # tau = 20 ms vs 2.5 ms period
    assert settled == pytest.approx(p.motors[0].thrust_n(2.852, 11.1), rel=1e-6)


def test_disarmed_plant_ignores_pwm():
    p = quiet_plant()
    for _ in range(400):
        p.advance([1800] * 4, armed=False)
    assert p.truth().pos_ned_m == (0.0, 0.0, 0.0)
