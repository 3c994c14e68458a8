"""The gain table codec (version 2) and its place in the EEPROM."""
import dataclasses
import itertools
import struct
import zlib

import numpy as np
import pytest

from firmware_py.control.design.entry import METHODS, MODELS
from firmware_py.storage.eeprom import AreaTooSmall
from firmware_py.storage.gains import (MODEL_CODES, TABLE_VERSION, GainTableError, check_fits,
                                       decode_table, encode_table, entry_bytes, load_table,
                                       store_table, table_bytes)
from firmware_py.storage.mission_store import EepromMissionStore
from firmware_py.storage.param_table import TABLE
from firmware_py.storage.params import ParamStore

from .helpers import assert_same_table, boot, hover_entry, mission, random_entry, seed_table


def reseal(body: bytes) -> bytes:
    """`body` with a correct CRC: reaches the checks behind the CRC."""
    return bytes(body) + zlib.crc32(bytes(body)).to_bytes(4, "little")


def one_per_model():
    return [random_entry(model, METHODS[i], seed=i, sched=(0, 2))
            for i, model in enumerate(MODELS)]


# -- sizes ---------------------------------------------------------------------------------
def test_entry_and_table_sizes():
    assert TABLE_VERSION == 2
    assert [entry_bytes(m) for m in ("attitude6", "full12", "full12i")] == [140, 260, 340]
    assert table_bytes([]) == len(encode_table([])) == 8
    entries = one_per_model()
    assert table_bytes(entries) == len(encode_table(entries)) == 8 + 140 + 260 + 340
    with pytest.raises(GainTableError, match="unknown model 'att6'"):
        entry_bytes("att6")


def test_the_model_codes_are_the_stored_ones():
    assert MODEL_CODES == {"attitude6": 1, "full12": 2, "full12i": 3}
    head = encode_table([random_entry("full12i", "lqi")])[4:6]
    assert head == bytes([METHODS.index("lqi") + 1, 3])


# -- round trips ---------------------------------------------------------------------------
@pytest.mark.parametrize("model, method", list(itertools.product(MODELS, METHODS)))
def test_every_model_and_method_round_trips_bit_exact_in_float32(model, method):
    n = len(MODELS[model])
    entry = random_entry(model, method, seed=n, sched=(n - 1, 0, 3))     # given unsorted
    data = encode_table([entry])
    assert len(data) == table_bytes([entry]) == 8 + entry_bytes(model)
    (back,) = decode_table(data)
    assert_same_table([back], [entry])
    assert back.sched == (0, 3, n - 1) and all(type(k) is int for k in back.sched)
    assert back.states == MODELS[model]
    assert encode_table([back]) == data                      # stable under re-encoding


def test_a_table_of_every_model_and_method_round_trips():
    entries = [random_entry(model, method, seed=i, sched=tuple(range(i % 4)))
               for i, (model, method) in enumerate(itertools.product(MODELS, METHODS))]
    back = decode_table(encode_table(entries))
    assert_same_table(back, entries)


def test_float32_values_at_the_edges_are_kept_exactly():
    f32 = np.finfo(np.float32)
    entry = random_entry("attitude6")
    K = np.array(entry.K)
    K.flat[:6] = [f32.max, -f32.max, f32.tiny, float(np.float32(1e-45)), -0.0, 0.1]
    (back,) = decode_table(encode_table([dataclasses.replace(entry, K=K)]))
    assert back.K.tobytes() == K.astype(np.float32).tobytes()
    assert np.signbit(back.K.flat[4])


def test_decoded_gains_cannot_be_changed_by_accident():
    back = decode_table(encode_table([hover_entry()]))[0]
    for a in (back.x_eq, back.u_eq, back.K):
        with pytest.raises(ValueError):
            a[0] = 1.0


def test_an_empty_table_is_valid():
    assert decode_table(encode_table([])) == []


# -- the seed's table on the mega2560 ------------------------------------------------------
def test_the_seed_table_is_1048_bytes():
    entries = seed_table()
    assert [tuple(e.x_eq[:3]) for e in entries] == [(0, 0, -1), (1, 0, -1), (1, 1, -1), (1, 1, -3)]
    data = encode_table(entries)
    assert len(data) == table_bytes(entries) == 4 + 4 * 260 + 4 == 1048
    assert_same_table(decode_table(data), entries)


def full_parameter_set(params):
    """Change as many parameters as the board's params area holds (43 on the mega2560)."""
    room = (params.eeprom.capacity("params") - 2) // 7
    changeable = [p for p in TABLE if p.min != p.max][:room]
    for p in changeable:
        assert params.set(p.name, p.max if p.default != p.max else p.min)[0], p.name
    return {p.name: params.get(p.name) for p in changeable}


def test_the_seed_table_fits_the_mega2560_beside_a_full_parameter_set_and_a_mission(tmp_path):
    path = tmp_path / "eeprom.bin"
    _, ee, _ = boot(path)
    params = ParamStore(TABLE, ee)
    values = full_parameter_set(params)
    assert len(values) == 43
    assert params.save() == 2 + 7 * 43 <= ee.capacity("params")
    EepromMissionStore(ee).save(mission(14))
    entries = seed_table()
    assert store_table(ee, entries) == 1048 <= ee.capacity("gains") == 1072
    _, ee, report = boot(path)
    assert report.image == "ok" and report.areas == {"params": "ok", "gains": "ok", "signing": "empty",
                                                     "mission": "ok"}
    assert_same_table(load_table(ee), entries)
    params = ParamStore(TABLE, ee)
    assert params.load().source == "eeprom"
    assert {name: params.get(name) for name in values} == values
    assert len(EepromMissionStore(ee).load().items) == 14


def test_five_integral_references_are_refused_on_the_mega2560_naming_both_sizes(tmp_path):
    path = tmp_path / "eeprom.bin"
    _, ee, _ = boot(path)
    old = seed_table()
    store_table(ee, old)
    five = [random_entry("full12i", "lqi", seed=s, sched=(0, 1, 2)) for s in range(5)]
    needed, free = table_bytes(five), ee.capacity("gains")
    assert (needed, free) == (1708, 1072)
    with pytest.raises(AreaTooSmall) as err:
        store_table(ee, five)
    assert str(err.value) == ("gain table needs 1708 bytes, the mega2560 gains area has "
                              "1072 bytes free")
    assert (err.value.needed, err.value.free) == (1708, 1072)
    assert_same_table(load_table(ee), old)                    # the stored table is kept
    assert_same_table(load_table(boot(path)[1]), old)


def test_one_hover_table_fits_the_mega2560_and_reads_back_after_reboot(tmp_path):
    path = tmp_path / "eeprom.bin"
    _, ee, _ = boot(path)
    entries = [hover_entry()]
    assert store_table(ee, entries) == table_bytes(entries) <= ee.capacity("gains")
    _, ee, report = boot(path)
    assert report.areas["gains"] == "ok"
    assert_same_table(load_table(ee), entries)


def test_the_pixhawk_holds_27_hover_references_and_not_28(tmp_path):
    _, ee, _ = boot(tmp_path / "eeprom.bin", "pixhawk")
    many = [hover_entry(seed) for seed in range(27)]
    store_table(ee, many)
    assert_same_table(load_table(boot(tmp_path / "eeprom.bin", "pixhawk")[1]), many)
    with pytest.raises(AreaTooSmall, match="needs 7288 bytes, the pixhawk gains area has 7088"):
        store_table(ee, many + [hover_entry(99)])


def test_check_fits_reports_the_size_a_planning_tool_needs():
    entries = one_per_model()
    assert check_fits(entries, 10_000) == len(encode_table(entries))
    with pytest.raises(AreaTooSmall, match="needs 748 bytes, the mega2560 gains area has 100"):
        check_fits(entries, 100, "mega2560")


def test_an_empty_gains_area_loads_as_none(tmp_path):
    assert load_table(boot(tmp_path / "eeprom.bin")[1]) is None


def test_an_entry_that_cannot_be_encoded_leaves_the_stored_table(tmp_path):
    _, ee, _ = boot(tmp_path / "eeprom.bin")
    store_table(ee, [hover_entry()])
    with pytest.raises(GainTableError):
        store_table(ee, [dataclasses.replace(hover_entry(1), model="full13")])
    assert_same_table(load_table(ee), [hover_entry()])


# -- encode refuses what it cannot store ---------------------------------------------------
@pytest.mark.parametrize("change, words", [
    (dict(method="batz_kleinman"), "unknown method 'batz_kleinman' \\(known: lqr, elkrief, "
                                   "bar-shalom, batz-kleinman, gramian, dlqr, lqi\\)"),
    (dict(method=None), "unknown method None"),
    (dict(model="att6"), "unknown model 'att6' \\(known: attitude6, full12, full12i\\)"),
    (dict(model="attitude6"), "x_eq has shape \\(12,\\), attitude6 needs \\(6,\\)"),
    (dict(x_eq=np.zeros(6)), "x_eq has shape \\(6,\\), full12 needs \\(12,\\)"),
    (dict(x_eq=np.zeros((12, 1))), "x_eq has shape"),
    (dict(u_eq=np.zeros(3)), "u_eq has shape \\(3,\\), full12 needs \\(4,\\)"),
    (dict(K=np.zeros((4, 11))), "K has shape \\(4, 11\\), full12 needs \\(4, 12\\)"),
    (dict(K=np.zeros((12, 4))), "K has shape \\(12, 4\\)"),
    (dict(K=np.full((4, 12), np.nan)), "K has non-finite"),
    (dict(x_eq=np.full(12, np.inf)), "x_eq has non-finite"),
    (dict(u_eq=np.full(4, 1e39)), "beyond float32"),
    (dict(K=[["a"] * 12] * 4), "K is not an array of numbers"),
    (dict(sched=(12,)), "sched index 12 is beyond the model's 12 states"),
    (dict(sched=(-1,)), "sched index -1 is negative"),
    (dict(sched=(1, 1)), "sched index 1 given twice"),
    (dict(sched=(1.0,)), "sched index 1.0 is not an integer"),
    (dict(sched=(True,)), "not an integer"),
    (dict(sched=3), "sched must be a sequence"),
])
def test_an_inconsistent_entry_is_refused_before_it_reaches_the_eeprom(change, words):
    bad = dataclasses.replace(hover_entry(), **change)
    with pytest.raises(GainTableError, match=words):
        encode_table([bad])
    with pytest.raises(GainTableError, match="entry 1"):
        encode_table([hover_entry(), bad])


def test_numpy_integer_sched_indices_are_accepted():
    entry = dataclasses.replace(hover_entry(), sched=tuple(np.arange(3)))
    assert decode_table(encode_table([entry]))[0].sched == (0, 1, 2)


def test_the_sched_mask_of_a_16_state_model_uses_every_bit():
    entry = random_entry("full12i", "lqi", sched=tuple(range(16)))
    data = encode_table([entry])
    assert data[6:8] == b"\xff\xff"
    assert decode_table(data)[0].sched == tuple(range(16))


def test_more_than_255_entries_are_refused():
    with pytest.raises(GainTableError, match="256 entries, a table holds at most 255"):
        encode_table([random_entry("attitude6")] * 256)


# -- decode: a specific GainTableError for every way a table can be wrong --------------------
def v1_table():
    """A one-entry table in the version 1 format (28-byte text head per entry)."""
    e = hover_entry()
    body = struct.pack("<2sBB", b"GT", 1, 1) + struct.pack("<16s8sBBBB", b"lqr", b"full12",
                                                           12, 4, 1, 0)
    body += np.concatenate([e.x_eq, e.u_eq, e.K.ravel()]).astype("<f4").tobytes()
    return reseal(body)


def body_of(entries):
    return bytearray(encode_table(entries)[:-4])


def _set(body, at, value):
    body[at:at + len(value)] = value
    return body


NAN = np.float32(np.nan).tobytes()


@pytest.mark.parametrize("data, words", [
    (b"", "0 bytes is shorter than its header and CRC \\(8 bytes\\)"),
    (b"GT\x02\x00\x00\x00\x00", "7 bytes is shorter"),
    (reseal(b"QS\x02\x00"), "not a gain table \\(magic b'QS'"),
    (v1_table(), "not a version 2 gain table \\(version 1\\)"),
    (reseal(b"GT\x03\x00"), "not a version 2 gain table \\(version 3\\)"),
    (b"GT\x02\x00\x00\x00\x00\x00", "CRC mismatch"),
    (reseal(_set(body_of([hover_entry()]), 4, b"\x00")), "entry 0: unknown method code 0 "
                                                          "\\(known: 1 lqr, 2 elkrief"),
    (reseal(_set(body_of([hover_entry()]), 4, bytes([len(METHODS) + 1]))),
     f"unknown method code {len(METHODS) + 1}"),
    (reseal(_set(body_of([hover_entry()]), 5, b"\x00")),
     "entry 0: unknown model code 0 \\(known: 1 attitude6, 2 full12, 3 full12i\\)"),
    (reseal(_set(body_of([hover_entry()]), 5, b"\x09")), "unknown model code 9"),
    (reseal(_set(body_of([hover_entry()]), 6, struct.pack("<H", 1 << 12))),
     "entry 0 \\(lqr, full12\\): sched index 12 is beyond the model's 12 states"),
    (reseal(_set(body_of([random_entry("attitude6")]), 6, struct.pack("<H", 0b1000001))),
     "sched index 6 is beyond the model's 6 states"),
    (reseal(body_of([hover_entry()])[:4 + 100]), "entry 0 of 1 truncated: a full12 entry needs "
                                                 "260 bytes, 100 left"),
    (reseal(body_of([hover_entry()])[:4 + 2]), "entry 0 of 1 truncated: its head needs 4 bytes, "
                                               "2 left"),
    (reseal(_set(body_of([hover_entry()]), 3, b"\x02")), "entry 1 of 2 truncated: its head "
                                                         "needs 4 bytes, 0 left"),
    (reseal(_set(body_of([hover_entry(), hover_entry()]), 3, b"\x01")),
     "260 stray bytes after the last of 1 entries"),
    (reseal(body_of([]) + b"\x00\x00"), "2 stray bytes"),
    (reseal(_set(body_of([hover_entry()]), 8 + 4 * 20, NAN)), "entry 0 \\(lqr, full12\\): "
                                                              "non-finite values"),
    (reseal(_set(body_of([hover_entry()]), 8, np.float32(np.inf).tobytes())), "non-finite"),
])
def test_a_wrong_table_raises_a_specific_error(data, words):
    with pytest.raises(GainTableError, match=words):
        decode_table(bytes(data))


def test_decode_refuses_what_is_not_bytes():
    with pytest.raises(GainTableError, match="must be bytes"):
        decode_table(3.5)


def test_every_single_bit_flip_of_a_valid_table_is_refused():
    data = encode_table(one_per_model())
    for i in range(len(data)):
        for bit in range(8):
            bad = bytearray(data)
            bad[i] ^= 1 << bit
            with pytest.raises(GainTableError):
                decode_table(bytes(bad))


def test_every_truncation_of_a_valid_table_is_refused():
    data = encode_table(one_per_model())
    for n in range(len(data)):
        with pytest.raises(GainTableError):
            decode_table(data[:n])
    for tail in (b"\x00", b"\xff" * 4, data[-4:]):
        with pytest.raises(GainTableError):
            decode_table(data + tail)


def test_bit_flips_behind_a_good_crc_decode_or_raise_gain_table_error_only():
    # Bytes that pass the CRC (a buggy tool, not line noise) reach every check behind it.
    body = body_of(one_per_model())
    outcomes = set()
    for i in range(len(body)):
        for bit in range(8):
            bad = bytearray(body)
            bad[i] ^= 1 << bit
            try:
                entries = decode_table(reseal(bad))
            except GainTableError:
                outcomes.add("refused")
                continue
            outcomes.add("decoded")
            assert encode_table(entries) == reseal(bad)       # what decodes is a valid table
    assert outcomes == {"refused", "decoded"}


def test_random_bytes_behind_a_good_header_and_crc_raise_gain_table_error_only():
    rng = np.random.default_rng(11)
    for _ in range(2000):
        count = int(rng.integers(0, 4))
        body = b"GT\x02" + bytes([count]) + rng.bytes(int(rng.integers(0, 4 + 4 * 340)))
        try:
            decode_table(reseal(body))
        except GainTableError:
            pass
