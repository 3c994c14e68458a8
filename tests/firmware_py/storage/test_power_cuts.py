"""Power cut at every byte of a write, on layout 2 of every board: the gain table, the
parameters and the mission each reopen to exactly the old or exactly the new value, and the
ground station is told a write succeeded only once it is on the medium."""
import dataclasses

import pytest

from firmware_py.gcs.ftp import FtpServer
from firmware_py.gcs.services import GcsServices
from firmware_py.hal.storage import FileStorage, MemoryStorage, PowerCut
from firmware_py.storage.boards import BOARDS
from firmware_py.storage.eeprom import Eeprom
from firmware_py.storage.gain_file import GainTableFile
from firmware_py.storage.gains import encode_table, load_table, store_table
from firmware_py.storage.mission_store import DatamanStore, EepromMissionStore, dataman_bytes
from firmware_py.storage.param_table import INT32, TABLE
from firmware_py.storage.params import ParamStore
from quadsitl_common.mavftp import HEADER, MAX_DATA, PAYLOAD_LEN, Op
from quadsitl_common.mavlink_udp import mavlink as M, new_codec, parse_datagram
from tests.firmware_py.gcs.fakes import FakeClock, FakeCommander, FakeLink, FakeView
from tests.firmware_py.gcs.test_missions import Vehicle as MissionVehicle

from .helpers import (assert_same_table, boot_memory, hover_entry, mission, raise_power_cut,
                      seed_table)


def sweep(board, prepare, write, read, tmp_path=None):
    """Cut the power after 0, 1, 2, ... bytes of `write(eeprom)` on the image `prepare(eeprom)`
    left, until a write completes; return what `read(eeprom)` gave after each cut's reboot.

    Also checks that every reboot mounts the image as ours and that the areas `write` does
    not target keep their bytes. With `tmp_path` the image is a FileStorage file.
    """
    storage, ee, _ = boot_memory(board)
    prepare(ee)
    good = bytes(storage.durable)
    others = {name: ee.read_area(name) for name in ee.areas}
    results, cut = [], 0
    while True:
        if tmp_path is None:
            storage = MemoryStorage(BOARDS[board].storage_bytes, good, fault_after_bytes=cut,
                                    on_fault=raise_power_cut)
        else:
            path = tmp_path / f"cut{cut}.bin"
            path.write_bytes(good)
            storage = FileStorage(path, BOARDS[board].storage_bytes, fault_after_bytes=cut,
                                  on_fault=raise_power_cut)
        ee = Eeprom(storage, board)
        assert ee.mount(storage.set_aside).image == "ok"
        target = write.area
        try:
            write(ee)
            done = True
        except PowerCut:
            done = False
        after = storage.reboot() if tmp_path is None else FileStorage(path, BOARDS[board].storage_bytes)
        ee = Eeprom(after, board)
        report = ee.mount(after.set_aside)
        assert report.image == "ok" and not report.formatted, cut
        # Only the area being written may have lost its only copy (it had no old value).
        assert set(report.bad_areas) <= {target}, (cut, report.areas)
        for name, payload in others.items():
            if name != target:
                assert ee.read_area(name) == payload, (cut, name)
        results.append(read(ee))
        if done:
            return results
        cut += 1


def outcomes(results, old, new, same):
    """'old'/'new' per cut; fails on anything else."""
    seen = []
    for cut, got in enumerate(results):
        if same(got, new):
            seen.append("new")
        elif same(got, old):
            seen.append("old")
        else:
            pytest.fail(f"cut after {cut} bytes read back neither the old nor the new value")
    return seen


# -- gain table ----------------------------------------------------------------------------
def same_table(got, expected):
    if expected is None or got is None:
        return got is expected
    try:
        assert_same_table(got, expected)
    except AssertionError:
        return False
    return encode_table(got) == encode_table(expected)


def setup_all_areas(ee, gain_history):
    params = ParamStore(TABLE, ee)
    params.set("VEH_MASS", 0.7)
    params.save()
    if "mission" in ee.areas:
        EepromMissionStore(ee).save(mission(14))
    for table in gain_history:
        store_table(ee, table)


def writes(area):
    """Mark a write function with the area it writes (`sweep` checks the others)."""
    def mark(fn):
        fn.area = area
        return fn
    return mark


ONE_K_CHANGED = seed_table(1)
ONE_K_CHANGED[2] = dataclasses.replace(ONE_K_CHANGED[2], K=ONE_K_CHANGED[2].K + 1e-3)

GAIN_CASES = {
    # history already stored, new table
    "first table ever": ([], seed_table(0)),
    "into the erased copy": ([seed_table(1)], seed_table(0)),
    "over the older copy": ([seed_table(2), seed_table(1)], seed_table(0)),
    "one gain changed": ([seed_table(1), seed_table(1)], ONE_K_CHANGED),
    "shorter table": ([seed_table(2), seed_table(1)], [hover_entry()]),
    "longer table": ([seed_table(2), [hover_entry()]], seed_table(0)),
}


@pytest.mark.parametrize("board", list(BOARDS))
@pytest.mark.parametrize("case", list(GAIN_CASES))
def test_a_gain_table_write_cut_at_any_byte_loads_the_old_or_the_new_table(board, case):
    history, new = GAIN_CASES[case]
    old = history[-1] if history else None

    @writes("gains")
    def write(ee):
        store_table(ee, new)

    results = sweep(board, lambda ee: setup_all_areas(ee, history), write, load_table)
    seen = outcomes(results, old, new, same_table)
    assert seen[0] == "old" and seen[-1] == "new"
    # The switch is atomic: once the new table is readable, it stays so.
    assert seen == ["old"] * seen.index("new") + ["new"] * (len(seen) - seen.index("new"))
    assert len(results) > 64             # the sweep covered more than the slot header line


def test_a_seed_table_write_cut_at_any_byte_of_an_eeprom_file(tmp_path):
    history, new = GAIN_CASES["over the older copy"]

    @writes("gains")
    def write(ee):
        store_table(ee, new)

    results = sweep("mega2560", lambda ee: setup_all_areas(ee, history), write, load_table,
                    tmp_path)
    seen = outcomes(results, history[-1], new, same_table)
    assert len(results) == 17 * 64 + 1 and seen[0] == "old" and seen[-1] == "new"


# -- parameters ----------------------------------------------------------------------------
CHANGEABLE = [p for p in TABLE if p.min != p.max]


def param_sets(board, rows, k):
    """k sets of canonical values of every row in `rows`, none at its default, each set
    different from the others in every row where the range allows it."""
    params = ParamStore(TABLE, boot_memory(board)[1])
    sets = []
    for j in range(k):
        for p in rows:
            fraction = 0.2 + 0.25 * j
            candidates = [p.min + (p.max - p.min) * fraction, p.max, p.min]
            if p.type == INT32:
                candidates = [int(round(c)) for c in candidates]
            for c in candidates:
                assert params.set(p.name, c)[0], p.name
                if not params.is_default(p.name):
                    break
            assert not params.is_default(p.name), p.name
        sets.append({p.name: params.get(p.name) for p in rows})
    return sets


@pytest.mark.parametrize("board, records", [("mega2560", 43), ("pixhawk", len(CHANGEABLE))])
@pytest.mark.parametrize("history", [0, 1, 2])
def test_a_full_parameter_save_cut_at_any_byte_reopens_to_the_old_or_the_new_set(
        board, records, history):
    rows = CHANGEABLE[:records]
    new, *older = param_sets(board, rows, 3)
    defaults = ParamStore(TABLE, boot_memory(board)[1])
    old = older[history - 1] if history else {p.name: defaults.get(p.name) for p in rows}
    assert old != new

    @writes("params")
    def write(ee, values=new):
        params = ParamStore(TABLE, ee)
        for name, value in values.items():
            assert params.set(name, value)[0], name
        params.save()

    def prepare(ee):
        if "mission" in ee.areas:
            EepromMissionStore(ee).save(mission(14))
        store_table(ee, seed_table())
        for values in older[:history]:                 # the last one written is `old`
            write(ee, values)

    def read(ee):
        params = ParamStore(TABLE, ee)
        report = params.load()
        assert not report.rejected and not report.unknown_keys
        return {p.name: params.get(p.name) for p in rows}

    results = sweep(board, prepare, write, read)
    seen = outcomes(results, old, new, lambda a, b: a == b)
    assert seen[0] == "old" and seen[-1] == "new"
    lines = -(-(16 + 2 + 7 * records) // 64)               # slot header, count, records
    assert 64 < len(results) <= lines * 64 + 1


# -- mission -------------------------------------------------------------------------------
def same_mission(a, b):
    return len(a) == len(b) and all(x.same_as(y) for x, y in zip(a, b))


@pytest.mark.parametrize("history, new", [
    ([], mission(14)),                  # layout 3: the mega2560 holds 15 items
    ([mission(15, lat0=10.0)], mission(14)),
    ([mission(3), mission(15, lat0=10.0)], mission(14)),
    ([mission(14, lat0=10.0), mission(14)], mission(15, lat0=20.0)),
    ([mission(14, lat0=10.0), mission(14)], mission(1, lat0=20.0)),
])
def test_a_mega2560_mission_save_cut_at_any_byte_reopens_to_the_old_or_the_new_mission(
        history, new):
    old = history[-1] if history else ()

    def prepare(ee):
        params = ParamStore(TABLE, ee)
        params.set("VEH_MASS", 0.7)
        params.save()
        store_table(ee, seed_table())
        for items in history:
            EepromMissionStore(ee).save(items)

    @writes("mission")
    def write(ee):
        EepromMissionStore(ee).save(new)

    def read(ee):
        report = EepromMissionStore(ee).load()
        assert report.status in ("ok", "recovered", "empty", "corrupt"), report
        return report.items

    results = sweep("mega2560", prepare, write, read)
    seen = outcomes(results, old, new, same_mission)
    assert seen[0] == "old" and seen[-1] == "new"


def test_a_dataman_mission_save_cut_at_every_byte_reopens_to_the_old_or_the_new_mission():
    old, new = mission(10), mission(12, lat0=20.0)
    storage = MemoryStorage(dataman_bytes())
    DatamanStore(storage).save(old)
    good = bytes(storage.durable)
    seen, cut = [], 0
    while True:
        storage = MemoryStorage(dataman_bytes(), good, fault_after_bytes=cut,
                                on_fault=raise_power_cut)
        try:
            DatamanStore(storage).save(new)
            done = True
        except PowerCut:
            done = False
        items = DatamanStore(storage.reboot()).load().items
        seen.append(outcomes([items], old, new, same_mission)[0])
        if done:
            break
        cut += 1
    assert len(seen) == 7 * 64 + 1 and seen[0] == "old" and seen[-1] == "new"


# -- what the ground station is told ---------------------------------------------------------------
# The vehicle acknowledges a mission (MISSION_ACK ACCEPTED), a gain table (MAVFTP TerminateSession
# ACK) and a parameter save (PREFLIGHT_STORAGE COMMAND_ACK ACCEPTED) only once the write is on the
# medium: a cut at any byte before the end sends no acceptance, and an acceptance always finds the
# new content after the reboot. (A PARAM_SET's PARAM_VALUE echo, as in PX4, is the value in force,
# not a promise it is stored: the 1 Hz param_save task or PREFLIGHT_STORAGE stores it.)


def ack_sweep(good: bytes, size: int, attempt):
    """`attempt(storage)` on `good` with the power cut after 0, 1, ... bytes until one completes:
    [(acknowledged, storage after the reboot)] per cut."""
    results, cut = [], 0
    while True:
        fired = []

        def power_cut():
            fired.append(cut)
            raise_power_cut()
        storage = MemoryStorage(size, good, fault_after_bytes=cut, on_fault=power_cut)
        acked = attempt(storage)
        results.append((acked, storage.reboot()))
        if not fired:                         # the write fitted the budget: the sweep is over
            return results
        cut += 1


def assert_acked_only_when_stored(results, holds_new):
    *cut_short, (acked_last, after_last) = results
    assert len(cut_short) > 64
    for cut, (acked, after) in enumerate(cut_short):
        assert not acked, f"acknowledged with the power cut after {cut} bytes"
    assert acked_last and holds_new(after_last)


@pytest.mark.parametrize("board", list(BOARDS))
def test_a_mission_upload_is_accepted_only_once_it_is_stored(board):
    new = mission(12, lat0=-15.79)
    storage, ee, _ = boot_memory(board)
    if ee.profile.missions_in_eeprom:
        EepromMissionStore(ee).save(mission(3))
        good, size = bytes(storage.durable), storage.size
    else:
        dm = MemoryStorage(dataman_bytes(50))
        DatamanStore(dm, capacity=50).save(mission(3))
        good, size = bytes(dm.durable), dm.size

    def store_on(s):
        if ee.profile.missions_in_eeprom:
            return EepromMissionStore(Eeprom(s, board))
        return DatamanStore(s, capacity=50)

    def attempt(s):
        v = MissionVehicle(store_on(s))
        c = v.client
        out = v.exchange(c.mission_count_encode(1, 1, len(new), M.MAV_MISSION_TYPE_MISSION))
        for _ in range(4 * len(new)):
            for m in out:
                if m.get_type() == "MISSION_ACK":
                    return m.type == M.MAV_MISSION_ACCEPTED
                if m.get_type() == "MISSION_REQUEST_INT":
                    it = new[m.seq]
                    v.send(c.mission_item_int_encode(1, 1, it.seq, it.frame, it.command, 0, 1, *it.params,
                                                     it.x_wire, it.y_wire, it.z, 0))
            out = v.tick()
        return False                          # the vehicle went quiet: the cut stopped the store

    results = ack_sweep(good, size, attempt)
    assert_acked_only_when_stored(results, lambda after: same_mission(store_on(after).load().items, new))


@pytest.mark.parametrize("board", list(BOARDS))
def test_a_gain_table_upload_is_acknowledged_only_once_it_is_stored(board):
    storage, ee, _ = boot_memory(board)
    store_table(ee, seed_table(1))
    new = encode_table(seed_table(0))

    def attempt(s):
        f = GainTableFile(Eeprom(s, board), validate=lambda entries: None, is_armed=lambda: False,
                          on_installed=lambda entries: None)
        server, seq = FtpServer([f]), 0

        def request(opcode, data=b"", session=0, offset=0):
            nonlocal seq
            seq += 1
            reply = server.handle((HEADER.pack(seq, session, opcode, len(data), 0, 0, 0, offset) + data)
                                  .ljust(PAYLOAD_LEN, b"\0"), now_us=seq)
            return HEADER.unpack_from(reply.replies[0])
        session = request(Op.CREATE_FILE, b"/gains.bin")[1]
        for off in range(0, len(new), MAX_DATA):
            assert request(Op.WRITE_FILE, new[off:off + MAX_DATA], session, off)[2] == Op.ACK
        return request(Op.TERMINATE_SESSION, b"", session)[2] == Op.ACK

    results = ack_sweep(bytes(storage.durable), storage.size, attempt)
    assert_acked_only_when_stored(results, lambda after: Eeprom(after, board).read_area("gains") == new)


@pytest.mark.parametrize("board", list(BOARDS))
def test_a_parameter_save_command_is_accepted_only_once_it_is_stored(board):
    storage, ee, _ = boot_memory(board)
    store_table(ee, seed_table(1))
    rows = CHANGEABLE[:12]
    (new,) = param_sets(board, rows, 1)

    def attempt(s):
        params = ParamStore(TABLE, Eeprom(s, board))
        params.load()
        link, clock = FakeLink(), FakeClock()
        gcs = GcsServices([link], system_id=1, params=params, commander=FakeCommander(), view=FakeView(),
                          clock=clock)
        gcs.links[0].intervals_us = {}
        codec = new_codec(255, 190)
        echoes = 0
        for name, value in new.items():
            link.inbox.append(codec.param_set_encode(1, 1, name.encode(), float(value),
                                                     M.MAV_PARAM_TYPE_REAL32).pack(codec))
        link.inbox.append(codec.command_long_encode(1, 1, M.MAV_CMD_PREFLIGHT_STORAGE, 0,
                                                    1, 0, 0, 0, 0, 0, 0).pack(codec))
        rx = new_codec(255, 190)
        for _ in range(40):                   # 4 s: the mega2560's deferred ACK comes after the write
            clock.t_us += 100_000
            link.sent.clear()
            gcs.update()
            for m in (m for d in link.sent for m in parse_datagram(rx, d)[0]):
                echoes += m.get_type() == "PARAM_VALUE"
                if m.get_type() == "COMMAND_ACK" and m.result != M.MAV_RESULT_IN_PROGRESS:
                    assert echoes >= len(new)     # every set was echoed before, stored or not
                    return m.result == M.MAV_RESULT_ACCEPTED
        assert echoes >= len(new)
        return False

    def holds_new(after):
        params = ParamStore(TABLE, Eeprom(after, board))
        params.load()
        return {name: params.get(name) for name in new} == new

    results = ack_sweep(bytes(storage.durable), storage.size, attempt)
    assert_acked_only_when_stored(results, holds_new)
