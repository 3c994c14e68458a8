"""A parameter as the ground tools hold it, and its value as text (the .params files and the
``quadsitl param`` command line both read and write it).

A value is an int for the integer MAV_PARAM_TYPEs and a float32 value for REAL32; how it
travels in PARAM_VALUE is :mod:`quadsitl_common.param_encoding`'s job.
"""
from __future__ import annotations

import math
import struct
from dataclasses import dataclass

from quadsitl_common.param_encoding import FLOAT_TYPES, INT_FORMATS, TYPE_NAMES, f32

__all__ = ["ParamValue", "format_value", "parse_value", "same_value"]


@dataclass(frozen=True)
class ParamValue:
    name: str
    value: int | float         # decoded: an int for integer types, a float32 value for REAL32
    type: int                  # MAV_PARAM_TYPE
    index: int = -1            # the vehicle's param_index (-1: not known, e.g. from a file)


def format_value(value: int | float, param_type: int) -> str:
    """Shortest text that reads back as the same value (float32 for REAL32)."""
    if param_type not in FLOAT_TYPES:
        return str(int(value))
    if not math.isfinite(value):
        return repr(float(value))
    for digits in range(1, 10):            # 9 significant digits always round-trip a float32
        text = f"{value:.{digits}g}"
        if f32(float(text)) == f32(value):
            break
    return repr(float(text))               # "100.0", not "1e+02"; "1e-05" stays short


def parse_value(text: str, param: ParamValue) -> int | float:
    """``text`` as a value of ``param``'s type, or ValueError saying why not."""
    if param.type in FLOAT_TYPES:
        try:
            value = float(text)
        except ValueError:
            raise ValueError(f"{param.name} is REAL32: {text!r} is not a number") from None
        if not math.isfinite(value):
            raise ValueError(f"{param.name} is REAL32: {text!r} is not a finite number")
        return value
    try:
        value = int(text, 0)
    except ValueError:
        try:
            as_float = float(text)
        except ValueError:
            raise ValueError(f"{param.name} is {TYPE_NAMES.get(param.type, param.type)}: "
                             f"{text!r} is not a number") from None
        if not (math.isfinite(as_float) and as_float == int(as_float)):
            raise ValueError(f"{param.name} is {TYPE_NAMES.get(param.type, param.type)}: "
                             f"{text!r} is not an integer") from None
        value = int(as_float)
    fmt = INT_FORMATS[param.type]
    try:
        struct.pack(fmt, value)
    except struct.error:
        raise ValueError(f"{param.name} is {TYPE_NAMES[param.type]}: {value} does not fit") from None
    return value


def same_value(a: int | float, b: int | float, param_type: int) -> bool:
    """Equal as the vehicle stores them (float32 for REAL32)."""
    if param_type in FLOAT_TYPES:
        return f32(float(a)) == f32(float(b))
    return int(a) == int(b)
