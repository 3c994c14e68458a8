"""Run a campaign's rows on Dask distributed: an embedded LocalCluster, or a scheduler's address.

Each row is one task whose key is the campaign digest and the run id, so a row is computed
once per campaign however often it is submitted; a worker that dies mid-run has its task
rerun elsewhere by the scheduler (distributed's ``allowed-failures``), and the client appends a
row only once. Results reach the store as they complete, flushed at least every second.
"""
from __future__ import annotations

import logging
import math
import os
import sys
import time
from dataclasses import dataclass

from .flight import fly_row
from .results import ResultsStore, flat

FLUSH_S = 1.0
FLUSH_ROWS = 50


@dataclass
class Summary:
    total: int             # rows in the matrix
    skipped: int           # already in the results (--resume)
    ran: int
    passed: int
    failed: int            # failed a criterion or ended in an error
    interrupted: bool = False
    wall_s: float = 0.0


class Progress:
    """One line: runs done / failed / remaining and the ETA; redrawn on a terminal, else a line
    every 10 % (CI logs stay short)."""

    def __init__(self, total: int, stream=sys.stderr):
        self.total, self.stream = total, stream
        self.done = self.failed = 0
        self.t0 = time.monotonic()
        self.tty = hasattr(stream, "isatty") and stream.isatty()
        self._last_decile = -1

    def update(self, failed: bool) -> None:
        self.done += 1
        self.failed += failed
        decile = self.done * 10 // max(self.total, 1)
        if self.tty or decile != self._last_decile or self.done == self.total:
            self._last_decile = decile
            self.stream.write(("\r" if self.tty else "") + self.line() + ("" if self.tty else "\n"))
            self.stream.flush()

    def line(self) -> str:
        el = time.monotonic() - self.t0
        left = self.total - self.done
        eta = el / self.done * left if self.done else math.nan
        width = 24
        bar = "#" * (self.done * width // max(self.total, 1))
        return (f"[{bar:<{width}}] {self.done}/{self.total} done, {self.failed} failed, {left} remaining, "
                f"ETA {_dur(eta)}")

    def close(self) -> None:
        if self.tty:
            self.stream.write("\n")
            self.stream.flush()


def _dur(s: float) -> str:
    if not math.isfinite(s):
        return "--"
    m, s = divmod(int(round(s)), 60)
    return f"{m}m{s:02d}s" if m else f"{s}s"


def pin_process(cpu: int) -> None:
    """Every thread of this process onto one CPU (threads made later inherit it)."""
    for tid in os.listdir("/proc/self/task"):
        try:
            os.sched_setaffinity(int(tid), {cpu})
        except OSError:              # a thread that has just ended
            pass


def _pin_plugin():
    from distributed.diagnostics.plugin import WorkerPlugin

    class PinToCpu(WorkerPlugin):
        """Worker i of the embedded cluster on CPU i (mod the CPUs it may use). A worker's event
        loop and its task thread then never wake each other across cores: measured on two cores,
        a lone worker flies a 10 s hover in 0.60 s pinned against 0.88 s unpinned."""
        name = "quadsitl-pin-to-cpu"

        def setup(self, worker):
            cpus = sorted(os.sched_getaffinity(0))
            if isinstance(worker.name, int) and len(cpus) > 1:
                pin_process(cpus[worker.name % len(cpus)])

    return PinToCpu()


def connect(scheduler: str | None, workers: int | None):
    """A distributed Client: to ``scheduler`` (tcp://HOST:PORT), or to a new LocalCluster of
    ``workers`` single-threaded worker processes (default: one per CPU), each pinned to its own
    CPU (a worker restarted by its nanny is pinned again)."""
    from distributed import Client, LocalCluster
    if scheduler:
        return Client(scheduler, timeout="20s"), None
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")       # workers inherit it: one BLAS thread each
    cluster = LocalCluster(n_workers=workers or len(os.sched_getaffinity(0)) or 1, threads_per_worker=1,
                           processes=True, dashboard_address=None, silence_logs=logging.ERROR)
    client = Client(cluster)
    if hasattr(os, "sched_setaffinity"):
        client.register_plugin(_pin_plugin())
    return client, cluster


def error_result(campaign, row: dict, exc: BaseException) -> dict:
    """The result of a row whose task could not complete (its worker died too often, ...)."""
    import json
    return {"run_id": row["run_id"], "inputs": json.dumps({k: v for k, v in row.items() if k != "run_id"},
                                                           sort_keys=True),
            "outcome": "error", "failures": "", "error": f"{type(exc).__name__}: {exc}", "sim_s": 0.0,
            "tlog": "", "wall_s": 0.0, **{f"m_{k}": math.nan for k in campaign.keep}}


def run(campaign, results_path, *, scheduler: str | None = None, workers: int | None = None,
        resume: bool = False, keep_logs: str = "failed", log_dir: str | None = None,
        stream=sys.stderr, client=None) -> Summary:
    """Fly every row not yet in ``results_path``; returns the counts. Ctrl-C stops cleanly:
    what finished is stored, and ``resume=True`` later runs only the rest."""
    from distributed import as_completed
    t0 = time.monotonic()
    store = ResultsStore(results_path, campaign, resume=resume)
    rows = campaign.rows()
    todo = [r for r in rows if r["run_id"] not in store.done]
    summary = Summary(total=len(rows), skipped=len(rows) - len(todo), ran=0, passed=0, failed=0)
    if summary.skipped:
        print(f"resuming: {summary.skipped} of {len(rows)} runs already in {results_path}, "
              f"{len(todo)} to run", file=stream, flush=True)
    if not todo:
        store.close()
        return summary
    own = client is None
    cluster = None
    if own:
        client, cluster = connect(scheduler, workers)
    progress = Progress(len(todo), stream)
    pending: list[dict] = []
    last_flush = time.monotonic()
    try:
        shared = client.scatter(campaign, broadcast=True)
        futures = [client.submit(fly_row, shared, r, log_dir, keep_logs, key=f"quadsitl-{campaign.digest}-{r['run_id']}",
                                 pure=False) for r in todo]
        by_key = {f.key: r for f, r in zip(futures, todo)}
        for fut in as_completed(futures):
            try:
                result = fut.result()
            except Exception as exc:  # noqa: BLE001 - e.g. KilledWorker: the row's outcome, not the end
                result = error_result(campaign, by_key[fut.key], exc)
            pending.append(flat(campaign, result))
            ok = result["outcome"] == "passed"
            summary.ran += 1
            summary.passed += ok
            summary.failed += not ok
            progress.update(not ok)
            if len(pending) >= FLUSH_ROWS or time.monotonic() - last_flush >= FLUSH_S:
                store.append(pending)
                pending, last_flush = [], time.monotonic()
            fut.release()
    except KeyboardInterrupt:
        summary.interrupted = True
    finally:
        store.append(pending)
        store.close()
        progress.close()
        if own:
            client.close()
            if cluster is not None:
                cluster.close()
    summary.wall_s = time.monotonic() - t0
    return summary
