"""3S LiPo packs: discharge, sag, cutoff, one shared pack or one per motor."""
import pytest

from sitl_plant import airframes
from sitl_plant.battery import LipoPack, cell_ocv_v
from sitl_plant.plant import InitialState, Plant


def test_cell_curve_ends_at_the_cutoff():
    assert cell_ocv_v(1.0) == 4.2
    assert cell_ocv_v(0.0) == 3.3
    assert cell_ocv_v(0.5) == pytest.approx(3.84)


def test_pack_discharges_by_the_current_drawn_and_sags_under_load():
    pack = LipoPack(3, 2200, 0.045, 3.3)
    rest = pack.voltage_v
    pack.draw(100.0, 1.0)
    assert pack.voltage_v < rest
    assert pack.current_a * pack.voltage_v == pytest.approx(100.0, rel=1e-3)
    amp_s = pack.current_a
    for _ in range(500):
        pack.draw(100.0, 1.0)
        amp_s += pack.current_a
    assert pack.consumed_mah == pytest.approx(amp_s / 3.6)
    assert pack.soc == pytest.approx(1.0 - amp_s / (2200 * 3.6))
    assert pack.soc < 0.6 and pack.voltage_v < rest - 0.5
    for _ in range(2000):
        pack.draw(100.0, 1.0)
    assert pack.empty and pack.current_a == 0.0 and pack.soc == 0.0


def test_hover_current_and_endurance_are_plausible():
    p = Plant("savs", sensor_noise=False, initial=InitialState(pos_ned_m=(0, 0, -10)))
    for _ in range(400):
        p.advance([1463] * 4)
    b = p.batteries()[0]
    assert 2.0 < b.current_a < 8.0           # about 1 A per motor + avionics
    endurance_min = 2200 / 1000 / b.current_a * 60
    assert 10 < endurance_min < 60


def test_an_empty_pack_stops_its_motors():
    af = airframes.load("savs", {"battery.initial_soc": 0.0})
    p = Plant(af, sensor_noise=False)
    for _ in range(400):
        p.advance([1800] * 4)
    assert p.truth().on_ground and p.truth().thrust_n == (0.0, 0.0, 0.0, 0.0)


def test_one_pack_per_motor_layout():
    af = airframes.load("savs", {"battery.layout": "per_motor", "battery.initial_soc": 0.3})
    p = Plant(af, sensor_noise=False)
    p.packs[2].soc = 0.0                     # seed 001 sec. 6.2.6: a weak pack on motor 3
    for _ in range(200):
        p.advance([1800] * 4)
    assert len(p.batteries()) == 4
    assert p.truth().thrust_n[2] == 0.0 and p.truth().thrust_n[0] > 0.0


def test_sag_reduces_thrust_available():
    full = Plant("savs", sensor_noise=False, motor_lag=False, initial=InitialState(pos_ned_m=(0, 0, -5)))
    af = airframes.load("savs", {"battery.initial_soc": 0.05})
    low = Plant(af, sensor_noise=False, motor_lag=False, initial=InitialState(pos_ned_m=(0, 0, -5)))
    for p in (full, low):
        for _ in range(10):
            p.advance([2000] * 4)
    assert low.truth().thrust_n[0] < 0.95 * full.truth().thrust_n[0]
