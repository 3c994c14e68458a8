"""``quadsitl report`` on a real recorded flight: plant + firmware in lockstep, a pymavlink
ground station logging a .tlog with the plant's truth enabled, take-off to 2 m, hold, land."""
import argparse
import math

import pytest

from gcs_tools import metrics as mt
from gcs_tools import report
from gcs_tools.record import TlogRecorder
from gcs_tools.report_metrics import compute_metrics
from gcs_tools.tlog_reader import load
from tests.ground_station import M, GroundStation
from tests.e2e.sitl_run import Sitl

HEIGHT_M = 2.0
HOLD_S = 10.0
STREAM_US = 20_000          # 50 Hz truth and motor outputs (defaults: truth off, SERVO_OUTPUT_RAW 5 Hz)


@pytest.fixture(scope="module")
def flight_log(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("report_flight")
    run = Sitl(tmp, firmware_args=["--wipe"])
    gcs = GroundStation(run.gcs_port, target_system=run.instance + 1)
    path = tmp / "sortie.tlog"
    recorder = TlogRecorder(gcs.conn, path)
    try:
        gcs.wait_heartbeat()
        for msg_id in (M.MAVLINK_MSG_ID_HIL_STATE_QUATERNION, M.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW):
            assert gcs.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, msg_id, STREAM_US).result == M.MAV_RESULT_ACCEPTED
        gcs.arm()
        t0 = gcs.recv("ATTITUDE").time_boot_ms / 1000
        assert gcs.takeoff(HEIGHT_M).result == M.MAV_RESULT_ACCEPTED
        gcs.wait_relative_alt(HEIGHT_M, tol_m=0.1)
        gcs.wait_sim_time(t0 + 3 + HOLD_S)
        assert gcs.land().result == M.MAV_RESULT_ACCEPTED
        gcs.wait_disarmed()
        gcs.wait_sim_time(gcs.recv("ATTITUDE").time_boot_ms / 1000 + 1)
    finally:
        recorder.close()
        gcs.close()
        run.stop()
    return path


def run_cli(argv):
    ap = argparse.ArgumentParser(prog="quadsitl")
    sub = ap.add_subparsers(dest="cmd", required=True)
    report.register(sub)
    args = ap.parse_args(argv)
    return args.func(args)


def test_report_of_a_real_flight_writes_every_plot_and_the_page(flight_log, capsys):
    assert run_cli(["report", str(flight_log)]) == 0
    out_dir = flight_log.with_name("sortie-report")
    pngs = sorted(p.name for p in out_dir.glob("*.png"))
    assert pngs == ["attitude_error.png", "battery.png", "estimator_vs_truth.png", "modes.png", "motors.png",
                    "position_error.png", "track_3d.png", "track_map.png"]
    assert all((out_dir / p).stat().st_size > 10_000 for p in pngs)
    page = (out_dir / "report.html").read_text()
    assert page.count("data:image/png;base64,") == len(pngs)
    out = capsys.readouterr().out
    assert "skipped" not in out
    assert "Takeoff to 2.0 m" in page                       # the vehicle's own STATUSTEXT


def test_metrics_of_a_real_hover_are_plausible(flight_log):
    log = load(flight_log)
    table, seg = compute_metrics(log)
    print(mt.format_table(table))
    assert any(n == "outputs: truth (HIL_STATE_QUATERNION)" for n in table.notes)
    # the take-off found on the reference: a climb to the commanded height, then the hold
    assert seg.takeoff_height_m == pytest.approx(HEIGHT_M, abs=0.1)
    assert seg.takeoff[1] - seg.takeoff[0] > HOLD_S
    # a well-damped climb, close to the commanded height. The 2 % band is +-4 cm, the size of
    # the hover wander that GPS noise gives the estimate (and so the truth): t_s(2%) may be
    # late or n/a, but the climb is inside +-10 cm (5 %) within seconds
    assert table.overshoot_z < 0.15
    hold_s = seg.takeoff[1] - seg.takeoff[0]
    assert not math.isfinite(table.settling_time_z_s) or 0 < table.settling_time_z_s < hold_s
    z = log.truth().between(*seg.takeoff)
    height = -z["d_m"]
    t_s5 = mt.settling_time(z.time_s, height, t_start_s=seg.takeoff[0], initial=height[0],
                                   final=seg.takeoff_height_m, band=0.05)
    assert 0 < t_s5 < 6.0
    assert abs(table.ess_z_m) < 0.15
    # holding still: centimetre sway, within seed 000's inspection limits (4 m/s, 1.309 rad/s)
    assert table.amplitude_x_m < 0.1 and table.amplitude_y_m < 0.1
    assert abs(table.mean_error_x_m) < 0.1 and abs(table.mean_error_y_m) < 0.1
    assert table.max_linear_speed_m_s < 0.5
    assert table.max_angular_speed_rad_s < 0.3
    # u_i: the motors near the hover voltage (2.85 V) the whole flight: ISu ~ 4 V_h^2 T
    duration = seg.flight[1] - seg.flight[0]
    assert math.sqrt(table.isu / (4 * duration)) == pytest.approx(2.85, abs=0.3)
    assert 0 < table.iadu < 100
    for key in ("ise_x", "ise_y", "ise_z", "ise_phi", "ise_theta", "ise_psi"):
        assert 0 <= getattr(table, key) < 1.0, key
