"""The EEPROM image: header, board profiles, A/B copies that survive cut-off writes."""
import zlib
from dataclasses import replace

import numpy as np
import pytest

from firmware_py.hal.storage import FileStorage, MemoryStorage, PowerCut, StorageFileMismatch
from firmware_py.storage import boards as boards_mod
from firmware_py.storage import eeprom as eeprom_mod
from firmware_py.storage.boards import BOARDS
from firmware_py.storage.eeprom import AreaTooSmall, Eeprom, ImageNotFormatted, layout

from .helpers import boot, raise_power_cut


def test_a_missing_file_boots_blank_and_is_formatted_with_empty_areas(tmp_path):
    _, ee, report = boot(tmp_path / "eeprom.bin")
    assert report.image == "blank" and report.formatted and report.set_aside_to is None
    assert report.areas == {"params": "empty", "gains": "empty", "signing": "empty", "mission": "empty"}
    _, ee, report = boot(tmp_path / "eeprom.bin")
    assert report.image == "ok" and not report.formatted
    assert set(report.areas.values()) == {"empty"}
    assert ee.read_area("params") is None


def test_an_area_written_reads_back_after_reopening_the_file(tmp_path):
    _, ee, _ = boot(tmp_path / "eeprom.bin")
    ee.write_area("gains", b"gain bytes")
    ee.write_area("mission", b"mission bytes")
    _, ee, report = boot(tmp_path / "eeprom.bin")
    assert report.areas == {"params": "empty", "gains": "ok", "signing": "empty", "mission": "ok"}
    assert ee.read_area("gains") == b"gain bytes"
    assert ee.read_area("mission") == b"mission bytes"


def test_each_write_goes_to_the_older_copy_so_the_newest_is_never_overwritten(tmp_path):
    storage, ee, _ = boot(tmp_path / "eeprom.bin")
    slot_a, slot_b = (off // 64 for off in ee.areas["params"].slots)
    before = storage.wear()
    for i in range(5):
        ee.write_area("params", bytes([i]) * 10)
        assert ee.read_area("params") == bytes([i]) * 10
    after = storage.wear()
    assert (after[slot_a] - before[slot_a], after[slot_b] - before[slot_b]) == (3, 2)


@pytest.mark.parametrize("history, new", [
    ([b"old"], b"new value, longer than the old one " * 3),            # new copy into an erased slot
    ([b"first" * 20, b"old" * 30], b"new" * 25),                       # new copy over the oldest one
    ([b"first" * 30, b"old" * 30], b"new" * 30),                       # same length: only bytes differ
])
def test_a_write_cut_off_at_any_byte_reopens_to_the_old_or_the_new_value(tmp_path, history, new):
    good = tmp_path / "good.bin"
    _, ee, _ = boot(good)
    for payload in history:
        ee.write_area("params", payload)
    ee.write_area("gains", b"untouched")
    old = history[-1]
    dirty_bytes = -(-(16 + len(new)) // 64) * 64          # slot header + payload, whole lines
    seen = set()
    for cut in range(dirty_bytes + 1):
        path = tmp_path / f"cut{cut}.bin"
        path.write_bytes(good.read_bytes())
        _, ee, _ = boot(path, fault_after_bytes=cut, on_fault=raise_power_cut)
        try:
            ee.write_area("params", new)
        except PowerCut:
            pass
        _, ee, report = boot(path)
        got = ee.read_area("params")
        assert report.image == "ok", cut
        assert got in (old, new), f"cut after {cut} bytes gave {got!r}"
        assert ee.read_area("gains") == b"untouched"
        seen.add(got)
    assert seen == {old, new}         # the loop did cover both outcomes


def self_checked(body: bytes) -> bytes:
    """`body` followed by its own CRC-32, as a gain table ends."""
    return body + zlib.crc32(body).to_bytes(4, "little")


def test_the_slot_crc_alone_cannot_tell_apart_payloads_that_end_in_their_own_crc32():
    # The CRC residue: why write_area writes the header line last.
    head = b"GAIN" + (7).to_bytes(4, "little") + (104).to_bytes(2, "little") + bytes(2)
    a, b = self_checked(b"a" * 100), self_checked(b"b" * 100)
    assert zlib.crc32(head + a) == zlib.crc32(head + b)


def test_payloads_that_end_in_their_own_crc_survive_a_cut_at_any_byte(tmp_path):
    # Same length, same first line: only the header line tells the copies apart.
    same_start = b"s" * 100
    older, old, new = (self_checked(same_start + bytes([k]) * 900) for k in (1, 2, 3))
    good = tmp_path / "good.bin"
    _, ee, _ = boot(good)
    ee.write_area("gains", older)
    ee.write_area("gains", old)
    seen = []
    for cut in range(17 * 64 + 1):
        path = tmp_path / f"cut{cut}.bin"
        path.write_bytes(good.read_bytes())
        _, ee, _ = boot(path, fault_after_bytes=cut, on_fault=raise_power_cut)
        try:
            ee.write_area("gains", new)
        except PowerCut:
            pass
        got = boot(path)[1].read_area("gains")
        assert got in (old, new), f"cut after {cut} bytes gave the copy before the old one"
        seen.append(got == new)
    assert not seen[0] and seen[-1]


def test_a_long_write_rewrites_each_line_of_its_copy_once(tmp_path):
    storage, ee, _ = boot(tmp_path / "eeprom.bin")
    area = ee.areas["gains"]
    before = storage.wear()
    ee.write_area("gains", bytes(range(256)) * 4)         # 16 + 1024 bytes: 17 lines
    after = storage.wear()
    first = area.slots[0] // 64
    assert [b - a for a, b in zip(before, after)] == (
        [0] * first + [1] * 17 + [0] * (len(after) - first - 17))


def test_a_damaged_newest_copy_falls_back_to_the_previous_one(tmp_path):
    path = tmp_path / "eeprom.bin"
    _, ee, _ = boot(path)
    ee.write_area("params", b"previous")
    ee.write_area("params", b"newest")                     # slot B
    image = bytearray(path.read_bytes())
    image[ee.areas["params"].slots[1] + 20] ^= 0x04        # one bit of the newest payload
    path.write_bytes(bytes(image))
    _, ee, report = boot(path)
    assert report.areas["params"] == "recovered"
    assert report.recovered_areas == ["params"]
    assert ee.read_area("params") == b"previous"


@pytest.mark.parametrize("damage", ["random bytes", "flipped bits"])
def test_a_corrupt_area_is_reported_bad_and_the_other_areas_keep_their_data(tmp_path, damage):
    path = tmp_path / "eeprom.bin"
    _, ee, _ = boot(path)
    for _ in range(2):                                     # both copies of every area valid
        ee.write_area("params", b"param bytes")
        ee.write_area("gains", b"gain bytes" * 20)
        ee.write_area("mission", b"mission bytes")
    image = bytearray(path.read_bytes())
    rng = np.random.default_rng(7)
    area = ee.areas["gains"]
    for off in area.slots:
        if damage == "random bytes":
            image[off:off + area.slot_bytes] = rng.bytes(area.slot_bytes)
        else:
            for i in rng.choice(200, size=3, replace=False):
                image[off + 16 + int(i)] ^= 1 << int(rng.integers(8))
    path.write_bytes(bytes(image))
    _, ee, report = boot(path)
    assert report.image == "ok"
    assert report.areas == {"params": "ok", "gains": "bad", "signing": "empty", "mission": "ok"}
    assert report.bad_areas == ["gains"]
    assert ee.read_area("gains") is None
    assert ee.read_area("params") == b"param bytes"
    assert ee.read_area("mission") == b"mission bytes"
    ee.write_area("gains", b"rewritten")                   # a bad area is usable again
    assert boot(path)[1].read_area("gains") == b"rewritten"


def test_a_file_with_foreign_magic_is_kept_aside_and_the_image_starts_empty(tmp_path):
    path = tmp_path / "eeprom.bin"
    junk = np.random.default_rng(3).bytes(4096)
    path.write_bytes(junk)
    _, ee, report = boot(path)
    assert report.image == "foreign" and "magic" in report.reason
    assert report.set_aside_to == tmp_path / "eeprom.bin.bad-1"
    assert (tmp_path / "eeprom.bin.bad-1").read_bytes() == junk
    assert ee.read_area("params") is None
    assert boot(path)[2].image == "ok"                     # formatted on the way


def test_an_image_made_for_another_board_is_foreign(tmp_path, monkeypatch):
    path = tmp_path / "eeprom.bin"
    with monkeypatch.context() as m:                       # a pixhawk build with a 4 KiB chip
        m.setitem(boards_mod.BOARDS, "pixhawk", replace(BOARDS["pixhawk"], storage_bytes=4096))
        storage = FileStorage(path, 4096)
        Eeprom(storage, "pixhawk").format()
    _, _, report = boot(path, "mega2560")
    assert report.image == "foreign" and "pixhawk" in report.reason
    assert (tmp_path / "eeprom.bin.bad-1").exists()


def test_an_image_of_another_layout_version_is_foreign(tmp_path, monkeypatch):
    path = tmp_path / "eeprom.bin"
    with monkeypatch.context() as m:
        m.setattr(eeprom_mod, "LAYOUT_VERSION", 4)
        boot(path)
    _, _, report = boot(path)
    assert report.image == "foreign" and "version 4" in report.reason


LAYOUT_1_PLAN = {"mega2560": (("params", 512), ("gains", 896), ("mission", None)),
                 "pixhawk": (("params", 1024), ("gains", None))}


@pytest.mark.parametrize("board", list(BOARDS))
def test_an_image_of_layout_version_1_is_kept_aside_and_the_board_starts_on_defaults(
        tmp_path, monkeypatch, board):
    # What a vehicle flashed with this firmware finds: its old image is never misread.
    path = tmp_path / "eeprom.bin"
    with monkeypatch.context() as m:
        m.setattr(eeprom_mod, "LAYOUT_VERSION", 1)
        m.setitem(boards_mod.BOARDS, board, replace(BOARDS[board], area_plan=LAYOUT_1_PLAN[board]))
        _, ee, _ = boot(path, board)
        for name in ee.areas:
            ee.write_area(name, name.encode() * 20)
    old = path.read_bytes()
    _, ee, report = boot(path, board)
    assert report.image == "foreign" and report.formatted
    assert report.reason == "layout version 1, this firmware reads 3"
    assert report.set_aside_to == tmp_path / "eeprom.bin.bad-1"
    assert (tmp_path / "eeprom.bin.bad-1").read_bytes() == old
    assert set(report.areas.values()) == {"empty"}
    assert all(ee.read_area(name) is None for name in ee.areas)
    assert boot(path, board)[2].image == "ok"


def test_a_header_bit_flip_makes_the_image_foreign(tmp_path):
    path = tmp_path / "eeprom.bin"
    boot(path)
    image = bytearray(path.read_bytes())
    image[8] ^= 0x01                                       # inside the board name
    path.write_bytes(bytes(image))
    assert "CRC" in boot(path)[2].reason


def test_a_file_of_another_boards_size_is_refused_until_moved_aside(tmp_path):
    path = tmp_path / "eeprom.bin"
    boot(path, "pixhawk")
    with pytest.raises(StorageFileMismatch):
        boot(path, "mega2560")


def test_a_payload_too_big_for_its_area_is_refused_naming_both_sizes(tmp_path):
    _, ee, _ = boot(tmp_path / "eeprom.bin")
    ee.write_area("params", b"kept")
    free = ee.capacity("params")
    with pytest.raises(AreaTooSmall) as err:
        ee.write_area("params", b"x" * (free + 1))
    msg = str(err.value)
    assert f"{free + 1} bytes" in msg and f"{free} bytes free" in msg and "mega2560" in msg
    assert (err.value.needed, err.value.free) == (free + 1, free)
    assert ee.read_area("params") == b"kept"


def test_writing_an_unformatted_image_is_refused():
    ee = Eeprom(MemoryStorage(4096), "mega2560")
    with pytest.raises(ImageNotFormatted):
        ee.write_area("params", b"x")


def test_only_mega2560_keeps_the_mission_in_the_eeprom():
    assert set(layout("mega2560")) == {"params", "gains", "signing", "mission"}
    assert set(layout("pixhawk")) == {"params", "signing", "gains"}
    ee = Eeprom(MemoryStorage(BOARDS["pixhawk"].storage_bytes), "pixhawk")
    with pytest.raises(KeyError, match="mission"):
        ee.capacity("mission")


def test_every_area_fits_its_board_on_line_boundaries():
    for board, row in BOARDS.items():
        end = 64
        for area in layout(board).values():
            assert area.slots[0] == end and area.slots[1] == end + area.slot_bytes
            assert area.slots[0] % 64 == 0 and area.slot_bytes % 64 == 0
            end = area.slots[1] + area.slot_bytes
        assert end <= row.storage_bytes


def test_layout_version_3_offsets_never_change():
    # Moving an area without bumping LAYOUT_VERSION would misread every vehicle's EEPROM.
    assert eeprom_mod.LAYOUT_VERSION == 3
    got = {b: {n: (a.slots, a.slot_bytes) for n, a in layout(b).items()} for b in BOARDS}
    assert got == {
        "mega2560": {"params": ((64, 384), 320), "gains": ((704, 1792), 1088),
                     "signing": ((2880, 2944), 64), "mission": ((3008, 3520), 512)},
        "pixhawk": {"params": ((64, 1024), 960), "signing": ((1984, 2048), 64),
                    "gains": ((2112, 9216), 7104)},
    }
    assert 64 + 2 * (320 + 1088 + 64 + 512) == 4032 <= BOARDS["mega2560"].storage_bytes


def test_area_capacities_per_board():
    capacity = {b: {n: a.capacity for n, a in layout(b).items()} for b in BOARDS}
    assert capacity == {"mega2560": {"params": 304, "gains": 1072, "signing": 48, "mission": 496},
                        "pixhawk": {"params": 944, "signing": 48, "gains": 7088}}


def test_write_time_is_the_boards_per_byte_time():
    assert Eeprom(MemoryStorage(4096), "mega2560").write_time_us(10) == 33000
    assert Eeprom(MemoryStorage(16384), "pixhawk").write_time_us(10) == 0


def test_an_unknown_board_is_refused_naming_the_boards():
    with pytest.raises(ValueError, match=r"unknown board 'uno' \(boards: mega2560, pixhawk\)"):
        Eeprom(MemoryStorage(4096), "uno")
    with pytest.raises(ValueError, match="unknown board"):
        layout("uno")
