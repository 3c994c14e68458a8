"""Boot: defaults fly, the default gain table is the designed one, bad storage never stops a boot."""
import numpy as np

from firmware_py import boot
from firmware_py.control.lqr_design import design_hover_lqr
from firmware_py.control.ismc import Ismc
from firmware_py.control.state_feedback import StateFeedback
from firmware_py.hal.storage import MemoryStorage
from firmware_py.model import DEFAULT_MODEL


def booted(size=16384, board="pixhawk"):
    said = []
    st = MemoryStorage(size)
    eeprom = boot.mount_storage(st, boot.BOARDS[board], st.set_aside, said.append)
    params = boot.load_params(eeprom, said.append)
    return st, eeprom, params, said


def test_parameter_defaults_give_the_library_default_lqr():
    _, eeprom, params, _ = booted()
    model = boot.vehicle_model(params)
    table = boot.default_gain_table(params, model)
    ref = design_hover_lqr(DEFAULT_MODEL)
    assert np.allclose(table[0].K, ref.K, rtol=1e-5, atol=1e-6)
    assert np.allclose(table[0].u_eq, DEFAULT_MODEL.hover_volts(), atol=1e-6)


def test_a_wiped_eeprom_designs_stores_and_then_reloads_the_gain_table():
    st, eeprom, params, said = booted()
    model = boot.vehicle_model(params)
    first = boot.load_gains(eeprom, params, model, said.append)
    assert any("designed the default" in s for s in said)
    st2 = st.reboot()
    eeprom2 = boot.mount_storage(st2, boot.BOARDS["pixhawk"], st2.set_aside, said.append)
    said.clear()
    again = boot.load_gains(eeprom2, boot.load_params(eeprom2, said.append), model, said.append)
    assert not said                               # nothing to report: read back as stored
    assert np.array_equal(np.asarray(again[0].K), np.asarray(first[0].K, dtype=np.float32))


def test_controller_choice_follows_ctrl_type():
    _, eeprom, params, _ = booted()
    model = boot.vehicle_model(params)
    gains = boot.default_gain_table(params, model)
    assert isinstance(boot.build_controller(params, model, gains), StateFeedback)
    assert params.set("CTRL_TYPE", 1)[0]
    assert isinstance(boot.build_controller(params, model, gains), Ismc)


def test_mega2560_boots_with_its_own_size_and_a_slower_loop():
    _, eeprom, params, said = booted(4096, "mega2560")
    assert boot.BOARDS["mega2560"].default_loop_hz == 200
    model = boot.vehicle_model(params)
    table = boot.load_gains(eeprom, params, model, said.append)
    assert table and any("stored it" in s for s in said)      # one hover table fits 4 KiB


def test_a_loop_rate_that_a_task_rate_does_not_divide_is_refused_at_start_up():
    import pytest
    from firmware_py.hal import Hal
    from firmware_py.hal.sitl import MonotonicTimer
    from firmware_py.navigation.commander import Commander
    from firmware_py.scheduler import SchedulerError
    from firmware_py.vehicle import Vehicle
    _, eeprom, params, _ = booted()
    model = boot.vehicle_model(params)
    gains = boot.default_gain_table(params, model)
    hal = Hal(clock=None, storage=None, sensors=None, pwm=None, links=[])
    with pytest.raises(SchedulerError, match="battery: rate 10 Hz does not divide the loop rate 333 Hz"):
        Vehicle(hal, params=params, estimator=None,
                controller_factory=lambda: boot.build_controller(params, model, gains),
                pwm_mapper=boot.build_pwm(params), commander=Commander(params, lambda *a: None),
                loop_rate_hz=333, timer=MonotonicTimer())
