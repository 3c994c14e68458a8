"""Fly one controller over one scenario and record its tlog; many of them on N parallel slots.

A flight is one vehicle of the launcher (gcs_tools.sitl: plant + firmware processes, pinned to
the slot's CPU) or of the in-process fleet (gcs_tools.inprocess_fleet), started with the
scenario's command script and plant options and the controller's parameters. The ground side
is the same either way: a GCS link on free UDP ports, a Recorder asking for truth, references
and motor outputs at 50 Hz, and a watcher that ends the flight at the end of the trajectory
(vehicle time) or on a crash, a refusal, a lost link or a dead process.

Same seed, same table: the flight is lockstep on sim time and scripted by vehicle time; what the
GCS asks for arrives at a wall-clock-dependent tick, but before the trajectory starts, and each
stream samples at multiples of its interval of the firmware clock, so the window the metrics use
is the same bytes every run. A flight checks the first (streams set before T0) and the table
the second (no 50 Hz sample missing in the window: the firmware's frames carry no sequence
number to count losses by), failing the flight rather than give a table that is not the run's.
"""
from __future__ import annotations

import math
import socket
import threading
import time
from dataclasses import dataclass
from pathlib import Path

from quadsitl_common.controllers import controller_settings

from ..flight_run import CRASH_TILT_DEG, close_flight, open_fleet
from ..link import Link, LinkError, M
from ..sitl import Fleet, FleetOptions, SitlError, free_udp_port
from .scenario import Scenario

STREAMS_BEFORE_T0_S = 0.5       # the 50 Hz streams must be set this long before the trajectory
END_MARGIN_S = 0.2              # fly this long past the end so the last samples are in the log
SILENCE_S = 10.0                # wall seconds without a message: the vehicle is gone
RCVBUF_BYTES = 8 << 20          # the GCS socket's buffer: a busy reader must not drop frames
REFUSALS = ("denied", "failed", "refused", "rejected", "temporarily")


@dataclass(frozen=True)
class FlightSpec:
    controller: str
    scenario: Scenario
    out_dir: Path
    seed: int | None = None             # None: the scenario's
    airframe: str = "savs"
    board: str = "pixhawk"
    speed: str = "max"
    in_process: bool = False
    ready_timeout_s: float = 120.0

    @property
    def label(self) -> str:
        return f"{self.controller} on {self.scenario.name}"

    @property
    def tlog(self) -> Path:
        return self.out_dir / f"{self.scenario.name}-{self.controller}.tlog"


@dataclass
class FlightOutcome:
    spec: FlightSpec
    tlog: Path | None
    error: str | None = None
    wall_s: float = math.nan


class FlightFailed(Exception):
    """The flight did not reach the end of its trajectory; the message is why."""


class _SlotFleet(Fleet):
    """The launcher's fleet with its vehicle on the slot's CPU (a one-vehicle fleet puts
    every vehicle on the first CPU)."""
    cpu = 0

    def _cpu(self, v):
        return self.cpu


def _cpus() -> list[int]:
    import os
    return sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else [0]


def fleet_options(spec: FlightSpec, workdir: Path, instance: int = 0) -> FleetOptions:
    sc = spec.scenario
    seed = sc.seed if spec.seed is None else spec.seed
    return FleetOptions(count=1, instance_base=instance, speed=spec.speed, airframe=spec.airframe, board=spec.board, seed=seed,
                        workdir=workdir, wipe=sc.kind != "mission", pin=not spec.in_process,
                        params=controller_settings(spec.controller), plant_args=sc.plant_args(),
                        firmware_args=[f"--commands={sc.commands()}"], sim_port_base=free_udp_port(),
                        gcs_port_base=free_udp_port(), api_port_base=free_udp_port())


def store_mission(spec: FlightSpec, eeprom: Path) -> None:
    """A mission scenario's mission in a wiped EEPROM image before boot, as campaign/flight.py does."""
    from firmware_py import __main__ as firmware_cli
    from firmware_py.firmware import preload_mission

    from ..inprocess import as_mission_item
    mission = spec.scenario.mission()
    args = firmware_cli.build_parser().parse_args(["--board", spec.board, "--eeprom", str(eeprom), "--wipe"])
    preload_mission(firmware_cli.options_from_args(args), [as_mission_item(m) for m in mission.items],
                    lambda text: None)


def fly(spec: FlightSpec, cpu: int = 0, instance: int = 0, *, echo: bool = False) -> FlightOutcome:
    """Fly ``spec`` to the end of its trajectory as vehicle ``instance`` (the firmware's own UDP
    ports are 18570 + i and 14580 + i: parallel flights need their own); never raises for a
    flight that goes wrong."""
    wall0 = time.monotonic()
    workdir = spec.out_dir / "work" / f"{spec.scenario.name}-{spec.controller}"
    workdir.mkdir(parents=True, exist_ok=True)
    spec.out_dir.mkdir(parents=True, exist_ok=True)
    opts = fleet_options(spec, workdir, instance)
    fleet = open_fleet(opts, in_process=spec.in_process, echo=echo, fleet_class=_SlotFleet)
    if not spec.in_process:
        fleet.cpu = cpu
    out = FlightOutcome(spec, None)
    link = rec = None
    try:
        if spec.scenario.kind == "mission":
            store_mission(spec, fleet.vehicles[0].eeprom)
        fleet.start()
        fleet.wait_ready(spec.ready_timeout_s)
        v = fleet.vehicles[0]
        link = Link.open(v.gcs_master, target_system=v.sysid, timeout_s=10.0)
        grow_buffer(link)
        link.wait_heartbeat()
        from ..record import Recorder
        rec = Recorder(link, spec.tlog, overwrite=True).start(truth=True)
        watch(link, spec.scenario, fleet)
        out.tlog = spec.tlog
    except (FlightFailed, LinkError, SitlError, OSError, ValueError) as exc:
        out.error = _one_line(exc)
        out.tlog = spec.tlog if spec.tlog.exists() else None
    finally:
        close_flight(rec, link, fleet)
    out.wall_s = time.monotonic() - wall0
    return out


def _one_line(exc: BaseException) -> str:
    """The first line of a reason and, for a process that died, its last log line."""
    lines = [ln.strip() for ln in str(exc).splitlines() if ln.strip()]
    if not lines:
        return type(exc).__name__
    return lines[0] if len(lines) == 1 else f"{lines[0].rstrip(':')}: {lines[-1]}"


def grow_buffer(link: Link) -> None:
    sock = getattr(link.conn, "port", None)
    if isinstance(sock, socket.socket):
        for opt in (getattr(socket, "SO_RCVBUFFORCE", None), socket.SO_RCVBUF):
            if opt is None:
                continue
            try:
                sock.setsockopt(socket.SOL_SOCKET, opt, RCVBUF_BYTES)
                return
            except OSError:
                continue


def watch(link: Link, sc: Scenario, fleet: Fleet) -> None:
    """Read the link until vehicle time passes the trajectory's end; FlightFailed on what ends it early."""
    t_s, armed, set_at = 0.0, False, None
    last_wall = time.monotonic()
    if link.last.get("ATTITUDE") is not None:
        t_s = link.last["ATTITUDE"].time_boot_ms / 1000.0
    set_at = t_s                                   # the Recorder's stream requests were acknowledged by now
    if set_at > sc.t0_s - STREAMS_BEFORE_T0_S:
        raise FlightFailed(f"the 50 Hz telemetry was set at t={set_at:.2f} s, after the trajectory start "
                           f"(T0 = {sc.t0_s:g} s): use a slower --speed")
    while t_s < sc.end_s + END_MARGIN_S:
        msg = link.recv(None, timeout_s=1.0)
        if msg is None:
            why = fleet.failure()
            if why:
                raise FlightFailed(why)
            if time.monotonic() - last_wall > SILENCE_S:
                raise FlightFailed(f"the vehicle went silent at t={t_s:.1f} s")
            continue
        last_wall = time.monotonic()
        kind = msg.get_type()
        boot_ms = getattr(msg, "time_boot_ms", None)
        if boot_ms is not None:
            t_s = max(t_s, boot_ms / 1000.0)
        if kind == "HEARTBEAT" and msg.get_srcSystem() == link.target_system:
            now = bool(msg.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED)
            if armed and not now:
                raise FlightFailed(f"the vehicle disarmed at t={t_s:.1f} s")
            armed = now
        elif kind == "STATUSTEXT":
            text = link.last_text or msg.text
            low = text.lower()
            if low.startswith("scheduled") and any(w in low for w in REFUSALS):
                raise FlightFailed(f"the vehicle refused at t={t_s:.1f} s: {text}")
            if low.startswith("failsafe"):
                raise FlightFailed(f"failsafe at t={t_s:.1f} s: {text}")
        elif kind == "HIL_STATE_QUATERNION":
            w, x, y, z = msg.attitude_quaternion
            tilt = math.degrees(math.acos(max(-1.0, min(1.0, 1.0 - 2.0 * (x * x + y * y)))))
            if armed and tilt > CRASH_TILT_DEG:
                raise FlightFailed(f"crash: tilt {tilt:.0f} deg at t={t_s:.1f} s (truth)")
    if not armed:
        raise FlightFailed(f"the vehicle was not armed at the end of the trajectory (t={t_s:.1f} s)")


def fly_all(specs: list[FlightSpec], jobs: int = 1, *, instance: int = 0, progress=None,
            echo: bool = False) -> list[FlightOutcome]:
    """Fly every spec, ``jobs`` at a time (slot j on CPU j of this process's CPUs, as vehicle
    ``instance + j``); outcomes in the
    order of ``specs``. ``progress(k, n, spec, outcome)`` is called before (outcome None) and after each."""
    n = len(specs)
    outcomes: list[FlightOutcome | None] = [None] * n
    cpus = _cpus()
    jobs = max(1, min(jobs, n)) if n else 1
    lock = threading.Lock()
    queue = list(enumerate(specs))

    def slot(j: int) -> None:
        while True:
            with lock:
                if not queue:
                    return
                k, spec = queue.pop(0)
                if progress:
                    progress(k, n, spec, None)
            o = fly(spec, cpus[j % len(cpus)], instance + j, echo=echo)
            with lock:
                outcomes[k] = o
                if progress:
                    progress(k, n, spec, o)

    if jobs == 1 or specs[0].in_process:
        slot(0)          # in process the flights share this interpreter: one at a time
    else:
        threads = [threading.Thread(target=slot, args=(j,), daemon=True) for j in range(jobs)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
    return [o for o in outcomes if o is not None]
