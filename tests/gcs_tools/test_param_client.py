"""The parameter client: the wire encoding it uses (bytewise, as PX4 and this firmware;
quadsitl_common.param_encoding) and the set/refusal logic against a scripted link."""
import math
import struct

import pytest
from pymavlink import mavutil

from gcs_tools import param_client
from gcs_tools.param_values import ParamValue
from quadsitl_common.param_encoding import decode_value, encode_value

M = mavutil.mavlink
INT32, REAL32 = M.MAV_PARAM_TYPE_INT32, M.MAV_PARAM_TYPE_REAL32


# --------------------------------------------------------------------------- encoding

def test_int32_travels_bytewise_as_the_firmware_sends_it():
    # what firmware_py/gcs/parameters.py puts in PARAM_VALUE.param_value for an INT32 400
    wire = struct.unpack("<f", struct.pack("<i", 400))[0]
    assert wire != 400.0                       # a cast would have sent 400.0
    assert decode_value(wire, INT32) == 400
    assert encode_value(400, INT32) == wire or math.isnan(wire)
    assert struct.pack("<f", encode_value(-7, INT32)) == struct.pack("<i", -7)


@pytest.mark.parametrize("ptype, value", [
    (M.MAV_PARAM_TYPE_UINT8, 200), (M.MAV_PARAM_TYPE_INT8, -100), (M.MAV_PARAM_TYPE_UINT16, 60000),
    (M.MAV_PARAM_TYPE_INT16, -30000), (M.MAV_PARAM_TYPE_UINT32, 4_000_000_000), (INT32, -2**31),
    (INT32, 2**31 - 1), (INT32, 1)])
def test_every_integer_type_round_trips_bytewise(ptype, value):
    assert decode_value(encode_value(value, ptype), ptype) == value


def test_real32_is_the_float_itself_and_ardupilot_casts_integers():
    assert decode_value(encode_value(0.0081, REAL32), REAL32) == struct.unpack("<f", struct.pack("<f", 0.0081))[0]
    assert encode_value(400, INT32, bytewise=False) == 400.0
    assert decode_value(400.0, INT32, bytewise=False) == 400


def test_a_type_that_does_not_fit_a_float32_is_refused():
    with pytest.raises(ValueError, match="cannot travel"):
        decode_value(0.0, M.MAV_PARAM_TYPE_INT64)


# --------------------------------------------------------------------------- set, against a scripted link

class FakeLink:
    """Answers PARAM_SET as the firmware does: echo (new value, or the old one when out of
    range), then the STATUSTEXT with the reason one tick later."""

    def __init__(self, value, lo, hi, ptype=REAL32):
        self.mav = mavutil.mavlink.MAVLink(None)
        self.mav.param_set_send = self._on_set
        self.value, self.lo, self.hi, self.ptype = value, lo, hi, ptype
        self.queue = []
        self.last = {"HEARTBEAT": self.mav.heartbeat_encode(2, 12, 0, 0, 4)}
        self.target_system, self.target_component = 1, 1
        self.sets = []

    def _on_set(self, ts, tc, name, wire, ptype):
        value = decode_value(wire, ptype)
        self.sets.append(value)
        reason = None
        if not self.lo <= value <= self.hi:
            reason = f"{name.decode()}={value!r} is above its maximum {self.hi}"
        else:
            self.value = value
        self.queue.append(self.mav.param_value_encode(name, encode_value(self.value, self.ptype), self.ptype, 1, 0))
        if reason:
            self.queue.append(self.mav.statustext_encode(4, reason.encode()))

    def recv(self, types=None, timeout_s=1.0):
        types = [types] if isinstance(types, str) else types
        while self.queue:
            msg = self.queue.pop(0)
            if types is None or msg.get_type() in types:
                return msg
        return None


def test_set_in_range_is_confirmed_by_the_echo():
    link = FakeLink(4.0, 0.0, 20.0)
    result = param_client.set_param(link, ParamValue("MPC_XY_VEL_MAX", 4.0, REAL32, 0), 3.5)
    assert result.ok and result.value.value == 3.5 and link.value == 3.5


def test_refused_set_reports_the_vehicles_reason_and_old_value():
    link = FakeLink(4.0, 0.0, 20.0)
    result = param_client.set_param(link, ParamValue("MPC_XY_VEL_MAX", 4.0, REAL32, 0), 50.0)
    assert not result.ok
    assert result.value.value == 4.0
    assert result.reason == "MPC_XY_VEL_MAX=50.0 is above its maximum 20.0"


def test_int_set_is_sent_bytewise():
    link = FakeLink(1000, 800, 1400, INT32)
    result = param_client.set_param(link, ParamValue("PWM_MIN", 1000, INT32, 0), 1100)
    assert result.ok and link.sets == [1100] and link.value == 1100
