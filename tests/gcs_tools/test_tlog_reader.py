"""A .tlog read into a FlightLog on the vehicle's clock (gcs_tools.tlog_reader; logs written
here with pymavlink): the time axis, reboots, wraps, which vehicle, damaged files."""
import struct

import numpy as np
import pytest

from gcs_tools.flightlog import FlightLogError
from gcs_tools.tlog_reader import load
from tests.gcs_tools.tlogs import M, Tlog


@pytest.fixture
def tlog(tmp_path):
    return Tlog(tmp_path / "flight.tlog")


def test_times_are_the_vehicles_clock_not_the_tlog_wall_stamps(tlog):
    tlog.heartbeat()                                  # before any time stamp: the start of the axis
    for k in range(10):
        tlog.attitude(1000 + 50 * k)                  # 20 Hz of vehicle time, 1 kHz of wall time
        tlog.heartbeat(armed=k >= 5)
    log = load(tlog.close())
    np.testing.assert_allclose(log.get("ATTITUDE").time_s, 1.0 + 0.05 * np.arange(10))
    hb = log.get("HEARTBEAT").time_s
    assert hb[0] == pytest.approx(1.0) and hb[-1] == pytest.approx(1.45)
    assert log.armed_interval() == pytest.approx((1.25, 1.45))


def test_a_reboot_continues_the_time_axis_instead_of_going_back(tlog):
    for t_ms in (10_000, 10_050, 10_100, 0, 50):
        tlog.attitude(t_ms)
    t = load(tlog.close()).get("ATTITUDE").time_s
    assert np.all(np.diff(t) > 0)
    assert t[3] == pytest.approx(10.1, abs=0.01) and t[4] - t[3] == pytest.approx(0.05)


def test_servo_output_time_is_unwrapped_past_the_uint32_microsecond_limit(tlog):
    t_s = 4300.0                                      # past 2**32 us = 4294.97 s
    tlog.attitude(int(t_s * 1000))
    pwm = [1463, 1000, 2000, 1250] + [0] * 4
    tlog.add(lambda m: m.servo_output_raw_encode(int(t_s * 1e6) % 2**32, 0, *pwm))
    log = load(tlog.close())
    motors = log.motors()
    assert motors.time_s[0] == pytest.approx(t_s)
    # the ESC's reading of the pulse (Velosa 2011 eq. 6.62): 1463 us is the 2.852 V hover voltage
    assert [motors[f"voltage{i}_v"][0] for i in range(1, 5)] == pytest.approx([2.852, 1.0, 5.0, 2.0])
    assert motors["pwm3_us"][0] == 2000


def test_only_the_chosen_autopilot_is_read(tlog):
    tlog.add(lambda m: m.heartbeat_encode(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0),
             sysid=255, compid=190)                   # our own GCS heartbeat, logged too
    tlog.heartbeat(sysid=2)
    tlog.attitude(500, roll=0.2, sysid=2)
    tlog.heartbeat()
    tlog.attitude(1000, roll=0.1)
    path = tlog.close()
    first = load(path)
    assert first.system_id == 2 and first.get("ATTITUDE")["roll"] == pytest.approx([0.2])
    other = load(path, system_id=1)
    assert other.get("ATTITUDE")["roll"] == pytest.approx([0.1])


def test_a_truncated_last_record_and_corrupt_bytes_are_tolerated(tlog):
    tlog.attitude(0)
    tlog.f.write(b"\x00" * 8 + b"garbage that is not mavlink")
    tlog.attitude(50)
    log = load(tlog.close(tail=struct.pack(">Q", 1) + b"\xfd\x1c\x00"))
    assert len(log.get("ATTITUDE")) == 2


def test_unreadable_inputs_are_refused_with_a_clear_error(tmp_path):
    with pytest.raises(FlightLogError, match="no such file"):
        load(tmp_path / "missing.tlog")
    junk = tmp_path / "junk.tlog"
    junk.write_bytes(bytes(range(256)) * 4)
    with pytest.raises(FlightLogError, match="no MAVLink messages from an autopilot"):
        load(junk)
