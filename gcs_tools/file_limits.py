"""How large a file each ground tool reads, in one place, and the one way they read it.

A reader asks for its file through :func:`read_bytes_limited` / :func:`read_text_limited`,
which look at the size first (``fstat`` on the open file, so nothing is read yet) and refuse
a file over its limit with the reader's own error naming the file, its size and the limit.
What is read is read in chunks up to the limit, so a file that grows while it is read (or a
FIFO, whose size ``fstat`` does not know) still costs at most the limit in memory.

The limits are generous for every real file and small next to a machine's memory: the
largest mission a vehicle holds (pixhawk, 2000 items) is about 1 MB as a .plan, a full PX4
parameter file is under 100 kB, a gain table or EEPROM image is at most 16 kB.
A tlog is streamed message by message (pymavlink reads it in records), but the flight-log
reader keeps every message's fields, so it too has a stated cap, the only one that is large.
"""
from __future__ import annotations

import os
from pathlib import Path
from typing import Callable

MiB = 1024 * 1024

MISSION_FILE_MAX_BYTES = 16 * MiB      # .waypoints, .plan, GeoJSON / CSV polylines
PARAMS_FILE_MAX_BYTES = 4 * MiB        # .params (QGroundControl / MAVProxy)
GAINS_FILE_MAX_BYTES = 1 * MiB         # a gain table file or an EEPROM image (16 kB at most)
CAMPAIGN_FILE_MAX_BYTES = 4 * MiB      # a campaign .toml
TLOG_MAX_BYTES = 512 * MiB             # what tlog_reader.load keeps in memory (about 10x the file)

_CHUNK_BYTES = 1 * MiB


class FileTooLarge(ValueError):
    """A file over its reader's limit (the default error when the reader names none)."""


def size_text(n_bytes: int) -> str:
    """``104857600 bytes (100.0 MiB)``: exact, and readable."""
    if n_bytes >= MiB:
        return f"{n_bytes} bytes ({n_bytes / MiB:.1f} MiB)"
    return f"{n_bytes} bytes"


def too_large_reason(what: str, size_bytes: int | None, max_bytes: int) -> str:
    """The words every refusal uses: what the file is, its size and the limit."""
    size = f"is {size_text(size_bytes)}" if size_bytes is not None else "is larger than that"
    return f"{what} {size}; the limit is {size_text(max_bytes)}"


def check_size(path: str | os.PathLike, max_bytes: int, what: str,
               error: Callable[[str], Exception] | None = None) -> int:
    """The size of ``path`` in bytes; raises ``error(reason)`` when it is over ``max_bytes``.

    For readers that stream the file themselves (pymavlink): nothing is read.
    """
    size = os.stat(path).st_size
    if size > max_bytes:
        raise _error(path, error)(too_large_reason(what, size, max_bytes))
    return size


def read_bytes_limited(path: str | os.PathLike, max_bytes: int, what: str,
                       error: Callable[[str], Exception] | None = None) -> bytes:
    """The bytes of ``path``, at most ``max_bytes`` of them.

    Parameters
    ----------
    path : str or PathLike
    max_bytes : int
        The reader's limit (one of the ``*_MAX_BYTES`` above).
    what : str
        What the file is, for the message ("mission file", "parameter file").
    error : callable, optional
        Makes the reader's own exception from the reason text (default: ``FileTooLarge``
        with ``"<path>: <reason>"``).

    Raises
    ------
    the reader's error
        The file is over ``max_bytes`` (by ``fstat`` before any read, or while reading).
    OSError
        As ``open`` raises it (missing file, no permission): each reader words those itself.
    """
    make = _error(path, error)
    with open(path, "rb") as f:
        size = os.fstat(f.fileno()).st_size
        if size > max_bytes:
            raise make(too_large_reason(what, size, max_bytes))
        chunks, total = [], 0
        while True:
            chunk = f.read(min(_CHUNK_BYTES, max_bytes + 1 - total))
            if not chunk:
                break
            chunks.append(chunk)
            total += len(chunk)
            if total > max_bytes:      # grew since fstat, or a pipe
                raise make(too_large_reason(what, None, max_bytes))
    return b"".join(chunks)


def read_text_limited(path: str | os.PathLike, max_bytes: int, what: str,
                      error: Callable[[str], Exception] | None = None, *,
                      encoding: str = "utf-8-sig") -> str:
    """:func:`read_bytes_limited`, decoded (``UnicodeDecodeError`` as ``bytes.decode`` raises it)."""
    return read_bytes_limited(path, max_bytes, what, error).decode(encoding)


def _error(path, error: Callable[[str], Exception] | None) -> Callable[[str], Exception]:
    if error is not None:
        return error
    return lambda reason: FileTooLarge(f"{Path(path)}: {reason}")
