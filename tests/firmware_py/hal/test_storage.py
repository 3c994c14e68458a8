"""File-backed EEPROM emulation (ArduPilot SITL eeprom.bin) and the RAM fake."""
import subprocess
import sys
import textwrap

import pytest

from firmware_py.hal.storage import (FAULT_EXIT_CODE, LINE_BYTES, FileStorage, MemoryStorage,
                                     PowerCut, StorageFileMismatch, move_aside)


def _raise_power_cut():
    raise PowerCut("test power cut")


def test_missing_file_reads_as_an_erased_eeprom_and_is_not_created_until_flush(tmp_path):
    path = tmp_path / "eeprom.bin"
    s = FileStorage(path, 4096)
    assert s.read_block(0, 4096) == b"\xff" * 4096
    assert not path.exists()
    s.write_block(100, b"abc")
    s.flush()
    assert path.stat().st_size == 4096


def test_flushed_writes_survive_a_reopen_and_unflushed_ones_do_not(tmp_path):
    path = tmp_path / "eeprom.bin"
    s = FileStorage(path, 4096)
    s.write_block(10, b"kept")
    s.flush()
    s.write_block(2000, b"lost")
    again = FileStorage(path, 4096)
    assert again.read_block(10, 4) == b"kept"
    assert again.read_block(2000, 4) == b"\xff" * 4


def test_a_file_of_the_wrong_size_is_reported_and_left_untouched(tmp_path):
    path = tmp_path / "eeprom.bin"
    path.write_bytes(b"\x00" * 4096)
    with pytest.raises(StorageFileMismatch) as err:
        FileStorage(path, 16384)
    assert (err.value.expected_bytes, err.value.actual_bytes) == (16384, 4096)
    assert "4096" in str(err.value) and "16384" in str(err.value)
    assert path.read_bytes() == b"\x00" * 4096


def test_a_bad_file_is_moved_aside_under_a_numbered_name(tmp_path):
    path = tmp_path / "eeprom.bin"
    path.write_bytes(b"first")
    assert move_aside(path) == tmp_path / "eeprom.bin.bad-1"
    path.write_bytes(b"second")
    assert move_aside(path) == tmp_path / "eeprom.bin.bad-2"
    assert (tmp_path / "eeprom.bin.bad-1").read_bytes() == b"first"
    assert (tmp_path / "eeprom.bin.bad-2").read_bytes() == b"second"
    assert move_aside(path) is None                  # nothing left to move


def test_set_aside_keeps_the_file_and_continues_on_an_erased_image(tmp_path):
    path = tmp_path / "eeprom.bin"
    s = FileStorage(path, 4096)
    s.write_block(0, b"old")
    s.flush()
    assert s.set_aside() == tmp_path / "eeprom.bin.bad-1"
    assert s.read_block(0, 3) == b"\xff" * 3
    s.write_block(0, b"new")
    s.flush()
    assert FileStorage(path, 4096).read_block(0, 3) == b"new"
    assert (tmp_path / "eeprom.bin.bad-1").read_bytes()[:3] == b"old"


def test_wear_counts_one_write_per_dirty_line_per_flush(tmp_path):
    s = FileStorage(tmp_path / "eeprom.bin", 4096)
    assert s.wear() == [0] * (4096 // LINE_BYTES)
    s.write_block(LINE_BYTES - 2, b"span")           # touches lines 0 and 1
    s.write_block(5 * LINE_BYTES, b"x")
    s.write_block(5 * LINE_BYTES + 9, b"y")          # same line again: still one line write
    s.flush()
    wear = s.wear()
    assert (wear[0], wear[1], wear[5]) == (1, 1, 1)
    assert sum(wear) == 3
    s.write_block(5 * LINE_BYTES, b"z")
    s.flush()
    assert s.wear()[5] == 2 and s.wear_max() == 2


def test_rewriting_the_same_bytes_costs_no_wear(tmp_path):
    s = FileStorage(tmp_path / "eeprom.bin", 4096)
    s.write_block(0, b"same")
    s.flush()
    s.write_block(0, b"same")
    s.flush()
    assert s.wear()[0] == 1


def test_power_cut_lets_exactly_n_bytes_of_dirty_lines_reach_the_file(tmp_path):
    path = tmp_path / "eeprom.bin"
    s = FileStorage(path, 4096)
    s.write_block(0, b"\x00" * LINE_BYTES)
    s.write_block(10 * LINE_BYTES, b"\x01" * LINE_BYTES)
    s.flush()                                        # creates the file before arming the cut
    s = FileStorage(path, 4096, fault_after_bytes=LINE_BYTES + 5, on_fault=_raise_power_cut)
    s.write_block(0, b"\xaa" * LINE_BYTES)
    s.write_block(10 * LINE_BYTES, b"\xbb" * LINE_BYTES)
    with pytest.raises(PowerCut):
        s.flush()
    image = path.read_bytes()
    assert image[:LINE_BYTES] == b"\xaa" * LINE_BYTES
    line10 = image[10 * LINE_BYTES:11 * LINE_BYTES]
    assert line10 == b"\xbb" * 5 + b"\x01" * (LINE_BYTES - 5)
    with pytest.raises(PowerCut):                    # a dead storage cannot be used by mistake
        s.read_block(0, 1)


def test_flush_within_the_budget_completes_and_only_the_next_one_is_cut(tmp_path):
    path = tmp_path / "eeprom.bin"
    s = FileStorage(path, 4096, fault_after_bytes=LINE_BYTES + 1, on_fault=_raise_power_cut)
    s.write_block(0, b"a")
    s.flush()
    s.write_block(LINE_BYTES, b"bc")
    with pytest.raises(PowerCut):
        s.flush()
    again = FileStorage(path, 4096)
    assert again.read_block(0, 1) == b"a"
    assert again.read_block(LINE_BYTES, 2) == b"b\xff"


def test_default_power_cut_kills_the_process_with_exit_code_70(tmp_path):
    code = textwrap.dedent(f"""
        from firmware_py.hal.storage import FileStorage
        s = FileStorage({str(tmp_path / 'eeprom.bin')!r}, 4096, fault_after_bytes=3)
        s.write_block(0, b"abcdef")
        s.flush()
        print("survived")
    """)
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=60)
    assert done.returncode == FAULT_EXIT_CODE
    assert "survived" not in done.stdout
    assert (tmp_path / "eeprom.bin").read_bytes()[:6] == b"abc\xff\xff\xff"


def test_access_outside_the_image_is_an_error():
    s = MemoryStorage(4096)
    with pytest.raises(ValueError):
        s.write_block(4094, b"abc")
    with pytest.raises(ValueError):
        s.read_block(-1, 2)


def test_memory_storage_reboot_keeps_only_flushed_data():
    s = MemoryStorage(4096, fault_after_bytes=2, on_fault=_raise_power_cut)
    s.write_block(0, b"xyz")
    with pytest.raises(PowerCut):
        s.flush()
    assert s.reboot().read_block(0, 3) == b"xy\xff"
