"""Parameters: the table, range checks, and only non-default values in the EEPROM."""
import dataclasses
import math

import numpy as np
import pytest

from firmware_py.hal.storage import PowerCut
from firmware_py.model import DEFAULT_MODEL
from firmware_py.storage.eeprom import AreaTooSmall
from firmware_py.storage.param_table import (INT32, MAV_PARAM_TYPE, NEXT_KEY, REAL32,
                                             RETIRED_KEYS, TABLE, validate_table)
from firmware_py.storage.params import ParamStore, encode_values, to_float32

from .helpers import boot, raise_power_cut


def store_at(path, board="mega2560", **storage_kw):
    storage, ee, report = boot(path, board, **storage_kw)
    params = ParamStore(TABLE, ee)
    return params, params.load(), report


def test_the_table_is_valid_and_every_name_fits_mavlink():
    validate_table(TABLE)
    assert all(len(p.name) <= 16 for p in TABLE)
    assert max(p.key for p in TABLE) < NEXT_KEY


def test_a_reused_key_or_a_default_out_of_range_is_refused_at_start_up():
    dup = TABLE + (dataclasses.replace(TABLE[0], name="VEH_MASS2"),)
    with pytest.raises(ValueError, match="key"):
        validate_table(dup)
    bad = (dataclasses.replace(TABLE[0], default=100.0),) + TABLE[1:]
    with pytest.raises(ValueError, match="outside"):
        validate_table(bad)
    with pytest.raises(ValueError, match="retired"):
        validate_table(TABLE, retired=frozenset({TABLE[3].key}))


def test_vehicle_defaults_are_the_default_airframe(tmp_path):
    params, _, _ = store_at(tmp_path / "eeprom.bin")
    assert params.get("VEH_MASS") == to_float32(DEFAULT_MODEL.mass_kg)
    assert (params.get("VEH_IXX"), params.get("VEH_IYY"), params.get("VEH_IZZ")) == tuple(
        to_float32(i) for i in DEFAULT_MODEL.inertia_kg_m2)
    assert params.get("VEH_ARM") == to_float32(DEFAULT_MODEL.arm_m)
    assert params.get("VEH_KMF") == to_float32(DEFAULT_MODEL.k_mf_m)
    assert [params.get(f"MOT_C{i}") for i in range(1, 5)] == [to_float32(0.398)] * 4
    assert [params.get(f"MOT_V0{i}") for i in range(1, 5)] == [1.0] * 4


def test_a_parameter_set_survives_a_reopen_of_the_same_file(tmp_path):
    path = tmp_path / "eeprom.bin"
    params, _, _ = store_at(path)
    assert params.set("MIS_TAKEOFF_ALT", 5.0) == (True, "")
    assert params.set("SCHED_LOOP_RATE", 250) == (True, "")
    params.save()
    params, report, _ = store_at(path)
    assert params.get("MIS_TAKEOFF_ALT") == 5.0
    assert params.get("SCHED_LOOP_RATE") == 250 and isinstance(params.get("SCHED_LOOP_RATE"), int)
    assert report.source == "eeprom"
    assert set(report.loaded) == {"MIS_TAKEOFF_ALT", "SCHED_LOOP_RATE"}


def test_a_set_without_save_is_lost_on_reboot(tmp_path):
    path = tmp_path / "eeprom.bin"
    params, _, _ = store_at(path)
    params.set("RTL_RETURN_ALT", 50.0)
    assert store_at(path)[0].get("RTL_RETURN_ALT") == 30.0


def test_only_non_default_values_take_space(tmp_path):
    params, _, _ = store_at(tmp_path / "eeprom.bin")
    assert params.save() == 2                               # just the record count
    params.set("NAV_ACC_RAD", 3.0)
    params.set("BAT_N_CELLS", 4)
    assert params.save() == 2 + 2 * 7
    params.set("NAV_ACC_RAD", 2.0)                          # back to its default: frees its record
    assert params.save() == 2 + 7
    assert len(params.eeprom.read_area("params")) == 2 + 7


def change(params, rows):
    for p in rows:
        other = p.max if p.default != p.max else p.min
        assert params.set(p.name, other)[0], p.name


CHANGEABLE = [p for p in TABLE if p.min != p.max]              # SYS_AUTOSTART is fixed


def test_every_parameter_changed_at_once_fits_the_pixhawk(tmp_path):
    params, _, _ = store_at(tmp_path / "eeprom.bin", "pixhawk")
    change(params, CHANGEABLE)
    needed = params.save()
    assert needed == 2 + 7 * len(CHANGEABLE) <= params.eeprom.capacity("params") == 944
    assert all(not store_at(tmp_path / "eeprom.bin", "pixhawk")[0].is_default(p.name)
               for p in CHANGEABLE)


def test_the_mega2560_holds_43_non_default_parameters_and_refuses_the_44th(tmp_path):
    # Layout 2 gave the gain table 192 bytes of the params area: 43 of the changeable
    # parameters can differ from their defaults at once, not all of them.
    path = tmp_path / "eeprom.bin"
    params, _, _ = store_at(path)
    assert params.eeprom.capacity("params") == 304 and len(CHANGEABLE) > 44
    change(params, CHANGEABLE[:43])
    assert params.save() == 2 + 7 * 43 == 303
    change(params, CHANGEABLE[43:44])
    with pytest.raises(AreaTooSmall, match="parameter set needs 310 bytes, the mega2560 params "
                                           "area has 304 bytes free"):
        params.save()
    again, _, _ = store_at(path)
    assert [again.is_default(p.name) for p in CHANGEABLE[:44]] == [False] * 43 + [True]


def test_an_out_of_range_value_is_refused_and_the_old_value_kept(tmp_path):
    params, _, _ = store_at(tmp_path / "eeprom.bin")
    params.set("VEH_MASS", 0.7)
    ok, reason = params.set("VEH_MASS", -1.0)
    assert not ok and "minimum" in reason and "kg" in reason
    ok, reason = params.set("MAV_SYS_ID", 251)
    assert not ok and "maximum 250" in reason
    assert params.get("VEH_MASS") == to_float32(0.7)
    assert params.get("MAV_SYS_ID") == 1


@pytest.mark.parametrize("name, value, words", [
    ("VEH_MASS", math.nan, "finite"),
    ("VEH_MASS", math.inf, "finite"),
    ("VEH_MASS", "0.6", "number"),
    ("VEH_MASS", None, "number"),
    ("CTRL_TYPE", True, "number"),
    ("SCHED_LOOP_RATE", 400.5, "integer"),
    ("SCHED_LOOP_RATE", 400.0, "integer"),
    ("VEH_MASS", 1e40, "maximum"),
])
def test_non_finite_and_wrongly_typed_values_are_refused(tmp_path, name, value, words):
    params, _, _ = store_at(tmp_path / "eeprom.bin")
    before = params.get(name)
    ok, reason = params.set(name, value)
    assert not ok and words in reason
    assert params.get(name) == before


def test_an_unknown_name_is_refused():
    params = ParamStore(TABLE, boot_memory())
    assert params.set("NO_SUCH_PARAM", 1.0) == (False, "unknown parameter 'NO_SUCH_PARAM'")
    with pytest.raises(KeyError):
        params.get("NO_SUCH_PARAM")


def test_real32_values_read_back_as_the_float32_mavlink_carries(tmp_path):
    path = tmp_path / "eeprom.bin"
    params, _, _ = store_at(path)
    params.set("ISMC_PHI", 0.1 + 1e-9)
    assert params.get("ISMC_PHI") == float(np.float32(0.1 + 1e-9))
    ok, _ = params.set("LQR_MAX_VOLT", 5.0)                # on the bound: accepted
    assert ok
    assert params.set("ISMC_PHI", np.float32(0.3))[0]
    assert params.set("VEH_MASS", 1)[0] and params.get("VEH_MASS") == 1.0
    assert params.set("BAT_N_CELLS", np.int64(6))[0] and params.get("BAT_N_CELLS") == 6
    params.save()
    assert store_at(path)[0].get("ISMC_PHI") == float(np.float32(0.3))


def test_index_name_and_count_agree(tmp_path):
    params, _, _ = store_at(tmp_path / "eeprom.bin")
    assert params.count == len(TABLE) == len(params.names())
    for i, name in enumerate(params.names()):
        row, value = params.by_index(i)
        assert row.name == name and params.index_of(name) == i and value == params.get(name)
        assert MAV_PARAM_TYPE[row.type] in (6, 9)
    with pytest.raises(IndexError):
        params.by_index(params.count)


def test_reset_to_defaults_then_save_empties_the_area(tmp_path):
    path = tmp_path / "eeprom.bin"
    params, _, _ = store_at(path)
    params.set("MPC_XY_VEL_MAX", 10.0)
    params.save()
    params.reset_to_defaults()
    assert params.get("MPC_XY_VEL_MAX") == 4.0
    assert params.save() == 2
    assert store_at(path)[0].get("MPC_XY_VEL_MAX") == 4.0


def test_saving_unchanged_values_writes_nothing(tmp_path):
    storage, ee, _ = boot(tmp_path / "eeprom.bin")
    params = ParamStore(TABLE, ee)
    params.set("COM_DL_LOSS_T", 20)
    params.save()
    wear = storage.wear()
    params.save()
    assert storage.wear() == wear


def test_unknown_keys_and_now_invalid_values_in_the_image_are_ignored_and_reported(tmp_path):
    path = tmp_path / "eeprom.bin"
    _, ee, _ = boot(path)
    key = {p.name: p.key for p in TABLE}
    ee.write_area("params", encode_values([
        (key["RTL_RETURN_ALT"], REAL32, 42.0),
        (999, REAL32, 1.0),                                 # from a newer firmware
        (key["MAV_SYS_ID"], INT32, 900),                    # outside today's range
        (key["VEH_MASS"], INT32, 1),                        # stored with another type
    ]))
    params, report, _ = store_at(path)
    assert params.get("RTL_RETURN_ALT") == 42.0
    assert report.loaded == ("RTL_RETURN_ALT",)
    assert report.unknown_keys == (999,)
    assert {name for name, _ in report.rejected} == {"MAV_SYS_ID", "VEH_MASS"}
    assert params.get("MAV_SYS_ID") == 1 and params.get("VEH_MASS") == to_float32(0.54)


def test_too_many_values_for_the_area_are_refused_and_the_stored_copy_kept(tmp_path):
    # A table bigger than today's: 80 changed values need 562 bytes, the mega2560 has 304.
    keys = [k for k in range(1, 100) if k not in RETIRED_KEYS][:80]
    big = tuple(dataclasses.replace(TABLE[0], name=f"TEST_P{k}", key=k) for k in keys)
    _, ee, _ = boot(tmp_path / "eeprom.bin")
    params = ParamStore(big, ee)
    params.set("TEST_P1", 0.6)
    params.save()
    for p in big:
        params.set(p.name, 0.7)
    with pytest.raises(AreaTooSmall, match="parameter set needs 562 bytes, the mega2560 params "
                                           "area has 304 bytes free"):
        params.save()
    again = ParamStore(big, boot(tmp_path / "eeprom.bin")[1])
    again.load()
    assert again.get("TEST_P1") == to_float32(0.6) and again.is_default("TEST_P2")


@pytest.mark.parametrize("mode", ["first save", "later save"])
def test_a_save_cut_off_at_any_byte_reopens_to_the_old_or_the_new_values(tmp_path, mode):
    good = tmp_path / "good.bin"
    params, _, _ = store_at(good)
    old = {"MIS_TAKEOFF_ALT": 2.5, "SCHED_LOOP_RATE": 400}   # defaults
    if mode == "later save":
        old = {"MIS_TAKEOFF_ALT": 4.0, "SCHED_LOOP_RATE": 200}
        for _ in range(2):                                   # both copies in use
            for name, value in old.items():
                params.set(name, value)
            params.save()
    new = {"MIS_TAKEOFF_ALT": 7.5, "SCHED_LOOP_RATE": 500, "BAT_N_CELLS": 4}
    seen = []
    for cut in range(0, 64 + 1):
        path = tmp_path / f"cut{cut}.bin"
        path.write_bytes(good.read_bytes())
        params, _, _ = store_at(path, fault_after_bytes=cut, on_fault=raise_power_cut)
        for name, value in new.items():
            params.set(name, value)
        try:
            params.save()
        except PowerCut:
            pass
        params, report, _ = store_at(path)
        got = {name: params.get(name) for name in new}
        expected_old = {name: old.get(name, params.row(name).default) for name in new}
        assert got in (expected_old, new), f"cut after {cut} bytes: {got}"
        assert not report.rejected and not report.unknown_keys
        seen.append(got == new)
    assert not seen[0] and seen[-1]                          # both outcomes were covered


def test_a_corrupt_params_area_starts_on_defaults_and_the_gain_table_survives(tmp_path):
    path = tmp_path / "eeprom.bin"
    params, _, _ = store_at(path)
    params.set("VEH_MASS", 0.9)
    params.save()
    params.eeprom.write_area("gains", b"gain table bytes")
    image = bytearray(path.read_bytes())
    for off in params.eeprom.areas["params"].slots:
        image[off:off + 32] = bytes(32)
    path.write_bytes(bytes(image))
    params, report, mounted = store_at(path)
    assert mounted.bad_areas == ["params"]
    assert report.source == "defaults"
    assert params.get("VEH_MASS") == to_float32(0.54)
    assert params.eeprom.read_area("gains") == b"gain table bytes"


def test_a_foreign_file_is_reported_and_the_vehicle_starts_on_defaults(tmp_path):
    path = tmp_path / "eeprom.bin"
    path.write_bytes(b"APM EEPROM" + bytes(4096 - 10))
    params, report, mounted = store_at(path)
    assert mounted.image == "foreign" and mounted.set_aside_to.exists()
    assert report.source == "defaults"
    assert all(params.is_default(n) for n in params.names())
    params.set("VEH_MASS", 0.6)
    params.save()                                            # the fresh image is usable
    assert store_at(path)[0].get("VEH_MASS") == to_float32(0.6)


def boot_memory():
    from firmware_py.hal.storage import MemoryStorage
    from firmware_py.storage.eeprom import Eeprom
    storage = MemoryStorage(4096)
    ee = Eeprom(storage, "mega2560")
    ee.mount(storage.set_aside)
    return ee


def test_a_boot_default_follows_the_instance_and_a_users_value_wins(tmp_path):
    params, _, _ = store_at(tmp_path / "eeprom.bin")
    params.set_default("MAV_SYS_ID", 67)                # instance 66, as PX4 SITL sets it
    assert params.get("MAV_SYS_ID") == 67 and params.is_default("MAV_SYS_ID")
    params.set("MAV_SYS_ID", 5)
    params.set_default("MAV_SYS_ID", 68)
    assert params.get("MAV_SYS_ID") == 5                 # a chosen id is kept
    params.reset_to_defaults()
    assert params.get("MAV_SYS_ID") == 68
    with pytest.raises(ValueError, match="maximum 250"):
        params.set_default("MAV_SYS_ID", 300)
