"""Start-up time of one vehicle: wall time from launching the pair to the firmware's first
lockstep tick and to "Ready for takeoff!", on an EEPROM image that already holds a gain table
(the boot that must not design anything, so not import scipy or python-control).

The pair is launched in one work directory first with ``--wipe`` (the firmware designs its
default table and stores it in the image: the design boot, shown for contrast), then again on
that image, three times (best and all shown). The first tick is seen from outside as the first
MAVLink packet the firmware sends on its GCS link (its services run inside the tick); "Ready"
as the firmware's own line, which it says once the estimator has settled (0.5 s of sim time,
at ``--speed max``). Both placements: the two processes on one CPU (``quadsitl sitl``'s
default, pinned as soon as they are started) and left to the OS.
"""
from __future__ import annotations

import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from quadsitl_common.px4_sitl import READY_TEXT  # noqa: E402
from gcs_tools import sitl  # noqa: E402
from tests.conftest import free_udp_port  # noqa: E402

GOAL_READY_S = 0.5
INSTANCE = 91
TIMEOUT_S = 60.0


class Launch:
    """One launch of the pair: the times (since Popen) of the first GCS packet and of "Ready"."""

    def __init__(self, workdir: str, firmware_args=(), pin: bool = True):
        self.gcs = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.gcs.bind(("127.0.0.1", 0))
        self.gcs.settimeout(0.05)
        self.first_tick_s: float | None = None
        self.ready_s: float | None = None
        self.log: list[str] = []
        self._ready = threading.Event()
        self.t0 = time.monotonic()
        self.procs = sitl.start(INSTANCE, speed="max", seed=1, firmware_args=list(firmware_args),
                                workdir=workdir, pin_cpu=0 if pin else None, sim_port=free_udp_port(),
                                gcs_port=self.gcs.getsockname()[1], api_port=free_udp_port(),
                                stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
        self._threads = [threading.Thread(target=self._read, args=(p.stdout,), daemon=True)
                         for p in (self.procs.plant, self.procs.firmware)]
        for t in self._threads:
            t.start()

    def _read(self, stream) -> None:
        for line in stream:
            self.log.append(line.rstrip())
            if READY_TEXT in line and self.ready_s is None:
                self.ready_s = time.monotonic() - self.t0
                self._ready.set()

    def wait(self) -> None:
        deadline = self.t0 + TIMEOUT_S
        while self.first_tick_s is None and time.monotonic() < deadline:
            try:
                self.gcs.recv(2048)
                self.first_tick_s = time.monotonic() - self.t0
            except socket.timeout:
                if self.procs.firmware.poll() is not None:
                    break
        while not self._ready.wait(0.05) and time.monotonic() < deadline:
            if self.procs.firmware.poll() is not None:
                break
        self.procs.stop()
        for t in self._threads:
            t.join(2.0)
        self.gcs.close()
        if self.first_tick_s is None or self.ready_s is None:
            tail = "\n    ".join(self.log[-15:])
            raise RuntimeError(f"vehicle not ready after {TIMEOUT_S:g} s; last lines:\n    {tail}")


def measure(pin: bool, runs: int = 3) -> tuple[Launch, list[Launch]]:
    """The design boot (--wipe) and `runs` boots on the image it stored."""
    with tempfile.TemporaryDirectory() as tmp:
        wiped = Launch(tmp, ["--wipe"], pin)
        wiped.wait()
        stored = []
        for _ in range(runs):
            stored.append(Launch(tmp, pin=pin))
            stored[-1].wait()
    return wiped, stored


def main() -> None:
    print("== start-up: launch -> first lockstep tick -> \"Ready\" (speed max) ==")
    for pin in (True, False):
        wiped, stored = measure(pin)
        ticks = [r.first_tick_s for r in stored]
        ready = [r.ready_s for r in stored]
        best = min(ready)
        print(f"  {'one CPU ' if pin else 'two CPUs'}, stored table: first tick {min(ticks):.2f} s, "
              f"Ready {best:.2f} s (best of {len(ready)}; all {', '.join(f'{t:.2f}' for t in ready)}); "
              f"goal Ready <= {GOAL_READY_S} s: {'met' if best <= GOAL_READY_S else 'NOT met'}")
        print(f"  {'one CPU ' if pin else 'two CPUs'}, wiped (designs the table): first tick "
              f"{wiped.first_tick_s:.2f} s, Ready {wiped.ready_s:.2f} s")


if __name__ == "__main__":
    main()
