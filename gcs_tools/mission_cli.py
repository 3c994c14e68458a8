"""``quadsitl mission``: upload, download, verify and clear a vehicle's mission.

    quadsitl mission upload inspection.waypoints          QGC WPL 110, .plan, GeoJSON or CSV
    quadsitl mission upload path.csv --alt 12             a polyline without altitudes
    quadsitl mission download flown.plan                  .plan by suffix, else WPL (--format)
    quadsitl mission download flown.plan --master f.tlog  the last mission a log saw transferred
    quadsitl mission verify inspection.waypoints          exit 1 and list what differs
    quadsitl mission clear
    quadsitl mission current 3                            fly item 3 next

A file is read and checked completely before the vehicle is contacted: a bad one is
reported with its line or item and field, and nothing is sent.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from gcs_tools import mission_client as mc
from gcs_tools import mission_files as mf
from gcs_tools import mission_plan, mission_wpl
from gcs_tools.file_limits import MISSION_FILE_MAX_BYTES, FileTooLarge, read_bytes_limited
from gcs_tools.link import Link, LinkError, add_connection_args
from gcs_tools.mission_model import MissionFileError, diff_missions, validate_mission


class ProgressBar:
    """``progress(done, total)`` for a transfer: ``\\r[#####     ] 12/40`` on a terminal,
    one final line otherwise (logs and pipes get no carriage returns)."""

    WIDTH = 30

    def __init__(self, label: str, stream=None):
        self.label, self.stream = label, stream if stream is not None else sys.stderr
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()
        self.shown = False

    def __call__(self, done: int, total: int) -> None:
        if self.tty:
            filled = self.WIDTH * done // total if total else self.WIDTH
            self.stream.write(f"\r{self.label} [{'#' * filled}{' ' * (self.WIDTH - filled)}] {done}/{total}")
            if done >= total:
                self.stream.write("\n")
            self.stream.flush()
        elif done >= total and not self.shown:
            self.shown = True
            print(f"{self.label}: {done}/{total} items", file=self.stream, flush=True)

    def abandon(self) -> None:
        """End a half-drawn bar before an error line."""
        if self.tty:
            self.stream.write("\n")
            self.stream.flush()


def register(sub) -> None:
    """Add ``mission`` and its subcommands to the ``quadsitl`` subparsers ``sub``."""
    p = sub.add_parser("mission", help="upload, download, verify or clear the vehicle's mission",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    msub = p.add_subparsers(dest="mission_cmd", required=True, metavar="{upload,download,verify,clear,current}")

    up = msub.add_parser("upload", help="upload a mission file (WPL, .plan, GeoJSON or CSV polyline)")
    up.add_argument("file", type=Path, help="mission file; its format is read from its content")
    up.add_argument("--alt", type=float, default=None, metavar="M",
                    help="altitude above home [m] of polyline points that have none")
    add_connection_args(up, reads_logs=False)
    up.set_defaults(func=run_upload)

    down = msub.add_parser("download", help="save the vehicle's mission to a file")
    down.add_argument("file", type=Path, help="output file (written only when the download is complete); - for stdout")
    down.add_argument("--format", choices=("wpl", "plan"), default=None,
                      help="file format (default: plan for a .plan file, else QGC WPL 110)")
    add_connection_args(down)
    down.set_defaults(func=run_download)

    ver = msub.add_parser("verify", help="download the mission and compare it with a file (exit 1 if different)")
    ver.add_argument("file", type=Path, help="mission file to compare with")
    ver.add_argument("--alt", type=float, default=None, metavar="M",
                     help="altitude above home [m] of polyline points that have none")
    add_connection_args(ver)
    ver.set_defaults(func=run_verify)

    clr = msub.add_parser("clear", help="remove the vehicle's mission")
    add_connection_args(clr, reads_logs=False)
    clr.set_defaults(func=run_clear)

    cur = msub.add_parser("current", help="set the mission item flown next")
    cur.add_argument("seq", type=int, help="item number (0 is the first item)")
    add_connection_args(cur, reads_logs=False)
    cur.set_defaults(func=run_current)


def _fail(cmd: str, message: str) -> int:
    print(f"quadsitl mission {cmd}: error: {message}", file=sys.stderr)
    return 1


def _read(cmd: str, args):
    """The checked mission in ``args.file``; (None, exit code) after reporting a bad file."""
    try:
        text = read_bytes_limited(args.file, MISSION_FILE_MAX_BYTES, "mission file")
        kind = mf.detect_format(text.decode("utf-8-sig", errors="replace"))
    except (OSError, FileTooLarge):
        kind = None                                # read_mission reports it
    if args.alt is not None and kind in ("wpl", "plan"):
        print(f"quadsitl mission {cmd}: note: --alt ignored, {args.file} has its own altitudes", file=sys.stderr)
    try:
        return mf.read_mission(args.file, alt_m=args.alt), 0
    except MissionFileError as exc:
        return None, _fail(cmd, f"{exc} (nothing sent to the vehicle)")


def _connect(args) -> Link:
    link = Link.from_args(args)
    try:
        link.wait_heartbeat()
    except BaseException:
        link.close()
        raise
    return link


def run_upload(args) -> int:
    mission, code = _read("upload", args)
    if mission is None:
        return code
    bar = ProgressBar("upload")
    try:
        with _connect(args) as link:
            warnings = mc.upload(link, mission, progress=bar)
            geo = "".join(f", {len(v)} {w}" for v, w in ((mission.fence, "fence items"),
                                                        (mission.rally, "rally points")) if v)
            print(f"uploaded {len(mission.items)} items{geo} from {args.file} to system {link.target_system}")
            for text in warnings:               # stored, but e.g. PX4 would not fly it; say why
                print(f"quadsitl mission upload: vehicle: {text}", file=sys.stderr)
    except (LinkError, MissionFileError) as exc:
        bar.abandon()
        seq = getattr(exc, "seq", None)
        where = mf.where_in_file(args.file, seq) if seq is not None else None
        return _fail("upload", f"{exc}" + (f" [vehicle item {seq} is {where}]" if where else ""))
    return 0


def run_download(args) -> int:
    fmt = args.format or ("plan" if args.file.suffix.lower() == ".plan" else "wpl")
    bar = ProgressBar("download")
    try:
        with _connect(args) as link:
            mission = mc.download(link, progress=bar, geo=fmt == "plan")     # a .plan holds all three
            sysid = link.target_system
    except LinkError as exc:
        bar.abandon()
        return _fail("download", str(exc))
    to_stdout = str(args.file) == "-"
    try:
        if to_stdout:
            validate_mission(mission)
            sys.stdout.write(mission_plan.plan_text(mission) if fmt == "plan" else mission_wpl.wpl_text(mission))
        else:
            (mission_plan.write_plan if fmt == "plan" else mission_wpl.write_wpl)(args.file, mission)
    except (OSError, MissionFileError) as exc:
        return _fail("download", f"cannot write {args.file}: {exc}")
    home = "no home" if mission.home is None else "home %.7f %.7f %.2f m" % mission.home
    geo = "".join(f", {len(v)} {w}" for v, w in ((mission.fence, "fence items"), (mission.rally, "rally points")) if v)
    print(f"downloaded {len(mission.items)} items{geo} from system {sysid} to {'stdout' if to_stdout else args.file} "
          f"({fmt}, {home})", file=sys.stderr if to_stdout else sys.stdout)
    return 0


def run_verify(args) -> int:
    expected, code = _read("verify", args)
    if expected is None:
        return code
    bar = ProgressBar("download")
    try:
        with _connect(args) as link:
            actual = mc.download(link, progress=bar)
    except LinkError as exc:
        bar.abandon()
        return _fail("verify", str(exc))
    diffs = diff_missions(expected, actual, names=(str(args.file), "vehicle"))
    if not diffs:
        print(f"vehicle mission matches {args.file} ({len(expected.items)} items)")
        return 0
    for line in diffs:
        print(line)
    return _fail("verify", f"the vehicle's mission differs from {args.file} ({len(diffs)} difference{'s' if len(diffs) != 1 else ''})")


def run_clear(args) -> int:
    try:
        with _connect(args) as link:
            mc.clear(link)
            print(f"cleared the mission of system {link.target_system}")
    except LinkError as exc:
        return _fail("clear", str(exc))
    return 0


def run_current(args) -> int:
    try:
        with _connect(args) as link:
            mc.set_current(link, args.seq)
            print(f"item {args.seq} is current on system {link.target_system}")
    except LinkError as exc:
        return _fail("current", str(exc))
    return 0
