"""Floods and fuzz on a hovering vehicle's GCS link at --speed 1 (real processes): the full-size
versions of tests/e2e/test_gcs_flood.py. Targets (issue 12): sim pace within 5 % of wall time,
HEARTBEAT 1 Hz +-10 %, hover within 10 cm, under 20,000 fan-out requests a second for 30 s; no
crash and the hover held under 1e5 fuzzed datagrams. Prints the replies the vehicle sent back
(amplification) and the firmware's count of what its input budget dropped.
"""
from __future__ import annotations

import os
import re
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from tests.e2e.test_gcs_flood import fanout_datagrams, fuzz_datagrams, run_flood  # noqa: E402

FLOOD_HZ, FLOOD_S = 20_000, 30.0
FUZZ_N, FUZZ_HZ = 100_000, 2_500     # ~6 a tick: nearly all within the input budget, so all are parsed


def line(name: str, r) -> None:
    last = re.findall(r"firmware_py: stopped .* bad input: (\{.*\}|none)", r.log)
    ok = abs(r.pace - 1) <= 0.05 and abs(r.heartbeat_hz - 1) <= 0.10 and r.hover_error_m < 0.10
    print(f"  {name}: {r.sent} datagrams in {r.wall_s:.1f} s ({r.sent / r.wall_s:.0f}/s), "
          f"{r.replies} replies ({100 * r.replies / max(r.sent, 1):.1f} %)")
    print(f"    sim pace {r.pace:.3f} x wall, HEARTBEAT {r.heartbeat_hz:.2f} Hz (max gap "
          f"{r.max_heartbeat_gap_s:.2f} s), hover error {r.hover_error_m * 100:.1f} cm "
          f"-> {'within' if ok else 'OUTSIDE'} the targets")
    print(f"    firmware's last words: bad input {last[-1] if last else '?'}")
    print(f"    (machine load average {os.getloadavg()[0]:.1f}: the pace needs a free core for plant + firmware)")
    if "Traceback" in r.log:
        print("    a Traceback in the log!")


def main() -> None:
    print("== GCS floods at --speed 1, a hovering vehicle (real processes) ==")
    with tempfile.TemporaryDirectory() as tmp:
        line(f"fan-out flood {FLOOD_HZ}/s x {FLOOD_S:.0f} s", run_flood(Path(tmp), fanout_datagrams,
                                                                      rate_hz=FLOOD_HZ, duration_s=FLOOD_S))
    with tempfile.TemporaryDirectory() as tmp:
        data = fuzz_datagrams(FUZZ_N)
        line(f"fuzz of {FUZZ_N} datagrams", run_flood(Path(tmp), lambda sysid: data,
                                                       rate_hz=FUZZ_HZ, duration_s=FUZZ_N / FUZZ_HZ))


if __name__ == "__main__":
    main()
