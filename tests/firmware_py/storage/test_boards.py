"""The board rows: one per board, every fact about it in its row."""
import pytest

from firmware_py.storage.boards import BOARDS, board_named


def test_each_board_has_one_row_under_its_own_name():
    assert list(BOARDS) == ["mega2560", "pixhawk"]
    assert all(row.name == name for name, row in BOARDS.items())
    assert len({row.code for row in BOARDS.values()}) == len(BOARDS)     # header codes unique


def test_only_mega2560_keeps_its_missions_in_the_eeprom():
    assert BOARDS["mega2560"].missions_in_eeprom
    assert not BOARDS["pixhawk"].missions_in_eeprom


def test_the_8_bit_board_runs_a_slower_loop_and_writes_slowly():
    mega, pix = BOARDS["mega2560"], BOARDS["pixhawk"]
    assert (mega.default_loop_hz, pix.default_loop_hz) == (200, 400)
    assert (mega.write_us_per_byte, pix.write_us_per_byte) == (3300, 0)
    assert (mega.storage_bytes, pix.storage_bytes) == (4096, 16384)


def test_an_unknown_board_name_says_which_boards_there_are():
    assert board_named("pixhawk") is BOARDS["pixhawk"]
    with pytest.raises(ValueError, match=r"unknown board 'uno' \(boards: mega2560, pixhawk\)"):
        board_named("uno")
