"""Start plant + firmware on free ports for a test, and read back what they logged."""
from __future__ import annotations

import itertools
import os
import random
from pathlib import Path

from gcs_tools import sitl
from tests.conftest import free_udp_port

# every test gets its own instance number, so the firmware's fixed local ports never clash
_instances = itertools.count(random.Random(os.getpid()).randrange(20, 120))


class Sitl:
    def __init__(self, tmp_path: Path, *, plant_args=(), firmware_args=(), speed="max", seed=1,
                 eeprom: Path | None = None):
        self.tmp = tmp_path
        self.instance = next(_instances) % 190
        self.sim_port, self.gcs_port, self.api_port = free_udp_port(), free_udp_port(), free_udp_port()
        self.truth_path = tmp_path / f"truth-{self.instance}.npz"
        self.plant_log = open(tmp_path / f"plant-{self.instance}.log", "w")
        fw_args = list(firmware_args)
        if eeprom is not None:
            fw_args += ["--eeprom", str(eeprom)]
        self.procs = sitl.start(self.instance, speed=speed, seed=seed,
                                plant_args=["--truth-log", str(self.truth_path), *plant_args],
                                firmware_args=fw_args, workdir=tmp_path, sim_port=self.sim_port,
                                gcs_port=self.gcs_port, api_port=self.api_port,
                                stdout=self.plant_log, stderr=self.plant_log)

    def stop(self):
        codes = self.procs.stop()
        self.plant_log.close()
        return codes

    def log_text(self) -> str:
        return (self.tmp / f"plant-{self.instance}.log").read_text()
