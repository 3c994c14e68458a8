"""The compare page: per scenario the overlaid tracks (top view, reference dashed), the errors in
x, y, z against time, the control signals (motor voltages), and Table 5.7; PNGs next to the page
as ``quadsitl report`` writes them, embedded in one self-contained ``compare.html``.
"""
from __future__ import annotations

import base64
import html
import math
from pathlib import Path

import numpy as np

from .. import metrics as mt
from ..flightlog import FlightLog
from .scenario import Scenario
from .table import FlightRow, LIMITS, LIMITS_BY_KEY


def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _save(plt, fig, path: Path, written: list[Path]) -> None:
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)
    written.append(path)


def plot_scenario(sc: Scenario, flights: list[tuple[str, FlightLog]], out_dir: Path) -> list[Path]:
    """Tracks, errors and controls of every flight of one scenario; the PNG paths."""
    plt = _plt()
    written: list[Path] = []
    t0, t1 = sc.t0_s, sc.end_s
    colors = plt.get_cmap("tab20")
    fig, ax = plt.subplots(figsize=(7, 7))
    ref_drawn = False
    for k, (name, log) in enumerate(flights):
        truth, ref = log.truth(), log.reference()
        if truth is None:
            continue
        p = truth.between(t0, t1)
        ax.plot(p["e_m"], p["n_m"], lw=1, color=colors(k % 20), label=name)
        if ref is not None and not ref_drawn:
            r = ref.between(t0, t1)
            ax.plot(r["e_m"], r["n_m"], "k--", lw=1.2, label="reference")
            ref_drawn = True
    ax.set_xlabel("east [m]")
    ax.set_ylabel("north [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    ax.set_title(f"{sc.name}: tracks over the trajectory (truth), top view")
    _save(plt, fig, out_dir / f"{sc.name}_tracks.png", written)

    fig, axes = plt.subplots(3, 1, figsize=(10, 8), sharex=True)
    for k, (name, log) in enumerate(flights):
        truth, ref = log.truth(), log.reference()
        if truth is None or ref is None:
            continue
        p = truth.between(t0, t1)
        errs = (ref.at(p.time_s, "n_m") - p["n_m"], ref.at(p.time_s, "e_m") - p["e_m"],
                p["d_m"] - ref.at(p.time_s, "d_m"))
        for a, e in zip(axes, errs):
            a.plot(p.time_s - t0, e, lw=0.8, color=colors(k % 20), label=name)
    for a, lab in zip(axes, ("x (north)", "y (east)", "z (up)")):
        a.set_ylabel(f"{lab} error [m]")
        a.grid(True, alpha=0.3)
        a.axvspan(sc.steady_from_s, sc.duration_s, color="tab:green", alpha=0.06, lw=0)
    axes[0].legend(fontsize=7, ncol=4)
    axes[0].set_title(f"{sc.name}: reference - truth (steady-state window shaded)")
    axes[-1].set_xlabel("time from the trajectory start [s]")
    _save(plt, fig, out_dir / f"{sc.name}_errors.png", written)

    fig, axes = plt.subplots(3, 1, figsize=(10, 8), sharex=True)
    for k, (name, log) in enumerate(flights):
        m = log.motors()
        if m is None:
            continue
        m = m.between(t0, t1)
        v = [m[f"voltage{i}_v"] for i in range(1, 5)]
        for a, sig in zip(axes, (np.mean(v, axis=0), v[0] - v[2], v[3] - v[1])):
            a.plot(m.time_s - t0, sig, lw=0.7, color=colors(k % 20), label=name)
    for a, lab in zip(axes, ("mean u_i [V]", "u1 - u3 (pitch) [V]", "u4 - u2 (roll) [V]")):
        a.set_ylabel(lab)
        a.grid(True, alpha=0.3)
    axes[0].legend(fontsize=7, ncol=4)
    axes[0].set_title(f"{sc.name}: control signals (motor voltages, SERVO_OUTPUT_RAW)")
    axes[-1].set_xlabel("time from the trajectory start [s]")
    _save(plt, fig, out_dir / f"{sc.name}_controls.png", written)
    return written


def _table_html(rows: list[FlightRow]) -> str:
    head = "".join(f"<th>{html.escape(r.controller)}</th>" for r in rows)
    body = []
    for key, row in mt.ROWS.items():
        cells = []
        for r in rows:
            if r.failed:
                cells.append("<td class=bad>failed</td>")
                continue
            v = r.metrics.get(key, math.nan)
            text = "n/a" if v is None or not math.isfinite(v) else mt.format_value(v)
            broke = key in LIMITS_BY_KEY and any(b.startswith(LIMITS_BY_KEY[key]) for b in r.breaches)
            cells.append(f"<td class='num{' bad' if broke else ''}'>{html.escape(text)}</td>")
        body.append(f"<tr><td>{html.escape(row.name)} [{html.escape(row.unit)}]</td>{''.join(cells)}</tr>")
    return f"<table><tr><th>metric</th>{head}</tr>{''.join(body)}</table>"


def _verdicts(rows: list[FlightRow]) -> str:
    items = []
    for r in rows:
        if r.failed:
            items.append(f"<li class=bad>{html.escape(r.controller)}: failed: {html.escape(r.failed)}</li>")
        elif r.breaches:
            items.append(f"<li class=bad>{html.escape(r.controller)}: {html.escape('; '.join(r.breaches))}</li>")
        else:
            items.append(f"<li>{html.escape(r.controller)}: within the limits</li>")
    return "<ul>" + "".join(items) + "</ul>"


def write_page(path: Path, sections: list[tuple[Scenario, list[FlightRow], list[Path]]], command: str) -> None:
    limits = ", ".join(f"{name} <= {limit * scale:g} {unit}" for _, limit, name, unit, scale in LIMITS)
    parts = ["<!doctype html><html><head><meta charset='utf-8'><title>quadsitl compare</title><style>"
             "body{font-family:sans-serif;max-width:1200px;margin:auto}table{border-collapse:collapse}"
             "td,th{border:1px solid #ccc;padding:2px 6px}td.num{text-align:right;font-family:monospace}"
             ".bad{color:#b00;font-weight:bold}img{max-width:100%}</style></head><body>",
             "<h1>Controllers compared (seed 000, Table 5.7)</h1>",
             f"<p><code>{html.escape(command)}</code></p><p>Limits checked: {html.escape(limits)}; "
             "a breach is shown in red.</p>"]
    for sc, rows, pngs in sections:
        parts.append(f"<h2>{html.escape(sc.name)}</h2><p>{html.escape(sc.description)}; trajectory from "
                     f"T0 = {sc.t0_s:g} s for {sc.duration_s:g} s, steady state from T0 + {sc.steady_from_s:g} s; "
                     f"commands <code>{html.escape(sc.commands())}</code></p>")
        parts.append(_table_html(rows))
        parts.append(_verdicts(rows))
        for p in pngs:
            data = base64.b64encode(p.read_bytes()).decode("ascii")
            parts.append(f"<h3>{html.escape(p.stem.replace('_', ' '))}</h3>"
                         f"<img alt='{html.escape(p.stem)}' src='data:image/png;base64,{data}'>")
    parts.append("</body></html>")
    path.write_text("\n".join(parts), encoding="utf-8")
