"""The vehicle's files on MAVFTP besides the gain table (``storage/gain_file.py``), as PX4 serves them:

    @PARAM/param.pck  every parameter, packed (PX4 ``mavlink_ftp_param.cpp``, ArduPilot's
                      AP_Filesystem_Param format); QGroundControl's and MAVProxy's download
                      via FTP. A query ``?start=N&count=N&withdefaults=0|1`` is honoured.
    /dataman          the pixhawk's mission store (PX4 keeps its dataman file on the microSD,
                      ``/fs/microsd/dataman``), read-only; the mega2560 keeps missions in its
                      EEPROM, which is not a file, so it has none.

No flight log is written by the firmware (no ULog logger: the ground side records ``.tlog``
files), so there is no ``/log`` directory; asking for one is FileNotFound, as on PX4 with
logging off.

param.pck, as MAVProxy's ``param_ftp.py`` decodes it:

    header  u16 magic 0x671B (0x671C with defaults), u16 entries in the file, u16 parameters used
    entry   u8 type | 0x10 when a default follows (3 int32, 4 float)
            u8 common_len | (name_len - 1) << 4   name bytes shared with the previous entry
            name[name_len], value (4 bytes LE), default (4 bytes, when flagged: value != default)

Zero bytes before an entry pad it so its value and default never straddle a 239-byte read
block (PX4 does this so a parameter set mid-download cannot splice two values; here the
file is a snapshot taken at open anyway).
"""
from __future__ import annotations

import errno
import struct

from quadsitl_common.mavftp import MAX_DATA

from .ftp_files import FsError

PARAM_PATH = "/@PARAM/param.pck"
DATAMAN_PATH = "/dataman"
MAGIC, MAGIC_DEFAULTS = 0x671B, 0x671C
TYPE_INT32, TYPE_FLOAT = 3, 4
_NAME_MAX = 16


def _value_bytes(ptype: str, value) -> bytes:
    return struct.pack("<i", int(value)) if ptype == "INT32" else struct.pack("<f", float(value))


def pack_params(rows: list[tuple[str, str, object, object | None]], total: int, *,
                with_defaults: bool = False, block: int = MAX_DATA) -> bytes:
    """param.pck of ``rows`` (name, "INT32"|"REAL32", value, default or None); ``total`` is the
    header's count of parameters used (the whole set, also when ``rows`` is a part of it)."""
    out = bytearray(struct.pack("<HHH", MAGIC_DEFAULTS if with_defaults else MAGIC, len(rows), total))
    prev = b""
    for name, ptype, value, default in rows:
        raw = name.encode("ascii")
        if not 0 < len(raw) <= _NAME_MAX:
            raise ValueError(f"parameter name {name!r} cannot be packed")
        common = 0
        while common < min(len(raw), len(prev), 15) and raw[common] == prev[common]:
            common += 1
        if common == len(raw):              # the encoding has no empty suffix
            common -= 1
        suffix = raw[common:]
        data = _value_bytes(ptype, value)
        flag = 0
        if with_defaults and default is not None:
            d = _value_bytes(ptype, default)
            if d != data:
                data, flag = data + d, 0x10
        size = 2 + len(suffix) + len(data)
        end_mod = (len(out) + size) % block
        if 0 < end_mod < len(data):
            out += bytes(len(data) - end_mod)
        out += bytes([(TYPE_INT32 if ptype == "INT32" else TYPE_FLOAT) | flag,
                      common | (len(suffix) - 1) << 4]) + suffix + data
        prev = raw
    return bytes(out)


def _query(text: str) -> tuple[int, int, int]:
    """start, count, withdefaults of a param.pck query (PX4: unknown keys ignored; a bad value EINVAL)."""
    got = {"start": 0, "count": 0, "withdefaults": 0}
    for part in text.split("&"):
        key, eq, val = part.partition("=")
        if key in got:
            if not (eq and val.isdigit()):
                raise FsError(errno.EINVAL)
            got[key] = int(val)
    return got["start"], got["count"], got["withdefaults"]


class ParamPackFile:
    """@PARAM/param.pck over the parameter store (``gcs/views.ParamStoreView``), read-only."""
    path = PARAM_PATH
    writable = False

    def __init__(self, params) -> None:
        self.params = params

    def _rows(self) -> list[tuple[str, str, object, object | None]]:
        p = self.params
        rows = []
        for i in range(p.count):
            row, value = p.by_index(i)
            is_default = getattr(p, "is_default", None)
            default = value if is_default is not None and is_default(row.name) else getattr(row, "default", None)
            rows.append((row.name, row.type, value, default))
        return rows

    def read(self) -> bytes:
        rows = self._rows()
        return pack_params(rows, len(rows))

    def read_query(self, query: str) -> bytes:
        """The file for ``?query`` (PX4: start past the end, count >= 65535 or withdefaults > 1: EINVAL)."""
        start, count, with_defaults = _query(query)
        rows = self._rows()
        if start >= len(rows) or count >= 0xFFFF or with_defaults > 1:
            raise FsError(errno.EINVAL)
        part = rows[start:start + count] if count else rows[start:]
        return pack_params(part, len(rows), with_defaults=bool(with_defaults))

    def commit(self, data: bytes) -> str | None:
        return "read-only"


class DatamanFile:
    """The pixhawk's dataman store (``hal.storage`` with ``size`` and ``read_block``), read-only."""
    path = DATAMAN_PATH
    writable = False

    def __init__(self, storage) -> None:
        self.storage = storage

    def size(self) -> int:
        return self.storage.size

    def read(self) -> bytes:
        return bytes(self.storage.read_block(0, self.storage.size))

    def commit(self, data: bytes) -> str | None:
        return "read-only"


def vehicle_files(params, dataman=None) -> list:
    """The files to serve next to the gain table: param.pck, and the dataman file if there is one."""
    files: list = [ParamPackFile(params)]
    if dataman is not None:
        files.append(DatamanFile(dataman))
    return files
