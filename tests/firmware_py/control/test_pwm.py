"""Volts -> pulse width, seed 001 eq. 6.62, with the PWM_* parameter limits."""
import math

import pytest

from firmware_py.control.pwm import PwmMapper
from quadsitl_common.esc import pulse_us_to_volts, volts_to_pulse_us


@pytest.mark.parametrize("volts, pulse", [(-1.0, 1000.0), (0.0, 1000.0), (0.5, 1000.0), (1.0, 1000.0),
                                          (1.2, 1050.0), (2.852, 1463.0), (4.0, 1750.0), (5.0, 2000.0),
                                          (7.0, 2000.0), (math.nan, 1000.0)])
def test_eq_6_62(volts, pulse):
    assert volts_to_pulse_us(volts) == pytest.approx(pulse)


def test_the_plant_esc_reads_back_the_same_voltage():
    for v in (1.5, 2.852, 3.3, 5.0):
        assert pulse_us_to_volts(volts_to_pulse_us(v)) == pytest.approx(v)


def test_parameter_limits_clamp_the_pulse():
    m = PwmMapper(pwm_min_us=1100.0, pwm_max_us=1900.0)
    assert m((0.0, 2.852, 4.8, 5.0), armed=True) == pytest.approx((1100.0, 1463.0, 1900.0, 1900.0))


def test_disarmed_gives_pwm_disarmed_whatever_the_volts():
    assert PwmMapper()((3.0, 4.0, 5.0, 2.0), armed=False) == (1000.0,) * 4
    assert PwmMapper(pwm_disarmed_us=0.0)((3.0,) * 4, armed=False) == (0.0,) * 4


def test_inconsistent_limits_are_refused():
    with pytest.raises(ValueError):
        PwmMapper(pwm_min_us=1500.0, pwm_max_us=1400.0)
    with pytest.raises(ValueError):
        PwmMapper(pwm_max_us=math.inf)
