"""``quadsitl campaign``: many deterministic flights on Dask distributed, and what they say.

    quadsitl campaign run examples/campaigns/smoke.toml                 # embedded LocalCluster
    quadsitl campaign run FILE --scheduler tcp://10.0.0.5:8786          # an existing cluster
    quadsitl campaign run FILE --resume                                 # only the missing rows
    quadsitl campaign report smoke-results.parquet                      # exit 1 if any run failed
    quadsitl campaign report smoke-results.parquet --rerun r0007        # fly one row again, with its tlog

The campaign file format is in gcs_tools/campaign/spec.py and the README.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from . import spec
from .results import ResultsError, have_pyarrow, read_meta, read_rows

PROG = "quadsitl campaign"


def default_results(campaign) -> Path:
    return Path(f"{campaign.name}-results.{'parquet' if have_pyarrow() else 'csv'}")


def cmd_run(args) -> int:
    import importlib.util
    if importlib.util.find_spec("distributed") is None:          # the engine every run goes through
        print(f"{PROG}: needs Dask distributed: pip install 'quadsitl[campaign]' (dask[distributed], pyarrow)",
              file=sys.stderr)
        return 2
    from .runner import run
    try:
        campaign = spec.load(args.file)
    except spec.CampaignError as exc:
        print(f"{PROG}: {exc}", file=sys.stderr)
        return 2
    results = Path(args.results) if args.results else default_results(campaign)
    log_dir = args.log_dir or str(results.with_name(results.stem + "-logs").resolve())
    print(f"campaign {campaign.name}: {campaign.size} runs "
          f"({' x '.join(f'{a.name} {len(a.values)}' for a in campaign.axes) or 'one run'}), "
          f"{campaign.duration_s:g} s each, on {args.scheduler or f'a local cluster of {args.workers or _cpus()} workers'}",
          flush=True)
    try:
        s = run(campaign, results, scheduler=args.scheduler, workers=args.workers, resume=args.resume,
                keep_logs=args.keep_logs, log_dir=log_dir)
    except ResultsError as exc:
        print(f"{PROG}: {exc}", file=sys.stderr)
        return 2
    rows = read_rows(results) if results.exists() else []
    passed = sum(r["outcome"] == "passed" for r in rows)
    print(f"results: {results.resolve()}")
    if s.interrupted:
        print(f"interrupted: {len(rows)} of {s.total} runs stored; `{PROG} run {args.file} --resume` runs the rest")
        return 130
    print(f"{len(rows)} runs: {passed} passed, {len(rows) - passed} failed")
    return 0 if passed == len(rows) else 1


def _cpus() -> int:
    import os
    return os.cpu_count() or 1


def cmd_report(args) -> int:
    from .report import same_result, text_summary, write_html
    try:
        rows = read_rows(args.results)
    except ResultsError as exc:
        print(f"{PROG}: {exc}", file=sys.stderr)
        return 2
    meta = read_meta(args.results)
    if args.rerun:
        return rerun(args, rows, meta, same_result)
    print(text_summary(rows, meta))
    out = Path(args.out) if args.out else Path(args.results).with_name(Path(args.results).stem + "-report.html")
    write_html(out, rows, meta)
    print(f"\nreport: {out.resolve()}")
    bad = sum(r["outcome"] != "passed" for r in rows)
    return 1 if bad else 0


def rerun(args, rows, meta, same_result) -> int:
    from .flight import fly_row
    stored = next((r for r in rows if r["run_id"] == args.rerun), None)
    if stored is None:
        print(f"{PROG}: no run {args.rerun!r} in {args.results}", file=sys.stderr)
        return 2
    path = args.campaign or meta.get("campaign")
    try:
        campaign = spec.load(path)
    except (spec.CampaignError, TypeError) as exc:
        print(f"{PROG}: the campaign file of these results: {exc} (give it with --campaign FILE)", file=sys.stderr)
        return 2
    if meta.get("digest") and meta["digest"] != campaign.digest:
        print(f"{PROG}: {path} changed since these results were made (digest {campaign.digest}, results "
              f"{meta['digest']})", file=sys.stderr)
        return 2
    log_dir = args.log_dir or str(Path(args.results).with_name(Path(args.results).stem + "-rerun").resolve())
    from .results import flat
    fresh = flat(campaign, fly_row(campaign, campaign.row(args.rerun), log_dir, keep_logs="all"))
    print(f"{args.rerun}: {fresh['outcome']}" + (f" ({fresh['error'] or fresh['failures']})"
                                                  if fresh["outcome"] != "passed" else ""))
    print(f"tlog: {fresh['tlog']}  (quadsitl report {fresh['tlog']})")
    diffs = same_result(stored, fresh)
    if diffs:
        print("differs from the stored result:\n  " + "\n  ".join(diffs))
        return 1
    print("equals the stored result")
    return 0


def register(sub) -> None:
    ap = sub.add_parser("campaign", help="run many deterministic flights on Dask and report on them",
                        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    cs = ap.add_subparsers(dest="campaign_command", metavar="run|report", required=True)
    r = cs.add_parser("run", help="fly every row of a campaign file")
    r.add_argument("file", help="campaign file (TOML)")
    r.add_argument("--results", default=None,
                   help="results path: a Parquet dataset directory, or a .csv file (default NAME-results.parquet)")
    r.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT", help="an existing Dask scheduler")
    r.add_argument("--workers", type=int, default=None, help="local cluster size (default: one per CPU)")
    r.add_argument("--resume", action="store_true", help="keep the results there and run only the missing rows")
    r.add_argument("--keep-logs", choices=("failed", "all", "none"), default="failed",
                   help="keep each run's tlog: of failed runs (default), of all, or none")
    r.add_argument("--log-dir", default=None, help="where kept tlogs go (default RESULTS-logs/, reachable by workers)")
    r.set_defaults(func=cmd_run)
    p = cs.add_parser("report", help="summary, plots and one HTML page of a campaign's results")
    p.add_argument("results", help="results of `campaign run` (Parquet directory or .csv)")
    p.add_argument("--out", default=None, help="HTML page (default RESULTS-report.html)")
    p.add_argument("--rerun", default=None, metavar="ID", help="fly run ID again here, with its tlog")
    p.add_argument("--campaign", default=None, help="the campaign file for --rerun (default: the one recorded)")
    p.add_argument("--log-dir", default=None, help="where --rerun writes the tlog")
    p.set_defaults(func=cmd_report)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="quadsitl")
    register(ap.add_subparsers(dest="command"))
    args = ap.parse_args(["campaign", *(sys.argv[1:] if argv is None else argv)])
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
