"""``quadsitl gains``: design, inspect and install the scheduled gain table (seed 001 ch. IV, sec. 6.4).

    quadsitl gains design --model attitude6 --method elkrief --at 1,2,3,4 --params seed001
    quadsitl gains design --model full12 --method dlqr --at 1,2,3,4 --params savs --out t.bin
    quadsitl gains show t.bin                         a table file or an EEPROM image
    quadsitl gains write t.bin --eeprom eeprom.bin --board mega2560     offline, like avrdude
    quadsitl gains upload t.bin                       to a running vehicle over MAVFTP
    quadsitl gains download [FILE|-]                  its table (default ./gains.bin, - stdout)
    quadsitl gains verify t.bin                       byte for byte (exit 1 when it differs)

The law is u = u_eq - K (x - x_eq) per entry, states in the orders of DESIGN.md (attitude6
[phi theta psi P Q R], full12 [X Y Z phi theta psi U V W P Q R], full12i adds [iX iY iZ ipsi]),
inputs the ESC volts V1..V4. ``--params`` is a preset of the seed (seed001: c = 0.398,
g = 9.81 as printed; seed001-annexb: c from the printed 2.852 V hover) or an airframe
(sitl_plant/airframes/, e.g. savs), turned into the firmware's VEH_*/MOT_* parameters and
built as the firmware builds its model (boot.vehicle_model). A table file holds exactly the
bytes the firmware stores (storage/gains.py); the vehicle serves it as /gains.bin and
replaces it only if it decodes, fits its board and is stable on its own model at its loop
rate, and never while armed: a refusal is printed with the vehicle's reason (exit 1).
"""
from __future__ import annotations

import argparse
import inspect
import json
import math
import sys
from pathlib import Path

import numpy as np

from firmware_py import boot
from firmware_py.control.design import presets
from firmware_py.control.design.entry import INPUTS, METHODS, MODELS, GainEntry
from firmware_py.control.design.table import design_table, stability_margin
from firmware_py.hal.storage import FileStorage, StorageFileMismatch
from firmware_py.storage.boards import BOARDS
from firmware_py.storage.eeprom import AreaTooSmall, Eeprom
from firmware_py.storage.gains import GainTableError, check_fits, decode_table, encode_table, store_table
from firmware_py.storage.param_table import TABLE
from firmware_py.storage.params import ParamStore
from sitl_plant import airframes

from . import gains_format as fmt
from .file_limits import GAINS_FILE_MAX_BYTES, read_bytes_limited
from .gains_ftp import GainsFtpError, run_download, run_upload, run_verify
from .gains_vehicle import VehicleChoiceError, vehicle_for
from .link import add_connection_args

# which method reads which option (anything else given is an error, never silently ignored)
OPTION_METHODS = {"tau": ("batz-kleinman", "gramian"), "q_diag": ("lqr", "dlqr", "lqi"),
                  "r_diag": ("lqr", "dlqr", "lqi"), "m_diag": ("bar-shalom",),
                  "lam": ("elkrief", "bar-shalom"), "dt": ("dlqr", "lqi")}
OPTION_NAMES = {"tau": "--tau", "q_diag": "--q-diag", "r_diag": "--r-diag", "m_diag": "--m-diag",
                "lam": "--lambda", "dt": "--dt"}
LOOP_RATES = {b.default_loop_hz: name for name, b in BOARDS.items()}    # 400 pixhawk, 200 mega2560
DEFAULT_DT_S = inspect.signature(design_table).parameters["dt"].default     # the 400 Hz loop


class _Fail(Exception):
    """One line for the user, exit 1."""


class _Usage(_Fail):
    """One line for the user, exit 2 (the command line is wrong)."""


# --------------------------------------------------------------------------- design
def _checked_design_args(args) -> tuple[str, dict]:
    """(model actually designed, design_table keyword arguments); _Usage for a wrong combination."""
    method, model = args.method, args.model
    if method == "lqi":
        if model == "attitude6":
            raise _Usage("lqi is integral action on the full model: use --model full12 (it designs full12i)")
        model = "full12i"
    elif model == "full12i" and method != "dlqr":
        raise _Usage(f"full12i (integral action) is designed by lqi or dlqr, not {method}")
    for opt, users in OPTION_METHODS.items():
        if getattr(args, opt) is not None and method not in users:
            raise _Usage(f"{OPTION_NAMES[opt]} is not used by {method} (only by {', '.join(users)})")
    n = len(MODELS[model])
    for opt, size in (("q_diag", n), ("r_diag", len(INPUTS)), ("m_diag", len(INPUTS))):
        values = getattr(args, opt)
        if values is not None and len(values) != size:
            what = f"{model} has {n} states" if opt == "q_diag" else f"there are {size} inputs"
            raise _Usage(f"{OPTION_NAMES[opt]} needs {size} values ({what}), got {len(values)}")
    kw = dict(tau=args.tau, q_diag=args.q_diag, r_diag=args.r_diag, m_diag=args.m_diag, lam=args.lam)
    return model, kw if args.dt is None else {**kw, "dt": args.dt}


def run_design(args) -> int:
    try:
        vehicle, note = vehicle_for(args.params)
    except VehicleChoiceError as exc:
        raise (_Usage if exc.usage else _Fail)(str(exc)) from None
    model, kw = _checked_design_args(args)
    try:
        table = design_table(model, args.method, args.at, vehicle, **kw)
    except (ValueError, np.linalg.LinAlgError) as exc:
        raise _Fail(f"{model} {args.method} design failed: {exc}") from None
    entries = [t.entry for t in table]
    if args.append is not None:
        # a table built from several designs: the entries of FILE first, then these
        try:
            entries = decode_table(read_bytes_limited(
                args.append, GAINS_FILE_MAX_BYTES, "gain table file",
                lambda reason: _Fail(f"--append {args.append}: {reason}"))) + entries
        except OSError as exc:
            raise _Fail(f"--append {args.append}: {exc.strerror}") from None
        except GainTableError as exc:
            raise _Fail(f"--append {args.append}: {exc}") from None
    try:
        data = encode_table(entries)
    except GainTableError as exc:
        raise _Fail(f"the designed table cannot be stored: {exc}") from None
    reports = []
    for t in table:
        margins, about = fmt.entry_margins(t.design, t.lin, args.method)
        max_z = {hz: stability_margin(t.entry, vehicle, 1.0 / hz) for hz in LOOP_RATES}
        reports.append(fmt.EntryReport(t.at, t.entry, t.design, margins, about, max_z))
    check = {hz: boot.validate_gain_table(entries, vehicle, hz) for hz in LOOP_RATES}
    if args.out:
        fmt.write_bytes(args.out, data)
    if args.json:
        record = fmt.design_record(model, args.method, args.params, note, reports, check, len(data))
        print(json.dumps(fmt.json_safe(record)))
    else:
        _print_design(model, args, note, reports, check, data)
    _warn_unstable(reports, check)
    if args.out:
        print(f"wrote {args.out}: {fmt.entries_text(len(entries))}, {len(data)} bytes, CRC32 {fmt.crc_text(data)}",
              file=sys.stderr if args.json else sys.stdout)
    return 0


def _print_design(model, args, note, reports, check, data) -> None:
    print(f"{model} {args.method} at {', '.join(args.at)}; model: {note}")
    print("law u = u_eq - K (x - x_eq); states and inputs in SI units, volts")
    total = len(decode_table(data))
    first = total - len(reports)              # --append: the earlier entries come first
    if first:
        print(f"(entries 0..{first - 1} come from {args.append})")
    for i, r in enumerate(reports):
        print()
        print("\n".join(fmt.entry_design_text(r, first + i)))
    print()
    print(f"table: {fmt.entries_text(total)}, {len(data)} bytes, CRC32 {fmt.crc_text(data)}; "
          f"fits {fmt.fits_text(len(data), fmt.board_capacities())}")
    for hz, why in check.items():
        print(f"firmware check at {hz} Hz ({LOOP_RATES[hz]}, boot.validate_gain_table on this model): "
              f"{'accepted' if why is None else 'REFUSED: ' + why}")


def _warn_unstable(reports, check) -> None:
    for hz in LOOP_RATES:
        bad = [(i, r) for i, r in enumerate(reports) if not r.max_z[hz] < 1.0]
        if bad:
            worst = max(r.max_z[hz] for _, r in bad)
            fastest = max(abs(complex(p)) for _, r in bad for p in r.design.poles)
            nyquist = math.pi * hz
            why = (f"; the fastest pole, {fastest:.4g} rad/s, is beyond the loop's Nyquist frequency "
                   f"{nyquist:.4g} rad/s" if fastest > nyquist else "")
            print(f"quadsitl gains design: warning: unstable at {hz} Hz ({LOOP_RATES[hz]} loop): "
                  f"entr{'y' if len(bad) == 1 else 'ies'} {', '.join(str(i) for i, _ in bad)} "
                  f"(max |z| {worst:.4g}){why}", file=sys.stderr)
        elif check[hz]:
            print(f"quadsitl gains design: warning: a {hz} Hz firmware would refuse this table: {check[hz]}",
                  file=sys.stderr)


# --------------------------------------------------------------------------- show / write
def run_show(args) -> int:
    data, what = fmt.read_table_bytes(args.file)
    entries = fmt.decode_entries(data, str(args.file))
    print(f"{args.file}: {what}; gain table of {fmt.entries_text(len(entries))}, "
          f"{len(data)} bytes, CRC32 {fmt.crc_text(data)}")
    print(f"fits: {fmt.fits_text(len(data), fmt.board_capacities())}")
    for i, e in enumerate(entries):
        print("\n".join(fmt.entry_show_text(e, i)))
    return 0


def run_write(args) -> int:
    data, _ = fmt.read_table_bytes(args.file)
    entries = fmt.decode_entries(data, str(args.file))
    try:
        storage = FileStorage(args.eeprom, BOARDS[args.board].storage_bytes)
    except StorageFileMismatch as exc:
        raise _Fail(f"{exc} (not a {args.board} image; nothing written)") from None
    eeprom = Eeprom(storage, args.board)
    try:
        check_fits(entries, eeprom.capacity(fmt.GAINS_AREA), args.board)
    except AreaTooSmall as exc:
        raise _Fail(f"{args.file} does not fit {args.eeprom}: {exc}; the image's table is unchanged") from None
    if not args.force:
        why = _firmware_check(eeprom, args.board, entries)
        if why:
            raise _Fail(f"the firmware would not fly {args.file} on this image ({why}); nothing written "
                        f"(--force writes it anyway)")
    report = eeprom.mount(storage.set_aside)
    if report.formatted and not storage.existed:
        print(f"created {args.eeprom} and formatted it as a {args.board} image")
    elif report.formatted and report.image == "foreign":
        print(f"{args.eeprom} was not a {args.board} image ({report.reason}): kept aside as "
              f"{report.set_aside_to}, formatted a new one")
    elif report.formatted:
        print(f"{args.eeprom} was blank: formatted it as a {args.board} image")
    old = eeprom.read_area(fmt.GAINS_AREA)
    try:
        size = store_table(eeprom, entries)
    except (AreaTooSmall, GainTableError) as exc:
        raise _Fail(f"{exc}; the image's table is unchanged") from None
    back = eeprom.read_area(fmt.GAINS_AREA)
    same = "identical to the file" if back == data else "re-encoded (not byte-identical to the file)"
    print(f"wrote {fmt.entries_text(len(entries))} ({size} bytes, CRC32 {fmt.crc_text(back or b'')}) to the "
          f"{args.board} gains area of {args.eeprom}: {size} of {eeprom.capacity(fmt.GAINS_AREA)} bytes used; "
          f"read back {same}; "
          f"{'replaced the previous table' if old else 'the area was empty'}")
    return 0


def _firmware_check(eeprom: Eeprom, board: str, entries: list[GainEntry]) -> str | None:
    """What the firmware booting this image would say of the table (its parameters, its loop rate)."""
    params = ParamStore(TABLE, eeprom)
    params.load()
    loop_hz = params.get("SCHED_LOOP_RATE") if not params.is_default("SCHED_LOOP_RATE") \
        else BOARDS[board].default_loop_hz
    return boot.validate_gain_table(entries, boot.vehicle_model(params), loop_hz)


# --------------------------------------------------------------------------- CLI
def _float_list(text: str) -> list[float]:
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a comma list of numbers") from None
    if not all(math.isfinite(v) for v in values):
        raise argparse.ArgumentTypeError(f"{text!r}: every value must be finite")
    return values


def _ref_list(text: str) -> list[str]:
    names = [v.strip() for v in text.split(",")]
    known = list(presets.ATTITUDE_REFS)
    for name in names:
        if name not in known:
            raise argparse.ArgumentTypeError(f"unknown reference {name!r} (known: {', '.join(known)})")
    if len(set(names)) != len(names):
        raise argparse.ArgumentTypeError(f"{text!r} names a reference twice")
    return names


def register(sub) -> None:
    """Add ``gains`` (design/show/write/upload/download/verify) to the ``quadsitl`` subcommands."""
    p = sub.add_parser("gains", help="design, show, write, upload, download and verify gain tables",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    gsub = p.add_subparsers(dest="gains_cmd", required=True, metavar="ACTION")

    def action(name, help_text, func):
        a = gsub.add_parser(name, help=help_text, description=help_text)
        a.set_defaults(func=lambda args: _run(name, func, args))
        return a

    d = action("design", "design a table (readable, or --json) and optionally write it (--out)", run_design)
    d.add_argument("--model", required=True, choices=list(MODELS), help="attitude6, full12 (full12i: dlqr)")
    d.add_argument("--method", required=True, choices=list(METHODS))
    d.add_argument("--at", required=True, type=_ref_list, metavar="REFS",
                   help="comma list of the seed's references: 1,2,3,4 (eq. 6.1-6.4 / 6.16-6.19), hover")
    d.add_argument("--params", required=True, metavar="NAME",
                   help=f"{' | '.join(presets.PRESETS)} | an airframe ({', '.join(airframes.available())})")
    d.add_argument("--tau", type=float, default=None, metavar="S", help="batz-kleinman tau / gramian horizon [s]")
    d.add_argument("--q-diag", type=_float_list, default=None, metavar="A,B,...", help="Q diagonal (lqr, dlqr, lqi)")
    d.add_argument("--r-diag", type=_float_list, default=None, metavar="A,B,C,D", help="R diagonal (lqr, dlqr, lqi)")
    d.add_argument("--m-diag", type=_float_list, default=None, metavar="A,B,C,D", help="Bar-Shalom M (0 < m <= 1)")
    d.add_argument("--lambda", dest="lam", type=float, default=None, metavar="L", help="Elkrief lambda*")
    d.add_argument("--dt", type=float, default=None, metavar="S",
                   help=f"dlqr/lqi design period [s] (default {DEFAULT_DT_S}, the 400 Hz loop)")
    d.add_argument("--out", type=Path, default=None, metavar="FILE", help="write the table bytes the firmware stores")
    d.add_argument("--append", type=Path, default=None, metavar="FILE",
                   help="add these entries after those of table FILE (e.g. attitude6 entries to a hover LQI)")
    d.add_argument("--json", action="store_true", help="one JSON object on stdout")

    s = action("show", "print a table file or the table of an EEPROM image", run_show)
    s.add_argument("file", type=Path, metavar="FILE")

    w = action("write", "put a table into an EEPROM image offline (created or formatted if missing)", run_write)
    w.add_argument("file", type=Path, metavar="FILE")
    w.add_argument("--eeprom", type=Path, required=True, metavar="PATH", help="EEPROM image file")
    w.add_argument("--board", required=True, choices=list(BOARDS))
    w.add_argument("--force", action="store_true", help="write a table the firmware would not fly")

    u = action("upload", "send a table to the vehicle (MAVFTP /gains.bin)", run_upload)
    u.add_argument("file", type=Path, metavar="FILE")
    u.add_argument("--board", choices=list(BOARDS), default=None, help="the vehicle's board, to check the size here")
    u.add_argument("--force", action="store_true", help="send without the local checks (the vehicle still checks)")
    add_connection_args(u, reads_logs=False)

    dn = action("download", "save the vehicle's table (default ./gains.bin; - for stdout)", run_download)
    dn.add_argument("file", nargs="?", default=None, metavar="FILE|-")
    add_connection_args(dn, reads_logs=False)

    v = action("verify", "compare the vehicle's table with a file byte for byte (exit 1 if different)", run_verify)
    v.add_argument("file", type=Path, metavar="FILE")
    add_connection_args(v, reads_logs=False)


def _run(name: str, func, args) -> int:
    try:
        return func(args)
    except _Usage as exc:
        print(f"quadsitl gains {name}: error: {exc}", file=sys.stderr)
        return 2
    except (_Fail, GainsFtpError, fmt.TableFileError) as exc:
        print(f"quadsitl gains {name}: error: {exc}", file=sys.stderr)
        return 1
