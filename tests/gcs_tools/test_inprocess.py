"""The in-process runner's Python API: deterministic runs, missions stored before boot, clear errors."""
import numpy as np
import pytest

from gcs_tools.inprocess import InProcessError, InProcessVehicle, simulate
from gcs_tools.mission_model import make_item
from gcs_tools.link import M
from quadsitl_common.geodesy import ned_to_geodetic

HOME = (-15.7939, -47.8828, 1172.0)
TAKEOFF = "1:arm;1.5:takeoff 2"


def test_simulate_is_a_pure_function_of_its_arguments():
    a = simulate(duration_s=4, commands=TAKEOFF, seed=5)
    b = simulate(duration_s=4, commands=TAKEOFF, seed=5)
    c = simulate(duration_s=4, commands=TAKEOFF, seed=6)
    assert len(a["time_s"]) == 1601 and a["d_m"].min() < -0.5         # 400 Hz, and it climbs
    assert all(np.array_equal(a[k], b[k]) for k in a)
    assert not np.array_equal(a["d_m"], c["d_m"])                       # the seed is the noise


def test_a_mission_given_to_simulate_is_flown_from_the_board_store():
    lat, lon, _ = ned_to_geodetic(8.0, 0.0, 0.0, HOME)
    items = [make_item(0, M.MAV_CMD_NAV_TAKEOFF, 0.0, 0.0, 3.0), make_item(1, M.MAV_CMD_NAV_WAYPOINT, lat, lon, 3.0),
             make_item(2, M.MAV_CMD_NAV_LAND, lat, lon, 0.0)]
    log = simulate(duration_s=25, commands="1:arm;1.5:mission", seed=1, mission=items)
    assert log["n_m"].max() > 7.0 and log["d_m"].min() < -2.5
    assert log["d_m"][-1] > -0.05 and abs(log["n_m"][-1] - 8.0) < 1.0   # landed at the waypoint


def test_a_mission_too_big_for_the_board_is_refused_naming_the_sizes():
    items = [make_item(i, M.MAV_CMD_NAV_WAYPOINT, HOME[0], HOME[1], 3.0) for i in range(400)]
    with pytest.raises(InProcessError, match="mission not stored: .*400"):
        InProcessVehicle(firmware_args=["--board", "mega2560", "--wipe"], gcs_links=False, mission=items)


def test_bad_plant_and_firmware_options_are_clear_errors():
    with pytest.raises(InProcessError, match="plant: unknown airframe 'nope'"):
        InProcessVehicle(plant_args=["--airframe", "nope"], gcs_links=False)
    with pytest.raises(InProcessError, match="firmware: .*MPC_XY_VEL_MAX"):
        InProcessVehicle(firmware_args=["--param", "MPC_XY_VEL_MAX=-5"], gcs_links=False)
