"""A parameter's value as text: the shortest float32 text, and parsing checked against the type."""
import struct

import pytest
from pymavlink import mavutil

from gcs_tools.param_values import ParamValue, format_value, parse_value

M = mavutil.mavlink
INT32, REAL32 = M.MAV_PARAM_TYPE_INT32, M.MAV_PARAM_TYPE_REAL32


def test_format_value_is_the_shortest_text_that_reads_back_the_float32():
    f32 = lambda v: struct.unpack("<f", struct.pack("<f", v))[0]   # noqa: E731
    assert format_value(f32(0.0081), REAL32) == "0.0081"
    assert format_value(f32(100.0), REAL32) == "100.0"
    assert format_value(f32(4e-5), REAL32) == "4e-05"
    assert format_value(1000, INT32) == "1000"


def test_parse_value_checks_the_type():
    real, integer = ParamValue("MPC_XY_VEL_MAX", 4.0, REAL32), ParamValue("PWM_MIN", 1000, INT32)
    assert parse_value("3.5", real) == 3.5
    assert parse_value("1100", integer) == 1100 and parse_value("1100.0", integer) == 1100
    with pytest.raises(ValueError, match="PWM_MIN is INT32: '1.5' is not an integer"):
        parse_value("1.5", integer)
    with pytest.raises(ValueError, match="'fast' is not a number"):
        parse_value("fast", real)
    with pytest.raises(ValueError, match="not a finite number"):
        parse_value("nan", real)
    with pytest.raises(ValueError, match="does not fit"):
        parse_value(str(2**31), integer)
