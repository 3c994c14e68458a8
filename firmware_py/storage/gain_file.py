"""The gain table as a file a ground station can read and replace (served over MAVFTP).

Reading gives the stored table's bytes (``storage/gains.py`` format). A new table replaces
the stored one only when every check passes, in this order: the vehicle is disarmed, the
bytes decode (CRC, magic, version, shapes), the table fits the board's gains area, and
``validate`` (closed-loop stability on the firmware's own model at every entry) accepts it.
Any failure returns the reason and leaves the stored table as it was; the EEPROM's two
copies keep the old table readable if power is cut during the write.
"""
from __future__ import annotations

from typing import Callable

from .eeprom import AreaTooSmall, Eeprom
from .gains import AREA, GainTableError, check_fits, decode_table, store_table

GAINS_PATH = "/gains.bin"


class GainTableFile:
    path = GAINS_PATH
    writable = True

    def __init__(self, eeprom: Eeprom, *, validate: Callable[[list], str | None],
                 is_armed: Callable[[], bool], on_installed: Callable[[list], None]) -> None:
        self.eeprom = eeprom
        self._validate = validate
        self._is_armed = is_armed
        self._on_installed = on_installed

    def read(self) -> bytes:
        return self.eeprom.read_area(AREA) or b""

    def commit(self, data: bytes) -> str | None:
        """Install ``data`` as the new table; None when done, else why it was refused."""
        if self._is_armed():
            return "gain table refused: vehicle is armed"
        try:
            entries = decode_table(data)
        except GainTableError as exc:
            return f"gain table refused: {exc}"
        if not entries:
            return "gain table refused: it has no entries"
        try:
            check_fits(entries, self.eeprom.capacity(AREA), self.eeprom.board)
        except AreaTooSmall as exc:
            return f"gain table refused: {exc}"
        why = self._validate(entries)
        if why:
            return f"gain table refused: {why}"
        store_table(self.eeprom, entries)
        self._on_installed(entries)
        return None
