"""The MAVFTP client (gcs_tools/ftp_client.py) against the firmware's own services and FTP
server, joined by an in-memory link that can lose messages either way. No sockets, no wall
clock: the client's clock is a fake that moves only while it waits for nothing."""
import random
from collections import deque

import pytest

from quadsitl_common.mavftp import HEADER, Err, Op
from firmware_py.gcs.services import GcsServices
from gcs_tools import ftp_client as fc
from gcs_tools.link import Link
from quadsitl_common.mavlink_udp import mavlink, new_codec, parse_datagram
from tests.firmware_py.gcs.fakes import Bench, quiet_home

TABLE = bytes(range(256)) * 4 + b"tail"        # 1028 bytes: not a multiple of 239


class File:
    def __init__(self, path, data=b"", writable=True, refuse=None):
        self.path, self.data, self.writable, self.refuse = path, data, writable, refuse
        self.commits = []

    def read(self):
        return self.data

    def commit(self, data):
        self.commits.append(bytes(data))
        why = self.refuse(data) if self.refuse else None
        if why is None:
            self.data = bytes(data)
        return why


class FakeTime:
    def __init__(self):
        self.t = 1000.0

    def monotonic(self):
        return self.t

    def sleep(self, s):
        self.t += s


class Master:
    """A pymavlink-like connection (mav, recv_match, target ids) whose far end is GcsServices
    with an FTP server; ``drop_up(n, msg)`` / ``drop_down(n, msg)`` lose the n-th message."""

    target_system, target_component = 1, 1

    def __init__(self, clock, *files, drop_up=None, drop_down=None, silent=False, **server_kw):
        self.clock = clock
        self.bench = Bench()
        self.vehicle = GcsServices(self.bench.links, system_id=1, params=self.bench.params,
                                   commander=self.bench.commander, view=self.bench.view,
                                   clock=self.bench.clock, files=files)
        if server_kw:
            self.vehicle.probes.ftp = type(self.vehicle.probes.ftp)(files, **server_kw)
        for ls in self.vehicle.links:
            ls.intervals_us = {}
        quiet_home(self.vehicle)
        self.mav = mavlink.MAVLink(self, srcSystem=255, srcComponent=190)
        self.rx, self.up_parser = new_codec(255, 190), new_codec(1, 1)
        self.inbox = deque()
        self.drop_up, self.drop_down, self.silent = drop_up, drop_down, silent
        self.n_up = self.n_down = 0
        self.requests = []

    @property
    def server(self):
        return self.vehicle.probes.ftp

    def write(self, buf):                   # what pymavlink's MAVLink.send calls
        self.n_up += 1
        (msg,), _ = parse_datagram(self.up_parser, bytes(buf))
        self.requests.append(msg)
        if self.silent or (self.drop_up and self.drop_up(self.n_up, msg)):
            return
        self.bench.links[0].inbox.append(bytes(buf))
        self.bench.clock.t_us += 2500
        self.vehicle.update()
        for d in self.bench.links[0].sent:
            for m in parse_datagram(self.rx, d)[0]:
                self.n_down += 1
                if not (self.drop_down and self.drop_down(self.n_down, m)):
                    self.inbox.append(m)
        self.bench.links[0].sent.clear()

    def recv_match(self, type=None, blocking=False, timeout=None):
        while self.inbox:
            m = self.inbox.popleft()
            if type is None or m.get_type() in type:
                return m
        self.clock.t += timeout or 0.0      # nothing came: the wait took its time
        return None

    def sent_ops(self):
        return [bytes(m.payload)[3] for m in self.requests if m.get_type() == "FILE_TRANSFER_PROTOCOL"]


@pytest.fixture
def clock(monkeypatch):
    t = FakeTime()
    monkeypatch.setattr(fc, "time", t)
    return t


def lossy(rate, seed):
    rng = random.Random(seed)
    return lambda n, msg: rng.random() < rate


def refuse_garbage(data):
    return None if data.startswith(b"GT") else \
        "gain table refused: gain table CRC mismatch (corrupt or truncated), the stored table is kept"


# -------------------------------------------------------------------------------------------- reading
@pytest.mark.parametrize("burst", [True, False])
def test_read_file_gets_every_byte_and_closes_the_session(clock, burst):
    m = Master(clock, File("/gains.bin", TABLE))
    assert fc.read_file(m, "/gains.bin", burst=burst) == TABLE
    assert m.server.session is None
    ops = m.sent_ops()
    assert ops[0] == Op.OPEN_FILE_RO and ops[-1] == Op.TERMINATE_SESSION
    assert (Op.BURST_READ_FILE if burst else Op.READ_FILE) in ops


@pytest.mark.parametrize("size", [0, 1, 239, 478, 3000])
def test_read_file_sizes_at_chunk_edges(clock, size):
    data = bytes(random.Random(size).randrange(256) for _ in range(size))
    m = Master(clock, File("/gains.bin", data))
    assert fc.read_file(m, "/gains.bin") == data
    assert fc.read_file(m, "/gains.bin", burst=False) == data


@pytest.mark.parametrize("seed", range(6))
def test_read_file_over_a_link_losing_a_quarter_each_way(clock, seed):
    m = Master(clock, File("/gains.bin", TABLE * 3), drop_up=lossy(0.25, seed), drop_down=lossy(0.25, seed + 100))
    assert fc.read_file(m, "/gains.bin", timeout_s=60) == TABLE * 3
    assert fc.read_file(m, "/gains.bin", timeout_s=60, burst=False) == TABLE * 3


def test_a_lost_open_ack_is_answered_from_memory_not_no_sessions(clock):
    m = Master(clock, File("/gains.bin", TABLE), drop_down=lambda n, msg: n == 1)
    assert fc.read_file(m, "/gains.bin") == TABLE
    opens = [r for r in m.requests if bytes(r.payload)[3] == Op.OPEN_FILE_RO]
    assert len(opens) == 2 and bytes(opens[0].payload)[:2] == bytes(opens[1].payload)[:2]   # same seq


def test_reading_a_missing_file_is_file_not_found(clock):
    m = Master(clock, File("/gains.bin", TABLE))
    with pytest.raises(fc.FtpError) as e:
        fc.read_file(m, "@PARAM/param.pck")
    assert e.value.code == Err.FILE_NOT_FOUND and e.value.code_name == "FileNotFound"
    assert str(e.value) == "cannot open @PARAM/param.pck: FileNotFound"


def test_a_busy_session_is_waited_for_then_reported(clock):
    m = Master(clock, File("/gains.bin", TABLE))
    m.server.handle(HEADER.pack(1, 7, Op.OPEN_FILE_RO, 10, 0, 0, 0, 0) + b"/gains.bin", client=(254, 190))
    assert m.server.session is not None                     # someone else holds the one session
    with pytest.raises(fc.FtpError) as e:
        fc.read_file(m, "/gains.bin", timeout_s=3)
    assert e.value.code == Err.NO_SESSIONS_AVAILABLE
    assert sum(1 for op in m.sent_ops() if op == Op.OPEN_FILE_RO) > 2


def test_a_silent_vehicle_times_out_with_a_clear_message(clock):
    m = Master(clock, File("/gains.bin", TABLE), silent=True)
    with pytest.raises(fc.FtpError) as e:
        fc.read_file(m, "/gains.bin", timeout_s=2)
    assert e.value.code is None and "no answer to OpenFileRO within 2 s" in str(e.value)
    assert len(m.requests) == 4                             # every 0.5 s, the same request


def test_a_link_object_is_taken_as_master(clock):
    m = Master(clock, File("/gains.bin", TABLE))
    assert fc.read_file(Link(m, target_system=1), "/gains.bin") == TABLE


def test_bad_remote_paths_are_refused_before_sending(clock):
    m = Master(clock, File("/gains.bin", TABLE))
    for path in ("", "a\0b", "x" * 239, "gäins.bin"):
        with pytest.raises(fc.FtpError):
            fc.read_file(m, path)
    assert m.requests == []


# -------------------------------------------------------------------------------------------- writing
def test_write_file_commits_once_the_whole_data(clock):
    f = File("/gains.bin", TABLE, refuse=refuse_garbage)
    m = Master(clock, f)
    new = b"GT" + bytes(range(250)) * 4
    fc.write_file(m, "/gains.bin", new)
    assert f.commits == [new] and f.data == new and m.server.session is None
    assert fc.read_file(m, "/gains.bin") == new


@pytest.mark.parametrize("seed", range(6))
def test_write_file_over_a_lossy_link_never_commits_twice(clock, seed):
    f = File("/gains.bin", TABLE, refuse=refuse_garbage)
    m = Master(clock, f, drop_up=lossy(0.25, seed), drop_down=lossy(0.25, seed + 50))
    new = b"GT" + bytes(random.Random(seed).randrange(256) for _ in range(900))
    fc.write_file(m, "/gains.bin", new, timeout_s=60)
    assert f.commits == [new]


def test_a_lost_terminate_ack_is_answered_from_memory(clock):
    f = File("/gains.bin", TABLE)
    lost = []

    def first_terminate_reply(n, msg):
        if msg.get_type() == "FILE_TRANSFER_PROTOCOL" and bytes(msg.payload)[5] == Op.TERMINATE_SESSION and not lost:
            lost.append(msg)
            return True
        return False
    m = Master(clock, f, drop_down=first_terminate_reply)
    fc.write_file(m, "/gains.bin", b"GT new table")
    assert f.commits == [b"GT new table"]
    assert m.sent_ops().count(Op.TERMINATE_SESSION) == 2


def test_a_refused_upload_raises_with_the_vehicles_reason(clock):
    f = File("/gains.bin", TABLE, refuse=refuse_garbage)
    m = Master(clock, f)
    with pytest.raises(fc.FtpError) as e:
        fc.write_file(m, "/gains.bin", b"garbage")
    reason = "gain table refused: gain table CRC mismatch (corrupt or truncated), the stored table is kept"
    assert str(e.value) == f"vehicle refused /gains.bin: {reason}"         # a long text, joined from chunks
    assert (e.value.code, e.value.reason, e.value.path) == (Err.FAIL, reason, "/gains.bin")
    assert f.data == TABLE
    assert fc.read_file(m, "/gains.bin") == TABLE


def test_a_refusal_without_a_statustext_names_the_nak(clock):
    f = File("/gains.bin", TABLE, refuse=refuse_garbage)
    m = Master(clock, f, drop_down=lambda n, msg: msg.get_type() == "STATUSTEXT")
    with pytest.raises(fc.FtpError) as e:
        fc.write_file(m, "/gains.bin", b"garbage")
    assert str(e.value) == "vehicle refused /gains.bin: Fail"


def test_a_write_that_fails_midway_is_dropped_not_committed(clock):
    f = File("/gains.bin", TABLE)
    m = Master(clock, f, max_write_bytes=500)
    with pytest.raises(fc.FtpError) as e:
        fc.write_file(m, "/gains.bin", b"GT" + bytes(998))
    assert e.value.code == Err.FAIL_ERRNO and "errno 27" in str(e.value)
    assert m.sent_ops()[-1] == Op.RESET_SESSIONS and Op.TERMINATE_SESSION not in m.sent_ops()
    assert f.commits == [] and m.server.session is None


def test_writing_a_read_only_file_is_refused_at_create(clock):
    m = Master(clock, File("/version.txt", b"v", writable=False))
    with pytest.raises(fc.FtpError) as e:
        fc.write_file(m, "/version.txt", b"x")
    assert str(e.value) == "cannot write /version.txt: FailErrno (errno 30: Read-only file system)"


# -------------------------------------------------------------------------------------------- list, crc
def test_list_dir_and_crc32(clock):
    m = Master(clock, File("/gains.bin", TABLE), File("/etc/version.txt", b"quadsitl\n", writable=False))
    assert fc.list_dir(m, "/") == [fc.DirEntry("etc", True), fc.DirEntry("gains.bin", False, len(TABLE))]
    assert fc.list_dir(m, "/etc") == [fc.DirEntry("version.txt", False, 9)]
    assert fc.crc32(m, "/gains.bin") == fc.local_crc32(TABLE)
    with pytest.raises(fc.FtpError) as e:
        fc.list_dir(m, "/logs")
    assert e.value.code == Err.FILE_NOT_FOUND
    with pytest.raises(fc.FtpError) as e:
        fc.crc32(m, "/nope.bin")
    assert str(e.value) == "no CRC32 of /nope.bin: FileNotFound"


def test_list_dir_pages_a_long_directory(clock):
    files = [File(f"/logs/log_{i:03d}_with_a_long_name.ulg", bytes(i)) for i in range(30)]
    m = Master(clock, *files, drop_down=lossy(0.2, 3))
    got = fc.list_dir(m, "/logs", timeout_s=60)
    assert [e.name for e in got] == [f"log_{i:03d}_with_a_long_name.ulg" for i in range(30)]
    assert [e.size for e in got] == list(range(30))
