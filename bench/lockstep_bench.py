"""Issue 10's speed figures side by side, measured in one run:

- the bare lockstep exchange (two small processes, pymavlink only: exchange_bench.py) and
  plant + firmware over UDP (400 Hz loop, default airframe with noise, default sub-steps),
  unpinned and pinned to one CPU, and their ratio (goal >= 0.6 in both placements);
- the in-process runner (the same code in one process) on the same hover, and on a full
  mission (goal >= 50x real time on one core);
- where the firmware's time goes: its own per-task means, today's against the landed main's
  before this work (docs/notes/speed_baseline.json, measured the same way).

Rates are taken after the first reply (start-up has its own bench), best of ``runs``: the
machines are shared and noisy.
"""
from __future__ import annotations

import json
import os
import re
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

from exchange_bench import bare_exchange_rate  # noqa: E402
from gcs_tools import sitl  # noqa: E402
from tests.conftest import free_udp_port  # noqa: E402

LOOP_HZ = 400
GOAL_RATIO, GOAL_INPROCESS_X = 0.6, 50.0
HOVER_S = 30.0
SCHEDULE = "1:arm;1.5:takeoff 2"
BASELINE = ROOT / "docs" / "notes" / "speed_baseline.json"
MISSION = ROOT / "tests" / "gcs_tools" / "data" / "missions" / "inspection.waypoints"


def udp_hover(pin: bool, sim_s: float = HOVER_S):
    """(sim s per wall s after the first reply, firmware task means {name: us})."""
    with tempfile.TemporaryDirectory() as tmp:
        log = open(Path(tmp) / "log.txt", "w+")
        procs = sitl.start(90, speed="max", seed=1, plant_args=["--duration", str(sim_s)],
                           firmware_args=["--wipe", "--commands", SCHEDULE], workdir=tmp,
                           pin_cpu=0 if pin else None, sim_port=free_udp_port(), gcs_port=free_udp_port(),
                           api_port=free_udp_port(), stdout=log, stderr=log)
        procs.plant.wait(timeout=900)
        procs.stop()
        log.seek(0)
        text = log.read()
    m = re.search(r"\(([\d.]+)x\), ([\d.]+)x from the first reply", text)
    return (float(m.group(2)) if m else 0.0), task_means(text)


def task_means(text: str) -> dict[str, float]:
    line = re.search(r"task mean/max us \(overruns\): (.*)", text)
    if not line:
        return {}
    return {name: float(mean) for name, mean in re.findall(r"(\w+) (\d+)/\d+ \(\d+\)", line.group(1))}


def inprocess(sim_s: float, *, mission: bool, pin: bool = True) -> tuple[float, dict[str, float]]:
    """Sim s per wall s of the in-process runner after boot (GCS links open, as by default)."""
    from gcs_tools.inprocess import InProcessVehicle
    from gcs_tools.mission_files import read_mission
    if pin and hasattr(os, "sched_setaffinity"):
        old = os.sched_getaffinity(0)
        os.sched_setaffinity(0, {min(old)})
    try:
        with tempfile.TemporaryDirectory() as tmp:
            items = read_mission(MISSION).items if mission else None
            commands = "1:arm;1.5:mission" if mission else SCHEDULE
            log = open(Path(tmp) / "log.txt", "w+")
            v = InProcessVehicle(plant_args=["--duration", str(sim_s)], firmware_args=["--wipe", "--commands", commands],
                                 seed=1, instance=91, workdir=tmp, gcs_port=free_udp_port(),
                                 api_port=free_udp_port(), record=False, mission=items, log=log)
            t0 = time.perf_counter()
            v.run()
            wall = time.perf_counter() - t0
            v.close()
            log.seek(0)
            text = log.read()
            if mission:
                assert "Landing detected" in text, "the benchmark mission did not complete"
            return v.time_s / wall, task_means(text)
    finally:
        if pin and hasattr(os, "sched_setaffinity"):
            os.sched_setaffinity(0, old)


def best(fn, runs: int):
    results = [fn() for _ in range(runs)]
    return max(results, key=lambda r: r[0] if isinstance(r, tuple) else r)


def main(runs: int = 2) -> None:
    print("== lockstep speed: the bare exchange against plant + firmware over UDP (400 Hz) ==")
    tasks = {}
    for pin in (False, True):
        where = "one CPU " if pin else "two CPUs"
        bare = best(lambda: bare_exchange_rate(pin, 5.0), runs)
        ratio_x, tasks[pin] = best(lambda: udp_hover(pin), runs)
        ticks = ratio_x * LOOP_HZ
        print(f"  {where}: bare exchange {bare:7.0f} round trips/s, full stack {ticks:6.0f} ticks/s "
              f"({ratio_x:4.1f}x real time): ratio {ticks / bare:.2f} (goal >= {GOAL_RATIO})")
    print("== in-process runner (one process, in-memory sim link, GCS links open), one CPU ==")
    hover_x, _ = best(lambda: inprocess(HOVER_S, mission=False), runs)
    mission_x, ip_tasks = best(lambda: inprocess(150.0, mission=True), runs)
    print(f"  hover {HOVER_S:.0f} s: {hover_x:5.1f}x real time; full mission (inspection.waypoints, "
          f"150 s): {mission_x:5.1f}x (goal >= {GOAL_INPROCESS_X:.0f}x)")
    print("== firmware cost per task, mean us per run (UDP, one CPU; in-process mission) ==")
    before = json.loads(BASELINE.read_text()) if BASELINE.exists() else {}
    names = list(dict.fromkeys([*before.get("tasks_us", {}), *tasks[True], *ip_tasks]))
    if before:
        print(f"  before: {before.get('what', 'landed main')}")
    print(f"  {'task':<12} {'before':>8} {'UDP now':>8} {'in-proc':>8}")
    for name in names:
        b = before.get("tasks_us", {}).get(name)
        print(f"  {name:<12} {b if b is not None else '-':>8} {tasks[True].get(name, '-'):>8} "
              f"{ip_tasks.get(name, '-'):>8}")
    share = {"navigator": 1 / 8, "battery": 1 / 40, "param_save": 1 / 400}      # 50, 10, 1 Hz of 400
    per_tick = lambda t: sum(v * share.get(k, 1.0) for k, v in t.items())        # noqa: E731
    if before:
        print(f"  per tick (slower tasks by their share): before {per_tick(before['tasks_us']):.0f} us, UDP now {per_tick(tasks[True]):.0f} us "
              f"(pwm_out holds the send that wakes the plant), in-process {per_tick(ip_tasks):.0f} us")


if __name__ == "__main__":
    main()
