"""The in-process runner: one vehicle's plant and firmware in this Python process.

The same firmware (firmware_py.firmware.Firmware: boot, task table, estimator, controller,
commander, GCS services) and the same plant (sitl_plant.__main__.build_plant) as the UDP
processes, built from the same command-line options, joined by an in-memory sim link that
carries the very datagrams the UDP lockstep would (hal/inprocess.py). So a run here equals
the UDP lockstep run of the same seed bit for bit, without two processes waking each other.
The firmware's UDP GCS links stay open unless ``gcs_links=False``: MAVSDK, MAVProxy or
pymavlink attach as they would to ``quadsitl sitl``.

    from gcs_tools.inprocess import simulate
    log = simulate(duration_s=20, commands="2:arm;3:takeoff 2", seed=1)   # RotorPy-style
    log["d_m"], log["time_s"]                                           # truth-log columns
"""
from __future__ import annotations

import sys
import tempfile
import threading
import time
from pathlib import Path

from firmware_py import __main__ as firmware_cli
from firmware_py.firmware import BootError, Firmware, preload_mission
from firmware_py.hal.inprocess import InProcessSimLink
from firmware_py.storage.mission_store import MissionItem, MissionStoreError
from quadsitl_common.px4_sitl import API_PORT, GCS_PORT, READY_TEXT
from sitl_plant import __main__ as plant_cli
from sitl_plant import truth_log
from sitl_plant.sim_protocol import SimProtocol

_ADDR = ("in-process", 0)


class InProcessError(RuntimeError):
    """The vehicle could not be built (bad plant or firmware option); the message says why."""


class MemoryTruthLog:
    """The plant's truth log kept in memory: {column: numpy array} at the end, as truth_log.load."""

    def __init__(self):
        self.rows: list[list[float]] = []

    def write(self, tr) -> None:
        self.rows.append(truth_log.row(tr))

    def columns(self) -> dict:
        import numpy as np
        data = np.array(self.rows, dtype=float).reshape(-1, len(truth_log.COLUMNS))
        return {c: data[:, i] for i, c in enumerate(truth_log.COLUMNS)}


class InProcessVehicle:
    """Plant + firmware of one instance, stepped by the caller or by ``run``.

    ``plant_args`` and ``firmware_args`` are the options of ``python -m sitl_plant`` and
    ``python -m firmware_py`` (the launcher's lists work as they are; port options are
    ignored for the sim link, which is in memory). ``make_links(sysid)`` replaces the GCS links
    (e.g. a recorder of what the vehicle sends).
    """

    def __init__(self, *, plant_args=(), firmware_args=(), seed: int = 0, instance: int = 0,
                 workdir: str | Path | None = None, gcs_links: bool = True, gcs_port: int | None = None,
                 api_port: int | None = None, record: bool = True, mission=None, log=sys.stderr,
                 make_links=None):
        self.log = log
        pargs = plant_cli.build_parser().parse_args(["--seed", str(seed), "--instance", str(instance),
                                                     *plant_args])
        af, problem = plant_cli.load_airframe(pargs)
        if problem:
            raise InProcessError(f"plant: {problem}")
        self.plant = plant_cli.build_plant(pargs, af)
        self.memory_log = MemoryTruthLog() if record else None
        self._file_log = truth_log.TruthLog(pargs.truth_log) if pargs.truth_log else None
        self.protocol = SimProtocol(self.plant, system_id=1 + instance, duration_s=pargs.duration,
                                    truth_log=self._tee(), log=log)
        self._tmp = None
        if workdir is None and not any(a == "--eeprom" or a.startswith("--eeprom=") for a in firmware_args):
            self._tmp = tempfile.TemporaryDirectory(prefix="quadsitl-inprocess-")
            workdir = self._tmp.name
        eeprom = [] if workdir is None else ["--eeprom", str(Path(workdir) / f"eeprom-{instance}.bin")]
        fargs = firmware_cli.build_parser().parse_args(["--instance", str(instance), *eeprom, *firmware_args])
        gcs = fargs.gcs_port if gcs_port is None and fargs.gcs_port is not None else gcs_port
        api = fargs.api_port if api_port is None and fargs.api_port is not None else api_port
        gcs = GCS_PORT + instance if gcs is None else gcs
        api = API_PORT + instance if api is None else api
        self.gcs_port, self.api_port = gcs, api
        self.ready = threading.Event()
        self.link: InProcessSimLink | None = None

        def make_sim(loop_hz, sysid):
            self.link = InProcessSimLink(system_id=sysid)
            return self.link

        def say(text: str) -> None:
            print(f"firmware_py: {text}", file=log, flush=True)

        def fw_log(text: str) -> None:
            if READY_TEXT in text:
                self.ready.set()
            print(text, file=log, flush=True)

        opts = firmware_cli.options_from_args(fargs)
        if mission is not None:             # stored before boot, as a ground station would have
            try:
                preload_mission(opts, [as_mission_item(m) for m in mission], say)
            except (MissionStoreError, ValueError, OSError) as exc:     # it names the sizes
                raise InProcessError(f"mission not stored: {exc}") from None
            opts.wipe = False
        try:
            self.firmware = Firmware(
                opts, make_sim=make_sim,
                make_links=make_links or ((lambda sysid: firmware_cli.udp_gcs_links(instance, gcs, api))
                                          if gcs_links else (lambda sysid: [])), say=say, log=fw_log)
        except BootError as exc:
            raise InProcessError(f"firmware: {exc}") from None
        self.stop_requested = False
        self.steps = 0
        self._plant_done = self._closed = False
        self._wall0 = time.monotonic()

    def _tee(self):
        logs = [x for x in (self.memory_log, self._file_log) if x is not None]
        if not logs:
            return None
        if len(logs) == 1:
            return logs[0]

        class Tee:
            def write(self, tr):
                for x in logs:
                    x.write(tr)
        return Tee()

    @property
    def time_s(self) -> float:
        return self.plant.time_us * 1e-6

    def step(self) -> bool:
        """One sensor period: sample, one firmware tick, advance. False when the run is over
        (--duration reached, or the firmware stopped)."""
        proto = self.protocol
        sample = proto.next_sample()
        if sample is None:
            return False
        frame = self.link.on_datagram(proto.encode_sample(sample))
        if frame is None:                # the plant's own sample was refused: a bug, not input
            raise InProcessError(f"firmware refused the sample at t={sample.time_us} us: "
                                 f"{self.link.stats.counts}")
        running = self.firmware.step(frame)
        got = None
        for msg in proto.parse(self.link.outbox, _ADDR):
            got = got or proto.controls_from(msg, sample.time_us)
        if got is None:
            raise InProcessError(f"no valid reply to the sample at t={sample.time_us} us")
        self.plant.advance(*got)
        proto.stats.steps += 1
        self.steps += 1
        if self.steps == 1:
            proto.stats.first_step = (time.monotonic(), self.plant.time_us)
        return running

    def run(self, until_s: float | None = None, *, speed: float | None = None) -> None:
        """Step until ``until_s`` of sim time, --duration, a reboot request or ``stop()``;
        ``speed`` paces sim time to that multiple of wall clock (None: as fast as it goes)."""
        until_us = None if until_s is None else round(until_s * 1e6)
        wall0, sim0 = time.monotonic(), self.plant.time_us
        step = self.step
        while not self.stop_requested and (until_us is None or self.plant.time_us < until_us):
            if speed is not None and self.steps % 8 == 0:
                lag = wall0 + (self.plant.time_us - sim0) * 1e-6 / speed - time.monotonic()
                if lag > 0:
                    time.sleep(lag)
            if not step():
                break

    def stop(self) -> None:
        self.stop_requested = True

    def finish_plant(self) -> None:
        """What the plant process does at its exit: write its truth log and its summary line."""
        if self._plant_done:
            return
        self._plant_done = True
        if self._file_log is not None:
            self._file_log.close()
        print(f"sitl_plant: {self.protocol.summary(time.monotonic() - self._wall0)}", file=self.log, flush=True)

    def close(self) -> None:
        """The plant's exit, then the firmware's (parameters stored, links closed)."""
        if self._closed:
            return
        self._closed = True
        self.finish_plant()
        self.firmware.shutdown()
        for link in self.firmware.links:
            link.close()
        if self._tmp is not None:
            self._tmp.cleanup()
            self._tmp = None

    def truth(self) -> dict:
        """The run's truth log as {column: numpy array} (truth_log.COLUMNS)."""
        if self.memory_log is None:
            raise InProcessError("this vehicle was built with record=False")
        return self.memory_log.columns()


def as_mission_item(m) -> MissionItem:
    """A MISSION_ITEM_INT (gcs_tools.mission_files items) as the vehicle stores it."""
    if isinstance(m, MissionItem):
        return m
    return MissionItem(m.seq, m.frame, m.command, (m.param1, m.param2, m.param3, m.param4), m.x, m.y, m.z,
                       bool(m.autocontinue))


def simulate(*, duration_s: float, commands: str = "", seed: int = 0, plant_args=(), firmware_args=(),
             wipe: bool = True, gcs_links: bool = False, instance: int = 0, workdir=None,
             mission=None, log=None) -> dict:
    """Fly one vehicle for ``duration_s`` of sim time with a command schedule
    ('T:VERB ARGS;...', as the firmware's --commands; 'mission' starts a ``mission`` given as
    mission_files items) and return its truth log {column: numpy array}. Deterministic: the
    same arguments give the same arrays."""
    fw = [*firmware_args, *(["--wipe"] if wipe else []), *(["--commands", commands] if commands else [])]
    sink = log if log is not None else open_null()
    v = InProcessVehicle(plant_args=[*plant_args, "--duration", repr(float(duration_s))], firmware_args=fw,
                         seed=seed, instance=instance, workdir=workdir, gcs_links=gcs_links,
                         mission=mission, log=sink)
    try:
        v.run()
        return v.truth()
    finally:
        v.close()
        if log is None:
            sink.close()


def open_null():
    import os
    return open(os.devnull, "w")
