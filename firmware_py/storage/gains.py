"""The gain table: per reference state, x_eq, u_eq and K, stored in the EEPROM.

Seed 001 sec. 6.4: the gain matrices of every programmed reference are written to
the Arduino's EEPROM; the control law is u = u_eq - K (x_hat - x_eq) (eq. 6.30).
The entries are `GainEntry` values (``control/design/entry.py``); this module only puts a
table into bytes and back, and into the EEPROM's gains area.

Table bytes, version 2 (little-endian)::

    b"GT", version uint8 (2), entry count uint8
    per entry: method code uint8 (1 + index in METHODS), model code uint8 (MODEL_CODES),
               sched mask uint16 (bit i set: state i schedules the entry; i < n),
               x_eq n float32, u_eq m float32, K m*n float32 row-major
    CRC32 (zlib) of everything before it

n comes from the model (6, 12 or 16), m = len(INPUTS) = 4, so the 4-byte head says all there
is to know about an entry's size: a full12 entry is 4 + 4 (12 + 4 + 48) = 260 bytes, and the
seed's four-reference table 4 + 4 * 260 + 4 = 1048 bytes (it fits the mega2560's 1072-byte
gains area; version 1, with its 28-byte text head per entry, needed 1144).

The table carries its own CRC (on top of the EEPROM slot's) because it also travels outside
the EEPROM: gcs_tools writes it to files and uploads it.
"""
from __future__ import annotations

import numbers
import struct
import zlib

import numpy as np

from ..control.design.entry import INPUTS, METHODS, MODELS, GainEntry
from .eeprom import AreaTooSmall, Eeprom

__all__ = ["AREA", "MAGIC", "MAX_ENTRIES", "METHOD_CODES", "MODEL_CODES", "TABLE_VERSION",
           "GainTableError", "check_fits", "decode_table", "encode_table", "entry_bytes",
           "load_table", "store_table", "table_bytes"]
# GainEntry is not part of this module's API: import it from control.design.entry.

TABLE_VERSION = 2
AREA = "gains"
MAGIC = b"GT"
MODEL_CODES = {"attitude6": 1, "full12": 2, "full12i": 3}     # stored codes: never renumber
METHOD_CODES = {name: i + 1 for i, name in enumerate(METHODS)}  # METHODS may only grow at its end
MAX_ENTRIES = 255

_TABLE_HEAD = struct.Struct("<2sBB")       # magic, version, entry count
_ENTRY_HEAD = struct.Struct("<BBH")        # method code, model code, sched mask
_CRC = struct.Struct("<I")
_F32 = np.dtype("<f4")
_F32_MAX = float(np.finfo(np.float32).max)
_M = len(INPUTS)
_MODEL_OF_CODE = {code: name for name, code in MODEL_CODES.items()}
_METHOD_OF_CODE = {code: name for name, code in METHOD_CODES.items()}

if set(MODEL_CODES) != set(MODELS):            # a new model needs its code here
    raise AssertionError(f"MODEL_CODES {sorted(MODEL_CODES)} != MODELS {sorted(MODELS)}")
if max(len(s) for s in MODELS.values()) > 16:  # the sched mask is 16 bits
    raise AssertionError("a model has more than 16 states: the sched mask cannot hold it")


class GainTableError(ValueError):
    """A gain table that cannot be encoded or decoded (the message says what is wrong)."""


def entry_bytes(model: str) -> int:
    """Encoded size of one entry of `model` (a key of MODELS), e.g. 260 for "full12"."""
    n = len(_states(model, "entry_bytes"))
    return _ENTRY_HEAD.size + 4 * (n + _M + _M * n)


def table_bytes(entries: list[GainEntry]) -> int:
    """Encoded size of a table (what `check_fits` compares with an area's capacity)."""
    return _TABLE_HEAD.size + _CRC.size + sum(entry_bytes(e.model) for e in entries)


def encode_table(entries: list[GainEntry]) -> bytes:
    """Entries -> table bytes, values rounded to float32.

    Raises
    ------
    GainTableError
        Unknown method or model, shapes that disagree with the model, sched indices outside
        the model, non-finite values (or beyond float32), more than 255 entries.
    """
    entries = list(entries)
    if len(entries) > MAX_ENTRIES:
        raise GainTableError(f"{len(entries)} entries, a table holds at most {MAX_ENTRIES}")
    out = [_TABLE_HEAD.pack(MAGIC, TABLE_VERSION, len(entries))]
    for i, e in enumerate(entries):
        x_eq, u_eq, K, mask = _validate(i, e)
        out.append(_ENTRY_HEAD.pack(METHOD_CODES[e.method], MODEL_CODES[e.model], mask))
        out += [x_eq.astype(_F32).tobytes(), u_eq.astype(_F32).tobytes(),
                np.ascontiguousarray(K, dtype=_F32).tobytes()]
    body = b"".join(out)
    return body + _CRC.pack(zlib.crc32(body))


def decode_table(data: bytes) -> list[GainEntry]:
    """Table bytes -> entries with read-only float32 arrays (exactly the stored values) and
    `sched` as a sorted tuple of ints.

    Raises
    ------
    GainTableError
        Whatever is wrong with `data` (never another exception): too short, bad magic, another
        version, bad CRC, unknown method or model code, a sched index beyond the model, an
        entry cut short, stray bytes, non-finite values.
    """
    try:
        data = bytes(data)
    except (TypeError, ValueError) as exc:
        raise GainTableError(f"gain table must be bytes, got {type(data).__name__}") from exc
    least = _TABLE_HEAD.size + _CRC.size
    if len(data) < least:
        raise GainTableError(f"gain table of {len(data)} bytes is shorter than its header "
                             f"and CRC ({least} bytes)")
    magic, version, count = _TABLE_HEAD.unpack_from(data)
    if magic != MAGIC:
        raise GainTableError(f"not a gain table (magic {magic!r}, expected {MAGIC!r})")
    # Version before CRC: another version may end otherwise, and saying so is more useful
    # than a CRC mismatch.
    if version != TABLE_VERSION:
        raise GainTableError(f"not a version {TABLE_VERSION} gain table (version {version})")
    body, (crc,) = data[:-_CRC.size], _CRC.unpack(data[-_CRC.size:])
    if zlib.crc32(body) != crc:
        raise GainTableError(f"gain table CRC mismatch (corrupt or truncated: {len(data)} bytes "
                             f"for {count} entries)")
    entries, pos = [], _TABLE_HEAD.size
    for i in range(count):
        left = len(body) - pos
        if left < _ENTRY_HEAD.size:
            raise GainTableError(f"entry {i} of {count} truncated: its head needs "
                                 f"{_ENTRY_HEAD.size} bytes, {left} left")
        method_code, model_code, mask = _ENTRY_HEAD.unpack_from(body, pos)
        method = _METHOD_OF_CODE.get(method_code)
        if method is None:
            raise GainTableError(f"entry {i}: unknown method code {method_code} (known: "
                                 f"{_known(_METHOD_OF_CODE)})")
        model = _MODEL_OF_CODE.get(model_code)
        if model is None:
            raise GainTableError(f"entry {i}: unknown model code {model_code} (known: "
                                 f"{_known(_MODEL_OF_CODE)})")
        n = len(MODELS[model])
        sched = tuple(k for k in range(16) if mask >> k & 1)
        if sched and sched[-1] >= n:
            raise GainTableError(f"entry {i} ({method}, {model}): sched index {sched[-1]} is "
                                 f"beyond the model's {n} states")
        size = entry_bytes(model)
        if left < size:
            raise GainTableError(f"entry {i} of {count} truncated: a {model} entry needs "
                                 f"{size} bytes, {left} left")
        values = np.frombuffer(body, _F32, n + _M + _M * n, pos + _ENTRY_HEAD.size)
        if not np.all(np.isfinite(values)):
            raise GainTableError(f"entry {i} ({method}, {model}): non-finite values")
        entries.append(GainEntry(method, model, values[:n], values[n:n + _M],
                                 values[n + _M:].reshape(_M, n), sched))
        pos += size
    if pos != len(body):
        raise GainTableError(f"{len(body) - pos} stray bytes after the last of {count} entries")
    return entries


def check_fits(entries: list[GainEntry], capacity_bytes: int, board: str = "this board") -> int:
    """Bytes the table needs; AreaTooSmall (naming both sizes) if above `capacity_bytes`."""
    needed = table_bytes(entries)
    if needed > capacity_bytes:
        raise AreaTooSmall(board, AREA, needed, capacity_bytes)
    return needed


def store_table(eeprom: Eeprom, entries: list[GainEntry]) -> int:
    """Encode and write the table to the gains area; returns its size in bytes.

    Raises
    ------
    AreaTooSmall
        e.g. "gain table needs 1708 bytes, the mega2560 gains area has 1072 bytes free";
        the stored table is unchanged.
    GainTableError
        The entries cannot be encoded; the stored table is unchanged.
    """
    data = encode_table(entries)
    check_fits(entries, eeprom.capacity(AREA), eeprom.board)
    eeprom.write_area(AREA, data)
    return len(data)


def load_table(eeprom: Eeprom) -> list[GainEntry] | None:
    """The stored table, or None when the gains area holds no valid copy.

    Raises GainTableError if the copy passed the slot CRC but is not a valid table
    (written by another tool version): the caller must not fly on it.
    """
    data = eeprom.read_area(AREA)
    return None if data is None else decode_table(data)


def _states(model: object, where: str) -> tuple[str, ...]:
    if not isinstance(model, str) or model not in MODELS:
        raise GainTableError(f"{where}: unknown model {model!r} (known: {', '.join(MODELS)})")
    return MODELS[model]


def _known(of_code: dict[int, str]) -> str:
    return ", ".join(f"{code} {name}" for code, name in sorted(of_code.items()))


def _validate(i: int, e: GainEntry) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """(x_eq, u_eq, K as float64 arrays, sched mask) of a valid entry, else GainTableError."""
    where = f"entry {i} ({e.method!r}, {e.model!r})"
    if not isinstance(e.method, str) or e.method not in METHOD_CODES:
        raise GainTableError(f"{where}: unknown method {e.method!r} (known: {', '.join(METHODS)})")
    n = len(_states(e.model, where))
    arrays = []
    for label, a in (("x_eq", e.x_eq), ("u_eq", e.u_eq), ("K", e.K)):
        try:
            arrays.append(np.asarray(a, dtype=float))
        except (TypeError, ValueError) as exc:
            raise GainTableError(f"{where}: {label} is not an array of numbers ({exc})") from exc
    x_eq, u_eq, K = arrays
    for label, a, shape in (("x_eq", x_eq, (n,)), ("u_eq", u_eq, (_M,)), ("K", K, (_M, n))):
        if a.shape != shape:
            raise GainTableError(f"{where}: {label} has shape {a.shape}, {e.model} needs {shape}")
        if not np.all(np.abs(a) <= _F32_MAX):             # also false for nan
            raise GainTableError(f"{where}: {label} has non-finite values (or beyond float32)")
    try:
        sched = tuple(e.sched)
    except TypeError as exc:
        raise GainTableError(f"{where}: sched must be a sequence of state indices") from exc
    mask = 0
    for k in sched:
        if isinstance(k, bool) or not isinstance(k, numbers.Integral):
            raise GainTableError(f"{where}: sched index {k!r} is not an integer")
        if k < 0:
            raise GainTableError(f"{where}: sched index {k} is negative")
        if k >= n:
            raise GainTableError(f"{where}: sched index {k} is beyond the model's {n} states")
        if mask >> int(k) & 1:
            raise GainTableError(f"{where}: sched index {k} given twice")
        mask |= 1 << int(k)
    return x_eq, u_eq, K, mask
