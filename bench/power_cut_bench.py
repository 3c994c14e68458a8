"""Power cuts inside the write window, over 1000 of them: the firmware killed by SIGKILL from its
storage HAL at a random byte of a parameter save, a mission upload or a gain-table upload, on
both boards, then booted again on the same image (tests/e2e/power_cuts.py does the rounds).

Most vehicles are forked from one warm process (a boot per cut, no interpreter start); a share
are ``python -m firmware_py`` with its plant as the launcher starts them. Prints the kills per
board and area, how many left the old and how many the new content, and how many lost anything
(a round that loses something stops the run and prints FAILED).

    python bench/power_cut_bench.py [--kills 1002] [--launched 60]
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--kills", type=int, default=1002, help="forked vehicles killed inside a write")
    p.add_argument("--launched", type=int, default=60, help="launched firmware processes killed")
    args = p.parse_args(argv)
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1")
    t0 = time.monotonic()
    # its own process: the rounds fork, and a bench process may hold threads (Dask, pytest)
    r = subprocess.run([sys.executable, "-m", "tests.e2e.power_cuts", "--json", "--kills", str(args.kills),
                        "--launched", str(args.launched)], cwd=ROOT, capture_output=True, text=True, env=env)
    out = r.stdout.strip().splitlines()[-1] if r.stdout.strip() else "{}"
    reports = json.loads(out)
    print("power cuts inside the write window (SIGKILL from the storage HAL at a random byte)")
    if r.returncode != 0 or not isinstance(reports, list):
        print(f"  FAILED: {reports.get('failed', r.stderr[-2000:]) if isinstance(reports, dict) else reports}")
        return 1
    total = 0
    for rep in reports:
        print(f"  {rep['kind']}: {rep['kills']} kills in {rep['wall_s']:.0f} s")
        print(f"    {'board':9s} {'area':8s} {'kills':>6s} {'old':>5s} {'new':>5s} {'lost':>5s} "
              f"{'acked+cut kept':>14s} {'fit+acked':>9s} {'cut bytes':>11s} {'lines':>5s}")
        for board, b in rep["boards"].items():
            for area, a in b["areas"].items():
                print(f"    {board:9s} {area:8s} {a['kills']:6d} {a['killed_old']:5d} {a['killed_new']:5d} "
                      f"{0:5d} {a['acked_then_cut_kept']:14d} {a['completed_acked_new']:9d} "
                      f"{a['cut_byte_min']:5d}-{a['cut_byte_max']:<5d} {a['distinct_lines_cut']:5d}")
            print(f"    {board:9s} boots clean after the last cut: {b['boots_clean']}")
        total += rep["kills"]
    print(f"  {total} kills, 0 lost anything ({time.monotonic() - t0:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
