"""`quadsitl sitl --count 8 --speed 1`: does every vehicle of a fleet hold real time?

Eight vehicles (plant + firmware each, lockstep paced to the wall clock) hover for 20 s of sim
time; each plant reports its pace after the first reply and how far it ever fell behind the
wall clock. Goal (issue 10): every vehicle's sim clock within 2 % of the wall clock.
"""
from __future__ import annotations

import re
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from gcs_tools.sitl import Fleet, FleetOptions  # noqa: E402

COUNT, SIM_S, GOAL = 8, 20.0, 0.02


def run(count: int = COUNT, sim_s: float = SIM_S):
    with tempfile.TemporaryDirectory() as tmp:
        opts = FleetOptions(count=count, instance_base=150, speed="1", workdir=Path(tmp), wipe=True,
                            plant_args=["--duration", str(sim_s)],
                            firmware_args=["--commands", "2:arm;2.5:takeoff 2"],
                            sim_port_base=45600, gcs_port_base=45700, api_port_base=45800)
        fleet = Fleet(opts).start()
        try:
            deadline = time.monotonic() + sim_s * 3 + 60
            for v in fleet.vehicles:
                v.procs.plant.wait(timeout=max(deadline - time.monotonic(), 1))
        finally:
            fleet.stop()
        out = []
        for v in fleet.vehicles:
            text = v.log.read_text()
            m = re.search(r"([\d.]+)x from the first reply, ([\d.]+)x over the second half, "
                          r"at most (\d+) ms behind", text)
            out.append((v.instance, float(m.group(1)), float(m.group(2)), int(m.group(3))) if m
                       else (v.instance, 0.0, 0.0, -1))
        return out


def main() -> None:
    print(f"== fleet: {COUNT} vehicles, lockstep at --speed 1, {SIM_S:.0f} s hover each ==")
    rows = run()
    for inst, whole, steady, behind in rows:
        print(f"  vehicle {inst}: {whole:.4f}x wall clock from its first reply (the fleet's start-up "
              f"included), {steady:.4f}x over the last {SIM_S / 2:.0f} s; at most {behind} ms behind")
    for label, k in (("from the first reply", 1), ("in steady flight (second half)", 2)):
        worst = max(abs(r[k] - 1.0) for r in rows)
        print(f"  worst deviation {label}: {worst * 100:.2f} % of wall clock (goal <= {GOAL * 100:.0f} %): "
              f"{'held' if worst <= GOAL else 'NOT held'}")


if __name__ == "__main__":
    main()
