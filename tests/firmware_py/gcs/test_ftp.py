"""The MAVFTP server (firmware_py/gcs/ftp.py) on fake VirtualFiles: every opcode, every NAK it
gives, repeats, the one session, the bounded write buffer, paths, PX4's CRC32, random input;
then the real gain-table file behind it, and the services sending the replies and reasons."""
import errno
import random
import struct
import zlib

import pytest

from firmware_py.gcs.ftp import SEVERITY_INFO, SEVERITY_WARNING, FtpServer
from quadsitl_common.mavftp import HEADER, MAX_DATA, PAYLOAD_LEN, Err, Op, crc32
from firmware_py.gcs.services import GcsServices
from quadsitl_common.mavlink_udp import mavlink as M
from tests.firmware_py.gcs.fakes import Bench, of_type, param_store, quiet_home

GCS = (255, 190)
TABLE = bytes(range(256)) * 4          # 1024 bytes


class FakeFile:
    """A VirtualFile: ``refuse(data)`` may give a reason, ``explode`` makes commit raise."""

    def __init__(self, path, data=b"", writable=True, refuse=None, explode=False):
        self.path, self.data, self.writable = path, data, writable
        self.refuse, self.explode = refuse, explode
        self.commits = []

    def read(self):
        return self.data

    def commit(self, data):
        self.commits.append(bytes(data))
        if self.explode:
            raise OSError("EEPROM write failed")
        why = self.refuse(data) if self.refuse else None
        if why is None:
            self.data = bytes(data)
        return why


def refuse_garbage(data):
    return None if data.startswith(b"GT") else "gain table refused: not a gain table"


class Ftp:
    """A server with /gains.bin (writable), /etc/extras/version.txt (read-only) and a client."""

    def __init__(self, **kw):
        self.gains = FakeFile("/gains.bin", TABLE, refuse=kw.pop("refuse", None))
        self.version = FakeFile("/etc/extras/version.txt", b"quadsitl 0.4.0\n", writable=False)
        self.server = FtpServer({"/gains.bin": self.gains, "/etc/extras/version.txt": self.version}, **kw)
        self.seq = 100
        self.client = GCS
        self.now_us = 0
        self.last = None

    def raw(self, payload, client=None):
        self.last = self.server.handle(payload, client=client or self.client, now_us=self.now_us)
        return self.last

    def send(self, op, data=b"", *, session=0, offset=0, size=None, seq=None):
        """One request; the decoded replies as (header tuple, data)."""
        if seq is None:
            self.seq += 1
            seq = self.seq
        payload = HEADER.pack(seq, session, op, len(data) if size is None else size, 0, 0, 0, offset) + data
        result = self.raw(payload.ljust(PAYLOAD_LEN, b"\0"))
        return [decode(r) for r in result.replies]

    def one(self, *a, **kw):
        (r,) = self.send(*a, **kw)
        return r


def decode(reply):
    assert len(reply) == PAYLOAD_LEN
    h = HEADER.unpack_from(reply)
    return h, reply[HEADER.size:HEADER.size + h[3]]


def acked(r, op):
    (seq, session, opcode, size, req_opcode, burst, pad, offset), data = r
    assert (opcode, req_opcode) == (Op.ACK, op), r
    return data


def nak(r):
    (seq, session, opcode, size, req_opcode, burst, pad, offset), data = r
    assert opcode == Op.NAK, r
    return tuple(data)


def u32(data):
    return struct.unpack("<I", data)[0]


@pytest.fixture
def f():
    return Ftp()


# ---------------------------------------------------------------------------------------- reply form
def test_reply_is_seq_plus_one_with_session_offset_and_request_opcode(f):
    (seq, session, opcode, size, req_opcode, burst, pad, offset), data = f.one(Op.OPEN_FILE_RO, b"/gains.bin",
                                                                               session=7, seq=41, offset=5)
    assert (seq, session, opcode, size, req_opcode, burst, pad, offset) == (42, 7, Op.ACK, 4, Op.OPEN_FILE_RO, 0, 0, 5)
    assert u32(data) == len(TABLE)                      # OpenFileRO ACK: the file size, uint32


def test_seq_wraps_at_16_bits(f):
    (h, _), = f.send(Op.NONE, seq=65535)
    assert h[0] == 0 and h[2] == Op.ACK


def test_nak_failerrno_carries_the_errno_and_others_one_byte(f):
    assert nak(f.one(Op.REMOVE_FILE, b"/gains.bin")) == (Err.FAIL_ERRNO, errno.EROFS)
    assert nak(f.one(Op.OPEN_FILE_RO, b"/nope")) == (Err.FILE_NOT_FOUND,)


# ---------------------------------------------------------------------------------------- reading
def test_open_read_terminate(f):
    acked(f.one(Op.OPEN_FILE_RO, b"/gains.bin", session=3), Op.OPEN_FILE_RO)
    r = f.one(Op.READ_FILE, session=3, offset=0, size=MAX_DATA)
    assert acked(r, Op.READ_FILE) == TABLE[:MAX_DATA] and r[0][7] == 0
    r = f.one(Op.READ_FILE, session=3, offset=1000, size=MAX_DATA)
    assert acked(r, Op.READ_FILE) == TABLE[1000:] and r[0][7] == 1000
    assert acked(f.one(Op.READ_FILE, session=3, offset=10, size=7), Op.READ_FILE) == TABLE[10:17]   # size honoured
    assert acked(f.one(Op.READ_FILE, session=3, offset=10, size=0), Op.READ_FILE) == TABLE[10:10 + MAX_DATA]
    assert nak(f.one(Op.READ_FILE, session=3, offset=len(TABLE))) == (Err.EOF,)
    assert nak(f.one(Op.READ_FILE, session=3, offset=2**32 - 1)) == (Err.EOF,)
    assert acked(f.one(Op.TERMINATE_SESSION, session=3), Op.TERMINATE_SESSION) == b""
    assert f.server.session is None
    assert nak(f.one(Op.READ_FILE, session=3)) == (Err.INVALID_SESSION,)


def test_burst_read_of_1_kb_is_five_replies_the_last_burst_complete(f):
    acked(f.one(Op.OPEN_FILE_RO, b"/gains.bin"), Op.OPEN_FILE_RO)
    replies = f.send(Op.BURST_READ_FILE, size=MAX_DATA, seq=500)
    assert [h[0] for h, _ in replies] == [501, 502, 503, 504, 505]
    assert [h[7] for h, _ in replies] == [0, 239, 478, 717, 956]
    assert [h[5] for h, _ in replies] == [0, 0, 0, 0, 1]
    assert all(h[2] == Op.ACK and h[4] == Op.BURST_READ_FILE for h, _ in replies)
    assert b"".join(d for _, d in replies) == TABLE
    assert nak(f.one(Op.BURST_READ_FILE, offset=len(TABLE))) == (Err.EOF,)    # MAVProxy asks again at the end


def test_burst_honours_chunk_size_and_is_bounded():
    f = Ftp(burst_chunks=4)
    f.gains.data = bytes(5000)
    f.one(Op.OPEN_FILE_RO, b"/gains.bin")
    replies = f.send(Op.BURST_READ_FILE, size=100, offset=50)
    assert [(h[7], h[3], h[5]) for h, _ in replies] == [(50, 100, 0), (150, 100, 0), (250, 100, 0), (350, 100, 1)]
    replies = f.send(Op.BURST_READ_FILE, size=0, offset=4900)            # 0: 239 bytes, as PX4
    assert [(h[7], h[3], h[5]) for h, _ in replies] == [(4900, 100, 1)]


def test_read_session_sees_the_content_of_its_open(f):
    f.one(Op.OPEN_FILE_RO, b"/gains.bin")
    f.gains.data = b"replaced meanwhile"
    assert acked(f.one(Op.READ_FILE, size=4), Op.READ_FILE) == TABLE[:4]


def test_read_in_a_write_session_is_ebadf_and_write_in_a_read_session_too(f):
    f.one(Op.OPEN_FILE_RO, b"/gains.bin")
    assert nak(f.one(Op.WRITE_FILE, b"xx")) == (Err.FAIL_ERRNO, errno.EBADF)
    f.one(Op.TERMINATE_SESSION)
    f.one(Op.OPEN_FILE_WO, b"/gains.bin")
    assert nak(f.one(Op.READ_FILE)) == (Err.FAIL_ERRNO, errno.EBADF)
    assert nak(f.one(Op.BURST_READ_FILE)) == (Err.FAIL_ERRNO, errno.EBADF)


def test_calc_crc32_is_px4s_and_needs_no_session(f):
    assert u32(acked(f.one(Op.CALC_FILE_CRC32, b"/gains.bin"), Op.CALC_FILE_CRC32)) == crc32(TABLE)
    assert nak(f.one(Op.CALC_FILE_CRC32, b"/nope.bin")) == (Err.FILE_NOT_FOUND,)
    assert nak(f.one(Op.CALC_FILE_CRC32, b"/etc")) == (Err.FAIL_ERRNO, errno.EISDIR)


def crc32part(data, crc=0):
    """NuttX crc32part (PX4's lib): reflected 0xEDB88320, bit by bit, no inversions."""
    for b in data:
        crc ^= b
        for _ in range(8):
            crc = (crc >> 1) ^ (0xEDB88320 if crc & 1 else 0)
    return crc


def test_crc32_is_nuttx_crc32part_from_zero_not_zlib():
    assert crc32(b"123456789") == crc32part(b"123456789") == 0x2DFD2D88
    assert crc32(b"123456789") != zlib.crc32(b"123456789")
    rng = random.Random(5)
    for n in (0, 1, 239, 1000):
        data = bytes(rng.randrange(256) for _ in range(n))
        assert crc32(data) == crc32part(data)


def test_crc32_matches_mavproxys_crclocal(tmp_path):
    ftp = pytest.importorskip("MAVProxy.modules.mavproxy_ftp")
    path = tmp_path / "gains.bin"
    path.write_bytes(TABLE)
    assert ftp.FTPWorker.local_file_crc(None, str(path)) == crc32(TABLE)


# ---------------------------------------------------------------------------------------- listing
def test_list_root_entries_as_px4(f):
    data = acked(f.one(Op.LIST_DIRECTORY, b"/"), Op.LIST_DIRECTORY)
    assert data == b"Detc\0Fgains.bin\t1024\0"
    assert nak(f.one(Op.LIST_DIRECTORY, b"/", offset=2)) == (Err.EOF,)
    assert acked(f.one(Op.LIST_DIRECTORY, b"/", offset=1), Op.LIST_DIRECTORY) == b"Fgains.bin\t1024\0"
    assert acked(f.one(Op.LIST_DIRECTORY, b"/etc/extras/"), Op.LIST_DIRECTORY) == b"Fversion.txt\t15\0"
    assert nak(f.one(Op.LIST_DIRECTORY, b"/gains.bin")) == (Err.FILE_NOT_FOUND,)     # PX4: opendir failed
    assert nak(f.one(Op.LIST_DIRECTORY, b"@PARAM/param.pck")) == (Err.FILE_NOT_FOUND,)


def test_list_pages_by_offset_within_239_bytes():
    files = {f"/logs/log_{i:03d}_with_a_long_name.ulg": FakeFile("", bytes(i)) for i in range(40)}
    server = FtpServer(files)
    names, offset = [], 0
    while True:
        (h, data), = map(decode, server.handle(HEADER.pack(offset, 0, Op.LIST_DIRECTORY, 5, 0, 0, 0, offset)
                                               + b"/logs").replies)
        if h[2] == Op.NAK:
            assert data == bytes([Err.EOF])
            break
        assert len(data) <= MAX_DATA
        entries = data.split(b"\0")[:-1]
        names += entries
        offset += len(entries)
    assert len(names) == 40 and names[7] == b"Flog_007_with_a_long_name.ulg\t7"


def test_empty_directory_is_eof_not_an_empty_ack():
    server = FtpServer({})
    (h, data), = map(decode, server.handle(HEADER.pack(1, 0, Op.LIST_DIRECTORY, 1, 0, 0, 0, 0) + b"/").replies)
    assert (h[2], data) == (Op.NAK, bytes([Err.EOF]))


# ---------------------------------------------------------------------------------------- paths
@pytest.mark.parametrize("name", [b"/gains.bin", b"gains.bin", b"/fs/microsd/gains.bin", b"fs/microsd/gains.bin",
                                  b"//gains.bin", b"/./gains.bin", b"/etc/../gains.bin", b"/gains.bin\0junk"])
def test_paths_that_name_the_gain_table(f, name):
    assert u32(acked(f.one(Op.CALC_FILE_CRC32, name), Op.CALC_FILE_CRC32)) == crc32(TABLE)


@pytest.mark.parametrize("name", [b"/GAINS.BIN", b"/gains.bin.bak", b"@PARAM/param.pck", b"@PARAM/param.pck?withdefaults=1",
                                  b"/fs/microsdgains.bin", b"\xff\xfe", b"/etc/extras/version.txt/x"])
def test_paths_that_do_not(f, name):
    assert nak(f.one(Op.OPEN_FILE_RO, name)) == (Err.FILE_NOT_FOUND,)
    assert f.server.session is None


def test_roots_list_the_same():
    f = Ftp()
    root = acked(f.one(Op.LIST_DIRECTORY, b"/"), Op.LIST_DIRECTORY)
    assert acked(f.one(Op.LIST_DIRECTORY, b""), Op.LIST_DIRECTORY) == root
    assert acked(f.one(Op.LIST_DIRECTORY, b"/fs/microsd"), Op.LIST_DIRECTORY) == root
    assert acked(f.one(Op.LIST_DIRECTORY, b"/fs/microsd/"), Op.LIST_DIRECTORY) == root


# ---------------------------------------------------------------------------------------- sessions
def test_one_session_a_second_open_is_no_sessions_available(f):
    acked(f.one(Op.OPEN_FILE_RO, b"/gains.bin", session=1), Op.OPEN_FILE_RO)
    for op in (Op.OPEN_FILE_RO, Op.CREATE_FILE, Op.OPEN_FILE_WO):
        assert nak(f.one(op, b"/gains.bin", session=2)) == (Err.NO_SESSIONS_AVAILABLE,)
    # the other session's requests are not ours, and its close does not close ours
    assert nak(f.one(Op.READ_FILE, session=2)) == (Err.INVALID_SESSION,)
    assert nak(f.one(Op.BURST_READ_FILE, session=2)) == (Err.INVALID_SESSION,)
    assert nak(f.one(Op.WRITE_FILE, b"x", session=2)) == (Err.INVALID_SESSION,)
    assert nak(f.one(Op.TERMINATE_SESSION, session=2)) == (Err.INVALID_SESSION,)
    assert acked(f.one(Op.READ_FILE, session=1, size=1), Op.READ_FILE) == TABLE[:1]
    acked(f.one(Op.TERMINATE_SESSION, session=1), Op.TERMINATE_SESSION)
    acked(f.one(Op.OPEN_FILE_RO, b"/gains.bin", session=2), Op.OPEN_FILE_RO)


def test_terminate_without_a_session_is_invalid_session(f):
    assert nak(f.one(Op.TERMINATE_SESSION)) == (Err.INVALID_SESSION,)


def test_reset_sessions_closes_any_and_drops_an_upload_without_committing(f):
    f.one(Op.CREATE_FILE, b"/gains.bin", session=9)
    f.one(Op.WRITE_FILE, b"GT half a table", session=9)
    acked(f.one(Op.RESET_SESSIONS), Op.RESET_SESSIONS)
    assert f.server.session is None and f.gains.commits == [] and f.gains.data == TABLE
    (notice,) = f.last.notices
    assert notice.severity == SEVERITY_WARNING and "dropped" in notice.text and "/gains.bin" in notice.text
    acked(f.one(Op.RESET_SESSIONS), Op.RESET_SESSIONS)          # nothing open: still ACK
    assert f.last.notices == ()


def test_an_idle_session_gives_way_to_a_new_open_only():
    f = Ftp(session_idle_us=10_000_000)
    f.one(Op.CREATE_FILE, b"/gains.bin", session=1)
    f.one(Op.WRITE_FILE, b"GT", session=1)
    f.now_us = 9_000_000
    assert nak(f.one(Op.OPEN_FILE_RO, b"/gains.bin", session=2)) == (Err.NO_SESSIONS_AVAILABLE,)
    f.now_us = 18_000_000                                       # 9 s after its last request: kept
    acked(f.one(Op.WRITE_FILE, b"GT", session=1, offset=2), Op.WRITE_FILE)
    f.now_us = 28_500_000                                       # 10.5 s idle
    acked(f.one(Op.OPEN_FILE_RO, b"/gains.bin", session=2), Op.OPEN_FILE_RO)
    assert "dropped" in f.last.notices[0].text
    assert f.gains.commits == []
    assert nak(f.one(Op.TERMINATE_SESSION, session=1)) == (Err.INVALID_SESSION,)


def test_an_abandoned_read_gives_way_after_1_s_though_the_other_open_is_retried_meanwhile():
    # MAVProxy starts its parameter download for the vehicle while the one for target 0 still holds
    # the slot, and retries its open: the retries must not keep the abandoned read alive
    f = Ftp(session_idle_us=10_000_000)
    f.now_us = 1_000_000
    acked(f.one(Op.OPEN_FILE_RO, b"/gains.bin", session=1), Op.OPEN_FILE_RO)
    for k in range(1, 4):
        f.now_us = 1_000_000 + k * 300_000                      # a retry every 0.3 s
        assert nak(f.one(Op.OPEN_FILE_RO, b"/gains.bin", session=2, seq=k)) == (Err.NO_SESSIONS_AVAILABLE,)
    f.now_us = 2_200_000                                        # 1.2 s after the read's last request
    acked(f.one(Op.OPEN_FILE_RO, b"/gains.bin", session=2, seq=9), Op.OPEN_FILE_RO)


# ---------------------------------------------------------------------------------------- writing
def test_create_write_terminate_commits_once_the_whole_file():
    f = Ftp(refuse=refuse_garbage)
    new = b"GT" + bytes(range(200)) * 3
    assert u32(acked(f.one(Op.CREATE_FILE, b"/gains.bin", session=4), Op.CREATE_FILE)) == 0
    chunks = [(o, new[o:o + MAX_DATA]) for o in range(0, len(new), MAX_DATA)]
    for o, c in reversed(chunks):                               # out of order, as MAVProxy's pipelined put
        r = f.one(Op.WRITE_FILE, c, session=4, offset=o)
        assert u32(acked(r, Op.WRITE_FILE)) == len(c) and r[0][7] == o
    assert f.gains.commits == [] and f.gains.data == TABLE      # nothing replaced before the close
    acked(f.one(Op.TERMINATE_SESSION, session=4), Op.TERMINATE_SESSION)
    assert f.gains.commits == [new] and f.gains.data == new
    (notice,) = f.last.notices
    assert notice.severity == SEVERITY_INFO and "/gains.bin" in notice.text


def test_a_refused_commit_is_nak_fail_with_the_reason_and_leaves_the_file():
    f = Ftp(refuse=refuse_garbage)
    f.one(Op.CREATE_FILE, b"gains.bin")
    f.one(Op.WRITE_FILE, b"garbage")
    assert nak(f.one(Op.TERMINATE_SESSION)) == (Err.FAIL,)
    assert f.last.notices[0].severity == SEVERITY_WARNING
    assert f.last.notices[0].text == "gain table refused: not a gain table"
    assert f.gains.data == TABLE and f.server.session is None


def test_a_commit_that_raises_is_nak_fail_and_says_so():
    f = Ftp()
    f.gains.explode = True
    f.one(Op.CREATE_FILE, b"/gains.bin")
    f.one(Op.WRITE_FILE, b"GT")
    assert nak(f.one(Op.TERMINATE_SESSION)) == (Err.FAIL,)
    assert "OSError: EEPROM write failed" in f.last.notices[0].text
    assert f.server.session is None


def test_create_then_terminate_commits_an_empty_file(f):
    f.one(Op.CREATE_FILE, b"/gains.bin")
    f.one(Op.TERMINATE_SESSION)
    assert f.gains.commits == [b""]


def test_open_wo_patches_the_content_and_an_untouched_one_commits_nothing(f):
    assert u32(acked(f.one(Op.OPEN_FILE_WO, b"/gains.bin"), Op.OPEN_FILE_WO)) == len(TABLE)
    acked(f.one(Op.TERMINATE_SESSION), Op.TERMINATE_SESSION)
    assert f.gains.commits == []
    f.one(Op.OPEN_FILE_WO, b"/gains.bin")
    f.one(Op.WRITE_FILE, b"\xAA\xBB", offset=10)
    f.one(Op.TERMINATE_SESSION)
    assert f.gains.commits == [TABLE[:10] + b"\xAA\xBB" + TABLE[12:]]


def test_write_past_the_end_leaves_a_hole_of_zeros(f):
    f.one(Op.CREATE_FILE, b"/gains.bin")
    f.one(Op.WRITE_FILE, b"end", offset=5)
    f.one(Op.TERMINATE_SESSION)
    assert f.gains.commits == [b"\0\0\0\0\0end"]


def test_truncate_in_the_upload_session_and_on_its_own(f):
    f.one(Op.CREATE_FILE, b"/gains.bin")
    f.one(Op.WRITE_FILE, b"0123456789")
    acked(f.one(Op.TRUNCATE_FILE, b"/gains.bin", offset=4), Op.TRUNCATE_FILE)
    acked(f.one(Op.TRUNCATE_FILE, b"/gains.bin", offset=6), Op.TRUNCATE_FILE)       # extends with zeros
    assert f.gains.commits == []
    f.one(Op.TERMINATE_SESSION)
    assert f.gains.commits == [b"0123\0\0"]
    # no upload open: replaced now, in one commit (truncate(2))
    acked(f.one(Op.TRUNCATE_FILE, b"/gains.bin", offset=2), Op.TRUNCATE_FILE)
    assert f.gains.commits[-1] == b"01" and f.gains.data == b"01"
    acked(f.one(Op.TRUNCATE_FILE, b"/gains.bin", offset=2), Op.TRUNCATE_FILE)       # same length: nothing to do
    assert len(f.gains.commits) == 2


def test_truncate_refusals():
    f = Ftp(refuse=refuse_garbage)
    assert nak(f.one(Op.TRUNCATE_FILE, b"/gains.bin", offset=10)) == (Err.FAIL,)
    assert f.last.notices[0].text == "gain table refused: not a gain table" and f.gains.data == TABLE
    assert nak(f.one(Op.TRUNCATE_FILE, b"/etc/extras/version.txt")) == (Err.FAIL_ERRNO, errno.EROFS)
    assert nak(f.one(Op.TRUNCATE_FILE, b"/nope")) == (Err.FILE_NOT_FOUND,)
    assert nak(f.one(Op.TRUNCATE_FILE, b"/etc")) == (Err.FAIL_ERRNO, errno.EISDIR)
    assert nak(f.one(Op.TRUNCATE_FILE, b"/gains.bin", offset=2**32 - 1)) == (Err.FAIL_ERRNO, errno.EFBIG)


def test_read_only_and_missing_files_cannot_be_opened_for_writing(f):
    for op in (Op.CREATE_FILE, Op.OPEN_FILE_WO):
        assert nak(f.one(op, b"/etc/extras/version.txt")) == (Err.FAIL_ERRNO, errno.EROFS)
        assert nak(f.one(op, b"/new.bin")) == (Err.FAIL_ERRNO, errno.EROFS)          # a new name in /
        assert nak(f.one(op, b"/no/such/dir/new.bin")) == (Err.FILE_NOT_FOUND,)
        assert nak(f.one(op, b"/etc")) == (Err.FAIL_ERRNO, errno.EISDIR)
    assert nak(f.one(Op.OPEN_FILE_RO, b"/etc")) == (Err.FAIL_ERRNO, errno.EISDIR)
    assert f.server.session is None


def test_the_write_buffer_is_bounded():
    f = Ftp(max_write_bytes=1000)
    f.one(Op.CREATE_FILE, b"/gains.bin")
    acked(f.one(Op.WRITE_FILE, bytes(200), offset=800), Op.WRITE_FILE)               # up to the limit: fine
    assert nak(f.one(Op.WRITE_FILE, bytes(2), offset=999)) == (Err.FAIL_ERRNO, errno.EFBIG)
    assert "over 1000 bytes" in f.last.notices[0].text
    assert nak(f.one(Op.WRITE_FILE, bytes(1), offset=2**32 - 1)) == (Err.FAIL_ERRNO, errno.EFBIG)
    assert f.last.notices == ()                                 # said once per session
    assert nak(f.one(Op.TRUNCATE_FILE, b"/gains.bin", offset=1001)) == (Err.FAIL_ERRNO, errno.EFBIG)
    assert len(f.server.session.data) == 1000


def test_default_bound_is_64_kb(f):
    f.one(Op.CREATE_FILE, b"/gains.bin")
    acked(f.one(Op.WRITE_FILE, b"x", offset=65535), Op.WRITE_FILE)
    assert nak(f.one(Op.WRITE_FILE, b"xy", offset=65535)) == (Err.FAIL_ERRNO, errno.EFBIG)


# ---------------------------------------------------------------------------------------- what cannot change
def test_remove_mkdir_rmdir_rename_on_a_read_only_file_system(f):
    assert nak(f.one(Op.REMOVE_FILE, b"/gains.bin")) == (Err.FAIL_ERRNO, errno.EROFS)
    assert nak(f.one(Op.REMOVE_FILE, b"/etc")) == (Err.FAIL_ERRNO, errno.EISDIR)
    assert nak(f.one(Op.REMOVE_FILE, b"/nope")) == (Err.FILE_NOT_FOUND,)
    assert nak(f.one(Op.CREATE_DIRECTORY, b"/etc")) == (Err.FILE_EXISTS,)
    assert nak(f.one(Op.CREATE_DIRECTORY, b"/gains.bin")) == (Err.FILE_EXISTS,)
    assert nak(f.one(Op.CREATE_DIRECTORY, b"/logs")) == (Err.FAIL_ERRNO, errno.EROFS)
    assert nak(f.one(Op.CREATE_DIRECTORY, b"/no/logs")) == (Err.FILE_NOT_FOUND,)
    assert nak(f.one(Op.REMOVE_DIRECTORY, b"/etc/extras")) == (Err.FAIL_ERRNO, errno.EROFS)
    assert nak(f.one(Op.REMOVE_DIRECTORY, b"/gains.bin")) == (Err.FAIL_ERRNO, errno.ENOTDIR)
    assert nak(f.one(Op.REMOVE_DIRECTORY, b"/logs")) == (Err.FILE_NOT_FOUND,)
    assert nak(f.one(Op.RENAME, b"/gains.bin\0/old.bin")) == (Err.FAIL_ERRNO, errno.EROFS)
    assert nak(f.one(Op.RENAME, b"/nope\0/old.bin")) == (Err.FILE_NOT_FOUND,)
    assert nak(f.one(Op.RENAME, b"/gains.bin")) == (Err.FAIL_ERRNO, errno.EINVAL)      # no new name
    assert f.gains.data == TABLE and f.gains.commits == []


@pytest.mark.parametrize("opcode", [16, 17, 64, 127, Op.ACK, Op.NAK, 200, 255])
def test_unknown_opcodes_are_unknown_command(f, opcode):
    assert nak(f.one(opcode)) == (Err.UNKNOWN_COMMAND,)


def test_none_is_acked(f):
    acked(f.one(Op.NONE), Op.NONE)


# ---------------------------------------------------------------------------------------- repeats
def test_a_repeated_request_gets_the_same_answer_without_acting_twice():
    f = Ftp(refuse=refuse_garbage)
    open1 = f.send(Op.CREATE_FILE, b"/gains.bin", session=5, seq=10)
    assert f.send(Op.CREATE_FILE, b"/gains.bin", session=5, seq=10) == open1     # not NoSessionsAvailable
    f.send(Op.WRITE_FILE, b"GT new", session=5, seq=11)
    f.send(Op.WRITE_FILE, b"GT new", session=5, seq=11)
    close1 = f.send(Op.TERMINATE_SESSION, session=5, seq=12)
    close2 = f.send(Op.TERMINATE_SESSION, session=5, seq=12)
    assert close1 == close2 and acked(close1[0], Op.TERMINATE_SESSION) == b""     # not InvalidSession
    assert f.gains.commits == [b"GT new"]
    assert f.send(Op.TERMINATE_SESSION, session=5, seq=13)[0][0][2] == Op.NAK    # a new request: no session


def test_a_repeated_refusal_is_answered_again_with_its_reason():
    f = Ftp(refuse=refuse_garbage)
    f.send(Op.CREATE_FILE, b"/gains.bin", seq=1)
    f.send(Op.WRITE_FILE, b"junk", seq=2)
    assert nak(f.send(Op.TERMINATE_SESSION, seq=3)[0]) == (Err.FAIL,)
    assert nak(f.send(Op.TERMINATE_SESSION, seq=3)[0]) == (Err.FAIL,)
    assert "not a gain table" in f.last.notices[0].text
    assert len(f.gains.commits) == 1


def test_a_repeated_burst_is_sent_again(f):
    f.send(Op.OPEN_FILE_RO, b"/gains.bin", seq=1)
    first = f.send(Op.BURST_READ_FILE, size=MAX_DATA, seq=2)
    assert f.send(Op.BURST_READ_FILE, size=MAX_DATA, seq=2) == first


def test_the_same_bytes_from_another_sender_or_with_another_seq_are_new_requests(f):
    f.send(Op.OPEN_FILE_RO, b"/gains.bin", seq=1)
    f.client = (254, 190)
    assert nak(f.send(Op.OPEN_FILE_RO, b"/gains.bin", seq=1)[0]) == (Err.NO_SESSIONS_AVAILABLE,)
    f.client = GCS
    assert nak(f.send(Op.OPEN_FILE_RO, b"/gains.bin", seq=2)[0]) == (Err.NO_SESSIONS_AVAILABLE,)


# ---------------------------------------------------------------------------------------- malformed input
def test_short_and_long_payloads_get_no_reply_and_count_as_bad_input(f):
    for payload in (b"", b"\x01", bytes(11)):
        r = f.raw(payload)
        assert r.replies == () and r.bad_input == "short FILE_TRANSFER_PROTOCOL"
    r = f.raw(bytes(252))
    assert r.replies == () and r.bad_input
    r = f.raw(None)
    assert r.replies == () and r.bad_input


def test_a_truncated_payload_reads_as_zero_filled_as_mavlink2_sends_it(f):
    r = f.raw(HEADER.pack(7, 0, Op.RESET_SESSIONS, 0, 0, 0, 0, 0)[:3])
    assert r.bad_input == "short FILE_TRANSFER_PROTOCOL"
    (h, _), = [decode(x) for x in f.raw(HEADER.pack(7, 0, Op.RESET_SESSIONS, 0, 0, 0, 0, 0)).replies]
    assert (h[0], h[2]) == (8, Op.ACK)


def test_size_over_239_is_invalid_data_size(f):
    assert nak(f.one(Op.OPEN_FILE_RO, b"/gains.bin", size=240)) == (Err.INVALID_DATA_SIZE,)
    assert nak(f.one(Op.WRITE_FILE, b"", size=255)) == (Err.INVALID_DATA_SIZE,)


def test_thousands_of_random_payloads_never_raise_and_change_nothing_unasked():
    rng = random.Random(2024)
    f = Ftp(refuse=refuse_garbage, max_write_bytes=4096)
    ops = list(range(18)) + [128, 129, 255]
    names = [b"/gains.bin", b"gains.bin", b"/etc", b"/", b"@PARAM/param.pck", b"/fs/microsd/gains.bin", b""]
    for i in range(6000):
        kind = rng.random()
        if kind < 0.3:                      # anything at all
            payload = bytes(rng.randrange(256) for _ in range(rng.randrange(0, 260)))
        else:                               # plausible headers with hostile fields
            data = rng.choice(names) if rng.random() < 0.6 else bytes(rng.randrange(256) for _ in range(rng.randrange(0, 240)))
            size = len(data) if rng.random() < 0.8 else rng.randrange(256)
            offset = rng.choice([0, 1, 238, 239, 1023, 1024, 4095, 65535, 2**31, 2**32 - 1, rng.randrange(2**32)])
            payload = HEADER.pack(rng.randrange(65536), rng.choice([0, 0, 1, rng.randrange(256)]), rng.choice(ops),
                                  size, rng.randrange(256), rng.randrange(256), rng.randrange(256), offset) + data
            payload = payload[:PAYLOAD_LEN]
        r = f.raw(payload, client=(rng.choice([255, 254]), 190))
        if len(payload) < HEADER.size or len(payload) > PAYLOAD_LEN:
            assert r.replies == () and r.bad_input
            continue
        assert r.replies, payload
        seq = HEADER.unpack_from(payload.ljust(PAYLOAD_LEN, b"\0"))[0]
        for k, reply in enumerate(r.replies):
            h, data = decode(reply)
            assert h[0] == (seq + 1 + k) % 65536 and h[2] in (Op.ACK, Op.NAK) and h[3] <= MAX_DATA
        if f.server.session is not None and f.server.session.writing:
            assert len(f.server.session.data) <= 4096
    # the content changed only by a whole commit the file accepted; the read-only file never
    accepted = [c for c in f.gains.commits if c.startswith(b"GT")]
    assert f.gains.data == (accepted[-1] if accepted else TABLE)
    assert f.version.commits == [] and f.version.data == b"quadsitl 0.4.0\n"


# ---------------------------------------------------------------------------------------- the gain table behind it
def gain_file(armed=False, validate=lambda entries: None):
    from firmware_py import boot
    from firmware_py.storage.gain_file import GainTableFile
    params = param_store()
    eeprom = params.eeprom
    boot.load_gains(eeprom, params, boot.vehicle_model(params), lambda text: None)   # stores the default
    installed = []
    state = {"armed": armed}
    f = GainTableFile(eeprom, validate=validate, is_armed=lambda: state["armed"], on_installed=installed.append)
    return f, installed, state


def upload(server, data, session=1):
    replies = []
    for k, msg in enumerate([(Op.CREATE_FILE, b"/gains.bin", 0)] +
                            [(Op.WRITE_FILE, data[o:o + MAX_DATA], o) for o in range(0, len(data), MAX_DATA)] +
                            [(Op.TERMINATE_SESSION, b"", 0)]):
        op, d, off = msg
        result = server.handle(HEADER.pack(k, session, op, len(d), 0, 0, 0, off) + d, client=GCS)
        replies.append(decode(result.replies[0]))
    return replies[-1], result.notices


def test_the_gain_table_file_reads_as_stored_and_takes_a_good_table_only():
    from firmware_py.storage.gains import decode_table, encode_table
    f, installed, state = gain_file()
    server = FtpServer([f])
    stored = f.read()
    assert stored and decode_table(stored)
    (h, data), = map(decode, server.handle(HEADER.pack(1, 0, Op.CALC_FILE_CRC32, 10, 0, 0, 0, 0) + b"/gains.bin").replies)
    assert u32(data) == crc32(stored)
    again = encode_table(decode_table(stored))
    (h, _), notices = upload(server, again)
    assert h[2] == Op.ACK and len(installed) == 1 and f.read() == again
    (h, data), notices = upload(server, b"GT garbage that is not a table")
    assert (h[2], data) == (Op.NAK, bytes([Err.FAIL]))
    assert notices[0].text.startswith("gain table refused: ")
    corrupt = bytearray(again)
    corrupt[len(corrupt) // 2] ^= 0xFF
    (h, data), notices = upload(server, bytes(corrupt))
    assert h[2] == Op.NAK and "CRC" in notices[0].text
    assert f.read() == again and len(installed) == 1
    state["armed"] = True
    (h, _), notices = upload(server, again)
    assert h[2] == Op.NAK and notices[0].text == "gain table refused: vehicle is armed"


def test_a_validator_that_does_not_exist_yet_refuses_cleanly():
    def missing(entries):
        raise AttributeError("module 'firmware_py.boot' has no attribute 'validate_gain_table'")
    from firmware_py.storage.gains import decode_table, encode_table
    f, installed, _ = gain_file(validate=missing)
    before = f.read()
    (h, _), notices = upload(FtpServer([f]), encode_table(decode_table(before)))
    assert h[2] == Op.NAK and "AttributeError" in notices[0].text
    assert f.read() == before and installed == []


# ---------------------------------------------------------------------------------------- through the services
def services_bench(*files):
    b = Bench()
    b.gcs = GcsServices(b.links, system_id=1, params=b.params, commander=b.commander, view=b.view,
                        clock=b.clock, files=files)
    for ls in b.gcs.links:
        ls.intervals_us = {}
    quiet_home(b.gcs)
    return b


def ftp_msg(b, seq, op, data=b"", session=0, offset=0, target=(1, 1)):
    payload = (HEADER.pack(seq, session, op, len(data), 0, 0, 0, offset) + data).ljust(PAYLOAD_LEN, b"\0")
    return b.client.file_transfer_protocol_encode(0, *target, list(payload))


def test_services_send_each_reply_to_the_requester_on_its_link():
    b = services_bench(FakeFile("/gains.bin", TABLE))
    b.send(ftp_msg(b, 1, Op.OPEN_FILE_RO, b"/gains.bin"), link=1)
    b.tick(link=1)
    b.send(ftp_msg(b, 2, Op.BURST_READ_FILE), link=1)
    out = of_type(b.tick(link=1), "FILE_TRANSFER_PROTOCOL")
    assert len(out) == 5 and all((m.target_system, m.target_component) == GCS for m in out)
    assert b"".join(decode(bytes(m.payload))[1] for m in out) == TABLE
    assert b.links[0].sent == []                    # nothing on the other link


def test_services_say_a_refusal_in_a_statustext_after_the_nak():
    b = services_bench(FakeFile("/gains.bin", TABLE, refuse=refuse_garbage))
    for seq, op, data in ((1, Op.CREATE_FILE, b"/gains.bin"), (2, Op.WRITE_FILE, b"junk")):
        b.send(ftp_msg(b, seq, op, data))
        b.tick()
    b.send(ftp_msg(b, 3, Op.TERMINATE_SESSION))
    out = b.tick()
    kinds = [m.get_type() for m in out]
    assert kinds == ["FILE_TRANSFER_PROTOCOL", "STATUSTEXT"]
    assert decode(bytes(out[0].payload))[1] == bytes([Err.FAIL])
    assert out[1].severity == M.MAV_SEVERITY_WARNING and out[1].text == "gain table refused: not a gain table"


def test_services_without_files_nak_everything_file_not_found():
    b = services_bench()
    b.send(ftp_msg(b, 1, Op.OPEN_FILE_RO, b"@PARAM/param.pck?withdefaults=1"))
    (m,) = of_type(b.tick(), "FILE_TRANSFER_PROTOCOL")
    (h, data) = decode(bytes(m.payload))
    assert (h[0], h[2], h[4], data) == (2, Op.NAK, Op.OPEN_FILE_RO, bytes([Err.FILE_NOT_FOUND]))


def test_services_ignore_ftp_for_another_system_or_component():
    b = services_bench(FakeFile("/gains.bin", TABLE))
    for target in ((2, 1), (1, 100)):
        b.send(ftp_msg(b, 1, Op.LIST_DIRECTORY, b"/", target=target))
        assert of_type(b.tick(), "FILE_TRANSFER_PROTOCOL") == []
    b.send(ftp_msg(b, 1, Op.LIST_DIRECTORY, b"/", target=(0, 0)))
    assert len(of_type(b.tick(), "FILE_TRANSFER_PROTOCOL")) == 1


def test_services_count_a_short_payload_as_bad_input():
    b = services_bench()

    class Short:
        target_system, target_component, payload = 1, 1, [1, 2, 3]

        def get_srcSystem(self):
            return 255

        def get_srcComponent(self):
            return 190
    b.gcs.probes.handle_file_transfer_protocol(b.gcs.links[0], Short(), 0)
    assert b.gcs.bad == {"short FILE_TRANSFER_PROTOCOL": 1}
    assert b.links[0].sent == []
