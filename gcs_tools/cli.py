"""``quadsitl``: one command for the ground side, with subcommands (also ``python -m gcs_tools``).

    quadsitl sitl [--count N]            start vehicles (plant + firmware), wait until ready
    quadsitl fly MISSION                 launch, upload, arm, fly to completion, land, report
    quadsitl mission upload|download|clear|verify|current
    quadsitl plan PATH.geojson           bike-path inspection mission (.plan + .waypoints)
    quadsitl param list|get|set|save|load|diff
    quadsitl gains design|show|write|upload|download|verify   gain tables (seed 001 ch. IV)
    quadsitl watch | record OUT.tlog | inspect TLOG
    quadsitl report TLOG                 plots, HTML page and the metrics of seed 000 Table 5.7
    quadsitl compare                     controllers side by side over scenarios (seed 000 Table 5.7)
    quadsitl demo                        what `make demo` runs

Connection options follow pymavlink/MAVProxy: ``--master udpin:0.0.0.0:14550`` (default),
``udpout:HOST:PORT``, ``tcp:HOST:PORT`` or a ``.tlog`` for the reading tools; ``--source-system``.
"""
from __future__ import annotations

import argparse
import importlib
import sys

# subcommand modules, in the order `quadsitl --help` lists them; each has register(sub)
MODULES = ("sitl_cli", "fly", "mission_cli", "planner_cli", "param_cli", "gains", "watch", "record", "inspect", "report", "campaign.cli", "compare.cli", "demo")


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="quadsitl", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="command", metavar="COMMAND")
    for name in MODULES:
        module = importlib.import_module(f"gcs_tools.{name}")
        module.register(sub)
    return ap


def main(argv=None) -> int:
    ap = build_parser()
    args = ap.parse_args(argv)
    if not getattr(args, "func", None):
        ap.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:            # `quadsitl param list | head`
        return 0


if __name__ == "__main__":
    sys.exit(main())
