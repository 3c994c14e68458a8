"""Start plant + firmware on free ports for a test, and read back what they logged."""
from __future__ import annotations

import itertools
import os
import random
from pathlib import Path

from gcs_tools import sitl
from tests.conftest import free_udp_port

# every test gets its own instance number, so the firmware's fixed local ports (18570 + i,
# 14580 + i) never clash: one block of instances per pytest-xdist worker, and a start that
# differs per process so two test runs side by side rarely meet
_BLOCK = 45
_counter = itertools.count(random.Random(os.getpid()).randrange(_BLOCK))


def worker_index() -> int:
    """This pytest-xdist worker's number (gw0 -> 0); 0 without xdist."""
    w = os.environ.get("PYTEST_XDIST_WORKER", "")
    return int(w[2:]) if w.startswith("gw") and w[2:].isdigit() else 0


def next_instance(n: int = 1) -> int:
    """The first of n consecutive instance numbers for this test (10..189: 190+ are fixed ones)."""
    base = 10 + _BLOCK * (worker_index() % 4)
    while True:
        k = next(_counter) % _BLOCK
        if k + n <= _BLOCK:
            for _ in range(n - 1):
                next(_counter)
            return base + k


def pin_cpu() -> int:
    """The CPU this worker's vehicles share (worker k on CPU k): workers do not crowd one CPU."""
    cpus = sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else [0]
    return cpus[worker_index() % len(cpus)]


class Sitl:
    def __init__(self, tmp_path: Path, *, plant_args=(), firmware_args=(), speed="max", seed=1,
                 eeprom: Path | None = None):
        self.tmp = tmp_path
        self.instance = next_instance()
        self.sim_port, self.gcs_port, self.api_port = free_udp_port(), free_udp_port(), free_udp_port()
        self.truth_path = tmp_path / f"truth-{self.instance}.npz"
        self.plant_log = open(tmp_path / f"plant-{self.instance}.log", "w")
        fw_args = list(firmware_args)
        if eeprom is not None:
            fw_args += ["--eeprom", str(eeprom)]
        self.procs = sitl.start(self.instance, speed=speed, seed=seed,
                                plant_args=["--truth-log", str(self.truth_path), *plant_args],
                                firmware_args=fw_args, workdir=tmp_path, sim_port=self.sim_port,
                                gcs_port=self.gcs_port, api_port=self.api_port, pin_cpu=pin_cpu(),
                                stdout=self.plant_log, stderr=self.plant_log)

    def stop(self):
        codes = self.procs.stop()
        self.plant_log.close()
        return codes

    def log_text(self) -> str:
        return (self.tmp / f"plant-{self.instance}.log").read_text()


class _Thread:
    """The part of subprocess.Popen the tests use, for a vehicle running in a thread."""

    def __init__(self, thread, result: dict):
        self.thread, self.result = thread, result

    def wait(self, timeout=None):
        self.thread.join(timeout)
        if self.thread.is_alive():
            import subprocess
            raise subprocess.TimeoutExpired("in-process vehicle", timeout)
        return self.poll()

    def poll(self):
        if self.thread.is_alive():
            return None
        return 1 if self.result.get("error") else 0

    @property
    def returncode(self):
        return self.poll()


class _InProcessProcs:
    def __init__(self, plant: _Thread):
        self.plant = self.firmware = plant


class InProcessSitl:
    """Sitl's interface with the vehicle in a thread of the test process (gcs_tools/inprocess.py):
    the firmware-only e2e tests fly the same code without two processes and their start-up.
    The GCS links are real UDP on the same kind of ports, so ground-station tests work as they are."""

    def __init__(self, tmp_path: Path, *, plant_args=(), firmware_args=(), speed="max", seed=1,
                 eeprom: Path | None = None):
        import threading
        from gcs_tools.inprocess import InProcessVehicle
        self.tmp = tmp_path
        self.instance = next_instance()
        self.sim_port, self.gcs_port, self.api_port = None, free_udp_port(), free_udp_port()
        self.truth_path = tmp_path / f"truth-{self.instance}.npz"
        self._log = open(tmp_path / f"plant-{self.instance}.log", "w")
        # as sitl.start: the default image first, so an --eeprom in firmware_args wins
        fw_args = ["--eeprom", str(tmp_path / f"eeprom-{self.instance}.bin"), *firmware_args]
        if eeprom is not None:
            fw_args += ["--eeprom", str(eeprom)]
        self.vehicle = InProcessVehicle(plant_args=["--truth-log", str(self.truth_path), *plant_args],
                                        firmware_args=fw_args, seed=seed, instance=self.instance,
                                        gcs_port=self.gcs_port, api_port=self.api_port, record=False,
                                        log=self._log)
        self._result: dict = {}
        pace = None if speed == "max" else float(speed)
        thread = threading.Thread(target=self._run, args=(pace,), daemon=True,
                                  name=f"vehicle-{self.instance}")
        self.procs = _InProcessProcs(_Thread(thread, self._result))
        thread.start()

    def _run(self, pace):
        try:
            self.vehicle.run(speed=pace)
        except Exception as exc:               # noqa: BLE001 - reported as the "process" failing
            self._result["error"] = exc
            print(f"in-process vehicle failed: {exc!r}", file=self._log, flush=True)
        finally:
            self.vehicle.finish_plant()

    def stop(self):
        self.vehicle.stop()
        self.procs.plant.thread.join(30)
        self.vehicle.close()
        self._log.close()
        if "error" in self._result:
            raise self._result["error"]
        return 0, 0

    def log_text(self) -> str:
        return (self.tmp / f"plant-{self.instance}.log").read_text()
