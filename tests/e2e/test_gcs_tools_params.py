"""``quadsitl param`` against the real firmware: list all, set in range and out of range,
save -> change -> diff -> load --yes restores."""
import argparse

import pytest

from firmware_py.storage.param_table import TABLE
from gcs_tools import param_cli
from tests.e2e.sitl_run import Sitl


@pytest.fixture(scope="module")
def vehicle(tmp_path_factory):
    run = Sitl(tmp_path_factory.mktemp("gcs_tools_params"), firmware_args=["--wipe"])
    try:
        yield run
    finally:
        run.stop()


@pytest.fixture
def quadsitl(vehicle, capsys):
    """Run ``quadsitl param ...`` in-process against the vehicle; returns (exit code, stdout, stderr)."""
    def run(*argv):
        ap = argparse.ArgumentParser(prog="quadsitl")
        sub = ap.add_subparsers(dest="cmd", required=True)
        param_cli.register(sub)
        args = ap.parse_args(["param", *argv, "--master", f"udpin:127.0.0.1:{vehicle.gcs_port}", "--timeout", "30"])
        code = args.func(args)
        out = capsys.readouterr()
        return code, out.out, out.err
    return run


def table(stdout: str) -> dict[str, str]:
    return dict(line.split() for line in stdout.splitlines())


def test_list_gets_every_parameter_of_the_firmware(quadsitl):
    code, out, err = quadsitl("list")
    assert code == 0, err
    listed = table(out)
    assert set(listed) == {p.name for p in TABLE}              # param_count of them, none missing
    assert f"{len(TABLE)} parameters" in err
    assert listed["SCHED_LOOP_RATE"] == "400"                  # an INT32 decoded bytewise, not a float's bits
    assert listed["VEH_MASS"] == "0.54"


def test_list_pattern_shows_only_matching_names(quadsitl):
    code, out, _ = quadsitl("list", "MPC_Z*")
    assert code == 0
    assert set(table(out)) == {"MPC_Z_VEL_MAX_UP", "MPC_Z_VEL_MAX_DN", "MPC_Z_MAN_EXPO"}
    assert set(table(out)) == {p.name for p in TABLE if p.name.startswith("MPC_Z")}


def test_set_in_range_takes_and_get_reads_it_back(quadsitl):
    code, out, err = quadsitl("set", "MPC_ACC_HOR", "1.5")
    assert code == 0, err
    assert "-> 1.5" in out
    code, out, _ = quadsitl("get", "MPC_ACC_HOR")
    assert code == 0 and table(out) == {"MPC_ACC_HOR": "1.5"}
    code, _, err = quadsitl("set", "COM_DL_LOSS_T", "20")    # INT32, sent bytewise
    assert code == 0, err
    assert table(quadsitl("get", "COM_DL_LOSS_T")[1]) == {"COM_DL_LOSS_T": "20"}


def test_out_of_range_set_exits_1_with_the_vehicles_reason_and_keeps_the_value(quadsitl):
    before = table(quadsitl("get", "MPC_XY_VEL_MAX")[1])["MPC_XY_VEL_MAX"]
    code, out, err = quadsitl("set", "MPC_XY_VEL_MAX", "50")
    assert code == 1
    assert "refused: MPC_XY_VEL_MAX=50.0 is above its maximum 20.0 m/s" in err
    assert table(quadsitl("get", "MPC_XY_VEL_MAX")[1])["MPC_XY_VEL_MAX"] == before


def test_unknown_name_and_bad_value_are_clear_errors(quadsitl):
    code, _, err = quadsitl("get", "NO_SUCH_PARAM")
    assert code == 1 and "no such parameter: NO_SUCH_PARAM" in err
    code, _, err = quadsitl("set", "PWM_MIN", "1000.5")
    assert code == 1 and "PWM_MIN is INT32: '1000.5' is not an integer" in err


def test_save_change_diff_load_restores(quadsitl, tmp_path):
    saved = tmp_path / "vehicle.params"
    code, out, err = quadsitl("save", str(saved))
    assert code == 0, err
    assert saved.read_text().startswith("# Onboard parameters for Vehicle ")
    original = table(quadsitl("get", "PWM_MIN", "NAV_ACC_RAD")[1])

    assert quadsitl("set", "PWM_MIN", "1111")[0] == 0
    assert quadsitl("set", "NAV_ACC_RAD", "3.25")[0] == 0
    code, out, _ = quadsitl("diff", str(saved))
    assert code == 1                                # differences, like diff(1)
    rows = {line.split()[0]: line.split() for line in out.splitlines()[1:-1]}
    assert set(rows) == {"PWM_MIN", "NAV_ACC_RAD"}
    assert rows["PWM_MIN"][1:4] == ["1111", "->", original["PWM_MIN"]]
    assert "2 differences" in out

    code, out, err = quadsitl("load", str(saved))        # no --yes and no terminal: a dry run, exit 1
    assert code == 1 and "error: dry run: 2 changes not applied" in err
    assert table(quadsitl("get", "PWM_MIN")[1]) == {"PWM_MIN": "1111"}

    code, out, err = quadsitl("load", str(saved), "--yes")
    assert code == 0, err
    assert "set 2 of 2 parameters" in out
    assert table(quadsitl("get", "PWM_MIN", "NAV_ACC_RAD")[1]) == original
    code, out, _ = quadsitl("diff", str(saved))
    assert code == 0 and "no differences" in out


def test_load_reports_a_refusal_and_exits_1(quadsitl, tmp_path):
    bad = tmp_path / "bad.params"
    bad.write_text("# Onboard parameters for Vehicle 1\n1\t1\tMPC_XY_VEL_MAX\t99\t9\n")
    code, out, err = quadsitl("load", str(bad), "--yes")
    assert code == 1
    assert "MPC_XY_VEL_MAX: refused: MPC_XY_VEL_MAX=99.0 is above its maximum" in err
    assert "set 0 of 1 parameters; 1 refused" in out


def test_load_at_a_terminal_asks_and_a_no_changes_nothing(quadsitl, tmp_path, monkeypatch):
    saved = tmp_path / "vehicle.params"
    assert quadsitl("save", str(saved))[0] == 0
    assert quadsitl("set", "MPC_LAND_SPEED", "0.7")[0] == 0
    monkeypatch.setattr("sys.stdin.isatty", lambda: True)
    asked = []
    monkeypatch.setattr("builtins.input", lambda prompt: asked.append(prompt) or "n")
    code, out, _ = quadsitl("load", str(saved))
    assert code == 0 and asked == ["apply 1 change? [y/N] "] and "nothing changed" in out
    assert table(quadsitl("get", "MPC_LAND_SPEED")[1]) == {"MPC_LAND_SPEED": "0.7"}
    monkeypatch.setattr("builtins.input", lambda prompt: "y")
    code, out, _ = quadsitl("load", str(saved))
    assert code == 0 and "set 1 of 1 parameters" in out
    assert table(quadsitl("get", "MPC_LAND_SPEED")[1]) == {"MPC_LAND_SPEED": "0.5"}
