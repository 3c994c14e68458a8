"""``quadsitl param``: the command line, the vehicle/file differences, and reading a .tlog."""
import argparse
import struct

import pytest
from pymavlink import mavutil

from gcs_tools import param_cli
from gcs_tools.param_values import ParamValue
from quadsitl_common.param_encoding import encode_value

M = mavutil.mavlink
INT32, REAL32 = M.MAV_PARAM_TYPE_INT32, M.MAV_PARAM_TYPE_REAL32


def test_differences_list_changes_and_one_sided_names():
    vehicle = {"A": ParamValue("A", 1, INT32), "B": ParamValue("B", 0.1, REAL32), "C": ParamValue("C", 2, INT32)}
    file = {"A": ParamValue("A", 1, INT32), "B": ParamValue("B", 0.2, REAL32), "D": ParamValue("D", 5, INT32)}
    diffs = param_cli.differences(vehicle, file)
    assert [(d.name, d.vehicle is None, d.file is None) for d in diffs] == [
        ("B", False, False), ("C", False, True), ("D", True, False)]


# --------------------------------------------------------------------------- CLI surface

def parser():
    ap = argparse.ArgumentParser(prog="quadsitl")
    sub = ap.add_subparsers(dest="cmd", required=True)
    param_cli.register(sub)
    return ap


def test_cli_actions_parse():
    ap = parser()
    assert ap.parse_args(["param", "list", "MPC_*"]).pattern == "MPC_*"
    args = ap.parse_args(["param", "set", "PWM_MIN", "1100", "--master", "udpin:0.0.0.0:14551"])
    assert (args.name, args.value, args.master) == ("PWM_MIN", "1100", "udpin:0.0.0.0:14551")
    assert ap.parse_args(["param", "load", "f.params", "--yes"]).yes
    with pytest.raises(SystemExit):
        ap.parse_args(["param", "set", "PWM_MIN"])


@pytest.mark.parametrize("name, pattern, expected", [
    ("MPC_XY_VEL_MAX", "MPC_*", True), ("MPC_XY_VEL_MAX", "mpc_*", True), ("MPC_XY_VEL_MAX", "VEL", True),
    ("PWM_MIN", "MPC_*", False), ("PWM_MIN", None, True), ("MPC_XY_VEL_MAX", "*_MAX", True)])
def test_list_pattern(name, pattern, expected):
    assert param_cli._matches(name, pattern) is expected


def test_writing_actions_refuse_a_log(tmp_path, capsys):
    log = tmp_path / "flight.tlog"
    log.write_bytes(b"")
    args = parser().parse_args(["param", "set", "PWM_MIN", "1100", "--master", str(log)])
    assert args.func(args) == 1
    assert "is a log: only list and get can read one" in capsys.readouterr().err


def write_tlog(path, messages, sysid=7):
    mav = mavutil.mavlink.MAVLink(None, srcSystem=sysid, srcComponent=1)
    with open(path, "wb") as f:
        for i, msg in enumerate(messages):
            f.write(struct.pack(">Q", 1_700_000_000_000_000 + i * 1000) + msg.pack(mav))


def test_list_and_get_read_the_last_param_value_of_a_tlog(tmp_path, capsys):
    mav = mavutil.mavlink.MAVLink(None)
    log = tmp_path / "flight.tlog"
    write_tlog(log, [
        mav.heartbeat_encode(2, 12, 0, 0, 4),
        mav.param_value_encode(b"PWM_MIN", encode_value(1000, INT32), INT32, 2, 0),
        mav.param_value_encode(b"MPC_XY_VEL_MAX", 4.0, REAL32, 2, 1),
        mav.param_value_encode(b"PWM_MIN", encode_value(1100, INT32), INT32, 2, 0),   # set later in the flight
    ])
    args = parser().parse_args(["param", "list", "--master", str(log)])
    assert args.func(args) == 0
    out = capsys.readouterr().out.splitlines()
    assert out == ["MPC_XY_VEL_MAX  4.0", "PWM_MIN         1100"]
    args = parser().parse_args(["param", "get", "pwm_min", "NOPE", "--master", str(log)])
    assert args.func(args) == 1
    captured = capsys.readouterr()
    assert captured.out.split() == ["PWM_MIN", "1100"]
    assert "no such parameter: NOPE" in captured.err
