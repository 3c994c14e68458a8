"""The virtual file system the MAVFTP server (``ftp.py``) serves: its files, its directories
and the rules of what may change.

Files are objects of the :class:`VirtualFile` protocol. Reading gives the whole current content;
a writable file is replaced only through ``commit(data)``, called once with the whole new
content, so a file is never half-replaced. The tree is read-only except for replacing the
writable files: remove, create a new name, mkdir, rmdir and rename are refused with the errno
a read-only mount gives (EROFS), or the one that says why the path is wrong.

Paths: ``gains.bin``, ``/gains.bin`` and ``/fs/microsd/gains.bin`` (PX4's SD card root) are the
same file; ``//``, ``.`` and ``..`` are normalised, a trailing ``/`` ignored, names are
case-sensitive. ``/`` lists the canonical names only.
"""
from __future__ import annotations

import errno
import posixpath
from typing import Iterable, Mapping, Protocol

from quadsitl_common.mavftp import MAX_DATA

ROOT_ALIASES = ("/fs/microsd",)         # PX4 (NuttX) keeps files on the SD card there


class VirtualFile(Protocol):
    """A file the server serves. ``read()`` is the whole current content; when ``writable``,
    ``commit(data)`` replaces it whole and returns None, or the reason it refused (and then
    leaves the content as it was). Optional: ``size()`` (a listing then need not read a big
    file) and ``read_query(query)``, the content for ``path?query`` (PX4's
    ``@PARAM/param.pck?withdefaults=1``); without it a path with a query is not found."""
    path: str
    writable: bool

    def read(self) -> bytes: ...

    def commit(self, data: bytes) -> str | None: ...


class FsError(Exception):
    """A refused file-system operation; `errno` says why, as the POSIX call would."""

    def __init__(self, err: int) -> None:
        super().__init__(err, errno.errorcode.get(err, str(err)))
        self.errno = err


def canonical_path(name: str) -> str:
    """The served name of a requested path (see the module docstring)."""
    p = posixpath.normpath("/" + name.lstrip("/"))
    for root in ROOT_ALIASES:
        if p == root or p.startswith(root + "/"):
            p = p[len(root):] or "/"
    return p


def commit(f: VirtualFile, data: bytes) -> str | None:
    """Replace `f` by `data`: None, or why it was refused (a file's exception included)."""
    try:
        why = f.commit(data)
    except Exception as exc:  # noqa: BLE001 - the file is unchanged; say why
        return f"{f.path} not written: {type(exc).__name__}: {exc}"[:200]
    return None if why is None else (str(why) or "refused")


class FileTree:
    """``files`` (a mapping from served path to file, or the files themselves, served at their
    ``path``) and the directories their paths imply."""

    def __init__(self, files: Mapping[str, VirtualFile] | Iterable[VirtualFile] = ()) -> None:
        items = files.items() if isinstance(files, Mapping) else ((f.path, f) for f in files)
        self.files: dict[str, VirtualFile] = {}
        for path, f in items:
            key = canonical_path(path)
            # a listing entry (type letter, name, tab, size, NUL) must fit one reply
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

    # ------------------------------------------------------------------ lookups
    def file(self, name: str) -> VirtualFile:
        path = canonical_path(name)
        f = self.files.get(path)
        if f is not None:
            return f
        raise FsError(errno.EISDIR if path in self.dirs else errno.ENOENT)

    def open_read(self, name: str) -> tuple[VirtualFile, bytes]:
        """The file at `name` and its content, a ``?query`` after the path given to the file."""
        base, q, query = name.partition("?")
        f = self.file(base)
        if not q:
            return f, bytes(f.read())
        read_query = getattr(f, "read_query", None)
        if read_query is None:
            raise FsError(errno.ENOENT)         # a name with a '?' that no file takes
        return f, bytes(read_query(query))

    def writable_file(self, name: str) -> VirtualFile:
        """The file at `name` to replace (open for writing, truncate)."""
        path = canonical_path(name)
        f = self.files.get(path)
        if f is None:       # a new name: the directory cannot take it
            parent = posixpath.dirname(path)
            raise FsError(errno.EISDIR if path in self.dirs else
                          errno.EROFS if parent in self.dirs else errno.ENOENT)
        if not f.writable:
            raise FsError(errno.EROFS)
        return f

    def names(self, path: str) -> list[str] | None:
        """The sorted names in directory `path` (canonical), or None if it is not one."""
        if path not in self.dirs:
            return None
        prefix = path.rstrip("/") + "/"
        return sorted({p[len(prefix):].split("/", 1)[0] for p in (*self.files, *self.dirs)
                       if p.startswith(prefix) and p != prefix})

    def entry(self, path: str) -> str:
        """A listing line of `path`: ``D<name>`` or ``F<name>\\t<size>``."""
        name = posixpath.basename(path)
        if path in self.dirs:
            return f"D{name}"
        f = self.files[path]
        size = getattr(f, "size", None)
        return f"F{name}\t{size() if size is not None else len(f.read())}"

    # ------------------------------------------------------------------ refused changes
    def _exists(self, path: str) -> bool:
        return path in self.files or path in self.dirs

    def remove_file(self, name: str) -> None:
        path = canonical_path(name)
        raise FsError(errno.EISDIR if path in self.dirs else
                      errno.EROFS if self._exists(path) else errno.ENOENT)

    def make_dir(self, name: str) -> None:
        path = canonical_path(name)
        parent = posixpath.dirname(path)
        raise FsError(errno.EEXIST if self._exists(path) else
                      errno.EROFS if parent in self.dirs else errno.ENOENT)

    def remove_dir(self, name: str) -> None:
        path = canonical_path(name)
        raise FsError(errno.ENOTDIR if path in self.files else
                      errno.EROFS if self._exists(path) else errno.ENOENT)

    def rename(self, old: str, new: str | None) -> None:
        """`new` None: the request named no new name (EINVAL, as PX4)."""
        if new is None:
            raise FsError(errno.EINVAL)
        raise FsError(errno.EROFS if self._exists(canonical_path(old)) else errno.ENOENT)
