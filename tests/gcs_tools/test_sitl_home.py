"""`quadsitl sitl --home` and PX4_HOME_LAT/LON/ALT, as PX4 SITL takes them: the option wins over
the environment, a coordinate not set keeps the plant's default, and a bad value is a usage
error naming the option or the variable before anything starts."""
import pytest

from gcs_tools.cli import build_parser, main
from gcs_tools.sitl import Fleet, FleetOptions
from gcs_tools.sitl_cli import HOME_ENV, fleet_options
from sitl_plant.__main__ import build_parser as plant_parser
from sitl_plant.plant import DEFAULT_HOME


@pytest.fixture(autouse=True)
def _no_home_env(monkeypatch):
    for name in HOME_ENV:
        monkeypatch.delenv(name, raising=False)


def _plant_args(argv, tmp_path):
    args = build_parser().parse_args([*argv, "--workdir", str(tmp_path)])
    fleet = Fleet(fleet_options(args, default_speed="max"))
    plant, _, _ = fleet._args(fleet.vehicles[0])
    return plant


def _plant_home(plant):
    return plant_parser().parse_args(plant).home


@pytest.mark.parametrize("command", [["sitl"], ["fly", "mission.plan"]])
def test_without_home_the_plant_keeps_its_default(command, tmp_path):
    plant = _plant_args(command, tmp_path)
    assert not any(a.startswith("--home") for a in plant)
    assert _plant_home(plant) == DEFAULT_HOME


@pytest.mark.parametrize("command", [["sitl"], ["fly", "mission.plan"]])
def test_home_option_reaches_the_plant(command, tmp_path):
    plant = _plant_args([*command, "--home=-22.9,-43.2,11"], tmp_path)
    assert _plant_home(plant) == (-22.9, -43.2, 11.0)


def test_px4_home_environment_reaches_the_plant(tmp_path, monkeypatch):
    monkeypatch.setenv("PX4_HOME_LAT", "47.397742")
    monkeypatch.setenv("PX4_HOME_LON", "8.545594")
    monkeypatch.setenv("PX4_HOME_ALT", "488")
    assert _plant_home(_plant_args(["sitl"], tmp_path)) == (47.397742, 8.545594, 488.0)


def test_one_variable_alone_moves_only_its_coordinate(tmp_path, monkeypatch):
    monkeypatch.setenv("PX4_HOME_ALT", "500.5")
    assert _plant_home(_plant_args(["sitl"], tmp_path)) == (DEFAULT_HOME[0], DEFAULT_HOME[1], 500.5)


def test_the_option_wins_over_the_environment(tmp_path, monkeypatch):
    monkeypatch.setenv("PX4_HOME_LAT", "47.397742")
    monkeypatch.setenv("PX4_HOME_LON", "not even read")
    assert _plant_home(_plant_args(["sitl", "--home", "10,20,30"], tmp_path)) == (10.0, 20.0, 30.0)


def test_an_explicit_plant_arg_home_still_wins(tmp_path):
    # `--plant-arg --home=...` was the way before --home: scripts using it keep their home
    plant = _plant_args(["sitl", "--home=10,20,30", "--plant-arg=--home=1,2,3"], tmp_path)
    assert _plant_home(plant) == (1.0, 2.0, 3.0)


def test_compare_and_campaign_options_have_no_home_by_default(tmp_path):
    fleet = Fleet(FleetOptions(workdir=tmp_path))
    plant, _, _ = fleet._args(fleet.vehicles[0])
    assert _plant_home(plant) == DEFAULT_HOME


@pytest.mark.parametrize("env, text", [
    ({"PX4_HOME_LAT": "north"}, "PX4_HOME_LAT='north' is not a number"),
    ({"PX4_HOME_LON": "nan"}, "PX4_HOME_LON='nan': longitude must be in -180..180 deg"),
    ({"PX4_HOME_LAT": "91"}, "PX4_HOME_LAT='91': latitude must be in -90..90 deg"),
    ({"PX4_HOME_LAT": "1", "PX4_HOME_ALT": "1e9"}, "PX4_HOME_ALT='1e9': altitude must be in"),
])
@pytest.mark.parametrize("command", [["sitl"], ["fly", "mission.plan"]])
def test_bad_environment_is_a_usage_error_naming_the_variable(command, env, text, capsys, monkeypatch):
    for k, v in env.items():
        monkeypatch.setenv(k, v)
    started = []
    monkeypatch.setattr("gcs_tools.sitl.start", lambda *a, **k: started.append(a))
    with pytest.raises(SystemExit) as exc:
        main([*command, "--instance", "77"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert text in err and "Traceback" not in err
    assert started == []


@pytest.mark.parametrize("value, text", [
    ("1,2", "give LAT,LON,ALT"), ("a,b,c", "give LAT,LON,ALT"), ("1,inf,3", "give LAT,LON,ALT"),
    ("95,0,0", "latitude 95 outside -90..90 deg"), ("0,181,0", "longitude 181 outside"),
])
def test_bad_home_option_is_a_usage_error(value, text, capsys, monkeypatch):
    monkeypatch.setattr("gcs_tools.sitl.start", lambda *a, **k: pytest.fail("started"))
    with pytest.raises(SystemExit) as exc:
        main(["sitl", "--instance", "77", f"--home={value}"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "argument --home" in err and text in err
