"""GCS services over their real UDP links (the vehicle in process; the reboot test restarts a real
process), with pymavlink as the client: REQUEST_MESSAGE,
SET_MESSAGE_INTERVAL, PREFLIGHT_STORAGE, the MAVFTP NAK and DO_SET_MODE while flying."""
import math
import struct
import time

import pytest

from firmware_py.gcs import px4_modes
from tests.ground_station import M, GroundStation
from tests.e2e.sitl_run import InProcessSitl, Sitl

FTP_HEADER = struct.Struct("<HBBBBBBI")
LOITER = px4_modes.custom_mode("AUTO", "LOITER")


class Client(GroundStation):
    """The test's ground station; unset command params are NaN, as MAVSDK sends them."""

    def command(self, command, *params, timeout_s=10.0):
        return super().command(command, *params, *[math.nan] * (7 - len(params)), timeout_s=timeout_s)

    def request(self, name, timeout_s=30.0):
        """REQUEST_MESSAGE until the message comes (HOME_POSITION needs a GPS fix first)."""
        msgid = getattr(M, f"MAVLINK_MSG_ID_{name}")
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            ack = self.command(M.MAV_CMD_REQUEST_MESSAGE, msgid)
            if ack.result == M.MAV_RESULT_ACCEPTED:
                return self.wait(lambda m: True, name, 5, name)
            time.sleep(0.2)
        raise TimeoutError(f"{name} never sent")


@pytest.fixture(scope="module")
def vehicle(tmp_path_factory):
    run = InProcessSitl(tmp_path_factory.mktemp("gcs_services"), firmware_args=["--wipe"])
    gcs = Client(run.gcs_port, target_system=run.instance + 1)
    try:
        gcs.wait_heartbeat()
        yield gcs
    finally:
        gcs.close()
        run.stop()


def test_request_message_autopilot_version_and_home_position(vehicle):
    v = vehicle.request("AUTOPILOT_VERSION")
    assert v.capabilities & M.MAV_PROTOCOL_CAPABILITY_MISSION_INT
    assert v.capabilities & M.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
    assert v.uid != 0
    home = vehicle.request("HOME_POSITION")
    assert home.latitude == pytest.approx(-157939000, abs=2000)        # the default home, Brasilia
    assert home.longitude == pytest.approx(-478828000, abs=2000)


def test_set_message_interval_changes_the_attitude_rate(vehicle):
    ack = vehicle.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_ATTITUDE, 200_000)
    assert ack.result == M.MAV_RESULT_ACCEPTED
    vehicle.recv("ATTITUDE")
    stamps = [vehicle.wait(lambda m: True, "ATTITUDE", 10, "attitude").time_boot_ms for _ in range(6)]
    gaps = [b - a for a, b in zip(stamps, stamps[1:])]
    assert all(abs(g - 200) <= 5 for g in gaps[1:]), gaps                 # sim time: 5 Hz
    vehicle.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_ATTITUDE, 0)     # back to 20 Hz
    vehicle.recv("ATTITUDE")
    stamps = [vehicle.wait(lambda m: True, "ATTITUDE", 10, "attitude").time_boot_ms for _ in range(6)]
    assert all(abs(b - a - 50) <= 5 for a, b in zip(stamps[1:], stamps[2:])), stamps


def read_param(vehicle, name):
    vehicle.conn.mav.param_request_read_send(vehicle.target, 1, name.encode(), -1)
    return vehicle.wait(lambda m: m.param_id == name, "PARAM_VALUE", 10, name).param_value


def test_preflight_storage_writes_reads_back_and_resets(vehicle):
    vehicle.conn.mav.param_set_send(vehicle.target, 1, b"MIS_TAKEOFF_ALT", 6.0, M.MAV_PARAM_TYPE_REAL32)
    assert read_param(vehicle, "MIS_TAKEOFF_ALT") == 6.0
    assert vehicle.command(M.MAV_CMD_PREFLIGHT_STORAGE, 1).result == M.MAV_RESULT_ACCEPTED
    vehicle.conn.mav.param_set_send(vehicle.target, 1, b"MIS_TAKEOFF_ALT", 8.0, M.MAV_PARAM_TYPE_REAL32)
    assert read_param(vehicle, "MIS_TAKEOFF_ALT") == 8.0
    # the 1 Hz autosave may have stored 8.0 already; what matters: read gives what the EEPROM has
    assert vehicle.command(M.MAV_CMD_PREFLIGHT_STORAGE, 0).result == M.MAV_RESULT_ACCEPTED
    assert read_param(vehicle, "MIS_TAKEOFF_ALT") in (6.0, 8.0)
    assert vehicle.command(M.MAV_CMD_PREFLIGHT_STORAGE, 2).result == M.MAV_RESULT_ACCEPTED
    assert read_param(vehicle, "MIS_TAKEOFF_ALT") == 2.5


def test_mavftp_open_is_nakked_file_not_found(vehicle):
    data = b"/fs/microsd/log/2026-01-01/00_00_00.ulg"        # no logs: @PARAM/param.pck is served now
    payload = FTP_HEADER.pack(7, 0, 4, len(data), 0, 0, 0, 0) + data        # OpenFileRO, as MAVProxy
    vehicle.conn.mav.file_transfer_protocol_send(0, vehicle.target, 1, list(payload + bytes(251 - len(payload))))
    r = vehicle.wait(lambda m: True, "FILE_TRANSFER_PROTOCOL", 10, "FTP reply")
    seq, session, opcode, size, req_opcode, *_ = FTP_HEADER.unpack_from(bytes(r.payload))
    assert (r.target_system, r.target_component) == (255, 190)
    assert (seq, opcode, size, req_opcode, bytes(r.payload)[12]) == (8, 129, 1, 4, 10)   # NAK FileNotFound


def test_do_set_mode_auto_loiter_while_flying(vehicle):
    assert vehicle.arm().result == M.MAV_RESULT_ACCEPTED
    assert vehicle.takeoff(2.0).result == M.MAV_RESULT_ACCEPTED
    vehicle.wait(lambda m: m.relative_alt > 1000, "GLOBAL_POSITION_INT", 60, "climbing past 1 m")
    ack = vehicle.command(M.MAV_CMD_DO_SET_MODE, 1 | 128, 4, 3)            # as MAVSDK hold()
    assert ack.result == M.MAV_RESULT_ACCEPTED
    hb = vehicle.wait(lambda m: m.get_srcSystem() == vehicle.target and m.custom_mode == LOITER,
                      "HEARTBEAT", 10, "AUTO.LOITER in the heartbeat")
    assert hb.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED
    state = vehicle.wait(lambda m: True, "EXTENDED_SYS_STATE", 10, "landed state")
    assert state.landed_state in (M.MAV_LANDED_STATE_IN_AIR, M.MAV_LANDED_STATE_TAKEOFF)
    assert vehicle.land().result == M.MAV_RESULT_ACCEPTED
    vehicle.wait_disarmed(timeout_s=120)


def test_reboot_restarts_the_firmware_and_keeps_the_eeprom(tmp_path):
    run = Sitl(tmp_path, firmware_args=["--wipe"])
    gcs = Client(run.gcs_port, target_system=run.instance + 1)
    try:
        gcs.wait_heartbeat()
        gcs.conn.mav.param_set_send(gcs.target, 1, b"MIS_TAKEOFF_ALT", 6.0, M.MAV_PARAM_TYPE_REAL32)
        assert read_param(gcs, "MIS_TAKEOFF_ALT") == 6.0
        assert gcs.command(M.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, 1).result == M.MAV_RESULT_ACCEPTED
        deadline = time.monotonic() + 30
        while "rebooting" not in run.log_text() and time.monotonic() < deadline:
            time.sleep(0.1)
        gcs.wait_heartbeat(30)
        assert read_param(gcs, "MIS_TAKEOFF_ALT") == 6.0          # not --wipe'd by the restart
    finally:
        gcs.close()
        codes = run.stop()
    log = run.log_text()
    assert "firmware_py: rebooting" in log and log.count("lockstep; plant at") == 2
    assert codes == (0, 0)
