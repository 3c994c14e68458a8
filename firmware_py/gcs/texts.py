"""Quoting what a sender sent inside a STATUSTEXT: escaped and short.

A STATUSTEXT goes to every link, so a text that repeats a sender's bytes must not carry them
raw: non-printable characters and invalid UTF-8 become ``\\xNN`` (a reader sees exactly what
arrived, a terminal is never driven by it), and the quote is cut, ending in "...", so that the
whole text fits one STATUSTEXT (50 bytes) instead of being chunked for the sake of junk.
"""
from __future__ import annotations

STATUSTEXT_BYTES = 50               # MAVLink STATUSTEXT.text
ELLIPSIS = "..."


def escape(raw: bytes | str) -> str:
    """`raw` as printable ASCII: printable ASCII kept, everything else (control characters,
    non-ASCII, invalid UTF-8) as ``\\xNN`` per byte of its UTF-8 form; a backslash doubled."""
    return "".join(_units(raw))


def quote(raw: bytes | str, room: int) -> str:
    """`raw` escaped and, if longer than `room` characters, cut to fit with "..." (never
    inside an escape sequence)."""
    units = _units(raw)
    if sum(map(len, units)) <= room:
        return "".join(units)
    out, used = [], len(ELLIPSIS)
    for u in units:
        if used + len(u) > room:
            break
        out.append(u)
        used += len(u)
    return "".join(out) + ELLIPSIS


def fitted(prefix: str, raw: bytes | str, suffix: str = "") -> str:
    """``prefix + quote(raw) + suffix`` in one STATUSTEXT (the quote shortened to fit)."""
    room = STATUSTEXT_BYTES - len(prefix.encode()) - len(suffix.encode())
    return f"{prefix}{quote(raw, max(room, len(ELLIPSIS)))}{suffix}"


def _units(raw: bytes | str) -> list[str]:
    """One printable unit per byte: the character, ``\\\\`` or ``\\xNN``."""
    data = raw.encode("utf-8", "surrogateescape") if isinstance(raw, str) else bytes(raw)
    return [_UNIT[b] for b in data]


_UNIT = [chr(b) if 0x20 <= b < 0x7F and b != 0x5C else ("\\\\" if b == 0x5C else f"\\x{b:02x}")
         for b in range(256)]
