"""Start-up options of the firmware process that fail before it opens any socket."""
import subprocess
import sys


def run_firmware(tmp_path, *args):
    return subprocess.run([sys.executable, "-m", "firmware_py", "--eeprom", str(tmp_path / "e.bin"), *args],
                          capture_output=True, text=True, timeout=60)


def test_a_boot_parameter_out_of_range_or_unknown_stops_with_the_reason(tmp_path):
    r = run_firmware(tmp_path, "--param", "MPC_XY_VEL_MAX=99")
    assert r.returncode == 2 and "--param MPC_XY_VEL_MAX=99" in r.stderr and "above its maximum" in r.stderr
    r = run_firmware(tmp_path, "--param", "NO_SUCH_PARAM=1")
    assert r.returncode == 2 and "unknown parameter 'NO_SUCH_PARAM'" in r.stderr
    r = run_firmware(tmp_path, "--param", "CTRL_TYPE=ismc")
    assert r.returncode == 2 and "not a number" in r.stderr



def test_boot_parameters_of_both_types_are_parsed_as_their_type():
    from firmware_py import boot
    from firmware_py.hal.storage import MemoryStorage
    from firmware_py.storage.boards import BOARDS
    from firmware_py.storage.eeprom import Eeprom
    eeprom = Eeprom(MemoryStorage(BOARDS["pixhawk"].storage_bytes), "pixhawk")
    eeprom.mount(lambda: None)
    params = boot.load_params(eeprom, lambda text: None)
    boot.apply_boot_params(params, ["CTRL_TYPE=1", "mpc_xy_vel_max=3.5"])
    assert (params.get("CTRL_TYPE"), params.get("MPC_XY_VEL_MAX")) == (1, 3.5)
    import pytest
    with pytest.raises(ValueError, match="NAME=VALUE"):
        boot.apply_boot_params(params, ["CTRL_TYPE"])
