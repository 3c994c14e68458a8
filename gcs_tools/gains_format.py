"""The formats of ``quadsitl gains``: table files and EEPROM images, loop margins and poles, text and JSON.

Functions over the design library's results (``firmware_py/control/design``) and the table
codec (``storage/gains.py``); only the file helpers at the end touch files.

Margins, per input channel (``loop_margins``): the loop is broken at plant input j with the
other three loops closed (loop-at-a-time, as MATLAB's ``loopmargin`` does it), i.e. the SISO
loop transfer

    l_j(s) = K_j (sI - A + B K - b_j K_j)^-1 b_j       (K_j row j of K, b_j column j of B)

and ``control.stability_margins`` on it: the gain margin up (the gain increase that makes the
loop unstable), the gain margin down (the decrease, where the loop is conditionally stable)
and the phase margin, with their frequencies. dlqr/lqi tables are designed in discrete time,
so their loops are the ZOH model (Phi, Gamma) at the design period, frequencies in rad/s.
Phase crossings below ``W_MIN`` rad/s come from the free integrators of the model (position,
yaw) that the broken loop leaves uncontrolled and are not counted as margins.
"""
from __future__ import annotations

import math
import warnings
from pathlib import Path
from typing import NamedTuple, Sequence

import numpy as np

from firmware_py.control.design import methods
from firmware_py.control.design.entry import INPUTS, MODELS, GainEntry
from firmware_py.hal.storage import MemoryStorage
from firmware_py.storage.boards import BOARDS
from firmware_py.storage.eeprom import MAGIC as IMAGE_MAGIC, Eeprom
from firmware_py.storage.gains import GainTableError, decode_table

from .file_limits import GAINS_FILE_MAX_BYTES, read_bytes_limited

GAINS_AREA = "gains"         # the Eeprom area the firmware keeps the table in

W_MIN = 1e-3                 # rad/s: phase crossings below this are the free integrators, not margins
UNSTABLE_TOL = 1e-7          # a pole this far past the stability boundary counts as unstable
DISCRETE_METHODS = ("dlqr", "lqi")
ROUNDOFF = 1e-9              # |K_ij| below this share of the largest |K| is shown as 0


class TableFileError(ValueError):
    """A table file or image that cannot be used; the message names the file and what is wrong."""


class Margin(NamedTuple):
    """Stability margins of one input channel's loop; None = infinite (no crossing)."""
    input: str
    gm_up_db: float | None
    gm_up_w: float | None
    gm_down_db: float | None
    gm_down_w: float | None
    pm_deg: float | None
    pm_w: float | None
    open_loop_unstable: int       # poles of l_j outside the stable region (Nyquist needs as many encirclements)


class EntryReport(NamedTuple):
    """One designed entry with what the tool computed about it."""
    at: str
    entry: GainEntry
    design: methods.Design
    margins: list[Margin]
    margins_about: str            # what the margins are of (continuous, or discrete at dt)
    max_z: dict[int, float]       # firmware loop rate [Hz] -> max |z| of the closed loop (< 1: stable)


# --------------------------------------------------------------------------- analysis
def loop_margins(A, B, K, dt_s: float = 0.0) -> list[Margin]:
    """Margins of each input loop broken at the plant input, the others closed (see the module doc)."""
    import control
    A, B, K = (np.asarray(a, dtype=float) for a in (A, B, K))
    out = []
    for j in range(B.shape[1]):
        Aj = A - B @ K + np.outer(B[:, j], K[j])
        ev = np.linalg.eigvals(Aj)
        unstable = int(np.sum(np.abs(ev) > 1.0 + UNSTABLE_TOL)) if dt_s else int(np.sum(ev.real > UNSTABLE_TOL))
        loop = control.ss(Aj, B[:, [j]], K[[j], :], np.zeros((1, 1)), dt_s if dt_s else 0)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            gm, pm, _sm, wpc, wgc, _wms = control.stability_margins(loop, returnall=True)
        gm, wpc, pm, wgc = (np.atleast_1d(np.asarray(v, dtype=float)) for v in (gm, wpc, pm, wgc))
        up = [(g, w) for g, w in zip(gm, wpc) if g > 1.0 and w >= W_MIN]
        down = [(g, w) for g, w in zip(gm, wpc) if 0.0 < g < 1.0 and w >= W_MIN]
        phase = [(p, w) for p, w in zip(pm, wgc) if np.isfinite(p)]
        gu = min(up) if up else (None, None)
        gd = max(down) if down else (None, None)
        pmin = min(phase, key=lambda pw: abs(pw[0])) if phase else (None, None)
        out.append(Margin(INPUTS[j] if j < len(INPUTS) else f"u{j + 1}",
                          None if gu[0] is None else float(20.0 * math.log10(gu[0])), _f(gu[1]),
                          None if gd[0] is None else float(20.0 * math.log10(gd[0])), _f(gd[1]),
                          _f(pmin[0]), _f(pmin[1]), unstable))
    return out


def entry_margins(design: methods.Design, lin, method: str) -> tuple[list[Margin], str]:
    """(margins, what they are of) of one designed entry."""
    K = design.K
    if method in DISCRETE_METHODS:
        dt = float(design.info["dt"])
        Phi, Gam = methods.discretize(lin, dt)
        return loop_margins(Phi, Gam, K, dt), f"discrete (ZOH at the design period {dt:g} s)"
    return loop_margins(lin.A, lin.B, K), "continuous"


def damping(s: complex) -> tuple[float, float]:
    """(zeta, wn [rad/s]) of an s-plane pole (zeta 1 for a pole at the origin)."""
    wn = abs(s)
    return (1.0 if wn == 0.0 else -s.real / wn), wn


def _f(x) -> float | None:
    return None if x is None or not np.isfinite(x) else float(x)


# --------------------------------------------------------------------------- JSON
def _pairs(z) -> list[list[float]]:
    return [[float(np.real(p)), float(np.imag(p))] for p in np.asarray(z, dtype=complex).reshape(-1)]


def _floats(a) -> list:
    return np.asarray(a, dtype=float).tolist()


_INFO_KEYS = {"lambda": "lambda_star", "mu_bound": "mu_bound", "M": "M", "Q": "Q", "R": "R",
              "tau": "tau_s", "T": "T_s", "dt": "dt_s", "specified_poles": "specified_poles",
              "pole_error": "pole_error", "z_poles": "z_poles"}
_COMPLEX_INFO = ("specified_poles", "z_poles")


def entry_record(r: EntryReport) -> dict:
    """The JSON object of one entry: the required keys first, then the extras."""
    e, d = r.entry, r.design
    states = list(MODELS[e.model])
    rec = {"at": r.at, "states": states, "inputs": list(INPUTS), "x_eq": _floats(e.x_eq),
           "u_eq": _floats(e.u_eq), "K": _floats(e.K), "poles": _pairs(d.poles)}
    rec["sched"] = [states[k] for k in e.sched]
    rec["solved"] = d.solved
    rec["residual"] = float(d.residual)
    for key, name in _INFO_KEYS.items():
        if key in d.info:
            v = d.info[key]
            rec[name] = _pairs(v) if key in _COMPLEX_INFO else (
                float(v) if np.ndim(v) == 0 else _floats(v))
    rec["poles_damping"] = [{"zeta": z, "wn_rad_s": w} for z, w in (damping(complex(p)) for p in d.poles)]
    rec["margins_of"] = r.margins_about
    rec["margins"] = [m._asdict() for m in r.margins]
    rec["max_abs_z"] = {str(hz): z for hz, z in r.max_z.items()}
    rec["stable_at"] = {str(hz): z < 1.0 for hz, z in r.max_z.items()}
    return rec


def design_record(model: str, method: str, params: str, note: str, reports: Sequence[EntryReport],
                  firmware_check: dict[int, str | None], table_bytes: int | None) -> dict:
    out = {"model": model, "method": method, "params": params,
           "entries": [entry_record(r) for r in reports]}
    out["preset_note"] = note
    out["law"] = "u = u_eq - K (x - x_eq)"
    out["firmware_check"] = {str(hz): why for hz, why in firmware_check.items()}
    if table_bytes is not None:
        out["table_bytes"] = table_bytes
    return out


# --------------------------------------------------------------------------- text
def num(x: float | None, width: int = 0, digits: int = 5) -> str:
    text = "inf" if x is None else f"{x:.{digits}g}"
    return f"{text:>{width}}" if width else text


def vector_text(names: Sequence[str], values) -> str:
    return "  ".join(f"{n}={num(float(v))}" for n, v in zip(names, values))


def matrix_text(K, rows: Sequence[str], cols: Sequence[str], indent: str = "    ") -> list[str]:
    """K as a table; entries below ROUNDOFF of the largest are rounding of a zero and shown as 0."""
    K = np.asarray(K, dtype=float)
    tiny = ROUNDOFF * float(np.max(np.abs(K))) if K.size else 0.0
    cells = [["0" if abs(v) <= tiny else num(float(v), digits=5) for v in row] for row in K]
    w = max([len(c) for row in cells for c in row] + [len(c) for c in cols] + [6])
    lines = [indent + " " * 4 + "".join(f"{c:>{w + 2}}" for c in cols)]
    for name, row in zip(rows, cells):
        lines.append(indent + f"{name:<4}" + "".join(f"{c:>{w + 2}}" for c in row))
    if tiny and np.any((np.abs(K) <= tiny) & (K != 0.0)):
        lines.append(f"{indent}(0: a value below {ROUNDOFF:g} of the largest |K|, rounding of a zero)")
    return lines


def poles_text(poles, z_poles=None, indent: str = "    ") -> list[str]:
    head = f"{indent}{'re [1/s]':>12} {'im [rad/s]':>12} {'zeta':>8} {'wn [rad/s]':>11}"
    lines = [head + ("  |z|" if z_poles is not None else "")]
    for i, p in enumerate(np.asarray(poles, dtype=complex)):
        zeta, wn = damping(complex(p))
        line = f"{indent}{p.real:>12.5g} {p.imag:>12.5g} {zeta:>8.4f} {wn:>11.5g}"
        if z_poles is not None:
            line += f"  {abs(complex(z_poles[i])):.6f}"
        lines.append(line)
    return lines


def margins_text(margins: Sequence[Margin], indent: str = "    ") -> list[str]:
    lines = [f"{indent}{'input':<6}{'GM up [dB]':>18}{'GM down [dB]':>20}{'PM [deg]':>20}  open-loop unstable poles"]
    for m in margins:
        def at(v, w, unit=""):
            return "inf" if v is None else f"{v:.3g}{unit} @ {w:.4g}"
        down = "-" if m.gm_down_db is None else at(m.gm_down_db, m.gm_down_w)
        lines.append(f"{indent}{m.input:<6}{at(m.gm_up_db, m.gm_up_w):>18}{down:>20}"
                     f"{at(m.pm_deg, m.pm_w):>20}  {m.open_loop_unstable}")
    lines.append(f"{indent}(crossing frequencies in rad/s; inf: no crossing)")
    return lines


def stability_line(max_z: dict[int, float]) -> str:
    parts = [f"{hz} Hz max |z| = {z:.4f} {'stable' if z < 1.0 else 'UNSTABLE'}" for hz, z in max_z.items()]
    return "; ".join(parts)


def entry_design_text(r: EntryReport, index: int) -> list[str]:
    e, d = r.entry, r.design
    states = MODELS[e.model]
    sched = ", ".join(states[k] for k in e.sched) or "none (applies at every reference)"
    lines = [f"entry {index}: at {r.at}  ({e.model} {e.method}, scheduled by {sched})",
             f"  x_eq  {vector_text(states, e.x_eq)}",
             f"  u_eq  {vector_text(INPUTS, e.u_eq)} V",
             f"  solved {d.solved}  (relative residual {d.residual:.2g})"]
    extras = []
    for key, label in (("lambda", "lambda*"), ("mu_bound", "max(mu_bar, mu_under)"), ("tau", "tau [s]"),
                       ("T", "T [s]"), ("dt", "dt [s]"), ("pole_error", "pole error (relative)")):
        if key in d.info:
            extras.append(f"{label} = {num(float(d.info[key]))}")
    for key in ("M", "Q", "R"):
        if key in d.info:
            extras.append(f"{key} = diag({', '.join(num(float(v), digits=4) for v in d.info[key])})")
    if extras:
        lines.append("  " + "; ".join(extras))
    lines.append("  K [V per SI unit], u = u_eq - K (x - x_eq):")
    lines += matrix_text(e.K, INPUTS, states)
    z = d.info.get("z_poles") if e.method in DISCRETE_METHODS else None
    lines.append("  closed-loop poles" + (" (s = ln(z)/dt)" if z is not None else "") + ":")
    lines += poles_text(d.poles, z)
    lines.append(f"  margins, each input loop broken at the plant input with the others closed, "
                 f"{r.margins_about}:")
    lines += margins_text(r.margins)
    lines.append(f"  at the firmware's loop rate (ZOH, this model): {stability_line(r.max_z)}")
    return lines


def entry_show_text(e: GainEntry, index: int) -> list[str]:
    states = MODELS[e.model]
    sched = " ".join(states[k] for k in e.sched) or "- (every reference)"
    return [f"entry {index}: {e.model} {e.method}, sched {sched}",
            f"  x_eq  {vector_text(states, e.x_eq)}",
            f"  u_eq  {vector_text(INPUTS, e.u_eq)} V",
            "  K:"] + matrix_text(e.K, INPUTS, states)


def fits_text(needed: int, capacities: dict[str, int]) -> str:
    return ", ".join(f"{board} {'yes' if needed <= cap else 'NO'} ({needed} of {cap} bytes)"
                     for board, cap in capacities.items())


# --------------------------------------------------------------------------- files
def board_capacities() -> dict[str, int]:
    """Payload bytes of each board's gains area."""
    return {b: Eeprom(MemoryStorage(row.storage_bytes), b).capacity(GAINS_AREA) for b, row in BOARDS.items()}


def read_table_bytes(path: str | Path) -> tuple[bytes, str]:
    """(table bytes, what the file is) of a table file or an EEPROM image (told by size and magic)."""
    path = Path(path)
    try:
        data = read_bytes_limited(path, GAINS_FILE_MAX_BYTES, "gain table file",
                                  lambda reason: TableFileError(f"{path}: {reason}"))
    except FileNotFoundError:
        raise TableFileError(f"{path}: no such file") from None
    except OSError as exc:
        raise TableFileError(f"{path}: cannot read: {exc.strerror or exc}") from None
    board = {row.storage_bytes: b for b, row in BOARDS.items()}.get(len(data))
    if board is None or not (data[:len(IMAGE_MAGIC)] == IMAGE_MAGIC or data == b"\xff" * len(data)):
        return data, "gain table file"
    eeprom = Eeprom(MemoryStorage(len(data), image=data), board)
    report = eeprom.open()
    if report.image == "blank":
        raise TableFileError(f"{path}: a blank {board} EEPROM image: no gain table")
    if report.image != "ok":
        raise TableFileError(f"{path}: not a readable {board} EEPROM image ({report.reason})")
    table = eeprom.read_area(GAINS_AREA)
    if table is None:
        raise TableFileError(f"{path}: the {board} EEPROM image holds no gain table "
                             f"(area {report.areas[GAINS_AREA]})")
    return table, f"{board} EEPROM image, gains area {report.areas[GAINS_AREA]}"


def decode_entries(data: bytes, where: str) -> list[GainEntry]:
    try:
        entries = decode_table(data)
    except GainTableError as exc:
        raise TableFileError(f"{where}: {exc}") from None
    if not entries:
        raise TableFileError(f"{where}: the table has no entries")
    return entries


def write_bytes(path: str | Path, data: bytes) -> None:
    """Whole file or nothing: written beside, then renamed."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp")
    try:
        tmp.write_bytes(data)
        tmp.replace(path)
    except OSError as exc:
        raise TableFileError(f"cannot write {path}: {exc.strerror or exc}") from None


def entries_text(n: int) -> str:
    return f"{n} entr{'y' if n == 1 else 'ies'}"


def crc_text(data: bytes) -> str:
    return f"0x{int.from_bytes(data[-4:], 'little'):08x}" if len(data) >= 4 else "-"


def json_safe(obj):
    """Plain JSON (no NaN/Infinity): non-finite numbers become null."""
    if isinstance(obj, dict):
        return {k: json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_safe(v) for v in obj]
    if isinstance(obj, (float, np.floating)):
        return float(obj) if math.isfinite(obj) else None
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj


def first_difference(a: bytes, b: bytes, name_a: str, name_b: str) -> str:
    """Where two tables first differ, by entry and value when both decode, else by byte."""
    byte = next((i for i, (x, y) in enumerate(zip(a, b)) if x != y), min(len(a), len(b)))
    where = f"first differing byte at offset {byte}"
    try:
        ea, eb = decode_table(a), decode_table(b)
    except GainTableError as exc:
        return f"{where} (one table does not decode: {exc})"
    for i, (x, y) in enumerate(zip(ea, eb)):
        states = MODELS[x.model]
        if (x.model, x.method, tuple(x.sched)) != (y.model, y.method, tuple(y.sched)):
            def kind(e):
                return f"{e.model} {e.method} sched {' '.join(MODELS[e.model][k] for k in e.sched) or '-'}"
            return f"entry {i} differs: {name_a} {kind(x)}, {name_b} {kind(y)} ({where})"
        for label, va, vb, names in (("x_eq", x.x_eq, y.x_eq, states), ("u_eq", x.u_eq, y.u_eq, INPUTS)):
            for k, (p, q) in enumerate(zip(va, vb)):
                if p != q:
                    return f"entry {i} differs: {label}[{names[k]}] {name_a} {p:.7g}, {name_b} {q:.7g} ({where})"
        for r, c in zip(*np.nonzero(np.asarray(x.K) != np.asarray(y.K))):
            return (f"entry {i} differs: K[{INPUTS[r]}][{states[c]}] {name_a} {x.K[r, c]:.7g}, "
                    f"{name_b} {y.K[r, c]:.7g} ({where})")
    return f"{name_a} has {len(ea)} entries, {name_b} {len(eb)} ({where})"
