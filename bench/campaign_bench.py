"""`quadsitl campaign`: flights per minute on 1 and 2 Dask workers, and the memory of a worker.

The same 24-run hover campaign (10 s of sim each) on an embedded LocalCluster of 1 and of 2
single-threaded worker processes; the ratio says how well the flights spread over the CPUs
(2.0 is perfect on two free cores). Memory: each worker's resident set after the campaign.
"""
from __future__ import annotations

import io
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from gcs_tools.campaign import runner, spec  # noqa: E402

CAMPAIGN = """
[campaign]
name = "bench"
duration_s = 10
commands = "1:arm;1.1:takeoff 1.5;3.5:land"
[axes]
seed = { from = 1, count = 24 }
[pass]
landed = true
"""


def rss_mb() -> float:
    import psutil
    return psutil.Process().memory_info().rss / 1e6


def warm_up() -> None:
    from gcs_tools.campaign.flight import EepromTemplate
    EepromTemplate.path("pixhawk")


def flights_per_minute(workers: int, tmp: Path) -> tuple[float, list[float], float]:
    path = tmp / "bench.toml"
    path.write_text(CAMPAIGN)
    c = spec.load(path)
    client, cluster = runner.connect(None, workers)
    try:
        client.run(warm_up)                            # every worker's EEPROM template made before the clock starts
        t0 = time.monotonic()
        s = runner.run(c, tmp / f"r{workers}.parquet", client=client, stream=io.StringIO(), keep_logs="none")
        wall = time.monotonic() - t0
        assert s.ran == c.size and s.passed == c.size, s
        mem = sorted(client.run(rss_mb).values())
    finally:
        client.close()
        cluster.close()
    return 60.0 * c.size / wall, mem, wall


def main() -> None:
    best: dict[int, tuple] = {}
    with tempfile.TemporaryDirectory() as d:
        for i, workers in enumerate((1, 2, 1, 2)):     # interleaved, the best of two each (noisy machine)
            sub = Path(d) / str(i)
            sub.mkdir()
            r = flights_per_minute(workers, sub)
            if workers not in best or r[0] > best[workers][0]:
                best[workers] = r
    (one, _, w1), (two, mem2, w2) = best[1], best[2]
    print("campaign (24 hover flights of 10 s sim, embedded LocalCluster)")
    print(f"  1 worker : {one:6.1f} flights/min ({w1:.1f} s)")
    print(f"  2 workers: {two:6.1f} flights/min ({w2:.1f} s), ratio {two / one:.2f} (2.0 = two free cores)")
    print(f"  memory per worker: {', '.join(f'{m:.0f} MB' for m in mem2)} resident after the campaign")


if __name__ == "__main__":
    main()
