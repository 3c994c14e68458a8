"""PARAM_VALUE / PARAM_SET value encoding (MAVLink parameter protocol, mavlink.io).

A parameter travels in a float32 ``param_value``. With bytewise encoding (PX4, and what the
firmware advertises with MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE) an integer sits in
the low bytes of the float's four, little-endian; with C-cast encoding (ArduPilot) it is
the float nearest to the integer. Written once for the firmware's parameter service and the
ground tools.
"""
from __future__ import annotations

import struct

# MAV_PARAM_TYPE (common.xml): plain ints, checked against pymavlink by the tests
UINT8, INT8, UINT16, INT16, UINT32, INT32, REAL32 = 1, 2, 3, 4, 5, 6, 9

INT_FORMATS = {UINT8: "<B", INT8: "<b", UINT16: "<H", INT16: "<h", UINT32: "<I", INT32: "<i"}
FLOAT_TYPES = frozenset({REAL32})
TYPE_NAMES = {UINT8: "UINT8", INT8: "INT8", UINT16: "UINT16", INT16: "INT16", UINT32: "UINT32",
              INT32: "INT32", REAL32: "REAL32"}


def f32(x: float) -> float:
    """``x`` rounded to float32, as it travels."""
    return struct.unpack("<f", struct.pack("<f", x))[0]


def _check(param_type: int) -> None:
    if param_type not in FLOAT_TYPES and param_type not in INT_FORMATS:
        raise ValueError(f"MAV_PARAM_TYPE {param_type} cannot travel in a float32 PARAM_VALUE")


def decode_value(wire: float, param_type: int, *, bytewise: bool = True) -> int | float:
    """The value a ``param_value`` float carries for ``param_type``."""
    _check(param_type)
    if param_type in FLOAT_TYPES:
        return wire
    if not bytewise:
        return int(wire)
    fmt = INT_FORMATS[param_type]
    return struct.unpack(fmt, struct.pack("<f", wire)[:struct.calcsize(fmt)])[0]


def encode_value(value: int | float, param_type: int, *, bytewise: bool = True) -> float:
    """The ``param_value`` float that carries ``value`` as ``param_type`` (inverse of decode_value).
    Raises struct.error for an integer outside the type's range."""
    _check(param_type)
    if param_type in FLOAT_TYPES:
        return f32(float(value))
    if not bytewise:
        return float(int(value))
    raw = struct.pack(INT_FORMATS[param_type], int(value)).ljust(4, b"\x00")
    return struct.unpack("<f", raw)[0]
