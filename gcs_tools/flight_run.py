"""What every one-vehicle flight of the ground tools shares (``quadsitl fly``, ``fly --scenario``,
``quadsitl compare``): opening its vehicles, closing recorder, link and vehicles, the crash tilt,
and the report written after it."""
from __future__ import annotations

from pathlib import Path

from .sitl import Fleet

CRASH_TILT_DEG = 75.0                             # beyond this the vehicle is lost


def open_fleet(opts, *, in_process: bool, echo: bool, fleet_class=Fleet) -> Fleet:
    """The vehicles of one flight: processes (``fleet_class``) or ``--in-process``."""
    if in_process:
        from .inprocess_fleet import InProcessFleet
        return InProcessFleet(opts, echo=echo)
    return fleet_class(opts, echo=echo)


def close_flight(rec, link, fleet) -> None:
    """Stop the recorder and the link (either may not have started), then the vehicles."""
    if rec is not None:
        rec.stop()
    if link is not None:
        link.close()
    fleet.stop()


def write_report(tlog: Path, out_dir: Path, say, err) -> None:
    try:
        from .report import make_report
        rep = make_report(tlog, out_dir)
    except Exception as exc:       # the flight's verdict stands; say why the report is missing
        err(f"report not written: {exc}")
        return
    from .metrics import format_table
    print("\n" + format_table(rep.table) + "\n", flush=True)
    say(f"plots and report: {rep.html}")
