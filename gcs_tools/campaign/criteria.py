"""What a campaign keeps of a flight (metrics) and what a flight must keep to pass (criteria).

Metrics come from the plant's truth (position, velocity, attitude, rates, motor pulses), the
controller's reference as the firmware held it, the energy drawn from the pack and the
firmware's own words (its STATUSTEXTs). The Table 5.7 rows (seed 000) use ``gcs_tools.metrics``,
the functions ``quadsitl report`` uses on a tlog.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from quadsitl_common.esc import pulse_us_to_volts

from .. import metrics as mt
from ..report_metrics import wrap_pi_array


@dataclass(frozen=True)
class Metric:
    unit: str
    doc: str


METRICS = {
    "flight_time_s": Metric("s", "first lift-off to the last touchdown (to the end if it never landed)"),
    "energy_wh": Metric("Wh", "electrical energy drawn from the pack(s)"),
    "max_speed_m_s": Metric("m/s", "Table 5.7 max linear speed: max sqrt(vn^2 + ve^2)"),
    "max_angular_speed_rad_s": Metric("rad/s", "Table 5.7 max angular speed: max |Euler angle rate|"),
    "max_body_rate_deg_s": Metric("deg/s", "max |p|, |q|, |r|"),
    "max_tilt_deg": Metric("deg", "max angle between the body z axis and the vertical"),
    "landing_distance_m": Metric("m", "horizontal distance from home where the flight ended"),
    "items_reached": Metric("-", "located mission items the vehicle reached, in order"),
    "items_total": Metric("-", "located mission items"),
    "iadu": Metric("V", "Table 5.7 IADu: sum_i int |du_i/dt| dt of the motor voltages in flight"),
    "isu": Metric("V^2 s", "Table 5.7 ISu: sum_i int u_i^2 dt"),
    "ise_x": Metric("m^2 s", "Table 5.7 ISE x against the controller's reference"),
    "ise_y": Metric("m^2 s", "Table 5.7 ISE y"),
    "ise_z": Metric("m^2 s", "Table 5.7 ISE z"),
    "ise_psi": Metric("rad^2 s", "Table 5.7 ISE psi against the reference heading"),
    "max_error_m": Metric("m", "largest distance between the vehicle and its reference in flight"),
}


@dataclass(frozen=True)
class Criterion:
    doc: str
    valid: Callable[[object], bool]
    check: Callable[[dict, object, dict], str | None]     # (metrics, limit, flight facts) -> why it failed


def _positive(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v > 0


def _bool(v) -> bool:
    return isinstance(v, bool)


def _limit(key: str, unit: str):
    def check(m: dict, limit, facts: dict) -> str | None:
        v = m[key]
        return None if v <= limit else f"{key} {v:.3g} {unit} > {limit:g}"
    return check


def _items(m: dict, want: bool, facts: dict) -> str | None:
    if not want:
        return None
    if m["items_total"] == 0:
        return None
    if m["items_reached"] < m["items_total"]:
        return f"reached {m['items_reached']:.0f} of {m['items_total']:.0f} mission items"
    return None if facts["mission_done"] else "the mission did not finish"


def _failsafe(m: dict, allowed: bool, facts: dict) -> str | None:
    if allowed or not facts["failsafes"]:
        return None
    return "failsafe: " + "; ".join(facts["failsafes"])


def _landed(m: dict, want: bool, facts: dict) -> str | None:
    return "did not land" if want and not facts["landed"] else None


def _landing(m: dict, limit, facts: dict) -> str | None:
    if not facts["landed"]:
        return "did not land (landing_distance_m)"
    return _limit("landing_distance_m", "m")(m, limit, facts)


CRITERIA = {
    "items_reached": Criterion("true: every located mission item reached, in order, and the mission finished",
                               _bool, _items),
    "failsafe": Criterion("false: no failsafe may trigger (true: allowed)", _bool, _failsafe),
    "landed": Criterion("true: the vehicle is on the ground at the end", _bool, _landed),
    "max_speed_m_s": Criterion("a positive limit [m/s] on the horizontal speed", _positive,
                               _limit("max_speed_m_s", "m/s")),
    "max_body_rate_deg_s": Criterion("a positive limit [deg/s] on |p|, |q|, |r|", _positive,
                                     _limit("max_body_rate_deg_s", "deg/s")),
    "max_tilt_deg": Criterion("a positive limit [deg] on the tilt", _positive, _limit("max_tilt_deg", "deg")),
    "landing_distance_m": Criterion("a positive limit [m] on the landing distance from home", _positive, _landing),
    "max_error_m": Criterion("a positive limit [m] on the tracking error", _positive, _limit("max_error_m", "m")),
}


def flight_window(time_s: np.ndarray, on_ground: np.ndarray) -> tuple[int, int, bool]:
    """Indices [i0, i1) from the first lift-off to the last touchdown, and whether it landed."""
    air = np.flatnonzero(on_ground < 0.5)
    if air.size == 0:
        return 0, 0, False
    i0 = int(air[0])
    landed = bool(on_ground[-1] >= 0.5)
    i1 = int(air[-1]) + 1 if landed else len(time_s)
    return i0, i1, landed


def items_reached(truth: dict, targets_ned: list, radius_m: float) -> int:
    """How many of the targets the track passed within ``radius_m`` of (3-D), in order."""
    pos = np.column_stack([truth["n_m"], truth["e_m"], truth["d_m"]])
    start, reached = 0, 0
    for target in targets_ned:
        d = np.linalg.norm(pos[start:] - np.asarray(target), axis=1)
        hit = np.flatnonzero(d <= radius_m)
        if hit.size == 0:
            break
        start += int(hit[0])
        reached += 1
    return reached


def compute(truth: dict, reference: dict, energy_j: float, targets_ned: list, radius_m: float) -> tuple[dict, bool]:
    """All METRICS of one flight, and whether it ended on the ground."""
    t = truth["time_s"]
    i0, i1, landed = flight_window(t, truth["on_ground"])
    m = {k: math.nan for k in METRICS}
    m["energy_wh"] = energy_j / 3600.0
    m["items_total"] = float(len(targets_ned))
    m["items_reached"] = float(items_reached(truth, targets_ned, radius_m))
    m["landing_distance_m"] = float(math.hypot(truth["n_m"][-1], truth["e_m"][-1]))
    m["max_tilt_deg"] = float(np.degrees(np.max(np.arccos(np.clip(
        np.cos(truth["roll_rad"]) * np.cos(truth["pitch_rad"]), -1.0, 1.0))))) if len(t) else math.nan
    rates = np.column_stack([truth["p_rad_s"], truth["q_rad_s"], truth["r_rad_s"]])
    m["max_body_rate_deg_s"] = float(np.degrees(np.max(np.abs(rates)))) if len(t) else math.nan
    m["max_speed_m_s"] = mt.max_planar_speed(truth["vn_m_s"], truth["ve_m_s"]) if len(t) else math.nan
    if i1 - i0 < 2:
        m["flight_time_s"] = 0.0
        return m, landed
    sl = slice(i0, i1)
    m["flight_time_s"] = float(t[i1 - 1] - t[i0])
    euler = mt.euler_rates(truth["roll_rad"][sl], truth["pitch_rad"][sl], truth["p_rad_s"][sl],
                           truth["q_rad_s"][sl], truth["r_rad_s"][sl])
    m["max_angular_speed_rad_s"] = mt.max_angular_speed(euler)
    volts = np.vectorize(pulse_us_to_volts)(np.column_stack([truth[f"pwm{i}_us"][sl] for i in range(1, 5)]))
    m["iadu"] = mt.iadu(t[sl], volts)
    m["isu"] = mt.isu(t[sl], volts)
    rt = reference["time_s"]
    if len(rt) >= 2:
        ts = t[sl]
        ref = {c: np.interp(ts, rt, reference[c]) for c in ("n_m", "e_m", "d_m")}
        e = {"x": ref["n_m"] - truth["n_m"][sl], "y": ref["e_m"] - truth["e_m"][sl],
             "z": -(ref["d_m"] - truth["d_m"][sl])}
        for ax in ("x", "y", "z"):
            m[f"ise_{ax}"] = mt.ise(ts, e[ax])
        m["max_error_m"] = float(np.max(np.sqrt(e["x"] ** 2 + e["y"] ** 2 + e["z"] ** 2)))
        if "yaw_rad" in reference:
            yaw_ref = np.interp(ts, rt, np.unwrap(reference["yaw_rad"]))
            m["ise_psi"] = mt.ise(ts, wrap_pi_array(yaw_ref - truth["yaw_rad"][sl]))
    return m, landed


def evaluate(criteria: dict, metrics: dict, facts: dict) -> list[str]:
    """Why the flight failed, one string per broken criterion (empty: it passed)."""
    out = []
    for key, limit in criteria.items():
        why = CRITERIA[key].check(metrics, limit, facts)
        if why:
            out.append(why)
    return out
