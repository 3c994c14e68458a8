"""``quadsitl-inspect``: print MAVLink messages from a live link or a .tlog.

    quadsitl-inspect --master udpin:0.0.0.0:14550 --types HEARTBEAT,ATTITUDE
    quadsitl-inspect --master flight.tlog --count 20
"""
from __future__ import annotations

import argparse
import sys

from pymavlink import mavutil


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="quadsitl-inspect", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--master", required=True, help="connection string (udpin:..., udpout:..., tcp:..., or a .tlog)")
    ap.add_argument("--types", default="", help="comma-separated message names to show (default: all)")
    ap.add_argument("--count", type=int, default=0, help="stop after this many messages (0: never)")
    ap.add_argument("--timeout", type=float, default=10.0, help="give up after this many seconds of silence")
    args = ap.parse_args(argv)
    types = [t.strip().upper() for t in args.types.split(",") if t.strip()] or None
    try:
        conn = mavutil.mavlink_connection(args.master, dialect="common")
    except Exception as exc:   # pymavlink raises several kinds for a bad connection string
        print(f"quadsitl-inspect: error: cannot open {args.master!r}: {exc}", file=sys.stderr)
        return 2
    is_log = isinstance(conn, mavutil.mavlogfile)     # a .tlog ends; a live link waits
    shown = 0
    while args.count == 0 or shown < args.count:
        msg = conn.recv_match(type=types, blocking=not is_log, timeout=args.timeout)
        if msg is None:
            break
        if msg.get_type() == "BAD_DATA":
            continue
        print(msg)
        shown += 1
    return 0 if shown else 1


if __name__ == "__main__":
    sys.exit(main())
