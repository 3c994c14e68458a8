"""Micro-benchmark of the estimator's per-tick cost (not a test: timings vary by machine).

    OPENBLAS_NUM_THREADS=1 .venv/bin/python bench/estimator_bench.py

Records a flight of the real plant once, then replays its sensor frames through a fresh
estimator and times each ``update`` call. At 400 Hz the loop has 2500 us per tick.
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from firmware_py.estimation import Estimator, EstimatorConfig  # noqa: E402
from firmware_py.model import DEFAULT_MODEL  # noqa: E402
from tests.firmware_py.estimation.flight import fly  # noqa: E402  (the recorded flight the tests use)


def per_tick_cost_us(duration_s: float = 20.0, repeats: int = 3, loop_rate_hz: float = 400.0) -> dict:
    """Per-tick cost of ``Estimator.update`` in microseconds.

    Returns ``{"mean", "median", "p99", "max", "gps_tick_mean", "construct_ms"}``, each the best
    (lowest) over ``repeats`` replays of the same recorded flight.
    """
    flight = fly(None, duration_s=duration_s, sensor_rate_hz=loop_rate_hz)
    pairs = list(zip(flight.frames, flight.u_prev))
    gps_ticks = np.array([fr.gps is not None for fr, _ in pairs])
    best = None
    construct = []
    clock = time.perf_counter_ns
    for _ in range(repeats):
        t0 = clock()
        est = Estimator(DEFAULT_MODEL, EstimatorConfig(), loop_rate_hz)
        construct.append((clock() - t0) * 1e-6)
        cost = np.empty(len(pairs))
        update = est.update
        for i, (fr, u) in enumerate(pairs):
            t0 = clock()
            update(fr, u)
            cost[i] = clock() - t0
        cost *= 1e-3
        stats = {"mean": float(cost.mean()), "median": float(np.median(cost)),
                 "p99": float(np.percentile(cost, 99)), "max": float(cost.max()),
                 "gps_tick_mean": float(cost[gps_ticks].mean())}
        best = stats if best is None else {k: min(best[k], stats[k]) for k in stats}
    best["construct_ms"] = min(construct)
    return best


if __name__ == "__main__":
    r = per_tick_cost_us()
    print(f"estimator per tick: mean {r['mean']:.1f} us, median {r['median']:.1f} us, "
          f"p99 {r['p99']:.1f} us, max {r['max']:.1f} us; ticks with a GPS fix {r['gps_tick_mean']:.1f} us; "
          f"gain design at construction {r['construct_ms']:.1f} ms (loop budget at 400 Hz: 2500 us)")
