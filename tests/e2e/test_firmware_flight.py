"""Plant + firmware (in process, tests/e2e/sitl_run.py) flown by a pymavlink ground station over the
firmware's UDP GCS link: arm, take off, hold, land."""
import numpy as np
import pytest

from sitl_plant import truth_log
from tests.ground_station import M, GroundStation
from tests.e2e.sitl_run import InProcessSitl as Sitl

HOLD_S = 20.0
SETTLE_S = 4.0


def fly_hover(tmp_path, ctrl_type: int):
    run = Sitl(tmp_path, plant_args=[], firmware_args=["--wipe"])
    gcs = GroundStation(run.gcs_port, target_system=run.instance + 1)
    try:
        gcs.wait_heartbeat()
        # choose the controller over MAVLink, as a user would
        gcs.conn.mav.param_set_send(gcs.target, 1, b"CTRL_TYPE", float(ctrl_type), M.MAV_PARAM_TYPE_REAL32)
        gcs.wait(lambda m: m.param_id == "CTRL_TYPE", "PARAM_VALUE", 10, "CTRL_TYPE echo")
        assert gcs.arm().result == M.MAV_RESULT_ACCEPTED
        assert gcs.takeoff(2.0).result == M.MAV_RESULT_ACCEPTED
        t_takeoff = gcs.recv("ATTITUDE").time_boot_ms / 1000.0
        gcs.wait_relative_alt(2.0, tol_m=0.1)
        gcs.wait_sim_time(t_takeoff + 3.0 + SETTLE_S + HOLD_S)
        t_land = gcs.recv("ATTITUDE").time_boot_ms / 1000.0
        assert gcs.land().result == M.MAV_RESULT_ACCEPTED
        gcs.wait_disarmed(timeout_s=120)
        # the plant logs the disarmed outputs a tick later; on a loaded machine this process can
        # see the heartbeat before the plant has run that tick, so let sim time pass first
        gcs.wait_sim_time(gcs.recv("ATTITUDE").time_boot_ms / 1000.0 + 0.5)
    finally:
        gcs.close()
        run.stop()
    return truth_log.load(run.truth_path), t_takeoff, t_land, run.log_text()


@pytest.mark.parametrize("ctrl_type, name", [(0, "LQR gain table"), (1, "ISMC tanh")])
def test_take_off_hold_and_land_with_hover_error_below_5_cm(tmp_path, ctrl_type, name):
    t, t_takeoff, t_land, log = fly_hover(tmp_path, ctrl_type)
    ts = t["time_s"]
    i0 = np.searchsorted(ts, t_takeoff)
    start = np.array([t["n_m"][i0], t["e_m"][i0], t["d_m"][i0]])
    hold = (ts > t_land - HOLD_S) & (ts < t_land)
    pos = np.stack([t["n_m"][hold], t["e_m"][hold], t["d_m"][hold]])
    # hover error: truth about the hover point the vehicle settled on (what a person watching sees)
    steady = float(np.sqrt(np.mean(np.sum((pos - pos.mean(axis=1, keepdims=True)) ** 2, axis=0))))
    # absolute: truth against the commanded point, 2 m above the take-off spot; this also carries
    # the GPS-aided estimate's slow drift since take-off, which no controller can see
    commanded = start + np.array([0.0, 0.0, -2.0])
    absolute = float(np.sqrt(np.mean(np.sum((pos - commanded[:, None]) ** 2, axis=0))))
    print(f"{name}: hover RMS error {steady * 100:.1f} cm about the hover point, "
          f"{absolute * 100:.1f} cm against the commanded point, over {HOLD_S:.0f} s")
    height_offset = float(pos[2].mean() - commanded[2])          # NED: positive = too low
    print(f"{name}: mean height offset {height_offset * 100:.2f} cm over the hold")
    assert steady < 0.05, f"{name}: hover RMS error {steady * 100:.1f} cm"
    # truth against the commanded height carries the estimate's own (barometer) error, which no
    # controller sees: a few cm; the controller's own offset is checked on truth in
    # tests/firmware_py/control/test_closed_loop.py (below 1 cm with the default LQI)
    assert abs(height_offset) < 0.05, f"{name}: height offset {height_offset * 100:.2f} cm"
    assert absolute < 0.10, f"{name}: {absolute * 100:.1f} cm from the commanded point"
    assert t["on_ground"][-1] == 1.0 and abs(t["d_m"][-1]) < 1e-9     # landed
    assert t["pwm1_us"][-1] == 1000.0                                  # and disarmed
    assert "Landing detected" in log
