"""``quadsitl report``: plots and the seed 000 Table 5.7 metrics of a recorded flight.

    quadsitl report flight.tlog                       # -> flight-report/ next to the log
    quadsitl report flight.tlog --out out/ --window 8:16

Writes PNG plots (track vs reference on the map and in 3-D, position and attitude errors,
motor PWM and voltages, battery, estimator vs truth, mode timeline) and ONE self-contained
``report.html`` (the images embedded, the metrics table, notes and the vehicle's messages),
then prints the metrics table and the paths written. A part whose messages are not in the
log is skipped with a note, never an error. The metrics are gcs_tools.report_metrics', the
plots gcs_tools.report_plots'; this module writes the page and is the command.

What the metrics are computed from (``MetricsTable.notes`` repeats it for each flight):

* outputs: the plant's truth (HIL_STATE_QUATERNION, when the GCS enabled it with
  MAV_CMD_SET_MESSAGE_INTERVAL 115) else the vehicle's estimate (LOCAL_POSITION_NED, ATTITUDE);
* reference: POSITION_TARGET_LOCAL_NED (position, yaw) interpolated at the output samples;
  roll and pitch references are not on the link, so phi_r = theta_r = 0, the hover equilibrium
  about which the state feedback is designed (seed 001 eqs. 6.1-6.4);
* control signals u_i: the four motor voltages the ESCs read from SERVO_OUTPUT_RAW;
* the z step: the take-off segment, from the moment the height reference leaves the ground
  to the moment it leaves its first plateau (the landing, or the next leg);
* the integrals (IADu, ISu, ISE) and maxima: from the start of the take-off to the start of
  the landing (the seed's runs have no landing), or to disarming;
* the steady-state window [t1, t2]: ``--window``, else from the z settling time to the end of
  the take-off plateau.
"""
from __future__ import annotations

import argparse
import base64
import html
import math
import sys
from dataclasses import dataclass
from pathlib import Path

from . import metrics as mt
from .flightlog import FlightLog, FlightLogError
from .report_metrics import compute_metrics
from .report_plots import Figures, plot_all
from .tlog_reader import load

PROG = "quadsitl report"


# ---------------------------------------------------------------------------- HTML
def _html_table(table: mt.MetricsTable) -> str:
    rows = "".join(f"<tr><td>{html.escape(n)}</td><td><code>{html.escape(d)}</code></td>"
                   f"<td class=num>{html.escape(mt.format_value(v))}</td><td>{html.escape(u)}</td></tr>"
                   for n, d, v, u in table.rows())
    return ("<table><tr><th>metric</th><th>definition</th><th>value</th><th>unit</th></tr>"
            f"{rows}</table>")


def write_html(path: Path, log: FlightLog, table: mt.MetricsTable, figs: Figures) -> None:
    t0, t1 = log.time_span_s
    parts = [f"<!doctype html><html><head><meta charset='utf-8'><title>flight report: {html.escape(log.path.name)}"
             "</title><style>body{font-family:sans-serif;max-width:1100px;margin:auto}"
             "table{border-collapse:collapse}td,th{border:1px solid #ccc;padding:2px 8px}"
             "td.num{text-align:right;font-family:monospace}img{max-width:100%}</style></head><body>",
             f"<h1>Flight report: {html.escape(log.path.name)}</h1>",
             f"<p>system {log.system_id}, vehicle time {t0:.2f} to {t1:.2f} s; messages: "
             f"{html.escape(', '.join(log.types))}</p>",
             "<h2>Metrics (seed 000, Table 5.7)</h2>", _html_table(table),
             "<ul>" + "".join(f"<li>{html.escape(n)}</li>" for n in table.notes) + "</ul>"]
    if figs.skipped:
        parts.append("<h2>Skipped</h2><ul>" + "".join(f"<li>{html.escape(s)}</li>" for s in figs.skipped) + "</ul>")
    parts.append("<h2>Plots</h2>")
    for p in figs.written:
        data = base64.b64encode(p.read_bytes()).decode("ascii")
        parts.append(f"<h3>{html.escape(p.stem.replace('_', ' '))}</h3><img alt='{html.escape(p.stem)}' "
                     f"src='data:image/png;base64,{data}'>")
    events = sorted(log.status_texts() + log.mission_events(), key=lambda e: e.time_s)
    if events:
        parts.append("<h2>Vehicle messages</h2><table><tr><th>t [s]</th><th>text</th></tr>" +
                     "".join(f"<tr><td class=num>{e.time_s:.2f}</td><td>{html.escape(e.text)}</td></tr>"
                             for e in events) + "</table>")
    parts.append("</body></html>")
    path.write_text("\n".join(parts), encoding="utf-8")


# ---------------------------------------------------------------------------- CLI
def parse_window(text: str) -> tuple[float, float]:
    """``T1:T2`` in vehicle seconds, T1 < T2."""
    try:
        a, b = (float(x) for x in text.split(":"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected T1:T2 in seconds, got {text!r}") from None
    if not (math.isfinite(a) and math.isfinite(b)) or a >= b:
        raise argparse.ArgumentTypeError(f"expected T1 < T2, got {text!r}")
    return a, b


@dataclass(frozen=True)
class Report:
    table: mt.MetricsTable
    html: Path
    figures: Figures


def make_report(tlog: Path, out_dir: Path | None = None, window: tuple[float, float] | None = None) -> Report:
    """Load ``tlog``, write the PNGs and ``report.html`` into ``out_dir`` (default ``<stem>-report/``)."""
    log = load(tlog)
    out_dir = Path(out_dir) if out_dir is not None else tlog.with_name(f"{tlog.stem}-report")
    out_dir.mkdir(parents=True, exist_ok=True)
    table, seg = compute_metrics(log, window)
    figs = plot_all(log, out_dir, seg)
    page = out_dir / "report.html"
    write_html(page, log, table, figs)
    return Report(table, page, figs)


def run(args: argparse.Namespace) -> int:
    try:
        rep = make_report(Path(args.tlog), args.out, args.window)
    except (FlightLogError, RuntimeError, OSError) as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 1
    print(mt.format_table(rep.table))
    for s in rep.figures.skipped:
        print(f"skipped: {s}")
    print()
    for p in [*rep.figures.written, rep.html]:
        print(f"wrote {p}")
    return 0


def register(sub) -> None:
    p = sub.add_parser("report", help="plots and seed 000 metrics of a recorded flight (.tlog)",
                       description="Plots (PNG), one self-contained HTML page and the metrics of seed 000 "
                                   "Table 5.7 of a recorded flight. Times are the vehicle's, in seconds.")
    p.add_argument("tlog", help="telemetry log (.tlog) of the flight")
    p.add_argument("--out", type=Path, default=None,
                   help="output directory (default: <tlog stem>-report/ next to the log)")
    p.add_argument("--window", type=parse_window, default=None, metavar="T1:T2",
                   help="steady-state window [t1, t2] in vehicle seconds (default: from the z settling "
                        "time to the end of the take-off hold)")
    p.set_defaults(func=run)
