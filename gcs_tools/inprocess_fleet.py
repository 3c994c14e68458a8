"""`quadsitl fly --in-process`: the launcher's fleet, each vehicle an in-process runner thread.

Same options, same argument lists (Fleet._args) and same ports for the GCS links as the UDP
processes, so the Pilot, the recorder and any client attach unchanged; only the sim link is
in memory and no process is started.
"""
from __future__ import annotations

import threading
import time
import traceback

from .inprocess import InProcessError, InProcessVehicle
from .sitl import Fleet, SitlError


class InProcessFleet(Fleet):
    def start(self) -> "InProcessFleet":
        from pathlib import Path
        Path(self.o.workdir).mkdir(parents=True, exist_ok=True)
        self._runs: list[tuple] = []
        try:
            for v in self.vehicles:
                plant_args, fw_args, speed = self._args(v)
                log = open(v.log, "w")
                try:
                    vehicle = InProcessVehicle(
                        plant_args=plant_args, firmware_args=[*fw_args, "--eeprom", str(v.eeprom)],
                        seed=self.o.seed + v.instance - self.o.instance_base, instance=v.instance,
                        gcs_port=v.gcs_port, api_port=v.api_port, record=False, log=log)
                except (InProcessError, OSError) as exc:
                    log.close()
                    raise SitlError(f"vehicle {v.instance}: {exc}") from None
                run = {"vehicle": vehicle, "log": log, "error": None, "done": False}
                thread = threading.Thread(target=self._run, args=(run, None if speed == "max" else float(speed)),
                                          name=f"vehicle-{v.instance}", daemon=True)
                run["thread"] = thread
                self._runs.append(run)
                thread.start()
        except BaseException:
            self.stop()
            raise
        return self

    @staticmethod
    def _run(run: dict, speed: float | None) -> None:
        try:
            run["vehicle"].run(speed=speed)
        except Exception:                   # reported by failure(), like a process that died
            run["error"] = traceback.format_exc(limit=3)
        finally:
            run["done"] = True

    def wait_ready(self, timeout_s: float = 120.0, stop: threading.Event | None = None) -> None:
        deadline = time.monotonic() + timeout_s
        for v, run in zip(self.vehicles, self._runs):
            while not run["vehicle"].ready.is_set():
                if stop is not None and stop.is_set():
                    raise KeyboardInterrupt
                why = self.failure()
                if why:
                    raise SitlError(why)
                if time.monotonic() > deadline:
                    raise SitlError(f"vehicle {v.instance} not ready after {timeout_s:g} s (see {v.log})")
                run["vehicle"].ready.wait(0.1)

    def failure(self) -> str | None:
        for v, run in zip(self.vehicles, getattr(self, "_runs", [])):
            if run["error"]:
                return f"vehicle {v.instance}: the in-process run failed:\n{run['error']}"
            if run["done"] and not run["vehicle"].stop_requested:
                return f"vehicle {v.instance}: the in-process run ended at t={run['vehicle'].time_s:.1f} s"
        return None

    def stop(self) -> None:
        for run in getattr(self, "_runs", []):
            run["vehicle"].stop()
        for run in getattr(self, "_runs", []):
            run["thread"].join(timeout=10)
            if not run.get("closed"):
                run["closed"] = True
                run["vehicle"].close()
                run["log"].close()
