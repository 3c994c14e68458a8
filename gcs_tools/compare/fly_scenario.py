"""``quadsitl fly --scenario NAME|FILE``: one vehicle flies a scenario (gcs_tools.compare.scenario)
instead of a mission, with fly's options (--controller, --speed, --in-process, --workdir, ...),
and the same report: WORKDIR/flight.tlog, WORKDIR/report/ (plots, report.html, its metrics) and
the scenario's Table 5.7 column over the trajectory windows with the limits it checks. Exit 0
when it flew to the end of the trajectory within the limits, 1 otherwise with the reason.
"""
from __future__ import annotations

import sys
from pathlib import Path

from ..link import Link, LinkError
from ..flight_run import close_flight, open_fleet
from ..sitl import SitlError
from ..sitl_cli import fleet_options
from . import scenario as scn
from .runner import FlightFailed, grow_buffer, watch, store_mission
from .table import FlightRow, breaches, flight_metrics, format_scenario, missing_samples


def run_fly_scenario(args) -> int:
    say = lambda text: print(f"quadsitl fly: {text}", flush=True)          # noqa: E731
    err = lambda text: print(f"quadsitl fly: error: {text}", file=sys.stderr, flush=True)   # noqa: E731
    if args.mission:
        err("give a MISSION or --scenario, not both")
        return 2
    if args.scenario not in scn.SHIPPED and not Path(args.scenario).is_file():
        err(f"unknown scenario {args.scenario!r}: not a file, and the shipped ones are {', '.join(scn.SHIPPED)}")
        return 2
    try:
        sc = scn.resolve(args.scenario)
    except scn.ScenarioError as exc:
        err(str(exc))
        return 1
    opts = fleet_options(args, default_speed="max")
    opts.count = 1
    opts.firmware_args.append(f"--commands={sc.commands()}")
    opts.plant_args += sc.plant_args()
    opts.seed = sc.seed if args.seed == 0 else args.seed          # fly's --seed defaults to 0
    opts.wipe = opts.wipe or sc.kind != "mission"
    workdir = Path(opts.workdir)
    workdir.mkdir(parents=True, exist_ok=True)
    tlog = Path(args.tlog) if args.tlog else workdir / "flight.tlog"
    fleet = open_fleet(opts, in_process=args.in_process, echo=args.verbose)
    rec = link = None
    error = ""
    try:
        if sc.kind == "mission":
            from .runner import FlightSpec
            store_mission(FlightSpec(args.controller or "lqr", sc, workdir, board=args.board), fleet.vehicles[0].eeprom)
        fleet.start()
        fleet.wait_ready(args.ready_timeout)
        v = fleet.vehicles[0]
        say(f"vehicle {v.instance} ready (sysid {v.sysid}); scenario {sc.name}: {sc.commands()}")
        link = Link.open(v.gcs_master, source_system=args.source_system, target_system=v.sysid,
                         timeout_s=args.link_timeout)
        grow_buffer(link)
        link.wait_heartbeat()
        from ..record import Recorder
        rec = Recorder(link, tlog, overwrite=True).start(truth=True)
        watch(link, sc, fleet)
        say(f"trajectory flown to t={sc.end_s:g} s (vehicle time)")
    except (FlightFailed, LinkError, SitlError, OSError, ValueError) as exc:
        error = str(exc)
    except KeyboardInterrupt:
        err("interrupted")
        return 130
    finally:
        close_flight(rec, link, fleet)
    if rec is not None and tlog.exists() and not args.no_report:
        from ..flight_run import write_report
        write_report(tlog, workdir / "report", say, err)
    if not error and tlog.exists():
        from ..tlog_reader import load
        log = load(tlog)
        missing = missing_samples(log, sc.t0_s, sc.end_s)
        if missing:
            error = f"50 Hz samples missing in the trajectory window: {missing}"
        else:
            values, _ = flight_metrics(log, sc)
            row = FlightRow(sc.name, args.controller or "(EEPROM's)", metrics=values, breaches=breaches(values))
            print(format_scenario(sc.name, [row]), flush=True)
            if row.breaches:
                error = "limits broken: " + "; ".join(row.breaches)
    if error:
        err(error)
        return 1
    return 0
