"""A firmware killed (SIGKILL, from its own storage HAL) at a random byte of a parameter save, a
mission upload or a gain-table upload boots again on the same image with every area old or new
and nothing it acknowledged lost; on both boards (tests/e2e/power_cuts.py does the rounds;
bench/power_cut_bench.py runs over 1000 of them)."""
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from tests.e2e.power_cuts import AREAS

ROOT = Path(__file__).resolve().parents[2]


def kill_rounds(*args: str) -> list[dict]:
    """Run the rounds in a process of their own (it forks the vehicles: no pytest threads there)."""
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1")
    r = subprocess.run([sys.executable, "-m", "tests.e2e.power_cuts", "--json", *args], cwd=ROOT,
                       capture_output=True, text=True, timeout=900, env=env)
    out = r.stdout.strip().splitlines()[-1] if r.stdout.strip() else "{}"
    reports = json.loads(out)
    assert r.returncode == 0 and isinstance(reports, list), (reports, r.stderr[-2000:])
    return reports


def assert_every_area_survived(report: dict, kills_per_area: int) -> None:
    for board, b in report["boards"].items():
        assert b["boots_clean"], board
        for area in AREAS:
            a = b["areas"][area]
            # every kill landed inside the area's write and left its old (or complete new) content
            assert a["kills"] >= kills_per_area, (board, area, a)
            assert a["killed_old"] + a["killed_new"] == a["kills"], (board, area, a)
            assert a["killed_old"] >= 1, (board, area, a)


def test_thirty_kills_inside_writes_lose_nothing_on_either_board():
    (report,) = kill_rounds("--kills", "30")
    assert report["kills"] >= 30
    assert_every_area_survived(report, 5)
    for board, b in report["boards"].items():
        areas = b["areas"]
        # the cuts are spread over the write, not piled on its first line
        assert sum(a["distinct_lines_cut"] for a in areas.values()) >= 6, (board, areas)
        # a write that just fits completes and is acknowledged; one acknowledged before a
        # cut in the next write is kept
        assert sum(a["completed_acked_new"] for a in areas.values()) >= 1, (board, areas)
        assert sum(a["acked_then_cut_kept"] for a in areas.values()) >= 1, (board, areas)


@pytest.mark.slow
def test_launched_firmware_processes_killed_inside_writes_lose_nothing():
    """The same with ``python -m firmware_py`` and the plant as ``quadsitl sitl`` starts them."""
    (report,) = kill_rounds("--kills", "0", "--launched", "12")
    assert report["kind"] == "LaunchedVehicle" and report["kills"] >= 12
    assert_every_area_survived(report, 2)
