"""Boot: defaults fly, the default gain table is the designed one, bad storage never stops a boot."""
import numpy as np

from firmware_py import boot
import pytest

from firmware_py.control.design.table import Maxima, design_table
from firmware_py.control.ismc import Ismc
from firmware_py.control.scheduled import ScheduledStateFeedback
from firmware_py.hal.storage import MemoryStorage
from firmware_py.model import DEFAULT_MODEL
from firmware_py.storage.boards import BOARDS


def booted(size=16384, board="pixhawk"):
    said = []
    st = MemoryStorage(size)
    eeprom = boot.mount_storage(st, BOARDS[board], st.set_aside, said.append)
    params = boot.load_params(eeprom, said.append)
    return st, eeprom, params, said


def test_parameter_defaults_give_the_library_default_lqi_at_the_loop_period():
    _, eeprom, params, _ = booted()
    model = boot.vehicle_model(params)
    table = boot.default_gain_table(params, model, 400)
    ref = design_table("full12", "lqi", ["hover"], DEFAULT_MODEL, dt=1 / 400, maxima=Maxima())[0].entry
    assert len(table) == 1 and table[0].model == "full12i" and table[0].method == "lqi"
    assert np.allclose(table[0].K, ref.K, rtol=1e-5, atol=1e-6)
    assert np.allclose(table[0].u_eq, DEFAULT_MODEL.hover_volts(), atol=1e-6)


def test_the_lqr_max_parameters_are_physical_maxima_of_the_default_design():
    _, eeprom, params, _ = booted()
    model = boot.vehicle_model(params)
    soft = boot.default_gain_table(params, model, 400)[0].K
    assert params.set("LQR_MAX_POS", 1.0)[0]             # a larger allowed position error
    loose = boot.default_gain_table(params, model, 400)[0].K
    assert abs(loose[0, 0]) < abs(soft[0, 0])           # asks less per metre


def test_a_table_the_loop_cannot_fly_is_refused_with_the_reason():
    model = DEFAULT_MODEL
    seed_lqr = [t.entry for t in design_table("attitude6", "lqr", ["hover"], model)]
    full = [t.entry for t in design_table("full12", "dlqr", ["hover"], model)]
    assert "no full12" in boot.validate_gain_table(seed_lqr, model, 400)
    why = boot.validate_gain_table(full + seed_lqr, model, 400)
    assert why.startswith("entry 1 (lqr attitude6) is unstable at 400 Hz")
    assert boot.validate_gain_table(full, model, 400) is None


def test_a_wiped_eeprom_designs_stores_and_then_reloads_the_gain_table():
    st, eeprom, params, said = booted()
    model = boot.vehicle_model(params)
    first = boot.load_gains(eeprom, params, model, said.append).entries
    assert any("designed the default" in s for s in said)
    st2 = st.reboot()
    eeprom2 = boot.mount_storage(st2, BOARDS["pixhawk"], st2.set_aside, said.append)
    said.clear()
    again = boot.load_gains(eeprom2, boot.load_params(eeprom2, said.append), model, said.append).entries
    assert not said                               # nothing to report: read back as stored
    assert np.array_equal(np.asarray(again[0].K), np.asarray(first[0].K, dtype=np.float32))


def test_controller_choice_follows_ctrl_type():
    _, eeprom, params, _ = booted()
    model = boot.vehicle_model(params)
    gains = boot.GainTable(boot.default_gain_table(params, model, 400))
    assert isinstance(boot.build_controller(params, model, gains), ScheduledStateFeedback)
    assert params.set("CTRL_TYPE", 1)[0]
    assert isinstance(boot.build_controller(params, model, gains), Ismc)


def test_mega2560_boots_with_its_own_size_and_a_slower_loop():
    _, eeprom, params, said = booted(4096, "mega2560")
    assert BOARDS["mega2560"].default_loop_hz == 200
    model = boot.vehicle_model(params)
    table = boot.load_gains(eeprom, params, model, said.append, 200)
    assert table.entries and any("stored it" in s for s in said)      # one hover table fits 4 KiB


def test_a_loop_rate_that_a_task_rate_does_not_divide_is_refused_at_start_up():
    from firmware_py.hal import Hal
    from firmware_py.hal.sitl import MonotonicTimer
    from firmware_py.navigation.commander import Commander
    from firmware_py.scheduler import SchedulerError
    from firmware_py.vehicle import Vehicle
    _, eeprom, params, _ = booted()
    model = boot.vehicle_model(params)
    gains = boot.GainTable(boot.default_gain_table(params, model, 400))
    hal = Hal(clock=None, storage=None, sensors=None, pwm=None, links=[])
    with pytest.raises(SchedulerError, match="battery: rate 10 Hz does not divide the loop rate 333 Hz"):
        Vehicle(hal, params=params, estimator=None,
                controller_factory=lambda: boot.build_controller(params, model, gains),
                pwm_mapper=boot.build_pwm(params), commander=Commander(params, lambda *a: None),
                loop_rate_hz=333, timer=MonotonicTimer())


def test_a_vehicle_that_cannot_hover_boots_without_a_table_and_refuses_to_arm_saying_why():
    _, eeprom, params, said = booted()
    assert params.set("MOT_C1", 0.0398)[0]              # a dropped digit, inside the range
    model = boot.vehicle_model(params)
    gains = boot.load_gains(eeprom, params, model, said.append)
    assert gains.entries == [] and any("cannot be designed" in s for s in said)
    assert "no gain table" in boot.controller_problem(params, gains)
    assert params.set("CTRL_TYPE", 1)[0]
    assert boot.controller_problem(params, gains) is None          # the ISMC needs no table


def test_a_refused_stored_table_is_kept_in_the_eeprom_and_the_default_flown():
    from firmware_py.storage.gains import load_table
    _, eeprom, params, said = booted()
    model = boot.vehicle_model(params)
    first = boot.load_gains(eeprom, params, model, said.append).entries
    stored = load_table(eeprom)
    assert params.set("VEH_MASS", 1.2)[0]                # the stored u_eq no longer holds it
    said.clear()
    again = boot.load_gains(eeprom, params, boot.vehicle_model(params), said.append).entries
    assert any("stored table kept" in s for s in said)
    assert not np.array_equal(np.asarray(again[0].u_eq), np.asarray(first[0].u_eq))
    assert np.array_equal(np.asarray(load_table(eeprom)[0].K), np.asarray(stored[0].K))


def test_the_first_boot_flies_the_table_as_later_boots_read_it():
    _, eeprom, params, said = booted()
    model = boot.vehicle_model(params)
    first = boot.load_gains(eeprom, params, model, said.append).entries
    again = boot.load_gains(eeprom, params, model, said.append).entries
    assert np.array_equal(np.asarray(first[0].K), np.asarray(again[0].K))
