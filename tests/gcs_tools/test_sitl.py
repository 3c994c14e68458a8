"""`quadsitl sitl` / `quadsitl fly` options: a typo is a usage error before any process starts."""
import pytest

from gcs_tools.cli import main


@pytest.mark.parametrize("argv, text", [
    (["--param", "NOEQ"], "argument --param: NOEQ: give NAME=VALUE"),
    (["--param", "NO_SUCH=1"], "unknown parameter 'NO_SUCH'"),
    (["--param", "NAV_ACC_RAD=1e6"], "NAV_ACC_RAD=1000000.0 is above its maximum 200.0 m"),
    (["--param", "MAV_SYS_ID=2.5"], "MAV_SYS_ID is INT32 and needs an integer"),
    (["--wind", "1,2"], "argument --wind: '1,2': give three finite numbers N,E,D in m/s"),
    (["--wind", "1,nan,0"], "give three finite numbers"),
    (["--airframe", "nope"], "unknown airframe 'nope'; available: savs"),
    (["--controller", "nope"], "argument --controller: unknown controller 'nope' (known: lqr, ismc,"),
])
@pytest.mark.parametrize("command", [["sitl"], ["fly", "mission.plan"]])
def test_bad_vehicle_options_are_usage_errors_naming_the_option(command, argv, text, capsys, monkeypatch):
    started = []
    monkeypatch.setattr("gcs_tools.sitl.start", lambda *a, **k: started.append(a))
    with pytest.raises(SystemExit) as exc:
        main([*command, "--instance", "77", *argv])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert text in err and "Traceback" not in err
    assert started == []


def test_good_vehicle_options_parse_as_given():
    from gcs_tools.cli import build_parser
    args = build_parser().parse_args(["sitl", "--param", "nav_acc_rad=3", "--wind", "1,-2,0.5", "--airframe", "savs"])
    assert args.param == ["nav_acc_rad=3"] and args.wind == "1,-2,0.5" and args.airframe == "savs"


def test_every_controller_name_becomes_its_firmware_settings(tmp_path):
    from gcs_tools.cli import build_parser
    from gcs_tools.sitl import Fleet, FleetOptions
    from quadsitl_common.controllers import VARIANTS
    for name in VARIANTS:
        assert build_parser().parse_args(["sitl", "--controller", name]).controller == name
    fleet = Fleet(FleetOptions(controller="pd-track-dob", params=["CTRL_DOB_W=3"], workdir=tmp_path))
    _, fw, _ = fleet._args(fleet.vehicles[0])
    # the controller's settings, then the explicit --param (which wins, being last)
    assert fw[fw.index("--param"):] == ["--param", "CTRL_TYPE=3", "--param", "CTRL_TRACK=1",
                                        "--param", "CTRL_DOB=1", "--param", "CTRL_DOB_W=3"]
