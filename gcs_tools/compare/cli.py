"""``quadsitl compare``: fly controllers over scenarios and print seed 000 Table 5.7 side by side.

    quadsitl compare --controllers all --scenario circle,circle-step --jobs 2
    quadsitl compare --controllers pd,pd-track,ismc-tanh --scenario my.toml --in-process

Every controller flies every scenario (same seed, lockstep: the same table bit for bit), over
the real processes (plant + firmware per flight, pinned to a CPU per job) or in process. One
progress line per flight on stderr; per scenario the table on stdout with the limits checked
(max linear speed <= 4 m/s, max angular speed <= 75 deg/s, overshoot in z <= 10 %); in --out:
compare.html (tracks, errors, controls, tables), table.csv, table.json (full precision), one
tlog per flight. Exit 0 when every flight flew within the limits; 1 naming each controller and
scenario that broke a limit or failed (crash, timeout, refused arming); 2 for a usage error.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from quadsitl_common.controllers import COMPARE_ALL, VARIANTS, known_names

from ..sitl_cli import _airframe, _speed
from . import scenario as scn
from .runner import FlightOutcome, FlightSpec, fly_all
from .table import FlightRow, breaches, flight_metrics, format_scenario, missing_samples, to_csv, to_json

PROG = "quadsitl compare"


class UsageError(Exception):
    pass


def parse_controllers(text: str) -> list[str]:
    if text.strip() == "all":
        return list(COMPARE_ALL)
    names = [n.strip() for n in text.split(",") if n.strip()]
    bad = [n for n in names if n not in VARIANTS]
    if bad or not names:
        raise UsageError(f"unknown controller(s) {', '.join(bad) or repr(text)} (known: all, {known_names()})")
    return list(dict.fromkeys(names))


def parse_scenarios(text: str) -> list[scn.Scenario]:
    out = []
    for ref in dict.fromkeys(r.strip() for r in text.split(",") if r.strip()):
        if ref not in scn.SHIPPED and not Path(ref).is_file():
            raise UsageError(f"unknown scenario {ref!r}: not a file, and the shipped ones are "
                             f"{', '.join(scn.SHIPPED)}")
        out.append(scn.resolve(ref))
    if not out:
        raise UsageError("no scenario given")
    names = [s.name for s in out]
    if len(set(names)) != len(names):
        raise UsageError(f"two scenarios share a name ({', '.join(names)}): their files would collide")
    return out


def evaluate(outcome: FlightOutcome) -> FlightRow:
    """The table column of a flown flight: its metrics and breaches, or why it failed."""
    sc, spec = outcome.spec.scenario, outcome.spec
    row = FlightRow(sc.name, spec.controller)
    if outcome.error:
        row.failed = outcome.error
        return row
    from ..flightlog import FlightLogError
    from ..tlog_reader import load
    try:
        log = load(outcome.tlog)
    except (FlightLogError, OSError) as exc:
        row.failed = f"the tlog cannot be read: {exc}"
        return row
    missing = missing_samples(log, sc.t0_s, sc.end_s)
    if missing:
        row.failed = "50 Hz samples missing in the window (" + ", ".join(
            f"{k} {'absent' if v < 0 else v}" for k, v in missing.items()) + "): a slower --speed or fewer --jobs"
        return row
    row.metrics, _notes = flight_metrics(log, sc)
    row.breaches = breaches(row.metrics)
    return row


def _result_line(row: FlightRow, wall_s: float) -> str:
    if row.failed:
        return f"FAILED: {row.failed}"
    m = row.metrics
    head = (f"{wall_s:.1f} s wall; max {m['max_linear_speed_m_s']:.2f} m/s, "
            f"{m['max_angular_speed_rad_s'] * 57.29577951308232:.1f} deg/s, UP {m['overshoot_z'] * 100:.1f} %")
    return head + ("; breaks: " + "; ".join(row.breaches) if row.breaches else "; within the limits")


def run(args: argparse.Namespace) -> int:
    err = lambda text: print(f"{PROG}: error: {text}", file=sys.stderr, flush=True)   # noqa: E731
    try:
        controllers = parse_controllers(args.controllers)
        scenarios = parse_scenarios(args.scenario)
        if args.jobs < 1:
            raise UsageError("--jobs must be at least 1")
    except UsageError as exc:
        err(str(exc))
        return 2
    except scn.ScenarioError as exc:
        err(str(exc))
        return 1
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    specs = [FlightSpec(c, sc, out, seed=args.seed, airframe=args.airframe, board=args.board, speed=args.speed,
                        in_process=args.in_process) for sc in scenarios for c in controllers]
    rows: list[FlightRow | None] = [None] * len(specs)
    wall0 = time.monotonic()

    def progress(k: int, n: int, spec: FlightSpec, outcome: FlightOutcome | None) -> None:
        if outcome is None:
            print(f"[{k + 1}/{n}] {spec.label} ...", file=sys.stderr, flush=True)
            return
        rows[k] = evaluate(outcome)
        print(f"[{k + 1}/{n}] {spec.label}: {_result_line(rows[k], outcome.wall_s)}", file=sys.stderr, flush=True)

    try:
        outcomes = fly_all(specs, args.jobs, instance=args.instance, progress=progress, echo=args.verbose)
    except KeyboardInterrupt:
        err("interrupted")
        return 130
    done = [r for r in rows if r is not None]
    for sc in scenarios:
        print(format_scenario(sc.name, [r for r in done if r.scenario == sc.name]) + "\n", flush=True)
    meta = {"seed": args.seed, "speed": args.speed, "airframe": args.airframe, "board": args.board,
            "scenarios": [s.name for s in scenarios], "controllers": controllers}
    (out / "table.json").write_text(to_json(done, meta) + "\n", encoding="utf-8")
    (out / "table.csv").write_text(to_csv(done), encoding="utf-8")
    (out / "wall.json").write_text(json.dumps({o.spec.label: round(o.wall_s, 2) for o in outcomes}, indent=1)
                                   + "\n", encoding="utf-8")
    command = (f"quadsitl compare --controllers {','.join(controllers)} --scenario "
               f"{','.join(s.name for s in scenarios)}" + (f" --seed {args.seed}" if args.seed is not None else ""))
    page = _write_page(out, scenarios, done, outcomes, command, err)
    print(f"wrote {out / 'table.json'}, {out / 'table.csv'}" + (f", {page}" if page else ""), flush=True)
    print(f"{len(specs)} flights in {time.monotonic() - wall0:.0f} s wall", file=sys.stderr, flush=True)
    bad = [r for r in done if r.failed or r.breaches]
    if bad:
        err("; ".join(f"{r.controller} on {r.scenario} " + (f"failed ({r.failed})" if r.failed else
                                                           "breaks " + ", ".join(r.breaches)) for r in bad))
        return 1
    return 0


def _write_page(out: Path, scenarios, rows: list[FlightRow], outcomes: list[FlightOutcome], command: str, err):
    try:
        from ..tlog_reader import load
        from .page import plot_scenario, write_page
        sections = []
        for sc in scenarios:
            flights = [(o.spec.controller, load(o.tlog)) for o in outcomes
                       if o.spec.scenario.name == sc.name and o.tlog is not None and not o.error]
            sc_rows = [r for r in rows if r.scenario == sc.name]
            sections.append((sc, sc_rows, plot_scenario(sc, flights, out) if flights else []))
        page = out / "compare.html"
        write_page(page, sections, command)
        return page
    except Exception as exc:      # the table and the verdict stand; say why the page is missing
        err(f"compare.html not written: {exc}")
        return None


def register(sub) -> None:
    ap = sub.add_parser("compare", help="fly controllers over scenarios; seed 000 Table 5.7 side by side, limits, HTML",
                        description=__doc__.split("\n\n")[0])
    ap.add_argument("--controllers", default="all", metavar="NAME,...|all",
                    help=f"controllers (default all: {', '.join(COMPARE_ALL)}); known: {known_names()}")
    ap.add_argument("--scenario", default="circle,circle-step", metavar="NAME|FILE,...",
                    help=f"shipped scenarios ({', '.join(scn.SHIPPED)}) or scenario files (default circle,circle-step)")
    ap.add_argument("--out", default="compare-run", help="output directory (default compare-run/)")
    ap.add_argument("--jobs", type=int, default=1, help="parallel flights, each on its own CPU (default 1)")
    ap.add_argument("--instance", type=int, default=0, metavar="N",
                    help="first vehicle instance (job j flies as N + j: its own firmware ports; default 0)")
    ap.add_argument("--in-process", action="store_true",
                    help="plant and firmware in this process (no processes; the same table)")
    ap.add_argument("--seed", type=int, default=None, help="noise seed of every flight (default: the scenario's)")
    ap.add_argument("--speed", type=_speed, default="max", help="lockstep pace: S x wall clock or max (default)")
    ap.add_argument("--airframe", type=_airframe, default="savs", help="plant airframe preset or JSON path")
    ap.add_argument("--board", choices=("pixhawk", "mega2560"), default="pixhawk")
    ap.add_argument("-v", "--verbose", action="store_true", help="echo the vehicles' logs")
    ap.set_defaults(func=run)
