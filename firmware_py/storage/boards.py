"""The boards the firmware runs on, one row each: memory, header code, loop rate, EEPROM areas.

Every fact about a board lives in its row; the EEPROM image (`eeprom.py`), the boot
(`boot.py`) and the ground tools read it from here.

Area plans give the bytes per slot (slot header of 16 bytes included); None = the rest of
the image, split in two slots, whole lines. Sizes are whole 64-byte lines so no line is
shared by two slots. Changing a plan moves areas: it needs a new `eeprom.LAYOUT_VERSION`.

mega2560 (64 + 2*320 + 2*1088 + 2*64 + 2*512 = 4032 of 4096 bytes):
  params   5 lines, 304-byte payload: 43 non-default parameter records of 7 bytes (the
           table has more: not every parameter can differ from its default at once);
  gains   17 lines, 1072-byte payload: the seed's four 12-state references (1048 bytes in
           table version 2), not five (1308);
  signing  1 line, 48-byte payload: the MAVLink 2 signing key and timestamp (41 bytes);
  mission  the rest, 8 lines, 496-byte payload: 15 items of 32 bytes (layout 3 gave the
           signing area one line of the mission's: 17 items before).
pixhawk: params 960 (944-byte payload, 134 records: the table has 77), signing 64, gains the
rest (7104, 7088-byte payload: 27 full12 entries); it keeps missions in a separate dataman
store, as PX4 does.
"""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Board:
    name: str
    code: int                  # board code in the image header (never reused)
    storage_bytes: int         # size of the EEPROM image
    write_us_per_byte: int     # time to write one byte of it [us]
    default_loop_hz: int       # loop rate while SCHED_LOOP_RATE is at its default
    area_plan: tuple[tuple[str, int | None], ...]     # (area, bytes per slot), in image order

    @property
    def missions_in_eeprom(self) -> bool:
        """True: the mission is an EEPROM area; False: it lives in a dataman store."""
        return any(name == "mission" for name, _ in self.area_plan)


MEGA2560 = Board("mega2560", code=1, storage_bytes=4096,
                 write_us_per_byte=3300,               # ATmega2560 datasheet: 3.3 ms erase + write
                 default_loop_hz=200,                  # a slower loop on the 8-bit part
                 area_plan=(("params", 320), ("gains", 1088), ("signing", 64), ("mission", None)))
PIXHAWK = Board("pixhawk", code=2, storage_bytes=16384,   # the FMU's FRAM area
                write_us_per_byte=0,                   # FRAM writes at bus speed
                default_loop_hz=400,
                area_plan=(("params", 960), ("signing", 64), ("gains", None)))

BOARDS: dict[str, Board] = {b.name: b for b in (MEGA2560, PIXHAWK)}


def board_named(name: str) -> Board:
    """The row of board `name`; ValueError naming the boards there are."""
    if name not in BOARDS:
        raise ValueError(f"unknown board {name!r} (boards: {', '.join(BOARDS)})")
    return BOARDS[name]
