"""``quadsitl report``: the plots and the page on a synthetic flight, and on logs missing parts."""
import argparse
import math
import re

import pytest

from gcs_tools import report
from gcs_tools.report_metrics import compute_metrics
from gcs_tools.tlog_reader import load
from tests.gcs_tools.synthetic_flight import TAU_S, fly_synthetic
from tests.gcs_tools.tlogs import Tlog


def cli(argv):
    ap = argparse.ArgumentParser(prog="quadsitl")
    sub = ap.add_subparsers(dest="cmd", required=True)
    report.register(sub)
    args = ap.parse_args(argv)
    return args.func(args)


@pytest.fixture
def flight(tmp_path):
    return fly_synthetic(tmp_path / "sortie.tlog")


def test_cli_writes_every_plot_and_one_self_contained_page_next_to_the_log(flight, capsys):
    assert cli(["report", str(flight)]) == 0
    out_dir = flight.with_name("sortie-report")
    pngs = sorted(p.name for p in out_dir.glob("*.png"))
    assert pngs == ["attitude_error.png", "battery.png", "modes.png", "motors.png", "position_error.png",
                    "track_3d.png", "track_map.png"]
    page = (out_dir / "report.html").read_text()
    assert page.count("src='data:image/png;base64,") == len(pngs)
    assert not re.search(r"src=['\"](?!data:)", page)              # nothing outside the page
    assert "Takeoff &lt;2 m&gt; &amp; hold" in page                  # vehicle text escaped
    assert "<td>IADu</td>" in page
    out = capsys.readouterr().out
    assert out.splitlines()[0].split() == ["metric", "definition", "value", "unit"]
    assert f"wrote {out_dir / 'report.html'}" in out
    assert "skipped: estimator vs truth" in out                   # no HIL_STATE_QUATERNION here


def test_a_log_without_reference_motors_or_battery_still_reports_what_it_can(tmp_path, capsys):
    path = fly_synthetic(tmp_path / "bare.tlog", reference=False, motors=False, battery=False)
    assert cli(["report", str(path), "--out", str(tmp_path / "out")]) == 0
    out = capsys.readouterr().out
    assert (tmp_path / "out" / "report.html").is_file()
    assert not (tmp_path / "out" / "motors.png").exists()
    for what in ("motors: no SERVO_OUTPUT_RAW", "battery: no BATTERY_STATUS", "position errors: no POSITION_TARGET"):
        assert f"skipped: {what}" in out
    table, _ = compute_metrics(load(path))
    # the take-off segment then comes from the modes; the step itself needs no reference
    assert table.settling_time_z_s == pytest.approx(TAU_S * math.log(50), abs=0.03)
    assert math.isnan(table.ise_x) and math.isnan(table.iadu) and math.isnan(table.ess_z_m)


def test_a_log_where_the_vehicle_never_armed_says_so_and_still_plots(tmp_path, capsys):
    log = Tlog(tmp_path / "ground.tlog")
    for k in range(20):
        log.attitude(100 * k)
        log.heartbeat()
    assert cli(["report", str(log.close())]) == 0
    out = capsys.readouterr().out
    assert "note: the vehicle never armed in this log" in out
    assert (tmp_path / "ground-report" / "modes.png").is_file()


def test_a_missing_log_is_one_clear_error_line(tmp_path, capsys):
    assert cli(["report", str(tmp_path / "nope.tlog")]) == 1
    err = capsys.readouterr().err
    assert err.startswith("quadsitl report: error: cannot read") and err.count("\n") == 1


@pytest.mark.parametrize("bad", ["8", "10:8", "a:b"])
def test_a_bad_window_is_a_usage_error(flight, bad, capsys):
    with pytest.raises(SystemExit) as exc:
        cli(["report", str(flight), "--window", bad])
    assert exc.value.code == 2
    assert "--window" in capsys.readouterr().err
