"""``quadsitl-sitl``: start a plant and a firmware for one vehicle instance, like PX4's `make px4_sitl`.

    quadsitl-sitl --instance 0 --speed 1            # then connect QGC (14550) or MAVSDK (14540)

Both processes share one CPU by default: in lockstep they alternate anyway, and
waking a process on the other core costs more than the work (measured 2-3x).
"""
from __future__ import annotations

import argparse
import os
import signal
import socket
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

SIM_PORT, GCS_PORT, API_PORT = 4560, 14550, 14540


def free_udp_port() -> int:
    """A UDP port on loopback that is free right now."""
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


@dataclass
class SitlProcesses:
    plant: subprocess.Popen
    firmware: subprocess.Popen
    instance: int

    def stop(self, timeout_s: float = 10.0) -> tuple[int | None, int | None]:
        for p in (self.firmware, self.plant):
            if p.poll() is None:
                p.send_signal(signal.SIGTERM)
        codes = []
        for p in (self.firmware, self.plant):
            try:
                codes.append(p.wait(timeout=timeout_s))
            except subprocess.TimeoutExpired:
                p.kill()
                codes.append(p.wait())
        return codes[0], codes[1]


def start(instance: int = 0, *, speed: str = "max", seed: int = 0, plant_args=(), firmware_args=(),
          workdir: str | Path = ".", pin_cpu: int | None = 0, sim_port: int | None = None,
          gcs_port: int | None = None, api_port: int | None = None, firmware_first: bool = True,
          stdout=None, stderr=None) -> SitlProcesses:
    """Start plant + firmware; ports default to PX4's plus the instance number."""
    workdir = Path(workdir)
    workdir.mkdir(parents=True, exist_ok=True)
    sim = sim_port if sim_port is not None else SIM_PORT + instance
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", PYTHONUNBUFFERED="1")
    plant_cmd = [sys.executable, "-m", "sitl_plant", "--sim-port", str(sim), "--speed", speed,
                 "--seed", str(seed), *plant_args]
    fw_cmd = [sys.executable, "-m", "firmware_py", "--instance", str(instance), "--sim-port", str(sim),
              "--eeprom", str(workdir / f"eeprom-{instance}.bin"), *firmware_args]
    if gcs_port is not None:
        fw_cmd += ["--gcs-port", str(gcs_port)]
    if api_port is not None:
        fw_cmd += ["--api-port", str(api_port)]
    plant = subprocess.Popen(plant_cmd, env=env, stdout=stdout, stderr=stderr, text=True)
    firmware = subprocess.Popen(fw_cmd, env=env, stdout=stdout, stderr=stderr, text=True)
    if pin_cpu is not None and hasattr(os, "sched_setaffinity"):
        for p in (plant, firmware):
            try:
                os.sched_setaffinity(p.pid, {pin_cpu})
            except OSError:
                pass
    return SitlProcesses(plant, firmware, instance)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="quadsitl-sitl", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--instance", type=int, default=0)
    ap.add_argument("--speed", default="1", help="S x wall clock or 'max' (default 1: real time for a GCS)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--workdir", default="sitl-run", help="EEPROM files and logs go here")
    ap.add_argument("--no-pin", action="store_true", help="let the OS place the two processes")
    ap.add_argument("--plant-arg", action="append", default=[], help="extra plant option (repeatable)")
    ap.add_argument("--firmware-arg", action="append", default=[], help="extra firmware option (repeatable)")
    args = ap.parse_args(argv)
    procs = start(args.instance, speed=args.speed, seed=args.seed, plant_args=args.plant_arg,
                  firmware_args=args.firmware_arg, workdir=args.workdir,
                  pin_cpu=None if args.no_pin else 0)
    print(f"quadsitl-sitl: instance {args.instance}: GCS udp {GCS_PORT + args.instance}, "
          f"API udp {API_PORT + args.instance}, sim udp {SIM_PORT + args.instance}; Ctrl-C stops")
    try:
        while procs.plant.poll() is None and procs.firmware.poll() is None:
            time.sleep(0.2)
    except KeyboardInterrupt:
        pass
    procs.stop()
    return 0


if __name__ == "__main__":
    sys.exit(main())
