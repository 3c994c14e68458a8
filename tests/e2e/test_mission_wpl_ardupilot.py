"""WPL files written for ArduPilot against the real firmware: a copter mission of commands flown
here (take-off, CONDITION_YAW, waypoint, DO_SET_SERVO, DO_CHANGE_SPEED, LOITER_TIME, RTL) is
uploaded and verifies; one with DO_SET_RELAY, CONDITION_DELAY and NAV_SPLINE_WAYPOINT is refused
in one message naming all three, and the vehicle keeps the mission it had."""
from tests.e2e.sitl_run import Sitl
from tests.e2e.test_gcs_tools_mission import quadsitl
from tests.gcs_tools.mission_fixtures import wpl, write
from tests.gcs_tools.test_mission_wpl_ardupilot import FLOWN, ardupilot_only


def test_ardupilot_wpl_flown_commands_go_through_the_others_refused_in_one_message(tmp_path, capsys):
    flown = write(tmp_path, "copter.waypoints", wpl(*FLOWN))
    refused = write(tmp_path, "ap.waypoints", ardupilot_only())
    run = Sitl(tmp_path, firmware_args=["--wipe"])
    master = f"udpin:127.0.0.1:{run.gcs_port}"
    try:
        assert quadsitl(master, "upload", str(flown)) == 0
        assert "uploaded 7 items" in capsys.readouterr().out
        assert quadsitl(master, "upload", str(refused)) == 1
        err = capsys.readouterr().err
        assert quadsitl(master, "verify", str(flown)) == 0          # nothing of the refused file was sent
    finally:
        run.stop()
    assert err.count("\n") == 1, err
    for name in ("line 6: 181 (DO_SET_RELAY)", "line 7: 112 (CONDITION_DELAY)", "line 8: 82 (NAV_SPLINE_WAYPOINT)"):
        assert name in err
