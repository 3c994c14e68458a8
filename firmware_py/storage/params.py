"""Parameter values: in RAM, checked against the table, only non-defaults in the EEPROM.

Params area payload (little-endian)::

    count uint16, then count records of 7 bytes: key uint16, MAV_PARAM_TYPE uint8,
    value 4 bytes (int32 or float32)

Storing only non-default values by permanent key keeps a 4 KiB EEPROM enough for the whole
table, lets a new firmware add parameters without touching old images (absent = default),
and a changed default reaches every vehicle that never set the value.
REAL32 values are kept as float32 everywhere, so `get` returns exactly what PARAM_VALUE carries.
"""
from __future__ import annotations

import math
import numbers
import struct
from dataclasses import dataclass

from .eeprom import Eeprom
from .param_table import INT32, MAV_PARAM_TYPE, REAL32, Param, validate_table

_COUNT = struct.Struct("<H")
_RECORD = struct.Struct("<HB4s")
_VALUE = {INT32: struct.Struct("<i"), REAL32: struct.Struct("<f")}
_TYPE_OF_CODE = {code: name for name, code in MAV_PARAM_TYPE.items()}
AREA = "params"


def to_float32(x: float) -> float:
    """`x` rounded to the nearest float32 (OverflowError beyond float32 range)."""
    return struct.unpack("<f", struct.pack("<f", x))[0]


def encode_values(records: list[tuple[int, str, float | int]]) -> bytes:
    """(key, type, value) records -> params payload, sorted by key so equal sets give equal bytes."""
    out = [_COUNT.pack(len(records))]
    for key, type_, value in sorted(records):
        out.append(_RECORD.pack(key, MAV_PARAM_TYPE[type_], _VALUE[type_].pack(value)))
    return b"".join(out)


def decode_values(payload: bytes) -> list[tuple[int, str | None, float | int | None]]:
    """Params payload -> (key, type, value); type and value are None for an unknown type code.

    Raises
    ------
    ValueError
        The length does not match the record count.
    """
    if len(payload) < _COUNT.size:
        raise ValueError("params payload shorter than its count")
    (count,) = _COUNT.unpack_from(payload)
    if len(payload) != _COUNT.size + count * _RECORD.size:
        raise ValueError(f"params payload of {len(payload)} bytes does not hold {count} records")
    out = []
    for i in range(count):
        key, code, raw = _RECORD.unpack_from(payload, _COUNT.size + i * _RECORD.size)
        type_ = _TYPE_OF_CODE.get(code)
        out.append((key, type_, _VALUE[type_].unpack(raw)[0] if type_ else None))
    return out


@dataclass(frozen=True)
class LoadReport:
    """What `ParamStore.load` did. `source` is "eeprom", or "defaults" when the area was
    empty, bad or malformed (`problem` says which)."""
    source: str
    loaded: tuple[str, ...] = ()                       # names set from the image
    unknown_keys: tuple[int, ...] = ()                 # keys this table does not have (ignored)
    rejected: tuple[tuple[str, str], ...] = ()         # (name, reason): value kept at default
    problem: str = ""


class ParamStore:
    """Parameter values of `table`, persisted in `eeprom`'s params area.

    `set` changes RAM only; `save` persists (PX4's `param set` / `param save`).

    Parameters
    ----------
    table : tuple of Param
        Validated here; a malformed table raises ValueError.
    eeprom : Eeprom
        Mounted image holding the params area.
    """

    def __init__(self, table: tuple[Param, ...], eeprom: Eeprom) -> None:
        validate_table(table, next_key=1 << 16)   # TABLE itself is checked against NEXT_KEY at import
        self.table = tuple(table)
        self.eeprom = eeprom
        self._index = {p.name: i for i, p in enumerate(self.table)}
        self._by_key = {p.key: p for p in self.table}
        self._defaults = {p.name: _canonical(p, p.default) for p in self.table}
        self._values = dict(self._defaults)
        self._saved: bytes | None = None      # the payload last known to be in the EEPROM

    # -- lookup ---------------------------------------------------------------------------
    @property
    def count(self) -> int:
        return len(self.table)

    def names(self) -> list[str]:
        return [p.name for p in self.table]

    def index_of(self, name: str) -> int:
        """Position of `name` in the table (PARAM_VALUE param_index). KeyError if unknown."""
        return self._index[name]

    def row(self, name: str) -> Param:
        return self.table[self._index[name]]

    def by_index(self, i: int) -> tuple[Param, float | int]:
        """(row, value) of the i-th parameter. IndexError outside 0..count-1."""
        if not 0 <= i < len(self.table):
            raise IndexError(f"parameter index {i} outside 0..{len(self.table) - 1}")
        p = self.table[i]
        return p, self._values[p.name]

    def get(self, name: str) -> float | int:
        """Current value: int for INT32, float (a float32 value) for REAL32. KeyError if unknown."""
        return self._values[name]

    def is_default(self, name: str) -> bool:
        return self._values[name] == self._defaults[name]

    # -- changes --------------------------------------------------------------------------
    def set_default(self, name: str, value: object) -> None:
        """Change the default of `name` for this boot (e.g. MAV_SYS_ID = instance + 1, as PX4
        SITL does); a value still at the old default follows. ValueError if out of range."""
        p = self.row(name)
        checked, reason = _check(p, value)
        if reason:
            raise ValueError(reason)
        if self.is_default(name):
            self._values[name] = checked
        self._defaults[name] = checked

    def set(self, name: str, value: object) -> tuple[bool, str]:
        """Set `name` in RAM if `value` is valid; otherwise keep the old value.

        Returns
        -------
        (ok, reason)
            reason is "" when ok, else why the value was refused.
        """
        if name not in self._index:
            return False, f"unknown parameter {name!r}"
        p = self.row(name)
        checked, reason = _check(p, value)
        if reason:
            return False, reason
        self._values[name] = checked
        return True, ""

    def reset_to_defaults(self) -> None:
        """Every value back to its default, in RAM (call `save` to persist)."""
        self._values = dict(self._defaults)
        self._saved: bytes | None = None      # the payload last known to be in the EEPROM

    # -- persistence ----------------------------------------------------------------------
    def encode(self) -> bytes:
        """The params payload of the current values (non-defaults only)."""
        return encode_values([(p.key, p.type, self._values[p.name]) for p in self.table
                              if not self.is_default(p.name)])

    def save(self) -> int:
        """Persist the non-default values; returns the payload size in bytes.

        Nothing is written when the stored copy is already equal (no EEPROM wear).

        Raises
        ------
        AreaTooSmall
            Too many non-default values for this board; the stored copy is unchanged.
        """
        payload = self.encode()
        if payload == self._saved:            # the 1 Hz save task: nothing changed since (cheap)
            return len(payload)
        if self.eeprom.read_area(AREA) != payload:
            self.eeprom.write_area(AREA, payload)
        self._saved = payload
        return len(payload)

    def load(self) -> LoadReport:
        """Reset to defaults, then apply the stored values that are still valid."""
        self.reset_to_defaults()
        payload = self.eeprom.read_area(AREA)
        self._saved = None                    # compare with the EEPROM at the next save
        if payload is None:
            return LoadReport("defaults", problem="no valid params copy in the EEPROM")
        try:
            records = decode_values(payload)
        except ValueError as e:
            return LoadReport("defaults", problem=str(e))
        loaded, unknown, rejected = [], [], []
        for key, type_, value in records:
            p = self._by_key.get(key)
            if p is None:
                unknown.append(key)          # from a newer firmware, or a retired key
                continue
            if type_ is None:
                rejected.append((p.name, "stored with an unknown type code"))
                continue
            if type_ != p.type:
                rejected.append((p.name, f"stored as {type_}, the table says {p.type}"))
                continue
            checked, reason = _check(p, value)
            if reason:                       # e.g. the range was narrowed since it was saved
                rejected.append((p.name, reason))
                continue
            self._values[p.name] = checked
            loaded.append(p.name)
        return LoadReport("eeprom", tuple(loaded), tuple(unknown), tuple(rejected))


def _canonical(p: Param, value: float | int) -> float | int:
    return int(value) if p.type == INT32 else to_float32(float(value))


def parse_setting(item: str, table: tuple[Param, ...]) -> tuple[str, int | float]:
    """``NAME=VALUE`` (a ``--param`` at boot) -> (NAME, number), checked against ``table``;
    ValueError naming what is malformed, unknown or out of range. The launcher checks its
    options with it before it starts anything, the boot before it sets anything."""
    name, sep, value = item.partition("=")
    if not sep:
        raise ValueError(f"--param {item}: give NAME=VALUE")
    text = value.strip()
    try:
        number = int(text) if text.lstrip("+-").isdigit() else float(text)
    except ValueError:
        raise ValueError(f"--param {item}: value {value!r} is not a number") from None
    name = name.strip().upper()
    row = next((p for p in table if p.name == name), None)
    if row is None:
        raise ValueError(f"--param {item}: unknown parameter {name!r}")
    _, why = _check(row, number)
    if why:
        raise ValueError(f"--param {item}: {why}")
    return name, number


def _check(p: Param, value: object) -> tuple[float | int | None, str]:
    """(canonical value, "") or (None, reason)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        return None, f"{p.name} needs a number, got {type(value).__name__}"
    if p.type == INT32:
        if not isinstance(value, numbers.Integral):
            return None, f"{p.name} is INT32 and needs an integer, got {value!r}"
        v, lo, hi = int(value), p.min, p.max
    else:
        if not math.isfinite(value):
            return None, f"{p.name} must be finite, got {value!r}"
        try:
            v = to_float32(float(value))
        except OverflowError:                # beyond float32: certainly outside the range
            v = math.copysign(math.inf, value)
        # Compare in float32: a bound like 0.1 must accept float32(0.1).
        lo, hi = to_float32(p.min), to_float32(p.max)
    unit = f" {p.unit}" if p.unit else ""
    if v < lo:
        return None, f"{p.name}={value!r} is below its minimum {p.min}{unit}"
    if v > hi:
        return None, f"{p.name}={value!r} is above its maximum {p.max}{unit}"
    return v, ""
