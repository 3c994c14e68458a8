"""One vehicle's firmware, built from its options and a sim link: what every runner shares.

``python -m firmware_py`` (UDP lockstep or real time) and the in-process runner
(gcs_tools/inprocess.py) both call ``Firmware(...)`` and then ``step(frame)`` once per
sensor frame, so they run the same boot, the same task table and the same services; only
the sim link (hal/sitl.py or hal/inprocess.py) and the GCS links differ.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

from . import boot
from .command_schedule import CommandSchedule, parse_schedule
from .hal import Hal, SimLink, StorageError
from .hal.sitl import MonotonicTimer
from .hal.storage import FileStorage, StorageFileMismatch, kill_process, move_aside
from .navigation.commander import Commander
from .scheduler import SchedulerError, Task
from .storage.boards import BOARDS
from .storage.mission_store import dataman_bytes
from .vehicle import Vehicle


class BootError(Exception):
    """The firmware cannot start (bad option or parameter); the message says why."""


@dataclass
class FirmwareOptions:
    board: str = "pixhawk"
    instance: int = 0
    eeprom: str | None = None                 # default eeprom-<board>-<i>.bin
    wipe: bool = False
    realtime: bool = False
    commands: str = ""                        # 'T:VERB ARGS;...' at sim times
    params: list[str] = field(default_factory=list)     # NAME=VALUE set at boot and stored
    fault_after_bytes: int | None = None      # power cut after N bytes, per medium (EEPROM, dataman)
    fault_kill: bool = False                  # the cut is a SIGKILL (default: exit 70)
    debug_slow_task_us: int = 0
    signing_key: bytes | None = None          # --signing-key-file: stored as SETUP_SIGNING would
    signing_timestamp: int = 0                # its initial timestamp [10 us since 2015]

    @property
    def eeprom_path(self) -> str:
        return self.eeprom or f"eeprom-{BOARDS[self.board].name}-{self.instance}.bin"


def fault_options(opts: FirmwareOptions | None) -> dict:
    """The FileStorage power-cut arguments of the hidden --fault-after-bytes / --fault-kill."""
    if opts is None or opts.fault_after_bytes is None:
        return {}
    return {"fault_after_bytes": opts.fault_after_bytes,
            "on_fault": kill_process if opts.fault_kill else None}


def open_dataman(path: str, wipe: bool, say, opts: FirmwareOptions | None = None) -> FileStorage:
    """The pixhawk's dataman store (PX4 keeps missions on the microSD): a file next to the EEPROM."""
    if wipe and (moved := move_aside(path)):
        say(f"--wipe: old mission store kept as {moved}")
    try:
        return FileStorage(path, dataman_bytes(), **fault_options(opts))
    except StorageFileMismatch as exc:
        moved = move_aside(path)
        say(f"mission store {path} is {exc.actual_bytes} bytes, expected {exc.expected_bytes}: "
            f"kept aside as {moved}; no mission")
        return FileStorage(path, dataman_bytes(), **fault_options(opts))


def open_storage(opts: FirmwareOptions, say) -> FileStorage:
    board, path = BOARDS[opts.board], opts.eeprom_path
    if opts.wipe and (moved := move_aside(path)):
        say(f"--wipe: old EEPROM kept as {moved}")
    try:
        return FileStorage(path, board.storage_bytes, **fault_options(opts))
    except StorageFileMismatch as exc:
        moved = move_aside(path)
        say(f"EEPROM file {path} is {exc.actual_bytes} bytes, a {board.name} has {exc.expected_bytes}: "
            f"kept aside as {moved}; starting on defaults")
        return FileStorage(path, board.storage_bytes, **fault_options(opts))


def preload_mission(opts: FirmwareOptions, items, say) -> None:
    """Store a mission in the vehicle's board storage before it boots (as if uploaded earlier):
    the in-process runner's way to fly a mission without a ground station. --wipe applies."""
    from .storage.mission_store import DatamanStore, EepromMissionStore
    board = BOARDS[opts.board]
    storage = open_storage(opts, say)
    eeprom = boot.mount_storage(storage, board, storage.set_aside, say)
    if board.missions_in_eeprom:
        EepromMissionStore(eeprom).save(items)
    else:
        dataman = open_dataman(f"{opts.eeprom_path}.dataman", opts.wipe, say)
        DatamanStore(dataman, eeprom.board).save(items)
        dataman.flush()
    storage.flush()


class Firmware:
    """Boot (EEPROM, parameters, gains, estimator, commander, services) and the per-frame step.

    ``make_sim(loop_hz, system_id)`` returns the sim link (``hal.SimLink``: sensors, PWM out,
    clock, input stats); ``make_links(system_id)`` the GCS links. Raises BootError when it cannot start.
    """

    def __init__(self, opts: FirmwareOptions, *, make_sim: Callable[[int, int], SimLink], make_links: Callable,
                 say: Callable[[str], None], log: Callable[[str], None]):
        if not 0 <= opts.instance <= 200:
            raise BootError("--instance must be in 0..200")
        board = BOARDS[opts.board]
        try:
            schedule = parse_schedule(opts.commands)
        except ValueError as exc:
            raise BootError(str(exc)) from None
        self.say = say
        self.storage = storage = open_storage(opts, say)
        eeprom = boot.mount_storage(storage, board, storage.set_aside, say)
        # pixhawk keeps missions in <eeprom>.dataman (mega2560: in the EEPROM)
        dataman = None if board.missions_in_eeprom else \
            open_dataman(f"{opts.eeprom_path}.dataman", opts.wipe, say, opts)
        self.params = params = boot.load_params(eeprom, say, defaults={"MAV_SYS_ID": opts.instance + 1})
        try:
            boot.apply_boot_params(params, opts.params)
        except ValueError as exc:
            raise BootError(str(exc)) from None
        if opts.params:
            params.save()
        self.loop_hz = loop_hz = params.get("SCHED_LOOP_RATE") if not params.is_default("SCHED_LOOP_RATE") \
            else board.default_loop_hz
        model = boot.vehicle_model(params)
        gains = boot.load_gains(eeprom, params, model, say, loop_hz)
        self.system_id = sysid = params.get("MAV_SYS_ID")
        self.sim = sim = make_sim(loop_hz, sysid)
        self.links = links = make_links(sysid)
        hal = Hal(clock=sim.clock, storage=storage, sensors=sim, pwm=sim, links=links)
        self.hal = hal
        estimator = boot.build_estimator(params, model, loop_hz)
        vehicle_ref = []
        notify = lambda sev, text: vehicle_ref[0].notify(sev, text)   # noqa: E731
        commander = Commander(params, notify,
                              attitude_capable=lambda: vehicle_ref[0].controller.holds_attitude,
                              controller_problem=lambda: boot.controller_problem(params, gains, loop_hz=loop_hz))
        # the mission protocol (gcs/missions.py) hands the stored mission and every upload to the navigator
        missions = boot.build_missions(eeprom, dataman, navigator=commander, system_id=sysid, notify=notify, say=say)
        timer = MonotonicTimer()
        extra = []
        if opts.debug_slow_task_us > 0:
            # a deliberately slow 10 Hz task with a 1 ms budget, to show overrun accounting
            def slow_task(us=opts.debug_slow_task_us):
                end = timer() + us
                while timer() < end:
                    pass
            extra.append(Task(slow_task, 10, 1000, priority=9, name="debug_slow"))
        try:
            vehicle = Vehicle(hal, params=params, estimator=estimator,
                              controller_factory=lambda: boot.build_controller(params, model, gains, loop_hz),
                              pwm_mapper=boot.build_pwm(params), commander=commander, loop_rate_hz=loop_hz,
                              timer=timer, log=log, extra_tasks=extra)
        except (SchedulerError, ValueError) as exc:
            raise BootError(str(exc)) from None
        vehicle_ref.append(vehicle)
        self.vehicle = vehicle
        from .gcs.services import GcsServices
        # MAVFTP files (gcs/ftp.py): the gain table as /gains.bin, replaced only if boot's checks pass
        from .storage.gain_file import GainTableFile
        from .gcs.ftp_vehicle_files import vehicle_files     # @PARAM/param.pck, the pixhawk's /dataman
        gain_file = GainTableFile(eeprom, validate=lambda entries: boot.validate_gain_table(entries, model, loop_hz),
                                  is_armed=lambda: commander.armed, on_installed=gains.replace_all)
        signing = boot.load_signing(eeprom, opts.signing_key, opts.signing_timestamp, say)
        vehicle.services = GcsServices(links, system_id=sysid, params=params, commander=commander,
                                       view=vehicle, clock=hal.clock, missions=missions,
                                       files=[gain_file, *vehicle_files(params, dataman)],
                                       signing=signing)
        if missions.load_problem:
            vehicle.notify("warning", missions.load_problem)
        self._runner = CommandSchedule(schedule, vehicle)
        self._reported: set[str] = set()

    @property
    def reboot_requested(self) -> bool:
        return self.vehicle.services.reboot_requested

    def step(self, frame) -> bool:
        """One main-loop tick on ``frame``; False when the firmware stops (a reboot was asked)."""
        self._runner.run_due(frame.imu.time_us)
        self.vehicle.tick(frame)
        stats = self.sim.stats
        if stats.new:
            for kind in stats.take_new():
                if kind not in self._reported:
                    self._reported.add(kind)
                    self.vehicle.notify("warning", f"ignored {kind}")
        if stats.events:                        # sim link news (hal/sitl.py: the plant lost, back)
            for text in stats.take_events():
                self.vehicle.notify("warning", text)
        return not self.vehicle.services.reboot_requested

    def shutdown(self) -> None:
        """Store the parameters and report what the loop did (the process's last words)."""
        say = self.say
        try:
            self.params.save()
            if self.vehicle.services.signing is not None:
                self.vehicle.services.signing.save()        # the timestamp moves on across reboots
            self.storage.flush()
        except (StorageError, OSError) as exc:   # a failing EEPROM file: say so, the run is over anyway
            say(f"error: parameters not saved at shutdown: {exc}")
        st = self.vehicle.scheduler
        bad = dict(self.sim.stats.counts, **self.vehicle.services.bad)
        say(f"stopped at t={self.hal.clock.now_us() / 1e6:.3f} s after {st.tick_count} ticks, "
            f"{st.overruns()} overruns, load {st.load * 100:.0f} %, bad input: {bad or 'none'}")
        timing = self.sim.timing_report()       # real time only
        if timing is not None:
            say(timing)
        say("task mean/max us (overruns): " + ", ".join(
            f"{name} {ts.mean_us:.0f}/{ts.max_us} ({ts.overruns})" for name, ts in st.stats.items()))
