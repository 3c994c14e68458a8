"""`quadsitl compare` over the real processes: every controller of seed 000 Table 5.7 flies the
seed's circle with and without the 0.5 m/s^2 step, and the seed's findings are read off the
table; the run is deterministic (same seed: the same JSON rows) and --in-process gives the same.

One module-scoped run of 26 flights on two jobs (about 4 minutes on two idle cores, more under
load) whose table.json every assertion reuses.
"""
from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from quadsitl_common.controllers import COMPARE_ALL
from tests.e2e.sitl_run import next_instance

ROOT = Path(__file__).resolve().parents[2]
pytestmark = pytest.mark.slow


def compare(*args, out: Path, timeout: float = 3000) -> tuple[subprocess.CompletedProcess, dict]:
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1")
    r = subprocess.run([sys.executable, "-m", "gcs_tools", "compare", *args, "--out", str(out),
                        "--instance", str(next_instance(2))], cwd=ROOT, env=env, capture_output=True,
                       text=True, timeout=timeout)
    path = out / "table.json"
    assert path.exists(), r.stdout + r.stderr
    return r, json.loads(path.read_text())


@pytest.fixture(scope="module")
def full(tmp_path_factory):
    out = tmp_path_factory.mktemp("compare-all")
    t = time.monotonic()
    r, doc = compare("--controllers", "all", "--scenario", "circle,circle-step", "--jobs", "2", out=out)
    print(f"compare all x circle,circle-step: {time.monotonic() - t:.0f} s wall", file=sys.stderr)
    rows = {(row["scenario"], row["controller"]): row for row in doc["rows"]}
    return r, doc, rows


def m(rows, scenario: str, controller: str) -> dict:
    return rows[(scenario, controller)]["metrics"]


def amplitude(rows, scenario, controller) -> float:
    v = m(rows, scenario, controller)
    return math.hypot(v["amplitude_x_m"], v["amplitude_y_m"])


def test_every_controller_flew_both_scenarios(full):
    r, doc, rows = full
    assert sorted(rows) == sorted((s, c) for s in ("circle", "circle-step") for c in COMPARE_ALL)
    failed = {k: row["failed"] for k, row in rows.items() if row["failed"]}
    assert not failed, failed
    for name in ("circle", "circle-step"):
        assert f"Table 5.7, scenario {name}" in r.stdout
    assert r.stderr.count(" ...\n") == 26 and "[26/26]" in r.stderr


def test_tracking_lowers_the_steady_state_amplitude_of_pd_and_lead(full):
    _, _, rows = full
    for base in ("pd", "lead"):
        assert amplitude(rows, "circle", f"{base}-track") < 0.8 * amplitude(rows, "circle", base), base


def test_the_observer_removes_the_mean_error_under_the_step(full):
    _, _, rows = full
    plain = abs(m(rows, "circle-step", "pd-track")["mean_error_x_m"])
    observed = abs(m(rows, "circle-step", "pd-track-dob")["mean_error_x_m"])
    # measured: 1.04 m -> 0.018 m (seed 000: 1.09 m -> 0.0002 m for PD; our residual is there without
    # the step too, the circle's own, so it is not the disturbance's)
    assert plain > 0.5 and observed < 0.05, (plain, observed)


def test_ismc_removes_the_steps_offset_where_smc_keeps_one(full):
    _, _, rows = full
    for sw in ("sat", "tanh"):
        smc = abs(m(rows, "circle-step", f"smc-{sw}")["mean_error_x_m"])
        ismc = abs(m(rows, "circle-step", f"ismc-{sw}")["mean_error_x_m"])
        assert smc > 0.1 and ismc < 0.2 * smc, (sw, smc, ismc)     # measured 0.21-0.23 m -> 5 mm


def test_tanh_against_sat_control_variation(full):
    _, _, rows = full
    # the seed's reading (tanh is the smoother) holds, by a small margin: 0.2-2 % less IADu (measured
    # smc 71.5 vs 71.7 V, ismc 96.7 vs 97.7 V on the circle); docs/notes/compare_tables.md
    for base in ("smc", "ismc"):
        tanh, sat = (m(rows, "circle", f"{base}-{sw}")["iadu"] for sw in ("tanh", "sat"))
        assert tanh < sat, (base, tanh, sat)


def test_which_controllers_meet_4_m_s_and_75_deg_s(full):
    _, _, rows = full
    # measured: every law within 4 m/s; only the gain table's state feedback turns faster than
    # 75 deg/s (it answers the circle's 3 m / 1 m step at T0 at about 420 deg/s). Seed 000 found only
    # the sliding-mode laws within 75 deg/s: its PD, lead and PID are not rate-limited as these are.
    for (s, c), row in rows.items():
        assert row["metrics"]["max_linear_speed_m_s"] <= 4.0, (s, c)
        fast = row["metrics"]["max_angular_speed_rad_s"] > math.radians(75)
        assert fast == (c == "lqr"), (s, c, row["metrics"]["max_angular_speed_rad_s"])


def test_the_exit_code_and_the_names_printed_match_the_table(full):
    r, doc, rows = full
    broken = {k for k, row in rows.items() if row["breaches"] or row["failed"]}
    assert r.returncode == (1 if broken else 0), r.stderr[-2000:]
    last = r.stderr.strip().splitlines()[-1]
    listed = "; " + last.split("error: ", 1)[-1]          # "A on S breaks ...; B on S failed (...)"
    named = {(s, c) for s in ("circle", "circle-step") for c in COMPARE_ALL if f"; {c} on {s} " in listed}
    assert named == broken, last
    for (s, c) in broken:
        for b in rows[(s, c)]["breaches"]:
            assert b in last


def test_the_same_seed_gives_the_same_rows_bit_for_bit(full, tmp_path):
    _, _, rows = full
    r, doc = compare("--controllers", "pd-track-dob,ismc-tanh", "--scenario", "circle-step", "--jobs", "2",
                     out=tmp_path)
    for row in doc["rows"]:
        assert row == rows[("circle-step", row["controller"])], row["controller"]


def test_in_process_gives_the_same_row_as_the_processes(full, tmp_path):
    _, _, rows = full
    r, doc = compare("--controllers", "pd-track", "--scenario", "circle-step", "--in-process", out=tmp_path)
    assert doc["rows"][0] == rows[("circle-step", "pd-track")]
