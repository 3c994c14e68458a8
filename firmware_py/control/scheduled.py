"""The scheduled gain-table law: u = u_eq - K (x_hat - x_ref) with the entry nearest the reference.

Seed 001 sec. 6.1-6.2 and 6.4: the table holds one (x_eq, u_eq, K) per programmed reference
and the law of eq. 6.11 / 6.30 flies the entry of the current reference. Here:

* **Entry choice** (``gain_schedule.py``): among the entries of the model the reference asks for (``attitude6``
  when the reference holds an attitude, else the position entries ``full12`` / ``full12i``),
  the one whose x_eq is nearest to the reference in its ``sched`` states (Euclidean, SI).
* **Bumpless switch**: when the entry changes, the difference between the old entry's and
  the new entry's output, both at the same state and reference, becomes an offset that
  decays as exp(-t / blend_s). The voltage is therefore continuous at a switch; only a step
  of the reference itself moves it at once. A switch to a **Gramian** entry is the exception:
  its plan starts from the current state and replaces the reference step, so the offset is
  the previous output minus the new entry's first output (the output is continuous).
  ``switch_log`` records, per switch, the raw bump (what an unblended switch would have
  stepped) and the step actually output.
* **Position entries** (``full12``, ``full12i``): position and velocity errors in the heading
  frame, clamped horizontal/vertical/yaw errors, reference acceleration as tilt and collective
  feed-forward, plus the airframe's linear drag at the reference velocity (``drag_n_s_m``:
  a_ff = a_ref + (D / m) v_ref, NED), which the linearised model (no drag) would otherwise leave
  to the position error: on a 4 m/s line a full12 entry sat 0.18 m behind its reference, and a
  full12i entry's integrals had to build the drag up first. ``full12i`` adds the integrals of the N, E, D and
  yaw errors (integrated in NED so a yaw turn does not rotate a held disturbance, rotated
  into the heading frame when applied); the integration stops while a motor saturates or an
  error sits at its clamp, and each integral is bounded (anti-windup).
* **Attitude entries** (``attitude6``, attitude-hold mode): x = [phi theta psi P Q R] about
  the reference attitude; the collective holds the reference altitude with a third-order
  vertical law (poles at -omega_z) on top of the tilt-compensated hover volts, since the
  6-state model has no altitude.
* **Attitude hold with a position entry** (no attitude6 entry in the table): the same K about
  the asked roll, pitch, yaw (each tilt at most 30 deg), the horizontal position and velocity
  errors zero (the reference follows the vehicle horizontally), the vertical rows as usual on
  top of the tilt-compensated hover volts; the N and E integrals of ``full12i`` held at zero.
  attitude6 entries, where the table has them, are flown instead.
* **Offboard thrust_n** open loop (as PX4), no vertical error; **rates_frd_rad_s**: the rate errors only.
* **Bar-Shalom** entries may be rescaled in flight by the per-motor packs (``pack_voltages``,
  m_i of eq. 6.44), when built with ``battery_weighting``: row i of the stored K is multiplied
  by m_i. The stored K already holds the M it was designed with (K = M B'P^-1), so for "M from
  the packs" design the table with M = I (``design_table(..., m_diag=(1, 1, 1, 1))``); a
  table designed with the seed's M = diag(1, .8, .6, 1) gets both. m_i comes from
  ``methods.battery_weights`` (1 down to 11.1 V, the seed's range [9.9, 11.1] V): a 3S pack
  reads 12.6 V full, so the weights stay 1 until the pack is nearly empty
  (tests/firmware_py/control/seed_runs.py, docs/notes/seed_runs.md).
* **Gramian** entries steer to a new reference in ``gramian_s`` seconds by the open-loop law of
  eq. 4.43 planned from the state at the switch, tracked with the entry's K (u = u_eq + u*(t)
  - K (x~ - x*(t)), x* the planned trajectory), then hold with K.

Non-finite inputs or outputs give the hover volts with ``nonfinite`` set; disarmed: 0 V.
"""
from __future__ import annotations

import math
from operator import mul
from typing import NamedTuple

import numpy as np

from quadsitl_common.esc import V_MAX, V_MIN
from quadsitl_common.rotations import wrap_pi

from ..messages import Reference, StateEstimate
from ..model import VehicleModel
from .common import ControlOutput, ErrorLimits, all_finite
from .design.entry import GainEntry
from .gain_schedule import FlatEntry, entry_problem, flatten, nearest_entry
from .gramian_plan import GramianPlanner, Plan
from .tilt import HOLD_TILT_RAD

DEFAULT_BLEND_S = 0.3
DEFAULT_MAX_POS_ERR_M = 1.0
DEFAULT_MAX_ALT_ERR_M = 0.5
DEFAULT_MAX_YAW_ERR_RAD = math.radians(20.0)
INTEGRAL_LIMITS = (2.0, 2.0, 1.0, 1.0)     # |iN|, |iE| [m s], |iD| [m s], |ipsi| [rad s]
ALT_HOLD_OMEGA = 3.0                       # attitude hold: vertical poles [rad/s]


class Switch(NamedTuple):
    time_us: int
    from_index: int
    to_index: int
    bump_v: float        # max over motors |u_old - u_new| at the switch (what blending hides)
    step_v: float        # max over motors |u(t) - u(t - dt)| actually output at the switch


class Blend:
    """The bumpless offset added to the output after a switch, decaying by `decay` per tick."""

    def __init__(self, decay: float) -> None:
        self.decay = decay             # exp(-dt / blend_s); 0: switch at once
        self.reset()

    def reset(self) -> None:
        self.offset = [0.0, 0.0, 0.0, 0.0]
        self.bump_v = 0.0              # raw bump of the last switch (what blending hid)


class ScheduledStateFeedback:
    """Parameters
    ----------
    entries : the gain table (at least one entry).
    model : the firmware's vehicle model (g, bench fit: feed-forward, tilt compensation).
    dt_s : loop period (integrators, Gramian plans).
    blend_s : time constant of the bumpless offset [s] (0: switch at once).
    battery_weighting : Bar-Shalom entries take M from the packs in flight (eq. 6.44).
    gramian_s : Gramian entries reach a new reference in this time [s].
    drag_n_s_m : the airframe's linear drag [N s/m], fed forward at the reference velocity.
    """

    def __init__(self, entries: list[GainEntry], model: VehicleModel, *, dt_s: float,
                 blend_s: float = DEFAULT_BLEND_S, max_pos_err_m: float = DEFAULT_MAX_POS_ERR_M,
                 max_alt_err_m: float = DEFAULT_MAX_ALT_ERR_M,
                 max_yaw_err_rad: float = DEFAULT_MAX_YAW_ERR_RAD,
                 battery_weighting: bool = False, gramian_s: float = 5.0, drag_n_s_m: float = 0.0,
                 armed: bool = False):
        if not entries:
            raise ValueError("the gain table has no entries")
        if not (dt_s > 0.0 and blend_s >= 0.0 and gramian_s > 0.0):
            raise ValueError("dt, blend and Gramian times must be positive")
        if not (max_pos_err_m > 0.0 and max_alt_err_m > 0.0 and 0.0 < max_yaw_err_rad <= math.pi):
            raise ValueError("error limits must be positive (yaw at most pi)")
        if not (math.isfinite(drag_n_s_m) and drag_n_s_m >= 0.0):
            raise ValueError(f"drag must be finite and >= 0 N s/m, not {drag_n_s_m}")
        self.entries = list(entries)
        self._flat: list[FlatEntry] = []
        for i, e in enumerate(self.entries):
            why = entry_problem(i, e)
            if why:
                raise ValueError(why)
            self._flat.append(flatten(e))
        self.model = model
        self.dt_s = float(dt_s)
        self._blend = Blend(math.exp(-self.dt_s / blend_s) if blend_s > 0.0 else 0.0)
        self.limits = ErrorLimits(float(max_pos_err_m), float(max_alt_err_m), float(max_yaw_err_rad))
        self.battery_weighting = battery_weighting
        self.gramian_s = float(gramian_s)
        self.drag_per_kg = float(drag_n_s_m) / model.mass_kg     # [1/s]
        self._ff_down = tuple(-model.mass_kg / (4.0 * model.g * c) for c in model.c_kgf_per_v)
        b = 4.0 * float(np.mean(model.c_kgf_per_v)) * model.g / model.mass_kg   # W' per common volt
        w = ALT_HOLD_OMEGA
        self._alt_gains = (3.0 * w * w / b, 3.0 * w / b, w ** 3 / b)          # kp, kd, ki
        self._gram = {i: GramianPlanner(e, model, dt_s=self.dt_s, horizon_s=self.gramian_s)
                      for i, e in enumerate(self.entries) if e.method == "gramian"}
        self.armed = armed
        self.fault_count = 0
        self.switch_log: list[Switch] = []
        self.reset()

    # ------------------------------------------------------------------ state
    def reset(self) -> None:
        """Integrators, blending and plans start from zero (at every arming)."""
        self.active: int | None = None
        self._blend.reset()
        self._integral = [0.0, 0.0, 0.0, 0.0]       # N, E, D [m s], yaw [rad s]
        self._alt_integral = 0.0
        self._plan: Plan | None = None
        self._m = [1.0, 1.0, 1.0, 1.0]
        self._last = None
        self._held_mode = False                      # the last tick flew a held attitude
        self._saturated = False
        self.last_error: tuple[float, ...] = ()

    @property
    def holds_attitude(self) -> bool:
        """Whether the table can hold a programmed attitude (ALTCTL, attitude offboard): by its
        attitude6 entries, or else by its position entries."""
        return True             # the table is not empty and any entry can hold an attitude

    def pack_voltages(self, volts) -> None:
        """Per-motor pack voltages [V] (10 Hz): Bar-Shalom's m_i (eq. 6.44) when enabled."""
        if not self.battery_weighting or len(volts) != 4:
            return
        from .design.methods import battery_weights
        if all(math.isfinite(v) for v in volts):
            self._m = [float(m) for m in battery_weights(volts)]

    # ------------------------------------------------------------------ law
    def choose(self, ref: Reference) -> int:
        """Index of the entry for this reference (``gain_schedule.nearest_entry``)."""
        return nearest_entry(self.entries, self._flat, ref)

    def update(self, est: StateEstimate, ref: Reference) -> ControlOutput:
        if not self.armed:
            self._last = None
            return ControlOutput((V_MIN,) * 4, False, False)
        try:
            i = self.choose(ref)
        except ValueError:
            self.fault_count += 1
            return ControlOutput(self._hover(), False, True)
        previous = None
        held = ref.attitude_rad is not None
        if (i != self.active or held != self._held_mode) and self._law(i, est, ref, commit=False) is None:
            self.fault_count += 1               # non-finite input: no switch, no plan on it
            return ControlOutput(self._hover(), False, True)
        blend = self._blend
        if i != self.active or held != self._held_mode:
            previous, bump, diff = self.active, 0.0, None
            if self.entries[i].method == "gramian":
                # Fix (seed_runs): a Gramian entry starts a plan from the current state, so
                # its own output needs no step; the offset makes the output continuous
                # (previous output minus the new entry's first output, plan included). The
                # old code offset the old entry's law at the *new* reference, so the output
                # carried the old entry's full K-step to the new reference (0.7-1.4 V on
                # the seed's attitude schedule, decaying over blend_s): the Gramian transfer
                # started with the very step it exists to avoid.
                self._plan = self._make_plan(i, est, ref)
                self.active = i
                new = self._law(i, est, ref, commit=False)
                if new is not None and self._last is not None:
                    diff = [a - b for a, b in zip(self._last, new)]
                    if blend.decay:
                        blend.offset = list(diff)     # replaces: _last already holds it
            elif self.active is not None and held != self._held_mode:
                # a change of mode (attitude hold <-> position): the old law has no meaning at
                # the new reference, so the output is kept continuous from the last one sent
                self._plan = None
                self.active = i
                new = self._law(i, est, ref, commit=False)
                if new is not None and self._last is not None:
                    diff = [a - b for a, b in zip(self._last, new)]
                    if blend.decay:
                        blend.offset = list(diff)
            else:
                old = (self._law(self.active, est, ref, commit=False)
                       if self.active is not None else None)
                self._plan = None
                self.active = i
                new = self._law(i, est, ref, commit=False)
                if old is not None and new is not None:
                    diff = [a - b for a, b in zip(old, new)]
                    if blend.decay:
                        blend.offset = [o + d for o, d in zip(blend.offset, diff)]
            if diff is not None:
                bump = float(max(abs(d) for d in diff))
            blend.bump_v = bump
            self._held_mode = held
        out = self._law(i, est, ref)
        if out is None:
            self.fault_count += 1
            return ControlOutput(self._hover(), False, True)
        volts = [u + o for u, o in zip(out, blend.offset)]
        if blend.decay:
            blend.offset = [o * blend.decay for o in blend.offset]
        sat = False
        for k, v in enumerate(volts):
            if v < V_MIN:
                volts[k], sat = V_MIN, True
            elif v > V_MAX:
                volts[k], sat = V_MAX, True
        if previous is not None:
            step = max(abs(a - b) for a, b in zip(volts, self._last)) if self._last else 0.0
            self.switch_log.append(Switch(est.time_us, previous, i,
                                          blend.bump_v, step))
        self._saturated = sat
        self._last = volts
        return ControlOutput((volts[0], volts[1], volts[2], volts[3]), sat, False)

    # ------------------------------------------------------------------ pieces
    def _hover(self) -> tuple[float, float, float, float]:
        return tuple(self.model.hover_volts())

    def _law(self, i: int, est: StateEstimate, ref: Reference, commit: bool = True):
        e = self.entries[i]
        dx, u0 = (self._attitude_error(i, est, ref, commit) if e.model == "attitude6"
                  else self._position_error(i, est, ref, commit))
        if dx is None:
            return None
        rows = self._flat[i].rows
        plan = self._plan if (i == self.active and self._plan is not None) else None
        if plan is not None:
            n = len(dx)
            dx = [dx[k] - plan.x[k] for k in range(n)]
            ff = self._gram[i].feedforward(plan)
        out = []
        m = self._m if e.method == "bar-shalom" else (1.0, 1.0, 1.0, 1.0)
        for k in range(4):
            # the row times dx, summed left to right as the plain loop would (C speed)
            acc = sum(map(mul, rows[k], dx), 0.0)
            u = u0[k] - m[k] * acc
            if plan is not None:
                u += ff[k]
            out.append(u)
        if plan is not None and commit:
            self._gram[i].advance(plan)
            if plan.done:
                self._plan = None
        if not all_finite(out):
            return None
        if commit:
            self.last_error = tuple(dx)
        return out

    def _position_error(self, i: int, est: StateEstimate, ref: Reference, commit: bool):
        pn, pe, pd = est.pos_ned_m
        vn, ve, vd = est.vel_ned_m_s
        phi, theta, psi = est.euler_rad
        p, q, r = est.rates_frd_rad_s
        rn, re, rd = ref.pos_ned_m
        vrn, vre, vrd = ref.vel_ned_m_s
        an, ae, ad = ref.accel_ned_m_s2
        if not all_finite((pn, pe, pd, vn, ve, vd, phi, theta, psi, p, q, r, rn, re, rd,
                           vrn, vre, vrd, an, ae, ad, ref.yaw_rad, ref.yaw_rate_rad_s)):
            return None, None
        held = ref.attitude_rad
        if held is not None:        # attitude hold: nothing horizontal is held, see the docstring
            if not all_finite(held):
                return None, None
            rn, re, vrn, vre, an, ae = pn, pe, vn, ve, 0.0, 0.0
        kd = self.drag_per_kg        # the thrust must also cancel the drag at the reference velocity
        an, ae, ad = an + kd * vrn, ae + kd * vre, ad + kd * vrd
        c, s = math.cos(psi), math.sin(psi)
        en, ee, ed = pn - rn, pe - re, pd - rd
        eh = math.hypot(en, ee)
        clamped = False
        limits = self.limits
        if eh > limits.max_pos_err_m:
            k = limits.max_pos_err_m / eh
            en, ee, clamped = en * k, ee * k, True
        lim = limits.max_alt_err_m
        if abs(ed) > lim:
            ed, clamped = math.copysign(lim, ed), True
        epsi = wrap_pi(psi - (ref.yaw_rad if held is None else held[2]))
        lim = limits.max_yaw_err_rad
        if abs(epsi) > lim:
            epsi, clamped = math.copysign(lim, epsi), True
        g = self.model.g
        flat = self._flat[i]
        xe = flat.x_eq
        dvn, dve = vn - vrn, ve - vre
        dx = [c * en + s * ee, -s * en + c * ee, ed,
              phi - ((-s * an + c * ae) / g + xe[3]),
              theta - (-(c * an + s * ae) / g + xe[4]),
              epsi,
              c * dvn + s * dve - xe[6], -s * dvn + c * dve - xe[7], vd - vrd - xe[8],
              p - xe[9], q - xe[10], r - ref.yaw_rate_rad_s - xe[11]]
        if held is not None:
            lim = HOLD_TILT_RAD
            dx[3] = phi - max(-lim, min(lim, held[0]))
            dx[4] = theta - max(-lim, min(lim, held[1]))
            rr = ref.rates_frd_rad_s
            if rr is not None:                      # body rates: the rate errors only
                dx[3] = dx[4] = dx[5] = 0.0
                dx[9], dx[10], dx[11] = p - rr[0] - xe[9], q - rr[1] - xe[10], r - rr[2] - xe[11]
            if ref.thrust_n is not None:            # open-loop collective: no vertical error
                dx[2] = dx[8] = 0.0
        if self.entries[i].model == "full12i":
            it = self._integral
            if held is not None:
                it[0] = it[1] = 0.0
                it[2] = 0.0 if ref.thrust_n is not None else it[2]         # nothing to integrate
                it[3] = 0.0 if ref.rates_frd_rad_s is not None else it[3]
            if commit and not clamped and not self._saturated:
                dt = self.dt_s
                for k, err in enumerate((en, ee, ed, epsi)):
                    v = it[k] + err * dt
                    lim = INTEGRAL_LIMITS[k]
                    it[k] = -lim if v < -lim else lim if v > lim else v
            dx += [c * it[0] + s * it[1], -s * it[0] + c * it[1], it[2], it[3]]
        u0 = [u + ff * ad for u, ff in zip(flat.u_eq, self._ff_down)]
        if held is not None:        # the tilted thrust's vertical share must still carry the weight
            vft, share = self.model.volts_for_thrust, self.model.mass_kg * g / 4.0
            tilt = max(math.cos(phi) * math.cos(theta), 0.5)
            u0 = ([vft(k, ref.thrust_n / 4.0) for k in range(4)] if ref.thrust_n is not None else
                  [u + vft(k, share / tilt) - vft(k, share) for k, u in enumerate(u0)])
        return dx, u0

    def _attitude_error(self, i: int, est: StateEstimate, ref: Reference, commit: bool):
        phi, theta, psi = est.euler_rad
        p, q, r = est.rates_frd_rad_s
        pr, tr, yr = ref.attitude_rad
        pd, vd, rd = est.pos_ned_m[2], est.vel_ned_m_s[2], ref.pos_ned_m[2]
        if not all_finite((phi, theta, psi, p, q, r, pr, tr, yr, pd, vd, rd)):
            return None, None
        dx = [phi - pr, theta - tr, wrap_pi(psi - yr), p, q, r]
        rr = ref.rates_frd_rad_s
        if rr is not None:          # body rates: the rate errors only
            dx = [0.0, 0.0, 0.0, p - rr[0], q - rr[1], r - rr[2]]
        if ref.thrust_n is not None:    # open-loop collective
            return dx, [self.model.volts_for_thrust(k, ref.thrust_n / 4.0) for k in range(4)]
        # collective: hover volts for the tilted thrust, plus a vertical PID (poles at -omega)
        tilt = max(math.cos(phi) * math.cos(theta), 0.5)
        ez = pd - rd
        lim = self.limits.max_alt_err_m
        ez = -lim if ez < -lim else lim if ez > lim else ez
        if commit and not self._saturated:
            self._alt_integral = min(max(self._alt_integral + ez * self.dt_s, -1.0), 1.0)
        kp, kd, ki = self._alt_gains
        coll = kp * ez + kd * vd + ki * self._alt_integral
        share = self.model.mass_kg * self.model.g / (4.0 * tilt)
        u0 = [self.model.volts_for_thrust(k, share) + coll for k in range(4)]
        return dx, u0

    # ------------------------------------------------------------------ Gramian
    def _make_plan(self, i: int, est: StateEstimate, ref: Reference) -> Plan:
        """The transfer from the present error to entry i's reference (gramian_plan.py)."""
        self._plan = None
        e = self.entries[i]
        dx, _ = (self._attitude_error(i, est, ref, False) if e.model == "attitude6"
                 else self._position_error(i, est, ref, False))
        return self._gram[i].start(dx)
