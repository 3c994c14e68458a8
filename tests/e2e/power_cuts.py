"""Power cuts as real process deaths: a firmware killed by SIGKILL from its own storage HAL at the
Nth byte of a parameter save, a mission upload or a gain-table upload, then booted again on the
same EEPROM image (and dataman file) to see what survived.

One round: boot the firmware with ``--fault-after-bytes N --fault-kill`` (N drawn below the bytes
the write will take, computed by doing the same write on a RAM copy of the image), do the
operation as a ground station does over UDP, and note what the vehicle acknowledged before it
died. Then read the image with the firmware's own storage code: it must mount as ours, every area
must hold its old or its new content (the areas not written exactly their old content), and
whatever was acknowledged (MISSION_ACK ACCEPTED, MAVFTP TerminateSession ACK, COMMAND_ACK
ACCEPTED of PREFLIGHT_STORAGE) must be there. The next round's boot on that image is the check
that it boots.

Two ways to run the vehicle: ``ForkedVehicle`` forks this (single-threaded) process and runs
plant and firmware in the child (gcs_tools/inprocess.py, the same Firmware object and HAL as
``python -m firmware_py``), so a round costs a boot, not an interpreter start; ``LaunchedVehicle``
starts ``python -m firmware_py`` and ``python -m sitl_plant`` as ``quadsitl sitl`` does. Both die
the same way: the HAL's ``os.kill(getpid(), SIGKILL)`` inside FileStorage.flush.

    python -m tests.e2e.power_cuts --kills 30 [--launched 6] [--json]
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import random
import signal
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

from pymavlink import mavutil

from firmware_py.hal.storage import LINE_BYTES, FileStorage, MemoryStorage
from firmware_py.storage.boards import BOARDS
from firmware_py.storage.eeprom import Eeprom
from firmware_py.storage.gains import decode_table, encode_table
from firmware_py.storage.mission_store import (DatamanStore, EepromMissionStore, MissionItem,
                                               dataman_bytes)
from firmware_py.storage.param_table import TABLE
from firmware_py.storage.params import ParamStore
from quadsitl_common.mavftp import HEADER, MAX_DATA, PAYLOAD_LEN, Op

M = mavutil.mavlink
AREAS = ("params", "gains", "mission")
OP_TIMEOUT_S = 60.0          # wall time an operation (or the death) may take under load
RESEND_S = 1.0               # a request with no answer is sent again (UDP)
# parameters that change nothing at boot (no model, estimator, controller or loop rate)
QUIET_PARAMS = ("MIS_TAKEOFF_ALT", "MPC_XY_VEL_MAX", "MPC_Z_VEL_MAX_UP", "MPC_Z_VEL_MAX_DN",
                "MPC_LAND_SPEED", "MPC_ACC_HOR", "MC_ROLLRATE_MAX", "MC_PITCHRATE_MAX",
                "MC_YAWRATE_MAX", "NAV_ACC_RAD", "RTL_RETURN_ALT", "ISMC_LAM_ATT", "ISMC_LAM_POS",
                "ISMC_LAM_ALT", "ISMC_K_ATT", "ISMC_K_POS", "ISMC_K_ALT", "ISMC_PHI", "ISMC_K_YAW")


class RoundFailed(AssertionError):
    """A round showed something the issue says must never happen (or the harness broke)."""


# -- the vehicle ------------------------------------------------------------------------------
def firmware_args(workdir: Path, board: str, fault_after_bytes: int | None) -> list[str]:
    """The firmware's options for a round: its board and image, and where the HAL kills it."""
    args = ["--board", board, "--eeprom", str(workdir / "eeprom.bin")]
    if fault_after_bytes is not None:
        args += ["--fault-after-bytes", str(fault_after_bytes), "--fault-kill"]
    return args


class ForkedVehicle:
    """Plant + firmware in a forked child of this process (no interpreter start per round)."""

    def __init__(self, workdir: Path, board: str, instance: int, gcs_port: int, api_port: int,
                 fault_after_bytes: int | None):
        self.log_path = workdir / "vehicle.log"
        args = firmware_args(workdir, board, fault_after_bytes)
        sys.stdout.flush()
        sys.stderr.flush()
        self.pid = os.fork()
        if self.pid == 0:                                   # the vehicle
            code = 3
            try:
                from gcs_tools.inprocess import InProcessVehicle
                from quadsitl_common.lifetime import exit_with_parent
                exit_with_parent()
                with open(self.log_path, "a") as log:
                    vehicle = InProcessVehicle(firmware_args=args, instance=instance, gcs_port=gcs_port,
                                               api_port=api_port, record=False, log=log)
                    vehicle.run()
                code = 0
            except BaseException as exc:                    # noqa: BLE001 - reported by the exit code
                with open(self.log_path, "a") as log:
                    print(f"vehicle failed: {exc!r}", file=log)
            finally:
                os._exit(code)
        self.returncode: int | None = None

    def poll(self) -> int | None:
        """None while alive, else the exit code (minus the signal number, as subprocess says)."""
        if self.returncode is None:
            pid, status = os.waitpid(self.pid, os.WNOHANG)
            if pid:
                self.returncode = os.waitstatus_to_exitcode(status)
        return self.returncode

    def kill(self) -> None:
        if self.poll() is None:
            os.kill(self.pid, signal.SIGKILL)
            _, status = os.waitpid(self.pid, 0)
            self.returncode = os.waitstatus_to_exitcode(status)


class LaunchedVehicle:
    """``python -m firmware_py`` and ``python -m sitl_plant`` as the launcher starts them."""

    def __init__(self, workdir: Path, board: str, instance: int, gcs_port: int, api_port: int,
                 fault_after_bytes: int | None):
        from gcs_tools import sitl
        from tests.conftest import free_udp_port
        self.log_path = workdir / "vehicle.log"
        args = firmware_args(workdir, board, fault_after_bytes)
        self._log = open(self.log_path, "a")
        self.procs = sitl.start(instance, speed="max", seed=1, plant_args=[], firmware_args=args,
                                workdir=workdir, sim_port=free_udp_port(), gcs_port=gcs_port,
                                api_port=api_port, stdout=self._log, stderr=self._log)

    def poll(self) -> int | None:
        return self.procs.firmware.poll()

    def kill(self) -> None:
        if self.procs.firmware.poll() is None:
            self.procs.firmware.kill()
        self.procs.firmware.wait(30)
        self.procs.stop()
        self._log.close()

    @property
    def returncode(self):
        return self.procs.firmware.returncode


class VehicleDied(Exception):
    pass


# -- the ground station -------------------------------------------------------------------------
class Ground:
    """A GCS on the vehicle's GCS port that gives up the moment the vehicle process dies."""

    def __init__(self, gcs_port: int, system_id: int):
        self.conn = mavutil.mavlink_connection(f"udpin:127.0.0.1:{gcs_port}", source_system=255,
                                               source_component=190, dialect="common")
        self.sysid = system_id
        self.vehicle = None
        self.ftp_seq = 0

    def drain(self) -> None:
        while self.conn.recv_match(blocking=False) is not None:
            pass

    def wait(self, accept, timeout_s: float = OP_TIMEOUT_S, resend=None):
        """The first message `accept(msg)` takes; VehicleDied as soon as the vehicle is gone."""
        end = time.monotonic() + timeout_s
        next_send = time.monotonic() + RESEND_S
        while time.monotonic() < end:
            msg = self.conn.recv_match(blocking=True, timeout=0.02)
            if msg is not None and msg.get_srcSystem() == self.sysid:
                got = accept(msg)
                if got:
                    return msg
            if self.vehicle.poll() is not None:
                raise VehicleDied()
            if resend is not None and time.monotonic() > next_send:
                resend()
                next_send = time.monotonic() + RESEND_S
        raise RoundFailed(f"no answer from the vehicle in {timeout_s:.0f} s")

    def heartbeat(self) -> None:
        self.wait(lambda m: m.get_type() == "HEARTBEAT" and m.autopilot == M.MAV_AUTOPILOT_PX4)
        self.conn.mav.heartbeat_send(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0)

    # -- the three writes; each returns whether the vehicle acknowledged it as stored ----------
    def save_params(self, values: dict[str, float]) -> bool:
        for name, value in values.items():
            self.conn.mav.param_set_send(self.sysid, 1, name.encode(), value, M.MAV_PARAM_TYPE_REAL32)

        def ask():
            self.conn.mav.command_long_send(self.sysid, 1, M.MAV_CMD_PREFLIGHT_STORAGE, 0,
                                            1, 0, 0, 0, 0, 0, 0)
        ask()
        ack = self.wait(lambda m: m.get_type() == "COMMAND_ACK" and m.command == M.MAV_CMD_PREFLIGHT_STORAGE
                        and m.result != M.MAV_RESULT_IN_PROGRESS, resend=ask)
        if ack.result != M.MAV_RESULT_ACCEPTED:
            raise RoundFailed(f"PREFLIGHT_STORAGE answered {ack.result}")
        return True

    def upload_mission(self, items: tuple[MissionItem, ...]) -> bool:
        def count():
            self.conn.mav.mission_count_send(self.sysid, 1, len(items), M.MAV_MISSION_TYPE_MISSION)
        count()
        while True:
            m = self.wait(lambda m: m.get_type() in ("MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"),
                          resend=count)
            if m.get_type() == "MISSION_ACK":
                if m.type != M.MAV_MISSION_ACCEPTED:
                    raise RoundFailed(f"MISSION_ACK {m.type}")
                return True
            it = items[m.seq]
            self.conn.mav.mission_item_int_send(self.sysid, 1, it.seq, it.frame, it.command, int(it.seq == 0),
                                                int(it.autocontinue), *it.params, it.x_wire, it.y_wire, it.z,
                                                M.MAV_MISSION_TYPE_MISSION)
            count = lambda: None                                 # noqa: E731 - the count was heard

    def upload_gains(self, data: bytes) -> bool:
        reply = self._ftp(Op.CREATE_FILE, b"/gains.bin")
        session = reply[1]
        for off in range(0, len(data), MAX_DATA):
            self._ftp(Op.WRITE_FILE, data[off:off + MAX_DATA], session=session, offset=off)
        self._ftp(Op.TERMINATE_SESSION, b"", session=session)      # the commit: ACK after the store
        return True

    def _ftp(self, opcode: int, data: bytes, *, session: int = 0, offset: int = 0):
        self.ftp_seq = (self.ftp_seq + 1) % 65536
        seq = self.ftp_seq
        payload = (HEADER.pack(seq, session, opcode, len(data), 0, 0, 0, offset) + data).ljust(PAYLOAD_LEN, b"\0")

        def send():
            self.conn.mav.file_transfer_protocol_send(0, self.sysid, 1, payload)
        send()

        def answer(m):
            return m.get_type() == "FILE_TRANSFER_PROTOCOL" and \
                HEADER.unpack_from(bytes(m.payload))[0] == (seq + 1) % 65536
        m = self.wait(answer, resend=send)
        head = HEADER.unpack_from(bytes(m.payload))
        if head[2] != Op.ACK:
            raise RoundFailed(f"MAVFTP {Op(opcode).name} NAK {bytes(m.payload)[HEADER.size:HEADER.size + 2]!r}")
        return head


# -- the image, read as the firmware reads it ------------------------------------------------------
@dataclasses.dataclass
class Image:
    status: dict               # area -> ok / recovered / empty / bad
    params: dict
    gains: bytes | None
    mission: tuple
    signing: bytes | None       # the MAVLink signing record (never written here: it must stay as it is)


def read_image(workdir: Path, board: str) -> Image:
    storage = FileStorage(workdir / "eeprom.bin", BOARDS[board].storage_bytes)
    ee = Eeprom(storage, board)
    report = ee.open()
    if report.image != "ok":
        raise RoundFailed(f"the image does not mount: {report.image} ({report.reason})")
    params = ParamStore(TABLE, ee)
    params.load()
    if ee.profile.missions_in_eeprom:
        mission = EepromMissionStore(ee).load()
    else:
        mission = DatamanStore(FileStorage(workdir / "eeprom.bin.dataman", dataman_bytes()), board).load()
    status = dict(report.areas)
    status["mission"] = mission.status if "mission" not in status else status["mission"]
    if "bad" in status.values():
        raise RoundFailed(f"an area has no valid copy left: {status}")
    return Image(status, {n: params.get(n) for n in QUIET_PARAMS}, ee.read_area("gains"), tuple(mission.items),
                 ee.read_area("signing") if "signing" in ee.areas else None)


def write_bytes(workdir: Path, board: str, area: str, new) -> int:
    """How many bytes of line data the firmware's write of `new` puts on the medium (a RAM copy)."""
    image = (workdir / "eeprom.bin").read_bytes()
    ram = MemoryStorage(len(image), image)
    ee = Eeprom(ram, board)
    if area == "params":
        params = ParamStore(TABLE, ee)
        params.load()
        for name, value in new.items():
            params.set(name, value)
        params.save()
    elif area == "gains":
        ee.write_area("gains", new)
    elif ee.profile.missions_in_eeprom:
        EepromMissionStore(ee).save(new)
    else:
        path = workdir / "eeprom.bin.dataman"
        ram = MemoryStorage(dataman_bytes(), path.read_bytes() if path.exists() else None)
        DatamanStore(ram, board).save(new)
    return sum(ram.wear()) * LINE_BYTES


def same(area: str, a, b) -> bool:
    if area == "mission":
        return len(a) == len(b) and all(x.same_as(y) for x, y in zip(a, b))
    return a == b


def mission(n: int, north_m: float) -> tuple[MissionItem, ...]:
    lat0 = -15.7939 + north_m / 111_320.0
    return tuple(MissionItem(i, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, M.MAV_CMD_NAV_WAYPOINT,
                             (0.0, 1.5, 0.0, math.nan), round((lat0 + i * 2e-5) * 1e7), round(-47.8828e7),
                             10.0 + i, True) for i in range(n))


def param_values(fraction: float) -> dict[str, float]:
    """A value of every quiet parameter at `fraction` of its range, as the firmware stores it."""
    store = ParamStore(TABLE, Eeprom(MemoryStorage(BOARDS["pixhawk"].storage_bytes), "pixhawk"))
    rows = {p.name: p for p in TABLE}
    for name in QUIET_PARAMS:
        p = rows[name]
        store.set(name, p.min + (p.max - p.min) * fraction)
    return {name: store.get(name) for name in QUIET_PARAMS}


# -- the run --------------------------------------------------------------------------------------
class Campaign:
    """Rounds on one board: each writes a fresh value into one area (after another, sometimes)."""

    def __init__(self, workdir: Path, board: str, vehicle_kind, *, seed: int = 1):
        from tests.conftest import free_udp_port
        from tests.e2e.sitl_run import next_instance
        self.workdir, self.board, self.kind = workdir, board, vehicle_kind
        self.instance = next_instance()
        self.gcs_port, self.api_port = free_udp_port(), free_udp_port()
        self.ground = Ground(self.gcs_port, self.instance + 1)
        self.rng = random.Random(seed)
        self.counts: Counter = Counter()          # (area, outcome) -> rounds
        self.offsets: dict[str, list[int]] = {a: [] for a in AREAS}
        self.gains: list = []
        self.mission_cap = 0

    def boot(self, fault_after_bytes: int | None):
        self.ground.drain()
        v = self.kind(self.workdir, self.board, self.instance, self.gcs_port, self.api_port, fault_after_bytes)
        self.ground.vehicle = v
        try:
            self.ground.heartbeat()
        except VehicleDied:
            raise RoundFailed(f"the vehicle died before its first heartbeat (exit {v.returncode}): "
                              f"{self.log_tail()}") from None
        return v

    def setup(self) -> None:
        """First boot (formats the image, stores the default gain table), then the A values."""
        ram = Eeprom(MemoryStorage(BOARDS[self.board].storage_bytes), self.board)
        self.mission_cap = EepromMissionStore(ram).capacity if ram.profile.missions_in_eeprom else 40
        v = self.boot(None)
        try:
            self.gains = decode_table(read_image(self.workdir, self.board).gains)   # the default design
            self.ground.save_params(self.fresh_value("params"))
            self.ground.upload_mission(self.fresh_value("mission"))
        finally:
            v.kill()

    def medium(self, area: str) -> str:
        return "dataman" if area == "mission" and not BOARDS[self.board].missions_in_eeprom else "eeprom"

    def fresh_value(self, area: str):
        """A value of `area` unlike any stored before, so every line of the write changes."""
        r = self.rng
        if area == "params":
            return param_values(r.uniform(0.05, 0.95))
        if area == "gains":
            return encode_table([dataclasses.replace(e, K=e.K * r.uniform(0.95, 1.05)) for e in self.gains])
        return mission(r.randint(1, self.mission_cap), r.uniform(0.0, 50.0))

    def round(self, area: str, first: str | None = None, *, whole: bool = False) -> str:
        """Write `area` with the power cut at a random byte of it (`whole`: just after its last
        byte, so it completes); with `first`, write that area whole (acknowledged) before it,
        on the same medium and budget, so the cut comes after an acknowledgement."""
        before = read_image(self.workdir, self.board)
        old, new = getattr(before, area), self.fresh_value(area)
        total = write_bytes(self.workdir, self.board, area, new)
        cut = total if whole else self.rng.randrange(total)
        first_new = None
        if first is not None:
            first_new = self.fresh_value(first)
            cut += write_bytes(self.workdir, self.board, first, first_new)
        elif not whole:
            self.offsets[area].append(cut)
        writes = {"params": self.ground.save_params, "mission": self.ground.upload_mission,
                  "gains": self.ground.upload_gains}
        v = self.boot(cut)
        acked, first_acked = False, False
        try:
            if first is not None:
                first_acked = writes[first](first_new)
            acked = writes[area](new)
        except VehicleDied:
            pass
        finally:
            died = v.poll()
            v.kill()
        if died is not None and died != -signal.SIGKILL:
            raise RoundFailed(f"the vehicle exited {died}, not by its SIGKILL: {self.log_tail()}")
        after = read_image(self.workdir, self.board)
        for other in (*AREAS, "signing"):
            if other not in (area, first) and not same(other, getattr(after, other), getattr(before, other)):
                raise RoundFailed(f"cut at byte {cut} of the {area} write changed the {other}")
        if first is not None:
            if not first_acked:
                raise RoundFailed(f"the {first} write before the cut was not acknowledged")
            if not same(first, getattr(after, first), first_new):
                raise RoundFailed(f"the {first} write was acknowledged, then lost to a cut in the {area} write")
            self.counts[("acked_kept", first)] += 1
        got = getattr(after, area)
        outcome = "new" if same(area, got, new) else "old" if same(area, got, old) else None
        if outcome is None:
            raise RoundFailed(f"cut at byte {cut} of {total}: the {area} is neither old nor new")
        if acked and outcome != "new":
            raise RoundFailed(f"cut at byte {cut}: the {area} write was acknowledged, then lost")
        kind = "killed" if died is not None else "completed"
        self.counts[(area, kind, outcome, "acked" if acked else "not acked")] += 1
        return kind

    def log_tail(self) -> str:
        try:
            return " | ".join((self.workdir / "vehicle.log").read_text().splitlines()[-5:])
        except OSError:
            return ""

    def final_boot_ok(self) -> bool:
        v = self.boot(None)
        v.kill()
        text = (self.workdir / "vehicle.log").read_text()
        return "corrupt in both copies" not in text and "EEPROM image rejected" not in text


def run(kills: int, *, boards=tuple(BOARDS), vehicle_kind=ForkedVehicle, seed: int = 1) -> dict:
    """At least `kills` kills inside a write, spread over boards and areas; the figures."""
    per = -(-kills // (len(boards) * len(AREAS)))
    report = {"kind": vehicle_kind.__name__, "boards": {}}
    t0 = time.monotonic()
    for board in boards:
        with tempfile.TemporaryDirectory(prefix=f"powercut-{board}-") as tmp:
            c = Campaign(Path(tmp), board, vehicle_kind, seed=seed)
            c.setup()
            done = Counter()
            rounds = 0
            while min(done[a] for a in AREAS) < per:
                area = min(AREAS, key=lambda a: done[a])
                rounds += 1
                if rounds % 8 == 0:                  # the boundary: a write that just fits completes
                    c.round(area, whole=True)
                    continue
                first = None
                if rounds % 4 == 0:                  # an acknowledged write, then the cut
                    first = next((a for a in AREAS if a != area and c.medium(a) == c.medium(area)), None)
                if c.round(area, first) == "killed":
                    done[area] += 1
                if rounds > 3 * per * len(AREAS) + 20:
                    raise RoundFailed("too few rounds landed inside a write")

            def count(area, pred):
                return sum(n for k, n in c.counts.items() if k[0] == area and pred(k))
            report["boards"][board] = {
                "areas": {a: {"kills": done[a],
                              "killed_old": count(a, lambda k: k[1:3] == ("killed", "old")),
                              "killed_new": count(a, lambda k: k[1:3] == ("killed", "new")),
                              "completed_acked_new": count(a, lambda k: k[1:] == ("completed", "new", "acked")),
                              # a write acknowledged, then the power cut in the next write
                              "acked_then_cut_kept": c.counts[("acked_kept", a)],
                              "cut_byte_min": min(c.offsets[a]), "cut_byte_max": max(c.offsets[a]),
                              "distinct_lines_cut": len({o // LINE_BYTES for o in c.offsets[a]})}
                          for a in AREAS},
                "rounds": rounds,
                "boots_clean": c.final_boot_ok()}
    report["kills"] = sum(x["kills"] for b in report["boards"].values() for x in b["areas"].values())
    report["wall_s"] = round(time.monotonic() - t0, 1)
    return report


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m tests.e2e.power_cuts", description=__doc__.split("\n")[0])
    p.add_argument("--kills", type=int, default=30, help="kills inside a write, forked vehicles")
    p.add_argument("--launched", type=int, default=0, help="kills of launched python -m firmware_py")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--json", action="store_true")
    args = p.parse_args(argv)
    reports = []
    try:
        if args.kills:
            reports.append(run(args.kills, seed=args.seed))
        if args.launched:
            reports.append(run(args.launched, vehicle_kind=LaunchedVehicle, seed=args.seed))
    except RoundFailed as exc:
        print(json.dumps({"failed": str(exc)}) if args.json else f"FAILED: {exc}")
        return 1
    print(json.dumps(reports) if args.json else json.dumps(reports, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
