"""The gain table: per reference state, x_eq, u_eq and K, stored in the EEPROM.

Seed 001 sec. 6.4: the gain matrices of every programmed reference are written to
the Arduino's EEPROM; the control law is u = u_eq - K (x_hat - x_eq) (eq. 6.30).

Table bytes (little-endian)::

    b"GT", version uint8, entry count uint8
    per entry: method 16 bytes (ASCII, NUL-padded), states tag 8 bytes (ASCII, NUL-padded),
               n uint8, m uint8, dtype uint8 (1 = float32), 0 uint8,
               x_eq n float32, u_eq m float32, K m*n float32 row-major
    CRC32 (zlib) of everything before it

The table carries its own CRC (on top of the EEPROM slot's) because it also travels outside
the EEPROM: gcs_tools writes it to files and uploads it.
"""
from __future__ import annotations

import struct
import zlib
from dataclasses import dataclass

import numpy as np

from ..model import ATTITUDE_STATE, FULL_STATE
from .eeprom import AreaTooSmall, Eeprom


@dataclass(frozen=True)
class GainEntry:
    method: str            # e.g. "lqr", "batz_kleinman" (<= 15 ASCII chars)
    states: str            # "full12" ([X Y Z phi theta psi U V W P Q R]) or "att6" ([phi theta psi P Q R])
    x_eq: np.ndarray       # shape (n,)
    u_eq: np.ndarray       # shape (m,), volts per motor
    K: np.ndarray          # shape (m, n)


STATE_TAGS = {"full12": FULL_STATE, "att6": ATTITUDE_STATE}
TABLE_VERSION = 1
DTYPE_FLOAT32 = 1
AREA = "gains"
METHOD_MAX, STATES_MAX = 15, 7          # leaves a NUL in each field

_TABLE_HEAD = struct.Struct("<2sBB")
_ENTRY_HEAD = struct.Struct("<16s8sBBBB")
_CRC = struct.Struct("<I")
_F32 = np.dtype("<f4")
_F32_MAX = float(np.finfo(np.float32).max)


class GainTableError(ValueError):
    """A gain table that cannot be encoded or decoded (bad CRC, shape, tag or dtype)."""


def entry_bytes(n: int, m: int) -> int:
    """Encoded size of one entry with n states and m inputs."""
    return _ENTRY_HEAD.size + 4 * (n + m + m * n)


def table_bytes(entries: list[GainEntry]) -> int:
    """Encoded size of a table (what `check_fits` compares with an area's capacity)."""
    return _TABLE_HEAD.size + _CRC.size + sum(
        entry_bytes(np.shape(e.x_eq)[0], np.shape(e.u_eq)[0]) for e in entries)


def encode_table(entries: list[GainEntry]) -> bytes:
    """Entries -> table bytes, values rounded to float32.

    Raises
    ------
    GainTableError
        Inconsistent shapes, unknown states tag, non-finite values, names too long.
    """
    if len(entries) > 255:
        raise GainTableError(f"{len(entries)} entries, a table holds at most 255")
    out = [_TABLE_HEAD.pack(b"GT", TABLE_VERSION, len(entries))]
    for i, e in enumerate(entries):
        x_eq, u_eq, K = _validate(i, e)
        n, m = x_eq.size, u_eq.size
        out.append(_ENTRY_HEAD.pack(e.method.encode("ascii"), e.states.encode("ascii"),
                                    n, m, DTYPE_FLOAT32, 0))
        out += [x_eq.astype(_F32).tobytes(), u_eq.astype(_F32).tobytes(),
                np.ascontiguousarray(K, dtype=_F32).tobytes()]
    body = b"".join(out)
    return body + _CRC.pack(zlib.crc32(body))


def decode_table(data: bytes) -> list[GainEntry]:
    """Table bytes -> entries with read-only float32 arrays (exactly the stored values).

    Raises
    ------
    GainTableError
        Bad CRC, magic, version, dtype, shape or length.
    """
    data = bytes(data)
    if len(data) < _TABLE_HEAD.size + _CRC.size:
        raise GainTableError(f"gain table of {len(data)} bytes is shorter than its header")
    body, (crc,) = data[:-_CRC.size], _CRC.unpack(data[-_CRC.size:])
    if zlib.crc32(body) != crc:
        raise GainTableError("gain table CRC mismatch (corrupt or truncated)")
    magic, version, count = _TABLE_HEAD.unpack_from(body)
    if magic != b"GT" or version != TABLE_VERSION:
        raise GainTableError(f"not a version {TABLE_VERSION} gain table (magic {magic!r}, "
                             f"version {version})")
    entries, pos = [], _TABLE_HEAD.size
    for i in range(count):
        if pos + _ENTRY_HEAD.size > len(body):
            raise GainTableError(f"entry {i}: table ends inside its header")
        method, states, n, m, dtype, _ = _ENTRY_HEAD.unpack_from(body, pos)
        if dtype != DTYPE_FLOAT32:
            raise GainTableError(f"entry {i}: dtype code {dtype}, only float32 (1) is known")
        pos += _ENTRY_HEAD.size
        end = pos + 4 * (n + m + m * n)
        if end > len(body):
            raise GainTableError(f"entry {i}: needs {end - pos} bytes of values, "
                                 f"{len(body) - pos} left")
        values = np.frombuffer(body, _F32, n + m + m * n, pos)
        entry = GainEntry(_text(method), _text(states), values[:n], values[n:n + m],
                          values[n + m:].reshape(m, n))
        _validate(i, entry)
        entries.append(entry)
        pos = end
    if pos != len(body):
        raise GainTableError(f"{len(body) - pos} stray bytes after the last entry")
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
        e.g. "gain table needs 2280 bytes, the mega2560 gains area has 880 bytes free";
        the stored table is unchanged.
    GainTableError
        The entries cannot be encoded.
    """
    check_fits(entries, eeprom.capacity(AREA), eeprom.board)
    data = encode_table(entries)
    eeprom.write_area(AREA, data)
    return len(data)


def load_table(eeprom: Eeprom) -> list[GainEntry] | None:
    """The stored table, or None when the gains area holds no valid copy.

    Raises GainTableError if the copy passed the slot CRC but is not a valid table
    (written by another tool version): the caller must not fly on it.
    """
    data = eeprom.read_area(AREA)
    return None if data is None else decode_table(data)


def _text(raw: bytes) -> str:
    return raw.split(b"\0", 1)[0].decode("ascii", "replace")


def _validate(i: int, e: GainEntry) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    where = f"entry {i} ({e.method!r}, {e.states!r})"
    for label, text, limit in (("method", e.method, METHOD_MAX), ("states", e.states, STATES_MAX)):
        if not text or len(text) > limit or not text.isascii() or "\0" in text:
            raise GainTableError(f"{where}: {label} must be 1..{limit} ASCII characters")
    if e.states not in STATE_TAGS:
        raise GainTableError(f"{where}: unknown states tag (known: {', '.join(STATE_TAGS)})")
    x_eq, u_eq, K = (np.asarray(a, dtype=float) for a in (e.x_eq, e.u_eq, e.K))
    n = len(STATE_TAGS[e.states])
    if x_eq.ndim != 1 or x_eq.size != n:
        raise GainTableError(f"{where}: x_eq has shape {x_eq.shape}, {e.states} needs ({n},)")
    m = u_eq.size
    if u_eq.ndim != 1 or not 1 <= m <= 255:
        raise GainTableError(f"{where}: u_eq has shape {u_eq.shape}, needs (m,) with 1 <= m <= 255")
    if K.shape != (m, n):
        raise GainTableError(f"{where}: K has shape {K.shape}, needs ({m}, {n})")
    for label, a in (("x_eq", x_eq), ("u_eq", u_eq), ("K", K)):
        if not np.all(np.abs(a) <= _F32_MAX):             # also false for nan
            raise GainTableError(f"{where}: {label} has non-finite values (or beyond float32)")
    return x_eq, u_eq, K
