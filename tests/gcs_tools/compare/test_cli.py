"""`quadsitl compare`: usage errors (exit 2 naming what is known), the verdict (exit 1 naming each
controller and scenario that breaks a limit or fails), the files written, one tiny real flight."""
import json

import pytest

from gcs_tools import cli
from gcs_tools.compare import cli as compare_cli
from gcs_tools.compare.runner import FlightOutcome
from quadsitl_common.controllers import COMPARE_ALL
from tests.e2e.sitl_run import next_instance
from tests.gcs_tools.compare import synthetic

TINY = """
[scenario]
name = "tiny"
duration_s = 4
[start]
takeoff_alt_m = 1
settle_s = 0
[trajectory]
kind = "circle"
radius_m = 1
period_s = 4
rise_m = 0.5
[metrics]
steady_from_s = 2
"""


def test_an_unknown_controller_is_a_usage_error_naming_the_known_ones(capsys, tmp_path):
    assert cli.main(["compare", "--controllers", "pd,bang-bang", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "unknown controller(s) bang-bang" in err and "pd-track-dob" in err and "ismc-tanh" in err


def test_an_unknown_scenario_is_a_usage_error_naming_the_shipped_ones(capsys, tmp_path):
    assert cli.main(["compare", "--scenario", "circle,spiral", "--out", str(tmp_path)]) == 2
    assert "unknown scenario 'spiral'" in capsys.readouterr().err
    assert compare_cli.parse_controllers("all") == list(COMPARE_ALL)


def test_a_bad_scenario_file_is_refused_before_any_flight(capsys, tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text("[trajectory]\nkind = 'spiral'\n")
    assert cli.main(["compare", "--scenario", str(p), "--out", str(tmp_path)]) == 1
    assert "[trajectory] kind = 'spiral'" in capsys.readouterr().err


@pytest.fixture
def fake_flights(monkeypatch, tmp_path):
    """fly_all replaced: pd flies within the limits, lead too fast, pid crashes."""
    sc = synthetic.scenario()
    logs = {"pd": synthetic.write(tmp_path / "pd.tlog", sc),
            "lead": synthetic.write(tmp_path / "lead.tlog", sc, rate_rad_s=2.0)}
    monkeypatch.setattr(compare_cli, "parse_scenarios", lambda text: [sc])

    def fly_all(specs, jobs, *, instance=0, progress=None, echo=False):
        out = []
        for k, spec in enumerate(specs):
            progress(k, len(specs), spec, None)
            o = FlightOutcome(spec, logs.get(spec.controller), None if spec.controller in logs else
                              "crash: tilt 80 deg at t=9.0 s (truth)", 1.0)
            progress(k, len(specs), spec, o)
            out.append(o)
        return out
    monkeypatch.setattr(compare_cli, "fly_all", fly_all)
    return tmp_path / "out"


def test_exit_1_names_each_breach_and_failure_and_the_files_are_written(fake_flights, capsys):
    code = cli.main(["compare", "--controllers", "pd,lead,pid", "--out", str(fake_flights)])
    cap = capsys.readouterr()
    assert code == 1
    assert "[2/3] lead on synthetic ..." in cap.err
    assert "[3/3] pid on synthetic: FAILED: crash" in cap.err
    last = cap.err.strip().splitlines()[-1]
    assert "lead on synthetic breaks max angular speed 114.6 deg/s > 75" in last
    assert "pid on synthetic failed (crash" in last and "pd on" not in last
    assert "Table 5.7, scenario synthetic" in cap.out
    doc = json.loads((fake_flights / "table.json").read_text())
    assert [r["controller"] for r in doc["rows"]] == ["pd", "lead", "pid"]
    assert doc["rows"][0]["breaches"] == [] and doc["rows"][1]["breaches"]
    page = (fake_flights / "compare.html").read_text()
    assert "synthetic_tracks" in page and "data:image/png;base64" in page and "failed" in page
    assert (fake_flights / "synthetic_errors.png").stat().st_size > 1000


def test_exit_0_when_every_flight_is_within_the_limits(fake_flights, capsys):
    assert cli.main(["compare", "--controllers", "pd", "--out", str(fake_flights)]) == 0
    assert "pd: within the limits" in capsys.readouterr().out


@pytest.mark.e2e
def test_one_tiny_in_process_flight_writes_the_table_and_the_page(tmp_path, capsys):
    p = tmp_path / "tiny.toml"
    p.write_text(TINY)
    code = cli.main(["compare", "--controllers", "ismc", "--scenario", str(p), "--in-process", "--speed", "4",
                     "--instance", str(next_instance()), "--out", str(tmp_path / "out")])
    cap = capsys.readouterr()
    doc = json.loads((tmp_path / "out" / "table.json").read_text())
    row = doc["rows"][0]
    assert row["failed"] == "", cap.err
    assert code == (1 if row["breaches"] else 0)
    assert row["metrics"]["max_linear_speed_m_s"] > 0.3               # it flew the circle
    assert (tmp_path / "out" / "compare.html").stat().st_size > 10_000
    assert (tmp_path / "out" / "tiny-ismc.tlog").exists()


def test_fly_takes_a_mission_or_a_scenario_not_both_nor_neither(capsys, tmp_path):
    assert cli.main(["fly", "--workdir", str(tmp_path)]) == 2
    assert "give a MISSION file or --scenario" in capsys.readouterr().err
    assert cli.main(["fly", "x.plan", "--scenario", "circle", "--workdir", str(tmp_path)]) == 2
    assert "not both" in capsys.readouterr().err
    assert cli.main(["fly", "--scenario", "spiral", "--workdir", str(tmp_path)]) == 2
    assert "the shipped ones are circle, circle-step, wind, bike-path" in capsys.readouterr().err
