"""The firmware's emulated EEPROM across restarts, power cuts and corruption. The vehicle runs in
process (tests/e2e/sitl_run.py), except where a real process must die inside a write."""
import subprocess
import sys
import time

from tests.ground_station import M, GroundStation
from tests.e2e.sitl_run import InProcessSitl, Sitl


def set_param(tmp_path, eeprom, name, value, *, extra_fw=()):
    run = InProcessSitl(tmp_path, eeprom=eeprom, firmware_args=list(extra_fw))
    gcs = GroundStation(run.gcs_port, target_system=run.instance + 1)
    try:
        gcs.wait_heartbeat()
        gcs.conn.mav.param_set_send(gcs.target, 1, name.encode(), value, M.MAV_PARAM_TYPE_REAL32)
        echo = gcs.wait(lambda m: m.param_id == name, "PARAM_VALUE", 10, f"{name} echo")
        gcs.wait_sim_time(echo_time(gcs) + 1.5)          # the 1 Hz save task runs
    finally:
        gcs.close()
        codes = run.stop()
    return echo, codes, run


def echo_time(gcs):
    return gcs.recv("ATTITUDE").time_boot_ms / 1000.0


def read_param(tmp_path, eeprom, name):
    run = InProcessSitl(tmp_path, eeprom=eeprom)
    gcs = GroundStation(run.gcs_port, target_system=run.instance + 1)
    try:
        gcs.wait_heartbeat()
        gcs.conn.mav.param_request_read_send(gcs.target, 1, name.encode(), -1)
        return gcs.wait(lambda m: m.param_id == name, "PARAM_VALUE", 10, f"{name} value").param_value, run
    finally:
        gcs.close()
        run.stop()


def test_a_parameter_set_over_mavlink_survives_a_restart(tmp_path):
    eeprom = tmp_path / "eeprom.bin"
    echo, codes, _ = set_param(tmp_path, eeprom, "MPC_XY_VEL_MAX", 3.25)
    assert echo.param_value == 3.25
    assert codes[0] == 0                     # clean shutdown
    value, _ = read_param(tmp_path, eeprom, "MPC_XY_VEL_MAX")
    assert value == 3.25


def test_an_out_of_range_value_is_refused_and_the_old_one_kept(tmp_path):
    eeprom = tmp_path / "eeprom.bin"
    echo, _, _ = set_param(tmp_path, eeprom, "MPC_XY_VEL_MAX", 99.0)
    assert echo.param_value == 4.0           # the echo carries the value still in force
    value, _ = read_param(tmp_path, eeprom, "MPC_XY_VEL_MAX")
    assert value == 4.0


def test_killed_during_a_save_restarts_with_the_old_or_the_new_value_never_garbage(tmp_path):
    eeprom = tmp_path / "eeprom.bin"
    set_param(tmp_path, eeprom, "MPC_XY_VEL_MAX", 3.0)
    seen = set()
    for cut in (1, 7, 20, 40, 63):          # a parameter save writes one 64-byte line
        # the fault hook stops the process (exit 70) after `cut` bytes of the next flush
        run = Sitl(tmp_path, eeprom=eeprom, firmware_args=["--fault-after-bytes", str(cut)])
        gcs = GroundStation(run.gcs_port, target_system=run.instance + 1)
        try:
            gcs.wait_heartbeat()
            gcs.conn.mav.param_set_send(gcs.target, 1, b"MPC_XY_VEL_MAX", 2.0, M.MAV_PARAM_TYPE_REAL32)
            deadline = time.monotonic() + 30
            while run.procs.firmware.poll() is None and time.monotonic() < deadline:
                time.sleep(0.05)
            assert run.procs.firmware.returncode == 70
        finally:
            gcs.close()
            run.stop()
        value, _ = read_param(tmp_path, eeprom, "MPC_XY_VEL_MAX")
        assert value in (3.0, 2.0)
        seen.add(value)
        if value == 2.0:                        # put the old value back for the next cut
            set_param(tmp_path, eeprom, "MPC_XY_VEL_MAX", 3.0)
    assert seen == {3.0, 2.0} or seen == {3.0}


def test_a_corrupt_eeprom_file_is_reported_kept_aside_and_defaults_used(tmp_path):
    eeprom = tmp_path / "eeprom.bin"
    set_param(tmp_path, eeprom, "MPC_XY_VEL_MAX", 3.0)
    data = bytearray(eeprom.read_bytes())
    data[0:4] = b"JUNK"                          # a foreign header
    eeprom.write_bytes(bytes(data))
    value, run = read_param(tmp_path, eeprom, "MPC_XY_VEL_MAX")
    assert value == 4.0                          # default
    log = run.log_text()
    assert "EEPROM image rejected" in log and "kept aside" in log
    assert list(tmp_path.glob("eeprom.bin.bad-*"))


def test_one_bad_area_is_named_and_the_others_kept(tmp_path):
    eeprom = tmp_path / "eeprom.bin"
    set_param(tmp_path, eeprom, "MPC_XY_VEL_MAX", 3.0)
    from firmware_py.storage.eeprom import layout
    gains = layout("pixhawk")["gains"]
    data = bytearray(eeprom.read_bytes())
    for off in gains.slots:
        for k in range(off + 20, off + 60):
            data[k] ^= 0x5A
    eeprom.write_bytes(bytes(data))
    value, run = read_param(tmp_path, eeprom, "MPC_XY_VEL_MAX")
    assert value == 3.0                          # params area intact
    assert "area 'gains' is corrupt" in run.log_text()
    assert "designed the default hover LQI" in run.log_text()


def test_bad_options_are_one_line():
    r = subprocess.run([sys.executable, "-m", "firmware_py", "--board", "avr"], capture_output=True,
                       text=True, timeout=30)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1
    r = subprocess.run([sys.executable, "-m", "firmware_py", "--commands", "x:fly"], capture_output=True,
                       text=True, timeout=30)
    assert r.returncode == 2 and "expected TIME_S:VERB" in r.stderr
