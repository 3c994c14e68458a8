"""State-feedback law u = u_eq - K (x_hat - x_ref) (Velosa 2011, eq. 6.30 / 6.11).

One law for every gain-based design of the seed (LQR, Batz-Kleinman, Elkrief,
Bar-Shalom): only the ``GainEntry`` differs. The gains are designed about hover
with x_eq = 0 (``lqr_design.design_hover_lqr``); at run time the equilibrium is
moved to the reference, x_ref = [X_r Y_r Z_r phi_r theta_r psi_r U_r V_r W_r 0 0 R_r]:

* Position and velocity errors are rotated from NED into the *heading frame*
  (yaw of the estimate, roll/pitch ignored). At hover that frame is the body frame,
  so the errors are the [X Y Z] and [U V W] deviations of the psi = 0 model: the
  same K works at any heading. (Rotating by the estimated rather than the
  reference yaw differs only at second order and keeps a yaw error from
  mixing the axes.)
* Horizontal position error is limited to ``max_pos_err_m`` (norm of the N, E
  error, direction kept) and vertical to ``max_alt_err_m``. A far waypoint then
  asks for a bounded tilt and a bounded cruise speed instead of saturating every
  motor: with the error clamped at e_c the steady speed is v = e_c K_X / K_U (and
  e_c K_Z / K_W vertically); ``cruise_speeds`` reports both.
* Yaw error psi - psi_r is wrapped to [-pi, pi], then limited to ``max_yaw_err_rad``
  for the same reason (a 90 deg heading step turns at about
  max_yaw_err K_psi / K_R rad/s instead of spinning up).
* Reference acceleration enters as feedforward: roll/pitch references
  phi_r = a_right / g, theta_r = -a_fwd / g (the tilt the hover model needs for
  that acceleration, A(V, phi) = g, A(U, theta) = -g) and a collective voltage
  change -m a_down / (4 c_i g) per motor (B row W).
* Reference body rates are [0, 0, yaw rate].

The per-motor result is clamped to [0, 5] V (seed 001 L2350). Non-finite inputs or
outputs give u_eq (the hover volts) with ``nonfinite`` set and ``fault_count``
incremented. While ``armed`` is False the output is 0 V on every motor.
"""
from __future__ import annotations

import math

import numpy as np

from ..messages import Reference, StateEstimate
from ..model import V_MAX, V_MIN, VehicleModel
from ..storage.gains import GainEntry
from .common import ControlOutput, all_finite, wrap_pi

DEFAULT_MAX_POS_ERR_M = 1.0
DEFAULT_MAX_ALT_ERR_M = 0.5
DEFAULT_MAX_YAW_ERR_RAD = math.radians(20.0)


class StateFeedback:
    """u = u_eq - K (x_hat - x_ref) for the 12-state ("full12") gain entries.

    Parameters
    ----------
    gains : GainEntry with states "full12", K of shape (4, 12), u_eq of shape (4,).
    model : the firmware's vehicle model (g and the bench fit for the feedforward).
    max_pos_err_m, max_alt_err_m : horizontal / vertical error limits [m] (see module doc).
    max_yaw_err_rad : yaw error limit [rad].
    armed : initial arming state.
    """

    def __init__(self, gains: GainEntry, model: VehicleModel, *,
                 max_pos_err_m: float = DEFAULT_MAX_POS_ERR_M,
                 max_alt_err_m: float = DEFAULT_MAX_ALT_ERR_M,
                 max_yaw_err_rad: float = DEFAULT_MAX_YAW_ERR_RAD, armed: bool = False):
        K = np.asarray(gains.K, dtype=float)
        u_eq = np.asarray(gains.u_eq, dtype=float).reshape(-1)
        x_eq = np.asarray(gains.x_eq, dtype=float).reshape(-1)
        if gains.states != "full12" or K.shape != (4, 12) or u_eq.shape != (4,):
            raise ValueError(f"StateFeedback needs a full12 entry with K (4, 12) and u_eq (4,), got "
                             f"{gains.states!r} K {K.shape} u_eq {u_eq.shape}")
        if x_eq.shape != (12,) or np.any(x_eq[[0, 1, 2, 5]] != 0.0):
            # position and yaw of the equilibrium come from the reference at run time
            raise ValueError("full12 gains are designed about x_eq = 0 in X, Y, Z and psi")
        if not (np.all(np.isfinite(K)) and np.all(np.isfinite(u_eq)) and np.all(np.isfinite(x_eq))):
            raise ValueError("gain entry is not finite")
        if not (max_pos_err_m > 0.0 and max_alt_err_m > 0.0 and 0.0 < max_yaw_err_rad <= math.pi):
            raise ValueError("error limits must be positive (yaw at most pi)")
        self.gains = gains
        self._K = tuple(tuple(float(k) for k in row) for row in K)
        self._u_eq = tuple(float(v) for v in u_eq)
        # the equilibrium's own roll, pitch, velocities and rates (zero for hover designs)
        self._x_eq = tuple(float(v) for v in x_eq)
        self._g = model.g
        self._ff_down = tuple(-model.mass_kg / (4.0 * model.g * c) for c in model.c_kgf_per_v)
        self.max_pos_err_m = float(max_pos_err_m)
        self.max_alt_err_m = float(max_alt_err_m)
        self.max_yaw_err_rad = float(max_yaw_err_rad)
        self.armed = armed
        self.fault_count = 0
        self.last_error: tuple[float, ...] = (0.0,) * 12

    def reset(self) -> None:
        """No internal state besides diagnostics (kept for the common controller interface)."""
        self.last_error = (0.0,) * 12

    def cruise_speeds(self) -> tuple[float, float]:
        """Steady horizontal and vertical speed [m/s] with the position error at its limit."""
        K = self._K
        return (abs(K[0][0] / K[0][6]) * self.max_pos_err_m if K[0][6] else math.inf,
                abs(K[0][2] / K[0][8]) * self.max_alt_err_m if K[0][8] else math.inf)

    def update(self, est: StateEstimate, ref: Reference) -> ControlOutput:
        if not self.armed:
            return ControlOutput((V_MIN,) * 4, False, False)
        pn, pe, pd = est.pos_ned_m
        vn, ve, vd = est.vel_ned_m_s
        phi, theta, psi = est.euler_rad
        p, q, r = est.rates_frd_rad_s
        rn, re, rd = ref.pos_ned_m
        vrn, vre, vrd = ref.vel_ned_m_s
        an, ae, ad = ref.accel_ned_m_s2
        c, s = math.cos(psi), math.sin(psi)
        # position error, heading frame, clamped
        en, ee, ed = pn - rn, pe - re, pd - rd
        eh = math.hypot(en, ee)
        if eh > self.max_pos_err_m:
            k = self.max_pos_err_m / eh
            en *= k
            ee *= k
        lim = self.max_alt_err_m
        ed = -lim if ed < -lim else lim if ed > lim else ed
        epsi = wrap_pi(psi - ref.yaw_rad)
        lim = self.max_yaw_err_rad
        epsi = -lim if epsi < -lim else lim if epsi > lim else epsi
        dvn, dve = vn - vrn, ve - vre
        g = self._g
        xe = self._x_eq
        dx = (c * en + s * ee, -s * en + c * ee, ed,
              phi - ((-s * an + c * ae) / g + xe[3]),
              theta - (-(c * an + s * ae) / g + xe[4]),
              epsi,
              c * dvn + s * dve - xe[6], -s * dvn + c * dve - xe[7], vd - vrd - xe[8],
              p - xe[9], q - xe[10], r - ref.yaw_rate_rad_s - xe[11])
        out = []
        for u0, ff, row in zip(self._u_eq, self._ff_down, self._K):
            out.append(u0 + ff * ad - (row[0] * dx[0] + row[1] * dx[1] + row[2] * dx[2]
                                       + row[3] * dx[3] + row[4] * dx[4] + row[5] * dx[5]
                                       + row[6] * dx[6] + row[7] * dx[7] + row[8] * dx[8]
                                       + row[9] * dx[9] + row[10] * dx[10] + row[11] * dx[11]))
        if not all_finite(out):
            self.fault_count += 1
            return ControlOutput(self._u_eq, False, True)
        self.last_error = dx
        sat = False
        for i, v in enumerate(out):
            if v < V_MIN:
                out[i] = V_MIN
                sat = True
            elif v > V_MAX:
                out[i] = V_MAX
                sat = True
        return ControlOutput((out[0], out[1], out[2], out[3]), sat, False)
