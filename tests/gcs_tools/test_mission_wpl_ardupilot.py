"""WPL files written for ArduPilot (Mission Planner): the commands flown here go through, and
every item whose command the firmware does not fly is named in one refusal (file line, command
number and name), before a link is even opened."""
import argparse

import pytest

from gcs_tools import mission_cli
from gcs_tools.mission_files import read_mission
from tests.gcs_tools.mission_fixtures import error_of, wpl, write

LAT, LON = -15.7938, -47.8828

# a copter mission as Mission Planner writes it: take-off, CONDITION_YAW, a waypoint, a servo,
# a speed change, a loiter, RTL (all flown here)
FLOWN = [(1, 0, 3, 22, 0, 0, 0, 0, LAT, LON, 10, 1),
         (2, 0, 3, 115, 90, 20, 1, 0, 0, 0, 0, 1),
         (3, 0, 3, 16, 0, 0, 0, 0, LAT + 1e-4, LON, 10, 1),
         (4, 0, 3, 183, 9, 1900, 0, 0, 0, 0, 0, 1),
         (5, 0, 3, 178, 1, 4, -1, 0, 0, 0, 0, 1),
         (6, 0, 3, 19, 5, 0, 0, 0, LAT + 1e-4, LON + 1e-4, 10, 1),
         (7, 0, 3, 20, 0, 0, 0, 0, 0, 0, 0, 1)]


def test_an_ardupilot_copter_mission_of_flown_commands_reads_whole(tmp_path):
    m = read_mission(write(tmp_path, "copter.waypoints", wpl(*FLOWN)))
    assert [it.command for it in m.items] == [22, 115, 16, 183, 178, 19, 20]


def ardupilot_only():
    rows = list(FLOWN[:3])
    rows.append((4, 0, 3, 181, 0, 1, 0, 0, 0, 0, 0, 1))        # DO_SET_RELAY
    rows.append((5, 0, 3, 112, 5, 0, 0, 0, 0, 0, 0, 1))        # CONDITION_DELAY
    rows.append((6, 0, 3, 82, 0, 0, 0, 0, LAT, LON + 1e-4, 10, 1))   # NAV_SPLINE_WAYPOINT
    rows.append((7, 0, 3, 16, 0, 0, 0, 0, LAT, LON, 10, 1))
    rows.append((8, 0, 3, 20, 0, 0, 0, 0, 0, 0, 0, 1))
    return wpl(*rows)


def test_every_command_not_flown_is_named_in_one_refusal(tmp_path):
    path = write(tmp_path, "ap.waypoints", ardupilot_only())
    msg = error_of(path)
    # line 1 is the header, line 2 home: file seq k is on line k + 2
    assert msg == (f"{path}: command: 3 items with a command this firmware does not fly: "
                   "line 6: 181 (DO_SET_RELAY); line 7: 112 (CONDITION_DELAY); line 8: 82 (NAV_SPLINE_WAYPOINT)")


def test_one_item_not_flown_is_named_alone(tmp_path):
    rows = list(FLOWN)
    rows[3] = (4, 0, 3, 211, 1, 0, 0, 0, 0, 0, 0, 1)            # DO_GRIPPER
    msg = error_of(write(tmp_path, "grip.waypoints", wpl(*rows)))
    assert msg.endswith(": command: 1 item with a command this firmware does not fly: "
                        "line 6: 211 (DO_GRIPPER)")


def test_a_plan_with_commands_not_flown_is_refused_the_same_way(tmp_path):
    import json
    items = [{"type": "SimpleItem", "autoContinue": True, "command": c, "frame": 3, "doJumpId": k + 1,
              "params": [0, 0, 0, None, LAT, LON, 5]} for k, c in enumerate((22, 181, 16, 20))]
    plan = {"fileType": "Plan", "version": 1, "groundStation": "QGroundControl",
            "mission": {"version": 2, "firmwareType": 3, "vehicleType": 2, "cruiseSpeed": 3,
                        "hoverSpeed": 3, "items": items, "plannedHomePosition": [LAT, LON, 1172]},
            "geoFence": {"circles": [], "polygons": [], "version": 2},
            "rallyPoints": {"points": [], "version": 2}}
    msg = error_of(write(tmp_path, "ap.plan", json.dumps(plan)))
    assert msg.endswith("does not fly: mission.items[1]: 181 (DO_SET_RELAY)")


def test_the_cli_refuses_before_opening_a_link(tmp_path, capsys, monkeypatch):
    def refuse(args):
        raise AssertionError("a refused file must not open a link")
    monkeypatch.setattr(mission_cli.Link, "from_args", staticmethod(refuse))
    path = write(tmp_path, "ap.waypoints", ardupilot_only())
    ap = argparse.ArgumentParser(prog="quadsitl")
    mission_cli.register(ap.add_subparsers(dest="cmd", required=True))
    args = ap.parse_args(["mission", "upload", str(path)])
    assert args.func(args) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "DO_SET_RELAY" in err and "NAV_SPLINE_WAYPOINT" in err
    assert err.rstrip().endswith("(nothing sent to the vehicle)")


@pytest.mark.parametrize("cmd", [181, 112, 82, 211])
def test_the_refused_commands_are_the_ones_the_vehicle_refuses(cmd):
    # the file check and the vehicle's upload validator read one table
    from firmware_py.gcs.mission_checks import SUPPORTED_COMMANDS
    assert cmd not in SUPPORTED_COMMANDS
    assert all(row[3] in SUPPORTED_COMMANDS for row in FLOWN)
