"""A row becomes the plant's and firmware's own command lines, and a run that cannot fly is an
error row naming why, never an exception that ends the campaign."""
import math
import textwrap

from gcs_tools.campaign import flight, spec
from gcs_tools.campaign.runner import error_result


def campaign(tmp_path, axes=""):
    p = tmp_path / "c.toml"
    p.write_text(textwrap.dedent("""
        [campaign]
        name = "lines"
        board = "mega2560"
        [metrics]
        keep = ["energy_wh"]
    """) + axes)
    return spec.load(p)


def test_a_row_is_the_command_lines_quadsitl_sitl_would_pass(tmp_path):
    c = campaign(tmp_path)
    row = {"run_id": "r0", "seed": 3, "wind_ned_m_s": [-2, 1, 0], "turbulence_m_s": 0.5,
           "disturbance": "5:0.5,0,0", "battery_soc": 0.4, "airframe.motors.c_kgf_per_v": [0.39, 0.4, 0.41, 0.398],
           "controller": "ismc", "param.MPC_XY_VEL_MAX": 3.5, "board": "pixhawk"}
    plant, firmware = flight.command_lines(c, row)
    assert plant == ["--wind=-2.0,1.0,0.0", "--turbulence=0.5", "--disturbance=5:0.5,0,0",
                     "--set=battery.initial_soc=0.4", "--set=motors.c_kgf_per_v=[0.39, 0.4, 0.41, 0.398]"]
    assert firmware == ["--board=pixhawk", "--commands=1:arm;1.2:takeoff 2;8:land", "--param=CTRL_TYPE=1",
                        "--param=ISMC_SWITCH=2", "--param=MPC_XY_VEL_MAX=3.5"]
    assert flight.command_lines(c, {"run_id": "r1"})[1][0] == "--board=mega2560"      # the campaign's board


def test_a_controller_variant_is_its_settings_before_the_param_axes(tmp_path):
    c = campaign(tmp_path)
    _, firmware = flight.command_lines(c, {"run_id": "r0", "param.CTRL_DOB_W": 3.0, "controller": "pd-track-dob"})
    assert firmware[2:] == ["--param=CTRL_TYPE=3", "--param=CTRL_TRACK=1", "--param=CTRL_DOB=1",
                            "--param=CTRL_DOB_W=3.0"]


def test_a_run_that_cannot_fly_is_an_error_row(tmp_path):
    c = campaign(tmp_path)
    r = flight.fly_row(c, {"run_id": "r0", "airframe.body.mass_kg": -1.0})
    assert r["outcome"] == "error" and "mass_kg" in r["error"] and math.isnan(r["m_energy_wh"])
    assert r["tlog"] == "" and r["run_id"] == "r0"


def test_a_task_that_never_completes_is_an_error_row_too(tmp_path):
    c = campaign(tmp_path)
    r = error_result(c, {"run_id": "r7", "seed": 2}, RuntimeError("KilledWorker: 3 workers died"))
    assert r["outcome"] == "error" and "KilledWorker" in r["error"] and r["inputs"] == '{"seed": 2}'
