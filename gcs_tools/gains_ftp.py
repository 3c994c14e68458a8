"""``quadsitl gains upload|download|verify``: the vehicle's gain table over MAVFTP (/gains.bin).

The vehicle checks what it receives (decodes, fits its board, stable at its loop rate, never
while armed); these commands check the same here first and print the vehicle's reason when it
refuses. The offline side (design, show, write) is gcs_tools/gains.py.
"""
from __future__ import annotations

import sys
from pathlib import Path

from firmware_py.storage.gain_file import GAINS_PATH
from firmware_py.storage.gains import GainTableError, decode_table

from . import gains_format as fmt
from .link import Link, LinkError


class GainsFtpError(Exception):
    """The transfer failed or was refused; the message says why (exit 1)."""


def _connect(args) -> Link:
    try:
        link = Link.from_args(args)
        link.wait_heartbeat()
    except LinkError as exc:
        raise GainsFtpError(str(exc)) from None
    return link


def _ftp():
    from . import ftp_client
    return ftp_client


def _download(args) -> tuple[bytes, int]:
    ftp = _ftp()
    link = _connect(args)
    try:
        data = ftp.read_file(link, GAINS_PATH, timeout_s=args.timeout)
        return data, link.target_system
    except ftp.FtpError as exc:
        raise GainsFtpError(str(exc)) from None
    finally:
        link.close()


def run_upload(args) -> int:
    data, what = fmt.read_table_bytes(args.file)
    if not args.force:
        try:
            entries = fmt.decode_entries(data, str(args.file))
        except fmt.TableFileError as exc:
            raise GainsFtpError(f"{exc}; nothing sent (--force sends it anyway)") from None
        caps = fmt.board_capacities()
        boards = [args.board] if args.board else list(caps)
        fits = [b for b in boards if len(data) <= caps[b]]
        if not fits:
            raise GainsFtpError(f"{args.file}: the table needs {len(data)} bytes, more than the gains area of "
                        f"{' or '.join(f'{b} ({caps[b]} bytes)' for b in boards)}; nothing sent "
                        f"(--force sends it anyway)")
        if not args.board and len(fits) < len(caps):
            print(f"quadsitl gains upload: note: {len(data)} bytes fit {', '.join(fits)} only, not "
                  f"{', '.join(b for b in caps if b not in fits)}", file=sys.stderr)
    else:
        entries = None
    ftp = _ftp()
    link = _connect(args)
    try:
        ftp.write_file(link, GAINS_PATH, data, timeout_s=args.timeout)
    except ftp.FtpError as exc:
        raise GainsFtpError(f"{exc} (the vehicle keeps its table)") from None
    finally:
        link.close()
    count = f"{fmt.entries_text(len(entries))}, " if entries else ""
    print(f"uploaded {args.file} to {GAINS_PATH} on system {link.target_system}: {count}{len(data)} bytes, "
          f"CRC32 {fmt.crc_text(data)}; the vehicle flies it from its next arming")
    return 0


def run_download(args) -> int:
    data, sysid = _download(args)
    if not data:
        raise GainsFtpError(f"system {sysid} has no gain table ({GAINS_PATH} is empty)")
    target = args.file if args.file is not None else Path(GAINS_PATH).name
    summary = f"{len(data)} bytes, CRC32 {fmt.crc_text(data)}"
    try:
        summary = f"{fmt.entries_text(len(decode_table(data)))}, " + summary
    except GainTableError as exc:
        print(f"quadsitl gains download: warning: the vehicle's table does not decode here: {exc}",
              file=sys.stderr)
    if str(target) == "-":
        sys.stdout.buffer.write(data)
        sys.stdout.flush()
    else:
        fmt.write_bytes(target, data)
    print(f"downloaded {GAINS_PATH} from system {sysid} to {'stdout' if str(target) == '-' else target}: "
          f"{summary}", file=sys.stderr if str(target) == "-" else sys.stdout)
    return 0


def run_verify(args) -> int:
    expected, _ = fmt.read_table_bytes(args.file)
    actual, sysid = _download(args)
    if actual == expected:
        print(f"system {sysid}'s gain table matches {args.file} ({len(actual)} bytes, CRC32 {fmt.crc_text(actual)})")
        return 0
    print(fmt.first_difference(expected, actual, str(args.file), f"system {sysid}"))
    raise GainsFtpError(f"system {sysid}'s gain table differs from {args.file} ({len(actual)} vs {len(expected)} bytes, "
                f"CRC32 {fmt.crc_text(actual)} vs {fmt.crc_text(expected)})")
