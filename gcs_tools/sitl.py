"""The SITL launcher: plant + firmware processes for one or more vehicles, like PX4's
`make px4_sitl` / `sitl_multiple_run.sh`.

    quadsitl sitl                       # one vehicle, lockstep paced to wall clock
    quadsitl sitl --count 3 --speed max # three vehicles, instance i: every port + i, sysid i + 1

Vehicle i listens to its plant on UDP 4560+i and sends to 14550+i (GCS) and 14540+i (API)
from 18570+i and 14580+i. A vehicle is ready when its firmware says "Ready for takeoff!"
(its prearm checks pass, as PX4 prints). Both processes of a vehicle share one CPU by default:
in lockstep they alternate anyway, and waking a process on the other core costs more than
the work (measured 2-3x); the vehicles of a fleet are spread over the CPUs. In real time
(`--realtime`) the two run at once, so they are left to the OS.
"""
from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import threading
import time
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path

from quadsitl_common.controllers import controller_settings
from quadsitl_common.lifetime import PARENT_ENV
from quadsitl_common.px4_sitl import API_PORT, GCS_PORT, READY_TEXT, SIM_PORT
from quadsitl_common.sim_token import TOKEN_ENV, new_token


class SitlError(RuntimeError):
    """A vehicle did not start or did not become ready; the message says which and why."""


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
    sim_token: str = field(default="", repr=False)     # the pair's session token (docs/notes/sim_link_trust.md)

    def terminate(self) -> None:
        """SIGTERM both (firmware first: it flushes its EEPROM)."""
        for p in (self.firmware, self.plant):
            if p.poll() is None:
                p.send_signal(signal.SIGTERM)

    def reap(self, deadline: float) -> tuple[int | None, int | None]:
        """Wait for both until ``deadline`` (time.monotonic), then kill what is left."""
        codes = []
        for p in (self.firmware, self.plant):
            try:
                codes.append(p.wait(timeout=max(deadline - time.monotonic(), 0.0)))
            except subprocess.TimeoutExpired:
                p.kill()
                codes.append(p.wait())
        return codes[0], codes[1]

    def stop(self, timeout_s: float = 10.0) -> tuple[int | None, int | None]:
        """SIGTERM both, then kill what is left after ``timeout_s``."""
        self.terminate()
        return self.reap(time.monotonic() + timeout_s)


def start(instance: int = 0, *, speed: str = "max", seed: int = 0, plant_args=(), firmware_args=(),
          workdir: str | Path = ".", pin_cpu: int | None = 0, sim_port: int | None = None,
          gcs_port: int | None = None, api_port: int | None = None, firmware_first: bool = True,
          stdout=None, stderr=None, eeprom: str | Path | None = None,
          sim_token: str | None = None) -> SitlProcesses:
    """Start plant + firmware for one instance; ports default to PX4's plus the instance number.

    The two share a fresh random session token (or ``sim_token``) in their environment, never
    on the command line, so only this pair can take or reclaim the lockstep."""
    workdir = Path(workdir)
    workdir.mkdir(parents=True, exist_ok=True)
    sim = sim_port if sim_port is not None else SIM_PORT + instance
    # the children end with us, even if we are killed (quadsitl_common.lifetime)
    token = sim_token or new_token()
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", PYTHONUNBUFFERED="1",
               **{PARENT_ENV: str(os.getpid()), TOKEN_ENV: token})
    plant_cmd = [sys.executable, "-m", "sitl_plant", "--sim-port", str(sim), "--speed", speed,
                 "--seed", str(seed), *plant_args]
    fw_cmd = [sys.executable, "-m", "firmware_py", "--instance", str(instance), "--sim-port", str(sim),
              "--eeprom", str(eeprom or workdir / f"eeprom-{instance}.bin"), *firmware_args]
    if gcs_port is not None:
        fw_cmd += ["--gcs-port", str(gcs_port)]
    if api_port is not None:
        fw_cmd += ["--api-port", str(api_port)]
    if "--realtime" in fw_cmd:
        # in real time the two run at once, not in turns: sharing a CPU made the firmware's
        # tick starts late by the plant's work (p99 0.7-1.1 ms pinned, 0.27-0.44 ms not)
        pin_cpu = None
    if pin_cpu is not None and hasattr(os, "sched_setaffinity"):
        # each binds itself once the lockstep starts: their imports run on every CPU first
        plant_cmd += ["--cpu", str(pin_cpu)]
        fw_cmd += ["--cpu", str(pin_cpu)]
    plant = subprocess.Popen(plant_cmd, env=env, stdout=stdout, stderr=stderr, text=True)
    firmware = subprocess.Popen(fw_cmd, env=env, stdout=stdout, stderr=stderr, text=True)
    return SitlProcesses(plant, firmware, instance, token)


@dataclass
class FleetOptions:
    """What `quadsitl sitl` and `quadsitl fly` take; every vehicle of a fleet gets the same."""
    count: int = 1
    instance_base: int = 0
    speed: str = "1"                  # S x wall clock, or "max"
    realtime: bool = False            # plant --no-lockstep, firmware --realtime (speed 1)
    airframe: str = "savs"
    board: str = "pixhawk"
    controller: str | None = None     # a quadsitl_common.controllers name | None: what the EEPROM says
    seed: int = 0                     # vehicle i uses seed + i
    wind: str | None = None           # "N,E,D" m/s
    home: str | None = None           # "LAT,LON,ALT" (deg, deg, m AMSL): the plant's --home; None: its default
    workdir: Path = Path("sitl-run")  # EEPROM images and logs
    wipe: bool = False
    pin: bool = True
    params: list[str] = field(default_factory=list)        # NAME=VALUE at boot
    plant_args: list[str] = field(default_factory=list)
    firmware_args: list[str] = field(default_factory=list)
    sim_port_base: int | None = None
    gcs_port_base: int | None = None
    api_port_base: int | None = None
    truth_log: bool = False           # each plant writes truth-<i>.npz in the workdir


class _LogPump:
    """Copies a vehicle's process outputs (plant and firmware) into one log file as lines come,
    remembers the last lines, and spots the firmware's ready line."""

    def __init__(self, streams, path: Path, echo_prefix: str | None):
        self.ready = threading.Event()
        self.tail: deque[str] = deque(maxlen=20)
        self._file = open(path, "w", buffering=1)
        self._lock = threading.Lock()
        self._echo = echo_prefix
        self._threads = [threading.Thread(target=self._run, args=(s,), daemon=True) for s in streams]
        for t in self._threads:
            t.start()

    def _run(self, stream) -> None:
        for line in stream:
            with self._lock:
                if not self._file.closed:
                    self._file.write(line)
                self.tail.append(line.rstrip())
            if READY_TEXT in line:
                self.ready.set()
            if self._echo is not None:
                print(f"{self._echo}{line.rstrip()}", file=sys.stderr, flush=True)

    def join(self, timeout_s: float = 2.0) -> None:
        for t in self._threads:
            t.join(timeout_s)
        with self._lock:
            self._file.close()


@dataclass
class SitlVehicle:
    instance: int
    sysid: int
    sim_port: int
    gcs_port: int
    api_port: int
    eeprom: Path
    log: Path
    truth: Path | None
    procs: SitlProcesses | None = None
    pump: _LogPump | None = None

    @property
    def gcs_master(self) -> str:
        """How a GCS connects (where this vehicle sends), in pymavlink/MAVProxy form."""
        return f"udpin:127.0.0.1:{self.gcs_port}"

    def failure(self) -> str | None:
        """Why this vehicle is not running (a process ended), or None."""
        for name, p in (("plant", self.procs.plant), ("firmware", self.procs.firmware)):
            code = p.poll()
            if code is not None:
                tail = "\n    ".join(self.pump.tail) if self.pump else ""
                return f"vehicle {self.instance}: {name} exited with code {code}; last log lines:\n    {tail}"
        return None


class Fleet:
    """N vehicles started together, stopped together (also on Ctrl-C and at exit)."""

    def __init__(self, options: FleetOptions, *, echo: bool = False):
        self.o = options
        self.echo = echo
        self.vehicles: list[SitlVehicle] = []
        for k in range(options.count):
            i = options.instance_base + k
            base = lambda b, default: (b if b is not None else default) + k   # noqa: E731
            self.vehicles.append(SitlVehicle(
                instance=i, sysid=i + 1,
                sim_port=base(options.sim_port_base, SIM_PORT + options.instance_base),
                gcs_port=base(options.gcs_port_base, GCS_PORT + options.instance_base),
                api_port=base(options.api_port_base, API_PORT + options.instance_base),
                eeprom=Path(options.workdir) / f"eeprom-{options.board}-{i}.bin",
                log=Path(options.workdir) / f"vehicle-{i}.log",
                truth=Path(options.workdir) / f"truth-{i}.npz" if options.truth_log else None))

    def _args(self, v: SitlVehicle) -> tuple[list[str], list[str], str]:
        o = self.o
        plant = ["--airframe", o.airframe, "--instance", str(v.instance)]
        fw = ["--board", o.board]
        speed = o.speed
        if o.realtime:
            plant.append("--no-lockstep")
            fw.append("--realtime")
            speed = "1"
        if o.wind:
            plant += ["--wind", o.wind]
        if o.home:                      # before --plant-arg, so an explicit --plant-arg --home=... still wins
            plant.append("--home=" + o.home)
        if v.truth is not None:
            plant += ["--truth-log", str(v.truth)]
        if o.wipe:
            fw.append("--wipe")
        # the controller's settings first, so an explicit --param (say CTRL_DOB_W) still wins
        params = controller_settings(o.controller) if o.controller is not None else []
        params += list(o.params)
        for p in params:
            fw += ["--param", p]
        return plant + list(o.plant_args), fw + list(o.firmware_args), speed

    def start(self) -> "Fleet":
        Path(self.o.workdir).mkdir(parents=True, exist_ok=True)
        try:
            for v in self.vehicles:
                plant_args, fw_args, speed = self._args(v)
                v.procs = start(v.instance, speed=speed, seed=self.o.seed + v.instance - self.o.instance_base,
                                plant_args=plant_args, firmware_args=fw_args, workdir=self.o.workdir,
                                pin_cpu=self._cpu(v) if self.o.pin else None, sim_port=v.sim_port, gcs_port=v.gcs_port,
                                api_port=v.api_port, eeprom=v.eeprom, stdout=subprocess.PIPE,
                                stderr=subprocess.STDOUT)
                v.pump = _LogPump((v.procs.plant.stdout, v.procs.firmware.stdout), v.log,
                                  f"[{v.instance}] " if self.echo else None)
        except BaseException:
            self.stop()
            raise
        return self

    def _cpu(self, v: SitlVehicle) -> int:
        """A vehicle's two processes share one CPU (they alternate); vehicles spread over the CPUs."""
        cpus = sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else [0]
        return cpus[(v.instance - self.o.instance_base) % len(cpus)]

    def wait_ready(self, timeout_s: float = 120.0, stop: threading.Event | None = None) -> None:
        """Until every vehicle's firmware says it is ready to arm; SitlError naming the first that
        is not. KeyboardInterrupt when ``stop`` is set meanwhile (Ctrl-C reaches the children too)."""
        deadline = time.monotonic() + timeout_s
        for v in self.vehicles:
            while not v.pump.ready.is_set():
                if stop is not None and stop.is_set():
                    raise KeyboardInterrupt
                why = v.failure()
                if why:
                    raise SitlError(why)
                if time.monotonic() > deadline:
                    tail = "\n    ".join(v.pump.tail)
                    raise SitlError(f"vehicle {v.instance} not ready after {timeout_s:g} s; last log lines:\n    {tail}")
                v.pump.ready.wait(0.1)

    def failure(self) -> str | None:
        return next((why for v in self.vehicles if v.procs and (why := v.failure())), None)

    def stop(self, timeout_s: float = 10.0) -> None:
        """Every vehicle told at once, then one deadline for all: a fleet stops in about the
        time of its slowest vehicle, not the sum of them."""
        running = [v.procs for v in self.vehicles if v.procs is not None]
        for procs in running:
            procs.terminate()
        deadline = time.monotonic() + timeout_s
        for procs in running:
            procs.reap(deadline)
        for v in self.vehicles:
            if v.pump is not None:
                v.pump.join()

    def __enter__(self):
        return self.start()

    def __exit__(self, *exc):
        self.stop()

    def table(self) -> str:
        rows = [f"{'inst':>4} {'sysid':>5}  {'GCS (QGC, MAVProxy)':<26} {'API (MAVSDK)':<24} {'sim':>5}  log"]
        for v in self.vehicles:
            rows.append(f"{v.instance:>4} {v.sysid:>5}  {v.gcs_master:<26} {'udpin://0.0.0.0:' + str(v.api_port):<24} "
                        f"{v.sim_port:>5}  {v.log}")
        return "\n".join(rows)
