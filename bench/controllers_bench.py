"""Cost per 400 Hz tick of every control law the firmware can fly (seed 001's gain table, seed
000's ISMC, SMC and linear cascades): microseconds per ``update``, median of repeats.

Figures only (no pass/fail on timing), OPENBLAS_NUM_THREADS=1 (the Makefile sets it); in-process,
no plant: a hover estimate with small errors that change every tick (so filters and integrators
do their work), time stamps 2.5 ms apart.
"""
from __future__ import annotations

import math
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from firmware_py import boot  # noqa: E402
from firmware_py.control.design.seed000 import design_cascade  # noqa: E402
from firmware_py.control.ismc import Ismc  # noqa: E402
from firmware_py.control.linear_cascade import LinearCascade  # noqa: E402
from firmware_py.control.scheduled import ScheduledStateFeedback  # noqa: E402
from firmware_py.hal.storage import MemoryStorage  # noqa: E402
from firmware_py.messages import Reference, StateEstimate  # noqa: E402
from firmware_py.model import DEFAULT_MODEL  # noqa: E402
from firmware_py.storage.boards import BOARDS  # noqa: E402

TICKS = 2000
REPEATS = 7
DT_US = 2500
DRAG = 0.10


def default_table():
    st = MemoryStorage(16384)
    eeprom = boot.mount_storage(st, BOARDS["pixhawk"], st.set_aside, lambda _m: None)
    params = boot.load_params(eeprom, lambda _m: None)
    return boot.default_gain_table(params, boot.vehicle_model(params), 400)


def makers():
    table = default_table()
    m = DEFAULT_MODEL

    def lin(kind, **kw):
        return lambda: LinearCascade(m, design_cascade(kind), drag_n_s_m=DRAG, **kw)
    return {
        "lqr": lambda: ScheduledStateFeedback(table, m, dt_s=1 / 400),
        "ismc": lambda: Ismc(m),
        "smc": lambda: Ismc(m, integral=False),
        "pd": lin("pd"),
        "pd-track": lin("pd", tracking=True),
        "pd-track-dob": lin("pd", tracking=True, observer_rad_s=1.5),
        "lead": lin("lead"),
        "pid": lin("pid"),
        "pid-opt": lin("pid-opt"),
    }


def inputs(n: int):
    """n (estimate, reference) pairs: a 3 m circle reference, the vehicle a few cm off it."""
    out = []
    w = 2 * math.pi / 18.85
    for k in range(n):
        t = k * DT_US * 1e-6
        c, s = math.cos(w * t), math.sin(w * t)
        ref = Reference((3 * c, 3 * s, -2.0), (-3 * w * s, 3 * w * c, 0.0),
                        (-3 * w * w * c, -3 * w * w * s, 0.0))
        e = 0.02 * math.sin(7.0 * t)
        est = StateEstimate(k * DT_US, (3 * c + e, 3 * s - e, -2.0 + e), (e, -e, 0.5 * e),
                            (e, -e, 0.1 * e), (0.3 * e, -0.2 * e, 0.1 * e), (e, -e, 0.0),
                            (0.0, 0.0, 0.0), None, True)
        out.append((est, ref))
    return out


def cost_us(make, pairs) -> float:
    times = []
    for _ in range(REPEATS):
        ctrl = make()
        ctrl.armed = True
        upd = ctrl.update
        t0 = time.perf_counter()
        for est, ref in pairs:
            upd(est, ref)
        times.append((time.perf_counter() - t0) / len(pairs))
    return statistics.median(times) * 1e6


def main() -> None:
    pairs = inputs(TICKS)
    print(f"\ncontroller cost per tick ({TICKS} ticks x {REPEATS} repeats, median; 400 Hz budget "
          "2500 us)")
    print(f"  {'law':<14} {'us/tick':>8}")
    for name, make in makers().items():
        print(f"  {name:<14} {cost_us(make, pairs):8.1f}")


if __name__ == "__main__":
    main()
