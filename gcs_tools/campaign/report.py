"""``quadsitl campaign report``: what a campaign's results say, as text and one HTML page.

The summary: pass rate per value of every axis, the failing runs worst first (errors, then
the most criteria broken), and each metric's spread; plots of the metric distributions and of
pass/fail over the matrix axes. ``--rerun ID`` flies one row again here, with its tlog for
``quadsitl report``, and checks the result equals the stored one.
"""
from __future__ import annotations

import base64
import html
import io
import json
import math
from collections import defaultdict
from pathlib import Path

from .results import VOLATILE

WORST_SHOWN = 20


def failed(row: dict) -> bool:
    return row["outcome"] != "passed"


def axes_of(rows: list[dict]) -> list[str]:
    return [c for c in rows[0] if c.startswith("a_")] if rows else []


def metrics_of(rows: list[dict]) -> list[str]:
    return [c for c in rows[0] if c.startswith("m_")] if rows else []


def pass_rates(rows: list[dict]) -> dict[str, list[tuple[str, int, int]]]:
    """axis -> [(value, runs, passed)] in first-seen order."""
    out = {}
    for axis in axes_of(rows):
        counts: dict[str, list[int]] = {}
        for r in rows:
            c = counts.setdefault(r[axis], [0, 0])
            c[0] += 1
            c[1] += not failed(r)
        out[axis[2:]] = [(v, n, p) for v, (n, p) in counts.items()]
    return out


def worst_first(rows: list[dict]) -> list[dict]:
    bad = [r for r in rows if failed(r)]
    return sorted(bad, key=lambda r: (r["outcome"] != "error", -len([f for f in r["failures"].split("; ") if f]),
                                      r["run_id"]))


def spread(rows: list[dict]) -> list[tuple[str, float, float, float]]:
    """(metric, min, median, max) over the runs that have it."""
    out = []
    for m in metrics_of(rows):
        vals = sorted(v for v in (r[m] for r in rows) if isinstance(v, float) and math.isfinite(v))
        if vals:
            out.append((m[2:], vals[0], vals[len(vals) // 2], vals[-1]))
    return out


def text_summary(rows: list[dict], meta: dict) -> str:
    n, bad = len(rows), sum(map(failed, rows))
    lines = [f"campaign {meta.get('name', '?')}: {n} runs"
             + (f" of {meta['runs']}" if meta.get("runs") and meta["runs"] != n else "")
             + f", {n - bad} passed, {bad} failed", "", "pass rate per axis value:"]
    for axis, vals in pass_rates(rows).items():
        for v, k, p in vals:
            lines.append(f"  {axis:<28} {v:<22} {p:>5}/{k:<5} {100.0 * p / k:5.1f} %")
    if bad:
        lines += ["", f"failed runs, worst first{' (first ' + str(WORST_SHOWN) + ')' if bad > WORST_SHOWN else ''}:"]
        for r in worst_first(rows)[:WORST_SHOWN]:
            axes = " ".join(f"{a[2:]}={r[a]}" for a in axes_of(rows))
            lines.append(f"  {r['run_id']}  {axes}  {r['error'] or r['failures']}"
                         + (f"  tlog {r['tlog']}" if r.get("tlog") else ""))
    lines += ["", "metrics (min / median / max):"]
    for m, lo, med, hi in spread(rows):
        lines.append(f"  {m:<26} {lo:12.4g} {med:12.4g} {hi:12.4g}")
    return "\n".join(lines)


def _png(fig) -> str:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90, bbox_inches="tight")
    import matplotlib.pyplot as plt
    plt.close(fig)
    return base64.b64encode(buf.getvalue()).decode("ascii")


def plots(rows: list[dict]) -> dict[str, str]:
    """name -> base64 PNG: metric distributions (passed and failed stacked), pass rate per axis."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    out = {}
    ms = [m for m in metrics_of(rows) if any(math.isfinite(r[m]) for r in rows)]
    if ms:
        cols = 4
        nrow = math.ceil(len(ms) / cols)
        fig, axs = plt.subplots(nrow, cols, figsize=(4 * cols, 2.6 * nrow), squeeze=False)
        for ax, m in zip(axs.flat, ms):
            ok = [r[m] for r in rows if not failed(r) and math.isfinite(r[m])]
            ko = [r[m] for r in rows if failed(r) and math.isfinite(r[m])]
            ax.hist([ok, ko], bins=20, stacked=True, color=["tab:green", "tab:red"], label=["passed", "failed"])
            ax.set_title(m[2:], fontsize=9)
        for ax in list(axs.flat)[len(ms):]:
            ax.axis("off")
        axs.flat[0].legend(fontsize=8)
        fig.tight_layout()
        out["metric distributions"] = _png(fig)
    rates = pass_rates(rows)
    if rates:
        fig, axs = plt.subplots(1, len(rates), figsize=(max(4, 3.2 * len(rates)), 3), squeeze=False)
        for ax, (axis, vals) in zip(axs.flat, rates.items()):
            labels = [v for v, _, _ in vals]
            ax.bar(range(len(vals)), [100.0 * p / k for _, k, p in vals], color="tab:blue")
            ax.set_xticks(range(len(vals)), labels, rotation=45, ha="right", fontsize=7)
            ax.set_ylim(0, 105)
            ax.set_title(axis, fontsize=9)
            ax.set_ylabel("pass %", fontsize=8)
        fig.tight_layout()
        out["pass rate per axis value"] = _png(fig)
    # the two axes with the most values (seeds last: a pass rate over noise seeds says little)
    axes = sorted(axes_of(rows), key=lambda c: (c == "a_seed", -len({r[c] for r in rows})))
    if len(axes) >= 2:
        a, b = axes[0], axes[1]
        xs, ys = sorted({r[a] for r in rows}, key=_num), sorted({r[b] for r in rows}, key=_num)
        grid = defaultdict(lambda: [0, 0])
        for r in rows:
            g = grid[(r[a], r[b])]
            g[0] += 1
            g[1] += not failed(r)
        fig, ax = plt.subplots(figsize=(1 + 0.5 * len(xs), 1 + 0.4 * len(ys)))
        img = [[(100.0 * grid[(x, y)][1] / grid[(x, y)][0]) if grid[(x, y)][0] else math.nan for x in xs] for y in ys]
        im = ax.imshow(img, cmap="RdYlGn", vmin=0, vmax=100, aspect="auto", origin="lower")
        ax.set_xticks(range(len(xs)), xs, rotation=45, ha="right", fontsize=7)
        ax.set_yticks(range(len(ys)), ys, fontsize=7)
        ax.set_xlabel(a[2:])
        ax.set_ylabel(b[2:])
        fig.colorbar(im, ax=ax, label="pass %")
        out[f"pass rate over {a[2:]} x {b[2:]}"] = _png(fig)
    return out


def _num(s: str):
    try:
        return (0, float(s))
    except ValueError:
        return (1, s)


def write_html(path: Path, rows: list[dict], meta: dict) -> None:
    esc = html.escape
    n, bad = len(rows), sum(map(failed, rows))
    parts = ["<!doctype html><html><head><meta charset='utf-8'>",
             f"<title>campaign {esc(meta.get('name', ''))}</title><style>body{{font-family:sans-serif;"
             "max-width:1200px;margin:auto}table{border-collapse:collapse}td,th{border:1px solid #ccc;"
             "padding:2px 8px}td.num{text-align:right;font-family:monospace}.bad{color:#b00}img{max-width:100%}"
             "</style></head><body>",
             f"<h1>campaign {esc(meta.get('name', ''))}</h1><p>{n} runs: {n - bad} passed, "
             f"<span class=bad>{bad} failed</span> (campaign file {esc(str(meta.get('campaign', '?')))}, "
             f"digest {esc(str(meta.get('digest', '?')))})</p>", "<h2>pass rate per axis value</h2><table>"
             "<tr><th>axis</th><th>value</th><th>runs</th><th>passed</th><th>rate</th></tr>"]
    for axis, vals in pass_rates(rows).items():
        for v, k, p in vals:
            parts.append(f"<tr><td>{esc(axis)}</td><td>{esc(v)}</td><td class=num>{k}</td><td class=num>{p}</td>"
                         f"<td class=num>{100.0 * p / k:.1f} %</td></tr>")
    parts.append("</table>")
    if bad:
        parts.append("<h2>failed runs, worst first</h2><table><tr><th>run</th>"
                     + "".join(f"<th>{esc(a[2:])}</th>" for a in axes_of(rows)) + "<th>why</th><th>tlog</th></tr>")
        for r in worst_first(rows):
            parts.append(f"<tr><td>{esc(r['run_id'])}</td>" + "".join(f"<td>{esc(r[a])}</td>" for a in axes_of(rows))
                         + f"<td class=bad>{esc(r['error'] or r['failures'])}</td><td>{esc(r.get('tlog') or '')}</td></tr>")
        parts.append("</table>")
    parts.append("<h2>metrics</h2><table><tr><th>metric</th><th>min</th><th>median</th><th>max</th></tr>")
    for m, lo, med, hi in spread(rows):
        parts.append(f"<tr><td>{esc(m)}</td><td class=num>{lo:.4g}</td><td class=num>{med:.4g}</td>"
                     f"<td class=num>{hi:.4g}</td></tr>")
    parts.append("</table>")
    for title, data in plots(rows).items():
        parts.append(f"<h2>{esc(title)}</h2><img alt='{esc(title)}' src='data:image/png;base64,{data}'>")
    parts.append("</body></html>")
    path.write_text("".join(parts))


def same_result(stored: dict, fresh: dict) -> list[str]:
    """The deterministic fields where two computations of a row differ (empty: equal)."""
    diffs = []
    for k, v in stored.items():
        if k in VOLATILE or k not in fresh:
            continue
        w = fresh[k]
        if isinstance(v, float) and isinstance(w, float) and math.isnan(v) and math.isnan(w):
            continue
        if k == "inputs":
            v, w = json.loads(v), json.loads(w)
        if v != w:
            diffs.append(f"{k}: stored {v!r}, now {w!r}")
    return diffs
