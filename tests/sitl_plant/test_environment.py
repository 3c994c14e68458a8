"""Wind, disturbance steps and turbulence."""
import pytest

from sitl_plant import airframes
from sitl_plant.environment.wind import Wind, parse_steps
from quadsitl_common.esc import volts_to_pulse_us
from sitl_plant.plant import InitialState, Plant

HOVER = volts_to_pulse_us(2.852)


def hover_for(p, seconds):
    for _ in range(round(seconds * 400)):
        p.advance([HOVER] * 4)


def test_seed_000_step_disturbance_accelerates_north():
    af = airframes.load("savs", {"body.drag_n_s_m": 0.0})
    wind = Wind(disturbance_steps=parse_steps("1:0.5,0,0", "disturbance"))
    p = Plant(af, sensor_noise=False, motor_lag=False, wind=wind,
              initial=InitialState(pos_ned_m=(0, 0, -10)))
    hover_for(p, 1.0)
    assert p.truth().vel_ned_m_s[0] == pytest.approx(0.0, abs=1e-9)
    hover_for(p, 2.0)
    assert p.truth().vel_ned_m_s[0] == pytest.approx(1.0, rel=1e-3)
    s = p.sample()
    assert s.accel_frd_m_s2[0] == pytest.approx(0.5, abs=0.05)   # the accelerometer feels it


def test_wind_pushes_through_drag_and_steps_on_schedule():
    wind = Wind(constant_ned_m_s=(0.0, 2.0, 0.0), steps=parse_steps("2:0,-4,0", "wind"))
    p = Plant("savs", sensor_noise=False, motor_lag=False, wind=wind,
              initial=InitialState(pos_ned_m=(0, 0, -10)))
    hover_for(p, 1.0)
    assert p.truth().vel_ned_m_s[1] > 0.1
    hover_for(p, 40.0)               # drag time constant m/kd = 5.4 s
    assert p.truth().vel_ned_m_s[1] == pytest.approx(-2.0, abs=0.05)   # drifts with the air


def test_turbulence_is_seeded():
    def run(seed):
        p = Plant("savs", sensor_noise=False, seed=seed, wind=Wind(turbulence_sigma_m_s=1.0),
                  initial=InitialState(pos_ned_m=(0, 0, -10)))
        hover_for(p, 2.0)
        return p.truth().pos_ned_m
    assert run(1) == run(1)
    assert run(1) != run(2)


def test_bad_steps_are_refused_with_the_expected_form():
    with pytest.raises(ValueError, match="expected TIME_S:N,E,D"):
        parse_steps("5:0.5,0", "disturbance")
