"""``quadsitl report``: plots and the seed 000 Table 5.7 metrics of a recorded flight.

    quadsitl report flight.tlog                       # -> flight-report/ next to the log
    quadsitl report flight.tlog --out out/ --window 8:16

Writes PNG plots (track vs reference on the map and in 3-D, position and attitude errors,
motor PWM and voltages, battery, estimator vs truth, mode timeline) and ONE self-contained
``report.html`` (the images embedded, the metrics table, notes and the vehicle's messages),
then prints the metrics table and the paths written. A part whose messages are not in the
log is skipped with a note, never an error.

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
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import metrics as mt
from .flightlog import FlightLog, FlightLogError, Series, load

PROG = "quadsitl report"
PLATEAU_S = 1.0             # the height reference must hold this long to count as a plateau
REF_TOL_M = 0.02            # reference "unchanged" tolerance for finding the take-off segment
REF_STILL_M = 1e-4          # the height reference moves less than this between samples when it holds
HEARTBEAT_PERIOD_S = 1.0    # the armed flag is known to this resolution
LANDING_MODES = ("LAND", "RTL")


# ---------------------------------------------------------------------------- segmentation
@dataclass(frozen=True)
class Segments:
    """Times [vehicle s] the metrics use; see the module doc."""
    flight: tuple[float, float]              # integrals and maxima
    takeoff: tuple[float, float] | None      # the z step segment
    takeoff_height_m: float = math.nan       # the plateau of the height reference
    notes: tuple[str, ...] = ()


def _height_reference_segment(ref: Series, t1: float, t2: float) -> tuple[float, float, float] | None:
    """(t_start, t_end, plateau height) of the first climb of the reference inside [t1, t2]."""
    r = ref.between(None, t2)
    if len(r) < 3 or np.all(np.isnan(r["d_m"])):
        return None
    t, h = r.time_s, -r["d_m"]
    # the ground level: the reference when the vehicle armed (the armed heartbeat, 1 Hz, may
    # come after the climb began)
    i0 = max(int(np.searchsorted(t, t1 - HEARTBEAT_PERIOD_S, side="left")) - 1, 0)
    h0 = h[i0]
    up = i0 + np.flatnonzero(h[i0:] > h0 + REF_TOL_M)
    if up.size == 0:
        return None
    i_up = int(up[0])
    for i in range(i_up, t.size):
        j = np.searchsorted(t, t[i] + PLATEAU_S)
        if j >= t.size:
            break
        if np.all(np.abs(h[i:j + 1] - h[i]) < REF_TOL_M / 2):
            left = np.flatnonzero(np.abs(h[i:] - h[i]) > REF_TOL_M)
            k = i + int(left[0]) if left.size else t.size - 1
            # the hold ended where the reference started to move (the landing ramp), before k
            while k > i + 1 and abs(h[k] - h[k - 1]) > REF_STILL_M:
                k -= 1
            plateau = float(np.mean(h[i:k + 1]))
            t_end = float(t[k])
            # the climb began where the reference started to rise, not where it passed the tolerance
            k0 = i_up
            while k0 - 1 > i0 and h[k0 - 1] - h[k0 - 2] > REF_STILL_M:
                k0 -= 1             # k0: the first sample of the rise
            t_start = float(t[k0])
            return t_start, t_end, float(plateau)
    return None


def find_segments(log: FlightLog) -> Segments | None:
    """The flight and take-off segments, from the reference when present, else the modes."""
    armed = log.armed_interval()
    if armed is None:
        return None
    notes = []
    modes = log.modes()
    landing = next((m.t_start_s for m in modes if m.armed and m.mode in LANDING_MODES), None)
    ref = log.reference()
    found = _height_reference_segment(ref, *armed) if ref is not None else None
    if found is not None:
        t_start, t_end, plateau = found
        takeoff = (t_start, t_end)
    else:
        climb = next((m for m in modes if m.armed and m.mode == "TAKEOFF"), None)
        t_start = climb.t_start_s if climb is not None else armed[0]
        t_end = landing if landing is not None and landing > t_start else armed[1]
        takeoff, plateau = (t_start, t_end), math.nan
        notes.append("no POSITION_TARGET_LOCAL_NED climb in the log: the take-off segment is taken from "
                     "the flight modes (TAKEOFF to LAND), e_ss in z and the tracking rows are skipped"
                     if ref is None else
                     "the height reference has no climb with a plateau: the take-off segment is taken "
                     "from the flight modes")
    end = landing if landing is not None and landing > t_start else armed[1]
    return Segments(flight=(t_start, end), takeoff=takeoff, takeoff_height_m=plateau, notes=tuple(notes))


# ---------------------------------------------------------------------------- metrics
def attitude_references(target: Series | None, time_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """phi_r, theta_r at ``time_s``: ``target`` (FlightLog.attitude_target, the controller's
    ATTITUDE_TARGET) when logged, else 0 (hover)."""
    if target is None or len(target) < 2:
        return np.zeros(len(time_s)), np.zeros(len(time_s))
    return target.at(time_s, "roll_rad"), target.at(time_s, "pitch_rad")


def _wrap_pi(a: np.ndarray) -> np.ndarray:
    return (a + np.pi) % (2 * np.pi) - np.pi


@dataclass
class _Outputs:
    """What the vehicle did, in the source the metrics use (truth or estimate)."""
    source: str
    position: Series | None       # n_m, e_m, d_m, vn_m_s, ve_m_s
    attitude: Series | None       # roll/pitch/yaw_rad, p/q/r_rad_s


def outputs_of(log: FlightLog) -> _Outputs:
    truth = log.truth()
    if truth is not None:
        return _Outputs("truth (HIL_STATE_QUATERNION)", truth, truth)
    return _Outputs("estimate (LOCAL_POSITION_NED, ATTITUDE)", log.estimate_position(), log.estimate_attitude())


def compute_metrics(log: FlightLog, window: tuple[float, float] | None = None
                    ) -> tuple[mt.MetricsTable, Segments | None]:
    """The seed 000 Table 5.7 metrics of a logged flight (see the module doc for the choices)."""
    values: dict[str, float] = {}
    notes: list[str] = []
    seg = find_segments(log)
    if seg is None:
        return mt.MetricsTable(notes=("the vehicle never armed in this log: no flight to evaluate",)), None
    notes += seg.notes
    f1, f2 = seg.flight
    notes.append(f"integrals and maxima over {f1:.2f}-{f2:.2f} s (take-off start to landing start or disarm)")
    out = outputs_of(log)
    notes.append(f"outputs: {out.source}")

    motors = log.motors()
    if motors is not None:
        m = motors.between(f1, f2)
        if len(m) >= 2:
            u = np.column_stack([m[f"voltage{i}_v"] for i in range(1, 5)])
            values["iadu"] = mt.iadu(m.time_s, u)
            values["isu"] = mt.isu(m.time_s, u)
            rate = (len(m) - 1) / (m.time_s[-1] - m.time_s[0])
            notes.append(f"u_i: the four motor voltages from SERVO_OUTPUT_RAW at {rate:.0f} Hz "
                         "(IADu depends on this rate)")
    else:
        notes.append("no SERVO_OUTPUT_RAW: IADu and ISu skipped")

    pos = out.position.between(f1, f2) if out.position is not None else None
    att = out.attitude.between(f1, f2) if out.attitude is not None else None
    if pos is not None and len(pos):
        values["max_linear_speed_m_s"] = mt.max_planar_speed(pos["vn_m_s"], pos["ve_m_s"])
    if att is not None and len(att):
        rates = mt.euler_rates(att["roll_rad"], att["pitch_rad"], att["p_rad_s"], att["q_rad_s"], att["r_rad_s"])
        values["max_angular_speed_rad_s"] = mt.max_angular_speed(rates)

    ref = log.reference()
    full_pos = out.position
    # the z step on the take-off segment
    if full_pos is not None and seg.takeoff is not None:
        s1, s2 = seg.takeoff
        z = full_pos.between(s1, s2)
        if len(z) >= 3:
            step = mt.step_response(z.time_s, -z["d_m"], t_start_s=s1, reference_final=seg.takeoff_height_m)
            values["settling_time_z_s"] = step.settling_time_s
            values["overshoot_z"] = step.overshoot
            values["ess_z_m"] = step.steady_state_error
            notes.append(f"z step: take-off {s1:.2f}-{s2:.2f} s, z(0) = {step.initial:.3f} m, "
                         f"z(inf) = {step.final:.3f} m (mean of the last 10 %)"
                         + (f", z_r(inf) = {seg.takeoff_height_m:.3f} m"
                            if math.isfinite(seg.takeoff_height_m) else ""))
            if window is None:
                t_settled = s1 + step.settling_time_s if math.isfinite(step.settling_time_s) else (s1 + s2) / 2
                window = (t_settled, s2)

    if ref is None:
        notes.append("no POSITION_TARGET_LOCAL_NED: the tracking rows (amplitude, mean error, ISE) are skipped")
    elif pos is not None and len(pos) >= 2:
        e = {ax: ref.at(pos.time_s, col) - pos[col] for ax, col in (("x", "n_m"), ("y", "e_m"))}
        e["z"] = -(ref.at(pos.time_s, "d_m") - pos["d_m"])        # height error, z up
        for ax in ("x", "y", "z"):
            values[f"ise_{ax}"] = mt.ise(pos.time_s, e[ax])
        if window is not None:
            w1, w2 = window
            for ax in ("x", "y"):
                values[f"amplitude_{ax}_m"] = mt.steady_state_amplitude(pos.time_s, e[ax], w1, w2)
                values[f"mean_error_{ax}_m"] = mt.mean_error(pos.time_s, e[ax], w1, w2)
            notes.append(f"steady-state window [t1, t2] = [{w1:.2f}, {w2:.2f}] s")
        if att is not None and len(att) >= 2:
            target = log.attitude_target()
            phi_r, theta_r = attitude_references(target, att.time_s)
            values["ise_phi"] = mt.ise(att.time_s, _wrap_pi(phi_r - att["roll_rad"]))
            values["ise_theta"] = mt.ise(att.time_s, _wrap_pi(theta_r - att["pitch_rad"]))
            yaw_ref = ref.at(att.time_s, "yaw_rad") if not np.all(np.isnan(ref["yaw_rad"])) else None
            if yaw_ref is not None:
                values["ise_psi"] = mt.ise(att.time_s, _wrap_pi(yaw_ref - att["yaw_rad"]))
            notes.append("phi_r, theta_r from ATTITUDE_TARGET (the controller's attitude setpoint)"
                         if target is not None else
                         "phi_r = theta_r = 0 (the hover equilibrium; no ATTITUDE_TARGET in the log)")
        cruise = cruise_tracking(pos, ref)
        if cruise is not None:
            notes.append(cruise)
    return mt.MetricsTable(**values, notes=tuple(notes)), seg


CRUISE_FRACTION = 0.95         # "cruising": the reference at >= 95 % of its top horizontal speed


def cruise_tracking(pos: Series, ref: Series) -> str | None:
    """One line: mean along-/cross-track and height errors while the reference cruises."""
    rp = np.column_stack([ref["n_m"], ref["e_m"], ref["d_m"]])
    rv = np.column_stack([ref["vn_m_s"], ref["ve_m_s"], ref["vd_m_s"]])
    ok = np.all(np.isfinite(rp), axis=1) & np.all(np.isfinite(rv), axis=1)
    if ok.sum() < 2:
        return None
    top = float(np.max(np.hypot(rv[ok, 0], rv[ok, 1])))
    if top < 0.5:
        return None
    tr = mt.tracking_errors(pos.time_s, np.column_stack([pos["n_m"], pos["e_m"], pos["d_m"]]),
                            ref.time_s[ok], rp[ok], rv[ok], CRUISE_FRACTION * top)
    if not tr.samples:
        return None
    return (f"cruise tracking (reference at >= {CRUISE_FRACTION * top:.2f} m/s, {tr.samples} samples): "
            f"mean along-track {tr.along_m * 100:.1f} cm, cross-track {tr.cross_m * 100:.1f} cm, "
            f"height {tr.vertical_m * 100:.1f} cm")


# ---------------------------------------------------------------------------- plots
@dataclass
class Figures:
    written: list[Path] = field(default_factory=list)
    skipped: list[str] = field(default_factory=list)


def _plt():
    try:
        import matplotlib
    except ImportError as exc:
        raise RuntimeError("matplotlib is needed for the plots (pip install matplotlib, or .[plot])") from exc
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _save(plt, fig, path: Path, figs: Figures) -> None:
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    figs.written.append(path)


def _shade_segments(ax, seg: Segments | None) -> None:
    if seg is not None and seg.takeoff is not None:
        ax.axvspan(*seg.takeoff, color="tab:green", alpha=0.08, lw=0)


def plot_all(log: FlightLog, out_dir: Path, seg: Segments | None) -> Figures:
    plt = _plt()
    figs = Figures()
    est, ref, truth = log.estimate_position(), log.reference(), log.truth()
    att, motors, packs = log.estimate_attitude(), log.motors(), log.batteries()

    # -- track vs reference, map and 3-D
    if est is None and truth is None:
        figs.skipped.append("track: no LOCAL_POSITION_NED or HIL_STATE_QUATERNION in the log")
    else:
        fig, ax = plt.subplots(figsize=(6, 6))
        for s, label, color in ((ref, "reference", "k"), (est, "estimate", "tab:blue"), (truth, "truth", "tab:red")):
            if s is not None:
                ax.plot(s["e_m"], s["n_m"], color=color, ls="--" if label == "reference" else "-", label=label, lw=1)
        ax.set_xlabel("east [m]")
        ax.set_ylabel("north [m]")
        ax.set_title("track (map)")
        ax.axis("equal")
        ax.grid(True, alpha=0.3)
        ax.legend()
        _save(plt, fig, out_dir / "track_map.png", figs)

        fig = plt.figure(figsize=(7, 6))
        ax = fig.add_subplot(projection="3d")
        for s, label, color in ((ref, "reference", "k"), (est, "estimate", "tab:blue"), (truth, "truth", "tab:red")):
            if s is not None:
                ax.plot(s["e_m"], s["n_m"], -s["d_m"], color=color, label=label, lw=1,
                        ls="--" if label == "reference" else "-")
        ax.set_xlabel("east [m]")
        ax.set_ylabel("north [m]")
        ax.set_zlabel("height [m]")
        ax.set_title("track (3-D)")
        ax.legend()
        _save(plt, fig, out_dir / "track_3d.png", figs)

    # -- position vs reference, and error
    pos = truth if truth is not None else est
    if pos is None or ref is None:
        figs.skipped.append("position errors: " + ("no POSITION_TARGET_LOCAL_NED (reference) in the log"
                                                   if ref is None else "no position in the log"))
    else:
        fig, axes = plt.subplots(3, 2, figsize=(11, 8), sharex=True)
        for k, (col, name, sign) in enumerate((("n_m", "north", 1), ("e_m", "east", 1), ("d_m", "height", -1))):
            a, b = axes[k]
            a.plot(ref.time_s, sign * ref[col], "k--", lw=1, label="reference")
            for s, label, color in ((est, "estimate", "tab:blue"), (truth, "truth", "tab:red")):
                if s is not None:
                    a.plot(s.time_s, sign * s[col], color=color, lw=1, label=label)
                    b.plot(s.time_s, sign * (ref.at(s.time_s, col) - s[col]), color=color, lw=1, label=label)
            a.set_ylabel(f"{name} [m]")
            b.set_ylabel(f"{name} error [m]")
            for x in (a, b):
                _shade_segments(x, seg)
                x.grid(True, alpha=0.3)
        axes[0][0].legend(fontsize=8)
        axes[0][1].set_title("reference - output")
        axes[-1][0].set_xlabel("vehicle time [s]")
        axes[-1][1].set_xlabel("vehicle time [s]")
        _save(plt, fig, out_dir / "position_error.png", figs)

    # -- attitude and its error against (phi_r, theta_r, yaw_r)
    attitude = truth if truth is not None else att
    target = log.attitude_target()
    if attitude is None:
        figs.skipped.append("attitude: no ATTITUDE or HIL_STATE_QUATERNION in the log")
    else:
        fig, axes = plt.subplots(3, 2, figsize=(11, 8), sharex=True)
        for k, (col, name) in enumerate((("roll_rad", "roll"), ("pitch_rad", "pitch"), ("yaw_rad", "yaw"))):
            a, b = axes[k]
            if col == "yaw_rad" and ref is not None:
                a.plot(ref.time_s, np.degrees(ref["yaw_rad"]), "k--", lw=1, label="reference")
            for s, label, color in ((att, "estimate", "tab:blue"), (truth, "truth", "tab:red")):
                if s is None:
                    continue
                a.plot(s.time_s, np.degrees(s[col]), color=color, lw=1, label=label)
                if col != "yaw_rad":
                    r = attitude_references(target, s.time_s)[0 if col == "roll_rad" else 1]
                elif ref is not None:
                    r = ref.at(s.time_s, "yaw_rad")
                else:
                    continue                              # no yaw reference in the log
                b.plot(s.time_s, np.degrees(_wrap_pi(r - s[col])), color=color, lw=1, label=label)
            a.set_ylabel(f"{name} [deg]")
            b.set_ylabel(f"{name} error [deg]")
            for x in (a, b):
                _shade_segments(x, seg)
                x.grid(True, alpha=0.3)
        axes[0][0].legend(fontsize=8)
        axes[0][1].set_title("reference - output" + ("" if target is not None
                                                        else " (phi_r = theta_r = 0)"))
        axes[-1][0].set_xlabel("vehicle time [s]")
        axes[-1][1].set_xlabel("vehicle time [s]")
        _save(plt, fig, out_dir / "attitude_error.png", figs)

    # -- motors
    if motors is None:
        figs.skipped.append("motors: no SERVO_OUTPUT_RAW in the log")
    else:
        fig, (a, b) = plt.subplots(2, 1, figsize=(10, 6), sharex=True)
        for i in range(1, 5):
            a.plot(motors.time_s, motors[f"pwm{i}_us"], lw=1, label=f"motor {i}")
            b.plot(motors.time_s, motors[f"voltage{i}_v"], lw=1, label=f"motor {i}")
        a.set_ylabel("PWM [us]")
        b.set_ylabel("ESC voltage u_i [V]")
        b.set_xlabel("vehicle time [s]")
        a.set_title("motor outputs (V = (pwm - 750)/250, Velosa 2011 eq. 6.62)")
        a.legend(fontsize=8, ncol=4)
        for x in (a, b):
            x.grid(True, alpha=0.3)
        _save(plt, fig, out_dir / "motors.png", figs)

    # -- battery
    if not packs:
        figs.skipped.append("battery: no BATTERY_STATUS in the log")
    else:
        fig, axes = plt.subplots(3, 1, figsize=(10, 7), sharex=True)
        for pack, s in packs.items():
            axes[0].plot(s.time_s, s["voltage_v"], marker=".", lw=1, label=f"pack {pack}")
            axes[1].plot(s.time_s, s["current_a"], marker=".", lw=1)
            axes[2].plot(s.time_s, 100 * s["remaining"], marker=".", lw=1)
        for x, label in zip(axes, ("voltage [V]", "current [A]", "remaining [%]")):
            x.set_ylabel(label)
            x.grid(True, alpha=0.3)
        axes[0].legend(fontsize=8)
        axes[0].set_title("battery (BATTERY_STATUS)")
        axes[-1].set_xlabel("vehicle time [s]")
        _save(plt, fig, out_dir / "battery.png", figs)

    # -- estimator vs truth
    if truth is None or (est is None and att is None):
        figs.skipped.append("estimator vs truth: no HIL_STATE_QUATERNION in the log (enable it with "
                            "MAV_CMD_SET_MESSAGE_INTERVAL 511, param1 115)" if truth is None
                            else "estimator vs truth: no estimate in the log")
    else:
        fig, (a, b) = plt.subplots(2, 1, figsize=(10, 6), sharex=True)
        if est is not None:
            for col, name in (("n_m", "north"), ("e_m", "east"), ("d_m", "down")):
                a.plot(est.time_s, est[col] - truth.at(est.time_s, col), lw=1, label=name)
            a.set_ylabel("estimate - truth [m]")
            a.legend(fontsize=8)
        if att is not None:
            for col, name in (("roll_rad", "roll"), ("pitch_rad", "pitch"), ("yaw_rad", "yaw")):
                b.plot(att.time_s, np.degrees(_wrap_pi(att[col] - truth.at(att.time_s, col))), lw=1, label=name)
            b.set_ylabel("estimate - truth [deg]")
            b.legend(fontsize=8)
        a.set_title("estimator error (LOCAL_POSITION_NED / ATTITUDE vs HIL_STATE_QUATERNION)")
        b.set_xlabel("vehicle time [s]")
        for x in (a, b):
            x.grid(True, alpha=0.3)
        _save(plt, fig, out_dir / "estimator_vs_truth.png", figs)

    # -- mode timeline
    modes = log.modes()
    if not modes:
        figs.skipped.append("mode timeline: no HEARTBEAT from the autopilot in the log")
    else:
        names = sorted({m.mode for m in modes})
        colors = plt.get_cmap("tab10")
        fig, ax = plt.subplots(figsize=(10, 2.2))
        for m in modes:
            ax.barh(0, m.t_end_s - m.t_start_s, left=m.t_start_s, height=0.6,
                    color=colors(names.index(m.mode) % 10), edgecolor="k" if m.armed else "none",
                    hatch=None if m.armed else "//", label=m.mode)
            ax.text((m.t_start_s + m.t_end_s) / 2, 0, m.mode, ha="center", va="center", fontsize=8)
        ax.set_yticks([])
        ax.set_xlabel("vehicle time [s]  (hatched: disarmed)")
        ax.set_title("flight modes (HEARTBEAT)")
        _save(plt, fig, out_dir / "modes.png", figs)
    return figs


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
