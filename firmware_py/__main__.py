"""``python -m firmware_py``: the flight-controller process (one per vehicle instance)."""
from __future__ import annotations

import argparse
import os
import signal
import sys

from quadsitl_common.lifetime import exit_with_parent

from . import boot
from .hal import Hal
from .hal.sitl import MonotonicTimer, UdpGcsLink, UdpSimLink
from .hal.storage import FileStorage, StorageFileMismatch, move_aside
from .storage.mission_store import dataman_bytes
from .navigation.commander import Commander
from .command_schedule import CommandSchedule, parse_schedule
from .scheduler import SchedulerError, Task
from .vehicle import Vehicle

SIM_PORT, GCS_REMOTE, GCS_LOCAL, API_REMOTE, API_LOCAL = 4560, 14550, 18570, 14540, 14580


class OneLineParser(argparse.ArgumentParser):
    def error(self, message):
        self.exit(2, f"firmware_py: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    p = OneLineParser(prog="python -m firmware_py", description=__doc__)
    p.add_argument("--board", choices=sorted(boot.BOARDS), default="pixhawk")
    p.add_argument("--instance", type=int, default=0, help="instance i: sysid i+1 and every port + i")
    p.add_argument("--sim-port", type=int, default=None, help=f"plant UDP port (default {SIM_PORT} + i)")
    p.add_argument("--gcs-port", type=int, default=None, help=f"GCS UDP port we send to (default {GCS_REMOTE} + i)")
    p.add_argument("--api-port", type=int, default=None, help=f"API UDP port we send to (default {API_REMOTE} + i)")
    p.add_argument("--eeprom", default=None, help="EEPROM image file (default eeprom-<board>-<i>.bin)")
    p.add_argument("--wipe", action="store_true", help="start from an erased EEPROM")
    p.add_argument("--realtime", action="store_true", help="run on the wall clock (plant with --no-lockstep)")
    p.add_argument("--commands", default="", metavar="T:CMD;...",
                   help="commands at sim times, e.g. '1:arm;1.5:takeoff 2;20:land' (batch runs)")
    p.add_argument("--param", action="append", default=[], metavar="NAME=VALUE",
                   help="set a parameter at boot and store it (repeatable), like `param set` in PX4's rcS")
    p.add_argument("--fault-after-bytes", type=int, default=None, help=argparse.SUPPRESS)
    p.add_argument("--debug-slow-task-us", type=int, default=0, help=argparse.SUPPRESS)
    return p


def open_dataman(path: str, wipe: bool, say) -> FileStorage:
    """The pixhawk's dataman store (PX4 keeps missions on the microSD): a file next to the EEPROM."""
    if wipe and (moved := move_aside(path)):
        say(f"--wipe: old mission store kept as {moved}")
    try:
        return FileStorage(path, dataman_bytes())
    except StorageFileMismatch as exc:
        moved = move_aside(path)
        say(f"mission store {path} is {exc.actual_bytes} bytes, expected {exc.expected_bytes}: "
            f"kept aside as {moved}; no mission")
        return FileStorage(path, dataman_bytes())


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    exit_with_parent()                      # started by a launcher: end with it
    say = lambda text: print(f"firmware_py: {text}", file=sys.stderr, flush=True)   # noqa: E731
    i = args.instance
    if not 0 <= i <= 200:
        say("error: --instance must be in 0..200")
        return 2
    board = boot.BOARDS[args.board]
    try:
        schedule = parse_schedule(args.commands)
    except ValueError as exc:
        say(f"error: {exc}")
        return 2
    path = args.eeprom or f"eeprom-{board.name}-{i}.bin"
    if args.wipe:
        moved = move_aside(path)
        if moved:
            say(f"--wipe: old EEPROM kept as {moved}")
    try:
        storage = FileStorage(path, board.storage_bytes, fault_after_bytes=args.fault_after_bytes)
    except StorageFileMismatch as exc:
        moved = move_aside(path)
        say(f"EEPROM file {path} is {exc.actual_bytes} bytes, a {board.name} has {exc.expected_bytes}: "
            f"kept aside as {moved}; starting on defaults")
        storage = FileStorage(path, board.storage_bytes, fault_after_bytes=args.fault_after_bytes)
    eeprom = boot.mount_storage(storage, board, storage.set_aside, say)
    # --- mission store: pixhawk keeps missions in <eeprom>.dataman (mega2560: in the EEPROM) ---
    dataman = None if boot.missions_in_eeprom(eeprom) else open_dataman(f"{path}.dataman", args.wipe, say)
    params = boot.load_params(eeprom, say, defaults={"MAV_SYS_ID": i + 1})     # PX4 SITL: instance + 1
    try:
        boot.apply_boot_params(params, args.param)
    except ValueError as exc:
        say(f"error: {exc}")
        return 2
    if args.param:
        params.save()
    loop_hz = params.get("SCHED_LOOP_RATE") if not params.is_default("SCHED_LOOP_RATE") \
        else board.default_loop_hz
    model = boot.vehicle_model(params)
    gains = boot.load_gains(eeprom, params, model, say, loop_hz)
    sysid = params.get("MAV_SYS_ID")

    sim_port = args.sim_port if args.sim_port is not None else SIM_PORT + i
    try:
        sim = UdpSimLink(("127.0.0.1", sim_port), lockstep=not args.realtime, loop_rate_hz=loop_hz,
                         system_id=sysid)
        links = [UdpGcsLink("gcs", ("127.0.0.1", GCS_LOCAL + i),
                            ("127.0.0.1", args.gcs_port if args.gcs_port is not None else GCS_REMOTE + i)),
                 UdpGcsLink("api", ("127.0.0.1", API_LOCAL + i),
                            ("127.0.0.1", args.api_port if args.api_port is not None else API_REMOTE + i))]
    except OSError as exc:
        say(f"error: cannot bind the vehicle's UDP ports ({exc.strerror}); another instance running? "
            f"try --instance")
        return 2
    hal = Hal(clock=sim.clock, storage=storage, sensors=sim, pwm=sim, links=links)
    estimator = boot.build_estimator(params, model, loop_hz)
    vehicle_ref = []
    notify = lambda sev, text: vehicle_ref[0].notify(sev, text)   # noqa: E731
    # --- mission protocol (gcs/missions.py): the navigator flies the MissionService's mission ---
    missions = boot.build_missions(eeprom, dataman, system_id=sysid, notify=notify, say=say)
    commander = Commander(params, notify, missions=missions,
                          attitude_capable=lambda: vehicle_ref[0].controller.holds_attitude,
                          controller_problem=lambda: boot.controller_problem(params, gains))
    timer = MonotonicTimer()
    extra = []
    if args.debug_slow_task_us > 0:
        # a deliberately slow 10 Hz task with a 1 ms budget, to show overrun accounting
        def slow_task(us=args.debug_slow_task_us):
            end = timer() + us
            while timer() < end:
                pass
        extra.append(Task(slow_task, 10, 1000, priority=9, name="debug_slow"))
    try:
        vehicle = Vehicle(hal, params=params, estimator=estimator,
                          controller_factory=lambda: boot.build_controller(params, model, gains, loop_hz),
                          pwm_mapper=boot.build_pwm(params), commander=commander, loop_rate_hz=loop_hz,
                          timer=timer, log=lambda t: print(t, file=sys.stderr, flush=True),
                          extra_tasks=extra)
    except (SchedulerError, ValueError) as exc:
        say(f"error: {exc}")
        return 2
    vehicle_ref.append(vehicle)
    from .gcs.services import GcsServices
    # --- MAVFTP files (gcs/ftp.py): the gain table as /gains.bin, replaced only if boot's checks pass ---
    from .storage.gain_file import GainTableFile
    gain_file = GainTableFile(eeprom, validate=lambda entries: boot.validate_gain_table(entries, model, loop_hz),
                              is_armed=lambda: commander.armed, on_installed=gains.replace_all)
    vehicle.services = GcsServices(links, system_id=sysid, params=params, commander=commander,
                                   view=vehicle, clock=hal.clock, missions=missions, files=[gain_file])
    if missions.load_problem:
        vehicle.notify("warning", missions.load_problem)
    runner = CommandSchedule(schedule, vehicle)

    def stop(signum, frame):
        sim.stop_requested = True
    signal.signal(signal.SIGINT, stop)
    signal.signal(signal.SIGTERM, stop)
    say(f"{board.name} board, {loop_hz} Hz loop, sysid {sysid}, "
        f"{'real time' if args.realtime else 'lockstep'}; plant at udp 127.0.0.1:{sim_port}, "
        f"GCS {links[0].remote[1]}, API {links[1].remote[1]}")
    reported = set()
    while True:
        frame = sim.wait_frame()
        if frame is None:
            break
        runner.run_due(frame.imu.time_us)
        vehicle.tick(frame)
        if vehicle.services.reboot_requested:      # MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, already acked
            break
        for kind in sim.stats.take_new():
            if kind not in reported:
                reported.add(kind)
                vehicle.notify("warning", f"ignored {kind}")
    try:
        params.save()
        storage.flush()
    except Exception as exc:
        say(f"error: parameters not saved at shutdown: {exc}")
    st = vehicle.scheduler
    bad = dict(sim.stats.counts, **vehicle.services.bad)
    say(f"stopped at t={hal.clock.now_us() / 1e6:.3f} s after {st.tick_count} ticks, "
        f"{st.overruns()} overruns, load {st.load * 100:.0f} %, bad input: {bad or 'none'}")
    say("task mean/max us (overruns): " + ", ".join(f"{name} {ts.mean_us:.0f}/{ts.max_us} ({ts.overruns})"
                                                    for name, ts in st.stats.items()))
    if vehicle.services.reboot_requested:
        reboot(argv, [sim, *links], say)
    return 0


def reboot(argv, links, say) -> None:
    """Restart this process as a reboot does (the EEPROM and mission store stay, never --wipe)."""
    args = [a for a in (sys.argv[1:] if argv is None else list(argv)) if a != "--wipe"]
    for link in links:
        link.close()
    say("rebooting")
    sys.stderr.flush()
    os.execv(sys.executable, [sys.executable, "-m", "firmware_py", *args])


if __name__ == "__main__":
    sys.exit(main())
