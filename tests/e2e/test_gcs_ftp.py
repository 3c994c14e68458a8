"""MAVFTP against the real processes (plant + firmware on free ports), with gcs_tools/ftp_client.py:
the gain table the firmware stored at boot reads back as /gains.bin (also by PX4's SD-card path),
its CRC32 is the vehicle's, "/" lists it, MAVProxy's @PARAM/param.pck is served, logs are not; a
re-encoded copy uploads and is installed, garbage and an unstable table are refused with the
vehicle's STATUSTEXT and the stored table stays as it was."""
import dataclasses

import numpy as np
import pytest

from quadsitl_common.mavftp import Err
from firmware_py.storage.gains import decode_table, encode_table
from gcs_tools import ftp_client as fc
from tests.e2e.sitl_run import Sitl
from tests.ground_station import GroundStation


@pytest.fixture(scope="module")
def vehicle(tmp_path_factory):
    run = Sitl(tmp_path_factory.mktemp("gcs_ftp"), firmware_args=["--wipe"])
    gcs = GroundStation(run.gcs_port, target_system=run.instance + 1)
    try:
        gcs.wait_heartbeat()
        yield gcs
    finally:
        gcs.close()
        run.stop()


@pytest.fixture(scope="module")
def stored(vehicle):
    """The table as the firmware stored it at boot (a wiped EEPROM gets the default)."""
    return fc.read_file(vehicle, "/gains.bin", timeout_s=20)


def test_gains_bin_is_the_stored_table(vehicle, stored):
    assert len(stored) > 8 and decode_table(stored)            # a whole, valid table
    assert fc.read_file(vehicle, "/gains.bin", burst=False) == stored
    assert fc.read_file(vehicle, "/fs/microsd/gains.bin") == stored
    assert fc.read_file(vehicle, "gains.bin") == stored


def test_the_vehicles_crc32_is_ours(vehicle, stored):
    assert fc.crc32(vehicle, "/gains.bin") == fc.local_crc32(stored)


def test_root_lists_the_gain_table_with_its_size(vehicle, stored):
    assert fc.DirEntry("gains.bin", False, len(stored)) in fc.list_dir(vehicle, "/")


def test_the_parameter_file_is_served_and_there_are_no_logs(vehicle):
    assert fc.read_file(vehicle, "@PARAM/param.pck")[:2] == b"\x1b\x67"        # tests/e2e/test_ftp_files.py
    with pytest.raises(fc.FtpError) as e:
        fc.list_dir(vehicle, "/fs/microsd/log")
    assert e.value.code == Err.FILE_NOT_FOUND


def test_garbage_is_refused_with_the_reason_and_the_table_kept(vehicle, stored):
    with pytest.raises(fc.FtpError) as e:
        fc.write_file(vehicle, "/gains.bin", b"this is not a gain table at all")
    assert e.value.code == Err.FAIL
    assert str(e.value).startswith("vehicle refused /gains.bin: gain table refused: "), str(e.value)
    corrupt = bytearray(stored)
    corrupt[len(corrupt) // 2] ^= 0x5A
    with pytest.raises(fc.FtpError) as e:
        fc.write_file(vehicle, "/gains.bin", bytes(corrupt))
    assert "CRC" in e.value.reason, e.value.reason
    assert fc.read_file(vehicle, "/gains.bin") == stored


def test_nothing_else_can_change(vehicle, stored):
    with pytest.raises(fc.FtpError) as e:
        fc.write_file(vehicle, "/new.bin", b"x")
    assert e.value.code == Err.FAIL_ERRNO and e.value.errno == 30          # EROFS
    assert fc.read_file(vehicle, "/gains.bin") == stored


def test_a_re_encoded_copy_is_accepted_and_reads_back(vehicle, stored):
    """Needs boot.validate_gain_table (the table's closed-loop check on the firmware's model)."""
    entries = decode_table(stored)
    again = encode_table(entries)
    fc.write_file(vehicle, "/gains.bin", again, timeout_s=20)
    assert fc.read_file(vehicle, "/gains.bin") == again
    assert fc.crc32(vehicle, "/gains.bin") == fc.local_crc32(again)
    if all(hasattr(e, "K") for e in entries):        # a different (still stable) table really replaces it
        stiffer = encode_table([dataclasses.replace(e, K=np.asarray(e.K) * 1.01) for e in entries])
        assert stiffer != again
        fc.write_file(vehicle, "/gains.bin", stiffer, timeout_s=20)
        assert fc.read_file(vehicle, "/gains.bin") == stiffer
        fc.write_file(vehicle, "/gains.bin", again, timeout_s=20)
        assert fc.read_file(vehicle, "/gains.bin") == again


def test_an_unstable_table_is_refused_by_the_firmwares_own_check(vehicle):
    before = fc.read_file(vehicle, "/gains.bin")
    entries = decode_table(before)
    if not all(hasattr(e, "K") for e in entries):
        pytest.skip("GainEntry has no K to zero")
    zeroed = encode_table([dataclasses.replace(e, K=np.zeros_like(e.K)) for e in entries])   # open loop
    with pytest.raises(fc.FtpError) as e:
        fc.write_file(vehicle, "/gains.bin", zeroed)
    assert e.value.reason.startswith("gain table refused: "), e.value.reason
    assert fc.read_file(vehicle, "/gains.bin") == before
