"""The seams of gcs/views.py: the fakes the GCS specs run on and the real rooms both implement
every member of the Protocols, so a spec that passes on a fake says something of the firmware."""
import pytest

from firmware_py.gcs.views import CommanderView, ParamStoreView, VehicleView
from firmware_py.navigation.commander import Commander
from tests.firmware_py.gcs.fakes import FakeCommander, FakeView, param_store


def members(proto) -> set[str]:
    """What a class must have to implement `proto`: its annotated attributes, methods, properties."""
    names = set(proto.__annotations__)
    names |= {n for n, v in vars(proto).items() if not n.startswith("_") and (callable(v) or isinstance(v, property))}
    return names


def missing(obj, proto) -> list[str]:
    return sorted(n for n in members(proto) if not hasattr(obj, n))


def test_the_protocols_name_what_the_services_read():
    assert {"arm", "set_mode", "home_geodetic", "camera_triggers", "prearm_failure"} <= members(CommanderView)
    assert {"estimate", "attitude_target", "estimator_test_ratios", "truth"} <= members(VehicleView)
    assert {"by_index", "save", "eeprom"} <= members(ParamStoreView)


@pytest.mark.parametrize("fake, proto", [(FakeCommander(), CommanderView), (FakeView(), VehicleView),
                                         (param_store(), ParamStoreView)])
def test_the_fakes_implement_the_protocols_fully(fake, proto):
    assert missing(fake, proto) == []


def test_the_commander_implements_the_commander_view():
    assert missing(Commander(param_store(), lambda severity, text: None), CommanderView) == []


def test_the_vehicle_implements_the_vehicle_view():
    from firmware_py import boot
    from firmware_py.hal import Hal
    from firmware_py.hal.sitl import MonotonicTimer
    from firmware_py.vehicle import Vehicle
    params = param_store()
    model = boot.vehicle_model(params)
    gains = boot.GainTable(boot.default_gain_table(params, model, 400))
    vehicle = Vehicle(Hal(clock=None, storage=None, sensors=None, pwm=None, links=[]), params=params,
                      estimator=None, controller_factory=lambda: boot.build_controller(params, model, gains),
                      pwm_mapper=boot.build_pwm(params), commander=Commander(params, lambda *a: None),
                      loop_rate_hz=400, timer=MonotonicTimer())
    assert missing(vehicle, VehicleView) == []
