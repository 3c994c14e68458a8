"""What a flight report reads from a FlightLog: truth on the local origin, the reference, the
batteries, modes, texts and the controller's setpoint (logs written here with pymavlink)."""

import numpy as np
import pytest

from gcs_tools.tlog_reader import load
from quadsitl_common.geodesy import ned_to_geodetic
from tests.gcs_tools.tlogs import HOME, M, PX4_TAKEOFF, Tlog, quaternion_wxyz


@pytest.fixture
def tlog(tmp_path):
    return Tlog(tmp_path / "flight.tlog")


def test_truth_is_placed_on_the_estimators_local_origin_and_its_quaternion_read_as_euler(tlog):
    origin_local = (1.0, -2.0, 0.5)                   # home is not at the local origin
    lat, lon, alt = ned_to_geodetic(*origin_local, HOME)
    tlog.attitude(1000)
    tlog.add(lambda m: m.home_position_encode(int(round(lat * 1e7)), int(round(lon * 1e7)),
                                              int(round(alt * 1000)), *origin_local, [1, 0, 0, 0], 0, 0, 0, 0))
    t_lat, t_lon, t_alt = ned_to_geodetic(10.0, 5.0, -2.0, HOME)
    roll, pitch, yaw = 0.1, -0.2, 1.0
    q = quaternion_wxyz(roll, pitch, yaw)
    tlog.add(lambda m: m.hil_state_quaternion_encode(1_000_000, q, 0.01, 0.02, 0.03, int(round(t_lat * 1e7)),
                                                     int(round(t_lon * 1e7)), int(round(t_alt * 1000)),
                                                     150, -50, -20, 0, 0, 0, 0, -1000))
    truth = load(tlog.close()).truth()
    # 10 m north, 5 m east, 2 m up of the local origin (degE7 steps are 1.1 cm)
    assert truth["n_m"][0] == pytest.approx(10.0, abs=0.012)
    assert truth["e_m"][0] == pytest.approx(5.0, abs=0.012)
    assert truth["d_m"][0] == pytest.approx(-2.0, abs=0.002)
    assert (truth["vn_m_s"][0], truth["ve_m_s"][0], truth["vd_m_s"][0]) == pytest.approx((1.5, -0.5, -0.2))
    assert (truth["roll_rad"][0], truth["pitch_rad"][0], truth["yaw_rad"][0]) == pytest.approx((roll, pitch, yaw))
    assert truth.time_s[0] == pytest.approx(1.0)


def test_without_home_position_the_origin_comes_from_global_and_local_pairs(tlog):
    for k in range(3):
        n, e, d = 0.1 * k, 0.2 * k, -k
        lat, lon, alt = ned_to_geodetic(n, e, d, HOME)
        tlog.add(lambda m: m.local_position_ned_encode(1000 * k, n, e, d, 0, 0, 0))
        tlog.add(lambda m: m.global_position_int_encode(1000 * k, int(round(lat * 1e7)), int(round(lon * 1e7)),
                                                        int(round(alt * 1000)), 0, 0, 0, 0, 0))
    origin = load(tlog.close()).local_origin()
    assert origin == pytest.approx(HOME, abs=2e-7)


def test_reference_fields_masked_in_type_mask_are_nan(tlog):
    mask = M.POSITION_TARGET_TYPEMASK_VX_IGNORE | M.POSITION_TARGET_TYPEMASK_VY_IGNORE | \
        M.POSITION_TARGET_TYPEMASK_VZ_IGNORE
    tlog.add(lambda m: m.position_target_local_ned_encode(2000, M.MAV_FRAME_LOCAL_NED, mask, 1, 2, -3,
                                                          9, 9, 9, 0, 0, 0, 0.5, 0))
    ref = load(tlog.close()).reference()
    assert (ref["n_m"][0], ref["e_m"][0], ref["d_m"][0], ref["yaw_rad"][0]) == pytest.approx((1, 2, -3, 0.5))
    assert np.isnan(ref["vn_m_s"][0]) and np.isnan(ref["vd_m_s"][0])


def test_batteries_are_split_by_pack_and_unknown_values_are_nan(tlog):
    tlog.attitude(0)
    cells = [4200, 4100, 4000] + [65535] * 7
    tlog.add(lambda m: m.battery_status_encode(0, 0, 1, 32767, cells, 520, -1, -1, 87))
    tlog.add(lambda m: m.battery_status_encode(1, 0, 1, 32767, [3900] * 3 + [65535] * 7, -1, -1, -1, -1))
    packs = load(tlog.close()).batteries()
    assert set(packs) == {0, 1}
    assert packs[0]["voltage_v"][0] == pytest.approx(12.3)
    assert packs[0]["current_a"][0] == pytest.approx(5.2) and packs[0]["remaining"][0] == pytest.approx(0.87)
    assert np.isnan(packs[1]["current_a"][0]) and np.isnan(packs[1]["remaining"][0])


def test_modes_and_texts_come_with_their_times(tlog):
    tlog.heartbeat()
    tlog.attitude(1000)
    tlog.heartbeat(PX4_TAKEOFF, armed=True)
    tlog.add(lambda m: m.statustext_encode(M.MAV_SEVERITY_INFO, b"Takeoff to 2.0 m"))
    tlog.attitude(3000)
    tlog.heartbeat(armed=True)
    tlog.add(lambda m: m.mission_item_reached_encode(3))
    log = load(tlog.close())
    assert [(s.mode, s.armed) for s in log.modes()] == [("LOITER", False), ("TAKEOFF", True), ("LOITER", True)]
    assert log.modes()[1].t_start_s == pytest.approx(1.0) and log.modes()[1].t_end_s == pytest.approx(3.0)
    assert [(e.time_s, e.text) for e in log.status_texts()] == [(1.0, "Takeoff to 2.0 m")]
    assert [e.text for e in log.mission_events()] == ["reached item 3"]


def test_missing_messages_give_none_not_an_error(tlog):
    tlog.heartbeat()
    tlog.attitude(0)
    log = load(tlog.close())
    assert log.reference() is None and log.truth() is None and log.motors() is None
    assert log.estimate_position() is None and log.batteries() == {}
    assert log.estimate_attitude() is not None


def test_attitude_target_gives_the_controllers_setpoint_in_euler_angles(tlog):
    tlog.heartbeat()
    for k in range(5):
        q = quaternion_wxyz(0.1 * k, -0.05, 1.0)
        tlog.add(lambda m, q=q, k=k: m.attitude_target_encode(1000 + 100 * k, 71, q, 0, 0, 0, 0))
    log = load(tlog.close())
    t = log.attitude_target()
    assert list(t.time_s) == pytest.approx([1.0, 1.1, 1.2, 1.3, 1.4])
    assert list(t["roll_rad"]) == pytest.approx([0.0, 0.1, 0.2, 0.3, 0.4], abs=1e-6)     # float32 q
    assert list(t["pitch_rad"]) == pytest.approx([-0.05] * 5) and list(t["yaw_rad"]) == pytest.approx([1.0] * 5)
