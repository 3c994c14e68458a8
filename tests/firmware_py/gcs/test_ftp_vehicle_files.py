"""The vehicle's files on MAVFTP (firmware_py/gcs/ftp_vehicle_files.py): @PARAM/param.pck as
MAVProxy's own decoder reads it (values, types, defaults, the query, PX4's block padding), the
dataman file read-only, and the NAKs a client sees for them through the server."""
import errno
import struct

import pytest

from firmware_py.gcs.ftp import FtpServer
from firmware_py.gcs.ftp_files import FsError
from firmware_py.gcs.ftp_vehicle_files import (DATAMAN_PATH, PARAM_PATH, DatamanFile, ParamPackFile,
                                               pack_params, vehicle_files)
from firmware_py.hal.storage import MemoryStorage
from firmware_py.storage.mission_store import DatamanStore, dataman_bytes
from quadsitl_common.mavftp import HEADER, MAX_DATA, PAYLOAD_LEN, Err, Op
from tests.firmware_py.gcs.fakes import param_store
from tests.firmware_py.storage.helpers import mission

param_ftp = pytest.importorskip("MAVProxy.modules.lib.param_ftp")


def decoded(data):
    pdata = param_ftp.ftp_param_decode(data)
    assert pdata is not None
    return pdata


def test_every_parameter_reads_back_through_mavproxys_decoder():
    params = param_store()
    assert params.set("NAV_ACC_RAD", 3.25)[0] and params.set("MAV_SYS_ID", 7)[0]
    data = ParamPackFile(params).read()
    magic, num, total = struct.unpack_from("<HHH", data)
    assert (magic, num, total) == (0x671B, params.count, params.count)
    got = {n.decode(): (v, t) for n, v, t in decoded(data).params}
    assert list(got) == params.names()
    for name in params.names():
        value, ptype = got[name]
        assert ptype == (3 if params.row(name).type == "INT32" else 4)
        assert value == pytest.approx(params.get(name), rel=1e-7, abs=0)
    assert got["NAV_ACC_RAD"] == (3.25, 4) and got["MAV_SYS_ID"] == (7, 3)


def test_with_defaults_only_changed_parameters_carry_their_default():
    params = param_store()
    assert params.set("NAV_ACC_RAD", 3.25)[0]
    data = ParamPackFile(params).read_query("withdefaults=1")
    assert struct.unpack_from("<H", data)[0] == 0x671C
    pdata = decoded(data)
    defaults = {n.decode(): v for n, v, _ in pdata.defaults}
    assert defaults["NAV_ACC_RAD"] == pytest.approx(params.row("NAV_ACC_RAD").default)
    # an unchanged parameter has no default entry: the decoder takes its value as the default
    flagged = [n for n, v, _ in pdata.params if defaults[n.decode()] != v]
    assert [n.decode() for n in flagged] == ["NAV_ACC_RAD"]


def test_the_query_picks_a_range_and_bad_queries_are_einval():
    params = param_store()
    f = ParamPackFile(params)
    data = f.read_query("start=2&count=3")
    assert struct.unpack_from("<HHH", data) == (0x671B, 3, params.count)
    names = [n for n, _, _ in param_ftp.ftp_param_decode(data[:4] + struct.pack("<H", 3) + data[6:]).params]
    assert [n.decode() for n in names] == params.names()[2:5]
    for bad in ("start=%d" % params.count, "count=65535", "withdefaults=2", "start=x"):
        with pytest.raises(FsError) as e:
            f.read_query(bad)
        assert e.value.errno == errno.EINVAL
    assert f.read_query("unknown=1") == f.read()          # unknown keys ignored, as PX4


def test_no_value_straddles_a_read_block():
    rows = [(f"P{i:03d}_LONGNAME{i % 7}", "REAL32" if i % 2 else "INT32", i, i + 1) for i in range(300)]
    data = pack_params(rows, len(rows), with_defaults=True)
    pdata = decoded(data)
    assert [v for _, v, _ in pdata.params] == list(range(300))
    assert [v for _, v, _ in pdata.defaults] == list(range(1, 301))
    # walk the entries: each value+default ends in the block it starts in
    pos, padded = 6, 0
    while pos < len(data):
        if data[pos] == 0:
            pos, padded = pos + 1, padded + 1
            continue
        name_len = (data[pos + 1] >> 4) + 1
        start = pos + 2 + name_len
        end = start + (8 if data[pos] & 0x10 else 4)
        assert start // MAX_DATA == (end - 1) // MAX_DATA
        pos = end
    assert padded > 0


def test_shared_prefixes_are_used_and_limited_to_what_the_encoding_holds():
    rows = [("ABCDEFGHIJKLMNOP", "INT32", 1, None), ("ABCDEFGHIJKLMNOQ", "INT32", 2, None),
            ("ABCDEFGHIJKLMNOQ"[:5], "INT32", 3, None), ("A", "INT32", 4, None)]
    data = pack_params(rows, 4)
    assert [(n.decode(), v) for n, v, _ in decoded(data).params] == [(r[0], r[2]) for r in rows]
    assert len(data) < 6 + sum(2 + len(r[0]) + 4 for r in rows)
    with pytest.raises(ValueError):
        pack_params([("X" * 17, "INT32", 1, None)], 1)


def _dataman():
    storage = MemoryStorage(dataman_bytes())
    DatamanStore(storage).save(mission(3))
    return storage


def test_the_dataman_file_is_the_store_bytes_and_read_only():
    storage = _dataman()
    f = DatamanFile(storage)
    assert f.size() == storage.size == len(f.read())
    assert f.read() == storage.read_block(0, storage.size) and f.read().strip(b"\0\xff")
    assert not f.writable and f.commit(b"x")


class Client:
    def __init__(self, files):
        self.server, self.seq = FtpServer(files), 0

    def send(self, op, data=b"", *, session=0, offset=0, size=None):
        self.seq += 1
        payload = HEADER.pack(self.seq, session, op, len(data) if size is None else size, 0, 0, 0, offset) + data
        out = []
        for r in self.server.handle(payload.ljust(PAYLOAD_LEN, b"\0"), client=(255, 190), now_us=0).replies:
            h = HEADER.unpack_from(r)
            out.append((h, r[HEADER.size:HEADER.size + h[3]]))
        return out

    def read(self, path):
        ((h, body),) = self.send(Op.OPEN_FILE_RO, path.encode())
        assert h[2] == Op.ACK, body
        size, got = struct.unpack("<I", body)[0], b""
        while True:
            replies = self.send(Op.BURST_READ_FILE, offset=len(got), size=MAX_DATA)
            for h, body in replies:
                if h[2] == Op.NAK:
                    assert body[0] == Err.EOF
                    self.send(Op.TERMINATE_SESSION)
                    return got, size
                got += body
            if len(got) >= size:
                self.send(Op.TERMINATE_SESSION)
                return got, size


def test_the_server_serves_them_by_their_paths_and_refuses_changes():
    params, storage = param_store(), _dataman()
    c = Client(vehicle_files(params, storage))
    data, size = c.read("@PARAM/param.pck?withdefaults=1")
    assert len(data) == size and decoded(data).defaults is not None
    assert c.read("/@PARAM/param.pck")[0] == ParamPackFile(params).read()
    assert c.read("/fs/microsd/dataman")[0] == storage.read_block(0, storage.size)
    ((h, body),) = c.send(Op.LIST_DIRECTORY, b"/")
    entries = body.split(b"\0")
    assert b"D@PARAM" in entries and (b"Fdataman\t%d" % storage.size) in entries
    ((h, body),) = c.send(Op.LIST_DIRECTORY, b"@PARAM")
    assert body.startswith(b"Fparam.pck\t")
    # read-only: remove, overwrite, create next to them
    for op, path in ((Op.REMOVE_FILE, PARAM_PATH), (Op.REMOVE_FILE, DATAMAN_PATH),
                     (Op.OPEN_FILE_WO, DATAMAN_PATH), (Op.CREATE_FILE, "/@PARAM/other.pck")):
        ((h, body),) = c.send(op, path.encode())
        assert h[2] == Op.NAK and tuple(body) == (Err.FAIL_ERRNO, errno.EROFS), (op, path)
    # a bad query is FailErrno EINVAL (PX4), a query on another file and a missing file not found
    ((h, body),) = c.send(Op.OPEN_FILE_RO, b"@PARAM/param.pck?withdefaults=7")
    assert tuple(body) == (Err.FAIL_ERRNO, errno.EINVAL)
    for missing in (b"/dataman?x=1", b"/log", b"/fs/microsd/log/2024-01-01/a.ulg", b"@PARAM/param.pckx"):
        ((h, body),) = c.send(Op.OPEN_FILE_RO, missing)
        assert tuple(body) == (Err.FILE_NOT_FOUND,), missing
    ((h, body),) = c.send(Op.LIST_DIRECTORY, b"/fs/microsd/log")
    assert tuple(body) == (Err.FILE_NOT_FOUND,)
    # the CRC of the parameter file is of what a read gives
    from quadsitl_common.mavftp import crc32
    ((h, body),) = c.send(Op.CALC_FILE_CRC32, b"@PARAM/param.pck")
    assert struct.unpack("<I", body)[0] == crc32(ParamPackFile(params).read())


def test_a_download_is_a_snapshot_of_the_open():
    params = param_store()
    c = Client(vehicle_files(params))
    ((h, body),) = c.send(Op.OPEN_FILE_RO, b"@PARAM/param.pck")
    before = ParamPackFile(params).read()
    assert params.set("NAV_ACC_RAD", 7.5)[0]
    got = b""
    while len(got) < len(before):
        ((h, body),) = c.send(Op.READ_FILE, offset=len(got), size=MAX_DATA)
        got += body
    assert got == before != ParamPackFile(params).read()
