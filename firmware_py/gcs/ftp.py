"""MAVFTP server (mavlink.io/en/services/ftp.html) over a small virtual file system, PX4 flavour.

Pure logic: :meth:`FtpServer.handle` takes one FILE_TRANSFER_PROTOCOL payload and returns an
:class:`FtpResult` (the reply payloads, STATUSTEXTs to send, and what to count as bad input);
the GCS services encode and send them. No sockets, no clock (the caller passes its time).

Files are objects of the :class:`VirtualFile` protocol. Reading gives the whole current content;
a writable file is replaced only through ``commit(data)``, called once with the whole new
content, so a file is never half-replaced:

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

Paths: ``gains.bin``, ``/gains.bin`` and ``/fs/microsd/gains.bin`` (PX4's SD card root) are the
same file; ``//``, ``.`` and ``..`` are normalised, a trailing ``/`` ignored, names are
case-sensitive and end at the first NUL. ``/`` lists the canonical names only. Anything else,
MAVProxy's ``@PARAM/param.pck`` included, is FileNotFound, so MAVProxy falls back to the
parameter protocol at once.
"""
from __future__ import annotations

import errno
import posixpath
import struct
from dataclasses import dataclass
from typing import Iterable, Mapping, Protocol

from quadsitl_common.mavftp import HEADER, MAX_DATA, OP_NAMES, PAYLOAD_LEN, Err, Op, crc32

ROOT_ALIASES = ("/fs/microsd",)         # PX4 (NuttX) keeps files on the SD card there
MAX_WRITE_BYTES = 64 * 1024             # a write buffer grows no further
BURST_CHUNKS = 16                       # replies per BurstReadFile request
SESSION_IDLE_US = 10_000_000            # PX4 closes a session idle this long
SEVERITY_WARNING = 4                    # MAV_SEVERITY_WARNING
SEVERITY_INFO = 6                       # MAV_SEVERITY_INFO


class VirtualFile(Protocol):
    """A file the server serves. ``read()`` is the whole current content; when ``writable``,
    ``commit(data)`` replaces it whole and returns None, or the reason it refused (and then
    leaves the content as it was)."""
    path: str
    writable: bool

    def read(self) -> bytes: ...

    def commit(self, data: bytes) -> str | None: ...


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


def canonical_path(name: str) -> str:
    """The served name of a requested path (see the module docstring)."""
    p = posixpath.normpath("/" + name.lstrip("/"))
    for root in ROOT_ALIASES:
        if p == root or p.startswith(root + "/"):
            p = p[len(root):] or "/"
    return p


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
    file, or the files themselves, served at their ``path``)."""

    def __init__(self, files: Mapping[str, VirtualFile] | Iterable[VirtualFile] = (), *,
                 max_write_bytes: int = MAX_WRITE_BYTES, burst_chunks: int = BURST_CHUNKS,
                 session_idle_us: int = SESSION_IDLE_US):
        items = files.items() if isinstance(files, Mapping) else ((f.path, f) for f in files)
        self.files: dict[str, VirtualFile] = {}
        for path, f in items:
            key = canonical_path(path)
            if key == "/" or key in self.files or len(posixpath.basename(key)) > MAX_DATA - 20:
                raise ValueError(f"cannot serve a file at {path!r}")
            self.files[key] = f
        self.dirs: set[str] = {"/"}
        for key in self.files:
            d = posixpath.dirname(key)
            while d not in self.dirs:
                self.dirs.add(d)
                d = posixpath.dirname(d)
        if self.dirs & set(self.files):
            raise ValueError("a served path is both a file and a directory")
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
            if self.session is not None and now_us is not None:
                self.session.last_us = now_us
            return self._last[1]            # a retransmission: the same answer, nothing done again
        self._notices = []
        try:
            if size > MAX_DATA:
                raise _Nak(Err.INVALID_DATA_SIZE)
            replies = self._dispatch(req, now_us)
        except _Nak as nak:
            body = bytes([nak.code]) if nak.err is None else bytes([nak.code, nak.err & 0xFF])
            replies = [_pack(req, Op.NAK, body)]
        except Exception as exc:  # noqa: BLE001 - a file's bug must not stop the flight loop
            self._notices.append(Notice(SEVERITY_WARNING, f"FTP: {OP_NAMES.get(opcode, opcode)} failed: "
                                                          f"{type(exc).__name__}: {exc}"[:200]))
            replies = [_pack(req, Op.NAK, bytes([Err.FAIL]))]
        if self.session is not None and now_us is not None:
            self.session.last_us = now_us
        result = FtpResult(tuple(replies), tuple(self._notices))
        self._last = (key, result)
        return result

    def _dispatch(self, req: _Request, now_us: int | None) -> list[bytes]:
        op = req.opcode
        if op == Op.NONE:
            return [_pack(req, Op.ACK)]
        if op == Op.TERMINATE_SESSION:
            return self._terminate(req)
        if op == Op.RESET_SESSIONS:
            self._drop_session("sessions reset")
            return [_pack(req, Op.ACK)]
        if op == Op.LIST_DIRECTORY:
            return self._list(req)
        if op in (Op.OPEN_FILE_RO, Op.CREATE_FILE, Op.OPEN_FILE_WO):
            return self._open(req, now_us)
        if op == Op.READ_FILE:
            return self._read(req)
        if op == Op.BURST_READ_FILE:
            return self._burst(req)
        if op == Op.WRITE_FILE:
            return self._write(req)
        if op == Op.TRUNCATE_FILE:
            return self._truncate(req)
        if op == Op.CALC_FILE_CRC32:
            f = self._file(_c_string(req.data))
            return [_pack(req, Op.ACK, struct.pack("<I", crc32(bytes(f.read()))))]
        if op in (Op.REMOVE_FILE, Op.CREATE_DIRECTORY, Op.REMOVE_DIRECTORY, Op.RENAME):
            self._read_only_change(req)
        raise _Nak(Err.UNKNOWN_COMMAND)

    # ------------------------------------------------------------------ paths
    def _file(self, name: str) -> VirtualFile:
        path = canonical_path(name)
        f = self.files.get(path)
        if f is not None:
            return f
        raise _fail(errno.EISDIR if path in self.dirs else errno.ENOENT)

    def _read_only_change(self, req: _Request) -> None:
        """Remove, mkdir, rmdir, rename: nothing but the files' content can change here."""
        name = _c_string(req.data)
        path = canonical_path(name)
        exists = path in self.files or path in self.dirs
        if req.opcode == Op.REMOVE_FILE:
            raise _fail(errno.EISDIR if path in self.dirs else errno.EROFS if exists else errno.ENOENT)
        if req.opcode == Op.CREATE_DIRECTORY:
            parent = posixpath.dirname(path)
            raise _fail(errno.EEXIST if exists else errno.EROFS if parent in self.dirs else errno.ENOENT)
        if req.opcode == Op.REMOVE_DIRECTORY:
            raise _fail(errno.ENOTDIR if path in self.files else errno.EROFS if exists else errno.ENOENT)
        # Rename: "old\0new"; without the new name EINVAL, as PX4
        if len(name.encode("latin-1")) >= len(req.data):
            raise _fail(errno.EINVAL)
        raise _fail(errno.EROFS if exists else errno.ENOENT)

    # ------------------------------------------------------------------ sessions
    def _open(self, req: _Request, now_us: int | None) -> list[bytes]:
        s = self.session
        if s is not None:
            idle = (now_us is not None and s.last_us is not None and
                    now_us - s.last_us > self.session_idle_us)
            if not idle:
                raise _Nak(Err.NO_SESSIONS_AVAILABLE)
            self._drop_session(f"no request for {self.session_idle_us / 1e6:g} s")
        name = _c_string(req.data)
        path = canonical_path(name)
        f = self.files.get(path)
        if req.opcode == Op.OPEN_FILE_RO:
            f = self._file(name)
            data: bytes | bytearray = bytes(f.read())
            writing, dirty = False, False
        else:
            if f is None:       # a new name: the directory cannot take it
                parent = posixpath.dirname(path)
                raise _fail(errno.EISDIR if path in self.dirs else
                            errno.EROFS if parent in self.dirs else errno.ENOENT)
            if not f.writable:
                raise _fail(errno.EROFS)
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
        why = self._commit(s.file, bytes(s.data))
        if why:
            self._notices.append(Notice(SEVERITY_WARNING, why))
            return [_pack(req, Op.NAK, bytes([Err.FAIL]))]
        self._notices.append(Notice(SEVERITY_INFO, f"FTP: {s.path} written ({len(s.data)} bytes)"))
        return [_pack(req, Op.ACK)]

    @staticmethod
    def _commit(f: VirtualFile, data: bytes) -> str | None:
        try:
            why = f.commit(data)
        except Exception as exc:  # noqa: BLE001 - the file is unchanged; say why
            return f"{f.path} not written: {type(exc).__name__}: {exc}"[:200]
        return None if why is None else (str(why) or "refused")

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
        if path not in self.dirs:
            raise _Nak(Err.FILE_NOT_FOUND)     # PX4: any opendir failure
        prefix = path.rstrip("/") + "/"
        names = sorted({p[len(prefix):].split("/", 1)[0] for p in (*self.files, *self.dirs)
                        if p.startswith(prefix) and p != prefix})
        out = bytearray()
        for name in names[req.offset:]:
            full = prefix + name
            entry = f"D{name}" if full in self.dirs else f"F{name}\t{len(self.files[full].read())}"
            raw = entry.encode("latin-1") + b"\0"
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
        f = self._file(name)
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
        why = self._commit(f, new)
        if why:
            self._notices.append(Notice(SEVERITY_WARNING, why))
            raise _Nak(Err.FAIL)
        return [_pack(req, Op.ACK)]
