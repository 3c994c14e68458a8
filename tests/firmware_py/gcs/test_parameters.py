"""The parameter protocol: list (paced, with count and index), read by name or index, set with
range check and a PARAM_VALUE echo of the row's type also when refused, bytewise INT32; and
MAV_CMD_PREFLIGHT_STORAGE (an EEPROM write that takes time is acked IN_PROGRESS first)."""
import struct

import pytest

from quadsitl_common.mavlink_udp import mavlink as M
from tests.firmware_py.gcs.fakes import Bench, ack, of_type


@pytest.fixture
def b():
    return Bench()


def as_int(wire: float) -> int:
    return struct.unpack("<i", struct.pack("<f", wire))[0]


def test_list_is_paced_and_complete_with_count_and_index(b):
    b.send(b.client.param_request_list_encode(1, 1))
    first = of_type(b.tick(), "PARAM_VALUE")
    assert 0 < len(first) < b.params.count                          # not all in one tick
    values = list(first)
    for _ in range(50):
        values += of_type(b.tick(), "PARAM_VALUE")
    assert sorted(v.param_index for v in values) == list(range(b.params.count))
    assert {v.param_count for v in values} == {b.params.count}


def test_read_by_name_and_by_index(b):
    b.send(b.client.param_request_read_encode(1, 1, b"MIS_TAKEOFF_ALT", -1))
    (v,) = of_type(b.tick(), "PARAM_VALUE")
    assert (v.param_id, v.param_value, v.param_type) == ("MIS_TAKEOFF_ALT", 2.5, M.MAV_PARAM_TYPE_REAL32)
    b.send(b.client.param_request_read_encode(1, 1, b"", v.param_index))
    assert of_type(b.tick(), "PARAM_VALUE")[0].param_id == "MIS_TAKEOFF_ALT"


def test_int32_is_encoded_bytewise(b):
    b.send(b.client.param_request_read_encode(1, 1, b"COM_DL_LOSS_T", -1))
    (v,) = of_type(b.tick(), "PARAM_VALUE")
    assert v.param_type == M.MAV_PARAM_TYPE_INT32 and as_int(v.param_value) == 10


def test_set_in_range_is_echoed_on_every_link(b):
    b.send(b.client.param_set_encode(1, 1, b"MPC_XY_VEL_MAX", 3.0, M.MAV_PARAM_TYPE_REAL32))
    b.tick()
    for link in b.links:
        assert any(b"MPC_XY_VEL_MAX" in d for d in link.sent)
    assert b.params.get("MPC_XY_VEL_MAX") == 3.0


def test_set_out_of_range_is_refused_with_the_old_value_echoed_and_a_reason(b):
    b.send(b.client.param_set_encode(1, 1, b"MPC_XY_VEL_MAX", 99.0, M.MAV_PARAM_TYPE_REAL32))
    out = b.tick()
    (v,) = of_type(out, "PARAM_VALUE")
    assert (v.param_value, v.param_type) == (4.0, M.MAV_PARAM_TYPE_REAL32)
    assert "maximum" in of_type(out, "STATUSTEXT")[0].text


def test_int_set_bytewise_and_refused_int_echo_keeps_its_type(b):
    wire = struct.unpack("<f", struct.pack("<i", 30))[0]
    b.send(b.client.param_set_encode(1, 1, b"COM_DL_LOSS_T", wire, M.MAV_PARAM_TYPE_INT32))
    (v,) = of_type(b.tick(), "PARAM_VALUE")
    assert as_int(v.param_value) == 30 and b.params.get("COM_DL_LOSS_T") == 30
    b.send(b.client.param_set_encode(1, 1, b"COM_DL_LOSS_T", struct.unpack("<f", struct.pack("<i", 1))[0],
                                     M.MAV_PARAM_TYPE_INT32))
    (v,) = of_type(b.tick(), "PARAM_VALUE")
    assert v.param_type == M.MAV_PARAM_TYPE_INT32 and as_int(v.param_value) == 30


@pytest.mark.parametrize("ptype, raw, expected", [
    (M.MAV_PARAM_TYPE_INT8, struct.pack("<b", -1) + b"\0\0\0", None),        # -1: below the minimum
    (M.MAV_PARAM_TYPE_UINT8, struct.pack("<B", 20) + b"\0\0\0", 20),
    (M.MAV_PARAM_TYPE_INT16, struct.pack("<h", 25) + b"\0\0", 25),
    (M.MAV_PARAM_TYPE_UINT16, struct.pack("<H", 40) + b"\0\0", 40),
])
def test_narrow_integer_types_are_read_from_their_own_bytes(b, ptype, raw, expected):
    """Bytewise encoding puts an INT8/INT16 in the low bytes: -1 as INT8 is 0xFF, not 255."""
    wire = struct.unpack("<f", raw)[0]
    b.send(b.client.param_set_encode(1, 1, b"COM_DL_LOSS_T", wire, ptype))
    b.tick()
    assert b.params.get("COM_DL_LOSS_T") == (expected if expected is not None else 10)


def test_params_for_another_component_are_ignored(b):
    b.send(b.client.param_request_read_encode(1, 100, b"MIS_TAKEOFF_ALT", -1))
    assert of_type(b.tick(), "PARAM_VALUE") == []


def test_an_unknown_parameter_gets_no_value_but_a_statustext_every_time(b):
    """As PX4: no PARAM_VALUE, and "[pm] unknown param: NAME" each time (a script's typo shows)."""
    for _ in range(2):
        b.send(b.client.param_request_read_encode(1, 1, b"NO_SUCH", -1))
        out = b.tick()
        assert of_type(out, "PARAM_VALUE") == []
        assert [m.text for m in of_type(out, "STATUSTEXT")] == ["[pm] unknown param: NO_SUCH"]
    b.send(b.client.param_set_encode(1, 1, b"NO_SUCH", 1.0, M.MAV_PARAM_TYPE_REAL32))
    assert [m.text for m in of_type(b.tick(), "STATUSTEXT")] == ["[pm] unknown param: NO_SUCH"]
    b.send(b.client.param_request_read_encode(1, 1, b"", 999))
    assert [m.text for m in of_type(b.tick(), "STATUSTEXT")] == ["[pm] unknown param ID: 999"]


def test_preflight_storage_write_read_and_reset(b):
    b.params.set("MIS_TAKEOFF_ALT", 7.0)
    assert ack(b.command(M.MAV_CMD_PREFLIGHT_STORAGE, 1), 245).result == M.MAV_RESULT_ACCEPTED
    b.params.set("MIS_TAKEOFF_ALT", 9.0)                           # in RAM only
    b.command(M.MAV_CMD_PREFLIGHT_STORAGE, 0)                      # read back what was written
    assert b.params.get("MIS_TAKEOFF_ALT") == 7.0
    b.command(M.MAV_CMD_PREFLIGHT_STORAGE, 2)
    assert b.params.get("MIS_TAKEOFF_ALT") == 2.5
    b.command(M.MAV_CMD_PREFLIGHT_STORAGE, 0)
    assert b.params.get("MIS_TAKEOFF_ALT") == 2.5                  # the reset was written too


def test_preflight_storage_read_or_reset_refused_while_armed(b):
    b.commander.armed = True
    assert ack(b.command(M.MAV_CMD_PREFLIGHT_STORAGE, 2), 245).result == M.MAV_RESULT_TEMPORARILY_REJECTED
    assert ack(b.command(M.MAV_CMD_PREFLIGHT_STORAGE, 1), 245).result == M.MAV_RESULT_ACCEPTED


def test_an_eeprom_write_that_takes_time_is_acked_in_progress_then_accepted():
    b = Bench(board="mega2560")                   # ATmega2560 EEPROM: 3.3 ms a byte
    b.params.set("MIS_TAKEOFF_ALT", 7.0)
    b.params.set("MPC_XY_VEL_MAX", 3.0)
    first = ack(b.command(M.MAV_CMD_PREFLIGHT_STORAGE, 1), 245)
    assert first.result == M.MAV_RESULT_IN_PROGRESS
    finals, t = [], 0
    while not finals and t < 400:
        finals = of_type(b.tick(), "COMMAND_ACK")
        t += 1
    assert finals[0].result == M.MAV_RESULT_ACCEPTED and finals[0].progress == 100
    assert 5 < t < 400                            # tens of bytes: tens of ms of simulated time
    b.params.set("MIS_TAKEOFF_ALT", 9.0)
    b.command(M.MAV_CMD_PREFLIGHT_STORAGE, 0)
    assert b.params.get("MIS_TAKEOFF_ALT") == 7.0


def test_fram_writes_are_acked_accepted_at_once(b):
    b.params.set("MIS_TAKEOFF_ALT", 7.0)
    assert ack(b.command(M.MAV_CMD_PREFLIGHT_STORAGE, 1), 245).result == M.MAV_RESULT_ACCEPTED


def test_a_reset_to_defaults_announces_every_value_on_every_link(b):
    b.send(b.client.param_set_encode(1, 1, b"MPC_XY_VEL_MAX", 3.0, M.MAV_PARAM_TYPE_REAL32))
    b.tick()
    b.send(b.client.command_long_encode(1, 1, M.MAV_CMD_PREFLIGHT_STORAGE, 0, 2, 0, 0, 0, 0, 0, 0))
    seen = {0: [], 1: []}
    for _ in range(20):
        b.clock.t_us += 2500
        for lk in b.links:
            lk.sent.clear()
        b.gcs.update()
        for k, lk in enumerate(b.links):
            seen[k] += [m for d in lk.sent for m in b.rx.parse_buffer(d) or [] if m.get_type() == "PARAM_VALUE"]
    for k in (0, 1):                                   # the other link's GCS learns the defaults too
        assert len({v.param_index for v in seen[k]}) == b.params.count
        assert [v.param_value for v in seen[k] if v.param_id == "MPC_XY_VEL_MAX"] == [4.0]
