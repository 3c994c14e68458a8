"""A small MAVFTP client (mavlink.io/en/services/ftp.html) over a pymavlink connection.

    read_file(master, "/gains.bin")          OpenFileRO -> BurstReadFile (or ReadFile) -> TerminateSession
    write_file(master, "/gains.bin", data)   CreateFile -> WriteFile ... -> TerminateSession (the commit)
    list_dir(master, "/")                    ListDirectory from offset 0 until NAK EOF
    crc32(master, "/gains.bin")              CalcFileCRC32; ``local_crc32(data)`` is the same sum here

``master`` is a pymavlink ``mavutil`` connection (its ``target_system``/``target_component``
are used unless given) or a :class:`gcs_tools.link.Link`. Each request is resent with the same
sequence number after ``retry_s`` without an answer (the vehicle answers a repeat from memory,
without acting twice) until ``timeout_s`` for the whole operation has passed; a burst that stalls
is asked for again from the first byte still missing. The session id is the one the open ACK
gives (PX4 always 0; quadsitl echoes ours).

Any failure raises :class:`FtpError`: the NAK code name, the errno for FailErrno, and for a
refused upload the vehicle's STATUSTEXT saying why ("vehicle refused /gains.bin: gain table
refused: gain table CRC mismatch (corrupt or truncated)"). An upload that fails before its
TerminateSession ends with ResetSessions, which drops it on the vehicle: nothing half-written is
ever committed.
"""
from __future__ import annotations

import os
import random
import struct
import time
from dataclasses import dataclass

from quadsitl_common.mavftp import ERROR_NAMES, HEADER, MAX_DATA, OP_NAMES, PAYLOAD_LEN, Err, Op, crc32 as local_crc32

__all__ = ["DirEntry", "FtpError", "crc32", "list_dir", "local_crc32", "read_file", "write_file"]

RETRY_S = 0.5            # silence before a request is sent again
TEXT_WAIT_S = 1.0        # how long a refusal's STATUSTEXT may trail the NAK
WARNING = 4              # MAV_SEVERITY_WARNING: this or worse explains a refusal


class FtpError(Exception):
    """A MAVFTP operation that failed; ``code`` is the NAK code (None: no answer), ``errno``
    the vehicle's errno for FailErrno, ``reason`` the STATUSTEXT that explained a refusal."""

    def __init__(self, message: str, *, path: str = "", code: int | None = None,
                 errno: int | None = None, reason: str = ""):
        super().__init__(message)
        self.path, self.code, self.errno, self.reason = path, code, errno, reason

    @property
    def code_name(self) -> str:
        return "timeout" if self.code is None else nak_name(self.code)


@dataclass(frozen=True)
class DirEntry:
    name: str
    is_dir: bool
    size: int = 0            # bytes, files only


@dataclass(frozen=True)
class _Reply:
    seq: int
    session: int
    opcode: int
    size: int
    req_opcode: int
    burst_complete: int
    offset: int
    data: bytes

    @property
    def nak(self) -> tuple[int, int | None] | None:
        """(code, errno or None) of a NAK, None for an ACK."""
        if self.opcode != Op.NAK:
            return None
        code = self.data[0] if self.data else Err.FAIL
        return code, (self.data[1] if code == Err.FAIL_ERRNO and len(self.data) > 1 else None)


def nak_name(code: int) -> str:
    try:
        return ERROR_NAMES[Err(code)]
    except ValueError:
        return f"error {code}"


def _nak_text(code: int, err: int | None) -> str:
    if err is None:
        return nak_name(code)
    return f"{nak_name(code)} (errno {err}: {os.strerror(err)})"


class _Client:
    def __init__(self, master, *, target_system: int | None, target_component: int | None,
                 timeout_s: float, retry_s: float):
        self.conn = getattr(master, "conn", master)        # a gcs_tools Link, or the pymavlink connection
        self.ts = target_system if target_system is not None else getattr(master, "target_system", 0) or 0
        tc = target_component if target_component is not None else getattr(master, "target_component", 0) or 0
        self.tc = tc if tc or not self.ts else 1          # a known vehicle: its autopilot, else broadcast
        self._path = ""
        self.me = (self.conn.mav.srcSystem, self.conn.mav.srcComponent)
        self.deadline = time.monotonic() + timeout_s
        self.timeout_s, self.retry_s = timeout_s, retry_s
        self.seq = random.randrange(65536)      # a fresh run is never taken for a repeat of the last
        self.texts: list[tuple[int, str]] = []  # (severity, text) of whole STATUSTEXTs, in order
        self._chunks: dict[int, list[bytes]] = {}

    # -- the wire --------------------------------------------------------------------------
    def send(self, seq: int, opcode: int, *, session: int = 0, offset: int = 0, data: bytes = b"",
             size: int | None = None) -> None:
        payload = HEADER.pack(seq, session, opcode, len(data) if size is None else size, 0, 0, 0, offset) + data
        self.conn.mav.file_transfer_protocol_send(0, self.ts, self.tc, list(payload.ljust(PAYLOAD_LEN, b"\0")))

    def recv(self, timeout_s: float) -> _Reply | None:
        """The next FTP reply addressed to us (STATUSTEXTs on the way are kept), or None."""
        end = time.monotonic() + max(timeout_s, 0.0)
        while True:
            left = end - time.monotonic()
            if left <= 0:
                return None
            msg = self.conn.recv_match(type=["FILE_TRANSFER_PROTOCOL", "STATUSTEXT"], blocking=True,
                                       timeout=min(left, 0.2))
            if msg is None:
                continue
            if self.ts and msg.get_srcSystem() != self.ts:
                continue
            if msg.get_type() == "STATUSTEXT":
                self._text(msg)
                continue
            if (msg.target_system, msg.target_component) not in ((self.me[0], self.me[1]), (self.me[0], 0)):
                continue
            raw = bytes(msg.payload).ljust(PAYLOAD_LEN, b"\0")
            seq, session, opcode, size, req_opcode, burst, _, offset = HEADER.unpack_from(raw)
            data = raw[HEADER.size:HEADER.size + min(size, MAX_DATA)]
            return _Reply(seq, session, opcode, size, req_opcode, burst, offset, data)

    def _text(self, msg) -> None:
        text = msg.text if isinstance(msg.text, (bytes, bytearray)) else msg.text.encode("utf-8", "replace")
        text = bytes(text).split(b"\0", 1)[0]
        chunk_id = getattr(msg, "id", 0)
        if not chunk_id:
            self.texts.append((msg.severity, text.decode("utf-8", "replace")))
            return
        parts = self._chunks.setdefault(chunk_id, [])
        parts.append(text)
        if len(text) < 50:                      # the last chunk of a long text is the short one
            self.texts.append((msg.severity, b"".join(self._chunks.pop(chunk_id)).decode("utf-8", "replace")))

    # -- one request, one answer -----------------------------------------------------------
    def left(self) -> float:
        return self.deadline - time.monotonic()

    def request(self, opcode: int, what: str, *, session: int = 0, offset: int = 0, data: bytes = b"",
                size: int | None = None, check: bool = True) -> _Reply:
        """Send, resend with the same seq on silence, return the answer (a NAK raises unless
        ``check`` is False)."""
        seq, self.seq = self.seq, (self.seq + 1) % 65536
        want = (seq + 1) % 65536
        while True:
            self.send(seq, opcode, session=session, offset=offset, data=data, size=size)
            end = min(time.monotonic() + self.retry_s, self.deadline)
            while (left := end - time.monotonic()) > 0:
                r = self.recv(left)
                if r is not None and r.seq == want and r.req_opcode == opcode:
                    if check and r.nak:
                        raise self.error(what, r)
                    return r
            if self.left() <= 0:
                raise FtpError(f"{what}: no answer to {OP_NAMES.get(opcode, opcode)} within {self.timeout_s:g} s",
                               path=self._path)

    def error(self, what: str, r: _Reply, reason: str = "") -> FtpError:
        code, err = r.nak
        detail = reason or _nak_text(code, err)
        return FtpError(f"{what}: {detail}", path=self._path, code=code, errno=err, reason=reason)

    def open(self, opcode: int, path: str) -> tuple[int, int]:
        """(session, size) of a file opened with OpenFileRO, CreateFile or OpenFileWO."""
        self._path = path
        what = f"cannot open {path}" if opcode == Op.OPEN_FILE_RO else f"cannot write {path}"
        while True:
            r = self.request(opcode, what, data=_name(path), check=False)
            nak = r.nak
            if nak and nak[0] == Err.NO_SESSIONS_AVAILABLE and self.left() > self.retry_s:
                time.sleep(self.retry_s)           # someone else's transfer: wait for the slot
                continue
            if nak:
                raise self.error(what, r)
            size = struct.unpack_from("<I", r.data.ljust(4, b"\0"))[0]
            return r.session, size

    def terminate(self, session: int) -> _Reply:
        return self.request(Op.TERMINATE_SESSION, f"closing {self._path}", session=session, check=False)

    def quietly(self, fn, *args) -> None:
        """Clean-up that must not hide the first error (a second failure is dropped)."""
        try:
            self.deadline = max(self.deadline, time.monotonic() + 3 * self.retry_s)
            fn(*args)
        except FtpError:
            pass


def _name(path: str) -> bytes:
    raw = path.encode("ascii", "replace") if path.isascii() else b""
    if not raw or b"\0" in raw or len(raw) > MAX_DATA - 1:
        raise FtpError(f"bad remote path {path!r}: 1..{MAX_DATA - 1} ASCII characters, no NUL", path=path)
    return raw


def _client(master, timeout_s, retry_s, target_system, target_component) -> _Client:
    return _Client(master, target_system=target_system, target_component=target_component,
                   timeout_s=timeout_s, retry_s=retry_s)


# ------------------------------------------------------------------------------ the API
def read_file(master, path: str, *, timeout_s: float = 10.0, burst: bool = True, retry_s: float = RETRY_S,
              target_system: int | None = None, target_component: int | None = None) -> bytes:
    """The whole content of ``path`` on the vehicle."""
    c = _client(master, timeout_s, retry_s, target_system, target_component)
    session, size = c.open(Op.OPEN_FILE_RO, path)
    try:
        data = _burst_read(c, session, size) if burst else _plain_read(c, session, size)
    finally:
        c.quietly(c.terminate, session)
    return data


def _plain_read(c: _Client, session: int, size: int) -> bytes:
    out = bytearray()
    while len(out) < size:
        r = c.request(Op.READ_FILE, f"reading {c._path}", session=session, offset=len(out), size=MAX_DATA,
                      check=False)
        if r.nak and r.nak[0] == Err.EOF:
            break
        if r.nak:
            raise c.error(f"reading {c._path}", r)
        if not r.data:
            break
        out += r.data
    if len(out) != size:
        raise FtpError(f"reading {c._path}: {len(out)} bytes of the {size} announced", path=c._path)
    return bytes(out)


def _burst_read(c: _Client, session: int, size: int) -> bytes:
    """Bursts from the first missing byte until all ``size`` bytes are in; data is taken by
    offset, so late replies of an earlier burst still count."""
    got: dict[int, bytes] = {}
    pos = 0

    def advance() -> int:
        p = pos
        while p in got and got[p]:
            p += len(got[p])
        return p

    while pos < size:
        seq, c.seq = c.seq, (c.seq + 1) % 65536
        c.send(seq, Op.BURST_READ_FILE, session=session, offset=pos, size=MAX_DATA)
        end = min(time.monotonic() + c.retry_s, c.deadline)
        while pos < size and (left := end - time.monotonic()) > 0:
            r = c.recv(left)
            if r is None or r.req_opcode != Op.BURST_READ_FILE or r.session != session:
                continue
            end = min(time.monotonic() + c.retry_s, c.deadline)     # data flowing: wait on
            if r.nak:
                if r.nak[0] == Err.EOF:
                    if advance() >= size:
                        pos = advance()
                        break
                    if r.offset <= pos:
                        raise FtpError(f"reading {c._path}: the file ended at {pos} of {size} bytes",
                                       path=c._path)
                    continue                      # an EOF behind lost data: ask again from pos
                raise c.error(f"reading {c._path}", r)
            if r.offset + len(r.data) > size:
                raise FtpError(f"reading {c._path}: data past the {size} bytes announced", path=c._path)
            got[r.offset] = r.data
            pos = advance()
            if r.burst_complete:
                break
        if pos < size and c.left() <= 0:
            raise FtpError(f"reading {c._path}: {pos} of {size} bytes within {c.timeout_s:g} s", path=c._path)
    out, p = bytearray(), 0
    while p < size:
        out += got[p]
        p += len(got[p])
    return bytes(out[:size])


def write_file(master, path: str, data: bytes, *, timeout_s: float = 10.0, retry_s: float = RETRY_S,
               target_system: int | None = None, target_component: int | None = None) -> None:
    """Replace ``path`` on the vehicle with ``data``. The vehicle checks the whole file when
    the session closes; a refusal raises FtpError with its reason."""
    data = bytes(data)
    c = _client(master, timeout_s, retry_s, target_system, target_component)
    session, _ = c.open(Op.CREATE_FILE, path)
    try:
        for off in range(0, len(data), MAX_DATA):
            chunk = data[off:off + MAX_DATA]
            r = c.request(Op.WRITE_FILE, f"writing {path}", session=session, offset=off, data=chunk)
            written = struct.unpack_from("<I", r.data.ljust(4, b"\0"))[0]
            if written != len(chunk):
                raise FtpError(f"writing {path}: {written} of {len(chunk)} bytes written at {off}", path=path)
    except BaseException:
        c.quietly(lambda: c.request(Op.RESET_SESSIONS, "", check=False))     # drop it, commit nothing
        raise
    mark = len(c.texts)
    r = c.terminate(session)
    if r.nak is None:
        return
    reason = _reason(c, mark)
    raise c.error(f"vehicle refused {path}", r, reason)


def _reason(c: _Client, mark: int) -> str:
    """The first warning (or worse) STATUSTEXT since ``mark``, waiting a little for it."""
    end = time.monotonic() + TEXT_WAIT_S
    while True:
        for severity, text in c.texts[mark:]:
            if severity <= WARNING and text:
                return text
        left = end - time.monotonic()
        if left <= 0:
            return ""
        c.recv(min(left, 0.1))


def list_dir(master, path: str = "/", *, timeout_s: float = 10.0, retry_s: float = RETRY_S,
             target_system: int | None = None, target_component: int | None = None) -> list[DirEntry]:
    """The entries of directory ``path`` (files with their size), in the vehicle's order."""
    c = _client(master, timeout_s, retry_s, target_system, target_component)
    c._path = path
    entries: list[DirEntry] = []
    offset = 0
    while True:
        r = c.request(Op.LIST_DIRECTORY, f"cannot list {path}", offset=offset, data=_name(path), check=False)
        if r.nak and r.nak[0] == Err.EOF:
            return entries
        if r.nak:
            raise c.error(f"cannot list {path}", r)
        raw = [e for e in r.data.split(b"\0") if e]
        if not raw:
            return entries                 # an empty ACK (PX4 for an empty directory): done
        for e in raw:
            offset += 1                    # the server counts every entry, skipped ones too
            kind, text = chr(e[0]), e[1:].decode("utf-8", "replace")
            if kind == "D":
                entries.append(DirEntry(text, True))
            elif kind == "F":
                name, _, size = text.rpartition("\t")
                entries.append(DirEntry(name or size, False, int(size) if name and size.isdigit() else 0))


def crc32(master, path: str, *, timeout_s: float = 10.0, retry_s: float = RETRY_S,
          target_system: int | None = None, target_component: int | None = None) -> int:
    """The vehicle's CRC32 of ``path`` (PX4's: compare with ``local_crc32(data)``)."""
    c = _client(master, timeout_s, retry_s, target_system, target_component)
    c._path = path
    r = c.request(Op.CALC_FILE_CRC32, f"no CRC32 of {path}", data=_name(path))
    if len(r.data) < 4:
        raise FtpError(f"no CRC32 of {path}: a {len(r.data)}-byte answer", path=path)
    return struct.unpack_from("<I", r.data)[0]
