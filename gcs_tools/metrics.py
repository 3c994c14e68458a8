"""Flight-performance metrics of seed 000 (Table 5.7, section 5.3), over sampled signals.

Pure functions over numpy arrays: a time vector ``time_s`` (strictly increasing, seconds) and
signals sampled on it. Integrals are trapezoidal, so a signal is read as piecewise linear
between samples. Nothing here knows MAVLink; :mod:`gcs_tools.report` gets the arrays from a
flight log and assembles a :class:`MetricsTable`.

Frame: x and y are the NED north and east axes; z is the height (up, as seed 000's z, L445),
so an overshoot of a climb is a positive excursion above the final height. Seed 000's y axis
completes a z-up right-handed frame (it points west); only the sign of the mean error in y
depends on that choice.

Where the seed's printed definition is ambiguous (section 5.3 and 5.1.4), what is implemented:

* **ISu** is printed as ``sum_i int u_i dt`` (Tables 5.3-5.7) but named "Integral Square control"
  (list of abbreviations, L347) and described as "integral do quadrado dos sinais de controle"
  (L1196): we implement the name, ``sum_i int u_i^2 dt`` [V^2 s].
* **IADu** ``sum_i int |du_i/dt| dt``: on samples this is the total variation ``sum |Delta u_i|``,
  which is exactly the integral of |du/dt| of the piecewise-linear signal (no differentiation
  noise amplification beyond what the samples carry). It grows with the sample rate if ``u``
  is noisy, so compare figures from logs with the same SERVO_OUTPUT_RAW rate.
* **Maximum angular speed** is printed ``max(phidot, thetadot, psidot)``: a signed maximum would
  ignore negative rates, so we take ``max(|phidot|, |thetadot|, |psidot|)`` of the Euler-angle
  rates (the gimbal limit of section 5.1.2, 75 deg/s = 1.309 rad/s, bounds each axis).
* **Steady-state amplitude** ("amplitude da oscilacao dos erros em regime") has no formula: we
  use half the peak-to-peak error over the steady-state window [t1, t2], ``(max e - min e)/2``,
  which is A for ``e = A sin(w t) + c``.
* **UP% in z** is printed ``(z_max - z(inf)) / z(inf)`` and its values are fractions (0.182, with
  a 10 % specification "exceeded", L1888): we return the fraction, and measure z from its value
  at the start of the step, ``(z_peak - z(inf)) / (z(inf) - z(0))``, which is the printed formula
  for the seed's runs that start at z = 0 and stays meaningful for a climb from any height.
* **z(inf)**, the final value of a finite record, is the mean over the last ``tail_s`` seconds
  of the step segment (default the last 10 %), so one noisy last sample does not decide e_ss
  and the 2 % band.
* **t_s(2%)** is the time from the start of the step until the response last leaves the band
  ``|z - z(inf)| <= 0.02 |z(inf) - z(0)|`` (interpolated between samples); NaN if it has not
  settled by the end of the segment.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

SETTLING_BAND = 0.02          # t_s(2%), seed 000 eq. 5.19
FINAL_TAIL_FRACTION = 0.10    # z(inf) = mean of the last 10 % of the step segment


# ---------------------------------------------------------------------------- helpers
def _check_time(time_s) -> np.ndarray:
    t = np.asarray(time_s, dtype=float)
    if t.ndim != 1:
        raise ValueError(f"time_s must be one-dimensional, got shape {t.shape}")
    if t.size and np.any(np.diff(t) <= 0):
        raise ValueError("time_s must be strictly increasing")
    return t


def _as_channels(time_s, signal) -> tuple[np.ndarray, np.ndarray]:
    """(t, y) with y of shape (N, k): one column per channel."""
    t = _check_time(time_s)
    y = np.asarray(signal, dtype=float)
    if y.ndim == 1:
        y = y[:, None]
    if y.ndim != 2 or y.shape[0] != t.size:
        raise ValueError(f"signal of shape {np.shape(signal)} does not match {t.size} time samples")
    return t, y


def window(time_s, t1_s: float | None = None, t2_s: float | None = None) -> np.ndarray:
    """Boolean mask of the samples with t1 <= t <= t2 (None: open end)."""
    t = np.asarray(time_s, dtype=float)
    m = np.ones(t.shape, dtype=bool)
    if t1_s is not None:
        m &= t >= t1_s
    if t2_s is not None:
        m &= t <= t2_s
    return m


def integral(time_s, y) -> float:
    """Trapezoidal ``int y dt`` over the samples (0 for fewer than two)."""
    t, yy = _as_channels(time_s, y)
    if t.size < 2:
        return 0.0
    return float(np.trapezoid(yy, t, axis=0).sum())


# ---------------------------------------------------------------------------- control effort
def iadu(time_s, u) -> float:
    """IADu = sum_i int |du_i/dt| dt [unit of u] (seed 000, Table 5.7).

    ``u`` is (N,) or (N, k) with one column per control signal (here the four motor voltages).
    For piecewise-linear u the integral is the total variation ``sum |u[n+1] - u[n]|``.
    """
    _, uu = _as_channels(time_s, u)
    return float(np.abs(np.diff(uu, axis=0)).sum())


def isu(time_s, u) -> float:
    """ISu = sum_i int u_i^2 dt [unit of u squared times s]; the seed prints ``int u_i`` (see module doc)."""
    _, uu = _as_channels(time_s, u)
    return integral(time_s, uu ** 2)


def ise(time_s, error) -> float:
    """ISE = int e^2 dt, e = reference - output (seed 000, Table 5.7)."""
    _, e = _as_channels(time_s, error)
    return integral(time_s, e ** 2)


# ---------------------------------------------------------------------------- speeds
def max_planar_speed(vx_m_s, vy_m_s) -> float:
    """max sqrt(xdot^2 + ydot^2) [m/s]; the inspection limit is 4 m/s (seed 000 eq. 5.25)."""
    vx, vy = np.asarray(vx_m_s, dtype=float), np.asarray(vy_m_s, dtype=float)
    if vx.size == 0:
        return math.nan
    return float(np.nanmax(np.hypot(vx, vy)))


def euler_rates(roll_rad, pitch_rad, p_rad_s, q_rad_s, r_rad_s) -> np.ndarray:
    """Z-Y-X Euler-angle rates (phidot, thetadot, psidot), shape (N, 3), from FRD body rates.

    phidot = p + (q sin phi + r cos phi) tan theta, thetadot = q cos phi - r sin phi,
    psidot = (q sin phi + r cos phi) / cos theta (the inverse of the kinematic matrix of the
    Z-Y-X angles; equal to the body rates near hover).
    """
    phi, th = np.asarray(roll_rad, dtype=float), np.asarray(pitch_rad, dtype=float)
    p, q, r = (np.asarray(a, dtype=float) for a in (p_rad_s, q_rad_s, r_rad_s))
    s = q * np.sin(phi) + r * np.cos(phi)
    return np.column_stack([p + s * np.tan(th), q * np.cos(phi) - r * np.sin(phi), s / np.cos(th)])


def max_angular_speed(rates_rad_s) -> float:
    """max(|phidot|, |thetadot|, |psidot|) [rad/s] over (N, 3) Euler rates; limit 1.309 rad/s (L1874)."""
    r = np.asarray(rates_rad_s, dtype=float)
    if r.size == 0:
        return math.nan
    return float(np.nanmax(np.abs(r)))


# ---------------------------------------------------------------------------- steady state
def steady_state_amplitude(time_s, error, t1_s: float | None = None, t2_s: float | None = None) -> float:
    """Half the peak-to-peak error over [t1, t2]: A for A sin(w t) + c (see module doc)."""
    t = _check_time(time_s)
    e = np.asarray(error, dtype=float)[window(t, t1_s, t2_s)]
    if e.size == 0:
        return math.nan
    return float((np.nanmax(e) - np.nanmin(e)) / 2.0)


def mean_error(time_s, error, t1_s: float | None = None, t2_s: float | None = None) -> float:
    """1/(t2 - t1) int_{t1}^{t2} e dt (seed 000, Table 5.7), over the samples in the window."""
    t = _check_time(time_s)
    m = window(t, t1_s, t2_s)
    tw, e = t[m], np.asarray(error, dtype=float)[m]
    if tw.size == 0:
        return math.nan
    if tw.size == 1:
        return float(e[0])
    return float(np.trapezoid(e, tw) / (tw[-1] - tw[0]))


# ---------------------------------------------------------------------------- step response
@dataclass(frozen=True)
class StepResponse:
    """Step metrics of one output (seed 000 eqs. 5.16, 5.19; Table 5.7 rows for z)."""
    t_start_s: float          # when the step (or ramp) of the reference began
    initial: float            # y(0): the output at t_start
    final: float              # y(inf): mean over the tail of the segment
    reference_final: float    # r(inf), NaN when there is no reference
    settling_time_s: float    # t_s(2%) after t_start, NaN when not settled
    overshoot: float          # UP as a fraction of the step, 0 when none

    @property
    def steady_state_error(self) -> float:
        """e_ss = r(inf) - y(inf)."""
        return self.reference_final - self.final


def final_value(time_s, y, tail_s: float | None = None) -> float:
    """Mean of y over the last ``tail_s`` seconds (default the last 10 % of the record)."""
    t = _check_time(time_s)
    yy = np.asarray(y, dtype=float)
    if t.size == 0:
        return math.nan
    span = t[-1] - t[0]
    tail = FINAL_TAIL_FRACTION * span if tail_s is None else tail_s
    m = t >= t[-1] - tail
    return float(np.mean(yy[m]))


def settling_time(time_s, y, *, t_start_s: float, initial: float, final: float,
                  band: float = SETTLING_BAND) -> float:
    """Time after ``t_start_s`` at which |y - final| last exceeds ``band * |final - initial|``.

    The crossing back into the band is interpolated linearly between samples. 0 if the
    output never leaves the band after t_start; NaN if it is outside at the last sample.
    """
    t = _check_time(time_s)
    yy = np.asarray(y, dtype=float)
    m = t >= t_start_s
    t, yy = t[m], yy[m]
    tol = band * abs(final - initial)
    if t.size == 0 or not math.isfinite(tol):
        return math.nan
    excess = np.abs(yy - final) - tol        # > 0 outside the band
    outside = np.flatnonzero(excess > 0)
    if outside.size == 0:
        return 0.0
    i = int(outside[-1])
    if i == t.size - 1:
        return math.nan
    # the band edge is crossed between sample i (outside) and i+1 (inside)
    frac = excess[i] / (excess[i] - excess[i + 1])
    return float(t[i] + frac * (t[i + 1] - t[i]) - t_start_s)


def overshoot(y, *, initial: float, final: float) -> float:
    """UP = (y_peak - y(inf)) / (y(inf) - y(0)), peak taken in the direction of the step (eq. 5.16)."""
    yy = np.asarray(y, dtype=float)
    step = final - initial
    if yy.size == 0 or step == 0 or not math.isfinite(step):
        return math.nan
    peak = np.nanmax(yy) if step > 0 else np.nanmin(yy)
    return float(max(0.0, (peak - final) / step))


def step_response(time_s, y, *, t_start_s: float | None = None, reference_final: float = math.nan,
                  initial: float | None = None, final: float | None = None, tail_s: float | None = None,
                  band: float = SETTLING_BAND) -> StepResponse:
    """Settling time, overshoot and final values of a step segment of ``y``.

    ``time_s``/``y`` cover the segment (step start to the end of the hold). ``initial``
    defaults to y at ``t_start_s`` (default the first sample), ``final`` to the tail mean.
    """
    t = _check_time(time_s)
    yy = np.asarray(y, dtype=float)
    if t.size == 0:
        raise ValueError("step_response needs at least one sample")
    t0 = float(t[0]) if t_start_s is None else float(t_start_s)
    y0 = float(np.interp(t0, t, yy)) if initial is None else float(initial)
    yf = final_value(t, yy, tail_s) if final is None else float(final)
    after = t >= t0
    return StepResponse(t_start_s=t0, initial=y0, final=yf, reference_final=float(reference_final),
                        settling_time_s=settling_time(t, yy, t_start_s=t0, initial=y0, final=yf, band=band),
                        overshoot=overshoot(yy[after], initial=y0, final=yf))


# ---------------------------------------------------------------------------- the table
@dataclass(frozen=True)
class Row:
    name: str
    definition: str
    unit: str


# Table 5.7 of seed 000, in its order; the key is the MetricsTable field
ROWS: dict[str, Row] = {
    "iadu": Row("IADu", "sum_i int |du_i/dt| dt", "V"),
    "isu": Row("ISu", "sum_i int u_i^2 dt", "V^2 s"),
    "max_linear_speed_m_s": Row("max linear speed", "max sqrt(xdot^2 + ydot^2)", "m/s"),
    "max_angular_speed_rad_s": Row("max angular speed", "max(|phidot|, |thetadot|, |psidot|)", "rad/s"),
    "amplitude_x_m": Row("steady-state amplitude x", "(max - min)/2 of x_r - x on [t1, t2]", "m"),
    "amplitude_y_m": Row("steady-state amplitude y", "(max - min)/2 of y_r - y on [t1, t2]", "m"),
    "mean_error_x_m": Row("mean error x", "1/(t2-t1) int_t1^t2 (x_r - x) dt", "m"),
    "mean_error_y_m": Row("mean error y", "1/(t2-t1) int_t1^t2 (y_r - y) dt", "m"),
    "ess_z_m": Row("e_ss in z", "z_r(inf) - z(inf)", "m"),
    "settling_time_z_s": Row("t_s(2%) in z", "t_2%", "s"),
    "overshoot_z": Row("UP% in z", "(z_max - z(inf)) / (z(inf) - z(0))", "fraction"),
    "ise_x": Row("ISE x", "int (x_r - x)^2 dt", "m^2 s"),
    "ise_y": Row("ISE y", "int (y_r - y)^2 dt", "m^2 s"),
    "ise_z": Row("ISE z", "int (z_r - z)^2 dt", "m^2 s"),
    "ise_phi": Row("ISE phi", "int (phi_r - phi)^2 dt", "rad^2 s"),
    "ise_theta": Row("ISE theta", "int (theta_r - theta)^2 dt", "rad^2 s"),
    "ise_psi": Row("ISE psi", "int (psi_r - psi)^2 dt", "rad^2 s"),
}


@dataclass(frozen=True)
class MetricsTable:
    """The rows of seed 000 Table 5.7 for one flight; NaN where the log lacks what a row needs.

    ``notes`` say what each figure was computed from (window, signals, reference) and why a
    row is missing.
    """
    iadu: float = math.nan
    isu: float = math.nan
    max_linear_speed_m_s: float = math.nan
    max_angular_speed_rad_s: float = math.nan
    amplitude_x_m: float = math.nan
    amplitude_y_m: float = math.nan
    mean_error_x_m: float = math.nan
    mean_error_y_m: float = math.nan
    ess_z_m: float = math.nan
    settling_time_z_s: float = math.nan
    overshoot_z: float = math.nan
    ise_x: float = math.nan
    ise_y: float = math.nan
    ise_z: float = math.nan
    ise_phi: float = math.nan
    ise_theta: float = math.nan
    ise_psi: float = math.nan
    notes: tuple[str, ...] = field(default=())

    def rows(self) -> list[tuple[str, str, float, str]]:
        """(name, definition, value, unit) in the seed's order."""
        return [(r.name, r.definition, getattr(self, key), r.unit) for key, r in ROWS.items()]



def format_value(value: float) -> str:
    if value is None or not math.isfinite(value):
        return "n/a"
    return f"{value:.6g}" if abs(value) >= 1e-4 or value == 0 else f"{value:.3e}"


def format_table(table: MetricsTable) -> str:
    """The table as text, one row per metric like seed 000 Table 5.7, then the notes."""
    rows = [(name, definition, format_value(v), unit) for name, definition, v, unit in table.rows()]
    head = ("metric", "definition", "value", "unit")
    widths = [max(len(r[i]) for r in [head, *rows]) for i in range(4)]
    def line(r):
        return (f"{r[0]:<{widths[0]}}  {r[1]:<{widths[1]}}  {r[2]:>{widths[2]}}  {r[3]}").rstrip()
    out = [line(head), "  ".join("-" * w for w in widths)]
    out += [line(r) for r in rows]
    out += [f"  note: {n}" for n in table.notes]
    return "\n".join(out)


# ---------------------------------------------------------------------------- path tracking
@dataclass(frozen=True)
class Tracking:
    """Mean errors against the reference while it moves at cruise speed (NED, metres)."""
    along_m: float           # mean |error along the reference velocity|
    cross_m: float           # mean horizontal distance across it
    vertical_m: float        # mean |height error|
    samples: int             # how many samples were at cruise


def tracking_errors(time_s, pos_ned_m, ref_time_s, ref_pos_ned_m, ref_vel_ned_m_s,
                    min_speed_m_s: float) -> Tracking:
    """Along-track / cross-track errors while the reference's horizontal speed is at least
    ``min_speed_m_s`` (cruise), the reference interpolated onto ``time_s``."""
    t = _check_time(time_s)
    p = np.asarray(pos_ned_m, dtype=float).reshape(-1, 3)
    rt = _check_time(ref_time_s)
    rp = np.asarray(ref_pos_ned_m, dtype=float).reshape(-1, 3)
    rv = np.asarray(ref_vel_ned_m_s, dtype=float).reshape(-1, 3)
    inside = (t >= rt[0]) & (t <= rt[-1])
    t, p = t[inside], p[inside]
    r = np.column_stack([np.interp(t, rt, rp[:, i]) for i in range(3)])
    v = np.column_stack([np.interp(t, rt, rv[:, i]) for i in range(2)])
    speed = np.hypot(v[:, 0], v[:, 1])
    cruise = speed >= min_speed_m_s
    if not cruise.any():
        return Tracking(math.nan, math.nan, math.nan, 0)
    e = (p - r)[cruise]
    u = v[cruise] / speed[cruise, None]
    along = e[:, 0] * u[:, 0] + e[:, 1] * u[:, 1]
    cross = e[:, 1] * u[:, 0] - e[:, 0] * u[:, 1]
    return Tracking(float(np.mean(np.abs(along))), float(np.mean(np.abs(cross))),
                    float(np.mean(np.abs(e[:, 2]))), int(cruise.sum()))
