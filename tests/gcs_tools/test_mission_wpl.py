"""QGC WPL 110 files: line seq 0 is home, DO_JUMP targets in file numbering, every bad line
named by its line and field, and a written file that mavwp loads."""
import math

import pytest
from pymavlink import mavwp

from gcs_tools.mission_files import read_mission
from gcs_tools.mission_model import M, Mission, MissionFileError, make_item
from gcs_tools.mission_wpl import write_wpl
from tests.gcs_tools.mission_fixtures import DATA, HOME, WPL_HEAD, error_of, wpl, write


def test_wpl_line_zero_is_home_and_items_are_numbered_from_zero():
    m = read_mission(DATA / "inspection.waypoints")
    assert m.home == HOME
    assert [it.command for it in m.items] == [22, 16, 16, 178, 16, 177, 19, 20]
    assert [it.seq for it in m.items] == list(range(8))
    wp = m.items[1]
    assert (wp.frame, wp.x, wp.y, wp.z, wp.param2) == (M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, -157938100,
                                                         -478827200, 5.0, 1.5)
    assert math.isnan(wp.param4)
    assert m.items[3].frame == M.MAV_FRAME_MISSION


def test_wpl_do_jump_targets_move_with_the_home_line():
    # file line seq 1 (take-off) is vehicle item 0, as QGC maps it for PX4
    m = read_mission(DATA / "inspection.waypoints")
    jump = m.items[5]
    assert (jump.command, jump.param1, jump.param2) == (M.MAV_CMD_DO_JUMP, 1.0, 1.0)   # file seq 2
    assert m.items[3].param1 == 1.0           # DO_CHANGE_SPEED's param1 is not a seq: unchanged


def test_mission_planner_home_with_command_zero_and_comments(tmp_path):
    text = ("QGC WPL 110\n# exported\n0\t1\t0\t0\t0\t0\t0\t0\t-15.7939\t-47.8828\t1172\t1\n\n"
            "1\t0\t3\t16\t0\t0\t0\t0\t-15.7938\t-47.8828\t5\t1\n")
    m = read_mission(write(tmp_path, "mp.waypoints", text))
    assert m.home == HOME and len(m.items) == 1


def test_home_at_zero_zero_means_no_home(tmp_path):
    text = wpl((1, 0, 3, 16, 0, 0, 0, 0, -15.7938, -47.8828, 5, 1)).replace("-15.7939\t-47.8828\t1172", "0\t0\t0")
    assert read_mission(write(tmp_path, "a.waypoints", text)).home is None


@pytest.mark.parametrize("row, line, expected", [
    ((1, 0, 3, 16, 0, 0, 0, 0, 95.2, -47.8828, 5, 1), 3, "latitude: 95.2 is outside [-90, 90]"),
    ((1, 0, 3, 16, 0, 0, 0, 0, -15.7, -190.5, 5, 1), 3, "longitude: -190.5 is outside [-180, 180]"),
    ((1, 0, 3, 16, 0, 0, 0, 0, "nan", -47.8, 5, 1), 3, "latitude: nan is not a finite number"),
    ((1, 0, 3, 16, 0, 0, 0, 0, -15.7, -47.8, "inf", 1), 3, "altitude: inf is not a finite number"),
    ((1, 0, 3, 16, "inf", 0, 0, 0, -15.7, -47.8, 5, 1), 3, "param1: inf is not a finite number"),
    ((1, 0, 3, 9999, 0, 0, 0, 0, -15.7, -47.8, 5, 1), 3, "command: 9999 is not a known MAV_CMD"),
    ((1, 0, 4, 16, 0, 0, 0, 0, -15.7, -47.8, 5, 1), 3, "frame: 4 (LOCAL_ENU) is not one of"),
    ((1, 0, 3, 16, 0, 0, 0, 0, "-15.7x", -47.8, 5, 1), 3, "latitude: '-15.7x' is not a number"),
    ((1, 0, "3.5", 16, 0, 0, 0, 0, -15.7, -47.8, 5, 1), 3, "frame: '3.5' is not an integer"),
    ((2, 0, 3, 16, 0, 0, 0, 0, -15.7, -47.8, 5, 1), 3, "seq: 2, expected 1"),
    ((1, 0, 3, 16, 0, 0, 0, 0, -15.7, -47.8, 5, 7), 3, "autocontinue: 7 is not 0 or 1"),
    ((1, 0, 2, 177, 7, 1, 0, 0, 0, 0, 0, 1), 3, "param1 (DO_JUMP target): 7 is not an item line's seq (1..1)"),
    ((1, 0, 2, 177, "nan", 1, 0, 0, 0, 0, 0, 1), 3, "param1 (DO_JUMP target): nan is not an item line's seq (1..1)"),
])
def test_wpl_errors_name_the_line_and_field(tmp_path, row, line, expected):
    path = write(tmp_path, "mission.waypoints", wpl(row))
    assert error_of(path) == f"{path}:{line}: " + expected if not expected.endswith("one of") \
        else error_of(path).startswith(f"{path}:{line}: " + expected)


def test_an_item_on_the_home_line_is_not_silently_dropped(tmp_path):
    text = "QGC WPL 110\n0\t1\t3\t22\t0\t0\t0\tnan\t-15.7939\t-47.8828\t5\t1\n"
    path = write(tmp_path, "m.waypoints", text)
    assert error_of(path).startswith(f"{path}:2: command: 22 (NAV_TAKEOFF) on line seq 0, which QGC WPL 110 keeps "
                                     "for the planned home")


def test_truncated_wpl_line(tmp_path):
    path = write(tmp_path, "mission.waypoints", WPL_HEAD + "1\t0\t3\t16\t0\t0\t0\t0\t-15.79\n")
    assert error_of(path).startswith(f"{path}:3: 9 fields, expected 12 (seq current frame")


def test_an_error_far_down_the_file_names_its_own_line(tmp_path):
    good = (1, 0, 3, 16, 0, 0, 0, 0, -15.7938, -47.8828, 5, 1)
    rows = [(k, *good[1:]) for k in range(1, 6)] + [(6, 0, 3, 16, 0, 0, 0, 0, 95.2, -47.8828, 5, 1)]
    path = write(tmp_path, "mission.waypoints", wpl(*rows).replace("\n1\t", "\n# a comment\n1\t", 1))
    assert error_of(path) == f"{path}:9: latitude: 95.2 is outside [-90, 90]"


def test_unknown_wpl_version(tmp_path):
    path = write(tmp_path, "m.waypoints", "QGC WPL 100\n")
    assert error_of(path) == f"{path}:1: 'QGC WPL 100': only 'QGC WPL 110' is read"


def test_written_wpl_loads_in_mavwp_with_home_first(tmp_path):
    m = read_mission(DATA / "inspection.waypoints")
    write_wpl(tmp_path / "out.waypoints", m)
    loader = mavwp.MAVWPLoader()
    assert loader.load(str(tmp_path / "out.waypoints")) == len(m.items) + 1
    home = loader.wp(0)
    assert (home.frame, home.command, home.current) == (0, 16, 1)
    assert (round(home.x, 7), round(home.y, 7), home.z) == HOME
    jump = loader.wp(6)
    assert (jump.command, jump.param1) == (M.MAV_CMD_DO_JUMP, 2.0)     # file numbering: take-off is 1
    assert loader.wp(2).frame == M.MAV_FRAME_GLOBAL_RELATIVE_ALT       # files keep the float frames


def test_writing_a_bad_mission_leaves_the_old_file(tmp_path):
    out = tmp_path / "keep.waypoints"
    out.write_text("old contents\n")
    bad = Mission([make_item(0, M.MAV_CMD_NAV_WAYPOINT, 95.0, 0.0, 5.0)], None)
    with pytest.raises(MissionFileError, match="latitude: 95 is outside"):
        write_wpl(out, bad)
    assert out.read_text() == "old contents\n"
    assert list(tmp_path.iterdir()) == [out]
