"""The in-process runner flies the UDP lockstep's trajectory, bit for bit (same seed, same EEPROM)."""
import shutil

import numpy as np
import pytest

from firmware_py.hal.storage import FileStorage
from firmware_py.storage.mission_store import DatamanStore, MissionItem, dataman_bytes
from gcs_tools.inprocess import InProcessVehicle
from sitl_plant import truth_log
from tests.e2e.sitl_run import Sitl

HOME_LAT, HOME_LON = -15.7939, -47.8828
GLOBAL_REL, TAKEOFF, WAYPOINT, LAND = 3, 22, 16, 21
SCHEDULE = "2.5:arm;3:mission"


def short_mission():
    """Take off to 3 m, fly 6 m north and 4 m east, land there."""
    north, east = HOME_LAT + 6 / 111_320, HOME_LON + 4 / 107_150
    return [MissionItem(0, GLOBAL_REL, TAKEOFF, (0.0, 0.0, 0.0, float("nan")), round(HOME_LAT * 1e7),
                        round(HOME_LON * 1e7), 3.0),
            MissionItem(1, GLOBAL_REL, WAYPOINT, (0.0, 0.5, 0.0, float("nan")), round(north * 1e7),
                        round(east * 1e7), 3.0),
            MissionItem(2, GLOBAL_REL, LAND, (0.0, 0.0, 0.0, float("nan")), round(north * 1e7),
                        round(east * 1e7), 0.0)]


@pytest.fixture
def images(tmp_path):
    """An EEPROM image with its default gain table and a dataman store holding the mission."""
    base = tmp_path / "base"
    base.mkdir()
    v = InProcessVehicle(plant_args=["--duration", "0.05"], firmware_args=["--wipe"], workdir=base,
                         gcs_links=False, log=open(base / "boot.log", "w"))
    v.run()
    v.close()
    eeprom = base / "eeprom-0.bin"
    DatamanStore(FileStorage(f"{eeprom}.dataman", dataman_bytes())).save(short_mission())
    return eeprom


def copy_images(eeprom, d):
    d.mkdir()
    for src in (eeprom, eeprom.with_name(eeprom.name + ".dataman")):
        shutil.copy(src, d / src.name)
    return d / eeprom.name


def test_in_process_run_equals_the_udp_lockstep_run(tmp_path, images):
    duration = ["--duration", "30"]
    udp_eeprom = copy_images(images, tmp_path / "udp")
    run = Sitl(tmp_path / "udp", seed=3, plant_args=duration, firmware_args=["--commands", SCHEDULE],
               eeprom=udp_eeprom)
    run.procs.plant.wait(timeout=300)
    run.stop()
    udp = truth_log.load(run.truth_path)
    log = run.log_text()
    assert "scheduled mission: accepted" in log, log[-2000:]

    ip_eeprom = copy_images(images, tmp_path / "ip")
    v = InProcessVehicle(plant_args=duration, firmware_args=["--eeprom", str(ip_eeprom), "--commands", SCHEDULE],
                         seed=3, instance=run.instance, gcs_links=False, log=open(tmp_path / "ip.log", "w"))
    v.run()
    v.close()
    ip = v.truth()

    assert len(ip["time_s"]) == len(udp["time_s"]) == 12001
    assert udp["d_m"].min() < -2.5                                  # it took off to the mission's 3 m
    assert udp["n_m"].max() > 5.0 and udp["e_m"].max() > 3.0        # and flew the leg
    for col in truth_log.COLUMNS:
        assert np.array_equal(ip[col], udp[col]), col
