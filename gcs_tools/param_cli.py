"""``quadsitl param``: list, get, set, save, load and diff a vehicle's parameters.

    quadsitl param list [PATTERN]        all of them (PARAM_REQUEST_LIST, missing ones re-read by index)
    quadsitl param get NAME...           read by name
    quadsitl param set NAME VALUE        PARAM_SET, confirmed by the vehicle's echo
    quadsitl param save FILE             QGroundControl .params file
    quadsitl param load FILE [--yes]     show what would change, confirm, set each
    quadsitl param diff FILE             vehicle against file (exit 1 when they differ)

``list`` and ``get`` also read a telemetry log: ``--master flight.tlog`` shows the last
PARAM_VALUE of each parameter the log holds. A refused ``set`` is reported as
``refused: <reason>`` (the vehicle's STATUSTEXT) and exits 1.

The protocol is gcs_tools.param_client's, the file format gcs_tools.param_files'.
"""
from __future__ import annotations

import argparse
import fnmatch
import sys
from dataclasses import dataclass

from .link import Link, LinkError, add_connection_args
from .param_client import fetch_all, get_params, read_log_params, read_one, set_param
from .param_files import ParamFileError, read_params_file, write_params_file
from .param_values import ParamValue, format_value, parse_value, same_value

__all__ = ["Difference", "differences", "register"]


def register(sub) -> None:
    """Add ``param`` (list/get/set/save/load/diff) to the ``quadsitl`` subcommands."""
    p = sub.add_parser("param", help="list, get, set, save, load and diff vehicle parameters",
                       description=__doc__.split("\n\n")[1], formatter_class=argparse.RawDescriptionHelpFormatter)
    psub = p.add_subparsers(dest="param_cmd", required=True, metavar="ACTION")

    def action(name, help_text, func):
        a = psub.add_parser(name, help=help_text, description=help_text)
        add_connection_args(a, reads_logs=name in ("list", "get"))
        a.set_defaults(func=func, param_action=name)
        return a

    a = action("list", "print every parameter (NAME VALUE), optionally only those matching PATTERN", _cmd_list)
    a.add_argument("pattern", nargs="?", default=None,
                   help="shell-style wildcard, case-insensitive (MPC_*); a plain word matches names containing it")
    a = action("get", "print the named parameters", _cmd_get)
    a.add_argument("names", nargs="+", metavar="NAME")
    a = action("set", "set one parameter; exits 1 with the vehicle's reason if it refuses", _cmd_set)
    a.add_argument("name", metavar="NAME")
    a.add_argument("value", metavar="VALUE")
    a = action("save", "save every parameter to a QGroundControl .params file", _cmd_save)
    a.add_argument("file", metavar="FILE")
    a = action("load", "set the parameters of a .params file that differ on the vehicle", _cmd_load)
    a.add_argument("file", metavar="FILE")
    a.add_argument("--yes", action="store_true", help="apply without asking (needed when stdin is not a terminal)")
    a = action("diff", "show where the vehicle and a .params file differ", _cmd_diff)
    a.add_argument("file", metavar="FILE")


class _Fail(Exception):
    """A user-facing error: printed as one line, exit 1."""


def _fail(args, message: str) -> int:
    print(f"quadsitl param {args.param_action}: error: {message}", file=sys.stderr)
    return 1


def _run(args, body) -> int:
    try:
        link = Link.from_args(args)
    except LinkError as exc:
        return _fail(args, str(exc))
    try:
        if args.param_action not in ("list", "get") and link.is_log:
            raise _Fail(f"{args.master} is a log: only list and get can read one")
        if not link.is_log:
            link.wait_heartbeat()
        return body(link)
    except (LinkError, ParamFileError, _Fail) as exc:
        return _fail(args, str(exc))
    except KeyboardInterrupt:
        return _fail(args, "interrupted")
    finally:
        link.close()


def _all(link: Link) -> dict[str, ParamValue]:
    return read_log_params(link) if link.is_log else fetch_all(link)


def _print_table(params) -> None:
    if not params:
        return
    width = max(len(p.name) for p in params)
    for p in params:
        print(f"{p.name:<{width}}  {format_value(p.value, p.type)}")


def _matches(name: str, pattern: str | None) -> bool:
    if pattern is None:
        return True
    pattern = pattern.upper()
    if any(c in pattern for c in "*?["):
        return fnmatch.fnmatchcase(name.upper(), pattern)
    return pattern in name.upper()


def _cmd_list(args) -> int:
    def body(link):
        shown = [p for p in _all(link).values() if _matches(p.name, args.pattern)]
        if not shown:
            raise _Fail(f"no parameter matches {args.pattern!r}")
        _print_table(sorted(shown, key=lambda p: p.name))
        return 0
    return _run(args, body)


def _cmd_get(args) -> int:
    names = [n.upper() for n in args.names]          # PX4 and ArduPilot names are upper case

    def body(link):
        if link.is_log:
            logged = read_log_params(link)
            found = {n: logged.get(n) for n in names}
        else:
            found = get_params(link, names)
        _print_table([p for p in found.values() if p is not None])
        missing = [n for n, p in found.items() if p is None]
        if missing:
            raise _Fail(f"no such parameter: {', '.join(missing)}"
                        + ("" if link.is_log else " (the vehicle did not answer)"))
        return 0
    return _run(args, body)


def _cmd_set(args) -> int:
    def body(link):
        name = args.name.upper()
        current = read_one(link, name)
        if current is None:
            raise _Fail(f"no such parameter: {name} (the vehicle did not answer)")
        try:
            value = parse_value(args.value, current)
        except ValueError as exc:
            raise _Fail(str(exc)) from None
        result = set_param(link, current, value)
        shown = format_value(result.value.value, result.value.type)
        if not result.ok:
            raise _Fail(f"refused: {result.reason} ({current.name} is still {shown})")
        print(f"{current.name}  {format_value(current.value, current.type)} -> {shown}")
        return 0
    return _run(args, body)


def _cmd_save(args) -> int:
    def body(link):
        params = _all(link)
        try:
            write_params_file(args.file, params, link.target_system, link.target_component)
        except OSError as exc:
            raise _Fail(f"cannot write {args.file}: {exc.strerror or exc}") from None
        print(f"saved {len(params)} parameters to {args.file}")
        return 0
    return _run(args, body)


@dataclass(frozen=True)
class Difference:
    name: str
    vehicle: ParamValue | None
    file: ParamValue | None

    def line(self, width: int) -> str:
        def show(p):
            return "-" if p is None else format_value(p.value, p.type)
        note = ""
        if self.vehicle is None:
            note = "  (not on the vehicle)"
        elif self.file is None:
            note = "  (not in the file)"
        return f"{self.name:<{width}}  {show(self.vehicle):>14} -> {show(self.file)}{note}"


def differences(vehicle: dict[str, ParamValue], file: dict[str, ParamValue]) -> list[Difference]:
    """Every parameter whose value differs, or that only one side has, sorted by name."""
    out = []
    for name in sorted(set(vehicle) | set(file)):
        v, f = vehicle.get(name), file.get(name)
        if v is None or f is None or not same_value(v.value, f.value, v.type):
            out.append(Difference(name, v, f))
    return out


def _print_differences(diffs: list[Difference], header: str) -> None:
    if not diffs:
        return
    width = max(len(d.name) for d in diffs)
    print(f"{'NAME':<{width}}  {header}")
    for d in diffs:
        print(d.line(width))


def _check_file_ids(ids, link) -> None:
    others = {i for i in ids if i[0] != link.target_system}
    if others:
        print(f"note: the file is for system {', '.join(str(s) for s, _ in sorted(others))}; "
              f"the vehicle is system {link.target_system}", file=sys.stderr)


def _cmd_diff(args) -> int:
    def body(link):
        file_params, ids = read_params_file(args.file)
        _check_file_ids(ids, link)
        diffs = differences(fetch_all(link), file_params)
        if not diffs:
            print(f"no differences: the vehicle matches {args.file}")
            return 0
        _print_differences(diffs, f"{'vehicle':>14} -> file")
        print(f"{len(diffs)} difference{'s' if len(diffs) != 1 else ''}")
        return 1                    # like diff(1) and `mission verify`: a CI step can test it
    return _run(args, body)


def _cmd_load(args) -> int:
    def body(link):
        file_params, ids = read_params_file(args.file)     # a bad file stops here, before anything is sent
        _check_file_ids(ids, link)
        vehicle = fetch_all(link)
        diffs = differences(vehicle, file_params)
        unknown = [d for d in diffs if d.vehicle is None]
        changes = [d for d in diffs if d.vehicle is not None and d.file is not None]
        for d in unknown:
            print(f"skipped {d.name}: the vehicle has no such parameter", file=sys.stderr)
        if not changes:
            print(f"nothing to change: the vehicle matches {args.file}")
            return 0
        _print_differences(changes, f"{'vehicle':>14} -> file")
        if not args.yes:
            if not sys.stdin.isatty():
                # a script that forgot --yes must not look as if it had loaded the file
                return _fail(args, f"dry run: {len(changes)} change{'s' if len(changes) != 1 else ''} not applied "
                                   f"(stdin is not a terminal; give --yes to apply)")
            try:
                answer = input(f"apply {len(changes)} change{'s' if len(changes) != 1 else ''}? [y/N] ").strip().lower()
            except EOFError:
                answer = ""
            if answer not in ("y", "yes"):
                print("nothing changed")
                return 0
        refused = 0
        for d in changes:
            value = d.file.value
            if d.file.type != d.vehicle.type:        # the vehicle's type decides how the value travels
                try:
                    value = parse_value(format_value(value, d.file.type), d.vehicle)
                except ValueError as exc:
                    print(f"{d.name}: refused: {exc}", file=sys.stderr)
                    refused += 1
                    continue
            result = set_param(link, d.vehicle, value)
            if not result.ok:
                print(f"{d.name}: refused: {result.reason}", file=sys.stderr)
                refused += 1
        print(f"set {len(changes) - refused} of {len(changes)} parameters"
              + (f"; {refused} refused" if refused else ""))
        return 1 if refused else 0
    return _run(args, body)
