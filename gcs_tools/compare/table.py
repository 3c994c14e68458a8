"""Seed 000 Table 5.7 of one flight over its scenario's windows, the limits it checks, and the
table of many flights as text, CSV and JSON.

Windows (vehicle time; T0 is the scenario's trajectory start, the same for every controller):

* integrals (IADu, ISu, ISE) and maxima: the trajectory [T0, T0 + duration_s];
* the z step: from T0 (the circle's 1 m rise; a mission's first climb) to where the height
  reference leaves its plateau, or the end; z(0) is the height at the step's start and
  z_r(inf) the reference's plateau;
* steady state (amplitude, mean error): [T0 + steady_from_s, end].

Outputs are the plant's truth (HIL_STATE_QUATERNION), the reference POSITION_TARGET_LOCAL_NED,
phi_r / theta_r ATTITUDE_TARGET, u_i the four motor voltages of SERVO_OUTPUT_RAW, all at 50 Hz.
ISu is of u_i minus its mean over the last 2 s of hover before T0 (the seed's laws are designed on
the deviations from hover, eq. 5.3); IADu is unchanged by the offset.
The formulas are gcs_tools.metrics' (its doc says where the seed's printed definitions are
read one way rather than another).
"""
from __future__ import annotations

import csv
import io
import json
import math
from dataclasses import dataclass, field

import numpy as np

from .. import metrics as mt
from ..flightlog import FlightLog
from ..report_metrics import attitude_references, wrap_pi_array
from .scenario import Scenario

MAX_LINEAR_SPEED_M_S = 4.0                      # seed 000 eq. 5.25 (inspection, motion blur)
MAX_ANGULAR_SPEED_RAD_S = math.radians(75.0)    # the gimbal's half speed, eq. 5.21 (1.309 rad/s)
MAX_OVERSHOOT_Z = 0.10                          # UP <= 10 %, eq. 5.16
STREAM_PERIOD_S = 0.02                          # the 50 Hz streams the Recorder asks for
STREAMS = ("HIL_STATE_QUATERNION", "SERVO_OUTPUT_RAW", "POSITION_TARGET_LOCAL_NED", "ATTITUDE_TARGET")
PLATEAU_S = 1.0
HOVER_WINDOW_S = 2.0                            # the hover before T0 that ISu is measured from
MOVE_M = 0.02                                   # the height reference "moved"

LIMITS = (("max_linear_speed_m_s", MAX_LINEAR_SPEED_M_S, "max linear speed", "m/s", 1.0),
          ("max_angular_speed_rad_s", MAX_ANGULAR_SPEED_RAD_S, "max angular speed", "deg/s", 180 / math.pi),
          ("overshoot_z", MAX_OVERSHOOT_Z, "overshoot in z", "%", 100.0))


@dataclass
class FlightRow:
    """One column of the table: a controller over a scenario."""
    scenario: str
    controller: str
    failed: str = ""                                  # why the flight failed ("" when it flew)
    metrics: dict[str, float] = field(default_factory=dict)
    breaches: list[str] = field(default_factory=list)  # the limits broken, in words

    def as_json(self) -> dict:
        return {"scenario": self.scenario, "controller": self.controller, "failed": self.failed,
                "metrics": {k: _finite_or_none(v) for k, v in self.metrics.items()},
                "breaches": list(self.breaches)}


def _finite_or_none(v: float) -> float | None:
    return float(v) if v is not None and math.isfinite(v) else None


def missing_samples(log: FlightLog, t1_s: float, t2_s: float) -> dict[str, int]:
    """How many 50 Hz samples each needed stream lacks in [t1, t2] (gaps longer than a period)."""
    out = {}
    for name in STREAMS:
        s = log.get(name)
        if s is None:
            out[name] = -1
            continue
        t = s.time_s[(s.time_s >= t1_s) & (s.time_s <= t2_s)]
        if t.size < 2:
            out[name] = -1
            continue
        gaps = np.round(np.diff(t) / STREAM_PERIOD_S) - 1
        ends = round((t[0] - t1_s) / STREAM_PERIOD_S - 0.5) + round((t2_s - t[-1]) / STREAM_PERIOD_S - 0.5)
        missing = int(gaps[gaps > 0].sum()) + max(0, ends)
        if missing:
            out[name] = missing
    return out


def _height_step(ref_t: np.ndarray, ref_h: np.ndarray, t0: float, t_end: float) -> tuple[float, float, float] | None:
    """(step start, segment end, reference plateau) of the first height change at or after t0."""
    m = (ref_t >= t0 - 0.5) & (ref_t <= t_end)
    t, h = ref_t[m], ref_h[m]
    if t.size < 3:
        return None
    i0 = max(int(np.searchsorted(t, t0)) - 1, 0)
    moved = i0 + np.flatnonzero(np.abs(h[i0:] - h[i0]) > MOVE_M)
    if moved.size == 0:
        return None
    start = float(t[max(int(moved[0]) - 1, i0)])
    for i in range(int(moved[0]), t.size):
        j = int(np.searchsorted(t, t[i] + PLATEAU_S))
        if j >= t.size:
            break
        if np.all(np.abs(h[i:j + 1] - h[i]) < MOVE_M / 2):
            left = i + np.flatnonzero(np.abs(h[i:] - h[i]) > MOVE_M)
            k = int(left[0]) - 1 if left.size else t.size - 1
            return start, float(t[k]), float(np.mean(h[i:k + 1]))
    return None


def flight_metrics(log: FlightLog, sc: Scenario) -> tuple[dict[str, float], list[str]]:
    """The Table 5.7 values of a flight (keys of gcs_tools.metrics.ROWS; NaN where the log lacks a
    signal) and notes on what they were computed from."""
    t0, t_end = sc.t0_s, sc.end_s
    w1, w2 = sc.steady_window_s
    values = {k: math.nan for k in mt.ROWS}
    notes = [f"trajectory window [{t0:g}, {t_end:g}] s, steady state [{w1:g}, {w2:g}] s (vehicle time)"]
    motors = log.motors()
    if motors is not None:
        m = motors.between(t0, t_end)
        hover = motors.between(t0 - HOVER_WINDOW_S, t0)
        if len(m) >= 2 and len(hover):
            u = np.column_stack([m[f"voltage{i}_v"] for i in range(1, 5)])
            # ISu of the deviation from the hover volts (each motor's mean over the hover before
            # T0): of the volts themselves it is the hover's 4 x 2.85^2 V^2 a second for every law
            u_hover = np.array([np.mean(hover[f"voltage{i}_v"]) for i in range(1, 5)])
            values["iadu"], values["isu"] = mt.iadu(m.time_s, u), mt.isu(m.time_s, u - u_hover)
    truth, ref = log.truth(), log.reference()
    if truth is None or ref is None:
        notes.append("no truth or no reference in the log: the tracking rows are missing")
        return values, notes
    pos = truth.between(t0, t_end)
    if len(pos) < 2:
        notes.append("no truth samples in the trajectory window")
        return values, notes
    values["max_linear_speed_m_s"] = mt.max_planar_speed(pos["vn_m_s"], pos["ve_m_s"])
    rates = mt.euler_rates(pos["roll_rad"], pos["pitch_rad"], pos["p_rad_s"], pos["q_rad_s"], pos["r_rad_s"])
    values["max_angular_speed_rad_s"] = mt.max_angular_speed(rates)
    e = {"x": ref.at(pos.time_s, "n_m") - pos["n_m"], "y": ref.at(pos.time_s, "e_m") - pos["e_m"],
         "z": -(ref.at(pos.time_s, "d_m") - pos["d_m"])}          # height error, z up as the seed's
    for ax in ("x", "y", "z"):
        values[f"ise_{ax}"] = mt.ise(pos.time_s, e[ax])
    for ax in ("x", "y"):
        values[f"amplitude_{ax}_m"] = mt.steady_state_amplitude(pos.time_s, e[ax], w1, w2)
        values[f"mean_error_{ax}_m"] = mt.mean_error(pos.time_s, e[ax], w1, w2)
    phi_r, theta_r = attitude_references(log.attitude_target(), pos.time_s)
    values["ise_phi"] = mt.ise(pos.time_s, wrap_pi_array(phi_r - pos["roll_rad"]))
    values["ise_theta"] = mt.ise(pos.time_s, wrap_pi_array(theta_r - pos["pitch_rad"]))
    yaw_ok = np.isfinite(ref["yaw_rad"])
    if yaw_ok.sum() >= 2:
        yaw_r = np.interp(pos.time_s, ref.time_s[yaw_ok], ref["yaw_rad"][yaw_ok])
        values["ise_psi"] = mt.ise(pos.time_s, wrap_pi_array(yaw_r - pos["yaw_rad"]))
    ok = np.isfinite(ref["d_m"])
    step = _height_step(ref.time_s[ok], -ref["d_m"][ok], t0, t_end)
    if step is None:
        notes.append("the height reference does not step after T0: no z step rows")
        return values, notes
    s1, s2, plateau = step
    z = truth.between(s1, s2)
    if len(z) >= 3:
        r = mt.step_response(z.time_s, -z["d_m"], t_start_s=s1, reference_final=plateau)
        values["ess_z_m"], values["settling_time_z_s"] = r.steady_state_error, r.settling_time_s
        values["overshoot_z"] = r.overshoot
        notes.append(f"z step {s1:.2f}-{s2:.2f} s: z(0) = {r.initial:.3f} m, z_r(inf) = {plateau:.3f} m")
    return values, notes


def breaches(values: dict[str, float]) -> list[str]:
    """The limits a flight breaks, in words ("max angular speed 158.8 deg/s > 75")."""
    out = []
    for key, limit, name, unit, scale in LIMITS:
        v = values.get(key, math.nan)
        if math.isfinite(v) and v > limit:
            out.append(f"{name} {v * scale:.4g} {unit} > {limit * scale:.4g}")
    return out


# ---------------------------------------------------------------------------- the table
def _cell(v: float | None) -> str:
    return "n/a" if v is None or not math.isfinite(v) else mt.format_value(v)


BREACH_KEYS = {key for key, *_ in LIMITS}
LIMITS_BY_KEY = {key: name for key, _, name, _, _ in LIMITS}


def format_scenario(name: str, rows: list[FlightRow]) -> str:
    """Table 5.7 of one scenario: one row per metric, one column per controller; '*' marks a breach."""
    cols = [r.controller for r in rows]
    body = []
    for key, row in mt.ROWS.items():
        cells = []
        for r in rows:
            if r.failed:
                cells.append("failed")
                continue
            v = r.metrics.get(key, math.nan)
            broke = key in BREACH_KEYS and any(b.startswith(LIMITS_BY_KEY[key]) for b in r.breaches)
            cells.append(_cell(v) + ("*" if broke else ""))
        body.append((f"{row.name} [{row.unit}]", cells))
    w0 = max(len(b[0]) for b in body)
    widths = [max(len(c), *(len(b[1][i]) for b in body)) for i, c in enumerate(cols)]
    out = [f"Table 5.7, scenario {name}", f"{'':<{w0}}  " + "  ".join(f"{c:>{w}}" for c, w in zip(cols, widths))]
    out += [f"{label:<{w0}}  " + "  ".join(f"{c:>{w}}" for c, w in zip(cells, widths)) for label, cells in body]
    out.append(f"limits: max linear speed <= {MAX_LINEAR_SPEED_M_S:g} m/s, max angular speed <= 75 deg/s "
               f"({MAX_ANGULAR_SPEED_RAD_S:.3f} rad/s), overshoot in z <= {MAX_OVERSHOOT_Z * 100:g} % (* marks a breach)")
    for r in rows:
        if r.failed:
            out.append(f"  {r.controller}: FAILED: {r.failed}")
        elif r.breaches:
            out.append(f"  {r.controller}: " + "; ".join(r.breaches))
        else:
            out.append(f"  {r.controller}: within the limits")
    return "\n".join(out)



def to_json(rows: list[FlightRow], meta: dict) -> str:
    """Full-precision floats (repr), NaN as null: two runs compare exactly."""
    return json.dumps({**meta, "rows": [r.as_json() for r in rows]}, indent=1, allow_nan=False)


def to_csv(rows: list[FlightRow]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["scenario", "controller", "failed", *mt.ROWS, "breaches"])
    for r in rows:
        w.writerow([r.scenario, r.controller, r.failed,
                    *(repr(float(r.metrics[k])) if k in r.metrics and math.isfinite(r.metrics[k]) else ""
                      for k in mt.ROWS), "; ".join(r.breaches)])
    return buf.getvalue()
