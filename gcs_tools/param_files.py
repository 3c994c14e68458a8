"""QGroundControl .params files ("Save to file"): read and write a vehicle's parameters.

``#`` comment lines, the first ``# Onboard parameters for Vehicle N``, then one parameter a
line, ``sysid<TAB>compid<TAB>NAME<TAB>VALUE<TAB>TYPE`` with TYPE the MAV_PARAM_TYPE number
(6 INT32, 9 REAL32, ...). The reader also takes space-separated fields (MAVProxy, hand-edits).
"""
from __future__ import annotations

from pathlib import Path

from quadsitl_common.param_encoding import FLOAT_TYPES, TYPE_NAMES, f32

from .file_limits import PARAMS_FILE_MAX_BYTES, read_text_limited
from .param_values import ParamValue, format_value, parse_value

__all__ = ["ParamFileError", "params_file_text", "read_params_file", "write_params_file"]


class ParamFileError(ValueError):
    """A .params file that cannot be read; the message names the file, the line and the field."""


def params_file_text(params: dict[str, ParamValue], sysid: int, compid: int = 1, *,
                     vehicle: str = "Multi-Rotor", stack: str = "PX4 Pro") -> str:
    """QGroundControl's .params text for ``params`` (sorted by name, as QGC writes them)."""
    lines = [f"# Onboard parameters for Vehicle {sysid}", "#", f"# Stack: {stack}", f"# Vehicle: {vehicle}",
             "#", "# Vehicle-Id Component-Id Name Value Type"]
    for name in sorted(params):
        p = params[name]
        lines.append(f"{sysid}\t{compid}\t{p.name}\t{format_value(p.value, p.type)}\t{p.type}")
    return "\n".join(lines) + "\n"


def write_params_file(path: str | Path, params: dict[str, ParamValue], sysid: int, compid: int = 1) -> None:
    """Write ``params`` as a .params file (whole file or nothing: written beside, then renamed)."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(params_file_text(params, sysid, compid), encoding="utf-8")
    tmp.replace(path)


def read_params_file(path: str | Path) -> tuple[dict[str, ParamValue], set[tuple[int, int]]]:
    """The parameters of a .params file and the (sysid, compid) pairs it names.

    Raises ParamFileError naming the line and the field for anything malformed.
    """
    path = Path(path)
    try:
        text = read_text_limited(path, PARAMS_FILE_MAX_BYTES, "parameter file",
                                 lambda reason: ParamFileError(f"{path}: {reason}"))
    except FileNotFoundError:
        raise ParamFileError(f"{path}: no such file") from None
    except UnicodeDecodeError:
        raise ParamFileError(f"{path}: not a text file") from None
    except OSError as exc:
        raise ParamFileError(f"{path}: cannot read: {exc.strerror or exc}") from None
    params: dict[str, ParamValue] = {}
    ids: set[tuple[int, int]] = set()
    for line_no, line in enumerate(text.splitlines(), start=1):
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        where = f"{path}:{line_no}"
        fields = line.split("\t") if "\t" in line else line.split()
        fields = [f.strip() for f in fields]
        if len(fields) != 5:
            raise ParamFileError(f"{where}: expected 5 fields (sysid compid name value type), got {len(fields)}")
        sysid, compid = (_int_field(fields[i], where, n) for i, n in ((0, "sysid"), (1, "compid")))
        name, value_text = fields[2], fields[3]
        ptype = _int_field(fields[4], where, "type")
        if not name or len(name) > 16 or not name.isascii():
            raise ParamFileError(f"{where}: name: {name!r} is not 1..16 ASCII characters")
        if ptype not in TYPE_NAMES:
            raise ParamFileError(f"{where}: type: {ptype} is not a MAV_PARAM_TYPE that fits PARAM_VALUE "
                                 f"(1-6 integers, 9 REAL32)")
        try:
            value = parse_value(value_text, ParamValue(name, 0, ptype))
        except ValueError as exc:
            raise ParamFileError(f"{where}: value: {exc}") from None
        if name in params:
            raise ParamFileError(f"{where}: name: {name} appears twice")
        if ptype in FLOAT_TYPES:
            value = f32(value)                  # what the wire (and the vehicle) can hold
        params[name] = ParamValue(name, value, ptype)
        ids.add((sysid, compid))
    if not params:
        raise ParamFileError(f"{path}: no parameters in the file")
    return params, ids


def _int_field(text: str, where: str, name: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise ParamFileError(f"{where}: {name}: {text!r} is not an integer") from None
