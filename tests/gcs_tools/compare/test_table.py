"""Table 5.7 of a compare flight over its scenario's windows, the limits, the text/JSON/CSV forms."""
import json
import math

import pytest

from gcs_tools.compare import table
from gcs_tools.tlog_reader import load
from tests.gcs_tools.compare import synthetic


@pytest.fixture
def flown(tmp_path):
    sc = synthetic.scenario()
    return sc, load(synthetic.write(tmp_path / "f.tlog", sc))


def test_the_rows_are_taken_over_the_trajectory_and_steady_windows(flown):
    sc, log = flown
    v, _ = table.flight_metrics(log, sc)
    w1, w2 = sc.steady_window_s
    mean = synthetic.BIAS_M + synthetic.SWAY_M * (math.cos(w1) - math.cos(w2)) / (w2 - w1)
    assert v["amplitude_x_m"] == pytest.approx(synthetic.SWAY_M, abs=0.01)       # degE7 steps are 1.1 cm
    assert v["mean_error_x_m"] == pytest.approx(mean, abs=0.002)
    assert v["amplitude_y_m"] == pytest.approx(0.0, abs=0.01)
    t0, t1 = sc.t0_s, sc.end_s
    b, s = synthetic.BIAS_M, synthetic.SWAY_M         # int (b + s sin t)^2 over the trajectory
    ise_x = (b * b + s * s / 2) * (t1 - t0) - 2 * b * s * (math.cos(t1) - math.cos(t0)) \
        - s * s / 4 * (math.sin(2 * t1) - math.sin(2 * t0))
    assert v["ise_x"] == pytest.approx(ise_x, rel=0.02)
    assert v["ise_z"] == pytest.approx(0.5, rel=0.02)          # int exp(-2t) dt of the 1 m first-order climb
    assert v["iadu"] == pytest.approx(0.2, abs=1e-9)           # motor 1: +50 us = +0.2 V once, inside the window
    # ISu is of the deviation from the hover before T0: (0.2 V)^2 from T0 + 1 s on, not 4 x hover^2
    assert v["isu"] == pytest.approx(0.04 * (t1 - t0 - 1.0), rel=0.02)
    assert v["max_linear_speed_m_s"] == pytest.approx(1.0)
    assert v["max_angular_speed_rad_s"] == pytest.approx(0.5)


def test_the_z_step_is_the_rise_at_t0(flown):
    sc, log = flown
    v, notes = table.flight_metrics(log, sc)
    assert v["settling_time_z_s"] == pytest.approx(math.log(50) * synthetic.TAU_S, abs=0.03)
    assert v["overshoot_z"] == pytest.approx(0.0, abs=0.01)
    assert v["ess_z_m"] == pytest.approx(0.0, abs=0.005)
    assert any("z_r(inf) = 3.500" in n for n in notes)


def test_limits_are_breached_above_4_m_s_75_deg_s_and_10_percent(tmp_path):
    sc = synthetic.scenario()
    within = table.flight_metrics(load(synthetic.write(tmp_path / "a.tlog", sc, speed_m_s=3.9, rate_rad_s=1.30)),
                                  sc)[0]
    assert table.breaches(within) == []
    over = table.flight_metrics(load(synthetic.write(tmp_path / "b.tlog", sc, speed_m_s=4.2, rate_rad_s=1.32,
                                                     overshoot=0.2)), sc)[0]
    words = table.breaches(over)
    assert [w.split(" ")[1] for w in words] == ["linear", "angular", "in"]
    assert "75.63 deg/s > 75" in words[1]
    assert over["overshoot_z"] > 0.10


def test_a_lost_50_hz_sample_in_the_window_is_found(tmp_path):
    sc = synthetic.scenario()
    k = int(round((sc.t0_s + 2.0) * 50))
    log = load(synthetic.write(tmp_path / "f.tlog", sc, drop=(k, k + 1)))
    missing = table.missing_samples(log, sc.t0_s, sc.end_s)
    assert missing["HIL_STATE_QUATERNION"] == 2
    assert table.missing_samples(load(synthetic.write(tmp_path / "g.tlog", sc)), sc.t0_s, sc.end_s) == {}


def test_the_text_table_marks_breaches_and_failures_and_json_keeps_full_precision(flown):
    sc, log = flown
    v, _ = table.flight_metrics(log, sc)
    ok = table.FlightRow("synthetic", "pd", metrics=v, breaches=[])
    bad = table.FlightRow("synthetic", "lead", metrics=dict(v, max_angular_speed_rad_s=2.0),
                          breaches=table.breaches(dict(v, max_angular_speed_rad_s=2.0)))
    crashed = table.FlightRow("synthetic", "pid", failed="crash: tilt 80 deg at t=9.0 s (truth)")
    text = table.format_scenario("synthetic", [ok, bad, crashed])
    lines = text.splitlines()
    assert lines[1].split() == ["pd", "lead", "pid"]
    speed = next(ln for ln in lines if ln.startswith("max angular speed"))
    assert speed.split()[-3:] == ["0.5", "2*", "failed"]
    assert "lead: max angular speed 114.6 deg/s > 75" in text
    assert "pid: FAILED: crash" in text
    doc = json.loads(table.to_json([ok, crashed], {"seed": 1}))
    assert doc["rows"][0]["metrics"]["mean_error_x_m"] == v["mean_error_x_m"]        # bit for bit
    assert doc["rows"][1]["failed"].startswith("crash")
    csv = table.to_csv([ok]).splitlines()
    assert csv[0].startswith("scenario,controller,failed,iadu,isu")
    assert repr(v["ise_x"]) in csv[1]
