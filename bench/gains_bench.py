"""The gain table, from design to flight: design time per method, the table codec, the
scheduled law's cost per 400 Hz tick (ISMC as the baseline) and the boot-time check.

Figures only (no pass/fail on timing): medians of a few runs, OPENBLAS_NUM_THREADS=1 (the
Makefile sets it). Every figure is in-process; no plant, no UDP.
"""
from __future__ import annotations

import dataclasses
import statistics
import sys
import time
import timeit
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from firmware_py.boot import validate_gain_table  # noqa: E402
from firmware_py.control.design.entry import METHODS  # noqa: E402
from firmware_py.control.design.table import design_table  # noqa: E402
from firmware_py.control.ismc import Ismc  # noqa: E402
from firmware_py.control.scheduled import ScheduledStateFeedback  # noqa: E402
from firmware_py.hal.storage import MemoryStorage  # noqa: E402
from firmware_py.messages import Reference, StateEstimate  # noqa: E402
from firmware_py.model import DEFAULT_MODEL  # noqa: E402
from firmware_py.storage.boards import BOARDS  # noqa: E402
from firmware_py.storage.eeprom import Eeprom  # noqa: E402
from firmware_py.storage.gains import decode_table, encode_table  # noqa: E402

LOOP_HZ = 400
DT = 1.0 / LOOP_HZ
SEED_REFS = ["1", "2", "3", "4"]
TICK_BATCH = 1000          # ticks per timed batch (a Gramian plan lasts GT_GRAM_T = 5 s = 2000)
TICK_BATCHES = 5

# one fixed estimate near each model's reference 1, errors small enough that no motor
# saturates under any method (Elkrief's lambda* gains clip at 10x these errors)
POS_EST = StateEstimate(time_us=1_000_000, pos_ned_m=(0.005, -0.003, -0.998),
                        vel_ned_m_s=(0.01, 0.005, -0.002), euler_rad=(0.001, -0.002, 0.003),
                        rates_frd_rad_s=(0.002, 0.001, -0.001), vel_body_m_s=(0.01, 0.005, -0.002),
                        accel_ned_m_s2=(0.0, 0.0, 0.0), origin=None, valid=True)
POS_REF = Reference((0.0, 0.0, -1.0))                                     # full12 reference 1
ATT_EST = dataclasses.replace(POS_EST, euler_rad=(0.001, -0.099, 0.002))
ATT_REF = Reference((0.0, 0.0, -1.0), attitude_rad=(0.0, -0.1, 0.0))      # attitude6 reference 1
HOVER_REF = Reference((0.0, 0.0, -1.0))


def _median_ms(fn, runs: int) -> float:
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times) * 1e3


# ------------------------------------------------------------------ design
def design_times() -> dict:
    """{(model, method, refs): (ms per table, entries)}; lqi on attitude6 is refused."""
    for model in ("attitude6", "full12"):                  # imports and first-call caches
        design_table(model, "elkrief", SEED_REFS, DEFAULT_MODEL)
        design_table(model, "dlqr", SEED_REFS, DEFAULT_MODEL, dt=DT)
    out = {}
    for model in ("attitude6", "full12"):
        for method in METHODS:
            if model == "attitude6" and method == "lqi":
                out[(model, method, "1-4")] = None
                continue
            # attitude6 lqr places the poles by searching Q (about 0.5 s a table): 3 runs
            runs = 3 if (model, method) == ("attitude6", "lqr") else 11
            ms = _median_ms(lambda: design_table(model, method, SEED_REFS, DEFAULT_MODEL, dt=DT), runs)
            out[(model, method, "1-4")] = (ms, len(SEED_REFS))
    ms = _median_ms(lambda: design_table("full12", "lqi", ["hover"], DEFAULT_MODEL, dt=DT), 21)
    out[("full12", "lqi", "hover")] = (ms, 1)
    return out


def print_design(times: dict) -> None:
    print("== gain design: design_table, median of 3-21 runs (ms per table, ms per entry) ==")
    base = times[("full12", "lqi", "hover")][0]
    for (model, method, refs), v in times.items():
        label = f"{model:9s} {method:13s} at {refs:5s}"
        if v is None:
            print(f"  {label}:  refused (lqi integrates X, Y, Z, psi: a full12 design)")
            continue
        ms, n = v
        print(f"  {label}: {ms:8.2f} ms/table {ms / n:8.2f} ms/entry "
              f"({ms / base:6.1f} x the boot default's design)")
    print(f"  (boot default = full12/lqi at hover, dlqr at {LOOP_HZ} Hz: what a wiped EEPROM designs)")


# ------------------------------------------------------------------ codec
def _us_per_call(fn, number: int, repeat: int = 5) -> float:
    return statistics.median(timeit.repeat(fn, number=number, repeat=repeat)) / number * 1e6


def print_codec(seed4) -> None:
    print("== gain table codec: storage/gains.py encode_table / decode_table (median us per call) ==")
    pix = []                                   # 20 full12 entries: the seed's four, 5 times over
    for k in range(5):
        for e in seed4:
            x = np.array(e.x_eq, dtype=float)
            x[0] += 2.0 * k
            pix.append(dataclasses.replace(e, x_eq=x))
    tables = (("seed 4-entry full12", seed4, "mega2560"), ("20-entry full12", pix, "pixhawk"))
    for label, entries, board in tables:
        data = encode_table(entries)
        assert len(decode_table(data)) == len(entries)
        enc = _us_per_call(lambda: encode_table(entries), 2000)
        dec = _us_per_call(lambda: decode_table(data), 2000)
        cap = Eeprom(MemoryStorage(BOARDS[board].storage_bytes), board).capacity("gains")
        print(f"  {label:20s}: {len(data):5d} bytes ({len(data) / cap:4.0%} of the {board} gains area, "
              f"{cap} B); encode {enc:6.1f} us, decode {dec:6.1f} us "
              f"({enc / len(entries):5.1f} / {dec / len(entries):5.1f} us per entry)")


# ------------------------------------------------------------------ controller cost
def _tick_us(ctrl, est, ref, *, gramian: bool = False) -> tuple[float, bool]:
    """Median us per update over TICK_BATCHES batches; a Gramian batch starts a fresh plan
    (reset, one untimed switch tick) so every timed tick is inside the plan."""
    ctrl.armed = True
    per, sat = [], False
    for _ in range(TICK_BATCHES):
        ctrl.reset()
        out = ctrl.update(est, ref)            # first tick: entry choice (Gramian: plan start)
        if gramian:
            assert ctrl._plan is not None and ctrl._plan.ticks_left > TICK_BATCH
        up = ctrl.update
        t0 = time.perf_counter()
        for _ in range(TICK_BATCH):
            out = up(est, ref)
        per.append((time.perf_counter() - t0) / TICK_BATCH * 1e6)
        if gramian:
            assert ctrl._plan is not None           # still inside the plan
        sat = sat or out.saturated or out.nonfinite
    return statistics.median(per), sat


def _plan_start_us(ctrl, est, ref, n: int = 200) -> float:
    ctrl.armed = True
    t = []
    for _ in range(n):
        ctrl.reset()
        t0 = time.perf_counter()
        ctrl.update(est, ref)
        t.append(time.perf_counter() - t0)
    return statistics.median(t) * 1e6


def print_controller() -> None:
    print(f"== controller cost per {LOOP_HZ} Hz tick: update(est, ref) on a fixed estimate "
          f"(median of {TICK_BATCHES} x {TICK_BATCH} ticks) ==")
    ismc = Ismc(DEFAULT_MODEL, switching="tanh")
    base, sat = _tick_us(ismc, POS_EST, POS_REF)
    print(f"  baseline ISMC (tanh), position reference: {base:6.1f} us/tick "
          f"({base * LOOP_HZ / 1e4:4.1f} % of a {LOOP_HZ} Hz period)" + ("  [saturated]" if sat else ""))
    rows = []
    for model in ("attitude6", "full12"):
        est, ref = (ATT_EST, ATT_REF) if model == "attitude6" else (POS_EST, POS_REF)
        for method in METHODS:
            if model == "attitude6" and method == "lqi":
                continue
            entries = [t.entry for t in design_table(model, method, SEED_REFS, DEFAULT_MODEL, dt=DT)]
            if model == "attitude6":               # attitude hold needs a position entry too
                entries += [t.entry for t in design_table("full12", "lqi", ["hover"], DEFAULT_MODEL, dt=DT)]
            ctrl = ScheduledStateFeedback(entries, DEFAULT_MODEL, dt_s=DT)
            gram = method == "gramian"
            us, sat = _tick_us(ctrl, est, ref, gramian=gram)
            name = f"{model}/{'full12i ' if method == 'lqi' else ''}{method} 1-4"
            rows.append((name + (" in a plan" if gram else ""), us, sat))
            if gram:
                rows.append((name + " plan start", _plan_start_us(ctrl, est, ref), False))
    hover = [t.entry for t in design_table("full12", "lqi", ["hover"], DEFAULT_MODEL, dt=DT)]
    us, sat = _tick_us(ScheduledStateFeedback(hover, DEFAULT_MODEL, dt_s=DT), POS_EST, HOVER_REF)
    rows.append(("default hover LQI (full12i)", us, sat))
    for name, us, sat in rows:
        print(f"  {name:36s}: {us:6.1f} us/tick ({us / base:4.2f} x ISMC)"
              + ("  [saturated]" if sat else ""))
    print("  (attitude6 tables flown with an attitude reference, the table plus the hover LQI as its "
          "position entry; plan start = the switch tick that plans eq. 4.43)")


# ------------------------------------------------------------------ boot check
def print_boot(seed4) -> None:
    print(f"== boot: validate_gain_table (ZOH at 1/{LOOP_HZ} s, |z| < 1 per entry) ==")
    table = seed4 + [t.entry for t in design_table("full12", "lqi", ["hover"], DEFAULT_MODEL, dt=DT)]
    why = validate_gain_table(table, DEFAULT_MODEL, LOOP_HZ)
    ms = _median_ms(lambda: validate_gain_table(table, DEFAULT_MODEL, LOOP_HZ), 21)
    print(f"  seed 4-entry full12 lqr + hover LQI ({len(table)} entries): {ms:6.2f} ms "
          f"({ms / len(table):5.2f} ms/entry), verdict: {why or 'flies'}")


def main() -> None:
    t0 = time.perf_counter()
    times = design_times()
    print_design(times)
    seed4 = [t.entry for t in design_table("full12", "lqr", SEED_REFS, DEFAULT_MODEL)]
    print_codec(seed4)
    print_controller()
    print_boot(seed4)
    print(f"  (gains bench: {time.perf_counter() - t0:.1f} s)")


if __name__ == "__main__":
    main()
