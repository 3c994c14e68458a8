"""The estimator's rooms on their own: the GPS delay line, the origin, the barometer and GPS channels."""
import pytest

from firmware_py.estimation import Estimator, EstimatorConfig
from firmware_py.estimation.baro import BaroChannel
from firmware_py.estimation.design import pressure_altitude_m
from firmware_py.estimation.gps import GpsChannel
from firmware_py.estimation.nav import DelayLine, NavState
from firmware_py.estimation.origin import NedOrigin
from firmware_py.messages import GpsSample
from firmware_py.model import DEFAULT_MODEL


@pytest.fixture(scope="module")
def gains():
    return Estimator(DEFAULT_MODEL, EstimatorConfig(), 400.0).gains


def test_without_delay_the_line_gives_the_current_state():
    nav = NavState(pn=1.0, vd=-2.0)
    assert DelayLine(0).delayed(nav) == (1.0, 0.0, 0.0, 0.0, 0.0, -2.0)


def test_the_line_gives_the_state_of_delay_ticks_ago_with_later_corrections_applied():
    line, nav = DelayLine(2), NavState()
    for pn in (1.0, 2.0, 3.0):
        nav.pn = pn
        line.push(nav)
    line.corr[0] += 0.5              # a correction made after those ticks
    assert line.delayed(nav)[0] == 2.0 + 0.5


def test_the_origin_altitude_takes_the_start_up_gains_then_the_last():
    o = NedOrigin((-15.0, -47.0, 1000.0))
    for _ in range(3):
        o.refine_alt(1.0, (0.5, 0.25))
    assert o.alt_fixes == 3 and o.lla[2] == 1000.0 - 0.5 - 0.25 - 0.25
    assert o.alt_correction_m == -1.0


def test_the_first_pressure_sample_keeps_z_where_it_was(gains):
    baro, nav = BaroChannel(gains), NavState(pd=-3.0)
    corr = [0.0] * 6
    baro.update(90_000.0, 1000, False, nav, corr)
    assert baro.ref_m == pressure_altitude_m(90_000.0) - 3.0
    assert nav.pd == -3.0 and corr == [0.0] * 6 and baro.fresh(1000)


def fix(lat_deg, lon_deg=-47.8828, time_us=0):
    return GpsSample(time_us, lat_deg, lon_deg, 1172.0, (0.0, 0.0, 0.0), 3, 0.5, 0.8, 12)


def test_the_first_fix_sets_the_origin_and_a_far_one_is_refused(gains):
    gps, nav, line, origin = GpsChannel(gains, EstimatorConfig()), NavState(), DelayLine(0), NedOrigin()
    baro = BaroChannel(gains)
    gps.update(fix(-15.7939), 0, nav, line, origin, baro)
    assert origin.lla == (-15.7939, -47.8828, 1172.0) and gps.aided(0)
    gps.update(fix(-15.7839), 100_000, nav, line, origin, baro)          # 1.1 km north
    assert gps.rejected == 1 and gps.pos_test_ratio > 1.0 and nav.pn == 0.0
