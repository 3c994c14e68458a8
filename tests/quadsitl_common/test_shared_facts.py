"""The shared facts in quadsitl_common agree with the MAVLink definitions and invert where they must."""
import math
import random

import pytest
from pymavlink.dialects.v20 import common as M

from quadsitl_common import esc, mission_items, param_encoding, px4_sitl, rotations


def test_mission_item_numbers_are_common_xml():
    for name in dir(mission_items):
        value = getattr(mission_items, name)
        if name.startswith("FRAME_"):
            assert getattr(M, "MAV_" + name) == value, name
        elif name.startswith("CMD_"):
            assert getattr(M, "MAV_" + name) == value, name
    assert mission_items.ROI_LOCATION == M.MAV_ROI_LOCATION and mission_items.ROI_NONE == M.MAV_ROI_NONE
    assert mission_items.xy_counts(M.MAV_FRAME_GLOBAL_INT) == 1e7
    assert mission_items.xy_counts(M.MAV_FRAME_LOCAL_NED) == 1e4


def test_param_types_are_common_xml():
    for code, name in param_encoding.TYPE_NAMES.items():
        assert getattr(M, "MAV_PARAM_TYPE_" + name) == code


@pytest.mark.parametrize("ptype,lo,hi", [(1, 0, 255), (2, -128, 127), (3, 0, 65535), (4, -32768, 32767),
                                         (5, 0, 2**32 - 1), (6, -2**31, 2**31 - 1)])
def test_bytewise_integers_round_trip(ptype, lo, hi):
    import struct
    rng = random.Random(ptype)
    for v in [lo, hi, 0 if lo <= 0 else lo] + [rng.randint(lo, hi) for _ in range(200)]:
        bits = struct.unpack("<I", struct.pack(param_encoding.INT_FORMATS[ptype], v).ljust(4, b"\0"))[0]
        if (bits & 0x7FC00000) == 0x7F800000 and bits & 0x003FFFFF:
            continue    # a signalling-NaN pattern: a Python float (pymavlink's too) quiets it
        wire = param_encoding.encode_value(v, ptype)
        assert param_encoding.decode_value(wire, ptype) == v


def test_out_of_range_and_unknown_types_are_refused():
    import struct
    with pytest.raises(struct.error):
        param_encoding.encode_value(256, param_encoding.UINT8)
    with pytest.raises(ValueError, match="MAV_PARAM_TYPE 8"):
        param_encoding.encode_value(1, 8)       # INT64 does not fit a float32 PARAM_VALUE
    assert param_encoding.decode_value(7.0, param_encoding.INT32, bytewise=False) == 7


def test_eq_6_62_both_ends():
    assert esc.volts_to_pulse_us(0.5) == 1000.0
    assert esc.volts_to_pulse_us(1.0) == 1000.0
    assert esc.volts_to_pulse_us(2.852) == pytest.approx(1463.0)
    assert esc.volts_to_pulse_us(9.0) == 2000.0
    assert esc.volts_to_pulse_us(float("nan")) == 1000.0
    for v in (1.0, 1.7, 2.852, 4.2, 5.0):
        assert esc.pulse_us_to_volts(esc.volts_to_pulse_us(v)) == pytest.approx(v)
    assert esc.pulse_us_to_volts(900.0) == 1.0 and esc.pulse_us_to_volts(2500.0) == 5.0


def test_rotations_invert():
    rng = random.Random(3)
    for _ in range(500):
        e = (rng.uniform(-1.5, 1.5), rng.uniform(-1.5, 1.5), rng.uniform(-3.1, 3.1))
        assert rotations.euler_from_quat(*rotations.quat_from_euler(*e)) == pytest.approx(e, abs=1e-9)
    assert rotations.wrap_pi(3 * math.pi / 2) == pytest.approx(-math.pi / 2)
    assert rotations.wrap_pi(-7.0) == pytest.approx(-7.0 + 2 * math.pi)


def test_instance_ports():
    p = px4_sitl.ports(3)
    assert (p.sim, p.gcs, p.gcs_local, p.api, p.api_local) == (4563, 14553, 18573, 14543, 14583)
    with pytest.raises(ValueError):
        px4_sitl.ports(-1)
