"""The gain table codec and its place in the EEPROM."""
import dataclasses
import zlib

import numpy as np
import pytest

from firmware_py.storage.eeprom import AreaTooSmall
from firmware_py.storage.gains import (GainEntry, GainTableError, check_fits, decode_table,
                                       encode_table, load_table, store_table, table_bytes)

from .helpers import boot, hover_entry


def att_entry():
    return GainEntry("batz_kleinman", "att6", np.zeros(6), np.full(4, 2.852),
                     np.arange(24.0).reshape(4, 6) / 7.0)


def test_a_gain_table_round_trips_exactly_in_float32():
    entries = [hover_entry(1), att_entry()]
    back = decode_table(encode_table(entries))
    assert len(back) == 2
    for e, b in zip(entries, back):
        assert (b.method, b.states) == (e.method, e.states)
        assert b.K.shape == e.K.shape and b.K.dtype == np.float32
        np.testing.assert_array_equal(b.x_eq, e.x_eq.astype(np.float32))
        np.testing.assert_array_equal(b.u_eq, e.u_eq.astype(np.float32))
        np.testing.assert_array_equal(b.K, e.K.astype(np.float32))
    assert encode_table(back) == encode_table(entries)       # stable under re-encoding


def test_decoded_gains_cannot_be_changed_by_accident():
    back = decode_table(encode_table([hover_entry()]))[0]
    with pytest.raises(ValueError):
        back.K[0, 0] = 1.0


def test_an_empty_table_is_valid():
    assert decode_table(encode_table([])) == []


@pytest.mark.parametrize("where", [0, 3, 40, 200, -1])
def test_a_corrupted_table_raises_a_clear_error(where):
    data = bytearray(encode_table([hover_entry()]))
    data[where] ^= 0x10
    with pytest.raises(GainTableError, match="CRC"):
        decode_table(bytes(data))


def test_a_table_whose_shapes_disagree_with_its_states_is_refused_even_with_a_good_crc():
    data = bytearray(encode_table([hover_entry()])[:-4])
    data[4 + 16 + 8] = 6                                     # n: 12 -> 6 for a "full12" entry
    data += zlib.crc32(bytes(data)).to_bytes(4, "little")
    with pytest.raises(GainTableError, match="full12"):
        decode_table(bytes(data))


def test_a_truncated_table_raises_a_clear_error():
    data = encode_table([hover_entry()])
    for n in (0, 5, len(data) - 1):
        with pytest.raises(GainTableError):
            decode_table(data[:n])


@pytest.mark.parametrize("change, words", [
    (dict(K=np.zeros((4, 11))), "K has shape"),
    (dict(x_eq=np.zeros(6)), "x_eq has shape"),
    (dict(states="full13"), "unknown states tag"),
    (dict(method="a_method_name_too_long"), "method"),
    (dict(K=np.full((4, 12), np.nan)), "non-finite"),
    (dict(u_eq=np.full(4, 1e39)), "non-finite"),
])
def test_an_inconsistent_entry_is_refused_before_it_reaches_the_eeprom(change, words):
    bad = dataclasses.replace(hover_entry(), **change)
    with pytest.raises(GainTableError, match=words):
        encode_table([bad])


def test_one_hover_table_fits_the_mega2560_and_reads_back_after_reboot(tmp_path):
    path = tmp_path / "eeprom.bin"
    _, ee, _ = boot(path)
    entries = [hover_entry()]
    assert store_table(ee, entries) == table_bytes(entries) <= ee.capacity("gains")
    _, ee, report = boot(path)
    assert report.areas["gains"] == "ok"
    back = load_table(ee)
    np.testing.assert_array_equal(back[0].K, entries[0].K.astype(np.float32))


def test_eight_hover_references_are_refused_on_the_mega2560_naming_both_sizes(tmp_path):
    _, ee, _ = boot(tmp_path / "eeprom.bin")
    store_table(ee, [hover_entry()])
    eight = [hover_entry(seed) for seed in range(8)]
    needed, free = table_bytes(eight), ee.capacity("gains")
    with pytest.raises(AreaTooSmall) as err:
        store_table(ee, eight)
    assert str(err.value) == (f"gain table needs {needed} bytes, the mega2560 gains area has "
                              f"{free} bytes free")
    assert len(load_table(ee)) == 1                            # the stored table is kept


def test_the_pixhawk_holds_eight_hover_references(tmp_path):
    _, ee, _ = boot(tmp_path / "eeprom.bin", "pixhawk")
    eight = [hover_entry(seed) for seed in range(8)]
    store_table(ee, eight)
    assert len(load_table(boot(tmp_path / "eeprom.bin", "pixhawk")[1])) == 8


def test_check_fits_reports_the_size_a_planning_tool_needs():
    entries = [hover_entry(), att_entry()]
    assert check_fits(entries, 10_000) == len(encode_table(entries))
    with pytest.raises(AreaTooSmall, match="needs"):
        check_fits(entries, 100, "mega2560")


def test_an_empty_gains_area_loads_as_none(tmp_path):
    assert load_table(boot(tmp_path / "eeprom.bin")[1]) is None
