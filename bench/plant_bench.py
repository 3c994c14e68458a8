"""Plant-only cost per sensor period, and lockstep steps/s against a minimal pymavlink client."""
from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from quadsitl_common.esc import volts_to_pulse_us  # noqa: E402
from sitl_plant.plant import InitialState, Plant  # noqa: E402
from tests.conftest import free_udp_port  # noqa: E402
from tests.e2e.fake_firmware import FakeFirmware  # noqa: E402

TARGET_US = 20.0     # what the in-process runner's 50x real time needs of the plant (issue 10)


def plant_cost_us(substeps: int, integrator: str, periods: int = 8000) -> float:
    p = Plant("savs", substeps=substeps, integrator=integrator, seed=1,
              initial=InitialState(pos_ned_m=(0, 0, -10)))
    pwm = [volts_to_pulse_us(2.852)] * 4
    best = float("inf")
    for _ in range(3):                       # best of 3: the machines are shared
        t0 = time.perf_counter()
        for _ in range(periods):
            p.advance(pwm)
            p.sample()
        best = min(best, (time.perf_counter() - t0) / periods * 1e6)
    return best


def lockstep_rate(pin: bool, sim_s: float = 10.0) -> float:
    port = free_udp_port()
    proc = subprocess.Popen([sys.executable, "-m", "sitl_plant", "--sim-port", str(port),
                             "--duration", str(sim_s), "--no-noise"], stderr=subprocess.DEVNULL)
    if pin:
        os.sched_setaffinity(proc.pid, {0})
        os.sched_setaffinity(0, {0})
    try:
        ff = FakeFirmware(port)
        ff.connect()
        pwm = [volts_to_pulse_us(2.852)] * 4
        steps, t0 = 0, time.perf_counter()
        while True:
            try:
                msgs = ff.receive(timeout_s=1.0)
            except OSError:
                break
            for m in msgs:
                if m.get_type() == "HIL_SENSOR":
                    ff.send_controls(m.time_usec, pwm)
                    steps += 1
        elapsed = time.perf_counter() - t0 - 1.0      # minus the final receive timeout
        ff.close()
    finally:
        proc.wait(timeout=30)
        os.sched_setaffinity(0, set(range(os.cpu_count() or 1)))
    return steps / elapsed


def main() -> None:
    print("== sitl_plant: cost per 400 Hz sensor period (advance + sensors), best of 3 ==")
    for integrator in ("rk4", "butcher"):
        for substeps in (1, 2, 3):
            us = plant_cost_us(substeps, integrator)
            print(f"  {integrator:8s} {substeps} sub-steps ({400 * substeps:4d} Hz physics): "
                  f"{us:6.1f} us  ({us / TARGET_US:.2f} x the {TARGET_US:.0f} us target)")
    print("== sitl_plant: lockstep over UDP against a minimal pymavlink client ==")
    for pin in (False, True):
        rate = lockstep_rate(pin)
        print(f"  {'one CPU ' if pin else 'two CPUs'}: {rate:7.0f} steps/s = {rate / 400:5.1f} x real time")


if __name__ == "__main__":
    main()
