"""The metrics of a recorded flight (seed 000 Table 5.7): the segments they are taken over
(take-off step, flight, steady-state window) and the values, from a FlightLog.

What each metric is computed from is said in gcs_tools.report's doc and, for each flight,
in ``MetricsTable.notes``; the formulas are gcs_tools.metrics'.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import metrics as mt
from .flightlog import FlightLog, Series

__all__ = ["Segments", "attitude_references", "compute_metrics", "cruise_tracking", "find_segments",
           "outputs_of", "wrap_pi_array"]

PLATEAU_S = 1.0             # the height reference must hold this long to count as a plateau
REF_TOL_M = 0.02            # reference "unchanged" tolerance for finding the take-off segment
REF_STILL_M = 1e-4          # the height reference moves less than this between samples when it holds
HEARTBEAT_PERIOD_S = 1.0    # the armed flag is known to this resolution
LANDING_MODES = ("LAND", "RTL")


# ---------------------------------------------------------------------------- segmentation
@dataclass(frozen=True)
class Segments:
    """Times [vehicle s] the metrics use; see gcs_tools.report's doc."""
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


def wrap_pi_array(a: np.ndarray) -> np.ndarray:
    """Angles [rad] wrapped to [-pi, pi), elementwise."""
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
            values["ise_phi"] = mt.ise(att.time_s, wrap_pi_array(phi_r - att["roll_rad"]))
            values["ise_theta"] = mt.ise(att.time_s, wrap_pi_array(theta_r - att["pitch_rad"]))
            yaw_ref = ref.at(att.time_s, "yaw_rad") if not np.all(np.isnan(ref["yaw_rad"])) else None
            if yaw_ref is not None:
                values["ise_psi"] = mt.ise(att.time_s, wrap_pi_array(yaw_ref - att["yaw_rad"]))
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
