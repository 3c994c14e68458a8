"""``quadsitl plan``: both files and the summary written, bad paths and options refused with the
reason, nothing half-written."""
import argparse

import pytest
from pymavlink import mavutil

from gcs_tools import mission_files, planner_cli
from gcs_tools.planner import shipped_path
from gcs_tools.polyline import read_polyline

M = mavutil.mavlink


def run_cli(*argv):
    ap = argparse.ArgumentParser(prog="quadsitl")
    sub = ap.add_subparsers(dest="cmd", required=True)
    planner_cli.register(sub)
    args = ap.parse_args(["plan", *argv])
    return args.func(args)


def test_plan_command_writes_both_files_and_a_summary(tmp_path, capsys):
    base = tmp_path / "bike"
    assert run_cli(str(shipped_path()), "--alt", "10", "--overlap", "0.7", "--out", str(base)) == 0
    out = capsys.readouterr().out
    for word in ("path ", "legs", "speed       4.00 m/s", "trigger     every 4.25 m", "photos", "min estimated"):
        assert word in out
    plan = mission_files.read_mission(tmp_path / "bike.plan")
    wpl = mission_files.read_mission(tmp_path / "bike.waypoints")
    assert [it.command for it in plan.items] == [it.command for it in wpl.items]
    assert plan.items[2].command == M.MAV_CMD_DO_SET_CAM_TRIGG_DIST
    assert plan.items[2].param1 == pytest.approx(4.248, abs=1e-3)
    assert len(plan.items) == 5 + len(read_polyline(shipped_path()))


def test_plan_command_refuses_a_speed_above_the_limit(tmp_path, capsys):
    assert run_cli("sample", "--speed", "6", "--out", str(tmp_path / "x")) == 1
    err = capsys.readouterr().err
    assert err.startswith("quadsitl plan: error: speed 6 m/s is above the limit 4.00 m/s: motion blur")
    assert not (tmp_path / "x.plan").exists()


def test_plan_command_reports_a_bad_path_and_writes_nothing(tmp_path, capsys):
    bad = tmp_path / "path.csv"
    bad.write_text("lat,lon\n-15.79,-47.88\n-15.80,abc\n")
    assert run_cli(str(bad), "--out", str(tmp_path / "out")) == 1
    assert capsys.readouterr().err.strip() == f"quadsitl plan: error: {bad}:3: lon: 'abc' is not a number"
    assert list(tmp_path.iterdir()) == [bad]


@pytest.mark.parametrize("option, message", [
    (["--image-size", "big"], "--image-size 'big': expected WIDTHxHEIGHT"),
    (["--hfov", "190"], "--hfov 190"), (["--shutter", "0"], "--shutter 0"),
    (["--home", "x,y"], "--home 'x,y'"), (["--alt", "0"], "height 0 m")])
def test_plan_command_bad_options(tmp_path, capsys, option, message):
    assert run_cli("sample", "--out", str(tmp_path / "x"), *option) == 1
    assert message in capsys.readouterr().err


def test_plan_command_names_an_unwritable_output(tmp_path, capsys):
    assert run_cli("sample", "--out", str(tmp_path / "no" / "such" / "dir" / "x")) == 1
    assert capsys.readouterr().err.strip().endswith("x.plan: No such file or directory")


def test_plan_command_home_option_sets_the_planned_home(tmp_path, capsys):
    assert run_cli("sample", "--home=-15.7939,-47.8828,1172", "--out", str(tmp_path / "h")) == 0
    assert "home        -15.7939000, -47.8828000, 1172 m" in capsys.readouterr().out
    assert mission_files.read_mission(tmp_path / "h.plan").home == pytest.approx((-15.7939, -47.8828, 1172.0))
    assert run_cli("sample", "--out", str(tmp_path / "n")) == 0            # 2-D path, no --home altitude
    assert "altitude unknown" in capsys.readouterr().out
