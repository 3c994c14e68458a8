"""Storage implementations: a RAM fake and a file-backed EEPROM like ArduPilot SITL's eeprom.bin.

Both keep the whole image in RAM (reads never touch the medium, as on a real board where
the driver caches the chip) and write back only the lines that changed, on `flush()`.
A line is the unit the medium is written in; counting writes per line gives the wear a
real EEPROM (about 1e5 cycles per cell) would see.

Power loss is emulated with a byte budget: `fault_after_bytes=N` lets N more bytes of line
data reach the medium, then the flush that would exceed it writes only up to the budget
and calls `on_fault` (default `os._exit(70)`, i.e. the process dies mid-write; `kill_process`
makes it a SIGKILL, the death a power cut or the OOM killer gives). Tests pass a callable
that raises instead, then reopen the file to see what survived.

This is the only module of the firmware that touches files.
"""
from __future__ import annotations

import os
import signal
from pathlib import Path
from typing import Callable

from . import StorageError

LINE_BYTES = 64          # ArduPilot SITL/ChibiOS use 1 << 5 .. 1 << 9 byte lines; 64 is an EEPROM page
ERASED = 0xFF            # what an erased EEPROM cell reads
FAULT_EXIT_CODE = 70     # EX_SOFTWARE: what a test runner sees when the default power cut fires


class PowerCut(StorageError, RuntimeError):
    """The emulated power was cut during a flush; the storage must not be used again."""


class StorageFileMismatch(OSError):
    """The image file exists but has the wrong size (another board, or damaged).

    Never silently truncated or padded: the caller moves it aside (`move_aside`) and starts
    on an erased image, so the evidence is kept.
    """

    def __init__(self, path: Path, expected_bytes: int, actual_bytes: int) -> None:
        super().__init__(f"{path}: image file has {actual_bytes} bytes, the board expects "
                         f"{expected_bytes}")
        self.path = path
        self.expected_bytes = expected_bytes
        self.actual_bytes = actual_bytes


def _exit_process() -> None:
    os._exit(FAULT_EXIT_CODE)


def kill_process() -> None:
    """The power cut as a SIGKILL of this process: no handler, no flush, no exit code of ours."""
    os.kill(os.getpid(), signal.SIGKILL)


def move_aside(path: str | os.PathLike) -> Path | None:
    """Rename a bad image file to ``<name>.bad-<n>`` (smallest free n >= 1).

    Returns
    -------
    Path or None
        The new name, or None when there was no file to move.
    """
    path = Path(path)
    if not path.exists():
        return None
    n = 1
    while path.with_name(f"{path.name}.bad-{n}").exists():
        n += 1
    target = path.with_name(f"{path.name}.bad-{n}")
    os.replace(path, target)
    return target


class _LineStorage:
    """RAM image with per-line dirty flags, wear counters and the power-cut budget.

    Subclasses provide `_write_chunks(chunks)`, which puts (offset, bytes) runs on the medium.
    """

    def __init__(self, size: int, image: bytes | None, line_bytes: int,
                 fault_after_bytes: int | None, on_fault: Callable[[], None] | None) -> None:
        if size <= 0 or line_bytes <= 0:
            raise ValueError(f"size ({size}) and line_bytes ({line_bytes}) must be positive")
        self.size = size
        self.line_bytes = line_bytes
        self._image = bytearray(image) if image is not None else bytearray([ERASED]) * size
        if len(self._image) != size:
            raise ValueError(f"image has {len(self._image)} bytes, expected {size}")
        n_lines = -(-size // line_bytes)
        self._dirty: set[int] = set()
        self._wear = [0] * n_lines
        self._budget = fault_after_bytes
        self._on_fault = on_fault if on_fault is not None else _exit_process
        self._dead = False

    # -- Storage protocol ---------------------------------------------------------------
    def read_block(self, offset: int, n: int) -> bytes:
        self._check(offset, n)
        return bytes(self._image[offset:offset + n])

    def write_block(self, offset: int, data: bytes) -> None:
        data = bytes(data)
        self._check(offset, len(data))
        end = offset + len(data)
        # Only lines whose bytes change get dirty (as ChibiOS Storage does): rewriting the
        # same value costs no wear.
        if self._image[offset:end] == data:
            return
        for line in range(offset // self.line_bytes, (end - 1) // self.line_bytes + 1):
            lo, hi = max(offset, line * self.line_bytes), min(end, (line + 1) * self.line_bytes)
            if self._image[lo:hi] != data[lo - offset:hi - offset]:
                self._dirty.add(line)
        self._image[offset:end] = data

    def flush(self) -> None:
        """Write the dirty lines to the medium, in offset order, then make them durable."""
        self._check_alive()
        if not self._dirty:
            return
        chunks = self._dirty_runs()
        cut = False
        if self._budget is not None:
            chunks, cut = self._apply_budget(chunks)
        touched = {line for off, data in chunks
                   for line in range(off // self.line_bytes,
                                     (off + len(data) - 1) // self.line_bytes + 1)}
        if chunks:
            self._write_chunks(chunks)
        for line in touched:
            self._wear[line] += 1
        if cut:
            self._dead = True
            self._on_fault()
            raise PowerCut("power cut during flush (fault_after_bytes reached)")
        self._dirty.clear()

    # -- wear -----------------------------------------------------------------------------
    def wear(self) -> list[int]:
        """Writes to the medium per line since this object was created (line i = bytes
        [i*line_bytes, (i+1)*line_bytes)). Not persisted: it measures one session."""
        return list(self._wear)

    def wear_max(self) -> int:
        return max(self._wear)

    def dirty_lines(self) -> list[int]:
        return sorted(self._dirty)

    # -- internals ------------------------------------------------------------------------
    def _check(self, offset: int, n: int) -> None:
        self._check_alive()
        if offset < 0 or n < 0 or offset + n > self.size:
            raise ValueError(f"access [{offset}, {offset + n}) outside the {self.size}-byte image")

    def _check_alive(self) -> None:
        if self._dead:
            raise PowerCut("storage lost power during a flush; reopen it")

    def _dirty_runs(self) -> list[tuple[int, bytes]]:
        runs: list[tuple[int, int]] = []
        for line in sorted(self._dirty):
            lo, hi = line * self.line_bytes, min((line + 1) * self.line_bytes, self.size)
            if runs and runs[-1][1] == lo:
                runs[-1] = (runs[-1][0], hi)
            else:
                runs.append((lo, hi))
        return [(lo, bytes(self._image[lo:hi])) for lo, hi in runs]

    def _apply_budget(self, chunks: list[tuple[int, bytes]]) -> tuple[list[tuple[int, bytes]], bool]:
        kept: list[tuple[int, bytes]] = []
        for off, data in chunks:
            if len(data) > self._budget:
                if self._budget:
                    kept.append((off, data[:self._budget]))
                self._budget = 0
                return kept, True
            kept.append((off, data))
            self._budget -= len(data)
        return kept, False

    def _erase_ram(self) -> None:
        self._image[:] = bytes([ERASED]) * self.size
        self._dirty.clear()

    def _write_chunks(self, chunks: list[tuple[int, bytes]]) -> None:
        raise NotImplementedError


class MemoryStorage(_LineStorage):
    """A Storage held in RAM, for tests. `durable` is what would survive a power cut.

    Parameters
    ----------
    size : int
        Image size in bytes.
    image : bytes, optional
        Initial content (default: erased, all 0xFF).
    fault_after_bytes, on_fault
        Power-cut emulation, as for `FileStorage`.
    """

    def __init__(self, size: int, image: bytes | None = None, *, line_bytes: int = LINE_BYTES,
                 fault_after_bytes: int | None = None,
                 on_fault: Callable[[], None] | None = None) -> None:
        super().__init__(size, image, line_bytes, fault_after_bytes, on_fault)
        self.durable = bytearray(self._image)
        self.set_aside_images: list[bytes] = []

    def _write_chunks(self, chunks: list[tuple[int, bytes]]) -> None:
        for off, data in chunks:
            self.durable[off:off + len(data)] = data

    def reboot(self) -> "MemoryStorage":
        """A new storage holding only what reached the medium (unflushed writes are lost)."""
        return MemoryStorage(self.size, bytes(self.durable), line_bytes=self.line_bytes)

    def set_aside(self) -> str:
        """Keep the current image in `set_aside_images` and start over erased."""
        self.set_aside_images.append(bytes(self.durable))
        self._erase_ram()
        self.durable = bytearray(self._image)
        return f"memory:set_aside_images[{len(self.set_aside_images) - 1}]"


class FileStorage(_LineStorage):
    """A Storage persisted to a file of exactly `size` bytes (ArduPilot SITL's eeprom.bin).

    Parameters
    ----------
    path : str or PathLike
        Image file. Missing = an erased (0xFF) image; the file is created on the first flush.
    size : int
        Image size in bytes (the board profile).
    line_bytes : int
        Write-back granularity; also the unit of the wear counters.
    fault_after_bytes : int, optional
        Power-cut emulation: only this many more bytes of line data reach the file; the
        flush that would exceed it writes up to the budget, fsyncs, then calls `on_fault`.
    on_fault : callable, optional
        Called at the power cut (default `os._exit(70)`). If it returns, `flush` raises
        `PowerCut` and the object refuses further use.

    Raises
    ------
    StorageFileMismatch
        The file exists with another size. It is left untouched.
    """

    def __init__(self, path: str | os.PathLike, size: int, *, line_bytes: int = LINE_BYTES,
                 fault_after_bytes: int | None = None,
                 on_fault: Callable[[], None] | None = None) -> None:
        self.path = Path(path)
        image = None
        self.existed = self.path.exists()
        if self.existed:
            actual = self.path.stat().st_size
            if actual != size:
                raise StorageFileMismatch(self.path, size, actual)
            image = self.path.read_bytes()
        super().__init__(size, image, line_bytes, fault_after_bytes, on_fault)

    def _write_chunks(self, chunks: list[tuple[int, bytes]]) -> None:
        if not self.path.exists():
            self._create_erased()
        with open(self.path, "r+b") as f:
            for off, data in chunks:
                f.seek(off)
                f.write(data)
            f.flush()
            os.fsync(f.fileno())

    def _create_erased(self) -> None:
        # The erased file is made durable before any line lands in it, so a cut during
        # the first flush still leaves a file of the right size.
        with open(self.path, "xb") as f:
            f.write(bytes([ERASED]) * self.size)
            f.flush()
            os.fsync(f.fileno())
        _fsync_dir(self.path.parent)

    def set_aside(self) -> Path | None:
        """Move the file to ``<name>.bad-<n>`` and continue on an erased image.

        The firmware calls this when the image is corrupt or foreign, before formatting.
        """
        self._check_alive()
        moved = move_aside(self.path)
        self._erase_ram()
        return moved


def _fsync_dir(directory: Path) -> None:
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return                      # not supported on this platform; the data is synced
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)
