"""The ground plane: rest, free fall, touchdown without bounce."""
import math

from sitl_plant import airframes
from sitl_plant.plant import InitialState, Plant


def test_on_the_ground_with_motors_stopped_the_vehicle_stays_put():
    p = Plant("savs", sensor_noise=False)
    for _ in range(4000):
        p.advance([1000] * 4)
    tr = p.truth()
    assert tr.pos_ned_m == (0.0, 0.0, 0.0)
    assert tr.vel_ned_m_s == (0.0, 0.0, 0.0)
    assert tr.on_ground


def test_released_from_2_m_falls_as_g_predicts_and_comes_to_rest():
    af = airframes.load("savs", {"body.drag_n_s_m": 0.0})
    p = Plant(af, sensor_noise=False, initial=InitialState(pos_ned_m=(0, 0, -2.0)))
    g = p.g
    t_hit = math.sqrt(2 * 2.0 / g)
    samples = []
    while p.time_us * 1e-6 < t_hit - 0.01:
        p.advance([1000] * 4)
        t = p.time_us * 1e-6
        samples.append((t, p.truth().pos_ned_m[2]))
    for t, d in samples:
        assert abs(d - (-2.0 + 0.5 * g * t * t)) < 1e-9
    for _ in range(800):
        p.advance([1000] * 4)
    tr = p.truth()
    assert tr.pos_ned_m[2] == 0.0 and tr.on_ground
    assert tr.vel_ned_m_s == (0.0, 0.0, 0.0)


def test_touchdown_at_normal_descent_speed_does_not_bounce_or_sink():
    p = Plant("savs", sensor_noise=False, initial=InitialState(pos_ned_m=(0, 0, -1.0),
                                                               vel_body_m_s=(0, 0, 0.7)))
    lowest, highest_after = 0.0, -10.0
    touched = False
    for _ in range(4 * 400):
        p.advance([1455] * 4)             # a little under hover thrust: a gentle descent
        d = p.truth().pos_ned_m[2]
        lowest = max(lowest, d)
        if d >= 0.0:
            touched = True
        if touched:
            highest_after = max(highest_after, -d)
    assert touched
    assert lowest == 0.0                  # never below the ground
    assert highest_after <= 1e-9          # never back up
    assert p.truth().on_ground


def test_full_thrust_lifts_off():
    p = Plant("savs", sensor_noise=False)
    for _ in range(400):
        p.advance([1700] * 4)
    assert p.truth().pos_ned_m[2] < -1.0 and not p.truth().on_ground
