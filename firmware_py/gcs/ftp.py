"""MAVFTP server (mavlink.io/en/services/ftp.html) over a small virtual file system, PX4 flavour.

The files, directories and what may change are ``ftp_files.py``; this room is the protocol:
sessions, reads, bursts, write buffers and the replies.

Pure logic: :meth:`FtpServer.handle` takes one FILE_TRANSFER_PROTOCOL payload and returns an
:class:`FtpResult` (the reply payloads, STATUSTEXTs to send, and what to count as bad input);
the GCS services encode and send them. No sockets, no clock (the caller passes its time).

Uploads go through the session's write buffer, so a file is committed whole or not at all:

    CreateFile / OpenFileWO  open the session's write buffer (empty / a copy of the content)
    WriteFile, TruncateFile  change the buffer (at most ``max_write_bytes``: NAK FailErrno EFBIG)
    TerminateSession         commit the buffer: ACK, or NAK Fail and a STATUSTEXT with the reason
    ResetSessions            drop every session, an unfinished upload with it (nothing commits)

Replies follow PX4's ``mavlink_ftp.cpp``: reply seq = request seq + 1, offset echoed, NAK data
[error] or [FailErrno, errno]; ENOENT is FileNotFound and EEXIST FileExists, as PX4 maps them.
The file system is read-only except for replacing the writable files, so what would change it
otherwise (remove, create a new name, mkdir, rmdir, rename) is NAKed FailErrno EROFS as PX4 on a
read-only mount. CRC32 is PX4's (NuttX ``crc32part`` from 0: reflected 0xEDB88320, no final
inversion), the value MAVProxy's ``ftp crclocal`` computes.

Where this deliberately differs from PX4:

* Session ids: the open ACK carries the session id the request named (PX4 always answers 0).
  A client that takes the id from the ACK (the spec, QGroundControl, MAVSDK) is served as by
  PX4; MAVProxy picks its own ids and routes replies by them, and is served too.
* Repeats: a request identical to the last one from the same sender (same seq, so a
  retransmission after a lost reply) gets the last replies again without acting twice, also
  the large ones (PX4 re-executes those).
* One session, as PX4; but an idle one is not closed after 10 s by itself (lockstep sim time
  can run many times faster than a ground station's clock): it gives way after
  ``session_idle_us`` of the caller's time only to a new open that needs the slot.
* An empty directory listing is NAK EOF (PX4 ACKs it empty, which makes MAVProxy ask again
  forever). ReadFile and BurstReadFile honour the request's size (0: 239), as ArduPilot does.
* A burst is at most ``burst_chunks`` replies (the services send them in one tick), the last
  with ``burst_complete`` set; the client asks for the next burst from there.

Paths (``ftp_files.canonical_path``) end at the first NUL of the request data; a ``?query``
after a path goes to the file (``@PARAM/param.pck?withdefaults=1``, ``ftp_vehicle_files.py``).
Anything not served is FileNotFound.
"""
from __future__ import annotations

import errno
import struct
from dataclasses import dataclass
from typing import Iterable, Mapping

from quadsitl_common.mavftp import HEADER, MAX_DATA, OP_NAMES, PAYLOAD_LEN, Err, Op, crc32

from .ftp_files import FileTree, FsError, VirtualFile, canonical_path, commit
from .texts import fitted

MAX_WRITE_BYTES = 64 * 1024             # a write buffer grows no further
BURST_CHUNKS = 16                       # replies per BurstReadFile request
SESSION_IDLE_US = 10_000_000            # PX4 closes a session idle this long
READ_IDLE_US = 1_000_000                # an idle read-only session yields to a new open after this
OPENS = frozenset((Op.OPEN_FILE_RO, Op.OPEN_FILE_WO, Op.CREATE_FILE))
SEVERITY_WARNING = 4                    # MAV_SEVERITY_WARNING
SEVERITY_INFO = 6                       # MAV_SEVERITY_INFO


@dataclass(frozen=True)
class Notice:
    """A STATUSTEXT the services should send: MAVLink severity and text."""
    severity: int
    text: str


@dataclass(frozen=True)
class FtpResult:
    """What one request produced: reply payloads (PAYLOAD_LEN bytes each, in sending order),
    STATUSTEXTs, and, for input that gets no reply, the kind of bad input it was."""
    replies: tuple[bytes, ...] = ()
    notices: tuple[Notice, ...] = ()
    bad_input: str | None = None


@dataclass
class _Session:
    id: int
    path: str
    file: VirtualFile
    writing: bool
    data: bytes | bytearray         # read: snapshot at open; write: the buffer to commit
    dirty: bool = False             # write: something to commit at TerminateSession
    last_us: int | None = None
    warned_size: bool = False


@dataclass
class _Request:
    seq: int
    session: int
    opcode: int
    size: int
    offset: int
    data: bytes                     # data[:size]


class _Nak(Exception):
    def __init__(self, code: Err, err: int | None = None):
        super().__init__(code, err)
        self.code, self.err = code, err


def _fail(err: int) -> _Nak:
    if err == errno.ENOENT:
        return _Nak(Err.FILE_NOT_FOUND)          # PX4: ENOENT on FailErrno is FileNotFound
    if err == errno.EEXIST:
        return _Nak(Err.FILE_EXISTS)
    return _Nak(Err.FAIL_ERRNO, err)


def _c_string(data: bytes) -> str:
    """A path from request data: up to the first NUL, bytes kept one to one (never raises)."""
    return data.split(b"\0", 1)[0].decode("latin-1")


def _pack(req: _Request, opcode: int, data: bytes = b"", *, session: int | None = None,
          offset: int | None = None, burst_complete: int = 0, seq: int | None = None) -> bytes:
    head = HEADER.pack((req.seq + 1) % 65536 if seq is None else seq % 65536,
                       req.session if session is None else session, opcode, len(data), req.opcode,
                       burst_complete, 0, req.offset if offset is None else offset)
    return (head + data).ljust(PAYLOAD_LEN, b"\0")


class FtpServer:
    """A PX4-style MAVFTP server with one session over ``files`` (a mapping from served path to
    file, or the files themselves, served at their ``path``: ``ftp_files.FileTree``)."""

    def __init__(self, files: Mapping[str, VirtualFile] | Iterable[VirtualFile] = (), *,
                 max_write_bytes: int = MAX_WRITE_BYTES, burst_chunks: int = BURST_CHUNKS,
                 session_idle_us: int = SESSION_IDLE_US):
        self.tree = FileTree(files)
        self.max_write_bytes = max_write_bytes
        self.burst_chunks = max(1, burst_chunks)
        self.session_idle_us = session_idle_us
        self.session: _Session | None = None
        self._last: tuple[tuple, FtpResult] | None = None
        self._notices: list[Notice] = []

    # ------------------------------------------------------------------ entry point
    def handle(self, payload: bytes, *, client: tuple[int, int] = (0, 0),
               now_us: int | None = None) -> FtpResult:
        """Answer one request payload from ``client`` (system, component). Never raises."""
        try:
            payload = bytes(payload)
        except (TypeError, ValueError):
            return FtpResult(bad_input="FILE_TRANSFER_PROTOCOL payload not bytes")
        if len(payload) < HEADER.size:
            return FtpResult(bad_input="short FILE_TRANSFER_PROTOCOL")
        if len(payload) > PAYLOAD_LEN:
            return FtpResult(bad_input="long FILE_TRANSFER_PROTOCOL")
        payload = payload.ljust(PAYLOAD_LEN, b"\0")      # MAVLink 2 drops trailing zeros
        seq, session, opcode, size, _, _, _, offset = HEADER.unpack_from(payload)
        req = _Request(seq, session, opcode, size, offset, payload[HEADER.size:HEADER.size + size])
        key = (tuple(client), payload[:HEADER.size + min(size, MAX_DATA)])
        if self._last is not None and self._last[0] == key:
            self._touch(req, now_us)
            return self._last[1]            # a retransmission: the same answer, nothing done again
        self._notices = []
        try:
            if size > MAX_DATA:
                raise _Nak(Err.INVALID_DATA_SIZE)
            replies = self._dispatch(req, now_us)
        except (_Nak, FsError) as exc:
            nak = _fail(exc.errno) if isinstance(exc, FsError) else exc
            body = bytes([nak.code]) if nak.err is None else bytes([nak.code, nak.err & 0xFF])
            replies = [_pack(req, Op.NAK, body)]
        except Exception as exc:  # noqa: BLE001 - a file's bug must not stop the flight loop
            # the exception's text may quote the request: escaped and cut (gcs/texts.py)
            self._notices.append(Notice(SEVERITY_WARNING, fitted(f"FTP: {OP_NAMES.get(opcode, opcode)} failed: ",
                                                                 f"{type(exc).__name__}: {exc}")))
            replies = [_pack(req, Op.NAK, bytes([Err.FAIL]))]
        self._touch(req, now_us)
        result = FtpResult(tuple(replies), tuple(self._notices))
        self._last = (key, result)
        return result

    def _dispatch(self, req: _Request, now_us: int | None) -> list[bytes]:
        handler = _HANDLERS.get(req.opcode)
        if handler is None:
            raise _Nak(Err.UNKNOWN_COMMAND)
        return handler(self, req, now_us)

    def _reset(self, req: _Request) -> list[bytes]:
        self._drop_session("sessions reset")
        return [_pack(req, Op.ACK)]

    def _crc32(self, req: _Request) -> list[bytes]:
        _, data = self.tree.open_read(_c_string(req.data))
        return [_pack(req, Op.ACK, struct.pack("<I", crc32(data)))]

    def _rename(self, req: _Request) -> list[bytes]:
        """Rename: "old\0new" (refused: the tree is read-only)."""
        old = _c_string(req.data)
        n = len(old.encode("latin-1"))
        self.tree.rename(old, _c_string(req.data[n + 1:]) if n < len(req.data) else None)
        return []

    # ------------------------------------------------------------------ sessions
    def _touch(self, req: _Request, now_us: int | None) -> None:
        """A request for the open session keeps it alive; a refused open for another does not (a
        client retrying its open every second kept a session it had abandoned alive for ever)."""
        s = self.session
        if s is not None and now_us is not None and req.session == s.id and req.opcode not in OPENS:
            s.last_us = now_us

    def _open(self, req: _Request, now_us: int | None) -> list[bytes]:
        s = self.session
        if s is not None:
            # a read gives way sooner (nothing is lost by closing it): MAVProxy starts its
            # parameter download for the vehicle while the one for target 0 still holds the slot
            limit = self.session_idle_us if s.writing else min(self.session_idle_us, READ_IDLE_US)
            idle = now_us is not None and s.last_us is not None and now_us - s.last_us > limit
            if not idle:
                raise _Nak(Err.NO_SESSIONS_AVAILABLE)
            self._drop_session(f"no request for {limit / 1e6:g} s")
        name = _c_string(req.data)
        path = canonical_path(name)
        data: bytes | bytearray
        if req.opcode == Op.OPEN_FILE_RO:
            f, data = self.tree.open_read(name)      # a snapshot: reads never mix two contents
            writing, dirty = False, False
        else:
            f = self.tree.writable_file(name)
            create = req.opcode == Op.CREATE_FILE      # PX4: O_CREAT | O_TRUNC
            data = bytearray() if create else bytearray(f.read())
            writing, dirty = True, create
        self.session = _Session(req.session, path, f, writing, data, dirty, now_us)
        return [_pack(req, Op.ACK, struct.pack("<I", len(data)))]

    def _session_for(self, req: _Request) -> _Session:
        s = self.session
        if s is None or req.session != s.id:
            raise _Nak(Err.INVALID_SESSION)
        return s

    def _drop_session(self, why: str) -> None:
        s, self.session = self.session, None
        if s is not None and s.writing and s.dirty:
            self._notices.append(Notice(SEVERITY_WARNING, f"FTP: upload of {s.path} dropped ({why}); "
                                                          f"file unchanged"))

    def _terminate(self, req: _Request) -> list[bytes]:
        s = self._session_for(req)
        self.session = None
        if not (s.writing and s.dirty):
            return [_pack(req, Op.ACK)]
        why = commit(s.file, bytes(s.data))
        if why:
            self._notices.append(Notice(SEVERITY_WARNING, why))
            return [_pack(req, Op.NAK, bytes([Err.FAIL]))]
        self._notices.append(Notice(SEVERITY_INFO, f"FTP: {s.path} written ({len(s.data)} bytes)"))
        return [_pack(req, Op.ACK)]

    # ------------------------------------------------------------------ reading
    def _chunk(self, req: _Request) -> int:
        return req.size if 0 < req.size <= MAX_DATA else MAX_DATA

    def _reading(self, req: _Request) -> _Session:
        s = self._session_for(req)
        if s.writing:
            raise _fail(errno.EBADF)           # PX4: read() on an O_WRONLY descriptor
        if req.offset >= len(s.data):
            raise _Nak(Err.EOF)
        return s

    def _read(self, req: _Request) -> list[bytes]:
        s = self._reading(req)
        return [_pack(req, Op.ACK, bytes(s.data[req.offset:req.offset + self._chunk(req)]))]

    def _burst(self, req: _Request) -> list[bytes]:
        s = self._reading(req)
        n, out, pos = self._chunk(req), [], req.offset
        while pos < len(s.data) and len(out) < self.burst_chunks:
            piece = bytes(s.data[pos:pos + n])
            last = pos + len(piece) >= len(s.data) or len(out) + 1 == self.burst_chunks
            out.append(_pack(req, Op.ACK, piece, offset=pos, burst_complete=int(last),
                             seq=req.seq + 1 + len(out)))
            pos += len(piece)
        return out

    def _list(self, req: _Request) -> list[bytes]:
        path = canonical_path(_c_string(req.data))
        names = self.tree.names(path)
        if names is None:
            raise _Nak(Err.FILE_NOT_FOUND)     # PX4: any opendir failure
        prefix = path.rstrip("/") + "/"
        out = bytearray()
        for name in names[req.offset:]:
            raw = self.tree.entry(prefix + name).encode("latin-1") + b"\0"
            if len(out) + len(raw) > MAX_DATA:
                break
            out += raw
        if not out:
            raise _Nak(Err.EOF)
        return [_pack(req, Op.ACK, bytes(out))]

    # ------------------------------------------------------------------ writing
    def _writing(self, req: _Request) -> _Session:
        s = self._session_for(req)
        if not s.writing:
            raise _fail(errno.EBADF)
        return s

    def _fits(self, s: _Session, end: int) -> None:
        if end > self.max_write_bytes:
            if not s.warned_size:
                s.warned_size = True
                self._notices.append(Notice(SEVERITY_WARNING, f"FTP: {s.path} over {self.max_write_bytes} "
                                                              f"bytes refused"))
            raise _fail(errno.EFBIG)

    def _write(self, req: _Request) -> list[bytes]:
        s = self._writing(req)
        end = req.offset + len(req.data)
        self._fits(s, end)
        buf = s.data
        if req.offset > len(buf):
            buf.extend(bytes(req.offset - len(buf)))        # a hole reads as zeros, as lseek + write
        buf[req.offset:end] = req.data
        s.dirty = True
        return [_pack(req, Op.ACK, struct.pack("<I", len(req.data)))]

    def _truncate(self, req: _Request) -> list[bytes]:
        """The open upload of that file is cut (or zero-extended) to ``offset`` bytes; without
        one the file is replaced now by its truncated content (one commit, as truncate(2))."""
        name = _c_string(req.data)
        f = self.tree.file(name)
        if not f.writable:
            raise _fail(errno.EROFS)
        s, length = self.session, req.offset
        if s is not None and s.writing and s.path == canonical_path(name):
            self._fits(s, length)
            del s.data[length:]
            s.data.extend(bytes(length - len(s.data)))
            s.dirty = True
            return [_pack(req, Op.ACK)]
        if length > self.max_write_bytes:
            raise _fail(errno.EFBIG)
        content = bytes(f.read())
        new = content[:length].ljust(length, b"\0")
        if new == content:
            return [_pack(req, Op.ACK)]
        why = commit(f, new)
        if why:
            self._notices.append(Notice(SEVERITY_WARNING, why))
            raise _Nak(Err.FAIL)
        return [_pack(req, Op.ACK)]


def _refused(change):
    """A handler for a change the read-only tree refuses (remove, mkdir, rmdir)."""
    def handle(server: FtpServer, req: _Request, now_us: int | None) -> list[bytes]:
        change(server.tree, _c_string(req.data))       # raises FsError
        return []
    return handle


# one handler per opcode, each (server, request, now_us) -> reply payloads
_HANDLERS = {
    Op.NONE: lambda server, req, now_us: [_pack(req, Op.ACK)],
    Op.TERMINATE_SESSION: lambda server, req, now_us: server._terminate(req),
    Op.RESET_SESSIONS: lambda server, req, now_us: server._reset(req),
    Op.LIST_DIRECTORY: lambda server, req, now_us: server._list(req),
    Op.OPEN_FILE_RO: FtpServer._open,
    Op.CREATE_FILE: FtpServer._open,
    Op.OPEN_FILE_WO: FtpServer._open,
    Op.READ_FILE: lambda server, req, now_us: server._read(req),
    Op.BURST_READ_FILE: lambda server, req, now_us: server._burst(req),
    Op.WRITE_FILE: lambda server, req, now_us: server._write(req),
    Op.TRUNCATE_FILE: lambda server, req, now_us: server._truncate(req),
    Op.CALC_FILE_CRC32: lambda server, req, now_us: server._crc32(req),
    Op.REMOVE_FILE: _refused(FileTree.remove_file),
    Op.CREATE_DIRECTORY: _refused(FileTree.make_dir),
    Op.REMOVE_DIRECTORY: _refused(FileTree.remove_dir),
    Op.RENAME: lambda server, req, now_us: server._rename(req),
}
