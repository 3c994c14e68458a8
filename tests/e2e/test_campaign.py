"""`quadsitl campaign` end to end: hundreds of real in-process flights on Dask distributed.

The campaign is hover flights over seeds, half of them with seed 000's kind of constant
disturbance (1.5 m/s^2 in x from t = 2 s) that tilts the vehicle past the 4 deg limit: the
failing rows are known before anything flies.
"""
from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from gcs_tools.campaign import spec
from gcs_tools.campaign.flight import fly_row
from gcs_tools.campaign.report import same_result
from gcs_tools.campaign.results import flat, read_rows
from gcs_tools.sitl import free_udp_port

pytestmark = pytest.mark.slow

PUSHED = "2:1.5,0,0"
HOVER = """
[campaign]
name = "{name}"
duration_s = 10
commands = "1:arm;1.1:takeoff 1.5;3.5:land"
[axes]
seed = {{ from = 1, count = {seeds} }}
disturbance = ["", "{pushed}"]
[pass]
landed = true
failsafe = false
max_tilt_deg = 4
[metrics]
keep = ["flight_time_s", "energy_wh", "max_tilt_deg", "landing_distance_m", "iadu"]
"""
ROOT = Path(__file__).resolve().parents[2]
ENV = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "PYTHONUNBUFFERED": "1"}
DASK = Path(sys.executable).with_name("dask")


def campaign_file(tmp_path: Path, name: str, seeds: int) -> Path:
    p = tmp_path / f"{name}.toml"
    p.write_text(HOVER.format(name=name, seeds=seeds, pushed=PUSHED))
    return p


def quadsitl(*args, **kw) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "gcs_tools", *map(str, args)], capture_output=True, text=True,
                          env=ENV, timeout=900, **kw)


def _as_from_a_terminal() -> None:
    # a command started in the background of a non-interactive shell (a CI script, `cmd &`) inherits
    # SIGINT ignored, and Python keeps it ignored: Ctrl-C is what these tests send, so restore it
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def start(*args, **kw) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "gcs_tools", *map(str, args)], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, env=ENV, start_new_session=True,
                            preexec_fn=_as_from_a_terminal, **kw)


def wait_rows(results: Path, at_least: int, proc: subprocess.Popen, timeout_s: float = 300) -> int:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        assert proc.poll() is None, proc.stdout.read()
        if results.exists():
            n = len(read_rows(results))
            if n >= at_least:
                return n
        time.sleep(0.2)
    raise AssertionError(f"fewer than {at_least} rows in {results} after {timeout_s} s")


def wait_progress(proc: subprocess.Popen, done: int) -> str:
    """Read the campaign's progress lines until one says at least `done` runs are done."""
    for line in proc.stdout:
        m = re.search(r"\] (\d+)/\d+ done", line)
        if m and int(m.group(1)) >= done:
            return line
    raise AssertionError(f"the campaign ended before {done} runs were done")


def deterministic(rows: list[dict]) -> list[dict]:
    return [{k: v for k, v in r.items() if k not in ("wall_s", "tlog")} for r in rows]


def test_200_runs_on_the_local_cluster_and_the_report_names_the_failures(tmp_path):
    path = campaign_file(tmp_path, "hover200", seeds=100)
    results = tmp_path / "hover200.parquet"
    run = quadsitl("campaign", "run", path, "--results", results, "--workers", 2)    # --keep-logs failed
    assert run.returncode == 1, run.stdout + run.stderr          # some runs failed: CI can gate on it
    assert run.stdout.strip().splitlines()[-1] == "200 runs: 100 passed, 100 failed"
    assert f"results: {results.resolve()}" in run.stdout
    assert "200/200 done" in run.stderr                           # the progress line's last state
    rows = read_rows(results)
    assert len(rows) == len({r["run_id"] for r in rows}) == 200
    failed = {r["run_id"] for r in rows if r["outcome"] != "passed"}
    pushed = {r["run_id"] for r in rows if r["a_disturbance"] == PUSHED}
    assert failed == pushed
    assert all("max_tilt_deg" in r["failures"] for r in rows if r["run_id"] in failed)
    assert all(r["m_flight_time_s"] > 3 and r["m_landing_distance_m"] < 1.0 for r in rows)
    kept = {r["run_id"] for r in rows if r["tlog"]}
    assert kept == failed and all(Path(r["tlog"]).stat().st_size > 10_000 for r in rows if r["tlog"])
    assert len(list((tmp_path / "hover200-logs").glob("*.tlog"))) == 100     # the passed runs' logs are gone

    report = quadsitl("campaign", "report", results)
    assert report.returncode == 1
    assert "200 runs, 100 passed, 100 failed" in report.stdout
    section = report.stdout.split("failed runs, worst first")[1].split("metrics")[0]
    named = {line.split()[0] for line in section.strip().splitlines()[1:]}
    assert len(named) == 20 and named <= failed                   # the first 20, every one a failing row
    html = (tmp_path / "hover200-report.html").read_text()
    assert html.count("data:image/png;base64,") >= 2 and "r0001" in html

    # `report --rerun ID` flies the row again with its tlog, and says it equals the stored result
    rerun = quadsitl("campaign", "report", results, "--rerun", "r0001")
    assert rerun.returncode == 0 and "equals the stored result" in rerun.stdout, rerun.stdout + rerun.stderr
    assert (tmp_path / "hover200-rerun" / "r0001.tlog").stat().st_size > 10_000

    # a row recomputed alone, in this process, equals its stored result
    c = spec.load(path)
    stored = next(r for r in rows if r["run_id"] == "r0101")
    assert same_result(stored, flat(c, fly_row(c, c.row("r0101")))) == []


@pytest.fixture(scope="module")
def killed_worker_results(tmp_path_factory):
    """A 24-run campaign on the local cluster during which one worker process is killed."""
    import psutil
    tmp = tmp_path_factory.mktemp("kill")
    path = campaign_file(tmp, "hover24", seeds=12)
    results = tmp / "hover24.parquet"
    proc = start("campaign", "run", path, "--results", results, "--workers", 2, "--keep-logs", "none")
    try:
        wait_rows(results, 6, proc)
        workers = [p for p in psutil.Process(proc.pid).children(recursive=True)
                   if "multiprocessing" in " ".join(p.cmdline()) and "resource_tracker" not in " ".join(p.cmdline())]
        assert workers, "no worker processes found"
        workers[0].kill()                         # mid-run: each worker always has a flight in hand
        out, _ = proc.communicate(timeout=600)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    return path, results, out, proc.returncode


def test_a_killed_worker_loses_no_row_and_duplicates_none(killed_worker_results):
    path, results, out, code = killed_worker_results
    assert code == 1, out
    assert out.strip().splitlines()[-1] == "24 runs: 12 passed, 12 failed"
    rows = read_rows(results)
    assert len(rows) == 24 and len({r["run_id"] for r in rows}) == 24
    import pyarrow.parquet as pq
    stored = sum(pq.read_table(p).num_rows for p in results.glob("part-*.parquet"))
    assert stored == 24                            # no row written twice, not even in another part


def test_ctrl_c_then_a_killed_client_then_resume_runs_only_the_missing_rows(tmp_path):
    path = campaign_file(tmp_path, "hover40r", seeds=20)
    results = tmp_path / "r.parquet"
    proc = start("campaign", "run", path, "--results", results, "--workers", 2, "--keep-logs", "none")
    wait_progress(proc, 4)                         # from its own progress line: polling the Parquet
    os.kill(proc.pid, signal.SIGINT)               # store under load was once slower than the campaign
                                                   # Ctrl-C: what finished is stored, and said so
    out, _ = proc.communicate(timeout=60)
    assert proc.returncode == 130, out
    interrupted = read_rows(results)
    assert f"interrupted: {len(interrupted)} of 40 runs stored" in out and 4 <= len(interrupted) < 40
    proc = start("campaign", "run", path, "--results", results, "--resume", "--workers", 2, "--keep-logs", "none")
    try:
        wait_rows(results, len(interrupted) + 4, proc)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)        # client and its workers, mid-campaign
        proc.wait()
    before = read_rows(results)
    assert len(interrupted) + 4 <= len(before) < 40
    again = quadsitl("campaign", "run", path, "--results", results, "--resume", "--workers", 2)
    assert (f"resuming: {len(before)} of 40 runs already in {results}, {40 - len(before)} to run"
            in again.stderr), again.stderr
    assert again.stdout.strip().splitlines()[-1] == "40 runs: 20 passed, 20 failed"
    after = read_rows(results)
    assert len(after) == 40 and len({r["run_id"] for r in after}) == 40
    kept = {r["run_id"]: r for r in after}
    assert all(deterministic([kept[r["run_id"]]]) == deterministic([r]) for r in before)
    # without --resume the results are not overwritten
    refused = quadsitl("campaign", "run", path, "--results", results)
    assert refused.returncode == 2 and "pass --resume" in refused.stderr


def test_an_external_scheduler_and_worker_give_the_same_results(tmp_path, killed_worker_results):
    path, embedded, _, _ = killed_worker_results
    port = free_udp_port()                         # free for TCP too on loopback, in practice
    sched = subprocess.Popen([DASK, "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=ENV, start_new_session=True)
    worker = subprocess.Popen([DASK, "worker", f"tcp://127.0.0.1:{port}", "--nworkers", "2", "--nthreads", "1",
                               "--no-dashboard"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=ENV,
                              start_new_session=True)
    try:
        results = tmp_path / "external.parquet"
        run = quadsitl("campaign", "run", path, "--results", results, "--scheduler", f"tcp://127.0.0.1:{port}")
        assert run.returncode == 1, run.stdout + run.stderr
        assert f"on tcp://127.0.0.1:{port}" in run.stdout
        assert deterministic(read_rows(results)) == deterministic(read_rows(embedded))
    finally:
        for p in (worker, sched):
            os.killpg(p.pid, signal.SIGTERM)
        for p in (worker, sched):
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)


def test_the_shipped_smoke_campaign_passes(tmp_path):
    """examples/campaigns/smoke.toml: the square mission over seeds, wind and mass tolerance."""
    results = tmp_path / "smoke.parquet"
    run = quadsitl("campaign", "run", ROOT / "examples" / "campaigns" / "smoke.toml", "--results", results,
                   "--workers", 2)
    assert run.returncode == 0, run.stdout + run.stderr
    assert run.stdout.strip().splitlines()[-1] == "20 runs: 20 passed, 0 failed"
    rows = read_rows(results)
    assert all(r["m_items_reached"] == 3 and r["m_max_speed_m_s"] <= 4.0 for r in rows)
    assert quadsitl("campaign", "report", results).returncode == 0
