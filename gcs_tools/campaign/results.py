"""The results of a campaign: one row per run, appended as runs complete, surviving any kill.

With pyarrow (the default) RESULTS is a Parquet dataset: a directory of part files, each
written to a temporary name and renamed into place, so a killed client leaves every part
whole; readers (pyarrow, pandas, DuckDB, Spark) read the directory as one table. Without
pyarrow, or for a path ending in ``.csv``, it is one CSV file flushed row by row (a torn last
line is dropped when read). Beside it, ``campaign.json`` names the campaign and its digest, so
``--resume`` refuses results of a different matrix.
"""
from __future__ import annotations

import csv
import json
import math
import os
import uuid
from pathlib import Path

FIXED = ("run_id", "outcome", "failures", "error", "sim_s", "tlog", "wall_s", "inputs")
VOLATILE = ("wall_s", "tlog")           # differ between two computations of the same row


class ResultsError(RuntimeError):
    """Results that cannot be used as asked (another campaign's, unreadable)."""


def have_pyarrow() -> bool:
    import importlib.util
    try:
        return importlib.util.find_spec("pyarrow.parquet") is not None
    except ImportError:            # pyarrow itself missing
        return False


def columns(campaign) -> list[str]:
    return ["run_id", *(f"a_{a.name}" for a in campaign.axes), "outcome", "failures", "error",
            *(f"m_{k}" for k in campaign.keep), "sim_s", "tlog", "wall_s", "inputs"]


def axis_label(value) -> str:
    """An axis value as one short string (the column type of every axis)."""
    if isinstance(value, list):
        return ",".join(f"{v:g}" for v in value)
    if isinstance(value, float):
        return f"{value:g}"
    return str(value)


def flat(campaign, result: dict) -> dict:
    """A fly_row result as a row of ``columns(campaign)``."""
    inputs = json.loads(result["inputs"])
    row = {c: result.get(c, math.nan if c.startswith("m_") else "") for c in columns(campaign)}
    for a in campaign.axes:
        row[f"a_{a.name}"] = axis_label(inputs.get(a.name))
    return row


def _meta_path(path: Path) -> Path:
    return path / "campaign.json" if path.suffix != ".csv" else path.with_name(path.name + ".campaign.json")


class ResultsStore:
    def __init__(self, path, campaign, *, resume: bool):
        self.path = Path(path)
        self.campaign = campaign
        self.parquet = self.path.suffix != ".csv"
        if self.parquet and not have_pyarrow():
            raise ResultsError(f"{self.path}: Parquet results need pyarrow (pip install pyarrow), "
                               "or give a RESULTS path ending in .csv")
        self.columns = columns(campaign)
        meta = _meta_path(self.path)
        exists = meta.exists() or self.path.exists()
        if exists and not resume:
            raise ResultsError(f"{self.path} already holds results: pass --resume to run only the missing "
                               "rows, or choose another --results path")
        if exists:
            old = json.loads(meta.read_text()) if meta.exists() else {}
            if old.get("digest") != campaign.digest:
                raise ResultsError(f"{self.path} holds results of another campaign matrix "
                                   f"({old.get('name', '?')}, digest {old.get('digest', '?')}; this file is "
                                   f"{campaign.digest}): the campaign file changed since")
        if self.parquet:
            self.path.mkdir(parents=True, exist_ok=True)
            for stale in self.path.glob(".tmp-*"):
                stale.unlink()            # a part the last client was writing when it died
        meta.write_text(json.dumps({"name": campaign.name, "campaign": campaign.path, "digest": campaign.digest,
                                    "runs": campaign.size, "columns": self.columns}, indent=1))
        self.done: set[str] = {r["run_id"] for r in read_rows(self.path)} if exists else set()
        self._csv = None

    def append(self, rows: list[dict]) -> None:
        rows = [r for r in rows if r["run_id"] not in self.done]     # nothing is counted twice
        if not rows:
            return
        if self.parquet:
            self._write_part(rows)
        else:
            self._append_csv(rows)
        self.done.update(r["run_id"] for r in rows)

    def _write_part(self, rows: list[dict]) -> None:
        import pyarrow as pa
        import pyarrow.parquet as pq
        table = pa.Table.from_pylist(rows, schema=_schema(self.columns))
        name = f"part-{len(list(self.path.glob('part-*.parquet'))):05d}-{uuid.uuid4().hex[:8]}.parquet"
        tmp = self.path / f".tmp-{name}"
        pq.write_table(table, tmp)
        os.replace(tmp, self.path / name)

    def _append_csv(self, rows: list[dict]) -> None:
        new = not self.path.exists() or self.path.stat().st_size == 0
        if self._csv is None:
            _drop_torn_line(self.path)
            self._csv = open(self.path, "a", newline="")     # noqa: SIM115 - closed by close()
        w = csv.DictWriter(self._csv, fieldnames=self.columns)
        if new:
            w.writeheader()
        w.writerows(rows)
        self._csv.flush()
        os.fsync(self._csv.fileno())

    def close(self) -> None:
        if self._csv is not None:
            self._csv.close()
            self._csv = None


def _schema(cols: list[str]):
    import pyarrow as pa
    return pa.schema([(c, pa.float64() if c.startswith("m_") or c in ("sim_s", "wall_s") else pa.string())
                      for c in cols])


def _drop_torn_line(path: Path, chunk: int = 4096) -> None:
    """Cut a last line the killed client left without its newline (reads only the file's tail)."""
    if not path.exists():
        return
    with open(path, "rb+") as f:
        end = f.seek(0, os.SEEK_END)
        pos = end
        while pos > 0:
            start = max(0, pos - chunk)
            f.seek(start)
            block = f.read(pos - start)
            if pos == end and block.endswith(b"\n"):
                return                               # whole
            nl = block.rfind(b"\n")
            if nl >= 0:
                f.truncate(start + nl + 1)
                return
            pos = start
        f.truncate(0)


def read_rows(path) -> list[dict]:
    """Every stored row (first copy of a run id wins), in run-id order."""
    path = Path(path)
    if not path.exists():
        raise ResultsError(f"{path}: no such results")
    if path.is_dir():
        if not have_pyarrow():
            raise ResultsError(f"{path}: reading Parquet results needs pyarrow")
        import pyarrow.parquet as pq
        rows = []
        for part in sorted(path.glob("part-*.parquet")):
            rows += pq.read_table(part).to_pylist()
    else:
        with open(path, newline="") as f:           # streamed; a torn last line (no newline) is dropped
            rows = list(csv.DictReader(line for line in f if line.endswith("\n")))
        for r in rows:
            for k, v in r.items():
                if k.startswith("m_") or k in ("sim_s", "wall_s"):
                    r[k] = float(v) if v not in ("", None) else math.nan
    seen, out = set(), []
    for r in rows:
        if r["run_id"] not in seen:
            seen.add(r["run_id"])
            out.append(r)
    return sorted(out, key=lambda r: r["run_id"])


def read_meta(path) -> dict:
    meta = _meta_path(Path(path))
    return json.loads(meta.read_text()) if meta.exists() else {}
