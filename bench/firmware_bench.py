"""Plant + firmware in lockstep over UDP: sim seconds per wall second for a 400 Hz hover,
and where the firmware's time goes (per-task mean, from the firmware's own counters)."""
from __future__ import annotations

import re
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from gcs_tools import sitl  # noqa: E402
from tests.conftest import free_udp_port  # noqa: E402

GOAL_TICKS_S = 8000


def run(pin: bool, sim_s: float = 20.0):
    with tempfile.TemporaryDirectory() as tmp:
        log = open(Path(tmp) / "log.txt", "w+")
        t0 = time.monotonic()
        procs = sitl.start(90, speed="max", seed=1, plant_args=["--duration", str(sim_s)],
                           firmware_args=["--wipe", "--commands", "4:arm;5:takeoff 2"], workdir=tmp,
                           pin_cpu=0 if pin else None, sim_port=free_udp_port(), gcs_port=free_udp_port(),
                           api_port=free_udp_port(), stdout=log, stderr=log)
        procs.plant.wait(timeout=600)
        wall = time.monotonic() - t0
        procs.stop()
        log.seek(0)
        text = log.read()
    m = re.search(r"done: ([\d.]+) s simulated in ([\d.]+) s wall", text)
    tasks = re.search(r"task mean/max us \(overruns\): (.*)", text)
    sim, plant_wall = (float(m.group(1)), float(m.group(2))) if m else (0.0, wall)
    return sim / plant_wall, sim * 400 / plant_wall, tasks.group(1) if tasks else "?"


def main() -> None:
    print("== plant + firmware, lockstep over UDP, 400 Hz hover (arm at 4 s, take off at 5 s) ==")
    for pin in (False, True):
        ratio, ticks, tasks = run(pin)
        print(f"  {'one CPU ' if pin else 'two CPUs'}: {ratio:5.1f} x real time, {ticks:6.0f} ticks/s "
              f"({ticks / GOAL_TICKS_S:.2f} x the {GOAL_TICKS_S} ticks/s goal)")
    print(f"  firmware task cost, mean/max us per run (overruns): {tasks}")
    print("  (pwm_out includes the send that wakes the plant: pinned, the plant runs inside it)")


if __name__ == "__main__":
    main()
