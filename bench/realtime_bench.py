"""Real-time pacing: how late a 400 Hz tick starts with sleep alone and with sleep + spin.

Issue 10 asks for p99 <= 0.5 ms lateness of the tick start with ``--realtime`` and for the CPU
cost of getting there. This runs ``firmware_py.hal.pacing.TickPacer`` alone (no firmware work
between ticks) so the numbers are the pacer's floor on this machine; CPU is the process CPU
time over wall time, i.e. mostly what the busy-wait burns. A last row repeats the spin run under SCHED_FIFO
priority 1 (when the OS allows it): on a loaded machine most late ticks are the spinning
process being preempted, not sleep waking late, and a real-time priority removes those.
"""
from __future__ import annotations

import os
import sys
import time
from pathlib import Path
from typing import NamedTuple

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from firmware_py.hal.pacing import DEFAULT_SPIN_S, TickPacer  # noqa: E402

RATE_HZ = 400.0
GOAL_P99_US = 500.0


class PacerRun(NamedTuple):
    spin_s: float
    ticks: int
    p50_us: float
    p99_us: float
    max_us: float
    late: int             # ticks later than 0.5 ms
    overruns: int         # ticks later than one period
    cpu_fraction: float   # process CPU time / wall time
    spin_fraction: float  # busy-wait time / wall time, as the pacer counts it


def pacer_run(spin_s: float, seconds: float = 5.0, rate_hz: float = RATE_HZ,
              fifo: bool = False) -> PacerRun:
    """Pace empty ticks for ``seconds`` and return the pacer's statistics and the CPU used.

    ``fifo`` runs them under SCHED_FIFO priority 1 (raises PermissionError where not allowed)
    and restores the normal policy afterwards.
    """
    pacer = TickPacer(1.0 / rate_hz, spin_s=spin_s)
    n = round(seconds * rate_hz)
    if fifo:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(1))
    try:
        cpu0, wall0 = time.process_time(), time.perf_counter()
        for _ in range(n + 1):                # the first wait only anchors the schedule
            pacer.wait()
        cpu, wall = time.process_time() - cpu0, time.perf_counter() - wall0
    finally:
        if fifo:
            os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
    p50, p99, mx = pacer.lateness_percentiles_us()
    return PacerRun(spin_s, pacer.ticks, p50, p99, mx, pacer.late_count, pacer.overruns,
                    cpu / wall, pacer.spin_fraction)


def main() -> None:
    print(f"== real-time pacing: {RATE_HZ:.0f} Hz empty ticks, 5 s each "
          f"(goal p99 <= {GOAL_P99_US:.0f} us) ==")
    for spin_s, fifo in ((0.0, False), (DEFAULT_SPIN_S, False), (DEFAULT_SPIN_S, True)):
        try:
            r = pacer_run(spin_s, fifo=fifo)
        except PermissionError:
            print("  SCHED_FIFO not permitted here: row skipped")
            continue
        label = f"spin {r.spin_s * 1e3:.1f} ms{' FIFO' if fifo else '     '}"
        print(f"  {label}: lateness p50 {r.p50_us:6.1f} us  p99 {r.p99_us:7.1f} us  max {r.max_us:8.1f} us  "
              f"late {r.late}/{r.ticks}  overruns {r.overruns}  "
              f"CPU {100 * r.cpu_fraction:4.1f} % (spinning {100 * r.spin_fraction:4.1f} %)  "
              f"{'ok' if r.p99_us <= GOAL_P99_US else 'MISSES the goal'}")
    print(f"  the firmware itself, --realtime hover for 10 s (plant paced to the wall clock):\n"
          f"    {firmware_realtime()}")


def firmware_realtime(seconds: float = 10.0) -> str:
    """The real firmware in --realtime with a wall-clock plant: its own lateness report line."""
    import re
    import tempfile
    from gcs_tools import sitl
    from tests.conftest import free_udp_port
    with tempfile.TemporaryDirectory() as tmp:
        log = open(Path(tmp) / "log.txt", "w+")
        procs = sitl.start(92, speed="1", seed=1, plant_args=["--no-lockstep", "--duration", str(seconds)],
                           firmware_args=["--wipe", "--realtime", "--commands", "2:arm;2.5:takeoff 2"],
                           workdir=tmp, sim_port=free_udp_port(), gcs_port=free_udp_port(),
                           api_port=free_udp_port(), stdout=log, stderr=log)
        procs.plant.wait(timeout=seconds * 4 + 30)
        procs.stop()
        log.seek(0)
        text = log.read()
    m = re.search(r"tick start lateness (.*)", text)
    ticks = re.search(r"after (\d+) ticks, (\d+) overruns", text)
    return (m.group(1) if m else "no report") + (f"; {ticks.group(1)} ticks, {ticks.group(2)} task overruns"
                                                 if ticks else "")


if __name__ == "__main__":
    main()
